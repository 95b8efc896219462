//! Metabolic energy models against OpenSim 4.6 (tools/reference/osim_metabolics_reference.py):
//! Umberger2010MuscleMetabolicsProbe, Bhargava2004MuscleMetabolicsProbe and
//! Bhargava2004SmoothedMuscleMetabolics (exact, tanh- and Huber-smoothed) with several settings,
//! on subject01_metabolics.osim (its own probe, read from the file) and on Park's pedalling model
//! (probes added through the API; the fixture holds their settings).
//!
//! Each probe is compared twice per state: fed OpenSim's own muscle quantities (which isolates
//! the metabolic model), and fed Cadence's muscle model at OpenSim's muscle-tendon length and
//! speed, fibre length, activation and excitation (the chain a study uses). Rates relative to
//! max(|rate|, 1 mW).
//!
//! Measured (both models): with OpenSim's muscle quantities every rate agrees to 5e-15 (the
//! same arithmetic); through Cadence's muscle models to 2.6e-8 (subject01 rect_fem_r, 3.8 W,
//! S_tanh), totals to 2.9e-10: the muscle models' own agreement (fibre velocity to 1.3e-8).

mod common;

use cadence_model::metabolics::{
    Bhargava2004, Bhargava2004Smoothed, EnergyRate, MetabolicInput, MetabolicModel, MetabolicMuscle, Metabolics, MuscleMass,
    Smoothing, Umberger2010,
};
use cadence_model::model::Model;
use cadence_model::wrap::WrapAlgorithm;
use cadence_osim::{read_osim, ReadOptions};
use common::{read_fixture, Sample};

const PROBES: [&str; 9] = ["U_file", "U_alt", "U_am", "B_def", "B_alt", "S_exact", "S_tanh", "S_huber", "S_tanh_fd"];

/// The requirement.
const TOL: f64 = 1e-6;
/// Rates below 1 mW are compared absolutely.
const FLOOR: f64 = 1e-3;

fn probe_from_fixture(name: &str, s0: &Sample, model: &Model, muscle_names: &[String]) -> Metabolics {
    let set = |k: &str| -> f64 {
        *s0.indexed.get(&("setting".into(), name.into(), k.into())).unwrap_or_else(|| panic!("{name}: no setting {k}"))
    };
    let on = |k: &str| set(k) != 0.0;
    let kind = match &name[..1] {
        "U" => MetabolicModel::Umberger2010(Umberger2010 {
            activation_maintenance_rate_on: on("activation_maintenance_rate_on"),
            shortening_rate_on: on("shortening_rate_on"),
            basal_rate_on: on("basal_rate_on"),
            mechanical_work_rate_on: on("mechanical_work_rate_on"),
            enforce_minimum_heat_rate_per_muscle: on("enforce_minimum_heat_rate_per_muscle"),
            aerobic_factor: set("aerobic_factor"),
            basal_coefficient: set("basal_coefficient"),
            basal_exponent: set("basal_exponent"),
            muscle_effort_scaling_factor: set("muscle_effort_scaling_factor"),
            use_bhargava_recruitment_model: on("use_Bhargava_recruitment_model"),
            include_negative_mechanical_work: on("include_negative_mechanical_work"),
            forbid_negative_total_power: on("forbid_negative_total_power"),
        }),
        "B" => MetabolicModel::Bhargava2004(Bhargava2004 {
            activation_rate_on: on("activation_rate_on"),
            maintenance_rate_on: on("maintenance_rate_on"),
            shortening_rate_on: on("shortening_rate_on"),
            basal_rate_on: on("basal_rate_on"),
            mechanical_work_rate_on: on("mechanical_work_rate_on"),
            enforce_minimum_heat_rate_per_muscle: on("enforce_minimum_heat_rate_per_muscle"),
            use_force_dependent_shortening_prop_constant: on("use_force_dependent_shortening_prop_constant"),
            basal_coefficient: set("basal_coefficient"),
            basal_exponent: set("basal_exponent"),
            muscle_effort_scaling_factor: set("muscle_effort_scaling_factor"),
            include_negative_mechanical_work: on("include_negative_mechanical_work"),
            forbid_negative_total_power: on("forbid_negative_total_power"),
            ..Default::default()
        }),
        _ => MetabolicModel::Bhargava2004Smoothed(Bhargava2004Smoothed {
            enforce_minimum_heat_rate_per_muscle: on("enforce_minimum_heat_rate_per_muscle"),
            use_force_dependent_shortening_prop_constant: on("use_force_dependent_shortening_prop_constant"),
            basal_coefficient: set("basal_coefficient"),
            basal_exponent: set("basal_exponent"),
            muscle_effort_scaling_factor: set("muscle_effort_scaling_factor"),
            include_negative_mechanical_work: on("include_negative_mechanical_work"),
            forbid_negative_total_power: on("forbid_negative_total_power"),
            use_smoothing: on("use_smoothing"),
            smoothing_type: if on("smoothing_type_huber") { Smoothing::Huber } else { Smoothing::Tanh },
            velocity_smoothing: set("velocity_smoothing"),
            power_smoothing: set("power_smoothing"),
            heat_rate_smoothing: set("heat_rate_smoothing"),
        }),
    };
    let muscles = muscle_names
        .iter()
        .map(|n| {
            let param = |k: &str| s0.indexed.get(&("param".into(), n.clone(), k.into())).copied();
            let mut p = MetabolicMuscle::new(model.muscle_index(n).unwrap_or_else(|| panic!("no muscle {n}")), param("ratio_slow_twitch_fibers").unwrap());
            p.mass = match param("provided_muscle_mass") {
                Some(kg) => MuscleMass::Provided(kg),
                None => MuscleMass::FromForce { specific_tension: param("specific_tension").unwrap(), density: param("density").unwrap() },
            };
            p
        })
        .collect();
    let m = Metabolics { name: name.into(), model: kind, muscles };
    m.validate(&model.muscles).unwrap();
    m
}

