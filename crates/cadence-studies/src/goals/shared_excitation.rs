//! `task.excitation_groups`: muscles driven by one excitation, as Neptune & Hull 1999 grouped
//! their 14 actuators under 9 excitations. Each group's first muscle leads; every other
//! muscle's excitation is tied to the leader's at every collocation point by a linear row
//! `e_follower - e_leader = 0` (the follower keeps its own activation dynamics, so muscles with
//! other time constants still differ in activation).

use crate::formulation::VariableLayout;
use cadence_model::model::Model;
use cadence_ocp::blocks::Identity;
use cadence_ocp::{PathConstraint, PathPart, Points, Problem, Term, VarRef};
use std::sync::Arc;

/// Resolve the groups' muscle names: per group, the muscle indices (leader first). Errors name
/// the group and the muscle.
pub fn resolve_groups(model: &Model, groups: &[Vec<String>]) -> Result<Vec<Vec<usize>>, String> {
    let mut seen: Vec<Option<usize>> = vec![None; model.muscles.len()];
    let mut out = vec![];
    for (g, names) in groups.iter().enumerate() {
        if names.len() < 2 {
            return Err(format!("task.excitation_groups[{g}] = {names:?}: a group needs at least two muscles"));
        }
        let mut members = vec![];
        for name in names {
            let m = model.muscles.iter().position(|m| &m.name == name).ok_or_else(|| {
                let all: Vec<&str> = model.muscles.iter().map(|m| m.name.as_str()).collect();
                format!("task.excitation_groups[{g}]: the model has no muscle '{name}' (it has {})", all.join(", "))
            })?;
            if let Some(other) = seen[m] {
                return Err(format!("task.excitation_groups[{g}]: muscle '{name}' is already in group {other}; a muscle has one excitation"));
            }
            seen[m] = Some(g);
            members.push(m);
        }
        out.push(members);
    }
    Ok(out)
}

/// One path constraint per follower, named `shared excitation <follower> = <leader>`. Returns
/// the followers' excitation controls: their periodicity follows from the leader's and must not
/// be added again (the rows would be dependent).
pub fn add_shared_excitations(problem: &mut Problem, model: &Model, vars: &VariableLayout, groups: &[Vec<usize>]) -> Vec<usize> {
    let mut followers = vec![];
    for members in groups {
        let leader = members[0];
        for &m in &members[1..] {
            let name = format!("shared excitation {} = {}", model.muscles[m].name, model.muscles[leader].name);
            let part = |muscle: usize, coef: f64| PathPart {
                term: Term::new(name.clone(), Arc::new(Identity(1)), vec![VarRef::Control(vars.e[muscle])]),
                rows: vec![0],
                coef,
            };
            problem.path.push(PathConstraint {
                name: name.clone(),
                parts: vec![part(m, 1.0), part(leader, -1.0)],
                lower: vec![0.0],
                upper: vec![0.0],
                points: Points::All,
                scale: 1.0,
            });
            followers.push(vars.e[m]);
        }
    }
    followers
}

#[cfg(test)]
mod tests {
    use crate::bike_rider::BikeRiderParams;
    use crate::cycling::{build_rider, CyclingTask};

    fn build_with(groups: &[&[&str]]) -> Result<crate::cycling::CyclingProblem, String> {
        let task = CyclingTask { excitation_groups: groups.iter().map(|g| g.iter().map(|s| s.to_string()).collect()).collect(), ..Default::default() };
        build_rider(&BikeRiderParams { adductor_magnus: true, ..Default::default() }, &task)
    }

    /// A group of three adds two rows; its followers lose their periodicity rows (the leader's
    /// and the equalities imply them).
    #[test]
    fn followers_are_tied_to_their_leader() {
        let plain = build_with(&[]).unwrap();
        let grouped = build_with(&[&["glut_max_r", "adductor_magnus_r", "hamstrings_r"]]).unwrap();
        let shared: Vec<&str> = grouped.problem.path.iter().filter(|p| p.name.starts_with("shared excitation")).map(|p| p.name.as_str()).collect();
        assert_eq!(shared, ["shared excitation adductor_magnus_r = glut_max_r", "shared excitation hamstrings_r = glut_max_r"]);
        assert_eq!(plain.problem.endpoints.len(), grouped.problem.endpoints.len() + 2);
        assert!(!grouped.problem.endpoints.iter().any(|e| e.name == "periodic adductor_magnus_r_excitation"));
    }

    #[test]
    fn bad_groups_are_refused_with_the_group_and_muscle_named() {
        let err = |g: &[&[&str]]| build_with(g).err().unwrap();
        assert!(err(&[&["glut_max_r"]]).contains("task.excitation_groups[0]") && err(&[&["glut_max_r"]]).contains("at least two muscles"));
        let e = err(&[&["glut_max_r", "adductor_magnus_r"], &["adductor_magnus_r", "vasti_r"]]);
        assert!(e.contains("task.excitation_groups[1]") && e.contains("'adductor_magnus_r' is already in group 0"), "{e}");
        let e = err(&[&["glut_max_r", "admag_r"]]);
        assert!(e.contains("no muscle 'admag_r'") && e.contains("adductor_magnus_r"), "{e}");
    }
}
