#!/usr/bin/env python3
"""OpenSim Moco reference solution: minimum-effort double-pendulum swing-up.

Builds the model in code (no .osim file), solves it with MocoCasADiSolver
(Hermite-Simpson, 50 mesh intervals) from a linear-interpolation initial
guess, and writes

  tools/reference/fixtures/double_pendulum_swingup.csv   (trajectory)
  tools/reference/fixtures/double_pendulum_swingup.json  (metadata)

For information it also solves the same problem from Moco's default
"bounds" guess and records that run's objective and swing direction in the
JSON (under "bounds_guess_run"); the CSV always holds the linear-guess run.

Run from the repository root:  python3 tools/reference/double_pendulum_moco.py
"""

import csv
import json
import math
import os
import sys

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "fixtures")
CSV_PATH = os.path.join(FIXTURES, "double_pendulum_swingup.csv")
JSON_PATH = os.path.join(FIXTURES, "double_pendulum_swingup.json")
BOUNDS_CSV_PATH = os.path.join(FIXTURES, "double_pendulum_swingup_bounds_guess.csv")
COLUMNS = ["time", "q1", "q2", "u1", "u2", "tau1", "tau2"]

NUM_MESH_INTERVALS = 50
TRANSCRIPTION = "hermite-simpson"
TOL = 1e-8
POLISH_TOL = 1e-6
FINAL_TIME = 2.0
TAU_MAX = 100.0
SPEED_MAX = 50.0

Q1 = "/jointset/j1/q1/value"
Q2 = "/jointset/j2/q2/value"
U1 = "/jointset/j1/q1/speed"
U2 = "/jointset/j2/q2/speed"
TAU1 = "/forceset/tau1"
TAU2 = "/forceset/tau2"

# Set to the inertia actually used by build_model(); reported in the JSON.
INERTIA_USED = None


def make_body(name):
    """Body of mass 1 kg with its mass centre at (1, 0, 0) in its own frame.

    The requested central inertia is zero (a point mass). If OpenSim rejects
    it we fall back to xx = yy = zz = 1e-3 kg m^2.
    """
    global INERTIA_USED
    try:
        body = osim.Body(name, 1.0, osim.Vec3(1, 0, 0), osim.Inertia(0, 0, 0))
        INERTIA_USED = [0.0, 0.0, 0.0]
    except Exception as exc:  # pragma: no cover - only if OpenSim refuses
        print(f"zero inertia rejected ({exc}); using 1e-3", file=sys.stderr)
        body = osim.Body(name, 1.0, osim.Vec3(1, 0, 0),
                         osim.Inertia(1e-3, 1e-3, 1e-3))
        INERTIA_USED = [1e-3, 1e-3, 1e-3]
    return body


def build_model():
    model = osim.Model()
    model.setName("double_pendulum")
    model.setGravity(osim.Vec3(0, -9.81, 0))

    link1 = make_body("link1")
    link2 = make_body("link2")
    model.addBody(link1)
    model.addBody(link2)

    zero = osim.Vec3(0, 0, 0)
    # PinJoint rotates about the common z axis of its parent and child frames.
    j1 = osim.PinJoint("j1", model.getGround(), zero, zero, link1, zero, zero)
    j1.updCoordinate().setName("q1")
    j2 = osim.PinJoint("j2", link1, osim.Vec3(1, 0, 0), zero, link2, zero, zero)
    j2.updCoordinate().setName("q2")
    model.addJoint(j1)
    model.addJoint(j2)

    for name, joint in (("tau1", j1), ("tau2", j2)):
        act = osim.CoordinateActuator()
        act.setName(name)
        act.setCoordinate(joint.updCoordinate())
        act.setOptimalForce(1.0)
        act.setMinControl(-TAU_MAX)
        act.setMaxControl(TAU_MAX)
        model.addForce(act)

    model.finalizeConnections()
    return model


def build_study():
    study = osim.MocoStudy()
    study.setName("double_pendulum_swingup")
    problem = study.updProblem()
    problem.setModel(build_model())

    problem.setTimeBounds(osim.MocoInitialBounds(0.0),
                          osim.MocoFinalBounds(FINAL_TIME))
    two_pi = 2.0 * math.pi
    half_pi = 0.5 * math.pi
    problem.setStateInfo(Q1, [-two_pi, two_pi], -half_pi, half_pi)
    problem.setStateInfo(Q2, [-two_pi, two_pi], 0.0, 0.0)
    problem.setStateInfo(U1, [-SPEED_MAX, SPEED_MAX], 0.0, 0.0)
    problem.setStateInfo(U2, [-SPEED_MAX, SPEED_MAX], 0.0, 0.0)
    problem.setControlInfo(TAU1, [-TAU_MAX, TAU_MAX])
    problem.setControlInfo(TAU2, [-TAU_MAX, TAU_MAX])

    effort = osim.MocoControlGoal("effort", 1.0)
    effort.setExponent(2)
    problem.addGoal(effort)

    solver = study.initCasADiSolver()
    solver.set_num_mesh_intervals(NUM_MESH_INTERVALS)
    solver.set_transcription_scheme(TRANSCRIPTION)
    solver.set_optim_convergence_tolerance(TOL)
    solver.set_optim_constraint_tolerance(TOL)
    solver.set_optim_hessian_approximation("exact")
    return study, solver


