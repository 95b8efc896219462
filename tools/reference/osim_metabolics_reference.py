#!/usr/bin/env python3
"""OpenSim 4.6 reference values for the metabolic energy models
(crates/cadence-osim/tests/osim_metabolics.rs).

Two models, each with its ControllerSet and ConstraintSet removed:

  subject01_metabolics  its own Umberger2010MuscleMetabolicsProbe "metabolics" (as in the file),
                        and the probes below, every one over the file probe's muscles with its
                        slow-twitch ratios
  Pedaling_Model        (Park 2020; no probe of its own) the probes below over all 18 muscles,
                        slow-twitch ratios as subject01's for the same muscle groups (Johnson et
                        al. 1973, as in Umberger 2003), specific tension 0.25 MPa but 0.3 MPa for
                        the vasti and 0.6 MPa for soleus, density 1059.7 but 1100 for the
                        hamstrings, and the mass 0.45 kg given for tibialis anterior

Probes added through the API (their settings are written to the fixture, so the Rust test
builds the same ones; `U_file` is the only one the test also reads from an .osim file):

  U_file    subject01: the file's probe; Park: an Umberger probe with OpenSim's defaults but
            basal_rate_on = false and aerobic_factor = 1.5 (what subject01 sets)
  U_alt     basal rate on (coefficient 1.1, exponent 0.9), no Bhargava recruitment, negative
            work excluded, negative total allowed, no minimum heat rate, effort scaling 0.9,
            aerobic factor 1.0
  U_am      only the activation and maintenance heat (shortening and work switched off; the
            total power is still kept non-negative, so they are computed)
  B_def     Bhargava2004MuscleMetabolicsProbe with OpenSim's defaults (basal rate on)
  B_alt     force-dependent shortening constant, negative work excluded, maintenance rate off
  S_exact   Bhargava2004SmoothedMuscleMetabolics, use_smoothing = false
  S_tanh    the same, use_smoothing = true, smoothing_type = "tanh" (defaults: velocity, power
            and heat-rate smoothing 10)
  S_huber   smoothing_type = "huber"
  S_tanh_fd tanh, force-dependent shortening constant, negative work excluded

N_SAMPLES deterministic states per model, from a seeded RNG: q in the middle half of each
coordinate's range, qd uniform in +-SPEED, activation uniform in [0.05, 1], excitation uniform in
[0, 1] (exactly 0 for every third muscle in sample 1, the Bhargava recruitment model's special
case), fibre lengths from Model::equilibrateMuscles, then scaled by 1 +- PERTURBATION so that
fibres shorten and lengthen at speed. Excitations are set with Model::setControls (no
controllers) and read back with Muscle::getControl.

Written to crates/cadence-osim/tests/fixtures/<model>_metabolics.csv, columns
sample,quantity,name,index,value:

  setting     name = probe, index = property, value (booleans as 0/1)        (sample 0)
  param       name = muscle, index = ratio_slow_twitch_fibers, specific_tension, density,
              provided_muscle_mass (absent when the mass is computed)        (sample 0)
  mass        name = muscle, Umberger2010MuscleMetabolicsProbe::getMuscleMass of U_file
  body_mass   Model::getTotalMass
  excitation, activation, fiber_length, mt_length, mt_speed   per muscle: what the Rust test
              feeds its muscle model
  normalized_fiber_length, fiber_velocity, active_fiber_force, passive_fiber_force,
  active_fl   per muscle: OpenSim's muscle quantities the probes read (getPassiveFiberForce
              includes the damping force; active_fl = getActiveForceLengthMultiplier)
  rate        name = probe, index = muscle: computeProbeInputs' per-muscle value (W), or for
              S_* getMuscleMetabolicRate; index = TOTAL and BASAL (S_*: TOTAL only, basal
              included, as getTotalMetabolicRate)
  rate_part   name = S_*, index = activation, maintenance, shortening, work: the component
              totals over the muscles (getTotalActivationRate, ...)

Run from the repository root:  python3 tools/reference/osim_metabolics_reference.py [stem ...]
"""

import math
import os
import sys

import numpy as np
import opensim as osim

from osim_fixture import FIXTURES, mid_range_pose, SHARED, coordinates, run, write_fixture

N_SAMPLES = 2
SPEED = 1.5
PERTURBATION = 0.005

