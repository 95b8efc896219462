#!/usr/bin/env python3
"""Moco 4.6's `exampleMocoInverse` (example3DWalking), as a benchmark reference.

Sets up and solves the muscle-redundancy problem of Moco 4.6's
Bindings/Python/examples/Moco/example3DWalking/exampleMocoInverse.py:

  subject_walk_scaled.osim, processed by
    ModOpAddExternalLoads(grf_walk.xml)
    ModOpReplaceJointsWithWelds([mtp_r, mtp_l])
    ModOpAddResiduals(250, 50, 1)   (pelvis: rot. 250 N m, transl. 50 N, |u| <= 1)
    ModOpIgnoreTendonCompliance
    ModOpReplaceMusclesWithDeGrooteFregly2016
    ModOpIgnorePassiveFiberForcesDGF
    ModOpScaleActiveFiberForceCurveWidthDGF(1.5)
    ModOpReplacePathsWithFunctionBasedPaths(subject_walk_scaled_FunctionBasedPathSet.xml)
    ModOpAddReserves(1)
  MocoInverse on coordinates.sto, t = 0.48 .. 1.61 s, mesh_interval 0.02,
  kinematics_allow_extra_columns = true.

--variant emg adds that example's `solveMocoInverseWithEMG` goal: a
MocoControlTrackingGoal (weight 50) on electromyography.sto, soleus x0.77,
gastrocnemius x0.87 (gasmed_r and gaslat_r), tibialis_anterior x0.37 (tibant_r).

Usage (any working directory):
  python3 tools/bench/moco_inverse_walking.py [--data DIR] [--out DIR]
      [--variant inverse|emg] [--no-function-based-paths] [--tolerance T]
      [--compliant-tendons]

--compliant-tendons drops ModOpIgnoreTendonCompliance and adds
ModOpUseImplicitTendonComplianceDynamicsDGF, then makes rigid the tendons whose
slack length is shorter than the optimal fibre length (Cadence's
walking-compliant.toml, `rigid_tendons = "slack-below-optimal-fiber-length"`).

Writes OUT/moco_solution.sto (with the prescribed kinematics inserted, as
MocoInverse.solve() does), OUT/moco_setup.json (every setting and model number
of the problem), OUT/processed_model.osim and OUT/solver_log.txt (everything
OpenSim, CasADi and IPOPT printed). The last line of stdout is a JSON summary.
"""

import argparse
import ctypes
import json
import math
import os
import re
import sys
import time

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DEFAULT_DATA = os.path.join(REPO, "..", "shared", "data", "moco-examples",
                            "example3DWalking")

MUSCLE_PROPS = [
    "max_isometric_force", "optimal_fiber_length", "tendon_slack_length",
    "pennation_angle_at_optimal", "max_contraction_velocity",
    "activation_time_constant", "deactivation_time_constant",
    "active_force_width_scale", "ignore_passive_fiber_force",
    "ignore_tendon_compliance", "ignore_activation_dynamics", "fiber_damping",
    "tendon_strain_at_one_norm_force", "passive_fiber_strain_at_one_norm_force",
    "default_activation", "min_control", "max_control"]
# Scale factors the example applies to the normalised EMG (peak levels from
# Perry & Burnfield 2010), and which controls track which column.
EMG_SCALE = {"soleus": 0.77, "gastrocnemius": 0.87, "tibialis_anterior": 0.37}
EMG_LABELS = {"/forceset/soleus_r": "soleus", "/forceset/gasmed_r": "gastrocnemius",
              "/forceset/gaslat_r": "gastrocnemius",
              "/forceset/tibant_r": "tibialis_anterior"}
EMG_WEIGHT = 50.0


def value(text):
    """OpenSim property text -> JSON value ('(1 2)' -> [1, 2], 'true' -> True)."""
    if text.startswith("(") and text.endswith(")"):
        items = [value(t) for t in text[1:-1].split()]
        # Optional properties print as "(x)"; a lone item is just the value.
        return items[0] if len(items) == 1 else items
    if text in ("true", "false"):
        return text == "true"
    try:
        return float(text) if re.search(r"[.eEn]", text) else int(text)
    except ValueError:
        return text


