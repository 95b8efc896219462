//! Force elements other than muscles, each as OpenSim 4.6 computes it: point-to-point springs,
//! prescribed forces (functions of time), coordinate limit forces, actuators driven by a control
//! (coordinate, point and torque actuators; a coordinate actuator may carry the first-order
//! activation of OpenSim's ActivationCoordinateActuator; path actuators), path springs,
//! expression-based coordinate forces, bushings and
//! sphere/half-space contact (smooth, and OpenSim's HuntCrossleyForce).
//!
//! Every element gives its effect as [`AppliedForces`]: body loads (forces at ground points and
//! torques, in ground coordinates, for [`Multibody::inverse_dynamics`] and friends) plus
//! generalised forces on coordinates. All of it is generic over [`Real`]; the few switches
//! (limit-force steps, friction saturation) branch on the values only.

use crate::expression::Expression;
use crate::function::Function1;
use crate::multibody::{BodyLoad, Kinematics, Multibody, GROUND};
use crate::path::GeometryPath;
use crate::scalar::Real;
use crate::spatial::{Transform, Vec3};

/// Loads and generalised forces produced by one element.
#[derive(Clone, Debug)]
pub struct AppliedForces<T> {
    pub loads: Vec<BodyLoad<T>>,
    /// (coordinate, generalised force).
    pub generalized: Vec<(usize, T)>,
}

impl<T: Real> AppliedForces<T> {
    fn none() -> Self {
        AppliedForces { loads: vec![], generalized: vec![] }
    }
    fn push_load(&mut self, body: usize, point: Vec3<T>, force: Vec3<T>, torque: Vec3<T>) {
        if body != GROUND {
            self.loads.push(BodyLoad { body, point, force, torque });
        }
    }
    /// Add these loads' generalised forces `J^T f` and the coordinate forces into `tau`.
    pub fn add_generalized(&self, mb: &Multibody, kin: &Kinematics<T>, tau: &mut [T]) {
        for l in &self.loads {
            let local = kin.pose[l.body].inverse().apply(&l.point);
            let j = mb.point_jacobian(kin, l.body, &local);
            for (c, jc) in j.iter().enumerate() {
                tau[c] += l.force.dot(jc);
            }
            if l.torque.dot(&l.torque).re() != 0.0 {
                // Angular velocity per unit coordinate rate: with r_i = R e_i and
                // d_i = J(e_i) - J(0) = w x r_i, w = (sum_i r_i x d_i) / 2.
                let rot = kin.pose[l.body].rot;
                let o = mb.point_jacobian(kin, l.body, &Vec3::zero());
                let cols: Vec<(Vec3<T>, Vec<Vec3<T>>)> = (0..3)
                    .map(|i| {
                        let mut e = [0.0; 3];
                        e[i] = 1.0;
                        (Vec3::new(rot.0[0][i], rot.0[1][i], rot.0[2][i]), mb.point_jacobian(kin, l.body, &Vec3::cst(e)))
                    })
                    .collect();
                for (c, t) in tau.iter_mut().enumerate() {
                    let mut w = Vec3::zero();
                    for (r, j) in &cols {
                        w = w + r.cross(&(j[c] - o[c]));
                    }
                    *t += l.torque.dot(&w.scale(T::cst(0.5)));
                }
            }
        }
        for (c, f) in &self.generalized {
            tau[*c] += *f;
        }
    }
}

/// OpenSim `PointToPointSpring` (Simbody `TwoPointLinearSpring`): tension
/// `stiffness (d - rest_length)` along the line between the two points.
#[derive(Clone, Debug, PartialEq)]
pub struct PointToPointSpring {
    pub name: String,
    pub body1: usize,
    /// In the body frame of `body1`.
    pub point1: [f64; 3],
    pub body2: usize,
    pub point2: [f64; 3],
    pub stiffness: f64,
    pub rest_length: f64,
}

impl PointToPointSpring {
    /// Force on body 1 (ground frame; body 2 gets the opposite) and the two ground points.
    /// OpenSim's record values 0-2 are this force.
    pub fn force_on_body1<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>) -> (Vec3<T>, Vec3<T>, Vec3<T>) {
        let p1 = mb.point_position(kin, self.body1, &Vec3::cst(self.point1));
        let p2 = mb.point_position(kin, self.body2, &Vec3::cst(self.point2));
        let r = p2 - p1;
        if self.rest_length == 0.0 {
            // Zero rest length: the force is k r exactly. Going through the length would divide
            // by a distance that is near zero for a foot on its pedal, and lose the derivatives.
            return (r.scale(T::cst(self.stiffness)), p1, p2);
        }
        let d2 = r.dot(&r);
        if d2.re() == 0.0 {
            return (Vec3::zero(), p1, p2);
        }
        let d = d2.sqrt();
        let tension = (d - self.rest_length) * self.stiffness;
        (r.scale(tension / d), p1, p2)
    }
    pub fn apply<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>) -> AppliedForces<T> {
        let (f, p1, p2) = self.force_on_body1(mb, kin);
        let mut out = AppliedForces::none();
        out.push_load(self.body1, p1, f, Vec3::zero());
        out.push_load(self.body2, p2, -f, Vec3::zero());
        out
    }
}

