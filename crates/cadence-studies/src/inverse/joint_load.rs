//! Joint loads in the inverse task: the joint-load goal (`[[task.joint_load]]`, Clancy et al.'s
//! tibiofemoral penalty: `weight * integral |F|^2 dt`, F the force the joint applies to its
//! child body) and the reaction outputs.
//!
//! With the motion prescribed, a joint's reaction is its motion's part (inertia, gravity, the
//! external loads) plus each crossing muscle's tension times the reaction a unit tension makes
//! ([`cadence_model::multibody::Multibody::load_wrenches`]). Each tension is affine in the
//! muscle's tension variable `x_m` (a rigid DeGroote tendon's activation, a compliant tendon's
//! normalised force), so the reaction force is `c + sum_m g_m x_m` at each point, with `c` and
//! `g_m` computed once.

use cadence_model::ad::VectorFn;
use cadence_model::model::Model;
use cadence_model::Real;
use serde::{Deserialize, Serialize};

/// `[[task.joint_load]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLoadGoal {
    /// The joint (its reaction on its child body).
    pub joint: String,
    pub weight: f64,
}

/// One joint's reaction force at one point: `c + sum_m g[m] x_m` over the joint's crossing
/// muscles (order of [`crossing_muscles`]).
#[derive(Clone, Debug, Default)]
pub struct AffineReaction {
    pub c: [f64; 3],
    pub g: Vec<[f64; 3]>,
}

/// The muscles whose paths touch bodies on both sides of `joint` (inside its child's subtree
/// and outside): the only ones whose tension loads the joint.
pub fn crossing_muscles(model: &Model, joint: usize) -> Vec<usize> {
    let mb = &model.multibody;
    let child = mb.joints[joint].child;
    let inside = |b: usize| b == child || mb.ancestors(b).contains(&child);
    model
        .muscles
        .iter()
        .enumerate()
        .filter(|(_, m)| {
            let bodies = m.path.bodies();
            bodies.iter().any(|&b| inside(b)) && bodies.iter().any(|&b| !inside(b))
        })
        .map(|(k, _)| k)
        .collect()
}

/// `|c + sum g_m x_m|^2`: inputs the crossing muscles' tension variables, parameters
/// `[t, c, g...]`.
pub struct JointLoadBlock {
    pub n: usize,
}

impl VectorFn for JointLoadBlock {
    fn n_in(&self) -> usize {
        self.n
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let mut f = [T::cst(p[1]), T::cst(p[2]), T::cst(p[3])];
        for (m, &xm) in x.iter().enumerate() {
            for (k, fk) in f.iter_mut().enumerate() {
                *fk += xm * p[4 + 3 * m + k];
            }
        }
        out[0] = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
    }
}

impl AffineReaction {
    /// The block's parameters (after the time).
    pub fn params(&self) -> Vec<f64> {
        let mut v = self.c.to_vec();
        for g in &self.g {
            v.extend_from_slice(g);
        }
        v
    }
}
