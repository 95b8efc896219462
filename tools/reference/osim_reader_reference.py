#!/usr/bin/env python3
"""OpenSim 4.6 reference values for reading files that OpenSim upgrades or reads leniently
(crates/cadence-osim/tests/osim_upgrade.rs).

Fixtures written to crates/cadence-osim/tests/fixtures/ (CSV: sample,quantity,name,index,value):

upgrade2x_reader.csv, from upgrade2x.osim (a hand-written OpenSim 2.x file, Version 20301, with
'::' element names and empty property elements; see its header comment), as OpenSim 4.6 loads it:
  sample 0   motion_type (1 rotational, 2 translational, 3 coupled: Coordinate::getMotionType),
             locked (0/1), default_value, range (index 0 and 1) per coordinate; mass per body;
             per muscle max_isometric_force, optimal_fiber_length, tendon_slack_length,
             pennation_angle_at_optimal, FmaxTendonStrain, and length at the default pose
  sample 1-4 q and qd per coordinate, every muscle's length at that pose (the knee inside and
             outside the ConditionalPathPoint's range, the MovingPathPoint moving with it) and
             the CoordinateLimitForce's generalized force (calcLimitForce) at that q and qd
upgrade2x_reference.csv: poses, mass matrix, inverse and forward dynamics as osim_reference.py
  writes them, from a copy of upgrade2x.osim with ankle_q unlocked (Cadence's multibody does not
  lock a coordinate: a study holds it fixed through its bounds, so the dynamics to compare are
  the free ones; OpenSim's setValue refuses to move a locked coordinate).
subject_walk_scaled_motion.csv: sample 0, motion_type per coordinate of the shared
  moco-examples/example3DWalking/subject_walk_scaled.osim (hip_adduction_l and hip_rotation_l
  drive their axes through LinearFunctions of slope -1).

Falisse_et_al_2022_actuators.csv: sample 0, per ActivationCoordinateActuator of the shared
  predsim/Falisse_et_al_2022/Falisse_et_al_2022.osim: optimal_force, activation_time_constant,
  default_activation, min_control, max_control; actuation (computeActuation) with activation
  0.37, and the activation's derivative with that activation and control 0.8.

Run from the repository root:  python3 tools/reference/osim_reader_reference.py
"""

import os
import tempfile

import opensim as osim

import osim_reference
from osim_fixture import FIXTURES, SHARED, run, write_fixture

UPGRADE = os.path.join(FIXTURES, "upgrade2x.osim")
WALK = os.path.join(SHARED, "moco-examples", "example3DWalking", "subject_walk_scaled.osim")
POSES = [
    {"hip_q": 0.3, "knee_neg": -1.8, "knee_tilt": 0.1, "knee_slide": 0.02},
    {"hip_q": -0.5, "knee_neg": -0.4, "knee_tilt": -0.2, "knee_slide": -0.03},
    {"hip_q": 1.2, "knee_neg": -2.2, "knee_tilt": 0.3, "knee_slide": 0.0},
    {"hip_q": 0.0, "knee_neg": -0.45, "knee_tilt": 0.0, "knee_slide": 0.04},
]
# knee_neg speed per pose (rad/s), for the limit force's damping.
SPEEDS = [0.5, -1.0, 2.0, 0.3]


def scalars(name, values):
    """Sample-0 rows (quantity -> value) for one component."""
    return [(0, q, name, "", v) for q, v in values.items()]


def motion_type(c):
    return {osim.Coordinate.Rotational: 1, osim.Coordinate.Translational: 2, osim.Coordinate.Coupled: 3}[c.getMotionType()]


