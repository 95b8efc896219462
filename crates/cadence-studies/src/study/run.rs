//! The runner: model source -> task -> problem, then the solver schedule (mesh continuation,
//! then each solver stage from the previous stage's result), then the outputs.

use super::file::LoadedStudy;
use super::Task;
use crate::cycling::outputs::CyclingOutputs;
use crate::cycling::{self, CyclingProblem, LoadSpec};
use crate::inverse::outputs::InverseOutputs;
use crate::inverse::InverseProblem;
use crate::source;
use cadence_nlp::{Iteration, SolverOptions, Status};
use cadence_ocp::{transcribe, OcpSolution, ProblemSize, Trajectory, Transcription};
use serde::Serialize;
use std::time::Instant;

/// What a caller hears while a study runs (the CLI prints it; tests and sweeps may not).
pub trait Observer {
    /// The problem is built: one-line descriptions of what will be solved.
    fn setup(&mut self, _setup: &Setup) {}
    /// A solver stage starts.
    fn stage_start(&mut self, _label: &str) {}
    fn iteration(&mut self, _it: &Iteration) {}
    fn stage_end(&mut self, _stage: &StageSummary) {}
}

/// An observer that ignores everything.
pub struct Quiet;
impl Observer for Quiet {}

/// What was built, for the run's header.
#[derive(Clone, Debug)]
pub struct Setup {
    pub model: String,
    pub task: String,
    pub mesh: String,
    pub size: ProblemSize,
    pub build_time_s: f64,
    /// One line per solver stage.
    pub solver: Vec<String>,
    /// What the model source or the task warned about.
    pub warnings: Vec<String>,
}

/// One solver run.
#[derive(Clone, Debug, Serialize)]
pub struct StageSummary {
    /// `warm start` (the coarse mesh of a continuation) or `full mesh`.
    pub mesh: String,
    pub nodes: usize,
    pub backend: String,
    pub hessian: String,
    pub status: String,
    pub iterations: usize,
    pub objective: f64,
    pub solve_time_s: f64,
    /// Where the stage's time went (evaluation by kind, the solver's own work).
    pub timing: super::summary::TimingJson,
}

/// What one study produced.
pub struct RunResult {
    pub problem: CyclingProblem,
    /// The last stage's solution.
    pub solution: OcpSolution,
    pub outputs: CyclingOutputs,
    /// Every iteration of the full-mesh stages, in order.
    pub log: Vec<Iteration>,
    pub stages: Vec<StageSummary>,
    /// Model and problem construction and the first transcription, before any solve.
    pub build_time_s: f64,
    /// The `[report]` overlay (a published solution, for example), read with the problem's names.
    pub overlay: Option<Trajectory>,
}

impl RunResult {
    /// Iterations of the full-mesh stages.
    pub fn iterations(&self) -> usize {
        self.stages.iter().filter(|s| s.mesh == "full mesh").map(|s| s.iterations).sum()
    }

    /// Solve time of the full-mesh stages (s).
    pub fn solve_time_s(&self) -> f64 {
        self.stages.iter().filter(|s| s.mesh == "full mesh").map(|s| s.solve_time_s).sum()
    }
}

/// Name of a status without its payload (`EvaluationError("...")` -> `EvaluationError`).
pub fn status_name(status: &Status) -> String {
    let debug = format!("{status:?}");
    debug.split(['(', ' ', '{']).next().unwrap_or("").to_string()
}

fn backend_name(o: &SolverOptions) -> String {
    format!("{:?}", o.backend).to_lowercase()
}

fn hessian_name(o: &SolverOptions) -> String {
    format!("{:?}", o.hessian).to_lowercase()
}

