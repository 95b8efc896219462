//! pounce (`pounce-rs` 0.14, EPL-2.0): a pure-Rust port of IPOPT, with IPOPT's options,
//! algorithm (filter line search, inertia correction, restoration phase, limited-memory
//! Hessian) and return codes, and feral's sparse LDLᵀ as the linear solver, or faer's
//! (`pounce_linear_solver = "faer"`, `faer_ldlt.rs`) through pounce's backend factory.
//!
//! Findings from reading pounce-rs 0.14 that shape this adapter:
//! - The problem is a `TNLP` handed over as `Rc<RefCell<dyn TNLP>>`, which is `'static`: the
//!   adapter holds a raw pointer to this call's context, and the application and every clone
//!   of the `Rc` are dropped before `run` returns (checked), so the pointer never outlives it.
//! - Options are IPOPT's names and are validated; a rejected one is an `Err`, which becomes
//!   `Status::InvalidOption` here. Its linear solvers are `feral` (default) and `ma57`; IPOPT's
//!   `mumps` is refused, so `ipopt_linear_solver` is not passed on.
//! - The intermediate callback reports restoration iterations with `RestorationPhaseMode` and
//!   one global iteration count, like IPOPT.
//! - Its iteration callback reports the objective as the algorithm sees it, i.e. multiplied by
//!   the gradient-based scaling factor (IPOPT reports it unscaled). The factor is fixed for a
//!   solve, so the adapter measures it once, at the first iterate it is shown, and divides.
//! - Each solve owns its state (no process-wide solver state as IPOPT's MUMPS has), so solves
//!   on different threads are independent.

use std::cell::RefCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::rc::Rc;

use pounce_rs::pounce_nlp::live_iterate::with_current_user_iterate;
use pounce_rs::{
    AlgorithmMode, BoundsInfo, IndexStyle, IpoptApplication, IpoptCq, IpoptData, IterStats, NlpInfo, Solution as TnlpSolution,
    SparsityRequest, StartingPoint, TNLP,
};

use crate::eval::{Evaluator, ProblemInfo};
use crate::faer_ldlt::FaerLdlt;
use crate::ipopt_style::{failed_outcome, ipopt_options, map_status, Value};
use crate::monitor::Monitor;
use crate::options::{PounceLinearSolver, SolverOptions};
use crate::solution::{Iteration, Status};
use crate::Outcome;

const NAME: &str = "pounce";

/// What the callbacks need, borrowed for the length of one `run`.
struct Ctx<'e, 'a, 'm, 'c> {
    ev: &'e Evaluator<'a>,
    monitor: RefCell<&'m mut Monitor<'c>>,
    warm: bool,
}

/// The final iterate, as `finalize_solution` hands it over.
#[derive(Default)]
struct Final {
    x: Vec<f64>,
    g: Vec<f64>,
    lambda: Vec<f64>,
    z_l: Vec<f64>,
    z_u: Vec<f64>,
    objective: Option<f64>,
}

struct Adapter {
    /// Points at a `Ctx` that outlives every use (see the module docs).
    ctx: *const (),
    done: Final,
    /// pounce's objective scaling factor (reported / true objective), once measured.
    objective_scale: Option<f64>,
}

impl Adapter {
    fn ctx(&self) -> &Ctx<'_, '_, '_, '_> {
        // SAFETY: `run` keeps the Ctx alive until the application and all Rc clones are gone.
        unsafe { &*(self.ctx as *const Ctx) }
    }
}

/// Keeps a panic in our evaluation code from unwinding into the solver.
fn shield(f: impl FnOnce() -> bool) -> bool {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(false)
}

fn fill_structure(rows: &[usize], cols: &[usize], irow: &mut [i32], jcol: &mut [i32]) -> bool {
    for (k, (&r, &c)) in rows.iter().zip(cols).enumerate() {
        let (Ok(r), Ok(c)) = (i32::try_from(r), i32::try_from(c)) else { return false };
        irow[k] = r;
        jcol[k] = c;
    }
    true
}

