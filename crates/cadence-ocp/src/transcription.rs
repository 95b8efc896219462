//! Direct collocation: from a continuous [`Problem`] and a mesh to a [`SparseNlp`].
//!
//! Schemes (h = T / (N - 1), r = state rate):
//! - backward Euler: `x[k+1] - x[k] - h r[k+1] = 0`, integrals `sum h f[k+1]`;
//! - trapezoidal: `x[k+1] - x[k] - h/2 (r[k] + r[k+1]) = 0`, trapezoidal integrals;
//! - Hermite-Simpson (separated form, with midpoint variables):
//!   `x[k+1] - x[k] - h/6 (r[k] + 4 r[m] + r[k+1]) = 0` and
//!   `x[m] - (x[k] + x[k+1])/2 - h/8 (r[k] - r[k+1]) = 0`, Simpson integrals.

use crate::assembly::{Instance, SparseNlp, Target};
use crate::problem::{CostKind, Duration, Endpoint, Points, Problem, Term, VarRef};
use crate::trajectory::Trajectory;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    BackwardEuler,
    Trapezoidal,
    HermiteSimpson,
}

impl Scheme {
    pub fn name(&self) -> &'static str {
        match self {
            Scheme::BackwardEuler => "backward-euler",
            Scheme::Trapezoidal => "trapezoidal",
            Scheme::HermiteSimpson => "hermite-simpson",
        }
    }

    /// Quadrature weights of the scheme's integrals at each of `n_points` collocation points
    /// (Hermite-Simpson: mesh points and midpoints alternating), as multiples of the mesh
    /// interval h: right rectangles, trapezoids, or Simpson's rule over each interval.
    pub fn quadrature_weights(&self, n_points: usize) -> Vec<f64> {
        (0..n_points)
            .map(|p| match self {
                Scheme::BackwardEuler => f64::from(u8::from(p > 0)),
                Scheme::Trapezoidal => {
                    if p == 0 || p == n_points - 1 {
                        0.5
                    } else {
                        1.0
                    }
                }
                Scheme::HermiteSimpson => {
                    if p % 2 == 1 {
                        4.0 / 6.0
                    } else if p == 0 || p == n_points - 1 {
                        1.0 / 6.0
                    } else {
                        2.0 / 6.0
                    }
                }
            })
            .collect()
    }

    /// Time average of values at the collocation points of a uniform mesh with the scheme's
    /// quadrature (so that a constrained average reads back as the value it was held to).
    pub fn time_average(&self, values: &[f64]) -> f64 {
        if values.len() < 2 {
            return values.first().copied().unwrap_or(0.0);
        }
        let w = self.quadrature_weights(values.len());
        let (mut s, mut ws) = (0.0, 0.0);
        for (x, w) in values.iter().zip(&w) {
            s += w * x;
            ws += w;
        }
        s / ws
    }
}

/// The NLP together with the map from its variables back to trajectories.
pub struct Transcription {
    pub nlp: SparseNlp,
    pub scheme: Scheme,
    pub n_mesh: usize,
    /// Normalised time (0..1) of each collocation point.
    pub tau: Vec<f64>,
    pub state_vars: Vec<Vec<usize>>,
    pub control_vars: Vec<Vec<usize>>,
    pub param_vars: Vec<usize>,
    /// Per mesh point (empty at the first).
    pub slack_vars: Vec<Vec<usize>>,
    pub duration_var: Option<usize>,
    pub fixed_duration: f64,
    pub state_names: Vec<String>,
    pub control_names: Vec<String>,
    pub parameter_names: Vec<String>,
}

impl Transcription {
    pub fn n_points(&self) -> usize {
        self.tau.len()
    }

    pub fn is_mesh_point(&self, p: usize) -> bool {
        self.scheme != Scheme::HermiteSimpson || p % 2 == 0
    }

    pub fn duration(&self, x: &[f64]) -> f64 {
        self.duration_var.map_or(self.fixed_duration, |v| x[v])
    }

