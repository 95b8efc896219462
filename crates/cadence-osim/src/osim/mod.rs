//! Reading `.osim` models (OpenSim 2.x and 3.x, `Version="20xxx"` and `"30000"`, and 4.x) into
//! a [`Multibody`].
//!
//! One module per part of the file, so that parts can be added one at a time:
//! [`bodies`], [`joints`] (with [`frames`] for 4.x socket paths and [`functions`] for transform
//! axis functions), [`paths`] (muscle paths and wrap objects), [`forces`] (muscles, springs,
//! prescribed forces, limit forces, actuators, smooth and Hunt-Crossley contact; metabolics
//! probes) and [`constraints`].
//! What is not read is listed in the [`Report`], so nothing is dropped silently.

pub mod bodies;
pub mod constraints;
mod controllers;
pub mod forces;
pub mod frames;
pub mod functions;
pub mod joints;
pub mod paths;
pub mod report;
pub(crate) mod xml;

pub use constraints::{ConstraintKind, OsimConstraint};
pub use controllers::OsimController;
pub use forces::{MillardParams, MuscleParams, OsimForce, OsimMuscle, ThelenParams, MetabolicsMuscle, MetabolicsProbe};
pub use joints::MotionType;
pub use report::{Note, Report};

use crate::error::Error;
use bodies::BodySpec;
use cadence_model::multibody::{Joint, JointAxis, Multibody, GROUND};
use frames::BodyRef;
use joints::JointSpec;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use xml::{set_objects, Xml, N};

/// The two layouts of an `.osim` file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dialect {
    /// OpenSim 2.x and 3.x: each `<Body>` holds its `<Joint>`, with `parent_body` and
    /// location/orientation pairs; coordinates in a `<CoordinateSet>`.
    V3,
    /// OpenSim 4.x: a `<JointSet>` whose joints connect frames through socket paths.
    V4,
}

#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// Make any entry of [`Report::unsupported`] an error, which lists them all, grouped by
    /// element type with counts ([`Report::unsupported_by_element`]), at the first one's line.
    pub strict: bool,
    /// OpenSim 4.x, when it loads a 3.x file, rounds every joint's `location_in_parent`,
    /// `orientation_in_parent`, `location` and `orientation`, and every body's `inertia_xx` ..
    /// `inertia_yz`, to 6 significant digits (measured with 4.6: 0.071295528 becomes 0.0712955,
    /// 1.57079633 becomes 1.5708; masses, centres of mass, axes and functions keep full
    /// precision). Off by default, so the file's values are used as OpenSim 3.x used them; on,
    /// the model reproduces OpenSim 4.x. No effect on 4.x files.
    pub round_like_opensim4_upgrade: bool,
    /// How wrapped path segments are computed (see `cadence_model::wrap`): the geodesic
    /// (default; smooth, for optimisation) or OpenSim 4.6's approximations (for comparison).
    pub wrap_algorithm: cadence_model::wrap::WrapAlgorithm,
}

/// What a model coordinate is in OpenSim terms, parallel to `Multibody::coordinates`.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateInfo {
    pub name: String,
    pub motion_type: MotionType,
    pub joint: String,
    /// Line of its `<Coordinate>` element (`None` if OpenSim would create it).
    pub line: Option<usize>,
}

/// A joint as written in the file, parallel to `Multibody::joints`.
#[derive(Clone, Debug, PartialEq)]
pub struct JointInfo {
    pub name: String,
    /// OpenSim's type (`CustomJoint`, `GimbalJoint`, ...), finer than `JointKind`.
    pub opensim_type: String,
    pub line: usize,
}

