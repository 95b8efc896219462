//! Small test problems with hand-written exact derivatives.
#![allow(dead_code)]

use cadence_nlp::{EvalResult, Nlp, Sparsity};

const INF: f64 = f64::INFINITY;

/// Hock–Schittkowski problem 71 (IPOPT's tutorial problem). With `duplicates`, some Jacobian
/// and Hessian entries are split into two triplets that sum to the value.
#[derive(Default)]
pub struct Hs071 {
    pub duplicates: bool,
    pub start: Option<Start>,
}

/// A warm start: initial point and multipliers.
pub struct Start {
    pub x: Vec<f64>,
    pub lambda: Vec<f64>,
    pub z_lower: Vec<f64>,
    pub z_upper: Vec<f64>,
}

pub const HS071_F: f64 = 17.014017145179164;
pub const HS071_X: [f64; 4] = [1.0, 4.742999643, 3.821149979, 1.379408293];

impl Nlp for Hs071 {
    fn n_vars(&self) -> usize {
        4
    }
    fn n_cons(&self) -> usize {
        2
    }
    fn var_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(1.0);
        upper.fill(5.0);
    }
    fn con_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&[25.0, 40.0]);
        upper.copy_from_slice(&[INF, 40.0]);
    }
    fn initial_point(&self, x: &mut [f64]) {
        match &self.start {
            Some(s) => x.copy_from_slice(&s.x),
            None => x.copy_from_slice(&[1.0, 5.0, 5.0, 1.0]),
        }
    }
    fn initial_multipliers(&self, lambda: &mut [f64], z_lower: &mut [f64], z_upper: &mut [f64]) -> bool {
        match &self.start {
            Some(s) => {
                lambda.copy_from_slice(&s.lambda);
                z_lower.copy_from_slice(&s.z_lower);
                z_upper.copy_from_slice(&s.z_upper);
                true
            }
            None => false,
        }
    }
    fn objective(&self, x: &[f64]) -> Result<f64, String> {
        Ok(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> EvalResult {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
        Ok(())
    }
    fn constraints(&self, x: &[f64], g: &mut [f64]) -> EvalResult {
        g[0] = x[0] * x[1] * x[2] * x[3];
        g[1] = x.iter().map(|v| v * v).sum();
        Ok(())
    }
    fn jacobian_sparsity(&self) -> Sparsity {
        let mut s = Sparsity::default();
        for r in 0..2 {
            for c in 0..4 {
                s.rows.push(r);
                s.cols.push(c);
            }
        }
        if self.duplicates {
            // A second half of d g1 / d x0.
            s.rows.push(1);
            s.cols.push(0);
        }
        s
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) -> EvalResult {
        v[..8].copy_from_slice(&[
            x[1] * x[2] * x[3],
            x[0] * x[2] * x[3],
            x[0] * x[1] * x[3],
            x[0] * x[1] * x[2],
            2.0 * x[0],
            2.0 * x[1],
            2.0 * x[2],
            2.0 * x[3],
        ]);
        if self.duplicates {
            v[4] = x[0];
            v[8] = x[0];
        }
        Ok(())
    }
    fn hessian_sparsity(&self) -> Sparsity {
        let mut s = Sparsity::default();
        for r in 0..4 {
            for c in 0..=r {
                s.rows.push(r);
                s.cols.push(c);
            }
        }
        if self.duplicates {
            s.rows.push(3);
            s.cols.push(3);
        }
        s
    }
    fn hessian_values(&self, x: &[f64], sigma: f64, l: &[f64], v: &mut [f64]) -> EvalResult {
        v[0] = sigma * 2.0 * x[3] + l[1] * 2.0; // (0,0)
        v[1] = sigma * x[3] + l[0] * x[2] * x[3]; // (1,0)
        v[2] = l[1] * 2.0; // (1,1)
        v[3] = sigma * x[3] + l[0] * x[1] * x[3]; // (2,0)
        v[4] = l[0] * x[0] * x[3]; // (2,1)
        v[5] = l[1] * 2.0; // (2,2)
        v[6] = sigma * (2.0 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2]; // (3,0)
        v[7] = sigma * x[0] + l[0] * x[0] * x[2]; // (3,1)
        v[8] = sigma * x[0] + l[0] * x[0] * x[1]; // (3,2)
        v[9] = l[1] * 2.0; // (3,3)
        if self.duplicates {
            v[9] = l[1];
            v[10] = l[1];
        }
        Ok(())
    }
}

/// Unconstrained Rosenbrock from (-1.2, 1); optionally sleeping in each objective call.
#[derive(Default)]
pub struct Rosenbrock {
    pub sleep_ms: u64,
}

impl Nlp for Rosenbrock {
    fn n_vars(&self) -> usize {
        2
    }
    fn n_cons(&self) -> usize {
        0
    }
    fn var_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(-INF);
        upper.fill(INF);
    }
    fn con_bounds(&self, _: &mut [f64], _: &mut [f64]) {}
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&[-1.2, 1.0]);
    }
    fn objective(&self, x: &[f64]) -> Result<f64, String> {
        if self.sleep_ms > 0 {
            std::thread::sleep(std::time::Duration::from_millis(self.sleep_ms));
        }
        Ok((1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2))
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> EvalResult {
        g[0] = -2.0 * (1.0 - x[0]) - 400.0 * x[0] * (x[1] - x[0] * x[0]);
        g[1] = 200.0 * (x[1] - x[0] * x[0]);
        Ok(())
    }
    fn constraints(&self, _: &[f64], _: &mut [f64]) -> EvalResult {
        Ok(())
    }
    fn jacobian_sparsity(&self) -> Sparsity {
        Sparsity::default()
    }
    fn jacobian_values(&self, _: &[f64], _: &mut [f64]) -> EvalResult {
        Ok(())
    }
    fn hessian_sparsity(&self) -> Sparsity {
        Sparsity { rows: vec![0, 1, 1], cols: vec![0, 0, 1] }
    }
    fn hessian_values(&self, x: &[f64], sigma: f64, _: &[f64], v: &mut [f64]) -> EvalResult {
        v[0] = sigma * (2.0 - 400.0 * (x[1] - 3.0 * x[0] * x[0]));
        v[1] = sigma * (-400.0 * x[0]);
        v[2] = sigma * 200.0;
        Ok(())
    }
}

