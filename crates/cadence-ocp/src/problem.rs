//! The optimal control problem in continuous time: what to solve, independent of the mesh.
//!
//! Variables are states (with a rate each), controls (free at every collocation point: muscle
//! excitations, and in implicit formulations accelerations and constraint multipliers), static
//! parameters, and mesh slacks (variables that only correct the defects of constrained systems).
//! Everything else is a block term: a block evaluated at each collocation point with inputs
//! taken from that point's variables.

use crate::block::Block;
use std::sync::Arc;

/// A named variable with bounds; `initial` / `final_` tighten the bounds at the first / last
/// mesh point.
#[derive(Clone, Debug, PartialEq)]
pub struct VarSpec {
    pub name: String,
    pub lower: f64,
    pub upper: f64,
    pub initial: Option<[f64; 2]>,
    pub final_: Option<[f64; 2]>,
}

impl VarSpec {
    pub fn new(name: impl Into<String>, lower: f64, upper: f64) -> Self {
        VarSpec { name: name.into(), lower, upper, initial: None, final_: None }
    }
    pub fn initial(mut self, lo: f64, hi: f64) -> Self {
        self.initial = Some([lo, hi]);
        self
    }
    pub fn final_(mut self, lo: f64, hi: f64) -> Self {
        self.final_ = Some([lo, hi]);
        self
    }
}

/// A variable as a block input, relative to the collocation point being evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VarRef {
    State(usize),
    Control(usize),
    Parameter(usize),
    /// Mesh slack (exists at mesh points 1..N-1 only).
    Slack(usize),
}

/// Constant data passed to a block after the point's time: `params(t)`.
pub type ParamFn = Arc<dyn Fn(f64) -> Vec<f64> + Send + Sync>;

/// A block evaluated at collocation points with inputs from that point.
#[derive(Clone)]
pub struct Term {
    pub name: String,
    pub block: Arc<dyn Block>,
    pub inputs: Vec<VarRef>,
    /// Extra block parameters as a function of time; the block always gets `[t, params(t)...]`.
    pub params: Option<ParamFn>,
}

impl Term {
    pub fn new(name: impl Into<String>, block: Arc<dyn Block>, inputs: Vec<VarRef>) -> Self {
        Term { name: name.into(), block, inputs, params: None }
    }
    pub fn with_params(mut self, p: ParamFn) -> Self {
        self.params = Some(p);
        self
    }
}

/// Where a path constraint is imposed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Points {
    /// Every collocation point (mesh points and, for Hermite-Simpson, midpoints).
    All,
    Mesh,
    /// Mesh points but the last (where periodicity already implies the constraint).
    MeshExceptLast,
    Midpoints,
    First,
    Last,
}

/// One contribution to a path constraint: `coef * output j` is added to row `rows[j]`.
#[derive(Clone)]
pub struct PathPart {
    pub term: Term,
    pub rows: Vec<usize>,
    pub coef: f64,
}

/// `lower <= sum of parts <= upper` at the chosen points: several blocks may add to the same
/// rows (an equation of motion sums inverse dynamics, muscle moments and constraint forces).
#[derive(Clone)]
pub struct PathConstraint {
    pub name: String,
    pub parts: Vec<PathPart>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub points: Points,
    /// Row scale: the constraint is `scale * sum` (bounds are scaled alike).
    pub scale: f64,
}

impl PathConstraint {
    /// A constraint made of one block, one row per output.
    pub fn single(term: Term, lower: Vec<f64>, upper: Vec<f64>, points: Points) -> Self {
        let rows = (0..term.block.n_out()).collect();
        PathConstraint { name: term.name.clone(), parts: vec![PathPart { term, rows, coef: 1.0 }], lower, upper, points, scale: 1.0 }
    }
}

/// How a cost term accumulates its integrand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CostKind {
    /// Integral over the phase with the scheme's quadrature.
    Integral,
    /// Integral divided by the duration (time average).
    Mean,
    /// Plain average over the mesh points (as some published formulations define tracking).
    MeshMean,
    /// Integral by the trapezoidal rule over the mesh points, whatever the scheme (Park et al.
    /// 2022 integrate activations this way, `h * trapz(a^3)`, on a backward-Euler mesh).
    MeshTrapezoid,
}

#[derive(Clone)]
pub struct Cost {
    pub term: Term,
    pub weight: f64,
    pub kind: CostKind,
}

/// `lower <= (1/T) * integral(block output) <= upper` (for example average crank power).
#[derive(Clone)]
pub struct AverageConstraint {
    pub term: Term,
    pub lower: f64,
    pub upper: f64,
}

