//! A study: model source x task x mesh x solver schedule x outputs, read from one TOML file.
//!
//! - [`file`]: reading and checking the file (errors name the file, line and key);
//! - [`run`]: the runner (build, mesh continuation, solver stages, outputs);
//! - [`summary`]: `summary.json` and the files of a run;
//! - [`sweep`]: cases of a study, each the study with some keys changed.
//!
//! Every key has a default; `docs/study-file.md` lists them.

pub mod file;
pub mod run;
pub mod summary;
pub mod sweep;

use crate::cycling::CyclingTask;
use crate::source::ModelSpec;
use cadence_nlp::SolverOptions;
use cadence_ocp::Scheme;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

pub use file::{load, parse, LoadedStudy, StudyError};

/// A whole study file.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Study {
    pub model: ModelSpec,
    pub task: Task,
    pub mesh: MeshSpec,
    /// The first (or only) solver stage.
    pub solver: SolverOptions,
    /// A second stage from the first one's result with these options (for example an exact
    /// Hessian after a limited-memory start); the result is the second stage's.
    pub polish: Option<SolverOptions>,
    pub output: OutputSpec,
    pub report: ReportSpec,
    pub sweep: SweepSpec,
}

/// What to solve. `[task] kind = "cycling"` (the default); further tasks (inverse problems,
/// gait) are further arms.
#[derive(Clone, Debug, PartialEq)]
pub enum Task {
    Cycling(CyclingTask),
    /// `kind = "inverse"`: the motion given, the muscle controls found (MocoInverse).
    Inverse(crate::inverse::InverseTask),
    /// `kind = "gait"`: walking with foot contact (Moco's example2DWalking problems).
    Gait(crate::gait::GaitTask),
}

impl Default for Task {
    fn default() -> Self {
        Task::Cycling(CyclingTask::default())
    }
}

impl Task {
    pub fn kind_name(&self) -> &'static str {
        match self {
            Task::Cycling(_) => "cycling",
            Task::Inverse(_) => "inverse",
            Task::Gait(_) => "gait",
        }
    }
}

/// `[mesh]`: collocation mesh and scheme.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshSpec {
    /// Mesh points (Hermite-Simpson adds a midpoint between each pair).
    pub nodes: usize,
    pub scheme: Scheme,
    /// Mesh continuation: first run the solver schedule on this many nodes, then start the full
    /// mesh from that solution. Unset: solve the full mesh directly.
    pub warm_start_nodes: Option<usize>,
}

impl Default for MeshSpec {
    fn default() -> Self {
        MeshSpec { nodes: 50, scheme: Scheme::Trapezoidal, warm_start_nodes: None }
    }
}

pub const NODES_MIN: usize = 3;
pub const NODES_MAX: usize = 2000;

/// `[output]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Output folder; relative paths are taken from the study file's folder. Default
    /// `out/<study file stem>`.
    pub dir: Option<PathBuf>,
}

/// `[report]`: a reference solution to overlay on the plots (for example a published optimum).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportSpec {
    pub overlay_label: Option<String>,
    pub overlay_states: Option<PathBuf>,
    pub overlay_controls: Option<PathBuf>,
    /// Gait tasks: ground reaction forces to overlay (`ground_force_<foot>_vx`, `_vy` columns, as
    /// OpenSim's `createExternalLoadsTableForGait` writes them).
    pub overlay_grf: Option<PathBuf>,
    /// Published values to set beside a sweep's results (`[[report.published]]`).
    pub published: Vec<PublishedValues>,
}

/// `[[report.published]]`: a study's published values of one results.csv column, by case, which
/// a sweep's report.html tables beside Cadence's (each also divided by its value at `normalise_to`
/// when given).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PublishedValues {
    /// Where the values come from (a citation).
    pub source: String,
    /// The results.csv column they are comparable with (`sum_mean_activation`, ...).
    pub column: String,
    /// Case name -> the published value.
    pub values: std::collections::BTreeMap<String, f64>,
    /// A case both are divided by (the published trend's reference, for example 90 rpm).
    #[serde(default)]
    pub normalise_to: Option<String>,
    /// What the published number is, where it differs from Cadence's (a short note).
    #[serde(default)]
    pub note: Option<String>,
}

/// `[sweep]`: cases run by `cadence sweep`, each the base study with some keys changed: the
/// listed `[[sweep.cases]]`, then one case per point of `[sweep.grid]` (see
/// [`sweep::expand_grid`], which the loader applies, so `cases` holds both).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepSpec {
    pub cases: Vec<SweepCase>,
    /// Dotted key -> array of values; the Cartesian product of the arrays, in key order.
    pub grid: toml::Table,
    /// Where each case starts from (see [`sweep::plan`]).
    pub warm_start: WarmStart,
    /// The barrier parameter (`mu_init`) of a warm-started case's first solver stage: small, as
    /// the start is near a solution (see [`run::StartPoint`]).
    pub warm_start_mu_init: f64,
}

impl Default for SweepSpec {
    fn default() -> Self {
        SweepSpec { cases: vec![], grid: toml::Table::new(), warm_start: WarmStart::default(), warm_start_mu_init: 1e-6 }
    }
}

/// `[sweep] warm_start`: `"neighbour"` (the default) starts each case from the solution of its
/// nearest earlier case (fixed before anything is solved, so results do not depend on
/// `--jobs`); `"none"` starts every case from the study's own guess.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WarmStart {
    #[default]
    #[serde(alias = "neighbor")]
    Neighbour,
    None,
}

/// One case: `set` maps dotted keys (`mesh.nodes`, `task.effort.weight`; `*` for every element
/// of an array: `task.tracking.*.weight`) to their values in this case.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepCase {
    pub name: String,
    #[serde(default)]
    pub set: toml::Table,
}
