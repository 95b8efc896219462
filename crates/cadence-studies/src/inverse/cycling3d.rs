//! Synthetic 3-D cycling for an OpenSim lower-body model (issue 14's cycling case): the pelvis
//! held on a saddle, the feet on the pedals of a crank turning at a constant cadence, the hip,
//! knee and ankle angles from an inverse kinematics of each foot to its pedal, and pedal loads
//! and a foot pitch given as functions of the crank angle (the caller's: measured mean profiles,
//! for example). These kinematics are made up, not measured: they give an inverse problem of the
//! right shape (the tibiofemoral penalty acting on a pedalling motion), not a particular rider's.
//!
//! Geometry: the bottom bracket in the sagittal plane, `bb_forward_of_hip_m` ahead of the right
//! hip centre, and as high as makes the right knee flex `knee_flexion_at_bottom_deg` at the
//! bottom of the stroke (the bike-fit rule of [`crate::bike_fit`]); each foot's pedal point is
//! the ball of the foot (the mtp joint centre), at the foot's lateral position when standing;
//! the foot's pitch (the calcn frame's x axis from ground x, toes up positive) is the caller's
//! function of the crank angle. Each leg's inverse
//! kinematics is damped least squares (Gauss-Newton) on the ball-of-foot position and the foot
//! pitch, with small weights on hip adduction and rotation.

use cadence_model::ad::{self, VectorFn};
use cadence_model::model::Model;
use cadence_model::spatial::Vec3;
use cadence_model::Real;
use cadence_osim::Table;
use std::f64::consts::PI;

/// What to generate.
#[derive(Clone, Debug)]
pub struct CyclingSpec {
    pub cadence_rpm: f64,
    pub crank_length_m: f64,
    pub knee_flexion_at_bottom_deg: f64,
    pub bb_forward_of_hip_m: f64,
    /// Pelvis tilt (rad, the model's sign) and the lumbar extension that keeps the trunk upright.
    pub pelvis_tilt_rad: f64,
    /// Samples per second of the tables.
    pub rate_hz: f64,
    /// Time covered: `[-margin, revolution + margin]` (s), so splines are good over the revolution.
    pub margin_s: f64,
}

impl Default for CyclingSpec {
    fn default() -> Self {
        CyclingSpec { cadence_rpm: 90.0, crank_length_m: 0.170, knee_flexion_at_bottom_deg: 30.0, bb_forward_of_hip_m: 0.25, pelvis_tilt_rad: -0.35, rate_hz: 300.0, margin_s: 0.1 }
    }
}

/// One leg's coordinates and the bodies the pose is read on.
struct Leg {
    coords: [usize; 5],
    calcn: usize,
    /// Ball of the foot in the calcn frame.
    ball: [f64; 3],
}

/// One leg's residual: ball of the foot minus the pedal point (3), foot pitch minus its target,
/// and the hip's adduction and rotation, weighted.
struct LegIk<'a> {
    model: &'a Model,
    base: &'a [f64],
    leg: &'a Leg,
    target: [f64; 3],
    pitch: f64,
}

/// Weight of hip adduction and rotation against metres of position error.
const HIP_REGULARISATION: f64 = 0.05;

impl VectorFn for LegIk<'_> {
    fn n_in(&self) -> usize {
        5
    }
    fn n_out(&self) -> usize {
        6
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let mb = &self.model.multibody;
        let mut q: Vec<T> = self.base.iter().map(|&v| T::cst(v)).collect();
        for (k, &c) in self.leg.coords.iter().enumerate() {
            q[c] = x[k];
        }
        for kc in &self.model.coordinate_couplers {
            q[kc.dependent] = kc.dependent_value(&q);
        }
        let zero = vec![T::zero(); q.len()];
        let kin = mb.kinematics(&q, &zero, &zero);
        let p = mb.point_position(&kin, self.leg.calcn, &Vec3::cst(self.leg.ball));
        for k in 0..3 {
            out[k] = p.0[k] - self.target[k];
        }
        let rot = kin.pose[self.leg.calcn].rot;
        out[3] = (rot.0[1][0].atan2(rot.0[0][0]) - self.pitch) * 0.1;
        out[4] = x[1] * HIP_REGULARISATION;
        out[5] = x[2] * HIP_REGULARISATION;
    }
}

fn solve_leg(model: &Model, base: &[f64], leg: &Leg, target: [f64; 3], pitch: f64, start: [f64; 5]) -> Result<[f64; 5], String> {
    let f = LegIk { model, base, leg, target, pitch };
    let mut x = start;
    for _ in 0..50 {
        let mut r = [0.0; 6];
        ad::values(&f, &x, &[], &mut r);
        let mut jac = [0.0; 30];
        ad::jacobian(&f, &x, &[], &mut jac);
        // (J^T J + mu I) dx = -J^T r
        let mut a = vec![vec![0.0; 5]; 5];
        let mut b = vec![0.0; 5];
        for i in 0..5 {
            for j in 0..5 {
                a[i][j] = (0..6).map(|k| jac[k * 5 + i] * jac[k * 5 + j]).sum::<f64>() + if i == j { 1e-9 } else { 0.0 };
            }
            b[i] = -(0..6).map(|k| jac[k * 5 + i] * r[k]).sum::<f64>();
        }
        cadence_model::multibody::solve_dense(&mut a, &mut b);
        for i in 0..5 {
            x[i] += b[i];
        }
        if b.iter().map(|v| v.abs()).fold(0.0, f64::max) < 1e-12 {
            let mut r = [0.0; 6];
            ad::values(&f, &x, &[], &mut r);
            let miss = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            if miss > 1e-3 {
                return Err(format!("the foot cannot reach its pedal: {:.1} mm short", miss * 1e3));
            }
            return Ok(x);
        }
    }
    Err("the leg's inverse kinematics did not converge".into())
}

