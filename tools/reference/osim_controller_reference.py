#!/usr/bin/env python3
"""OpenSim 4.6 reference values for a PrescribedController
(crates/cadence-osim/tests/osim_controller.rs).

controller4.osim (built here with OpenSim's API and written by OpenSim 4.6, its comments
stripped): a pendulum (PinJoint) with three CoordinateActuators (tau_a, tau_b, tau_c) and a
DeGrooteFregly2016Muscle from ground to the link. A PrescribedController sets tau_b (SimmSpline),
the muscle (PiecewiseLinearFunction) and tau_a (LinearFunction), listed in that order, not the
ForceSet's; tau_c is left to the problem.

controller4_controls.csv (sample,quantity,name,index,value): per sample the time and every
actuator's control as OpenSim computes it (Model::getControls after realizeVelocity: the
controller's value for the controlled ones, 0 for tau_c), at seven times in and beyond the
functions' knots.

Run from the repository root:  python3 tools/reference/osim_controller_reference.py
"""

import os

import opensim as osim

from osim_fixture import FIXTURES, run, strip_xml_comments, write_fixture

MODEL = os.path.join(FIXTURES, "controller4.osim")
TIMES = [0.0, 0.13, 0.3, 0.5, 0.71, 1.0, 1.2]


def controller4_model():
    model = osim.Model()
    model.setName("controller4")
    link = osim.Body("link", 1.0, osim.Vec3(0.5, 0, 0), osim.Inertia(0.1, 0.1, 0.1))
    model.addBody(link)
    model.addJoint(osim.PinJoint("pin", model.getGround(), osim.Vec3(0), osim.Vec3(0), link, osim.Vec3(0), osim.Vec3(0)))
    acts = {}
    for name in ["tau_a", "tau_b", "tau_c"]:
        a = osim.CoordinateActuator("pin_coord_0")
        a.setName(name)
        a.setOptimalForce(10.0)
        model.addForce(a)
        acts[name] = a
    muscle = osim.DeGrooteFregly2016Muscle()
    muscle.setName("flexor")
    muscle.setMaxIsometricForce(300.0)
    muscle.setOptimalFiberLength(0.2)
    muscle.setTendonSlackLength(0.25)
    muscle.addNewPathPoint("origin", model.getGround(), osim.Vec3(0.0, 0.3, 0.0))
    muscle.addNewPathPoint("insertion", link, osim.Vec3(0.4, 0.02, 0.0))
    model.addForce(muscle)
    controller = osim.PrescribedController()
    controller.setName("schedule")
    for name in ["tau_b", "flexor", "tau_a"]:
        controller.addActuator(muscle if name == "flexor" else acts[name])
    spline = osim.SimmSpline()
    for t, v in [(0.0, 0.0), (0.25, 0.5), (0.5, 0.4), (1.0, -0.2)]:
        spline.addPoint(t, v)
    ramp = osim.PiecewiseLinearFunction()
    for t, v in [(0.0, 0.1), (0.4, 0.6), (1.0, 0.3)]:
        ramp.addPoint(t, v)
    controller.prescribeControlForActuator("tau_b", spline)
    controller.prescribeControlForActuator("flexor", ramp)
    controller.prescribeControlForActuator("tau_a", osim.LinearFunction(2.0, 0.1))
    model.addController(controller)
    model.finalizeConnections()
    model.initSystem()
    model.printToXML(MODEL)
    strip_xml_comments(MODEL)


def controller4(stem, path):
    controller4_model()
    model = osim.Model(path)
    state = model.initSystem()
    actuators = model.getActuators()
    rows = []
    for k, t in enumerate(TIMES):
        state.setTime(t)
        model.realizeVelocity(state)
        controls = model.getControls(state)
        rows.append((k, "time", "", "", t))
        for i in range(actuators.getSize()):
            rows.append((k, "control", actuators.get(i).getName(), "", controls.get(i)))
    write_fixture(os.path.join(FIXTURES, f"{stem}_controls.csv"), rows)


if __name__ == "__main__":
    run([("controller4", MODEL)], controller4)