#[derive(Clone, Debug)]
pub struct OsimModel {
    pub name: String,
    pub file: PathBuf,
    /// The `Version` attribute of `<OpenSimDocument>` (30000, 40000, ...).
    pub version: u32,
    pub dialect: Dialect,
    pub multibody: Multibody,
    /// Coordinate names in model order (the order of `multibody.coordinates`: joints in tree
    /// order, each joint's coordinates as listed). OpenSim's own state order may differ: set and
    /// compare states by name.
    pub coordinate_names: Vec<String>,
    pub coordinates: Vec<CoordinateInfo>,
    pub joints: Vec<JointInfo>,
    /// Muscles of the ForceSet, in file order, with their paths.
    pub muscles: Vec<OsimMuscle>,
    /// The other forces of the ForceSet.
    pub forces: Vec<OsimForce>,
    pub constraints: Vec<OsimConstraint>,
    /// The ControllerSet's prescribed controllers.
    pub controllers: Vec<OsimController>,
    /// Metabolics probes of the ProbeSet (Umberger 2010, Bhargava 2004), as the file gives them.
    pub probes: Vec<MetabolicsProbe>,
    /// Names of the wrap objects on the bodies, in file order.
    pub wrap_objects: Vec<String>,
    pub report: Report,
}

pub fn read_osim(path: impl AsRef<Path>, options: &ReadOptions) -> Result<OsimModel, Error> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    parse_osim(&text, path, options)
}

/// The `Version` attributes of `<OpenSimDocument>` the reader accepts: OpenSim 1.9.1 (10901) to
/// 4.x. Files before 3.0 are read as OpenSim 4.6 upgrades them (see [`parse_osim`]); OpenSim
/// refuses files older than 10901 ("save it in OpenSim 3.3 to upgrade"), and so does the reader.
pub const SUPPORTED_VERSIONS: std::ops::RangeInclusive<u32> = 10901..=49999;

