//! The study file: a TOML document with the sections `[model]`, `[task]`, `[mesh]`, `[solver]`
//! and `[output]`, every key optional (see docs/study-file.md for the keys, defaults and ranges).
//!
//! Loading never panics: a file that cannot be read, malformed TOML, an unknown key, a value of
//! the wrong type or out of range all become a [`StudyError`] whose text names the file, the line
//! (when it can be found) and the key, and says what was expected.

use cadence_nlp::SolverOptions;
use cadence_ocp::Scheme;
use cadence_studies::bike_rider::BikeRiderParams;
use cadence_studies::cycling::{CyclingTask, LoadSpec};
use serde::de::{self, DeserializeSeed, IntoDeserializer, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// A whole study file.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Study {
    pub model: ModelSpec,
    pub task: CyclingTask,
    pub mesh: MeshSpec,
    pub solver: SolverOptions,
    pub output: OutputSpec,
}

/// Which model the study uses: the built-in bicycle-rider (this module), or an OpenSim model
/// (`kind = "osim"`, read by `osim_study`, which `cadence run` picks before this loader).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    #[default]
    BicycleRider,
    Osim,
}

impl ModelKind {
    pub fn name(&self) -> &'static str {
        match self {
            ModelKind::BicycleRider => "bicycle-rider",
            ModelKind::Osim => "osim",
        }
    }
}

/// `[model]`: `kind` plus the parameters of that kind, side by side in the same table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelSpec {
    pub kind: ModelKind,
    pub rider: BikeRiderParams,
}

/// `[mesh]`: collocation mesh and scheme.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeshSpec {
    /// Mesh points (Hermite-Simpson adds a midpoint between each pair).
    pub nodes: usize,
    pub scheme: Scheme,
    /// Mesh continuation: first solve on this many nodes from the built-in guess, then start the
    /// full mesh from that solution. Unset: solve the full mesh directly.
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

// ---------------------------------------------------------------------------------------------
// `[model]` deserialization: `kind` is read out of the table and every other key goes straight to
// the parameters of that kind, so their own `deny_unknown_fields` and defaults apply and the TOML
// deserializer keeps reporting the position of each bad value.

impl<'de> Deserialize<'de> for ModelSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(ModelVisitor)
    }
}

struct ModelVisitor;

impl<'de> Visitor<'de> for ModelVisitor {
    type Value = ModelSpec;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a table with `kind` and the model's parameters")
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<ModelSpec, A::Error> {
        let mut kind = None;
        let rider = BikeRiderParams::deserialize(de::value::MapAccessDeserializer::new(KindFilter { inner: map, kind: &mut kind }))?;
        Ok(ModelSpec { kind: kind.unwrap_or_default(), rider })
    }
}

/// A map that hides its `kind` entry (storing its value) and passes every other entry on.
pub(crate) struct KindFilter<'k, A> {
    pub(crate) inner: A,
    pub(crate) kind: &'k mut Option<ModelKind>,
}

impl<'de, A: MapAccess<'de>> MapAccess<'de> for KindFilter<'_, A> {
    type Error = A::Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>, A::Error> {
        let mut seed = Some(seed);
        loop {
            // The parameters' key is deserialized inside the inner map's key call, so that an
            // unknown key is reported at its own position.
            match self.inner.next_key_seed(FilterSeed(&mut seed))? {
                None => return Ok(None),
                Some(Key::Kind) => {
                    if self.kind.is_some() {
                        return Err(de::Error::duplicate_field("kind"));
                    }
                    *self.kind = Some(self.inner.next_value()?);
                }
                Some(Key::Other(v)) => return Ok(Some(v)),
            }
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, A::Error> {
        self.inner.next_value_seed(seed)
    }
}

enum Key<V> {
    Kind,
    Other(V),
}

/// Reads a key; `kind` is reported as such, any other key goes to the wrapped seed.
struct FilterSeed<'s, K>(&'s mut Option<K>);

impl<'de, K: DeserializeSeed<'de>> DeserializeSeed<'de> for FilterSeed<'_, K> {
    type Value = Key<K::Value>;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        let key = String::deserialize(d)?;
        if key == "kind" {
            return Ok(Key::Kind);
        }
        let seed = self.0.take().ok_or_else(|| de::Error::custom("internal: key seed used twice"))?;
        let d: de::value::StringDeserializer<D::Error> = key.into_deserializer();
        seed.deserialize(d).map(Key::Other)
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
    fn whole_file(file: &Path, message: impl Into<String>) -> Self {
        StudyError { file: file.to_path_buf(), line: None, column: None, key: None, message: message.into() }
    }

