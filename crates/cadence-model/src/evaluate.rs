//! What a model computes at one state: per muscle its path and forces, per coordinate the
//! generalised force inverse dynamics needs and the one each force element applies, per body the
//! position of its origin. Behind `cadence eval` (`cadence_osim::eval`), for comparing a model
//! with OpenSim by hand or in a test.

use crate::model::{Model, Muscle};
use crate::muscle::MuscleOutput;

/// One muscle at the evaluated state.
#[derive(Clone, Debug)]
pub struct MuscleEvaluation {
    pub name: String,
    /// Muscle-tendon (path) length (m).
    pub length: f64,
    /// Path lengthening speed (m/s).
    pub lengthening_speed: f64,
    /// `(coordinate, -dL/dq)` for every coordinate the path spans
    /// ([`crate::path::GeometryPath::coordinates_spanned`]), in coordinate order (m, or 1 for a
    /// translational coordinate).
    pub moment_arms: Vec<(usize, f64)>,
    /// The muscle state at the evaluation's activation (see [`Muscle::equilibrium`]).
    pub output: MuscleOutput<f64>,
}

/// The generalised forces one force element applies (muscles included), per coordinate.
#[derive(Clone, Debug)]
pub struct ForceContribution {
    pub name: String,
    pub generalized: Vec<f64>,
}

/// Everything [`Model::evaluate`] computes.
#[derive(Clone, Debug)]
pub struct Evaluation {
    pub time: f64,
    pub activation: f64,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub qdd: Vec<f64>,
    pub muscles: Vec<MuscleEvaluation>,
    /// `M(q) qdd + C(q, qd) - G(q)`: the generalised forces that produce `qdd` under gravity
    /// alone (no muscle or other force element), per coordinate.
    pub inverse_dynamics: Vec<f64>,
    /// One entry per muscle (tendon force along the path, `-F_t dL/dq`), then one per other
    /// force element (actuators at control 0, so 0), then the crank load if the model has one.
    pub forces: Vec<ForceContribution>,
    /// Origin of every body frame in ground (ground first), parallel to `multibody.bodies`.
    pub body_positions: Vec<[f64; 3]>,
}

impl Muscle {
    /// The muscle at activation `a`, muscle-tendon length `l_mt` and lengthening speed `v_mt`,
    /// with the tendon at equilibrium: a rigid tendon gives [`Muscle::rigid`]; a compliant
    /// Millard2012 or Thelen2003 tendon the static equilibrium fibre length (fibre and tendon at
    /// rest, `equilibrium_fiber_length`) and the state there; a compliant DeGroote-Fregly tendon
    /// the normalised tendon force at which the tendon does not stretch
    /// (`equilibrium_normalized_tendon_force`). At zero speed all three are OpenSim's
    /// `equilibrateMuscles`.
    pub fn equilibrium(&self, a: f64, l_mt: f64, v_mt: f64) -> Result<MuscleOutput<f64>, String> {
        use crate::model::MuscleModel;
        if !self.compliant() {
            return Ok(self.rigid(a, l_mt, v_mt));
        }
        match &self.model {
            MuscleModel::DeGrooteFregly2016(m) => {
                let f_t = m.equilibrium_normalized_tendon_force(a, l_mt, v_mt)?;
                Ok(self.compliant_implicit(a, l_mt, v_mt, f_t, 0.0))
            }
            MuscleModel::Millard2012(m) => {
                let l_m = m.equilibrium_fiber_length(a, l_mt)?;
                Ok(self.fiber_length_explicit(a, l_mt, v_mt, l_m))
            }
            MuscleModel::Thelen2003(m) => {
                let l_m = m.equilibrium_fiber_length(a, l_mt)?;
                Ok(self.fiber_length_explicit(a, l_mt, v_mt, l_m))
            }
            MuscleModel::Schutte1993(m) => {
                let l_m = m.equilibrium_fiber_length(a, l_mt)?;
                Ok(self.fiber_length_explicit(a, l_mt, v_mt, l_m))
            }
        }
    }
}

impl Model {
    /// Evaluate the model at time `t`, coordinates `q`, speeds `qd` and accelerations `qdd`
    /// (model order), every muscle at activation `activation`. Constraints are not enforced:
    /// the state is used as given. Errors name the muscle whose equilibrium has no solution, or
    /// the vector of the wrong length.
    pub fn evaluate(&self, t: f64, q: &[f64], qd: &[f64], qdd: &[f64], activation: f64) -> Result<Evaluation, String> {
        let mb = &self.multibody;
        let n = mb.nq();
        for (what, v) in [("coordinate values", q), ("speeds", qd), ("accelerations", qdd)] {
            if v.len() != n {
                return Err(format!("{} {what} given, the model has {n} coordinates", v.len()));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(format!("{what}: '{}' is {}", mb.coordinates[i].name, v[i]));
            }
        }
        if !activation.is_finite() {
            return Err(format!("activation {activation} is not finite"));
        }
        let kin = mb.kinematics(q, qd, qdd);
        let mut muscles = vec![];
        let mut forces = vec![];
        for m in &self.muscles {
            let l_mt = m.path.length(mb, &kin, q);
            let grad = m.path.length_gradient(mb, &kin, q);
            let v_mt: f64 = grad.iter().zip(qd).map(|(g, v)| g * v).sum();
            let output = m.equilibrium(activation, l_mt, v_mt).map_err(|e| format!("muscle '{}': {e}", m.name))?;
            let mut spanned = m.path.coordinates_spanned(mb);
            spanned.sort_unstable();
            spanned.dedup();
            let moment_arms = spanned.iter().map(|&c| (c, -grad[c])).collect();
            forces.push(ForceContribution { name: m.name.clone(), generalized: grad.iter().map(|g| -output.tendon_force * g).collect() });
            muscles.push(MuscleEvaluation { name: m.name.clone(), length: l_mt, lengthening_speed: v_mt, moment_arms, output });
        }
        for f in &self.forces {
            let applied = f.apply(mb, &kin, q, qd, t, 0.0);
            let mut tau = vec![0.0; n];
            applied.add_generalized(mb, &kin, &mut tau);
            forces.push(ForceContribution { name: f.name().to_string(), generalized: tau });
        }
        if let Some((c, load)) = self.coordinate_load(t, q, qd, Some(qdd)) {
            let mut tau = vec![0.0; n];
            tau[c] = load;
            forces.push(ForceContribution { name: "crank".into(), generalized: tau });
        }
        let inverse_dynamics = mb.inverse_dynamics_with(&kin, &[], true);
        let body_positions = kin.pose.iter().map(|p| p.pos.0).collect();
        Ok(Evaluation { time: t, activation, q: q.to_vec(), qd: qd.to_vec(), qdd: qdd.to_vec(), muscles, inverse_dynamics, forces, body_positions })
    }
}
