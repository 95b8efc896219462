//! The built-in bicycle-rider model: a planar rider with the pelvis on the saddle, two legs
//! (hip, knee, ankle) with nine muscle groups each, feet on the pedals, and a crank.
//!
//! Segment inertias, joint geometry and muscle parameters are those of the OpenSim model
//! `gait10dof18musc` (opensim-models collection; derived from Delp et al. 1990, IEEE TBME 37,
//! and the Gait2392 model, for a 1.80 m, 75.16 kg subject), scaled to the rider: lengths with
//! height / 1.80, masses with mass / 75.16, inertias with both, maximal isometric forces with
//! (mass / 75.16)^(2/3) (force follows cross-sectional area under geometric similarity).
//! Adaptations for cycling, made here: the knee keeps gait10dof18musc's coupled tibia
//! translations, as natural cubic splines through the same knots; conditional path points that
//! are active over most of the pedalling range are kept as fixed points and the others dropped;
//! the moving (patellar) insertions of rectus femoris and vasti are fixed at their location for
//! 60 degrees of knee flexion. Muscles use the DeGroote-Fregly 2016 model.
//!
//! With `segments = "de-leva-1996"` the thigh, shank and foot take their lengths, masses, centres
//! of mass and radii of gyration from de Leva (1996) for the rider's sex, height and mass instead
//! (see [`DeLevaTable`]); each segment's geometry is scaled by its own length ratio.

use cadence_model::activation::ActivationDynamics;
use cadence_model::crank::CrankLoad;
use cadence_model::function::{CubicSpline, Function1};
use cadence_model::model::{Crank, Model, Muscle, MuscleModel};
use cadence_model::multibody::{joints, Body, Joint, JointAxis, JointKind, Motion, Multibody, PointConstraint, GROUND};
use cadence_model::muscle::DeGrooteFregly2016;
use cadence_model::path::{GeometryPath, PathPoint};
use cadence_model::spatial::{Transform, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Height and mass of the gait10dof18musc subject the tables below describe.
const REF_HEIGHT: f64 = 1.80;
const REF_MASS: f64 = 75.16;

/// Rider and bicycle settings. Saddle position is that of the point the ischial tuberosities
/// rest on, relative to the bottom bracket centre, in metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BikeRiderParams {
    pub height_m: f64,
    pub mass_kg: f64,
    /// Horizontal distance of the saddle point behind the bottom bracket; unset: fitted to the
    /// rider ([`crate::bike_fit`]).
    pub saddle_setback_m: Option<f64>,
    /// Vertical height of the saddle point above the bottom bracket; unset: fitted.
    pub saddle_height_m: Option<f64>,
    /// Added to the setback, given or fitted (a sweep moves the saddle around the fit with it).
    pub saddle_setback_offset_m: f64,
    /// Added to the height, given or fitted.
    pub saddle_height_offset_m: f64,
    pub crank_length_m: f64,
    /// Pelvis rotation about the lateral axis (OpenSim pelvis_tilt; negative tilts forward).
    pub pelvis_tilt_deg: f64,
    /// How the foot is held on the pedal.
    pub pedal: PedalConnection,
    /// Spring stiffness (N/m) when `pedal = "spring"`.
    pub pedal_spring_stiffness: f64,
    /// Muscles with compliant tendons (normalised tendon force state) instead of rigid.
    pub compliant_tendons: bool,
    /// Add the adductor magnus (its ischial, hip-extending part) to each leg, the one muscle
    /// group of Neptune & Hull 1999's set that the nine gait10dof18musc muscles lack.
    pub adductor_magnus: bool,
    /// Every muscle's activation and deactivation time constants (s), in De Groote et al.
    /// 2016's activation dynamics.
    pub activation_time_constant_s: f64,
    pub deactivation_time_constant_s: f64,
    /// Where the leg segments' lengths and inertias come from.
    pub segments: SegmentSource,
    /// The rider's sex: picks the de Leva (1996) table; only with `segments = "de-leva-1996"`.
    pub sex: Option<Sex>,
}

/// `[model] segments`: the source of the thigh, shank and foot lengths and inertial parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SegmentSource {
    /// gait10dof18musc (a 1.80 m, 75.16 kg subject) scaled uniformly with height and mass.
    #[default]
    #[serde(rename = "gait10dof18musc")]
    Gait10dof18musc,
    /// de Leva (1996) Table 4 for the rider's sex, with each segment's geometry scaled by its
    /// own length.
    #[serde(rename = "de-leva-1996")]
    DeLeva1996,
}

