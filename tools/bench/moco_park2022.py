#!/usr/bin/env python3
"""Moco side of `cadence bench park2022`.

Park, Caldwell & Umberger (2022) pedalling model (OpenSim 3.0 file, upgraded
by OpenSim 4.6 on load), muscles replaced by DeGrooteFregly2016Muscle, solved
with MocoCasADiSolver as a state-tracking problem of Park's published N31
optimum plus a cubed-effort term:

  J = w_track * MocoStateTrackingGoal(coordinates, speeds, activations)
    + w_effort * MocoControlGoal(exponent 3)

t in [0, 1.914] s, Hermite-Simpson, 30 mesh intervals, initial guess =
Park's optimal states (and excitations) interpolated onto the mesh.

Tendons are rigid (RIGID_TENDONS = True): with the compliant tendons that
replaceMuscles keeps, IPOPT started at a primal infeasibility of ~2e32 and went
into emergency mode. Park's fibre-length columns are therefore not tracked (no
such state). With RIGID_TENDONS = False the guess's normalized_tendon_force is
computed from Park's fibre length and the musculotendon length.

Usage (from the repository root):
  python3 tools/bench/moco_park2022.py [DATA_DIR] [--json PATH]
DATA_DIR defaults to ../shared/data/park2020 (relative to the repo root).
Prints one JSON line at the end.
"""

import argparse
import glob
import json
import math
import os
import shutil
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DEFAULT_DATA = os.path.join(REPO, "..", "shared", "data", "park2020")

FINAL_TIME = 1.914
NUM_MESH_INTERVALS = 30
TRANSCRIPTION = "hermite-simpson"
OPTIM_TOL = 1e-4
CONSTR_TOL = 1e-4
MAX_ITERATIONS = 3000
W_TRACK = 1.0
W_EFFORT = 1.0
EFFORT_EXPONENT = 3
# With compliant tendons (replaceMuscles keeps Millard's compliance) the guess
# built from Park's fibre lengths starts IPOPT at a primal infeasibility of
# ~2e32 (measured) and it went into emergency mode; rigid tendons avoid that.
RIGID_TENDONS = True

# Park's bounds (his code), by coordinate name.
COORD_BOUNDS = {
    "hip_flexion": (-2.0944, 2.0944),
    "knee_angle": (0.0, 2.0944),
    "ankle_angle": (-math.pi / 2, math.pi / 2),
    "crank_angle": (0.0, 6 * math.pi),
}
SPEED_MAX = 10 * math.pi


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("data_dir", nargs="?", default=DEFAULT_DATA)
    p.add_argument("--json", dest="json_path", default=None)
    p.add_argument("--mesh-intervals", type=int, default=NUM_MESH_INTERVALS)
    return p.parse_args()


def read_sto(path):
    """Minimal .sto reader: returns (header dict, column labels, rows)."""
    header = {}
    with open(path) as f:
        lines = f.read().splitlines()
    i = 0
    while lines[i].strip() != "endheader":
        if "=" in lines[i]:
            k, v = lines[i].split("=", 1)
            header[k.strip()] = v.strip()
        i += 1
    labels = lines[i + 1].split("\t")
    rows = [[float(x) for x in ln.split()] for ln in lines[i + 2:] if ln.strip()]
    return header, labels, rows


def main():
    args = parse_args()
    data_dir = os.path.abspath(args.data_dir)
    model_path = os.path.join(data_dir, "Pedaling_Model.osim")
    states_path = os.path.join(data_dir, "N31_Equal_Optimal_States.sto")
    controls_path = os.path.join(data_dir, "N31_Equal_Optimal_Controls.sto")
    json_path = os.path.abspath(args.json_path) if args.json_path else None

    # Run in a temp dir so opensim.log and Moco's sentinel/output files never
    # land in ../shared or the repo. chdir before importing opensim because
    # the logger's file sink writes to the cwd.
    old_cwd = os.getcwd()
    workdir = tempfile.mkdtemp(prefix="moco_park2022_")
    os.chdir(workdir)
    try:
        result = run(model_path, states_path, controls_path, args.mesh_intervals)
    finally:
        os.chdir(old_cwd)
        for f in glob.glob(os.path.join(workdir, "delete_this_to_stop_optimization*.txt")):
            os.remove(f)
        shutil.rmtree(workdir, ignore_errors=True)

    line = json.dumps(result)
    if json_path:
        with open(json_path, "w") as f:
            f.write(line + "\n")
    print(line)
    return 0 if result["success"] else 1


