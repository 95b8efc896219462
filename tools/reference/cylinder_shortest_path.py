#!/usr/bin/env python3
"""Is OpenSim 4.6's length of arm26's BRA (one WrapCylinder, TRI) the shortest wrapped path?

Not a fixture generator: a check behind the geodesic tolerance of arm26_paths_match_opensim
(crates/cadence-osim/tests/osim_paths.rs). For every sample of arm26_paths.csv where OpenSim wraps
BRA, it prints

  OpenSim   GeometryPath::getLength (a single-wrap path: no tangency loop in 4.6)
  shortest  the shortest path from the points before and after the wrap over the cylinder, the
            same way round as OpenSim's tangent points, found here independently: its
            cross-section is the 2-D shortest path round the circle, so the tangent points are at
            the 2-D tangent angles, and for those the length is a convex function of the two
            tangent heights, minimised by Newton's method
  loop      OpenSim 4.6 again with a second, distant wrap object on BRA's path, so that it treats
            the path as multi-wrap and runs its 0.1-degree tangency loop (which does not iterate
            when the arc is shorter than 4 mm)
  Cadence   optional: the geodesic lengths, one "sample length" line each, from
            CADENCE_PATH_DEBUG=arm26,BRA,<sample> cargo test -p cadence-osim --release
            --test osim_paths debug_one_path -- --nocapture

Run from the repository root:  python3 tools/reference/cylinder_shortest_path.py [lengths.txt]
"""

import csv
import math
import os
import sys

import numpy as np
import opensim as osim

from osim_fixture import FIXTURES, SHARED_MODELS, load

MODEL = dict(SHARED_MODELS)["arm26"]
MUSCLE, BODY, CYLINDER = "BRA", "r_humerus", "TRI"


def m33(r):
    return np.array([[r.get(i, j) for j in range(3)] for i in range(3)])


def v3(v):
    return np.array([v.get(i) for i in range(3)])


def with_second_wrap():
    model = osim.Model(MODEL)
    model.updProbeSet().clearAndDestroy()
    model.updControllerSet().clearAndDestroy()
    model.updConstraintSet().clearAndDestroy()
    far = osim.WrapCylinder()
    far.setName("far_away")
    far.set_radius(0.001)
    far.set_length(0.001)
    far.set_translation(osim.Vec3(5, 5, 5))
    model.updBodySet().get(BODY).addWrapObject(far)
    model.getMuscles().get(MUSCLE).updGeometryPath().addPathWrap(far)
    model.finalizeConnections()
    return model, model.initSystem()


def set_q(model, state, q):
    cs = model.getCoordinateSet()
    for i in range(cs.getSize()):
        cs.get(i).setValue(state, q[cs.get(i).getName()], False)
    model.realizePosition(state)


def opensim_path(model, state):
    """Length; path points and tangent points in the cylinder's frame; the wrap's arc."""
    gp = model.getMuscles().get(MUSCLE).getGeometryPath()
    wo = osim.WrapCylinder.safeDownCast(model.getBodySet().get(BODY).getWrapObject(CYLINDER))
    xf, xw = wo.getFrame().getTransformInGround(state), wo.getTransform()
    rot = m33(xf.R()) @ m33(xw.R())
    origin = v3(xf.p()) + m33(xf.R()) @ v3(xw.p())
    cur = gp.getCurrentPath(state)
    points, tangents, arc = [], [], None
    for j in range(cur.getSize()):
        p = cur.get(j)
        x = rot.T @ (v3(p.getLocationInGround(state)) - origin)
        w = osim.PathWrapPoint.safeDownCast(p)
        if w is None:
            points.append(x)
        else:
            tangents.append((len(points), x))
            arc = w.getWrapLength(state)
    return gp.getLength(state), points, tangents, arc, wo.get_radius()


def shortest_over_cylinder(p1, p2, t1, t2, r):
    """Shortest p1 -> surface -> p2 (axis z) going round the way t1 -> t2 does (see the top)."""

    def tangent_angle(p, t):
        base, half = math.atan2(p[1], p[0]), math.acos(r / math.hypot(p[0], p[1]))
        near = math.atan2(t[1], t[0])
        return min((base + half, base - half), key=lambda f: abs((f - near + math.pi) % (2 * math.pi) - math.pi))

    f1, f2 = tangent_angle(p1, t1), tangent_angle(p2, t2)
    dphi = abs((f2 - f1 + math.pi) % (2 * math.pi) - math.pi)
    d1 = math.hypot(p1[0] - r * math.cos(f1), p1[1] - r * math.sin(f1))
    d2 = math.hypot(p2[0] - r * math.cos(f2), p2[1] - r * math.sin(f2))

    def length(z):
        return math.hypot(d1, z[0] - p1[2]) + math.hypot(r * dphi, z[1] - z[0]) + math.hypot(d2, p2[2] - z[1])

    z, h, e = np.array([t1[2], t2[2]]), 1e-6, np.eye(2) * 1e-6
    for _ in range(50):
        g = np.array([(length(z + e[i]) - length(z - e[i])) / (2 * h) for i in range(2)])
        hess = np.array([[(length(z + e[i] + e[j]) - length(z + e[i] - e[j]) - length(z - e[i] + e[j]) + length(z - e[i] - e[j])) / (4 * h * h) for j in range(2)] for i in range(2)])
        step = np.linalg.solve(hess, g)
        z = z - step
        if np.abs(step).max() < 1e-14:
            break
    return length(z)


def main():
    osim.Logger.removeFileSink()
    osim.Logger.setLevelString("error")
    cadence = {}
    if len(sys.argv) > 1:
        for line in open(sys.argv[1]):
            k, v = line.split()
            cadence[int(k)] = float(v)
    rows = list(csv.DictReader(open(os.path.join(FIXTURES, "arm26_paths.csv"))))
    wrapped = sorted({int(r["sample"]) for r in rows if r["quantity"] == "wrapped" and r["name"] == MUSCLE and float(r["value"]) == 1.0})
    model, state = load(MODEL)
    model2, state2 = with_second_wrap()
    print("sample  OpenSim       shortest      loop          (OpenSim-shortest)/shortest  (loop-s)/s  (Cadence-s)/s")
    for k in wrapped:
        q = {r["name"]: float(r["value"]) for r in rows if int(r["sample"]) == k and r["quantity"] == "q"}
        set_q(model, state, q)
        set_q(model2, state2, q)
        length, points, tangents, arc, r = opensim_path(model, state)
        (j, t1), (_, t2) = tangents
        a, b = points[j - 1], points[j]
        straight = sum(np.linalg.norm(y - x) for x, y in zip(points, points[1:]))
        assert abs(straight - np.linalg.norm(b - a) + np.linalg.norm(t1 - a) + arc + np.linalg.norm(b - t2) - length) < 1e-12
        s = straight - np.linalg.norm(b - a) + shortest_over_cylinder(a, b, t1, t2, r)
        loop = model2.getMuscles().get(MUSCLE).getGeometryPath().getLength(state2)
        c = f"{(cadence[k] - s) / s:+.1e}" if k in cadence else ""
        print(f"{k:>4}    {length:.10f}  {s:.10f}  {loop:.10f}  {(length - s) / s:+.2e}                    {(loop - s) / s:+.1e}    {c}")


if __name__ == "__main__":
    main()
