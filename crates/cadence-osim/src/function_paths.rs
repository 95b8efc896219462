//! OpenSim `FunctionBasedPath` sets (a `Set_FunctionBasedPath_` file, as Moco's
//! `ModOpReplacePathsWithFunctionBasedPaths` reads): per muscle (`/forceset/<name>`), the
//! coordinates its length depends on and the length as a `MultivariatePolynomialFunction`.
//! Explicit moment-arm and lengthening-speed functions are refused (Cadence derives both from the
//! length, as OpenSim does when they are absent).

use crate::error::{Error, Result};
use crate::osim::xml::{set_objects, Xml};
use cadence_model::model::Model;
use cadence_model::path_function::{FunctionPath, MultivariatePolynomial};
use std::path::Path;

/// Read `path` and replace the named muscles' paths in `model` (coordinates found by name, the
/// last part of each `coordinate_paths` entry). Returns how many paths were replaced.
pub fn apply_function_based_paths(model: &mut Model, path: &Path) -> Result<usize> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| Error::file(path, format!("not well-formed XML: {e}")))?;
    let x = Xml::new(path, &text);
    let root = doc.root_element();
    let set = if root.tag_name().name().starts_with("Set") { root } else { Xml::elements(root).next().ok_or_else(|| x.err(root, "expected a Set of FunctionBasedPath"))? };
    let mut count = 0;
    for f in set_objects(set) {
        if f.tag_name().name() != "FunctionBasedPath" {
            return Err(x.err(f, "expected <FunctionBasedPath>"));
        }
        let name = x.name(f)?;
        let muscle = name.rsplit('/').next().unwrap_or(name);
        let m = model.muscle_index(muscle).ok_or_else(|| x.err(f, format!("the model has no muscle '{muscle}'")))?;
        for tag in ["moment_arm_functions", "lengthening_speed_function"] {
            if Xml::child(f, tag).is_some_and(|c| Xml::elements(c).next().is_some()) {
                return Err(x.err(f, format!("<{tag}> is not supported: Cadence derives it from <length_function>")));
            }
        }
        let coords_text = Xml::text(f, "coordinate_paths").ok_or_else(|| x.err(f, "missing <coordinate_paths>"))?;
        let mut coordinates = vec![];
        for c in coords_text.split_whitespace() {
            let cname = c.rsplit('/').next().unwrap_or(c);
            coordinates.push(model.multibody.coordinate_index(cname).ok_or_else(|| x.err(f, format!("coordinate '{c}' is not in the model")))?);
        }
        let lf = x.required(f, "length_function")?;
        let poly = Xml::elements(lf).next().ok_or_else(|| x.err(lf, "<length_function> is empty"))?;
        if poly.tag_name().name() != "MultivariatePolynomialFunction" {
            return Err(x.err(poly, "only MultivariatePolynomialFunction lengths are supported"));
        }
        let coefficients = x.numbers(poly, "coefficients")?.ok_or_else(|| x.err(poly, "missing <coefficients>"))?;
        let dimension = x.scalar(poly, "dimension", None)? as usize;
        let order = x.scalar(poly, "order", None)? as u32;
        if dimension != coordinates.len() {
            return Err(x.err(poly, format!("<dimension> is {dimension} but <coordinate_paths> names {} coordinates", coordinates.len())));
        }
        let length = MultivariatePolynomial::new(dimension, order, coefficients).map_err(|e| x.err(poly, e))?;
        model.muscles[m].path.function = Some(FunctionPath { coordinates, length });
        count += 1;
    }
    Ok(count)
}