def props(obj, skip=()):
    """All properties of an OpenSim Object, recursing into object properties."""
    out = {"class": obj.getConcreteClassName(), "name": obj.getName()}
    for j in range(obj.getNumProperties()):
        p = obj.getPropertyByIndex(j)
        if p.getName() in skip:
            continue
        if p.isObjectProperty():
            out[p.getName()] = [props(p.getValueAsObject(i)) for i in range(p.size())]
        else:
            out[p.getName()] = value(p.toString())
    return out


def finite(x):
    """JSON has no inf/NaN (and serde_json rejects them): inf -> "inf", NaN -> null."""
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    return x


def bounds(b):
    return [b.getLower(), b.getUpper()]


def model_operators(data, fbp, compliant=False):
    # (class, args) so the same list both builds the processor and documents it.
    ops = [("ModOpAddExternalLoads", [os.path.join(data, "grf_walk.xml")]),
           ("ModOpReplaceJointsWithWelds", [["mtp_r", "mtp_l"]]),
           ("ModOpAddResiduals", [250.0, 50.0, 1.0])]
    if not compliant:
        ops.append(("ModOpIgnoreTendonCompliance", []))
    ops.append(("ModOpReplaceMusclesWithDeGrooteFregly2016", []))
    if compliant:
        ops.append(("ModOpUseImplicitTendonComplianceDynamicsDGF", []))
    ops += [("ModOpIgnorePassiveFiberForcesDGF", []),
           ("ModOpScaleActiveFiberForceCurveWidthDGF", [1.5])]
    if fbp:
        ops.append(("ModOpReplacePathsWithFunctionBasedPaths",
                    [os.path.join(data, "subject_walk_scaled_FunctionBasedPathSet.xml")]))
    ops.append(("ModOpAddReserves", [1.0]))
    return ops


def make_op(name, args):
    conv = []
    for a in args:
        if isinstance(a, list):
            v = osim.StdVectorString()
            for s in a:
                v.append(s)
            a = v
        conv.append(a)
    return getattr(osim, name)(*conv)


def emg_goal(data):
    goal = osim.MocoControlTrackingGoal("emg_tracking")
    goal.setWeight(EMG_WEIGHT)
    ref = osim.TimeSeriesTable(os.path.join(data, "electromyography.sto"))
    for col, k in EMG_SCALE.items():
        c = ref.updDependentColumn(col)
        for i in range(ref.getNumRows()):
            c[i] = k * c[i]
    goal.setReference(osim.TableProcessor(ref))
    for control, col in EMG_LABELS.items():
        goal.setReferenceLabel(control, col)
    return goal


