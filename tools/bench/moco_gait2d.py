#!/usr/bin/env python3
"""Moco 4.6's example2DWalking (tracking, then prediction), as a benchmark reference.

Sets up and solves the two problems of Moco 4.6's
Bindings/Python/examples/Moco/example2DWalking/example2DWalking.py on 2D_gait.osim:

  tracking   MocoTrack of referenceCoordinates.sto (TabOpLowPassFilter(6),
             position derivatives tracked as speeds, states weight 1, allow
             unused references, tracked states applied to the guess),
             0 .. 0.470089 s (the example's 0.47008941 s is refused by 4.6), control effort weight 10, a MocoPeriodicityGoal
             mapping every right state to the left one and back (pelvis_tx
             excluded; lumbarAct's control periodic), MocoContactTrackingGoal
             (weight 1) of referenceGRF.xml, heel+front spheres per foot,
             projection "plane" with normal (0, 0, 1); the example's bounds.
  prediction The same symmetry and bounds, MocoAverageSpeedGoal 1.2 m/s,
             MocoControlGoal weight 10, exponent 3, divided by displacement,
             final time free in [0.4, 0.6] s, 50 mesh intervals, IPOPT
             tolerances 1e-4, max 1000 iterations, the tracking solution as
             the guess.

Usage (any working directory):
  python3 tools/bench/moco_gait2d.py [--data DIR] [--out DIR]
      [--problem tracking|prediction|both] [--guess FILE]
  python3 tools/bench/moco_gait2d.py --as-cadence SOLUTION.sto DIR

--as-cadence writes a Moco solution as Cadence's states.sto and controls.sto
(Cadence's variable names; accelerations 0, which no goal reads) into DIR:
a guess for a gait study, or a trajectory to evaluate Cadence's goals at
(crates/cadence-studies/tests/fixtures/moco_gait2d_tracking was made so).

--problem prediction needs --guess (a tracking solution .sto); `both` uses the
tracking solution it has just computed. Writes OUT/<problem>_solution.sto,
OUT/<problem>_solution_fullStride.sto (createPeriodicTrajectory),
OUT/<problem>_grf_fullStride.sto (createExternalLoadsTableForGait),
OUT/gaitTracking_tracked_states.sto (MocoTrack's filtered reference) and
OUT/<problem>_log.txt. The last line of stdout is a JSON list, one summary per
problem solved.
"""

import argparse
import json
import math
import os
import re
import sys
import time

import opensim as osim

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from moco_inverse_walking import CaptureFd1  # fd 1 (IPOPT's C++ output) to a file

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DEFAULT_DATA = os.path.join(REPO, "..", "shared", "data", "moco-examples",
                            "example2DWalking")
DEG = math.pi / 180
# The example's state bounds (rad or m).
BOUNDS = {
    "/jointset/groundPelvis/pelvis_tilt/value": [-20 * DEG, -10 * DEG],
    "/jointset/groundPelvis/pelvis_tx/value": [0, 1],
    "/jointset/groundPelvis/pelvis_ty/value": [0.75, 1.25],
    "/jointset/hip_l/hip_flexion_l/value": [-10 * DEG, 60 * DEG],
    "/jointset/hip_r/hip_flexion_r/value": [-10 * DEG, 60 * DEG],
    "/jointset/knee_l/knee_angle_l/value": [-50 * DEG, 0],
    "/jointset/knee_r/knee_angle_r/value": [-50 * DEG, 0],
    "/jointset/ankle_l/ankle_angle_l/value": [-15 * DEG, 25 * DEG],
    "/jointset/ankle_r/ankle_angle_r/value": [-15 * DEG, 25 * DEG],
    "/jointset/lumbar/lumbar/value": [0, 20 * DEG],
}
CONTACTS = {"r": ["contactHeel_r", "contactFront_r"],
            "l": ["contactHeel_l", "contactFront_l"]}


