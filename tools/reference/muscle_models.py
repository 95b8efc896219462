#!/usr/bin/env python3
"""Reference values for cadence-model's Millard2012EquilibriumMuscle and Thelen2003Muscle, computed
with OpenSim 4.6 (`pip install opensim`).

Writes, under crates/cadence-model/tests/fixtures/ (compared by tests/millard.rs and tests/thelen.rs):
  millard_curves.csv       curve,params,x,value,d1,d2: the four Millard curves and the inverse
                           force-velocity curve, value and first and second derivatives on grids that
                           reach past each curve's domain, for default and non-default properties
                           (params: the constructor arguments, ';'-separated; a FiberForceLengthCurve or
                           TendonForceLengthCurve with only its strains given uses OpenSim's defaults
                           for the optional properties)
  millard_configs.csv      one row per Millard muscle configuration (properties as set, before
                           OpenSim's finalizeFromProperties updates them)
  millard_states.csv       per configuration and sampled state (excitation, activation, muscle-tendon
                           length and speed, fibre length state): what OpenSim computes
  millard_equilibrium.csv  static equilibrium fibre length (Model::equilibrateMuscles, speed 0)
  thelen_configs.csv, thelen_states.csv, thelen_equilibrium.csv: the same for Thelen2003Muscle
  degroote_replacement.csv the DeGrooteFregly2016Muscle properties DeGrooteFregly2016Muscle::replaceMuscles
                           makes from some of the Millard and Thelen configurations above

Each muscle is the only force in a model where a SliderJoint moves a body along the path from the
ground origin, so the muscle-tendon length is the slider coordinate and its speed the coordinate
speed.

Run from the repository root:  python3 tools/reference/muscle_models.py

Notes on OpenSim 4.6 found while writing this:
- Millard2012EquilibriumMuscle's default fiber_damping is 0.1 (the damped model). finalizeFromProperties
  silently changes curve properties: with damping or a rigid tendon the ActiveForceLengthCurve
  minimum_value becomes 0 and the force-velocity slopes at vmax become 0; with the classic (undamped,
  damping < 0.001) model and an elastic tendon minimum_value is raised to 0.1 and the slopes at vmax to
  half the slopes near vmax.
- maximum_pennation_angle defaults to acos(0.1) = 1.4706 rad (84.26 deg) for both muscles.
- Thelen2003Muscle does not implement ignore_tendon_compliance (initSystem throws).
- Millard's default_fiber_length is 0.1 m whatever the optimal fibre length (it is constructed before the
  optimal fibre length is set).
"""
import math
import os
import random

import opensim as osim

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
OUT = os.path.join(ROOT, "crates", "cadence-model", "tests", "fixtures")


def g(x):
    return repr(float(x))


def linspace(a, b, n):
    return [a + (b - a) * i / (n - 1) for i in range(n)]


def joined(values):
    return ";".join(g(v) for v in values)


# ---------------------------------------------------------------------------------------------
# Curves

def curves():
    rows = []

    def add(name, curve, params, xs):
        for x in xs:
            rows.append((name, joined(params), x, curve.calcValue(x), curve.calcDerivative(x, 1),
                         curve.calcDerivative(x, 2)))

    fal_grid = linspace(0.3, 2.0, 69)
    for p in [(0.47 - 0.0259, 0.73, 1.8123, 0.8616, 0.1), (0.47 - 0.0259, 0.73, 1.8123, 0.8616, 0.0),
              (0.5, 0.75, 1.7, 0.7, 0.05), (0.4, 0.6, 1.9, 0.5, 0.0)]:
        add("active_force_length", osim.ActiveForceLengthCurve(*p), p, fal_grid)

    fv_grid = linspace(-1.2, 1.2, 49)
    for p in [(0.0, 0.25, 5.0, 0.0, 0.15, 1.4, 0.6, 0.9), (0.125, 0.25, 5.0, 0.075, 0.15, 1.4, 0.6, 0.9),
              (0.05, 0.3, 4.0, 0.05, 0.2, 1.6, 0.5, 0.8)]:
        add("force_velocity", osim.ForceVelocityCurve(*p), p, fv_grid)
    for p in [(0.125, 0.25, 5.0, 0.075, 0.15, 1.4, 0.6, 0.9), (0.1, 0.3, 4.0, 0.1, 0.2, 1.6, 0.5, 0.8)]:
        add("force_velocity_inverse", osim.ForceVelocityInverseCurve(*p), p, linspace(-0.1, p[5] + 0.1, 46))

    fpe_grid = linspace(0.9, 1.9, 51)
    default_fpe = osim.FiberForceLengthCurve()
    add("fiber_force_length", default_fpe, (0.0, 0.7), fpe_grid)
    strains = osim.FiberForceLengthCurve()
    strains.setCurveStrains(0.1, 0.5)
    add("fiber_force_length", strains, (0.1, 0.5), fpe_grid)
    p = (0.05, 0.6, 0.3, 3.0, 0.6)
    add("fiber_force_length", osim.FiberForceLengthCurve(*p), p, fpe_grid)

    fse_grid = linspace(0.98, 1.10, 49)
    add("tendon_force_length", osim.TendonForceLengthCurve(), (0.049,), fse_grid)
    strain = osim.TendonForceLengthCurve()
    strain.setStrainAtOneNormForce(0.033)
    add("tendon_force_length", strain, (0.033,), fse_grid)
    p = (0.06, 25.0, 0.6, 0.4)
    add("tendon_force_length", osim.TendonForceLengthCurve(*p), p, fse_grid)

    with open(os.path.join(OUT, "millard_curves.csv"), "w") as f:
        f.write("curve,params,x,value,d1,d2\n")
        for c, p, x, y, d1, d2 in rows:
            f.write(f"{c},{p},{g(x)},{g(y)},{g(d1)},{g(d2)}\n")
    return len(rows)


