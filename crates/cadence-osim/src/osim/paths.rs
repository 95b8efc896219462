//! Muscle paths (`GeometryPath`) and the wrap objects they refer to.
//!
//! - Path points: `PathPoint`, `ConditionalPathPoint` (active while a coordinate is in a range)
//!   and `MovingPathPoint` (x/y/z location as functions of a coordinate). OpenSim 3.x names the
//!   body (`<body>femur_r</body>`) and the coordinates (`<coordinate>`, `<x_coordinate>`); 4.x
//!   uses socket paths (`socket_parent_frame`, `socket_coordinate`, `socket_x_coordinate`), and
//!   the frame may be an offset frame.
//! - As OpenSim 4.6 does for a MovingPathPoint: its `location` property is ignored, a missing
//!   location function is 0, a function without a coordinate is evaluated at 0, and the
//!   coordinate is clamped to its range before the function is evaluated.
//! - Wrap objects live in the `WrapObjectSet` of a body (or of ground or an offset frame):
//!   `WrapCylinder` (radius, length), `WrapSphere` (radius), `WrapEllipsoid` (dimensions), each
//!   placed by `xyz_body_rotation` and `translation`, with `quadrant` and `active`. A path's
//!   `PathWrapSet` refers to them by name, with a `method` and a 1-based point `range`.
//!   `WrapTorus` and the `*Obst` objects are not supported: a path that uses one is kept
//!   without that wrap and the wrap is listed in [`Report::unsupported`].

use super::frames::{BodyRef, FrameRef, Frames};
use super::functions::function_property;
use super::report::{Note, Report};
use super::xml::{set_objects, Xml, N};
use super::Dialect;
use crate::error::Error;
use cadence_model::function::Function1;
use cadence_model::multibody::{Multibody, GROUND};
use cadence_model::path::{GeometryPath, PathPoint, PathWrap, PointKind};
use cadence_model::spatial::Transform;
use cadence_model::wrap::{Quadrant, WrapAlgorithm, WrapMethod, WrapObject, WrapShape};
use std::collections::HashMap;

/// Wrap object types that exist in OpenSim but are not read.
const UNSUPPORTED_WRAPS: [&str; 4] = ["WrapTorus", "WrapCylinderObst", "WrapSphereObst", "WrapDoubleCylinderObst"];

/// Everything a path needs to resolve its references.
pub struct PathContext<'a, 'b, 'i> {
    pub x: &'a Xml<'a>,
    pub model: N<'b, 'i>,
    pub dialect: Dialect,
    /// The file's `Version`: files before 3.0 name some properties as OpenSim 2.x did.
    pub version: u32,
    pub mb: &'a Multibody,
    pub wraps: &'a WrapObjects,
    pub algorithm: WrapAlgorithm,
}

impl PathContext<'_, '_, '_> {
    /// The tag of a property of `owner` that OpenSim renames when it upgrades a file up to
    /// Version `renamed_after` (the last version with the old name): `old` if such a file has
    /// it (OpenSim renames it), else `new` (a rename that finds nothing leaves the new name).
    pub fn property_name<'s>(&self, owner: N, old: &'s str, new: &'s str, renamed_after: u32) -> &'s str {
        if self.version <= renamed_after && Xml::child(owner, old).is_some() {
            old
        } else {
            new
        }
    }
}

/// The model's wrap objects by name.
#[derive(Default)]
pub struct WrapObjects {
    pub objects: HashMap<String, WrapObject>,
    /// Names of objects of an unsupported type, with their line.
    pub unsupported: HashMap<String, (String, usize)>,
    /// Names in the order found (for listing).
    pub order: Vec<String>,
}

impl<'a, 'b, 'i> PathContext<'a, 'b, 'i> {
    pub fn body_index(&self, owner: N, name: &BodyRef) -> Result<usize, Error> {
        match name {
            BodyRef::Ground => Ok(GROUND),
            BodyRef::Named(n) if n == "ground" && self.dialect == Dialect::V3 => Ok(GROUND),
            BodyRef::Named(n) => self
                .mb
                .body_index(n)
                .ok_or_else(|| self.x.err(owner, format!("body '{n}' is not in the model (or not connected to it by a joint)"))),
        }
    }

