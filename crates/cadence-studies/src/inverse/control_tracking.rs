//! Tracking a control against a reference over time (`[[task.control_tracking]]`, Moco's
//! `MocoControlTrackingGoal`): `weight * integral (u - scale * r(t))^2 dt`, for example a muscle's
//! excitation against its normalised EMG (Moco's exampleMocoInverse with EMG: soleus x 0.77,
//! gastrocnemius x 0.87, tibialis anterior x 0.37, weight 50).

use cadence_model::ad::VectorFn;
use cadence_model::Real;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// `[[task.control_tracking]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlTracking {
    /// A muscle (its excitation) or an actuator.
    pub control: String,
    /// A `.sto`/`.mot` table and the column to track.
    pub reference: PathBuf,
    pub column: String,
    #[serde(default = "one")]
    pub scale: f64,
    pub weight: f64,
}

fn one() -> f64 {
    1.0
}

/// A column of a table, linear between samples.
#[derive(Clone, Debug)]
pub struct Reference {
    pub time: Vec<f64>,
    pub values: Vec<f64>,
}

impl Reference {
    pub fn read(spec: &ControlTracking) -> Result<Self, String> {
        let table = cadence_osim::read_storage(&spec.reference).map_err(|e| e.to_string())?;
        let values = table
            .column(&spec.column)
            .ok_or_else(|| format!("task.control_tracking: {} has no column '{}' (it has {})", spec.reference.display(), spec.column, table.labels.join(", ")))?
            .iter()
            .map(|v| v * spec.scale)
            .collect();
        if table.time.len() < 2 {
            return Err(format!("task.control_tracking: {} needs at least two rows", spec.reference.display()));
        }
        Ok(Reference { time: table.time.clone(), values })
    }

    /// The reference at `t` (`None` outside the table).
    pub fn at(&self, t: f64) -> Option<f64> {
        let (i, w) = cadence_osim::storage::bracket(&self.time, t)?;
        Some(self.values[i] * (1.0 - w) + self.values[i + 1] * w)
    }
}

/// `(u - r)^2`: input the control, parameters `[t, r]`.
pub struct TrackingSquare;

impl VectorFn for TrackingSquare {
    fn n_in(&self) -> usize {
        1
    }
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Real>(&self, x: &[T], p: &[f64], out: &mut [T]) {
        let d = x[0] - p[1];
        out[0] = d * d;
    }
}
