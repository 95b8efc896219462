//! OpenSim 4 component paths and frames.
//!
//! A component is an element with an upper-case tag and a `name`; property elements (lower-case
//! tags such as `objects`, `frames`, `components`) only hold them. Socket paths are relative to the
//! component that owns the socket (`..` is its owner), or absolute from the model (`/bodyset/femur`).
//! A `PhysicalOffsetFrame` sits at `translation` and body-fixed XYZ `orientation` in the frame its
//! `socket_parent` names, which may itself be an offset frame.

use super::report::{Note, Report};
use super::xml::{Xml, N};
use crate::error::Error;
use cadence_model::spatial::Transform;

/// The body a frame is fixed to.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum BodyRef {
    Ground,
    Named(String),
}

impl std::fmt::Display for BodyRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BodyRef::Ground => f.write_str("ground"),
            BodyRef::Named(n) => f.write_str(n),
        }
    }
}

/// A frame as the body it is fixed to and its placement in that body.
#[derive(Clone, Debug)]
pub struct FrameRef {
    pub body: BodyRef,
    pub offset: Transform<f64>,
}

fn is_component(n: N) -> bool {
    n.is_element() && n.attribute("name").is_some() && n.tag_name().name().starts_with(char::is_uppercase)
}

fn parent_component<'b, 'i>(model: N<'b, 'i>, n: N<'b, 'i>) -> Option<N<'b, 'i>> {
    n.ancestors().skip(1).find(|a| *a == model || is_component(*a))
}

/// Direct subcomponent `name` of `n`, looking through property elements.
fn child_component<'b, 'i>(n: N<'b, 'i>, name: &str) -> Option<N<'b, 'i>> {
    for c in Xml::elements(n) {
        if is_component(c) {
            if c.attribute("name") == Some(name) {
                return Some(c);
            }
        } else if let Some(found) = child_component(c, name) {
            return Some(found);
        }
    }
    None
}

fn resolve<'b, 'i>(model: N<'b, 'i>, from: N<'b, 'i>, path: &str) -> Option<N<'b, 'i>> {
    let mut cur = if path.starts_with('/') { model } else { from };
    for step in path.split('/') {
        cur = match step {
            "" | "." => cur,
            ".." => parent_component(model, cur)?,
            name => child_component(cur, name)?,
        };
    }
    Some(cur)
}

const FRAME_TAGS: [&str; 3] = ["Ground", "Body", "PhysicalOffsetFrame"];

/// Every frame component with this name (for socket paths that are bare names from old files).
fn frames_named<'b, 'i>(model: N<'b, 'i>, name: &str) -> Vec<N<'b, 'i>> {
    model
        .descendants()
        .filter(|d| is_component(*d) && d.attribute("name") == Some(name) && FRAME_TAGS.contains(&d.tag_name().name()))
        .collect()
}

pub struct Frames<'b, 'i> {
    pub model: N<'b, 'i>,
}

impl<'b, 'i> Frames<'b, 'i> {
    /// The frame that socket property `socket` of component `owner` connects to.
    pub fn socket(&self, x: &Xml, owner: N<'b, 'i>, socket: &str, report: &mut Report) -> Result<FrameRef, Error> {
        self.socket_depth(x, owner, socket, report, 0)
    }

    fn socket_depth(&self, x: &Xml, owner: N<'b, 'i>, socket: &str, report: &mut Report, depth: usize) -> Result<FrameRef, Error> {
        let prop = x.required(owner, socket)?;
        let path = prop.text().unwrap_or("").trim();
        if path.is_empty() {
            return Err(x.err_in(owner, prop, "empty socket: expected the path of a frame"));
        }
        let target = match resolve(self.model, owner, path) {
            Some(t) => t,
            None => {
                let candidates = if path.contains('/') { vec![] } else { frames_named(self.model, path) };
                match candidates.as_slice() {
                    [one] => {
                        report.warnings.push(Note {
                            element: owner.tag_name().name().to_string(),
                            name: owner.attribute("name").unwrap_or("").to_string(),
                            line: x.line(prop),
                            note: format!("{socket} '{path}' is not a path from here; used the only frame of that name (line {})", x.line(*one)),
                        });
                        *one
                    }
                    _ => {
                        return Err(x.err_in(
                            owner,
                            prop,
                            format!("no frame at path '{path}' (relative paths start at {})", Xml::describe(owner)),
                        ))
                    }
                }
            }
        };
        match target.tag_name().name() {
            "Ground" => Ok(FrameRef { body: BodyRef::Ground, offset: Transform::identity() }),
            "Body" => Ok(FrameRef { body: BodyRef::Named(x.name(target)?.to_string()), offset: Transform::identity() }),
            "PhysicalOffsetFrame" => {
                if depth > 32 {
                    return Err(x.err(target, "offset frames refer to each other in a cycle"));
                }
                let parent = self.socket_depth(x, target, "socket_parent", report, depth + 1)?;
                let local = Transform::from_xyz(
                    x.fixed(target, "translation", Some([0.0; 3]))?,
                    x.fixed(target, "orientation", Some([0.0; 3]))?,
                );
                Ok(FrameRef { body: parent.body, offset: parent.offset.compose(&local) })
            }
            other => Err(x.err_in(
                owner,
                prop,
                format!("'{path}' is a {other} (line {}), expected a Body, Ground or PhysicalOffsetFrame", x.line(target)),
            )),
        }
    }
}
