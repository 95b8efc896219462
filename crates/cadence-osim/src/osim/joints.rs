//! Joints and their coordinates, as chains of elementary axes.
//!
//! Conventions, each checked against OpenSim 4.6 (tests/fixtures, tools/reference/osim_reference.py):
//! - the joint frame on the parent (F) and on the child (M) are fixed offsets of the two bodies;
//!   the joint moves M relative to F;
//! - offsets and 3.x `orientation_in_parent`/`orientation` angles are body-fixed X-Y-Z rotations;
//! - PinJoint rotates about z, SliderJoint translates along x; PlanarJoint rotates about z
//!   (first coordinate) and translates along F's x and y; UniversalJoint is body-fixed x then y;
//!   BallJoint and GimbalJoint are body-fixed x, y, z; FreeJoint is body-fixed x, y, z rotations
//!   (coordinates 0-2) and translations along F's axes (coordinates 3-5);
//! - CustomJoint (SpatialTransform): the three rotations are successive (each about its axis in
//!   the frame left by the rotations before it, rotation1 first); the translations are along
//!   their axes in F. So the chain is translation1-3 then rotation1-3.

use super::frames::{BodyRef, FrameRef, Frames};
use super::functions::function_property;
use super::report::{Note, Report};
use super::xml::{set_objects, Names, Xml, N};
use super::{six_significant_digits, Dialect, ReadOptions};
use crate::error::Error;
use cadence_model::function::Function1;
use cadence_model::multibody::{Coordinate, JointKind, Motion};
use cadence_model::spatial::Transform;

/// How OpenSim classifies a coordinate (it decides, for example, which columns of a motion file
/// are converted from degrees).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MotionType {
    Rotational,
    Translational,
    /// Drives no axis through a LinearFunction of slope +1 or -1 (a spline, a polynomial, a
    /// scaled linear function).
    Coupled,
}

pub struct CoordSpec<'b, 'i> {
    /// The `<Coordinate>` element; `None` when OpenSim would create the coordinate itself.
    pub node: Option<N<'b, 'i>>,
    pub coordinate: Coordinate,
    pub motion_type: MotionType,
}

pub struct AxisSpec {
    pub motion: Motion,
    pub axis: [f64; 3],
    /// Index into the joint's own coordinates.
    pub coordinate: Option<usize>,
    pub function: Function1,
}

pub struct JointSpec<'b, 'i> {
    pub node: N<'b, 'i>,
    pub name: String,
    pub opensim_type: String,
    pub kind: JointKind,
    pub parent: FrameRef,
    pub child: FrameRef,
    pub coords: Vec<CoordSpec<'b, 'i>>,
    pub axes: Vec<AxisSpec>,
}

pub fn read_joints<'b, 'i>(
    x: &Xml,
    model: N<'b, 'i>,
    dialect: Dialect,
    options: &ReadOptions,
    report: &mut Report,
) -> Result<Vec<JointSpec<'b, 'i>>, Error> {
    let mut out = vec![];
    let mut names = JointNames { joints: Names::new("joint"), coordinates: Names::new("coordinate") };
    match dialect {
        Dialect::V4 => {
            let frames = Frames { model };
            for node in Xml::child(model, "JointSet").into_iter().flat_map(set_objects) {
                let parent = frames.socket(x, node, "socket_parent_frame", report)?;
                let child = frames.socket(x, node, "socket_child_frame", report)?;
                let coords = Xml::child(node, "coordinates").into_iter().flat_map(Xml::elements).collect();
                out.push(build_joint(x, node, parent, child, coords, &mut names, report)?);
            }
        }
        Dialect::V3 => {
            // Each body holds the joint to its parent: <Body><Joint><PinJoint>...</PinJoint></Joint>.
            for body in Xml::child(model, "BodySet").into_iter().flat_map(set_objects) {
                let child_name = x.name(body)?;
                let Some(holder) = Xml::child(body, "Joint") else { continue };
                let joints: Vec<N> = Xml::elements(holder).collect();
                let node = match joints.as_slice() {
                    [] => continue,
                    [j] => *j,
                    _ => return Err(x.err_in(body, holder, "expected one joint element")),
                };
                let parent_name = Xml::text(node, "parent_body").filter(|s| !s.is_empty());
                let parent_name = parent_name.ok_or_else(|| x.err(node, "missing <parent_body>"))?;
                let placement = |location: &str, orientation: &str| -> Result<Transform<f64>, Error> {
                    x.not_empty_in_upgrade(node, location)?;
                    x.not_empty_in_upgrade(node, orientation)?;
                    let mut p = x.fixed(node, location, Some([0.0; 3]))?;
                    let mut o = x.fixed(node, orientation, Some([0.0; 3]))?;
                    if options.round_like_opensim4_upgrade {
                        p.iter_mut().chain(o.iter_mut()).for_each(|v| *v = six_significant_digits(*v));
                    }
                    Ok(Transform::from_xyz(p, o))
                };
                let parent = FrameRef {
                    body: if parent_name == "ground" { BodyRef::Ground } else { BodyRef::Named(parent_name.to_string()) },
                    offset: placement("location_in_parent", "orientation_in_parent")?,
                };
                let child = FrameRef { body: BodyRef::Named(child_name.to_string()), offset: placement("location", "orientation")? };
                let coords = Xml::child(node, "CoordinateSet").into_iter().flat_map(set_objects).collect();
                out.push(build_joint(x, node, parent, child, coords, &mut names, report)?);
            }
        }
    }
    Ok(out)
}

