//! The files of a run: `states.sto`, `controls.sto`, `outputs.csv`, `iterations.csv` and
//! `summary.json` (one schema for every study), plus any files the caller adds (the CLI's
//! `report.html`).

use super::file::LoadedStudy;
use super::run::{status_name, GaitRunResult, InverseRunResult, RunResult, StageSummary};
use crate::cycling::outputs::TrackingFit;
use cadence_nlp::{Iteration, Timing};
use cadence_ocp::ProblemSize;
use cadence_osim::Table;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Objective terms grouped for display: every `effort <muscle>` term is summed into `effort`,
/// every `tracking <output>` term into `tracking` (and `metabolic`, a gait's `accelerations`
/// and `passive_torque` alike); other terms stay as they are. Order of first
/// appearance, with the number of terms in each group.
pub fn group_terms(terms: &[(String, f64)]) -> Vec<(String, f64, usize)> {
    let mut groups: Vec<(String, f64, usize)> = vec![];
    for (name, v) in terms {
        let group = match name.split_once(' ') {
            Some((g @ ("effort" | "tracking" | "metabolic" | "accelerations" | "passive_torque" | "tendon_force_rate"), _)) => g.to_string(),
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

/// A solve's timing split as summary.json writes it: the solver's own fields plus their sum.
#[derive(Clone, Debug, Serialize)]
pub struct TimingJson {
    #[serde(flatten)]
    pub split: Timing,
    /// Time spent in function and derivative evaluation.
    pub evaluation_s: f64,
}

impl std::ops::Deref for TimingJson {
    type Target = Timing;
    fn deref(&self) -> &Timing {
        &self.split
    }
}

impl From<&Timing> for TimingJson {
    fn from(t: &Timing) -> Self {
        TimingJson { split: t.clone(), evaluation_s: t.evaluation_s() }
    }
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub cadence_version: &'static str,
    pub study: String,
    /// The sweep case, for a case of `cadence sweep`.
    pub case: Option<String>,
    /// A hash of everything the run's result depends on: the study text with `--data`, and for a
    /// warm-started sweep case the case it started from and that case's own `inputs_hash`.
    /// `cadence sweep --resume` reuses a finished case only when it is unchanged.
    pub inputs_hash: String,
    /// The hash of the (case's) study text with `--data` alone: `cadence sweep --merge` takes a
    /// case folder whose study is unchanged, whatever its warm start (a shard's differ).
    pub study_hash: String,
    /// A sweep case started from this case's solution (`null`: from the study's guess).
    pub warm_start_from: Option<String>,
    /// Where a sweep case started from, and why (`null` for `cadence run`).
    pub warm_start: Option<String>,
    pub status: String,
    pub status_message: String,
    pub success: bool,
    /// Iterations and solve time of the full-mesh stages (every stage is in `stages`).
    pub iterations: usize,
    pub solve_time_s: f64,
    pub stages: Vec<StageSummary>,
    pub objective: f64,
    /// Every objective term by name (one per muscle for the effort goal).
    pub terms: BTreeMap<String, f64>,
    /// The terms grouped as in the printed table (`effort`, `tracking`, `metabolic`: sums over
    /// their terms).
    pub term_groups: BTreeMap<String, f64>,
    pub tracking: Vec<TrackingFit>,
    /// Every tracked output within +-1 SD of the reference mean at every mesh point (true when
    /// nothing is tracked).
    pub all_within_one_sd: bool,
    pub average_power_w: f64,
    pub average_cadence_rpm: f64,
    /// With `[task.metabolics]`: the mean metabolic rate, its parts, per muscle, and the gross
    /// efficiency.
    pub metabolics: Option<crate::goals::metabolics::MetabolicsSummary>,
    /// Neptune & Hull (1999)'s nine measures per muscle and summed over the muscles
    /// (`cycling::muscle_quantities`).
    pub muscle_quantities: crate::cycling::muscle_quantities::MuscleQuantities,
    /// With `[task.block_excitations]`: each block-driven muscle's onset and offset crank angle
    /// (deg) and magnitude.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub block_excitations: BTreeMap<String, crate::goals::block_excitation::BlockSummary>,
    /// Each rotational coordinate's lowest and highest value over the solution's points (deg).
    pub joint_angle_ranges_deg: BTreeMap<String, [f64; 2]>,
    /// The built-in rider's saddle and knee flexion (`null` for an OpenSim model).
    pub rider: Option<RiderSummary>,
    pub max_violation: f64,
    pub worst_constraint: String,
    /// Problem construction and transcription, before the solver starts.
    pub build_time_s: f64,
    /// The last stage's timing split.
    pub timing: TimingJson,
    pub problem_size: ProblemSize,
    /// `bicycle-rider`, or the `.osim` file.
    pub model: String,
    pub task: String,
    pub formulation: String,
    pub scheme: String,
    pub nodes: usize,
    pub solver_backend: String,
    pub hessian: String,
    pub cores: usize,
    /// The model source's and the task's warnings, the solution's (passive forces beyond range),
    /// then the solver's.
    pub warnings: Vec<String>,
    pub last_evaluation_error: Option<String>,
    pub files: BTreeMap<String, String>,
}

/// What a built-in rider's run gives beyond the generic summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RiderSummary {
    /// The saddle as built (fitted where the study left it unset, offsets added).
    pub saddle_setback_m: f64,
    pub saddle_height_m: f64,
    pub saddle_fitted: bool,
    /// Greatest and least knee flexion over both legs and the solution's points (deg; the
    /// rider's knee angle is negative in flexion).
    pub peak_knee_flexion_deg: f64,
    pub least_knee_flexion_deg: f64,
}

/// Lowest and highest value (deg) of each rotational coordinate over the trajectory's points.
fn joint_angle_ranges(r: &RunResult) -> BTreeMap<String, [f64; 2]> {
    let mb = &r.problem.model.multibody;
    let traj = &r.solution.trajectory;
    mb.coordinates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.motion == cadence_model::multibody::Motion::Rotation)
        .map(|(c, coord)| {
            let v = traj.states.iter().map(|s| s[r.problem.vars.q[c]].to_degrees());
            let range = v.fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], x| [lo.min(x), hi.max(x)]);
            (coord.name.clone(), range)
        })
        .collect()
}

