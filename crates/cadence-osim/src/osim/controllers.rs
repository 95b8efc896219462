//! The `ControllerSet`: `PrescribedController`, each of its actuators' control a function of
//! time. 4.x lists the actuators in `socket_actuators` (component paths), 3.x in
//! `actuator_list` (names); the `ControlFunctions` function set holds one function per
//! actuator, in that order (as OpenSim 4.6 writes it). A controller that is switched off (3.x
//! `isDisabled`, 4.x `enabled` false) is read and marked. A controls file and other controller
//! types are listed in [`Report::unsupported`].

use super::functions::parse_function;
use super::report::{Note, Report};
use super::xml::{set_objects, Xml, N};
use super::Dialect;
use crate::error::Error;
use cadence_model::function::Function1;

#[derive(Clone, Debug)]
pub struct OsimController {
    pub name: String,
    pub opensim_type: String,
    pub line: usize,
    pub enabled: bool,
    /// (actuator name, its control as a function of time).
    pub controls: Vec<(String, Function1)>,
}

pub fn read_controllers(x: &Xml, model: N, dialect: Dialect, report: &mut Report) -> Result<Vec<OsimController>, Error> {
    let mut out = vec![];
    for node in Xml::child(model, "ControllerSet").into_iter().flat_map(set_objects) {
        let tag = node.tag_name().name();
        let name = x.name(node)?.to_string();
        let unsupported = |report: &mut Report, note: String| report.unsupported.push(Note { element: tag.into(), name: name.clone(), line: x.line(node), note });
        if tag != "PrescribedController" {
            unsupported(report, "controller type not supported (PrescribedController is): its actuators' controls are left free".into());
            continue;
        }
        let enabled = match dialect {
            Dialect::V3 => !x.boolean(node, "isDisabled", false)?,
            Dialect::V4 => x.boolean(node, "enabled", true)? && !x.boolean(node, "isDisabled", false)?,
        };
        if !enabled {
            report.warnings.push(Note { element: tag.into(), name: name.clone(), line: x.line(node), note: "not enabled in the file; read but inactive".into() });
        }
        if Xml::text(node, "controls_file").is_some_and(|f| !f.is_empty()) {
            unsupported(report, "controls from a controls_file are not read: its actuators' controls are left free".into());
            continue;
        }
        let (list_tag, list) = match (Xml::child(node, "socket_actuators"), Xml::child(node, "actuator_list")) {
            (Some(s), _) => ("socket_actuators", s),
            (None, Some(l)) => ("actuator_list", l),
            (None, None) => return Err(x.err(node, "missing <socket_actuators> (or 3.x <actuator_list>): the actuators it controls")),
        };
        let actuators: Vec<String> = list.text().unwrap_or("").split_whitespace().map(|p| p.rsplit('/').next().unwrap_or(p).to_string()).collect();
        let set = Xml::elements(node).find(|c| c.tag_name().name() == "FunctionSet");
        let functions: Vec<N> = set.into_iter().flat_map(set_objects).collect();
        if functions.len() != actuators.len() {
            return Err(x.err_in(
                node,
                set.unwrap_or(list),
                format!("{} actuators in <{list_tag}> but {} control functions in <FunctionSet>: expected one function per actuator, in the same order", actuators.len(), functions.len()),
            ));
        }
        let mut controls = vec![];
        for (a, f) in actuators.into_iter().zip(functions) {
            controls.push((a, parse_function(x, f)?));
        }
        out.push(OsimController { name, opensim_type: tag.to_string(), line: x.line(node), enabled, controls });
    }
    Ok(out)
}