    /// The frame a component is attached to: 3.x `<body>`/`<tag>` by name, 4.x by socket.
    pub fn frame(&self, owner: N<'b, 'i>, v3_tag: &str, v4_socket: &str, report: &mut Report) -> Result<(usize, Transform<f64>), Error> {
        let fr = match self.dialect {
            Dialect::V3 => {
                let name = Xml::text(owner, v3_tag).filter(|s| !s.is_empty()).ok_or_else(|| self.x.err(owner, format!("missing <{v3_tag}>")))?;
                FrameRef { body: BodyRef::Named(name.to_string()), offset: Transform::identity() }
            }
            Dialect::V4 => {
                if Xml::child(owner, v4_socket).is_none() && Xml::child(owner, v3_tag).is_some() {
                    // A 4.x file that kept a 3.x-style body name.
                    let name = Xml::text(owner, v3_tag).unwrap_or("");
                    FrameRef { body: BodyRef::Named(name.to_string()), offset: Transform::identity() }
                } else {
                    Frames { model: self.model }.socket(self.x, owner, v4_socket, report)?
                }
            }
        };
        Ok((self.body_index(owner, &fr.body)?, fr.offset))
    }

    /// A coordinate named by a 3.x property (`name`) or a 4.x socket (`/jointset/j/name`).
    pub fn coordinate(&self, owner: N, v3_tag: &str, v4_socket: &str) -> Result<Option<usize>, Error> {
        let (tag, text) = match (Xml::text(owner, v4_socket), Xml::text(owner, v3_tag)) {
            (Some(t), _) => (v4_socket, t),
            (None, Some(t)) => (v3_tag, t),
            (None, None) => return Ok(None),
        };
        if text.is_empty() {
            return Ok(None);
        }
        let name = text.rsplit('/').next().unwrap_or(text);
        match self.mb.coordinate_index(name) {
            Some(i) => Ok(Some(i)),
            None => {
                let c = Xml::child(owner, tag).expect("found above");
                Err(self.x.err_in(owner, c, format!("no coordinate '{name}' in the model")))
            }
        }
    }
}

/// Every wrap object in the model, with the body it is fixed to.
pub fn read_wrap_objects<'b, 'i>(x: &Xml, model: N<'b, 'i>, dialect: Dialect, mb: &Multibody, report: &mut Report) -> Result<WrapObjects, Error> {
    let mut out = WrapObjects::default();
    let frames = Frames { model };
    for set in model.descendants().filter(|d| d.is_element() && d.tag_name().name() == "WrapObjectSet") {
        let Some(owner) = set.parent_element() else { continue };
        let owner_tag = owner.tag_name().name();
        let (body, offset) = match owner_tag {
            "Ground" => (GROUND, Transform::identity()),
            "Body" => {
                let name = x.name(owner)?;
                if dialect == Dialect::V3 && name == "ground" {
                    (GROUND, Transform::identity())
                } else {
                    match mb.body_index(name) {
                        Some(b) => (b, Transform::identity()),
                        None => continue, // a body left out of the tree (reported there)
                    }
                }
            }
            "PhysicalOffsetFrame" => {
                let parent = frames.socket(x, owner, "socket_parent", report)?;
                let local = Transform::from_xyz(x.fixed(owner, "translation", Some([0.0; 3]))?, x.fixed(owner, "orientation", Some([0.0; 3]))?);
                let b = match &parent.body {
                    BodyRef::Ground => GROUND,
                    BodyRef::Named(n) => match mb.body_index(n) {
                        Some(b) => b,
                        None => continue,
                    },
                };
                (b, parent.offset.compose(&local))
            }
            _ => {
                report.unsupported.push(Note {
                    element: "WrapObjectSet".into(),
                    name: owner.attribute("name").unwrap_or("").into(),
                    line: x.line(set),
                    note: format!("wrap objects on a {owner_tag} are not read"),
                });
                continue;
            }
        };
        for node in set_objects(set) {
            let tag = node.tag_name().name();
            let name = x.name(node)?.to_string();
            if out.objects.contains_key(&name) || out.unsupported.contains_key(&name) {
                report.warnings.push(Note {
                    element: tag.into(),
                    name: name.clone(),
                    line: x.line(node),
                    note: "a wrap object of this name exists already; paths use the first (as OpenSim)".into(),
                });
                continue;
            }
            if UNSUPPORTED_WRAPS.contains(&tag) {
                out.unsupported.insert(name.clone(), (tag.to_string(), x.line(node)));
                out.order.push(name);
                continue;
            }
            let shape = match tag {
                "WrapCylinder" => WrapShape::Cylinder { radius: positive(x, node, "radius", Some(1.0))?, length: non_negative(x, node, "length", Some(1.0))? },
                "WrapSphere" => WrapShape::Sphere { radius: positive(x, node, "radius", Some(1.0))? },
                "WrapEllipsoid" => {
                    let d = x.fixed::<3>(node, "dimensions", None)?;
                    if d.iter().any(|v| *v <= 0.0) {
                        let c = Xml::child(node, "dimensions").expect("read above");
                        return Err(x.err_in(node, c, format!("dimensions must be positive, found {d:?}")));
                    }
                    WrapShape::Ellipsoid { radii: d }
                }
                _ => {
                    return Err(x.err(
                        node,
                        format!("unknown wrap object type {tag} (supported: WrapCylinder, WrapSphere, WrapEllipsoid; not supported: {})", UNSUPPORTED_WRAPS.join(", ")),
                    ))
                }
            };
            let quadrant_text = Xml::text(node, "quadrant").unwrap_or("all");
            let quadrant = Quadrant::parse(quadrant_text).ok_or_else(|| {
                let c = Xml::child(node, "quadrant").expect("text found");
                x.err_in(node, c, format!("quadrant '{quadrant_text}' is not one of all, x, +x, -x, y, +y, -y, z, +z, -z"))
            })?;
            let local = Transform::from_xyz(x.fixed(node, "translation", Some([0.0; 3]))?, x.fixed(node, "xyz_body_rotation", Some([0.0; 3]))?);
            let object = WrapObject { name: name.clone(), body, frame: offset.compose(&local), shape, quadrant, active: x.boolean(node, "active", true)? };
            out.objects.insert(name.clone(), object);
            out.order.push(name);
        }
    }
    Ok(out)
}

