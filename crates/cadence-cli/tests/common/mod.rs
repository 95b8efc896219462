//! Helpers shared by the `cadence inspect` and `cadence eval` tests: run the binary, its output
//! as text, and the shared data folder (tests skip, saying so, when it is missing).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn cadence(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cadence")).args(args).output().expect("run cadence")
}

pub fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// `shared/data`, found by walking up from the crate folder.
pub fn shared_data() -> Option<PathBuf> {
    let mut dir: Option<&Path> = Some(Path::new(env!("CARGO_MANIFEST_DIR")));
    while let Some(d) = dir {
        let p = d.join("shared").join("data");
        if p.is_dir() {
            return Some(p);
        }
        dir = d.parent();
    }
    None
}

macro_rules! data_or_skip {
    () => {
        match $crate::common::shared_data() {
            Some(d) => d,
            None => {
                println!("skipped: ../shared/data not found");
                return;
            }
        }
    };
}
