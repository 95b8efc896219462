//! The sparse NLP assembled from block instances.
//!
//! Every constraint row is `constant + sum(linear terms) + sum(coef * block output)`, and the
//! objective is a sum of weighted block outputs (grouped into named terms for reporting). A
//! coefficient may be multiplied by a variable (the duration `T`, for integrals and defects of a
//! free-final-time problem); the cross derivatives this creates are handled here, once.
//!
//! The sparsity of the Jacobian and of the Hessian of the Lagrangian is fixed when the NLP is
//! built. Instances are evaluated in parallel into their own buffers and then scattered in a
//! fixed order, so results do not depend on thread timing.

use crate::block::Block;
use cadence_nlp::{EvalResult, Nlp, Sparsity};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Where one block output goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// Added to constraint row `row` with coefficient `coef`.
    Row(usize, f64),
    /// Added to the objective term `term` with coefficient `coef`.
    Objective(usize, f64),
}

/// One use of a block: which variables it reads, its constant data and where its outputs go.
#[derive(Clone)]
pub struct Instance {
    pub block: Arc<dyn Block>,
    pub inputs: Vec<usize>,
    pub params: Vec<f64>,
    /// Per output, the places it is added to.
    pub targets: Vec<Vec<Target>>,
    /// When set, every coefficient is multiplied by this variable's value.
    pub time_scale: Option<usize>,
}

/// Builder and evaluator of the NLP.
#[derive(Default)]
pub struct SparseNlp {
    pub var_names: Vec<String>,
    pub var_lower: Vec<f64>,
    pub var_upper: Vec<f64>,
    pub x0: Vec<f64>,
    pub row_names: Vec<String>,
    pub row_lower: Vec<f64>,
    pub row_upper: Vec<f64>,
    pub row_constant: Vec<f64>,
    pub term_names: Vec<String>,
    linear: Vec<(usize, usize, f64)>,
    instances: Vec<Instance>,
    layout: Option<Layout>,
    /// Nanoseconds spent evaluating blocks, per kind (values, Jacobian, Hessian).
    pub eval_nanos: [Arc<AtomicU64>; 3],
    /// The collocation point of each variable, `None` for global ones (set by the
    /// transcription; [`Nlp::variable_stages`]).
    pub var_stage: Option<Vec<Option<usize>>>,
}

/// Precomputed scatter positions.
struct Layout {
    jac: Sparsity,
    hess: Sparsity,
    /// Jacobian slots of the linear terms, in order.
    linear_slots: Vec<usize>,
    /// Instances that write to rows / to the objective.
    row_instances: Vec<usize>,
    obj_instances: Vec<usize>,
    /// Per instance: for each output j, each Row target t and each input i, the Jacobian slot
    /// (flattened in that order), then for time-scaled instances one slot per (j, t) for T.
    jac_slots: Vec<Vec<usize>>,
    /// Per instance: packed lower-triangle local (r, c) -> Hessian slot, then for time-scaled
    /// instances one slot per input for the (input, T) cross term.
    hess_slots: Vec<Vec<usize>>,
}

impl SparseNlp {
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a variable; returns its index.
    pub fn add_var(&mut self, name: String, lower: f64, upper: f64, guess: f64) -> usize {
        self.var_names.push(name);
        self.var_lower.push(lower);
        self.var_upper.push(upper);
        self.x0.push(guess);
        self.layout = None;
        self.var_names.len() - 1
    }

    /// Add a constraint row `lower <= g <= upper` with a constant part; returns its index.
    pub fn add_row(&mut self, name: String, lower: f64, upper: f64, constant: f64) -> usize {
        self.row_names.push(name);
        self.row_lower.push(lower);
        self.row_upper.push(upper);
        self.row_constant.push(constant);
        self.layout = None;
        self.row_names.len() - 1
    }

    pub fn add_term(&mut self, name: String) -> usize {
        self.term_names.push(name);
        self.term_names.len() - 1
    }

    pub fn add_linear(&mut self, row: usize, var: usize, coef: f64) {
        self.linear.push((row, var, coef));
        self.layout = None;
    }

    pub fn add_instance(&mut self, inst: Instance) -> Result<(), String> {
        if inst.inputs.len() != inst.block.n_in() || inst.targets.len() != inst.block.n_out() {
            return Err(format!(
                "block instance has {} inputs / {} target lists, block needs {} / {}",
                inst.inputs.len(),
                inst.targets.len(),
                inst.block.n_in(),
                inst.block.n_out()
            ));
        }
        let mut seen = inst.inputs.clone();
        seen.sort_unstable();
        seen.dedup();
        if seen.len() != inst.inputs.len() {
            return Err("block instance reads the same variable twice".into());
        }
        if let Some(t) = inst.time_scale {
            if inst.inputs.contains(&t) {
                return Err("a time-scaled block must not also read the duration variable".into());
            }
        }
        self.instances.push(inst);
        self.layout = None;
        Ok(())
    }