/// One line describing a cycling task.
pub fn describe_task(cp: &CyclingProblem) -> String {
    let t = &cp.task;
    let time = match (t.cadence_rpm, t.duration_s) {
        (_, Some(d)) => format!("{d} s"),
        (c, None) => format!("{} rpm", c.unwrap_or(90.0)),
    };
    let revs = if t.revolutions == 1.0 { "1 revolution".to_string() } else { format!("{} revolutions", t.revolutions) };
    let load = match &t.load {
        None => "the model's own crank load".to_string(),
        Some(LoadSpec::ConstantPower { power_w, .. }) => format!("constant-power load {power_w} W"),
        Some(LoadSpec::Isokinetic {}) => "isokinetic ergometer".to_string(),
        Some(LoadSpec::Road { total_mass_kg, gear_ratio, grade, .. }) => format!("road load ({total_mass_kg} kg, gear ratio {gear_ratio}, grade {grade})"),
        Some(LoadSpec::Table { variable, x, .. }) => format!("tabulated load ({} points vs {variable:?})", x.len()),
    };
    let mut s = format!("cycling, {time}, {revs}, {load}, {:?} formulation", t.formulation).to_lowercase();
    let e = &t.effort;
    if e.weight != 0.0 {
        s.push_str(&format!(", minimise {} x integral of sum {:?}^{} over the muscles", e.weight, e.of, e.exponent).to_lowercase());
    }
    if let Some(g) = t.metabolic.as_ref().filter(|g| g.weight != 0.0) {
        s.push_str(&format!(", minimise {} x integral of the smoothed Bhargava 2004 metabolic rate (W/kg)", g.weight));
    }
    if let Some(g) = t.muscle_criterion.as_ref().filter(|g| g.weight != 0.0) {
        s.push_str(&format!(", minimise {} x {}", g.weight, g.describe()));
    }
    if let Some(b) = &t.block_excitations {
        s.push_str(&format!(", block excitations (steepness {}, penalty weight {})", b.steepness, b.weight));
    }
    if !t.excitation_groups.is_empty() {
        let groups: Vec<String> = t.excitation_groups.iter().map(|g| g.join(" + ")).collect();
        s.push_str(&format!(", one excitation for each of {}", groups.join(", ")));
    }
    if let Some(p) = t.average_power_w {
        s.push_str(&format!(", average crank power {p} W"));
    }
    if !t.tracking.is_empty() {
        s.push_str(&format!(", {} tracking goals", t.tracking.len()));
    }
    s.push_str(&format!(", {:?} guess", t.guess.kind).to_lowercase());
    s
}

/// The model, the problem and its transcription on the study's mesh (from the task's guess).
/// Errors are about the study's values, prefixed with its file.
pub fn build(study: &LoadedStudy) -> Result<(CyclingProblem, Transcription), String> {
    let problem = build_problem(study)?;
    let tr = transcribe_guess(study, &problem.problem, &problem.guess)?;
    Ok((problem, tr))
}

/// Any study's problem on its mesh from its guess, whatever the task (for tools that only look
/// at the NLP, such as `kkt-bench`).
pub fn build_transcription(study: &LoadedStudy) -> Result<Transcription, String> {
    match &study.study.task {
        Task::Cycling(_) => Ok(build(study)?.1),
        Task::Inverse(task) => {
            let loaded = source::load(&study.study.model).map_err(|e| format!("{}: {e}", study.path.display()))?;
            let p = crate::inverse::build(loaded, task).map_err(|e| format!("{}: the problem cannot be set up: {e}", study.path.display()))?;
            transcribe_guess(study, &p.problem, &p.guess)
        }
        Task::Gait(task) => {
            let loaded = source::load(&study.study.model).map_err(|e| format!("{}: {e}", study.path.display()))?;
            let p = crate::gait::build(loaded, task).map_err(|e| format!("{}: the problem cannot be set up: {e}", study.path.display()))?;
            transcribe_guess(study, &p.problem, &p.guess)
        }
    }
}

/// The model and the problem (with the task's guess), not yet transcribed.
pub fn build_problem(study: &LoadedStudy) -> Result<CyclingProblem, String> {
    let s = &study.study;
    let loaded = source::load(&s.model).map_err(|e| format!("{}: {e}", study.path.display()))?;
    match &s.task {
        Task::Cycling(task) => cycling::build(loaded, task),
        Task::Inverse(_) => Err("an inverse task has no cycling problem (run::run_inverse solves it, for cadence run and cadence sweep)".into()),
        Task::Gait(_) => Err("a gait task has no cycling problem (cadence run solves it; sweeps of it are not supported yet)".into()),
    }
    .map_err(|e| format!("{}: the problem cannot be set up: {e}", study.path.display()))
}

