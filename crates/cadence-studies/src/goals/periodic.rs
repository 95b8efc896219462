//! Periodicity: chosen states and controls take the same value at the last node as at the first,
//! plus an offset (the crank one revolution further).

use cadence_ocp::{Endpoint, EndpointConstraint, Problem, VarRef};

/// One row `x(last) - x(first) = offset` per entry, named `periodic <variable>`.
pub fn add_periodic(problem: &mut Problem, vars: &[(VarRef, f64)]) {
    for &(var, offset) in vars {
        let name = match var {
            VarRef::State(i) => problem.states[i].name.clone(),
            VarRef::Control(i) => problem.controls[i].name.clone(),
            other => panic!("periodicity applies to states and controls, not {other:?}"),
        };
        problem.endpoints.push(EndpointConstraint {
            name: format!("periodic {name}"),
            terms: vec![(Endpoint::Last, var, 1.0), (Endpoint::First, var, -1.0)],
            lower: offset,
            upper: offset,
        });
    }
}
