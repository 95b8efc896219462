#!/usr/bin/env python3
"""OpenSim 4.6 reference values for Cadence's FunctionBasedPath reader
(crates/cadence-osim/tests/function_paths.rs): Moco's example3DWalking model with its
FunctionBasedPathSet file applied (ModOpReplacePathsWithFunctionBasedPaths), at two states:
sample 0 every coordinate at its default, sample 1 every coordinate in the middle half of its
range and every speed in [-1, 1] (seeded). Per muscle: `length` (getLength), `speed`
(getLengtheningSpeed), and `ma` (computeMomentArm, index = coordinate) for each coordinate its
path function takes. Constraints removed (the patella's coordinate set independently).
Written to crates/cadence-osim/tests/fixtures/subject_walk_scaled_fbp.csv.

Run from the repository root:  python3 tools/reference/osim_function_paths_reference.py
"""

import os
import random

import opensim as osim

from osim_fixture import SHARED, FIXTURES, coordinates, mid_range_pose, write_fixture

D = os.path.join(SHARED, "moco-examples", "example3DWalking")


def main():
    osim.Logger.removeFileSink()
    osim.Logger.setLevelString("error")
    mp = osim.ModelProcessor(os.path.join(D, "subject_walk_scaled.osim"))
    mp.append(osim.ModOpReplacePathsWithFunctionBasedPaths(os.path.join(D, "subject_walk_scaled_FunctionBasedPathSet.xml")))
    model = mp.process()
    model.updConstraintSet().clearAndDestroy()
    model.finalizeConnections()
    state = model.initSystem()
    coords = coordinates(model)
    rows = []
    rng = random.Random(11)
    for k in range(2):
        if k == 1:
            q = mid_range_pose(coords, rng)
            for c, v in zip(coords, q):
                c.setValue(state, v, False)
                c.setSpeedValue(state, rng.uniform(-1.0, 1.0))
        model.realizeVelocity(state)
        for c in coords:
            rows.append((k, "q", c.getName(), "", c.getValue(state)))
            rows.append((k, "qd", c.getName(), "", c.getSpeedValue(state)))
        muscles = model.getMuscles()
        for i in range(muscles.getSize()):
            m = muscles.get(i)
            path = osim.FunctionBasedPath.safeDownCast(m.updPath())
            rows.append((k, "length", m.getName(), "", path.getLength(state)))
            rows.append((k, "speed", m.getName(), "", path.getLengtheningSpeed(state)))
            for cpath in path.getCoordinatePaths():
                c = osim.Coordinate.safeDownCast(model.getComponent(cpath))
                rows.append((k, "ma", m.getName(), c.getName(), path.computeMomentArm(state, c)))
    out = os.path.join(FIXTURES, "subject_walk_scaled_fbp.csv")
    write_fixture(out, rows)
    print(f"{len(rows)} rows -> {out}")


if __name__ == "__main__":
    main()