/// The problem on the study's mesh from `guess`.
fn transcribe_guess(study: &LoadedStudy, problem: &cadence_ocp::Problem, guess: &Trajectory) -> Result<Transcription, String> {
    transcribe(problem, study.study.mesh.scheme, study.study.mesh.nodes, guess).map_err(|e| format!("{}: the problem cannot be set up: {e}", study.path.display()))
}

/// `start` made a guess for `problem`: the same state and control names, its time stretched to
/// the problem's (fixed) duration, so that a case at another cadence starts from the same crank
/// angles.
fn fit_start(study: &LoadedStudy, p: &cadence_ocp::Problem, start: &Trajectory) -> Result<Trajectory, String> {
    if !start.state_names.iter().eq(p.states.iter().map(|v| &v.name)) || !start.control_names.iter().eq(p.controls.iter().map(|v| &v.name)) {
        return Err(format!("{}: the warm start's states and controls are not this problem's", study.path.display()));
    }
    let mut start = start.clone();
    if let (cadence_ocp::Duration::Fixed(t), Some(&last)) = (p.duration, start.time.last()) {
        // Only the time: scaling the speeds to the new duration as well was measured worse on
        // the demo (80 -> 90 rpm at 11 nodes: 23 iterations against 21).
        if last > 0.0 && last != t {
            start.time.iter_mut().for_each(|v| *v *= t / last);
        }
    }
    Ok(start)
}

/// The `[report]` overlay (a published solution, for example) read with `problem`'s names, if
/// the study names one.
pub fn read_overlay(study: &LoadedStudy, problem: &CyclingProblem) -> Result<Option<Trajectory>, String> {
    let r = &study.study.report;
    match (&r.overlay_states, &r.overlay_controls) {
        (Some(st), Some(ct)) => crate::cycling::guess::trajectory_from_files(problem.osim.as_ref(), &problem.model, &problem.vars, &problem.problem, false, st, ct, problem.task.duration())
            .map(Some)
            .map_err(|e| format!("{}: report.overlay_states / report.overlay_controls: {e}", study.path.display())),
        _ => Ok(None),
    }
}

/// Where a run starts from instead of the study's guess: a neighbouring sweep case's solution.
#[derive(Clone, Debug)]
pub struct StartPoint {
    pub trajectory: Trajectory,
    /// The barrier parameter the first solver stage starts from (`None`: the study's
    /// `[solver] mu_init`). An interior-point solve from a solution restarted at the default 0.1
    /// first walks away from it to the central path; measured on the demo at 11 nodes, the
    /// default took 41 to 53 iterations from a neighbour's solution against 43 to 47 from the
    /// guess, 1e-6 took 19 to 21.
    pub mu_init: Option<f64>,
}

/// Build and solve `study`. `Err` is a study that cannot be set up (nothing was solved); a
/// solve that fails is an `Ok` whose solution says why and holds the last iterate.
pub fn run(study: &LoadedStudy, observer: &mut dyn Observer) -> Result<RunResult, String> {
    run_from(study, observer, None)
}

/// The problem transcribed from `start` (fitted to it, see [`fit_start`]) or from `guess`, and
/// the first stage's solver options: a warm start's first stage starts near the solution, so
/// from a small barrier parameter.
fn transcribe_start(study: &LoadedStudy, problem: &cadence_ocp::Problem, guess: &Trajectory, start: Option<&StartPoint>) -> Result<(Transcription, SolverOptions), String> {
    let tr = match start {
        Some(start) => transcribe_guess(study, problem, &fit_start(study, problem, &start.trajectory)?)?,
        None => transcribe_guess(study, problem, guess)?,
    };
    let mut first = study.study.solver.clone();
    if let Some(mu) = start.and_then(|st| st.mu_init) {
        first.mu_init = Some(mu);
    }
    Ok((tr, first))
}

