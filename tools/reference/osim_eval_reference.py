#!/usr/bin/env python3
"""OpenSim 4.6 reference values for `cadence eval` at the default pose and one motion-file pose
(crates/cadence-osim/tests/osim_eval.rs and crates/cadence-cli/tests/eval.rs).

For each model below, with its ConstraintSet, ControllerSet and ProbeSet removed (as in the other
osim_*_reference.py scripts: moment arms are then plain partial derivatives, and the eval command
does not enforce constraints either), sample 0 is the default state: every coordinate at its default
value, every speed 0, time 0 (for the 3-D models in PATHS_ONLY the muscle forces and tau_force
of sample 0 are in <stem>_eval_forces.csv); gait10dof18musc has a sample 1, the coordinates of one row of
subject01_walk_IK.mot (t = 0.8 s, converted from degrees by OpenSim), speeds 0, and a sample 2,
the same pose with speeds, written to fixtures/gait10dof18musc_eval_states.sto for Cadence to
read (paths only: with speeds OpenSim's equilibrium splits the lengthening between fibre and
tendon, Cadence's does not). Every muscle's activation is set to ACTIVATION and
Model::equilibrateMuscles is called. Forces and muscles are looked up among all the model's
components (2D_gait keeps its muscles and contact forces in <components>, not in its ForceSet). Written to crates/cadence-osim/tests/fixtures/<stem>_eval.csv
(columns sample,quantity,name,index,value):

  time, activation the state's time and the activation used (name empty)
  q, qd            coordinate values and speeds (name = coordinate)
  pos              every body's origin in ground (name = body, index = 0..2)
  length, speed    GeometryPath length and lengthening speed (name = muscle)
  wrapped          1 if OpenSim's current path holds wrap tangent points, else 0
  ma               GeometryPath::computeMomentArm (name = muscle, index = coordinate), for every
                   coordinate whose moment arm or ma_fd is not zero
  ma_fd            -dL/dq by central differences of getLength (h = 1e-7), where it differs from
                   ma by more than 1e-8 (elsewhere it is ma, up to the differences' error): on
                   wrapped paths and on paths with MovingPathPoints (Park's *_NoPatella muscles)
                   OpenSim's computeMomentArm is not the derivative of its own length
  tendon_force, fiber_force, active_fiber_force, passive_fiber_force
                   per muscle after equilibrateMuscles and realizeAcceleration
  tau_id           inverse dynamics at zero accelerations with every force off (gravity only):
                   InverseDynamicsSolver::solve, per coordinate
  tau_force        the generalised force of each force element other than a muscle (name =
                   force, index = coordinate): tau_id with every force off minus tau_id with
                   only that force on, where not zero (a muscle's is tendon_force * ma)

Every joint of these models has u = qdot (checked), so mobility forces are generalised forces.

Run from the repository root:  python3 tools/reference/osim_eval_reference.py [stem ...]
"""

import os
import sys

import opensim as osim

from osim_fixture import SHARED, SHARED_MODELS, FIXTURES, coordinates, load, run, write_fixture

ACTIVATION = 0.5
H = 1e-7
_shared = dict(SHARED_MODELS)
WALK_IK = os.path.join(SHARED, "opensim-models", "subject01_walk_IK.mot")
# (fixture stem, model path, [(motion file, time of one of its rows)] for samples 1, 2, ...)
MODELS = [
    ("arm26", _shared["arm26"], []),
    ("leg6dof9musc", _shared["leg6dof9musc"], []),
    ("gait10dof18musc", _shared["gait10dof18musc"], [(WALK_IK, 0.8)]),
    ("2D_gait", os.path.join(SHARED, "moco-examples", "example2DWalking", "2D_gait.osim"), []),
    ("Pedaling_Model", _shared["Pedaling_Model"], []),
    ("subject01_metabolics", _shared["subject01_metabolics"], []),
    ("subject_walk_scaled", os.path.join(SHARED, "moco-examples", "example3DWalking", "subject_walk_scaled.osim"), []),
    ("Falisse_et_al_2022", os.path.join(SHARED, "predsim", "Falisse_et_al_2022", "Falisse_et_al_2022.osim"), []),
]
# The 3-D models (80 and 92 muscles) get paths only in <stem>_eval.csv (no muscle forces, no
# tau_force) and those forces in <stem>_eval_forces.csv, which keeps each file under 50 KB.
STATES = os.path.join(FIXTURES, "gait10dof18musc_eval_states.sto")
PATHS_ONLY = {"subject_walk_scaled", "Falisse_et_al_2022"}
FORCE_QUANTITIES = {"tendon_force", "fiber_force", "active_fiber_force", "passive_fiber_force", "tau_force"}


