#!/usr/bin/env python3
"""OpenSim 4.6 reference values for muscle states and forward dynamics with muscles
(crates/cadence-osim/tests/osim_muscles.rs).

For each model below, with its ConstraintSet, ControllerSet and ProbeSet removed (as in
osim_paths_reference.py: the comparison is of forces, and leg6dof9musc's patella coupler would
otherwise make forward dynamics a constrained problem), N_SAMPLES deterministic states are
sampled with a seeded RNG:

  time          uniform in [0, 1.9] s (Park's CrankTorque is a function of time over 0..1.914 s)
  q             every coordinate uniform in the middle half of its range (rotations clipped
                to +-pi first, as in osim_reference.py)
  qd            uniform in +-0.5 (rad/s or m/s); every joint of these models has u = qdot
  activation    every muscle's activation state uniform in [0.05, 1]
  fiber_length  Model::equilibrateMuscles after the pose, speeds and activations are set; in the
                samples listed in PERTURBED every fibre length is then scaled by a factor uniform
                in 1 +- PERTURBATION (and set again), so that states away from equilibrium are
                tested too

Everything is set and read by NAME (OpenSim 4.6 orders its states differently from the file).
Written to crates/cadence-osim/tests/fixtures/<model>_muscles.csv, columns
sample,quantity,name,index,value:

  time, q, qd              the state (name = coordinate)
  activation, fiber_length the muscle states (name = muscle)
  mt_length, mt_speed      GeometryPath length and lengthening speed (Muscle::getLength,
                           getLengtheningSpeed)
  tendon_force, active_fiber_force, passive_fiber_force, fiber_velocity (getFiberVelocity: the
                           fibre-length state derivative), normalized_fiber_length,
                           pennation_angle          per muscle, after realizeAcceleration
  fd_qdd                   forward-dynamics accelerations with every force of the model on
                           (muscles; Park: springs and crank torque) and gravity (name =
                           coordinate)
  tau_muscles              the generalised force all muscles together apply, from OpenSim:
                           M (qdd_all - qdd_no_muscles), where qdd_no_muscles is the forward
                           dynamics of the same state with every muscle's appliesForce off (so
                           the comparison can tell muscle forces from moment arms)
  ma                       GeometryPath::computeMomentArm (name = muscle, index = coordinate),
                           where not zero; the script checks that sum F_t * ma reproduces
                           tau_muscles (measured: to 5e-14 relative). For a wrapped path this
                           is not -dL/dq of GeometryPath::getLength (see osim_paths_reference.py):
                           OpenSim 4.6 applies the tension along its segments and tangent points,
                           which are not length-stationary, so its muscles' generalised forces are
                           not the gradient of its path length

Run from the repository root:  python3 tools/reference/osim_muscle_reference.py [stem ...]
"""

import math
import os
import sys

import numpy as np
import opensim as osim

from osim_fixture import FIXTURES, mid_range_pose, SHARED_MODELS, coordinates, load, run, write_fixture

# (fixture stem, model path, seed)
MODELS = [(stem, path, 301 + i) for i, (stem, path) in enumerate(SHARED_MODELS)]
N_SAMPLES = 3
PERTURBED = (2,)
PERTURBATION = 0.005
SPEED = 0.5


def muscles_of(model):
    ms = model.getMuscles()
    return [ms.get(i) for i in range(ms.getSize())]


def set_fiber_length(muscle, state, value):
    """Through the concrete class: Component::setStateVariableValue changes the state but leaves
    the muscle's cached length info in place (OpenSim 4.6), so nothing downstream would see it."""
    for cls in (osim.Millard2012EquilibriumMuscle, osim.Thelen2003Muscle):
        m = cls.safeDownCast(muscle)
        if m is not None:
            m.setFiberLength(state, value)
            return
    sys.exit(f"{muscle.getName()}: not a Millard2012 or Thelen2003 muscle")


def sample(coords, muscles, rng):
    t = rng.uniform(0.0, 1.9)
    q = mid_range_pose(coords, rng)
    qd = rng.uniform(-SPEED, SPEED, len(coords))
    a = rng.uniform(0.05, 1.0, len(muscles))
    return t, np.array(q), qd, a


def set_state(model, state, coords, t, q, qd):
    state.setTime(t)
    for c, v, w in zip(coords, q, qd):
        c.setValue(state, float(v), False)
        c.setSpeedValue(state, float(w))
    model.realizeVelocity(state)
    for c, w in zip(coords, qd):
        if abs(c.getSpeedValue(state) - w) > 1e-15:
            sys.exit(f"coordinate {c.getName()}: speed did not take")


