//! The files of a run: `states.sto`, `controls.sto`, `outputs.csv`, `iterations.csv`,
//! `summary.json`.

use cadence_nlp::{Iteration, Status, Timing};
use cadence_ocp::{OcpSolution, ProblemSize};
use cadence_osim::Table;
use cadence_studies::cycling::CyclingOutputs;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Name of a status without its payload (`EvaluationError("...")` -> `EvaluationError`).
pub fn status_name(status: &Status) -> String {
    let debug = format!("{status:?}");
    debug.split(['(', ' ', '{']).next().unwrap_or("").to_string()
}

/// Objective terms grouped for display: every `effort <muscle>` term is summed into `effort`,
/// other terms stay as they are. Order of first appearance.
pub fn group_terms(terms: &[(String, f64)]) -> Vec<(String, f64, usize)> {
    let mut groups: Vec<(String, f64, usize)> = vec![];
    for (name, v) in terms {
        let group = match name.split_once(' ') {
            Some(("effort", _)) => "effort".to_string(),
            _ => name.clone(),
        };
        match groups.iter_mut().find(|g| g.0 == group) {
            Some(g) => {
                g.1 += v;
                g.2 += 1;
            }
            None => groups.push((group, *v, 1)),
        }
    }
    groups
}

/// An OpenSim storage table of one side of a trajectory (states or controls), in SI units and
/// radians as the problem holds them.
pub fn storage_table(name: &str, time: &[f64], labels: &[String], rows: &[Vec<f64>]) -> Table {
    let mut table = Table::new(name, labels.to_vec());
    table.in_degrees = false;
    table.comments.push("Units are S.I. units (second, meters, Newtons, ...)".into());
    table.comments.push("Angles are in radians.".into());
    table.time = time.to_vec();
    table.columns = (0..labels.len()).map(|j| rows.iter().map(|r| r.get(j).copied().unwrap_or(f64::NAN)).collect()).collect();
    table
}

/// `outputs.csv`: a header line of labels, then one line per time point.
pub fn outputs_csv(out: &CyclingOutputs) -> String {
    let mut s = out.labels.join(",");
    s.push('\n');
    for row in &out.rows {
        let cells: Vec<String> = row.iter().map(|v| format!("{v}")).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

#[derive(Clone, Debug, Serialize)]
pub struct TimingJson {
    pub total_s: f64,
    pub evaluation_s: f64,
    pub objective_s: f64,
    pub gradient_s: f64,
    pub constraints_s: f64,
    pub jacobian_s: f64,
    pub hessian_s: f64,
    pub setup_s: f64,
    pub solver_s: f64,
}

impl From<&Timing> for TimingJson {
    fn from(t: &Timing) -> Self {
        TimingJson {
            total_s: t.total_s,
            evaluation_s: t.evaluation_s(),
            objective_s: t.objective_s,
            gradient_s: t.gradient_s,
            constraints_s: t.constraints_s,
            jacobian_s: t.jacobian_s,
            hessian_s: t.hessian_s,
            setup_s: t.setup_s,
            solver_s: t.solver_s,
        }
    }
}

#[derive(Serialize)]
pub struct Summary {
    pub cadence_version: &'static str,
    pub study: String,
    pub status: String,
    pub status_message: String,
    pub success: bool,
    pub iterations: usize,
    pub objective: f64,
    /// Every objective term by name (one per muscle for the effort goal).
    pub terms: BTreeMap<String, f64>,
    /// The terms grouped as in the printed table (`effort` = sum over muscles).
    pub term_groups: BTreeMap<String, f64>,
    pub average_power_w: f64,
    pub average_cadence_rpm: f64,
    pub max_violation: f64,
    pub worst_constraint: String,
    pub solve_time_s: f64,
    /// Problem construction and transcription, before the solver starts.
    pub build_time_s: f64,
    pub timing: TimingJson,
    pub problem_size: ProblemSize,
    pub model: String,
    pub scheme: String,
    pub nodes: usize,
    pub solver_backend: String,
    pub cores: usize,
    pub warnings: Vec<String>,
    pub last_evaluation_error: Option<String>,
    pub files: BTreeMap<String, String>,
    /// Set when the full mesh started from a coarser solve (`mesh.warm_start_nodes`);
    /// `solve_time_s` and `iterations` above are the full mesh's alone.
    pub warm_start: Option<WarmStartInfo>,
}

pub struct RunInfo<'a> {
    pub study_path: &'a Path,
    pub model: &'a str,
    pub scheme: &'a str,
    pub nodes: usize,
    pub build_time_s: f64,
    pub cores: usize,
    pub warm_start: Option<WarmStartInfo>,
}

/// The coarse solve of a mesh continuation.
#[derive(Clone, Debug, Serialize)]
pub struct WarmStartInfo {
    pub nodes: usize,
    pub status: String,
    pub iterations: usize,
    pub solve_time_s: f64,
}

pub fn summary(sol: &OcpSolution, outs: &CyclingOutputs, info: &RunInfo, files: &[(String, PathBuf)]) -> Summary {
    let study = std::fs::canonicalize(info.study_path).unwrap_or_else(|_| info.study_path.to_path_buf());
    Summary {
        cadence_version: env!("CARGO_PKG_VERSION"),
        study: study.display().to_string(),
        status: status_name(&sol.status),
        status_message: sol.status.describe(),
        success: sol.status.is_success(),
        iterations: sol.iterations,
        objective: sol.objective,
        terms: sol.terms.iter().cloned().collect(),
        term_groups: group_terms(&sol.terms).into_iter().map(|(n, v, _)| (n, v)).collect(),
        average_power_w: outs.average_power_w,
        average_cadence_rpm: outs.average_cadence_rpm,
        max_violation: sol.max_violation,
        worst_constraint: sol.worst_constraint.clone(),
        solve_time_s: sol.timing.total_s,
        build_time_s: info.build_time_s,
        timing: (&sol.timing).into(),
        problem_size: sol.size,
        model: info.model.to_string(),
        scheme: info.scheme.to_string(),
        nodes: info.nodes,
        solver_backend: format!("{:?}", sol.nlp.backend).to_lowercase(),
        cores: info.cores,
        warnings: sol.nlp.warnings.clone(),
        last_evaluation_error: sol.nlp.last_eval_error.clone(),
        files: files.iter().map(|(k, p)| (k.clone(), p.display().to_string())).collect(),
        warm_start: info.warm_start.clone(),
    }
}

/// `iterations.csv`: the solver's iteration log, one line per reported iteration.
pub fn iterations_csv(log: &[Iteration]) -> String {
    let mut s = String::from("iter,restoration,objective,inf_pr,inf_du,mu,d_norm,regularization,alpha_pr,alpha_du,ls_trials,elapsed_s\n");
    for it in log {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            it.iter,
            it.restoration as u8,
            it.objective,
            it.inf_pr,
            it.inf_du,
            it.mu,
            it.d_norm,
            it.regularization,
            it.alpha_pr,
            it.alpha_du,
            it.ls_trials,
            it.elapsed_s
        ));
    }
    s
}