fn rider_summary(r: &RunResult, ranges: &BTreeMap<String, [f64; 2]>) -> Option<RiderSummary> {
    let layout = r.problem.rider.as_ref()?;
    let mb = &r.problem.model.multibody;
    let knees: Vec<[f64; 2]> = layout.leg_coordinates.iter().filter_map(|leg| ranges.get(&mb.coordinates[leg[1]].name).copied()).collect();
    Some(RiderSummary {
        saddle_setback_m: layout.saddle.setback_m,
        saddle_height_m: layout.saddle.height_m,
        saddle_fitted: layout.saddle.fitted_setback || layout.saddle.fitted_height,
        peak_knee_flexion_deg: knees.iter().map(|k| -k[0]).fold(f64::NEG_INFINITY, f64::max),
        least_knee_flexion_deg: knees.iter().map(|k| -k[1]).fold(f64::INFINITY, f64::min),
    })
}

/// FNV-1a (64 bit) of the study text and the data folder, in hex: stable across runs and
/// machines.
pub fn inputs_hash(study: &LoadedStudy) -> String {
    inputs_hash_with(study, "")
}

/// [`inputs_hash`] of the study and `start`, a description of a sweep case's warm start
/// (empty for the study's guess: the same hash as [`inputs_hash`], so that a case started from
/// the guess keeps the hash it has with `warm_start = "none"`).
pub fn inputs_hash_with(study: &LoadedStudy, start: &str) -> String {
    let data = study.data.as_ref().map(|d| d.display().to_string()).unwrap_or_default();
    let start = if start.is_empty() { None } else { Some(start) };
    let mut h: u64 = 0xcbf29ce484222325;
    let bytes = study.text.bytes().chain([0u8]).chain(data.bytes()).chain(start.into_iter().flat_map(|s| std::iter::once(0u8).chain(s.bytes())));
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// A sweep case as its summary.json records it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CaseInfo {
    pub name: String,
    /// [`inputs_hash_with`] the case's warm start.
    pub inputs_hash: String,
    /// The case that gave the start (`None`: the study's guess).
    pub warm_start_from: Option<String>,
    /// Where the case started from and why, one sentence.
    pub warm_start: String,
}

