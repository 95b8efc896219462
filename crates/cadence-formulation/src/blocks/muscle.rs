//! Muscle blocks: a muscle's generalised force `F_T dL/dq` on the coordinates it spans, and a
//! compliant muscle's state equation; and the term that reads a muscle's tendon state.

use crate::layout::VariableLayout;
use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::multibody::Multibody;
use cadence_model::workspace::{scatter_into, with_workspace, zeros_into, Workspace};
use cadence_model::Real;
use cadence_ocp::{Dynamics, Problem, Term, VarRef};
use std::sync::Arc;

/// What a muscle block reads besides the coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TendonState {
    /// Rigid tendon: inputs `q, qdot, a` of the spanned coordinates.
    Rigid,
    /// Compliant tendon: the tension is `f_t F_max`; inputs `q, f_t`.
    Compliant,
    /// Compliant tendon with the fibre length as the state (OpenSim's Millard and Thelen
    /// muscles): the tension follows from the tendon length `l_MT - l_M cos(alpha)`; inputs
    /// `q, l_M`.
    FiberLength,
}

/// `F dL/dq` for each spanned coordinate (the muscle's share of the residual, which has the
/// applied generalised force `-F dL/dq` moved to the left-hand side).
pub struct MuscleMomentBlock {
    pub model: Arc<Model>,
    /// Bodies this block needs (see `Multibody::kinematics_masked`).
    pub mask: Vec<bool>,
    pub muscle: usize,
    pub coords: Vec<usize>,
    pub tendon: TendonState,
}

impl VectorFn for MuscleMomentBlock {
    fn n_in(&self) -> usize {
        match self.tendon {
            TendonState::Rigid => 2 * self.coords.len() + 1,
            TendonState::Compliant | TendonState::FiberLength => self.coords.len() + 1,
        }
    }
    fn n_out(&self) -> usize {
        self.coords.len()
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let m = &self.model.muscles[self.muscle];
        let nq = mb.nq();
        with_workspace(|ws: &mut Workspace<T>| {
            scatter_into(&mut ws.q, nq, &self.coords, &x[..n]);
            zeros_into(&mut ws.zero, nq);
            // Speeds matter only for the rigid tendon's force-velocity relation.
            let speeds = match self.tendon {
                TendonState::Rigid => n..2 * n,
                TendonState::Compliant | TendonState::FiberLength => 0..0,
            };
            scatter_into(&mut ws.qd, nq, &self.coords, &x[speeds]);
            mb.kinematics_masked_into(&ws.q, &ws.qd, &ws.zero, Some(&self.mask), &mut ws.kin);
            let path = m.path.at(mb, &ws.kin, &ws.q);
            let f = match self.tendon {
                TendonState::Rigid => m.rigid(x[2 * n], path.length(), path.lengthening_speed(&ws.qd)).tendon_force,
                TendonState::Compliant => x[n] * m.max_isometric_force(),
                // The tension depends on the lengths only; activation and speed are placeholders.
                TendonState::FiberLength => m.fiber_length_explicit(T::cst(1.0), path.length(), T::zero(), x[n]).tendon_force,
            };
            let grad = path.length_gradient();
            for (j, &c) in self.coords.iter().enumerate() {
                out[j] = f * grad[c];
            }
        });
    }
}

/// What a compliant muscle's state block computes from `q, qdot` of the spanned coordinates
/// and its activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompliantMuscleOutput {
    /// Tendon-force state (implicit, De Groote 2016): further inputs `f_t, df_t`; output the
    /// fibre-tendon force equilibrium residual.
    EquilibriumResidual,
    /// Fibre-length state (OpenSim's Millard / Thelen `fiber_length`): further input `l_M`;
    /// output the fibre velocity `dl_M/dt` from the force equilibrium.
    FiberVelocity,
}

/// One compliant muscle's state equation; inputs `q, qdot` (spanned), `a`, then the state
/// inputs of `output`.
pub struct CompliantMuscleBlock {
    pub model: Arc<Model>,
    /// Bodies this block needs (see `Multibody::kinematics_masked`).
    pub mask: Vec<bool>,
    pub muscle: usize,
    pub coords: Vec<usize>,
    pub output: CompliantMuscleOutput,
}

