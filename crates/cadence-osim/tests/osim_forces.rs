//! Forces, constraints and probes read from .osim files, the Model built from them, and what
//! OpenSim 4.6 says about Park's gasmed at his optimum.

mod common;

use cadence_model::force::ForceElement;
use cadence_model::model::MuscleModel;
use cadence_model::wrap::WrapAlgorithm;
use cadence_osim::osim::{ConstraintKind, MuscleParams};
use cadence_osim::{read_osim, read_storage, OsimModel, ReadOptions};
use std::collections::HashMap;
use std::path::Path;

fn read(path: &Path, algorithm: WrapAlgorithm) -> OsimModel {
    read_osim(path, &ReadOptions { round_like_opensim4_upgrade: true, wrap_algorithm: algorithm, ..Default::default() })
        .unwrap_or_else(|e| panic!("{e}"))
}

/// (sample, quantity, name, index) -> value, from a `_paths.csv` fixture.
fn fixture(stem: &str) -> HashMap<(usize, String, String, String), f64> {
    let path = common::fixtures().join(format!("{stem}_paths.csv"));
    let text = std::fs::read_to_string(&path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            ((f[0].parse().unwrap(), f[1].to_string(), f[2].to_string(), f[3].to_string()), f[4].parse().unwrap())
        })
        .collect()
}

fn samples(fx: &HashMap<(usize, String, String, String), f64>) -> usize {
    fx.keys().map(|k| k.0).max().unwrap() + 1
}

#[test]
fn shared_models_convert_to_model() {
    let Some(d) = common::shared_data() else { return };
    for (rel, n_muscles, kind) in [
        ("park2020/Pedaling_Model.osim", 18, "Millard2012EquilibriumMuscle"),
        ("opensim-models/arm26.osim", 6, "Thelen2003Muscle"),
        ("opensim-models/leg6dof9musc.osim", 9, "Thelen2003Muscle"),
        ("opensim-models/gait10dof18musc.osim", 18, "Millard2012EquilibriumMuscle"),
        ("opensim-models/subject01_metabolics.osim", 18, "Millard2012EquilibriumMuscle"),
    ] {
        let m = read(&d.join(rel), WrapAlgorithm::Geodesic);
        assert_eq!(m.muscles.len(), n_muscles, "{rel}");
        assert!(m.muscles.iter().all(|x| x.opensim_type == kind), "{rel}");
        assert!(m.report.unsupported.is_empty(), "{rel}: {}", m.report);
        let model = m.to_model().unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert_eq!(model.muscles.len(), n_muscles);
        for mu in &model.muscles {
            match (&mu.model, kind) {
                (MuscleModel::Millard2012(_), "Millard2012EquilibriumMuscle") | (MuscleModel::Thelen2003(_), "Thelen2003Muscle") => {}
                _ => panic!("{rel}: muscle {} has the wrong model", mu.name),
            }
        }
    }
    // Park: springs and the crank torque, with the values of the file.
    let park = read(&d.join("park2020/Pedaling_Model.osim"), WrapAlgorithm::Geodesic).to_model().unwrap();
    let crank = park.multibody.body_index("crank").unwrap();
    let springs: Vec<_> = park.forces.iter().filter_map(|f| if let ForceElement::PointToPointSpring(s) = f { Some(s) } else { None }).collect();
    assert_eq!(springs.len(), 2);
    assert_eq!((springs[0].body1, springs[0].point1, springs[0].stiffness, springs[0].rest_length), (crank, [0.0, -0.17, 0.080306], 1e5, 0.0));
    let ForceElement::PrescribedForce(ct) = park.forces.iter().find(|f| f.name() == "CrankTorque").unwrap() else { panic!() };
    assert!(ct.force.is_none() && ct.point.is_none() && ct.torque.is_some() && ct.force_is_global && ct.body == crank);
    // leg6dof9musc: the patella coupler.
    let leg = read(&d.join("opensim-models/leg6dof9musc.osim"), WrapAlgorithm::Geodesic);
    let ConstraintKind::CoordinateCoupler(c) = &leg.constraints[0].kind else { panic!() };
    let mb = &leg.multibody;
    assert_eq!((mb.coordinates[c.dependent].name.as_str(), mb.coordinates[c.independent].name.as_str()), ("knee_angle_pat_r", "knee_angle_r"));
    assert_eq!(leg.to_model().unwrap().coordinate_couplers.len(), 1);
    // subject01: the metabolics probe's parameters.
    let meta = read(&d.join("opensim-models/subject01_metabolics.osim"), WrapAlgorithm::Geodesic);
    let p = &meta.probes[0];
    assert_eq!((p.name.as_str(), p.aerobic_factor, p.basal_rate_on), ("metabolics", Some(1.5), Some(false)));
    let soleus = p.muscles.iter().find(|m| m.name == "soleus_r").unwrap();
    assert_eq!(soleus.ratio_slow_twitch_fibers, Some(0.8));
}