# Umberger 2003 slow-twitch fractions (Johnson et al. 1973), as subject01_metabolics.osim has
# them, by muscle-name prefix of Park's model.
PARK_RATIOS = {
    "semimem": 0.49, "bfsh": 0.53, "glmax": 0.55, "psoas": 0.5, "recfem": 0.39,
    "vaslat": 0.5, "gasmed": 0.54, "soleus": 0.8, "tibant": 0.7,
}

U_SETTINGS = ["activation_maintenance_rate_on", "shortening_rate_on", "basal_rate_on",
              "mechanical_work_rate_on", "enforce_minimum_heat_rate_per_muscle", "aerobic_factor",
              "basal_coefficient", "basal_exponent", "muscle_effort_scaling_factor",
              "use_Bhargava_recruitment_model", "include_negative_mechanical_work",
              "forbid_negative_total_power"]
B_SETTINGS = ["activation_rate_on", "maintenance_rate_on", "shortening_rate_on", "basal_rate_on",
              "mechanical_work_rate_on", "enforce_minimum_heat_rate_per_muscle",
              "use_force_dependent_shortening_prop_constant", "basal_coefficient",
              "basal_exponent", "muscle_effort_scaling_factor",
              "include_negative_mechanical_work", "forbid_negative_total_power"]
S_SETTINGS = ["enforce_minimum_heat_rate_per_muscle", "use_force_dependent_shortening_prop_constant",
              "basal_coefficient", "basal_exponent", "muscle_effort_scaling_factor",
              "include_negative_mechanical_work", "forbid_negative_total_power", "use_smoothing",
              "velocity_smoothing", "power_smoothing", "heat_rate_smoothing"]

U_VARIANTS = {
    "U_alt": dict(basal_rate_on=True, basal_coefficient=1.1, basal_exponent=0.9,
                  use_Bhargava_recruitment_model=False, include_negative_mechanical_work=False,
                  forbid_negative_total_power=False, enforce_minimum_heat_rate_per_muscle=False,
                  muscle_effort_scaling_factor=0.9, aerobic_factor=1.0),
    "U_am": dict(shortening_rate_on=False, mechanical_work_rate_on=False),
}
B_VARIANTS = {
    "B_def": dict(),
    "B_alt": dict(use_force_dependent_shortening_prop_constant=True,
                  include_negative_mechanical_work=False, maintenance_rate_on=False),
}
S_VARIANTS = {
    "S_exact": dict(use_smoothing=False),
    "S_tanh": dict(use_smoothing=True, smoothing_type="tanh"),
    "S_huber": dict(use_smoothing=True, smoothing_type="huber"),
    "S_tanh_fd": dict(use_smoothing=True, smoothing_type="tanh",
                      use_force_dependent_shortening_prop_constant=True,
                      include_negative_mechanical_work=False),
}

MODELS = [
    ("subject01_metabolics", os.path.join(SHARED, "opensim-models", "subject01_metabolics.osim"), 901),
    ("Pedaling_Model", os.path.join(SHARED, "park2020", "Pedaling_Model.osim"), 902),
]


def set_props(obj, props):
    for k, v in props.items():
        getattr(obj, "set_" + k)(v)


def settings_rows(name, obj, keys, extra=()):
    rows = [(0, "setting", name, k, float(getattr(obj, "get_" + k)())) for k in keys]
    return rows + [(0, "setting", name, k, v) for k, v in extra]


def muscle_params(stem, model):
    """(name, ratio, specific_tension, density, provided_mass or None) per probe muscle."""
    if stem == "subject01_metabolics":
        # (The Python bindings do not wrap the parameter set; the probe's getters, which need
        # the probe connected, do.)
        model.initSystem()
        p = osim.Umberger2010MuscleMetabolicsProbe.safeDownCast(model.getProbeSet().get("metabolics"))
        p.set_report_total_metabolics_only(False)
        labels = p.getProbeOutputLabels()
        out = []
        for i in range(2, labels.getSize()):
            n = labels.get(i)[len("metabolics_"):]
            mass = p.getMuscleMass(n) if p.isUsingProvidedMass(n) else None
            out.append((n, p.getRatioSlowTwitchFibers(n), p.getSpecificTension(n), p.getDensity(n), mass))
        return out
    ms = model.getMuscles()
    out = []
    for i in range(ms.getSize()):
        n = ms.get(i).getName()
        ratio = next(v for k, v in PARK_RATIOS.items() if n.startswith(k))
        tension = 0.6e6 if n.startswith("soleus") else 0.3e6 if n.startswith("vaslat") else 0.25e6
        density = 1100.0 if n.startswith(("semimem", "bfsh")) else 1059.7
        mass = 0.45 if n.startswith("tibant") else None
        out.append((n, ratio, tension, density, mass))
    return out