/// Coordinates over time, and pedal loads as an ExternalLoads data table (columns
/// `pedal_<s>_v{x,y,z}`, `pedal_<s>_p{x,y,z}` in ground) with its `.xml`, from the pedal forces
/// `pedal_force(phase) -> (anterior, upward)` (the foot's force on the pedal, N; the pedal's on
/// the foot is its opposite) and the foot pitch `foot_pitch(phase)` (rad), both as functions of
/// a pedal's own crank angle (0 at the top, increasing forward); the left pedal is half a turn on.
pub fn generate(model: &Model, spec: &CyclingSpec, pedal_force: impl Fn(f64) -> [f64; 2], foot_pitch: impl Fn(f64) -> f64) -> Result<(Table, Table, String), String> {
    let mb = &model.multibody;
    let c = |name: &str| mb.coordinate_index(name).ok_or_else(|| format!("the model has no coordinate '{name}'"));
    let body = |name: &str| mb.body_index(name).ok_or_else(|| format!("the model has no body '{name}'"));
    let joint = |name: &str| mb.joints.iter().position(|j| j.name == name).ok_or_else(|| format!("the model has no joint '{name}'"));
    let mut legs = vec![];
    for s in ["r", "l"] {
        let coords = [c(&format!("hip_flexion_{s}"))?, c(&format!("hip_adduction_{s}"))?, c(&format!("hip_rotation_{s}"))?, c(&format!("knee_angle_{s}"))?, c(&format!("ankle_angle_{s}"))?];
        let mtp = joint(&format!("mtp_{s}"))?;
        legs.push(Leg { coords, calcn: body(&format!("calcn_{s}"))?, ball: mb.joints[mtp].parent_offset.pos.0 });
    }
    // The pose every sample shares: pelvis on the saddle (at the origin, tilted), trunk upright.
    let mut base: Vec<f64> = mb.coordinates.iter().map(|c| c.default_value).collect();
    base[c("pelvis_tilt")?] = spec.pelvis_tilt_rad;
    base[c("lumbar_extension")?] = -spec.pelvis_tilt_rad;
    for n in ["pelvis_tx", "pelvis_ty", "pelvis_tz"] {
        base[c(n)?] = 0.0;
    }
    let zero = vec![0.0; base.len()];
    let kin0 = mb.kinematics(&base, &zero, &zero);
    let hip_r = mb.joints[joint("hip_r")?].child;
    let hip = kin0.pose[hip_r].pos.0;
    // Each foot's lateral position: where it is with the legs straight.
    let lateral: Vec<f64> = legs.iter().map(|l| mb.point_position(&kin0, l.calcn, &Vec3::cst(l.ball)).0[2]).collect();
    let omega = spec.cadence_rpm / 60.0 * 2.0 * PI;
    let pedal = |bb: [f64; 2], side: usize, phase: f64| -> [f64; 3] {
        // phase 0: this pedal at the top; the crank turns forward (clockwise seen from the right).
        let a = phase + side as f64 * PI;
        [bb[0] + spec.crank_length_m * a.sin(), bb[1] + spec.crank_length_m * a.cos(), lateral[side]]
    };
    // Bottom bracket height: bisection on the right knee's flexion at the bottom.
    let bb_x = hip[0] + spec.bb_forward_of_hip_m;
    let knee_at_bottom = |bb_y: f64| -> Result<f64, String> {
        let x = solve_leg(model, &base, &legs[0], pedal([bb_x, bb_y], 0, PI), foot_pitch(PI), [0.6, 0.0, 0.0, 0.5, 0.0])?;
        Ok(x[3].to_degrees())
    };
    let (mut lo, mut hi) = (hip[1] - 1.2, hip[1] - 0.3);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        // Lower bracket (smaller y): a straighter knee; flexion decreases as the bracket drops.
        match knee_at_bottom(mid) {
            Ok(k) if k.abs() > spec.knee_flexion_at_bottom_deg => hi = mid,
            Ok(_) => lo = mid,
            Err(_) => lo = mid,
        }
    }
    let bb = [bb_x, 0.5 * (lo + hi)];
    let period = 60.0 / spec.cadence_rpm;
    let n = ((period + 2.0 * spec.margin_s) * spec.rate_hz).ceil() as usize + 1;
    let names: Vec<String> = mb.coordinates.iter().map(|c| c.name.clone()).collect();
    let mut coords = Table::new("synthetic 3-D cycling coordinates", names);
    let mut labels = vec![];
    for s in ["r", "l"] {
        for what in ["v", "p"] {
            labels.extend(["x", "y", "z"].iter().map(|a| format!("pedal_{s}_{what}{a}")));
        }
    }
    let mut loads = Table::new("synthetic pedal loads", labels);
    let mut start = [[0.6, 0.0, 0.0, 0.8, 0.0], [0.6, 0.0, 0.0, 0.8, 0.0]];
    for i in 0..n {
        let t = -spec.margin_s + i as f64 / spec.rate_hz;
        let phase = omega * t;
        let mut q = base.clone();
        let mut load_row = vec![];
        for (side, leg) in legs.iter().enumerate() {
            let ph = phase + side as f64 * PI;
            let ph = ph.rem_euclid(2.0 * PI);
            let x = solve_leg(model, &base, leg, pedal(bb, side, phase), foot_pitch(ph), start[side]).map_err(|e| format!("t = {t:.3} s, {} leg: {e}", ["right", "left"][side]))?;
            start[side] = x;
            for (k, &ci) in leg.coords.iter().enumerate() {
                q[ci] = x[k];
            }
            let f = pedal_force(ph);
            let p = pedal(bb, side, phase);
            load_row.extend([-f[0], -f[1], 0.0, p[0], p[1], p[2]]);
        }
        for kc in &model.coordinate_couplers {
            q[kc.dependent] = kc.dependent_value(&q);
        }
        coords.push_row(t, &q)?;
        loads.push_row(t, &load_row)?;
    }
    let xml = "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<OpenSimDocument Version=\"40000\">\n\t<ExternalLoads name=\"pedal_loads\">\n\t\t<objects>\n".to_string()
        + &["r", "l"]
            .iter()
            .map(|s| {
                format!(
                    "\t\t\t<ExternalForce name=\"pedal_{s}\">\n\t\t\t\t<applied_to_body>calcn_{s}</applied_to_body>\n\t\t\t\t<force_expressed_in_body>ground</force_expressed_in_body>\n\t\t\t\t<point_expressed_in_body>ground</point_expressed_in_body>\n\t\t\t\t<force_identifier>pedal_{s}_v</force_identifier>\n\t\t\t\t<point_identifier>pedal_{s}_p</point_identifier>\n\t\t\t</ExternalForce>\n"
                )
            })
            .collect::<String>()
        + "\t\t</objects>\n\t\t<datafile>pedal_loads.mot</datafile>\n\t</ExternalLoads>\n</OpenSimDocument>\n";
    Ok((coords, loads, xml))
}

