//! `cadence eval <model.osim> [--pose FILE|default] [--time T] [--activation A] [--wrap W]
//! [--round-like-opensim4] [--out FILE.csv]`: the model evaluated at one pose (`cadence_osim::eval`), as CSV on standard
//! output or in a file. The table's columns are documented in docs/eval.md.

use cadence_osim::eval::{evaluate_osim, format_csv, EvalOptions, Pose, WrapAlgorithm};
use std::path::PathBuf;
use std::process::ExitCode;

pub const USAGE: &str = "cadence eval <model.osim> [--pose FILE.sto|default] [--time T] [--activation A] [--wrap geodesic|opensim] [--round-like-opensim4] [--function-based-paths FILE.xml] [--out FILE.csv]";

/// Parse the arguments of `cadence eval` (after the command name).
pub fn parse(args: &[String]) -> Result<(PathBuf, EvalOptions, Option<PathBuf>), String> {
    let mut model = None;
    let mut options = EvalOptions::default();
    let mut out = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |flag: &str| it.next().ok_or_else(|| format!("{flag} needs a value"));
        match a.as_str() {
            "--pose" => {
                let v = value("--pose")?;
                options.pose = if v == "default" { Pose::Default } else { Pose::File(PathBuf::from(v)) };
            }
            "--time" => {
                let v = value("--time")?;
                options.time = Some(v.parse::<f64>().ok().filter(|t| t.is_finite()).ok_or_else(|| format!("--time: `{v}` is not a finite number"))?);
            }
            "--activation" => {
                let v = value("--activation")?;
                options.activation = v
                    .parse::<f64>()
                    .ok()
                    .filter(|a| (0.0..=1.0).contains(a))
                    .ok_or_else(|| format!("--activation: `{v}` is not a number in [0, 1]"))?;
            }
            "--wrap" => {
                options.read.wrap_algorithm = match value("--wrap")?.as_str() {
                    "geodesic" => WrapAlgorithm::Geodesic,
                    "opensim" => WrapAlgorithm::OpenSim,
                    v => return Err(format!("--wrap: `{v}` is not `geodesic` or `opensim`")),
                }
            }
            "--round-like-opensim4" => options.read.round_like_opensim4_upgrade = true,
            "--function-based-paths" => options.function_based_paths = Some(PathBuf::from(value("--function-based-paths")?)),
            "--out" | "-o" => out = Some(PathBuf::from(value("--out")?)),
            s if s.starts_with('-') && s.len() > 1 => return Err(format!("unknown option `{s}` for `cadence eval`")),
            s => {
                if model.is_some() {
                    return Err(format!("unexpected argument `{s}`: `cadence eval` takes one model file"));
                }
                model = Some(PathBuf::from(s));
            }
        }
    }
    let model = model.ok_or_else(|| format!("`cadence eval` needs a model file: {USAGE}"))?;
    Ok((model, options, out))
}

/// Evaluate and print (or write) the table; `error: ...` and exit 2 on bad input.
pub fn eval(model: &PathBuf, options: &EvalOptions, out: Option<&PathBuf>) -> ExitCode {
    let result = match evaluate_osim(model, options) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(crate::run::EXIT_BAD_INPUT);
        }
    };
    let csv = format_csv(&result.rows);
    match out {
        None => print!("{csv}"),
        Some(p) => {
            if let Err(e) = std::fs::write(p, csv) {
                eprintln!("error: {}: cannot write: {e}", p.display());
                return ExitCode::from(crate::run::EXIT_BAD_INPUT);
            }
            let e = &result.evaluation;
            println!(
                "{}: {} muscles, {} coordinates, {} bodies at t = {} s, activation {}: {} rows written to {}",
                model.display(),
                e.muscles.len(),
                e.q.len(),
                e.body_positions.len(),
                e.time,
                e.activation,
                result.rows.len(),
                p.display()
            );
        }
    }
    ExitCode::SUCCESS
}