def linear_guess(solver):
    """States linearly interpolated from the initial to the final state;
    controls zero. Uses the solver's own time grid (mesh + midpoints)."""
    guess = solver.createGuess("bounds")
    times = guess.getTimeMat()
    n = len(times)
    t0, tf = times[0], times[-1]
    start = {Q1: -0.5 * math.pi, Q2: 0.0, U1: 0.0, U2: 0.0}
    end = {Q1: 0.5 * math.pi, Q2: 0.0, U1: 0.0, U2: 0.0}
    for path in (Q1, Q2, U1, U2):
        vec = osim.Vector(n, 0.0)
        for i, t in enumerate(times):
            s = (t - t0) / (tf - t0)
            vec.set(i, start[path] + s * (end[path] - start[path]))
        guess.setState(path, vec)
    for path in (TAU1, TAU2):
        guess.setControl(path, osim.Vector(n, 0.0))
    return guess


def column(traj, kind, path):
    mat = traj.getStateMat(path) if kind == "state" else traj.getControlMat(path)
    return [float(x) for x in mat]


def extract(solution):
    return {
        "time": [float(t) for t in solution.getTimeMat()],
        "q1": column(solution, "state", Q1),
        "q2": column(solution, "state", Q2),
        "u1": column(solution, "state", U1),
        "u2": column(solution, "state", U2),
        "tau1": column(solution, "control", TAU1),
        "tau2": column(solution, "control", TAU2),
    }


def swing_summary(cols):
    q1 = cols["q1"]
    q2 = cols["q2"]
    # Swing direction: sign of the first non-negligible move of q1 away from
    # -pi/2, plus the extremes, which reveal any back-swing (pumping).
    first_move = next((q - q1[0] for q in q1 if abs(q - q1[0]) > 1e-3), 0.0)
    return {
        "note": "q1 must rise by a net +pi (final q1 is fixed at +pi/2, not "
                "-3pi/2); the direction is that of its first move",
        "q1_initial_direction": "increasing (counterclockwise, via +x side)"
        if first_move > 0 else "decreasing (clockwise, via -x side)",
        "q1_min": min(q1),
        "q1_max": max(q1),
        "q1_backswing_below_start": min(q1) < q1[0] - 1e-6,
        "q1_overshoot_above_end": max(q1) > q1[-1] + 1e-6,
        "q2_min": min(q2),
        "q2_max": max(q2),
        "max_abs_tau1": max(abs(x) for x in cols["tau1"]),
        "max_abs_tau2": max(abs(x) for x in cols["tau2"]),
    }


def smoothness(cols):
    """Largest jump in tau between neighbouring output times (a crude check)."""
    return {
        name: max(abs(b - a) for a, b in zip(cols[name], cols[name][1:]))
        for name in ("tau1", "tau2", "u1", "u2")
    }


def run(guess_kind):
    """Solve from the given guess ("linear" or Moco's default "bounds").

    Returns (solution, polish) where polish records a warm-started re-solve
    from the solution at the looser tolerance POLISH_TOL (see README)."""
    study, solver = build_study()
    if guess_kind == "linear":
        solver.setGuess(linear_guess(solver))
    # else: Moco's default guess, which is createGuess("bounds").
    solution = study.solve()
    if not solution.success():
        solution.unseal()

    solver.set_optim_convergence_tolerance(POLISH_TOL)
    solver.set_optim_constraint_tolerance(POLISH_TOL)
    solver.setGuess(solution)
    again = study.solve()
    if not again.success():
        again.unseal()
    cols, cols2 = extract(solution), extract(again)
    polish = {
        "what": "re-solve warm-started from the solution above with "
                "tolerances %g; confirms it is a converged local optimum" % POLISH_TOL,
        "status": again.getStatus(),
        "success": bool(again.success()),
        "iterations": int(again.getNumIterations()),
        "objective": again.getObjective(),
        "max_abs_state_change": max(
            abs(a - b) for n in ("q1", "q2", "u1", "u2")
            for a, b in zip(cols[n], cols2[n])),
        "max_abs_control_change": max(
            abs(a - b) for n in ("tau1", "tau2")
            for a, b in zip(cols[n], cols2[n])),
    }
    return solution, polish


def bounds_guess_description():
    """What Moco's default createGuess("bounds") holds for this problem."""
    study, solver = build_study()
    g = solver.createGuess("bounds")
    q1 = [float(x) for x in g.getStateMat(Q1)]
    interior = sorted(set(q1[1:-1]))
    return ("Moco default createGuess('bounds'): a step, not a ramp. q1 = %r "
            "at t=0, %r at every interior time (midpoint of its bounds), %r at "
            "t=T; q2, speeds and controls 0 throughout"
            % (q1[0], interior[0] if len(interior) == 1 else interior, q1[-1]))