    /// An error about `key` (dotted path), located in `text` where possible.
    pub(crate) fn at_key(file: &Path, text: &str, key: &str, message: impl Into<String>) -> Self {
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

/// A study read from a file (or from built-in text), with every value checked.
#[derive(Clone, Debug)]
pub struct LoadedStudy {
    pub study: Study,
    /// The file as given (for messages), and its folder, against which relative paths resolve.
    pub path: PathBuf,
    pub base_dir: PathBuf,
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
}

/// Read and check the study file at `path`.
pub fn load(path: &Path) -> Result<LoadedStudy, StudyError> {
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
    let base_dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut study = parse(&text, path)?;
    // Reference files are named relative to the study file.
    for g in &mut study.task.tracking {
        if g.reference.is_relative() {
            g.reference = base_dir.join(&g.reference);
        }
    }
    Ok(LoadedStudy { study, path: path.to_path_buf(), base_dir })
}

/// Parse and check study text; `path` is used in messages only.
pub fn parse(text: &str, path: &Path) -> Result<Study, StudyError> {
    let study: Study = toml::from_str(text).map_err(|e| toml_error(e, text, path))?;
    validate(&study).map_err(|(key, msg)| StudyError::at_key(path, text, &key, msg))?;
    Ok(study)
}

pub(crate) fn toml_error(e: toml::de::Error, text: &str, path: &Path) -> StudyError {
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

/// Range checks beyond what the types enforce. Returns the dotted key and the message.
fn validate(study: &Study) -> Result<(), (String, String)> {
    if study.model.kind == ModelKind::Osim {
        return Err(("model.kind".into(), "model.kind = \"osim\" studies are read by the OpenSim study loader (osim_study), not this one".into()));
    }
    // Library checks whose messages start with "<key> = ..." (model.*, task.*).
    let keyed = |msg: String| -> (String, String) {
        let key = msg.split_whitespace().next().unwrap_or("").trim_end_matches(':').to_string();
        (key, msg)
    };
    study.model.rider.validate().map_err(keyed)?;
    study.task.validate().map_err(keyed)?;
    validate_load(&study.task.load)?;
    validate_nodes(study.mesh.nodes)?;
    let nodes = study.mesh.nodes;
    if let Some(w) = study.mesh.warm_start_nodes {
        if !(NODES_MIN..nodes).contains(&w) {
            return Err((
                "mesh.warm_start_nodes".into(),
                format!("mesh.warm_start_nodes = {w} is out of range: expected an integer in [{NODES_MIN}, {}] (below mesh.nodes)", nodes - 1),
            ));
        }
    }
    validate_solver("solver", &study.solver)?;
    if study.output.dir.as_ref().is_some_and(|d| d.as_os_str().is_empty()) {
        return Err(("output.dir".into(), "output.dir is empty: expected a folder path, or leave the key out".into()));
    }
    Ok(())
}

/// `mesh.nodes` within its range.
pub(crate) fn validate_nodes(nodes: usize) -> Result<(), (String, String)> {
    if !(NODES_MIN..=NODES_MAX).contains(&nodes) {
        return Err((
            "mesh.nodes".into(),
            format!("mesh.nodes = {nodes} is out of range: expected an integer in [{NODES_MIN}, {NODES_MAX}]"),
        ));
    }
    Ok(())
}

/// Solver options of the table `section` (`solver`, `polish`): values in range and a backend
/// this build has.
pub(crate) fn validate_solver(section: &str, solver: &SolverOptions) -> Result<(), (String, String)> {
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

/// One range check: `key` must be finite and in `[lo, hi]`.
fn check_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), (String, String)> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err((key.into(), format!("{key} = {v} is out of range: expected a number in [{lo}, {hi}]")))
    }
}

fn validate_load(load: &LoadSpec) -> Result<(), (String, String)> {
    match load {
        LoadSpec::ConstantPower { power_w, inertia_kg_m2 } => {
            check_range("task.load.power_w", *power_w, 0.0, 3000.0)?;
            check_range("task.load.inertia_kg_m2", *inertia_kg_m2, 0.0, 1000.0)?;
        }
        LoadSpec::Isokinetic => {}
        LoadSpec::Road { total_mass_kg, gear_ratio, wheel_radius_m, crr, cda_m2, grade } => {
            check_range("task.load.total_mass_kg", *total_mass_kg, 20.0, 300.0)?;
            check_range("task.load.gear_ratio", *gear_ratio, 0.5, 8.0)?;
            check_range("task.load.wheel_radius_m", *wheel_radius_m, 0.1, 0.5)?;
            check_range("task.load.crr", *crr, 0.0, 0.1)?;
            check_range("task.load.cda_m2", *cda_m2, 0.0, 2.0)?;
            check_range("task.load.grade", *grade, -0.3, 0.3)?;
        }
        LoadSpec::Table { x, torque_nm, inertia_kg_m2, .. } => {
            check_range("task.load.inertia_kg_m2", *inertia_kg_m2, 0.0, 1000.0)?;
            if x.len() < 2 {
                return Err(("task.load.x".into(), format!("task.load.x has {} value(s): expected at least 2", x.len())));
            }
            if torque_nm.len() != x.len() {
                return Err((
                    "task.load.torque_nm".into(),
                    format!("task.load.torque_nm has {} values: expected as many as task.load.x ({})", torque_nm.len(), x.len()),
                ));
            }
            if let Some(i) = (1..x.len()).find(|&i| !(x[i] > x[i - 1])) {
                return Err((
                    "task.load.x".into(),
                    format!("task.load.x must increase strictly: value {} ({}) is not above value {} ({})", i + 1, x[i], i, x[i - 1]),
                ));
            }
            for (key, v) in [("task.load.x", x), ("task.load.torque_nm", torque_nm)] {
                if let Some(bad) = v.iter().find(|t| !t.is_finite()) {
                    return Err((key.into(), format!("{key} contains {bad}: expected finite numbers")));
                }
            }
        }
    }
    // Whatever else the load itself rejects.
    load.build().map(|_| ()).map_err(|e| ("task.load".to_string(), e))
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

    fn err(text: &str) -> StudyError {
        parse(text, Path::new("s.toml")).unwrap_err()
    }

    #[test]
    fn empty_study_is_all_defaults() {
        let s = parse("", Path::new("s.toml")).unwrap();
        assert_eq!(s, Study::default());
        assert_eq!(s.mesh.nodes, 50);
        assert_eq!(s.model.kind, ModelKind::BicycleRider);
    }

    #[test]
    fn model_kind_and_parameters_share_the_table() {
        let s = parse("[model]\nheight_m = 1.7\nkind = \"bicycle-rider\"\nmass_kg = 70\n", Path::new("s.toml")).unwrap();
        assert_eq!(s.model.rider.height_m, 1.7);
        assert_eq!(s.model.rider.mass_kg, 70.0);
        let e = err("[model]\nkind = \"opensim\"\n");
        assert!(e.message.contains("unknown variant `opensim`"), "{e}");
        assert_eq!(e.line, Some(2));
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
    }

    #[test]
    fn output_dir_resolves_against_the_study_folder() {
        let mut ls = LoadedStudy { study: Study::default(), path: "a/b/walk.toml".into(), base_dir: "a/b".into() };
        assert_eq!(ls.output_dir(None), Path::new("a/b/out/walk"));
        ls.study.output.dir = Some("res".into());
        assert_eq!(ls.output_dir(None), Path::new("a/b/res"));
        assert_eq!(ls.output_dir(Some(Path::new("x"))), Path::new("x"));
    }
}
