//! Development driver for Park 2022 (explicit BE). Usage: park_dev [nodes] [static]
use cadence_nlp::SolverOptions;
use cadence_ocp::{transcribe, Scheme};
use cadence_studies::cycling::EffortOf;
use cadence_studies::osim_pedaling::*;
use cadence_studies::tracking::{Abscissa, TrackingAverage, TrackingGoal};
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(31);
    let d = PathBuf::from("/work/shared/data/park2020");
    let spec = OsimModelSpec { file: d.join("Pedaling_Model.osim"), wrap: WrapChoice::Geodesic, muscles: MuscleChoice::AsFile, springs_to_constraints: vec![], rigid_tendons: false };
    let (osim, model) = load_model(&spec).unwrap();
    let b = |v: &str, lo: f64, hi: f64| BoundSpec { variables: v.into(), lower: lo, upper: hi };
    let pi = std::f64::consts::PI;
    let goal = |out: &str, mean: &str, sd: &str, scale: f64, offset: f64, shift: f64| TrackingGoal {
        output: out.into(),
        reference: d.join("tracking_data.csv"),
        x_column: "crank_angle_deg".into(),
        mean_column: mean.into(),
        sd_column: Some(sd.into()),
        sd: None,
        x: Abscissa::CrankAngleDeg,
        scale,
        offset,
        shift,
        weight: 1.0 / 6.0,
        average: TrackingAverage::MeshPoints,
    };
    let mut tracking = vec![];
    for (side, shift) in [("l", 0.0), ("r", 180.0)] {
        tracking.push(goal(&format!("spring_force_x:Spring_{side}"), "AP_force_mean_N", "AP_force_sd_N", 1.0, 0.0, shift));
        tracking.push(goal(&format!("spring_force_y:Spring_{side}"), "vertical_force_mean_N", "vertical_force_sd_N", 1.0, 0.0, shift));
        tracking.push(goal(&format!("segment_angle_deg:calcn_{side}:toes_{side}"), "pedal_angle_mean_deg", "pedal_angle_sd_deg", -1.0, -13.0, shift));
    }
    let task = OsimPedalingTask {
        formulation: FormulationChoice::Explicit,
        accelerations: if std::env::var("FD").is_ok() { Accelerations::ForwardDynamics } else { Accelerations::Solved },
        activation_switch_smoothing: std::env::var("SMOOTH").ok().map(|v| v.parse().unwrap()),
        duration_s: 1.914,
        crank_coordinate: "crank_angle".into(),
        revolutions: 1.0,
        crank_start_rad: 0.0,
        periodic: true,
        periodic_controls: true,
        bounds: vec![
            b("hip_flexion_r", -2.0944, 2.0944),
            b("hip_flexion_l", -2.0944, 2.0944),
            b("knee_angle_r", 0.0, 2.0944),
            b("knee_angle_l", 0.0, 2.0944),
            b("ankle_angle_r", -pi / 2.0, pi / 2.0),
            b("ankle_angle_l", -pi / 2.0, pi / 2.0),
            b("crank_angle", 0.0, 6.0 * pi),
            b("*_speed", -10.0 * pi, 10.0 * pi),
            b("crank_angle_speed", 0.0, 10.0 * pi),
            b("*_activation", 0.011, 0.99),
            b("*_excitation", 0.011, 0.99),
            b("*_fiber_length", 0.011, 0.99),
        ],
        defect_scale: DefectScale { coordinates: 1.0, speeds: 0.01, activations: 0.1, fiber_lengths: 0.1, tendon_forces: 0.1, equations_of_motion: std::env::var("EOM").ok().map(|v| v.parse().unwrap()).unwrap_or(1.0) },
        effort: OsimEffort { of: EffortOf::Activation, exponent: 3.0, weight: 1.0, integral: EffortIntegral::MeshTrapezoid },
        tracking,
        guess: GuessSpec {
            kind: if args.get(2).map(|s| s.as_str()) == Some("static") { GuessKind::Static } else { GuessKind::File },
            states: d.join(std::env::var("GS").unwrap_or("Pedaling_Model.osim_states.sto".into())),
            controls: d.join(std::env::var("GC").unwrap_or("Pedaling_Model.osim_controls.sto".into())),
        },
    };
    let t0 = std::time::Instant::now();
    let p = build(osim, model, &task).unwrap();
    let tr = transcribe(&p.problem, Scheme::BackwardEuler, n, &p.guess).unwrap();
    println!("build {:.3} s, {:?}", t0.elapsed().as_secs_f64(), tr.size());
    if std::env::var("VIOL").is_ok() {
        let g = tr.nlp.constraint_values(&tr.nlp.x0);
        let mut cats: std::collections::BTreeMap<String, (f64, String)> = Default::default();
        for (i, v) in g.iter().enumerate() {
            let name = &tr.nlp.row_names[i];
            let viol = (tr.nlp.row_lower[i] - v).max(v - tr.nlp.row_upper[i]).max(0.0);
            let cat = if name.starts_with("defect") { let st = name.split_whitespace().nth(1).unwrap(); let k = if st.ends_with("_speed") {"defect speed"} else if st.ends_with("_activation") {"defect activation"} else if st.ends_with("_fiber_length") {"defect fiber"} else {"defect q"}; k.to_string() } else { name.split(" row").next().unwrap().split(" at").next().unwrap().to_string() };
            let e = cats.entry(cat).or_insert((0.0, String::new()));
            if viol > e.0 { *e = (viol, name.clone()); }
        }
        for (k, v) in cats { println!("{k:30} {:.3e} {}", v.0, v.1); }
    }
    let (v, name) = tr.max_violation(&tr.nlp.x0);
    println!("guess violation {v:.3e} at {name}");
    let terms = tr.nlp.objective_terms(&tr.nlp.x0);
    let tt: Vec<(String, f64)> = tr.nlp.term_names.iter().cloned().zip(terms).collect();
    println!("guess objective forms {:?}", p.objective_forms(&tt, n));
    if std::env::var("JMAX").is_ok() {
        use cadence_nlp::Nlp;
        let x = tr.nlp.x0.clone();
        let jsp = tr.nlp.jacobian_sparsity();
        let mut jv = vec![0.0; jsp.nnz()];
        tr.nlp.jacobian_values(&x, &mut jv).unwrap();
        let mut idx: Vec<usize> = (0..jv.len()).collect();
        idx.sort_by(|&a, &b| jv[b].abs().partial_cmp(&jv[a].abs()).unwrap());
        for &k in idx.iter().take(12) { println!("{:.3e} row {} var {} (x={})", jv[k], tr.nlp.row_names[jsp.rows[k]], tr.nlp.var_names[jsp.cols[k]], x[jsp.cols[k]]); }
        return;
    }
    if std::env::var("BLOCKS").is_ok() {
        let (gs, gc) = p.guess.interpolate(0.5);
        let val = |r: &cadence_ocp::VarRef| match *r { cadence_ocp::VarRef::State(i) => gs[i], cadence_ocp::VarRef::Control(i) => gc[i], _ => 0.0 };
        let terms: Vec<&cadence_ocp::Term> = p.problem.dynamics.iter().map(|d| &d.term).chain(p.problem.path.iter().flat_map(|c| c.parts.iter().map(|q| &q.term))).chain(p.problem.costs.iter().map(|c| &c.term)).collect();
        let mut total = 0.0;
        for t in terms {
            let x: Vec<f64> = t.inputs.iter().map(val).collect();
            let mut pp = vec![0.5];
            if let Some(f) = &t.params { pp.extend(f(0.5)); }
            let no = t.block.n_out();
            let w = vec![1.0; no];
            let ni = t.block.n_in();
            let mut h = vec![0.0; ni * (ni + 1) / 2];
            let mut j = vec![0.0; ni * no];
            let t0 = std::time::Instant::now();
            for _ in 0..5 { t.block.hessian(&x, &pp, &w, &mut h); }
            let th = t0.elapsed().as_secs_f64() / 5.0;
            let t0 = std::time::Instant::now();
            for _ in 0..5 { t.block.jacobian(&x, &pp, &mut j); }
            let tj = t0.elapsed().as_secs_f64() / 5.0;
            total += th;
            if th > 1e-4 { println!("{:40} n_in {:2} hessian {:.2} ms jacobian {:.3} ms", t.name, ni, th * 1e3, tj * 1e3); }
        }
        println!("total hessian per point {:.2} ms", total * 1e3);
        return;
    }
    if std::env::var("DERIV").is_ok() {
        use cadence_nlp::Nlp;
        let lam: Vec<f64> = (0..tr.nlp.n_cons()).map(|i| ((i * 7919) % 13) as f64 / 13.0 - 0.5).collect();
        let x = tr.nlp.x0.clone();
        let jsp = tr.nlp.jacobian_sparsity();
        let mut jv = vec![0.0; jsp.nnz()];
        tr.nlp.jacobian_values(&x, &mut jv).unwrap();
        let (n, m) = (tr.nlp.n_vars(), tr.nlp.n_cons());
        let mut jd = vec![0.0; n * m];
        for (k, (&r, &c)) in jsp.rows.iter().zip(&jsp.cols).enumerate() { jd[r * n + c] += jv[k]; }
        let mut worst: Vec<(f64, usize, usize, f64, f64)> = vec![];
        for c in 0..n {
            let h = 1e-6 * (1.0 + x[c].abs());
            let mut xp = x.clone(); let mut xm = x.clone(); xp[c] += h; xm[c] -= h;
            let gp = tr.nlp.constraint_values(&xp); let gm = tr.nlp.constraint_values(&xm);
            for r in 0..m {
                let fd = (gp[r] - gm[r]) / (2.0 * h);
                let e = (fd - jd[r * n + c]).abs() / (1.0 + fd.abs().max(jd[r * n + c].abs()));
                if e > 1e-4 { worst.push((e, r, c, fd, jd[r * n + c])); }
            }
        }
        worst.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
        for w in worst.iter().filter(|w| !tr.nlp.row_names[w.1].contains("activation")).take(15) { println!("{:.2e} row {} var {} fd {} ad {}", w.0, tr.nlp.row_names[w.1], tr.nlp.var_names[w.2], w.3, w.4); }
        println!("{} bad entries", worst.len());
        let (ej, eh) = cadence_ocp::assembly::derivative_errors(&tr.nlp, &tr.nlp.x0, 1.0, &lam);
        println!("derivative errors: jacobian {ej:.2e}, hessian {eh:.2e}");
        return;
    }
    if std::env::var("BENCHEVAL").is_ok() {
        use cadence_nlp::Nlp;
        let x = tr.nlp.x0.clone();
        let lam = vec![0.3; tr.nlp.n_cons()];
        let mut hv = vec![0.0; tr.nlp.hessian_sparsity().nnz()];
        let mut jv = vec![0.0; tr.nlp.jacobian_sparsity().nnz()];
        let t0 = std::time::Instant::now();
        for _ in 0..3 { tr.nlp.hessian_values(&x, 1.0, &lam, &mut hv).unwrap(); }
        let th = t0.elapsed().as_secs_f64() / 3.0;
        let t0 = std::time::Instant::now();
        for _ in 0..3 { tr.nlp.jacobian_values(&x, &mut jv).unwrap(); }
        let tj = t0.elapsed().as_secs_f64() / 3.0;
        let mut g = vec![0.0; tr.nlp.n_cons()];
        let t0 = std::time::Instant::now();
        for _ in 0..3 { g = tr.nlp.constraint_values(&x); }
        let tg = t0.elapsed().as_secs_f64() / 3.0;
        println!("hessian {th:.4} s, jacobian {tj:.4} s, constraints {tg:.5} s");
        return;
    }
    if std::env::var("NOSOLVE").is_ok() {
        let outs = p.outputs(&tr.trajectory(&tr.nlp.x0));
        for s in &outs.tracking_sums { println!("  {s:?}"); }
        for (k, r) in outs.rows.iter().enumerate().step_by(5) { println!("{k} {:?}", &r[..10]); }
        return;
    }
    let mut opts = SolverOptions { max_iter: std::env::var("MAXIT").ok().and_then(|v| v.parse().ok()).unwrap_or(1000), ..Default::default() };
    if std::env::var("LBFGS").is_ok() { opts.hessian = cadence_nlp::HessianMode::LimitedMemory; }
    if let Ok(t) = std::env::var("TOL") { opts.tol = t.parse().unwrap(); }
    opts.print_level = std::env::var("PL").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
    if let Ok(b) = std::env::var("BP") { opts.bound_push = b.parse().unwrap(); opts.bound_frac = opts.bound_push; }
    if let Ok(m) = std::env::var("MUINIT") { opts.mu_init = Some(m.parse().unwrap()); }
    if std::env::var("IPOPT").is_ok() { opts.backend = cadence_nlp::Backend::Ipopt; }
    let sol = tr.solve(&opts, &mut |it| { if it.iter % 10 == 0 { println!("{:4} {:.6e} {:.2e} {:.2e} {:.2}s", it.iter, it.objective, it.inf_pr, it.inf_du, it.elapsed_s); } true });
    println!("{:?} {} it, obj {:.6}, viol {:.2e} ({}), {:.2} s (eval {:.2})", sol.status, sol.iterations, sol.objective, sol.max_violation, sol.worst_constraint, sol.timing.total_s, sol.timing.evaluation_s());
    println!("forms {:?}", p.objective_forms(&sol.terms, n));
    if std::env::var("JMAXEND").is_ok() {
        use cadence_nlp::Nlp;
        let x = sol.x.clone();
        let jsp = tr.nlp.jacobian_sparsity();
        let mut jv = vec![0.0; jsp.nnz()];
        tr.nlp.jacobian_values(&x, &mut jv).unwrap();
        let mut idx: Vec<usize> = (0..jv.len()).collect();
        idx.sort_by(|&a, &b| jv[b].abs().partial_cmp(&jv[a].abs()).unwrap());
        for &k in idx.iter().take(12) { println!("{:.3e} row {} var {} (x={})", jv[k], tr.nlp.row_names[jsp.rows[k]], tr.nlp.var_names[jsp.cols[k]], x[jsp.cols[k]]); }
    }
    let outs = p.outputs(&sol.trajectory);
    for s in &outs.tracking_sums { println!("  {s:?}"); }
}