/// [`run`] from `start` instead of the study's guess when given (a sweep's warm start: the
/// solution of a neighbouring case, with the same states and controls; see `fit_start`). A
/// warm-started run skips `mesh.warm_start_nodes`: the coarse mesh is there to find a
/// good start, and a neighbour's solution on the full mesh is a better one. `Err` when `start`
/// does not fit the problem (other state or control names).
pub fn run_from(study: &LoadedStudy, observer: &mut dyn Observer, start: Option<&StartPoint>) -> Result<RunResult, String> {
    let s = &study.study;
    let t0 = Instant::now();
    let problem = build_problem(study)?;
    let (tr, first) = transcribe_start(study, &problem.problem, &problem.guess, start)?;
    // The report's overlay is read now, so that a broken file is found before the solve.
    let overlay = read_overlay(study, &problem)?;
    let build_time_s = t0.elapsed().as_secs_f64();
    let coarse = s.mesh.warm_start_nodes.filter(|_| start.is_none());
    announce(study, &problem.model, describe_task(&problem), &tr, coarse, build_time_s, &first, problem.warnings.clone(), observer);
    let solved = solve_schedule(study, &problem.problem, &problem.guess, tr, &first, coarse, observer)?;
    let outputs = problem.outputs(&solved.solution.trajectory, s.mesh.scheme, |p| solved.transcription.is_mesh_point(p));
    Ok(RunResult { problem, solution: solved.solution, outputs, log: solved.log, stages: solved.stages, build_time_s, overlay })
}

/// Tell the observer what is about to be solved.
#[allow(clippy::too_many_arguments)]
fn announce(
    study: &LoadedStudy,
    model: &cadence_model::model::Model,
    task: String,
    tr: &Transcription,
    coarse: Option<usize>,
    build_time_s: f64,
    first: &SolverOptions,
    warnings: Vec<String>,
    observer: &mut dyn Observer,
) {
    let s = &study.study;
    let (scheme, nodes) = (s.mesh.scheme, s.mesh.nodes);
    let mut schedule: Vec<&SolverOptions> = vec![first];
    schedule.extend(s.polish.as_ref());
    observer.setup(&Setup {
        model: format!(
            "{}: {} coordinates, {} muscles, {} forces, {} constraints",
            s.model.describe(),
            model.multibody.nq(),
            model.muscles.len(),
            model.forces.len(),
            model.constraints.len()
        ),
        task,
        mesh: match coarse {
            Some(w) => format!("{nodes} nodes, {} (first {w} nodes)", scheme.name()),
            None => format!("{nodes} nodes, {}", scheme.name()),
        },
        size: tr.size(),
        build_time_s,
        solver: schedule
            .iter()
            .map(|o| format!("{}, {} Hessian, tol {:e}, max_iter {}", backend_name(o), hessian_name(o), o.tol, o.max_iter))
            .collect(),
        warnings,
    });
}

/// What the solver schedule produced.
pub struct Solved {
    pub solution: OcpSolution,
    /// Every iteration of the full-mesh stages.
    pub log: Vec<Iteration>,
    pub stages: Vec<StageSummary>,
    /// The full mesh's transcription (which points are mesh points).
    pub transcription: Transcription,
}

