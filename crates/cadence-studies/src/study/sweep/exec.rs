//! Running a [`Plan`]: `jobs` worker threads, each running whole cases; a case is handed to a
//! worker once its parent has finished (the lowest case index first among those ready), and
//! starts from the parent's solution, or from the study's guess when the parent did not
//! converge. Every case's start is fixed by the plan, so its result does not depend on `jobs`
//! or on the order in which cases finish.
//!
//! Each case's files are written as it finishes, each atomically, its summary.json last (the
//! marker of a finished case, see [`summary::write_run`]): a killed sweep loses only the cases in
//! flight. With `resume`, a case whose summary.json has the plan's `inputs_hash` is kept, and
//! its solution is read back from its states.sto and controls.sto (written at full precision,
//! so bit for bit the solution it had) to start its children.

use super::plan::{Plan, PlannedCase, Start};
use super::results::read_solution;
use crate::study::file::LoadedStudy;
use crate::study::run::{self, InverseRunResult, Quiet, RunResult, StartPoint};
use cadence_ocp::Trajectory;
use crate::study::summary::{self, inputs_hash_with, CaseInfo};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{mpsc, Arc, Mutex};
use std::time::Instant;

/// How a plan is run.
pub struct Options<'a> {
    /// The sweep's output folder; case `c` goes into `<root>/c/`.
    pub root: &'a Path,
    /// Worker threads (at least 1).
    pub jobs: usize,
    /// Only these cases of the plan (`--cases`); a parent outside them is read from its folder
    /// when it finished there with the plan's inputs.
    pub only: Option<&'a [String]>,
    /// Keep the cases that finished earlier with the plan's inputs.
    pub resume: bool,
}

/// A case run by [`execute`], as the progress line shows it.
#[derive(Clone, Debug)]
pub struct Finished {
    pub name: String,
    /// Cases finished so far in this run, this one included, and cases to run.
    pub done: usize,
    pub total: usize,
    /// The solver's status, or `SetupError`.
    pub status: String,
    pub success: bool,
    pub iterations: usize,
    pub objective: f64,
    /// Set-up, solve and writing of this case (s).
    pub wall_s: f64,
    pub warm_start_from: Option<String>,
    /// Why the case could not be set up or written.
    pub error: Option<String>,
    /// Estimated time to the end (s): the mean wall time of the finished cases times the rounds
    /// of `jobs` cases still to run (ignores the wait for parents).
    pub eta_s: f64,
}

/// What [`execute`] reports as it goes, on the calling thread.
pub enum Event<'a> {
    /// A case kept from an earlier run (`resume`), before anything runs.
    Kept(&'a str),
    /// A case has finished (its files are written).
    Finished(&'a Finished),
}

/// What [`execute`] did.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    /// Cases kept from an earlier run (`resume`), with whether they converged.
    pub kept: Vec<(String, bool)>,
    /// Every case run, in the order they finished.
    pub finished: Vec<Finished>,
}

impl Outcome {
    /// Every case of this run (kept or run) converged.
    pub fn all_converged(&self) -> bool {
        self.kept.iter().all(|(_, ok)| *ok) && self.finished.iter().all(|f| f.success)
    }
}

