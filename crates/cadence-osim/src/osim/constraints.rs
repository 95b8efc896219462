//! The `ConstraintSet`: `WeldConstraint`, `PointConstraint`, `CoordinateCouplerConstraint` and
//! `PointOnLineConstraint`.
//!
//! OpenSim 3.x names the bodies (`body_1`, `body_2`) with `location_body_*` /
//! `orientation_body_*`; 4.x uses `socket_frame1`/`socket_frame2` (weld) or
//! `socket_body_1`/`socket_body_2` (point). A constraint that is switched off (3.x
//! `isDisabled`, 4.x `isEnforced` false) is read and marked. Other constraint types change the
//! dynamics and are listed in [`Report::unsupported`].

use super::functions::function_property;
use super::paths::PathContext;
use super::report::{Note, Report};
use super::xml::{set_objects, Xml};
use super::Dialect;
use crate::error::Error;
use cadence_model::constraint::{CoordinateCoupler, PointOnLineConstraint, WeldConstraint};
use cadence_model::multibody::PointConstraint;
use cadence_model::spatial::{Transform, Vec3};

#[derive(Clone, Debug)]
pub enum ConstraintKind {
    Weld(WeldConstraint),
    /// Three ground directions (x, y, z), as OpenSim's PointConstraint holds all three.
    Point(PointConstraint),
    CoordinateCoupler(CoordinateCoupler),
    PointOnLine(PointOnLineConstraint),
}

#[derive(Clone, Debug)]
pub struct OsimConstraint {
    pub kind: ConstraintKind,
    pub opensim_type: String,
    pub line: usize,
    pub enforced: bool,
}

impl OsimConstraint {
    pub fn name(&self) -> &str {
        match &self.kind {
            ConstraintKind::Weld(c) => &c.name,
            ConstraintKind::Point(c) => &c.name,
            ConstraintKind::CoordinateCoupler(c) => &c.name,
            ConstraintKind::PointOnLine(c) => &c.name,
        }
    }
}

pub fn read_constraints<'b, 'i>(ctx: &PathContext<'_, 'b, 'i>, report: &mut Report) -> Result<Vec<OsimConstraint>, Error> {
    let x = ctx.x;
    let mut out = vec![];
    for node in Xml::child(ctx.model, "ConstraintSet").into_iter().flat_map(set_objects) {
        let tag = node.tag_name().name();
        let name = x.name(node)?.to_string();
        let enforced = match ctx.dialect {
            Dialect::V3 => !x.boolean(node, "isDisabled", false)?,
            Dialect::V4 => x.boolean(node, "isEnforced", true)? && !x.boolean(node, "isDisabled", false)?,
        };
        if !enforced {
            report.warnings.push(Note { element: tag.into(), name: name.clone(), line: x.line(node), note: "not enforced in the file; read but inactive".into() });
        }
        let placed = |body_tag: &str, socket: &str, loc: &str, ori: Option<&str>, report: &mut Report| -> Result<(usize, Transform<f64>), Error> {
            let (b, offset) = ctx.frame(node, body_tag, socket, report)?;
            let l = x.fixed(node, loc, Some([0.0; 3]))?;
            let o = match ori {
                Some(t) => x.fixed(node, t, Some([0.0; 3]))?,
                None => [0.0; 3],
            };
            Ok((b, offset.compose(&Transform::from_xyz(l, o))))
        };
        let kind = match tag {
            "WeldConstraint" => {
                let (b1, f1, b2, f2) = if ctx.dialect == Dialect::V4 && Xml::child(node, "socket_frame1").is_some() {
                    let (b1, f1) = ctx.frame(node, "body_1", "socket_frame1", report)?;
                    let (b2, f2) = ctx.frame(node, "body_2", "socket_frame2", report)?;
                    (b1, f1, b2, f2)
                } else {
                    let (b1, f1) = placed("body_1", "socket_body_1", "location_body_1", Some("orientation_body_1"), report)?;
                    let (b2, f2) = placed("body_2", "socket_body_2", "location_body_2", Some("orientation_body_2"), report)?;
                    (b1, f1, b2, f2)
                };
                ConstraintKind::Weld(WeldConstraint { name: name.clone(), body1: b1, frame1: f1, body2: b2, frame2: f2 })
            }
            "PointConstraint" => {
                let (b1, f1) = placed("body_1", "socket_body_1", "location_body_1", None, report)?;
                let (b2, f2) = placed("body_2", "socket_body_2", "location_body_2", None, report)?;
                ConstraintKind::Point(PointConstraint {
                    name: name.clone(),
                    body_a: b1,
                    point_a: f1.apply(&Vec3::zero()).0,
                    body_b: b2,
                    point_b: f2.apply(&Vec3::zero()).0,
                    directions: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                })
            }
            "PointOnLineConstraint" => {
                // 4.x sockets `socket_line_body` / `socket_follower_body`; 3.x `line_body` /
                // `follower_body`. The direction is normalised, as Simbody's UnitVec3 does.
                let (lb, lo) = ctx.frame(node, "line_body", "socket_line_body", report)?;
                let (fb, fo) = ctx.frame(node, "follower_body", "socket_follower_body", report)?;
                let dir_node = x.required(node, "line_direction_vec")?;
                let d = x.fixed(node, "line_direction_vec", None)?;
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if !(len > 0.0) || !len.is_finite() {
                    return Err(x.err_in(node, dir_node, format!("the line direction must be a nonzero vector, found {d:?}")));
                }
                let d = lo.rot.mul_vec(&Vec3(d.map(|v| v / len))).0;
                ConstraintKind::PointOnLine(PointOnLineConstraint {
                    name: name.clone(),
                    line_body: lb,
                    line_point: lo.apply(&Vec3(x.fixed(node, "point_on_line", Some([0.0; 3]))?)).0,
                    line_direction: d,
                    follower_body: fb,
                    follower_point: fo.apply(&Vec3(x.fixed(node, "point_on_follower", Some([0.0; 3]))?)).0,
                })
            }
            "CoordinateCouplerConstraint" => {
                let indep_node = x.required(node, "independent_coordinate_names")?;
                let names: Vec<&str> = indep_node.text().unwrap_or("").split_whitespace().collect();
                if names.len() != 1 {
                    report.unsupported.push(Note {
                        element: tag.into(),
                        name: name.clone(),
                        line: x.line(node),
                        note: format!("{} independent coordinates; only couplers with one are supported", names.len()),
                    });
                    continue;
                }
                let coord = |n: &str, el| {
                    ctx.mb.coordinate_index(n).ok_or_else(|| x.err_in(node, el, format!("no coordinate '{n}' in the model")))
                };
                let independent = coord(names[0], indep_node)?;
                let dep_node = x.required(node, "dependent_coordinate_name")?;
                let dependent = coord(dep_node.text().unwrap_or("").trim(), dep_node)?;
                let function = function_property(x, node, "coupled_coordinates_function")?
                    .ok_or_else(|| x.err(node, "missing <coupled_coordinates_function>"))?;
                let c = CoordinateCoupler { name: name.clone(), dependent, independent, function, scale_factor: x.scalar(node, "scale_factor", Some(1.0))? };
                c.validate(ctx.mb).map_err(|e| x.err(node, e))?;
                ConstraintKind::CoordinateCoupler(c)
            }
            _ => {
                report.unsupported.push(Note {
                    element: tag.into(),
                    name: name.clone(),
                    line: x.line(node),
                    note: "constraint type not supported: it is left out of the model".into(),
                });
                continue;
            }
        };
        out.push(OsimConstraint { kind, opensim_type: tag.to_string(), line: x.line(node), enforced });
    }
    Ok(out)
}
