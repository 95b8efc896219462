//! Named outputs: what a tracking goal can follow and a report can plot, resolved to the block
//! that computes it ([`OutputKind`]) and the variables it reads. The names work on any model:
//!
//! - `<coordinate>_deg`: a coordinate in degrees; any state name, in its own units;
//! - `spring_force_x:<element>` / `spring_force_y:<element>`: the force (N) of a point-to-point
//!   spring on its first body, or of the point constraint of that name (for example a spring
//!   replaced by `model.springs_to_constraints`);
//! - `segment_angle_deg:<from body>:<to body>`: direction of the vector between two body origins,
//!   counterclockwise from ground +x.
//!
//! The built-in rider adds `pedal_force_x_r_N`, `pedal_force_y_r_N` (force of the foot on the
//! pedal) and `pedal_angle_r_deg` (and `_l`).

use crate::bike_rider::BikeRiderLayout;
use crate::formulation::VariableLayout;
use crate::goals::tracking::{AngleUnit, OutputKind};
use cadence_model::force::ForceElement;
use cadence_model::model::Model;
use cadence_ocp::{Problem, VarRef};
use std::f64::consts::PI;

/// The block computing output `name` and its inputs; `rider` adds the built-in rider's names.
pub fn resolve(model: &Model, vars: &VariableLayout, problem: &Problem, rider: Option<&BikeRiderLayout>, name: &str) -> Result<(OutputKind, Vec<VarRef>), String> {
    if let Some(layout) = rider {
        if let Some(found) = rider_output(vars, layout, name) {
            return found;
        }
    }
    let mb = &model.multibody;
    let coord_inputs = |coords: &[usize]| coords.iter().map(|&c| VarRef::State(vars.q[c])).collect::<Vec<_>>();
    let moving = |bodies: &[usize]| {
        let mut v: Vec<usize> = bodies.iter().flat_map(|&b| mb.coordinates_moving(b)).collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    for (axis, component) in [("x", 0), ("y", 1)] {
        if let Some(spring) = name.strip_prefix(&format!("spring_force_{axis}:")) {
            if let Some(k) = model.forces.iter().position(|f| matches!(f, ForceElement::PointToPointSpring(s) if s.name == spring)) {
                let ForceElement::PointToPointSpring(s) = &model.forces[k] else { unreachable!() };
                let coords = moving(&[s.body1, s.body2]);
                return Ok((OutputKind::SpringForce { element: k, component, coords: coords.clone() }, coord_inputs(&coords)));
            }
            if let Some(k) = model.constraints.iter().position(|c| c.name == spring) {
                // The multiplier is the force on the constraint's first body (the spring's body1).
                let lam = vars.lambda[k][component];
                return Ok((OutputKind::PedalForce { component, lambda_scale: vars.lambda_scale, sign: 1.0 }, vec![VarRef::Control(lam)]));
            }
            return Err(format!("the model has no PointToPointSpring or constraint named '{spring}'"));
        }
    }
    if let Some(rest) = name.strip_prefix("segment_angle_deg:") {
        let (from, to) = rest.split_once(':').ok_or_else(|| format!("'{name}': expected segment_angle_deg:<from body>:<to body>"))?;
        let body = |b: &str| mb.body_index(b).ok_or_else(|| format!("'{name}': the model has no body '{b}'"));
        let (from, to) = (body(from)?, body(to)?);
        let coords = moving(&[from, to]);
        return Ok((OutputKind::SegmentAngle { from, to, coords: coords.clone(), factor: 180.0 / PI }, coord_inputs(&coords)));
    }
    for (c, coord) in mb.coordinates.iter().enumerate() {
        if name == format!("{}_deg", coord.name) {
            return Ok((OutputKind::Input { factor: 180.0 / PI }, vec![VarRef::State(vars.q[c])]));
        }
    }
    if let Some(i) = problem.state_index(name) {
        return Ok((OutputKind::Input { factor: 1.0 }, vec![VarRef::State(i)]));
    }
    let rider_names = if rider.is_some() { "pedal_force_x_r_N, pedal_force_y_r_N, pedal_angle_r_deg (or _l), " } else { "" };
    Err(format!(
        "'{name}' is not an output: expected {rider_names}spring_force_x:<spring>, spring_force_y:<spring>, segment_angle_deg:<body>:<body>, <coordinate>_deg, or a state name"
    ))
}

/// The built-in rider's own output names, `None` for any other name.
fn rider_output(vars: &VariableLayout, layout: &BikeRiderLayout, name: &str) -> Option<Result<(OutputKind, Vec<VarRef>), String>> {
    for (side, s) in ["r", "l"].iter().enumerate() {
        for (component, axis) in ["x", "y"].iter().enumerate() {
            if name == format!("pedal_force_{axis}_{s}_N") {
                let Some(lam) = vars.lambda.get(side) else { return Some(Err("pedal forces need model.pedal = \"constraint\"".into())) };
                return Some(Ok((OutputKind::PedalForce { component, lambda_scale: vars.lambda_scale, sign: -1.0 }, vec![VarRef::Control(lam[component])])));
            }
        }
        if name == format!("pedal_angle_{s}_deg") {
            let coords = layout.leg_coordinates[side].to_vec();
            let inputs = coords.iter().map(|&c| VarRef::State(vars.q[c])).collect();
            return Some(Ok((OutputKind::BodyAngle { body: layout.calcn[side], coords, factor: 180.0 / PI }, inputs)));
        }
    }
    None
}

/// The angle unit of output `name` (resolved by [`resolve`]): degrees for the `_deg` names,
/// radians for the states of rotational coordinates and their speeds, `None` for anything else.
pub fn angle_unit(model: &Model, vars: &VariableLayout, problem: &Problem, name: &str) -> Option<AngleUnit> {
    if name.ends_with("_deg") || name.starts_with("segment_angle_deg:") {
        return Some(AngleUnit::Degrees);
    }
    let state = problem.state_index(name)?;
    let rotation = |c: usize| model.multibody.coordinates[c].motion == cadence_model::multibody::Motion::Rotation;
    let coordinate = vars.q.iter().position(|&i| i == state).or_else(|| vars.qd.iter().position(|&i| i == state))?;
    rotation(coordinate).then_some(AngleUnit::Radians)
}
