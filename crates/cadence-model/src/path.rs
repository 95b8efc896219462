//! Muscle-tendon paths: straight segments through points fixed on (or moving with) bodies,
//! wrapping over surfaces ([`crate::wrap`]) where a segment would pass through them.
//!
//! Everything works on the *resolved* path: the list of points that are active at the current
//! configuration, each with its ground position and its body-frame location, with the tangent
//! points of active wraps inserted (their body is the wrap object's). Length, speed, moment arms
//! and loads are computed from that list, so new kinds of points (the [`PointKind`] enum) do not
//! change any caller.
//!
//! # Wrapping
//!
//! [`GeometryPath::wraps`] lists the wrap objects in OpenSim's `PathWrapSet` order. They are
//! applied as OpenSim 4.6's `GeometryPath::applyWrapObjects` does: each object, in turn, looks
//! at the segments of the current path within its point range (tangent points of other objects
//! included) and wraps the first segment that passes through it, or else the segment whose
//! length grows least; with two or more objects this is repeated until the length changes by
//! less than 0.5 mm (OpenSim, at most 8 passes) or 1e-13 m
//! ([`WrapAlgorithm::Geodesic`], at most 100 passes, then two more so that derivatives converge
//! too). Between the two tangent points of one object the path length is the arc over the
//! surface.
//!
//! OpenSim 4.6 has a flaw in this loop: `Point::getLocationInGround` caches a wrap point's
//! ground location the first time it is asked for, and the later passes that move the point do
//! not refresh it, so the length of a path with two or more wrap objects adds up distances
//! between first-pass tangent points and arcs of the last pass. For Park's gasmed this makes the
//! path up to 9 mm (1.8 %) shorter than its own geometry. [`WrapAlgorithm::OpenSim`] reproduces
//! it (to compare with 4.6); [`WrapAlgorithm::Geodesic`] uses the consistent path.
//!
//! Derivatives with wrapping: `dL/dq` is the exact derivative of the computed length. It is
//! found by forward differentiation ([`crate::scalar::Dual`]) of the wrapping calculation along
//! each spanned coordinate, seeded with the point and wrap-frame Jacobians, so it needs no new
//! kinematics and holds for any wrap algorithm (for a geodesic it equals OpenSim's moment arm,
//! which treats the tangent points as fixed on the wrap body). Without an active wrap the
//! straight-segment formulas below are used unchanged.
//!
//! Conventions follow OpenSim's GeometryPath: the length is the sum of the segment lengths,
//! the moment arm about coordinate `q_k` is `r_k = -dL/dq_k` (OpenSim MomentArmSolver), and a
//! tension `F` produces the generalised force `F r_k`.
//!
//! All functions take the [`Kinematics`] computed by [`Multibody::kinematics`] at the same
//! `q` (and at `qd` for [`GeometryPath::lengthening_speed`]), plus `q` itself, which moving
//! and conditional points need.

use crate::function::Function1;
use crate::multibody::{BodyLoad, Kinematics, Multibody, GROUND};
use crate::scalar::{Dual, Real};
use crate::spatial::{Mat3, Transform, Vec3};
use crate::wrap::{WrapAlgorithm, WrapContext, WrapMethod, WrapObject, WrapStatus};

/// How a path point's body-frame location is determined.
#[derive(Clone, Debug, PartialEq)]
pub enum PointKind {
    /// Fixed at `location` (OpenSim PathPoint).
    Fixed,
    /// At `location`, but part of the path only while `q[coordinate]` lies in `range`
    /// (inclusive; OpenSim ConditionalPathPoint). The length is then only piecewise smooth.
    Conditional { coordinate: usize, range: [f64; 2] },
    /// Each location component is a function of one coordinate (OpenSim MovingPathPoint
    /// x/y/z_location with x/y/z_coordinate); a `None` component stays at `location`.
    /// `clamp`: OpenSim 4 evaluates each function at the coordinate value clamped to the
    /// coordinate's range (the location is then constant outside it). Boxed so fixed points
    /// stay small.
    Moving { functions: Box<[Option<(usize, Function1)>; 3]>, clamp: Box<[Option<[f64; 2]>; 3]> },
}

/// One point of a path: a body, a location in that body's frame, and how it behaves.
#[derive(Clone, Debug, PartialEq)]
pub struct PathPoint {
    pub body: usize,
    pub location: [f64; 3],
    pub kind: PointKind,
}