/// min x0 + x1  s.t.  x0² + x1² = 1  and  x0 + x1 = 3: no feasible point; the least
/// infeasible points lie on the diagonal. (With the inequality form `<= 1`, `>= 3`, ripopt 0.8
/// cycles through restoration until the iteration limit instead of stopping.)
pub struct Infeasible;

impl Nlp for Infeasible {
    fn n_vars(&self) -> usize {
        2
    }
    fn n_cons(&self) -> usize {
        2
    }
    fn var_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(-10.0);
        upper.fill(10.0);
    }
    fn con_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&[1.0, 3.0]);
        upper.copy_from_slice(&[1.0, 3.0]);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&[0.5, -0.5]);
    }
    fn objective(&self, x: &[f64]) -> Result<f64, String> {
        Ok(x[0] + x[1])
    }
    fn gradient(&self, _: &[f64], g: &mut [f64]) -> EvalResult {
        g.fill(1.0);
        Ok(())
    }
    fn constraints(&self, x: &[f64], g: &mut [f64]) -> EvalResult {
        g[0] = x[0] * x[0] + x[1] * x[1];
        g[1] = x[0] + x[1];
        Ok(())
    }
    fn jacobian_sparsity(&self) -> Sparsity {
        Sparsity { rows: vec![0, 0, 1, 1], cols: vec![0, 1, 0, 1] }
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) -> EvalResult {
        v.copy_from_slice(&[2.0 * x[0], 2.0 * x[1], 1.0, 1.0]);
        Ok(())
    }
    fn hessian_sparsity(&self) -> Sparsity {
        Sparsity { rows: vec![0, 1], cols: vec![0, 1] }
    }
    fn hessian_values(&self, _: &[f64], _: f64, l: &[f64], v: &mut [f64]) -> EvalResult {
        v.fill(2.0 * l[0]);
        Ok(())
    }
}