# ---------------------------------------------------------------------------------------------
# Muscles in a one-slider model

def build(muscle):
    model = osim.Model()
    model.setGravity(osim.Vec3(0))
    body = osim.Body("b", 1.0, osim.Vec3(0), osim.Inertia(1))
    model.addBody(body)
    model.addJoint(osim.SliderJoint("slider", model.getGround(), body))
    muscle.addNewPathPoint("origin", model.getGround(), osim.Vec3(0))
    muscle.addNewPathPoint("insertion", body, osim.Vec3(0))
    model.addForce(muscle)
    state = model.initSystem()
    return model, muscle, state


STATE_COLUMNS = [
    "tendon_force", "tendon_length", "fiber_length", "normalized_fiber_length", "fiber_velocity",
    "normalized_fiber_velocity", "pennation_angle", "tendon_velocity", "active_force_length_multiplier",
    "passive_force_multiplier", "force_velocity_multiplier", "active_fiber_force", "passive_fiber_force",
    "passive_elastic_force", "passive_damping_force", "fiber_force", "fiber_force_along_tendon",
    "fiber_length_derivative", "activation_derivative",
]


def evaluate(model, m, s, compliant, millard, e, a, lmt, vmt, lm):
    coord = model.getCoordinateSet().get(0)
    coord.setValue(s, lmt)
    coord.setSpeedValue(s, vmt)
    m.setActivation(s, a)
    if compliant:
        m.setFiberLength(s, lm)
    model.realizeVelocity(s)
    controls = model.updControls(s)
    m.setControls(osim.Vector(1, e), controls)
    model.setControls(s, controls)
    model.realizeAcceleration(s)
    return [
        m.getTendonForce(s), m.getTendonLength(s), m.getFiberLength(s), m.getNormalizedFiberLength(s),
        m.getFiberVelocity(s), m.getNormalizedFiberVelocity(s), m.getPennationAngle(s), m.getTendonVelocity(s),
        m.getActiveForceLengthMultiplier(s), m.getPassiveForceMultiplier(s), m.getForceVelocityMultiplier(s),
        m.getActiveFiberForce(s), m.getPassiveFiberForce(s),
        m.getPassiveFiberElasticForce(s) if millard else float("nan"),
        m.getPassiveFiberDampingForce(s) if millard else float("nan"),
        m.getFiberForce(s), m.getFiberForceAlongTendon(s),
        m.getStateVariableDerivativeValue(s, "fiber_length") if compliant else float("nan"),
        m.getStateVariableDerivativeValue(s, "activation"),
    ]