#[test]
fn millard_and_thelen_properties_reach_the_muscle_models() {
    let Some(d) = common::shared_data() else { return };
    let park = read(&d.join("park2020/Pedaling_Model.osim"), WrapAlgorithm::Geodesic);
    let g = park.muscles.iter().find(|m| m.name == "gasmed_r").unwrap();
    let MuscleParams::Millard2012(p) = &g.params else { panic!() };
    let q = p.to_params();
    assert_eq!((q.max_isometric_force, q.optimal_fiber_length, q.tendon_slack_length), (2300.0, 0.061671554502564, 0.418112233915689));
    assert_eq!((q.fiber_damping, q.activation_time_constant, q.deactivation_time_constant, q.minimum_activation), (0.01, 0.01, 0.04, 0.01));
    assert_eq!(q.active_force_length_curve.min_norm_active_fiber_length, 0.441);
    assert_eq!(q.active_force_length_curve.minimum_value, 0.0);
    assert_eq!(q.force_velocity_curve.eccentric_slope_near_vmax, 0.14);
    assert_eq!(q.fiber_force_length_curve.stiffness_at_low_force, Some(0.2));
    assert_eq!(q.tendon_force_length_curve.norm_force_at_toe_end, Some(0.666666666666667));
    let arm = read(&d.join("opensim-models/arm26.osim"), WrapAlgorithm::Geodesic);
    let t = arm.muscles.iter().find(|m| m.name == "TRIlong").unwrap();
    let MuscleParams::Thelen2003(p) = &t.params else { panic!() };
    let th = p.to_thelen();
    assert_eq!((th.max_isometric_force, th.optimal_fiber_length, th.tendon_slack_length), (798.52, 0.134, 0.143));
    assert_eq!((th.fmax_tendon_strain, th.kshape_active, th.af, th.flen), (0.033, 0.5, 0.3, 1.8));
}

/// Accelerations from gravity and the non-muscle forces (Park: springs and crank torque)
/// against OpenSim's forward dynamics at zero speed.
#[test]
fn passive_forward_dynamics_matches_opensim() {
    let Some(d) = common::shared_data() else { return };
    for (stem, rel) in [("Pedaling_Model", "park2020/Pedaling_Model.osim"), ("arm26", "opensim-models/arm26.osim")] {
        let m = read(&d.join(rel), WrapAlgorithm::Geodesic);
        let model = m.to_model().unwrap();
        let mb = &model.multibody;
        let fx = fixture(stem);
        let mut worst: f64 = 0.0;
        for k in 0..samples(&fx) {
            let q: Vec<f64> = m.coordinate_names.iter().map(|n| fx[&(k, "q".into(), n.clone(), String::new())]).collect();
            let t = fx[&(k, "time".into(), String::new(), String::new())];
            let zero = vec![0.0; mb.nq()];
            let kin = mb.kinematics(&q, &zero, &zero);
            let mut tau = vec![0.0; mb.nq()];
            let mut loads = vec![];
            for f in &model.forces {
                let a = f.apply(mb, &kin, &q, &zero, t, 0.0);
                for (c, v) in &a.generalized {
                    tau[*c] += v;
                }
                loads.extend(a.loads);
            }
            let qdd = mb.forward_dynamics(&q, &zero, &tau, &loads);
            for (i, n) in m.coordinate_names.iter().enumerate() {
                let r = fx[&(k, "fd_passive".into(), n.clone(), String::new())];
                worst = worst.max((qdd[i] - r).abs() / (1.0 + r.abs()));
            }
        }
        println!("{stem}: passive forward dynamics, max error {worst:.1e}");
        assert!(worst < 1e-8, "{stem}: {worst}");
    }
}

