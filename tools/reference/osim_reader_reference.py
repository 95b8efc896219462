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

forces4.osim (written by OpenSim 4.6, see forces4_model) and forces4_forces.csv: a ball
  (CustomJoint, three rotations and three translations, each the identity of its coordinate, so
  speeds are coordinate rates) with a ContactSphere off its origin and a tilted ContactHalfSpace
  on ground in a HuntCrossleyForce (OpenSim writes its parameters as
  <HuntCrossleyForce::ContactParametersSet>) and, with the same parameters, a
  SmoothSphereHalfSpaceForce; a PathSpring over a ground point to the ball and a PathActuator;
  two ExpressionBasedCoordinateForces (one of the shared 3-D model's, one using every operator
  and most functions); a BushingForce between offset frames on ground and on the ball. Per
  sample: q, qd; the contact forces' and the bushing's record values (force and torque about the
  body origin, in ground, on the ball and on ground); the spring's length,
  lengthening speed and tension; both paths' moment arms (computeMomentArm) about every
  coordinate; the expression forces (getForceMagnitude). Samples 0-7 have the sphere in contact
  and sliding, sample 8 out of contact.

2D_gait_components.csv: the shared moco-examples/example2DWalking/2D_gait.osim, whose muscles,
  contact forces and actuator are in the model's <components>, not its ForceSet: sample 0 the
  number of muscles and of forces (OpenSim's getMuscles, getForceSet are empty there, so counted
  over getComponentsList), per muscle max_isometric_force, optimal_fiber_length,
  tendon_slack_length, pennation_angle_at_optimal and length at the default pose; samples 1-3
  every coordinate's q (uniform in its range, seeded) and every muscle's length.

Run from the repository root:  python3 tools/reference/osim_reader_reference.py
"""

import os
import tempfile

import numpy as np
import opensim as osim

import osim_reference
from osim_fixture import FIXTURES, SHARED, run, write_as_opensim, write_fixture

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


FORCES4 = os.path.join(FIXTURES, "forces4.osim")
BALL_COORDS = ["ball_rx", "ball_ry", "ball_rz", "ball_tx", "ball_ty", "ball_tz"]


def forces4_model():
    """forces4.osim: written here as 4.x XML (OpenSim's Python CustomJoint constructor crashes in
    4.6), then read by OpenSim 4.6 and written back by it, so the file is OpenSim's own."""
    axes = ["1 0 0", "0 1 0", "0 0 1"] * 2
    slots = ["rotation1", "rotation2", "rotation3", "translation1", "translation2", "translation3"]
    transform = "".join(
        f'<TransformAxis name="{slot}"><coordinates>{c}</coordinates><axis>{a}</axis>'
        f'<LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>'
        for slot, c, a in zip(slots, BALL_COORDS, axes)
    )
    coords = "".join(f'<Coordinate name="{c}"><range>-2 2</range></Coordinate>' for c in BALL_COORDS)
    text = f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="forces4">