/// Mean pedal forces over the crank angle, from Park et al. 2022's measured means
/// (`../shared/data/park2020/tracking_data.csv`: one leg, 0..360 deg; the foot's force on the
/// pedal, anterior and upward positive), as `phase (rad) -> [anterior, upward]` (N).
pub fn park_pedal_forces(csv: &std::path::Path) -> Result<impl Fn(f64) -> [f64; 2], String> {
    let text = std::fs::read_to_string(csv).map_err(|e| format!("{}: {e}", csv.display()))?;
    let mut rows: Vec<[f64; 2]> = vec![];
    for (ln, line) in text.lines().enumerate().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|e| format!("{}:{}: {e}", csv.display(), ln + 1))?;
        if v.len() < 6 {
            return Err(format!("{}:{}: expected 7 columns (crank angle, pedal angle mean/SD, AP force mean/SD, vertical force mean/SD)", csv.display(), ln + 1));
        }
        rows.push([v[3], v[5]]);
    }
    if rows.len() != 361 {
        return Err(format!("{}: expected 361 rows (0..360 deg), found {}", csv.display(), rows.len()));
    }
    Ok(move |phase: f64| {
        let deg = phase.to_degrees().rem_euclid(360.0);
        let i = (deg.floor() as usize).min(359);
        let w = deg - i as f64;
        [rows[i][0] * (1.0 - w) + rows[i + 1][0] * w, rows[i][1] * (1.0 - w) + rows[i + 1][1] * w]
    })
}

/// Write the generated kinematics and pedal loads into `dir` (`coordinates.sto`,
/// `pedal_loads.mot`, `pedal_loads.xml`): Park 2022's mean pedal forces, the built-in rider's
/// foot-angle law ([`crate::rider_pose::guess_foot_angle`]).
pub fn write_park_cycling(model: &Model, spec: &CyclingSpec, park_csv: &std::path::Path, dir: &std::path::Path) -> Result<(), String> {
    let force = park_pedal_forces(park_csv)?;
    let (coords, loads, xml) = generate(model, spec, force, |phase| crate::rider_pose::guess_foot_angle(phase, 0.0))?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    cadence_osim::write_storage(&coords, dir.join("coordinates.sto")).map_err(|e| e.to_string())?;
    cadence_osim::write_storage(&loads, dir.join("pedal_loads.mot")).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("pedal_loads.xml"), xml).map_err(|e| format!("{}: {e}", dir.display()))
}