fn positive(x: &Xml, node: N, tag: &str, default: Option<f64>) -> Result<f64, Error> {
    let v = x.scalar(node, tag, default)?;
    if v <= 0.0 {
        let c = Xml::child(node, tag);
        return Err(match c {
            Some(c) => x.err_in(node, c, format!("must be positive, found {v}")),
            None => x.err(node, format!("<{tag}> must be positive, found {v}")),
        });
    }
    Ok(v)
}

fn non_negative(x: &Xml, node: N, tag: &str, default: Option<f64>) -> Result<f64, Error> {
    let v = x.scalar(node, tag, default)?;
    if v < 0.0 {
        let c = Xml::child(node, tag).expect("a negative value was read");
        return Err(x.err_in(node, c, format!("must be >= 0, found {v}")));
    }
    Ok(v)
}

/// The `<GeometryPath>` of `owner` (a muscle, spring or ligament). Files up to Version 20301
/// (OpenSim 2.3.1) name its sets `MusclePointSet` and `MuscleWrapSet`, and may hold them in the
/// muscle itself, without a GeometryPath; OpenSim's upgrade renames and moves them.
pub fn read_path<'b, 'i>(ctx: &PathContext<'_, 'b, 'i>, owner: N<'b, 'i>, report: &mut Report) -> Result<GeometryPath, Error> {
    let x = ctx.x;
    let gp = match Xml::child(owner, "GeometryPath") {
        None if ctx.version <= 20301 && Xml::child(owner, "MusclePointSet").is_some() => owner,
        _ => x.required(owner, "GeometryPath")?,
    };
    let points_tag = ctx.property_name(gp, "MusclePointSet", "PathPointSet", 20301);
    let wraps_tag = ctx.property_name(gp, "MuscleWrapSet", "PathWrapSet", 20301);
    let set = x.required(gp, points_tag)?;
    let nodes: Vec<N> = set_objects(set).collect();
    let mut points = vec![];
    for p in &nodes {
        points.push(read_point(ctx, *p, report)?);
    }
    if points.len() < 2 {
        return Err(x.err_in(owner, set, format!("a path needs at least 2 points, found {}", points.len())));
    }
    note_coincident_points(ctx, owner, &nodes, &points, report);
    let mut wraps = vec![];
    for w in Xml::child(gp, wraps_tag).into_iter().flat_map(set_objects) {
        if w.tag_name().name() != "PathWrap" {
            return Err(x.err(w, "expected a <PathWrap> in the PathWrapSet"));
        }
        let name = Xml::text(w, "wrap_object").unwrap_or("");
        if name.is_empty() {
            return Err(x.err(w, "missing <wrap_object>"));
        }
        let object = match ctx.wraps.objects.get(name) {
            Some(o) => o.clone(),
            None => {
                if let Some((tag, line)) = ctx.wraps.unsupported.get(name) {
                    report.unsupported.push(Note {
                        element: "PathWrap".into(),
                        name: format!("{} -> {name}", owner.attribute("name").unwrap_or("")),
                        line: x.line(w),
                        note: format!("wraps over {tag} '{name}' (line {line}), which is not supported: the path ignores it"),
                    });
                    continue;
                }
                let c = Xml::child(w, "wrap_object").expect("text found");
                return Err(x.err_in(w, c, format!("no wrap object '{name}' on any body")));
            }
        };
        let method = match Xml::text(w, "method").unwrap_or("hybrid") {
            "hybrid" | "Hybrid" | "HYBRID" | "Unassigned" | "" => WrapMethod::Hybrid,
            "midpoint" | "Midpoint" | "MIDPOINT" => WrapMethod::Midpoint,
            "axial" | "Axial" | "AXIAL" => WrapMethod::Axial,
            other => {
                let c = Xml::child(w, "method").expect("text found");
                return Err(x.err_in(w, c, format!("method '{other}' is not one of hybrid, midpoint, axial")));
            }
        };
        let range = match x.numbers(w, "range")? {
            None => [None, None],
            Some(v) if v.len() == 2 => {
                let idx = |r: f64| -> Result<Option<usize>, Error> {
                    if r < 1.0 {
                        return Ok(None);
                    }
                    if r.fract() != 0.0 || r as usize > points.len() {
                        let c = Xml::child(w, "range").expect("read above");
                        return Err(x.err_in(w, c, format!("point {r} is not a point of this path (1..{})", points.len())));
                    }
                    Ok(Some(r as usize - 1))
                };
                [idx(v[0])?, idx(v[1])?]
            }
            Some(v) => {
                let c = Xml::child(w, "range").expect("read above");
                return Err(x.err_in(w, c, format!("expected 2 numbers, found {}", v.len())));
            }
        };
        if let [Some(a), Some(b)] = range {
            if a > b {
                let c = Xml::child(w, "range").expect("read above");
                return Err(x.err_in(w, c, format!("range {} {} is reversed", a + 1, b + 1)));
            }
        }
        wraps.push(PathWrap { object, method, range });
    }
    Ok(GeometryPath { points, wraps, wrap_algorithm: ctx.algorithm, function: None })
}

