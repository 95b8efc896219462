//! `report.html` of an inverse study: the summary, every actuator's load (reserves large
//! against the muscles' moments mean the muscles cannot make the motion), and each muscle's
//! excitation and activation over time.

use crate::report::{esc, line_plot, page, table, Series, COLORS};
use cadence_studies::study::run::InverseRunResult;
use cadence_studies::study::summary::InverseSummary;

pub fn html(title: &str, s: &InverseSummary, r: &InverseRunResult) -> String {
    let mut rows = vec![
        vec!["status".into(), format!("{} ({})", s.run.status, s.run.status_message)],
        vec!["iterations".into(), s.run.iterations.to_string()],
        vec!["objective".into(), format!("{:.6}", s.run.objective)],
        vec!["time".into(), format!("{:.4} to {:.4} s", s.initial_time, s.final_time)],
        vec!["max equilibrium error".into(), format!("{:.2e}", s.max_equilibrium_error)],
        vec!["max constraint violation".into(), format!("{:.2e} ({})", s.run.max_violation, s.run.worst_constraint)],
        vec!["solve time".into(), format!("{:.2} s ({} cores)", s.run.solve_time_s, s.run.cores)],
        vec!["mesh".into(), format!("{} nodes, {}", s.run.nodes, s.run.scheme)],
    ];
    for (g, v) in &s.run.term_groups {
        rows.push(vec![format!("  {g} term"), format!("{v:.6}")]);
    }
    let mut body = table(&["".into(), "value".into()], &rows);
    body.push_str("<h2>Actuators</h2>");
    let act_rows: Vec<Vec<String>> = s
        .actuators
        .iter()
        .map(|a| vec![esc(&a.name), esc(&a.coordinate), if a.reserve { "reserve" } else { "model" }.into(), format!("{:.3}", a.peak), format!("{:.3}", a.rms)])
        .collect();
    body.push_str(&table(&["actuator".into(), "coordinate".into(), "".into(), "peak |load|".into(), "RMS load".into()], &act_rows));
    body.push_str("<h2>Muscles</h2><div class=\"plots\">");
    let traj = &r.solution.trajectory;
    let time: Vec<f64> = traj.time.iter().map(|t| t + r.problem.initial_time).collect();
    for (m, muscle) in r.problem.model.muscles.iter().enumerate() {
        let (e, a) = r.problem.muscle_vars[m];
        let series = [
            Series { name: "excitation".into(), x: time.clone(), y: traj.controls.iter().map(|u| u[e]).collect(), color: COLORS[0], dashed: false },
            Series { name: "activation".into(), x: time.clone(), y: traj.states.iter().map(|x| x[a]).collect(), color: COLORS[1], dashed: true },
        ];
        body.push_str(&line_plot(&muscle.name, "time (s)", "", &series, None, 340.0, 220.0));
    }
    body.push_str("</div>");
    page(title, &body)
}