def sample_states(rng, lopt, lslack, penn, compliant, n):
    """(excitation, activation, l_mt, v_mt, l_m): tendon strains from slightly slack to beyond one
    max isometric force, fibres from short to long, shortening and lengthening; plus clamped fibres."""
    h = lopt * math.sin(penn)
    out = []
    for i in range(n):
        e = rng.uniform(0.02, 1.0)
        a = rng.choice([0.02, 0.05, 0.2, 0.5, 0.8, 1.0, rng.uniform(0.02, 1.0)])
        ln = rng.uniform(0.55, 1.6)
        strain = rng.uniform(-0.01, 0.07)
        along = math.sqrt(max((ln * lopt) ** 2 - h * h, 1e-6))
        lmt = along + lslack * (1.0 + strain)
        vmt = rng.uniform(-0.6, 0.6) * (1.0 if i % 3 else 0.1)
        if compliant:
            lm = ln * lopt * rng.uniform(0.98, 1.02)
        else:
            lm = float("nan")
        out.append((e, a, lmt, vmt, lm))
    # A fibre at its lower bound, shortening and lengthening; a slack tendon.
    out.append((0.5, 0.5, lslack * 1.05 + 0.3 * lopt, -0.2, 0.2 * lopt if compliant else float("nan")))
    out.append((0.5, 0.5, lslack * 1.05 + 0.3 * lopt, 0.2, 0.2 * lopt if compliant else float("nan")))
    out.append((0.3, 0.6, lslack * 0.99 + 0.9 * lopt, 0.1, lopt if compliant else float("nan")))
    return out


MILLARD_CONFIG_COLUMNS = [
    "name", "max_isometric_force", "optimal_fiber_length", "tendon_slack_length", "pennation_angle_at_optimal",
    "max_contraction_velocity", "fiber_damping", "ignore_tendon_compliance", "minimum_activation",
    "maximum_pennation_angle", "activation_time_constant", "deactivation_time_constant",
    "active_force_length", "force_velocity", "fiber_force_length", "tendon_force_length",
]

DEFAULT_FAL = (0.47 - 0.0259, 0.73, 1.8123, 0.8616, 0.1)
DEFAULT_FV = (0.0, 0.25, 5.0, 0.0, 0.15, 1.4, 0.6, 0.9)
CUSTOM_FAL = (0.5, 0.75, 1.7, 0.7, 0.05)
CUSTOM_FV = (0.05, 0.3, 4.0, 0.05, 0.2, 1.6, 0.5, 0.8)
CUSTOM_FPE = (0.05, 0.6, 0.3, 3.0, 0.6)
CUSTOM_FSE = (0.06, 25.0, 0.6, 0.4)

MILLARD_CONFIGS = [
    # name, fmax, lopt, lslack, penn, vmax, damping, rigid, min_act, max_penn, tau_a, tau_d, fal, fv, fpe, fse
    ("damped_default", 800.0, 0.09, 0.25, 0.25, 10.0, 0.1, False, 0.01, math.acos(0.1), 0.01, 0.04,
     DEFAULT_FAL, DEFAULT_FV, (0.0, 0.7), (0.049,)),
    ("undamped_default", 800.0, 0.09, 0.25, 0.25, 10.0, 0.0, False, 0.01, math.acos(0.1), 0.01, 0.04,
     DEFAULT_FAL, DEFAULT_FV, (0.0, 0.7), (0.049,)),
    ("tiny_damping", 800.0, 0.09, 0.25, 0.25, 10.0, 0.0005, False, 0.01, math.acos(0.1), 0.01, 0.04,
     DEFAULT_FAL, DEFAULT_FV, (0.0, 0.7), (0.049,)),
    ("rigid_damped", 800.0, 0.09, 0.25, 0.25, 10.0, 0.1, True, 0.01, math.acos(0.1), 0.01, 0.04,
     DEFAULT_FAL, DEFAULT_FV, (0.0, 0.7), (0.049,)),
    ("rigid_undamped", 800.0, 0.09, 0.25, 0.25, 10.0, 0.0, True, 0.01, math.acos(0.1), 0.01, 0.04,
     DEFAULT_FAL, DEFAULT_FV, (0.0, 0.7), (0.049,)),
    ("custom_damped_parallel", 1200.0, 0.12, 0.18, 0.0, 8.0, 0.05, False, 0.02, math.acos(0.1), 0.015, 0.05,
     CUSTOM_FAL, CUSTOM_FV, CUSTOM_FPE, CUSTOM_FSE),
    ("custom_undamped_pennated", 500.0, 0.06, 0.30, 0.4, 12.0, 0.0, False, 0.02, 1.2, 0.012, 0.045,
     CUSTOM_FAL, CUSTOM_FV, CUSTOM_FPE, CUSTOM_FSE),
]