def add_probes(stem, model, params):
    """Add every probe; returns {name: (kind, object)} and the setting rows."""
    probes, rows = {}, []

    def umberger(name, props):
        p = osim.Umberger2010MuscleMetabolicsProbe()
        p.setName(name)
        set_props(p, dict(report_total_metabolics_only=False, **props))
        for n, ratio, tension, density, mass in params:
            if mass is None:
                p.addMuscle(n, ratio)
            else:
                p.addMuscle(n, ratio, mass)
        model.addProbe(p)
        probes[name] = ("U", p)
        return p

    if stem == "subject01_metabolics":
        base = osim.Umberger2010MuscleMetabolicsProbe.safeDownCast(model.getProbeSet().get("metabolics"))
        base.set_report_total_metabolics_only(False)
        probes["U_file"] = ("U", base)
        file_settings = {k: getattr(base, "get_" + k)() for k in U_SETTINGS}
    else:
        file_settings = dict(basal_rate_on=False, aerobic_factor=1.5)
        umberger("U_file", file_settings)
    for name, props in U_VARIANTS.items():
        umberger(name, {**file_settings, **props})
    for name, props in B_VARIANTS.items():
        p = osim.Bhargava2004MuscleMetabolicsProbe()
        p.setName(name)
        p.set_report_total_metabolics_only(False)
        set_props(p, props)
        for n, ratio, tension, density, mass in params:
            if mass is None:
                p.addMuscle(n, ratio, 40.0, 133.0, 74.0, 111.0)
            else:
                p.addMuscle(n, ratio, 40.0, 133.0, 74.0, 111.0, mass)
        model.addProbe(p)
        probes[name] = ("B", p)
    muscles = model.getMuscles()
    for name, props in S_VARIANTS.items():
        c = osim.Bhargava2004SmoothedMuscleMetabolics()
        c.setName(name)
        set_props(c, props)
        for n, ratio, tension, density, mass in params:
            c.addMuscle(n, muscles.get(n), ratio, tension, math.nan if mass is None else mass)
        for i, (n, ratio, tension, density, mass) in enumerate(params):
            c.upd_muscle_parameters(i).set_density(density)
        model.addComponent(c)
        probes[name] = ("S", c)
    for name, (kind, obj) in probes.items():
        if kind == "U":
            rows += settings_rows(name, obj, U_SETTINGS)
        elif kind == "B":
            rows += settings_rows(name, obj, B_SETTINGS)
        else:
            rows += settings_rows(name, obj, S_SETTINGS,
                                  [("smoothing_type_huber", float(obj.get_smoothing_type() == "huber"))])
    return probes, rows


def set_fiber_length(muscle, state, value):
    m = osim.Millard2012EquilibriumMuscle.safeDownCast(muscle)
    if m is None:
        sys.exit(f"{muscle.getName()}: not a Millard2012 muscle")
    m.setFiberLength(state, value)