impl PathPoint {
    pub fn fixed(body: usize, location: [f64; 3]) -> Self {
        PathPoint { body, location, kind: PointKind::Fixed }
    }
    pub fn conditional(body: usize, location: [f64; 3], coordinate: usize, range: [f64; 2]) -> Self {
        PathPoint { body, location, kind: PointKind::Conditional { coordinate, range } }
    }
    pub fn moving(body: usize, location: [f64; 3], functions: [Option<(usize, Function1)>; 3]) -> Self {
        PathPoint { body, location, kind: PointKind::Moving { functions: Box::new(functions), clamp: Box::new([None; 3]) } }
    }
    /// A moving point whose functions see the coordinate clamped to a range, as OpenSim 4 does.
    pub fn moving_clamped(body: usize, location: [f64; 3], functions: [Option<(usize, Function1)>; 3], clamp: [Option<[f64; 2]>; 3]) -> Self {
        PathPoint { body, location, kind: PointKind::Moving { functions: Box::new(functions), clamp: Box::new(clamp) } }
    }

    /// Whether the point is part of the path at `q` (decided on the values only).
    pub fn is_active<T: Real>(&self, q: &[T]) -> bool {
        match &self.kind {
            PointKind::Conditional { coordinate, range } => {
                let v = q[*coordinate].re();
                v >= range[0] && v <= range[1]
            }
            _ => true,
        }
    }

    /// Coordinates that move the point relative to its body.
    fn own_coordinates(&self) -> Vec<usize> {
        match &self.kind {
            PointKind::Fixed => vec![],
            // Switching changes the path, so the coordinate is spanned.
            PointKind::Conditional { coordinate, .. } => vec![*coordinate],
            PointKind::Moving { functions, .. } => functions.iter().flatten().map(|(c, _)| *c).collect(),
        }
    }
}

/// A path point at the current configuration.
#[derive(Clone, Debug)]
pub struct ResolvedPoint<T> {
    /// Index into [`GeometryPath::points`]; `None` for a wrap tangent point.
    pub index: Option<usize>,
    /// For a tangent point: the wrap (index into [`GeometryPath::wraps`]) and whether it is the
    /// second of its two points.
    pub wrap: Option<(usize, bool)>,
    /// On the second tangent point of a wrap: the length over the surface from the first.
    pub arc: Option<T>,
    pub body: usize,
    /// Location in the body frame.
    pub local: Vec3<T>,
    /// Ground-frame position.
    pub position: Vec3<T>,
    /// `d local / d q_c` in the body frame, per coordinate `c` (moving points only).
    pub local_partials: Vec<(usize, Vec3<T>)>,
}

/// Loads a path tension puts on the model: forces on bodies, and (for moving points) the
/// generalised forces from the points sliding on their bodies, which no body load can express.
/// The total applied generalised force is `J^T loads + coordinate_forces = -tension * dL/dq`.
#[derive(Clone, Debug)]
pub struct PathForces<T> {
    pub loads: Vec<BodyLoad<T>>,
    /// One entry per coordinate.
    pub coordinate_forces: Vec<T>,
}

/// One wrap object of a path (OpenSim PathWrap).
#[derive(Clone, Debug, PartialEq)]
pub struct PathWrap {
    pub object: WrapObject,
    pub method: WrapMethod,
    /// First and last point (indices into [`GeometryPath::points`]) whose segments may wrap;
    /// `None` for the first / last point of the path (OpenSim's `range` -1).
    pub range: [Option<usize>; 2],
}

/// A muscle-tendon path: straight segments between consecutive active points, wrapped over the
/// objects in `wraps`; or, with `function` (OpenSim's FunctionBasedPath), a length given as a
/// function of coordinates, the points and wraps then unused.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GeometryPath {
    pub points: Vec<PathPoint>,
    pub wraps: Vec<PathWrap>,
    pub wrap_algorithm: WrapAlgorithm,
    /// The length as a function of coordinates ([`crate::path_function`]): every length, speed,
    /// moment arm and generalised force below comes from it, and the tension loads no body.
    pub function: Option<crate::path_function::FunctionPath>,
}

/// An element of the path while wraps are applied.
#[derive(Clone, Copy, Debug)]
struct Node<S> {
    kind: NodeKind,
    position: Vec3<S>,
    /// Tangent points: the point in the wrap object's frame, and (second point) the arc.
    wrap_local: Vec3<S>,
    arc: Option<S>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum NodeKind {
    Point(usize),
    Tangent { wrap: usize, second: bool },
}

/// What the wrapping calculation needs: active points (index, ground position) and the ground
/// pose of each wrap object's frame (`None` when the object is inactive).
struct WrapInputs<S> {
    points: Vec<(usize, Vec3<S>)>,
    active: Vec<bool>,
    frames: Vec<Option<Transform<S>>>,
}

impl GeometryPath {
    pub fn new(points: Vec<PathPoint>) -> Self {
        GeometryPath { points, wraps: vec![], wrap_algorithm: WrapAlgorithm::default(), function: None }
    }

