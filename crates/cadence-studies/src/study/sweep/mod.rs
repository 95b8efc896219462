//! Sweeps: cases of a study, each the base study with some keys changed (`[[sweep.cases]]`
//! and the points of `[sweep.grid]`), read and checked before anything is solved:
//!
//! - here: the case list ([`expand_grid`], [`cases`], [`case_text`]);
//! - [`plan`]: the cases of a `--shard` and where each one starts from (warm starts);
//! - [`exec`]: running a plan on `--jobs` workers, resumable;
//! - [`results`]: results.csv from the case folders (also `cadence sweep --merge`), and a
//!   case's solution read back from its files.
//!
//! `docs/sweeps.md` describes them for users.

pub mod exec;
pub mod plan;
pub mod results;

use super::file::{parse, LoadedStudy};
use super::{SweepCase, SweepSpec};

pub use exec::{execute, CaseRun, Finished, Options, Outcome, Written};
pub use plan::{plan, Plan, PlannedCase, Shard, Start};
pub use results::{merge, read_outputs, read_solution, Merged};

/// Largest number of cases a `[sweep.grid]` may make (a typo such as a 1000-element array
/// should be an error, not a night of solves).
pub const MAX_GRID_CASES: usize = 10_000;

/// Appends one case per point of `[sweep.grid]` to the listed cases, then empties the grid.
/// Points go in key order (the table's sorted keys), the first key slowest, so the case list
/// is the same for every run. A case is named by its values, `key=value` joined with `_`, where
/// the key is its last dotted part (`mesh.nodes` -> `nodes=31`), e.g. `nodes=31_weight=0.5`.
/// Errors name the key in `sweep.grid`.
pub fn expand_grid(sweep: &mut SweepSpec) -> Result<(), (String, String)> {
    if sweep.grid.is_empty() {
        return Ok(());
    }
    let mut axes: Vec<(String, Vec<toml::Value>)> = vec![];
    for (key, values) in &sweep.grid {
        let at = format!("sweep.grid.{key}");
        let toml::Value::Array(values) = values else {
            return Err((at, format!("sweep.grid.\"{key}\" must be an array of values, one per grid point, found {}", values.type_str())));
        };
        if values.is_empty() {
            return Err((at, format!("sweep.grid.\"{key}\" is empty: give at least one value")));
        }
        if let Some(v) = values.iter().find(|v| matches!(v, toml::Value::Table(_) | toml::Value::Array(_))) {
            return Err((at, format!("sweep.grid.\"{key}\": values must be numbers, strings or booleans, found {}", v.type_str())));
        }
        axes.push((key.clone(), values.clone()));
    }
    let total = axes.iter().try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()).filter(|&n| n <= MAX_GRID_CASES));
    let Some(total) = total else {
        return Err(("sweep.grid".into(), format!("[sweep.grid] makes more than {MAX_GRID_CASES} cases")));
    };
    for point in 0..total {
        let (mut rest, mut set, mut name) = (point, toml::Table::new(), vec![]);
        // Mixed radix with the last key fastest.
        let mut picks = vec![0; axes.len()];
        for (i, (_, values)) in axes.iter().enumerate().rev() {
            picks[i] = rest % values.len();
            rest /= values.len();
        }
        for ((key, values), &k) in axes.iter().zip(&picks) {
            let v = &values[k];
            let shown = match v {
                toml::Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            name.push(format!("{}={shown}", key.rsplit('.').next().unwrap_or(key)));
            set.insert(key.clone(), v.clone());
        }
        sweep.cases.push(SweepCase { name: name.join("_"), set });
    }
    sweep.grid.clear();
    Ok(())
}

/// Every case of the study, in the study's order, each case's text parsed and checked as a
/// study of its own.
pub fn cases(base: &LoadedStudy) -> Result<Vec<(String, LoadedStudy)>, String> {
    let all = &base.study.sweep.cases;
    if all.is_empty() {
        return Err(format!("{}: no [[sweep.cases]] or [sweep.grid]: `cadence sweep` needs at least one case", base.path.display()));
    }
    let mut out = vec![];
    for c in all {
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
    fn grid_expands_to_named_cases_in_a_fixed_order() {
        let text = "[[cases]]\nname = \"listed\"\n[grid]\n\"mesh.nodes\" = [11, 31]\n\"task.effort.weight\" = [0.5, 1.0, 2.0]\n";
        let mut sweep: SweepSpec = toml::from_str(text).unwrap();
        expand_grid(&mut sweep).unwrap();
        let names: Vec<&str> = sweep.cases.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            ["listed", "nodes=11_weight=0.5", "nodes=11_weight=1.0", "nodes=11_weight=2.0", "nodes=31_weight=0.5", "nodes=31_weight=1.0", "nodes=31_weight=2.0"]
        );
        assert_eq!(sweep.cases[6].set["mesh.nodes"].as_integer(), Some(31));
        assert_eq!(sweep.cases[6].set["task.effort.weight"].as_float(), Some(2.0));
        assert!(sweep.grid.is_empty());
        for (bad, why) in [
            ("[grid]\n\"mesh.nodes\" = 11\n", "must be an array"),
            ("[grid]\n\"mesh.nodes\" = []\n", "is empty"),
            ("[grid]\n\"mesh.nodes\" = [[1]]\n", "values must be numbers"),
        ] {
            let mut s: SweepSpec = toml::from_str(bad).unwrap();
            let (key, msg) = expand_grid(&mut s).unwrap_err();
            assert_eq!(key, "sweep.grid.mesh.nodes");
            assert!(msg.contains(why), "{msg}");
        }
        let mut big: SweepSpec = toml::from_str(&format!("[grid]\na = [{0}]\nb = [{0}]\n", (0..101).map(|i| i.to_string()).collect::<Vec<_>>().join(","))).unwrap();
        assert!(expand_grid(&mut big).unwrap_err().1.contains("more than 10000 cases"));
    }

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
