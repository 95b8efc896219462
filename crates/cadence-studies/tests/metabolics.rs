//! `[task.metabolics]`: the probe a study resolves to, the columns and averages it writes, and
//! the errors for what cannot be resolved. (The rates themselves are checked against OpenSim 4.6
//! in crates/cadence-osim/tests/osim_metabolics.rs.)

use cadence_model::metabolics::MetabolicModel;
use cadence_ocp::{transcribe, Scheme};
use cadence_studies::bike_rider::BikeRiderParams;
use cadence_studies::cycling::{self, CyclingTask, LoadSpec};
use cadence_studies::goals::metabolics::{MetabolicsKind, MetabolicsSpec};
use std::path::Path;

fn task(spec: MetabolicsSpec) -> CyclingTask {
    CyclingTask { load: Some(LoadSpec::Isokinetic {}), average_power_w: Some(150.0), metabolics: Some(spec), ..Default::default() }
}

#[test]
fn rider_outputs_carry_metabolic_rates_and_their_averages() {
    let params = BikeRiderParams::default();
    let spec = MetabolicsSpec { model: Some(MetabolicsKind::Umberger2010), ..Default::default() };
    let cp = cycling::build_rider(&params, &task(spec)).unwrap();
    let probe = &cp.metabolics.as_ref().unwrap().probe;
    assert!(cp.metabolics.as_ref().unwrap().parameters.contains("18 from Umberger et al. 2003"), "{}", cp.metabolics.as_ref().unwrap().parameters);
    assert_eq!(probe.muscles.len(), cp.model.muscles.len());
    // Published slow-twitch fractions by name (Umberger 2003): soleus 0.8, no default used.
    let soleus = probe.muscles.iter().find(|p| cp.model.muscles[p.muscle].name == "soleus_r").unwrap();
    assert_eq!(soleus.ratio_slow_twitch_fibers, 0.8);
    assert!(!cp.warnings.iter().any(|w| w.contains("slow-twitch")), "{:?}", cp.warnings);

    let tr = transcribe(&cp.problem, Scheme::HermiteSimpson, 9, &cp.guess).unwrap();
    let mut traj = tr.trajectory(&tr.nlp.x0);
    let out = cp.outputs(&traj, Scheme::HermiteSimpson, |p| tr.is_mesh_point(p));
    let col = |n: &str| out.labels.iter().position(|l| l == n).unwrap_or_else(|| panic!("no column {n}"));
    let (total, per_kg) = (col("metabolic_rate_W"), col("metabolic_rate_W_per_kg"));
    let muscle_cols: Vec<usize> = cp.model.muscles.iter().map(|m| col(&format!("{}_metabolic_rate_W", m.name))).collect();
    let s = out.metabolics.as_ref().unwrap();
    // The rider's body mass is its mass_kg, not the model's bodies; basal 1.2 W/kg (OpenSim default).
    assert_eq!(s.body_mass_kg, params.mass_kg);
    assert!((s.basal_w - 1.2 * params.mass_kg).abs() < 1e-12);
    for row in &out.rows {
        let sum: f64 = muscle_cols.iter().map(|&c| row[c]).sum::<f64>() + s.basal_w;
        assert!((row[total] - sum).abs() <= 1e-9 * sum, "{} vs {sum}", row[total]);
        assert!((row[per_kg] - row[total] / params.mass_kg).abs() <= 1e-12 * row[total]);
        // forbid_negative_total_power: no muscle gives energy back (0 up to round-off where it
        // holds the total at 0).
        for (k, &c) in muscle_cols.iter().enumerate() {
            assert!(row[c] >= -1e-9, "{}: {}", cp.model.muscles[k].name, row[c]);
        }
    }
    assert!((s.gross_efficiency.unwrap() - out.average_power_w / s.average_total_w).abs() < 1e-15);
    let parts = s.average_activation_w + s.average_maintenance_w + s.average_shortening_w + s.average_work_w + s.basal_w;
    assert!(parts <= s.average_total_w * (1.0 + 1e-12), "parts {parts} above the total {}: only the 1 W/kg floor may add", s.average_total_w);
    assert!(s.muscles.len() == cp.model.muscles.len() && s.muscles.values().all(|w| *w > 0.0));

    // Each muscle reads its own excitation: raising one muscle's excitation at one point raises
    // that muscle's rate there and no other's.
    let m = cp.model.muscle_index("vasti_r").unwrap();
    let e = cp.vars.e[m];
    traj.controls[0][e] = (traj.controls[0][e] + 0.5).min(1.0);
    let raised = cp.outputs(&traj, Scheme::HermiteSimpson, |p| tr.is_mesh_point(p));
    for (k, &c) in muscle_cols.iter().enumerate() {
        let (before, after) = (out.rows[0][c], raised.rows[0][c]);
        if k == m {
            assert!(after > before, "vasti_r: {before} -> {after}");
        } else {
            assert_eq!(after, before, "{}", cp.model.muscles[k].name);
        }
    }

    // The smoothed Bhargava model reports its exact form too, which is OpenSim's
    // Bhargava2004MuscleMetabolicsProbe with its defaults (as in the OpenSim fixtures).
    let average = |kind| {
        let cp = cycling::build_rider(&params, &task(MetabolicsSpec { model: Some(kind), ..Default::default() })).unwrap();
        cp.outputs(&tr.trajectory(&tr.nlp.x0), Scheme::HermiteSimpson, |p| tr.is_mesh_point(p)).metabolics.unwrap()
    };
    let (smooth, exact) = (average(MetabolicsKind::Bhargava2004Smoothed), average(MetabolicsKind::Bhargava2004));
    let e = smooth.exact_average_total_w.unwrap();
    assert!((e - exact.average_total_w).abs() <= 1e-12 * e, "{e} vs {}", exact.average_total_w);
    assert!(smooth.average_total_w != e && (smooth.smoothing_relative_difference.unwrap() - (smooth.average_total_w - e) / e).abs() < 1e-15);
    assert!(exact.exact_average_total_w.is_none() && s.exact_average_total_w.is_none());

    // Without the basal rate.
    let spec = MetabolicsSpec { basal_rate: Some(false), ..Default::default() };
    let cp = cycling::build_rider(&params, &task(spec)).unwrap();
    let out = cp.outputs(&tr.trajectory(&tr.nlp.x0), Scheme::HermiteSimpson, |p| tr.is_mesh_point(p));
    assert_eq!(out.metabolics.unwrap().basal_w, 0.0);
}

