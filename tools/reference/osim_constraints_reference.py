#!/usr/bin/env python3
"""OpenSim 4.6 reference values for the constraints a study enforces through their position
error (crates/cadence-osim/tests/osim_constraints.rs): PointOnLineConstraint, WeldConstraint
and CoordinateCouplerConstraint (with a nonlinear SimmSpline), in one 3-D model.

constraints4.osim (written by OpenSim 4.6 from the XML in constraints4_model, its comments
stripped): every joint a
CustomJoint whose axes are the identity of their coordinates (so speeds are coordinate rates):
  link1  three rotations on ground;   link2  one rotation (z) on link1;
  link3  one rotation (x) on link2, coupled to link2's by a SimmSpline;
  block  six coordinates on ground, welded to link3 through offset frames on both;
  bead   six coordinates on ground, a point of it held on a line fixed in link1.
17 coordinates, 9 constraint equations, gravity on.

constraints4_dynamics.csv (sample,quantity,name,index,value): per sample, q and qd of every
coordinate and qdd (OpenSim's accelerations after realizeAcceleration, constraints enforced).
Each sample's q is assembled by OpenSim (accuracy 1e-12) from a seeded random pose, and its
speeds are a seeded random vector projected onto the constraints' velocity null space (the
velocity errors' matrix is found column by column from Simbody's own UErr), so that the
accelerations compared do not depend on how each kind writes its velocity error off the
manifold.

Run from the repository root:  python3 tools/reference/osim_constraints_reference.py
"""

import os

import numpy as np
import opensim as osim

from osim_fixture import FIXTURES, FREE, custom_joint, run, write_as_opensim, write_fixture

MODEL = os.path.join(FIXTURES, "constraints4.osim")


def body(name, mass, com, inertia):
    return f'<Body name="{name}"><mass>{mass}</mass><mass_center>{com}</mass_center><inertia>{inertia}</inertia></Body>'


def constraints4_model():
    """constraints4.osim: 4.x XML read by OpenSim 4.6 and written back by it."""
    bodies = "".join([
        body("link1", 1.5, "0 -0.2 0.01", "0.02 0.005 0.02 0.001 0 0.002"),
        body("link2", 1.0, "0.01 -0.15 0", "0.01 0.003 0.011 0 0.0005 0"),
        body("link3", 0.6, "0 -0.1 0.02", "0.004 0.002 0.005 0 0 0.0003"),
        body("block", 0.8, "0.02 0 -0.01", "0.003 0.004 0.002 0.0002 0 0"),
        body("bead", 0.3, "0 0.01 0", "0.001 0.0012 0.0009 0 0 0"),
    ])
    joints = "".join([
        custom_joint("j1", "/ground", "/bodyset/link1", ["l1_rx", "l1_ry", "l1_rz"], ["1 0 0", "0 1 0", "0 0 1"], ["r"] * 3),
        custom_joint("j2", "/bodyset/link1", "/bodyset/link2", ["l2_rz"], ["0 0 1"], ["r"], "0 -0.4 0"),
        custom_joint("j3", "/bodyset/link2", "/bodyset/link3", ["l3_rx"], ["1 0 0"], ["r"], "0 -0.3 0"),
        custom_joint("jb", "/ground", "/bodyset/block", ["b_rx", "b_ry", "b_rz", "b_tx", "b_ty", "b_tz"], *FREE),
        custom_joint("jd", "/ground", "/bodyset/bead", ["d_rx", "d_ry", "d_rz", "d_tx", "d_ty", "d_tz"], *FREE),
    ])
    text = f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="constraints4">
<gravity>0 -9.80665 0</gravity>
<Ground name="ground"/>
<BodySet name="bodyset"><objects>{bodies}</objects></BodySet>
<JointSet name="jointset"><objects>{joints}</objects></JointSet>
<ConstraintSet name="constraintset"><objects>
<CoordinateCouplerConstraint name="coupler"><isEnforced>true</isEnforced>
<coupled_coordinates_function><SimmSpline name="f"><x>-3 -1.5 -0.5 0 0.6 1.5 3</x><y>-0.9 -0.6 -0.25 0 0.35 0.5 0.7</y></SimmSpline></coupled_coordinates_function>
<independent_coordinate_names>l2_rz</independent_coordinate_names><dependent_coordinate_name>l3_rx</dependent_coordinate_name><scale_factor>1.3</scale_factor></CoordinateCouplerConstraint>
<WeldConstraint name="weld"><isEnforced>true</isEnforced><socket_frame1>link3_weld</socket_frame1><socket_frame2>block_weld</socket_frame2>
<frames><PhysicalOffsetFrame name="link3_weld"><socket_parent>/bodyset/link3</socket_parent><translation>0.02 -0.2 0.03</translation><orientation>0.3 -0.2 0.1</orientation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="block_weld"><socket_parent>/bodyset/block</socket_parent><translation>-0.01 0.05 0</translation><orientation>-0.1 0.25 0.4</orientation></PhysicalOffsetFrame></frames></WeldConstraint>
<PointOnLineConstraint name="on_line"><isEnforced>true</isEnforced><socket_line_body>/bodyset/link1</socket_line_body><socket_follower_body>/bodyset/bead</socket_follower_body>
<line_direction_vec>0.3 0.2 1</line_direction_vec><point_on_line>0.1 -0.2 0.05</point_on_line><point_on_follower>0.02 -0.01 0.03</point_on_follower></PointOnLineConstraint>
</objects></ConstraintSet>
</Model></OpenSimDocument>
"""
    write_as_opensim(text, MODEL, strip_comments=True)


def constraints4(stem, path):
    constraints4_model()
    model = osim.Model(path)
    model.set_assembly_accuracy(1e-12)
    state = model.initSystem()
    cs = model.getCoordinateSet()
    names = [cs.get(i).getName() for i in range(cs.getSize())]
    n = len(names)
    rng = np.random.default_rng(4)
    rows = []
    for k in range(6):
        for name, v in zip(names, rng.uniform(-0.6, 0.6, n)):
            cs.get(name).setValue(state, float(v), False)
        model.assemble(state)
        model.realizePosition(state)
        assert np.max(np.abs(state.getQErr().to_numpy())) < 1e-10, state.getQErr()
        # Simbody's velocity errors are G u; find G a column at a time and project.
        g = []
        for i in range(n):
            for j, name in enumerate(names):
                cs.get(name).setSpeedValue(state, 1.0 if i == j else 0.0)
            model.realizeVelocity(state)
            g.append(state.getUErr().to_numpy().copy())
        g = np.array(g).T
        u = rng.uniform(-1.5, 1.5, n)
        u = u - g.T @ np.linalg.solve(g @ g.T, g @ u)
        for name, w in zip(names, u):
            cs.get(name).setSpeedValue(state, float(w))
        model.realizeAcceleration(state)
        assert np.max(np.abs(state.getUErr().to_numpy())) < 1e-10
        for name in names:
            c = cs.get(name)
            rows += [(k, "q", name, "", c.getValue(state)), (k, "qd", name, "", c.getSpeedValue(state)), (k, "qdd", name, "", c.getAccelerationValue(state))]
    write_fixture(os.path.join(FIXTURES, f"{stem}_dynamics.csv"), rows)


if __name__ == "__main__":
    run([("constraints4", MODEL)], constraints4)