/// The study's solver schedule on `problem`, whatever the task: with `coarse`, every stage
/// first on that many nodes from `guess`, the full mesh then from its result; then `first`
/// and `[polish]` on the full mesh `tr`, each from the previous stage's result.
fn solve_schedule(
    study: &LoadedStudy,
    problem: &cadence_ocp::Problem,
    guess: &Trajectory,
    mut tr: Transcription,
    first: &SolverOptions,
    coarse: Option<usize>,
    observer: &mut dyn Observer,
) -> Result<Solved, String> {
    let s = &study.study;
    let (scheme, nodes) = (s.mesh.scheme, s.mesh.nodes);
    let mut schedule: Vec<&SolverOptions> = vec![first];
    schedule.extend(s.polish.as_ref());
    let mut stages = vec![];
    let mut run_stage = |tr: &Transcription, opts: &SolverOptions, mesh: &str, n: usize, observer: &mut dyn Observer, log: Option<&mut Vec<Iteration>>| {
        observer.stage_start(&format!("{mesh}: {n} nodes, {} {} Hessian", backend_name(opts), hessian_name(opts)));
        let mut log = log;
        let sol = tr.solve(opts, &mut |it: &Iteration| {
            observer.iteration(it);
            if let Some(l) = log.as_deref_mut() {
                l.push(it.clone());
            }
            true
        });
        let st = StageSummary {
            mesh: mesh.to_string(),
            nodes: n,
            backend: backend_name(opts),
            hessian: hessian_name(opts),
            status: status_name(&sol.status),
            iterations: sol.iterations,
            objective: sol.objective,
            solve_time_s: sol.timing.total_s,
            timing: (&sol.timing).into(),
        };
        observer.stage_end(&st);
        stages.push(st);
        sol
    };

    // Mesh continuation: the whole schedule on the coarse mesh seeds the full mesh.
    if let Some(w) = coarse {
        let mut guess: Trajectory = guess.clone();
        for opts in &schedule {
            let coarse = transcribe(problem, scheme, w, &guess).map_err(|e| format!("{}: the coarse mesh cannot be set up: {e}", study.path.display()))?;
            guess = run_stage(&coarse, opts, "warm start", w, observer, None).trajectory;
        }
        tr = transcribe(problem, scheme, nodes, &guess).map_err(|e| format!("{}: the problem cannot be set up: {e}", study.path.display()))?;
    }
    let mut log = vec![];
    let mut solution = run_stage(&tr, schedule[0], "full mesh", nodes, observer, Some(&mut log));
    for opts in &schedule[1..] {
        // Each later stage starts from the previous stage's result, whatever its status.
        let next = transcribe(problem, scheme, nodes, &solution.trajectory).map_err(|e| format!("{}: the problem cannot be set up: {e}", study.path.display()))?;
        solution = run_stage(&next, opts, "full mesh", nodes, observer, Some(&mut log));
    }
    Ok(Solved { solution, log, stages, transcription: tr })
}

/// What an inverse study produced.
pub struct InverseRunResult {
    pub problem: InverseProblem,
    pub solution: OcpSolution,
    pub outputs: InverseOutputs,
    pub log: Vec<Iteration>,
    pub stages: Vec<StageSummary>,
    pub build_time_s: f64,
}

/// One line describing an inverse task.
pub fn describe_inverse(p: &InverseProblem) -> String {
    let t = &p.task;
    let reserves = p.actuators.iter().filter(|a| a.reserve).count();
    let mut s = format!(
        "inverse, {:.4} to {:.4} s of {}, {} muscles, {} actuators ({reserves} reserves)",
        p.initial_time,
        p.final_time(),
        t.kinematics.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        p.model.muscles.len(),
        p.actuators.len()
    );
    if let Some(l) = &t.external_loads {
        s.push_str(&format!(", external loads {}", l.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default()));
    }
    s.push_str(&format!(", minimise {} x integral of the sum of squared controls", t.control_effort_weight));
    s
}

/// Build and solve an inverse study (`task.kind = "inverse"`).
pub fn run_inverse(study: &LoadedStudy, observer: &mut dyn Observer) -> Result<InverseRunResult, String> {
    run_inverse_from(study, observer, None)
}

/// [`run_inverse`] from `start` instead of the static-optimisation guess when given (a sweep's
/// warm start; `Err` when it does not fit: other states or controls).
pub fn run_inverse_from(study: &LoadedStudy, observer: &mut dyn Observer, start: Option<&StartPoint>) -> Result<InverseRunResult, String> {
    let s = &study.study;
    let Task::Inverse(task) = &s.task else { return Err(format!("{}: not an inverse study", study.path.display())) };
    let t0 = Instant::now();
    let loaded = source::load(&s.model).map_err(|e| format!("{}: {e}", study.path.display()))?;
    let problem = crate::inverse::build(loaded, task).map_err(|e| format!("{}: the problem cannot be set up: {e}", study.path.display()))?;
    let (tr, first) = transcribe_start(study, &problem.problem, &problem.guess, start)?;
    let build_time_s = t0.elapsed().as_secs_f64();
    announce(study, &problem.model, describe_inverse(&problem), &tr, None, build_time_s, &first, problem.warnings.clone(), observer);
    let solved = solve_schedule(study, &problem.problem, &problem.guess, tr, &first, None, observer)?;
    let outputs = problem.outputs(&solved.solution.trajectory, |p| solved.transcription.is_mesh_point(p));
    Ok(InverseRunResult { problem, solution: solved.solution, outputs, log: solved.log, stages: solved.stages, build_time_s })
}

