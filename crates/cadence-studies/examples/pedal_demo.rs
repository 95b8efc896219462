//! Development driver: solve the default pedalling task and print progress.
use cadence_nlp::SolverOptions;
use cadence_ocp::{transcribe, Scheme};
use cadence_studies::bike_rider::BikeRiderParams;
use cadence_studies::cycling::{self, CyclingTask};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(50);
    let scheme = match args.get(2).map(|s| s.as_str()) {
        Some("hs") => Scheme::HermiteSimpson,
        Some("be") => Scheme::BackwardEuler,
        _ => Scheme::Trapezoidal,
    };
    let mut cp = cycling::build(&BikeRiderParams::default(), &CyclingTask::default()).unwrap();
    if std::env::var("NOPERIODIC").is_ok() {
        cp.problem.endpoints.clear();
    }
    let tr = transcribe(&cp.problem, scheme, n, &cp.guess).unwrap();
    println!("{:?}", tr.size());
    if std::env::var("BENCHEVAL").is_ok() {
        use cadence_nlp::Nlp;
        let x = tr.nlp.x0.clone();
        let lam = vec![0.3; tr.nlp.n_cons()];
        let mut hv = vec![0.0; tr.nlp.hessian_sparsity().nnz()];
        let mut jv = vec![0.0; tr.nlp.jacobian_sparsity().nnz()];
        let t0 = std::time::Instant::now();
        for _ in 0..5 { tr.nlp.hessian_values(&x, 1.0, &lam, &mut hv).unwrap(); }
        let th = t0.elapsed().as_secs_f64() / 5.0;
        let t0 = std::time::Instant::now();
        for _ in 0..5 { tr.nlp.jacobian_values(&x, &mut jv).unwrap(); }
        let tj = t0.elapsed().as_secs_f64() / 5.0;
        println!("hessian {:.4} s, jacobian {:.4} s", th, tj);
        return;
    }
    let (v, name) = tr.max_violation(&tr.nlp.x0);
    println!("guess violation {v:.3e} at {name}");
    let mut opts = SolverOptions { max_iter: std::env::var("MAXIT").ok().and_then(|v| v.parse().ok()).unwrap_or(500), ..Default::default() };
    if std::env::var("MU").as_deref() == Ok("adaptive") {
        opts.mu_strategy = cadence_nlp::MuStrategy::Adaptive;
    }
    if std::env::var("BACKEND").as_deref() == Ok("ipopt") {
        opts.backend = cadence_nlp::Backend::Ipopt;
    }
    if let Ok(v) = std::env::var("PL") {
        opts.print_level = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("MUINIT") {
        opts.mu_init = Some(v.parse().unwrap());
    }
    if let Ok(v) = std::env::var("TOL") {
        opts.tol = v.parse().unwrap();
    }
    let sol = tr.solve(&opts, &mut |it| {
        println!("{:4} {:12.6e} {:9.2e} {:9.2e} {:6.1} {:.2}", it.iter, it.objective, it.inf_pr, it.inf_du, it.mu.log10(), it.alpha_pr);
        true
    });
    println!("{:?} iters {} obj {} viol {:.2e} ({}) time {:?}", sol.status, sol.iterations, sol.objective, sol.max_violation, sol.worst_constraint, sol.timing);
    let out = cp.outputs(&sol.trajectory, scheme);
    println!("avg power {:.2} W, cadence {:.2} rpm", out.average_power_w, out.average_cadence_rpm);
}