impl TNLP for Adapter {
    fn get_nlp_info(&mut self) -> Option<NlpInfo> {
        let info = self.ctx().ev.info;
        Some(NlpInfo {
            n: i32::try_from(info.n).ok()?,
            m: i32::try_from(info.m).ok()?,
            nnz_jac_g: i32::try_from(info.jacobian.nnz()).ok()?,
            nnz_h_lag: i32::try_from(info.hessian.as_ref().map_or(0, |h| h.nnz())).ok()?,
            index_style: IndexStyle::C,
        })
    }
    fn get_bounds_info(&mut self, b: BoundsInfo<'_>) -> bool {
        let info = self.ctx().ev.info;
        b.x_l.copy_from_slice(&info.x_lower);
        b.x_u.copy_from_slice(&info.x_upper);
        b.g_l.copy_from_slice(&info.g_lower);
        b.g_u.copy_from_slice(&info.g_upper);
        true
    }
    fn get_starting_point(&mut self, sp: StartingPoint<'_>) -> bool {
        let c = self.ctx();
        if sp.init_x {
            sp.x.copy_from_slice(&c.ev.info.x0);
        }
        if sp.init_z || sp.init_lambda {
            // Asked for only with warm_start_init_point, which we set only with multipliers.
            let Some(w) = c.ev.info.warm.as_ref().filter(|_| c.warm) else { return false };
            if sp.init_z {
                sp.z_l.copy_from_slice(&w.z_lower);
                sp.z_u.copy_from_slice(&w.z_upper);
            }
            if sp.init_lambda {
                sp.lambda.copy_from_slice(&w.lambda);
            }
        }
        true
    }
    fn eval_f(&mut self, x: &[f64], _new_x: bool) -> Option<f64> {
        let ev = self.ctx().ev;
        catch_unwind(AssertUnwindSafe(|| ev.objective(x))).ok().flatten()
    }
    fn eval_grad_f(&mut self, x: &[f64], _new_x: bool, grad_f: &mut [f64]) -> bool {
        let ev = self.ctx().ev;
        shield(|| ev.gradient(x, grad_f))
    }
    fn eval_g(&mut self, x: &[f64], _new_x: bool, g: &mut [f64]) -> bool {
        let ev = self.ctx().ev;
        shield(|| ev.constraints(x, g))
    }
    fn eval_jac_g(&mut self, x: Option<&[f64]>, _new_x: bool, mode: SparsityRequest<'_>) -> bool {
        let ev = self.ctx().ev;
        let s = &ev.info.jacobian;
        match mode {
            SparsityRequest::Structure { irow, jcol } => fill_structure(&s.rows, &s.cols, irow, jcol),
            SparsityRequest::Values { values } => match x {
                Some(x) => shield(|| ev.jacobian(x, values)),
                None => false,
            },
        }
    }
    fn eval_h(
        &mut self,
        x: Option<&[f64]>,
        _new_x: bool,
        obj_factor: f64,
        lambda: Option<&[f64]>,
        _new_lambda: bool,
        mode: SparsityRequest<'_>,
    ) -> bool {
        let ev = self.ctx().ev;
        let Some(s) = &ev.info.hessian else { return false };
        match mode {
            SparsityRequest::Structure { irow, jcol } => fill_structure(&s.rows, &s.cols, irow, jcol),
            SparsityRequest::Values { values } => match (x, lambda) {
                (Some(x), Some(lambda)) => shield(|| ev.hessian(x, obj_factor, lambda, values)),
                (Some(x), None) if ev.info.m == 0 => shield(|| ev.hessian(x, obj_factor, &[], values)),
                _ => false,
            },
        }
    }
    fn finalize_solution(&mut self, sol: TnlpSolution<'_>, _d: &IpoptData, _q: &IpoptCq) {
        self.done = Final {
            x: sol.x.to_vec(),
            g: sol.g.to_vec(),
            lambda: sol.lambda.to_vec(),
            z_l: sol.z_l.to_vec(),
            z_u: sol.z_u.to_vec(),
            objective: Some(sol.obj_value),
        };
    }
    fn wants_current_iterate(&self) -> bool {
        // Only needed until the objective scaling factor is known.
        self.objective_scale.is_none()
    }
    fn intermediate_callback(&mut self, s: IterStats, _d: &IpoptData, _q: &IpoptCq) -> bool {
        let restoration = s.mode == AlgorithmMode::RestorationPhaseMode;
        if self.objective_scale.is_none() && !restoration {
            let ev = self.ctx().ev;
            let f = with_current_user_iterate(|it| catch_unwind(AssertUnwindSafe(|| ev.objective(&it.x))).ok().flatten()).flatten();
            if let Some(f) = f.filter(|f| f.is_finite() && *f != 0.0 && s.obj_value.is_finite()) {
                self.objective_scale = Some(s.obj_value / f);
            }
        }
        let objective = s.obj_value / self.objective_scale.unwrap_or(1.0);
        let c = self.ctx();
        let mut monitor = c.monitor.borrow_mut();
        monitor.report(Iteration {
            iter: s.iter.max(0) as usize,
            restoration,
            objective,
            inf_pr: s.inf_pr,
            inf_du: s.inf_du,
            mu: s.mu,
            d_norm: s.d_norm,
            regularization: s.regularization_size,
            alpha_pr: s.alpha_pr,
            alpha_du: s.alpha_du,
            ls_trials: s.ls_trials.max(0) as usize,
            elapsed_s: 0.0,
        })
    }
}