def run(model_path, states_path, controls_path, num_mesh_intervals):
    import opensim as osim

    osim.Logger.setLevelString("error")
    if hasattr(osim.Logger, "removeFileSink"):
        osim.Logger.removeFileSink()

    model = osim.Model(model_path)
    model.initSystem()
    osim.DeGrooteFregly2016Muscle.replaceMuscles(model)
    if RIGID_TENDONS:
        ms = model.updMuscles()
        for i in range(ms.getSize()):
            ms.get(i).set_ignore_tendon_compliance(True)
    model.finalizeConnections()
    state = model.initSystem()

    # --- map Park's columns to 4.6 state paths by name ---------------------
    coord_path = {}  # coordinate name -> "/jointset/<joint>/<coord>"
    cs = model.getCoordinateSet()
    for i in range(cs.getSize()):
        c = cs.get(i)
        coord_path[c.getName()] = c.getAbsolutePathString()
    muscles = model.getMuscles()
    muscle_names = [muscles.get(i).getName() for i in range(muscles.getSize())]

    header, labels, rows = read_sto(states_path)
    in_degrees = header.get("inDegrees", "no").lower() == "yes"
    times = [r[0] for r in rows]
    col = {lab: [r[j] for r in rows] for j, lab in enumerate(labels)}

    tracked = {}  # 4.6 path -> values
    fibre = {}    # muscle -> Park's fibre length (guess only)
    dropped = []
    for lab in labels[1:]:
        vals = col[lab]
        if lab in coord_path:
            tracked[coord_path[lab] + "/value"] = (
                [math.radians(v) for v in vals] if in_degrees else vals)
        elif lab.endswith("_u") and lab[:-2] in coord_path:
            tracked[coord_path[lab[:-2]] + "/speed"] = (
                [math.radians(v) for v in vals] if in_degrees else vals)
        elif lab.endswith(".activation") and lab[:-11] in muscle_names:
            tracked["/forceset/%s/activation" % lab[:-11]] = vals
        elif lab.endswith(".fiber_length") and lab[:-13] in muscle_names:
            fibre[lab[:-13]] = vals
        else:
            dropped.append(lab)
    if dropped:
        print("unmapped columns: %s" % dropped, file=sys.stderr)

    model_states = model.getStateVariableNames()
    model_states = {model_states.get(i) for i in range(model_states.getSize())}
    missing = sorted(p for p in tracked if p not in model_states)
    if missing:
        raise RuntimeError("mapped paths not in model: %s" % missing)

    ref = osim.TimeSeriesTable()
    ref.setColumnLabels(list(tracked.keys()))
    ref.addTableMetaDataString("inDegrees", "no")  # values converted to rad above
    for k, t in enumerate(times):
        ref.appendRow(t, osim.RowVector([tracked[p][k] for p in tracked]))

    # normalized_tendon_force for the guess, from Park's fibre lengths.
    tendon_force = {m: [] for m in fibre}
    coords = {name: cs.get(name) for name in coord_path}
    for k in range(len(times)):
        for name, c in coords.items():
            c.setValue(state, col[name][k] if not in_degrees
                       else math.radians(col[name][k]), False)
        model.realizePosition(state)
        for m in fibre:
            mus = osim.DeGrooteFregly2016Muscle.safeDownCast(muscles.get(m))
            lmt = mus.getLength(state)
            lopt = mus.get_optimal_fiber_length()
            w = lopt * math.sin(mus.get_pennation_angle_at_optimal())
            lf = max(fibre[m][k], w * 1.0001 + 1e-6)
            cos_a = math.sqrt(max(0.0, 1.0 - (w / lf) ** 2))
            lt_norm = (lmt - lf * cos_a) / mus.get_tendon_slack_length()
            try:
                ftn = mus.calcTendonForceMultiplier(lt_norm)
            except Exception:
                ftn = 0.1
            tendon_force[m].append(min(max(ftn, 0.0), 5.0))

    for m, v in (tendon_force.items() if not RIGID_TENDONS else []):
        print("guess ftn %-22s min %.3f max %.3f" % (m, min(v), max(v)), file=sys.stderr)

    # --- study ---------------------------------------------------------------
    study = osim.MocoStudy()
    study.setName("park2022_pedalling")
    problem = study.updProblem()
    problem.setModel(model)
    problem.setTimeBounds(osim.MocoInitialBounds(0.0),
                          osim.MocoFinalBounds(FINAL_TIME))
    for name, path in coord_path.items():
        key = next(k for k in COORD_BOUNDS if name.startswith(k))
        lo, hi = COORD_BOUNDS[key]
        problem.setStateInfo(path + "/value", [lo, hi])
        if key == "crank_angle":
            problem.setStateInfo(path + "/value", [lo, hi], 0.0)
            problem.setStateInfo(path + "/speed", [0.0, SPEED_MAX])
        else:
            problem.setStateInfo(path + "/speed", [-SPEED_MAX, SPEED_MAX])

    track = osim.MocoStateTrackingGoal("state_tracking", W_TRACK)
    track.setReference(osim.TableProcessor(ref))
    track.setAllowUnusedReferences(False)
    problem.addGoal(track)

    effort = osim.MocoControlGoal("effort", W_EFFORT)
    effort.setExponent(EFFORT_EXPONENT)
    problem.addGoal(effort)

    solver = study.initCasADiSolver()
    solver.set_num_mesh_intervals(num_mesh_intervals)
    solver.set_transcription_scheme(TRANSCRIPTION)
    solver.set_optim_convergence_tolerance(OPTIM_TOL)
    solver.set_optim_constraint_tolerance(CONSTR_TOL)
    solver.set_optim_max_iterations(MAX_ITERATIONS)
    solver.set_verbosity(2)

    # --- initial guess from the tracked states -------------------------------
    guess = solver.createGuess()
    gtime = guess.getTime()
    gt = [gtime.get(i) for i in range(gtime.size())]

    def interp(ts, vs, t):
        if t <= ts[0]:
            return vs[0]
        if t >= ts[-1]:
            return vs[-1]
        lo, hi = 0, len(ts) - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if ts[mid] <= t:
                lo = mid
            else:
                hi = mid
        a = (t - ts[lo]) / (ts[hi] - ts[lo])
        return vs[lo] + a * (vs[hi] - vs[lo])

    def vec(vals):
        v = osim.Vector(len(gt), 0.0)
        for i, t in enumerate(gt):
            v.set(i, interp(times, vals, t))
        return v

    for path, vals in tracked.items():
        guess.setState(path, vec(vals))
    for m, vals in (tendon_force.items() if not RIGID_TENDONS else []):
        guess.setState("/forceset/%s/normalized_tendon_force" % m, vec(vals))
    if os.path.exists(controls_path):
        _, clabels, crows = read_sto(controls_path)
        ctimes = [r[0] for r in crows]
        for j, lab in enumerate(clabels[1:], start=1):
            if lab in muscle_names:
                guess.setControl("/forceset/" + lab, vec([r[j] for r in crows]))
    solver.setGuess(guess)

    t0 = time.time()
    solution = study.solve()
    wall = time.time() - t0
    solution.unseal()

    return {
        "tool": "moco",
        "opensim_version": osim.GetVersion(),
        "status": solution.getStatus(),
        "success": bool(solution.success()),
        "iterations": int(solution.getNumIterations()),
        "solve_time_s": round(float(solution.getSolverDuration()), 3),
        "wall_time_s": round(wall, 3),
        "objective": float(solution.getObjective()),
        "num_mesh_intervals": num_mesh_intervals,
        "transcription": TRANSCRIPTION,
        "muscles": "DeGrooteFregly2016 (replaceMuscles)",
        "tendons": "rigid (ignore_tendon_compliance)" if RIGID_TENDONS else "compliant",
        "goals": {"state_tracking": {"weight": W_TRACK,
                                     "tracked": "coordinates, speeds, activations (%d states, each weight 1)" % len(tracked)},
                  "effort": {"weight": W_EFFORT, "exponent": EFFORT_EXPONENT}},
        "tolerances": {"optim_convergence": OPTIM_TOL, "optim_constraint": CONSTR_TOL},
        "initial_guess": ("Park N31 optimal states + excitations, interpolated"
                          + ("" if RIGID_TENDONS else "; normalized_tendon_force from Park fibre lengths")),
        "final_time_s": FINAL_TIME,
    }


if __name__ == "__main__":
    sys.exit(main())
