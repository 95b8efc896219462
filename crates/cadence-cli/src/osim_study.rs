//! Study files whose model is an OpenSim file (`[model] kind = "osim"`): the same sections as
//! the built-in rider's (`[model]`, `[task]`, `[mesh]`, `[solver]`, `[output]`) plus `[report]`
//! and `[sweep]`; docs/study-file.md lists the keys.
//!
//! File paths are relative to the study file's folder, or start with `$data/` to name a file in
//! the folder given by `--data DIR`, which keeps shared data out of the repository.

use crate::study::{KindFilter, MeshSpec, ModelKind, OutputSpec, StudyError};
use cadence_nlp::SolverOptions;
use cadence_studies::osim_pedaling::{OsimModelSpec, OsimPedalingTask};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// `[model]` of an OpenSim study: `kind = "osim"` and the keys of [`OsimModelSpec`] side by
/// side (read as the built-in rider's `[model]` is, see `study::KindFilter`).
#[derive(Clone, Debug, PartialEq)]
pub struct OsimModelTable {
    pub kind: ModelKind,
    pub spec: OsimModelSpec,
}

impl<'de> Deserialize<'de> for OsimModelTable {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = OsimModelTable;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table with `kind` and the model's keys")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<OsimModelTable, A::Error> {
                let mut kind = None;
                let spec = OsimModelSpec::deserialize(serde::de::value::MapAccessDeserializer::new(KindFilter { inner: map, kind: &mut kind }))?;
                Ok(OsimModelTable { kind: kind.unwrap_or(ModelKind::Osim), spec })
            }
        }
        d.deserialize_map(V)
    }
}

/// `[report]`: a reference solution to overlay on the plots (for example a published optimum).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportSpec {
    pub overlay_label: Option<String>,
    pub overlay_states: Option<PathBuf>,
    pub overlay_controls: Option<PathBuf>,
}

/// `[sweep]`: cases run by `cadence sweep`, each the base study with some keys changed.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepSpec {
    pub cases: Vec<SweepCase>,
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

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OsimStudy {
    pub model: OsimModelTable,
    pub task: OsimPedalingTask,
    #[serde(default)]
    pub mesh: MeshSpec,
    #[serde(default)]
    pub solver: SolverOptions,
    /// A second solve from the first one's result with these options (for example an exact
    /// Hessian after a limited-memory start); the result is the second solve's.
    #[serde(default)]
    pub polish: Option<SolverOptions>,
    #[serde(default)]
    pub output: OutputSpec,
    #[serde(default)]
    pub report: ReportSpec,
    #[serde(default)]
    pub sweep: SweepSpec,
}

/// True when the study text declares `[model] kind = "osim"` (malformed text: false, so the
/// general loader reports the error).
pub fn is_osim_study(text: &str) -> bool {
    let Ok(v) = text.parse::<toml::Table>() else { return false };
    v.get("model").and_then(|m| m.get("kind")).and_then(|k| k.as_str()) == Some("osim")
}

/// An OpenSim study, read and with every path resolved.
#[derive(Clone, Debug)]
pub struct LoadedOsimStudy {
    pub study: OsimStudy,
    pub path: PathBuf,
    pub base_dir: PathBuf,
    pub text: String,
}

impl LoadedOsimStudy {
    pub fn model_spec(&self) -> OsimModelSpec {
        self.study.model.spec.clone()
    }

    /// `--out` if given, else `[output] dir` or `out/<stem>` next to the study file.
    pub fn output_dir(&self, cli: Option<&Path>) -> PathBuf {
        if let Some(d) = cli {
            return d.to_path_buf();
        }
        let dir = self.study.output.dir.clone().unwrap_or_else(|| {
            Path::new("out").join(self.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "study".into()))
        });
        if dir.is_absolute() {
            dir
        } else {
            self.base_dir.join(dir)
        }
    }
}