/// What a gait study produced.
pub struct GaitRunResult {
    pub problem: crate::gait::GaitProblem,
    pub solution: OcpSolution,
    pub outputs: crate::gait::outputs::GaitOutputs,
    pub log: Vec<Iteration>,
    pub stages: Vec<StageSummary>,
    pub build_time_s: f64,
    /// The `[report]` overlay (Moco's solution, for example).
    pub overlay: Option<crate::gait::outputs::GaitOverlay>,
}

/// One line describing a gait task.
pub fn describe_gait(p: &crate::gait::GaitProblem) -> String {
    let t = &p.task;
    let mut s = format!("gait, {} stride, {} muscles, {} actuators, {} feet", match t.stride {
        crate::gait::Stride::Half => "half (right-left symmetric)",
        crate::gait::Stride::Full => "full (periodic)",
    }, p.model.muscles.len(), p.actuators.len(), p.feet.len());
    match (t.final_time, t.final_time_range) {
        (Some(t1), _) => s.push_str(&format!(", {:.4} to {:.4} s", t.initial_time, t1)),
        (_, Some([lo, hi])) => s.push_str(&format!(", final time free in [{lo}, {hi}] s")),
        _ => {}
    }
    if let Some(v) = t.average_speed_m_s {
        s.push_str(&format!(", average speed {v} m/s"));
    }
    if t.state_tracking.is_some() {
        s.push_str(", state tracking");
    }
    if t.contact_tracking.is_some() {
        s.push_str(", contact tracking");
    }
    let per = |e: &crate::gait::GaitEffort| if e.divide_by_displacement { " per distance" } else { "" };
    s.push_str(&format!(", effort {} x |u|^{}{}", t.effort.weight, t.effort.exponent, per(&t.effort)));
    if let Some(a) = &t.acceleration_effort {
        s.push_str(&format!(", accelerations {} x |qddot|^{}{}", a.weight, a.exponent, per(a)));
    }
    if let Some(a) = &t.passive_torque_effort {
        s.push_str(&format!(", passive torques {} x |T|^{}{}", a.weight, a.exponent, per(a)));
    }
    s
}

/// Build and solve a gait study (`task.kind = "gait"`).
pub fn run_gait(study: &LoadedStudy, observer: &mut dyn Observer) -> Result<GaitRunResult, String> {
    let s = &study.study;
    let Task::Gait(task) = &s.task else { return Err(format!("{}: not a gait study", study.path.display())) };
    let t0 = Instant::now();
    let loaded = source::load(&s.model).map_err(|e| format!("{}: {e}", study.path.display()))?;
    let problem = crate::gait::build(loaded, task).map_err(|e| format!("{}: the problem cannot be set up: {e}", study.path.display()))?;
    // The report's overlay is read now, so that a broken file is found before the solve.
    let r = &s.report;
    let overlay = match (&r.overlay_states, &r.overlay_grf) {
        (None, None) => None,
        (states, grf) => Some(problem.read_overlay(r.overlay_label.as_deref().unwrap_or("overlay"), states.as_deref(), grf.as_deref()).map_err(|e| format!("{}: {e}", study.path.display()))?),
    };
    let tr = transcribe_guess(study, &problem.problem, &problem.guess)?;
    let build_time_s = t0.elapsed().as_secs_f64();
    announce(study, &problem.model, describe_gait(&problem), &tr, None, build_time_s, &s.solver, problem.warnings.clone(), observer);
    let solved = solve_schedule(study, &problem.problem, &problem.guess, tr, &s.solver, None, observer)?;
    let outputs = problem.outputs(&solved.solution.trajectory, s.mesh.scheme, |p| solved.transcription.is_mesh_point(p));
    Ok(GaitRunResult { problem, solution: solved.solution, outputs, log: solved.log, stages: solved.stages, build_time_s, overlay })
}
