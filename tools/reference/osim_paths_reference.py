#!/usr/bin/env python3
"""OpenSim 4.6 reference values for muscle paths (with wrapping) and other forces
(crates/cadence-osim/tests/osim_paths.rs).

For each model below, with its ConstraintSet, ControllerSet and ProbeSet removed (so that
OpenSim's moment arms are plain partial derivatives: MomentArmSolver otherwise adds the effect of
coupled coordinates), deterministic states are sampled: the default pose and N_RANDOM states
with every coordinate uniform in its range (rotations clipped to +-pi), seeded per model. For
Park's model the 31 nodes of his optimum (N31_Equal_Optimal_States.sto, set by name) follow.
Written to crates/cadence-osim/tests/fixtures/<model>_paths.csv:

  q         coordinate values of the sample (name = coordinate)
  time      the state's time (PrescribedForce functions are functions of time)
  length    GeometryPath::getLength, wraps as in the file (name = muscle)
  wrapped   1 if OpenSim's current path holds wrap tangent points, else 0
  length_fresh  the same path's length from its points' current locations (PathWrapPoint::
            getLocation, put in ground through its frame) instead of Point::getLocationInGround,
            which OpenSim 4.6 caches at the first query and so leaves at the first wrapping pass
            when a path has two or more wrap objects (written only for such paths)
  ma_fresh  -d(length_fresh)/dq by central differences, same coordinates as ma
  ma        GeometryPath::computeMomentArm (name = muscle, index = coordinate), for every
            coordinate whose moment arm or central-difference derivative is not zero
  ma_fd     -dL/dq by central differences of getLength (h = 1e-7), same coordinates
  spring    PointToPointSpring::getRecordValues, 12 values (index 0..11)
  prescribed PrescribedForce::getRecordValues (index 0..)
  fd_passive forward-dynamics accelerations at zero speeds with every muscle disabled, so that
            only gravity and the other forces (Park: springs, crank torque) act (name = coordinate)

Run from the repository root:  python3 tools/reference/osim_paths_reference.py
"""

import math
import os

import numpy as np
import opensim as osim

from osim_fixture import FIXTURES, SHARED, SHARED_MODELS, coordinates, load, run, write_fixture
PARK_OPTIMUM = os.path.join(SHARED, "park2020", "N31_Equal_Optimal_States.sto")

# (fixture stem, model path, seed, random samples)
MODELS = [(stem, path, 201 + i, n) for i, ((stem, path), n) in enumerate(zip(SHARED_MODELS, [16, 30, 10, 10, 10]))] + [
    ("wraps4", os.path.join(FIXTURES, "wraps4.osim"), 206, 40),
]
H = 1e-7


def random_states(coords, rng, n):
    out = [np.array([c.getDefaultValue() for c in coords])]
    for _ in range(n):
        q = []
        for c in coords:
            lo, hi = c.getRangeMin(), c.getRangeMax()
            if c.getMotionType() != osim.Coordinate.Translational:
                lo, hi = max(lo, -math.pi), min(hi, math.pi)
            q.append(rng.uniform(lo, hi))
        out.append(np.array(q))
    return [(0.0, q) for q in out]


def park_optimum_states(coords):
    table = osim.TimeSeriesTable(PARK_OPTIMUM)
    labels = list(table.getColumnLabels())
    times = list(table.getIndependentColumn())
    out = []
    for r, t in enumerate(times):
        row = table.getRowAtIndex(r)
        q = [row[labels.index(c.getName())] for c in coords]
        out.append((t, np.array(q)))
    return out


def fresh_length(gp, state):
    """Path length from the points' current local locations (see the module docstring)."""
    cur = gp.getCurrentPath(state)
    pts = []
    for j in range(cur.getSize()):
        p = cur.get(j)
        w = osim.PathWrapPoint.safeDownCast(p)
        x = p.getParentFrame().getTransformInGround(state)
        loc = w.getLocation(state) if w else p.getLocation(state)
        g = x.R().multiply(loc)
        pts.append((w, np.array([g.get(i) + x.p().get(i) for i in range(3)])))
    total = 0.0
    for (w1, a), (w2, b) in zip(pts, pts[1:]):
        if w1 is not None and w2 is not None and w1.getWrapObject().getName() == w2.getWrapObject().getName():
            total += w2.getWrapLength(state)
        else:
            total += float(np.linalg.norm(b - a))
    return total