/// The files of a run, in the order they are written and listed.
pub const FILES: [&str; 5] = ["states.sto", "controls.sto", "outputs.csv", "iterations.csv", "summary.json"];

/// Write the five files into `dir` (which exists). Returns the paths written, by kind.
pub fn write_all(
    dir: &Path,
    sol: &OcpSolution,
    outs: &CyclingOutputs,
    log: &[Iteration],
    info: &RunInfo,
) -> Result<Vec<(String, PathBuf)>, String> {
    let traj = &sol.trajectory;
    let files: Vec<(String, PathBuf)> = FILES
        .iter()
        .map(|f| (f.to_string(), dir.join(f)))
        .collect();
    let states = storage_table("states", &traj.time, &traj.state_names, &traj.states);
    let controls = storage_table("controls", &traj.time, &traj.control_names, &traj.controls);
    cadence_osim::write_storage(&states, &files[0].1).map_err(|e| e.to_string())?;
    cadence_osim::write_storage(&controls, &files[1].1).map_err(|e| e.to_string())?;
    write(&files[2].1, &outputs_csv(outs))?;
    write(&files[3].1, &iterations_csv(log))?;
    let summary = summary(sol, outs, info, &files);
    let json = serde_json::to_string_pretty(&summary).map_err(|e| format!("cannot encode summary.json: {e}"))?;
    write(&files[4].1, &(json + "\n"))?;
    Ok(files)
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effort_terms_are_grouped() {
        let t = vec![("effort a".to_string(), 1.0), ("tracking x".to_string(), 0.5), ("effort b".to_string(), 2.0)];
        let g = group_terms(&t);
        assert_eq!(g, vec![("effort".to_string(), 3.0, 2), ("tracking x".to_string(), 0.5, 1)]);
    }

    #[test]
    fn status_names_drop_payloads() {
        assert_eq!(status_name(&Status::Optimal), "Optimal");
        assert_eq!(status_name(&Status::EvaluationError("bad".into())), "EvaluationError");
    }
}
