//! Crank loads as a study file gives them (`[task.load]`), turned into the model's
//! [`CrankLoad`].

use super::check_range;
use cadence_model::crank::CrankLoad;
use serde::{Deserialize, Serialize};

/// The crank load as a study file gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum LoadSpec {
    /// Ergometer in constant-power mode: `T = P / omega`.
    ConstantPower {
        power_w: f64,
        #[serde(default)]
        inertia_kg_m2: f64,
    },
    /// Riding on a road (equivalent inertia of rider and bike, rolling resistance, drag, grade).
    Road {
        total_mass_kg: f64,
        gear_ratio: f64,
        #[serde(default = "default_wheel_radius")]
        wheel_radius_m: f64,
        #[serde(default = "default_crr")]
        crr: f64,
        #[serde(default = "default_cda")]
        cda_m2: f64,
        #[serde(default)]
        grade: f64,
    },
    /// Isokinetic ergometer: a motor holds the crank at the task's cadence and absorbs whatever
    /// torque the rider applies; the work is set by `task.average_power_w`.
    /// (A struct variant, so that unknown keys beside `kind` are refused as for the others.)
    Isokinetic {},
    /// Torque table versus crank angle (degrees) or time (s).
    Table {
        variable: TableOf,
        x: Vec<f64>,
        torque_nm: Vec<f64>,
        #[serde(default)]
        inertia_kg_m2: f64,
    },
}

fn default_wheel_radius() -> f64 {
    0.335
}
fn default_crr() -> f64 {
    0.004
}
fn default_cda() -> f64 {
    0.32
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TableOf {
    CrankAngleDeg,
    TimeS,
}

impl LoadSpec {
    pub fn build(&self) -> Result<CrankLoad, String> {
        let load = match self {
            LoadSpec::ConstantPower { power_w, inertia_kg_m2 } => {
                CrankLoad::ConstantPower { power_w: *power_w, omega_min: 1.0, inertia_kg_m2: *inertia_kg_m2 }
            }
            // The motor's torque is a control of the problem, not a load model.
            LoadSpec::Isokinetic {} => CrankLoad::constant_power(0.0),
            LoadSpec::Road { total_mass_kg, gear_ratio, wheel_radius_m, crr, cda_m2, grade } => {
                let mut r = cadence_model::crank::RoadLoad::new(*total_mass_kg, *gear_ratio, *wheel_radius_m, *crr, *cda_m2);
                r.grade = *grade;
                CrankLoad::RoadLoad(r)
            }
            LoadSpec::Table { variable, x, torque_nm, inertia_kg_m2 } => {
                let mut l = match variable {
                    TableOf::CrankAngleDeg => {
                        let rad: Vec<f64> = x.iter().map(|d| d.to_radians()).collect();
                        CrankLoad::tabulated_angle(&rad, torque_nm)?
                    }
                    TableOf::TimeS => CrankLoad::tabulated_time(x, torque_nm)?,
                };
                if let CrankLoad::Tabulated { inertia_kg_m2: i, .. } = &mut l {
                    *i = *inertia_kg_m2;
                }
                l
            }
        };
        load.validate().map_err(|e| format!("task.load: {e}"))?;
        Ok(load)
    }
}

impl LoadSpec {
    /// Range checks; messages start with the dotted key.
    pub fn validate(&self) -> Result<(), String> {
        match self {
            LoadSpec::ConstantPower { power_w, inertia_kg_m2 } => {
                check_range("task.load.power_w", *power_w, 0.0, 3000.0)?;
                check_range("task.load.inertia_kg_m2", *inertia_kg_m2, 0.0, 1000.0)?;
            }
            LoadSpec::Isokinetic {} => {}
            LoadSpec::Road { total_mass_kg, gear_ratio, wheel_radius_m, crr, cda_m2, grade } => {
                check_range("task.load.total_mass_kg", *total_mass_kg, 20.0, 300.0)?;
                check_range("task.load.gear_ratio", *gear_ratio, 0.5, 8.0)?;
                check_range("task.load.wheel_radius_m", *wheel_radius_m, 0.1, 0.5)?;
                check_range("task.load.crr", *crr, 0.0, 0.1)?;
                check_range("task.load.cda_m2", *cda_m2, 0.0, 2.0)?;
                check_range("task.load.grade", *grade, -0.3, 0.3)?;
            }
            LoadSpec::Table { x, torque_nm, inertia_kg_m2, .. } => {
                check_range("task.load.inertia_kg_m2", *inertia_kg_m2, 0.0, 1000.0)?;
                if x.len() < 2 {
                    return Err(format!("task.load.x has {} value(s): expected at least 2", x.len()));
                }
                if torque_nm.len() != x.len() {
                    return Err(format!("task.load.torque_nm has {} values: expected as many as task.load.x ({})", torque_nm.len(), x.len()));
                }
                for (key, v) in [("task.load.x", x), ("task.load.torque_nm", torque_nm)] {
                    if let Some(bad) = v.iter().find(|t| !t.is_finite()) {
                        return Err(format!("{key} contains {bad}: expected finite numbers"));
                    }
                }
                if let Some(i) = (1..x.len()).find(|&i| !(x[i] > x[i - 1])) {
                    return Err(format!("task.load.x must increase strictly: value {} ({}) is not above value {} ({})", i + 1, x[i], i, x[i - 1]));
                }
            }
        }
        // Whatever else the load itself rejects.
        self.build().map(|_| ())
    }
}
