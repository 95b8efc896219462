//! `kkt-bench`: build a study's NLP, assemble the primal-dual KKT matrix an interior-point
//! method factorises at its initial point,
//!
//! ```text
//! K = [[H + Sigma + delta_w I, J^T], [J, -delta_c I]]
//! ```
//!
//! (H the Hessian of the Lagrangian with objective factor 1 and fixed multipliers, Sigma = 1
//! for every variable, delta_c = 1e-8), optionally write it in Matrix Market format, and time
//! its symbolic analysis, numeric LDL^T factorisation and one solve with `feral` (every
//! ordering it offers, the way ripopt calls it) and with `faer`'s sparse LDL^T. Also prints
//! the bandwidth of K after a stage-wise (time-ordered) and a reverse Cuthill-McKee ordering,
//! with the banded-LDL^T flop estimate n*b^2.
//!
//! A measurement tool (issue 10, deliverable 3): its numbers are written up in
//! `docs/kkt-factorisation.md`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use cadence_nlp::Nlp;

const USAGE: &str = "usage: kkt-bench STUDY.toml [--data DIR] [--nodes N[,N...]] [--write DIR]
                 [--lambda L] [--seed S] [--delta-w D] [--reps R] [--no-kahip]

  --data DIR     where the study's `$data/` paths point
  --nodes LIST   override `mesh.nodes` (comma-separated: one measurement per value)
  --write DIR    write each KKT matrix as DIR/<study>_N<nodes>.mtx (Matrix Market,
                 symmetric, lower triangle)
  --lambda L     constraint multipliers (default 0.1 for every constraint)
  --seed S       pseudo-random multipliers, uniform in [-L, L], from seed S
  --delta-w D    primal regularisation added to the diagonal (default 0)
  --reps R       numeric factorisations timed per solver and ordering, best kept (default 5)
  --no-kahip     skip feral's KaHIP nested dissection (its analysis is the slowest)";

struct Args {
    study: PathBuf,
    data: Option<PathBuf>,
    nodes: Vec<usize>,
    write: Option<PathBuf>,
    lambda: f64,
    seed: Option<u64>,
    delta_w: f64,
    reps: usize,
    kahip: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut study = None;
    let mut a = Args { study: PathBuf::new(), data: None, nodes: Vec::new(), write: None, lambda: 0.1, seed: None, delta_w: 0.0, reps: 5, kahip: true };
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or_else(|| format!("{name} needs a value"));
        match arg.as_str() {
            "--data" => a.data = Some(PathBuf::from(value("--data")?)),
            "--write" => a.write = Some(PathBuf::from(value("--write")?)),
            "--nodes" => {
                for s in value("--nodes")?.split(',') {
                    a.nodes.push(s.trim().parse().map_err(|_| format!("--nodes: `{s}` is not a count"))?);
                }
            }
            "--lambda" => a.lambda = value("--lambda")?.parse().map_err(|_| "--lambda needs a number".to_string())?,
            "--seed" => a.seed = Some(value("--seed")?.parse().map_err(|_| "--seed needs an integer".to_string())?),
            "--delta-w" => a.delta_w = value("--delta-w")?.parse().map_err(|_| "--delta-w needs a number".to_string())?,
            "--reps" => a.reps = value("--reps")?.parse::<usize>().map_err(|_| "--reps needs a count".to_string())?.max(1),
            "--no-kahip" => a.kahip = false,
            "-h" | "--help" => return Err(String::new()),
            s if s.starts_with('-') => return Err(format!("unknown option {s}")),
            s => {
                if study.replace(PathBuf::from(s)).is_some() {
                    return Err("one study file only".into());
                }
            }
        }
    }
    a.study = study.ok_or_else(|| "no study file".to_string())?;
    Ok(a)
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            if !e.is_empty() {
                eprintln!("kkt-bench: {e}");
            }
            eprintln!("{USAGE}");
            std::process::exit(2);
        }
    };
    if let Err(e) = run(&args) {
        eprintln!("kkt-bench: {e}");
        std::process::exit(1);
    }
}