const X: [f64; 3] = [1.0, 0.0, 0.0];
const Y: [f64; 3] = [0.0, 1.0, 0.0];
const Z: [f64; 3] = [0.0, 0.0, 1.0];

/// A standard joint: its kind, its chain as (motion, axis, coordinate) in chain order, and each
/// coordinate's motion type in coordinate order.
type StandardJoint = (JointKind, Vec<(Motion, [f64; 3], usize)>, Vec<MotionType>);

fn standard_joint(tag: &str) -> Option<StandardJoint> {
    use MotionType::{Rotational as Rm, Translational as Tm};
    use Motion::{Rotation as R, Translation as T};
    Some(match tag {
        "PinJoint" => (JointKind::Pin, vec![(R, Z, 0)], vec![Rm]),
        "SliderJoint" => (JointKind::Slider, vec![(T, X, 0)], vec![Tm]),
        "WeldJoint" => (JointKind::Weld, vec![], vec![]),
        "PlanarJoint" => (JointKind::Planar, vec![(T, X, 1), (T, Y, 2), (R, Z, 0)], vec![Rm, Tm, Tm]),
        "UniversalJoint" => (JointKind::Universal, vec![(R, X, 0), (R, Y, 1)], vec![Rm, Rm]),
        // Gimbal has the same chain as Ball with Euler angles; Multibody has one kind for both.
        "BallJoint" | "GimbalJoint" => (JointKind::Ball, vec![(R, X, 0), (R, Y, 1), (R, Z, 2)], vec![Rm, Rm, Rm]),
        "FreeJoint" => (
            JointKind::Free,
            vec![(T, X, 3), (T, Y, 4), (T, Z, 5), (R, X, 0), (R, Y, 1), (R, Z, 2)],
            vec![Rm, Rm, Rm, Tm, Tm, Tm],
        ),
        _ => return None,
    })
}

/// Joint and coordinate names are unique in a model.
struct JointNames {
    joints: Names,
    coordinates: Names,
}

fn build_joint<'b, 'i>(
    x: &Xml,
    node: N<'b, 'i>,
    parent: FrameRef,
    child: FrameRef,
    coord_nodes: Vec<N<'b, 'i>>,
    names: &mut JointNames,
    report: &mut Report,
) -> Result<JointSpec<'b, 'i>, Error> {
    let name = x.name(node)?.to_string();
    names.joints.claim(x, node, &name)?;
    let tag = node.tag_name().name().to_string();
    if x.boolean(node, "reverse", false)? {
        return Err(x.err(node, "reversed joints (<reverse>true</reverse>) are not supported"));
    }
    let mut coords = vec![];
    for c in coord_nodes {
        if c.tag_name().name() != "Coordinate" {
            return Err(x.err(c, "expected a <Coordinate>"));
        }
        let coord = read_coordinate(x, c, report)?;
        names.coordinates.claim(x, c, &coord.coordinate.name)?;
        coords.push(coord);
    }
    let mut spec = JointSpec { node, name, opensim_type: tag.clone(), kind: JointKind::Custom, parent, child, coords, axes: vec![] };
    if let Some((kind, chain, motions)) = standard_joint(&tag) {
        spec.kind = kind;
        if spec.coords.len() > motions.len() {
            return Err(x.err(node, format!("a {tag} has {} coordinates, found {}", motions.len(), spec.coords.len())));
        }
        // OpenSim creates missing coordinates with these names.
        for i in spec.coords.len()..motions.len() {
            let cname = format!("{}_coord_{i}", spec.name);
            warn(report, x, node, format!("coordinate {i} is not listed; created '{cname}' as OpenSim does"));
            names.coordinates.claim(x, node, &cname)?;
            spec.coords.push(created_coordinate(&cname));
        }
        for (c, m) in spec.coords.iter_mut().zip(motions) {
            set_motion_type(c, m, m == MotionType::Rotational);
        }
        spec.axes = chain
            .into_iter()
            .map(|(motion, axis, c)| AxisSpec { motion, axis, coordinate: Some(c), function: Function1::identity() })
            .collect();
        return Ok(spec);
    }
    if tag != "CustomJoint" {
        return Err(x.err(
            node,
            format!(
                "unknown or unsupported joint type {tag} (supported: PinJoint, SliderJoint, WeldJoint, PlanarJoint, \
                 UniversalJoint, BallJoint, GimbalJoint, FreeJoint, CustomJoint)"
            ),
        ));
    }
    custom_joint(x, &mut spec, &mut names.coordinates, report)?;
    Ok(spec)
}

