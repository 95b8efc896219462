//! Reading a study file: TOML with the sections `[model]`, `[task]`, `[mesh]`, `[solver]`,
//! `[polish]`, `[output]`, `[report]` and `[sweep]`, every key optional.
//!
//! Loading never panics: a file that cannot be read, malformed TOML, an unknown key, a value of
//! the wrong type or out of range, an option that does not apply to the model source all become
//! a [`StudyError`] whose text names the file, the line (when it can be found) and the key, and
//! says what was expected. Paths are relative to the study file's folder, or start with `$data/`
//! to name a file in the data folder given by `--data DIR`.

use super::{MeshSpec, Study, Task, NODES_MAX, NODES_MIN};
use crate::bike_rider::BikeRiderParams;
use crate::cycling::CyclingTask;
use crate::gait::GaitTask;
use crate::inverse::InverseTask;
use crate::source::{ModelEdits, ModelSource, ModelSpec, OsimFile};
use cadence_nlp::SolverOptions;
use serde::de::{self, DeserializeSeed, IntoDeserializer, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::fmt;
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------------------------------------
// `[model]` and `[task]`: a `kind` key picks what the rest of the table is. Keys that belong to
// every kind are taken out of the table as they come (keeping the TOML deserializer's positions
// for bad values); every other key goes straight to the kind's own struct, whose
// `deny_unknown_fields` and defaults apply.

/// A map that hands each key named in `keys` to `take`, which consumes its value from the inner
/// map; other entries pass on (and are recorded in `passed`).
struct KeyFilter<'t, A, F> {
    inner: A,
    keys: &'static [&'static str],
    take: &'t mut F,
    passed: &'t mut Vec<String>,
}

impl<'de, A: MapAccess<'de>, F: FnMut(&str, &mut A) -> Result<(), A::Error>> MapAccess<'de> for KeyFilter<'_, A, F> {
    type Error = A::Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>, A::Error> {
        let mut seed = Some(seed);
        loop {
            // The passed-on key is deserialized inside the inner map's key call, so that an
            // unknown key is reported at its own position.
            match self.inner.next_key_seed(FilterSeed { keys: self.keys, seed: &mut seed, passed: self.passed })? {
                None => return Ok(None),
                Some(Key::Taken(k)) => (self.take)(&k, &mut self.inner)?,
                Some(Key::Other(v)) => return Ok(Some(v)),
            }
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, A::Error> {
        self.inner.next_value_seed(seed)
    }
}

enum Key<V> {
    Taken(String),
    Other(V),
}

/// Reads a key: one of `keys` is reported as taken, any other goes to the wrapped seed.
struct FilterSeed<'s, K> {
    keys: &'static [&'static str],
    seed: &'s mut Option<K>,
    passed: &'s mut Vec<String>,
}