    /// Every body the path depends on: its points' bodies and its wrap objects' bodies (the
    /// mask for [`Multibody::kinematics_masked`]).
    pub fn bodies(&self) -> Vec<usize> {
        if self.function.is_some() {
            return vec![];
        }
        let mut b: Vec<usize> = self.points.iter().map(|p| p.body).chain(self.wraps.iter().map(|w| w.object.body)).collect();
        b.sort_unstable();
        b.dedup();
        b
    }

    /// Check the path against the model; `owner` (e.g. the muscle name) goes into messages.
    pub fn validate(&self, mb: &Multibody, owner: &str) -> Result<(), String> {
        if let Some(f) = &self.function {
            if let Some(c) = f.coordinates.iter().find(|&&c| c >= mb.nq()) {
                return Err(format!("function-based path of '{owner}': coordinate {c} does not exist"));
            }
            return Ok(());
        }
        if self.points.len() < 2 {
            return Err(format!("path of '{owner}': needs at least 2 points, found {}", self.points.len()));
        }
        let (nb, nq) = (mb.bodies.len(), mb.nq());
        for (i, p) in self.points.iter().enumerate() {
            if p.body >= nb {
                return Err(format!(
                    "path of '{owner}', point {i}: body index {} does not exist ({nb} bodies)",
                    p.body
                ));
            }
            if p.location.iter().any(|v| !v.is_finite()) {
                return Err(format!("path of '{owner}', point {i}: location {:?} is not finite", p.location));
            }
            for c in p.own_coordinates() {
                if c >= nq {
                    return Err(format!(
                        "path of '{owner}', point {i}: coordinate index {c} does not exist ({nq} coordinates)"
                    ));
                }
            }
            if let PointKind::Conditional { range, .. } = &p.kind {
                if !(range[0].is_finite() && range[1].is_finite() && range[0] <= range[1]) {
                    return Err(format!(
                        "path of '{owner}', point {i}: conditional range {range:?} must be finite with lower <= upper"
                    ));
                }
            }
        }
        for w in &self.wraps {
            w.object.validate().map_err(|e| format!("path of '{owner}': {e}"))?;
            if w.object.body >= nb {
                return Err(format!("path of '{owner}': wrap object '{}' is on body {} ({nb} bodies)", w.object.name, w.object.body));
            }
            let n = self.points.len();
            if let [Some(a), Some(b)] = w.range {
                if a > b {
                    return Err(format!("path of '{owner}': wrap '{}' range {}..{} is reversed", w.object.name, a + 1, b + 1));
                }
            }
            if w.range.iter().flatten().any(|&i| i >= n) {
                return Err(format!("path of '{owner}': wrap '{}' range {:?} beyond the {n} points", w.object.name, w.range));
            }
        }
        Ok(())
    }