/// Read model text; `path` names the file in errors and in [`OsimModel::file`].
///
/// As OpenSim 4.6 reads a file:
/// - element names with colons (`<HuntCrossleyForce::ContactParametersSet>`) are names, not
///   XML namespace prefixes;
/// - an empty property element (`<x></x>`, `<x/>`) is unset and keeps its default, except the
///   body inertias and joint placements of a pre-4.0 file, which OpenSim's upgrade reads as
///   numbers and refuses when empty (so does this reader);
/// - a file before 3.0 (Version 10901 to 29999) is read with the renames of OpenSim's upgrade:
///   up to 20301 a muscle's `MusclePointSet`/`MuscleWrapSet` (in a `GeometryPath` or in the
///   muscle itself) and `pennation_angle`; up to 20001 a ConditionalPathPoint's `coordinates`;
///   before 30000 a MovingPathPoint's `XAttachment`/`YAttachment`/`ZAttachment`. Older files are
///   refused, as OpenSim refuses them; so is a model-level `<JointSet>` in a pre-4.0 file, and a
///   BodySet none of whose bodies a joint connects.
pub fn parse_osim(text: &str, path: &Path, options: &ReadOptions) -> Result<OsimModel, Error> {
    let x = Xml::new(path, text);
    xml::check_depth(text).map_err(|(pos, m)| Error::at_line(path, x.line_at(pos), m))?;
    let escaped = xml::escape_colons(text);
    let text = escaped.as_deref().unwrap_or(text);
    let opts = roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() };
    let doc = roxmltree::Document::parse_with_options(text, opts)
        .map_err(|e| {
            // Names in the message as the file writes them.
            let mut m = e.to_string();
            if escaped.is_some() {
                m = m.split('\'').enumerate().map(|(i, part)| if i % 2 == 1 { xml::restore_colons(part) } else { part.to_string() }).collect::<Vec<_>>().join("'");
            }
            Error::new(path, Some(e.pos().row as usize), None, format!("not well-formed XML: {m}"))
        })?;
    let root = doc.root_element();
    if root.tag_name().name() != "OpenSimDocument" {
        return Err(x.err(root, "expected <OpenSimDocument> as the root element"));
    }
    let version_text = root.attribute("Version").ok_or_else(|| x.err(root, "missing Version attribute"))?;
    let version: u32 = version_text
        .trim()
        .parse()
        .map_err(|_| x.err(root, format!("Version must be an integer such as 30000 or 40000, found '{version_text}'")))?;
    if !SUPPORTED_VERSIONS.contains(&version) {
        let age = if version < *SUPPORTED_VERSIONS.start() {
            "older than OpenSim 1.9.1, which OpenSim 4.6 refuses too (open and save it in OpenSim 3.3 to upgrade it)"
        } else {
            "newer than OpenSim 4.x"
        };
        return Err(x.err(
            root,
            format!(
                "Version=\"{version}\" is {age}: supported are Version {} to {} \
                 (2xxxx for OpenSim 2.x, 30000 for 3.x, 305xx for 4.0 prereleases, 40000 and up for 4.x)",
                SUPPORTED_VERSIONS.start(),
                SUPPORTED_VERSIONS.end()
            ),
        ));
    }
    let model = x.required(root, "Model")?;
    // 305xx are OpenSim 4.0 prereleases: from 30505 on, joints are in a JointSet as in 4.x.
    let dialect = if version >= 40000 || (version >= 30500 && Xml::child(model, "JointSet").is_some()) { Dialect::V4 } else { Dialect::V3 };
    if dialect == Dialect::V3 {
        // A file of the 4.x layout labelled 3.x or older: OpenSim 4.6 fails on it too (its
        // upgrade looks for each body's <Joint>), so it is refused here, not read as 0 bodies.
        if let Some(js) = Xml::child(model, "JointSet").filter(|js| set_objects(*js).next().is_some()) {
            return Err(x.err(
                js,
                format!(
                    "a model-level <JointSet> (the OpenSim 4 layout) in a Version=\"{version}\" file: before 4.0 each joint \
                     is inside its child body's <Joint>, and OpenSim 4.6 cannot read this file either; if the file is in the \
                     4.x layout, set Version=\"40000\""
                ),
            ));
        }
    }
    let mut report = Report::default();
    let gravity = x.fixed(model, "gravity", Some([0.0, -9.80665, 0.0]))?;
    let bodies = bodies::read_bodies(&x, model, dialect, options, &mut report)?;
    let joints = joints::read_joints(&x, model, dialect, options, &mut report)?;
    let defined_bodies: Vec<N> = bodies.iter().map(|b| b.node).collect();
    let tree = assemble(&x, gravity, bodies, joints, &mut report)?;
    if let (Some(first), 1) = (defined_bodies.first(), tree.multibody.bodies.len()) {
        return Err(x.err(
            *first,
            format!(
                "none of the {} bodies of the BodySet is connected to ground by a joint, so the model would have no bodies \
                 (expected each body's joint: in {})",
                defined_bodies.len(),
                match dialect {
                    Dialect::V3 => "its <Joint> element, with <parent_body>".to_string(),
                    Dialect::V4 if defined_bodies.iter().any(|b| Xml::child(*b, "Joint").is_some_and(|j| Xml::elements(j).next().is_some())) => format!(
                        "the model's <JointSet>; the bodies hold <Joint> elements, the layout before 4.0: is Version=\"{version}\" right?"
                    ),
                    Dialect::V4 => "the model's <JointSet>, with socket_parent_frame and socket_child_frame".to_string(),
                }
            ),
        ));
    }
    let wraps = paths::read_wrap_objects(&x, model, dialect, &tree.multibody, &mut report)?;
    let ctx = paths::PathContext { x: &x, model, dialect, version, mb: &tree.multibody, wraps: &wraps, algorithm: options.wrap_algorithm };
    let motion: Vec<MotionType> = tree.coordinates.iter().map(|c| c.motion_type).collect();
    let forces = forces::read_forces(&ctx, &motion, &mut report)?;
    let constraints = constraints::read_constraints(&ctx, &mut report)?;
    let controllers = controllers::read_controllers(&x, model, dialect, &mut report)?;
    note_model_elements(&x, model, &mut report);
    if escaped.is_some() {
        for n in report.unsupported.iter_mut().chain(&mut report.ignored).chain(&mut report.warnings) {
            n.element = xml::restore_colons(&n.element);
        }
    }
    if options.strict {
        if let Some(first) = report.unsupported.first() {
            return Err(Error::new(
                path,
                Some(first.line),
                None,
                format!("unsupported (strict mode): {}", report.unsupported_by_element()),
            ));
        }
    }
    Ok(OsimModel {
        name: model.attribute("name").unwrap_or("").to_string(),
        file: path.to_path_buf(),
        version,
        dialect,
        coordinate_names: tree.coordinates.iter().map(|c| c.name.clone()).collect(),
        coordinates: tree.coordinates,
        joints: tree.joints,
        multibody: tree.multibody,
        muscles: forces.muscles,
        forces: forces.forces,
        constraints,
        controllers,
        probes: forces.probes,
        wrap_objects: wraps.order,
        report,
    })
}