impl SegmentSource {
    pub fn name(self) -> &'static str {
        match self {
            SegmentSource::Gait10dof18musc => "gait10dof18musc",
            SegmentSource::DeLeva1996 => "de-leva-1996",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Sex {
    Male,
    Female,
}

impl Sex {
    pub fn name(self) -> &'static str {
        match self {
            Sex::Male => "male",
            Sex::Female => "female",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PedalConnection {
    /// Holonomic point constraint at the pedal spindle (Lagrange multipliers).
    Constraint,
    /// Stiff linear spring between cleat and spindle.
    Spring,
}

impl Default for BikeRiderParams {
    fn default() -> Self {
        BikeRiderParams {
            height_m: 1.80,
            mass_kg: 75.0,
            saddle_setback_m: None,
            saddle_height_m: None,
            saddle_setback_offset_m: 0.0,
            saddle_height_offset_m: 0.0,
            crank_length_m: 0.170,
            pelvis_tilt_deg: -20.0,
            pedal: PedalConnection::Constraint,
            pedal_spring_stiffness: 1e5,
            compliant_tendons: false,
            adductor_magnus: false,
            activation_time_constant_s: cadence_model::activation::DEFAULT_ACTIVATION_TIME_CONSTANT,
            deactivation_time_constant_s: cadence_model::activation::DEFAULT_DEACTIVATION_TIME_CONSTANT,
            segments: SegmentSource::Gait10dof18musc,
            sex: None,
        }
    }
}

impl BikeRiderParams {
    /// Check ranges; the message names the key and the expected range.
    pub fn validate(&self) -> Result<(), String> {
        let given = [("saddle_setback_m", self.saddle_setback_m, -0.2, 0.5), ("saddle_height_m", self.saddle_height_m, 0.3, 1.2)];
        let checks: Vec<(&str, f64, f64, f64)> = given.into_iter().filter_map(|(key, v, lo, hi)| v.map(|v| (key, v, lo, hi))).chain([
            ("height_m", self.height_m, 1.2, 2.3),
            ("mass_kg", self.mass_kg, 30.0, 200.0),
            ("saddle_setback_offset_m", self.saddle_setback_offset_m, -0.2, 0.2),
            ("saddle_height_offset_m", self.saddle_height_offset_m, -0.2, 0.2),
            ("crank_length_m", self.crank_length_m, 0.1, 0.25),
            ("pelvis_tilt_deg", self.pelvis_tilt_deg, -80.0, 40.0),
            ("pedal_spring_stiffness", self.pedal_spring_stiffness, 1e2, 1e8),
            ("activation_time_constant_s", self.activation_time_constant_s, 0.001, 0.5),
            ("deactivation_time_constant_s", self.deactivation_time_constant_s, 0.001, 0.5),
        ]).collect();
        for (key, v, lo, hi) in checks {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(format!("model.{key} = {v} is out of range: expected a number in [{lo}, {hi}]"));
            }
        }
        match (self.segments, self.sex) {
            (SegmentSource::Gait10dof18musc, Some(sex)) => Err(format!(
                "model.sex = \"{}\" needs model.segments = \"de-leva-1996\": the default segments (gait10dof18musc) are one subject's, scaled with height and mass whatever the sex",
                sex.name()
            )),
            (SegmentSource::DeLeva1996, None) => {
                Err("model.sex is missing: model.segments = \"de-leva-1996\" needs the rider's sex, \"male\" or \"female\" (de Leva's tables differ)".into())
            }
            _ => Ok(()),
        }
    }

    /// Where the saddle is: the given setback and height, or those [`crate::bike_fit`] fits to
    /// the rider where they are unset, plus the offsets.
    pub fn saddle(&self) -> Result<SaddlePosition, String> {
        let (setback, height) = match (self.saddle_setback_m, self.saddle_height_m) {
            (Some(s), Some(h)) => (s, h),
            (s, h) => crate::bike_fit::fit_saddle(self, s, h)?,
        };
        Ok(SaddlePosition {
            setback_m: setback + self.saddle_setback_offset_m,
            height_m: height + self.saddle_height_offset_m,
            fitted_setback: self.saddle_setback_m.is_none(),
            fitted_height: self.saddle_height_m.is_none(),
        })
    }

    /// De Leva's table for this rider, if the segments come from it.
    pub fn de_leva(&self) -> Option<&'static DeLevaTable> {
        match (self.segments, self.sex) {
            (SegmentSource::DeLeva1996, Some(Sex::Male)) => Some(&DE_LEVA_MALE),
            (SegmentSource::DeLeva1996, Some(Sex::Female)) => Some(&DE_LEVA_FEMALE),
            _ => None,
        }
    }
}

/// The saddle point relative to the bottom bracket, as the model is built (offsets included).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SaddlePosition {
    pub setback_m: f64,
    pub height_m: f64,
    /// Whether the setback (height) before its offset was fitted rather than given.
    pub fitted_setback: bool,
    pub fitted_height: bool,
}

/// One segment of de Leva (1996), Table 4: the sample's mean segment length (m), mass as a
/// fraction of body mass, centre of mass from the proximal end as a fraction of the length,
/// radii of gyration as fractions of the length about the sagittal (anteroposterior: the axis
/// in the sagittal plane across the segment), transverse (mediolateral) and longitudinal axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeLevaSegment {
    pub length_m: f64,
    pub mass: f64,
    pub com: f64,
    pub r_sagittal: f64,
    pub r_transverse: f64,
    pub r_longitudinal: f64,
}