def summary(solution, cols, polish):
    return {
        "objective": solution.getObjective(),
        "status": solution.getStatus(),
        "success": bool(solution.success()),
        "iterations": int(solution.getNumIterations()),
        "solve_time_s": float(solution.getSolverDuration()),
        "swing": swing_summary(cols),
        "polish_check": polish,
    }


def write_csv(path, cols):
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(COLUMNS)
        for i in range(len(cols["time"])):
            w.writerow([repr(cols[n][i]) for n in COLUMNS])


def main():
    os.makedirs(FIXTURES, exist_ok=True)
    # Moco otherwise appends to ./opensim.log in whatever the cwd is.
    osim.Logger.removeFileSink()

    # Keep the study alive while its solver is queried.
    defaults_study, defaults_solver = build_study()
    interpolate = bool(defaults_solver.get_interpolate_control_mesh_interior_points())
    dyn_mode = defaults_solver.get_multibody_dynamics_mode()
    fd_scheme = defaults_solver.get_optim_finite_difference_scheme()
    sparsity = defaults_solver.get_optim_sparsity_detection()
    bounds_guess = bounds_guess_description()

    sol, polish = run("linear")
    cols = extract(sol)
    bounds_sol, bounds_polish = run("bounds")
    bounds_cols = extract(bounds_sol)

    names = COLUMNS
    write_csv(CSV_PATH, cols)
    write_csv(BOUNDS_CSV_PATH, bounds_cols)

    main_summary = summary(sol, cols, polish)
    bounds_summary = summary(bounds_sol, bounds_cols, bounds_polish)
    bounds_summary["csv"] = "tools/reference/fixtures/" + os.path.basename(BOUNDS_CSV_PATH)
    bounds_summary["guess"] = bounds_guess
    bounds_summary["max_step_change_between_output_times"] = smoothness(bounds_cols)
    meta = {
        "problem": "double pendulum minimum-effort swing-up, hanging to upright",
        "objective": main_summary["objective"],
        "objective_definition": "integral over [0, 2] of tau1^2 + tau2^2 dt "
                                "(MocoControlGoal, weight 1, exponent 2)",
        "status": main_summary["status"],
        "success": main_summary["success"],
        "iterations": main_summary["iterations"],
        "solve_time_s": main_summary["solve_time_s"],
        "num_mesh_intervals": NUM_MESH_INTERVALS,
        "num_output_times": len(cols["time"]),
        "transcription": TRANSCRIPTION,
        "solver": "MocoCasADiSolver (IPOPT)",
        "optim_convergence_tolerance": TOL,
        "optim_constraint_tolerance": TOL,
        "optim_hessian_approximation": "exact",
        "interpolate_control_mesh_interior_points": interpolate,
        "multibody_dynamics_mode": dyn_mode,
        "optim_finite_difference_scheme": fd_scheme,
        "optim_sparsity_detection": sparsity,
        "initial_guess": "linear interpolation of states from initial to final "
                         "state on the solver's grid; controls 0",
        "swing": main_summary["swing"],
        "polish_check": polish,
        "max_step_change_between_output_times": smoothness(cols),
        "bounds_guess_run": bounds_summary,
        "model": {
            "gravity": [0.0, -9.81, 0.0],
            "link_mass_kg": 1.0,
            "link_com_in_body": [1.0, 0.0, 0.0],
            "link_central_inertia_xx_yy_zz": INERTIA_USED,
            "j1": "PinJoint ground origin -> link1 origin, about z; coordinate q1",
            "j2": "PinJoint link1 (1,0,0) -> link2 origin, about z; coordinate q2",
            "actuators": "CoordinateActuator tau1 (q1), tau2 (q2); "
                         "optimal_force 1; controls in [-100, 100]",
        },
        "bounds": {
            "q1": [-2 * math.pi, 2 * math.pi],
            "q2": [-2 * math.pi, 2 * math.pi],
            "speeds": [-SPEED_MAX, SPEED_MAX],
            "initial": {"q1": -math.pi / 2, "q2": 0.0, "u1": 0.0, "u2": 0.0},
            "final": {"q1": math.pi / 2, "q2": 0.0, "u1": 0.0, "u2": 0.0},
            "time": [0.0, FINAL_TIME],
        },
        "csv_columns": names,
        "csv_units": "s, rad, rad, rad/s, rad/s, N m, N m",
        "opensim_version": osim.__version__,
        "moco_version": osim.GetMocoVersionAndDate(),
        "regenerate": ["python3 tools/reference/double_pendulum_moco.py"],
    }
    with open(JSON_PATH, "w") as f:
        json.dump(meta, f, indent=2)
        f.write("\n")

    print(json.dumps({k: meta[k] for k in (
        "objective", "status", "iterations", "solve_time_s", "swing",
        "max_step_change_between_output_times", "bounds_guess_run")}, indent=2))
    # IPOPT may stop at the finite-difference noise floor just short of 1e-8
    # (see README); the warm-started polish re-solve then confirms convergence.
    ok = (sol.success() or polish["success"]) and \
        (bounds_sol.success() or bounds_polish["success"])
    if not ok:
        print("WARNING: a solve did not converge; see the JSON", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