/// The study's text with any `backend = "ipopt"` replaced by ripopt, so that a build without
/// IPOPT can load it (only the NLP is used here, no solver).
fn load_study(path: &Path, data: Option<&Path>) -> Result<cadence_studies::study::LoadedStudy, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let text: String = text
        .lines()
        .map(|l| if l.trim_start().starts_with("backend") { l.replace("\"ipopt\"", "\"ripopt\"") } else { l.to_string() })
        .collect::<Vec<_>>()
        .join("\n");
    cadence_studies::study::parse(&text, path, data).map_err(|e| e.to_string())
}

fn run(args: &Args) -> Result<(), String> {
    let mut study = load_study(&args.study, args.data.as_deref())?;
    let nodes = if args.nodes.is_empty() { vec![study.study.mesh.nodes] } else { args.nodes.clone() };
    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    println!("# {} ({threads} hardware threads available)", args.study.display());
    for &n_nodes in &nodes {
        study.study.mesh.nodes = n_nodes;
        let t = Instant::now();
        let tr = cadence_studies::study::run::build_transcription(&study)?;
        let build_s = t.elapsed().as_secs_f64();
        let nlp = &tr.nlp;
        let (nv, nc) = (nlp.n_vars(), nlp.n_cons());
        let x = nlp.x0.clone();

        // Multipliers.
        let lambda: Vec<f64> = match args.seed {
            None => vec![args.lambda; nc],
            Some(seed) => {
                let mut rng = SplitMix64(seed);
                (0..nc).map(|_| args.lambda * (2.0 * rng.next_f64() - 1.0)).collect()
            }
        };

        // Jacobian and Hessian at x0 (best of 3 evaluations, for the record).
        let js = nlp.jacobian_sparsity();
        let hs = nlp.hessian_sparsity();
        let mut jv = vec![0.0; js.nnz()];
        let mut hv = vec![0.0; hs.nnz()];
        let mut t_jac = f64::INFINITY;
        let mut t_hess = f64::INFINITY;
        for _ in 0..3 {
            let t = Instant::now();
            nlp.jacobian_values(&x, &mut jv).map_err(|e| format!("Jacobian at x0: {e:?}"))?;
            t_jac = t_jac.min(ms(t));
            let t = Instant::now();
            nlp.hessian_values(&x, 1.0, &lambda, &mut hv).map_err(|e| format!("Hessian at x0: {e:?}"))?;
            t_hess = t_hess.min(ms(t));
        }

        let k = assemble(nv, nc, &js.rows, &js.cols, &jv, &hs.rows, &hs.cols, &hv, 1.0, args.delta_w, 1e-8);
        println!();
        println!(
            "## {} at {} nodes ({:?}): {} variables, {} constraints; built in {:.2} s",
            args.study.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
            n_nodes,
            tr.scheme,
            nv,
            nc,
            build_s
        );
        println!(
            "nnz(J) = {}, nnz(H lower) = {}; Jacobian values {:.2} ms, Hessian of the Lagrangian {:.2} ms (best of 3)",
            js.nnz(),
            hs.nnz(),
            t_jac,
            t_hess
        );
        println!("KKT: n = {}, nnz(K lower, with diagonal) = {}", k.n, k.nnz());

        if let Some(dir) = &args.write {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            let stem = args.study.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "study".into());
            let file = dir.join(format!("{stem}_N{n_nodes}.mtx"));
            let comment = format!(
                "KKT matrix of {} at {} nodes, initial point: n_vars = {nv}, n_cons = {nc}; K = [[H + Sigma + delta_w I, J^T], [J, -delta_c I]], Sigma = 1, delta_w = {}, delta_c = 1e-8, objective factor 1, multipliers {}",
                args.study.display(),
                n_nodes,
                args.delta_w,
                match args.seed {
                    None => format!("all {}", args.lambda),
                    Some(s) => format!("uniform in [-{0}, {0}] from seed {s}", args.lambda),
                }
            );
            write_mtx(&file, &k, &comment).map_err(|e| format!("{}: {e}", file.display()))?;
            println!("written: {}", file.display());
        }

        // Orderings for the bandwidth question.
        let stage = stage_order(&tr, nv, nc, &js.rows, &js.cols);
        let rcm = rcm_order(&k);
        let (b_stage_local, b_stage_all) = (bandwidth(&k, &stage.perm, Some(stage.n_local)), bandwidth(&k, &stage.perm, None));
        let b_rcm = bandwidth(&k, &rcm, None);
        let n_local = stage.n_local as f64;
        println!(
            "bandwidth: stage-wise ordering {} (without the {} global rows/columns at the end: {}), RCM {}",
            b_stage_all,
            k.n - stage.n_local,
            b_stage_local,
            b_rcm
        );
        println!(
            "banded LDL^T estimate n*b^2: stage-wise local part {:.1} Mflop (+ border ~ 2*n*b*k = {:.1} Mflop), RCM {:.1} Mflop",
            n_local * (b_stage_local as f64).powi(2) / 1e6,
            2.0 * n_local * b_stage_local as f64 * (k.n - stage.n_local) as f64 / 1e6,
            k.n as f64 * (b_rcm as f64).powi(2) / 1e6
        );

        // Right-hand side with a known solution: b = K * 1.
        let ones = vec![1.0; k.n];
        let rhs = k.symv(&ones);

        println!();
        println!("| solver | ordering | nnz(L) | sum c_j^2 (Mflop) | analyse ms | factor ms (best of {}) | solve ms | residual | inertia (+,-,0) |", args.reps);
        println!("|---|---|---:|---:|---:|---:|---:|---:|---|");
        use feral::symbolic::OrderingMethod as M;
        let mut methods = vec![(None, "default"), (Some(M::Amd), "AMD"), (Some(M::Amf), "AMF"), (Some(M::MetisND), "METIS ND"), (Some(M::ScotchND), "SCOTCH ND")];
        if args.kahip {
            methods.push((Some(M::KahipND), "KaHIP ND"));
        }
        for (method, name) in methods {
            for parallel in [true, false] {
                let label = if parallel { "feral (parallel, as ripopt)" } else { "feral (sequential)" };
                match bench_feral(&k, method, parallel, args.reps, &rhs) {
                    Ok((r, resolved)) => {
                        let name = if method.is_none() { format!("ripopt's: {resolved:?}") } else { name.to_string() };
                        r.print(label, &name)
                    }
                    Err(e) => println!("| {label} | {name} | failed: {e} | | | | | | |"),
                }
            }
        }
        let kp_stage = k.permuted(&stage.perm);
        let kp_rcm = k.permuted(&rcm);
        let rhs_stage: Vec<f64> = stage.perm.iter().map(|&o| rhs[o]).collect();
        let rhs_rcm: Vec<f64> = rcm.iter().map(|&o| rhs[o]).collect();
        for (name, mat, b, amd) in [("AMD (faer's)", &k, &rhs, true), ("stage-wise, as given", &kp_stage, &rhs_stage, false), ("RCM, as given", &kp_rcm, &rhs_rcm, false)] {
            match bench_faer(mat, amd, args.reps, b) {
                Ok(r) => r.print("faer LDL^T (no pivoting)", name),
                Err(e) => println!("| faer LDL^T | {name} | failed: {e} | | | | | | |"),
            }
        }
        // The pounce backend as pounce calls it: the constraint block's diagonal is -delta_c = 0
        // on the first try.
        let mut k0 = k.clone();
        for c in nv..k0.n {
            for p in k0.col_ptr[c]..k0.col_ptr[c + 1] {
                if k0.row_idx[p] == c {
                    k0.values[p] = 0.0;
                }
            }
        }
        let rhs0 = k0.symv(&ones);
        match bench_faer_ldlt(&k0, args.reps, &rhs0, Some(stage.perm.clone())) {
            Ok((r, ordering)) => r.print("cadence faer_ldlt (pounce backend, delta_c = 0)", &format!("{ordering}, zero-diagonal rows after their neighbours")),
            Err(e) => println!("| cadence faer_ldlt | - | failed: {e} | | | | | | |"),
        }
        std::io::stdout().flush().ok();
    }
    Ok(())
}