/// OpenSim `PrescribedForce`: force, application point and torque as functions of time. A
/// group of functions acts only when all three are given (as OpenSim). The frame is
/// `frame` on `body`.
#[derive(Clone, Debug, PartialEq)]
pub struct PrescribedForce {
    pub name: String,
    pub body: usize,
    /// The frame the force acts in, in the body frame.
    pub frame: Transform<f64>,
    /// Point functions give ground coordinates (else frame coordinates).
    pub point_is_global: bool,
    /// Force and torque functions give ground components (else frame components).
    pub force_is_global: bool,
    pub force: Option<[Function1; 3]>,
    pub point: Option<[Function1; 3]>,
    pub torque: Option<[Function1; 3]>,
}

fn eval3<T: Real>(f: &[Function1; 3], t: T) -> Vec3<T> {
    Vec3::new(f[0].value(t), f[1].value(t), f[2].value(t))
}

impl PrescribedForce {
    /// Force, application point (ground) and torque (ground components) at time `t`; what is not
    /// prescribed is zero (the point then is the frame origin).
    pub fn values<T: Real>(&self, kin: &Kinematics<T>, t: T) -> (Vec3<T>, Vec3<T>, Vec3<T>) {
        let pose = kin.pose[self.body].compose(&Transform::lift(&self.frame));
        let to_ground = |v: Vec3<T>| if self.force_is_global { v } else { pose.rot.mul_vec(&v) };
        let force = self.force.as_ref().map_or(Vec3::zero(), |f| to_ground(eval3(f, t)));
        let torque = self.torque.as_ref().map_or(Vec3::zero(), |f| to_ground(eval3(f, t)));
        let point = match &self.point {
            None => pose.pos,
            Some(f) if self.point_is_global => eval3(f, t),
            Some(f) => pose.apply(&eval3(f, t)),
        };
        (force, point, torque)
    }
    pub fn apply<T: Real>(&self, kin: &Kinematics<T>, t: T) -> AppliedForces<T> {
        let (force, point, torque) = self.values(kin, t);
        let mut out = AppliedForces::none();
        out.push_load(self.body, point, force, torque);
        out
    }
}

/// OpenSim `CoordinateLimitForce`, in SI units (the reader converts OpenSim's degrees):
/// stiffness ramps in over `transition` beyond each limit (Simbody's quintic step), damping
/// scales with the same ramps.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateLimitForce {
    pub name: String,
    pub coordinate: usize,
    pub upper_limit: f64,
    pub upper_stiffness: f64,
    pub lower_limit: f64,
    pub lower_stiffness: f64,
    pub damping: f64,
    pub transition: f64,
}

/// Simbody `Function::Step`: `y0` for `x <= x0`, `y1` for `x >= x1`, quintic
/// `10 s^3 - 15 s^4 + 6 s^5` in between.
fn step<T: Real>(y0: f64, y1: f64, x0: f64, x1: f64, x: T) -> T {
    if x.re() <= x0 {
        return T::cst(y0);
    }
    if x.re() >= x1 {
        return T::cst(y1);
    }
    let s = (x - x0) / (x1 - x0);
    let s3 = s * s * s;
    s3 * (s * (s * 6.0 - 15.0) + 10.0) * (y1 - y0) + y0
}

impl CoordinateLimitForce {
    /// The generalised force at `q`, `qd` (OpenSim `calcLimitForce`).
    pub fn force<T: Real>(&self, q: T, qd: T) -> T {
        let k_up = step(0.0, self.upper_stiffness, self.upper_limit, self.upper_limit + self.transition, q);
        let k_low = step(self.lower_stiffness, 0.0, self.lower_limit - self.transition, self.lower_limit, q);
        let f_up = -k_up * (q - self.upper_limit);
        let f_low = k_low * (-q + self.lower_limit);
        let ramp = |k: T, k_max: f64| if k_max == 0.0 { T::zero() } else { k / k_max };
        let f_damp = -(ramp(k_up, self.upper_stiffness) + ramp(k_low, self.lower_stiffness)) * qd * self.damping;
        f_up + f_low + f_damp
    }
    pub fn apply<T: Real>(&self, q: &[T], qd: &[T]) -> AppliedForces<T> {
        AppliedForces { loads: vec![], generalized: vec![(self.coordinate, self.force(q[self.coordinate], qd[self.coordinate]))] }
    }
}

