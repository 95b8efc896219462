//! Tree of rigid bodies connected by joints: kinematics, inverse dynamics (recursive
//! Newton-Euler), mass matrix, forward dynamics with or without holonomic point constraints.
//!
//! One code path serves every joint type, planar or 3-D: a joint is a chain of elementary
//! motions (a rotation about an axis or a translation along an axis), each driven by a function
//! of one coordinate. A pin joint is one rotation `theta = q`; a planar joint is rotation-z then
//! translations x and y; a custom joint (OpenSim's SpatialTransform) is up to six such axes with
//! spline functions, which is how a knee with coupled translations is expressed. Generalised
//! forces follow from virtual work: the force on an elementary axis `tau_i` maps to coordinate
//! `k` as `tau_i * d theta_i / d q_k`.
//!
//! One algorithm per file, as in Pinocchio: the tree and its joints (`tree`, with the
//! standard joints' constructors in [`joints`]), body kinematics (`kinematics`), points on
//! bodies and their Jacobian (`point`), inverse dynamics (`rnea`), the mass matrix
//! (`mass_matrix`), forward dynamics (`forward_dynamics`), point constraints
//! (`point_constraint`) and forward dynamics under them (`constrained_dynamics`), joint
//! reaction loads (`reactions`), energy
//! (`energy`) and the small dense solver (`solve_dense`).

mod constrained_dynamics;
mod energy;
mod forward_dynamics;
pub mod joints;
mod kinematics;
mod mass_matrix;
mod point;
mod point_constraint;
mod reactions;
mod rnea;
mod solve_dense;
mod tree;

pub use kinematics::Kinematics;
pub use point_constraint::PointConstraint;
pub use reactions::{JointReaction, ReactionFrame};
pub use rnea::BodyLoad;
pub use solve_dense::solve_dense;
pub use tree::{Body, Coordinate, Joint, JointAxis, JointKind, Motion, Multibody, TreeError, GROUND};