    pub fn n_instances(&self) -> usize {
        self.instances.len()
    }

    /// Fix the sparsity structure; must be called after the last `add_*` and before solving.
    pub fn finalize(&mut self) {
        let mut jac_map: HashMap<(usize, usize), usize> = HashMap::new();
        let mut jac = Sparsity::default();
        let slot = |map: &mut HashMap<(usize, usize), usize>, sp: &mut Sparsity, r: usize, c: usize| -> usize {
            *map.entry((r, c)).or_insert_with(|| {
                sp.rows.push(r);
                sp.cols.push(c);
                sp.rows.len() - 1
            })
        };
        let linear_slots: Vec<usize> =
            self.linear.iter().map(|&(r, v, _)| slot(&mut jac_map, &mut jac, r, v)).collect();
        let mut hess_map: HashMap<(usize, usize), usize> = HashMap::new();
        let mut hess = Sparsity::default();
        let (mut row_instances, mut obj_instances) = (vec![], vec![]);
        let mut jac_slots = Vec::with_capacity(self.instances.len());
        let mut hess_slots = Vec::with_capacity(self.instances.len());
        for (k, inst) in self.instances.iter().enumerate() {
            let has_row = inst.targets.iter().flatten().any(|t| matches!(t, Target::Row(..)));
            let has_obj = inst.targets.iter().flatten().any(|t| matches!(t, Target::Objective(..)));
            if has_row {
                row_instances.push(k);
            }
            if has_obj {
                obj_instances.push(k);
            }
            let mut js = vec![];
            for tl in &inst.targets {
                for t in tl {
                    if let Target::Row(r, _) = *t {
                        for &v in &inst.inputs {
                            js.push(slot(&mut jac_map, &mut jac, r, v));
                        }
                    }
                }
            }
            if let Some(tv) = inst.time_scale {
                for tl in &inst.targets {
                    for t in tl {
                        if let Target::Row(r, _) = *t {
                            js.push(slot(&mut jac_map, &mut jac, r, tv));
                        }
                    }
                }
            }
            jac_slots.push(js);
            let mut hs = vec![];
            if !inst.block.is_linear() {
                let n = inst.inputs.len();
                for r in 0..n {
                    for c in 0..=r {
                        let (a, b) = (inst.inputs[r], inst.inputs[c]);
                        hs.push(slot(&mut hess_map, &mut hess, a.max(b), a.min(b)));
                    }
                }
            }
            if let Some(tv) = inst.time_scale {
                for &v in &inst.inputs {
                    hs.push(slot(&mut hess_map, &mut hess, v.max(tv), v.min(tv)));
                }
            }
            hess_slots.push(hs);
        }
        self.layout = Some(Layout { jac, hess, linear_slots, row_instances, obj_instances, jac_slots, hess_slots });
    }

    fn layout(&self) -> &Layout {
        self.layout.as_ref().expect("SparseNlp::finalize must be called before evaluation")
    }

    fn local_x(&self, inst: &Instance, x: &[f64]) -> Vec<f64> {
        inst.inputs.iter().map(|&i| x[i]).collect()
    }

    fn scale(inst: &Instance, x: &[f64]) -> f64 {
        inst.time_scale.map_or(1.0, |t| x[t])
    }

    fn timed<R>(&self, kind: usize, f: impl FnOnce() -> R) -> R {
        let t0 = Instant::now();
        let r = f();
        self.eval_nanos[kind].fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
        r
    }

    fn eval_values(&self, which: &[usize], x: &[f64]) -> Vec<Vec<f64>> {
        self.timed(0, || {
            which
                .par_iter()
                .map(|&k| {
                    let inst = &self.instances[k];
                    let mut out = vec![0.0; inst.block.n_out()];
                    inst.block.values(&self.local_x(inst, x), &inst.params, &mut out);
                    out
                })
                .collect()
        })
    }

    fn eval_jacobians(&self, which: &[usize], x: &[f64]) -> Vec<Vec<f64>> {
        self.timed(1, || {
            which
                .par_iter()
                .map(|&k| {
                    let inst = &self.instances[k];
                    let mut jac = vec![0.0; inst.block.n_out() * inst.block.n_in()];
                    inst.block.jacobian(&self.local_x(inst, x), &inst.params, &mut jac);
                    jac
                })
                .collect()
        })
    }