impl VectorFn for CompliantMuscleBlock {
    fn n_in(&self) -> usize {
        2 * self.coords.len()
            + match self.output {
                CompliantMuscleOutput::EquilibriumResidual => 3,
                CompliantMuscleOutput::FiberVelocity => 2,
            }
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], _p: &[f64], out: &mut [T]) {
        let n = self.coords.len();
        let mb = &self.model.multibody;
        let m = &self.model.muscles[self.muscle];
        let (l, v) = path_length_and_speed(mb, m, &self.mask, &self.coords, &x[..n], &x[n..2 * n]);
        let a = x[2 * n];
        out[0] = match self.output {
            CompliantMuscleOutput::EquilibriumResidual => m.compliant_implicit(a, l, v, x[2 * n + 1], x[2 * n + 2]).equilibrium_residual,
            CompliantMuscleOutput::FiberVelocity => m.fiber_length_explicit(a, l, v, x[2 * n + 1]).fiber_velocity,
        };
    }
}

/// The term `F_T dL/dq` of muscle `i` over `coords`, reading the muscle's tendon state as the
/// layout holds it (tendon force, fibre length, or none for a rigid tendon). A fibre-length
/// state gets its rate, the fibre velocity, added to the problem's dynamics here.
pub(crate) fn muscle_moment_term(prob: &mut Problem, model: &Arc<Model>, lay: &VariableLayout, i: usize, coords: &[usize]) -> Term {
    let mb = &model.multibody;
    let m = &model.muscles[i];
    let q: Vec<VarRef> = coords.iter().map(|&c| VarRef::State(lay.q[c])).collect();
    let qd: Vec<VarRef> = coords.iter().map(|&c| VarRef::State(lay.qd[c])).collect();
    let mut inputs = q.clone();
    let tendon = if let Some(f) = lay.ft.get(i).copied().flatten() {
        inputs.push(VarRef::State(f));
        TendonState::Compliant
    } else if let Some(lm) = lay.fiber_length.get(i).copied().flatten() {
        let mut vin = [q, qd].concat();
        vin.extend([VarRef::State(lay.a[i]), VarRef::State(lm)]);
        let block = Arc::new(CompliantMuscleBlock { model: model.clone(), mask: path_mask(mb, m), muscle: i, coords: coords.to_vec(), output: CompliantMuscleOutput::FiberVelocity });
        prob.dynamics.push(Dynamics { term: Term::new(format!("fiber velocity {}", m.name), block, vin), states: vec![lm] });
        inputs.push(VarRef::State(lm));
        TendonState::FiberLength
    } else {
        inputs.extend(qd);
        inputs.push(VarRef::State(lay.a[i]));
        TendonState::Rigid
    };
    let block = Arc::new(MuscleMomentBlock { model: model.clone(), mask: path_mask(mb, m), muscle: i, coords: coords.to_vec(), tendon });
    Term::new(format!("muscle {}", m.name), block, inputs)
}

/// A muscle's path length and lengthening speed from `q, qdot` of the coordinates it spans
/// (`coords`), with the kinematics of the bodies in `mask` only.
pub fn path_length_and_speed<T: Real>(mb: &Multibody, m: &cadence_model::model::Muscle, mask: &[bool], coords: &[usize], q: &[T], qd: &[T]) -> (T, T) {
    let nq = mb.nq();
    with_workspace(|ws: &mut Workspace<T>| {
        scatter_into(&mut ws.q, nq, coords, q);
        scatter_into(&mut ws.qd, nq, coords, qd);
        zeros_into(&mut ws.zero, nq);
        mb.kinematics_masked_into(&ws.q, &ws.qd, &ws.zero, Some(mask), &mut ws.kin);
        let path = m.path.at(mb, &ws.kin, &ws.q);
        (path.length(), path.lengthening_speed(&ws.qd))
    })
}

/// Bodies a muscle's path needs.
pub(crate) fn path_mask(mb: &Multibody, m: &cadence_model::model::Muscle) -> Vec<bool> {
    // Path points and wrap objects both need their bodies' poses.
    mb.body_mask(&m.path.bodies())
}
