//! Bodies: mass, centre of mass and inertia about the centre of mass, in the body frame.

use super::report::{Note, Report};
use super::xml::{set_objects, Names, Xml, N};
use super::{six_significant_digits, Dialect, ReadOptions};
use crate::error::Error;
use cadence_model::multibody::Body;

pub struct BodySpec<'b, 'i> {
    pub node: N<'b, 'i>,
    pub body: Body,
}

/// The bodies of `<BodySet>`, without ground (a 3.x file lists ground as a body named `ground`).
pub fn read_bodies<'b, 'i>(
    x: &Xml,
    model: N<'b, 'i>,
    dialect: Dialect,
    options: &ReadOptions,
    report: &mut Report,
) -> Result<Vec<BodySpec<'b, 'i>>, Error> {
    let Some(set) = Xml::child(model, "BodySet") else { return Ok(vec![]) };
    let mut out: Vec<BodySpec> = vec![];
    let mut names = Names::new("body");
    for node in set_objects(set) {
        if node.tag_name().name() != "Body" {
            return Err(x.err(node, "expected a <Body> in the BodySet"));
        }
        let name = x.name(node)?;
        if dialect == Dialect::V3 && name == "ground" {
            continue;
        }
        names.claim(x, node, name)?;
        // OpenSim leaves a missing mass NaN and refuses the model, so it is required here too.
        let mass = x.scalar(node, "mass", None)?;
        if mass < 0.0 {
            return Err(x.err(node, format!("mass must be >= 0, found {mass}")));
        }
        let com = x.fixed(node, "mass_center", Some([0.0; 3]))?;
        let inertia = match dialect {
            // xx yy zz xy xz yz, the order Multibody uses too.
            Dialect::V4 => x.fixed(node, "inertia", Some([0.0; 6]))?,
            Dialect::V3 => {
                let mut i = [0.0; 6];
                for (k, tag) in ["inertia_xx", "inertia_yy", "inertia_zz", "inertia_xy", "inertia_xz", "inertia_yz"].iter().enumerate() {
                    x.not_empty_in_upgrade(node, tag)?;
                    i[k] = x.scalar(node, tag, Some(0.0))?;
                }
                if options.round_like_opensim4_upgrade {
                    i.iter_mut().for_each(|v| *v = six_significant_digits(*v));
                }
                i
            }
        };
        note_body_components(x, node, report);
        out.push(BodySpec { node, body: Body::new(name, mass, com, inertia) });
    }
    Ok(out)
}

/// Non-frame components of a body are not read (wrap objects are read by `paths`).
fn note_body_components(x: &Xml, body: N, report: &mut Report) {
    let body_name = body.attribute("name").unwrap_or("");
    let lists = Xml::child(body, "components").into_iter().flat_map(Xml::elements);
    for c in lists {
        if c.tag_name().name() == "PhysicalOffsetFrame" {
            continue;
        }
        report.ignored.push(Note {
            element: c.tag_name().name().to_string(),
            name: c.attribute("name").unwrap_or("").to_string(),
            line: x.line(c),
            note: format!("on body '{body_name}'"),
        });
    }
}