impl<'de, K: DeserializeSeed<'de>> DeserializeSeed<'de> for FilterSeed<'_, K> {
    type Value = Key<K::Value>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        let key = String::deserialize(d)?;
        if self.keys.contains(&key.as_str()) {
            return Ok(Key::Taken(key));
        }
        self.passed.push(key.clone());
        let seed = self.seed.take().ok_or_else(|| de::Error::custom("internal: key seed used twice"))?;
        let d: de::value::StringDeserializer<D::Error> = key.into_deserializer();
        seed.deserialize(d).map(Key::Other)
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum ModelKind {
    #[default]
    BicycleRider,
    Osim,
}

impl<'de> Deserialize<'de> for ModelSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ModelSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table with `kind` and the model's keys")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<ModelSpec, A::Error> {
                let mut kind: Option<ModelKind> = None;
                let mut osim = OsimFile::default();
                let mut osim_keys: Vec<&'static str> = vec![];
                let mut edits = ModelEdits::default();
                let mut take = |key: &str, m: &mut A| -> Result<(), A::Error> {
                    match key {
                        "kind" => {
                            if kind.is_some() {
                                return Err(de::Error::duplicate_field("kind"));
                            }
                            kind = Some(m.next_value()?);
                        }
                        "file" => {
                            osim.file = m.next_value()?;
                            osim_keys.push("file");
                        }
                        "wrap" => {
                            osim.wrap = m.next_value()?;
                            osim_keys.push("wrap");
                        }
                        "muscles" => edits.muscles = m.next_value()?,
                        "springs_to_constraints" => edits.springs_to_constraints = m.next_value()?,
                        "rigid_tendons" => edits.rigid_tendons = m.next_value()?,
                        "move_joint" => edits.move_joint = Some(m.next_value()?),
                        "knee_cuff" => edits.knee_cuff = m.next_value()?,
                        "contact_friction_smoothing" => edits.contact_friction_smoothing = Some(m.next_value()?),
                        "remove_muscles" => edits.remove_muscles = m.next_value()?,
                        "coordinate_actuators" => edits.coordinate_actuators = m.next_value()?,
                        "coordinate_forces" => edits.coordinate_forces = m.next_value()?,
                        "ignore_passive_fiber_forces" => edits.ignore_passive_fiber_forces = m.next_value()?,
                        "active_force_width_scale" => edits.active_force_width_scale = Some(m.next_value()?),
                        "weld_joints" => edits.weld_joints = m.next_value()?,
                        "function_based_paths" => edits.function_based_paths = Some(m.next_value()?),
                        _ => return Err(de::Error::custom(format!("internal: key `{key}` taken but not read"))),
                    }
                    Ok(())
                };
                const KEYS: &[&str] = &["kind", "file", "wrap", "muscles", "springs_to_constraints", "rigid_tendons", "move_joint", "ignore_passive_fiber_forces", "active_force_width_scale", "weld_joints", "function_based_paths", "knee_cuff", "contact_friction_smoothing", "remove_muscles", "coordinate_actuators", "coordinate_forces"];
                let mut passed = vec![];
                let filter = KeyFilter { inner: map, keys: KEYS, take: &mut take, passed: &mut passed };
                let rider = BikeRiderParams::deserialize(de::value::MapAccessDeserializer::new(filter))?;
                let source = match kind.unwrap_or_default() {
                    ModelKind::BicycleRider => {
                        if let Some(k) = osim_keys.first() {
                            return Err(de::Error::custom(format!("model.{k} applies to OpenSim models (kind = \"osim\"), not to the built-in bicycle rider")));
                        }
                        ModelSource::BicycleRider(rider)
                    }
                    ModelKind::Osim => {
                        if let Some(k) = passed.first() {
                            return Err(de::Error::custom(format!("model.{k} applies to the built-in bicycle rider (kind = \"bicycle-rider\"), not to an OpenSim model")));
                        }
                        if !osim_keys.contains(&"file") {
                            return Err(de::Error::missing_field("file"));
                        }
                        ModelSource::Osim(osim)
                    }
                };
                Ok(ModelSpec { source, edits })
            }
        }
        d.deserialize_map(V)
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum TaskKind {
    #[default]
    Cycling,
    Inverse,
    Gait,
}

thread_local! {
    /// `task.kind` as found by a first look at the whole file ([`prescan_task_kind`]): the
    /// `[task]` table's keys go to the kind's own struct as they come, and `kind` may be written
    /// after them, so the kind has to be known before the table is read.
    static TASK_KIND: std::cell::Cell<TaskKind> = const { std::cell::Cell::new(TaskKind::Cycling) };
}

/// `task.kind` of a study's text; the default when absent or not a known kind (the real parse
/// then reports it at its line).
fn prescan_task_kind(text: &str) -> TaskKind {
    let doc: Option<toml::Table> = text.parse().ok();
    doc.and_then(|d| d.get("task")?.get("kind")?.as_str().map(str::to_string))
        .and_then(|k| TaskKind::deserialize(de::value::StrDeserializer::<de::value::Error>::new(&k)).ok())
        .unwrap_or_default()
}

impl<'de> Deserialize<'de> for Task {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Task;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table with the task's keys")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Task, A::Error> {
                let mut kind: Option<TaskKind> = None;
                let mut take = |_: &str, m: &mut A| -> Result<(), A::Error> {
                    if kind.is_some() {
                        return Err(de::Error::duplicate_field("kind"));
                    }
                    kind = Some(m.next_value()?);
                    Ok(())
                };
                let mut passed = vec![];
                let filter = KeyFilter { inner: map, keys: &["kind"], take: &mut take, passed: &mut passed };
                let expected = TASK_KIND.with(|k| k.get());
                let task = match expected {
                    TaskKind::Cycling => Task::Cycling(CyclingTask::deserialize(de::value::MapAccessDeserializer::new(filter))?),
                    TaskKind::Inverse => Task::Inverse(InverseTask::deserialize(de::value::MapAccessDeserializer::new(filter))?),
                    TaskKind::Gait => Task::Gait(GaitTask::deserialize(de::value::MapAccessDeserializer::new(filter))?),
                };
                if kind.unwrap_or_default() != expected {
                    return Err(de::Error::custom("task.kind changed between readings of the file"));
                }
                Ok(task)
            }
        }
        d.deserialize_map(V)
    }
}

// ---------------------------------------------------------------------------------------------
// Errors