def vec(v):
    return [v.get(i) for i in range(v.size())]


def u_slots(state, coords):
    """Index of each coordinate's speed in state.getU(); checks that qdot = u for it."""
    out = []
    for c in coords:
        state.setU(osim.Vector(state.getNU(), 0.0))
        c.setSpeedValue(state, 0.123456789)
        hits = [i for i, x in enumerate(vec(state.getU())) if abs(x - 0.123456789) < 1e-12]
        if len(hits) != 1:
            sys.exit(f"cannot locate the speed slot of coordinate {c.getName()}")
        out.append(hits[0])
    state.setU(osim.Vector(state.getNU(), 0.0))
    return out


def inverse_dynamics(model, state, ui):
    tau = vec(osim.InverseDynamicsSolver(model).solve(state, osim.Vector(state.getNU(), 0.0)))
    return [tau[i] for i in ui]


def pose_from_motion(model, coords, motion, time):
    """Coordinate values of the motion file's row at `time` (an exact row time), converted to
    radians by OpenSim (SimbodyEngine::convertDegreesToRadians)."""
    sto = osim.Storage(motion)
    model.getSimbodyEngine().convertDegreesToRadians(sto)
    arr = sto.getColumnLabels()
    labels = [arr.get(i) for i in range(arr.getSize())]
    for i in range(sto.getSize()):
        sv = sto.getStateVector(i)
        if abs(sv.getTime() - time) < 1e-9:
            data = sv.getData()
            return [data.get(labels.index(c.getName()) - 1) for c in coords]
    sys.exit(f"{motion}: no row at time {time}")


def write_states(model, coords, t, q, qd, path):
    """One row of coordinate values and speeds (radians), labelled with their state paths."""
    labels = osim.StdVectorString()
    row = osim.RowVector(2 * len(coords))
    for i, (c, v, u) in enumerate(zip(coords, q, qd)):
        labels.append(c.getAbsolutePathString() + "/value")
        labels.append(c.getAbsolutePathString() + "/speed")
        row[2 * i] = float(v)
        row[2 * i + 1] = float(u)
    table = osim.TimeSeriesTable()
    table.setColumnLabels(labels)
    table.appendRow(t, row)
    table.addTableMetaDataString("inDegrees", "no")
    osim.STOFileAdapter.write(table, path)


def length_derivative(model, state, gp, c):
    """dL/dq by central differences of GeometryPath::getLength (h = H); q is restored."""
    q0 = c.getValue(state)
    c.setValue(state, q0 + H, False)
    model.realizePosition(state)
    lp = gp.getLength(state)
    c.setValue(state, q0 - H, False)
    model.realizePosition(state)
    lm = gp.getLength(state)
    c.setValue(state, q0, False)
    model.realizeAcceleration(state)
    return (lp - lm) / (2 * H)