def symmetry_goal(model):
    """Right <-> left for every joint state and activation, the rest (but
    pelvis_tx) periodic, lumbarAct's control periodic: the example's goal."""
    goal = osim.MocoPeriodicityGoal("symmetryGoal")
    names = [model.getStateVariableNames().getitem(i)
             for i in range(model.getNumStateVariables())]
    for name in names:
        if name.startswith("/jointset"):
            if "_r" in name:
                goal.addStatePair(osim.MocoPeriodicityGoalPair(name, re.sub(r"_r", "_l", name)))
            if "_l" in name:
                goal.addStatePair(osim.MocoPeriodicityGoalPair(name, re.sub(r"_l", "_r", name)))
            if not ("_r" in name or "_l" in name or "pelvis_tx/value" in name
                    or "/activation" in name):
                goal.addStatePair(osim.MocoPeriodicityGoalPair(name))
    for name in names:
        if name.endswith("/activation"):
            if "_r" in name:
                goal.addStatePair(osim.MocoPeriodicityGoalPair(name, re.sub(r"_r", "_l", name)))
            if "_l" in name:
                goal.addStatePair(osim.MocoPeriodicityGoalPair(name, re.sub(r"_l", "_r", name)))
    goal.addControlPair(osim.MocoPeriodicityGoalPair("/lumbarAct"))
    return goal


def set_bounds(problem):
    for name, b in BOUNDS.items():
        problem.setStateInfo(name, b)


def tracking_study(data):
    track = osim.MocoTrack()
    track.setName("gaitTracking")
    table = osim.TableProcessor(os.path.join(data, "referenceCoordinates.sto"))
    table.append(osim.TabOpLowPassFilter(6))
    processor = osim.ModelProcessor(os.path.join(data, "2D_gait.osim"))
    track.setModel(processor)
    track.setStatesReference(table)
    track.set_states_global_tracking_weight(1)
    track.set_allow_unused_references(True)
    track.set_track_reference_position_derivatives(True)
    track.set_apply_tracked_states_to_guess(True)
    track.set_initial_time(0.0)
    # The example's 0.47008941 s is past the end of the filtered table in 4.6
    # (0.47008934 s, resampled), which MocoTrack refuses; 0.470089 s as the issue.
    track.set_final_time(0.470089)
    study = track.initialize()
    problem = study.updProblem()
    model = processor.process()
    model.initSystem()
    problem.addGoal(symmetry_goal(model))
    effort = osim.MocoControlGoal.safeDownCast(problem.updGoal("control_effort"))
    effort.setWeight(10)
    contact = osim.MocoContactTrackingGoal("contact", 1)
    contact.setExternalLoadsFile(os.path.join(data, "referenceGRF.xml"))
    for side, ext in (("r", "Right_GRF"), ("l", "Left_GRF")):
        names = osim.StdVectorString()
        for n in CONTACTS[side]:
            names.append(n)
        contact.addContactGroup(names, ext)
    contact.setProjection("plane")
    contact.setProjectionVector(osim.Vec3(0, 0, 1))
    problem.addGoal(contact)
    set_bounds(problem)
    return study, model


def prediction_study(data, guess_file):
    study = osim.MocoStudy()
    study.setName("gaitPrediction")
    problem = study.updProblem()
    processor = osim.ModelProcessor(os.path.join(data, "2D_gait.osim"))
    problem.setModelProcessor(processor)
    model = processor.process()
    model.initSystem()
    problem.addGoal(symmetry_goal(model))
    speed = osim.MocoAverageSpeedGoal("speed")
    speed.set_desired_average_speed(1.2)
    problem.addGoal(speed)
    effort = osim.MocoControlGoal("effort", 10)
    effort.setExponent(3)
    effort.setDivideByDisplacement(True)
    problem.addGoal(effort)
    problem.setTimeBounds(0, [0.4, 0.6])
    set_bounds(problem)
    solver = study.initCasADiSolver()
    solver.set_num_mesh_intervals(50)
    solver.set_verbosity(2)
    solver.set_optim_solver("ipopt")
    solver.set_optim_convergence_tolerance(1e-4)
    solver.set_optim_constraint_tolerance(1e-4)
    solver.set_optim_max_iterations(1000)
    solver.setGuessFile(guess_file)
    return study, model