def millard_muscle(cfg):
    (name, fmax, lopt, lslack, penn, vmax, damping, rigid, min_act, max_penn, tau_a, tau_d,
     fal, fv, fpe, fse) = cfg
    m = osim.Millard2012EquilibriumMuscle(name, fmax, lopt, lslack, penn)
    m.set_max_contraction_velocity(vmax)
    m.set_fiber_damping(damping)
    m.set_ignore_tendon_compliance(rigid)
    m.set_minimum_activation(min_act)
    m.setMinControl(min_act)
    m.set_maximum_pennation_angle(max_penn)
    m.set_activation_time_constant(tau_a)
    m.set_deactivation_time_constant(tau_d)
    m.setActiveForceLengthCurve(osim.ActiveForceLengthCurve(*fal))
    m.setForceVelocityCurve(osim.ForceVelocityCurve(*fv))
    if len(fpe) == 2:
        c = osim.FiberForceLengthCurve()
        c.setCurveStrains(*fpe)
    else:
        c = osim.FiberForceLengthCurve(*fpe)
    m.setFiberForceLengthCurve(c)
    if len(fse) == 1:
        t = osim.TendonForceLengthCurve()
        t.setStrainAtOneNormForce(fse[0])
    else:
        t = osim.TendonForceLengthCurve(*fse)
    m.setTendonForceLengthCurve(t)
    return m


def config_row(cfg):
    out = []
    for v in cfg:
        if isinstance(v, tuple):
            out.append(joined(v))
        elif isinstance(v, bool):
            out.append("true" if v else "false")
        elif isinstance(v, str):
            out.append(v)
        else:
            out.append(g(v))
    return ",".join(out)


def equilibrium(model, m, s, rng, lopt, lslack, penn, a_values, n):
    h = lopt * math.sin(penn)
    rows = []
    for a in a_values:
        for _ in range(n):
            ln = rng.uniform(0.5, 1.6)
            strain = rng.uniform(0.0, 0.05)
            lmt = math.sqrt(max((ln * lopt) ** 2 - h * h, 1e-6)) + lslack * (1 + strain)
            coord = model.getCoordinateSet().get(0)
            coord.setValue(s, lmt)
            coord.setSpeedValue(s, 0.0)
            m.setActivation(s, a)
            try:
                model.equilibrateMuscles(s)
            except RuntimeError:
                continue
            model.realizeDynamics(s)
            rows.append((a, lmt, m.getFiberLength(s), m.getTendonForce(s)))
    return rows


def run(kind, configs, make, config_columns, compliant_of, millard):
    rng = random.Random(20261213 + len(kind))
    state_lines = ["config,excitation,activation,mt_length,mt_velocity,fiber_length_state," + ",".join(STATE_COLUMNS)]
    eq_lines = ["config,activation,mt_length,fiber_length,tendon_force"]
    skipped = 0
    for cfg in configs:
        name, lopt, lslack, penn = cfg[0], cfg[2], cfg[3], cfg[4]
        compliant = compliant_of(cfg)
        model, m, s = build(make(cfg))
        for e, a, lmt, vmt, lm in sample_states(rng, lopt, lslack, penn, compliant, 40):
            try:
                out = evaluate(model, m, s, compliant, millard, e, a, lmt, vmt, lm)
            except RuntimeError:
                skipped += 1
                continue
            state_lines.append(",".join([name] + [g(v) for v in (e, a, lmt, vmt, lm)] + [g(v) for v in out]))
        if compliant:
            for a, lmt, lm, ft in equilibrium(model, m, s, rng, lopt, lslack, penn, [0.05, 0.3, 0.7, 1.0], 4):
                eq_lines.append(",".join([name, g(a), g(lmt), g(lm), g(ft)]))
    with open(os.path.join(OUT, f"{kind}_configs.csv"), "w") as f:
        f.write(",".join(config_columns) + "\n")
        for cfg in configs:
            f.write(config_row(cfg) + "\n")
    with open(os.path.join(OUT, f"{kind}_states.csv"), "w") as f:
        f.write("\n".join(state_lines) + "\n")
    with open(os.path.join(OUT, f"{kind}_equilibrium.csv"), "w") as f:
        f.write("\n".join(eq_lines) + "\n")
    return len(state_lines) - 1, len(eq_lines) - 1, skipped


THELEN_CONFIG_COLUMNS = [
    "name", "max_isometric_force", "optimal_fiber_length", "tendon_slack_length", "pennation_angle_at_optimal",
    "max_contraction_velocity", "FmaxTendonStrain", "FmaxMuscleStrain", "KshapeActive", "KshapePassive", "Af",
    "Flen", "fv_linear_extrap_threshold", "maximum_pennation_angle", "minimum_activation",
    "activation_time_constant", "deactivation_time_constant",
]

