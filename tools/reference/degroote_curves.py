#!/usr/bin/env python3
"""Reference values for cadence-model's DeGrooteFregly2016 muscle and activation dynamics,
computed with OpenSim 4.6 (`pip install opensim`), class DeGrooteFregly2016Muscle.

Writes two fixtures, compared by crates/cadence-model/tests/muscles.rs at 1e-10:
  crates/cadence-model/tests/fixtures/degroote_curves.csv   curve,param,x,y (long format)
  crates/cadence-model/tests/fixtures/degroote_states.csv   whole-muscle outputs per state

Run from the repository root:  python3 tools/reference/degroote_curves.py

Notes on OpenSim 4.6 found while writing this:
- the activation and deactivation time constants are read into function-local `static const`
  variables in computeStateVariableDerivatives, so every DeGrooteFregly2016Muscle in a process
  uses the time constants of the first one evaluated. Only the defaults (0.015 s, 0.060 s) are
  used here, in the first model built.
- in explicit tendon mode OpenSim leaves fibre damping out of the force-velocity inversion, so
  explicit rows use fiber_damping = 0 (cadence includes damping in the balance).
"""
import math
import os

import opensim as osim

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
OUT = os.path.join(ROOT, "crates", "cadence-model", "tests", "fixtures")

# Muscle used for the whole-muscle states (cadence test builds the same one).
FMAX, LOPT, LSLACK, PENN, VMAX = 800.0, 0.09, 0.25, 0.25, 10.0


def g(x):
    return repr(float(x))


def linspace(a, b, n):
    return [a + (b - a) * i / (n - 1) for i in range(n)]


def curves():
    rows = []
    m = osim.DeGrooteFregly2016Muscle()
    m.setName("curves")
    for scale in [1.0, 1.5]:
        m.set_active_force_width_scale(scale)
        m.finalizeFromProperties()
        for l in linspace(0.2, 1.8, 33):
            rows.append(("active_force_length", scale, l, m.calcActiveForceLengthMultiplier(l)))
            rows.append(("active_force_length_derivative", scale, l, m.calcActiveForceLengthMultiplierDerivative(l)))
    m.set_active_force_width_scale(1.0)
    for e0 in [0.6, 0.4]:
        m.set_passive_fiber_strain_at_one_norm_force(e0)
        m.finalizeFromProperties()
        for l in linspace(0.2, 1.8, 33):
            rows.append(("passive_force_length", e0, l, m.calcPassiveForceMultiplier(l)))
            rows.append(("passive_force_length_derivative", e0, l, m.calcPassiveForceMultiplierDerivative(l)))
    for v in linspace(-1.0, 1.0, 41):
        rows.append(("force_velocity", 0.0, v, osim.DeGrooteFregly2016Muscle.calcForceVelocityMultiplier(v)))
    for f in linspace(0.0, 1.7, 35):
        rows.append(("force_velocity_inverse", 0.0, f, osim.DeGrooteFregly2016Muscle.calcForceVelocityInverseCurve(f)))
    for strain in [0.049, 0.1]:
        m.set_tendon_strain_at_one_norm_force(strain)
        m.finalizeFromProperties()
        for lt in linspace(0.98, 1.10, 25):
            rows.append(("tendon_force_length", strain, lt, m.calcTendonForceMultiplier(lt)))
            rows.append(("tendon_force_length_derivative", strain, lt, m.calcTendonForceMultiplierDerivative(lt)))
        for ft in linspace(0.0, 2.0, 21):
            rows.append(("tendon_force_length_inverse", strain, ft, m.calcTendonForceLengthInverseCurve(ft)))
    with open(os.path.join(OUT, "degroote_curves.csv"), "w") as f:
        f.write("curve,param,x,y\n")
        for c, p, x, y in rows:
            f.write(f"{c},{g(p)},{g(x)},{g(y)}\n")
    return len(rows)