/// What OpenSim 4's upgrade of a 3.x file does to some values: it prints them with C++'s default
/// stream precision.
fn six_significant_digits(v: f64) -> f64 {
    format!("{v:.5e}").parse().unwrap_or(v)
}

struct Tree {
    multibody: Multibody,
    coordinates: Vec<CoordinateInfo>,
    joints: Vec<JointInfo>,
}

/// Add the bodies parent-first, whatever order the file lists the joints in.
fn assemble(x: &Xml, gravity: [f64; 3], bodies: Vec<BodySpec>, joints: Vec<JointSpec>, report: &mut Report) -> Result<Tree, Error> {
    let by_name: HashMap<&str, usize> = bodies.iter().enumerate().map(|(i, b)| (b.body.name.as_str(), i)).collect();
    let mut child_of: HashMap<&str, &JointSpec> = HashMap::new();
    for j in &joints {
        let check = |r: &BodyRef, which: &str| match r {
            BodyRef::Named(n) if !by_name.contains_key(n.as_str()) => {
                Err(x.err(j.node, format!("{which} body '{n}' is not in the BodySet")))
            }
            _ => Ok(()),
        };
        check(&j.parent.body, "parent")?;
        check(&j.child.body, "child")?;
        let BodyRef::Named(child) = &j.child.body else {
            return Err(x.err(j.node, "the child frame is on ground; joints with ground as child are not supported"));
        };
        if j.parent.body == j.child.body {
            return Err(x.err(j.node, format!("connects body '{child}' to itself")));
        }
        if let Some(prev) = child_of.insert(child, j) {
            return Err(x.err(
                j.node,
                format!(
                    "body '{child}' is already the child of joint '{}' (line {}); closed loops are not supported",
                    prev.name,
                    x.line(prev.node)
                ),
            ));
        }
    }
    let mut mb = Multibody::new(gravity);
    let mut index: HashMap<BodyRef, usize> = HashMap::from([(BodyRef::Ground, GROUND)]);
    let mut coordinates = vec![];
    let mut infos = vec![];
    let mut pending: Vec<Option<JointSpec>> = joints.into_iter().map(Some).collect();
    // Each step adds the first joint in file order whose parent is placed, so a file listed
    // parent-first keeps its order.
    while let Some(slot) = pending.iter_mut().find(|s| s.as_ref().is_some_and(|j| index.contains_key(&j.parent.body))) {
        let j = slot.take().expect("found above");
        let parent = index[&j.parent.body];
        let BodyRef::Named(child_name) = &j.child.body else { unreachable!("checked in the first pass") };
        let body = bodies[by_name[child_name.as_str()]].body.clone();
        let first = mb.nq();
        for c in &j.coords {
            coordinates.push(CoordinateInfo {
                name: c.coordinate.name.clone(),
                motion_type: c.motion_type,
                joint: j.name.clone(),
                line: c.node.map(|n| x.line(n)),
            });
        }
        infos.push(JointInfo { name: j.name.clone(), opensim_type: j.opensim_type.clone(), line: x.line(j.node) });
        let joint = Joint {
            name: j.name.clone(),
            kind: j.kind,
            parent,
            child: 0,
            parent_offset: j.parent.offset,
            child_offset: j.child.offset,
            axes: j
                .axes
                .into_iter()
                .map(|a| JointAxis { motion: a.motion, axis: a.axis, coordinate: a.coordinate.map(|c| first + c), function: a.function })
                .collect(),
            // Filled in by Multibody::add_body.
            child_in_frame: cadence_model::spatial::Transform::identity(),
        };
        let coords = j.coords.into_iter().map(|c| c.coordinate).collect();
        let child = mb.add_body(body, joint, coords).map_err(|e| x.err(j.node, e.0))?;
        index.insert(j.child.body.clone(), child);
    }
    if let Some(j) = pending.iter().flatten().next() {
        return Err(x.err(
            j.node,
            format!("parent body '{}' is not connected to ground through the other joints", j.parent.body),
        ));
    }
    for b in &bodies {
        if !index.contains_key(&BodyRef::Named(b.body.name.clone())) {
            report.unsupported.push(Note {
                element: "Body".into(),
                name: b.body.name.clone(),
                line: x.line(b.node),
                note: "no joint connects it to the model (OpenSim would add a free joint); left out".into(),
            });
        }
    }
    Ok(Tree { multibody: mb, coordinates, joints: infos })
}