/// OpenSim `CoordinateActuator`: generalised force `optimal_force * control`. An OpenSim
/// `ActivationCoordinateActuator` is one with [`CoordinateActuator::activation`]: its force is
/// `optimal_force * a` with `a` its activation state, so [`ForceElement::apply`]'s `control` is
/// then that activation.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateActuator {
    pub name: String,
    pub coordinate: usize,
    pub optimal_force: f64,
    /// Control bounds (OpenSim `min_control`, `max_control`; infinite when not set). For an
    /// actuator with activation they bound the activation too.
    pub control_range: [f64; 2],
    pub activation: Option<ActuatorActivation>,
}

/// The first-order activation of an OpenSim `ActivationCoordinateActuator`:
/// `da/dt = (u - a) / time_constant` for control `u` (no clamping: the actuator is bidirectional).
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorActivation {
    pub time_constant: f64,
    /// The activation in the default state.
    pub default_activation: f64,
}

impl ActuatorActivation {
    pub fn rate<T: Real>(&self, control: T, activation: T) -> T {
        (control - activation) / T::cst(self.time_constant)
    }
}

/// OpenSim `PointActuator`: force `optimal_force * control` along the unit `direction`.
#[derive(Clone, Debug, PartialEq)]
pub struct PointActuator {
    pub name: String,
    pub body: usize,
    pub point: [f64; 3],
    pub point_is_global: bool,
    pub direction: [f64; 3],
    pub force_is_global: bool,
    pub optimal_force: f64,
    pub control_range: [f64; 2],
}

/// OpenSim `TorqueActuator`: torque `optimal_force * control` about the unit `axis` on body A,
/// the opposite on body B.
#[derive(Clone, Debug, PartialEq)]
pub struct TorqueActuator {
    pub name: String,
    pub body_a: usize,
    pub body_b: usize,
    pub axis: [f64; 3],
    /// The axis is in ground (else in body A's frame).
    pub torque_is_global: bool,
    pub optimal_force: f64,
    pub control_range: [f64; 2],
}

/// A sphere on one body against a half-space on another: the geometry of both contact models.
#[derive(Clone, Debug, PartialEq)]
pub struct SphereOnHalfSpace {
    pub sphere_body: usize,
    /// Sphere centre in its body frame.
    pub sphere_location: [f64; 3],
    pub radius: f64,
    pub half_space_body: usize,
    /// Half-space frame in its body frame; the solid is its +x side, its surface the x = 0 plane.
    pub half_space_frame: Transform<f64>,
}

/// Where and how fast a sphere meets a half-space (ground frame).
pub struct ContactKinematics<T> {
    /// Into the half-space's solid.
    pub normal: Vec3<T>,
    /// How deep the sphere reaches into the solid (negative when apart).
    pub depth: T,
    /// Halfway between the sphere's deepest point and the plane.
    pub point: Vec3<T>,
    /// Velocity of the sphere's body relative to the half-space's at `point`, along `normal`
    /// (the depth's rate) and tangential.
    pub normal_speed: T,
    pub tangential_velocity: Vec3<T>,
}

impl SphereOnHalfSpace {
    /// Where the sphere meets the half-space, with the contact point `shift * depth` along the
    /// normal from the midpoint of the overlap (0 for the midpoint).
    pub fn kinematics<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, shift: f64) -> ContactKinematics<T> {
        let centre = mb.point_position(kin, self.sphere_body, &Vec3::cst(self.sphere_location));
        let hs = kin.pose[self.half_space_body].compose(&Transform::lift(&self.half_space_frame));
        let normal = Vec3::new(hs.rot.0[0][0], hs.rot.0[1][0], hs.rot.0[2][0]);
        let depth = (centre - hs.pos).dot(&normal) + self.radius;
        let point = centre + normal.scale(T::cst(self.radius)) - normal.scale(depth * (0.5 - shift));
        relative_motion(mb, kin, [self.sphere_body, self.half_space_body], normal, depth, point)
    }

    /// Loads of a contact force on the half-space body at the contact point (the sphere body
    /// gets the opposite).
    fn loads<T: Real>(&self, force: Vec3<T>, point: Vec3<T>) -> AppliedForces<T> {
        contact_loads([self.sphere_body, self.half_space_body], force, point)
    }
}

/// Two spheres on two bodies (HuntCrossleyForce's sphere-sphere contact).
#[derive(Clone, Debug, PartialEq)]
pub struct SphereOnSphere {
    pub bodies: [usize; 2],
    /// Each centre in its body frame.
    pub centres: [[f64; 3]; 2],
    pub radii: [f64; 2],
}

impl SphereOnSphere {
    /// Normal from sphere 1's centre to sphere 2's; the overlap's midpoint on the line of
    /// centres, moved `shift * depth` along the normal.
    pub fn kinematics<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, shift: f64) -> ContactKinematics<T> {
        let c1 = mb.point_position(kin, self.bodies[0], &Vec3::cst(self.centres[0]));
        let c2 = mb.point_position(kin, self.bodies[1], &Vec3::cst(self.centres[1]));
        let d = c2 - c1;
        let distance = d.norm();
        let normal = d.scale(distance.recip());
        let depth = -distance + (self.radii[0] + self.radii[1]);
        let point = c1 + normal.scale(-depth * (0.5 - shift) + self.radii[0]);
        relative_motion(mb, kin, self.bodies, normal, depth, point)
    }
}