/// Parse study text (already known to be an OpenSim study) and resolve its paths.
pub fn parse(text: &str, path: &Path, data: Option<&Path>) -> Result<LoadedOsimStudy, StudyError> {
    let study: OsimStudy = toml::from_str(text).map_err(|e| crate::study::toml_error(e, text, path))?;
    let base_dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut loaded = LoadedOsimStudy { study, path: path.to_path_buf(), base_dir: base_dir.clone(), text: text.to_string() };
    let err = |key: &str, msg: String| StudyError::at_key(path, text, key, msg);
    let resolve = |key: &str, p: &Path| -> Result<PathBuf, StudyError> {
        let s = p.to_string_lossy();
        if let Some(rest) = s.strip_prefix("$data/") {
            match data {
                Some(d) => Ok(d.join(rest)),
                None => Err(err(key, format!("{key} = \"{s}\" names a file in the data folder: pass --data DIR (for Park 2022: --data ../shared/data/park2020)"))),
            }
        } else if p.is_absolute() {
            Ok(p.to_path_buf())
        } else {
            Ok(base_dir.join(p))
        }
    };
    let st = &mut loaded.study;
    st.model.spec.file = resolve("model.file", &st.model.spec.file)?;
    st.task.guess.states = resolve("task.guess.states", &st.task.guess.states)?;
    st.task.guess.controls = resolve("task.guess.controls", &st.task.guess.controls)?;
    for g in &mut st.task.tracking {
        g.reference = resolve("task.tracking.reference", &g.reference)?;
    }
    if let Some(p) = &st.report.overlay_states {
        st.report.overlay_states = Some(resolve("report.overlay_states", p)?);
    }
    if let Some(p) = &st.report.overlay_controls {
        st.report.overlay_controls = Some(resolve("report.overlay_controls", p)?);
    }
    let checked = crate::study::validate_nodes(st.mesh.nodes)
        .and_then(|_| crate::study::validate_solver("solver", &st.solver))
        .and_then(|_| st.polish.as_ref().map_or(Ok(()), |o| crate::study::validate_solver("polish", o)));
    if let Err((key, msg)) = checked {
        return Err(err(&key, msg));
    }
    Ok(loaded)
}

/// The study text of one sweep case: the base text with the case's keys set.
pub fn case_text(base: &str, case: &SweepCase) -> Result<String, String> {
    let mut doc: toml::Table = base.parse().map_err(|e: toml::de::Error| e.message().to_string())?;
    doc.remove("sweep");
    for (key, value) in &case.set {
        let parts: Vec<&str> = key.split('.').collect();
        let n = set_path(&mut doc, &parts, value).map_err(|e| format!("sweep case '{}': set \"{key}\": {e}", case.name))?;
        if n == 0 {
            return Err(format!("sweep case '{}': set \"{key}\" matches nothing in the study", case.name));
        }
    }
    toml::to_string(&doc).map_err(|e| e.to_string())
}

/// Set `value` at `path` in `table` (creating missing table levels); `*` walks every element
/// of an array. Returns how many places were set.
fn set_path(table: &mut toml::Table, path: &[&str], value: &toml::Value) -> Result<usize, String> {
    let (head, rest) = (path[0], &path[1..]);
    if rest.is_empty() {
        table.insert(head.to_string(), value.clone());
        return Ok(1);
    }
    let entry = table.entry(head.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    set_value(entry, rest, value)
}

fn set_value(v: &mut toml::Value, path: &[&str], value: &toml::Value) -> Result<usize, String> {
    match v {
        toml::Value::Table(t) => set_path(t, path, value),
        toml::Value::Array(items) if path[0] == "*" => {
            let mut n = 0;
            for item in items.iter_mut() {
                n += if path.len() == 1 {
                    *item = value.clone();
                    1
                } else {
                    set_value(item, &path[1..], value)?
                };
            }
            Ok(n)
        }
        _ => Err(format!("'{}' is not a table or an array (use * for every element of an array)", path[0])),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_cases_set_nested_and_array_keys() {
        let base = "[mesh]\nnodes = 31\n[[task.tracking]]\nweight = 1.0\n[[task.tracking]]\nweight = 1.0\n[sweep]\ncases = []\n";
        let mut set = toml::Table::new();
        set.insert("mesh.nodes".into(), toml::Value::Integer(11));
        set.insert("task.tracking.*.weight".into(), toml::Value::Float(0.0));
        set.insert("task.effort.weight".into(), toml::Value::Float(0.5));
        let text = case_text(base, &SweepCase { name: "x".into(), set }).unwrap();
        let t: toml::Table = text.parse().unwrap();
        assert_eq!(t["mesh"]["nodes"].as_integer(), Some(11));
        assert_eq!(t["task"]["tracking"][1]["weight"].as_float(), Some(0.0));
        assert_eq!(t["task"]["effort"]["weight"].as_float(), Some(0.5));
        assert!(t.get("sweep").is_none());
        let mut bad = toml::Table::new();
        bad.insert("mesh.nodes.x".into(), toml::Value::Integer(1));
        assert!(case_text(base, &SweepCase { name: "bad".into(), set: bad }).is_err());
    }

    #[test]
    fn osim_studies_are_recognised() {
        assert!(is_osim_study("[model]\nkind = \"osim\"\nfile = \"a.osim\"\n"));
        assert!(!is_osim_study("[model]\nkind = \"bicycle-rider\"\n"));
        assert!(!is_osim_study("not toml ["));
    }
}