fn warn(report: &mut Report, x: &Xml, node: N, note: String) {
    report.warnings.push(Note {
        element: node.tag_name().name().to_string(),
        name: node.attribute("name").unwrap_or("").to_string(),
        line: x.line(node),
        note,
    });
}

fn created_coordinate(name: &str) -> CoordSpec<'static, 'static> {
    CoordSpec {
        node: None,
        coordinate: Coordinate {
            name: name.to_string(),
            motion: Motion::Rotation,
            range: [-10.0, 10.0],
            default_value: 0.0,
            default_speed: 0.0,
            locked: false,
            clamped: false,
            joint: 0,
        },
        motion_type: MotionType::Coupled,
    }
}

fn set_motion_type(c: &mut CoordSpec, m: MotionType, drives_rotation: bool) {
    c.motion_type = m;
    c.coordinate.motion = match m {
        MotionType::Rotational => Motion::Rotation,
        MotionType::Translational => Motion::Translation,
        MotionType::Coupled if drives_rotation => Motion::Rotation,
        MotionType::Coupled => Motion::Translation,
    };
}

fn read_coordinate<'b, 'i>(x: &Xml, c: N<'b, 'i>, report: &mut Report) -> Result<CoordSpec<'b, 'i>, Error> {
    let name = x.name(c)?;
    // OpenSim's defaults for absent properties.
    let range = x.fixed(c, "range", Some([-10.0, 10.0]))?;
    if range[0] > range[1] {
        return Err(x.err(c, format!("range minimum {} exceeds maximum {}", range[0], range[1])));
    }
    let coordinate = Coordinate {
        name: name.to_string(),
        motion: Motion::Rotation,
        range,
        default_value: x.scalar(c, "default_value", Some(0.0))?,
        default_speed: x.scalar(c, "default_speed_value", Some(0.0))?,
        locked: x.boolean(c, "locked", false)?,
        clamped: x.boolean(c, "clamped", false)?,
        joint: 0,
    };
    let note = |report: &mut Report, what: &str| {
        report.unsupported.push(Note { element: "Coordinate".into(), name: name.into(), line: x.line(c), note: what.into() })
    };
    if coordinate.locked {
        report.warnings.push(Note {
            element: "Coordinate".into(),
            name: name.into(),
            line: x.line(c),
            note: format!(
                "locked: a study holds it at its default value {} (value, speed and acceleration fixed, its equation of motion \
                 left to the lock's reaction); Multibody's own dynamics (Coordinate::locked) do not",
                coordinate.default_value
            ),
        });
    }
    let has_prescribed_fn = Xml::child(c, "prescribed_function").is_some_and(|p| Xml::elements(p).next().is_some());
    if x.boolean(c, "prescribed", false)? && has_prescribed_fn {
        note(report, "prescribed: the prescribed motion is not applied");
    }
    Ok(CoordSpec { node: Some(c), coordinate, motion_type: MotionType::Coupled })
}

const AXIS_NAMES: [&str; 6] = ["rotation1", "rotation2", "rotation3", "translation1", "translation2", "translation3"];
const DEFAULT_AXES: [[f64; 3]; 6] = [X, Y, Z, X, Y, Z];

