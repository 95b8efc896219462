"""OpenSim 4.6's TabOpLowPassFilter on a synthetic table, for Cadence's low-pass filter
(`cadence-osim/src/filter.rs`, `task.kinematics_lowpass_hz` of the inverse task).

The input is a made-up, uniformly sampled table (100 Hz, 0.3 to 2.8 s): two columns, each a
sum of slow and fast sines, a ramp and a fixed pseudo-random jitter. It is filtered by
`TableProcessor(table) | TabOpLowPassFilter(fc)` at 6 Hz and 15 Hz (padding, third-order
Butterworth forward and backward, trimmed to the original times).

Writes crates/cadence-osim/tests/fixtures/lowpass_input.sto and lowpass_opensim.csv (time,
then each column at each cutoff). Usage: python3 tools/reference/osim_lowpass_reference.py
"""

import math
import os

import opensim as osim

from osim_fixture import FIXTURES

CUTOFFS = [6.0, 15.0]


def signal():
    time = [0.3 + 0.01 * i for i in range(251)]
    state = 12345
    cols = [[], []]
    for t in time:
        vals = []
        for k in range(2):
            state = (1103515245 * state + 12345) % 2**31
            jitter = (state / 2**31 - 0.5) * 0.02
            vals.append((k + 1) * math.sin(2 * math.pi * 1.1 * t + k) + 0.3 * math.sin(2 * math.pi * 22.0 * t)
                        + 0.5 * t + jitter)
        for k in range(2):
            cols[k].append(vals[k])
    return time, cols


def main():
    time, cols = signal()
    labels = ["a", "b"]
    table = osim.TimeSeriesTable()
    table.setColumnLabels(labels)
    for i, t in enumerate(time):
        table.appendRow(t, osim.RowVector([cols[0][i], cols[1][i]]))
    table.addTableMetaDataString("inDegrees", "no")
    path = os.path.join(FIXTURES, "lowpass_input.sto")
    osim.STOFileAdapter.write(table, path)
    # Filter what was written (the file's digits), as Cadence reads it.
    outs = []
    for fc in CUTOFFS:
        proc = osim.TableProcessor(path)
        proc.append(osim.TabOpLowPassFilter(fc))
        outs.append(proc.process())
    out = os.path.join(FIXTURES, "lowpass_opensim.csv")
    with open(out, "w") as f:
        f.write("time," + ",".join(f"{l}_{int(fc)}hz" for fc in CUTOFFS for l in labels) + "\n")
        times = outs[0].getIndependentColumn()
        for i, t in enumerate(times):
            row = [repr(t)]
            for o in outs:
                for j in range(len(labels)):
                    row.append(repr(o.getDependentColumnAtIndex(j)[i]))
            f.write(",".join(row) + "\n")
    print("wrote", path, "and", out, len(time), "rows")


if __name__ == "__main__":
    main()
