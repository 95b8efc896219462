//! The average-power goal: the power the pedals deliver to the crank, averaged over the motion
//! with the scheme's quadrature, held within `[lower, upper]`. Works on any model whose feet
//! reach the crank through point constraints (multipliers) or point-to-point springs.

use crate::formulation::VariableLayout;
use cadence_model::ad::VectorFn;
use cadence_model::force::ForceElement;
use cadence_model::model::Model;
use cadence_model::spatial::Vec3;
use cadence_model::Real;
use cadence_ocp::{AverageConstraint, Problem, Term, VarRef};
use std::sync::Arc;

/// Power delivered to the crank by the pedal springs and constraint forces:
/// `omega * ([J^T lambda]_crank - [spring generalised force]_crank)`.
/// Inputs: q of `coords`, the crank speed, then every constraint multiplier.
pub struct CrankPowerBlock {
    pub model: Arc<Model>,
    pub coords: Vec<usize>,
    pub crank: usize,
    /// Newtons per unit of a multiplier variable.
    pub lambda_scale: f64,
}

impl CrankPowerBlock {
    /// The block over every coordinate, with its inputs in `vars`' layout.
    pub fn new(model: &Arc<Model>, vars: &VariableLayout, crank: usize) -> (CrankPowerBlock, Vec<VarRef>) {
        let coords: Vec<usize> = (0..model.multibody.nq()).collect();
        let mut inputs: Vec<VarRef> = coords.iter().map(|&c| VarRef::State(vars.q[c])).collect();
        inputs.push(VarRef::State(vars.qd[crank]));
        inputs.extend(vars.lambda.iter().flatten().map(|&l| VarRef::Control(l)));
        (CrankPowerBlock { model: model.clone(), coords, crank, lambda_scale: vars.lambda_scale }, inputs)
    }
}

impl VectorFn for CrankPowerBlock {
    fn n_in(&self) -> usize {
        self.coords.len() + 1 + self.model.constraints.iter().map(|c| c.len()).sum::<usize>()
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let mb = &self.model.multibody;
        let nq = mb.nq();
        let mut q = vec![T::zero(); nq];
        for (j, &c) in self.coords.iter().enumerate() {
            q[c] = x[j];
        }
        let omega = x[self.coords.len()];
        let zero = vec![T::zero(); nq];
        let kin = mb.kinematics(&q, &zero, &zero);
        let mut k = self.coords.len() + 1;
        // Pedal springs: their generalised force on the crank (N m).
        let mut spring_torque = T::zero();
        for f in &self.model.forces {
            if let ForceElement::PointToPointSpring(sp) = f {
                let loads = sp.apply(mb, &kin).loads;
                spring_torque -= mb.inverse_dynamics_with(&kin, &loads, false)[self.crank];
            }
        }
        // Constraint forces, in units of the multiplier variables.
        let mut torque = T::zero();
        for c in &self.model.constraints {
            let ja = mb.point_jacobian(&kin, c.body_a, &Vec3::cst(c.point_a));
            let jb = mb.point_jacobian(&kin, c.body_b, &Vec3::cst(c.point_b));
            let col = ja[self.crank] - jb[self.crank];
            for dir in &c.directions {
                torque += Vec3::cst(*dir).dot(&col) * x[k];
                k += 1;
            }
        }
        // (The spring torque used to be scaled by lambda_scale as well, which overstated the
        // power of spring pedals 100-fold.)
        out[0] = torque * omega * self.lambda_scale + spring_torque * omega;
    }
}

/// Constrain the average crank power to `[target - tolerance, target + tolerance]` (W).
pub fn add_average_power(problem: &mut Problem, model: &Arc<Model>, vars: &VariableLayout, crank: usize, target: f64, tolerance: f64) {
    let (block, inputs) = CrankPowerBlock::new(model, vars, crank);
    problem.averages.push(AverageConstraint { term: Term::new("crank power", Arc::new(block), inputs), lower: target - tolerance, upper: target + tolerance });
}