/// What OpenSim 4.6 does with Park's gasmed at his optimum (N31), and what Cadence does:
/// lengths, knee and ankle moment arms, and the torque difference they make with the tendon
/// force of his optimal states. Printed for the report; the checks are that OpenSim mode
/// reproduces 4.6 and the geodesic reproduces OpenSim's own (fresh) geometry.
#[test]
fn park_gasmed_at_the_optimum() {
    let Some(d) = common::shared_data() else { return };
    let path = d.join("park2020/Pedaling_Model.osim");
    let geo = read(&path, WrapAlgorithm::Geodesic);
    let osm = read(&path, WrapAlgorithm::OpenSim);
    let model = geo.to_model().unwrap();
    let mb = &geo.multibody;
    let fx = fixture("Pedaling_Model");
    let states = read_storage(d.join("park2020/N31_Equal_Optimal_States.sto")).unwrap();
    let first_optimum = samples(&fx) - states.time.len();
    println!("node   L_4.6    L_fresh  L_geo    L_osim | knee r: 4.6-FD  4.6-MA   geo     | ankle r: 4.6-FD  geo    | F_t (N) | dtau knee, ankle (N m)");
    let (mut max_dl, mut max_dtau) = (0.0f64, [0.0f64; 2]);
    for side in ["r", "l"] {
        let name = format!("gasmed_{side}");
        let mg = geo.muscles.iter().find(|m| m.name == name).unwrap();
        let mo = osm.muscles.iter().find(|m| m.name == name).unwrap();
        let muscle = model.muscles.iter().find(|m| m.name == name).unwrap();
        let knee = geo.coordinate_names.iter().position(|n| *n == format!("knee_angle_{side}")).unwrap();
        let ankle = geo.coordinate_names.iter().position(|n| *n == format!("ankle_angle_{side}")).unwrap();
        for node in 0..states.time.len() {
            let k = first_optimum + node;
            let q: Vec<f64> = geo.coordinate_names.iter().map(|n| fx[&(k, "q".into(), n.clone(), String::new())]).collect();
            let zero = vec![0.0; mb.nq()];
            let kin = mb.kinematics(&q, &zero, &zero);
            let l46 = fx[&(k, "length".into(), name.clone(), String::new())];
            let fresh = fx.get(&(k, "length_fresh".into(), name.clone(), String::new())).copied().unwrap_or(l46);
            let lg = mg.path.length(mb, &kin, &q);
            let lo = mo.path.length(mb, &kin, &q);
            let rg = mg.path.moment_arms(mb, &kin, &q);
            let ma = |what: &str, c: usize| fx.get(&(k, what.into(), name.clone(), geo.coordinate_names[c].clone())).copied().unwrap_or(0.0);
            let col = |label: &str| states.column(label).map(|c| c[node]).unwrap();
            let f_t = muscle.fiber_length_explicit(col(&format!("{name}.activation")), lg, 0.0, col(&format!("{name}.fiber_length"))).tendon_force;
            let dtau = [f_t * (rg[knee] - ma("ma_fd", knee)), f_t * (rg[ankle] - ma("ma_fd", ankle))];
            if side == "r" {
                println!(
                    "{node:>4} {l46:.5} {fresh:.5} {lg:.5} {lo:.5} | {:+.5} {:+.5} {:+.5} | {:+.5} {:+.5} | {f_t:7.1} | {:+.2} {:+.2}",
                    ma("ma_fd", knee),
                    ma("ma", knee),
                    rg[knee],
                    ma("ma_fd", ankle),
                    rg[ankle],
                    dtau[0],
                    dtau[1]
                );
            }
            assert!((lo - l46).abs() / l46 < 1e-4, "{name} node {node}: OpenSim mode {lo} vs 4.6 {l46}");
            assert!((lg - fresh).abs() / fresh < 1e-6, "{name} node {node}: geodesic {lg} vs fresh {fresh}");
            max_dl = max_dl.max((l46 - lg).abs());
            max_dtau[0] = max_dtau[0].max(dtau[0].abs());
            max_dtau[1] = max_dtau[1].max(dtau[1].abs());
        }
    }
    println!("gasmed over both sides and 31 nodes: |L_4.6 - L_geodesic| up to {:.2} mm; F_t (r_geodesic - r_4.6) up to {:.2} N m (knee), {:.2} N m (ankle)", max_dl * 1e3, max_dtau[0], max_dtau[1]);
}