/// de Leva P. (1996) Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters.
/// J Biomech 29(9):1223-1230, Table 4 (endpoints at the joint centres): thigh from the hip to
/// the knee joint centre, shank from the knee joint centre to the lateral malleolus, foot from
/// the heel to the tip of the longest toe, for the sample's mean stature (`stature_m`). Segment
/// lengths for a rider are `length_m / stature_m * height`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeLevaTable {
    pub stature_m: f64,
    pub thigh: DeLevaSegment,
    pub shank: DeLevaSegment,
    pub foot: DeLevaSegment,
}

const fn dl(length_m: f64, mass: f64, com: f64, r_sagittal: f64, r_transverse: f64, r_longitudinal: f64) -> DeLevaSegment {
    DeLevaSegment { length_m, mass, com, r_sagittal, r_transverse, r_longitudinal }
}

/// Males (mean stature 1741 mm, 73.0 kg).
pub const DE_LEVA_MALE: DeLevaTable = DeLevaTable {
    stature_m: 1.741,
    thigh: dl(0.4222, 0.1416, 0.4095, 0.329, 0.329, 0.149),
    shank: dl(0.4340, 0.0433, 0.4459, 0.255, 0.249, 0.103),
    foot: dl(0.2581, 0.0137, 0.4415, 0.257, 0.245, 0.124),
};

/// Females (mean stature 1735 mm, 61.9 kg).
pub const DE_LEVA_FEMALE: DeLevaTable = DeLevaTable {
    stature_m: 1.735,
    thigh: dl(0.3685, 0.1478, 0.3612, 0.369, 0.364, 0.162),
    shank: dl(0.4323, 0.0481, 0.4416, 0.271, 0.267, 0.093),
    foot: dl(0.2283, 0.0129, 0.4014, 0.299, 0.279, 0.139),
};

/// One leg segment of gait10dof18musc: mass (kg), centre of mass (m), inertia xx, yy, zz (kg m^2).
struct Segment {
    name: &'static str,
    mass: f64,
    com: [f64; 3],
    inertia: [f64; 3],
}

const SEGMENTS: [Segment; 5] = [
    Segment { name: "femur", mass: 9.3014, com: [0.0, -0.17, 0.0], inertia: [0.1339, 0.0351, 0.1412] },
    Segment { name: "tibia", mass: 3.7075, com: [0.0, -0.1867, 0.0], inertia: [0.0504, 0.0051, 0.0511] },
    Segment { name: "talus", mass: 0.1, com: [0.0, 0.0, 0.0], inertia: [0.001, 0.001, 0.001] },
    Segment { name: "calcn", mass: 1.25, com: [0.1, 0.03, 0.0], inertia: [0.0014, 0.0039, 0.0041] },
    Segment { name: "toes", mass: 0.2166, com: [0.0346, 0.006, 0.0175], inertia: [0.0001, 0.0002, 0.0001] },
];

/// Hip centre in the pelvis frame (right side; z mirrors on the left).
const HIP_IN_PELVIS: [f64; 3] = [-0.0707, -0.0661, 0.0835];
/// Ischial tuberosity (hamstrings origin) in the pelvis frame, less 2 cm of soft tissue.
const SEAT_IN_PELVIS: [f64; 3] = [-0.126, -0.123, 0.0];
const ANKLE_IN_TIBIA: [f64; 3] = [0.0, -0.43, 0.0];
const CALCN_IN_TALUS: [f64; 3] = [-0.04877, -0.04195, 0.00792];
const TOES_IN_CALCN: [f64; 3] = [0.1788, -0.002, 0.00108];
/// The vasti's and rectus femoris's insertion on the tibia (their last path point below): the
/// tibial tuberosity, where this model's patellar ligament ends.
const TIBIAL_TUBEROSITY: [f64; 3] = [0.0366, 0.0249, 0.0018];
/// Pedal spindle under the first metatarsal head, in the calcn frame (this builder's choice).
const CLEAT_IN_CALCN: [f64; 3] = [0.16, -0.04, 0.0];

/// Knee tibia translation along femur x and y as functions of knee angle (gait10dof18musc knots).
const KNEE_TX: ([f64; 12], [f64; 12]) = (
    [-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395, 0.490178, 1.52146, 2.0944],
    [-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435, -0.005574, -0.005435, -0.00525],
);
const KNEE_TY: ([f64; 7], [f64; 7]) = (
    [-2.0944, -1.22173, -0.523599, -0.349066, -0.174533, 0.159149, 2.0944],
    [-0.4226, -0.4082, -0.399, -0.3976, -0.3966, -0.395264, -0.396],
);

