#!/usr/bin/env python3
"""OpenSim 4.6 reference values for Schutte1993Muscle_Deprecated
(crates/cadence-osim/tests/osim_schutte.rs). OpenSim's Python bindings do not wrap the class,
so the model is written as XML and read back by OpenSim, and the muscles are used through the
Muscle interface.

schutte4.osim (written by OpenSim 4.6, comments stripped): a pendulum (PinJoint) with two
Schutte1993Muscle_Deprecated from ground to the link: 'default' leaves every curve and constant
to OpenSim's defaults (its passive force is then OpenSim's exponential), 'custom' gives its own
SimmSpline curves, time_scale, activation1, activation2 and damping.

schutte4_states.csv (sample,quantity,name,index,value): per sample the coordinate's q and qd,
and per muscle the state it is given (activation, excitation, fiber_length: the equilibrium
fibre length times a seeded factor in [0.9, 1.1], so that both the shortening and the
lengthening branch of the force-velocity relation are met) and what OpenSim computes there
(realizeAcceleration): length, speed, pennation_angle, tendon_length, tendon_force,
passive_fiber_force, active_fiber_force, and the state derivatives fiber_length_dot and
activation_dot; and, at activation 0.5 after Model::equilibrateMuscles, eq_fiber_length and
eq_tendon_force (OpenSim's iteration stops within 0.01 N of equilibrium).

Run from the repository root:  python3 tools/reference/osim_schutte_reference.py
"""

import os

import numpy as np
import opensim as osim

from osim_fixture import FIXTURES, run, write_as_opensim, write_fixture

MODEL = os.path.join(FIXTURES, "schutte4.osim")
MUSCLES = ["default", "custom"]


def spline(tag, xs, ys):
    return f"<{tag}><SimmSpline><x>{' '.join(map(str, xs))}</x><y>{' '.join(map(str, ys))}</y></SimmSpline></{tag}>"


def muscle(name, insertion, extra):
    return f"""<Schutte1993Muscle_Deprecated name="{name}"><GeometryPath name="path"><PathPointSet><objects>
<PathPoint name="o"><socket_parent_frame>/ground</socket_parent_frame><location>0 0.25 0</location></PathPoint>
<PathPoint name="i"><socket_parent_frame>/bodyset/link</socket_parent_frame><location>{insertion}</location></PathPoint>
</objects></PathPointSet></GeometryPath>{extra}</Schutte1993Muscle_Deprecated>"""


def schutte4_model():
    default = "<max_isometric_force>500</max_isometric_force><optimal_fiber_length>0.1</optimal_fiber_length><tendon_slack_length>0.2</tendon_slack_length><pennation_angle_at_optimal>0.3</pennation_angle_at_optimal>"
    custom = ("<max_isometric_force>800</max_isometric_force><optimal_fiber_length>0.12</optimal_fiber_length><tendon_slack_length>0.15</tendon_slack_length>"
              "<pennation_angle_at_optimal>0.15</pennation_angle_at_optimal><time_scale>0.08</time_scale><activation1>6</activation1><activation2>1.2</activation2><damping>0.05</damping>"
              + spline("tendon_force_length_curve", [-1, 0, 0.01, 0.02, 0.04, 0.08, 0.2], [0, 0, 0.05, 0.25, 1.0, 2.6, 7.4])
              + spline("active_force_length_curve", [0.4, 0.6, 0.8, 1.0, 1.2, 1.5, 1.8], [0, 0.3, 0.8, 1.0, 0.8, 0.2, 0])
              + spline("passive_force_length_curve", [0.8, 1.0, 1.2, 1.4, 1.6], [0, 0, 0.1, 0.5, 1.5]))
    text = f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="schutte4">
