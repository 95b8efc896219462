//! Conversion of whole muscles to DeGrooteFregly2016, as OpenSim 4.6 / Moco's
//! `DeGrooteFregly2016Muscle::replaceMuscles` does (opensim-core
//! `OpenSim/Actuators/DeGrooteFregly2016Muscle.cpp`): the path is kept, the force model is mapped by
//! [`crate::muscle::millard::Millard2012Equilibrium::to_degroote`] /
//! [`crate::muscle::thelen::Thelen2003::to_degroote`], and the new muscle uses the De Groote 2016
//! activation dynamics with the old muscle's activation and deactivation time constants.

use crate::activation::{ActivationDynamics, DEFAULT_TANH_SMOOTHING};
use crate::model::{Muscle, MuscleModel};

/// The muscle with its force model replaced by a DeGrooteFregly2016 muscle. DeGrooteFregly2016
/// muscles are returned unchanged.
pub fn replace_with_degroote(muscle: &Muscle) -> Muscle {
    let (model, activation) = match &muscle.model {
        MuscleModel::DeGrooteFregly2016(_) => return muscle.clone(),
        MuscleModel::Millard2012(m) => (m.to_degroote(), m.degroote_activation_dynamics()),
        MuscleModel::Thelen2003(m) => (m.to_degroote(), m.degroote_activation_dynamics()),
        // Moco keeps only Millard's and Thelen's time constants; others get De Groote's defaults.
        MuscleModel::Schutte1993(m) => (m.to_degroote(), ActivationDynamics::default()),
    };
    Muscle {
        name: muscle.name.clone(),
        path: muscle.path.clone(),
        model: MuscleModel::DeGrooteFregly2016(model),
        activation,
    }
}

/// De Groote 2016 activation dynamics with the given time constants and OpenSim's tanh
/// smoothing.
pub fn degroote_activation(tau_act: f64, tau_deact: f64) -> ActivationDynamics {
    ActivationDynamics::DeGroote2016 { tau_act, tau_deact, smoothing: DEFAULT_TANH_SMOOTHING }
}
