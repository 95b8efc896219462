//! Self-contained HTML reports: inline SVG line plots (no scripts, no external files) and tables.

use cadence_ocp::{Scheme, Trajectory};
use cadence_studies::cycling::outputs::CyclingOutputs;
use cadence_studies::cycling::CyclingProblem;
use cadence_studies::study::summary::Summary;
use cadence_studies::study::LoadedStudy;

/// One line of a plot.
pub struct Series {
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub color: &'static str,
    pub dashed: bool,
}

/// A shaded band (mean +- SD).
pub struct Band {
    pub name: String,
    pub x: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

pub const COLORS: [&str; 8] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"];

pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Round tick step for a range.
fn tick_step(span: f64) -> f64 {
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let r = raw / mag;
    mag * if r < 1.5 {
        1.0
    } else if r < 3.5 {
        2.0
    } else if r < 7.5 {
        5.0
    } else {
        10.0
    }
}

/// An SVG line plot, `w` x `h` pixels.
pub fn line_plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series], band: Option<&Band>, w: f64, h: f64) -> String {
    let finite = |v: &f64| v.is_finite();
    let mut xs: Vec<f64> = series.iter().flat_map(|s| s.x.iter().copied()).filter(finite).collect();
    let mut ys: Vec<f64> = series.iter().flat_map(|s| s.y.iter().copied()).filter(finite).collect();
    if let Some(b) = band {
        xs.extend(b.x.iter().copied().filter(finite));
        ys.extend(b.lower.iter().chain(&b.upper).copied().filter(finite));
    }
    let (mut x0, mut x1) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let (mut y0, mut y1) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if !(x0.is_finite() && x1.is_finite()) {
        (x0, x1) = (0.0, 1.0);
    }
    if !(y0.is_finite() && y1.is_finite()) {
        (y0, y1) = (0.0, 1.0);
    }
    if x1 - x0 < 1e-12 {
        x1 = x0 + 1.0;
    }
    if y1 - y0 < 1e-12 {
        y0 -= 0.5;
        y1 += 0.5;
    }
    let pad = 0.05 * (y1 - y0);
    y0 -= pad;
    y1 += pad;
    let (ml, mr, mt, mb) = (58.0, 12.0, 26.0, 40.0);
    let px = |x: f64| ml + (x - x0) / (x1 - x0) * (w - ml - mr);
    let py = |y: f64| mt + (y1 - y) / (y1 - y0) * (h - mt - mb);
    let mut s = format!(r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="11">"#);
    s.push_str(&format!(r#"<text x="{}" y="16" text-anchor="middle" font-size="13">{}</text>"#, w / 2.0, esc(title)));
    // Grid and ticks.
    let step = tick_step(y1 - y0);
    let mut t = (y0 / step).ceil() * step;
    while t <= y1 {
        s.push_str(&format!(r##"<line x1="{ml}" x2="{}" y1="{:.1}" y2="{:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##, w - mr, py(t), py(t), ml - 4.0, py(t) + 4.0, fmt_tick(t, step)));
        t += step;
    }
    let step = tick_step(x1 - x0);
    let mut t = (x0 / step).ceil() * step;
    while t <= x1 + 1e-9 {
        s.push_str(&format!(r##"<line y1="{mt}" y2="{}" x1="{:.1}" x2="{:.1}" stroke="#eee"/><text x="{:.1}" y="{}" text-anchor="middle">{}</text>"##, h - mb, px(t), px(t), px(t), h - mb + 14.0, fmt_tick(t, step)));
        t += step;
    }
    s.push_str(&format!(r##"<rect x="{ml}" y="{mt}" width="{}" height="{}" fill="none" stroke="#888"/>"##, w - ml - mr, h - mt - mb));
    s.push_str(&format!(r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#, (ml + w - mr) / 2.0, h - 8.0, esc(xlabel)));
    s.push_str(&format!(r#"<text x="12" y="{}" text-anchor="middle" transform="rotate(-90 12 {})">{}</text>"#, (mt + h - mb) / 2.0, (mt + h - mb) / 2.0, esc(ylabel)));
    if let Some(b) = band {
        let mut pts: Vec<String> = b.x.iter().zip(&b.upper).map(|(&x, &y)| format!("{:.1},{:.1}", px(x), py(y))).collect();
        pts.extend(b.x.iter().zip(&b.lower).rev().map(|(&x, &y)| format!("{:.1},{:.1}", px(x), py(y))));
        s.push_str(&format!(r##"<polygon points="{}" fill="#999" fill-opacity="0.25" stroke="none"><title>{}</title></polygon>"##, pts.join(" "), esc(&b.name)));
    }
    for sr in series {
        let pts: Vec<String> = sr.x.iter().zip(&sr.y).filter(|(x, y)| x.is_finite() && y.is_finite()).map(|(&x, &y)| format!("{:.1},{:.1}", px(x), py(y))).collect();
        let dash = if sr.dashed { r#" stroke-dasharray="5,3""# } else { "" };
        s.push_str(&format!(r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.6"{dash}><title>{}</title></polyline>"#, pts.join(" "), sr.color, esc(&sr.name)));
    }
    // Legend.
    let mut ly = mt + 12.0;
    let mut legend: Vec<(String, &str, bool)> = series.iter().map(|s| (s.name.clone(), s.color, s.dashed)).collect();
    if let Some(b) = band {
        legend.push((b.name.clone(), "#bbb", false));
    }
    s.push_str(&format!(r##"<rect x="{}" y="{}" width="150" height="{}" fill="#fff" fill-opacity="0.8"/>"##, w - mr - 154.0, mt + 3.0, 14.0 * legend.len() as f64 + 4.0));
    for (name, color, dashed) in legend {
        let dash = if dashed { r#" stroke-dasharray="5,3""# } else { "" };
        s.push_str(&format!(r#"<line x1="{}" x2="{}" y1="{ly}" y2="{ly}" stroke="{color}" stroke-width="3"{dash}/><text x="{}" y="{}">{}</text>"#, w - mr - 150.0, w - mr - 132.0, w - mr - 128.0, ly + 4.0, esc(&name)));
        ly += 14.0;
    }
    s.push_str("</svg>");
    s
}

fn fmt_tick(v: f64, step: f64) -> String {
    if step >= 1.0 {
        format!("{:.0}", v)
    } else {
        let d = (-step.log10()).ceil() as usize;
        format!("{:.*}", d, v)
    }
}

/// An HTML table; cells are escaped.
pub fn table(header: &[String], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table><tr>");
    for h in header {
        s.push_str(&format!("<th>{}</th>", esc(h)));
    }
    s.push_str("</tr>");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            s.push_str(&format!("<td>{}</td>", esc(c)));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table>");
    s
}

/// A whole page around `body` (already HTML).
pub fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{}</title><style>\
body{{font-family:sans-serif;margin:1.5em;max-width:1400px}} table{{border-collapse:collapse;margin:1em 0}} \
td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}} th{{background:#f4f4f4}} \
.plots{{display:flex;flex-wrap:wrap;gap:8px}}</style></head><body><h1>{}</h1>\n{}\n</body></html>\n",
        esc(title),
        esc(title),
        body
    )
}

// ---------------------------------------------------------------------------------------------
// The report of a run: its summary and plots of its outputs over the crank cycle.

/// One run's curves for the plots: its outputs table and its trajectory.
pub struct Curves<'a> {
    pub name: String,
    pub labels: &'a [String],
    pub rows: &'a [Vec<f64>],
    pub trajectory: &'a Trajectory,
}

impl<'a> Curves<'a> {
    pub fn of(name: &str, outputs: &'a CyclingOutputs, trajectory: &'a Trajectory) -> Self {
        Curves { name: name.to_string(), labels: &outputs.labels, rows: &outputs.rows, trajectory }
    }
}

/// A study's `[report]` overlay (`traj`, read with `problem`'s names) evaluated with the same
/// output blocks: its label, outputs and trajectory.
pub fn overlay(study: &LoadedStudy, problem: &CyclingProblem, traj: Option<&Trajectory>) -> Option<(String, CyclingOutputs, Trajectory)> {
    let traj = traj?.clone();
    // A file's rows are all mesh points; its averages are trapezoidal.
    let outs = problem.outputs(&traj, Scheme::Trapezoidal, |_| true);
    Some((study.study.report.overlay_label.clone().unwrap_or_else(|| "reference".into()), outs, traj))
}

pub fn summary_html(s: &Summary) -> String {
    let mut rows = vec![
        vec!["status".into(), format!("{} ({})", s.status, s.status_message)],
        vec!["iterations".into(), s.iterations.to_string()],
        vec!["objective".into(), format!("{:.6}", s.objective)],
    ];
    for (g, v) in &s.term_groups {
        rows.push(vec![format!("  {g} term"), format!("{v:.6}")]);
    }
    if !s.tracking.is_empty() {
        rows.push(vec!["all tracked outputs within 1 SD at every node".into(), s.all_within_one_sd.to_string()]);
    }
    rows.extend([
        vec!["average crank power".into(), format!("{:.2} W", s.average_power_w)],
        vec!["average cadence".into(), format!("{:.2} rpm", s.average_cadence_rpm)],
    ]);
    if let Some(m) = &s.metabolics {
        rows.push(vec!["metabolic rate".into(), format!("{:.1} W ({:.2} W/kg, basal {:.1} W; {})", m.average_total_w, m.average_total_w_per_kg, m.basal_w, m.model)]);
        if let Some(e) = m.gross_efficiency {
            rows.push(vec!["gross efficiency".into(), format!("{:.1} %", 100.0 * e)]);
        }
    }
    rows.extend([
        vec!["max constraint violation".into(), format!("{:.2e} ({})", s.max_violation, s.worst_constraint)],
        vec!["solve time".into(), format!("{:.2} s ({} cores)", s.solve_time_s, s.cores)],
        vec!["mesh".into(), format!("{} nodes, {}", s.nodes, s.scheme)],
    ]);
    table(&["".into(), "value".into()], &rows)
}

/// Tracked outputs against their references (+- 1 SD), crank power, and every excitation, over
/// the cycle (crank angle through the fixed cycle time), for each run and the overlay.
pub fn plots_html(problem: &CyclingProblem, runs: &[Curves], overlay: Option<&Curves>) -> String {
    let duration = problem.task.duration();
    let degrees = 360.0 * problem.task.revolutions;
    let angle = |t: &[f64]| t.iter().map(|v| degrees * v / duration).collect::<Vec<f64>>();
    let column = |c: &Curves, label: &str| c.labels.iter().position(|l| l == label);
    let curves = |title: &str, unit: &str, label: &str, with_band: bool, w: f64, h: f64| -> String {
        let Some(first) = runs.first() else { return String::new() };
        let Some(col) = column(first, label) else { return String::new() };
        let x = angle(&first.rows.iter().map(|r| r[0]).collect::<Vec<_>>());
        let band = with_band.then(|| Band {
            name: "reference mean +- 1 SD".into(),
            x: x.clone(),
            lower: first.rows.iter().map(|r| r[col + 1] - r[col + 2]).collect(),
            upper: first.rows.iter().map(|r| r[col + 1] + r[col + 2]).collect(),
        });
        let mut series = vec![];
        for (k, r) in runs.iter().chain(overlay).enumerate() {
            let Some(c) = column(r, label) else { continue };
            // The overlay (last) is dashed black.
            let (color, dashed) = if k < runs.len() { (COLORS[k % COLORS.len()], false) } else { ("#000", true) };
            series.push(Series { name: r.name.clone(), x: angle(&r.rows.iter().map(|r| r[0]).collect::<Vec<_>>()), y: r.rows.iter().map(|r| r[c]).collect(), color, dashed });
        }
        line_plot(title, "crank angle (deg)", unit, &series, band.as_ref(), w, h)
    };
    let mut s = String::new();
    if !problem.tracked.is_empty() {
        s.push_str("<h2>Tracked outputs</h2><div class=\"plots\">");
        for t in &problem.tracked {
            let o = &t.goal.output;
            let unit = if o.starts_with("spring_force") || o.starts_with("pedal_force") {
                "N"
            } else if o.ends_with("_deg") || o.starts_with("segment_angle_deg") {
                "deg"
            } else {
                ""
            };
            s.push_str(&curves(o, unit, o, true, 460.0, 280.0));
        }
        s.push_str("</div>");
    }
    s.push_str("<h2>Crank</h2><div class=\"plots\">");
    s.push_str(&curves("crank power", "W", "crank_power_w", false, 460.0, 280.0));
    s.push_str(&curves("cadence", "rpm", "cadence_rpm", false, 460.0, 280.0));
    s.push_str("</div><h2>Excitations</h2><div class=\"plots\">");
    for (m, muscle) in problem.model.muscles.iter().enumerate() {
        let e = problem.vars.e[m];
        let mut series = vec![];
        for (k, r) in runs.iter().chain(overlay).enumerate() {
            let traj = r.trajectory;
            let (color, dashed) = if k < runs.len() { (COLORS[k % COLORS.len()], false) } else { ("#000", true) };
            series.push(Series { name: r.name.clone(), x: angle(&traj.time), y: traj.controls.iter().map(|u| u.get(e).copied().unwrap_or(f64::NAN)).collect(), color, dashed });
        }
        s.push_str(&line_plot(&muscle.name, "crank angle (deg)", "excitation", &series, None, 340.0, 220.0));
    }
    s.push_str("</div>");
    s
}


#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plot_is_svg_with_every_series_and_band() {
        let s = Series { name: "model".into(), x: vec![0.0, 1.0, 2.0], y: vec![1.0, 3.0, 2.0], color: COLORS[0], dashed: false };
        let b = Band { name: "mean +- SD".into(), x: vec![0.0, 2.0], lower: vec![0.0, 1.0], upper: vec![2.0, 3.0] };
        let svg = line_plot("t <1>", "x", "y", &[s], Some(&b), 300.0, 200.0);
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert_eq!(svg.matches("<polyline").count(), 1);
        assert_eq!(svg.matches("<polygon").count(), 1);
        assert!(svg.contains("t &lt;1&gt;"));
        let html = page("r", &table(&["a".into()], &[vec!["1".into()]]));
        assert!(html.contains("<td>1</td>"));
    }
}