    /// The trajectory held in an NLP vector.
    pub fn trajectory(&self, x: &[f64]) -> Trajectory {
        let t = self.duration(x);
        Trajectory {
            time: self.tau.iter().map(|s| s * t).collect(),
            states: self.state_vars.iter().map(|v| v.iter().map(|&i| x[i]).collect()).collect(),
            controls: self.control_vars.iter().map(|v| v.iter().map(|&i| x[i]).collect()).collect(),
            parameters: self.param_vars.iter().map(|&i| x[i]).collect(),
            state_names: self.state_names.clone(),
            control_names: self.control_names.clone(),
            parameter_names: self.parameter_names.clone(),
        }
    }
}

/// Build the NLP. `guess` provides the starting point (interpolated in time).
pub fn transcribe(problem: &Problem, scheme: Scheme, n_mesh: usize, guess: &Trajectory) -> Result<Transcription, String> {
    problem.validate()?;
    if n_mesh < 2 {
        return Err(format!("the mesh needs at least 2 points, got {n_mesh}"));
    }
    if guess.state_names.len() != problem.states.len() || guess.control_names.len() != problem.controls.len() {
        return Err(format!(
            "initial guess has {} states / {} controls, the problem has {} / {}",
            guess.state_names.len(),
            guess.control_names.len(),
            problem.states.len(),
            problem.controls.len()
        ));
    }
    let n_points = if scheme == Scheme::HermiteSimpson { 2 * n_mesh - 1 } else { n_mesh };
    let tau: Vec<f64> = (0..n_points).map(|p| p as f64 / (n_points - 1) as f64).collect();
    let mesh_of = |p: usize| if scheme == Scheme::HermiteSimpson { p / 2 } else { p };
    let point_of_mesh = |k: usize| if scheme == Scheme::HermiteSimpson { 2 * k } else { k };
    let is_mesh = |p: usize| scheme != Scheme::HermiteSimpson || p % 2 == 0;

    let mut nlp = SparseNlp::new();
    let (fixed_duration, duration_var, t_guess) = match problem.duration {
        Duration::Fixed(t) => {
            if !(t > 0.0) {
                return Err(format!("duration must be positive, got {t}"));
            }
            (t, None, t)
        }
        Duration::Free { lower, upper, guess } => {
            if !(lower > 0.0 && lower <= guess && guess <= upper) {
                return Err(format!("free duration needs 0 < lower <= guess <= upper, got {lower}, {guess}, {upper}"));
            }
            (guess, Some(nlp.add_var("duration".into(), lower, upper, guess)), guess)
        }
    };
    let guess_params = if guess.parameters.len() == problem.parameters.len() {
        guess.parameters.clone()
    } else {
        problem.parameters.iter().map(|p| mid(p.lower, p.upper)).collect()
    };
    let param_vars: Vec<usize> = problem
        .parameters
        .iter()
        .zip(&guess_params)
        .map(|(p, &g)| nlp.add_var(p.name.clone(), p.lower, p.upper, clamp(g, p.lower, p.upper)))
        .collect();
    let mut state_vars = vec![];
    let mut control_vars = vec![];
    for p in 0..n_points {
        let t = tau[p] * t_guess;
        let (gs, gc) = guess.interpolate(t);
        let mut sv = vec![];
        for (i, s) in problem.states.iter().enumerate() {
            let (lo, hi) = point_bounds(s, p, n_points);
            sv.push(nlp.add_var(format!("{}@{p}", s.name), lo, hi, clamp(gs[i], lo, hi)));
        }
        let mut cv = vec![];
        for (i, c) in problem.controls.iter().enumerate() {
            let (lo, hi) = point_bounds(c, p, n_points);
            cv.push(nlp.add_var(format!("{}@{p}", c.name), lo, hi, clamp(gc[i], lo, hi)));
        }
        state_vars.push(sv);
        control_vars.push(cv);
    }
    let mut slack_vars = vec![vec![]];
    for k in 1..n_mesh {
        slack_vars.push(
            problem.slacks.iter().map(|s| nlp.add_var(format!("{}@mesh{k}", s.name), s.lower, s.upper, 0.0)).collect(),
        );
    }
    // Resolve a term's inputs at point p.
    let inputs_at = |term: &Term, p: usize| -> Result<Vec<usize>, String> {
        term.inputs
            .iter()
            .map(|r| match *r {
                VarRef::State(i) => Ok(state_vars[p][i]),
                VarRef::Control(i) => Ok(control_vars[p][i]),
                VarRef::Parameter(i) => Ok(param_vars[i]),
                VarRef::Slack(i) => {
                    if !is_mesh(p) || mesh_of(p) == 0 {
                        Err(format!("term '{}' reads a mesh slack at a point that has none", term.name))
                    } else {
                        Ok(slack_vars[mesh_of(p)][i])
                    }
                }
            })
            .collect()
    };
    let params_at = |term: &Term, p: usize| -> Vec<f64> {
        let t = tau[p] * fixed_duration;
        let mut v = vec![t];
        if let Some(f) = &term.params {
            v.extend(f(t));
        }
        v
    };
    // h = T / (N-1): with a free duration the coefficient is multiplied by the duration variable.
    let hstep = if duration_var.is_some() { 1.0 / (n_mesh - 1) as f64 } else { fixed_duration / (n_mesh - 1) as f64 };

    // Defect rows: for HS two per interval and state (Simpson, interpolation), else one.
    let ns = problem.states.len();
    let mut defect_rows = vec![]; // [interval][state] -> (main row, Some(interp row))
    for k in 0..n_mesh - 1 {
        let (a, b) = (point_of_mesh(k), point_of_mesh(k + 1));
        let mut rows = vec![];
        for s in 0..ns {
            let sc = problem.defect_scale[s];
            let name = &problem.states[s].name;
            let r = nlp.add_row(format!("defect {name} interval {k}"), 0.0, 0.0, 0.0);
            nlp.add_linear(r, state_vars[b][s], sc);
            nlp.add_linear(r, state_vars[a][s], -sc);
            let ri = if scheme == Scheme::HermiteSimpson {
                let m = a + 1;
                let ri = nlp.add_row(format!("interpolation {name} interval {k}"), 0.0, 0.0, 0.0);
                nlp.add_linear(ri, state_vars[m][s], sc);
                nlp.add_linear(ri, state_vars[a][s], -0.5 * sc);
                nlp.add_linear(ri, state_vars[b][s], -0.5 * sc);
                Some(ri)
            } else {
                None
            };
            rows.push((r, ri));
        }
        defect_rows.push(rows);
    }
    // Rate contributions of point p to defect rows: (interval, is_interp_row, coefficient / h).
    let rate_targets = |p: usize| -> Vec<(usize, bool, f64)> {
        let mut out = vec![];
        match scheme {
            Scheme::BackwardEuler => {
                if p >= 1 {
                    out.push((p - 1, false, -1.0));
                }
            }
            Scheme::Trapezoidal => {
                if p >= 1 {
                    out.push((p - 1, false, -0.5));
                }
                if p + 1 < n_points {
                    out.push((p, false, -0.5));
                }
            }
            Scheme::HermiteSimpson => {
                if p % 2 == 1 {
                    out.push((p / 2, false, -4.0 / 6.0));
                } else {
                    let k = p / 2;
                    if k >= 1 {
                        out.push((k - 1, false, -1.0 / 6.0));
                        out.push((k - 1, true, 1.0 / 8.0));
                    }
                    if k + 1 < n_mesh {
                        out.push((k, false, -1.0 / 6.0));
                        out.push((k, true, -1.0 / 8.0));
                    }
                }
            }
        }
        out
    };
    for d in &problem.dynamics {
        for p in 0..n_points {
            let rt = rate_targets(p);
            if rt.is_empty() {
                continue;
            }
            let targets = d
                .states
                .iter()
                .map(|&s| {
                    rt.iter()
                        .map(|&(k, interp, c)| {
                            let (r, ri) = defect_rows[k][s];
                            Target::Row(if interp { ri.unwrap() } else { r }, c * hstep * problem.defect_scale[s])
                        })
                        .collect()
                })
                .collect();
            nlp.add_instance(Instance {
                block: d.term.block.clone(),
                inputs: inputs_at(&d.term, p)?,
                params: params_at(&d.term, p),
                targets,
                time_scale: duration_var,
            })?;
        }
    }
    for c in &problem.corrections {
        for k in 1..n_mesh {
            let p = point_of_mesh(k);
            let targets =
                c.states.iter().map(|&s| vec![Target::Row(defect_rows[k - 1][s].0, -problem.defect_scale[s])]).collect();
            nlp.add_instance(Instance {
                block: c.term.block.clone(),
                inputs: inputs_at(&c.term, p)?,
                params: params_at(&c.term, p),
                targets,
                time_scale: None,
            })?;
        }
    }
    if scheme == Scheme::HermiteSimpson {
        for &c in &problem.midpoint_interpolated_controls {
            if c >= problem.controls.len() {
                return Err(format!("midpoint-interpolated control index {c} does not exist"));
            }
            for k in 0..n_mesh - 1 {
                let (a, m, b) = (2 * k, 2 * k + 1, 2 * k + 2);
                let r = nlp.add_row(format!("midpoint {} interval {k}", problem.controls[c].name), 0.0, 0.0, 0.0);
                nlp.add_linear(r, control_vars[m][c], 1.0);
                nlp.add_linear(r, control_vars[a][c], -0.5);
                nlp.add_linear(r, control_vars[b][c], -0.5);
            }
        }
    }
    for pc in &problem.path {
        for p in 0..n_points {
            let on = match pc.points {
                Points::All => true,
                Points::Mesh => is_mesh(p),
                Points::MeshExceptLast => is_mesh(p) && p != n_points - 1,
                Points::Midpoints => !is_mesh(p),
                Points::First => p == 0,
                Points::Last => p == n_points - 1,
            };
            if !on {
                continue;
            }
            let rows: Vec<usize> = (0..pc.lower.len())
                .map(|j| {
                    nlp.add_row(
                        format!("{} row {j} at t={:.4}", pc.name, tau[p] * fixed_duration),
                        pc.lower[j] * pc.scale,
                        pc.upper[j] * pc.scale,
                        0.0,
                    )
                })
                .collect();
            for part in &pc.parts {
                let targets = part.rows.iter().map(|&j| vec![Target::Row(rows[j], pc.scale * part.coef)]).collect();
                nlp.add_instance(Instance {
                    block: part.term.block.clone(),
                    inputs: inputs_at(&part.term, p)?,
                    params: params_at(&part.term, p),
                    targets,
                    time_scale: None,
                })?;
            }
        }
    }
    let quad = scheme.quadrature_weights(n_points);
    for cost in &problem.costs {
        let term = nlp.add_term(cost.term.name.clone());
        for p in 0..n_points {
            let (coef, scaled) = match cost.kind {
                CostKind::Integral => (quad[p] * hstep, duration_var),
                CostKind::Mean => (quad[p] / (n_mesh - 1) as f64, None),
                CostKind::MeshMean => (if is_mesh(p) { 1.0 / n_mesh as f64 } else { 0.0 }, None),
                CostKind::MeshTrapezoid => {
                    let w = if !is_mesh(p) { 0.0 } else if p == 0 || p == n_points - 1 { 0.5 } else { 1.0 };
                    (w * hstep, duration_var)
                }
            };
            if coef == 0.0 {
                continue;
            }
            let targets = vec![vec![Target::Objective(term, coef * cost.weight)]; cost.term.block.n_out()];
            nlp.add_instance(Instance {
                block: cost.term.block.clone(),
                inputs: inputs_at(&cost.term, p)?,
                params: params_at(&cost.term, p),
                targets,
                time_scale: scaled,
            })?;
        }
    }
    for avg in &problem.averages {
        if avg.term.block.n_out() != 1 {
            return Err(format!("average constraint '{}' needs a block with one output", avg.term.name));
        }
        let r = nlp.add_row(format!("average {}", avg.term.name), avg.lower, avg.upper, 0.0);
        for p in 0..n_points {
            let coef = quad[p] / (n_mesh - 1) as f64;
            if coef == 0.0 {
                continue;
            }
            nlp.add_instance(Instance {
                block: avg.term.block.clone(),
                inputs: inputs_at(&avg.term, p)?,
                params: params_at(&avg.term, p),
                targets: vec![vec![Target::Row(r, coef)]],
                time_scale: None,
            })?;
        }
    }
    for e in &problem.endpoints {
        let r = nlp.add_row(e.name.clone(), e.lower, e.upper, 0.0);
        for &(end, var, coef) in &e.terms {
            let p = if end == Endpoint::First { 0 } else { n_points - 1 };
            let v = match var {
                VarRef::State(i) => state_vars[p][i],
                VarRef::Control(i) => control_vars[p][i],
                VarRef::Parameter(i) => param_vars[i],
                VarRef::Slack(_) => return Err(format!("endpoint constraint '{}' cannot use a mesh slack", e.name)),
            };
            nlp.add_linear(r, v, coef);
        }
    }
    nlp.finalize();
    // Each variable's collocation point, for linear solvers that order the KKT matrix by stage;
    // parameters and a free duration stay global.
    let mut var_stage = vec![None; nlp.var_names.len()];
    for (p, vars) in state_vars.iter().enumerate().chain(control_vars.iter().enumerate()) {
        for &v in vars {
            var_stage[v] = Some(p);
        }
    }
    let points_per_mesh = if scheme == Scheme::HermiteSimpson { 2 } else { 1 };
    for (m, vars) in slack_vars.iter().enumerate() {
        for &v in vars {
            var_stage[v] = Some((m * points_per_mesh).min(n_points - 1));
        }
    }
    nlp.var_stage = Some(var_stage);
    Ok(Transcription {
        nlp,
        scheme,
        n_mesh,
        tau,
        state_vars,
        control_vars,
        param_vars,
        slack_vars,
        duration_var,
        fixed_duration,
        state_names: problem.states.iter().map(|s| s.name.clone()).collect(),
        control_names: problem.controls.iter().map(|s| s.name.clone()).collect(),
        parameter_names: problem.parameters.iter().map(|s| s.name.clone()).collect(),
    })
}

fn point_bounds(v: &crate::problem::VarSpec, p: usize, n_points: usize) -> (f64, f64) {
    let (mut lo, mut hi) = (v.lower, v.upper);
    let tighten = |b: Option<[f64; 2]>, lo: &mut f64, hi: &mut f64| {
        if let Some([a, c]) = b {
            *lo = lo.max(a);
            *hi = hi.min(c);
        }
    };
    if p == 0 {
        tighten(v.initial, &mut lo, &mut hi);
    }
    if p == n_points - 1 {
        tighten(v.final_, &mut lo, &mut hi);
    }
    (lo, hi)
}

fn clamp(v: f64, lo: f64, hi: f64) -> f64 {
    if v.is_nan() {
        return mid(lo, hi);
    }
    v.max(lo).min(hi)
}

fn mid(lo: f64, hi: f64) -> f64 {
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) => 0.5 * (lo + hi),
        (true, false) => lo.max(0.0),
        (false, true) => hi.min(0.0),
        _ => 0.0,
    }
}