/// Cores the solver may use.
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// The study file's absolute path, for summary.json.
fn study_path(study: &LoadedStudy) -> String {
    std::fs::canonicalize(&study.path).unwrap_or_else(|_| study.path.clone()).display().to_string()
}

pub fn summary(study: &LoadedStudy, r: &RunResult, case: Option<&CaseInfo>, files: &[(String, PathBuf)]) -> Summary {
    let sol = &r.solution;
    let ranges = joint_angle_ranges(r);
    let s = &study.study;
    let last = s.polish.as_ref().unwrap_or(&s.solver);
    Summary {
        cadence_version: env!("CARGO_PKG_VERSION"),
        study: study_path(study),
        case: case.map(|c| c.name.clone()),
        inputs_hash: case.map(|c| c.inputs_hash.clone()).unwrap_or_else(|| inputs_hash(study)),
        study_hash: inputs_hash(study),
        warm_start_from: case.and_then(|c| c.warm_start_from.clone()),
        warm_start: case.map(|c| c.warm_start.clone()),
        status: status_name(&sol.status),
        status_message: sol.status.describe(),
        success: sol.status.is_success(),
        iterations: r.iterations(),
        solve_time_s: r.solve_time_s(),
        stages: r.stages.clone(),
        objective: sol.objective,
        terms: sol.terms.iter().cloned().collect(),
        term_groups: group_terms(&sol.terms).into_iter().map(|(n, v, _)| (n, v)).collect(),
        all_within_one_sd: r.outputs.fits.iter().all(|t| t.points_outside_one_sd == 0),
        tracking: r.outputs.fits.clone(),
        average_power_w: r.outputs.average_power_w,
        average_cadence_rpm: r.outputs.average_cadence_rpm,
        metabolics: r.outputs.metabolics.clone(),
        rider: rider_summary(r, &ranges),
        muscle_quantities: r.outputs.muscle_quantities.clone(),
        block_excitations: r.outputs.block_excitations.clone(),
        joint_angle_ranges_deg: ranges,
        max_violation: sol.max_violation,
        worst_constraint: sol.worst_constraint.clone(),
        build_time_s: r.build_time_s,
        timing: (&sol.timing).into(),
        problem_size: sol.size,
        model: s.model.describe(),
        task: s.task.kind_name().to_string(),
        formulation: format!("{:?}", r.problem.task.formulation).to_lowercase(),
        scheme: s.mesh.scheme.name().to_string(),
        nodes: s.mesh.nodes,
        solver_backend: format!("{:?}", sol.nlp.backend).to_lowercase(),
        hessian: format!("{:?}", last.hessian).to_lowercase(),
        cores: cores(),
        warnings: r.problem.warnings.iter().chain(&r.outputs.warnings).chain(&sol.nlp.warnings).cloned().collect(),
        last_evaluation_error: sol.nlp.last_eval_error.clone(),
        files: files.iter().map(|(k, p)| (k.clone(), p.display().to_string())).collect(),
    }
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

/// A header line of labels, then one comma-separated line per row.
pub fn csv(labels: &[String], rows: &[Vec<f64>]) -> String {
    let mut s = labels.join(",");
    s.push('\n');
    for r in rows {
        s.push_str(&r.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","));
        s.push('\n');
    }
    s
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

/// Write `text` to `path` whole: into a temporary file beside it, then renamed over it, so a run
/// killed while writing leaves the earlier file or none, never part of one.
pub fn write(path: &Path, text: &str) -> Result<(), String> {
    write_whole(path, |tmp| std::fs::write(tmp, text).map_err(|e| e.to_string()))
}

fn write_whole(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.partial"));
    write(&tmp).map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// A run's claim on its output folder: `.cadence.lock` holding the process id, created only if
/// absent (a hard link of a finished temporary file, so it never exists half-written), removed
/// when dropped. A second run into the folder is refused while the first is alive; the lock of a
/// run that was killed (its process is gone) is taken over.
pub struct OutputLock {
    path: PathBuf,
}

impl OutputLock {
    pub fn acquire(dir: &Path) -> Result<OutputLock, String> {
        Self::acquire_named(dir, ".cadence.lock")
    }

    /// A lock of its own name: each shard of a sweep (`--shard I/N`) takes one, so that the
    /// shards of a job array write their own cases into one folder side by side, while the same
    /// shard twice is refused.
    pub fn acquire_named(dir: &Path, name: &str) -> Result<OutputLock, String> {
        let path = dir.join(name);
        let me = std::process::id();
        let tmp = dir.join(format!("{name}.{me}"));
        std::fs::write(&tmp, format!("{me}\n")).map_err(|e| format!("cannot write into the output folder {}: {e}", dir.display()))?;
        let result = (|| {
            for _ in 0..2 {
                match std::fs::hard_link(&tmp, &path) {
                    Ok(()) => return Ok(OutputLock { path: path.clone() }),
                    Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                        let holder = std::fs::read_to_string(&path).ok().and_then(|t| t.trim().parse::<u32>().ok());
                        match holder {
                            Some(pid) if pid != me && Path::new(&format!("/proc/{pid}")).exists() => {
                                return Err(format!(
                                    "{}: another cadence run (process {pid}) is writing into this folder: wait for it to end, or give another --out",
                                    dir.display()
                                ))
                            }
                            // Its run is gone (killed): take the folder over.
                            _ => {
                                let _ = std::fs::remove_file(&path);
                            }
                        }
                    }
                    Err(e) => return Err(format!("cannot create {}: {e}", path.display())),
                }
            }
            Err(format!("{}: cannot claim the output folder (its lock file keeps changing)", dir.display()))
        })();
        let _ = std::fs::remove_file(&tmp);
        result
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Write the run's files into `dir` (created if missing), then the files `extra_names` (their
/// contents made by `extra` from the summary, which lists them), then `summary.json`. Returns
/// the summary.
pub fn write_run(
    dir: &Path,
    study: &LoadedStudy,
    r: &RunResult,
    case: Option<&CaseInfo>,
    extra_names: &[&str],
    extra: impl FnOnce(&Summary) -> Vec<String>,
) -> Result<Summary, String> {
    let files = run_files(dir, extra_names)?;
    let summary = summary(study, r, case, &files);
    let extra = extra(&summary);
    let json = serde_json::to_string_pretty(&summary).map_err(|e| format!("cannot encode summary.json: {e}"))?;
    let outputs = csv(&r.outputs.labels, &r.outputs.rows);
    write_files(&files, &r.solution.trajectory, 0.0, &outputs, &r.log, &extra, &json)?;
    Ok(summary)
}

/// The output folder's files, named by [`run_files`], then summary.json last (it marks a
/// finished run): the trajectory (times shifted by `time_offset`) as states.sto and
/// controls.sto, `outputs` as outputs.csv, the iterations, the extra files.
fn write_files(files: &[(String, PathBuf)], traj: &cadence_ocp::Trajectory, time_offset: f64, outputs: &str, log: &[Iteration], extra: &[String], json: &str) -> Result<(), String> {
    let extra: Vec<Option<String>> = extra.iter().cloned().map(Some).collect();
    write_files_skipping(files, traj, time_offset, outputs, log, &extra, json)
}

/// Create `dir`, remove its old summary.json (so that a run killed while writing never leaves
/// new files under an old summary), and name the run's files in the order [`write_files`]
/// writes them.
fn run_files(dir: &Path, extra_names: &[&str]) -> Result<Vec<(String, PathBuf)>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create the output folder {}: {e}", dir.display()))?;
    let _ = std::fs::remove_file(dir.join("summary.json"));
    let mut names: Vec<&str> = vec!["states.sto", "controls.sto", "outputs.csv", "iterations.csv"];
    names.extend(extra_names);
    names.push("summary.json");
    Ok(names.iter().map(|f| (f.to_string(), dir.join(f))).collect())
}

/// The fields every single-run `summary.json` shares (the inverse and gait tasks' summaries
/// flatten it in; the cycling summary has its own with the sweep's hashes).
#[derive(Clone, Debug, Serialize)]
pub struct RunFields {
    pub cadence_version: &'static str,
    pub study: String,
    /// The sweep case, its warm start and the study's own hash, as in the cycling [`Summary`]
    /// (left out for `cadence run`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub case: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub study_hash: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warm_start_from: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warm_start: Option<String>,
    pub inputs_hash: String,
    pub status: String,
    pub status_message: String,
    pub success: bool,
    /// Iterations and solve time of the full-mesh stages (every stage is in `stages`).
    pub iterations: usize,
    pub solve_time_s: f64,
    pub stages: Vec<StageSummary>,
    pub objective: f64,
    pub terms: BTreeMap<String, f64>,
    pub term_groups: BTreeMap<String, f64>,
    pub max_violation: f64,
    pub worst_constraint: String,
    pub build_time_s: f64,
    pub timing: TimingJson,
    pub problem_size: ProblemSize,
    pub model: String,
    pub task: String,
    pub scheme: String,
    pub nodes: usize,
    pub solver_backend: String,
    pub hessian: String,
    pub cores: usize,
    pub warnings: Vec<String>,
    pub last_evaluation_error: Option<String>,
    pub files: BTreeMap<String, String>,
}

/// [`RunFields`] of a solve: its solution, stages, build time, the problem's warnings, the files.
#[allow(clippy::too_many_arguments)]
fn run_fields(study: &LoadedStudy, case: Option<&CaseInfo>, sol: &cadence_ocp::OcpSolution, stages: &[StageSummary], build_time_s: f64, warnings: &[String], files: &[(String, PathBuf)]) -> RunFields {
    let s = &study.study;
    let last = s.polish.as_ref().unwrap_or(&s.solver);
    let full: Vec<&StageSummary> = stages.iter().filter(|st| st.mesh == "full mesh").collect();
    RunFields {
        cadence_version: env!("CARGO_PKG_VERSION"),
        study: study_path(study),
        case: case.map(|c| c.name.clone()),
        study_hash: case.map(|_| inputs_hash(study)),
        warm_start_from: case.and_then(|c| c.warm_start_from.clone()),
        warm_start: case.map(|c| c.warm_start.clone()),
        inputs_hash: case.map(|c| c.inputs_hash.clone()).unwrap_or_else(|| inputs_hash(study)),
        status: status_name(&sol.status),
        status_message: sol.status.describe(),
        success: sol.status.is_success(),
        iterations: full.iter().map(|st| st.iterations).sum(),
        solve_time_s: full.iter().map(|st| st.solve_time_s).sum(),
        stages: stages.to_vec(),
        objective: sol.objective,
        terms: sol.terms.iter().cloned().collect(),
        term_groups: group_terms(&sol.terms).into_iter().map(|(n, v, _)| (n, v)).collect(),
        max_violation: sol.max_violation,
        worst_constraint: sol.worst_constraint.clone(),
        build_time_s,
        timing: (&sol.timing).into(),
        problem_size: sol.size,
        model: s.model.describe(),
        task: s.task.kind_name().to_string(),
        scheme: s.mesh.scheme.name().to_string(),
        nodes: s.mesh.nodes,
        solver_backend: format!("{:?}", sol.nlp.backend).to_lowercase(),
        hessian: format!("{:?}", last.hessian).to_lowercase(),
        cores: cores(),
        warnings: warnings.iter().chain(&sol.nlp.warnings).cloned().collect(),
        last_evaluation_error: sol.nlp.last_eval_error.clone(),
        files: files.iter().map(|(k, p)| (k.clone(), p.display().to_string())).collect(),
    }
}

/// `summary.json` of an inverse study: the fields every run has ([`RunFields`]), then what an
/// inverse solution means (the actuators' loads, the equilibrium's largest error).
#[derive(Clone, Debug, Serialize)]
pub struct InverseSummary {
    #[serde(flatten)]
    pub run: RunFields,
    /// Data time of the first and last mesh point (s).
    pub initial_time: f64,
    pub final_time: f64,
    /// Per actuator (the model's coordinate actuators, then the reserves): peak and RMS load.
    pub actuators: Vec<crate::inverse::outputs::ActuatorLoad>,
    /// Largest `|applied - required|` generalised force over the mesh points (N m or N).
    pub max_equilibrium_error: f64,
    /// Per joint of `task.joint_reactions`: peak and mean reaction force on the child.
    pub joint_reactions: Vec<crate::inverse::outputs::ReactionSummary>,
}

/// Write an inverse run's files into `dir` (as [`write_run`]): states.sto (activations),
/// controls.sto (excitations, actuator controls), outputs.csv (tendon forces, actuator loads),
/// iterations.csv, the `extra` files, summary.json. Times are the data's. `case`: a sweep case.
pub fn write_inverse_run(
    dir: &Path,
    study: &LoadedStudy,
    r: &InverseRunResult,
    case: Option<&CaseInfo>,
    extra_names: &[&str],
    extra: impl FnOnce(&InverseSummary) -> Vec<String>,
) -> Result<InverseSummary, String> {
    let files = run_files(dir, extra_names)?;
    let sol = &r.solution;
    let summary = InverseSummary {
        run: run_fields(study, case, sol, &r.stages, r.build_time_s, &r.problem.warnings, &files),
        initial_time: r.problem.initial_time,
        final_time: r.problem.final_time(),
        actuators: r.outputs.actuators.clone(),
        max_equilibrium_error: r.outputs.max_equilibrium_error,
        joint_reactions: r.outputs.reactions.clone(),
    };
    let extra = extra(&summary);
    let json = serde_json::to_string_pretty(&summary).map_err(|e| format!("cannot encode summary.json: {e}"))?;
    let outputs = csv(&r.outputs.labels, &r.outputs.rows);
    write_files(&files, &sol.trajectory, r.problem.initial_time, &outputs, &r.log, &extra, &json)?;
    Ok(summary)
}

/// `summary.json` of a gait study: the fields every run has ([`RunFields`]), then the gait's
/// numbers (speed, stride, symmetry, each foot's ground reaction force, steps).
#[derive(Clone, Debug, Serialize)]
pub struct GaitSummary {
    #[serde(flatten)]
    pub run: RunFields,
    pub initial_time: f64,
    pub final_time: f64,
    pub gait: crate::gait::outputs::GaitNumbers,
}

/// Write a gait run's files into `dir` (as [`write_run`]): states.sto, controls.sto,
/// outputs.csv (ground reaction forces, centre of mass, joint moments), iterations.csv,
/// states_full_stride.sto and controls_full_stride.sto (a half stride mirrored), the `extra`
/// files, summary.json. Times are
/// from `task.initial_time`.
pub fn write_gait_run(
    dir: &Path,
    study: &LoadedStudy,
    r: &GaitRunResult,
    extra_names: &[&str],
    extra: impl FnOnce(&GaitSummary) -> Vec<String>,
) -> Result<GaitSummary, String> {
    let mut names = vec!["states_full_stride.sto", "controls_full_stride.sto"];
    names.extend(extra_names);
    let files = run_files(dir, &names)?;
    let sol = &r.solution;
    let t0 = r.problem.task.initial_time;
    let summary = GaitSummary {
        run: run_fields(study, None, sol, &r.stages, r.build_time_s, &r.problem.warnings, &files),
        initial_time: t0,
        final_time: t0 + r.outputs.numbers.duration_s,
        gait: r.outputs.numbers.clone(),
    };
    let extra = extra(&summary);
    let json = serde_json::to_string_pretty(&summary).map_err(|e| format!("cannot encode summary.json: {e}"))?;
    let outputs = csv(&r.outputs.labels, &r.outputs.rows);
    let fs = &r.outputs.full_stride;
    let time: Vec<f64> = fs.time.iter().map(|t| t + t0).collect();
    for (k, (name, labels, rows)) in [("states_full_stride", &fs.state_names, &fs.states), ("controls_full_stride", &fs.control_names, &fs.controls)].into_iter().enumerate() {
        let table = storage_table(name, &time, labels, rows);
        write_whole(&files[4 + k].1, |tmp| cadence_osim::write_storage(&table, tmp).map_err(|e| e.to_string()))?;
    }
    // The extra files start at the fifth: the full stride's two are written above.
    let mut texts = vec![None, None];
    texts.extend(extra.into_iter().map(Some));
    write_files_skipping(&files, &sol.trajectory, t0, &outputs, &r.log, &texts, &json)?;
    Ok(summary)
}

/// [`write_files`] where an extra file given as `None` is left as it is (already written).
#[allow(clippy::too_many_arguments)]
fn write_files_skipping(files: &[(String, PathBuf)], traj: &cadence_ocp::Trajectory, time_offset: f64, outputs: &str, log: &[Iteration], extra: &[Option<String>], json: &str) -> Result<(), String> {
    let time: Vec<f64> = traj.time.iter().map(|t| t + time_offset).collect();
    for (k, (name, names, rows)) in [("states", &traj.state_names, &traj.states), ("controls", &traj.control_names, &traj.controls)].into_iter().enumerate() {
        let table = storage_table(name, &time, names, rows);
        write_whole(&files[k].1, |tmp| cadence_osim::write_storage(&table, tmp).map_err(|e| e.to_string()))?;
    }
    write(&files[2].1, outputs)?;
    write(&files[3].1, &iterations_csv(log))?;
    for (k, text) in extra.iter().enumerate().take(files.len() - 5) {
        if let Some(text) = text {
            write(&files[4 + k].1, text)?;
        }
    }
    write(&files[files.len() - 1].1, &(json.to_string() + "\n"))
}

/// The summary.json of a sweep case that could not be set up (nothing was solved): its status
/// `SetupError`, the reason in `error`, and the hashes, so that `--resume` keeps it (the same
/// inputs give the same error) and results.csv names the reason.
pub fn write_setup_error(dir: &Path, study: &LoadedStudy, case: &CaseInfo, error: &str) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create the output folder {}: {e}", dir.display()))?;
    let json = serde_json::json!({
        "cadence_version": env!("CARGO_PKG_VERSION"),
        "study": study_path(study),
        "case": case.name,
        "inputs_hash": case.inputs_hash,
        "study_hash": inputs_hash(study),
        "warm_start_from": case.warm_start_from,
        "warm_start": case.warm_start,
        "status": setup_status(error),
        "status_message": error,
        "success": false,
        "error": error,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| format!("cannot encode summary.json: {e}"))?;
    write(&dir.join("summary.json"), &(text + "\n"))
}

/// The `status` of a case that could not be set up.
pub const SETUP_ERROR: &str = "SetupError";
/// The `status` of a built-in rider's case whose saddle position it cannot pedal from (found
/// before solving: the leg cannot reach a pedal, or a joint would leave its range).
pub const INFEASIBLE: &str = "Infeasible";

/// The `status` of a case that could not be set up, from its error.
pub fn setup_status(error: &str) -> &'static str {
    if error.contains(crate::cycling::guess::INFEASIBLE) {
        INFEASIBLE
    } else {
        SETUP_ERROR
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cadence_nlp::Status;

    #[test]
    fn effort_and_tracking_terms_are_grouped() {
        let t = vec![("effort a".to_string(), 1.0), ("tracking x".to_string(), 0.5), ("effort b".to_string(), 2.0), ("other".to_string(), 4.0)];
        let g = group_terms(&t);
        assert_eq!(g, vec![("effort".to_string(), 3.0, 2), ("tracking".to_string(), 0.5, 1), ("other".to_string(), 4.0, 1)]);
    }

    #[test]
    fn status_names_drop_payloads() {
        assert_eq!(status_name(&Status::Optimal), "Optimal");
        assert_eq!(status_name(&Status::EvaluationError("bad".into())), "EvaluationError");
    }
}