fn set_option(app: &mut IpoptApplication, name: &str, value: &Value) -> Result<(), String> {
    let o = app.options_mut();
    let set = match value {
        Value::Num(v) => o.set_numeric_value(name, *v, true, false),
        Value::Int(v) => o.set_integer_value(name, *v, true, false),
        Value::Str(v) => o.set_string_value(name, v, true, false),
    };
    match set {
        Ok(true) => Ok(()),
        Ok(false) => Err(format!("{NAME} rejected option {name}")),
        Err(e) => Err(format!("{NAME} rejected option {name}: {e:?}")),
    }
}

pub(crate) fn run(ev: &Evaluator, options: &SolverOptions, monitor: &mut Monitor, warnings: &mut Vec<String>) -> Outcome {
    let info = ev.info;
    let failed = |status: Status| failed_outcome(info, status);
    if options.ipopt_linear_solver != SolverOptions::default().ipopt_linear_solver {
        warnings.push(format!("ipopt_linear_solver applies to IPOPT only; {NAME} uses its own sparse LDLᵀ (feral)"));
    }
    let warm = options.warm_start && info.warm.is_some();
    let mut app = IpoptApplication::new();
    if let Err(e) = app.initialize() {
        return failed(Status::Other(format!("{NAME} could not start: {e:?}")));
    }
    let mut list = ipopt_options(options, warm, NAME, warnings);
    list.push(("feral_refine", Value::Str(if options.feral_refine { "yes" } else { "no" })));
    list.push(("neg_curv_escapes", Value::Int(options.pounce_neg_curv_escapes.min(i32::MAX as u32) as i32)));
    for (name, value) in list {
        if let Err(why) = set_option(&mut app, name, &value) {
            return failed(Status::InvalidOption(why));
        }
    }
    if options.pounce_linear_solver == PounceLinearSolver::Faer {
        if options.feral_refine {
            warnings.push("feral_refine applies to pounce's feral LDLᵀ only; pounce_linear_solver = \"faer\" does not read it".into());
        }
        let stage_order = info.stages.as_deref().map(|stages| kkt_stage_order(info, stages));
        app.set_linear_backend_factory(Box::new(move |_choice| {
            let solver = match &stage_order {
                Some(order) => FaerLdlt::with_stage_order(order.clone()),
                None => FaerLdlt::new(),
            };
            Box::new(solver) as Box<dyn pounce_linsol::SparseSymLinearSolverInterface>
        }));
    }
    let ctx = Ctx { ev, monitor: RefCell::new(monitor), warm };
    let adapter = Rc::new(RefCell::new(Adapter { ctx: &ctx as *const Ctx as *const (), done: Final::default(), objective_scale: None }));
    let code = app.optimize_tnlp(Rc::clone(&adapter) as Rc<RefCell<dyn TNLP>>).as_int();
    let iterations = app.statistics().iteration_count.max(0) as usize;
    drop(app);
    // The application is gone; if it had kept a clone of the adapter, the pointer to `ctx`
    // could outlive this call, so take the result out only when ours is the last reference.
    let done = match Rc::try_unwrap(adapter) {
        Ok(cell) => cell.into_inner().done,
        Err(_) => return failed(Status::Other(format!("{NAME} kept a reference to the problem after the solve"))),
    };
    let status = map_status(code, NAME, ev);
    let _ = ctx.monitor.into_inner();
    // pounce reports a starting point it cannot evaluate as a failed restoration, with no
    // finite objective anywhere; the true reason is the evaluation error (as IPOPT and ripopt say).
    if !status.is_success() && !done.objective.is_some_and(f64::is_finite) {
        if let Some(why) = ev.last_error() {
            return failed(Status::EvaluationError(why));
        }
    }
    match done.objective {
        Some(objective) => Outcome {
            status,
            x: done.x,
            objective,
            constraints: done.g,
            constraint_multipliers: done.lambda,
            bound_multipliers_lower: done.z_l,
            bound_multipliers_upper: done.z_u,
            iterations,
        },
        // No final iterate (the solve stopped before its first iteration).
        None => Outcome { iterations, ..failed(status) },
    }
}

