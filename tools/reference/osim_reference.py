#!/usr/bin/env python3
"""OpenSim 4.6 reference values for the .osim reader (crates/cadence-osim/tests/osim_reference.rs).

For each model below, with all forces, constraints, controllers and probes removed (gravity
stays), a few deterministic states are sampled (seeded RNG; coordinates uniform within their
range, clipped to +-pi for rotations; speeds and accelerations uniform in +-2 and +-5) and
OpenSim's answers are written to crates/cadence-osim/tests/fixtures/<model>_reference.csv:

  q, qd, qdd       the state and the accelerations used (per coordinate)
  pos, rot         every body's origin and rotation matrix (row-major) in ground
  M                mass matrix (row coordinate, column coordinate)
  tau              inverse dynamics: generalised forces that give qdd, with gravity
  fd_qdd           forward dynamics with no applied force but gravity

Everything is keyed by coordinate and body NAME, never by index: OpenSim orders its mobilities
(and states) differently from the file.

Speeds are coordinate rates qdot. Simbody's generalised speeds u equal qdot for every joint
except BallJoint and FreeJoint rotations, whose u are angular velocity components; the script
converts with Simbody's N matrix (qdot = N u) so the fixtures are all in qdot terms:
M_q = N^-T M_u N^-1, tau_q = N^-T tau_u, udot = N^-1 (qdd - Ndot u).

Run from the repository root:  python3 tools/reference/osim_reference.py
"""

import math
import os
import sys

import numpy as np
import opensim as osim

from osim_fixture import FIXTURES, SHARED_MODELS, coordinates, load, run, write_fixture

# (fixture stem, model path, seed)
MODELS = [(stem, path, 101 + i) for i, (stem, path) in enumerate(SHARED_MODELS)] + [
    ("joints4", os.path.join(FIXTURES, "joints4.osim"), 106),
    ("joints3", os.path.join(FIXTURES, "joints3.osim"), 107),
]
N_RANDOM = 3


def vec(v):
    return np.array([v.get(i) for i in range(v.size())])


def to_vector(a):
    out = osim.Vector(len(a), 0.0)
    for i, x in enumerate(a):
        out.set(i, float(x))
    return out


def slot_indices(model, state, coords):
    """Index of each coordinate's q in state.getQ() and of its speed in state.getU()."""
    qi, ui = [], []
    for c in coords:
        for setter, getter, out in ((c.setValue, state.getQ, qi), (c.setSpeedValue, state.getU, ui)):
            state.setQ(osim.Vector(state.getNQ(), 0.0))
            state.setU(osim.Vector(state.getNU(), 0.0))
            if setter is c.setValue:
                setter(state, 0.123456789, False)
            else:
                setter(state, 0.123456789)
            hits = [i for i, x in enumerate(vec(getter())) if abs(x - 0.123456789) < 1e-12]
            if len(hits) != 1:
                sys.exit(f"cannot locate the state slot of coordinate {c.getName()}")
            out.append(hits[0])
    return qi, ui


def n_matrix(matter, state, qi, nu):
    """Rows of N (qdot = N u) for the coordinates' q slots: a square nc x nu matrix."""
    cols = []
    for k in range(nu):
        e = np.zeros(nu)
        e[k] = 1.0
        out = osim.Vector()
        matter.multiplyByN(state, False, to_vector(e), out)
        cols.append(vec(out)[qi])
    return np.array(cols).T


def sample_states(coords, rng):
    """Default pose at rest, then N_RANDOM random states."""
    states = []
    nc = len(coords)
    states.append((np.array([c.getDefaultValue() for c in coords]), np.zeros(nc), np.zeros(nc)))
    for _ in range(N_RANDOM):
        q = np.empty(nc)
        for i, c in enumerate(coords):
            lo, hi = c.getRangeMin(), c.getRangeMax()
            if c.getMotionType() != osim.Coordinate.Translational:
                lo, hi = max(lo, -math.pi), min(hi, math.pi)
            q[i] = rng.uniform(lo, hi)
        states.append((q, rng.uniform(-2.0, 2.0, nc), rng.uniform(-5.0, 5.0, nc)))
    return states


def reference(stem, path, seed):
    # Nothing but bodies, joints and gravity.
    model, state = load(path, forces=False)
    matter = model.getMatterSubsystem()
    coords = coordinates(model)
    names = [c.getName() for c in coords]
    qi, ui = slot_indices(model, state, coords)
    nu = state.getNU()
    if sorted(ui) != list(range(nu)):
        sys.exit(f"{stem}: coordinates do not cover every mobility")
    bodies = [model.getGround()] + [model.getBodySet().get(i) for i in range(model.getBodySet().getSize())]
    rng = np.random.default_rng(seed)
    rows = []
    for k, (q, qd, qdd) in enumerate(sample_states(coords, rng)):
        state.setQ(osim.Vector(state.getNQ(), 0.0))
        state.setU(osim.Vector(nu, 0.0))
        for c, v in zip(coords, q):
            c.setValue(state, float(v), False)
        model.realizePosition(state)
        # Columns of N_c are per u slot; reorder them to coordinate order (u slot ui[j] <-> coord j).
        n_c = n_matrix(matter, state, qi, nu)[:, ui]
        n_inv = np.linalg.inv(n_c)
        u_c = n_inv @ qd
        u = np.zeros(nu)
        u[ui] = u_c
        state.setU(to_vector(u))
        model.realizeVelocity(state)
        if np.abs(vec(state.getQDot())[qi] - qd).max() > 1e-12:
            sys.exit(f"{stem}: the coordinate rates did not take")
        for i, n in enumerate(names):
            rows += [(k, "q", n, "", q[i]), (k, "qd", n, "", qd[i]), (k, "qdd", n, "", qdd[i])]
        for b in bodies:
            x = b.getTransformInGround(state)
            for i in range(3):
                rows.append((k, "pos", b.getName(), str(i), x.p().get(i)))
                for j in range(3):
                    rows.append((k, "rot", b.getName(), f"{i}{j}", x.R().get(i, j)))
        m_u = osim.Matrix()
        matter.calcM(state, m_u)
        m_u = np.array([[m_u.get(i, j) for j in range(nu)] for i in range(nu)])[np.ix_(ui, ui)]
        m_q = n_inv.T @ m_u @ n_inv
        for i, a in enumerate(names):
            for j, b in enumerate(names):
                rows.append((k, "M", a, b, m_q[i, j]))
        # Inverse dynamics (gravity is the only applied force left).
        ndot_u = osim.Vector()
        matter.multiplyByNDot(state, False, to_vector(u), ndot_u)
        udot_c = n_inv @ (qdd - vec(ndot_u)[qi])
        udot = np.zeros(nu)
        udot[ui] = udot_c
        tau_u = vec(osim.InverseDynamicsSolver(model).solve(state, to_vector(udot)))[ui]
        tau_q = n_inv.T @ tau_u
        for i, n in enumerate(names):
            rows.append((k, "tau", n, "", tau_q[i]))
        # Forward dynamics under gravity alone.
        model.realizeAcceleration(state)
        fd = vec(state.getQDotDot())[qi]
        for i, n in enumerate(names):
            rows.append((k, "fd_qdd", n, "", fd[i]))
    out = os.path.join(FIXTURES, f"{stem}_reference.csv")
    write_fixture(out, rows)
    print(f"{out}: {len(rows)} values, coordinates {names}")


if __name__ == "__main__":
    run(MODELS, reference)