<gravity>0 -9.80665 0</gravity>
<Ground name="ground"/>
<BodySet name="bodyset"><objects><Body name="ball"><mass>2</mass><mass_center>0 0 0</mass_center>
<inertia>0.01 0.012 0.009 0 0 0</inertia></Body></objects></BodySet>
<JointSet name="jointset"><objects><CustomJoint name="ball_free">
<socket_parent_frame>ground_offset</socket_parent_frame><socket_child_frame>ball_offset</socket_child_frame>
<coordinates>{coords}</coordinates>
<frames><PhysicalOffsetFrame name="ground_offset"><socket_parent>/ground</socket_parent></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="ball_offset"><socket_parent>/bodyset/ball</socket_parent></PhysicalOffsetFrame></frames>
<SpatialTransform>{transform}</SpatialTransform></CustomJoint></objects></JointSet>
<ContactGeometrySet name="contactgeometryset"><objects>
<ContactSphere name="ball_sphere"><socket_frame>/bodyset/ball</socket_frame><location>0.02 -0.01 0.015</location><radius>0.05</radius></ContactSphere>
<ContactHalfSpace name="floor"><socket_frame>/ground</socket_frame><location>0.1 0.02 -0.05</location><orientation>0.05 -0.1 -1.5707963267948966</orientation></ContactHalfSpace>
</objects></ContactGeometrySet>
<ForceSet name="forceset"><objects><HuntCrossleyForce name="ball_contact">
<HuntCrossleyForce::ContactParametersSet name="contact_parameters"><objects><HuntCrossleyForce::ContactParameters>
<geometry>ball_sphere floor</geometry><stiffness>2000000</stiffness><dissipation>1.5</dissipation>
<static_friction>0.9</static_friction><dynamic_friction>0.7</dynamic_friction><viscous_friction>0.3</viscous_friction>
</HuntCrossleyForce::ContactParameters></objects></HuntCrossleyForce::ContactParametersSet>
<transition_velocity>0.2</transition_velocity></HuntCrossleyForce>
<SmoothSphereHalfSpaceForce name="ball_smooth"><socket_sphere>/contactgeometryset/ball_sphere</socket_sphere>
<socket_half_space>/contactgeometryset/floor</socket_half_space><stiffness>2000000</stiffness><dissipation>1.5</dissipation>
<static_friction>0.9</static_friction><dynamic_friction>0.7</dynamic_friction><viscous_friction>0.3</viscous_friction>
<transition_velocity>0.2</transition_velocity><constant_contact_force>1e-5</constant_contact_force>
<hertz_smoothing>300</hertz_smoothing><hunt_crossley_smoothing>50</hunt_crossley_smoothing></SmoothSphereHalfSpaceForce>
<PathSpring name="ball_spring"><GeometryPath name="path"><PathPointSet><objects>
<PathPoint name="s1"><socket_parent_frame>/ground</socket_parent_frame><location>0.3 0.5 0.1</location></PathPoint>
<PathPoint name="s2"><socket_parent_frame>/ground</socket_parent_frame><location>0.1 0.6 0.0</location></PathPoint>
<PathPoint name="s3"><socket_parent_frame>/bodyset/ball</socket_parent_frame><location>0.01 0.02 0.03</location></PathPoint>
</objects></PathPointSet></GeometryPath><resting_length>0.4</resting_length><stiffness>800</stiffness><dissipation>0.2</dissipation></PathSpring>
<PathActuator name="ball_pull"><GeometryPath name="path"><PathPointSet><objects>
<PathPoint name="a1"><socket_parent_frame>/ground</socket_parent_frame><location>-0.2 0.4 -0.1</location></PathPoint>
<PathPoint name="a2"><socket_parent_frame>/bodyset/ball</socket_parent_frame><location>-0.02 0.01 0</location></PathPoint>
</objects></PathPointSet></GeometryPath><optimal_force>50</optimal_force></PathActuator>
<ExpressionBasedCoordinateForce name="ball_rx_passive"><coordinate>ball_rx</coordinate>
<expression>-2.44*exp(5.05*(q-1.81))+1.51*exp(-11.88*(q+0.50))-1.0*qdot</expression></ExpressionBasedCoordinateForce>
<ExpressionBasedCoordinateForce name="ball_ty_syntax"><coordinate>ball_ty</coordinate>
<expression>-(10*q^2+sqrt(abs(qdot)+1))/3+sin(q)*cos(qdot)-max(q,0.1)+min(qdot,0)^3+step(q-0.01)*tanh(qdot)-2^(-q)+square(q)*cube(qdot)/recip(1.5)-log(2+q)*exp(-q)+atan(qdot)*cosh(q)</expression></ExpressionBasedCoordinateForce>
<BushingForce name="ball_bushing"><socket_frame1>ground_bush</socket_frame1><socket_frame2>ball_bush</socket_frame2>
<frames><PhysicalOffsetFrame name="ground_bush"><socket_parent>/ground</socket_parent><translation>0.05 0.1 -0.02</translation><orientation>0.1 0.2 0.3</orientation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="ball_bush"><socket_parent>/bodyset/ball</socket_parent><translation>0.01 -0.02 0.03</translation><orientation>-0.2 0.1 0.05</orientation></PhysicalOffsetFrame></frames>
<rotational_stiffness>30 40 50</rotational_stiffness><translational_stiffness>1000 1200 800</translational_stiffness>
<rotational_damping>0.5 0.6 0.7</rotational_damping><translational_damping>10 12 8</translational_damping></BushingForce>
</objects></ForceSet>
</Model></OpenSimDocument>
"""
    write_as_opensim(text, FORCES4)


def forces4(stem, path):
    forces4_model()
    model = osim.Model(path)
    state = model.initSystem()
    cs = model.getCoordinateSet()
    forces = [model.getForceSet().get(n) for n in ("ball_contact", "ball_smooth", "ball_bushing")]
    spring = osim.PathSpring.safeDownCast(model.getForceSet().get("ball_spring"))
    pull = osim.PathActuator.safeDownCast(model.getForceSet().get("ball_pull"))
    rng = np.random.default_rng(109)
    rows = []
    for k in range(9):
        q = list(rng.uniform(-0.3, 0.3, 3)) + [rng.uniform(-0.2, 0.2), rng.uniform(0.0, 0.06) if k < 8 else 0.5, rng.uniform(-0.2, 0.2)]
        qd = list(rng.uniform(-2, 2, 3)) + list(rng.uniform(-0.5, 0.5, 3))
        for name, v, w in zip(BALL_COORDS, q, qd):
            cs.get(name).setValue(state, float(v), False)
            cs.get(name).setSpeedValue(state, float(w))
            rows += [(k, "q", name, "", v), (k, "qd", name, "", w)]
        model.realizeDynamics(state)
        for f in forces:
            labels, values = f.getRecordLabels(), f.getRecordValues(state)
            for i in range(labels.getSize()):
                rows.append((k, "record", labels.get(i), "", values.get(i)))
        for name in ("ball_rx_passive", "ball_ty_syntax"):
            rows.append((k, "expression_force", name, "", osim.ExpressionBasedCoordinateForce.safeDownCast(model.getForceSet().get(name)).getForceMagnitude(state)))
        rows += [(k, "spring_length", "ball_spring", "", spring.getLength(state)), (k, "spring_speed", "ball_spring", "", spring.getLengtheningSpeed(state))]
        rows.append((k, "spring_tension", "ball_spring", "", spring.getTension(state)))
        for name in BALL_COORDS:
            rows.append((k, "spring_moment_arm", name, "", spring.computeMomentArm(state, cs.get(name))))
            rows.append((k, "pull_moment_arm", name, "", pull.computeMomentArm(state, cs.get(name))))
    write_fixture(os.path.join(FIXTURES, f"{stem}_forces.csv"), rows)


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


def components(stem, path):
    model = osim.Model(path)
    state = model.initSystem()
    muscles = [osim.Muscle.safeDownCast(c) for c in model.getComponentsList() if osim.Muscle.safeDownCast(c) is not None]
    forces = [c for c in model.getComponentsList() if osim.Force.safeDownCast(c) is not None]
    rows = [(0, "count", "muscles", "", len(muscles)), (0, "count", "forces", "", len(forces))]
    for m in muscles:
        rows += scalars(m.getName(), {
            "max_isometric_force": m.getMaxIsometricForce(),
            "optimal_fiber_length": m.getOptimalFiberLength(),
            "tendon_slack_length": m.getTendonSlackLength(),
            "pennation_angle_at_optimal": m.getPennationAngleAtOptimalFiberLength(),
        })
    model.realizePosition(state)
    rows += [(0, "length", m.getName(), "", m.getLength(state)) for m in muscles]
    cs = model.getCoordinateSet()
    rng = np.random.default_rng(110)
    for k in range(1, 4):
        for i in range(cs.getSize()):
            c = cs.get(i)
            v = rng.uniform(c.getRangeMin(), c.getRangeMax())
            c.setValue(state, float(v), False)
            rows.append((k, "q", c.getName(), "", v))
        model.realizePosition(state)
        rows += [(k, "length", m.getName(), "", m.getLength(state)) for m in muscles]
    write_fixture(os.path.join(FIXTURES, f"{stem}_components.csv"), rows)


if __name__ == "__main__":
    run([("upgrade2x", UPGRADE)], reader)
    run([("subject_walk_scaled", WALK)], motion_types)
    run([("forces4", FORCES4)], forces4)
    run([("2D_gait", os.path.join(SHARED, "moco-examples", "example2DWalking", "2D_gait.osim"))], components)
    run([("Falisse_et_al_2022", os.path.join(SHARED, "predsim", "Falisse_et_al_2022", "Falisse_et_al_2022.osim"))], actuators)