/// `cadence_nlp::faer_ldlt::FaerLdlt` through pounce's linear-solver interface, with the
/// stage-wise order as its third candidate: the first factorisation includes the analysis,
/// later ones reuse it.
fn bench_faer_ldlt(k: &Lower, reps: usize, rhs: &[f64], stage_order: Option<Vec<usize>>) -> Result<(BenchRow, &'static str), String> {
    use cadence_nlp::faer_ldlt::FaerLdlt;
    use pounce_linsol::{ESymSolverStatus, SparseSymLinearSolverInterface};
    let (mut ia, mut ja) = (Vec::new(), Vec::new());
    for c in 0..k.n {
        for p in k.col_ptr[c]..k.col_ptr[c + 1] {
            ia.push(k.row_idx[p] as i32 + 1);
            ja.push(c as i32 + 1);
        }
    }
    let mut solver = match stage_order {
        Some(order) => FaerLdlt::with_stage_order(order),
        None => FaerLdlt::new(),
    };
    if solver.initialize_structure(k.n as i32, ia.len() as i32, &ia, &ja) != ESymSolverStatus::Success {
        return Err("structure refused".into());
    }
    solver.values_array_mut().copy_from_slice(&k.values);
    let mut x = rhs.to_vec();
    let t = Instant::now();
    let status = solver.multi_solve(true, &ia, &ja, 1, &mut x, false, 0);
    let first_ms = ms(t);
    if status != ESymSolverStatus::Success {
        return Err(format!("{status:?}"));
    }
    let (mut factor_ms, mut solve_ms) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..reps {
        let mut y = rhs.to_vec();
        let t = Instant::now();
        solver.multi_solve(true, &ia, &ja, 1, &mut y, false, 0);
        factor_ms = factor_ms.min(ms(t));
        let t = Instant::now();
        solver.multi_solve(false, &ia, &ja, 1, &mut y, false, 0);
        solve_ms = solve_ms.min(ms(t));
    }
    let negative = solver.number_of_neg_evals() as usize;
    let row = BenchRow { nnz_l: solver.factor_len(), flops: None, analyse_ms: first_ms - factor_ms, factor_ms: factor_ms - solve_ms, solve_ms, residual: residual(k, &x, rhs), inertia: Some((k.n - negative, negative, 0)) };
    Ok((row, solver.ordering()))
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

struct SplitMix64(u64);

impl SplitMix64 {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A symmetric matrix by its lower triangle in compressed columns (rows sorted, no duplicates).
#[derive(Clone)]
struct Lower {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
}

impl Lower {
    fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    fn from_triplets(n: usize, mut t: Vec<(usize, usize, f64)>) -> Lower {
        t.sort_unstable_by_key(|&(r, c, _)| (c, r));
        let mut col_ptr = vec![0; n + 1];
        let mut row_idx = Vec::with_capacity(t.len());
        let mut values: Vec<f64> = Vec::with_capacity(t.len());
        let mut last: Option<(usize, usize)> = None;
        for (r, c, v) in t {
            debug_assert!(r >= c);
            if last == Some((r, c)) {
                *values.last_mut().unwrap() += v;
            } else {
                row_idx.push(r);
                values.push(v);
                col_ptr[c + 1] += 1;
                last = Some((r, c));
            }
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        Lower { n, col_ptr, row_idx, values }
    }

    fn entries(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        (0..self.n).flat_map(move |c| (self.col_ptr[c]..self.col_ptr[c + 1]).map(move |p| (self.row_idx[p], c, self.values[p])))
    }

    fn symv(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for (r, c, v) in self.entries() {
            y[r] += v * x[c];
            if r != c {
                y[c] += v * x[r];
            }
        }
        y
    }

    /// `P K P^T` with `perm[new] = old`.
    fn permuted(&self, perm: &[usize]) -> Lower {
        let mut inv = vec![0; self.n];
        for (new, &old) in perm.iter().enumerate() {
            inv[old] = new;
        }
        let t = self
            .entries()
            .map(|(r, c, v)| {
                let (a, b) = (inv[r], inv[c]);
                (a.max(b), a.min(b), v)
            })
            .collect();
        Lower::from_triplets(self.n, t)
    }
}

#[allow(clippy::too_many_arguments)]
fn assemble(
    nv: usize,
    nc: usize,
    jr: &[usize],
    jc: &[usize],
    jv: &[f64],
    hr: &[usize],
    hc: &[usize],
    hv: &[f64],
    sigma: f64,
    delta_w: f64,
    delta_c: f64,
) -> Lower {
    let mut t = Vec::with_capacity(hr.len() + jr.len() + nv + nc);
    for k in 0..hr.len() {
        let (r, c) = (hr[k].max(hc[k]), hr[k].min(hc[k]));
        t.push((r, c, hv[k]));
    }
    for j in 0..nv {
        t.push((j, j, sigma + delta_w));
    }
    for k in 0..jr.len() {
        t.push((nv + jr[k], jc[k], jv[k]));
    }
    for i in 0..nc {
        t.push((nv + i, nv + i, -delta_c));
    }
    Lower::from_triplets(nv + nc, t)
}

fn write_mtx(path: &Path, k: &Lower, comment: &str) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "%%MatrixMarket matrix coordinate real symmetric")?;
    writeln!(w, "% {comment}")?;
    writeln!(w, "{} {} {}", k.n, k.n, k.nnz())?;
    for (r, c, v) in k.entries() {
        writeln!(w, "{} {} {:e}", r + 1, c + 1, v)?;
    }
    w.flush()
}

/// A stage-wise ordering: every collocation point's variables, then the constraints whose
/// latest variable is at that point; variables and constraints that span more than a few
/// points (parameters, duration, periodicity or integral constraints) go last, as a border.
struct StageOrder {
    perm: Vec<usize>,
    n_local: usize,
}

fn stage_order(tr: &cadence_ocp::transcription::Transcription, nv: usize, nc: usize, jr: &[usize], jc: &[usize]) -> StageOrder {
    let np = tr.n_points();
    // Each variable's collocation point as the transcription records it (Nlp::variable_stages).
    let var_stage: Vec<Option<usize>> = tr.nlp.var_stage.clone().unwrap_or_else(|| vec![None; nv]);
    let con_stage = cadence_nlp::constraint_stages(&var_stage, nc, jr, jc);
    let mut perm = Vec::with_capacity(nv + nc);
    let mut by_stage: Vec<(Vec<usize>, Vec<usize>)> = vec![(Vec::new(), Vec::new()); np.max(1)];
    for (v, s) in var_stage.iter().enumerate() {
        if let Some(s) = s {
            by_stage[*s].0.push(v);
        }
    }
    for (i, s) in con_stage.iter().enumerate() {
        if let Some(s) = s {
            by_stage[*s].1.push(nv + i);
        }
    }
    for (vars, cons) in &by_stage {
        perm.extend_from_slice(vars);
        perm.extend_from_slice(cons);
    }
    let n_local = perm.len();
    perm.extend((0..nv).filter(|&v| var_stage[v].is_none()));
    perm.extend((0..nc).filter(|&i| con_stage[i].is_none()).map(|i| nv + i));
    StageOrder { perm, n_local }
}

/// Reverse Cuthill-McKee on the graph of K, each component from a pseudo-peripheral node.
fn rcm_order(k: &Lower) -> Vec<usize> {
    let n = k.n;
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (r, c, _) in k.entries() {
        if r != c {
            adj[r].push(c);
            adj[c].push(r);
        }
    }
    let deg: Vec<usize> = adj.iter().map(Vec::len).collect();
    for a in adj.iter_mut() {
        a.sort_unstable_by_key(|&j| deg[j]);
    }
    let bfs_last = |start: usize, seen: &mut Vec<bool>, order: &mut Vec<usize>| -> (usize, usize) {
        // Level-set BFS; returns (a node of the last level with the smallest degree, depth).
        let begin = order.len();
        order.push(start);
        seen[start] = true;
        let mut head = begin;
        let mut level_start = begin;
        let mut depth = 0;
        while head < order.len() {
            let level_end = order.len();
            level_start = head;
            while head < level_end {
                let u = order[head];
                head += 1;
                for &v in &adj[u] {
                    if !seen[v] {
                        seen[v] = true;
                        order.push(v);
                    }
                }
            }
            if order.len() > level_end {
                depth += 1;
            }
        }
        let last = order[level_start..].iter().copied().min_by_key(|&j| deg[j]).unwrap_or(start);
        (last, depth)
    };
    let mut seen = vec![false; n];
    let mut perm = Vec::with_capacity(n);
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_unstable_by_key(|&j| deg[j]);
    for &s0 in &by_degree {
        if seen[s0] {
            continue;
        }
        // Pseudo-peripheral start: repeat BFS from the far end while the depth grows.
        let mut start = s0;
        let mut best_depth = 0;
        for _ in 0..5 {
            let mut tmp_seen = seen.clone();
            let mut tmp = Vec::new();
            let (last, depth) = bfs_last(start, &mut tmp_seen, &mut tmp);
            if depth <= best_depth && best_depth > 0 {
                break;
            }
            best_depth = depth;
            start = last;
        }
        bfs_last(start, &mut seen, &mut perm);
    }
    perm.reverse();
    perm
}

/// Half-bandwidth max |pos(i) - pos(j)| over the entries of K in the ordering `perm[new] = old`,
/// counting only entries among the first `local` positions when given.
fn bandwidth(k: &Lower, perm: &[usize], local: Option<usize>) -> usize {
    let mut inv = vec![0; k.n];
    for (new, &old) in perm.iter().enumerate() {
        inv[old] = new;
    }
    let limit = local.unwrap_or(k.n);
    k.entries()
        .filter(|&(r, c, _)| inv[r] < limit && inv[c] < limit)
        .map(|(r, c, _)| inv[r].abs_diff(inv[c]))
        .max()
        .unwrap_or(0)
}

struct BenchRow {
    nnz_l: usize,
    flops: Option<f64>,
    analyse_ms: f64,
    factor_ms: f64,
    solve_ms: f64,
    residual: f64,
    inertia: Option<(usize, usize, usize)>,
}

impl BenchRow {
    fn print(&self, solver: &str, ordering: &str) {
        println!(
            "| {solver} | {ordering} | {} | {} | {:.2} | {:.2} | {:.3} | {:.1e} | {} |",
            self.nnz_l,
            self.flops.map(|f| format!("{:.1}", f / 1e6)).unwrap_or_else(|| "-".into()),
            self.analyse_ms,
            self.factor_ms,
            self.solve_ms,
            self.residual,
            self.inertia.map(|(p, n, z)| format!("{p}, {n}, {z}")).unwrap_or_else(|| "-".into())
        );
    }
}

fn residual(k: &Lower, x: &[f64], b: &[f64]) -> f64 {
    let kx = k.symv(x);
    let num = kx.iter().zip(b).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let den = b.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-300);
    num / den
}