def set_q(model, state, coords, q, t=0.0):
    state.setTime(t)
    for c, v in zip(coords, q):
        c.setValue(state, float(v), False)
    model.realizePosition(state)


def reference(stem, path, seed, n_random):
    model, state = load(path)
    coords = coordinates(model)
    names = [c.getName() for c in coords]
    rng = np.random.default_rng(seed)
    samples = random_states(coords, rng, n_random)
    if stem == "Pedaling_Model":
        samples += park_optimum_states(coords)
    muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]
    forces = model.getForceSet()
    springs = [osim.PointToPointSpring.safeDownCast(forces.get(i)) for i in range(forces.getSize())]
    springs = [s for s in springs if s is not None]
    prescribed = [osim.PrescribedForce.safeDownCast(forces.get(i)) for i in range(forces.getSize())]
    prescribed = [p for p in prescribed if p is not None]
    # The same model without muscles, for the accelerations the other forces produce.
    passive, pstate = load(path, muscles_apply=False)
    pcoords = coordinates(passive)
    rows = []
    for k, (t, q) in enumerate(samples):
        set_q(passive, pstate, pcoords, q, t)
        pstate.setU(osim.Vector(pstate.getNU(), 0.0))
        passive.realizeAcceleration(pstate)
        for c in pcoords:
            rows.append((k, "fd_passive", c.getName(), "", c.getAccelerationValue(pstate)))
        set_q(model, state, coords, q, t)
        rows.append((k, "time", "", "", t))
        for n, v in zip(names, q):
            rows.append((k, "q", n, "", v))
        for m in muscles:
            gp = m.getGeometryPath()
            length = gp.getLength(state)
            cur = gp.getCurrentPath(state)
            wrapped = any(osim.PathWrapPoint.safeDownCast(cur.get(j)) is not None for j in range(cur.getSize()))
            multi = gp.getWrapSet().getSize() > 1
            rows.append((k, "length", m.getName(), "", length))
            rows.append((k, "wrapped", m.getName(), "", 1.0 if wrapped else 0.0))
            if multi:
                rows.append((k, "length_fresh", m.getName(), "", fresh_length(gp, state)))
            for i, c in enumerate(coords):
                ma = gp.computeMomentArm(state, c)
                qp, qm = q.copy(), q.copy()
                qp[i] += H
                qm[i] -= H
                set_q(model, state, coords, qp, t)
                lp, fp = gp.getLength(state), fresh_length(gp, state) if multi else 0.0
                set_q(model, state, coords, qm, t)
                lm, fm = gp.getLength(state), fresh_length(gp, state) if multi else 0.0
                set_q(model, state, coords, q, t)
                fd = -(lp - lm) / (2 * H)
                if ma != 0.0 or abs(fd) > 1e-9:
                    rows.append((k, "ma", m.getName(), c.getName(), ma))
                    rows.append((k, "ma_fd", m.getName(), c.getName(), fd))
                    if multi:
                        rows.append((k, "ma_fresh", m.getName(), c.getName(), -(fp - fm) / (2 * H)))
        model.realizeDynamics(state)
        for s in springs:
            v = s.getRecordValues(state)
            for i in range(v.getSize()):
                rows.append((k, "spring", s.getName(), str(i), v.get(i)))
        for p in prescribed:
            v = p.getRecordValues(state)
            for i in range(v.getSize()):
                rows.append((k, "prescribed", p.getName(), str(i), v.get(i)))
    out = os.path.join(FIXTURES, f"{stem}_paths.csv")
    write_fixture(out, rows)
    print(f"{out}: {len(samples)} samples, {len(rows)} values")


if __name__ == "__main__":
    run(MODELS, reference)