def reader(stem, path):
    model = osim.Model(path)
    state = model.initSystem()
    cs = model.getCoordinateSet()
    rows = []
    for i in range(cs.getSize()):
        c = cs.get(i)
        n = c.getName()
        rows += [(0, "motion_type", n, "", motion_type(c)), (0, "locked", n, "", int(c.get_locked())), (0, "default_value", n, "", c.getDefaultValue())]
        rows += [(0, "range", n, 0, c.getRangeMin()), (0, "range", n, 1, c.getRangeMax())]
    bs = model.getBodySet()
    for i in range(bs.getSize()):
        rows.append((0, "mass", bs.get(i).getName(), "", bs.get(i).getMass()))
    muscles = model.getMuscles()
    model.realizePosition(state)
    for i in range(muscles.getSize()):
        m = muscles.get(i)
        t = osim.Thelen2003Muscle.safeDownCast(m)
        n = m.getName()
        rows += scalars(n, {
            "max_isometric_force": m.getMaxIsometricForce(),
            "optimal_fiber_length": m.getOptimalFiberLength(),
            "tendon_slack_length": m.getTendonSlackLength(),
            "pennation_angle_at_optimal": m.getPennationAngleAtOptimalFiberLength(),
            "FmaxTendonStrain": t.get_FmaxTendonStrain(),
            "length": m.getLength(state),
        })
    limit = osim.CoordinateLimitForce.safeDownCast(model.getForceSet().get("knee_limit"))
    for k, (pose, speed) in enumerate(zip(POSES, SPEEDS), start=1):
        for n, v in pose.items():
            cs.get(n).setValue(state, v, False)
            cs.get(n).setSpeedValue(state, speed if n == "knee_neg" else 0.0)
            rows.append((k, "q", n, "", v))
            rows.append((k, "qd", n, "", speed if n == "knee_neg" else 0.0))
        model.realizeVelocity(state)
        for i in range(muscles.getSize()):
            rows.append((k, "length", muscles.get(i).getName(), "", muscles.get(i).getLength(state)))
        rows.append((k, "limit_force", "knee_limit", "", limit.calcLimitForce(state)))
    write_fixture(os.path.join(FIXTURES, f"{stem}_reader.csv"), rows)

    # The free dynamics, with the lock taken off (see the docstring).
    text = open(path).read().replace("<locked>true</locked>", "<locked>false</locked>")
    with tempfile.TemporaryDirectory() as d:
        unlocked = os.path.join(d, os.path.basename(path))
        with open(unlocked, "w") as f:
            f.write(text)
        osim_reference.reference(stem, unlocked, 108)


def motion_types(stem, path):
    model = osim.Model(path)
    model.initSystem()
    cs = model.getCoordinateSet()
    rows = [(0, "motion_type", cs.get(i).getName(), "", motion_type(cs.get(i))) for i in range(cs.getSize())]
    write_fixture(os.path.join(FIXTURES, f"{stem}_motion.csv"), rows)


# Fixture quantity -> OpenSim getter.
ACTUATOR_PROPERTIES = {
    "optimal_force": "getOptimalForce",
    "activation_time_constant": "get_activation_time_constant",
    "default_activation": "get_default_activation",
    "min_control": "getMinControl",
    "max_control": "getMaxControl",
}


def actuators(stem, path):
    model = osim.Model(path)
    state = model.initSystem()
    acts = [a for a in (model.getActuators().get(i) for i in range(model.getActuators().getSize())) if a.getConcreteClassName() == "ActivationCoordinateActuator"]
    controls = model.updControls(state)
    for a in acts:
        a.setStateVariableValue(state, "activation", 0.37)
        a.setControls(osim.Vector(1, 0.8), controls)
    model.setControls(state, controls)
    model.realizeAcceleration(state)
    rows = []
    for a in acts:
        c = osim.ActivationCoordinateActuator.safeDownCast(a)
        n = c.getName()
        rows += scalars(n, {q: getattr(c, getter)() for q, getter in ACTUATOR_PROPERTIES.items()})
        rows += scalars(n, {"actuation": c.getActuation(state), "activation_rate": c.getStateVariableDerivativeValue(state, "activation")})
    write_fixture(os.path.join(FIXTURES, f"{stem}_actuators.csv"), rows)


if __name__ == "__main__":
    run([("upgrade2x", UPGRADE)], reader)
    run([("subject_walk_scaled", WALK)], motion_types)
    run([("Falisse_et_al_2022", os.path.join(SHARED, "predsim", "Falisse_et_al_2022", "Falisse_et_al_2022.osim"))], actuators)