    /// The active points at `q`, in path order, with the tangent points of active wraps.
    pub fn resolve<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T]) -> Vec<ResolvedPoint<T>> {
        let pts = self.resolve_points(mb, kin, q);
        if self.wraps.is_empty() {
            return pts;
        }
        let inputs = self.wrap_inputs(kin, &pts);
        let nodes = self.apply_wraps(&inputs);
        nodes
            .into_iter()
            .map(|nd| match nd.kind {
                NodeKind::Point(i) => pts.iter().find(|p| p.index == Some(i)).expect("an active point").clone(),
                NodeKind::Tangent { wrap, second } => {
                    let o = &self.wraps[wrap].object;
                    ResolvedPoint {
                        index: None,
                        wrap: Some((wrap, second)),
                        arc: nd.arc,
                        body: o.body,
                        local: Transform::lift(&o.frame).apply(&nd.wrap_local),
                        position: nd.position,
                        local_partials: vec![],
                    }
                }
            })
            .collect()
    }

    /// The active path points only (no wrapping).
    fn resolve_points<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T]) -> Vec<ResolvedPoint<T>> {
        let mut out = Vec::with_capacity(self.points.len());
        for (index, p) in self.points.iter().enumerate() {
            if !p.is_active(q) {
                continue;
            }
            let mut local = Vec3::cst(p.location);
            let mut local_partials: Vec<(usize, Vec3<T>)> = vec![];
            if let PointKind::Moving { functions, clamp } = &p.kind {
                for (axis, f) in functions.iter().enumerate() {
                    let Some((c, f)) = f else { continue };
                    let x = match clamp[axis] {
                        Some([lo, _]) if q[*c].re() < lo => T::cst(lo),
                        Some([_, hi]) if q[*c].re() > hi => T::cst(hi),
                        _ => q[*c],
                    };
                    let (v, d1, _) = f.eval(x);
                    let d1 = if x.re() == q[*c].re() { d1 } else { T::zero() };
                    local.0[axis] = v;
                    let mut col = Vec3::zero();
                    col.0[axis] = d1;
                    match local_partials.iter_mut().find(|(k, _)| k == c) {
                        Some((_, acc)) => *acc = *acc + col,
                        None => local_partials.push((*c, col)),
                    }
                }
            }
            let position = mb.point_position(kin, p.body, &local);
            out.push(ResolvedPoint { index: Some(index), wrap: None, arc: None, body: p.body, local, position, local_partials });
        }
        out
    }

    /// Path length `L = sum |p_{i+1} - p_i|` over the active points.
    pub fn length<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T]) -> T {
        self.at(mb, kin, q).length()
    }

    /// The path resolved at `q` (active points, wrap geometry) once, for reading its length,
    /// lengthening speed and gradient without recomputing the wrapping for each.
    pub fn at<'a, T: Real>(&'a self, mb: &'a Multibody, kin: &'a Kinematics<T>, q: &[T]) -> ResolvedPath<'a, T> {
        if let Some(f) = &self.function {
            let function = Some(f.length_and_gradient(q));
            return ResolvedPath { path: self, mb, kin, pts: vec![], wrapped: false, wrapped_gradient: std::cell::OnceCell::new(), function };
        }
        let pts = self.resolve(mb, kin, q);
        let wrapped = pts.iter().any(|p| p.wrap.is_some());
        ResolvedPath { path: self, mb, kin, pts, wrapped, wrapped_gradient: std::cell::OnceCell::new(), function: None }
    }

    /// True when a wrap is active at this configuration.
    pub fn is_wrapped<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T]) -> bool {
        self.function.is_none() && !self.wraps.is_empty() && self.resolve(mb, kin, q).iter().any(|p| p.wrap.is_some())
    }

    /// Lengthening speed (see [`ResolvedPath::lengthening_speed`]). `kin` must be computed at
    /// `q` and `qd`.
    pub fn lengthening_speed<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T], qd: &[T]) -> T {
        self.at(mb, kin, q).lengthening_speed(qd)
    }

    /// `dL/dq`, one entry per coordinate (see [`ResolvedPath::length_gradient`]).
    pub fn length_gradient<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T]) -> Vec<T> {
        self.at(mb, kin, q).length_gradient()
    }

    /// Moment arms `r_k = -dL/dq_k` (OpenSim's convention: positive when a tension produces
    /// a positive generalised force).
    pub fn moment_arms<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T]) -> Vec<T> {
        self.length_gradient(mb, kin, q).into_iter().map(|g| -g).collect()
    }

    /// The loads of a path under `tension` (N, pulling): each segment pulls its two end points
    /// toward each other with equal and opposite forces along the segment; the forces are summed
    /// per point and applied there. With [`Multibody::inverse_dynamics`] the loads give
    /// `J^T loads`; adding `coordinate_forces` gives `-tension * dL/dq` (see [`PathForces`]).
    /// Loads on ground are omitted.
    pub fn generalized_forces<T: Real>(
        &self,
        mb: &Multibody,
        kin: &Kinematics<T>,
        q: &[T],
        tension: T,
    ) -> PathForces<T> {
        if let Some(f) = &self.function {
            let (_, g) = f.length_and_gradient(q);
            return PathForces { loads: vec![], coordinate_forces: g.into_iter().map(|gc| -tension * gc).collect() };
        }
        let pts = self.resolve(mb, kin, q);
        let n = pts.len();
        // A segment over a wrap surface joins two points of one body: no force between them.
        let units: Vec<Vec3<T>> = pts
            .windows(2)
            .map(|w| if wrap_arc(&w[0], &w[1]).is_some() { Vec3::zero() } else { unit(w[1].position - w[0].position) })
            .collect();
        let mut loads = Vec::with_capacity(n);
        let mut coordinate_forces = vec![T::zero(); mb.nq()];
        for (k, p) in pts.iter().enumerate() {
            // Pulled forward along the next segment and back along the previous one.
            let mut dir = Vec3::zero();
            if k + 1 < n {
                dir = dir + units[k];
            }
            if k > 0 {
                dir = dir - units[k - 1];
            }
            let force = dir.scale(tension);
            if !p.local_partials.is_empty() {
                let rot = kin.pose[p.body].rot;
                for (c, col) in &p.local_partials {
                    coordinate_forces[*c] += force.dot(&rot.mul_vec(col));
                }
            }
            if p.body != GROUND {
                loads.push(BodyLoad { body: p.body, point: p.position, force, torque: Vec3::zero() });
            }
        }
        if pts.iter().any(|p| p.wrap.is_some()) {
            // The loads above treat the tangent points as fixed on the wrap bodies (OpenSim's
            // equivalent forces), exact only for a geodesic; the coordinate forces carry the
            // rest, so that the total is `-tension dL/dq` for any wrap algorithm.
            let g = self.wrapped_gradient(mb, kin, &pts);
            for (c, gc) in g.iter().enumerate() {
                coordinate_forces[c] = -tension * *gc;
            }
            for (k, p) in pts.iter().enumerate() {
                if p.body == GROUND {
                    continue;
                }
                let mut dir = Vec3::zero();
                if k + 1 < n {
                    dir = dir + units[k];
                }
                if k > 0 {
                    dir = dir - units[k - 1];
                }
                let force = dir.scale(tension);
                let j = mb.point_jacobian(kin, p.body, &p.local);
                for (c, jc) in j.iter().enumerate() {
                    coordinate_forces[c] -= force.dot(jc);
                }
            }
        }
        PathForces { loads, coordinate_forces }
    }

    /// Coordinates that can change the length: those driving a joint on some but not all of
    /// the points' and wrap objects' chains to ground (a joint shared by every chain moves the whole path
    /// rigidly), plus those that move or switch points on their bodies. Decided per joint, not
    /// per coordinate, so a coordinate that also drives a shared joint is still found.
    pub fn coordinates_spanned(&self, mb: &Multibody) -> Vec<usize> {
        if let Some(f) = &self.function {
            let mut c = f.coordinates.clone();
            c.sort_unstable();
            c.dedup();
            return c;
        }
        let chains: Vec<Vec<usize>> = self
            .points
            .iter()
            .map(|p| p.body)
            .chain(self.wraps.iter().map(|w| w.object.body))
            .filter(|&b| b < mb.bodies.len())
            .map(|b| mb.ancestors(b).into_iter().filter_map(|b| mb.body_joint[b]).collect())
            .collect();
        let mut out: Vec<usize> = vec![];
        for chain in &chains {
            for &j in chain {
                if chains.iter().all(|c| c.contains(&j)) {
                    continue;
                }
                for ax in &mb.joints[j].axes {
                    if let Some(c) = ax.coordinate {
                        out.push(c);
                    }
                }
            }
        }
        for p in &self.points {
            out.extend(p.own_coordinates());
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

// Wrapping internals.
impl GeometryPath {
    /// Ground positions of the active points and ground poses of the active wrap frames.
    fn wrap_inputs<T: Real>(&self, kin: &Kinematics<T>, pts: &[ResolvedPoint<T>]) -> WrapInputs<T> {
        let mut active = vec![false; self.points.len()];
        for p in pts {
            if let Some(i) = p.index {
                active[i] = true;
            }
        }
        WrapInputs {
            points: pts.iter().filter_map(|p| p.index.map(|i| (i, p.position))).collect(),
            active,
            frames: self
                .wraps
                .iter()
                .map(|w| w.object.active.then(|| kin.pose[w.object.body].compose(&Transform::lift(&w.object.frame))))
                .collect(),
        }
    }

    /// OpenSim's `applyWrapObjects` (see the module documentation), generic so that it also runs
    /// on dual numbers for the gradient.
    fn apply_wraps<S: Real>(&self, inp: &WrapInputs<S>) -> Vec<Node<S>> {
        let mut path: Vec<Node<S>> = inp
            .points
            .iter()
            .map(|&(i, position)| Node { kind: NodeKind::Point(i), position, wrap_local: Vec3::zero(), arc: None })
            .collect();
        let n = self.wraps.len();
        if n == 0 || self.points.is_empty() {
            return path;
        }
        let (max_passes, tol, extra) = match self.wrap_algorithm {
            WrapAlgorithm::OpenSim => (if n < 2 { 1 } else { 8 }, 0.0005, 0),
            WrapAlgorithm::Geodesic => (if n < 2 { 1 } else { 100 }, 1e-13, 2),
        };
        let mut order: Vec<usize> = (0..n).collect();
        let mut result = vec![WrapStatus::NoWrap; n];
        let mut last = f64::INFINITY;
        let mut settle: Option<usize> = None;
        // OpenSim 4.6 caches each wrap point's ground location the first time it is asked for
        // (Point::getLocationInGround, valid for the whole position stage) while later passes
        // keep moving the point: lengths then mix first-pass tangent points with later arcs.
        // OpenSim mode reproduces this for paths with more than one wrap object.
        let stale = self.wrap_algorithm == WrapAlgorithm::OpenSim && n > 1;
        let mut frozen: Vec<[Option<Vec3<S>>; 2]> = vec![[None, None]; n];
        for kk in 0..max_passes {
            for i in 0..n {
                result[i] = WrapStatus::NoWrap;
                let w = order[i];
                remove_wrap(&mut path, w);
                let pw = &self.wraps[w];
                let Some(pose) = &inp.frames[w] else { continue };
                let last_point = self.points.len() - 1;
                let ws = pw.range[0].unwrap_or(0).min(last_point);
                let we = pw.range[1].unwrap_or(last_point).min(last_point);
                let (Some(jf), Some(jr)) = ((ws..=we).find(|&j| inp.active[j]), (ws..=we).rev().find(|&j| inp.active[j])) else {
                    return path;
                };
                let (Some(start), Some(end)) = (
                    path.iter().position(|nd| nd.kind == NodeKind::Point(jf)),
                    path.iter().position(|nd| nd.kind == NodeKind::Point(jr)),
                ) else {
                    return path;
                };
                let ctx = WrapContext { algorithm: self.wrap_algorithm, method: pw.method, single_wrap: n == 1 };
                let to_wrap = pose.inverse();
                let mut best: Option<(usize, crate::wrap::Wrapping<S>)> = None;
                let mut min_change = f64::INFINITY;
                for pt1 in start..end {
                    let pt2 = pt1 + 1;
                    if let (NodeKind::Tangent { wrap: a, .. }, NodeKind::Tangent { wrap: b, .. }) = (path[pt1].kind, path[pt2].kind) {
                        if self.wraps[a].object.name == self.wraps[b].object.name {
                            continue;
                        }
                    }
                    let p1 = to_wrap.apply(&path[pt1].position);
                    let p2 = to_wrap.apply(&path[pt2].position);
                    let (status, wr) = pw.object.wrap_line(&p1, &p2, &ctx);
                    result[i] = status;
                    let Some(wr) = wr else { continue };
                    if status == WrapStatus::Mandatory {
                        best = Some((pt2, wr));
                        break;
                    }
                    if status == WrapStatus::Wrapped {
                        let g1 = pose.apply(&wr.r1);
                        let g2 = pose.apply(&wr.r2);
                        let a = reported(&mut frozen, &path[pt1], stale);
                        let b = reported(&mut frozen, &path[pt2], stale);
                        let change = (g1 - a).norm().re() + wr.arc.re() + (b - g2).norm().re() - (b - a).norm().re();
                        if change < min_change {
                            min_change = change;
                            best = Some((pt2, wr));
                        }
                    }
                }
                if let Some((at, wr)) = best {
                    let first = Node { kind: NodeKind::Tangent { wrap: w, second: false }, position: pose.apply(&wr.r1), wrap_local: wr.r1, arc: None };
                    let second = Node { kind: NodeKind::Tangent { wrap: w, second: true }, position: pose.apply(&wr.r2), wrap_local: wr.r2, arc: Some(wr.arc) };
                    path.insert(at, second);
                    path.insert(at, first);
                }
            }
            if n < 2 {
                break;
            }
            let length = if stale { nodes_length(&reported_path(&mut frozen, &path, inp)).re() } else { nodes_length(&path).re() };
            match settle {
                Some(k) if k >= extra => break,
                Some(k) => settle = Some(k + 1),
                None if (length - last).abs() < tol => {
                    if extra == 0 {
                        break;
                    }
                    settle = Some(1);
                }
                None => {}
            }
            last = length;
            if kk == 0 && result[0] == WrapStatus::NoWrap && result[1] == WrapStatus::InsideRadius {
                // OpenSim: the first object found nothing and the second had a point inside it;
                // try them the other way round.
                order[0] = 1;
                order[1] = 0;
                remove_wrap(&mut path, 0);
            }
        }
        if stale {
            return reported_path(&mut frozen, &path, inp);
        }
        path
    }

    /// `dL/dq` of a wrapped path: the wrapping calculation in dual numbers along each spanned
    /// coordinate, seeded with the Jacobians of the points and of the wrap frames.
    fn wrapped_gradient<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, pts: &[ResolvedPoint<T>]) -> Vec<T> {
        let nq = mb.nq();
        let mut g = vec![T::zero(); nq];
        let path_pts: Vec<&ResolvedPoint<T>> = pts.iter().filter(|p| p.index.is_some()).collect();
        let point_jac: Vec<Vec<Vec3<T>>> = path_pts.iter().map(|p| point_jacobian(mb, kin, p)).collect();
        // Wrap frames: the Jacobians of the frame origin and of its three unit axis points.
        let frame_jac: Vec<Option<[Vec<Vec3<T>>; 4]>> = self
            .wraps
            .iter()
            .map(|w| {
                w.object.active.then(|| {
                    let f = &w.object.frame;
                    let o = Vec3::cst(f.pos.0);
                    let axis = |i: usize| Vec3::cst([f.pos.0[0] + f.rot.0[0][i], f.pos.0[1] + f.rot.0[1][i], f.pos.0[2] + f.rot.0[2][i]]);
                    let b = w.object.body;
                    [mb.point_jacobian(kin, b, &o), mb.point_jacobian(kin, b, &axis(0)), mb.point_jacobian(kin, b, &axis(1)), mb.point_jacobian(kin, b, &axis(2))]
                })
            })
            .collect();
        let base = self.wrap_inputs(kin, pts);
        for c in self.coordinates_spanned(mb) {
            let d = |v: &Vec3<T>, dv: &Vec3<T>| Vec3([Dual::new(v.0[0], dv.0[0]), Dual::new(v.0[1], dv.0[1]), Dual::new(v.0[2], dv.0[2])]);
            let points = base.points.iter().zip(&point_jac).map(|(&(i, p), j)| (i, d(&p, &j[c]))).collect();
            let frames = base
                .frames
                .iter()
                .zip(&frame_jac)
                .map(|(f, jac)| match (f, jac) {
                    (Some(f), Some(jac)) => {
                        let mut rot = Mat3([[Dual::new(T::zero(), T::zero()); 3]; 3]);
                        for i in 0..3 {
                            let col = jac[i + 1][c] - jac[0][c];
                            for r in 0..3 {
                                rot.0[r][i] = Dual::new(f.rot.0[r][i], col.0[r]);
                            }
                        }
                        Some(Transform { rot, pos: d(&f.pos, &jac[0][c]) })
                    }
                    _ => None,
                })
                .collect();
            let inp = WrapInputs { points, active: base.active.clone(), frames };
            g[c] = nodes_length(&self.apply_wraps(&inp)).du;
        }
        g
    }
}

/// A node's ground position as OpenSim 4.6 reports it when `stale` (see `apply_wraps`).
fn reported<S: Real>(frozen: &mut [[Option<Vec3<S>>; 2]], nd: &Node<S>, stale: bool) -> Vec3<S> {
    match nd.kind {
        NodeKind::Tangent { wrap, second } if stale => *frozen[wrap][second as usize].get_or_insert(nd.position),
        _ => nd.position,
    }
}

/// The path with every tangent point at its reported (cached) position.
fn reported_path<S: Real>(frozen: &mut [[Option<Vec3<S>>; 2]], path: &[Node<S>], inp: &WrapInputs<S>) -> Vec<Node<S>> {
    path.iter()
        .map(|nd| {
            let mut out = *nd;
            out.position = reported(frozen, nd, true);
            if let NodeKind::Tangent { wrap, .. } = nd.kind {
                if let Some(pose) = &inp.frames[wrap] {
                    out.wrap_local = pose.inverse().apply(&out.position);
                }
            }
            out
        })
        .collect()
}

/// Remove the two tangent points of wrap `w`, if present.
fn remove_wrap<S>(path: &mut Vec<Node<S>>, w: usize) {
    path.retain(|nd| !matches!(nd.kind, NodeKind::Tangent { wrap, .. } if wrap == w));
}

fn nodes_length<S: Real>(path: &[Node<S>]) -> S {
    let mut l = S::zero();
    for pair in path.windows(2) {
        if let (NodeKind::Tangent { wrap: a, second: false }, NodeKind::Tangent { wrap: b, second: true }) = (pair[0].kind, pair[1].kind) {
            if a == b {
                l += pair[1].arc.unwrap_or(S::zero());
                continue;
            }
        }
        let d = pair[1].position - pair[0].position;
        if d.dot(&d).re() > 0.0 {
            l += d.norm();
        }
    }
    l
}

/// The surface length between two consecutive resolved points that are the tangent points of
/// one wrap.
/// A [`GeometryPath`] resolved at one configuration ([`GeometryPath::at`]). Muscle blocks read
/// two or three of these quantities per derivative pass; resolving once keeps the wrapping
/// (most of a path's cost) to one computation per pass.
pub struct ResolvedPath<'a, T: Real> {
    path: &'a GeometryPath,
    mb: &'a Multibody,
    kin: &'a Kinematics<T>,
    pts: Vec<ResolvedPoint<T>>,
    wrapped: bool,
    /// With an active wrap both the speed and the gradient need it.
    wrapped_gradient: std::cell::OnceCell<Vec<T>>,
    /// A function-based path's length and gradient.
    function: Option<(T, Vec<T>)>,
}