def accelerations(model, state, coords):
    model.realizeAcceleration(state)
    return np.array([c.getAccelerationValue(state) for c in coords])


def mass_matrix(model, state, coords):
    """M in coordinate order (each coordinate's mobility found by name, u = qdot here)."""
    nu = state.getNU()
    slots = []
    for c in coords:
        saved = state.getU()
        state.setU(osim.Vector(nu, 0.0))
        c.setSpeedValue(state, 1.0)
        u = [state.getU().get(i) for i in range(nu)]
        state.setU(saved)
        hits = [i for i, x in enumerate(u) if x == 1.0]
        if len(hits) != 1:
            sys.exit(f"cannot locate the mobility of coordinate {c.getName()}")
        slots.append(hits[0])
    m = osim.Matrix()
    model.getMatterSubsystem().calcM(state, m)
    return np.array([[m.get(i, j) for j in slots] for i in slots])


def reference(stem, path, seed):
    model, state = load(path)
    passive, pstate = load(path, muscles_apply=False)
    coords, pcoords = coordinates(model), coordinates(passive)
    names = [c.getName() for c in coords]
    if names != [c.getName() for c in pcoords]:
        sys.exit(f"{stem}: the two copies order their coordinates differently")
    muscles = muscles_of(model)
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(N_SAMPLES):
        t, q, qd, act = sample(coords, muscles, rng)
        set_state(model, state, coords, t, q, qd)
        for m, a in zip(muscles, act):
            m.setActivation(state, float(a))
        model.equilibrateMuscles(state)
        # equilibrateMuscles leaves the coordinates as they were; check it did.
        for c, v in zip(coords, q):
            if c.getValue(state) != v:
                sys.exit(f"{stem}: equilibrateMuscles moved {c.getName()}")
        if k in PERTURBED:
            for m in muscles:
                lm = m.getFiberLength(state) * (1.0 + rng.uniform(-PERTURBATION, PERTURBATION))
                set_fiber_length(m, state, lm)
        qdd = accelerations(model, state, coords)
        rows.append((k, "time", "", "", t))
        for i, n in enumerate(names):
            rows += [(k, "q", n, "", q[i]), (k, "qd", n, "", qd[i]), (k, "fd_qdd", n, "", qdd[i])]
        for m in muscles:
            n = m.getName()
            for quantity, value in (
                ("activation", m.getActivation(state)),
                ("fiber_length", m.getFiberLength(state)),
                ("mt_length", m.getLength(state)),
                ("mt_speed", m.getLengtheningSpeed(state)),
                ("tendon_force", m.getTendonForce(state)),
                ("active_fiber_force", m.getActiveFiberForce(state)),
                ("passive_fiber_force", m.getPassiveFiberForce(state)),
                ("fiber_velocity", m.getFiberVelocity(state)),
                ("normalized_fiber_length", m.getNormalizedFiberLength(state)),
                ("pennation_angle", m.getPennationAngle(state)),
            ):
                rows.append((k, quantity, n, "", value))
        # The muscles' generalised force: the same state without them.
        set_state(passive, pstate, pcoords, t, q, qd)
        qdd0 = accelerations(passive, pstate, pcoords)
        tau = mass_matrix(model, state, coords) @ (qdd - qdd0)
        for i, n in enumerate(names):
            rows.append((k, "tau_muscles", n, "", tau[i]))
        # The moment arms through which OpenSim applies the tendon forces (MomentArmSolver);
        # check that they account for tau_muscles.
        model.realizeAcceleration(state)
        forces = [m.getTendonForce(state) for m in muscles]
        tau_ma = np.zeros(len(coords))
        for m, f in zip(muscles, forces):
            for i, c in enumerate(coords):
                ma = m.getGeometryPath().computeMomentArm(state, c)
                if ma != 0.0:
                    rows.append((k, "ma", m.getName(), c.getName(), ma))
                    tau_ma[i] += f * ma
        gap = np.abs(tau_ma - tau).max() / max(1.0, np.abs(tau).max())
        if gap > 1e-9:
            sys.exit(f"{stem} sample {k}: sum of F_t * computeMomentArm misses tau_muscles by {gap:e}")
    out = os.path.join(FIXTURES, f"{stem}_muscles.csv")
    write_fixture(out, rows)
    print(f"{out}: {N_SAMPLES} samples, {len(muscles)} muscles, {len(rows)} values")


if __name__ == "__main__":
    run(MODELS, reference)
