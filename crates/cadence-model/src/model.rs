//! A complete model: the multibody tree plus what acts on it (muscles, constraints, crank load).
//! Built by the bicycle-rider builder or read from an OpenSim file; immutable once built and
//! shared by every thread of a solve.

use crate::activation::ActivationDynamics;
use crate::function::Function1;
use crate::constraint::{CoordinateCoupler, Holonomic, PointOnLineConstraint, WeldConstraint};
use crate::crank::CrankLoad;
use crate::force::ForceElement;
use crate::metabolics::Metabolics;
use crate::multibody::{Multibody, PointConstraint};
use crate::muscle::millard::Millard2012Equilibrium;
use crate::muscle::schutte::Schutte1993;
use crate::muscle::thelen::Thelen2003;
use crate::muscle::{fiber_length, DeGrooteFregly2016, MuscleOutput};
use crate::path::GeometryPath;
use crate::scalar::Real;

/// The force model of a muscle.
#[derive(Clone, Debug)]
pub enum MuscleModel {
    DeGrooteFregly2016(DeGrooteFregly2016),
    /// OpenSim Millard2012EquilibriumMuscle (state: fibre length).
    Millard2012(Box<Millard2012Equilibrium>),
    /// OpenSim Thelen2003Muscle (state: fibre length).
    Thelen2003(Thelen2003),
    /// OpenSim Schutte1993Muscle_Deprecated (state: fibre length; no rigid-tendon or
    /// tendon-force form: formulations that need those refuse it).
    Schutte1993(Schutte1993),
}

/// A muscle-tendon unit: its path, its force model and its activation dynamics.
#[derive(Clone, Debug)]
pub struct Muscle {
    pub name: String,
    pub path: GeometryPath,
    pub model: MuscleModel,
    pub activation: ActivationDynamics,
}

impl Muscle {
    pub fn max_isometric_force(&self) -> f64 {
        match &self.model {
            MuscleModel::DeGrooteFregly2016(m) => m.max_isometric_force,
            MuscleModel::Millard2012(m) => m.max_isometric_force(),
            MuscleModel::Thelen2003(m) => m.max_isometric_force,
            MuscleModel::Schutte1993(m) => m.max_isometric_force,
        }
    }
    /// Optimal fibre length (m).
    pub fn optimal_fiber_length(&self) -> f64 {
        match &self.model {
            MuscleModel::DeGrooteFregly2016(m) => m.optimal_fiber_length,
            MuscleModel::Millard2012(m) => m.optimal_fiber_length(),
            MuscleModel::Thelen2003(m) => m.optimal_fiber_length,
            MuscleModel::Schutte1993(m) => m.optimal_fiber_length,
        }
    }
    /// Tendon slack length (m).
    pub fn tendon_slack_length(&self) -> f64 {
        match &self.model {
            MuscleModel::DeGrooteFregly2016(m) => m.tendon_slack_length,
            MuscleModel::Millard2012(m) => m.tendon_slack_length(),
            MuscleModel::Thelen2003(m) => m.tendon_slack_length,
            MuscleModel::Schutte1993(m) => m.tendon_slack_length,
        }
    }
    /// Maximal contraction velocity (optimal fibre lengths per second).
    pub fn max_contraction_velocity(&self) -> f64 {
        match &self.model {
            MuscleModel::DeGrooteFregly2016(m) => m.max_contraction_velocity,
            MuscleModel::Millard2012(m) => m.params().max_contraction_velocity,
            MuscleModel::Thelen2003(m) => m.max_contraction_velocity,
            MuscleModel::Schutte1993(m) => m.max_contraction_velocity,
        }
    }
    /// True when the tendon is compliant (the muscle then has a normalised tendon force state).
    pub fn compliant(&self) -> bool {
        match &self.model {
            MuscleModel::DeGrooteFregly2016(m) => !m.ignore_tendon_compliance,
            MuscleModel::Millard2012(m) => !m.ignore_tendon_compliance(),
            MuscleModel::Thelen2003(m) => !m.ignore_tendon_compliance,
            // The model has no rigid-tendon form.
            MuscleModel::Schutte1993(_) => true,
        }
    }
    /// False for a model whose compliant tendon has only the fibre-length form (Schutte 1993).
    pub fn has_tendon_force_form(&self) -> bool {
        !matches!(self.model, MuscleModel::Schutte1993(_))
    }
    /// Make the tendon rigid (OpenSim's `ignore_tendon_compliance = true`).
    pub fn set_rigid_tendon(&mut self) -> Result<(), String> {
        match &mut self.model {
            MuscleModel::DeGrooteFregly2016(m) => m.ignore_tendon_compliance = true,
            MuscleModel::Millard2012(m) => **m = m.modified(|p| p.ignore_tendon_compliance = true).map_err(|e| format!("'{}': {e}", self.name))?,
            MuscleModel::Thelen2003(m) => m.ignore_tendon_compliance = true,
            MuscleModel::Schutte1993(_) => {
                return Err(format!("'{}': a Schutte1993Muscle_Deprecated has no rigid-tendon form (replace it with a DeGrooteFregly2016 muscle first: model.muscles = \"degroote\")", self.name))
            }
        }
        Ok(())
    }