/// Elements that change the dynamics but are not supported are reported, and are errors in
/// strict mode, with their line.
#[test]
fn unsupported_forces_and_wraps_are_named() {
    let p = common::fixtures().join("wraps4.osim");
    let text = std::fs::read_to_string(&p).unwrap();
    let line_of = |t: &str, needle: &str| t[..t.find(needle).unwrap()].matches('\n').count() + 1;
    // A force type the reader does not know.
    let extra = "\t\t\t\t<ElasticFoundationForce name=\"spring_q2\">\n\t\t\t\t\t<transition_velocity>0.1</transition_velocity>\n\t\t\t\t</ElasticFoundationForce>\n";
    let i = text.find("\t\t\t</objects>\n\t\t</ForceSet>").unwrap();
    let bad = format!("{}{}{}", &text[..i], extra, &text[i..]);
    let lenient = cadence_osim::parse_osim(&bad, &p, &ReadOptions::default()).unwrap();
    let n = &lenient.report.unsupported[0];
    assert_eq!((n.element.as_str(), n.name.as_str(), n.line), ("ElasticFoundationForce", "spring_q2", line_of(&bad, "<ElasticFoundationForce")));
    let e = cadence_osim::parse_osim(&bad, &p, &ReadOptions { strict: true, ..Default::default() }).unwrap_err();
    assert_eq!(e.line, Some(n.line));
    assert!(e.to_string().contains("ElasticFoundationForce"), "{e}");
    // A wrap object type that is not supported: the path keeps its points, the wrap is named.
    let torus = text.replacen("<WrapCylinder name=\"cyl_short\">", "<WrapTorus name=\"cyl_short\">", 1);
    let j = torus.find("<WrapTorus").unwrap();
    let k = j + torus[j..].find("</WrapCylinder>").unwrap();
    let torus = format!("{}</WrapTorus>{}", &torus[..k], &torus[k + "</WrapCylinder>".len()..]);
    let m = cadence_osim::parse_osim(&torus, &p, &ReadOptions::default()).unwrap();
    assert!(m.report.unsupported.iter().any(|n| n.element == "PathWrap" && n.note.contains("WrapTorus")), "{}", m.report);
    assert!(m.muscles.iter().find(|m| m.name == "m_cylshort").unwrap().path.wraps.is_empty());
    assert!(cadence_osim::parse_osim(&torus, &p, &ReadOptions { strict: true, ..Default::default() }).is_err());
    // A reference to a wrap object that does not exist is an error at the PathWrap.
    let missing = text.replacen("<wrap_object>sph</wrap_object>", "<wrap_object>nothing</wrap_object>", 1);
    let e = cadence_osim::parse_osim(&missing, &p, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.line, Some(line_of(&missing, "<wrap_object>nothing")));
    assert!(e.to_string().contains("no wrap object 'nothing'"), "{e}");
}

/// The metabolics probe reaches the Model, with OpenSim's defaults for what the file leaves
/// out; a probe OpenSim 4.6 would disable on connection (a muscle it names is missing, a
/// slow-twitch ratio out of range) is left out with a warning that says why.
#[test]
fn metabolics_probes_reach_the_model_or_are_left_out_with_the_reason() {
    use cadence_model::metabolics::{MetabolicModel, MuscleMass};
    let Some(d) = common::shared_data() else { return };
    let path = d.join("opensim-models/subject01_metabolics.osim");
    let model = read(&path, WrapAlgorithm::Geodesic).to_model().unwrap();
    assert_eq!(model.metabolics.len(), 1);
    let p = &model.metabolics[0];
    let MetabolicModel::Umberger2010(u) = &p.model else { panic!("not Umberger") };
    assert_eq!((u.aerobic_factor, u.basal_rate_on, u.forbid_negative_total_power, u.use_bhargava_recruitment_model), (1.5, false, true, true));
    assert_eq!(p.muscles.len(), 18);
    let soleus = p.muscles.iter().find(|m| model.muscles[m.muscle].name == "soleus_r").unwrap();
    assert_eq!((soleus.ratio_slow_twitch_fibers, soleus.mass), (0.8, MuscleMass::FromForce { specific_tension: 0.25e6, density: 1059.7 }));
    let text = std::fs::read_to_string(&path).unwrap();
    let options = ReadOptions::default();
    for (from, to, why) in [
        ("MetabolicMuscleParameter name=\"soleus_r\"", "MetabolicMuscleParameter name=\"soleus_x\"", "no muscle of this name"),
        ("<ratio_slow_twitch_fibers>0.80000000000000004</ratio_slow_twitch_fibers>", "<ratio_slow_twitch_fibers>1.2</ratio_slow_twitch_fibers>", "ratio_slow_twitch_fibers must be in [0, 1]"),
    ] {
        assert!(text.contains(from), "{from}");
        let m = cadence_osim::parse_osim(&text.replacen(from, to, 1), &path, &options).unwrap();
        assert!(!m.probes[0].active());
        let w = m.report.warnings.iter().find(|n| n.note.contains(why)).unwrap_or_else(|| panic!("no warning '{why}'"));
        assert!(w.note.contains("OpenSim 4.6 disables probe 'metabolics'"), "{}", w.note);
        assert!(m.to_model().unwrap().metabolics.is_empty());
    }
}