#[test]
fn what_cannot_be_resolved_is_an_error_that_says_why() {
    let params = BikeRiderParams::default();
    let err = |spec: MetabolicsSpec| cycling::build_rider(&params, &task(spec)).err().unwrap();
    let e = err(MetabolicsSpec { probe: Some("metabolics".into()), ..Default::default() });
    assert!(e.contains("task.metabolics.probe = \"metabolics\"") && e.contains("has no metabolics probe"), "{e}");
    let e = err(MetabolicsSpec { probe: Some("x".into()), model: Some(MetabolicsKind::Bhargava2004), ..Default::default() });
    assert!(e.contains("not both"), "{e}");
    // An unknown key in the study file names itself.
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/cycling.toml");
    let demo = std::fs::read_to_string(&file).unwrap();
    assert!(demo.contains("[task.metabolics]") && demo.contains("model = \"umberger2010\""), "the demo reports Umberger 2010");
    let text = demo.replacen("model = \"umberger2010\"", "modle = \"umberger2010\"", 1);
    let e = cadence_studies::study::parse(&text, &file, None).err().unwrap().to_string();
    assert!(e.contains("modle"), "{e}");
    let text = demo.replacen("model = \"umberger2010\"", "model = \"margaria\"", 1);
    let e = cadence_studies::study::parse(&text, &file, None).err().unwrap().to_string();
    assert!(e.contains("margaria"), "{e}");
}