/// A muscle group: name, F_max (N), l_opt (m), l_slack (m), pennation (rad), path points.
struct MuscleGroup {
    name: &'static str,
    f_max: f64,
    l_opt: f64,
    l_slack: f64,
    pennation: f64,
    points: &'static [(&'static str, [f64; 3])],
}

/// gait10dof18musc right-leg muscles (all with v_max = 10 l_opt/s).
const MUSCLES: [MuscleGroup; 9] = [
    MuscleGroup {
        name: "iliopsoas",
        f_max: 2342.0,
        l_opt: 0.1,
        l_slack: 0.16,
        pennation: 0.13962634,
        points: &[
            ("pelvis", [-0.0647, 0.0887, 0.0289]),
            ("pelvis", [-0.0238, -0.057, 0.0759]),
            ("pelvis", [-0.0288, -0.0805, 0.0816]),
            ("femur", [0.0016, -0.0507, 0.0038]),
            ("femur", [-0.0188, -0.0597, 0.0104]),
        ],
    },
    MuscleGroup {
        name: "glut_max",
        f_max: 1944.0,
        l_opt: 0.147,
        l_slack: 0.127,
        pennation: 0.0,
        points: &[
            ("pelvis", [-0.1349, 0.0176, 0.0563]),
            ("pelvis", [-0.1376, -0.052, 0.0914]),
            ("femur", [-0.0426, -0.053, 0.0293]),
            ("femur", [-0.0156, -0.1016, 0.0419]),
        ],
    },
    MuscleGroup {
        name: "vasti",
        f_max: 5000.0,
        l_opt: 0.087,
        l_slack: 0.136,
        pennation: 0.05235988,
        points: &[
            ("femur", [0.029, -0.1924, 0.031]),
            ("femur", [0.0335, -0.2084, 0.0285]),
            ("femur", [0.0343, -0.403, 0.0055]),
            ("tibia", [0.0366, 0.0249, 0.0018]),
        ],
    },
    MuscleGroup {
        name: "rect_fem",
        f_max: 1169.0,
        l_opt: 0.114,
        l_slack: 0.31,
        pennation: 0.08726646,
        points: &[
            ("pelvis", [-0.0295, -0.0311, 0.0968]),
            ("femur", [0.0334, -0.403, 0.0019]),
            ("tibia", [0.0366, 0.0249, 0.0014]),
        ],
    },
    MuscleGroup {
        name: "hamstrings",
        f_max: 2700.0,
        l_opt: 0.109,
        l_slack: 0.326,
        pennation: 0.0,
        points: &[
            ("pelvis", [-0.12596, -0.10257, 0.06944]),
            ("tibia", [-0.0301, -0.036, 0.02943]),
            ("tibia", [-0.0234, -0.0563, 0.0343]),
        ],
    },
    MuscleGroup {
        name: "bifemsh",
        f_max: 804.0,
        l_opt: 0.173,
        l_slack: 0.089,
        pennation: 0.40142573,
        points: &[
            ("femur", [0.005, -0.2111, 0.0234]),
            ("tibia", [-0.0301, -0.036, 0.02943]),
            ("tibia", [-0.0234, -0.0563, 0.0343]),
        ],
    },
    MuscleGroup {
        name: "gastroc",
        f_max: 2500.0,
        l_opt: 0.06,
        l_slack: 0.39,
        pennation: 0.29670597,
        points: &[("femur", [-0.019, -0.3929, -0.0235]), ("calcn", [0.0, 0.031, -0.0053])],
    },
    MuscleGroup {
        name: "soleus",
        f_max: 5137.0,
        l_opt: 0.05,
        l_slack: 0.25,
        pennation: 0.43633231,
        points: &[("tibia", [-0.0024, -0.1533, 0.0071]), ("calcn", [0.0, 0.031, -0.0053])],
    },
    MuscleGroup {
        name: "tib_ant",
        f_max: 3000.0,
        l_opt: 0.098,
        l_slack: 0.223,
        pennation: 0.08726646,
        points: &[
            ("tibia", [0.0179, -0.1624, 0.0115]),
            ("tibia", [0.0329, -0.3951, -0.0177]),
            ("calcn", [0.1166, 0.0178, -0.0305]),
        ],
    },
];

/// The adductor magnus's ischial part (`adductor_magnus = true`), from Rajagopal et al. 2016's
/// `addmagIsch_r` as Moco's example3DWalking model (subject_walk_scaled.osim) has it: its
/// maximal isometric force, optimal fibre and tendon slack lengths and pennation; its femoral
/// insertion in the femur frame (at the hip centre in both models); its ischial origin moved
/// from that model's hip centre to this one's (origin minus hip centre there, plus
/// `HIP_IN_PELVIS`). Crosses the hip only: a hip extensor in the sagittal plane.
const ADDUCTOR_MAGNUS: MuscleGroup = MuscleGroup {
    name: "adductor_magnus",
    f_max: 597.3,
    l_opt: 0.1488,
    l_slack: 0.2061,
    pennation: 0.1680,
    points: &[("pelvis", [-0.1091, -0.1241, 0.0451]), ("femur", [0.0050, -0.3778, -0.0344])],
};