def solve(name, study, model, out):
    log_path = os.path.join(out, f"{name}_log.txt")
    with CaptureFd1(log_path):
        t0 = time.perf_counter()
        solution = study.solve()
        wall = time.perf_counter() - t0
    with open(log_path) as f:
        log = f.read()
    success = solution.success()
    solution.unseal()
    path = os.path.join(out, f"{name}_solution.sto")
    solution.write(path)
    full = osim.createPeriodicTrajectory(solution)
    full.write(os.path.join(out, f"{name}_solution_fullStride.sto"))
    r, l = osim.StdVectorString(), osim.StdVectorString()
    for n in CONTACTS["r"]:
        r.append(n)
    for n in CONTACTS["l"]:
        l.append(n)
    grf = osim.createExternalLoadsTableForGait(model, full, r, l)
    osim.STOFileAdapter.write(grf, os.path.join(out, f"{name}_grf_fullStride.sto"))

    def ipopt(label):
        m = re.search(label + r"\.*:\s*(\d+)", log)
        return int(m.group(1)) if m else None

    solver = study.updSolver()
    names = list(solution.getObjectiveTermNames())
    times = solution.getTimeMat()
    return {
        "problem": name,
        "opensim_version": osim.GetVersionAndDate(),
        "wall_time_s": round(wall, 3),
        "solver_time_s": round(solution.getSolverDuration(), 3),
        "iterations": solution.getNumIterations(),
        "objective": solution.getObjective(),
        "objective_terms": {n: solution.getObjectiveTermByIndex(i) for i, n in enumerate(names)},
        "status": solution.getStatus(),
        "success": success,
        "final_time_s": float(times[-1]),
        "num_mesh_intervals": solver.getPropertyByName("num_mesh_intervals").toString(),
        "transcription": solver.getPropertyByName("transcription_scheme").toString(),
        "num_variables": ipopt("Total number of variables"),
        "num_equality_constraints": ipopt("Total number of equality constraints"),
        "solution": path,
    }


def read_sto(path):
    lines = open(path).read().split("\n")
    i = lines.index("endheader")
    header = lines[i + 1].split("\t")
    rows = [[float(v) for v in l.split("\t")] for l in lines[i + 2:] if l.strip()]
    return header, rows


def write_sto(path, name, labels, rows):
    with open(path, "w") as f:
        f.write(f"{name}\nversion=1\nnRows={len(rows)}\nnColumns={len(labels) + 1}\ninDegrees=no\nendheader\n")
        f.write("\t".join(["time"] + labels) + "\n")
        for r in rows:
            f.write("\t".join("%.17g" % v for v in r) + "\n")


def as_cadence(solution, out):
    """A Moco solution's states and controls under Cadence's names."""
    header, rows = read_sto(solution)
    col = {h: j for j, h in enumerate(header)}
    coords = [m.group(1) for h in header for m in [re.match(r"/jointset/[^/]+/([^/]+)/value$", h)] if m]
    path = {c: next(h for h in header if h.endswith(f"/{c}/value"))[:-len("/value")] for c in coords}
    muscles = [m.group(1) for h in header for m in [re.match(r"/([^/]+)/activation$", h)] if m]
    actuators = [h[1:] for h in header if h.count("/") == 1 and h[1:] not in muscles and h != "time"]
    states = [(c, col[path[c] + "/value"]) for c in coords] + \
        [(c + "_speed", col[path[c] + "/speed"]) for c in coords] + \
        [(m + "_activation", col[f"/{m}/activation"]) for m in muscles]
    controls = [(m + "_excitation", col["/" + m]) for m in muscles] + \
        [(a, col["/" + a]) for a in actuators]
    os.makedirs(out, exist_ok=True)
    write_sto(os.path.join(out, "states.sto"), "states", [n for n, _ in states],
              [[r[0]] + [r[j] for _, j in states] for r in rows])
    accel = [c + "_accel" for c in coords]
    write_sto(os.path.join(out, "controls.sto"), "controls", [n for n, _ in controls] + accel,
              [[r[0]] + [r[j] for _, j in controls] + [0.0] * len(accel) for r in rows])


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "--as-cadence":
        as_cadence(sys.argv[2], sys.argv[3])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=DEFAULT_DATA)
    ap.add_argument("--out", default="/tmp/moco_gait2d")
    ap.add_argument("--problem", choices=["tracking", "prediction", "both"], default="both")
    ap.add_argument("--guess", help="tracking solution .sto for --problem prediction")
    args = ap.parse_args()
    data = os.path.abspath(args.data)
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    os.chdir(out)  # MocoTrack writes its tracked states to the cwd
    osim.Logger.removeFileSink()
    results = []
    guess = os.path.abspath(args.guess) if args.guess else None
    if args.problem in ("tracking", "both"):
        study, model = tracking_study(data)
        results.append(solve("tracking", study, model, out))
        guess = results[-1]["solution"]
    if args.problem in ("prediction", "both"):
        if guess is None:
            ap.error("--problem prediction needs --guess FILE")
        study, model = prediction_study(data, guess)
        results.append(solve("prediction", study, model, out))
    print(json.dumps(results))
    return 0 if all(r["success"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
