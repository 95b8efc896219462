//! Goals: small units that add costs or constraints to a [`cadence_ocp::Problem`] built by a
//! formulation. Each works on any model (built-in rider or `.osim`) and any task that has the
//! variables it reads; each has its derivative test beside the others in `tests/`.
//!
//! | goal | adds |
//! |---|---|
//! | [`effort`] | `weight * integral sum_m x_m^p` over the muscles' activations or excitations |
//! | [`tracking`] | `weight * mean ((y - ref) / sd)^2` of a named output against a reference series |
//! | [`shared_excitation`] | one excitation for each group of muscles (`task.excitation_groups`): `e_follower = e_leader` at every point |
//! | [`block_excitation`] | each excitation one smoothed on-off block per revolution (onset, offset, magnitude as parameters; `[task.block_excitations]`) |
//! | [`periodic`] | states (and excitations) equal at the first and last node, with offsets |
//! | [`average_power`] | the average power the pedals deliver to the crank, within bounds |
//! | [`metabolics`] | `weight * integral of the smoothed Bhargava 2004 metabolic rate / body mass` (`[task.metabolic]`); and, as an output, the metabolic rate per muscle and in total (`[task.metabolics]`) |
//! | [`muscle_criterion`] | `weight *` one of Neptune & Hull's summed quantities: iACT, mean stress or mean endurance (`[task.muscle_criterion]`) |
//!
//! Named outputs (what tracking goals and reports can read) are resolved in [`outputs`].

pub mod average_power;
pub mod block_excitation;
pub mod effort;
pub mod metabolics;
pub mod muscle_criterion;
pub mod outputs;
pub mod periodic;
pub mod shared_excitation;
pub mod tracking;