/// Names of the built-in model's coordinates, in order.
pub const COORDINATES: [&str; 7] =
    ["crank_angle", "hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l"];

/// Where the builder put things, for the task builder and the outputs.
#[derive(Clone, Debug)]
pub struct BikeRiderLayout {
    pub crank_coordinate: usize,
    /// Per side (right, left): hip, knee, ankle coordinate indices.
    pub leg_coordinates: [[usize; 3]; 2],
    pub calcn: [usize; 2],
    pub crank_body: usize,
    pub cleat_in_calcn: [f64; 3],
    /// Pedal spindle in the crank frame, per side.
    pub spindle_in_crank: [[f64; 3]; 2],
    pub pedal_spring_stiffness: Option<f64>,
    /// The rider's whole-body mass (`mass_kg`), of which the model's bodies carry only part
    /// (41 kg of 75): the basal metabolic rate and rates per kg use it.
    pub body_mass_kg: f64,
    /// Per side: the tibia body, and the tibial tuberosity in its frame (the patellar ligament's
    /// insertion, where the vasti and rectus femoris paths end): the knee point of the
    /// knee-over-pedal-spindle rule.
    pub tibia: [usize; 2],
    pub tibial_tuberosity_in_tibia: [[f64; 3]; 2],
    pub saddle: SaddlePosition,
}

/// Length factors of the rider's bodies: every length given in a body's frame (its children's
/// joint offsets, its path points, its centre of mass, the knee's tibia translations for the
/// femur) is multiplied by its body's factor.
#[derive(Clone, Copy, Debug)]
struct GeometryScale {
    pelvis: f64,
    thigh: f64,
    shank: f64,
    foot: f64,
}

impl GeometryScale {
    /// The factor of a body named in the muscle table (pelvis, femur, tibia, calcn).
    fn of(&self, body: &str) -> f64 {
        match body {
            "pelvis" => self.pelvis,
            "femur" => self.thigh,
            "tibia" => self.shank,
            _ => self.foot,
        }
    }
}

/// Where the tibia frame (the knee joint centre) sits in the femur frame at full extension (knee
/// angle 0), unscaled: the segment length of the gait10dof18musc thigh.
fn knee_at_extension() -> Result<[f64; 3], String> {
    let tx = CubicSpline::natural(&KNEE_TX.0, &KNEE_TX.1)?.eval(0.0).0;
    let ty = CubicSpline::natural(&KNEE_TY.0, &KNEE_TY.1)?.eval(0.0).0;
    Ok([tx, ty, 0.0])
}

/// The foot length (heel to the tip of the longest toe) taken for gait10dof18musc's 1.80 m
/// subject. The model has no toe-tip landmark (its toes body ends at the metatarsophalangeal
/// joint, 0.179 m in front of the heel, which is the calcn origin), so its foot is taken to be
/// the average male foot of de Leva's table at 1.80 m: 0.2581 / 1.741 * 1.80 = 0.267 m. A male
/// rider's foot therefore scales with height / 1.80 as with the default segments, a female's is
/// 11 % shorter for her height.
fn reference_foot_length() -> f64 {
    DE_LEVA_MALE.foot.length_m / DE_LEVA_MALE.stature_m * REF_HEIGHT
}

/// Musculotendon length of a path of fixed points in the standing pose (every coordinate 0,
/// where each leg body's frame is only translated from its parent's), with the geometry scaled
/// by `scale`; `knee` is the unscaled tibia origin in the femur frame at knee angle 0.
fn length_standing(points: &[(&str, [f64; 3])], scale: &GeometryScale, knee: [f64; 3]) -> f64 {
    let add = |a: Vec3<f64>, b: [f64; 3], f: f64| a + Vec3(b).scale(f);
    let femur = add(Vec3::zero(), HIP_IN_PELVIS, scale.pelvis);
    let tibia = add(femur, knee, scale.thigh);
    let talus = add(tibia, ANKLE_IN_TIBIA, scale.shank);
    let calcn = add(talus, CALCN_IN_TALUS, scale.foot);
    let at = |(body, loc): &(&str, [f64; 3])| {
        let origin = match *body {
            "pelvis" => Vec3::zero(),
            "femur" => femur,
            "tibia" => tibia,
            _ => calcn,
        };
        add(origin, *loc, scale.of(body))
    };
    points.windows(2).map(|w| (at(&w[1]) - at(&w[0])).norm()).sum()
}

/// Mass, centre of mass and principal moments of inertia (xx, yy, zz about the centre of mass)
/// of one right-leg body, in its frame.
type Inertial = (f64, [f64; 3], [f64; 3]);

