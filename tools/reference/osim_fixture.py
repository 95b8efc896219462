"""What the osim_*_reference.py scripts share: where the data and fixtures are, the fixture CSV
format (sample,quantity,name,index,value; values as Python reprs) and the command line."""

import csv
import os
import re
import shutil
import sys
import tempfile

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
FIXTURES = os.path.join(ROOT, "crates", "cadence-osim", "tests", "fixtures")
SHARED = os.path.abspath(os.path.join(ROOT, "..", "shared", "data"))

# The five shared models: (fixture stem, model path).
SHARED_MODELS = [
    ("Pedaling_Model", os.path.join(SHARED, "park2020", "Pedaling_Model.osim")),
    ("arm26", os.path.join(SHARED, "opensim-models", "arm26.osim")),
    ("leg6dof9musc", os.path.join(SHARED, "opensim-models", "leg6dof9musc.osim")),
    ("gait10dof18musc", os.path.join(SHARED, "opensim-models", "gait10dof18musc.osim")),
    ("subject01_metabolics", os.path.join(SHARED, "opensim-models", "subject01_metabolics.osim")),
]


def write_as_opensim(text, out, strip_comments=False, beside=()):
    """Write the model XML `text` as OpenSim 4.6 reads and prints it back, so that a fixture
    model is OpenSim's own file; `strip_comments` drops OpenSim's property comments (most of
    the file) and keeps the elements; `beside` are files the model reads (meshes), copied next
    to the draft."""
    with tempfile.TemporaryDirectory() as d:
        draft = os.path.join(d, os.path.basename(out))
        with open(draft, "w") as f:
            f.write(text)
        for extra in beside:
            shutil.copy(extra, d)
        model = osim.Model(draft)
        model.initSystem()
        model.printToXML(out)
    if strip_comments:
        strip_xml_comments(out)


def strip_xml_comments(path):
    """Drop the comments OpenSim writes above each property (most of a model file)."""
    with open(path) as f:
        text = re.sub(r"[ \t]*<!--.*?-->\n?", "", f.read(), flags=re.S)
    with open(path, "w") as f:
        f.write(text)


def custom_joint(name, parent, child, coords, axes, kinds, parent_offset="0 0 0"):
    """A CustomJoint XML whose axes are the identity of their coordinates (speeds are coordinate
    rates): coordinate i turns (kind "r") or slides ("t") along axes[i], a unit axis."""
    # Each coordinate in the slot whose default axis is its own, so that the unused slots keep
    # three independent axes (OpenSim refuses collinear ones).
    used = {}
    for c, a, k in zip(coords, axes, kinds):
        i = [float(v) for v in a.split()].index(1.0)
        used[("rotation" if k == "r" else "translation") + str(i + 1)] = (c, a)
    axes_xml = ""
    for slot, default in zip(["rotation1", "rotation2", "rotation3", "translation1", "translation2", "translation3"], ["1 0 0", "0 1 0", "0 0 1"] * 2):
        if slot in used:
            c, a = used[slot]
            axes_xml += f'<TransformAxis name="{slot}"><coordinates>{c}</coordinates><axis>{a}</axis><LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction></TransformAxis>'
        else:
            axes_xml += f'<TransformAxis name="{slot}"><coordinates></coordinates><axis>{default}</axis><Constant name="function"><value>0</value></Constant></TransformAxis>'
    coords_xml = "".join(f'<Coordinate name="{c}"><range>-3 3</range></Coordinate>' for c in coords)
    return f"""<CustomJoint name="{name}"><socket_parent_frame>{name}_parent</socket_parent_frame><socket_child_frame>{name}_child</socket_child_frame>
<coordinates>{coords_xml}</coordinates>
<frames><PhysicalOffsetFrame name="{name}_parent"><socket_parent>{parent}</socket_parent><translation>{parent_offset}</translation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="{name}_child"><socket_parent>{child}</socket_parent></PhysicalOffsetFrame></frames>
<SpatialTransform>{axes_xml}</SpatialTransform></CustomJoint>"""


# Axes and kinds of a custom_joint with six coordinates: rx, ry, rz, tx, ty, tz.
FREE = (["1 0 0", "0 1 0", "0 0 1"] * 2, ["r"] * 3 + ["t"] * 3)


def write_fixture(out, rows):
    """rows: (sample, quantity, name, index, value) tuples."""
    with open(out, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["sample", "quantity", "name", "index", "value"])
        for r in rows:
            w.writerow([r[0], r[1], r[2], r[3], repr(float(r[4]))])


def run(models, reference):
    """reference(*entry) for every entry of models whose stem (entry[0]) is named on the command
    line, or for all of them when none is."""
    # OpenSim would write opensim.log into each model's folder (shared/ is read-only data).
    osim.Logger.removeFileSink()
    osim.Logger.setLevelString("error")
    if not os.path.isdir(SHARED):
        sys.exit(f"shared data not found at {SHARED}")
    os.makedirs(FIXTURES, exist_ok=True)
    only = sys.argv[1:]
    for entry in models:
        if not only or entry[0] in only:
            reference(*entry)


def load(path, forces=True, muscles_apply=True):
    """The model with its ProbeSet, ControllerSet and ConstraintSet removed (probes and
    controllers refer to forces, so they go first); with forces=False its ForceSet too (bodies,
    joints and gravity are left); with muscles_apply=False every muscle's appliesForce off."""
    model = osim.Model(path)
    model.updProbeSet().clearAndDestroy()
    model.updControllerSet().clearAndDestroy()
    if not forces:
        model.updForceSet().clearAndDestroy()
    model.updConstraintSet().clearAndDestroy()
    if not muscles_apply:
        for i in range(model.getMuscles().getSize()):
            model.getMuscles().get(i).set_appliesForce(False)
    model.finalizeConnections()
    state = model.initSystem()
    return model, state


def coordinates(model):
    cs = model.getCoordinateSet()
    return [cs.get(i) for i in range(cs.getSize())]


def mid_range_pose(coords, rng):
    """Every coordinate uniform in the middle half of its range (rotations clipped to +-pi
    first): at the ends many muscles go slack (zero force, fibre clamped at its minimum
    length), which tests little."""
    import math
    q = []
    for c in coords:
        lo, hi = c.getRangeMin(), c.getRangeMax()
        if c.getMotionType() != osim.Coordinate.Translational:
            lo, hi = max(lo, -math.pi), min(hi, math.pi)
        q.append(rng.uniform(lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo)))
    return q