def sample(model, state, coords, names, ui, force_list, muscles, k, t, q, paths_only=False, qd=None):
    """The rows of sample k: the model at time t, coordinates q and speeds qd (default 0); with
    paths_only no muscle forces and no tau_force."""
    for c, v in zip(coords, q):
        c.setValue(state, float(v), False)
    for c, v in zip(coords, qd or [0.0] * len(coords)):
        c.setSpeedValue(state, float(v))
    state.setTime(t)
    for m in muscles:
        m.setActivation(state, ACTIVATION)
    for f in force_list:
        f.setAppliesForce(state, True)
    model.equilibrateMuscles(state)
    model.realizeAcceleration(state)
    rows = [(k, "time", "", "", t), (k, "activation", "", "", ACTIVATION)]
    for c in coords:
        rows.append((k, "q", c.getName(), "", c.getValue(state)))
        rows.append((k, "qd", c.getName(), "", c.getSpeedValue(state)))
    bodies = [model.getGround()] + [model.getBodySet().get(i) for i in range(model.getBodySet().getSize())]
    for b in bodies:
        p = b.getPositionInGround(state)
        for i in range(3):
            rows.append((k, "pos", b.getName(), str(i), p.get(i)))
    for m in muscles:
        gp = m.getGeometryPath()
        cur = gp.getCurrentPath(state)
        wrapped = any(osim.PathWrapPoint.safeDownCast(cur.get(j)) is not None for j in range(cur.getSize()))
        rows.append((k, "length", m.getName(), "", gp.getLength(state)))
        rows.append((k, "speed", m.getName(), "", gp.getLengtheningSpeed(state)))
        rows.append((k, "wrapped", m.getName(), "", 1.0 if wrapped else 0.0))
        for c in coords:
            ma = gp.computeMomentArm(state, c)
            fd = -length_derivative(model, state, gp, c)
            if ma != 0.0 or abs(fd) > 1e-9:
                rows.append((k, "ma", m.getName(), c.getName(), ma))
                if abs(ma - fd) > 1e-8:
                    rows.append((k, "ma_fd", m.getName(), c.getName(), fd))
        if paths_only:
            continue
        rows.append((k, "tendon_force", m.getName(), "", m.getTendonForce(state)))
        rows.append((k, "fiber_force", m.getName(), "", m.getFiberForce(state)))
        rows.append((k, "active_fiber_force", m.getName(), "", m.getActiveFiberForce(state)))
        rows.append((k, "passive_fiber_force", m.getName(), "", m.getPassiveFiberForce(state)))
    for f in force_list:
        f.setAppliesForce(state, False)
    model.realizeAcceleration(state)
    tau_none = inverse_dynamics(model, state, ui)
    for n, v in zip(names, tau_none):
        rows.append((k, "tau_id", n, "", v))
    # Muscles apply F_t * computeMomentArm (osim_muscle_reference.py checks it to 5e-14), so
    # only the other forces are written.
    for f in (f for f in force_list if osim.Muscle.safeDownCast(f) is None and not paths_only):
        f.setAppliesForce(state, True)
        model.realizeAcceleration(state)
        tau_f = inverse_dynamics(model, state, ui)
        f.setAppliesForce(state, False)
        for n, a, b in zip(names, tau_none, tau_f):
            if a - b != 0.0:
                rows.append((k, "tau_force", f.getName(), n, a - b))
    return rows


def reference(stem, path, poses):
    model, state = load(path)
    coords = coordinates(model)
    names = [c.getName() for c in coords]
    ui = u_slots(state, coords)
    if sorted(ui) != list(range(state.getNU())):
        sys.exit(f"{stem}: coordinates do not cover every mobility")
    # Every force of the model, in the ForceSet or (2D_gait) among the model's components.
    force_list = [f for f in (osim.Force.safeDownCast(c) for c in model.getComponentsList()) if f is not None]
    muscles = [m for m in (osim.Muscle.safeDownCast(f) for f in force_list) if m is not None]
    state = model.initializeState()
    rows = sample(model, state, coords, names, ui, force_list, muscles, 0, 0.0, [c.getDefaultValue() for c in coords], stem in PATHS_ONLY)
    for k, (motion, t) in enumerate(poses, start=1):
        state = model.initializeState()
        rows += sample(model, state, coords, names, ui, force_list, muscles, k, t, pose_from_motion(model, coords, motion, t))
    if stem == "gait10dof18musc":
        # Sample 2: the pose of sample 1 with speeds, from a states file written here.
        t, q = 0.8, pose_from_motion(model, coords, WALK_IK, 0.8)
        qd = [0.5 * (-1) ** i * (1 + 0.1 * i) for i in range(len(coords))]
        write_states(model, coords, t, q, qd, STATES)
        state = model.initializeState()
        rows += sample(model, state, coords, names, ui, force_list, muscles, 2, t, q, True, qd)
    out = os.path.join(FIXTURES, f"{stem}_eval.csv")
    write_fixture(out, rows)
    print(f"{out}: {len(rows)} values")
    if stem in PATHS_ONLY:
        # The forces of sample 0 in a second file.
        state = model.initializeState()
        full = sample(model, state, coords, names, ui, force_list, muscles, 0, 0.0, [c.getDefaultValue() for c in coords])
        forces = [r for r in full if r[1] in FORCE_QUANTITIES]
        out = os.path.join(FIXTURES, f"{stem}_eval_forces.csv")
        write_fixture(out, forces)
        print(f"{out}: {len(forces)} values")


if __name__ == "__main__":
    run(MODELS, reference)
