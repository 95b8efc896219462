//! A sweep's results from its case folders: `results.csv` (one row per finished case, built
//! from the summary.json files present, so an unsharded run, the shards of a cluster job array
//! and `cadence sweep --merge` all make it the same way), and a case's solution and outputs
//! read back from its files.

use super::super::file::LoadedStudy;
use super::super::summary::{inputs_hash, INFEASIBLE, SETUP_ERROR};
use super::{case_settings, cases};
use cadence_ocp::Trajectory;
use std::path::Path;

/// A finished case found in a sweep's output folder.
#[derive(Clone, Debug)]
pub struct MergedCase {
    pub name: String,
    /// The case's study (for the report's plots).
    pub study: LoadedStudy,
    /// Its summary.json.
    pub summary: serde_json::Value,
}

/// The finished cases found in a sweep's output folder.
#[derive(Clone, Debug)]
pub struct Merged {
    /// Every finished case, in the study's order.
    pub present: Vec<MergedCase>,
    /// Every other case of the study, with why it is missing.
    pub missing: Vec<(String, String)>,
    /// results.csv's header and rows.
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Merged {
    /// results.csv's text.
    pub fn csv(&self) -> String {
        let mut text = self.header.join(",") + "\n";
        for r in &self.rows {
            text.push_str(&(r.join(",") + "\n"));
        }
        text
    }

    /// Every case of the study is present and converged.
    pub fn all_converged(&self) -> bool {
        self.missing.is_empty() && self.present.iter().all(|c| c.summary["success"] == true)
    }
}

/// Reads `root/<case>/summary.json` for every case of `base`'s sweep. A case counts when its
/// summary's `study_hash` is the case's (its study unchanged, whatever it was warm-started
/// from: the shards of a job array choose their own parents); summaries written before
/// `study_hash` existed count by `inputs_hash`, which was the same hash.
pub fn merge(base: &LoadedStudy, root: &Path) -> Result<Merged, String> {
    let all = cases(base)?;
    let (mut present, mut missing) = (vec![], vec![]);
    for (name, study) in all {
        let path = root.join(&name).join("summary.json");
        let h = inputs_hash(&study);
        let read = std::fs::read_to_string(&path).ok().and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
        match read {
            Some(v) if v["study_hash"].as_str().or(v["inputs_hash"].as_str()) == Some(h.as_str()) => present.push(MergedCase { name, study, summary: v }),
            Some(_) => missing.push((name, format!("{} was written for other inputs (the study changed since)", path.display()))),
            None => missing.push((name, format!("no {}", path.display()))),
        }
    }
    let (header, rows) = results_table(base, &present);
    Ok(Merged { present, missing, header, rows })
}

/// `results.csv`: one row per case (its summary.json as written): its name, nodes, the keys it
/// sets, the case it was warm-started from, then what it gave. Every cell is a function of the
/// case's inputs (no times), so the same sweep gives the same file, whatever `--jobs`.
fn results_table(base: &LoadedStudy, rows_in: &[MergedCase]) -> (Vec<String>, Vec<Vec<String>>) {
    // The swept keys (other than mesh.nodes, which has its own column), in order of first use.
    let mut keys: Vec<String> = vec![];
    for c in &base.study.sweep.cases {
        for (k, _) in case_settings(c) {
            if k != "mesh.nodes" && !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    // Term groups over every case, in order of first appearance.
    let mut groups: Vec<String> = vec![];
    for MergedCase { summary: s, .. } in rows_in {
        for g in s["term_groups"].as_object().into_iter().flat_map(|m| m.keys()) {
            if !groups.contains(g) {
                groups.push(g.clone());
            }
        }
    }
    let mut header: Vec<String> = vec!["case".into(), "nodes".into()];
    header.extend(keys.iter().cloned());
    header.extend(["warm_start_from", "status", "iterations", "objective"].map(String::from));
    header.extend(groups.iter().map(|g| format!("{g}_term")));
    header.extend(["within_1sd", "average_power_w", "average_cadence_rpm", "max_violation"].map(String::from));
    // The metabolic rate, where any case reports it; the built-in rider's saddle and knee.
    let any = |key: &str| rows_in.iter().any(|c| c.summary[key].is_object());
    let (metabolic, rider, quantities) = (any("metabolics"), any("rider"), any("muscle_quantities"));
    if metabolic {
        header.extend(["metabolic_rate_w", "metabolic_rate_w_per_kg", "gross_efficiency"].map(String::from));
    }
    if rider {
        header.extend(["saddle_setback_m", "saddle_height_m", "peak_knee_flexion_deg", "least_knee_flexion_deg"].map(String::from));
    }
    // Neptune & Hull's measures summed over the muscles.
    use crate::cycling::muscle_quantities::Quantities;
    if quantities {
        header.extend(Quantities::NAMES.iter().map(|n| format!("sum_{n}")));
    }
    // Inverse cases: the equilibrium's largest error, the largest reserve (`reserve_*`, the
    // residuals left out), each joint's peak
    // reaction force (joints in order of first appearance).
    let inverse = rows_in.iter().any(|c| c.summary["max_equilibrium_error"].is_number());
    let mut joints: Vec<String> = vec![];
    for c in rows_in {
        for j in c.summary["joint_reactions"].as_array().into_iter().flatten() {
            if let Some(name) = j["joint"].as_str().filter(|n| !joints.iter().any(|k| k == n)) {
                joints.push(name.to_string());
            }
        }
    }
    if inverse {
        header.extend(["max_equilibrium_error", "largest_reserve_peak"].map(String::from));
        header.extend(joints.iter().map(|j| format!("{j}_peak_force_n")));
    }
    let num = |v: &serde_json::Value, digits: usize| v.as_f64().map(|x| format!("{x:.digits$}")).unwrap_or_default();
    // A CSV cell: no commas or line breaks.
    let cell = |s: &str| s.replace([',', '\n'], ";");
    let mut rows = vec![];
    for MergedCase { name, summary: s, .. } in rows_in {
        let set = base.study.sweep.cases.iter().find(|c| &c.name == name).map(case_settings).unwrap_or_default();
        let nodes = set.iter().find(|(k, _)| k == "mesh.nodes").map(|(_, v)| v.clone()).unwrap_or_else(|| base.study.mesh.nodes.to_string());
        let mut row = vec![name.clone(), nodes];
        for k in &keys {
            row.push(set.iter().find(|(kk, _)| kk == k).map(|(_, v)| cell(v)).unwrap_or_default());
        }
        row.push(s["warm_start_from"].as_str().unwrap_or("").to_string());
        if s["status"] == SETUP_ERROR || s["status"] == INFEASIBLE {
            let what = if s["status"] == INFEASIBLE { "infeasible" } else { "error" };
            row.push(format!("{what}: {}", cell(s["error"].as_str().unwrap_or(""))));
            row.resize(header.len(), String::new());
        } else {
            row.extend([s["status"].as_str().unwrap_or("").to_string(), s["iterations"].to_string(), num(&s["objective"], 6)]);
            row.extend(groups.iter().map(|g| num(&s["term_groups"][g], 6)));
            // Empty when the case tracks nothing.
            let tracks = s["tracking"].as_array().is_some_and(|t| !t.is_empty());
            row.push(if tracks { s["all_within_one_sd"].to_string() } else { String::new() });
            row.extend([num(&s["average_power_w"], 3), num(&s["average_cadence_rpm"], 3)]);
            row.push(s["max_violation"].as_f64().map(|x| format!("{x:.2e}")).unwrap_or_default());
            let m = &s["metabolics"];
            if metabolic {
                row.extend([num(&m["average_total_w"], 3), num(&m["average_total_w_per_kg"], 4), num(&m["gross_efficiency"], 5)]);
            }
            let r = &s["rider"];
            if rider {
                row.extend([num(&r["saddle_setback_m"], 4), num(&r["saddle_height_m"], 4), num(&r["peak_knee_flexion_deg"], 2), num(&r["least_knee_flexion_deg"], 2)]);
            }
            if quantities {
                row.extend(Quantities::NAMES.iter().map(|n| num(&s["muscle_quantities"]["sum"][*n], 6)));
            }
            if inverse {
                row.push(s["max_equilibrium_error"].as_f64().map(|x| format!("{x:.2e}")).unwrap_or_default());
                let reserves = s["actuators"].as_array().into_iter().flatten().filter(|a| a["name"].as_str().is_some_and(|n| n.starts_with("reserve_")));
                let peak = reserves.filter_map(|a| a["peak"].as_f64()).fold(None, |m: Option<f64>, p| Some(m.map_or(p, |m| m.max(p))));
                row.push(peak.map(|p| format!("{p:.4}")).unwrap_or_default());
                for j in &joints {
                    let r = s["joint_reactions"].as_array().into_iter().flatten().find(|r| r["joint"].as_str() == Some(j.as_str()));
                    row.push(r.map(|r| num(&r["peak_force_n"], 2)).unwrap_or_default());
                }
            }
        }
        rows.push(row);
    }
    (header, rows)
}

/// A case's solution from its folder: states.sto and controls.sto as a run writes them (SI
/// units, radians, every state and control of the problem by its name), on the same times.
pub fn read_solution(dir: &Path) -> Result<Trajectory, String> {
    let read = |f: &str| cadence_osim::read_storage(dir.join(f)).map_err(|e| e.to_string());
    let (states, controls) = (read("states.sto")?, read("controls.sto")?);
    if states.time != controls.time {
        return Err(format!("{}: states.sto and controls.sto have different times", dir.display()));
    }
    if states.in_degrees {
        return Err(format!("{}: states.sto is in degrees: expected a file written by cadence (radians)", dir.display()));
    }
    let rows = |t: &cadence_osim::Table| (0..t.nrows()).map(|i| t.row(i)).collect::<Vec<_>>();
    Ok(Trajectory {
        time: states.time.clone(),
        states: rows(&states),
        controls: rows(&controls),
        parameters: vec![],
        state_names: states.labels.clone(),
        control_names: controls.labels.clone(),
        parameter_names: vec![],
    })
}

/// A case's outputs.csv: its labels and rows of numbers.
pub fn read_outputs(dir: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let path = dir.join("outputs.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let labels: Vec<String> = lines.next().unwrap_or("").split(',').map(str::to_string).collect();
    let rows = lines
        .enumerate()
        .map(|(k, l)| l.split(',').map(|v| v.parse::<f64>().map_err(|_| format!("{}, line {}: `{v}` is not a number", path.display(), k + 2))).collect::<Result<Vec<f64>, String>>())
        .collect::<Result<Vec<_>, String>>()?;
    Ok((labels, rows))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::summary::storage_table;

    /// A solution written as a run writes it reads back bit for bit: a resumed sweep warm-starts
    /// a child exactly as the run that solved its parent did.
    #[test]
    fn a_written_solution_reads_back_exactly() {
        let dir = std::env::temp_dir().join(format!("cadence-read-solution-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let time = vec![0.0, 0.1 / 3.0, 2.0 / 3.0];
        let states = vec![vec![1.0 / 3.0, -2e-17, 12345.678901234567], vec![std::f64::consts::PI, 1e300, -0.0], vec![0.1 + 0.2, 5e-324, 7.0]];
        let controls = vec![vec![0.01], vec![1.0 - 1e-16], vec![0.5]];
        let (sn, cn) = (vec!["q".to_string(), "qd".into(), "ft".into()], vec!["e".to_string()]);
        cadence_osim::write_storage(&storage_table("states", &time, &sn, &states), dir.join("states.sto")).unwrap();
        cadence_osim::write_storage(&storage_table("controls", &time, &cn, &controls), dir.join("controls.sto")).unwrap();
        let t = read_solution(&dir).unwrap();
        let bits = |v: &[Vec<f64>]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(t.time.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), time.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
        assert_eq!(bits(&t.states), bits(&states));
        assert_eq!(bits(&t.controls), bits(&controls));
        assert_eq!((t.state_names, t.control_names), (sn, cn));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