/// On Park's model (no probe of its own) every muscle gets its slow-twitch fraction from the
/// published table by name, and the smoothed Bhargava model is the tanh form.
#[test]
fn park_model_resolves_every_muscle_by_name() {
    let mut dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let file = loop {
        let f = dir.join("../shared/data/park2020/Pedaling_Model.osim");
        if f.is_file() {
            break f;
        }
        if !dir.pop() {
            eprintln!("Pedaling_Model.osim not found: skipping");
            return;
        }
    };
    let model = cadence_osim::read_osim(&file, &Default::default()).unwrap().to_model().unwrap();
    let spec = MetabolicsSpec { model: Some(MetabolicsKind::Bhargava2004Smoothed), ..Default::default() };
    let r = spec.resolve(&model).unwrap();
    let (probe, warnings) = (r.probe, r.warnings);
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(probe.muscles.len(), 18);
    let MetabolicModel::Bhargava2004Smoothed(b) = &probe.model else { panic!() };
    assert!(b.use_smoothing);
    for (name, r) in [("soleus_l", 0.8), ("recfem_r_NoPatella", 0.39), ("tibant_r", 0.7), ("bfsh140_l", 0.53)] {
        let p = probe.muscles.iter().find(|p| model.muscles[p.muscle].name == name).unwrap();
        assert_eq!(p.ratio_slow_twitch_fibers, r, "{name}");
    }
}

/// Park's study (explicit formulation, Millard muscles with fibre-length states) from his
/// published optimum: every point's total is the basal rate (1.2 W/kg times the model's mass)
/// plus the muscles', and the fibre-length states feed the muscle model.
#[test]
fn park_study_reports_metabolic_rates_from_fibre_length_states() {
    let mut dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let data = loop {
        let d = dir.join("../shared/data/park2020");
        if d.join("Pedaling_Model.osim").is_file() {
            break d;
        }
        if !dir.pop() {
            eprintln!("../shared/data/park2020 not found: skipping");
            return;
        }
    };
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/park2022/tracking.toml");
    let text = std::fs::read_to_string(&file).unwrap().replace("backend = \"ipopt\"", "backend = \"ripopt\"");
    let mut study = cadence_studies::study::parse(&text, &file, Some(&data)).unwrap().study;
    let cadence_studies::study::Task::Cycling(task) = &mut study.task else { unreachable!("a cycling study") };
    task.guess.kind = cycling::GuessKind::File;
    task.guess.states = Some(data.join("N31_Equal_Optimal_States.sto"));
    task.guess.controls = Some(data.join("N31_Equal_Optimal_Controls.sto"));
    task.metabolics = Some(MetabolicsSpec::default());
    let cp = cycling::build(cadence_studies::source::load(&study.model).unwrap(), task).unwrap();
    assert!(cp.vars.fiber_length.iter().all(|l| l.is_some()), "fibre-length states");
    let tr = transcribe(&cp.problem, Scheme::BackwardEuler, 31, &cp.guess).unwrap();
    let out = cp.outputs(&tr.trajectory(&tr.nlp.x0), Scheme::BackwardEuler, |_| true);
    let s = out.metabolics.as_ref().unwrap();
    assert!((s.body_mass_kg - cp.model.total_mass()).abs() < 1e-12 && (s.basal_w - 1.2 * s.body_mass_kg).abs() < 1e-9);
    let total = out.labels.iter().position(|l| l == "metabolic_rate_W").unwrap();
    let cols: Vec<usize> = cp.model.muscles.iter().map(|m| out.labels.iter().position(|l| *l == format!("{}_metabolic_rate_W", m.name)).unwrap()).collect();
    for row in &out.rows {
        let sum: f64 = cols.iter().map(|&c| row[c]).sum::<f64>() + s.basal_w;
        assert!(row[total].is_finite() && (row[total] - sum).abs() <= 1e-9 * sum);
    }
    println!("Park's optimum: crank power {:.1} W, metabolic rate {:.1} W ({:.2} W/kg), gross efficiency {:.1} %", out.average_power_w, s.average_total_w, s.average_total_w_per_kg, 100.0 * s.gross_efficiency.unwrap());
    assert!(s.average_total_w > s.basal_w && s.gross_efficiency.is_some_and(|e| e > 0.0 && e < 1.0));
}
