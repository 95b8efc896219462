//! Forward dynamics of the whole model: the explicit formulation's `qddot`.

use crate::actuator::TaskActuator;
use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::Real;
use std::sync::Arc;

/// Explicit dynamics: `qddot = FD(q, qdot, applied forces)`, with constraint multipliers
/// eliminated inside when the model has constraints. Inputs: all q, all qdot, one control per
/// actuator, then one generalised force per coordinate of `force_coords` (the muscles' share,
/// computed by separate blocks); outputs: all qddot. The model's passive force elements (springs,
/// prescribed forces, limit forces, contact) and the coordinate load's torque (`Model::coordinate_load`) act inside. One
/// block per point couples every coordinate, which is what an explicit formulation is.
pub struct ForwardDynamicsBlock {
    pub model: Arc<Model>,
    pub actuators: Vec<TaskActuator>,
    pub force_coords: Vec<usize>,
}

impl VectorFn for ForwardDynamicsBlock {
    fn n_in(&self) -> usize {
        2 * self.model.multibody.nq() + self.actuators.len() + self.force_coords.len()
    }
    fn n_out(&self) -> usize {
        self.model.multibody.nq()
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let mb = &self.model.multibody;
        let n = mb.nq();
        let (q, qd) = (&x[..n], &x[n..2 * n]);
        let mut tau = vec![T::zero(); n];
        for (i, a) in self.actuators.iter().enumerate() {
            tau[a.coordinate] += x[2 * n + i] * a.optimal_force;
        }
        let k0 = 2 * n + self.actuators.len();
        for (i, &c) in self.force_coords.iter().enumerate() {
            tau[c] += x[k0 + i];
        }
        let t = T::cst(p[0]);
        let mut loads = vec![];
        if !self.model.forces.is_empty() {
            let kin = mb.kinematics(q, qd, &vec![T::zero(); n]);
            for f in self.model.forces.iter().filter(|f| !f.is_actuator()) {
                let applied = f.apply(mb, &kin, q, qd, t, T::zero());
                for (c, g) in &applied.generalized {
                    tau[*c] += *g;
                }
                loads.extend(applied.loads);
            }
        }
        // Explicit form: the load's inertia is not part of the tree, so only its torque enters
        // (`tau += -torque` is `tau -= torque` to the bit).
        if let Some((c, f)) = self.model.coordinate_load(t, q, qd, None) {
            tau[c] += f;
        }
        let qdd = if self.model.constraints.is_empty() {
            mb.forward_dynamics(q, qd, &tau, &loads)
        } else {
            mb.forward_dynamics_constrained(q, qd, &tau, &loads, &self.model.constraints, &[]).0
        };
        out.copy_from_slice(&qdd);
    }
}
