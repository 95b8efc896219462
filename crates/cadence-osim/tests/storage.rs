//! Reading the storage files in shared/data, and writing them back.

mod common;

use cadence_osim::storage::{format_storage, parse_storage, read_storage, write_storage};

#[test]
fn reads_every_shared_storage_file() {
    let Some(data) = common::shared_data() else { return };
    let cases: &[(&str, usize, usize, bool, &str)] = &[
        ("park2020/N31_Equal_Optimal_States.sto", 31, 50, false, "crank_angle"),
        ("park2020/N31_Equal_Optimal_Controls.sto", 31, 18, false, "gasmed_r"),
        ("park2020/Pedaling_Model.osim_states.sto", 1696, 50, false, "knee_angle_l_u"),
        ("park2020/Pedaling_Model.osim_controls.sto", 1696, 18, false, "tibant_l"),
        ("opensim-models/subject01_walk_IK.mot", 151, 10, true, "knee_angle_r"),
        ("opensim-models/subject01_walk_grf.mot", 1501, 18, true, "1_ground_force_vy"),
        ("opensim-models/subject01_walk_ID.sto", 151, 10, false, "knee_angle_r_moment"),
    ];
    for &(file, rows, cols, deg, label) in cases {
        let t = read_storage(data.join(file)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((t.nrows(), t.ncols(), t.in_degrees), (rows, cols, deg), "{file}");
        assert_eq!(t.time_label, "time", "{file}");
        let c = t.column(label).unwrap_or_else(|| panic!("{file}: no column {label}"));
        assert!(c.iter().all(|v| v.is_finite()), "{file}");
        assert!(t.time.windows(2).all(|w| w[1] >= w[0]), "{file}: time not increasing");
    }
    // Spot values, as printed in the files.
    let ik = read_storage(data.join("opensim-models/subject01_walk_IK.mot")).unwrap();
    assert_eq!(ik.column("pelvis_tilt").unwrap()[0], 10.32995988);
    assert!(ik.comments.iter().any(|c| c.contains("degrees")));
    let st = read_storage(data.join("park2020/N31_Equal_Optimal_States.sto")).unwrap();
    assert_eq!(st.column("hip_flexion_r").unwrap()[1], 0.72946327175543);
    assert_eq!(st.name, "Pedaling_Model.osim_Optimal_States_14-Dec-2019");
}

#[test]
fn shared_files_round_trip_through_the_writer() {
    let Some(data) = common::shared_data() else { return };
    let dir = std::env::temp_dir().join(format!("cadence-osim-storage-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for file in ["park2020/N31_Equal_Optimal_States.sto", "opensim-models/subject01_walk_grf.mot"] {
        let t = read_storage(data.join(file)).unwrap();
        let out = dir.join(std::path::Path::new(file).file_name().unwrap());
        write_storage(&t, &out).unwrap();
        let back = read_storage(&out).unwrap();
        assert_eq!(back.labels, t.labels);
        assert_eq!(back.time, t.time);
        assert_eq!(back.columns, t.columns);
        assert_eq!(back.in_degrees, t.in_degrees);
        // Writing is deterministic.
        assert_eq!(format_storage(&back), format_storage(&t));
        let _ = parse_storage(&format_storage(&t), &out).unwrap();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn truncated_shared_file_names_the_problem() {
    let Some(data) = common::shared_data() else { return };
    let path = data.join("park2020/N31_Equal_Optimal_Controls.sto");
    let text = std::fs::read_to_string(&path).unwrap();
    let cut = &text[..text.len() * 2 / 3];
    let err = parse_storage(cut, &path).unwrap_err();
    // Either the last row is cut mid-way (wrong field count) or whole rows are missing.
    let msg = err.to_string();
    assert!(msg.contains("N31_Equal_Optimal_Controls.sto:"), "{msg}");
    assert!(msg.contains("expected 19 values") || msg.contains("nRows=31"), "{msg}");
}

fn bad(text: &str) -> cadence_osim::Error {
    parse_storage(text, std::path::Path::new("bad.sto")).unwrap_err()
}

#[test]
fn wrong_field_counts_and_repeated_labels_name_file_and_line() {
    let header = "states\nversion=1\ninDegrees=no\nendheader\ntime\tq\tu\n";
    for row in ["0.1\t1", "0.1\t1\t2\t3"] {
        let e = bad(&format!("{header}0\t1\t2\n{row}\n"));
        assert_eq!((e.file.to_str(), e.line), (Some("bad.sto"), Some(7)), "{e}");
        let found = row.split('\t').count();
        assert_eq!(e.to_string(), format!("bad.sto:7: expected 3 values (one per column label on line 5), found {found}"));
    }
    let e = bad("states\nendheader\ntime\tq\tu\tq\n0\t1\t2\t3\n");
    assert_eq!(e.to_string(), "bad.sto:3: column label 'q' appears twice (columns 2 and 4); labels must be unique");
}

#[test]
fn time_must_increase_strictly() {
    let header = "states\nendheader\ntime\tq\n";
    let e = bad(&format!("{header}0\t1\n0.1\t2\n0.1\t3\n"));
    assert_eq!(e.to_string(), "bad.sto:6: column 'time': time 0.1 does not come after 0.1 (line 5): time must increase strictly");
    let e = bad(&format!("{header}0\t1\n0.2\t2\n\n0.1\t3\n"));
    assert_eq!(e.to_string(), "bad.sto:7: column 'time': time 0.1 does not come after 0.2 (line 5): time must increase strictly");
    let e = bad(&format!("{header}0\t1\nNaN\t2\n"));
    assert_eq!(e.to_string(), "bad.sto:5: column 'time': time must be a finite number, found NaN");
}

/// NaN data values are read, not refused: OpenSim writes them (a MocoTrajectory file has its
/// parameters in the first row and NaN in the others).
#[test]
fn nan_data_values_are_kept_and_in_degrees_is_exposed() {
    let text = "inDegrees=yes\nnum_parameters=1\nDataType=double\nversion=3\nendheader\ntime\t/jointset/j/q/value\tmass\n0\t10\t2.5\n0.1\t20\tNaN\n";
    let t = parse_storage(text, std::path::Path::new("solution.sto")).unwrap();
    assert!(t.in_degrees);
    assert_eq!(t.column("mass").unwrap()[0], 2.5);
    assert!(t.column("mass").unwrap()[1].is_nan());
    let t = parse_storage(&text.replace("inDegrees=yes", "inDegrees=no"), std::path::Path::new("solution.sto")).unwrap();
    assert!(!t.in_degrees);
}