THELEN_CONFIGS = [
    ("default", 700.0, 0.09, 0.3, 0.2, 10.0, 0.04, 0.6, 0.45, 5.0, 0.25, 1.4, 0.95, math.acos(0.1), 0.01,
     0.015, 0.05),
    ("custom", 1500.0, 0.11, 0.2, 0.35, 8.0, 0.06, 0.5, 0.5, 4.0, 0.3, 1.6, 0.9, 1.3, 0.02, 0.02, 0.06),
    ("parallel", 400.0, 0.07, 0.35, 0.0, 12.0, 0.033, 0.6, 0.45, 5.0, 0.25, 1.8, 0.95, math.acos(0.1), 0.01,
     0.015, 0.05),
]


def thelen_muscle(cfg):
    (name, fmax, lopt, lslack, penn, vmax, et, em, ka, kp, af, flen, thr, max_penn, min_act, tau_a, tau_d) = cfg
    m = osim.Thelen2003Muscle(name, fmax, lopt, lslack, penn)
    m.set_max_contraction_velocity(vmax)
    m.set_FmaxTendonStrain(et)
    m.set_FmaxMuscleStrain(em)
    m.set_KshapeActive(ka)
    m.set_KshapePassive(kp)
    m.set_Af(af)
    m.set_Flen(flen)
    m.set_fv_linear_extrap_threshold(thr)
    m.set_maximum_pennation_angle(max_penn)
    m.set_minimum_activation(min_act)
    m.setMinControl(min_act)
    m.set_activation_time_constant(tau_a)
    m.set_deactivation_time_constant(tau_d)
    return m


REPLACEMENT_COLUMNS = [
    "source", "config", "max_isometric_force", "optimal_fiber_length", "tendon_slack_length",
    "pennation_angle_at_optimal", "max_contraction_velocity", "tendon_strain_at_one_norm_force",
    "passive_fiber_strain_at_one_norm_force", "fiber_damping", "ignore_tendon_compliance",
    "activation_time_constant", "deactivation_time_constant",
]


def replacement():
    """Moco's muscle replacement on a model holding one muscle of each listed configuration."""
    model = osim.Model()
    body = osim.Body("b", 1.0, osim.Vec3(0), osim.Inertia(1))
    model.addBody(body)
    model.addJoint(osim.SliderJoint("slider", model.getGround(), body))
    sources = {}
    for cfg in MILLARD_CONFIGS:
        m = millard_muscle(cfg)
        sources[cfg[0]] = "millard"
        m.addNewPathPoint("origin", model.getGround(), osim.Vec3(0))
        m.addNewPathPoint("insertion", body, osim.Vec3(0))
        model.addForce(m)
    for cfg in THELEN_CONFIGS:
        m = thelen_muscle(cfg)
        m.setName("thelen_" + cfg[0])
        sources[m.getName()] = "thelen"
        m.addNewPathPoint("origin", model.getGround(), osim.Vec3(0))
        m.addNewPathPoint("insertion", body, osim.Vec3(0))
        model.addForce(m)
    model.finalizeConnections()
    osim.DeGrooteFregly2016Muscle.replaceMuscles(model)
    model.initSystem()
    lines = [",".join(REPLACEMENT_COLUMNS)]
    for i in range(model.getMuscles().getSize()):
        d = osim.DeGrooteFregly2016Muscle.safeDownCast(model.getMuscles().get(i))
        name = d.getName()
        cfg = name[len("thelen_"):] if sources[name] == "thelen" else name
        vals = [d.get_max_isometric_force(), d.get_optimal_fiber_length(), d.get_tendon_slack_length(),
                d.get_pennation_angle_at_optimal(), d.get_max_contraction_velocity(),
                d.get_tendon_strain_at_one_norm_force(), d.get_passive_fiber_strain_at_one_norm_force(),
                d.get_fiber_damping()]
        lines.append(",".join([sources[name], cfg] + [g(v) for v in vals]
                              + ["true" if d.get_ignore_tendon_compliance() else "false",
                                 g(d.get_activation_time_constant()), g(d.get_deactivation_time_constant())]))
    with open(os.path.join(OUT, "degroote_replacement.csv"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return len(lines) - 1


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    n_curves = curves()
    mil = run("millard", MILLARD_CONFIGS, millard_muscle, MILLARD_CONFIG_COLUMNS, lambda c: not c[7], True)
    the = run("thelen", THELEN_CONFIGS, thelen_muscle, THELEN_CONFIG_COLUMNS, lambda c: True, False)
    n_rep = replacement()
    print(f"OpenSim {osim.__version__}: {n_curves} curve values; Millard {mil[0]} states, {mil[1]} equilibria "
          f"({mil[2]} states OpenSim could not evaluate); Thelen {the[0]} states, {the[1]} equilibria "
          f"({the[2]} skipped); {n_rep} replaced muscles; written to {OUT}")