#[derive(Default)]
struct Worst(std::collections::BTreeMap<String, (f64, String)>);

impl Worst {
    fn add(&mut self, what: &str, ours: f64, theirs: f64, floor: f64, at: impl FnOnce() -> String) {
        // OpenSim's Huber blend divides by its condition, so it is NaN where the condition is
        // exactly 0 (a muscle at zero excitation and zero fibre velocity has a zero total power);
        // Cadence's transcription is NaN at the same states. Only there may both be NaN.
        if ours.is_nan() && theirs.is_nan() && what.contains("S_huber") {
            return;
        }
        let e = (ours - theirs).abs() / theirs.abs().max(floor);
        let m = self.0.entry(what.to_string()).or_insert((0.0, String::new()));
        if e > m.0 || e.is_nan() {
            *m = (e, format!("{}: ours {ours:e}, OpenSim {theirs:e}", at()));
        }
    }
}

fn compare(stem: &str, rel: &str) {
    let Some(d) = common::shared_data() else { return };
    let options = ReadOptions { round_like_opensim4_upgrade: true, wrap_algorithm: WrapAlgorithm::OpenSim, ..Default::default() };
    let osim = read_osim(d.join(rel), &options).unwrap_or_else(|e| panic!("{e}"));
    let model = osim.to_model().unwrap_or_else(|e| panic!("{stem}: {e}"));
    let samples = read_fixture(&common::fixtures().join(format!("{stem}_metabolics.csv")));
    assert!(samples.len() >= 2, "{stem}: fixture has {} samples", samples.len());
    let s0 = &samples[0];
    let mut names: Vec<String> = s0.scalar.keys().filter(|(q, _)| q == "mass").map(|(_, n)| n.clone()).collect();
    names.sort_by_key(|n| model.muscle_index(n));
    assert!(names.len() >= 9, "{stem}: {} muscles", names.len());
    let probes: Vec<Metabolics> = PROBES.iter().map(|p| probe_from_fixture(p, s0, &model, &names)).collect();
    // subject01's own probe as the reader keeps it: the same as the fixture's.
    if stem == "subject01_metabolics" {
        assert_eq!(model.metabolics.len(), 1, "{stem}: the file's probe is in the model");
        let mut from_file = model.metabolics[0].clone();
        from_file.name = "U_file".into();
        assert_eq!(from_file, probes[0], "{stem}: the probe read from the file differs from OpenSim's");
    }
    let mut worst = Worst::default();
    for (k, s) in samples.iter().enumerate() {
        let get = |q: &str, n: &str| -> f64 { *s.scalar.get(&(q.into(), n.into())).unwrap_or_else(|| panic!("{stem} sample {k}: no {q} {n}")) };
        let rate = |p: &str, i: &str| -> f64 {
            *s.indexed.get(&("rate".into(), p.into(), i.into())).unwrap_or_else(|| panic!("{stem} sample {k}: no rate {p} {i}"))
        };
        let body_mass = get("body_mass", "");
        worst.add("body mass", model.total_mass(), body_mass, 1.0, || format!("sample {k}"));
        let mut theirs = vec![];
        let mut ours = vec![];
        for n in &names {
            let m = &model.muscles[model.muscle_index(n).unwrap()];
            let u = get("excitation", n);
            theirs.push(MetabolicInput {
                excitation: u,
                activation: get("activation", n),
                normalized_fiber_length: get("normalized_fiber_length", n),
                fiber_velocity: get("fiber_velocity", n),
                active_fiber_force: get("active_fiber_force", n),
                passive_fiber_force: get("passive_fiber_force", n),
                active_force_length_multiplier: get("active_fl", n),
            });
            let o = m.fiber_length_explicit(get("activation", n), get("mt_length", n), get("mt_speed", n), get("fiber_length", n));
            let x = MetabolicInput::new(u, &o);
            let at = || format!("sample {k} {n}");
            worst.add("muscle: fiber_velocity", x.fiber_velocity, get("fiber_velocity", n), 1e-3, at);
            worst.add("muscle: active_fiber_force", x.active_fiber_force, get("active_fiber_force", n), 1.0, at);
            worst.add("muscle: passive_fiber_force", x.passive_fiber_force, get("passive_fiber_force", n), 1.0, at);
            worst.add("muscle: active_fl", x.active_force_length_multiplier, get("active_fl", n), 1.0, at);
            ours.push(x);
            if k == 0 {
                worst.add("muscle mass", probes[0].muscles[ours.len() - 1].mass_kg(m), get("mass", n), 1e-3, at);
            }
        }
        for p in &probes {
            for (label, inputs) in [("OpenSim muscles", &theirs), ("Cadence muscles", &ours)] {
                let r = p.rates(&model.muscles, inputs, body_mass);
                let smooth = p.name.starts_with('S');
                for (n, e) in names.iter().zip(&r.muscles) {
                    worst.add(&format!("{label}: {}", p.name), e.total, rate(&p.name, n), FLOOR, || format!("sample {k} {n}"));
                }
                worst.add(&format!("{label}: {} TOTAL", p.name), r.total, rate(&p.name, "TOTAL"), FLOOR, || format!("sample {k}"));
                if smooth {
                    let parts: [(&str, fn(&EnergyRate<f64>) -> f64); 4] = [
                        ("activation", |e| e.activation),
                        ("maintenance", |e| e.maintenance),
                        ("shortening", |e| e.shortening),
                        ("work", |e| e.work),
                    ];
                    for (part, f) in parts {
                        let sum: f64 = r.muscles.iter().map(f).sum();
                        let t = s.indexed[&("rate_part".to_string(), p.name.clone(), part.to_string())];
                        worst.add(&format!("{label}: {} {part}", p.name), sum, t, FLOOR, || format!("sample {k}"));
                    }
                } else {
                    worst.add(&format!("{label}: {} BASAL", p.name), r.basal, rate(&p.name, "BASAL"), FLOOR, || format!("sample {k}"));
                }
            }
        }
    }
    for (what, (e, at)) in &worst.0 {
        println!("{stem}: {what:<42} max {e:.2e}  ({at})");
    }
    for (what, (e, at)) in &worst.0 {
        assert!(*e <= TOL, "{stem}: {what}: error {e:e} exceeds {TOL:e} ({at})");
    }
}