/// The geometry of a HuntCrossleyForce contact: surface 1 then surface 2 (surface 2's body is
/// pushed along the normal, surface 1's the other way).
#[derive(Clone, Debug, PartialEq)]
pub enum ContactPair {
    SphereHalfSpace(SphereOnHalfSpace),
    SphereSphere(SphereOnSphere),
}

impl ContactPair {
    pub fn bodies(&self) -> [usize; 2] {
        match self {
            ContactPair::SphereHalfSpace(g) => [g.sphere_body, g.half_space_body],
            ContactPair::SphereSphere(g) => g.bodies,
        }
    }
    /// Hertz's effective radius of curvature: the sphere's against a plane, `r1 r2 / (r1 + r2)`
    /// for two spheres.
    pub fn effective_radius(&self) -> f64 {
        match self {
            ContactPair::SphereHalfSpace(g) => g.radius,
            ContactPair::SphereSphere(g) => g.radii[0] * g.radii[1] / (g.radii[0] + g.radii[1]),
        }
    }
    pub fn kinematics<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, shift: f64) -> ContactKinematics<T> {
        match self {
            ContactPair::SphereHalfSpace(g) => g.kinematics(mb, kin, shift),
            ContactPair::SphereSphere(g) => g.kinematics(mb, kin, shift),
        }
    }
}

/// Velocity of surface 1's body relative to surface 2's at `point`, split along `normal`.
fn relative_motion<T: Real>(mb: &Multibody, kin: &Kinematics<T>, bodies: [usize; 2], normal: Vec3<T>, depth: T, point: Vec3<T>) -> ContactKinematics<T> {
    let station = |b: usize| kin.pose[b].inverse().apply(&point);
    let v = mb.point_velocity(kin, bodies[0], &station(bodies[0])) - mb.point_velocity(kin, bodies[1], &station(bodies[1]));
    let normal_speed = v.dot(&normal);
    let tangential_velocity = v - normal.scale(normal_speed);
    ContactKinematics { normal, depth, point, normal_speed, tangential_velocity }
}

/// `force` on surface 2's body at `point`, its opposite on surface 1's.
fn contact_loads<T: Real>(bodies: [usize; 2], force: Vec3<T>, point: Vec3<T>) -> AppliedForces<T> {
    let mut out = AppliedForces::none();
    out.push_load(bodies[0], point, -force, Vec3::zero());
    out.push_load(bodies[1], point, force, Vec3::zero());
    out
}

/// Stribeck-like friction of both contact models: per unit normal force,
/// `min(v/v_t, 1) (mu_d + 2 (mu_s - mu_d) / (1 + (v/v_t)^2)) + mu_v v` at slip speed `v`.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactFriction {
    pub static_friction: f64,
    pub dynamic_friction: f64,
    pub viscous_friction: f64,
    pub transition_velocity: f64,
    /// `None`: OpenSim's law, whose `min(v/v_t, 1)` has a kink at the transition velocity.
    /// `Some(e)`: the kink rounded, `min` replaced by `(x + 1 - sqrt((x - 1)^2 + e^2)) / 2`
    /// (at most `e / 2` below it, at `x = 1`), so that exact Newton steps see a smooth force.
    pub kink_smoothing: Option<f64>,
}

impl ContactFriction {
    /// The coefficients of a contact between two surfaces that carry their own (Simbody's
    /// HuntCrossleyForce): each the harmonic mean `2 a b / (a + b)` of the two, 0 when both are 0.
    pub fn combined(a: [f64; 3], b: [f64; 3], transition_velocity: f64) -> ContactFriction {
        let mean = |x: f64, y: f64| if x != 0.0 || y != 0.0 { 2.0 * x * y / (x + y) } else { 0.0 };
        ContactFriction {
            static_friction: mean(a[0], b[0]),
            dynamic_friction: mean(a[1], b[1]),
            viscous_friction: mean(a[2], b[2]),
            transition_velocity,
            kink_smoothing: None,
        }
    }
    pub fn coefficient<T: Real>(&self, slip_speed: T) -> T {
        let vrel = slip_speed / self.transition_velocity;
        let sat = match self.kink_smoothing {
            None => {
                if vrel.re() < 1.0 {
                    vrel
                } else {
                    T::one()
                }
            }
            Some(e) => ((vrel + 1.0) - ((vrel - 1.0) * (vrel - 1.0) + e * e).sqrt()) * 0.5,
        };
        let mu = self.dynamic_friction;
        sat * ((vrel * vrel + 1.0).recip() * ((self.static_friction - mu) * 2.0) + mu) + slip_speed * self.viscous_friction
    }
}

