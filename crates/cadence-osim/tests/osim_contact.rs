//! A HuntCrossleyForce with two parameter sets, two spheres and two half-spaces (every pair
//! kind: sphere on half-space with equal and with different parameters, sphere on sphere)
//! against OpenSim 4.6's record values (tools/reference/osim_contact_reference.py).

mod common;

use cadence_model::force::{ContactPair, ForceElement};
use cadence_osim::{read_osim, ReadOptions};

#[test]
fn hunt_crossley_with_several_parameter_sets_matches_opensim() {
    check("contact4");
}

/// The same with a ContactMesh on ball2, deep in the floor: OpenSim applies no force to it.
#[test]
fn hunt_crossley_applies_no_force_to_a_mesh_as_in_opensim() {
    let model = read_osim(common::fixtures().join("contact4_mesh.osim"), &ReadOptions { strict: true, ..Default::default() }).unwrap();
    assert!(model.report.warnings.iter().any(|n| n.note.contains("'ball2_mesh' is a ContactMesh")), "{}", model.report);
    check("contact4_mesh");
}

fn check(stem: &str) {
    let model = read_osim(common::fixtures().join(format!("{stem}.osim")), &ReadOptions { strict: true, ..Default::default() }).unwrap_or_else(|e| panic!("{e}"));
    let mb = &model.multibody;
    let ForceElement::HuntCrossleyForce(hc) = &model.forces[0].element else { panic!("not a HuntCrossleyForce") };
    // ball1-floor, ball1-ball2, ball1-wall, floor-ball2, ball2-wall: two half-spaces never meet.
    assert_eq!(hc.contacts.len(), 5);
    assert_eq!(hc.contacts.iter().filter(|c| matches!(c.geometry, ContactPair::SphereSphere(_))).count(), 1);
    let refs = common::read_fixture(&common::fixtures().join(format!("{stem}_forces.csv")));
    let (mut worst, mut loaded) = (0.0f64, 0);
    let mut active = vec![0; hc.contacts.len()];
    for (k, s) in refs.iter().enumerate() {
        let by_name = |q: &str| model.coordinate_names.iter().map(|n| s.scalar[&(q.to_string(), n.clone())]).collect::<Vec<f64>>();
        let (q, qd) = (by_name("q"), by_name("qd"));
        let kin = mb.kinematics(&q, &qd, &vec![0.0; mb.nq()]);
        let applied = model.forces[0].element.apply(mb, &kin, &q, &qd, 0.0, 0.0);
        for (n, c) in active.iter_mut().zip(&hc.contacts) {
            *n += c.contact(mb, &kin).is_some() as usize;
        }
        for ball in ["ball1", "ball2"] {
            let b = mb.bodies.iter().position(|x| x.name == ball).unwrap();
            let (force, torque) = common::load_on_body(&applied, b, kin.pose[b].pos);
            let rec = |what: &str, i: usize| s.scalar[&("record".to_string(), format!("contact.{ball}.{what}.{}", ["X", "Y", "Z"][i]))];
            let scale = 1.0 + (0..3).map(|i| rec("force", i).abs()).fold(0.0, f64::max);
            for i in 0..3 {
                worst = worst.max((force[i] - rec("force", i)).abs() / scale).max((torque[i] - rec("torque", i)).abs() / scale);
            }
            if scale > 2.0 {
                loaded += 1;
            } else if k == 0 {
                assert!(force.iter().chain(&torque).all(|v| *v == 0.0), "sample 0 is out of contact");
            }
        }
    }
    println!("{stem}: {loaded} of {} ball samples loaded, contacts active in {active:?} samples; force and torque within {worst:.1e} (relative to 1 + |F|)", 2 * refs.len());
    assert_eq!(loaded, 18, "every ball is loaded in every sample but the first");
    assert!(active.iter().all(|&n| n >= 2), "every pair must be compared in contact: {active:?}");
    assert!(worst < 1e-12, "{worst}");
}