/// Model properties that carry no dynamics, or that `bodies`/`joints`/`forces`/`constraints`
/// read (contact geometry is read through the forces that use it).
const READ_OR_DESCRIPTIVE: [&str; 16] = [
    "ForceSet",
    "ConstraintSet",
    "ControllerSet",
    "ProbeSet",
    "ContactGeometrySet",
    "Ground",
    "gravity",
    "BodySet",
    "JointSet",
    "credits",
    "publications",
    "length_units",
    "force_units",
    "assembly_accuracy",
    "defaults",
    "validationLog",
];

/// Sets whose elements are not read.
const NOT_YET_READ: [&str; 3] = ["MarkerSet", "ComponentSet", "components"];

fn note_model_elements(x: &Xml, model: N, report: &mut Report) {
    for e in Xml::elements(model) {
        let tag = e.tag_name().name();
        if READ_OR_DESCRIPTIVE.contains(&tag) {
            continue;
        }
        if NOT_YET_READ.contains(&tag) {
            let items: Vec<N> = if tag == "components" { Xml::elements(e).collect() } else { set_objects(e).collect() };
            for item in items {
                // Offset frames are read where a joint refers to them, forces by `forces`.
                if item.tag_name().name() == "PhysicalOffsetFrame" || (tag == "components" && forces::is_read_force(item.tag_name().name())) {
                    continue;
                }
                report.ignored.push(Note {
                    element: item.tag_name().name().to_string(),
                    name: item.attribute("name").unwrap_or("").to_string(),
                    line: x.line(item),
                    note: format!("in {tag}, not read yet"),
                });
            }
            continue;
        }
        report.unsupported.push(Note {
            element: tag.to_string(),
            name: e.attribute("name").unwrap_or("").to_string(),
            line: x.line(e),
            note: "unknown model element, not read".into(),
        });
    }
}

