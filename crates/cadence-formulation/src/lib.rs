//! From a model to the dynamics of an optimal control problem: the physics blocks ([`blocks`])
//! and the implicit ([`implicit`]) and explicit ([`explicit`]) formulations built from them.
//!
//! Implicit formulation (the default; cheaper and sparser than forward dynamics):
//! - states `q`, `qdot`, activations `a` (and normalised tendon forces `f_t` for compliant
//!   tendons); controls `qddot`, excitations `e` (and `df_t/dt`), constraint multipliers;
//! - at every collocation point the equations of motion as residuals
//!   `ID(q, qdot, qddot) - sum muscle moments - J^T lambda - Q_load = 0`, split into blocks:
//!   one inverse-dynamics block per subtree of ground (which subtracts the model's coordinate load
//!   `Q_load`, the crank's, where it acts), one block per muscle (reading only the coordinates it
//!   spans), one per constraint, one per passive force element and actuator;
//! - holonomic constraints `phi(q) = 0` with the projection of Bordalba et al. 2023 (as Moco
//!   does for trapezoidal transcription): `phi`, `phi_dot`, `phi_ddot` at mesh points, `phi_ddot`
//!   at midpoints, and slack variables `mu`, `nu` that add `J^T mu` / `J^T nu` to the position and
//!   velocity defects so the discrete trajectory can stay on the constraint manifold.

pub mod actuator;
pub mod blocks;
pub mod explicit;
pub mod implicit;
pub mod layout;
pub mod prescribed_controls;

pub use actuator::TaskActuator;
pub use blocks::activation::ActivationBlock;
pub use blocks::constraint::{ConstraintBlock, ConstraintJacobianTransposeBlock, ConstraintRef};
pub use blocks::forward_dynamics::ForwardDynamicsBlock;
pub use blocks::inverse_dynamics::InverseDynamicsBlock;
pub use blocks::muscle::{CompliantMuscleBlock, CompliantMuscleOutput, MuscleMomentBlock, TendonState};
pub use blocks::passive::PassiveForceBlock;
pub use explicit::{explicit_problem, explicit_torque_problem, ExplicitOptions};
pub use implicit::{explicit_solved_problem, implicit_problem, ImplicitOptions};
pub use layout::{subtree_groups, VariableLayout};
pub use prescribed_controls::prescribe_controls;
