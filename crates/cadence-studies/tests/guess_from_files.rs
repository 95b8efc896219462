//! A guess read back from Cadence's own states and controls files (`[task.guess] kind = "file"`
//! on the files a run wrote) keeps every variable the files name, accelerations and pedal
//! multipliers included: deriving those again (as for OpenSim's files, which lack them) leaves
//! out the crank load and puts the built-in rider's read-back solution 3e6 away from its own
//! equations of motion.
use cadence_osim::storage::{write_storage, Table};
use cadence_studies::bike_rider::BikeRiderParams;
use cadence_studies::cycling::{self, CyclingTask, GuessKind, GuessSpec};
use cadence_ocp::Trajectory;

fn table(names: &[String], traj: &Trajectory, values: &[Vec<f64>]) -> Table {
    let mut t = Table::new("guess", names.to_vec());
    t.time = traj.time.clone();
    t.columns = (0..names.len()).map(|j| values.iter().map(|row| row[j]).collect()).collect();
    t
}

#[test]
fn own_files_give_back_every_variable_they_name() {
    let params = BikeRiderParams::default();
    let task = CyclingTask { cadence_rpm: Some(90.0), ..Default::default() };
    let kinematic = cycling::build_rider(&params, &task).unwrap();
    let g = &kinematic.guess;
    // A recognisable, non-physical pattern in every control, so a value derived instead of read
    // shows.
    let controls: Vec<Vec<f64>> = g.controls.iter().enumerate().map(|(k, u)| u.iter().enumerate().map(|(i, v)| v + 0.01 * ((k + 3 * i) % 7) as f64).collect()).collect();
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("guess-from-files");
    std::fs::create_dir_all(&dir).unwrap();
    let (states_file, controls_file) = (dir.join("states.sto"), dir.join("controls.sto"));
    write_storage(&table(&g.state_names, g, &g.states), &states_file).unwrap();
    write_storage(&table(&g.control_names, g, &controls), &controls_file).unwrap();
    let from_files = CyclingTask { guess: GuessSpec { kind: GuessKind::File, states: Some(states_file), controls: Some(controls_file) }, ..task };
    let read = cycling::build_rider(&params, &from_files).unwrap().guess;
    assert_eq!(read.time.len(), g.time.len());
    let accel = g.control_names.iter().position(|n| n == "knee_angle_r_accel").expect("an acceleration control");
    let lambda = g.control_names.iter().position(|n| n.starts_with("pedal_r_lambda")).expect("a pedal multiplier control");
    for (k, u) in read.controls.iter().enumerate() {
        for i in [accel, lambda] {
            assert!((u[i] - controls[k][i]).abs() < 1e-12, "{} at row {k}: read {} against the file's {}", g.control_names[i], u[i], controls[k][i]);
        }
        for (i, v) in read.states[k].iter().enumerate() {
            assert!((v - g.states[k][i]).abs() < 1e-12, "{} at row {k}", g.state_names[i]);
        }
    }
}
