//! Schutte1993Muscle_Deprecated read from a .osim file (default and custom curves) against
//! OpenSim 4.6 at given states (tools/reference/osim_schutte_reference.py): the forces and both
//! state derivatives, and the static equilibrium.

mod common;

use cadence_model::model::MuscleModel;
use cadence_osim::{read_osim, ReadOptions};

#[test]
fn schutte_muscles_match_opensim() {
    let osim = read_osim(common::fixtures().join("schutte4.osim"), &ReadOptions { strict: true, ..Default::default() }).unwrap_or_else(|e| panic!("{e}"));
    let model = osim.to_model().unwrap();
    let mb = &model.multibody;
    assert!(model.muscles.iter().all(|m| matches!(m.model, MuscleModel::Schutte1993(_))));
    let MuscleModel::Schutte1993(default) = &model.muscles[0].model else { unreachable!() };
    assert!(default.passive_force_length_curve.is_none(), "no curve in the file: OpenSim's exponential");
    let refs = common::read_fixture(&common::fixtures().join("schutte4_states.csv"));
    let (mut worst, mut worst_rate, mut worst_eq) = (0.0f64, 0.0f64, 0.0f64);
    let (mut shortening, mut lengthening) = (0, 0);
    for s in &refs {
        let get = |q: &str, n: &str| s.scalar[&(q.to_string(), n.to_string())];
        let (q, qd) = (vec![get("q", "q")], vec![get("qd", "q")]);
        let kin = mb.kinematics(&q, &qd, &[0.0]);
        for m in &model.muscles {
            let n = m.name.as_str();
            let l_mt = m.path.length(mb, &kin, &q);
            let v_mt = m.path.lengthening_speed(mb, &kin, &q, &qd);
            assert!((l_mt - get("length", n)).abs() < 1e-15 && (v_mt - get("speed", n)).abs() < 1e-15, "{n}: path");
            let (a, e, l_m) = (get("activation", n), get("excitation", n), get("fiber_length", n));
            let out = m.fiber_length_explicit(a, l_mt, v_mt, l_m);
            let scale = get("tendon_force", n).abs().max(get("passive_fiber_force", n).abs()).max(1.0);
            for (ours, q) in [(out.tendon_force, "tendon_force"), (out.passive_fiber_force, "passive_fiber_force"), (out.active_fiber_force, "active_fiber_force")] {
                worst = worst.max((ours - get(q, n)).abs() / scale);
            }
            worst = worst.max((out.pennation_angle - get("pennation_angle", n)).abs()).max((out.tendon_length - get("tendon_length", n)).abs());
            let rate = get("fiber_length_dot", n);
            worst_rate = worst_rate.max((out.fiber_velocity - rate).abs() / rate.abs().max(1.0));
            worst_rate = worst_rate.max((m.activation.derivative(e, a) - get("activation_dot", n)).abs());
            if rate < 0.0 {
                shortening += 1;
            } else {
                lengthening += 1;
            }
            // OpenSim's equilibrium stops within 0.01 N; Cadence's is exact.
            let MuscleModel::Schutte1993(sm) = &m.model else { unreachable!() };
            let l_eq = sm.equilibrium_fiber_length(0.5, l_mt).unwrap();
            let eq = m.fiber_length_explicit(0.5, l_mt, 0.0, l_eq);
            assert!(eq.equilibrium_residual == 0.0 && (eq.tendon_force - (eq.active_fiber_force + eq.passive_fiber_force) * eq.cos_pennation_angle).abs() < 1e-9 * eq.tendon_force.max(1.0));
            worst_eq = worst_eq.max((eq.tendon_force - get("eq_tendon_force", n)).abs());
        }
    }
    println!("{} states ({shortening} shortening, {lengthening} lengthening): forces within {worst:.1e} relative, state derivatives within {worst_rate:.1e}; equilibrium tendon forces within {worst_eq:.1e} N of OpenSim's", 2 * refs.len());
    assert!(shortening >= 4 && lengthening >= 4);
    assert!(worst < 1e-10, "{worst}");
    assert!(worst_rate < 1e-10, "{worst_rate}");
    assert!(worst_eq <= 0.01, "{worst_eq}");
}

/// OpenSim 3's spelling: the class named `Schutte1993Muscle`, its curves wrapped in their
/// property elements. Read as the same muscles.
#[test]
fn opensim3_spelling_reads_the_same() {
    let text = common::fixture_text("schutte4.osim");
    let mut v3 = text.replace("Schutte1993Muscle_Deprecated", "Schutte1993Muscle");
    for curve in ["tendon_force_length_curve", "active_force_length_curve", "passive_force_length_curve"] {
        let open = format!("<SimmSpline name=\"{curve}\">");
        let Some(start) = v3.find(&open) else { continue };
        let end = start + v3[start..].find("</SimmSpline>").unwrap() + "</SimmSpline>".len();
        let inner = v3[start..end].replacen(&open, "<SimmSpline>", 1);
        v3 = format!("{}<{curve}>{inner}</{curve}>{}", &v3[..start], &v3[end..]);
    }
    assert!(v3.contains("<tendon_force_length_curve><SimmSpline>"));
    let parse = |t: &str| cadence_osim::osim::parse_osim(t, std::path::Path::new("s.osim"), &ReadOptions::default()).unwrap().to_model().unwrap();
    let (a, b) = (parse(&text), parse(&v3));
    for (x, y) in a.muscles.iter().zip(&b.muscles) {
        let (MuscleModel::Schutte1993(x), MuscleModel::Schutte1993(y)) = (&x.model, &y.model) else { panic!("{}: not a Schutte muscle", x.name) };
        assert_eq!(x, y);
    }
    assert_eq!(a.muscles.len(), 2);
}
