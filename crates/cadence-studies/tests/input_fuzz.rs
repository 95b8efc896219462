//! Mutated study files, OpenSim storage files and reference CSVs never make the readers panic:
//! each is read or refused with a message that names the file (issue 16). Seeded, so every run
//! tries the same inputs.

use cadence_studies::goals::tracking::{ReferenceSeries, Sd};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const JUNK: [&str; 16] = ["NaN", "inf", "-1", "1e400", "\"abc\"", "", "0", "[", "]", "=", "\"", "{ a = 1 }", "[[x]]", "1e-300", ",", "\t"];

/// One random edit of `text`: a line dropped, doubled or truncated, a value replaced by junk, a
/// junk token inserted, or the text cut short.
fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return JUNK[rng.below(JUNK.len())].to_string();
    }
    let k = rng.below(lines.len());
    match rng.below(6) {
        0 => {
            lines.remove(k);
        }
        1 => {
            let l = lines[k].clone();
            lines.insert(k, l);
        }
        2 => {
            let cut = rng.below(lines[k].len() + 1);
            lines[k] = lines[k].chars().take(cut).collect();
        }
        3 => {
            // Replace what follows the first separator on the line.
            let l = &lines[k];
            let sep = l.find(['=', ',', '\t']).map_or(l.len(), |i| i + 1);
            lines[k] = format!("{}{}", &l[..sep], JUNK[rng.below(JUNK.len())]);
        }
        4 => {
            let at = rng.below(lines[k].len() + 1);
            let at = (0..=at).rev().find(|&i| lines[k].is_char_boundary(i)).unwrap_or(0);
            lines[k].insert_str(at, JUNK[rng.below(JUNK.len())]);
        }
        _ => lines.truncate(k),
    }
    lines.join("\n") + "\n"
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn mutated_study_files_are_read_or_refused_without_a_panic() {
    let park = repo().join("../shared/data/park2020");
    let data = park.is_dir().then_some(park.as_path());
    if data.is_none() {
        eprintln!("../shared/data/park2020 not found: fuzzing the demo study only");
    }
    let mut files = vec![repo().join("examples/cycling.toml")];
    if data.is_some() {
        files.extend(["tracking.toml", "modern.toml", "moco_formulation.toml"].map(|f| repo().join("examples/park2022").join(f)));
    }
    let mut rng = Rng(9);
    let (mut ok, mut refused) = (0, 0);
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for _ in 0..400 {
            let mut t = mutate(&text, &mut rng);
            for _ in 0..rng.below(3) {
                t = mutate(&t, &mut rng);
            }
            let r = catch_unwind(AssertUnwindSafe(|| cadence_studies::study::parse(&t, file, data)));
            match r {
                Ok(Ok(_)) => ok += 1,
                Ok(Err(e)) => {
                    refused += 1;
                    let msg = e.to_string();
                    assert!(msg.starts_with(&file.display().to_string()), "the message does not name the file: {msg}");
                }
                Err(_) => panic!("the study reader panicked on:\n{t}"),
            }
        }
    }
    println!("{ok} mutated studies read, {refused} refused");
    assert!(refused > 0 && ok > 0);
}

#[test]
fn mutated_storage_and_reference_files_are_read_or_refused_without_a_panic() {
    let sto = "states\nversion=1\nnRows=3\nnColumns=3\ninDegrees=no\nendheader\ntime\tq\tq_speed\n0\t0.1\t1\n0.5\t0.2\t2\n1\t0.3\t3\n";
    let csv = "crank_angle_deg,mean,sd\n0,1,0.5\n90,2,0.5\n180,3,0.5\n270,2,0.5\n360,1,0.5\n";
    let dir = std::env::temp_dir().join(format!("cadence-input-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = Rng(17);
    let (mut ok, mut refused) = (0, 0);
    for k in 0..600 {
        let mut s = mutate(sto, &mut rng);
        let mut c = mutate(csv, &mut rng);
        if k % 3 == 0 {
            s = mutate(&s, &mut rng);
            c = mutate(&c, &mut rng);
        }
        let sto_path = dir.join("f.sto");
        let r = catch_unwind(AssertUnwindSafe(|| cadence_osim::storage::parse_storage(&s, &sto_path)));
        match r {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) => {
                refused += 1;
                assert!(e.to_string().contains("f.sto"), "the message does not name the file: {e}");
            }
            Err(_) => panic!("the storage reader panicked on:\n{s}"),
        }
        let csv_path = dir.join("r.csv");
        std::fs::write(&csv_path, &c).unwrap();
        let r = catch_unwind(AssertUnwindSafe(|| ReferenceSeries::load(&csv_path, "crank_angle_deg", "mean", Sd::Column("sd"))));
        match r {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) => {
                refused += 1;
                assert!(e.contains("r.csv"), "the message does not name the file: {e}");
            }
            Err(_) => panic!("the reference reader panicked on:\n{c}"),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("{ok} mutated inputs read, {refused} refused");
    assert!(refused > 0 && ok > 0);
}