/// The leg bodies' inertial parameters from de Leva's table for a rider of `height` and `mass`,
/// in the order of `SEGMENTS` (femur, tibia, talus, calcn, toes), and the geometry factors that
/// make each segment as long as the table says.
///
/// Lengths: a segment's length is its fraction of stature times the rider's height; the
/// gait10dof18musc segment between the same joint centres is stretched to it: the thigh from
/// the hip centre to the tibia origin at full extension (0.396 m), the shank from the tibia
/// origin to the ankle centre (0.43 m), the foot from the heel (calcn origin) forward (see
/// `reference_foot_length`). Each segment takes its own factor, not one height ratio, because
/// de Leva's proportions differ from the model's and between the sexes (a female thigh is 21.2 %
/// of stature, a male one 24.3 %, gait10dof18musc's 22.0 %): joint offsets, muscle attachments
/// and the pedal cleat must move with the bones they sit on, or moment arms and the reach to
/// the pedals would belong to another leg. The pelvis keeps height / 1.80.
///
/// Inertia: de Leva's centres of mass lie on the line between the segment's endpoints (the
/// foot's on the calcn x axis from the heel). The moment about the flexion axis (z, mediolateral)
/// uses the "transverse" radius: in de Leva's (and Zatsiorsky's) table the "sagittal" radius is
/// about the sagittal, anteroposterior axis (it is the larger one for the trunk and the hand, which
/// are wider than deep), so it goes to the axis in the sagittal plane across the segment (x for
/// thigh and shank, y for the foot), and the longitudinal one to the segment's long axis (y for
/// thigh and shank, x for the foot). The foot's whole mass sits in the calcn body; the talus and
/// the toes, welded to it, carry none.
fn de_leva_segments(t: &DeLevaTable, height: f64, mass: f64, pelvis: f64, knee: [f64; 3]) -> ([Inertial; 5], GeometryScale) {
    let length = |s: &DeLevaSegment| s.length_m / t.stature_m * height;
    let (lt, ls, lf) = (length(&t.thigh), length(&t.shank), length(&t.foot));
    let scale = GeometryScale { pelvis, thigh: lt / Vec3(knee).norm(), shank: ls / Vec3(ANKLE_IN_TIBIA).norm(), foot: lf / reference_foot_length() };
    let moment = |s: &DeLevaSegment, l: f64, r: f64| s.mass * mass * (r * l) * (r * l);
    let kc = t.thigh.com * scale.thigh;
    let thigh = (
        t.thigh.mass * mass,
        [knee[0] * kc, knee[1] * kc, 0.0],
        [moment(&t.thigh, lt, t.thigh.r_sagittal), moment(&t.thigh, lt, t.thigh.r_longitudinal), moment(&t.thigh, lt, t.thigh.r_transverse)],
    );
    let shank = (
        t.shank.mass * mass,
        [0.0, -t.shank.com * ls, 0.0],
        [moment(&t.shank, ls, t.shank.r_sagittal), moment(&t.shank, ls, t.shank.r_longitudinal), moment(&t.shank, ls, t.shank.r_transverse)],
    );
    let foot = (
        t.foot.mass * mass,
        [t.foot.com * lf, 0.0, 0.0],
        [moment(&t.foot, lf, t.foot.r_longitudinal), moment(&t.foot, lf, t.foot.r_sagittal), moment(&t.foot, lf, t.foot.r_transverse)],
    );
    let massless = (0.0, [0.0; 3], [0.0; 3]);
    ([thigh, shank, massless, foot, massless], scale)
}