/// Why a study file cannot be used. `Display` gives the one-line message for the user.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyError {
    pub file: PathBuf,
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// Dotted key path, e.g. `task.load.power_w`.
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ", line {l}")?;
            if let Some(c) = self.column {
                write!(f, ", column {c}")?;
            }
        }
        if let Some(k) = &self.key {
            write!(f, ", key `{k}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl StudyError {
    pub fn whole_file(file: &Path, message: impl Into<String>) -> Self {
        StudyError { file: file.to_path_buf(), line: None, column: None, key: None, message: message.into() }
    }

    /// An error about `key` (dotted path), located in `text` where possible.
    pub fn at_key(file: &Path, text: &str, key: &str, message: impl Into<String>) -> Self {
        StudyError {
            file: file.to_path_buf(),
            line: line_of_key(text, key),
            column: None,
            key: Some(key.to_string()),
            message: message.into(),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Loading

/// A study read from a file, with every value checked and every path resolved.
#[derive(Clone, Debug)]
pub struct LoadedStudy {
    pub study: Study,
    /// The file as given (for messages), and its folder, against which relative paths resolve.
    pub path: PathBuf,
    pub base_dir: PathBuf,
    /// The file's text (sweep cases are edits of it).
    pub text: String,
    /// `--data DIR`, where `$data/` paths point.
    pub data: Option<PathBuf>,
}

impl LoadedStudy {
    /// The output folder: `--out` (relative to the working directory) if given, else
    /// `[output] dir` or `out/<stem>`, relative to the study file's folder.
    pub fn output_dir(&self, cli_override: Option<&Path>) -> PathBuf {
        if let Some(dir) = cli_override {
            return dir.to_path_buf();
        }
        let dir = match &self.study.output.dir {
            Some(d) => d.clone(),
            None => {
                let stem = self.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "study".into());
                Path::new("out").join(stem)
            }
        };
        if dir.is_absolute() {
            dir
        } else {
            self.base_dir.join(dir)
        }
    }

    /// The cycling task, if the study is one.
    pub fn cycling(&self) -> Option<&CyclingTask> {
        match &self.study.task {
            Task::Cycling(t) => Some(t),
            _ => None,
        }
    }
}

/// Read and check the study file at `path`; `data` is where `$data/` paths point.
pub fn load(path: &Path, data: Option<&Path>) -> Result<LoadedStudy, StudyError> {
    let text = match std::fs::read(path) {
        Ok(bytes) => String::from_utf8(bytes).map_err(|e| {
            StudyError::whole_file(path, format!("the file is not valid UTF-8 text (invalid byte at offset {})", e.utf8_error().valid_up_to()))
        })?,
        Err(e) => {
            let why = match e.kind() {
                std::io::ErrorKind::NotFound => "no such file".to_string(),
                _ => e.to_string(),
            };
            return Err(StudyError::whole_file(path, format!("cannot read the study file: {why}")));
        }
    };
    parse(&text, path, data)
}

/// Parse and check study text; `path` names the file in messages and relative paths resolve
/// against its folder.
pub fn parse(text: &str, path: &Path, data: Option<&Path>) -> Result<LoadedStudy, StudyError> {
    TASK_KIND.with(|k| k.set(prescan_task_kind(text)));
    let parsed: Result<Study, _> = toml::from_str(text);
    TASK_KIND.with(|k| k.set(TaskKind::Cycling));
    let mut study = parsed.map_err(|e| toml_error(e, text, path))?;
    super::sweep::expand_grid(&mut study.sweep).map_err(|(key, msg)| StudyError::at_key(path, text, &key, msg))?;
    let base_dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut loaded = LoadedStudy { study, path: path.to_path_buf(), base_dir, text: text.to_string(), data: data.map(Path::to_path_buf) };
    validate(&loaded.study).map_err(|(key, msg)| StudyError::at_key(path, text, &key, msg))?;
    resolve_paths(&mut loaded).map_err(|(key, msg)| StudyError::at_key(path, text, &key, msg))?;
    Ok(loaded)
}

/// Every file path of the study made absolute or relative to the working directory.
fn resolve_paths(l: &mut LoadedStudy) -> Result<(), (String, String)> {
    let (base, data) = (l.base_dir.clone(), l.data.clone());
    // Every input file is resolved and must exist, so that a missing one is named before
    // anything is built or solved.
    let resolve = |key: &str, p: &mut PathBuf| -> Result<(), (String, String)> {
        let s = p.to_string_lossy().into_owned();
        *p = if let Some(rest) = s.strip_prefix("$data/") {
            match &data {
                Some(d) => d.join(rest),
                None => return Err((key.into(), format!("{key} = \"{s}\" names a file in the data folder: pass --data DIR (for Park 2022: --data ../shared/data/park2020)"))),
            }
        } else if p.is_absolute() {
            p.clone()
        } else {
            base.join(&*p)
        };
        if !p.is_file() {
            return Err((key.into(), format!("{key} = \"{s}\": {}: no such file", p.display())));
        }
        Ok(())
    };
    let st = &mut l.study;
    if let ModelSource::Osim(f) = &mut st.model.source {
        resolve("model.file", &mut f.file)?;
    }
    if let Some(p) = &mut st.model.edits.function_based_paths {
        resolve("model.function_based_paths", p)?;
    }
    match &mut st.task {
        Task::Cycling(task) => {
            for g in &mut task.tracking {
                resolve("task.tracking.reference", &mut g.reference)?;
            }
            if let Some(p) = &mut task.guess.states {
                resolve("task.guess.states", p)?;
            }
            if let Some(p) = &mut task.guess.controls {
                resolve("task.guess.controls", p)?;
            }
        }
        Task::Inverse(task) => {
            resolve("task.kinematics", &mut task.kinematics)?;
            for g in &mut task.control_tracking {
                resolve("task.control_tracking.reference", &mut g.reference)?;
            }
            if let Some(p) = &mut task.external_loads {
                resolve("task.external_loads", p)?;
            }
        }
        Task::Gait(task) => {
            if let Some(t) = &mut task.state_tracking {
                resolve("task.state_tracking.reference", &mut t.reference)?;
            }
            if let Some(t) = &mut task.contact_tracking {
                resolve("task.contact_tracking.external_loads", &mut t.external_loads)?;
            }
            if let Some(p) = &mut task.guess.states {
                resolve("task.guess.states", p)?;
            }
            if let Some(p) = &mut task.guess.controls {
                resolve("task.guess.controls", p)?;
            }
        }
    }
    if let Some(p) = &mut st.report.overlay_states {
        resolve("report.overlay_states", p)?;
    }
    if let Some(p) = &mut st.report.overlay_grf {
        resolve("report.overlay_grf", p)?;
    }
    if let Some(p) = &mut st.report.overlay_controls {
        resolve("report.overlay_controls", p)?;
    }
    Ok(())
}

/// Range and consistency checks beyond what the types enforce. Returns the dotted key and the
/// message.
fn validate(study: &Study) -> Result<(), (String, String)> {
    // Library checks whose messages start with "<key> ..." (model.*, task.*).
    let keyed = |msg: String| -> (String, String) {
        let key = msg.split_whitespace().next().unwrap_or("").trim_end_matches(':').to_string();
        (key, msg)
    };
    if let ModelSource::BicycleRider(r) = &study.model.source {
        r.validate().map_err(keyed)?;
    }
    match &study.task {
        Task::Cycling(task) => task.validate().map_err(keyed)?,
        Task::Inverse(task) => {
            task.validate().map_err(keyed)?;
            if !matches!(study.model.source, ModelSource::Osim(_)) {
                return Err(("task.kind".into(), "task.kind = \"inverse\" needs an OpenSim model (model.kind = \"osim\") with its kinematics".into()));
            }
            if study.mesh.warm_start_nodes.is_some() {
                return Err(("mesh.warm_start_nodes".into(), "mesh.warm_start_nodes does nothing for an inverse task (it starts near its solution from any guess): leave it out".into()));
            }
            if study.report.overlay_states.is_some() {
                return Err(("report.overlay_states".into(), "report overlays are for cycling tasks; an inverse task has none yet".into()));
            }
        }
        Task::Gait(task) => {
            task.validate().map_err(keyed)?;
            if !matches!(study.model.source, ModelSource::Osim(_)) {
                return Err(("task.kind".into(), "task.kind = \"gait\" needs an OpenSim model with foot contact (model.kind = \"osim\")".into()));
            }
            if !study.sweep.cases.is_empty() {
                return Err(("sweep".into(), "sweeps of gait tasks are not supported yet: run each case as its own study".into()));
            }
            if study.mesh.warm_start_nodes.is_some() {
                return Err(("mesh.warm_start_nodes".into(), "mesh.warm_start_nodes is not supported for a gait task yet: leave it out".into()));
            }
            if study.report.overlay_controls.is_some() {
                return Err(("report.overlay_controls".into(), "a gait report overlays joint angles (report.overlay_states) and ground reaction forces (report.overlay_grf), not controls".into()));
            }
        }
    }
    validate_mesh(&study.mesh)?;
    validate_solver("solver", &study.solver)?;
    if let Some(p) = &study.polish {
        validate_solver("polish", p)?;
    }
    if study.output.dir.as_ref().is_some_and(|d| d.as_os_str().is_empty()) {
        return Err(("output.dir".into(), "output.dir is empty: expected a folder path, or leave the key out".into()));
    }
    let r = &study.report;
    let gait = matches!(study.task, Task::Gait(_));
    if r.overlay_grf.is_some() && !gait {
        return Err(("report.overlay_grf".into(), "report.overlay_grf is for gait tasks (ground reaction forces); this task has none".into()));
    }
    match (&r.overlay_states, &r.overlay_controls) {
        (Some(_), None) if !gait => return Err(("report.overlay_controls".into(), "report.overlay_states needs report.overlay_controls as well".into())),
        (None, Some(_)) => return Err(("report.overlay_states".into(), "report.overlay_controls needs report.overlay_states as well".into())),
        _ => {}
    }
    if r.overlay_label.is_some() && r.overlay_states.is_none() && r.overlay_grf.is_none() {
        return Err(("report.overlay_label".into(), "report.overlay_label names an overlay: give report.overlay_states and report.overlay_controls".into()));
    }
    for (i, p) in r.published.iter().enumerate() {
        let key = format!("report.published[{i}]");
        if p.column.is_empty() || p.values.is_empty() {
            return Err((key, "a published entry needs column (a results.csv column) and values (case name -> value)".into()));
        }
        // (A sweep's case is checked as a study of its own, without the case list.)
        let names: Vec<&str> = study.sweep.cases.iter().map(|c| c.name.as_str()).collect();
        for case in p.values.keys().chain(p.normalise_to.iter()) {
            if !names.is_empty() && !names.contains(&case.as_str()) {
                return Err((key, format!("'{case}' is not a case of this sweep (its cases: {})", names.join(", "))));
            }
        }
        if let Some((case, v)) = p.values.iter().find(|(_, v)| !v.is_finite()) {
            return Err((key, format!("the value for '{case}' is {v}: expected a number")));
        }
        if let Some(n) = &p.normalise_to {
            if p.values.get(n).is_none_or(|v| *v == 0.0) {
                return Err((key, format!("normalise_to = '{n}' needs a nonzero published value for that case")));
            }
        }
    }
    let mu = study.sweep.warm_start_mu_init;
    if !(mu > 0.0 && mu <= 1e3) {
        return Err(("sweep.warm_start_mu_init".into(), format!("sweep.warm_start_mu_init = {mu} is out of range: expected a number in (0, 1000]")));
    }
    let mut names = std::collections::BTreeSet::new();
    for c in &study.sweep.cases {
        if c.name.is_empty() || c.name.contains(['/', '\\']) || c.name.starts_with('.') {
            return Err(("sweep.cases.name".into(), format!("sweep case name '{}' must be a plain folder name", c.name)));
        }
        if !names.insert(c.name.as_str()) {
            return Err(("sweep.cases.name".into(), format!("two sweep cases are named '{}': each case needs its own name (and folder)", c.name)));
        }
    }
    Ok(())
}

/// `[mesh]` within range.
fn validate_mesh(mesh: &MeshSpec) -> Result<(), (String, String)> {
    let nodes = mesh.nodes;
    if !(NODES_MIN..=NODES_MAX).contains(&nodes) {
        return Err(("mesh.nodes".into(), format!("mesh.nodes = {nodes} is out of range: expected an integer in [{NODES_MIN}, {NODES_MAX}]")));
    }
    if let Some(w) = mesh.warm_start_nodes {
        if !(NODES_MIN..nodes).contains(&w) {
            return Err((
                "mesh.warm_start_nodes".into(),
                format!("mesh.warm_start_nodes = {w} is out of range: expected an integer in [{NODES_MIN}, {}] (below mesh.nodes)", nodes - 1),
            ));
        }
    }
    Ok(())
}

/// Solver options of the table `section` (`solver`, `polish`): values in range and a backend
/// this build has.
fn validate_solver(section: &str, solver: &SolverOptions) -> Result<(), (String, String)> {
    // SolverOptions::problems() says "<key> must be ...".
    if let Some(p) = solver.problems().into_iter().next() {
        let key = format!("{section}.{}", p.split_whitespace().next().unwrap_or(""));
        return Err((key, format!("{section}.{p}")));
    }
    if solver.print_level > 12 {
        return Err((
            format!("{section}.print_level"),
            format!("{section}.print_level = {} is out of range: expected an integer in [0, 12]", solver.print_level),
        ));
    }
    if !cadence_nlp::backend_available(solver.backend) {
        return Err((
            format!("{section}.backend"),
            format!(
                "{section}.backend = \"ipopt\" is not available in this build of cadence: use \"ripopt\", or rebuild with \
                 `cargo build --release -p cadence-cli --features ipopt` (needs coinor-libipopt-dev)"
            ),
        ));
    }
    Ok(())
}

fn toml_error(e: toml::de::Error, text: &str, path: &Path) -> StudyError {
    let mut message = e.message().trim().replace('\n', "; ");
    // Say what Rust's type names mean.
    for (rust, plain) in [
        ("expected f64", "expected a number"),
        ("expected usize", "expected a non-negative integer"),
        ("expected u8", "expected an integer in [0, 12]"),
        ("expected a boolean", "expected true or false"),
    ] {
        if message.ends_with(rust) {
            message = format!("{}{plain}", &message[..message.len() - rust.len()]);
        }
    }
    let (line, column, key) = match e.span() {
        Some(span) => {
            let (l, c) = line_col(text, span.start);
            (Some(l), Some(c), key_at(text, span.start))
        }
        None => (None, None, None),
    };
    StudyError { file: path.to_path_buf(), line, column, key, message }
}

// ---------------------------------------------------------------------------------------------
// Finding keys in the text (best effort: standard tables, `key = value` lines, dotted keys;
// not keys inside inline tables or on continuation lines).

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text.as_bytes()[..offset];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
    let column = String::from_utf8_lossy(&before[line_start..]).chars().count() + 1;
    (line, column)
}

/// What each line is: a table header or a `key = value` line (with the table it is in).
#[derive(Clone, Debug, PartialEq)]
enum LineKind {
    Header(String),
    Key { table: String, key: String },
    Other,
}

fn normalize_key(raw: &str) -> String {
    raw.split('.').map(|p| p.trim().trim_matches('"').trim_matches('\'')).collect::<Vec<_>>().join(".")
}

fn classify(text: &str) -> Vec<LineKind> {
    let mut table = String::new();
    let mut out = vec![];
    for line in text.lines() {
        let t = line.trim_start();
        let kind = if let Some(rest) = t.strip_prefix('[') {
            let rest = rest.strip_prefix('[').unwrap_or(rest);
            match rest.find(']') {
                Some(end) => {
                    table = normalize_key(&rest[..end]);
                    LineKind::Header(table.clone())
                }
                None => LineKind::Other,
            }
        } else if t.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '"' || c == '\'') {
            match t.find('=') {
                Some(eq) => LineKind::Key { table: table.clone(), key: normalize_key(&t[..eq]) },
                None => LineKind::Other,
            }
        } else {
            LineKind::Other
        };
        out.push(kind);
    }
    out
}

fn join(table: &str, key: &str) -> String {
    if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    }
}