/// `method` `None`: feral's `symbolic_factorize`, which picks the ordering from n and nnz/n
/// (what ripopt's FeralLdl calls). Returns the row and the ordering used.
fn bench_feral(k: &Lower, method: Option<feral::symbolic::OrderingMethod>, parallel: bool, reps: usize, rhs: &[f64]) -> Result<(BenchRow, feral::symbolic::OrderingMethod), String> {
    use feral::numeric::factorize::{factorize_multifrontal_parallel_with_workspace, factorize_multifrontal_with_workspace, FactorWorkspace, NumericParams};
    use feral::symbolic::supernode::SupernodeParams;
    let csc = feral::CscMatrix { n: k.n, col_ptr: k.col_ptr.clone(), row_idx: k.row_idx.clone(), values: k.values.clone() };
    let snode = SupernodeParams::default();
    // Analysis: best of 3.
    let mut analyse_ms = f64::INFINITY;
    let mut symbolic = None;
    for _ in 0..3 {
        let t = Instant::now();
        let s = match method {
            Some(m) => feral::symbolic::symbolic_factorize_with_method(&csc, &snode, m),
            None => feral::symbolic::symbolic_factorize(&csc, &snode),
        }
        .map_err(|e| format!("{e:?}"))?;
        analyse_ms = analyse_ms.min(ms(t));
        symbolic = Some(s);
    }
    let symbolic = symbolic.ok_or("no analysis")?;
    let flops: f64 = symbolic.col_counts.iter().map(|&c| (c as f64) * (c as f64)).sum();
    // As ripopt's FeralLdl: default numeric parameters, no scaling (ripopt scales itself).
    let mut params = NumericParams::default();
    params.scaling = feral::scaling::ScalingStrategy::Identity;
    let mut ws = FactorWorkspace::new();
    let mut factor_ms = f64::INFINITY;
    let mut last = None;
    for _ in 0..reps {
        let t = Instant::now();
        let r = if parallel {
            factorize_multifrontal_parallel_with_workspace(&csc, &symbolic, &params, &mut ws)
        } else {
            factorize_multifrontal_with_workspace(&csc, &symbolic, &params, &mut ws)
        }
        .map_err(|e| format!("{e:?}"))?;
        factor_ms = factor_ms.min(ms(t));
        last = Some(r);
    }
    let (factors, inertia) = last.ok_or("no factorisation")?;
    let mut solve_ms = f64::INFINITY;
    let mut x = Vec::new();
    for _ in 0..reps {
        let t = Instant::now();
        x = feral::numeric::solve::solve_sparse(&factors, rhs).map_err(|e| format!("{e:?}"))?;
        solve_ms = solve_ms.min(ms(t));
    }
    let row = BenchRow {
        nnz_l: factors.factor_nnz(),
        flops: Some(flops),
        analyse_ms,
        factor_ms,
        solve_ms,
        residual: residual(k, &x, rhs),
        inertia: Some((inertia.positive, inertia.negative, inertia.zero)),
    };
    Ok((row, symbolic.resolved_method))
}