/// Build the model and its layout.
pub fn build(params: &BikeRiderParams, load: CrankLoad) -> Result<(Model, BikeRiderLayout), String> {
    params.validate()?;
    let sl = params.height_m / REF_HEIGHT;
    let sm = params.mass_kg / REF_MASS;
    let sf = sm.powf(2.0 / 3.0);
    let knee_extended = knee_at_extension()?;
    let table: Vec<&MuscleGroup> = MUSCLES.iter().chain(params.adductor_magnus.then_some(&ADDUCTOR_MAGNUS)).collect();
    // The leg bodies' inertial parameters, their geometry factors and the factor of each
    // muscle's fibre and tendon lengths.
    let (segments, geo, fibre_scale): ([Inertial; 5], GeometryScale, Vec<f64>) = match params.de_leva() {
        None => {
            let seg = SEGMENTS.map(|sg| (sg.mass * sm, [sg.com[0] * sl, sg.com[1] * sl, sg.com[2] * sl], sg.inertia.map(|i| i * sm * sl * sl)));
            (seg, GeometryScale { pelvis: sl, thigh: sl, shank: sl, foot: sl }, vec![sl; table.len()])
        }
        Some(t) => {
            let (seg, geo) = de_leva_segments(t, params.height_m, params.mass_kg, sl, knee_extended);
            // Optimal fibre and tendon slack lengths keep their share of the musculotendon length
            // in the standing pose, as OpenSim's scale tool keeps them (in its model's pose).
            let unit = GeometryScale { pelvis: 1.0, thigh: 1.0, shank: 1.0, foot: 1.0 };
            let ratio = table.iter().map(|g| length_standing(g.points, &geo, knee_extended) / length_standing(g.points, &unit, knee_extended)).collect();
            (seg, geo, ratio)
        }
    };
    let scale = |v: [f64; 3], f: f64| [v[0] * f, v[1] * f, v[2] * f];
    // The pelvis (welded to the saddle) keeps the height ratio.
    let scale3 = |v: [f64; 3]| scale(v, geo.pelvis);
    let mirror = |v: [f64; 3], side: usize| if side == 0 { v } else { [v[0], v[1], -v[2]] };
    let err = |e: cadence_model::multibody::TreeError| e.0;

    let mut mb = Multibody::new([0.0, -9.80665, 0.0]);
    let id = Transform::identity();
    // Crank: pin about -z at the bottom bracket (ground origin), so that forward pedalling (top
    // pedal moving forward, +x) increases the crank angle. Angle 0: right pedal at top dead centre.
    let crank_frame = Transform::from_xyz([0.0, 0.0, 0.0], [PI, 0.0, 0.0]);
    let crank_coord = joints::coord("crank_angle", Motion::Rotation, [-2.0 * PI, 6.0 * PI], 0.0);
    let crank_body = mb
        .add_body(
            Body::new("crank", 0.5, [0.0, 0.0, 0.0], [0.001, 0.001, 0.005, 0.0, 0.0, 0.0]),
            joints::pin("crank_pin", GROUND, crank_frame, id, 0),
            vec![crank_coord],
        )
        .map_err(err)?;
    // Pelvis welded to the saddle.
    let tilt = params.pelvis_tilt_deg.to_radians();
    let seat = scale3(SEAT_IN_PELVIS);
    let (c, s) = (tilt.cos(), tilt.sin());
    let seat_rot = [c * seat[0] - s * seat[1], s * seat[0] + c * seat[1], 0.0];
    let saddle = params.saddle()?;
    let pelvis_pos = [-saddle.setback_m - seat_rot[0], saddle.height_m - seat_rot[1], 0.0];
    let pelvis = mb
        .add_body(
            Body::new("pelvis", 11.777 * sm, scale3([-0.0707, 0.0, 0.0]), [0.1028 * sm * sl * sl, 0.0871 * sm * sl * sl, 0.0579 * sm * sl * sl, 0.0, 0.0, 0.0]),
            joints::weld("saddle", GROUND, Transform::from_xyz(pelvis_pos, [0.0, 0.0, tilt]), id),
            vec![],
        )
        .map_err(err)?;

    let spline = |x: &[f64], y: &[f64]| -> Result<Function1, String> {
        let ys: Vec<f64> = y.iter().map(|v| v * geo.thigh).collect();
        Ok(Function1::Spline(CubicSpline::natural(x, &ys)?))
    };
    let knee_tx = spline(&KNEE_TX.0, &KNEE_TX.1)?;
    let knee_ty = spline(&KNEE_TY.0, &KNEE_TY.1)?;

    let mut leg_coordinates = [[0; 3]; 2];
    let mut calcn = [0; 2];
    let mut tibia_of = [0; 2];
    let mut body_of = vec![vec![]; 2];
    for (side, suffix) in ["r", "l"].iter().enumerate() {
        let seg_body = |i: usize| {
            let (mass, com, inertia) = segments[i];
            Body::new(&format!("{}_{suffix}", SEGMENTS[i].name), mass, mirror(com, side), [inertia[0], inertia[1], inertia[2], 0.0, 0.0, 0.0])
        };
        let q0 = mb.nq();
        let hip = mb
            .add_body(
                seg_body(0),
                joints::pin(&format!("hip_{suffix}"), pelvis, Transform::from_xyz(mirror(scale3(HIP_IN_PELVIS), side), [0.0; 3]), id, q0),
                vec![joints::coord(&format!("hip_flexion_{suffix}"), Motion::Rotation, [-0.5, 2.2], 0.8)],
            )
            .map_err(err)?;
        // Knee: tibia translates along the femur frame's x and y as functions of the knee angle,
        // then rotates about z (OpenSim CustomJoint order: translations in the parent frame).
        let kq = mb.nq();
        let knee = Joint {
            name: format!("knee_{suffix}"),
            kind: JointKind::Custom,
            parent: hip,
            child: 0,
            parent_offset: id,
            child_offset: id,
            child_in_frame: id,
            axes: vec![
                JointAxis { motion: Motion::Translation, axis: [1.0, 0.0, 0.0], coordinate: Some(kq), function: knee_tx.clone() },
                JointAxis { motion: Motion::Translation, axis: [0.0, 1.0, 0.0], coordinate: Some(kq), function: knee_ty.clone() },
                JointAxis { motion: Motion::Rotation, axis: [0.0, 0.0, 1.0], coordinate: Some(kq), function: Function1::identity() },
            ],
        };
        let tibia = mb
            .add_body(seg_body(1), knee, vec![joints::coord(&format!("knee_angle_{suffix}"), Motion::Rotation, [-2.4, 0.1], -1.0)])
            .map_err(err)?;
        let aq = mb.nq();
        let talus = mb
            .add_body(
                seg_body(2),
                joints::pin(&format!("ankle_{suffix}"), tibia, Transform::from_xyz(scale(ANKLE_IN_TIBIA, geo.shank), [0.0; 3]), id, aq),
                vec![joints::coord(&format!("ankle_angle_{suffix}"), Motion::Rotation, [-1.0, 0.8], 0.0)],
            )
            .map_err(err)?;
        let cal = mb
            .add_body(seg_body(3), joints::weld(&format!("subtalar_{suffix}"), talus, Transform::from_xyz(mirror(scale(CALCN_IN_TALUS, geo.foot), side), [0.0; 3]), id), vec![])
            .map_err(err)?;
        mb.add_body(seg_body(4), joints::weld(&format!("mtp_{suffix}"), cal, Transform::from_xyz(mirror(scale(TOES_IN_CALCN, geo.foot), side), [0.0; 3]), id), vec![])
            .map_err(err)?;
        leg_coordinates[side] = [q0, kq, aq];
        calcn[side] = cal;
        tibia_of[side] = tibia;
        body_of[side] = vec![("pelvis", pelvis), ("femur", hip), ("tibia", tibia), ("calcn", cal)];
    }

    let mut muscles = vec![];
    for (side, suffix) in ["r", "l"].iter().enumerate() {
        for (g, fl) in table.iter().zip(&fibre_scale) {
            let points = g
                .points
                .iter()
                .map(|(seg, loc)| {
                    let body = body_of[side].iter().find(|(n, _)| n == seg).map(|(_, b)| *b).expect("segment table names a known body");
                    PathPoint::fixed(body, mirror(scale(*loc, geo.of(seg)), side))
                })
                .collect();
            let name = format!("{}_{suffix}", g.name);
            let mut m = DeGrooteFregly2016::new(&name, g.f_max * sf, g.l_opt * fl, g.l_slack * fl, g.pennation);
            m.ignore_tendon_compliance = !params.compliant_tendons;
            muscles.push(Muscle {
                name,
                path: GeometryPath::new(points),
                model: MuscleModel::DeGrooteFregly2016(m),
                activation: ActivationDynamics::DeGroote2016 {
                    tau_act: params.activation_time_constant_s,
                    tau_deact: params.deactivation_time_constant_s,
                    smoothing: cadence_model::activation::DEFAULT_TANH_SMOOTHING,
                },
            });
        }
    }

    let cleat = scale(CLEAT_IN_CALCN, geo.foot);
    let l = params.crank_length_m;
    // Crank frame y is ground -y at angle 0, so the right spindle at top dead centre is -y.
    let spindle = [[0.0, -l, 0.0], [0.0, l, 0.0]];
    let mut constraints = vec![];
    let mut forces = vec![];
    if params.pedal == PedalConnection::Spring {
        // Stiff zero-length springs between cleat and spindle, as in Park et al. 2022.
        for side in 0..2 {
            forces.push(cadence_model::force::ForceElement::PointToPointSpring(cadence_model::force::PointToPointSpring {
                name: format!("pedal_spring_{}", ["r", "l"][side]),
                body1: calcn[side],
                point1: cleat,
                body2: crank_body,
                point2: spindle[side],
                stiffness: params.pedal_spring_stiffness,
                rest_length: 0.0,
            }));
        }
    }
    if params.pedal == PedalConnection::Constraint {
        for side in 0..2 {
            constraints.push(PointConstraint {
                name: format!("pedal_{}", ["r", "l"][side]),
                body_a: calcn[side],
                point_a: cleat,
                body_b: crank_body,
                point_b: spindle[side],
                directions: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            });
        }
    }
    let model = Model {
        name: "bicycle-rider".into(),
        multibody: mb,
        muscles,
        constraints,
        crank: Some(Crank { coordinate: 0, load }),
        forces,
        coordinate_couplers: vec![],
        welds: vec![], points_on_lines: vec![],
        metabolics: vec![], prescribed_controls: vec![],
    };
    model.validate()?;
    let layout = BikeRiderLayout {
        crank_coordinate: 0,
        leg_coordinates,
        calcn,
        crank_body,
        cleat_in_calcn: cleat,
        spindle_in_crank: spindle,
        pedal_spring_stiffness: (params.pedal == PedalConnection::Spring).then_some(params.pedal_spring_stiffness),
        body_mass_kg: params.mass_kg,
        tibia: tibia_of,
        tibial_tuberosity_in_tibia: [0, 1].map(|side| mirror(scale(TIBIAL_TUBEROSITY, geo.shank), side)),
        saddle,
    };
    Ok((model, layout))
}
