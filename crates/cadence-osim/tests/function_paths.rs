//! Function-based (polynomial) muscle paths against OpenSim 4.6: Moco's example3DWalking model
//! with its FunctionBasedPathSet, lengths, lengthening speeds and moment arms of all 80 muscles
//! at the default state and at a random one (fixture from
//! tools/reference/osim_function_paths_reference.py).

mod common;

use cadence_osim::{read_osim, ReadOptions};
use common::{close, fixtures, read_fixture, shared_data};

#[test]
fn polynomial_paths_match_opensim() {
    let Some(shared) = shared_data() else { return };
    let dir = shared.join("moco-examples/example3DWalking");
    let mut model = read_osim(dir.join("subject_walk_scaled.osim"), &ReadOptions::default()).unwrap().to_model().unwrap();
    let n = cadence_osim::function_paths::apply_function_based_paths(&mut model, &dir.join("subject_walk_scaled_FunctionBasedPathSet.xml")).unwrap();
    assert_eq!(n, 80);
    let mb = &model.multibody;
    let mut worst: f64 = 0.0;
    for s in read_fixture(&fixtures().join("subject_walk_scaled_fbp.csv")) {
        let get = |q: &str, name: &str| s.scalar[&(q.to_string(), name.to_string())];
        let q: Vec<f64> = mb.coordinates.iter().map(|c| get("q", &c.name)).collect();
        let qd: Vec<f64> = mb.coordinates.iter().map(|c| get("qd", &c.name)).collect();
        let kin = mb.kinematics(&q, &qd, &vec![0.0; q.len()]);
        for m in &model.muscles {
            let p = m.path.at(mb, &kin, &q);
            let (l, v, g) = (p.length(), p.lengthening_speed(&qd), p.length_gradient());
            for (what, got, want) in [("length", l, get("length", &m.name)), ("speed", v, get("speed", &m.name))] {
                worst = worst.max((got - want).abs());
                assert!(close(got, want, 1e-12), "{} {what}: Cadence {got}, OpenSim {want}", m.name);
            }
            for ((quantity, name, coord), want) in &s.indexed {
                if quantity != "ma" || *name != m.name {
                    continue;
                }
                let got = -g[mb.coordinate_index(coord).unwrap()];
                worst = worst.max((got - want).abs());
                assert!(close(got, *want, 1e-12), "{} moment arm about {coord}: Cadence {got}, OpenSim {want}", m.name);
            }
        }
    }
    println!("worst absolute difference {worst:.2e}");
}