<gravity>0 -9.80665 0</gravity>
<Ground name="ground"/>
<BodySet name="bodyset"><objects><Body name="link"><mass>1</mass><mass_center>0.5 0 0</mass_center><inertia>0.1 0.1 0.1 0 0 0</inertia></Body></objects></BodySet>
<JointSet name="jointset"><objects><PinJoint name="pin"><socket_parent_frame>g</socket_parent_frame><socket_child_frame>l</socket_child_frame>
<coordinates><Coordinate name="q"><range>-3 3</range></Coordinate></coordinates>
<frames><PhysicalOffsetFrame name="g"><socket_parent>/ground</socket_parent></PhysicalOffsetFrame><PhysicalOffsetFrame name="l"><socket_parent>/bodyset/link</socket_parent></PhysicalOffsetFrame></frames></PinJoint></objects></JointSet>
<ForceSet name="forceset"><objects>{muscle("default", "0.28 0.02 0", default)}{muscle("custom", "0.24 -0.03 0", custom)}</objects></ForceSet>
</Model></OpenSimDocument>
"""
    write_as_opensim(text, MODEL, strip_comments=True)


def schutte4(stem, path):
    schutte4_model()
    model = osim.Model(path)
    model.initSystem()
    coord = model.getCoordinateSet().get(0)
    muscles = [model.getMuscles().get(n) for n in MUSCLES]
    rng = np.random.default_rng(1993)
    rows = []
    for k in range(8):
        q, qd = rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0)
        rows += [(k, "q", "q", "", q), (k, "qd", "q", "", qd)]
        # The equilibrium in a state of its own: after equilibrateMuscles, OpenSim 4.6 keeps
        # this muscle's cached fibre length and passive force when the fibre length state is
        # set again (its state derivatives and tendon force are recomputed).
        eq = model.initializeState()
        coord.setValue(eq, float(q))
        coord.setSpeedValue(eq, float(qd))
        for m in muscles:
            m.setActivation(eq, 0.5)
        model.equilibrateMuscles(eq)
        model.realizeDynamics(eq)
        eq_fiber = {m.getName(): m.getFiberLength(eq) for m in muscles}
        for m in muscles:
            rows += [(k, "eq_fiber_length", m.getName(), "", eq_fiber[m.getName()]), (k, "eq_tendon_force", m.getName(), "", m.getTendonForce(eq))]
        state = model.initializeState()
        coord.setValue(state, float(q))
        coord.setSpeedValue(state, float(qd))
        controls = model.updControls(state)
        for m in muscles:
            a, e, factor = rng.uniform(0.05, 1.0), rng.uniform(0.0, 1.0), rng.uniform(0.9, 1.1)
            l_m = eq_fiber[m.getName()] * factor
            m.setActivation(state, float(a))
            m.setStateVariableValue(state, "fiber_length", float(l_m))
            m.setControls(osim.Vector(1, float(e)), controls)
            rows += [(k, "activation", m.getName(), "", a), (k, "excitation", m.getName(), "", e), (k, "fiber_length", m.getName(), "", l_m)]
        model.setControls(state, controls)
        model.realizeAcceleration(state)
        for m in muscles:
            n = m.getName()
            rows += [
                (k, "length", n, "", m.getLength(state)),
                (k, "speed", n, "", m.getLengtheningSpeed(state)),
                (k, "pennation_angle", n, "", m.getPennationAngle(state)),
                (k, "tendon_length", n, "", m.getTendonLength(state)),
                (k, "tendon_force", n, "", m.getTendonForce(state)),
                (k, "passive_fiber_force", n, "", m.getPassiveFiberForce(state)),
                (k, "active_fiber_force", n, "", m.getActiveFiberForce(state)),
                (k, "fiber_length_dot", n, "", m.getStateVariableDerivativeValue(state, "fiber_length")),
                (k, "activation_dot", n, "", m.getStateVariableDerivativeValue(state, "activation")),
            ]
    write_fixture(os.path.join(FIXTURES, f"{stem}_states.csv"), rows)


if __name__ == "__main__":
    run([("schutte4", MODEL)], schutte4)