/// A solved case, of whichever task its study has.
pub enum CaseRun<'a> {
    Cycling(&'a RunResult),
    Inverse(&'a InverseRunResult),
}

/// What a case's summary.json says about its solve.
#[derive(Clone, Debug)]
pub struct Written {
    pub status: String,
    pub success: bool,
    pub iterations: usize,
    pub objective: f64,
}

/// Writes a solved case's files into its folder and returns what its summary says (the CLI
/// adds its report.html; [`summary::write_run`] and [`summary::write_inverse_run`] do the rest).
/// Called from the worker threads.
pub type WriteCase<'w> = dyn Fn(&Path, &LoadedStudy, CaseRun, &CaseInfo) -> Result<Written, String> + Sync + 'w;

/// The summary.json of `case` in `root` if it finished there with the plan's inputs.
pub fn finished(root: &Path, case: &PlannedCase) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(root.join(&case.name).join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    (v["inputs_hash"].as_str() == Some(case.inputs_hash.as_str())).then_some(v)
}

/// Which of the plan's cases `only` names; an error names a case the study or the shard lacks.
pub fn select(plan: &Plan, only: Option<&[String]>) -> Result<Vec<bool>, String> {
    let Some(names) = only else { return Ok(vec![true; plan.cases.len()]) };
    for n in names {
        if plan.position(n).is_none() {
            return Err(match plan.shard {
                Some(s) if plan.study_cases > plan.cases.len() => format!("--cases: case '{n}' is not in shard {s} (or the study has no such case)"),
                _ => format!("--cases: the study has no sweep case '{n}'"),
            });
        }
    }
    Ok(plan.cases.iter().map(|c| names.contains(&c.name)).collect())
}

/// A case ready to run: its start and what its summary.json will say about it.
struct Job {
    case: usize,
    start: Option<Arc<Trajectory>>,
    info: CaseInfo,
}

/// What a worker sends back.
struct Done {
    case: usize,
    finished: Finished,
    /// The solution, when the case converged (its children start from it).
    solution: Option<Arc<Trajectory>>,
}

/// What a case's parent gave.
enum ParentGave {
    Solution(Arc<Trajectory>),
    /// It did not converge (its status), or could not be set up.
    Failed(String),
    /// It was not run and is not finished in the output folder (why).
    Unavailable(String),
}

/// The job of `case` given what its parent gave (`None` for a case that starts from the guess).
fn job(plan: &Plan, case: usize, parent: Option<ParentGave>) -> Job {
    let c = &plan.cases[case];
    let mut info = CaseInfo { name: c.name.clone(), inputs_hash: c.inputs_hash.clone(), warm_start_from: None, warm_start: String::new() };
    let mut start = None;
    match &c.start {
        Start::Guess(why) => info.warm_start = format!("the study's guess: {why}"),
        Start::Parent(p, d) => {
            let p = &plan.cases[*p].name;
            match parent.unwrap_or_else(|| ParentGave::Unavailable("has no result (an internal error)".into())) {
                ParentGave::Solution(t) => {
                    info.warm_start_from = Some(p.clone());
                    info.warm_start = format!("the solution of case {p} (the nearest earlier case: distance {d:.4} over the swept keys, each over its range)");
                    start = Some(t);
                }
                ParentGave::Failed(status) => info.warm_start = format!("the study's guess: case {p}, its nearest earlier case, did not converge ({status})"),
                ParentGave::Unavailable(why) => {
                    info.warm_start = format!("the study's guess: case {p}, its nearest earlier case, {why}");
                    // Not the plan's start: a later --resume redoes this case.
                    info.inputs_hash = inputs_hash_with(&c.study, &format!("warm start from {p} unavailable"));
                }
            }
        }
    }
    Job { case, start, info }
}

/// What a case that is not run now gives its children: its solution read from its folder.
fn from_folder(root: &Path, case: &PlannedCase) -> ParentGave {
    match finished(root, case) {
        Some(v) if v["success"] == true => match read_solution(&root.join(&case.name)) {
            Ok(mut t) => {
                // An inverse case's files are in the data's time; its problem starts at 0.
                let t0 = v["initial_time"].as_f64().unwrap_or(0.0);
                t.time.iter_mut().for_each(|x| *x -= t0);
                ParentGave::Solution(Arc::new(t))
            }
            Err(e) => ParentGave::Unavailable(format!("finished, but its solution cannot be read ({e})")),
        },
        Some(v) => ParentGave::Failed(v["status"].as_str().unwrap_or("unknown status").to_string()),
        None => ParentGave::Unavailable("is not solved (not among the cases run and not finished in the output folder with the same inputs)".into()),
    }
}

/// Run `job` and write its files.
fn work(plan: &Plan, root: &Path, write: &WriteCase, job: Job) -> Done {
    let t0 = Instant::now();
    let c = &plan.cases[job.case];
    let dir = root.join(&c.name);
    let mut info = job.info;
    let start = job.start.map(|t| StartPoint { trajectory: (*t).clone(), mu_init: Some(plan.warm_start_mu_init) });
    // From `start`, or from the guess when it does not fit: the plan's rule makes this rare (a
    // key that changes the problem's variables with a numeric value).
    fn solve<R>(from: impl Fn(Option<&StartPoint>) -> Result<R, String>, start: Option<&StartPoint>, info: &mut CaseInfo) -> Result<R, String> {
        match start {
            Some(t) => from(Some(t)).or_else(|warm| {
                let r = from(None)?;
                info.warm_start = format!("the study's guess: {}'s solution does not fit this case ({warm})", info.warm_start_from.take().unwrap_or_default());
                Ok(r)
            }),
            None => from(None),
        }
    }
    let run = match &c.study.study.task {
        crate::study::Task::Inverse(_) => solve(|s| run::run_inverse_from(&c.study, &mut Quiet, s), start.as_ref(), &mut info).map(Solved::Inverse),
        _ => solve(|s| run::run_from(&c.study, &mut Quiet, s), start.as_ref(), &mut info).map(Solved::Cycling),
    };
    let mut f = failed(c, info.warm_start_from.clone(), None);
    let mut solution = None;
    match run {
        Ok(r) => match write(&dir, &c.study, r.as_case_run(), &info) {
            Ok(s) => {
                (f.status, f.success, f.iterations, f.objective) = (s.status.clone(), s.success, s.iterations, s.objective);
                if s.success {
                    let mut t = r.into_trajectory();
                    // As read back from the files (cycling problems have no parameters).
                    t.parameters.clear();
                    t.parameter_names.clear();
                    solution = Some(Arc::new(t));
                }
            }
            Err(e) => f.error = Some(e),
        },
        Err(e) => {
            f.status = summary::setup_status(&e).into();
            if let Err(w) = summary::write_setup_error(&dir, &c.study, &info, &e) {
                f.error = Some(format!("{e}; and {w}"));
            } else {
                f.error = Some(e);
            }
        }
    }
    f.wall_s = t0.elapsed().as_secs_f64();
    Done { case: job.case, finished: f, solution }
}

/// A case's result, owned.
enum Solved {
    Cycling(RunResult),
    Inverse(InverseRunResult),
}

impl Solved {
    fn as_case_run(&self) -> CaseRun<'_> {
        match self {
            Solved::Cycling(r) => CaseRun::Cycling(r),
            Solved::Inverse(r) => CaseRun::Inverse(r),
        }
    }
    fn into_trajectory(self) -> Trajectory {
        match self {
            Solved::Cycling(r) => r.solution.trajectory,
            Solved::Inverse(r) => r.solution.trajectory,
        }
    }
}