def reference(stem, path, seed):
    model = osim.Model(path)
    model.updControllerSet().clearAndDestroy()
    model.updConstraintSet().clearAndDestroy()
    if stem != "subject01_metabolics":
        model.updProbeSet().clearAndDestroy()
    params = muscle_params(stem, model)
    probes, rows = add_probes(stem, model, params)
    # The probes' setters for specific tension and density need them connected; the masses are
    # computed on connection, so connect again.
    model.finalizeConnections()
    model.initSystem()
    for kind, p in probes.values():
        if kind in "UB":
            for n, ratio, tension, density, mass in params:
                p.setSpecificTension(n, tension)
                p.setDensity(n, density)
    state = model.initSystem()
    coords = coordinates(model)
    muscles = model.getMuscles()
    names = [p[0] for p in params]
    for n, ratio, tension, density, mass in params:
        rows += [(0, "param", n, "ratio_slow_twitch_fibers", ratio), (0, "param", n, "specific_tension", tension),
                 (0, "param", n, "density", density)]
        if mass is not None:
            rows.append((0, "param", n, "provided_muscle_mass", mass))
    rng = np.random.default_rng(seed)
    for k in range(N_SAMPLES):
        q = mid_range_pose(coords, rng)
        qd = rng.uniform(-SPEED, SPEED, len(coords))
        act = rng.uniform(0.05, 1.0, muscles.getSize())
        exc = rng.uniform(0.0, 1.0, muscles.getSize())
        if k == 1:
            exc[::3] = 0.0
        for c, v, w in zip(coords, q, qd):
            c.setValue(state, float(v), False)
            c.setSpeedValue(state, float(w))
        for i in range(muscles.getSize()):
            muscles.get(i).setActivation(state, float(act[i]))
        model.realizeVelocity(state)
        model.equilibrateMuscles(state)
        for i in range(muscles.getSize()):
            m = muscles.get(i)
            set_fiber_length(m, state, m.getFiberLength(state) * (1.0 + rng.uniform(-PERTURBATION, PERTURBATION)))
        model.realizeVelocity(state)
        controls = model.updControls(state)
        for i in range(muscles.getSize()):
            controls.set(i, float(exc[i]))
        model.setControls(state, controls)
        model.realizeAcceleration(state)
        rows.append((k, "body_mass", "", "", model.getTotalMass(state)))
        for n in names:
            m = muscles.get(n)
            i = muscles.getIndex(n)
            if m.getControl(state) != exc[i]:
                sys.exit(f"{stem}: the excitation of {n} did not take ({m.getControl(state)} vs {exc[i]})")
            for quantity, value in (
                ("excitation", m.getControl(state)),
                ("activation", m.getActivation(state)),
                ("fiber_length", m.getFiberLength(state)),
                ("mt_length", m.getLength(state)),
                ("mt_speed", m.getLengtheningSpeed(state)),
                ("normalized_fiber_length", m.getNormalizedFiberLength(state)),
                ("fiber_velocity", m.getFiberVelocity(state)),
                ("active_fiber_force", m.getActiveFiberForce(state)),
                ("passive_fiber_force", m.getPassiveFiberForce(state)),
                ("active_fl", m.getActiveForceLengthMultiplier(state)),
            ):
                rows.append((k, quantity, n, "", value))
            if k == 0:
                rows.append((0, "mass", n, "", probes["U_file"][1].getMuscleMass(n)))
        for name, (kind, obj) in probes.items():
            if kind in "UB":
                v = obj.computeProbeInputs(state)
                labels = obj.getProbeOutputLabels()
                label = obj.getName()  # "metabolics" for subject01's own probe
                if labels.get(0) != label + "_TOTAL" or v.size() != 2 + len(names):
                    sys.exit(f"{stem}: probe {name} reports {v.size()} values, expected {2 + len(names)}")
                rows += [(k, "rate", name, "TOTAL", v.get(0)), (k, "rate", name, "BASAL", v.get(1))]
                for j, n in enumerate(names):
                    if labels.get(j + 2) != f"{label}_{n}":
                        sys.exit(f"{stem}: probe {name} output {j + 2} is {labels.get(j + 2)}")
                    rows.append((k, "rate", name, n, v.get(j + 2)))
            else:
                rows.append((k, "rate", name, "TOTAL", obj.getTotalMetabolicRate(state)))
                for n in names:
                    rows.append((k, "rate", name, n, obj.getMuscleMetabolicRate(state, muscles.get(n).getAbsolutePathString())))
                for part, value in (("activation", obj.getTotalActivationRate(state)),
                                    ("maintenance", obj.getTotalMaintenanceRate(state)),
                                    ("shortening", obj.getTotalShorteningRate(state)),
                                    ("work", obj.getTotalMechanicalWorkRate(state))):
                    rows.append((k, "rate_part", name, part, value))
    out = os.path.join(FIXTURES, f"{stem}_metabolics.csv")
    write_fixture(out, rows)
    print(f"{out}: {N_SAMPLES} samples, {len(names)} muscles, {len(probes)} probes, {len(rows)} values, "
          f"{os.path.getsize(out)} bytes")


if __name__ == "__main__":
    run(MODELS, reference)