fn bench_faer(k: &Lower, amd: bool, reps: usize, rhs: &[f64]) -> Result<BenchRow, String> {
    use faer::dyn_stack::{GlobalPodBuffer, PodStack};
    use faer::linalg::cholesky::ldlt_diagonal::compute::LdltRegularization;
    use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymmetricOrdering};
    use faer::sparse::linalg::SupernodalThreshold;
    use faer::{Conj, Mat, Parallelism, Side};
    // The upper triangle with Side::Upper, as ripopt's SparseLdl (faer 0.20's supernodal
    // LDL^T panics here on Side::Lower).
    let triplets: Vec<(usize, usize, f64)> = k.entries().map(|(r, c, v)| (c, r, v)).collect();
    let csc = faer::sparse::SparseColMat::<usize, f64>::try_new_from_triplets(k.n, k.n, &triplets).map_err(|e| format!("{e:?}"))?;
    let mut analyse_ms = f64::INFINITY;
    let mut symbolic = None;
    for _ in 0..3 {
        let t = Instant::now();
        let s = factorize_symbolic_cholesky(
            csc.symbolic(),
            Side::Upper,
            if amd { SymmetricOrdering::Amd } else { SymmetricOrdering::Identity },
            // As ripopt's SparseLdl: supernodal from n >= 500.
            CholeskySymbolicParams { supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL, ..Default::default() },
        )
        .map_err(|e| format!("{e:?}"))?;
        analyse_ms = analyse_ms.min(ms(t));
        symbolic = Some(s);
    }
    let symbolic = symbolic.ok_or("no analysis")?;
    let par = Parallelism::Rayon(0);
    let mut l_values = vec![0.0; symbolic.len_values()];
    let mut fbuf = GlobalPodBuffer::new(symbolic.factorize_numeric_ldlt_req::<f64>(false, par).map_err(|e| format!("{e:?}"))?);
    let mut sbuf = GlobalPodBuffer::new(symbolic.solve_in_place_req::<f64>(1).map_err(|e| format!("{e:?}"))?);
    let mut factor_ms = f64::INFINITY;
    for _ in 0..reps {
        let reg = LdltRegularization { dynamic_regularization_signs: None, dynamic_regularization_delta: 0.0, dynamic_regularization_epsilon: 0.0 };
        let t = Instant::now();
        symbolic.factorize_numeric_ldlt::<f64>(&mut l_values, csc.as_ref(), Side::Upper, reg, par, PodStack::new(&mut fbuf));
        factor_ms = factor_ms.min(ms(t));
    }
    let ldlt = LdltRef::new(&symbolic, l_values.as_slice());
    let mut solve_ms = f64::INFINITY;
    let mut x = vec![0.0; k.n];
    for _ in 0..reps {
        let mut b = Mat::<f64>::from_fn(k.n, 1, |i, _| rhs[i]);
        let t = Instant::now();
        ldlt.solve_in_place_with_conj(Conj::No, b.as_mut(), par, PodStack::new(&mut sbuf));
        solve_ms = solve_ms.min(ms(t));
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = b[(i, 0)];
        }
    }
    Ok(BenchRow { nnz_l: symbolic.len_values(), flops: None, analyse_ms, factor_ms, solve_ms, residual: residual(k, &x, rhs), inertia: None })
}