impl OsimModel {
    /// The model as `cadence_model` represents it: the multibody tree, the muscles (each with
    /// its own force model, see [`OsimMuscle::to_muscle`]), the other forces, point and weld
    /// constraints and coordinate couplers. Disabled forces and constraints are left out; what
    /// the reader could not represent is in [`OsimModel::report`].
    pub fn to_model(&self) -> Result<cadence_model::model::Model, Error> {
        let err = |m: String| Error::new(&self.file, None, None, m);
        let mut muscles = vec![];
        for m in self.muscles.iter().filter(|m| m.applies_force) {
            muscles.push(m.to_muscle().map_err(|e| Error::new(&self.file, Some(m.line), Some(format!("<{} name=\"{}\">", m.opensim_type, m.name)), e))?);
        }
        let mut model = cadence_model::model::Model {
            name: self.name.clone(),
            multibody: self.multibody.clone(),
            muscles,
            constraints: vec![],
            crank: None,
            forces: self.forces.iter().filter(|f| f.applies_force).map(|f| f.element.clone()).collect(),
            coordinate_couplers: vec![],
            welds: vec![], points_on_lines: vec![],
            metabolics: vec![],
            prescribed_controls: self
                .controllers
                .iter()
                .filter(|c| c.enabled)
                .flat_map(|c| c.controls.iter().map(|(a, f)| cadence_model::model::PrescribedControl { controller: c.name.clone(), actuator: a.clone(), function: f.clone() }))
                .collect(),
        };
        for p in self.probes.iter().filter(|p| p.active()) {
            let m = p.to_metabolics(&model.muscles).map_err(|e| Error::new(&self.file, Some(p.line), Some(format!("<{} name=\"{}\">", p.opensim_type, p.name)), e))?;
            model.metabolics.push(m);
        }
        for c in self.controllers.iter().filter(|c| c.enabled) {
            for (a, _) in &c.controls {
                if !model.muscles.iter().any(|m| &m.name == a) && !model.forces.iter().any(|f| f.is_actuator() && f.name() == a) {
                    return Err(Error::new(
                        &self.file,
                        Some(c.line),
                        Some(format!("<{} name=\"{}\">", c.opensim_type, c.name)),
                        format!("controller '{}' sets the control of '{a}', which is not a muscle or an actuator of the model (or it is disabled)", c.name),
                    ));
                }
            }
        }
        for c in self.constraints.iter().filter(|c| c.enforced) {
            match &c.kind {
                ConstraintKind::Point(p) => model.constraints.push(p.clone()),
                ConstraintKind::Weld(w) => model.welds.push(w.clone()),
                ConstraintKind::CoordinateCoupler(k) => model.coordinate_couplers.push(k.clone()),
                ConstraintKind::PointOnLine(k) => model.points_on_lines.push(k.clone()),
            }
        }
        model.validate().map_err(err)?;
        Ok(model)
    }
}

/// Coordinate values (and speeds, if the table has them) taken from a table by name.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateTrajectories {
    pub time: Vec<f64>,
    /// `q[c][i]`: coordinate `c` (model order) at `time[i]`, radians or metres.
    pub q: Vec<Vec<f64>>,
    /// Same layout; `None` when the table has no speed columns.
    pub qd: Option<Vec<Vec<f64>>>,
}

impl OsimModel {
    /// Pick each coordinate's column out of a states or motion table by name, whatever the
    /// column order. Values are `name` or `/jointset/<joint>/<name>/value`; speeds are
    /// `name_u` (OpenSim 3), `name_speed` or `/jointset/<joint>/<name>/speed`. A table in degrees
    /// has its Rotational coordinates converted to radians; Coupled ones are left as they are,
    /// as OpenSim 4.6 does (`SimbodyEngine::convertDegreesToRadians`).
    pub fn coordinate_trajectories(&self, table: &crate::storage::Table) -> Result<CoordinateTrajectories, String> {
        let find = |names: &[String]| names.iter().find_map(|n| table.column(n));
        let to_si = |c: &CoordinateInfo, col: &[f64]| -> Vec<f64> {
            let degrees = table.in_degrees && c.motion_type == MotionType::Rotational;
            col.iter().map(|v| if degrees { v.to_radians() } else { *v }).collect()
        };
        let mut q = vec![];
        let mut qd = vec![];
        for c in &self.coordinates {
            let path = format!("/jointset/{}/{}", c.joint, c.name);
            let value = find(&[c.name.clone(), format!("{path}/value")])
                .ok_or_else(|| format!("table '{}' has no column for coordinate '{}' (tried '{}' and '{path}/value')", table.name, c.name, c.name))?;
            q.push(to_si(c, value));
            if let Some(speed) = find(&[format!("{}_u", c.name), format!("{}_speed", c.name), format!("{path}/speed")]) {
                qd.push(to_si(c, speed));
            }
        }
        let qd = match qd.len() {
            0 => None,
            n if n == q.len() => Some(qd),
            n => return Err(format!("table '{}' has speed columns for {n} of the {} coordinates", table.name, q.len())),
        };
        Ok(CoordinateTrajectories { time: table.time.clone(), q, qd })
    }
}
