//! The low-pass filter (`cadence_osim::filter`) against OpenSim 4.6's `TabOpLowPassFilter` on the
//! same table (`tools/reference/osim_lowpass_reference.py`): every value at 6 and 15 Hz.

use cadence_osim::filter::lowpass_table;
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

#[test]
fn lowpass_matches_opensim() {
    let input = cadence_osim::read_storage(fixture("lowpass_input.sto")).unwrap();
    let text = std::fs::read_to_string(fixture("lowpass_opensim.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), input.time.len());
    for fc in [6.0, 15.0] {
        let mut t = input.clone();
        lowpass_table(&mut t, fc, "lowpass_input.sto").unwrap();
        let mut worst: f64 = 0.0;
        for (j, label) in t.labels.iter().enumerate() {
            let col = header.iter().position(|h| *h == format!("{label}_{}hz", fc as i64)).unwrap();
            for (i, row) in rows.iter().enumerate() {
                assert_eq!(row[0], t.time[i]);
                worst = worst.max((t.columns[j][i] - row[col]).abs());
            }
        }
        println!("{fc} Hz: largest difference from OpenSim {worst:.2e}");
        assert!(worst < 1e-12, "{fc} Hz: {worst:e}");
        // The filter did something: the 22 Hz tone is gone at 6 Hz.
        let moved = t.columns[0].iter().zip(&input.columns[0]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(moved > 0.1, "{moved}");
    }
    // Bad input: a cutoff at or above half the sampling rate, too few rows, uneven steps.
    let mut t = input.clone();
    let e = lowpass_table(&mut t, 50.0, "lowpass_input.sto").unwrap_err();
    assert!(e.contains("lowpass_input.sto") && e.contains("below half the sampling rate (50"), "{e}");
    let mut uneven = input.clone();
    uneven.time[10] += 0.003;
    let e = lowpass_table(&mut uneven, 6.0, "x.sto").unwrap_err();
    assert!(e.contains("x.sto: the rows are not uniformly sampled"), "{e}");
    let mut short = input.clone();
    short.time.truncate(3);
    short.columns.iter_mut().for_each(|c| c.truncate(3));
    assert!(lowpass_table(&mut short, 6.0, "s.sto").unwrap_err().contains("3 rows"));
}