/// The dotted key at a byte offset: the key of its line, or the header it is on.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let (line, _) = line_col(text, offset);
    match classify(text).get(line - 1)? {
        LineKind::Header(t) => Some(t.clone()),
        LineKind::Key { table, key } => Some(join(table, key)),
        LineKind::Other => None,
    }
}

/// 1-based line where the dotted `key` is set (or, failing that, where its table starts).
fn line_of_key(text: &str, key: &str) -> Option<usize> {
    let lines = classify(text);
    let found = lines.iter().position(|l| matches!(l, LineKind::Key { table, key: k } if join(table, k) == key));
    let found = found.or_else(|| {
        // The nearest enclosing table that appears as a header.
        let mut path = key.to_string();
        loop {
            let (parent, _) = path.rsplit_once('.')?;
            if let Some(i) = lines.iter().position(|l| matches!(l, LineKind::Header(t) if t == parent)) {
                return Some(i);
            }
            path = parent.to_string();
        }
    });
    found.map(|i| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(text: &str) -> Study {
        parse(text, Path::new("s.toml"), None).unwrap().study
    }

    fn err(text: &str) -> StudyError {
        parse(text, Path::new("s.toml"), None).unwrap_err()
    }

    fn rider(s: &Study) -> &BikeRiderParams {
        match &s.model.source {
            ModelSource::BicycleRider(r) => r,
            other => panic!("not the rider: {other:?}"),
        }
    }

    #[test]
    fn empty_study_is_all_defaults() {
        let s = ok("");
        assert_eq!(s, Study::default());
        assert_eq!(s.mesh.nodes, 50);
        assert_eq!(s.model.kind_name(), "bicycle-rider");
    }

    #[test]
    fn model_kind_and_parameters_share_the_table() {
        let s = ok("[model]\nheight_m = 1.7\nkind = \"bicycle-rider\"\nmass_kg = 70\n");
        assert_eq!(rider(&s).height_m, 1.7);
        assert_eq!(rider(&s).mass_kg, 70.0);
        let e = err("[model]\nkind = \"opensim\"\n");
        assert!(e.message.contains("unknown variant `opensim`"), "{e}");
        assert_eq!(e.line, Some(2));
    }

    #[test]
    fn options_of_the_other_model_source_are_refused() {
        let e = err("[model]\nkind = \"osim\"\nfile = \"m.osim\"\nheight_m = 1.7\n");
        assert!(e.message.contains("model.height_m applies to the built-in bicycle rider"), "{e}");
        let e = err("[model]\nwrap = \"opensim\"\n");
        assert!(e.message.contains("model.wrap applies to OpenSim models"), "{e}");
        let e = err("[model]\nkind = \"osim\"\n");
        assert!(e.message.contains("missing field `file`"), "{e}");
        // Edits apply to either source.
        let s = ok("[model]\nrigid_tendons = true\nmuscles = \"degroote\"\n");
        assert_eq!(s.model.edits.rigid_tendons, crate::source::RigidTendons::All(true));
        // Input files must exist.
        let e = err("[model]\nkind = \"osim\"\nfile = \"m.osim\"\nrigid_tendons = true\n");
        assert_eq!(e.key.as_deref(), Some("model.file"), "{e}");
        assert!(e.message.contains("no such file"), "{e}");
    }

    #[test]
    fn unknown_key_in_model_names_it_and_its_line() {
        let e = err("[model]\nheight_m = 1.7\nhieght_m = 1\n");
        assert!(e.message.contains("unknown field `hieght_m`"), "{e}");
        assert_eq!(e.key.as_deref(), Some("model.hieght_m"), "{e}");
        assert_eq!(e.line, Some(3), "{e}");
    }

    #[test]
    fn wrong_type_names_the_key() {
        let e = err("[task]\ncadence_rpm = \"fast\"\n");
        assert_eq!(e.key.as_deref(), Some("task.cadence_rpm"), "{e}");
        assert_eq!((e.line, e.column), (Some(2), Some(15)));
        let e = err("[model]\nkind = \"osim\"\nfile = 3\n");
        assert_eq!(e.key.as_deref(), Some("model.file"), "{e}");
    }

    /// `[[report.published]]` names cases of the sweep and a nonzero value to normalise to.
    #[test]
    fn published_values_name_cases_of_the_sweep() {
        let cases = "[[sweep.cases]]\nname = \"a\"\nset = { \"mesh.nodes\" = 11 }\n[[sweep.cases]]\nname = \"b\"\nset = { \"mesh.nodes\" = 13 }\n";
        let e = err(&format!("[[report.published]]\nsource = \"x\"\ncolumn = \"objective\"\nvalues = {{ a = 1.0, c = 2.0 }}\n{cases}"));
        assert_eq!(e.key.as_deref(), Some("report.published[0]"), "{e}");
        assert!(e.message.contains("'c' is not a case of this sweep (its cases: a, b)"), "{e}");
        let e = err(&format!("[[report.published]]\nsource = \"x\"\ncolumn = \"objective\"\nvalues = {{ a = 0.0, b = 2.0 }}\nnormalise_to = \"a\"\n{cases}"));
        assert!(e.message.contains("normalise_to = 'a' needs a nonzero published value"), "{e}");
    }

    #[test]
    fn range_errors_are_located() {
        let e = err("[mesh]\nscheme = \"trapezoidal\"\nnodes = 1\n");
        assert_eq!(e.key.as_deref(), Some("mesh.nodes"));
        assert_eq!(e.line, Some(3));
        let e = err("[task]\n\n[task.load]\nkind = \"constant-power\"\npower_w = -5\n");
        assert_eq!(e.key.as_deref(), Some("task.load.power_w"));
        assert_eq!(e.line, Some(5));
        let e = err("[solver]\ntol = 0\n");
        assert_eq!(e.key.as_deref(), Some("solver.tol"));
        assert_eq!(e.line, Some(2));
        let e = err("[model]\ncrank_length_m = 0.5\n");
        assert_eq!(e.key.as_deref(), Some("model.crank_length_m"));
        assert!(e.message.contains("[0.1, 0.25]"), "{e}");
        let e = err("[polish]\nmax_iter = 1\ntol = -1\n");
        assert_eq!(e.key.as_deref(), Some("polish.tol"), "{e}");
    }

    #[test]
    fn options_that_would_do_nothing_are_refused() {
        let e = err("[task]\ncadence_rpm = 90\nduration_s = 1\n");
        assert!(e.message.contains("not both"), "{e}");
        let e = err("[task]\naccelerations = \"solved\"\n");
        assert!(e.message.contains("explicit"), "{e}");
        let e = err("[task]\naverage_power_tolerance_w = 2\n");
        assert!(e.message.contains("needs task.average_power_w"), "{e}");
        let e = err("[report]\noverlay_states = \"a.sto\"\n");
        assert_eq!(e.key.as_deref(), Some("report.overlay_controls"), "{e}");
        let e = err("[[sweep.cases]]\nname = \"a\"\n[[sweep.cases]]\nname = \"a\"\n");
        assert!(e.message.contains("two sweep cases are named 'a'"), "{e}");
        let e = err("[task]\naverage_power_w = 100\n[task.load]\nkind = \"isokinetic\"\npower_w = 5\n");
        assert!(e.message.contains("unknown field `power_w`"), "{e}");
        let e = err("[model]\nkind = \"osim\"\nfile = \"$data/m.osim\"\n");
        assert!(e.message.contains("pass --data DIR"), "{e}");
    }

    #[test]
    fn a_sweep_grid_becomes_cases_when_the_study_is_read() {
        let ls = parse("[sweep.grid]\n\"mesh.nodes\" = [11, 21]\n", Path::new("s.toml"), None).unwrap();
        let names: Vec<&str> = ls.study.sweep.cases.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["nodes=11", "nodes=21"]);
        let e = err("[sweep.grid]\n\"mesh.nodes\" = 11\n");
        assert_eq!(e.key.as_deref(), Some("sweep.grid.mesh.nodes"), "{e}");
        let e = err("[[sweep.cases]]\nname = \"nodes=11\"\n[sweep.grid]\n\"mesh.nodes\" = [11]\n");
        assert!(e.message.contains("two sweep cases are named 'nodes=11'"), "{e}");
    }

    #[test]
    fn output_dir_resolves_against_the_study_folder() {
        let mut ls = parse("", Path::new("a/b/walk.toml"), None).unwrap();
        assert_eq!(ls.output_dir(None), Path::new("a/b/out/walk"));
        ls.study.output.dir = Some("res".into());
        assert_eq!(ls.output_dir(None), Path::new("a/b/res"));
        assert_eq!(ls.output_dir(Some(Path::new("x"))), Path::new("x"));
    }

    /// `[task] kind = "inverse"`: its keys read wherever `kind` is written, its files resolved
    /// against the study file, and what does not apply to it refused, naming the key.
    #[test]
    fn inverse_tasks_are_read_and_checked() {
        let dir = std::env::temp_dir().join(format!("cadence-inverse-study-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for f in ["m.osim", "q.sto", "grf.xml"] {
            std::fs::write(dir.join(f), "").unwrap();
        }
        let path = dir.join("s.toml");
        let parse_in = |text: &str| parse(text, &path, None);
        let base = "[model]\nkind = \"osim\"\nfile = \"m.osim\"\n[task]\nexternal_loads = \"grf.xml\"\nkinematics = \"q.sto\"\nkind = \"inverse\"\n";
        let s = parse_in(base).unwrap();
        let Task::Inverse(t) = &s.study.task else { panic!("an inverse task") };
        assert_eq!(t.kinematics, dir.join("q.sto"));
        assert_eq!(t.external_loads.as_deref(), Some(dir.join("grf.xml").as_path()));
        assert_eq!(t.excitation_bounds, [0.01, 1.0]);
        // A cycling key is not an inverse task's.
        let e = parse_in(&format!("{base}cadence_rpm = 90\n")).unwrap_err();
        assert!(e.to_string().contains("cadence_rpm") && e.line.is_some(), "{e}");
        // The built-in rider has no kinematics to prescribe.
        let e = parse_in("[task]\nkind = \"inverse\"\nkinematics = \"q.sto\"\n").unwrap_err();
        assert!(e.to_string().contains("needs an OpenSim model"), "{e}");
        // Inverse studies sweep like the others.
        let s = parse_in(&format!("{base}[[sweep.cases]]\nname = \"a\"\n")).unwrap();
        assert_eq!(s.study.sweep.cases.len(), 1);
        let e = parse_in(&format!("{base}reserves_optimal_force = -1\n")).unwrap_err();
        assert!(e.to_string().contains("task.reserves_optimal_force = -1"), "{e}");
        let e = parse_in(&base.replace("q.sto", "missing.sto")).unwrap_err();
        assert!(e.to_string().contains("task.kinematics") && e.to_string().contains("no such file"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