    /// Objective split into its named terms.
    pub fn objective_terms(&self, x: &[f64]) -> Vec<f64> {
        let lay = self.layout();
        let vals = self.eval_values(&lay.obj_instances, x);
        let mut terms = vec![0.0; self.term_names.len()];
        for (&k, out) in lay.obj_instances.iter().zip(&vals) {
            let inst = &self.instances[k];
            let s = Self::scale(inst, x);
            for (j, tl) in inst.targets.iter().enumerate() {
                for t in tl {
                    if let Target::Objective(term, c) = *t {
                        terms[term] += c * s * out[j];
                    }
                }
            }
        }
        terms
    }

    /// Find the first non-finite value in `v` and name it.
    fn check_finite(v: &[f64], names: &[String], what: &str) -> EvalResult {
        match v.iter().position(|x| !x.is_finite()) {
            None => Ok(()),
            Some(i) => Err(format!("{what} '{}' is not finite ({})", names.get(i).map_or("?", |s| s), v[i])),
        }
    }

    /// Names of the variables, constraint rows and their values, for diagnostics.
    pub fn constraint_values(&self, x: &[f64]) -> Vec<f64> {
        let mut g = vec![0.0; self.row_names.len()];
        let _ = Nlp::constraints(self, x, &mut g);
        g
    }
}