    /// Rigid-tendon force state at a muscle-tendon length and lengthening speed.
    pub fn rigid<T: Real>(&self, a: T, l_mt: T, v_mt: T) -> MuscleOutput<T> {
        match &self.model {
            MuscleModel::DeGrooteFregly2016(m) => m.tendon_force_rigid(a, l_mt, v_mt),
            MuscleModel::Millard2012(m) => m.tendon_force_rigid(a, l_mt, v_mt),
            MuscleModel::Thelen2003(m) => m.tendon_force_rigid(a, l_mt, v_mt),
            // Never rigid (`compliant` is true and `set_rigid_tendon` refuses): no output.
            MuscleModel::Schutte1993(m) => m.fiber_velocity_explicit(a, l_mt, v_mt, T::cst(f64::NAN)),
        }
    }
    /// Compliant-tendon state in implicit form (normalised tendon force and its derivative).
    pub fn compliant_implicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, f_t: T, df_t: T) -> MuscleOutput<T> {
        match &self.model {
            MuscleModel::DeGrooteFregly2016(m) => m.compliant_implicit(a, l_mt, v_mt, f_t, df_t),
            MuscleModel::Millard2012(m) => m.compliant_implicit(a, l_mt, v_mt, f_t, df_t),
            MuscleModel::Thelen2003(m) => m.compliant_implicit(a, l_mt, v_mt, f_t, df_t),
            // No tendon-force form: the formulations refuse it (`Muscle::has_tendon_force_form`).
            MuscleModel::Schutte1993(m) => m.fiber_velocity_explicit(a, l_mt, v_mt, T::cst(f64::NAN)),
        }
    }
    /// Compliant tendon with the fibre length as the state (OpenSim's `fiber_length` state of
    /// Millard2012 and Thelen2003): the fibre velocity, i.e. the state derivative, with everything
    /// else. Rigid-tendon muscles ignore `l_m` and give [`Muscle::rigid`].
    pub fn fiber_length_explicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, l_m: T) -> MuscleOutput<T> {
        match &self.model {
            MuscleModel::DeGrooteFregly2016(m) => fiber_length::degroote_fiber_velocity_explicit(m, a, l_mt, v_mt, l_m),
            MuscleModel::Millard2012(m) => m.fiber_velocity_explicit(a, l_mt, v_mt, l_m),
            MuscleModel::Thelen2003(m) => m.fiber_velocity_explicit(a, l_mt, v_mt, l_m),
            MuscleModel::Schutte1993(m) => m.fiber_velocity_explicit(a, l_mt, v_mt, l_m),
        }
    }
    /// Fibre-length state in implicit form: the fibre velocity `v_m` is a control and
    /// `equilibrium_residual` must be driven to 0.
    pub fn fiber_length_implicit<T: Real>(&self, a: T, l_mt: T, v_mt: T, l_m: T, v_m: T) -> MuscleOutput<T> {
        match &self.model {
            MuscleModel::DeGrooteFregly2016(m) => {
                fiber_length::degroote_fiber_length_implicit(m, a, l_mt, v_mt, l_m, v_m)
            }
            MuscleModel::Millard2012(m) => m.fiber_length_implicit(a, l_mt, v_mt, l_m, v_m),
            MuscleModel::Thelen2003(m) => m.fiber_length_implicit(a, l_mt, v_mt, l_m, v_m),
            MuscleModel::Schutte1993(m) => m.fiber_length_implicit(a, l_mt, v_mt, l_m, v_m),
        }
    }
}

/// A crank: the coordinate that turns it and the load that resists it.
#[derive(Clone, Debug)]
pub struct Crank {
    pub coordinate: usize,
    pub load: CrankLoad,
}

#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub multibody: Multibody,
    pub muscles: Vec<Muscle>,
    pub constraints: Vec<PointConstraint>,
    pub crank: Option<Crank>,
    /// Springs, prescribed forces, limit forces, contact, and actuators (which take a control).
    pub forces: Vec<ForceElement>,
    /// `q[dependent] = f(q[independent])` constraints (OpenSim CoordinateCouplerConstraint).
    pub coordinate_couplers: Vec<CoordinateCoupler>,
    /// Frames held together (OpenSim WeldConstraint).
    pub welds: Vec<WeldConstraint>,
    /// Points held on lines (OpenSim PointOnLineConstraint).
    pub points_on_lines: Vec<PointOnLineConstraint>,
    /// Metabolic energy models over the muscles (OpenSim's metabolics probes); they compute
    /// outputs and costs and do not act on the dynamics.
    pub metabolics: Vec<Metabolics>,
    /// Controls set by the model's controllers (OpenSim PrescribedController) instead of being
    /// free: as in Moco, a problem ties each such control to its function of time.
    pub prescribed_controls: Vec<PrescribedControl>,
}

