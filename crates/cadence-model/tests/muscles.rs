//! Muscle checks: DeGroote-Fregly 2016 curves and whole-muscle outputs against OpenSim 4.6
//! (fixtures from tools/reference/degroote_curves.py), key points of the curves, rigid vs
//! compliant and explicit vs implicit consistency, exact derivatives against finite
//! differences; activation dynamics; muscle paths (length, speed, moment arms, loads).

mod common;

use cadence_model::activation::{activation_derivative, first_order_activation_derivative, ActivationDynamics};
use cadence_model::function::Function1;
use cadence_model::multibody::{joints, Body, Motion, Multibody, GROUND};
use cadence_model::muscle::{CurveSet, DeGrooteFregly2016, MuscleOutput};
use cadence_model::path::{GeometryPath, PathPoint};
use cadence_model::spatial::Transform;
use cadence_model::{Dual, HyperDual, Real};

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures");

fn read_csv(name: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(format!("{FIXTURES}/{name}")).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines.filter(|l| !l.trim().is_empty()).map(|l| l.split(',').map(str::to_string).collect()).collect();
    (header, rows)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

// ---------------------------------------------------------------------------------------------
// Curves against OpenSim 4.6

#[test]
fn curves_match_opensim_4_6() {
    let (_, rows) = read_csv("degroote_curves.csv");
    assert!(rows.len() > 400);
    let mut m = DeGrooteFregly2016::new("curves", 1.0, 1.0, 1.0, 0.0);
    let mut worst: f64 = 0.0;
    for r in &rows {
        let (p, x, y): (f64, f64, f64) = (r[1].parse().unwrap(), r[2].parse().unwrap(), r[3].parse().unwrap());
        let ours = match r[0].as_str() {
            "active_force_length" => {
                m.active_force_width_scale = p;
                m.active_force_length(x)
            }
            "active_force_length_derivative" => {
                m.active_force_width_scale = p;
                m.active_force_length(Dual::new(x, 1.0)).du
            }
            "passive_force_length" => {
                m.passive_fiber_strain_at_one_norm_force = p;
                m.passive_force_length(x)
            }
            "passive_force_length_derivative" => {
                m.passive_fiber_strain_at_one_norm_force = p;
                m.passive_force_length(Dual::new(x, 1.0)).du
            }
            "force_velocity" => m.force_velocity(x),
            "force_velocity_inverse" => m.force_velocity_inverse(x),
            "tendon_force_length" => {
                m.tendon_strain_at_one_norm_force = p;
                m.tendon_force_length(x)
            }
            "tendon_force_length_derivative" => {
                m.tendon_strain_at_one_norm_force = p;
                m.tendon_force_length(Dual::new(x, 1.0)).du
            }
            "tendon_force_length_inverse" => {
                m.tendon_strain_at_one_norm_force = p;
                m.tendon_force_length_inverse(x)
            }
            other => panic!("unknown curve {other}"),
        };
        worst = worst.max((ours - y).abs() / (1.0 + y.abs()));
        assert!(close(ours, y, 1e-10), "{}({x}; {p}) = {ours}, OpenSim {y}", r[0]);
    }
    eprintln!("worst relative difference to OpenSim over {} curve values: {worst:e}", rows.len());
}

#[test]
fn muscle_states_match_opensim_4_6() {
    let (h, rows) = read_csv("degroote_states.csv");
    let col = |name: &str| h.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"));
    assert_eq!(rows.len(), 25);
    for r in &rows {
        let v = |name: &str| -> f64 { r[col(name)].parse().unwrap() };
        let mut m = DeGrooteFregly2016::new("m", 800.0, 0.09, 0.25, 0.25);
        m.fiber_damping = v("fiber_damping");
        m.validate().unwrap();
        let (e, a, lmt, vmt, ft, dft) = (
            v("excitation"),
            v("activation"),
            v("mt_length"),
            v("mt_velocity"),
            v("normalized_tendon_force"),
            v("normalized_tendon_force_derivative"),
        );
        let mode = r[0].as_str();
        let out: MuscleOutput<f64> = match mode {
            "rigid" => m.tendon_force_rigid(a, lmt, vmt),
            "implicit" => m.compliant_implicit(a, lmt, vmt, ft, dft),
            "explicit" => m.compliant_explicit(a, lmt, vmt, ft),
            other => panic!("unknown mode {other}"),
        };
        let checks = [
            ("tendon_force", out.tendon_force),
            ("tendon_length", out.tendon_length),
            ("fiber_length", out.fiber_length),
            ("fiber_velocity", out.fiber_velocity),
            ("pennation_angle", out.pennation_angle),
            ("active_fiber_force", out.active_fiber_force),
            ("passive_elastic_force", out.passive_fiber_force),
            ("passive_damping_force", out.damping_fiber_force),
            // OpenSim's residual is tendon force minus fibre force along the tendon, in newtons.
            // OpenSim 4.6 returns the normalized residual f_t - (fibre force along tendon) / F_max.
            ("equilibrium_residual", if mode == "implicit" { -out.equilibrium_residual } else { 0.0 }),
            (
                "explicit_tendon_force_derivative",
                if mode == "explicit" { out.normalized_tendon_force_derivative } else { 0.0 },
            ),
            ("activation_derivative", activation_derivative(e, a, 0.015, 0.060, 0.1)),
        ];
        for (name, ours) in checks {
            let theirs = v(name);
            assert!(close(ours, theirs, 1e-10), "{mode} row {r:?}: {name} = {ours}, OpenSim {theirs}");
        }
        if mode == "explicit" {
            assert!(out.equilibrium_residual.abs() < 1e-12);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Key points of the curves

#[test]
fn curves_pass_through_their_key_points() {
    let m = DeGrooteFregly2016::new("m", 1.0, 1.0, 1.0, 0.0);
    // OpenSim constants: fL(1) = 1 is the maximum, fV(0) = 1, fV(-1) = 0, f_T(1) = 0.
    assert!((m.active_force_length(1.0) - 1.0).abs() < 1e-14);
    let peak = (0..=2000).map(|i| 0.5 + i as f64 * 0.0005).map(|l| m.active_force_length(l)).fold(0.0, f64::max);
    // The sum of three Gaussians peaks slightly above 1, a little past l = 1.
    assert!(peak < 1.0 + 2e-3, "peak {peak}");
    assert!((m.force_velocity(0.0) - 1.0).abs() < 1e-14);
    assert!(m.force_velocity(-1.0).abs() < 1e-14);
    assert!(m.force_velocity(1.0) > 1.7 && m.force_velocity(1.0) < 1.8); // eccentric plateau ~1.79
    assert!(m.tendon_force_length(1.0).abs() < 1e-14);
    assert!((m.tendon_force_length(1.0 + m.tendon_strain_at_one_norm_force) - 1.0).abs() < 1e-13);
    assert!((m.kt() - 6f64.ln() / 0.049).abs() < 1e-12);
    // Passive curve: zero at l = 0.2, one at l = 1 + e0.
    assert!(m.passive_force_length(0.2).abs() < 1e-15);
    assert!((m.passive_force_length(1.6) - 1.0).abs() < 1e-14);
    for x in [-0.9, -0.3, 0.0, 0.4, 0.95] {
        assert!((m.force_velocity_inverse(m.force_velocity(x)) - x).abs() < 1e-12);
    }
    for f in [0.0, 0.3, 1.0, 2.5] {
        assert!((m.tendon_force_length(m.tendon_force_length_inverse(f)) - f).abs() < 1e-12);
    }

    // Published constants: f_T(1) = 0.2 e^{35 (1 - 0.995)} - 0.25 with kT = 35.
    let mut p = DeGrooteFregly2016::new("p", 1.0, 1.0, 1.0, 0.0);
    p.curves = CurveSet::DeGroote2016;
    p.set_kt(35.0);
    assert!((p.kt() - 35.0).abs() < 1e-12);
    let ft1 = 0.2 * (35.0f64 * 0.005).exp() - 0.25;
    assert!((p.tendon_force_length(1.0) - ft1).abs() < 1e-14 && ft1 < -0.011 && ft1 > -0.012);
    assert!(p.passive_force_length(1.0).abs() < 1e-15);
    assert!((p.active_force_length(1.0) - 1.0).abs() < 1e-3);
    assert!(p.force_velocity(0.0) > 0.99 && p.force_velocity(0.0) < 1.01);
    // As published the curve misses (-1, 0) slightly, which is why OpenSim re-solved d1, d4.
    let fv_min = p.force_velocity(-1.0);
    assert!(fv_min > 0.010 && fv_min < 0.011, "{fv_min}");
    // Ignoring passive force
    let mut q = m.clone();
    q.ignore_passive_fiber_force = true;
    assert_eq!(q.passive_force_length(1.5), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Consistency between the formulations

fn example_muscle(damping: f64) -> DeGrooteFregly2016 {
    let mut m = DeGrooteFregly2016::new("vasti", 5000.0, 0.099, 0.13, 0.05);
    m.fiber_damping = damping;
    m
}

#[test]
fn very_stiff_compliant_tendon_matches_rigid_tendon() {
    let mut m = example_muscle(0.01);
    m.tendon_strain_at_one_norm_force = 1e-7;
    for (a, lmt, vmt) in [(0.5, 0.23, 0.0), (0.9, 0.24, -0.3), (0.2, 0.21, 0.4), (1.0, 0.245, 0.1)] {
        let rigid = m.tendon_force_rigid(a, lmt, vmt);
        let ft = m.equilibrium_normalized_tendon_force(a, lmt, vmt).unwrap();
        let comp = m.compliant_implicit(a, lmt, vmt, ft, 0.0);
        assert!(comp.equilibrium_residual.abs() < 1e-10);
        assert!(
            (comp.normalized_tendon_force - rigid.normalized_tendon_force).abs() < 1e-4,
            "a {a}: compliant {} rigid {}",
            comp.normalized_tendon_force,
            rigid.normalized_tendon_force
        );
        assert!((comp.fiber_length - rigid.fiber_length).abs() < 1e-6);
        assert!((comp.fiber_velocity - rigid.fiber_velocity).abs() < 1e-6 * (1.0 + vmt.abs()));
        // Rigid outputs are self-consistent.
        assert_eq!(rigid.equilibrium_residual, 0.0);
        assert!((rigid.tendon_force - rigid.fiber_force_along_tendon).abs() < 1e-9);
        assert!(
            (rigid.fiber_force - rigid.active_fiber_force - rigid.passive_fiber_force - rigid.damping_fiber_force)
                .abs()
                < 1e-9
        );
    }
}

#[test]
fn explicit_derivative_zeroes_the_implicit_residual() {
    for damping in [0.0, 0.01, 0.1] {
        let m = example_muscle(damping);
        for (a, lmt, vmt, scale) in
            [(0.5, 0.23, 0.0, 1.05), (0.9, 0.24, -0.3, 0.9), (0.2, 0.21, 0.4, 1.2), (0.05, 0.245, 0.1, 0.97)]
        {
            // Near equilibrium, so the fibre velocity stays in the physiological range.
            let ft = scale * m.equilibrium_normalized_tendon_force(a, lmt, vmt).unwrap();
            let ex = m.compliant_explicit(a, lmt, vmt, ft);
            assert!(ex.normalized_fiber_velocity.abs() < 1.5, "{}", ex.normalized_fiber_velocity);
            let im = m.compliant_implicit(a, lmt, vmt, ft, ex.normalized_tendon_force_derivative);
            assert!(im.equilibrium_residual.abs() < 1e-12, "damping {damping}: residual {}", im.equilibrium_residual);
            assert!(
                (im.fiber_velocity - ex.fiber_velocity).abs() < 1e-12,
                "damping {damping}: {} vs {}",
                im.fiber_velocity,
                ex.fiber_velocity
            );
            assert!((im.tendon_velocity - ex.tendon_velocity).abs() < 1e-12);
        }
    }
}

#[test]
fn equilibrium_search_reports_failure_instead_of_panicking() {
    let m = example_muscle(0.0);
    // Far too short: even zero tendon force leaves the fibre compressed past any equilibrium.
    let e = m.equilibrium_normalized_tendon_force(0.5, -1.0, 0.0).unwrap_err();
    assert!(e.contains("vasti"), "{e}");
    // NaN input gives NaN output, not a panic.
    assert!(m.compliant_explicit(f64::NAN, 0.23, 0.0, 0.5).normalized_tendon_force_derivative.is_nan());
}

// ---------------------------------------------------------------------------------------------
// Exact derivatives against finite differences

/// Check first (Dual) and second (HyperDual) derivatives of a scalar expression in `x`.
macro_rules! check_scalar {
    ($x:ident => $e:expr, $x0:expr) => {{
        let f = |$x: f64| -> f64 { $e };
        let fd = |$x: Dual<f64>| -> Dual<f64> { $e };
        let fh = |$x: HyperDual| -> HyperDual { $e };
        let x0: f64 = $x0;
        let h = 1e-5 * (1.0 + x0.abs());
        let d_fd = (f(x0 + h) - f(x0 - h)) / (2.0 * h);
        let d = fd(Dual::new(x0, 1.0)).du;
        assert!((d - d_fd).abs() < 1e-6 * (1.0 + d.abs()), "{}: d/dx at {x0}: dual {d}, fd {d_fd}", stringify!($e));
        let dd_fd = (fd(Dual::new(x0 + h, 1.0)).du - fd(Dual::new(x0 - h, 1.0)).du) / (2.0 * h);
        let hv = fh(HyperDual::seed(x0, 1.0, 1.0));
        assert!((hv.d1() - d).abs() < 1e-12 * (1.0 + d.abs()));
        assert!(
            (hv.d12() - dd_fd).abs() < 1e-5 * (1.0 + dd_fd.abs()),
            "{}: d2/dx2 at {x0}: {} vs {dd_fd}",
            stringify!($e),
            hv.d12()
        );
    }};
}

#[test]
fn curve_derivatives_are_exact() {
    let m = DeGrooteFregly2016::new("m", 1.0, 1.0, 1.0, 0.0);
    let mut w = m.clone();
    w.active_force_width_scale = 1.4;
    for l in [0.45, 0.8, 1.0, 1.2, 1.55] {
        check_scalar!(x => m.active_force_length(x), l);
        check_scalar!(x => w.active_force_length(x), l);
        check_scalar!(x => m.passive_force_length(x), l);
    }
    for v in [-0.95, -0.5, -0.05, 0.0, 0.3, 0.9] {
        check_scalar!(x => m.force_velocity(x), v);
    }
    for f in [0.05, 0.5, 1.0, 1.6] {
        check_scalar!(x => m.force_velocity_inverse(x), f);
    }
    for lt in [0.99, 1.0, 1.03, 1.06] {
        check_scalar!(x => m.tendon_force_length(x), lt);
    }
    for f in [0.0, 0.2, 1.0, 3.0] {
        check_scalar!(x => m.tendon_force_length_inverse(x), f);
    }
    check_scalar!(x => activation_derivative(x * 0.5 + 0.3, x, 0.015, 0.06, 0.1), 0.4);
    check_scalar!(x => activation_derivative(T(0.7), x, 0.015, 0.06, 10.0), 0.2);
    check_scalar!(x => first_order_activation_derivative(x * 0.5 + 0.3, x, 0.015, 0.06), 0.4);
}

/// Constant helper usable inside the generic macro body.
#[allow(non_snake_case)]
fn T<S: Real>(v: f64) -> S {
    S::cst(v)
}

/// Whole-muscle functions of several inputs: Jacobian (Dual) and Hessian (HyperDual) against
/// central differences.
fn check_multi(
    name: &str,
    x0: &[f64],
    f: impl Fn(&[f64]) -> f64,
    fd: impl Fn(&[Dual<f64>]) -> Dual<f64>,
    fh: impl Fn(&[HyperDual]) -> HyperDual,
) {
    let n = x0.len();
    let grad = |x: &[f64], j: usize| -> f64 {
        let xd: Vec<Dual<f64>> =
            x.iter().enumerate().map(|(k, &v)| Dual::new(v, if k == j { 1.0 } else { 0.0 })).collect();
        fd(&xd).du
    };
    for j in 0..n {
        let h = 1e-6 * (1.0 + x0[j].abs());
        let mut xp = x0.to_vec();
        let mut xm = x0.to_vec();
        xp[j] += h;
        xm[j] -= h;
        let g_fd = (f(&xp) - f(&xm)) / (2.0 * h);
        let g = grad(x0, j);
        assert!((g - g_fd).abs() < 1e-6 * (1.0 + g.abs()), "{name}: d/dx{j}: dual {g}, fd {g_fd}");
        for k in 0..=j {
            let xh: Vec<HyperDual> = x0
                .iter()
                .enumerate()
                .map(|(i, &v)| HyperDual::seed(v, if i == j { 1.0 } else { 0.0 }, if i == k { 1.0 } else { 0.0 }))
                .collect();
            let hjk = fh(&xh).d12();
            let hk = 1e-5 * (1.0 + x0[k].abs());
            let mut xp = x0.to_vec();
            let mut xm = x0.to_vec();
            xp[k] += hk;
            xm[k] -= hk;
            let h_fd = (grad(&xp, j) - grad(&xm, j)) / (2.0 * hk);
            assert!((hjk - h_fd).abs() < 1e-5 * (1.0 + hjk.abs()), "{name}: d2/dx{j}dx{k}: hyperdual {hjk}, fd {h_fd}");
        }
    }
}

#[test]
fn whole_muscle_derivatives_are_exact() {
    for damping in [0.0, 0.05] {
        let mut m = example_muscle(damping);
        m.pennation_angle_at_optimal = 0.3;
        let x0 = [0.6, 0.235, -0.2, 0.7, 1.3];
        check_multi(
            "implicit residual",
            &x0,
            |x| m.equilibrium_residual(x[0], x[1], x[2], x[3], x[4]),
            |x| m.equilibrium_residual(x[0], x[1], x[2], x[3], x[4]),
            |x| m.equilibrium_residual(x[0], x[1], x[2], x[3], x[4]),
        );
        check_multi(
            "explicit df_t",
            &x0[..4],
            |x| m.compliant_explicit(x[0], x[1], x[2], x[3]).normalized_tendon_force_derivative,
            |x| m.compliant_explicit(x[0], x[1], x[2], x[3]).normalized_tendon_force_derivative,
            |x| m.compliant_explicit(x[0], x[1], x[2], x[3]).normalized_tendon_force_derivative,
        );
        check_multi(
            "rigid tendon force",
            &[0.6, 0.225, -0.2],
            |x| m.tendon_force_rigid(x[0], x[1], x[2]).tendon_force,
            |x| m.tendon_force_rigid(x[0], x[1], x[2]).tendon_force,
            |x| m.tendon_force_rigid(x[0], x[1], x[2]).tendon_force,
        );
    }
}

#[test]
fn activation_dynamics_match_hand_values() {
    // De Groote 2016 at e = 0.8, a = 0.6 (OpenSim gives 7.143803048655072, see fixture row 1).
    let f: f64 = 0.5 * (0.1f64 * 0.2).tanh();
    let z = 0.5 + 1.5 * 0.6;
    let expected = ((f + 0.5) / (0.015 * z) + (0.5 - f) * z / 0.06) * 0.2;
    assert!((activation_derivative(0.8, 0.6, 0.015, 0.06, 0.1) - expected).abs() < 1e-12);
    // First-order: tau = tau_act (0.5 + 1.5 a) rising, tau_deact / (0.5 + 1.5 a) falling.
    assert!((first_order_activation_derivative(0.8, 0.6, 0.01, 0.04) - 0.2 / (0.01 * 1.4)).abs() < 1e-12);
    assert!((first_order_activation_derivative(0.2, 0.6, 0.01, 0.04) - (-0.4 * 1.4 / 0.04)).abs() < 1e-12);
    let dyn_ = ActivationDynamics::FirstOrder { tau_act: 0.01, tau_deact: 0.04 };
    assert_eq!(dyn_.derivative(0.8, 0.6), first_order_activation_derivative(0.8, 0.6, 0.01, 0.04));
}

// ---------------------------------------------------------------------------------------------
// Paths

/// Planar two-link chain: link 1 pinned to ground at the origin, link 2 pinned at (l1, 0, 0) on
/// link 1; both rotate about z.
fn two_link(l1: f64) -> Multibody {
    let mut mb = Multibody::new([0.0, -9.81, 0.0]);
    let id = Transform::identity();
    let b1 = mb
        .add_body(
            Body::new("link1", 2.0, [l1 / 2.0, 0.0, 0.0], [0.01, 0.02, 0.03, 0.0, 0.0, 0.0]),
            joints::pin("j1", GROUND, id, id, 0),
            vec![joints::coord("q1", Motion::Rotation, [-3.0, 3.0], 0.0)],
        )
        .unwrap();
    mb.add_body(
        Body::new("link2", 1.5, [0.2, 0.0, 0.0], [0.01, 0.02, 0.03, 0.0, 0.0, 0.0]),
        joints::pin("j2", b1, Transform::from_xyz([l1, 0.0, 0.0], [0.0; 3]), id, 1),
        vec![joints::coord("q2", Motion::Rotation, [-3.0, 3.0], 0.0)],
    )
    .unwrap();
    mb
}

fn path_length_at(mb: &Multibody, path: &GeometryPath, q: &[f64]) -> f64 {
    let k = mb.kinematics(q, &vec![0.0; q.len()], &vec![0.0; q.len()]);
    path.length(mb, &k, q)
}

#[test]
fn single_joint_path_matches_law_of_cosines() {
    let (l1, a, b) = (0.45, 0.1, 0.06);
    let mb = two_link(l1);
    let path = GeometryPath::new(vec![PathPoint::fixed(1, [l1 - a, 0.0, 0.0]), PathPoint::fixed(2, [b, 0.0, 0.0])]);
    path.validate(&mb, "m").unwrap();
    assert_eq!(path.coordinates_spanned(&mb), vec![1]);
    for q2 in [-1.2, -0.3, 0.5, 1.4] {
        let q = [0.7, q2];
        let k = mb.kinematics(&q, &[0.0, 0.0], &[0.0, 0.0]);
        let l = path.length(&mb, &k, &q);
        let l_hand = (a * a + b * b + 2.0 * a * b * q2.cos()).sqrt();
        assert!((l - l_hand).abs() < 1e-14);
        let r = path.moment_arms(&mb, &k, &q);
        // r = -dL/dq2 = a b sin(q2) / L; no moment arm about q1 (the path moves rigidly).
        assert!(r[0].abs() < 1e-14);
        assert!((r[1] - a * b * q2.sin() / l_hand).abs() < 1e-14);
    }
}

#[test]
fn two_joint_path_length_moment_arms_and_speed() {
    let l1 = 0.4;
    let mb = two_link(l1);
    let (g, via, ins) = ([0.05, 0.12, 0.0], [l1 / 2.0, 0.04, 0.0], [0.15, -0.02, 0.0]);
    let path = GeometryPath::new(vec![PathPoint::fixed(GROUND, g), PathPoint::fixed(1, via), PathPoint::fixed(2, ins)]);
    assert_eq!(path.coordinates_spanned(&mb), vec![0, 1]);
    let rot = |t: f64, p: [f64; 2]| [t.cos() * p[0] - t.sin() * p[1], t.sin() * p[0] + t.cos() * p[1]];
    let hand = |q: [f64; 2]| -> f64 {
        let p1 = rot(q[0], [via[0], via[1]]);
        let p2l = rot(q[1], [ins[0], ins[1]]);
        let p2 = rot(q[0], [l1 + p2l[0], p2l[1]]);
        ((p1[0] - g[0]).hypot(p1[1] - g[1])) + (p2[0] - p1[0]).hypot(p2[1] - p1[1])
    };
    for q in [[0.3, 0.8], [-0.6, -1.1], [1.2, 0.1]] {
        let qd = [0.9, -1.7];
        let k = mb.kinematics(&q, &qd, &[0.0, 0.0]);
        assert!((path.length(&mb, &k, &q) - hand(q)).abs() < 1e-14);
        let r = path.moment_arms(&mb, &k, &q);
        for c in 0..2 {
            let h = 1e-6;
            let (mut qp, mut qm) = (q, q);
            qp[c] += h;
            qm[c] -= h;
            let fd = -(hand(qp) - hand(qm)) / (2.0 * h);
            assert!((r[c] - fd).abs() < 1e-9, "q{c}: moment arm {} vs -dL/dq {fd}", r[c]);
            // Exact: against the Dual derivative of the length.
            let qd_: Vec<Dual<f64>> = (0..2).map(|i| Dual::new(q[i], if i == c { 1.0 } else { 0.0 })).collect();
            let kd = mb.kinematics(&qd_, &[Dual::cst(0.0); 2], &[Dual::cst(0.0); 2]);
            assert!((r[c] + path.length(&mb, &kd, &qd_).du).abs() < 1e-14);
        }
        // dL/dt = dL/dq . qd
        let s = path.lengthening_speed(&mb, &k, &q, &qd);
        assert!((s + r[0] * qd[0] + r[1] * qd[1]).abs() < 1e-14);
    }
}

#[test]
fn path_loads_through_inverse_dynamics_give_tension_times_moment_arm() {
    // 3-D chain: ball joint then an offset pin, path with a via point on each body.
    let mb = common::ball_pin_chain();
    // A moving point on the lower body (its location slides with the knee angle, as OpenSim's
    // MovingPathPoint for a patellar tendon does) exercises the coordinate-force term.
    let moving = PathPoint::moving(
        2,
        [0.03, -0.05, 0.0],
        [
            Some((3, Function1::Polynomial(vec![0.02, -0.01, 0.04]))),
            None,
            Some((3, Function1::Linear { slope: 0.01, intercept: 0.005 })),
        ],
    );
    let paths = [
        GeometryPath::new(vec![
            PathPoint::fixed(GROUND, [0.1, 1.1, 0.05]),
            PathPoint::fixed(1, [0.05, -0.1, 0.02]),
            PathPoint::fixed(1, [0.04, -0.35, 0.0]),
            PathPoint::fixed(2, [0.03, -0.08, -0.01]),
        ]),
        GeometryPath::new(vec![
            PathPoint::fixed(1, [0.05, -0.1, 0.02]),
            PathPoint::fixed(1, [0.06, -0.38, 0.0]),
            moving,
        ]),
    ];
    assert_eq!(paths[0].coordinates_spanned(&mb), vec![0, 1, 2, 3]);
    assert_eq!(paths[1].coordinates_spanned(&mb), vec![3]);
    let q = [0.3, -0.2, 0.5, -0.9];
    let qd = [0.4, 1.1, -0.3, 2.0];
    let tension = 350.0;
    let k = mb.kinematics(&q, &qd, &[0.0; 4]);
    for (pi, path) in paths.iter().enumerate() {
        path.validate(&mb, "m").unwrap();
        let r = path.moment_arms(&mb, &k, &q);
        // Moment arms against finite differences of the length.
        for c in 0..4 {
            let h = 1e-6;
            let (mut qp, mut qm) = (q, q);
            qp[c] += h;
            qm[c] -= h;
            let fd = -(path_length_at(&mb, path, &qp) - path_length_at(&mb, path, &qm)) / (2.0 * h);
            assert!((r[c] - fd).abs() < 1e-9, "path {pi}, q{c}: {} vs {fd}", r[c]);
        }
        // Speed against the moment arms.
        let s = path.lengthening_speed(&mb, &k, &q, &qd);
        let s_r: f64 = -(0..4).map(|c| r[c] * qd[c]).sum::<f64>();
        assert!((s - s_r).abs() < 1e-12, "path {pi}: speed {s} vs {s_r}");
        // Loads through inverse dynamics: tau(no loads) - tau(loads) = J^T loads.
        let forces = path.generalized_forces(&mb, &k, &q, tension);
        let t0 = mb.inverse_dynamics(&q, &qd, &[0.0; 4], &[]);
        let t1 = mb.inverse_dynamics(&q, &qd, &[0.0; 4], &forces.loads);
        for c in 0..4 {
            let applied = t0[c] - t1[c] + forces.coordinate_forces[c];
            assert!((applied - tension * r[c]).abs() < 1e-10, "path {pi}, q{c}: {applied} vs {}", tension * r[c]);
        }
        if pi == 0 {
            assert!(forces.coordinate_forces.iter().all(|f| *f == 0.0));
        } else {
            assert!(forces.coordinate_forces[3] != 0.0);
        }
        // The loads on a body sum to zero only if the whole path is on that body; overall the
        // forces on all points balance (equal and opposite per segment).
        let net =
            forces.loads.iter().fold([0.0; 3], |n, l| [n[0] + l.force.0[0], n[1] + l.force.0[1], n[2] + l.force.0[2]]);
        if pi == 1 {
            assert!(net.iter().all(|v| v.abs() < 1e-10));
        }
    }
}

#[test]
fn conditional_points_switch_and_paths_validate() {
    let l1 = 0.4;
    let mb = two_link(l1);
    let path = GeometryPath::new(vec![
        PathPoint::fixed(1, [0.1, 0.0, 0.0]),
        PathPoint::conditional(1, [0.35, 0.05, 0.0], 1, [0.5, 2.0]),
        PathPoint::fixed(2, [0.1, 0.0, 0.0]),
    ]);
    assert_eq!(path.coordinates_spanned(&mb), vec![1]);
    let direct = GeometryPath::new(vec![PathPoint::fixed(1, [0.1, 0.0, 0.0]), PathPoint::fixed(2, [0.1, 0.0, 0.0])]);
    let q_off = [0.0, 0.2];
    let q_on = [0.0, 1.0];
    assert!((path_length_at(&mb, &path, &q_off) - path_length_at(&mb, &direct, &q_off)).abs() < 1e-15);
    assert!(path_length_at(&mb, &path, &q_on) > path_length_at(&mb, &direct, &q_on) + 1e-6);

    let e = GeometryPath::new(vec![PathPoint::fixed(7, [0.0; 3]), PathPoint::fixed(1, [0.0; 3])])
        .validate(&mb, "glmax")
        .unwrap_err();
    assert!(e.contains("glmax") && e.contains("body index 7"), "{e}");
    assert!(GeometryPath::new(vec![PathPoint::fixed(1, [0.0; 3])]).validate(&mb, "x").is_err());
    let bad_range =
        GeometryPath::new(vec![PathPoint::fixed(1, [0.0; 3]), PathPoint::conditional(2, [0.0; 3], 1, [1.0, 0.0])]);
    assert!(bad_range.validate(&mb, "x").unwrap_err().contains("range"));
}