fn custom_joint(x: &Xml, spec: &mut JointSpec, coordinate_names: &mut Names, report: &mut Report) -> Result<(), Error> {
    let node = spec.node;
    let st = x.required(node, "SpatialTransform")?;
    let mut slots: [Option<N>; 6] = [None; 6];
    for ta in Xml::elements(st) {
        let n = ta.attribute("name").unwrap_or("");
        let Some(k) = AXIS_NAMES.iter().position(|a| *a == n) else {
            return Err(x.err(ta, format!("expected a TransformAxis named one of {AXIS_NAMES:?}")));
        };
        if slots[k].is_some() {
            return Err(x.err(ta, format!("{n} is given twice")));
        }
        slots[k] = Some(ta);
    }
    // Per slot: unit axis, coordinate (local index), function.
    let mut parsed: Vec<([f64; 3], Option<usize>, Function1)> = Vec::with_capacity(6);
    let mut first_use: Vec<String> = vec![];
    for k in 0..6 {
        let Some(ta) = slots[k] else {
            parsed.push((DEFAULT_AXES[k], None, Function1::Constant(0.0)));
            continue;
        };
        let axis = x.fixed(ta, "axis", Some(DEFAULT_AXES[k]))?;
        let norm = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        if norm <= 1e-12 {
            return Err(x.err(ta, format!("axis {axis:?} has no direction")));
        }
        let axis = [axis[0] / norm, axis[1] / norm, axis[2] / norm];
        let names: Vec<&str> = Xml::text(ta, "coordinates").unwrap_or("").split_whitespace().collect();
        if names.len() > 1 {
            return Err(x.err(ta, format!("depends on {} coordinates {names:?}; only one coordinate per axis is supported", names.len())));
        }
        let coord = match names.first() {
            None => None,
            Some(cn) => {
                if !first_use.iter().any(|u| u == cn) {
                    first_use.push(cn.to_string());
                }
                Some(match spec.coords.iter().position(|c| c.coordinate.name == *cn) {
                    Some(i) => i,
                    None => {
                        warn(report, x, ta, format!("coordinate '{cn}' is not listed in the joint; created it as OpenSim does"));
                        coordinate_names.claim(x, ta, cn)?;
                        spec.coords.push(created_coordinate(cn));
                        spec.coords.len() - 1
                    }
                })
            }
        };
        // Without a function OpenSim uses the identity for one coordinate, zero for none.
        let function = match function_property(x, ta, "function")? {
            Some(f) => f,
            None if coord.is_some() => Function1::identity(),
            None => Function1::Constant(0.0),
        };
        if coord.is_none() && !function.is_constant() {
            return Err(x.err(ta, "its function varies but no coordinate is listed in <coordinates>"));
        }
        parsed.push((axis, coord, function));
    }
    // OpenSim refuses collinear axes within the rotations or within the translations.
    for start in [0, 3] {
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            let (a, b) = (parsed[start + i].0, parsed[start + j].0);
            let cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
            if (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt() < 1e-5 {
                return Err(x.err(st, format!("{} and {} have collinear axes", AXIS_NAMES[start + i], AXIS_NAMES[start + j])));
            }
        }
    }
    if spec.coords.is_empty() {
        return Err(x.err(node, "a CustomJoint needs at least one coordinate"));
    }
    if let Some(unused) = spec.coords.iter().find(|c| !first_use.contains(&c.coordinate.name)) {
        return Err(x.err(node, format!("coordinate '{}' drives none of the transform axes", unused.coordinate.name)));
    }
    let listed: Vec<&str> = spec.coords.iter().map(|c| c.coordinate.name.as_str()).collect();
    if listed != first_use {
        warn(
            report,
            x,
            node,
            format!("coordinates are listed as {listed:?} but the transform axes use them in the order {first_use:?}"),
        );
    }
    // Motion types, by OpenSim's rule (CustomJoint, as 4.6 classes coordinates): going through
    // rotation1 .. translation3, each axis the coordinate drives through a LinearFunction of slope
    // +1 or -1 (any intercept) makes it Rotational (rotation axes) or Translational, the last
    // such axis deciding; an axis with any other function makes it Coupled unless a pure axis
    // does. An axis with no function is OpenSim's default LinearFunction (slope 1).
    for ci in 0..spec.coords.len() {
        let mut m = None;
        for (k, (_, c, f)) in parsed.iter().enumerate() {
            if *c != Some(ci) {
                continue;
            }
            let pure = matches!(f, Function1::Linear { slope, .. } if slope.abs() == 1.0);
            if pure {
                m = Some(if k < 3 { MotionType::Rotational } else { MotionType::Translational });
            } else if m.is_none() {
                m = Some(MotionType::Coupled);
            }
        }
        let drives_rotation = parsed[..3].iter().any(|(_, c, f)| *c == Some(ci) && !f.is_constant());
        set_motion_type(&mut spec.coords[ci], m.unwrap_or(MotionType::Coupled), drives_rotation);
    }
    // Translations (in F) first, then the successive rotations. Constant zero axes do nothing
    // and are left out; other constants stay as fixed offsets.
    for k in [3, 4, 5, 0, 1, 2] {
        let (axis, coord, function) = parsed[k].clone();
        let motion = if k < 3 { Motion::Rotation } else { Motion::Translation };
        let (coordinate, function) = if function.is_constant() {
            let v = function.value(0.0);
            if v == 0.0 {
                continue;
            }
            (None, Function1::Constant(v))
        } else {
            (coord, function)
        };
        spec.axes.push(AxisSpec { motion, axis, coordinate, function });
    }
    Ok(())
}