/// The rows of pounce's KKT matrix ordered by collocation stage: per stage its variables, the
/// slacks of its inequalities, then its equality and inequality multipliers; global rows last.
/// pounce's layout (as IPOPT's): the variables that are not fixed (`x_l == x_u` makes a
/// parameter of a variable), one slack per inequality, then the equality and the inequality
/// multipliers. A constraint's stage is the latest of its variables' unless they span more than
/// two stages (periodicity, integrals), which makes it global. `FaerLdlt` checks the length
/// against its matrix and compares this order's fill with its own.
fn kkt_stage_order(info: &ProblemInfo, stages: &[Option<usize>]) -> Vec<usize> {
    let free: Vec<bool> = (0..info.n).map(|i| info.x_lower[i] != info.x_upper[i]).collect();
    let mut kkt_of_var = vec![usize::MAX; info.n];
    let mut n_x = 0;
    for i in 0..info.n {
        if free[i] {
            kkt_of_var[i] = n_x;
            n_x += 1;
        }
    }
    let equality: Vec<bool> = (0..info.m).map(|j| info.g_lower[j] == info.g_upper[j]).collect();
    let n_d = equality.iter().filter(|&&e| !e).count();
    let n_c = info.m - n_d;
    // Fixed variables are not in the KKT matrix: they place no constraint.
    let free_stages: Vec<Option<usize>> = stages.iter().zip(&free).map(|(&s, &f)| s.filter(|_| f)).collect();
    let con_stage = crate::problem::constraint_stages(&free_stages, info.m, &info.jacobian.rows, &info.jacobian.cols);
    let n_stages = stages.iter().chain(&con_stage).flatten().max().map_or(0, |s| s + 1);
    // Bucket n_stages is the global one.
    let mut buckets: Vec<[Vec<usize>; 4]> = vec![Default::default(); n_stages + 1];
    for i in (0..info.n).filter(|&i| free[i]) {
        buckets[stages[i].unwrap_or(n_stages)][0].push(kkt_of_var[i]);
    }
    let (mut next_c, mut next_d) = (0, 0);
    for j in 0..info.m {
        let b = con_stage[j].unwrap_or(n_stages);
        if equality[j] {
            buckets[b][2].push(n_x + n_d + next_c);
            next_c += 1;
        } else {
            buckets[b][1].push(n_x + next_d);
            buckets[b][3].push(n_x + n_d + n_c + next_d);
            next_d += 1;
        }
    }
    buckets.into_iter().flat_map(|parts| parts.into_iter().flatten()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Sparsity;

    #[test]
    fn kkt_rows_are_ordered_by_stage_in_pounces_layout() {
        // Variables: x0 (stage 0), x1 (fixed, stage 0), x2 (stage 1), x3 (global), x4 (stage 2).
        // Constraints: g0 = x0 + x2 (equality, stage 1), g1 = x2 + x4 (inequality, stage 2),
        // g2 = x0 + x4 + x3 (equality; x3 is global, the rest spans stages 0-2: stage 2),
        // g3 = x3 (inequality, global).
        let info = ProblemInfo {
            n: 5,
            m: 4,
            x_lower: vec![0.0, 1.0, 0.0, 0.0, 0.0],
            x_upper: vec![1.0, 1.0, 1.0, 1.0, 1.0],
            g_lower: vec![0.0, 0.0, 1.0, 0.0],
            g_upper: vec![0.0, 1.0, 1.0, 2.0],
            x0: vec![0.5; 5],
            jacobian: Sparsity { rows: vec![0, 0, 1, 1, 2, 2, 2, 3], cols: vec![0, 2, 2, 4, 0, 4, 3, 3] },
            hessian: None,
            warm: None,
            stages: None,
            setup_s: 0.0,
        };
        let stages = [Some(0), Some(0), Some(1), None, Some(2)];
        // pounce's KKT: x0 x2 x3 x4 (x1 is fixed) | s1 s3 | y0 y2 | y1 y3 = rows 0..10.
        let order = kkt_stage_order(&info, &stages);
        // stage 0: x0; stage 1: x2, y0; stage 2: x4, s1, y2, y1; global: x3, s3, y3.
        assert_eq!(order, vec![0, 1, 6, 3, 4, 7, 8, 2, 5, 9]);
    }
}