/// How [`LogBarrier`] misbehaves.
#[derive(Clone, Copy, PartialEq)]
pub enum Fault {
    /// Err only outside the domain x > 0 (the full Newton step from x = 5 lands at -15).
    OutsideDomain,
    /// Err everywhere.
    Always,
    /// Panic in the gradient.
    Panic,
}

/// min x - ln(x), unbounded variable, optimum x = 1, f = 1.
pub struct LogBarrier(pub Fault);

impl Nlp for LogBarrier {
    fn n_vars(&self) -> usize {
        1
    }
    fn n_cons(&self) -> usize {
        0
    }
    fn var_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(-INF);
        upper.fill(INF);
    }
    fn con_bounds(&self, _: &mut [f64], _: &mut [f64]) {}
    fn initial_point(&self, x: &mut [f64]) {
        x[0] = 5.0;
    }
    fn objective(&self, x: &[f64]) -> Result<f64, String> {
        if self.0 == Fault::Always {
            return Err("the model exploded".into());
        }
        if x[0] <= 0.0 {
            return Err(format!("ln of non-positive x = {}", x[0]));
        }
        Ok(x[0] - x[0].ln())
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> EvalResult {
        if self.0 == Fault::Panic {
            panic!("bug in gradient");
        }
        g[0] = 1.0 - 1.0 / x[0];
        Ok(())
    }
    fn constraints(&self, _: &[f64], _: &mut [f64]) -> EvalResult {
        Ok(())
    }
    fn jacobian_sparsity(&self) -> Sparsity {
        Sparsity::default()
    }
    fn jacobian_values(&self, _: &[f64], _: &mut [f64]) -> EvalResult {
        Ok(())
    }
    fn hessian_sparsity(&self) -> Sparsity {
        Sparsity { rows: vec![0], cols: vec![0] }
    }
    fn hessian_values(&self, x: &[f64], sigma: f64, _: &[f64], v: &mut [f64]) -> EvalResult {
        v[0] = sigma / (x[0] * x[0]);
        Ok(())
    }
}

/// HS071 with a broken Jacobian structure (an index past the last variable).
pub struct BadSparsity;

impl Nlp for BadSparsity {
    fn n_vars(&self) -> usize {
        Hs071::default().n_vars()
    }
    fn n_cons(&self) -> usize {
        2
    }
    fn var_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        Hs071::default().var_bounds(l, u)
    }
    fn con_bounds(&self, l: &mut [f64], u: &mut [f64]) {
        Hs071::default().con_bounds(l, u)
    }
    fn initial_point(&self, x: &mut [f64]) {
        Hs071::default().initial_point(x)
    }
    fn objective(&self, x: &[f64]) -> Result<f64, String> {
        Hs071::default().objective(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> EvalResult {
        Hs071::default().gradient(x, g)
    }
    fn constraints(&self, x: &[f64], g: &mut [f64]) -> EvalResult {
        Hs071::default().constraints(x, g)
    }
    fn jacobian_sparsity(&self) -> Sparsity {
        Sparsity { rows: vec![0, 1], cols: vec![0, 7] }
    }
    fn jacobian_values(&self, _: &[f64], v: &mut [f64]) -> EvalResult {
        v.fill(1.0);
        Ok(())
    }
    fn hessian_sparsity(&self) -> Sparsity {
        Sparsity { rows: vec![0], cols: vec![1] }
    }
    fn hessian_values(&self, _: &[f64], _: f64, _: &[f64], v: &mut [f64]) -> EvalResult {
        v.fill(0.0);
        Ok(())
    }
    fn variable_name(&self, i: usize) -> Option<String> {
        Some(format!("q{i}"))
    }
}
