//! Welds, coordinate couplers and points on lines read from a .osim file and enforced in the
//! constrained dynamics, against OpenSim 4.6 (tools/reference/osim_constraints_reference.py).

mod common;

use cadence_osim::{read_osim, ReadOptions};
use std::collections::HashMap;

/// (sample, quantity, coordinate) -> value.
fn fixture() -> HashMap<(usize, String, String), f64> {
    let text = std::fs::read_to_string(common::fixtures().join("constraints4_dynamics.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            ((f[0].parse().unwrap(), f[1].to_string(), f[2].to_string()), f[4].parse().unwrap())
        })
        .collect()
}

#[test]
fn weld_coupler_and_point_on_line_match_opensim_accelerations() {
    let osim = read_osim(&common::fixtures().join("constraints4.osim"), &ReadOptions { strict: true, ..Default::default() }).unwrap_or_else(|e| panic!("{e}"));
    let model = osim.to_model().unwrap();
    assert_eq!((model.welds.len(), model.coordinate_couplers.len(), model.points_on_lines.len()), (1, 1, 1));
    let holonomic = model.holonomic();
    assert_eq!(holonomic.iter().map(|h| h.len()).sum::<usize>(), 9);
    let mb = &model.multibody;
    let fx = fixture();
    let samples = fx.keys().map(|k| k.0).max().unwrap() + 1;
    assert_eq!(samples, 6);
    let column = |k: usize, quantity: &str| -> Vec<f64> { mb.coordinates.iter().map(|c| fx[&(k, quantity.to_string(), c.name.clone())]).collect() };
    let mut worst = [0.0f64; 3];
    for k in 0..samples {
        let (q, qd, expected) = (column(k, "q"), column(k, "qd"), column(k, "qdd"));
        // OpenSim's assembled state is on every constraint's manifold, as Cadence writes them.
        let zero = vec![0.0; q.len()];
        let kin = mb.kinematics(&q, &zero, &zero);
        for h in &holonomic {
            for e in h.position_error(&q, &kin) {
                worst[0] = worst[0].max(e.abs());
            }
            for e in h.velocity_error(mb, &q, &qd) {
                worst[1] = worst[1].max(e.abs());
            }
        }
        let (qdd, lambda) = mb.forward_dynamics_constrained(&q, &qd, &zero, &[], &model.constraints, &holonomic);
        assert_eq!(lambda.len(), 9);
        let scale = expected.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for (c, (a, b)) in qdd.iter().zip(&expected).enumerate() {
            let err = (a - b).abs() / scale;
            worst[2] = worst[2].max(err);
            assert!(err < 1e-12, "sample {k}, {}: Cadence {a}, OpenSim {b}", mb.coordinates[c].name);
        }
    }
    println!("position error {:.1e}, velocity error {:.1e}, accelerations {:.1e} relative", worst[0], worst[1], worst[2]);
    assert!(worst[0] < 1e-10 && worst[1] < 1e-10, "{worst:?}");
}