impl<T: Real> ResolvedPath<'_, T> {
    /// `L = sum |p_{i+1} - p_i|` over the active points, plus the arcs over wrap surfaces.
    pub fn length(&self) -> T {
        if let Some((l, _)) = &self.function {
            return *l;
        }
        let mut l = T::zero();
        for w in self.pts.windows(2) {
            if let Some(arc) = wrap_arc(&w[0], &w[1]) {
                l += arc;
                continue;
            }
            let d = w[1].position - w[0].position;
            // Skip coincident points: sqrt at 0 has no derivative.
            if d.dot(&d).re() > 0.0 {
                l += d.norm();
            }
        }
        l
    }

    fn wrapped_gradient(&self) -> &Vec<T> {
        self.wrapped_gradient.get_or_init(|| self.path.wrapped_gradient(self.mb, self.kin, &self.pts))
    }

    /// Lengthening speed `dL/dt = sum u_i . (v_{i+1} - v_i)`, `u_i` the unit vector of segment
    /// `i` and `v` the ground velocities of the points (including a moving point's motion on
    /// its body); the kinematics must include `qd`. With an active wrap it is `dL/dq . qd`.
    pub fn lengthening_speed(&self, qd: &[T]) -> T {
        let (mb, kin) = (self.mb, self.kin);
        if let Some((_, g)) = &self.function {
            return g.iter().zip(qd).fold(T::zero(), |acc, (g, v)| acc + *g * *v);
        }
        if self.wrapped {
            return self.wrapped_gradient().iter().zip(qd).fold(T::zero(), |acc, (g, v)| acc + *g * *v);
        }
        let vel: Vec<Vec3<T>> = self
            .pts
            .iter()
            .map(|p| {
                let mut rel = Vec3::zero();
                for (c, col) in &p.local_partials {
                    rel = rel + col.scale(qd[*c]);
                }
                mb.point_velocity(kin, p.body, &p.local) + kin.pose[p.body].rot.mul_vec(&rel)
            })
            .collect();
        let mut s = T::zero();
        for (i, w) in self.pts.windows(2).enumerate() {
            let u = unit(w[1].position - w[0].position);
            s += u.dot(&(vel[i + 1] - vel[i]));
        }
        s
    }

    /// `dL/dq` (one entry per coordinate): `sum_i u_i . (J_{i+1} - J_i)`, `J` the point
    /// Jacobians from [`Multibody::point_jacobian`] plus a moving point's own motion. With an
    /// active wrap, the exact derivative of [`Self::length`] (see the module documentation).
    pub fn length_gradient(&self) -> Vec<T> {
        let (mb, kin) = (self.mb, self.kin);
        if let Some((_, g)) = &self.function {
            return g.clone();
        }
        if self.wrapped {
            return self.wrapped_gradient().clone();
        }
        let jac: Vec<Vec<Vec3<T>>> = self.pts.iter().map(|p| point_jacobian(mb, kin, p)).collect();
        let mut g = vec![T::zero(); mb.nq()];
        for (i, w) in self.pts.windows(2).enumerate() {
            let u = unit(w[1].position - w[0].position);
            for (c, gc) in g.iter_mut().enumerate() {
                *gc += u.dot(&(jac[i + 1][c] - jac[i][c]));
            }
        }
        g
    }
}

fn wrap_arc<T: Real>(a: &ResolvedPoint<T>, b: &ResolvedPoint<T>) -> Option<T> {
    match (a.wrap, b.wrap) {
        (Some((wa, false)), Some((wb, true))) if wa == wb => b.arc,
        _ => None,
    }
}

/// Unit vector along `d`; zero for a zero-length segment (whose direction is undefined and
/// which contributes nothing).
fn unit<T: Real>(d: Vec3<T>) -> Vec3<T> {
    if d.dot(&d).re() == 0.0 {
        Vec3::zero()
    } else {
        d.scale(d.norm().recip())
    }
}

/// d(point position)/dq of a resolved point, including its motion on the body.
fn point_jacobian<T: Real>(mb: &Multibody, kin: &Kinematics<T>, p: &ResolvedPoint<T>) -> Vec<Vec3<T>> {
    let mut j = mb.point_jacobian(kin, p.body, &p.local);
    if !p.local_partials.is_empty() {
        let rot = kin.pose[p.body].rot;
        for (c, col) in &p.local_partials {
            j[*c] = j[*c] + rot.mul_vec(col);
        }
    }
    j
}