/// Points closer than this (m) are taken as coincident.
const COINCIDENT: f64 = 1e-9;

/// Consecutive points fixed at the same place of the same body make a segment of zero length,
/// whose direction is undefined: the path's force directions, and the muscle forces computed
/// from its length, are then not usable (a tendon force of -6.2e9 N in one file). OpenSim reads
/// such paths, so it is a warning. Moving points depend on the pose and are not checked.
fn note_coincident_points(ctx: &PathContext, owner: N, nodes: &[N], points: &[PathPoint], report: &mut Report) {
    let x = ctx.x;
    let located = |p: &PathPoint| !matches!(p.kind, PointKind::Moving { .. });
    for k in 1..points.len() {
        let (a, b) = (&points[k - 1], &points[k]);
        let gap = (0..3).map(|i| (a.location[i] - b.location[i]).powi(2)).sum::<f64>().sqrt();
        if a.body != b.body || !located(a) || !located(b) || gap > COINCIDENT {
            continue;
        }
        let point = |n: N| format!("'{}' (line {})", n.attribute("name").unwrap_or(""), x.line(n));
        report.warnings.push(Note {
            element: owner.tag_name().name().to_string(),
            name: owner.attribute("name").unwrap_or("").to_string(),
            line: x.line(nodes[k]),
            note: format!(
                "path points {} and {} coincide (at {:?} on body '{}'): the segment between them has zero length and no direction, \
                 so path forces and muscle forces are not usable; move or remove one of them",
                point(nodes[k - 1]),
                point(nodes[k]),
                b.location,
                ctx.mb.bodies[b.body].name
            ),
        });
    }
}