/// OpenSim `SmoothSphereHalfSpaceForce` (Simbody's, Serrancoli et al. 2019): smoothed Hertz
/// normal force with Hunt-Crossley dissipation and smoothed Stribeck friction.
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothSphereHalfSpaceForce {
    pub name: String,
    pub geometry: SphereOnHalfSpace,
    pub stiffness: f64,
    pub dissipation: f64,
    pub friction: ContactFriction,
    pub constant_contact_force: f64,
    pub hertz_smoothing: f64,
    pub hunt_crossley_smoothing: f64,
}

impl SmoothSphereHalfSpaceForce {
    /// Force on the half-space body at the contact point (ground frame; the sphere body gets
    /// the opposite), and the contact point.
    pub fn contact<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>) -> (Vec3<T>, Vec3<T>) {
        let ContactKinematics { normal, depth: indentation, point, normal_speed: vn, tangential_velocity: vt } = self.geometry.kinematics(mb, kin, 0.0);
        let cf = self.constant_contact_force;
        let k = 0.5 * self.stiffness.powf(2.0 / 3.0);
        let radius = self.geometry.radius;
        let fh_pos = ((indentation * indentation + cf).sqrt()).powf(1.5) * ((4.0 / 3.0) * k * (radius * k).sqrt());
        let fh = fh_pos * ((indentation * self.hertz_smoothing).tanh() * 0.5 + 0.5);
        let c = self.dissipation;
        let fhc_pos = fh * (vn * (1.5 * c) + 1.0);
        let fhc = fhc_pos * (((vn + 2.0 / (3.0 * c)) * self.hunt_crossley_smoothing).tanh() * 0.5 + 0.5);
        let vslip = (vt.dot(&vt) + cf).sqrt();
        let ff = fhc * self.friction.coefficient(vslip);
        (normal.scale(fhc) + vt.scale(ff / vslip), point)
    }
    pub fn apply<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>) -> AppliedForces<T> {
        let (f, p) = self.contact(mb, kin);
        self.geometry.loads(f, p)
    }
}

/// OpenSim `HuntCrossleyForce` (Simbody's, Hunt & Crossley 1975 with Hertz contact): every pair
/// of its spheres and half-spaces on different bodies is a [`HuntCrossleyContact`].
#[derive(Clone, Debug, PartialEq)]
pub struct HuntCrossleyForce {
    pub name: String,
    pub contacts: Vec<HuntCrossleyContact>,
}

/// One contact of a [`HuntCrossleyForce`], each surface with the parameters its parameter set
/// gives it. With `k_i = stiffness_i^(2/3)`, `s = k2 / (k1 + k2)`: normal force
/// `fH (1 + 3/2 c v_n)` with `fH = 4/3 k d sqrt(R k d)`, `k = k1 s`, `c = c1 s + c2 (1 - s)`,
/// depth `d > 0` and effective radius `R`, at the overlap's midpoint moved `(1/2 - s) d` along
/// the normal (toward the softer surface's undeformed side), plus [`ContactFriction`] against the
/// slip (its coefficients combined by [`ContactFriction::combined`]). No force when `d <= 0`
/// or the normal force would pull. Not smooth: for simulations and comparisons; optimisation
/// wants [`SmoothSphereHalfSpaceForce`].
#[derive(Clone, Debug, PartialEq)]
pub struct HuntCrossleyContact {
    pub geometry: ContactPair,
    pub stiffness: [f64; 2],
    pub dissipation: [f64; 2],
    pub friction: ContactFriction,
}

impl HuntCrossleyContact {
    /// Force on surface 2's body at the contact point (ground frame; surface 1's body gets the
    /// opposite), and the contact point; `None` out of contact.
    pub fn contact<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>) -> Option<(Vec3<T>, Vec3<T>)> {
        let [k1, k2] = self.stiffness.map(|k| k.powf(2.0 / 3.0));
        if !(k1 + k2 > 0.0) {
            return None;
        }
        let s = k2 / (k1 + k2);
        let ContactKinematics { normal, depth, point, normal_speed: vn, tangential_velocity: vt } = self.geometry.kinematics(mb, kin, 0.5 - s);
        // Two sphere centres in one place have no normal: Simbody's force is not finite there.
        if depth.re() <= 0.0 || !normal.dot(&normal).re().is_finite() {
            return None;
        }
        let (k, c) = (k1 * s, self.dissipation[0] * s + self.dissipation[1] * (1.0 - s));
        let fh = depth * (4.0 / 3.0 * k) * (depth * (self.geometry.effective_radius() * k)).sqrt();
        let f = fh * (vn * (1.5 * c) + 1.0);
        if f.re() <= 0.0 {
            return None;
        }
        let vslip = vt.dot(&vt).sqrt();
        let friction = if vslip.re() != 0.0 { vt.scale(f * self.friction.coefficient(vslip) / vslip) } else { Vec3::zero() };
        Some((normal.scale(f) + friction, point))
    }
}

