//! Writes the synthetic 3-D cycling data that `examples/inverse3d/cycling.toml` and
//! `cycling-knee.toml` read: `cargo run --release -p cadence-studies --example cycling3d -- DATA`
//! with DATA the shared data folder (`../shared/data`), into `examples/inverse3d/out/cycling3d/`
//! (see `inverse::cycling3d`; the kinematics are made up, the pedal forces Park 2022's means).

use cadence_studies::inverse::cycling3d::{self, CyclingSpec};
use std::path::PathBuf;

fn main() {
    let Some(data) = std::env::args().nth(1).map(PathBuf::from) else {
        eprintln!("usage: cycling3d DATA   (DATA: the shared data folder, e.g. ../shared/data)");
        std::process::exit(2);
    };
    let examples = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/inverse3d");
    let walking = match cadence_studies::study::load(&examples.join("walking.toml"), Some(&data.join("moco-examples/example3DWalking"))) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let out = examples.join("out/cycling3d");
    let result = cadence_studies::source::load(&walking.study.model)
        .and_then(|m| cycling3d::write_park_cycling(&m.model, &CyclingSpec::default(), &data.join("park2020/tracking_data.csv"), &out));
    match result {
        Ok(()) => println!("wrote {}", out.display()),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