#[test]
fn subject01_metabolics_matches_opensim() {
    compare("subject01_metabolics", "opensim-models/subject01_metabolics.osim");
}

#[test]
fn pedaling_model_metabolics_matches_opensim() {
    compare("Pedaling_Model", "park2020/Pedaling_Model.osim");
}

/// A Bhargava2004MuscleMetabolicsProbe read from a file: subject01's probe with its type
/// changed (same muscles and slow-twitch ratios; the Umberger-only properties are ignored, the
/// file's basal_rate_on = false kept) gives the fixture's B_def rates (OpenSim's defaults) per
/// muscle, from OpenSim's muscle quantities.
#[test]
fn bhargava_probe_read_from_a_file_matches_opensim() {
    let Some(d) = common::shared_data() else { return };
    let path = d.join("opensim-models/subject01_metabolics.osim");
    let text = std::fs::read_to_string(&path).unwrap().replace("Umberger2010MuscleMetabolicsProbe", "Bhargava2004MuscleMetabolicsProbe");
    let options = ReadOptions { round_like_opensim4_upgrade: true, wrap_algorithm: WrapAlgorithm::OpenSim, ..Default::default() };
    let osim = cadence_osim::parse_osim(&text, &path, &options).unwrap();
    let model = osim.to_model().unwrap();
    let probe = &model.metabolics[0];
    let MetabolicModel::Bhargava2004(b) = &probe.model else { panic!("not read as Bhargava2004") };
    assert!(!b.basal_rate_on && b.activation_rate_on && b.forbid_negative_total_power);
    let samples = read_fixture(&common::fixtures().join("subject01_metabolics_metabolics.csv"));
    let mut worst: f64 = 0.0;
    for s in &samples {
        for (k, p) in probe.muscles.iter().enumerate() {
            let n = &model.muscles[p.muscle].name;
            let get = |q: &str| s.scalar[&(q.to_string(), n.clone())];
            let x = MetabolicInput {
                excitation: get("excitation"),
                activation: get("activation"),
                normalized_fiber_length: get("normalized_fiber_length"),
                fiber_velocity: get("fiber_velocity"),
                active_fiber_force: get("active_fiber_force"),
                passive_fiber_force: get("passive_fiber_force"),
                active_force_length_multiplier: get("active_fl"),
            };
            let ours = probe.muscle_rate(k, &model.muscles[p.muscle], &x).total;
            let theirs = s.indexed[&("rate".to_string(), "B_def".to_string(), n.clone())];
            worst = worst.max((ours - theirs).abs() / theirs.abs().max(FLOOR));
        }
    }
    println!("Bhargava2004 probe read from the file: worst relative error {worst:.2e}");
    assert!(worst <= 1e-12, "{worst:e}");
}