/// `lower <= sum(coef * var at first/last point) + constant <= upper` (periodicity, offsets).
#[derive(Clone, Debug, PartialEq)]
pub struct EndpointConstraint {
    pub name: String,
    pub terms: Vec<(Endpoint, VarRef, f64)>,
    pub lower: f64,
    pub upper: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Endpoint {
    First,
    Last,
}

/// A correction added to the defects ending at each mesh point 1..N-1: block outputs are added
/// (with coefficient -1) to the defect rows of `states`. Used to project constrained systems
/// onto their constraint manifold with slack variables.
#[derive(Clone)]
pub struct DefectCorrection {
    pub term: Term,
    pub states: Vec<usize>,
}

/// State rates: the block outputs are the time derivatives of `states`.
#[derive(Clone)]
pub struct Dynamics {
    pub term: Term,
    pub states: Vec<usize>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Duration {
    Fixed(f64),
    Free { lower: f64, upper: f64, guess: f64 },
}

#[derive(Clone)]
pub struct Problem {
    pub states: Vec<VarSpec>,
    pub controls: Vec<VarSpec>,
    pub parameters: Vec<VarSpec>,
    pub slacks: Vec<VarSpec>,
    pub duration: Duration,
    pub dynamics: Vec<Dynamics>,
    pub path: Vec<PathConstraint>,
    pub costs: Vec<Cost>,
    pub averages: Vec<AverageConstraint>,
    pub endpoints: Vec<EndpointConstraint>,
    pub corrections: Vec<DefectCorrection>,
    /// Scale of each state's defect rows (1 by default).
    pub defect_scale: Vec<f64>,
    /// Controls that Hermite-Simpson constrains at each midpoint to the mean of the interval's
    /// end values (Moco's `interpolate_control_mesh_interior_points`); other schemes ignore it.
    pub midpoint_interpolated_controls: Vec<usize>,
}

impl Problem {
    pub fn new(duration: Duration) -> Self {
        Problem {
            states: vec![],
            controls: vec![],
            parameters: vec![],
            slacks: vec![],
            duration,
            dynamics: vec![],
            path: vec![],
            costs: vec![],
            averages: vec![],
            endpoints: vec![],
            corrections: vec![],
            defect_scale: vec![],
            midpoint_interpolated_controls: vec![],
        }
    }

    pub fn add_state(&mut self, v: VarSpec) -> usize {
        self.states.push(v);
        self.defect_scale.push(1.0);
        self.states.len() - 1
    }
    pub fn add_control(&mut self, v: VarSpec) -> usize {
        self.controls.push(v);
        self.controls.len() - 1
    }
    pub fn add_parameter(&mut self, v: VarSpec) -> usize {
        self.parameters.push(v);
        self.parameters.len() - 1
    }
    pub fn add_slack(&mut self, v: VarSpec) -> usize {
        self.slacks.push(v);
        self.slacks.len() - 1
    }
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }
    pub fn control_index(&self, name: &str) -> Option<usize> {
        self.controls.iter().position(|s| s.name == name)
    }

    /// Check that every state has exactly one rate and every term fits its block.
    pub fn validate(&self) -> Result<(), String> {
        let mut rate_count = vec![0usize; self.states.len()];
        for d in &self.dynamics {
            if d.states.len() != d.term.block.n_out() {
                return Err(format!(
                    "dynamics '{}' gives {} rates but names {} states",
                    d.term.name,
                    d.term.block.n_out(),
                    d.states.len()
                ));
            }
            for &s in &d.states {
                rate_count[s] += 1;
            }
        }
        for (s, &c) in rate_count.iter().enumerate() {
            if c != 1 {
                return Err(format!("state '{}' has {c} rate definitions; it needs exactly one", self.states[s].name));
            }
        }
        let terms = self
            .dynamics
            .iter()
            .map(|d| &d.term)
            .chain(self.path.iter().flat_map(|p| p.parts.iter().map(|q| &q.term)))
            .chain(self.costs.iter().map(|c| &c.term))
            .chain(self.averages.iter().map(|a| &a.term))
            .chain(self.corrections.iter().map(|c| &c.term));
        for t in terms {
            if t.inputs.len() != t.block.n_in() {
                return Err(format!("term '{}' lists {} inputs; its block takes {}", t.name, t.inputs.len(), t.block.n_in()));
            }
            if t.params.is_some() && matches!(self.duration, Duration::Free { .. }) {
                return Err(format!("term '{}' depends on time, which needs a fixed duration", t.name));
            }
            for r in &t.inputs {
                let ok = match *r {
                    VarRef::State(i) => i < self.states.len(),
                    VarRef::Control(i) => i < self.controls.len(),
                    VarRef::Parameter(i) => i < self.parameters.len(),
                    VarRef::Slack(i) => i < self.slacks.len(),
                };
                if !ok {
                    return Err(format!("term '{}' reads {r:?}, which does not exist", t.name));
                }
            }
        }
        for p in &self.path {
            if p.lower.len() != p.upper.len() {
                return Err(format!("path constraint '{}' needs one bound pair per row", p.name));
            }
            for part in &p.parts {
                if part.rows.len() != part.term.block.n_out() || part.rows.iter().any(|&r| r >= p.lower.len()) {
                    return Err(format!("path constraint '{}': part '{}' maps its outputs to rows that do not exist", p.name, part.term.name));
                }
            }
        }
        for c in &self.corrections {
            if c.states.len() != c.term.block.n_out() {
                return Err(format!("defect correction '{}' must give one output per state", c.term.name));
            }
        }
        for v in self.states.iter().chain(&self.controls).chain(&self.parameters).chain(&self.slacks) {
            if !(v.lower <= v.upper) {
                return Err(format!("variable '{}': lower bound {} is above upper bound {}", v.name, v.lower, v.upper));
            }
        }
        Ok(())
    }
}
