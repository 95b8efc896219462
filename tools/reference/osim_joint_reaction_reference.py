#!/usr/bin/env python3
"""OpenSim 4.6 joint reaction loads at given states, for Cadence's `joint_reactions`
(crates/cadence-studies/tests/joint_reactions.rs).

For each model below (ProbeSet, ControllerSet and ConstraintSet removed, as the other
osim_*_reference.py scripts do; every force other than the muscles removed too, so that the
only applied loads are gravity and the muscles), at one state: every coordinate in the middle
half of its range (seeded), every speed uniform in [-1, 1] rad/s or m/s, every muscle's
activation 0.4, then Model::equilibrateMuscles and realizeAcceleration (forward dynamics gives
the accelerations). Sample 0 is the model with every muscle's wrap objects removed from its
path (the reaction algorithm alone, exact); sample 1 the model as it is (its wrapped paths:
there the tangent points carry OpenSim's wrapping tolerance); sample 2 the model without wraps
with every muscle's appliesForce off (gravity alone: the dynamics without the paths). Written per model to
crates/cadence-osim/tests/fixtures/<stem>_reactions.csv (columns sample,quantity,name,index,value):

  q, qd, qdd        coordinate values, speeds and accelerations (name = coordinate)
  tendon_force      each muscle's tension (N)
  reaction_force    Joint::calcReactionOnChildExpressedInGround, force part (name = joint,
                    index 0..2): the load the joint applies to its child body at the child's
                    joint frame origin, ground axes
  reaction_moment   its moment part, about that point

Every joint of these models has u = qdot, so speeds and accelerations are coordinate rates.

Run from the repository root:  python3 tools/reference/osim_joint_reaction_reference.py [stem ...]
"""

import os
import random

import opensim as osim

from osim_fixture import SHARED, SHARED_MODELS, FIXTURES, coordinates, mid_range_pose, run, write_fixture

ACTIVATION = 0.4
_shared = dict(SHARED_MODELS)
MODELS = [
    ("arm26", _shared["arm26"]),
    ("gait10dof18musc", _shared["gait10dof18musc"]),
    ("subject_walk_scaled", os.path.join(SHARED, "moco-examples", "example3DWalking", "subject_walk_scaled.osim")),
]


def reference(stem, path):
    rows = sample(path, 0, wraps=False) + sample(path, 1, wraps=True) + sample(path, 2, wraps=False, apply_muscles=False)
    out = os.path.join(FIXTURES, f"{stem}_reactions.csv")
    write_fixture(out, rows)
    print(f"{stem}: {len(rows)} rows -> {out}")


def sample(path, k, wraps, apply_muscles=True):
    model = osim.Model(path)
    model.updProbeSet().clearAndDestroy()
    model.updControllerSet().clearAndDestroy()
    model.updConstraintSet().clearAndDestroy()
    fs = model.updForceSet()
    for i in reversed(range(fs.getSize())):
        if osim.Muscle.safeDownCast(fs.get(i)) is None:
            fs.remove(i)
    if not apply_muscles:
        for i in range(model.getMuscles().getSize()):
            model.getMuscles().get(i).set_appliesForce(False)
    if not wraps:
        for i in range(model.getMuscles().getSize()):
            model.getMuscles().get(i).updGeometryPath().updWrapSet().clearAndDestroy()
    model.finalizeConnections()
    state = model.initSystem()
    coords = coordinates(model)
    rng = random.Random(7)
    q = mid_range_pose(coords, rng)
    qd = [rng.uniform(-1.0, 1.0) for _ in coords]
    for c, v, u in zip(coords, q, qd):
        c.setValue(state, v, False)
        c.setSpeedValue(state, u)
    muscles = model.getMuscles()
    for i in range(muscles.getSize()):
        muscles.get(i).setActivation(state, ACTIVATION)
    model.equilibrateMuscles(state)
    model.realizeAcceleration(state)
    rows = []
    for c, v, u in zip(coords, q, qd):
        rows += [(k, "q", c.getName(), "", c.getValue(state)), (k, "qd", c.getName(), "", c.getSpeedValue(state)),
                 (k, "qdd", c.getName(), "", c.getAccelerationValue(state))]
    for i in range(muscles.getSize()):
        m = muscles.get(i)
        rows.append((k, "tendon_force", m.getName(), "", m.getTendonForce(state) if apply_muscles else 0.0))
    joints = model.getJointSet()
    for j in range(joints.getSize()):
        joint = joints.get(j)
        r = joint.calcReactionOnChildExpressedInGround(state)
        moment, force = r.get(0), r.get(1)
        for i in range(3):
            rows.append((k, "reaction_force", joint.getName(), i, force.get(i)))
            rows.append((k, "reaction_moment", joint.getName(), i, moment.get(i)))
    return rows


if __name__ == "__main__":
    run(MODELS, reference)