impl HuntCrossleyForce {
    pub fn apply<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>) -> AppliedForces<T> {
        let mut out = AppliedForces::none();
        for c in &self.contacts {
            if let Some((f, p)) = c.contact(mb, kin) {
                out.loads.extend(contact_loads(c.geometry.bodies(), f, p).loads);
            }
        }
        out
    }
    /// Every body a contact of this force acts on.
    pub fn bodies(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self.contacts.iter().flat_map(|c| c.geometry.bodies()).collect();
        v.sort_unstable();
        v.dedup();
        v
    }
}

/// OpenSim `PathSpring`: tension `stiffness * max(L - resting_length, 0) * (1 + dissipation *
/// dL/dt)` along its path (shortening it), as generalised forces `-T dL/dq`.
#[derive(Clone, Debug, PartialEq)]
pub struct PathSpring {
    pub name: String,
    pub path: GeometryPath,
    pub resting_length: f64,
    pub stiffness: f64,
    pub dissipation: f64,
}

impl PathSpring {
    pub fn tension<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T], qd: &[T]) -> T {
        let at = self.path.at(mb, kin, q);
        let stretch = at.length() - self.resting_length;
        let stretch = if stretch.re() > 0.0 { stretch } else { T::zero() };
        stretch * self.stiffness * (at.lengthening_speed(qd) * self.dissipation + 1.0)
    }
}

/// OpenSim `PathActuator`: tension `optimal_force * control` along its path.
#[derive(Clone, Debug, PartialEq)]
pub struct PathActuator {
    pub name: String,
    pub path: GeometryPath,
    pub optimal_force: f64,
    pub control_range: [f64; 2],
}

/// Generalised forces `-tension dL/dq` of a path.
fn path_tension<T: Real>(path: &GeometryPath, mb: &Multibody, kin: &Kinematics<T>, q: &[T], tension: T) -> AppliedForces<T> {
    let gradient = path.length_gradient(mb, kin, q);
    AppliedForces { loads: vec![], generalized: path.coordinates_spanned(mb).into_iter().map(|c| (c, -(tension * gradient[c]))).collect() }
}

/// OpenSim `ExpressionBasedCoordinateForce`: a generalised force on one coordinate given by an
/// expression of its value `q` and speed `qdot` (see [`Expression`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ExpressionCoordinateForce {
    pub name: String,
    pub coordinate: usize,
    /// As written in the file.
    pub text: String,
    /// Of the variables `q`, `qdot`.
    pub expression: Expression,
}

/// OpenSim `BushingForce` (Simbody's LinearBushing): frame M (on body 2) against frame F (on
/// body 1), deflections `q` = the body-fixed X-Y-Z angles of M in F and the position of M's
/// origin in F, their rates `qdot` (angles' rates from M's angular velocity in F; the position's
/// derivative in F); generalised bushing force `f = -(k q + d qdot)` per component, applied as
/// the moment `N(q)^T f_rot` on M (N maps M's angular velocity in M to the angles' rates) and
/// the force `f_trans` (in F) at M's origin, the opposite on body 1.
#[derive(Clone, Debug, PartialEq)]
pub struct BushingForce {
    pub name: String,
    /// (body, frame in that body) of F (body 1) and of M (body 2).
    pub frames: [(usize, Transform<f64>); 2],
    pub rotational_stiffness: [f64; 3],
    pub translational_stiffness: [f64; 3],
    pub rotational_damping: [f64; 3],
    pub translational_damping: [f64; 3],
}