fn read_point<'b, 'i>(ctx: &PathContext<'_, 'b, 'i>, p: N<'b, 'i>, report: &mut Report) -> Result<PathPoint, Error> {
    let x = ctx.x;
    let tag = p.tag_name().name();
    let (body, offset) = ctx.frame(p, "body", "socket_parent_frame", report)?;
    let located = |loc: [f64; 3]| offset.apply(&cadence_model::spatial::Vec3(loc)).0;
    match tag {
        "PathPoint" => Ok(PathPoint::fixed(body, located(x.fixed(p, "location", Some([0.0; 3]))?))),
        "ConditionalPathPoint" => {
            // Up to Version 20001 (OpenSim 2.0.1) the property was `coordinates`.
            let c = ctx.coordinate(p, ctx.property_name(p, "coordinates", "coordinate", 20001), "socket_coordinate")?;
            let c = c.ok_or_else(|| x.err(p, "missing the coordinate that switches it"))?;
            let range = x.fixed(p, "range", None)?;
            if range[0] > range[1] {
                let r = Xml::child(p, "range").expect("read above");
                return Err(x.err_in(p, r, format!("range minimum {} exceeds maximum {}", range[0], range[1])));
            }
            Ok(PathPoint::conditional(body, located(x.fixed(p, "location", Some([0.0; 3]))?), c, range))
        }
        "MovingPathPoint" => {
            let mut location = [0.0; 3];
            let mut functions: [Option<(usize, Function1)>; 3] = [None, None, None];
            let mut clamp = [None; 3];
            let mut coords = vec![];
            for (axis, a) in ["x", "y", "z"].iter().enumerate() {
                // Before Version 30000 the functions were XAttachment, YAttachment, ZAttachment.
                let old = format!("{}Attachment", a.to_ascii_uppercase());
                let f = function_property(x, p, ctx.property_name(p, &old, &format!("{a}_location"), 29999))?;
                let c = ctx.coordinate(p, &format!("{a}_coordinate"), &format!("socket_{a}_coordinate"))?;
                if let Some(c) = c {
                    coords.push(c);
                }
                match (f, c) {
                    (None, _) => {}
                    (Some(f), None) => location[axis] = f.value(0.0),
                    (Some(f), Some(c)) => {
                        clamp[axis] = Some(ctx.mb.coordinates[c].range);
                        functions[axis] = Some((c, f));
                    }
                }
            }
            coords.dedup();
            if coords.len() > 1 {
                return Err(x.err(p, "x, y and z coordinates differ; OpenSim requires one coordinate for all three"));
            }
            if offset.rot != Transform::<f64>::identity().rot && functions.iter().any(|f| f.is_some()) {
                return Err(x.err(p, "a moving point on a rotated offset frame is not supported"));
            }
            // Only a translation offset remains: add it to the constant parts.
            for axis in 0..3 {
                match &mut functions[axis] {
                    None => location[axis] += offset.pos.0[axis],
                    Some((_, f)) if offset.pos.0[axis] != 0.0 => {
                        let g = std::mem::replace(f, Function1::Constant(0.0));
                        *f = shift(g, offset.pos.0[axis]);
                    }
                    Some(_) => {}
                }
            }
            Ok(PathPoint::moving_clamped(body, location, functions, clamp))
        }
        _ => Err(x.err(p, format!("unknown path point type {tag} (supported: PathPoint, ConditionalPathPoint, MovingPathPoint)"))),
    }
}

/// `f + c`, for the function kinds a moving point uses.
fn shift(f: Function1, c: f64) -> Function1 {
    match f {
        Function1::Constant(v) => Function1::Constant(v + c),
        Function1::Linear { slope, intercept } => Function1::Linear { slope, intercept: intercept + c },
        Function1::Polynomial(mut k) => {
            if let Some(last) = k.last_mut() {
                *last += c;
            }
            Function1::Polynomial(k)
        }
        Function1::Spline(mut s) => {
            s.y.iter_mut().for_each(|y| *y += c);
            Function1::Spline(s)
        }
        Function1::Multiplier { scale, inner } => {
            if scale == 0.0 {
                Function1::Constant(c)
            } else {
                Function1::Multiplier { scale, inner: Box::new(shift(*inner, c / scale)) }
            }
        }
    }
}