def describe(args, ops, inverse, study, model_path):
    problem = study.getProblem()
    phase = problem.getPhase(0)
    rep = problem.createRep()  # the model Moco actually solves (with PositionMotion)
    model = rep.getModelBase()
    model.printToXML(model_path)
    actuators, muscles = [], {}
    acts = model.getActuators()
    for i in range(acts.getSize()):
        a = acts.get(i)
        path = a.getAbsolutePathString()
        entry = {"path": path, "class": a.getConcreteClassName(),
                 "moco_control_bounds": bounds(rep.getControlInfo(path).getBounds())}
        if a.getConcreteClassName() != "DeGrooteFregly2016Muscle":
            for n in ("optimal_force", "min_control", "max_control", "coordinate"):
                if a.hasProperty(n):
                    entry[n] = value(a.getPropertyByName(n).toString())
        else:
            m = {n: value(a.getPropertyByName(n).toString()) for n in MUSCLE_PROPS}
            m["path_class"] = a.getPropertyByName("path").getValueAsObject(0) \
                .getConcreteClassName()
            muscles[a.getName()] = m
        actuators.append(entry)
    states = {n: {"bounds": bounds(rep.getStateInfo(n).getBounds()),
                  "initial_bounds": bounds(rep.getStateInfo(n).getInitialBounds()),
                  "final_bounds": bounds(rep.getStateInfo(n).getFinalBounds())}
              for n in sorted(rep.createStateInfoNames())}
    coords = model.getCoordinateSet()
    cons = model.getConstraintSet()
    solver = osim.MocoCasADiSolver.safeDownCast(study.updSolver())
    return {
        "opensim_version": osim.GetVersionAndDate(),
        "variant": args.variant,
        "compliant_tendons": args.compliant_tendons,
        "data_dir": args.data,
        "model_file": "subject_walk_scaled.osim",
        "model_operators": [{"operator": n, "args": a} for n, a in ops],
        "mocoinverse": props(inverse, skip=("model", "kinematics")),
        "kinematics": {"file": "coordinates.sto", "allow_extra_columns": True,
                       "prescribed_coordinates": [
                           coords.get(i).getAbsolutePathString()
                           for i in range(coords.getSize())]},
        "time_bounds": {"initial": bounds(rep.getTimeInitialBounds()),
                        "final": bounds(rep.getTimeFinalBounds())},
        # Each constraint's Lagrange multiplier is an NLP variable at every grid
        # point, even though the prescribed kinematics already satisfy it.
        "model_constraints": [{"class": cons.get(i).getConcreteClassName(),
                               "name": cons.get(i).getName()}
                              for i in range(cons.getSize())],
        "multipliers": list(rep.createMultiplierInfoNames()),
        "num_actuators": len(actuators),
        "num_muscles": len(muscles),
        "actuators": actuators,
        "muscles": muscles,
        "states": states,
        "phase": props(phase, skip=("model", "goals")),
        "goals": [props(phase.getPropertyByName("goals").getValueAsObject(i),
                        skip=("reference",))
                  for i in range(phase.getPropertyByName("goals").size())],
        "emg_tracking": ({"file": "electromyography.sto", "weight": EMG_WEIGHT,
                          "column_scale_factors": EMG_SCALE,
                          "reference_labels": EMG_LABELS}
                         if args.variant == "emg" else None),
        "solver": props(solver),
    }