impl BushingForce {
    /// The deflections `q` and their rates (rotations first).
    pub fn deflection<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>) -> ([T; 6], [T; 6]) {
        let [(b1, f1), (b2, f2)] = &self.frames;
        let (b1, b2) = (*b1, *b2);
        let (xf, xm) = self.frames_in_ground(kin);
        let r = xf.rot.transpose().mul_mat(&xm.rot).0;
        let p = xf.rot.transpose().mul_vec(&(xm.pos - xf.pos));
        // R_FM = Rx(q0) Ry(q1) Rz(q2).
        let q = [(-r[1][2]).atan2(r[2][2]), r[0][2].asin(), (-r[0][1]).atan2(r[0][0])];
        let w = xm.rot.transpose().mul_vec(&(kin.omega[b2] - kin.omega[b1]));
        let (s1, c1, s2, c2) = (q[1].sin(), q[1].cos(), q[2].sin(), q[2].cos());
        let qd_rot = [(c2 * w.0[0] - s2 * w.0[1]) / c1, s2 * w.0[0] + c2 * w.0[1], w.0[2] - s1 * (c2 * w.0[0] - s2 * w.0[1]) / c1];
        let v_m = mb.point_velocity(kin, b2, &Vec3::cst(f2.pos.0));
        let v_f = mb.point_velocity(kin, b1, &Vec3::cst(f1.pos.0));
        let pd = xf.rot.transpose().mul_vec(&(v_m - v_f - kin.omega[b1].cross(&(xm.pos - xf.pos))));
        ([q[0], q[1], q[2], p.0[0], p.0[1], p.0[2]], [qd_rot[0], qd_rot[1], qd_rot[2], pd.0[0], pd.0[1], pd.0[2]])
    }

    pub fn apply<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>) -> AppliedForces<T> {
        let (q, qd) = self.deflection(mb, kin);
        let k: Vec<f64> = self.rotational_stiffness.iter().chain(&self.translational_stiffness).copied().collect();
        let d: Vec<f64> = self.rotational_damping.iter().chain(&self.translational_damping).copied().collect();
        let f: Vec<T> = (0..6).map(|i| -(q[i] * k[i] + qd[i] * d[i])).collect();
        let (s1, c1, s2, c2) = (q[1].sin(), q[1].cos(), q[2].sin(), q[2].cos());
        // N^T f_rot, N as in `deflection`.
        let m_m = Vec3::new(
            c2 / c1 * f[0] + s2 * f[1] - s1 * c2 / c1 * f[2],
            -s2 / c1 * f[0] + c2 * f[1] + s1 * s2 / c1 * f[2],
            f[2],
        );
        let (xf, xm) = self.frames_in_ground(kin);
        let moment = xm.rot.mul_vec(&m_m);
        let force = xf.rot.mul_vec(&Vec3::new(f[3], f[4], f[5]));
        let mut out = AppliedForces::none();
        out.push_load(self.frames[1].0, xm.pos, force, moment);
        out.push_load(self.frames[0].0, xm.pos, -force, -moment);
        out
    }

    /// Frames F and M in ground.
    fn frames_in_ground<T: Real>(&self, kin: &Kinematics<T>) -> (Transform<T>, Transform<T>) {
        let [(b1, f1), (b2, f2)] = &self.frames;
        (kin.pose[*b1].compose_const(f1), kin.pose[*b2].compose_const(f2))
    }
}

/// A force element of a model.
#[derive(Clone, Debug, PartialEq)]
pub enum ForceElement {
    PointToPointSpring(PointToPointSpring),
    PrescribedForce(PrescribedForce),
    CoordinateLimitForce(CoordinateLimitForce),
    CoordinateActuator(CoordinateActuator),
    PointActuator(PointActuator),
    TorqueActuator(TorqueActuator),
    SmoothSphereHalfSpaceForce(SmoothSphereHalfSpaceForce),
    HuntCrossleyForce(HuntCrossleyForce),
    PathSpring(PathSpring),
    PathActuator(PathActuator),
    ExpressionBasedCoordinateForce(ExpressionCoordinateForce),
    BushingForce(BushingForce),
}

impl ForceElement {
    pub fn name(&self) -> &str {
        match self {
            ForceElement::PointToPointSpring(f) => &f.name,
            ForceElement::PrescribedForce(f) => &f.name,
            ForceElement::CoordinateLimitForce(f) => &f.name,
            ForceElement::CoordinateActuator(f) => &f.name,
            ForceElement::PointActuator(f) => &f.name,
            ForceElement::TorqueActuator(f) => &f.name,
            ForceElement::SmoothSphereHalfSpaceForce(f) => &f.name,
            ForceElement::HuntCrossleyForce(f) => &f.name,
            ForceElement::PathSpring(f) => &f.name,
            ForceElement::PathActuator(f) => &f.name,
            ForceElement::ExpressionBasedCoordinateForce(f) => &f.name,
            ForceElement::BushingForce(f) => &f.name,
        }
    }

    /// True for elements driven by a control (OpenSim actuators other than muscles).
    pub fn is_actuator(&self) -> bool {
        matches!(self, ForceElement::CoordinateActuator(_) | ForceElement::PointActuator(_) | ForceElement::TorqueActuator(_) | ForceElement::PathActuator(_))
    }