/// One actuator's control as a function of time, from a controller of the model.
#[derive(Clone, Debug, PartialEq)]
pub struct PrescribedControl {
    /// The controller's name, for messages.
    pub controller: String,
    /// The muscle or actuator whose control it sets.
    pub actuator: String,
    /// Control as a function of time (s).
    pub function: Function1,
}

impl Model {
    /// Total mass of the bodies (kg), for the basal metabolic rate.
    pub fn total_mass(&self) -> f64 {
        self.multibody.bodies.iter().map(|b| b.mass).sum()
    }

    pub fn muscle_index(&self, name: &str) -> Option<usize> {
        self.muscles.iter().position(|m| m.name == name)
    }

    /// The external load on the coordinates that is neither the tree nor a force element (the
    /// crank's load): `Some((coordinate, Q))` with the generalised force `Q` it applies to its
    /// one coordinate. With `qdd`, `Q = -(torque + equivalent_inertia * qdd)`; without (forward
    /// dynamics, where an inertia would have to be in the tree), `Q = -torque`.
    pub fn coordinate_load<T: Real>(&self, t: T, q: &[T], qd: &[T], qdd: Option<&[T]>) -> Option<(usize, T)> {
        let crank = self.crank.as_ref()?;
        let c = crank.coordinate;
        Some((
            c,
            match qdd {
                Some(qdd) => crank.load.generalized_force(t, q[c], qd[c], qdd[c]),
                None => -crank.load.resistive_torque(t, q[c], qd[c]),
            },
        ))
    }

    /// The rotational inertia the [`Model::coordinate_load`] adds to its coordinate (0 without one).
    pub fn coordinate_load_inertia(&self) -> f64 {
        self.crank.as_ref().map_or(0.0, |c| c.load.equivalent_inertia())
    }

    /// The welds, couplers and points on lines, in that order: the constraints that are given
    /// by their position error alone (see [`Holonomic`]).
    pub fn holonomic(&self) -> Vec<Holonomic<'_>> {
        (0..self.holonomic_len()).map(|k| self.holonomic_at(k)).collect()
    }
    pub fn holonomic_len(&self) -> usize {
        self.welds.len() + self.coordinate_couplers.len() + self.points_on_lines.len()
    }
    /// Entry `k` of [`Model::holonomic`].
    pub fn holonomic_at(&self, k: usize) -> Holonomic<'_> {
        let (nw, nc) = (self.welds.len(), self.coordinate_couplers.len());
        if k < nw {
            Holonomic::Weld(&self.welds[k])
        } else if k < nw + nc {
            Holonomic::Coupler(&self.coordinate_couplers[k - nw])
        } else {
            Holonomic::PointOnLine(&self.points_on_lines[k - nw - nc])
        }
    }

    /// Check every part against the tree; the message names the part.
    pub fn validate(&self) -> Result<(), String> {
        for m in &self.muscles {
            m.path.validate(&self.multibody, &m.name)?;
            m.activation.validate(&m.name)?;
            match &m.model {
                MuscleModel::DeGrooteFregly2016(d) => d.validate()?,
                MuscleModel::Millard2012(d) => d.validate()?,
                MuscleModel::Thelen2003(d) => d.validate()?,
                MuscleModel::Schutte1993(d) => d.validate()?,
            }
        }
        for c in &self.constraints {
            if c.body_a >= self.multibody.bodies.len() || c.body_b >= self.multibody.bodies.len() {
                return Err(format!("constraint '{}' refers to a body that does not exist", c.name));
            }
        }
        if let Some(c) = &self.crank {
            if c.coordinate >= self.multibody.nq() {
                return Err(format!("crank coordinate index {} does not exist", c.coordinate));
            }
        }
        for f in &self.forces {
            f.validate(&self.multibody)?;
        }
        for c in &self.coordinate_couplers {
            c.validate(&self.multibody)?;
        }
        for w in &self.welds {
            w.validate(&self.multibody)?;
        }
        for c in &self.points_on_lines {
            c.validate(&self.multibody)?;
        }
        // Whether each names a control is the problem's to check (a task may turn a model's
        // actuators into its own controls).
        for (i, c) in self.prescribed_controls.iter().enumerate() {
            if let Some(other) = self.prescribed_controls[..i].iter().find(|o| o.actuator == c.actuator) {
                return Err(format!(
                    "controllers '{}' and '{}' both set the control of '{}' (OpenSim would add them; give each actuator one controller)",
                    other.controller, c.controller, c.actuator
                ));
            }
        }
        for (i, p) in self.metabolics.iter().enumerate() {
            p.validate(&self.muscles)?;
            if self.metabolics[..i].iter().any(|q| q.name == p.name) {
                return Err(format!("two metabolics models are named '{}'", p.name));
            }
        }
        Ok(())
    }
}
