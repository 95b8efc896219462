#!/usr/bin/env python3
"""OpenSim Moco accuracy check on the classic minimum-effort sliding mass.

Mass m = 1 kg on a SliderJoint along ground x, no gravity, driven by a
CoordinateActuator u (optimal_force 1). x(0) = 0, v(0) = 0, x(1) = 1,
v(1) = 0, T = 1 s fixed, minimise the integral of u^2 dt.

Analytic optimum: u(t) = 6 - 12 t, v(t) = 6 t - 6 t^2, x(t) = 3 t^2 - 2 t^3,
objective = 12.

Solves with MocoCasADiSolver (50 mesh intervals, tolerances 1e-8, exact
Hessian) for the Hermite-Simpson scheme (the headline numbers) and, for
comparison, trapezoidal, and writes

  tools/reference/fixtures/sliding_mass_moco.json

Run from the repository root:  python3 tools/reference/sliding_mass_moco.py
"""

import json
import os
import sys

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "fixtures")
JSON_PATH = os.path.join(FIXTURES, "sliding_mass_moco.json")

NUM_MESH_INTERVALS = 50
TOL = 1e-8
X = "/jointset/slider/x/value"
V = "/jointset/slider/x/speed"
U = "/forceset/u"
ANALYTIC_OBJECTIVE = 12.0


def u_exact(t):
    return 6.0 - 12.0 * t


def x_exact(t):
    return 3.0 * t ** 2 - 2.0 * t ** 3


def v_exact(t):
    return 6.0 * t - 6.0 * t ** 2


def build_model():
    model = osim.Model()
    model.setName("sliding_mass")
    model.setGravity(osim.Vec3(0, 0, 0))
    body = osim.Body("body", 1.0, osim.Vec3(0), osim.Inertia(0))
    model.addBody(body)
    joint = osim.SliderJoint("slider", model.getGround(), body)
    joint.updCoordinate().setName("x")
    model.addJoint(joint)
    act = osim.CoordinateActuator()
    act.setName("u")
    act.setCoordinate(joint.updCoordinate())
    act.setOptimalForce(1.0)
    act.setMinControl(-50.0)
    act.setMaxControl(50.0)
    model.addForce(act)
    model.finalizeConnections()
    return model


def solve(transcription):
    study = osim.MocoStudy()
    study.setName("sliding_mass")
    problem = study.updProblem()
    problem.setModel(build_model())
    problem.setTimeBounds(osim.MocoInitialBounds(0.0), osim.MocoFinalBounds(1.0))
    problem.setStateInfo(X, [-5.0, 5.0], 0.0, 1.0)
    problem.setStateInfo(V, [-50.0, 50.0], 0.0, 0.0)
    problem.setControlInfo(U, [-50.0, 50.0])
    effort = osim.MocoControlGoal("effort", 1.0)
    effort.setExponent(2)
    problem.addGoal(effort)

    solver = study.initCasADiSolver()
    solver.set_num_mesh_intervals(NUM_MESH_INTERVALS)
    solver.set_transcription_scheme(transcription)
    solver.set_optim_convergence_tolerance(TOL)
    solver.set_optim_constraint_tolerance(TOL)
    solver.set_optim_hessian_approximation("exact")
    interpolate = bool(solver.get_interpolate_control_mesh_interior_points())

    solution = study.solve()
    if not solution.success():
        solution.unseal()

    t = [float(x) for x in solution.getTimeMat()]
    x = [float(a) for a in solution.getStateMat(X)]
    v = [float(a) for a in solution.getStateMat(V)]
    u = [float(a) for a in solution.getControlMat(U)]
    obj = solution.getObjective()
    return {
        "transcription": transcription,
        "interpolate_control_mesh_interior_points": interpolate,
        "objective": obj,
        "objective_abs_error": abs(obj - ANALYTIC_OBJECTIVE),
        "objective_rel_error": abs(obj - ANALYTIC_OBJECTIVE) / ANALYTIC_OBJECTIVE,
        "max_abs_error_u": max(abs(a - u_exact(s)) for s, a in zip(t, u)),
        "max_abs_error_x": max(abs(a - x_exact(s)) for s, a in zip(t, x)),
        "max_abs_error_v": max(abs(a - v_exact(s)) for s, a in zip(t, v)),
        "num_output_times": len(t),
        "status": solution.getStatus(),
        "success": bool(solution.success()),
        "iterations": int(solution.getNumIterations()),
        "solve_time_s": float(solution.getSolverDuration()),
    }


def main():
    os.makedirs(FIXTURES, exist_ok=True)
    osim.Logger.removeFileSink()
    hs = solve("hermite-simpson")
    trap = solve("trapezoidal")
    meta = {
        "problem": "minimum-effort sliding mass, m = 1 kg, x: 0 -> 1, v: 0 -> 0, T = 1 s",
        "analytic": {"u": "6 - 12 t", "x": "3 t^2 - 2 t^3", "v": "6 t - 6 t^2",
                     "objective": ANALYTIC_OBJECTIVE},
        "objective": hs["objective"],
        "objective_abs_error": hs["objective_abs_error"],
        "max_abs_error_u": hs["max_abs_error_u"],
        "max_abs_error_x": hs["max_abs_error_x"],
        "max_abs_error_v": hs["max_abs_error_v"],
        "status": hs["status"],
        "success": hs["success"],
        "iterations": hs["iterations"],
        "solve_time_s": hs["solve_time_s"],
        "num_mesh_intervals": NUM_MESH_INTERVALS,
        "transcription": "hermite-simpson",
        "errors_measured_at": "every time Moco returns (mesh points and interval midpoints)",
        "solver": "MocoCasADiSolver (IPOPT)",
        "optim_convergence_tolerance": TOL,
        "optim_constraint_tolerance": TOL,
        "optim_hessian_approximation": "exact",
        "initial_guess": "Moco default (createGuess('bounds'))",
        "control_bounds": [-50.0, 50.0],
        "runs": {"hermite-simpson": hs, "trapezoidal": trap},
        "opensim_version": osim.__version__,
        "moco_version": osim.GetMocoVersionAndDate(),
        "regenerate": ["python3 tools/reference/sliding_mass_moco.py"],
    }
    with open(JSON_PATH, "w") as f:
        json.dump(meta, f, indent=2)
        f.write("\n")
    print(json.dumps(meta["runs"], indent=2))
    return 0 if hs["success"] and trap["success"] else 1


if __name__ == "__main__":
    sys.exit(main())
