//! `cadence inspect <model.osim> [--strict]`: read an OpenSim model and print what Cadence made
//! of it, including everything the reader could not represent (the report), with line numbers.

use cadence_osim::osim::{ConstraintKind, Dialect, MotionType, MuscleParams, Note, OsimModel};
use cadence_osim::{read_osim, ReadOptions};
use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

/// Read the model and print its summary; `error: ...` and exit 2 if it cannot be read (or, with
/// `strict`, if anything in it is unsupported).
pub fn inspect(path: &Path, strict: bool) -> ExitCode {
    let options = ReadOptions { strict, ..Default::default() };
    match read_osim(path, &options) {
        Ok(model) => {
            print!("{}", summary(&model));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(crate::run::EXIT_BAD_INPUT)
        }
    }
}

fn body_name(m: &OsimModel, i: usize) -> &str {
    m.multibody.bodies.get(i).map(|b| b.name.as_str()).unwrap_or("?")
}

fn coord_name(m: &OsimModel, i: usize) -> &str {
    m.coordinate_names.get(i).map(|s| s.as_str()).unwrap_or("?")
}

fn v3(v: [f64; 3]) -> String {
    format!("({:.6}, {:.6}, {:.6})", v[0], v[1], v[2])
}

fn notes(out: &mut String, title: &str, list: &[Note]) {
    let _ = writeln!(out, "\n{title} ({}):", list.len());
    if list.is_empty() {
        let _ = writeln!(out, "  (none)");
    }
    for n in list {
        let name = if n.name.is_empty() { String::new() } else { format!(" '{}'", n.name) };
        let _ = writeln!(out, "  line {:>5}  <{}>{name}: {}", n.line, n.element, n.note);
    }
}