class CaptureFd1:
    """Send fd 1 to a file: IPOPT/CasADi/spdlog print from C++ straight to the
    process's stdout, which Python's sys.stdout redirection cannot catch.
    A file (not a pipe) so a C++ writer can never block on a full buffer."""

    def __init__(self, path):
        self.path = path

    def __enter__(self):
        sys.stdout.flush()
        self.saved = os.dup(1)
        self.f = open(self.path, "w")
        os.dup2(self.f.fileno(), 1)

    def __exit__(self, *exc):
        ctypes.CDLL(None).fflush(None)  # C stdio buffers, before fd 1 moves back
        sys.stdout.flush()
        os.dup2(self.saved, 1)
        os.close(self.saved)
        self.f.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=DEFAULT_DATA)
    ap.add_argument("--out", default="/tmp/moco_inverse")
    ap.add_argument("--variant", choices=["inverse", "emg"], default="inverse")
    ap.add_argument("--no-function-based-paths", action="store_true")
    # MocoInverse's convergence and constraint tolerance (its default 1e-3), to compare the
    # tools' optima rather than where each stops.
    ap.add_argument("--tolerance", type=float, default=1e-3)
    ap.add_argument("--compliant-tendons", action="store_true")
    args = ap.parse_args()
    args.data = os.path.abspath(args.data)
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    # The solver drops a delete_this_to_stop_optimization*.txt sentinel in the
    # cwd; the data directory may be read-only, so work in the output one.
    # All inputs are absolute (grf_walk.mot is found relative to grf_walk.xml).
    os.chdir(out)
    osim.Logger.removeFileSink()  # no opensim.log

    ops = model_operators(args.data, not args.no_function_based_paths,
                          args.compliant_tendons)
    processor = osim.ModelProcessor(os.path.join(args.data, "subject_walk_scaled.osim"))
    for name, a in ops:
        processor.append(make_op(name, a))
    if args.compliant_tendons:
        # Rigid where the tendon slack length is below the optimal fibre length.
        model = processor.process()
        muscles = model.updMuscles()
        for i in range(muscles.getSize()):
            m = osim.DeGrooteFregly2016Muscle.safeDownCast(muscles.get(i))
            if m.get_tendon_slack_length() < m.get_optimal_fiber_length():
                m.set_ignore_tendon_compliance(True)
        model.finalizeConnections()
        processor = osim.ModelProcessor(model)
    inverse = osim.MocoInverse()
    inverse.setModel(processor)
    inverse.setKinematics(osim.TableProcessor(os.path.join(args.data, "coordinates.sto")))
    inverse.set_initial_time(0.48)
    inverse.set_final_time(1.61)
    inverse.set_mesh_interval(0.02)
    inverse.set_kinematics_allow_extra_columns(True)
    inverse.set_convergence_tolerance(args.tolerance)
    inverse.set_constraint_tolerance(args.tolerance)

    log_path = os.path.join(out, "solver_log.txt")
    with CaptureFd1(log_path):
        # inverse.solve() is exactly initialize() + study.solve() + inserting
        # the prescribed kinematics; splitting it lets the EMG goal be added
        # and keeps model processing (~16 s) out of the solve timing.
        t0 = time.perf_counter()
        study = inverse.initialize()
        setup_time = time.perf_counter() - t0
        if args.variant == "emg":
            study.updProblem().addGoal(emg_goal(args.data))
        setup = describe(args, ops, inverse, study,
                         os.path.join(out, "processed_model.osim"))
        t0 = time.perf_counter()
        solution = study.solve()
        wall = time.perf_counter() - t0
    with open(log_path) as f:
        log = f.read()
    sys.stdout.write(log)

    success = solution.success()
    solution.unseal()  # a failed solution is sealed; we still want its numbers
    # The prescribed q, u sampled at the kinematics' times, as MocoInverse.solve().
    rep = study.getProblem().createRep()
    posmot = osim.PositionMotion.safeDownCast(
        rep.getModelBase().getComponent("/position_motion"))
    times = osim.TimeSeriesTable(os.path.join(args.data, "coordinates.sto")) \
        .getIndependentColumn()
    solution.insertStatesTrajectory(posmot.exportToTable(times))
    solution.write(os.path.join(out, "moco_solution.sto"))
    with open(os.path.join(out, "moco_setup.json"), "w") as f:
        json.dump(finite(setup), f, indent=1)

    def ipopt(label):
        m = re.search(label + r"\.*:\s*(\d+)", log)
        return int(m.group(1)) if m else None

    names = list(solution.getObjectiveTermNames())
    result = {
        "variant": args.variant,
        "function_based_paths": not args.no_function_based_paths,
        "opensim_version": osim.GetVersionAndDate(),
        "wall_time_s": round(wall, 3),  # study.solve() only
        "setup_time_s": round(setup_time, 3),  # inverse.initialize()
        "solver_time_s": round(solution.getSolverDuration(), 3),
        "iterations": solution.getNumIterations(),
        "objective": solution.getObjective(),
        "objective_terms": {n: solution.getObjectiveTermByIndex(i)
                            for i, n in enumerate(names)},
        "status": solution.getStatus(),
        "success": success,
        "num_mesh_intervals": setup["solver"]["num_mesh_intervals"],
        "num_variables": ipopt("Total number of variables"),
        "num_equality_constraints": ipopt("Total number of equality constraints"),
        "num_inequality_constraints": ipopt("Total number of inequality constraints"),
        "num_controls": len(solution.getControlNames()),
        "control_names": list(solution.getControlNames()),
        "out": out,
    }
    print(json.dumps(finite(result)))
    return 0 if success else 1


if __name__ == "__main__":
    sys.exit(main())