/// A case that did not finish (set-up error, or `error`), before its fields are filled.
fn failed(c: &PlannedCase, warm_start_from: Option<String>, error: Option<String>) -> Finished {
    Finished {
        name: c.name.clone(),
        done: 0,
        total: 0,
        status: summary::SETUP_ERROR.into(),
        success: false,
        iterations: 0,
        objective: f64::NAN,
        wall_s: 0.0,
        warm_start_from,
        error,
        eta_s: 0.0,
    }
}

/// [`work`], with a panic (a bug) turned into a failed case, so that the other workers and the
/// cases after it go on.
fn work_caught(plan: &Plan, root: &Path, write: &WriteCase, job: Job) -> Done {
    let case = job.case;
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(plan, root, write, job))).unwrap_or_else(|panic| {
        let msg = panic.downcast_ref::<String>().cloned().or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default();
        Done { case, finished: failed(&plan.cases[case], None, Some(format!("internal error (a bug in cadence): {msg}"))), solution: None }
    })
}

/// Run the plan's cases (all, or `only`; without those kept by `resume`) on `jobs` workers.
/// `progress` hears the kept cases, then each case as it finishes.
pub fn execute(plan: &Plan, opts: &Options, write: &WriteCase, progress: &mut dyn FnMut(Event)) -> Result<Outcome, String> {
    let n = plan.cases.len();
    let selected = select(plan, opts.only)?;
    let mut outcome = Outcome::default();
    let mut run_now = vec![false; n];
    for (i, c) in plan.cases.iter().enumerate().filter(|(i, _)| selected[*i]) {
        match finished(opts.root, c).filter(|_| opts.resume) {
            Some(v) => {
                progress(Event::Kept(&c.name));
                outcome.kept.push((c.name.clone(), v["success"] == true));
            }
            None => run_now[i] = true,
        }
    }
    let total = run_now.iter().filter(|r| **r).count();
    // Cases ready to run (by case index) and those waiting for a parent run now.
    let mut ready: BTreeMap<usize, Job> = BTreeMap::new();
    let mut waiting: Vec<Vec<usize>> = vec![vec![]; n];
    for i in (0..n).filter(|&i| run_now[i]) {
        match plan.cases[i].start {
            Start::Parent(p, _) if run_now[p] => waiting[p].push(i),
            Start::Parent(p, _) => {
                ready.insert(i, job(plan, i, Some(from_folder(opts.root, &plan.cases[p]))));
            }
            Start::Guess(_) => {
                ready.insert(i, job(plan, i, None));
            }
        }
    }
    let workers = opts.jobs.max(1).min(total.max(1));
    let (mut in_flight, mut wall_sum) = (0usize, 0.0f64);
    std::thread::scope(|scope| {
        let (job_tx, job_rx) = mpsc::channel::<Job>();
        let (done_tx, done_rx) = mpsc::channel::<Done>();
        let job_rx = Arc::new(Mutex::new(job_rx));
        for _ in 0..workers {
            let (job_rx, done_tx) = (job_rx.clone(), done_tx.clone());
            scope.spawn(move || loop {
                let next = job_rx.lock().map(|rx| rx.recv());
                match next {
                    Ok(Ok(job)) => {
                        if done_tx.send(work_caught(plan, opts.root, write, job)).is_err() {
                            return;
                        }
                    }
                    _ => return,
                }
            });
        }
        drop(done_tx);
        loop {
            while in_flight < workers {
                let Some((_, job)) = ready.pop_first() else { break };
                if job_tx.send(job).is_err() {
                    break;
                }
                in_flight += 1;
            }
            if in_flight == 0 {
                break;
            }
            let Ok(mut done) = done_rx.recv() else { break };
            in_flight -= 1;
            let gave = || match &done.solution {
                Some(t) => ParentGave::Solution(t.clone()),
                None if done.finished.error.is_some() => ParentGave::Failed(summary::SETUP_ERROR.into()),
                None => ParentGave::Failed(done.finished.status.clone()),
            };
            for &child in &waiting[done.case] {
                ready.insert(child, job(plan, child, Some(gave())));
            }
            let f = &mut done.finished;
            wall_sum += f.wall_s;
            f.done = outcome.finished.len() + 1;
            f.total = total;
            let left = total - f.done;
            f.eta_s = wall_sum / f.done as f64 * left.div_ceil(workers) as f64;
            progress(Event::Finished(f));
            outcome.finished.push(done.finished);
        }
        drop(job_tx);
    });
    Ok(outcome)
}