impl Nlp for SparseNlp {
    fn n_vars(&self) -> usize {
        self.var_names.len()
    }
    fn n_cons(&self) -> usize {
        self.row_names.len()
    }
    fn var_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&self.var_lower);
        upper.copy_from_slice(&self.var_upper);
    }
    fn con_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&self.row_lower);
        upper.copy_from_slice(&self.row_upper);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.x0);
    }

    fn objective(&self, x: &[f64]) -> Result<f64, String> {
        let f: f64 = self.objective_terms(x).iter().sum();
        if f.is_finite() {
            Ok(f)
        } else {
            Err(format!("objective is not finite ({f})"))
        }
    }

    fn gradient(&self, x: &[f64], grad: &mut [f64]) -> EvalResult {
        let lay = self.layout();
        grad.iter_mut().for_each(|g| *g = 0.0);
        let jacs = self.eval_jacobians(&lay.obj_instances, x);
        let need_vals = lay.obj_instances.iter().any(|&k| self.instances[k].time_scale.is_some());
        let vals = if need_vals { self.eval_values(&lay.obj_instances, x) } else { vec![] };
        for (n, (&k, jac)) in lay.obj_instances.iter().zip(&jacs).enumerate() {
            let inst = &self.instances[k];
            let ni = inst.inputs.len();
            let s = Self::scale(inst, x);
            for (j, tl) in inst.targets.iter().enumerate() {
                for t in tl {
                    if let Target::Objective(_, c) = *t {
                        for (i, &v) in inst.inputs.iter().enumerate() {
                            grad[v] += c * s * jac[j * ni + i];
                        }
                        if let Some(tv) = inst.time_scale {
                            grad[tv] += c * vals[n][j];
                        }
                    }
                }
            }
        }
        Self::check_finite(grad, &self.var_names, "objective gradient with respect to")
    }

    fn constraints(&self, x: &[f64], g: &mut [f64]) -> EvalResult {
        let lay = self.layout();
        g.copy_from_slice(&self.row_constant);
        for &(r, v, c) in &self.linear {
            g[r] += c * x[v];
        }
        let vals = self.eval_values(&lay.row_instances, x);
        for (&k, out) in lay.row_instances.iter().zip(&vals) {
            let inst = &self.instances[k];
            let s = Self::scale(inst, x);
            for (j, tl) in inst.targets.iter().enumerate() {
                for t in tl {
                    if let Target::Row(r, c) = *t {
                        g[r] += c * s * out[j];
                    }
                }
            }
        }
        Self::check_finite(g, &self.row_names, "constraint")
    }

    fn jacobian_sparsity(&self) -> Sparsity {
        self.layout().jac.clone()
    }

    fn jacobian_values(&self, x: &[f64], values: &mut [f64]) -> EvalResult {
        let lay = self.layout();
        values.iter_mut().for_each(|v| *v = 0.0);
        for (&(_, _, c), &s) in self.linear.iter().zip(&lay.linear_slots) {
            values[s] += c;
        }
        let jacs = self.eval_jacobians(&lay.row_instances, x);
        let need_vals = lay.row_instances.iter().any(|&k| self.instances[k].time_scale.is_some());
        let vals = if need_vals { self.eval_values(&lay.row_instances, x) } else { vec![] };
        for (n, (&k, jac)) in lay.row_instances.iter().zip(&jacs).enumerate() {
            let inst = &self.instances[k];
            let slots = &lay.jac_slots[k];
            let ni = inst.inputs.len();
            let s = Self::scale(inst, x);
            let mut p = 0;
            for (j, tl) in inst.targets.iter().enumerate() {
                for t in tl {
                    if let Target::Row(_, c) = *t {
                        for i in 0..ni {
                            values[slots[p]] += c * s * jac[j * ni + i];
                            p += 1;
                        }
                    }
                }
            }
            if inst.time_scale.is_some() {
                for (j, tl) in inst.targets.iter().enumerate() {
                    for t in tl {
                        if let Target::Row(_, c) = *t {
                            values[slots[p]] += c * vals[n][j];
                            p += 1;
                        }
                    }
                }
            }
        }
        Self::check_finite(values, &[], "Jacobian entry")
    }

    fn hessian_sparsity(&self) -> Sparsity {
        self.layout().hess.clone()
    }

    fn hessian_values(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) -> EvalResult {
        let lay = self.layout();
        values.iter_mut().for_each(|v| *v = 0.0);
        let t0 = Instant::now();
        // Each instance: output weights (without the time scale), then its local Hessian.
        let parts: Vec<Option<(Vec<f64>, Vec<f64>, Vec<f64>)>> = (0..self.instances.len())
            .into_par_iter()
            .map(|k| {
                let inst = &self.instances[k];
                let w0: Vec<f64> = inst
                    .targets
                    .iter()
                    .map(|tl| {
                        tl.iter()
                            .map(|t| match *t {
                                Target::Row(r, c) => c * lambda[r],
                                Target::Objective(_, c) => c * obj_factor,
                            })
                            .sum()
                    })
                    .collect();
                if w0.iter().all(|w| *w == 0.0) {
                    return None;
                }
                let xl = self.local_x(inst, x);
                let n = xl.len();
                let mut h = vec![];
                if !inst.block.is_linear() {
                    let s = Self::scale(inst, x);
                    let w: Vec<f64> = w0.iter().map(|v| v * s).collect();
                    h = vec![0.0; n * (n + 1) / 2];
                    inst.block.hessian(&xl, &inst.params, &w, &mut h);
                }
                let mut cross = vec![];
                if inst.time_scale.is_some() {
                    let mut jac = vec![0.0; inst.block.n_out() * n];
                    inst.block.jacobian(&xl, &inst.params, &mut jac);
                    cross = (0..n).map(|i| (0..w0.len()).map(|j| w0[j] * jac[j * n + i]).sum()).collect();
                }
                Some((w0, h, cross))
            })
            .collect();
        self.eval_nanos[2].fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
        for (k, part) in parts.into_iter().enumerate() {
            let Some((_, h, cross)) = part else { continue };
            let slots = &lay.hess_slots[k];
            for (i, v) in h.iter().chain(cross.iter()).enumerate() {
                values[slots[i]] += v;
            }
        }
        Self::check_finite(values, &[], "Hessian entry")
    }

    fn variable_stages(&self) -> Option<Vec<Option<usize>>> {
        self.var_stage.clone()
    }

    fn variable_name(&self, index: usize) -> Option<String> {
        self.var_names.get(index).cloned()
    }
    fn constraint_name(&self, index: usize) -> Option<String> {
        self.row_names.get(index).cloned()
    }
}

/// Largest relative differences between every block instance's derivatives and the same
/// derivatives with dual numbers ([`Block::jacobian_dual`], [`Block::hessian_dual`]), at `x` with
/// output weights that vary from output to output. Blocks of many inputs are differentiated on a
/// tape (`cadence_ad::tape`); this checks the tape on the problem's own blocks. (Jacobian,
/// Hessian.)
pub fn tape_vs_dual_errors(nlp: &SparseNlp, x: &[f64]) -> (f64, f64) {
    let rel = |a: f64, b: f64| (a - b).abs() / (1.0 + a.abs().max(b.abs()));
    let (mut ej, mut eh) = (0.0f64, 0.0f64);
    for inst in &nlp.instances {
        let b = &inst.block;
        let xl = nlp.local_x(inst, x);
        let (n, m) = (b.n_in(), b.n_out());
        let (mut j1, mut j2) = (vec![0.0; n * m], vec![0.0; n * m]);
        b.jacobian(&xl, &inst.params, &mut j1);
        b.jacobian_dual(&xl, &inst.params, &mut j2);
        ej = j1.iter().zip(&j2).fold(ej, |e, (a, c)| e.max(rel(*a, *c)));
        if !b.is_linear() {
            let w: Vec<f64> = (0..m).map(|i| 0.9 - 0.3 * ((i % 7) as f64)).collect();
            let (mut h1, mut h2) = (vec![0.0; n * (n + 1) / 2], vec![0.0; n * (n + 1) / 2]);
            b.hessian(&xl, &inst.params, &w, &mut h1);
            b.hessian_dual(&xl, &inst.params, &w, &mut h2);
            eh = h1.iter().zip(&h2).fold(eh, |e, (a, c)| e.max(rel(*a, *c)));
        }
    }
    (ej, eh)
}

