//! `report.html` of a gait study: the summary (speed, stride, symmetry, steps), each foot's
//! ground reaction force and the joint angles over the full stride (a half stride mirrored),
//! and the muscles' activations over the solved motion.

use crate::report::{esc, line_plot, page, table, Series, COLORS};
use cadence_studies::study::run::GaitRunResult;
use cadence_studies::study::summary::GaitSummary;

pub fn html(title: &str, s: &GaitSummary, r: &GaitRunResult) -> String {
    let g = &s.gait;
    let mut rows = vec![
        vec!["status".into(), format!("{} ({})", s.run.status, s.run.status_message)],
        vec!["iterations".into(), s.run.iterations.to_string()],
        vec!["objective".into(), format!("{:.6}", s.run.objective)],
        vec!["duration".into(), format!("{:.4} s ({:.4} to {:.4} s)", g.duration_s, s.initial_time, s.final_time)],
        vec!["average speed (centre of mass)".into(), format!("{:.4} m/s", g.average_speed_m_s)],
        vec!["stride length / time".into(), format!("{:.4} m / {:.4} s", g.stride_length_m, g.stride_time_s)],
        vec!["largest symmetry error".into(), format!("{:.2e} ({})", g.max_symmetry_error, esc(&g.worst_symmetry_row))],
        vec!["max constraint violation".into(), format!("{:.2e} ({})", s.run.max_violation, esc(&s.run.worst_constraint))],
        vec!["solve time".into(), format!("{:.2} s ({} cores)", s.run.solve_time_s, s.run.cores)],
        vec!["mesh".into(), format!("{} nodes, {}", s.run.nodes, s.run.scheme)],
    ];
    if let Some(st) = &g.steps {
        rows.push(vec!["step time r / l".into(), format!("{:.4} / {:.4} s (asymmetry {:.4})", st.step_time_s[0], st.step_time_s[1], st.step_time_asymmetry)]);
        rows.push(vec!["step length r / l".into(), format!("{:.4} / {:.4} m (asymmetry {:.4})", st.step_length_m[0], st.step_length_m[1], st.step_length_asymmetry)]);
    }
    if let (Some(m), Some(cot)) = (&g.metabolics, g.cost_of_transport_j_per_kg_m) {
        rows.push(vec!["metabolic rate".into(), format!("{:.1} W ({:.3} W/kg, {}, basal {:.1} W)", m.average_total_w, m.average_total_w_per_kg, esc(&m.probe), m.basal_w)]);
        rows.push(vec!["cost of transport".into(), format!("{cot:.3} J/(kg m)")]);
    }
    for f in &g.feet {
        rows.push(vec![format!("peak vertical force {}", esc(&f.foot)), format!("{:.1} N ({:.2} BW), contact {:.0} % of the points", f.peak_vertical_force_n, f.peak_vertical_force_bw, 100.0 * f.contact_fraction)]);
    }
    for (name, v) in &s.run.term_groups {
        rows.push(vec![format!("  {name} term"), format!("{v:.6}")]);
    }
    let mut body = table(&["".into(), "value".into()], &rows);
    let p = &r.problem;
    let full = &r.outputs.full_stride;
    let time: Vec<f64> = full.time.iter().map(|t| t + s.initial_time).collect();
    body.push_str("<h2>Ground reaction forces (full stride)</h2><div class=\"plots\">");
    for (axis, k) in [("fore-aft (x)", 0), ("vertical (y)", 1)] {
        let mut series: Vec<Series> = p
            .feet
            .iter()
            .enumerate()
            .map(|(i, f)| Series { name: f.name.clone(), x: time.clone(), y: r.outputs.full_stride_grf.iter().map(|v| v[3 * i + k]).collect(), color: COLORS[i % COLORS.len()], dashed: false })
            .collect();
        if let Some(o) = &r.overlay {
            for (i, g) in o.grf.iter().enumerate() {
                if let Some(g) = g {
                    series.push(Series { name: format!("{} {}", o.label, p.feet[i].name), x: o.grf_time.clone(), y: g[k].clone(), color: COLORS[i % COLORS.len()], dashed: true });
                }
            }
        }
        body.push_str(&line_plot(&format!("GRF {axis}"), "time (s)", "N", &series, None, 420.0, 260.0));
    }
    body.push_str("</div><h2>Joint angles (full stride)</h2><div class=\"plots\">");
    let mb = &p.model.multibody;
    for (c, coord) in mb.coordinates.iter().enumerate() {
        if c == p.forward {
            continue;
        }
        let rotational = p.rotational(c);
        let scale = if rotational { 180.0 / std::f64::consts::PI } else { 1.0 };
        let i = p.vars.q[c];
        let mut series = vec![Series { name: "cadence".into(), x: time.clone(), y: full.states.iter().map(|x| x[i] * scale).collect(), color: COLORS[0], dashed: false }];
        if let Some(Some(col)) = r.overlay.as_ref().map(|o| &o.coordinates[c]) {
            let o = r.overlay.as_ref().unwrap();
            series.push(Series { name: o.label.clone(), x: o.states_time.clone(), y: col.iter().map(|v| v * scale).collect(), color: COLORS[1], dashed: true });
        }
        body.push_str(&line_plot(&coord.name, "time (s)", if rotational { "deg" } else { "m" }, &series, None, 340.0, 220.0));
    }
    body.push_str("</div><h2>Muscle activations</h2><div class=\"plots\">");
    let traj = &r.solution.trajectory;
    let t: Vec<f64> = traj.time.iter().map(|v| v + s.initial_time).collect();
    for (m, muscle) in p.model.muscles.iter().enumerate() {
        let (a, e) = (p.vars.a[m], p.vars.e[m]);
        let series = [
            Series { name: "excitation".into(), x: t.clone(), y: traj.controls.iter().map(|u| u[e]).collect(), color: COLORS[0], dashed: false },
            Series { name: "activation".into(), x: t.clone(), y: traj.states.iter().map(|x| x[a]).collect(), color: COLORS[1], dashed: true },
        ];
        body.push_str(&line_plot(&muscle.name, "time (s)", "", &series, None, 340.0, 220.0));
    }
    body.push_str("</div>");
    page(title, &body)
}
