//! Sweeps: cases of a study, each the base study with some keys changed (`[[sweep.cases]]`),
//! read and checked before anything is solved, then run one after the other by
//! [`run_cases`] (every case sees the same inputs, so results do not depend on the order).

use super::file::{parse, LoadedStudy};
use super::run::{self, Observer, RunResult};
use super::SweepCase;

/// The cases to run: every case of the study, or those named in `only` (in the study's order).
/// Each case's text is parsed and checked as a study of its own.
pub fn cases(base: &LoadedStudy, only: Option<&[String]>) -> Result<Vec<(String, LoadedStudy)>, String> {
    let all = &base.study.sweep.cases;
    if all.is_empty() {
        return Err(format!("{}: no [[sweep.cases]]: `cadence sweep` needs at least one case", base.path.display()));
    }
    if let Some(names) = only {
        if let Some(n) = names.iter().find(|n| !all.iter().any(|c| &c.name == *n)) {
            return Err(format!("--cases: the study has no sweep case '{n}'"));
        }
    }
    let mut out = vec![];
    for c in all.iter().filter(|c| only.is_none_or(|names| names.contains(&c.name))) {
        let loaded = case_text(&base.text, c).and_then(|t| parse(&t, &base.path, base.data.as_deref()).map_err(|e| e.message));
        match loaded {
            Ok(l) => out.push((c.name.clone(), l)),
            Err(e) => return Err(format!("{}: sweep case '{}': {e}", base.path.display(), c.name)),
        }
    }
    Ok(out)
}

/// The keys a case sets, as `key = value` text, in the case's order.
pub fn case_settings(case: &SweepCase) -> Vec<(String, String)> {
    case.set.iter().map(|(k, v)| (k.clone(), v.to_string())).collect()
}

/// Run every case; `each` sees every result as it comes (to write its files). A case that
/// cannot be set up is an `Err` in its place; the others still run.
pub fn run_cases(
    cases: &[(String, LoadedStudy)],
    observer: &mut dyn Observer,
    mut each: impl FnMut(&str, &LoadedStudy, &Result<RunResult, String>),
) -> Vec<Result<RunResult, String>> {
    let mut results = vec![];
    for (name, l) in cases {
        let r = run::run(l, observer);
        each(name, l, &r);
        results.push(r);
    }
    results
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
}