    /// The element's effect at time `t` with `control` (ignored by passive elements). `kin`
    /// must hold the velocities when the element depends on them (contact).
    pub fn apply<T: Real>(&self, mb: &Multibody, kin: &Kinematics<T>, q: &[T], qd: &[T], t: T, control: T) -> AppliedForces<T> {
        match self {
            ForceElement::PointToPointSpring(f) => f.apply(mb, kin),
            ForceElement::PrescribedForce(f) => f.apply(kin, t),
            ForceElement::CoordinateLimitForce(f) => f.apply(q, qd),
            ForceElement::CoordinateActuator(a) => {
                AppliedForces { loads: vec![], generalized: vec![(a.coordinate, control * a.optimal_force)] }
            }
            ForceElement::PointActuator(a) => {
                let pose = kin.pose[a.body];
                let n = (a.direction.iter().map(|v| v * v).sum::<f64>()).sqrt();
                let dir = if n > 0.0 { a.direction.map(|v| v / n) } else { [0.0; 3] };
                let mut f = Vec3::cst(dir).scale(control * a.optimal_force);
                if !a.force_is_global {
                    f = pose.rot.mul_vec(&f);
                }
                let p = if a.point_is_global { Vec3::cst(a.point) } else { pose.apply(&Vec3::cst(a.point)) };
                let mut out = AppliedForces::none();
                out.push_load(a.body, p, f, Vec3::zero());
                out
            }
            ForceElement::TorqueActuator(a) => {
                let n = (a.axis.iter().map(|v| v * v).sum::<f64>()).sqrt();
                let axis = if n > 0.0 { a.axis.map(|v| v / n) } else { [0.0; 3] };
                let mut tq = Vec3::cst(axis).scale(control * a.optimal_force);
                if !a.torque_is_global {
                    tq = kin.pose[a.body_a].rot.mul_vec(&tq);
                }
                let mut out = AppliedForces::none();
                out.push_load(a.body_a, kin.pose[a.body_a].pos, Vec3::zero(), tq);
                out.push_load(a.body_b, kin.pose[a.body_b].pos, Vec3::zero(), -tq);
                out
            }
            ForceElement::SmoothSphereHalfSpaceForce(f) => f.apply(mb, kin),
            ForceElement::HuntCrossleyForce(f) => f.apply(mb, kin),
            ForceElement::PathSpring(f) => path_tension(&f.path, mb, kin, q, f.tension(mb, kin, q, qd)),
            ForceElement::PathActuator(a) => path_tension(&a.path, mb, kin, q, control * a.optimal_force),
            ForceElement::ExpressionBasedCoordinateForce(f) => {
                AppliedForces { loads: vec![], generalized: vec![(f.coordinate, f.expression.eval(&[q[f.coordinate], qd[f.coordinate]]))] }
            }
            ForceElement::BushingForce(f) => f.apply(mb, kin),
        }
    }

    /// Bodies and coordinates must exist.
    pub fn validate(&self, mb: &Multibody) -> Result<(), String> {
        let nb = mb.bodies.len();
        let nq = mb.nq();
        let (bodies, coords): (Vec<usize>, Vec<usize>) = match self {
            ForceElement::PointToPointSpring(f) => (vec![f.body1, f.body2], vec![]),
            ForceElement::PrescribedForce(f) => (vec![f.body], vec![]),
            ForceElement::CoordinateLimitForce(f) => (vec![], vec![f.coordinate]),
            ForceElement::ExpressionBasedCoordinateForce(f) => (vec![], vec![f.coordinate]),
            ForceElement::BushingForce(f) => (vec![f.frames[0].0, f.frames[1].0], vec![]),
            ForceElement::CoordinateActuator(a) => (vec![], vec![a.coordinate]),
            ForceElement::PointActuator(a) => (vec![a.body], vec![]),
            ForceElement::TorqueActuator(a) => (vec![a.body_a, a.body_b], vec![]),
            ForceElement::SmoothSphereHalfSpaceForce(SmoothSphereHalfSpaceForce { geometry: g, .. }) => (vec![g.sphere_body, g.half_space_body], vec![]),
            ForceElement::HuntCrossleyForce(f) => (f.bodies(), vec![]),
            ForceElement::PathSpring(PathSpring { path, .. }) | ForceElement::PathActuator(PathActuator { path, .. }) => (path.points.iter().map(|p| p.body).collect(), vec![]),
        };
        if let Some(b) = bodies.iter().find(|&&b| b >= nb) {
            return Err(format!("force '{}': body index {b} does not exist ({nb} bodies)", self.name()));
        }
        if let Some(c) = coords.iter().find(|&&c| c >= nq) {
            return Err(format!("force '{}': coordinate index {c} does not exist ({nq} coordinates)", self.name()));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limit_force_steps() {
        let f = CoordinateLimitForce {
            name: "lim".into(),
            coordinate: 0,
            upper_limit: 1.0,
            upper_stiffness: 10.0,
            lower_limit: -1.0,
            lower_stiffness: 20.0,
            damping: 0.5,
            transition: 0.1,
        };
        assert_eq!(f.force(0.0, 0.0), 0.0);
        // Full stiffness beyond the transition.
        assert!((f.force(1.2, 0.0) + 10.0 * 0.2).abs() < 1e-12);
        assert!((f.force(-1.3, 0.0) - 20.0 * 0.3).abs() < 1e-12);
        assert!((f.force(1.2, 2.0) - (-2.0 - 0.5 * 2.0)).abs() < 1e-12);
        // Half way through the transition the step is 1/2.
        assert!((f.force(1.05, 0.0) + 5.0 * 0.05).abs() < 1e-12);
    }
}
