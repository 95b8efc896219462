//! Joint reaction loads against OpenSim 4.6 (`Joint::calcReactionOnChildExpressedInGround`) at
//! one state per model, with the muscles' tensions OpenSim computed there applied as forces on
//! their path points (fixtures from tools/reference/osim_joint_reaction_reference.py: gravity and
//! the muscles are the only loads; constraints removed, as the script does).
//!
//! Differences are measured against the loads' scale: the sample's largest reaction component or
//! the body weight, whichever is larger.
//! Sample 0 has every wrap object taken off the paths: the reaction algorithm alone, which agrees
//! to round-off (1e-12) on arm26 and gait10dof18musc. Sample 1 is the model as it is: a wrapped
//! path's tangent points are where each tool's wrapping puts them, and OpenSim's ellipsoid and
//! iterative wraps stop at a tolerance (0.5 mm, `cadence_model::wrap`), which moves the point
//! where a wrap body takes the tension: 1e-5 there. The 3-D walking model's knee (`walker_knee`,
//! three rotations that are all functions of the knee angle) has velocity-product terms that
//! differ from OpenSim's: Simbody's `MobilizedBody::FunctionBased` (OpenSim's CustomJoint) takes
//! the rate of its rotation-axis matrix with the whole angular velocity where each column needs
//! the intermediate frames', which leaves an angular-acceleration error `d(th2)/dt d(th3)/dt
//! (W3 x W2)` (simbody `MobilizedBodyImpl.h`, `FunctionBasedImpl::CacheInfo::buildHdot`;
//! reproduced to 1e-11 against finite differences of OpenSim's own velocities, while positions,
//! Jacobians and gravity terms agree to 1e-13, and Cadence's accelerations agree with finite
//! differences of its velocities to 1e-11). So there 1e-6, and
//! sample 2 (muscles off) shows it is the dynamics, not the reactions. The walking model's
//! wrapped sample is not checked (see the test).

mod common;

use cadence_model::multibody::BodyLoad;
use cadence_osim::{read_osim, ReadOptions};
use common::{fixtures, read_fixture, shared_data};

fn check(stem: &str, rel: &str, exact: f64) {
    check_sample(stem, rel, 0, false, exact);
    check_sample(stem, rel, 1, true, exact.max(1e-5));
}

/// Sample `k` of the fixture (with the model's wraps or without) within `tol` of the scale.
fn check_sample(stem: &str, rel: &str, k: usize, wraps: bool, tol: f64) {
    let Some(shared) = shared_data() else { return };
    // OpenSim's own wrapping, so that the tangent points (where a wrap surface takes the
    // tension) are where OpenSim puts them.
    let opts = ReadOptions { wrap_algorithm: cadence_model::wrap::WrapAlgorithm::OpenSim, ..Default::default() };
    let osim = read_osim(shared.join(rel), &opts).unwrap();
    let mut model = osim.to_model().unwrap();
    // As the script: no constraints, no force element but the muscles.
    model.coordinate_couplers.clear();
    model.forces.clear();
    if !wraps {
        model.muscles.iter_mut().for_each(|m| m.path.wraps.clear());
    }
    let s = &read_fixture(&fixtures().join(format!("{stem}_reactions.csv")))[k];
    let weight = model.total_mass() * 9.80665;
    let scale = s.indexed.iter().filter(|((q, _, _), _)| q == "reaction_force").map(|(_, v)| v.abs()).fold(weight, f64::max);
    let mb = &model.multibody;
    let get = |q: &str, name: &str| *s.scalar.get(&(q.to_string(), name.to_string())).unwrap_or_else(|| panic!("{stem}: no {q} for {name}"));
    let q: Vec<f64> = mb.coordinates.iter().map(|c| get("q", &c.name)).collect();
    let qd: Vec<f64> = mb.coordinates.iter().map(|c| get("qd", &c.name)).collect();
    let qdd: Vec<f64> = mb.coordinates.iter().map(|c| get("qdd", &c.name)).collect();
    let kin = mb.kinematics(&q, &qd, &qdd);
    let mut loads: Vec<BodyLoad<f64>> = vec![];
    for m in &model.muscles {
        loads.extend(m.path.generalized_forces(mb, &kin, &q, get("tendon_force", &m.name)).loads);
    }
    let reactions = mb.joint_reactions(&kin, &loads);
    let mut worst: f64 = 0.0;
    for (j, joint) in mb.joints.iter().enumerate() {
        let r = reactions[j].expect("every body is computed");
        for (what, v) in [("reaction_force", r.force), ("reaction_moment", r.moment)] {
            for i in 0..3 {
                let want = s.indexed[&(what.to_string(), joint.name.clone(), i.to_string())];
                let got = v.0[i];
                let err = (got - want).abs() / scale;
                worst = worst.max(err);
                assert!(err <= tol, "{stem} sample {k} {} {what}[{i}]: Cadence {got}, OpenSim {want} (scale {scale})", joint.name);
            }
        }
    }
    println!("{stem} sample {k}: {} joints, worst difference {worst:.2e}", mb.joints.len());
}

#[test]
fn arm26_reactions_match_opensim() {
    check("arm26", "opensim-models/arm26.osim", 1e-12);
}

#[test]
fn gait10dof18musc_reactions_match_opensim() {
    check("gait10dof18musc", "opensim-models/gait10dof18musc.osim", 1e-12);
}

#[test]
fn walking_model_reactions_match_opensim() {
    let rel = "moco-examples/example3DWalking/subject_walk_scaled.osim";
    check_sample("subject_walk_scaled", rel, 0, false, 1e-6);
    // Muscles off: only the knee's velocity terms differ (1.2e-3 N of a body weight of 836 N).
    check_sample("subject_walk_scaled", rel, 2, false, 2e-6);
    // Sample 1 (its wrapped paths at this random pose, the patella free) is not checked: the
    // knee's reaction differs by up to 1.2 N of 8,250 (1.4e-4), which sample 0 places in the
    // wrapping of those paths, not in the reactions (docs/inverse.md, open items).
}
