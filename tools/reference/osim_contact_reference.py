#!/usr/bin/env python3
"""OpenSim 4.6 reference values for a HuntCrossleyForce with several parameter sets and every
kind of pair it computes (crates/cadence-osim/tests/osim_contact.rs).

contact4.osim (written by OpenSim 4.6 from the XML in contact4_model, its comments stripped):
two balls on ground, each a CustomJoint whose six axes are the identity of their coordinates
(so speeds are coordinate rates), with a ContactSphere each (radius 0.05 off ball1's origin,
0.04 on ball2's), a tilted floor and a wall (ContactHalfSpaces on ground). One
HuntCrossleyForce, two parameter sets with different stiffness, dissipation and friction:
  A: ball1's sphere and the floor,  B: ball2's sphere and the wall (no viscous friction),
so its contacts are ball1-floor (A with A), ball1-wall and ball1-ball2 and ball2-floor (A with B)
and ball2-wall (B with B).

contact4_forces.csv (sample,quantity,name,index,value): per sample q and qd of every
coordinate, and the force's record values (getRecordLabels / getRecordValues: force and torque
about each body's origin, in ground, on each body). Ten seeded samples around a pose where every
pair overlaps; the first is out of contact everywhere.

contact4_mesh.osim and contact4_mesh_forces.csv: the same, with a ContactMesh (tetra.obj, a
tetrahedron) on ball2 in parameter set B. Simbody's HuntCrossleyForce computes point contacts
only, so OpenSim applies no force between the mesh and anything: the records equal contact4's.

Run from the repository root:  python3 tools/reference/osim_contact_reference.py
"""

import os

import numpy as np
import opensim as osim

from osim_fixture import FIXTURES, FREE, custom_joint, run, write_as_opensim, write_fixture

MODEL = os.path.join(FIXTURES, "contact4.osim")
MESH_MODEL = os.path.join(FIXTURES, "contact4_mesh.osim")
MESH = os.path.join(FIXTURES, "tetra.obj")
# A closed tetrahedron, faces wound outward.
TETRA = """v 0 0 0
v 0.05 0 0
v 0 0.05 0
v 0 0 0.05
f 1 3 2
f 1 2 4
f 1 4 3
f 2 3 4
"""
BALLS = ["ball1", "ball2"]
AXES = ["rx", "ry", "rz", "tx", "ty", "tz"]


def parameters(geometry, stiffness, dissipation, static, dynamic, viscous):
    return (f"<HuntCrossleyForce::ContactParameters><geometry>{geometry}</geometry><stiffness>{stiffness}</stiffness>"
            f"<dissipation>{dissipation}</dissipation><static_friction>{static}</static_friction>"
            f"<dynamic_friction>{dynamic}</dynamic_friction><viscous_friction>{viscous}</viscous_friction></HuntCrossleyForce::ContactParameters>")


def contact4_model(path):
    """contact4.osim, or (path MESH_MODEL) the same with a ContactMesh on ball2 in set B."""
    mesh = path == MESH_MODEL
    mesh_geometry = '<ContactMesh name="ball2_mesh"><socket_frame>/bodyset/ball2</socket_frame><location>-0.02 -0.07 -0.02</location><filename>tetra.obj</filename></ContactMesh>' if mesh else ""
    text = f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="contact4">
<gravity>0 -9.80665 0</gravity>
<Ground name="ground"/>
<BodySet name="bodyset"><objects>
<Body name="ball1"><mass>2</mass><mass_center>0 0 0</mass_center><inertia>0.01 0.012 0.009 0 0 0</inertia></Body>
<Body name="ball2"><mass>1</mass><mass_center>0 0 0</mass_center><inertia>0.005 0.006 0.004 0 0 0</inertia></Body>
</objects></BodySet>
<JointSet name="jointset"><objects>{"".join(custom_joint(f"{b}_free", "/ground", f"/bodyset/{b}", [f"{b}_{a}" for a in AXES], *FREE) for b in BALLS)}</objects></JointSet>
<ContactGeometrySet name="contactgeometryset"><objects>
<ContactSphere name="ball1_sphere"><socket_frame>/bodyset/ball1</socket_frame><location>0.01 0 0</location><radius>0.05</radius></ContactSphere>
<ContactSphere name="ball2_sphere"><socket_frame>/bodyset/ball2</socket_frame><location>0 0 0</location><radius>0.04</radius></ContactSphere>
<ContactHalfSpace name="floor"><socket_frame>/ground</socket_frame><location>0.1 0 -0.05</location><orientation>0.05 -0.1 -1.5707963267948966</orientation></ContactHalfSpace>
<ContactHalfSpace name="wall"><socket_frame>/ground</socket_frame><location>0.3 0 0</location><orientation>0 0.2 0.1</orientation></ContactHalfSpace>
{mesh_geometry}</objects></ContactGeometrySet>
<ForceSet name="forceset"><objects><HuntCrossleyForce name="contact">
<HuntCrossleyForce::ContactParametersSet name="contact_parameters"><objects>
{parameters("ball1_sphere floor", 2000000, 1.5, 0.9, 0.7, 0.3)}
{parameters("ball2_sphere wall" + (" ball2_mesh" if mesh else ""), 500000, 0.8, 0.6, 0.4, 0)}
</objects></HuntCrossleyForce::ContactParametersSet>
<transition_velocity>0.15</transition_velocity></HuntCrossleyForce>
</objects></ForceSet>
</Model></OpenSimDocument>
"""
    if mesh:
        with open(MESH, "w") as f:
            f.write(TETRA)
    write_as_opensim(text, path, strip_comments=True, beside=[MESH] if mesh else [])


def contact4(stem, path):
    contact4_model(path)
    model = osim.Model(path)
    state = model.initSystem()
    cs = model.getCoordinateSet()
    force = model.getForceSet().get("contact")
    # Every pair overlaps near this pose: ball1 against the floor, the wall and ball2.
    centre = {"ball1": [0.0, 0.0, 0.0, 0.255, 0.035, 0.0], "ball2": [0.0, 0.0, 0.0, 0.27, 0.03, 0.07]}
    rng = np.random.default_rng(44)
    rows = []
    for k in range(10):
        for b in BALLS:
            q = np.array(centre[b]) + np.concatenate([rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.012, 0.012, 3)])
            if k == 0:
                # Lifted above the floor, away from the wall and from each other.
                q[3] -= 0.6 if b == "ball1" else 0.9
                q[4] += 0.5
            qd = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-0.5, 0.5, 3)])
            for a, v, w in zip(AXES, q, qd):
                cs.get(f"{b}_{a}").setValue(state, float(v), False)
                cs.get(f"{b}_{a}").setSpeedValue(state, float(w))
                rows += [(k, "q", f"{b}_{a}", "", v), (k, "qd", f"{b}_{a}", "", w)]
        model.realizeDynamics(state)
        labels, values = force.getRecordLabels(), force.getRecordValues(state)
        for i in range(labels.getSize()):
            rows.append((k, "record", labels.get(i), "", values.get(i)))
    write_fixture(os.path.join(FIXTURES, f"{stem}_forces.csv"), rows)


if __name__ == "__main__":
    run([("contact4", MODEL), ("contact4_mesh", MESH_MODEL)], contact4)