/// Largest relative differences of the Jacobian and Hessian against central finite differences
/// of the constraints and of the Lagrangian gradient, at `x` with multipliers `lambda`.
/// For tests: it is how every block type's derivatives are checked.
pub fn derivative_errors(nlp: &SparseNlp, x: &[f64], obj_factor: f64, lambda: &[f64]) -> (f64, f64) {
    derivative_errors_with(nlp, x, obj_factor, lambda, 0.0)
}

/// [`derivative_errors`] with Richardson-extrapolated central differences of step `richardson`
/// (relative; 0 for the plain difference of step 1e-6): for stiff blocks (contact), whose third
/// derivatives make the plain difference's truncation error larger than the tolerance.
pub fn derivative_errors_with(nlp: &SparseNlp, x: &[f64], obj_factor: f64, lambda: &[f64], richardson: f64) -> (f64, f64) {
    let n = nlp.n_vars();
    let m = nlp.n_cons();
    let jsp = nlp.jacobian_sparsity();
    let mut jv = vec![0.0; jsp.nnz()];
    nlp.jacobian_values(x, &mut jv).unwrap();
    let mut jdense = vec![0.0; n * m];
    for (k, (&r, &c)) in jsp.rows.iter().zip(&jsp.cols).enumerate() {
        jdense[r * n + c] += jv[k];
    }
    let hsp = nlp.hessian_sparsity();
    let mut hv = vec![0.0; hsp.nnz()];
    nlp.hessian_values(x, obj_factor, lambda, &mut hv).unwrap();
    let mut hdense = vec![0.0; n * n];
    for (k, (&r, &c)) in hsp.rows.iter().zip(&hsp.cols).enumerate() {
        hdense[r * n + c] += hv[k];
        if r != c {
            hdense[c * n + r] += hv[k];
        }
    }
    let lag_grad = |x: &[f64]| -> Vec<f64> {
        let mut g = vec![0.0; n];
        nlp.gradient(x, &mut g).unwrap();
        g.iter_mut().for_each(|v| *v *= obj_factor);
        let mut jv = vec![0.0; jsp.nnz()];
        nlp.jacobian_values(x, &mut jv).unwrap();
        for (k, (&r, &c)) in jsp.rows.iter().zip(&jsp.cols).enumerate() {
            g[c] += lambda[r] * jv[k];
        }
        g
    };
    let (mut ej, mut eh) = (0.0f64, 0.0f64);
    let rel = |a: f64, b: f64| (a - b).abs() / (1.0 + a.abs().max(b.abs()));
    let step = |c: usize, h: f64| -> (Vec<f64>, Vec<f64>) {
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[c] += h;
        xm[c] -= h;
        let (mut gp, mut gm) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraints(&xp, &mut gp).unwrap();
        nlp.constraints(&xm, &mut gm).unwrap();
        let (lp, lm) = (lag_grad(&xp), lag_grad(&xm));
        ((0..m).map(|r| (gp[r] - gm[r]) / (2.0 * h)).collect(), (0..n).map(|r| (lp[r] - lm[r]) / (2.0 * h)).collect())
    };
    for c in 0..n {
        let h = richardson.max(1e-6) * (1.0 + x[c].abs());
        let (mut dj, mut dh) = step(c, h);
        if richardson > 0.0 {
            // Richardson: (4 D(h/2) - D(h)) / 3 cancels the h^2 term of the central difference.
            let (dj2, dh2) = step(c, h / 2.0);
            dj.iter_mut().zip(&dj2).for_each(|(a, b)| *a = (4.0 * b - *a) / 3.0);
            dh.iter_mut().zip(&dh2).for_each(|(a, b)| *a = (4.0 * b - *a) / 3.0);
        }
        for r in 0..m {
            ej = ej.max(rel(dj[r], jdense[r * n + c]));
        }
        for r in 0..n {
            eh = eh.max(rel(dh[r], hdense[r * n + c]));
        }
    }
    (ej, eh)
}