/// The full text printed by `cadence inspect`.
pub fn summary(m: &OsimModel) -> String {
    let mut o = String::new();
    let mb = &m.multibody;
    let dialect = match m.dialect {
        Dialect::V3 if m.version < 30000 => "OpenSim 2.x format, read as OpenSim 4.6 upgrades it",
        Dialect::V3 => "OpenSim 3.x format",
        Dialect::V4 => "OpenSim 4.x format",
    };
    let _ = writeln!(o, "File:     {}", m.file.display());
    let _ = writeln!(o, "Model:    {}", if m.name.is_empty() { "(unnamed)" } else { &m.name });
    let _ = writeln!(o, "Version:  {} ({dialect})", m.version);
    let _ = writeln!(o, "Gravity:  {} m/s^2", v3(mb.gravity));
    let _ = writeln!(
        o,
        "Counts:   {} bodies (plus ground), {} joints, {} coordinates, {} muscles, {} other forces, {} constraints, {} probes, {} wrap objects",
        mb.bodies.len().saturating_sub(1),
        m.joints.len(),
        m.coordinates.len(),
        m.muscles.len(),
        m.forces.len(),
        m.constraints.len(),
        m.probes.len(),
        m.wrap_objects.len()
    );
    let _ = writeln!(
        o,
        "Report:   {} unsupported, {} ignored, {} warnings",
        m.report.unsupported.len(),
        m.report.ignored.len(),
        m.report.warnings.len()
    );
    if !m.report.unsupported.is_empty() {
        let _ = writeln!(
            o,
            "\n!!! WARNING: {} unsupported element(s): the model Cadence built differs from the file's dynamics (see \"Unsupported\" below; --strict makes this an error) !!!",
            m.report.unsupported.len()
        );
    }

    // Bodies (index 0 is ground).
    let _ = writeln!(o, "\nBodies ({}):", mb.bodies.len().saturating_sub(1));
    let total: f64 = mb.bodies.iter().skip(1).map(|b| b.mass).sum();
    for b in mb.bodies.iter().skip(1) {
        let _ = writeln!(o, "  {:<24} mass {:>10.5} kg  com {}", b.name, b.mass, v3(b.com));
    }
    let _ = writeln!(o, "  total mass {total:.5} kg");

    let _ = writeln!(o, "\nJoints ({}):", m.joints.len());
    for (i, j) in m.joints.iter().enumerate() {
        let (parent, child) = match mb.joints.get(i) {
            Some(mj) => (body_name(m, mj.parent), body_name(m, mj.child)),
            None => ("?", "?"),
        };
        let _ = writeln!(o, "  {:<24} {:<18} {parent} -> {child}  (line {})", j.name, j.opensim_type, j.line);
    }

    let _ = writeln!(o, "\nCoordinates ({}):", m.coordinates.len());
    for (i, c) in m.coordinates.iter().enumerate() {
        let mc = mb.coordinates.get(i);
        let (kind, deg) = match c.motion_type {
            MotionType::Rotational => ("rotational", true),
            MotionType::Translational => ("translational", false),
            MotionType::Coupled => ("coupled", false),
        };
        let mut line = format!("  {:<24} {:<13} joint {:<18}", c.name, kind, c.joint);
        if let Some(mc) = mc {
            let [lo, hi] = mc.range;
            if deg {
                let _ = write!(
                    line,
                    " range [{:.2}, {:.2}] deg ([{lo:.4}, {hi:.4}] rad)  default {:.2} deg ({:.4} rad)",
                    lo.to_degrees(),
                    hi.to_degrees(),
                    mc.default_value.to_degrees(),
                    mc.default_value
                );
            } else {
                let unit = if c.motion_type == MotionType::Translational { " m" } else { "" };
                let _ = write!(line, " range [{lo:.4}, {hi:.4}]{unit}  default {:.4}{unit}", mc.default_value);
            }
            if mc.locked {
                line.push_str("  LOCKED");
            }
            if mc.clamped {
                line.push_str("  clamped");
            }
        }
        match c.line {
            Some(l) => {
                let _ = write!(line, "  (line {l})");
            }
            None => line.push_str("  (created, not in file)"),
        }
        let _ = writeln!(o, "{line}");
    }

    let _ = writeln!(o, "\nMuscles ({}):", m.muscles.len());
    let w = m.muscles.iter().map(|mu| mu.name.len()).max().unwrap_or(0).max(4);
    if !m.muscles.is_empty() {
        let _ = writeln!(
            o,
            "  {:<w$} {:<30} {:>9} {:>8} {:>8} {:>9} {:>6} {:>5}",
            "name", "type", "F_max[N]", "l_opt[m]", "l_slk[m]", "penn[deg]", "points", "wraps"
        );
    }
    for mu in &m.muscles {
        let penn = match &mu.params {
            MuscleParams::DeGrooteFregly2016(p) => p.pennation_angle_at_optimal,
            MuscleParams::Millard2012(p) => p.pennation_angle_at_optimal,
            MuscleParams::Thelen2003(p) => p.pennation_angle_at_optimal,
            MuscleParams::Schutte1993(p) => p.pennation_angle_at_optimal,
        };
        let off = if mu.applies_force { "" } else { "  (disabled)" };
        let _ = writeln!(
            o,
            "  {:<w$} {:<30} {:>9.1} {:>8.4} {:>8.4} {:>9.2} {:>6} {:>5}  (line {}){off}",
            mu.name,
            mu.opensim_type,
            mu.max_isometric_force(),
            mu.optimal_fiber_length(),
            mu.tendon_slack_length(),
            penn.to_degrees(),
            mu.path.points.len(),
            mu.path.wraps.len(),
            mu.line
        );
    }

    let _ = writeln!(o, "\nOther forces ({}):", m.forces.len());
    for f in &m.forces {
        let off = if f.applies_force { "" } else { "  (disabled)" };
        let _ = writeln!(o, "  {:<28} {:<24} (line {}){off}", f.opensim_type, f.element.name(), f.line);
    }

    let _ = writeln!(o, "\nConstraints ({}):", m.constraints.len());
    for c in &m.constraints {
        let what = match &c.kind {
            ConstraintKind::Weld(w) => format!("{} <-> {}", body_name(m, w.body1), body_name(m, w.body2)),
            ConstraintKind::Point(p) => format!("{} <-> {}", body_name(m, p.body_a), body_name(m, p.body_b)),
            ConstraintKind::CoordinateCoupler(k) => {
                format!("{} = {} * f({})", coord_name(m, k.dependent), k.scale_factor, coord_name(m, k.independent))
            }
            ConstraintKind::PointOnLine(l) => format!("point of {} on a line of {}", body_name(m, l.follower_body), body_name(m, l.line_body)),
        };
        let off = if c.enforced { "" } else { "  (not enforced)" };
        let _ = writeln!(o, "  {:<28} {:<24} {what}  (line {}){off}", c.opensim_type, c.name(), c.line);
    }

    if !m.controllers.is_empty() {
        let _ = writeln!(o, "\nControllers ({}):", m.controllers.len());
        for c in &m.controllers {
            let off = if c.enabled { "" } else { "  (not enabled)" };
            let names: Vec<&str> = c.controls.iter().map(|(a, _)| a.as_str()).collect();
            let _ = writeln!(o, "  {:<28} {:<24} sets {}  (line {}){off}", c.opensim_type, c.name, names.join(", "), c.line);
        }
    }

    let _ = writeln!(o, "\nProbes: {}", m.probes.len());
    for p in &m.probes {
        let state = match (&p.disabled_by_opensim, p.enabled) {
            (Some(why), _) => format!("  (left out: OpenSim disables it: {why})"),
            (None, Some(false)) => "  (disabled)".to_string(),
            (None, _) => String::new(),
        };
        let _ = writeln!(o, "  {:<34} {:<24} {} muscles  (line {}){state}", p.opensim_type, p.name, p.muscles.len(), p.line);
    }
    if !m.wrap_objects.is_empty() {
        let _ = writeln!(o, "\nWrap objects ({}): {}", m.wrap_objects.len(), m.wrap_objects.join(", "));
    }

    if !m.report.unsupported.is_empty() {
        let _ = writeln!(o, "\n==================== WARNING: UNSUPPORTED ELEMENTS ====================");
        let _ = writeln!(o, "These change the dynamics but are not (fully) represented in the model:");
    }
    notes(&mut o, "Unsupported", &m.report.unsupported);
    notes(&mut o, "Ignored", &m.report.ignored);
    notes(&mut o, "Warnings", &m.report.warnings);
    o
}