def build(mode, damping):
    """Ground - slider - body; the muscle runs from the ground origin to the body origin along
    the slider axis, so its length is the slider coordinate."""
    model = osim.Model()
    model.setGravity(osim.Vec3(0))
    body = osim.Body("b", 1.0, osim.Vec3(0), osim.Inertia(1))
    model.addBody(body)
    model.addJoint(osim.SliderJoint("slider", model.getGround(), body))
    m = osim.DeGrooteFregly2016Muscle()
    m.setName("m")
    m.set_max_isometric_force(FMAX)
    m.set_optimal_fiber_length(LOPT)
    m.set_tendon_slack_length(LSLACK)
    m.set_pennation_angle_at_optimal(PENN)
    m.set_max_contraction_velocity(VMAX)
    m.set_fiber_damping(damping)
    m.set_ignore_tendon_compliance(mode == "rigid")
    m.set_tendon_compliance_dynamics_mode("implicit" if mode == "implicit" else "explicit")
    m.addNewPathPoint("origin", model.getGround(), osim.Vec3(0))
    m.addNewPathPoint("insertion", body, osim.Vec3(0))
    model.addForce(m)
    state = model.initSystem()
    return model, m, state


def evaluate(model, m, s, mode, e, a, lmt, vmt, ft, dft):
    coord = model.getCoordinateSet().get(0)
    coord.setValue(s, lmt)
    coord.setSpeedValue(s, vmt)
    m.setActivation(s, a)
    if mode != "rigid":
        m.setNormalizedTendonForce(s, ft)
    if mode == "implicit":
        m.setDiscreteVariableValue(s, "implicitderiv_normalized_tendon_force", dft)
    model.realizeVelocity(s)
    controls = model.updControls(s)
    m.setControls(osim.Vector(1, e), controls)
    model.setControls(s, controls)
    model.realizeAcceleration(s)
    dft_out = 0.0
    if mode == "explicit":
        dft_out = m.getStateVariableDerivativeValue(s, "normalized_tendon_force")
    residual = 0.0
    if mode == "implicit":
        # Normalized in 4.6: f_t - (fibre force along tendon) / max_isometric_force.
        residual = m.getEquilibriumResidual(s)
    return [
        m.getTendonForce(s),
        m.getTendonLength(s),
        m.getFiberLength(s),
        m.getFiberVelocity(s),
        m.getPennationAngle(s),
        m.getActiveFiberForce(s),
        m.getPassiveFiberElasticForce(s),
        m.getPassiveFiberDampingForce(s),
        residual,
        dft_out,
        m.getStateVariableDerivativeValue(s, "activation"),
    ]


def states():
    header = (
        "mode,fiber_damping,excitation,activation,mt_length,mt_velocity,normalized_tendon_force,"
        "normalized_tendon_force_derivative,tendon_force,tendon_length,fiber_length,fiber_velocity,"
        "pennation_angle,active_fiber_force,passive_elastic_force,passive_damping_force,"
        "equilibrium_residual,explicit_tendon_force_derivative,activation_derivative"
    )
    inputs = [
        # excitation, activation, mt_length, mt_velocity, f_t, df_t
        (0.8, 0.6, 0.31, 0.05, 0.5, 0.3),
        (0.1, 0.3, 0.33, -0.2, 0.8, -1.5),
        (0.5, 0.9, 0.345, 0.12, 1.1, 2.0),
        (0.02, 0.05, 0.30, -0.05, 0.1, 0.0),
        (1.0, 1.0, 0.36, 0.3, 1.4, -0.7),
    ]
    lines = [header]
    for mode, damping in [("rigid", 0.0), ("rigid", 0.01), ("implicit", 0.0), ("implicit", 0.01), ("explicit", 0.0)]:
        model, m, s = build(mode, damping)
        for e, a, lmt, vmt, ft, dft in inputs:
            out = evaluate(model, m, s, mode, e, a, lmt, vmt, ft, dft)
            row = [mode, g(damping)] + [g(v) for v in (e, a, lmt, vmt, ft, dft)] + [g(v) for v in out]
            lines.append(",".join(row))
    with open(os.path.join(OUT, "degroote_states.csv"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return len(lines) - 1


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    n_states = states()  # first, so the default time constants are the ones OpenSim caches
    n_curves = curves()
    print(f"OpenSim {osim.__version__}: wrote {n_curves} curve values and {n_states} muscle states to {OUT}")
