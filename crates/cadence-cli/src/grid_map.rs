//! Figures of a sweep drawn from results.csv's header and rows alone (so `cadence sweep` and
//! `cadence sweep --merge` draw the same):
//!
//! - [`maps_html`]: heat maps of a full grid over two keys (for example the saddle's fore-aft
//!   and height offsets): one map per quantity, a cell per case, the best case outlined, cases
//!   that did not converge or could not be set up crossed out with their status as tooltip;
//! - [`trends_html`]: for cases along one numeric key (for example cadence), the summed muscle
//!   measures and the metabolic rate normalised to the middle case, as Neptune & Hull 1999's
//!   Fig. 1 normalises to 90 rpm.

use crate::report::{esc, line_plot, Series, COLORS};

/// A quantity to map: its results.csv column, its title, its unit and a factor for display.
struct Quantity {
    column: &'static str,
    title: &'static str,
    unit: &'static str,
    factor: f64,
}

const QUANTITIES: [Quantity; 4] = [
    Quantity { column: "metabolic_rate_w", title: "Metabolic rate", unit: "W", factor: 1.0 },
    Quantity { column: "gross_efficiency", title: "Gross efficiency", unit: "%", factor: 100.0 },
    Quantity { column: "peak_knee_flexion_deg", title: "Peak knee flexion", unit: "deg", factor: 1.0 },
    Quantity { column: "objective", title: "Objective", unit: "", factor: 1.0 },
];

/// The swept keys' columns of `header` (between `nodes` and `warm_start_from`).
fn swept_columns(header: &[String]) -> Option<std::ops::Range<usize>> {
    let first = header.iter().position(|h| h == "nodes")? + 1;
    let last = header.iter().position(|h| h == "warm_start_from")?;
    Some(first..last)
}

fn numeric(rows: &[Vec<String>], c: usize) -> bool {
    rows.iter().all(|r| r.get(c).is_some_and(|v| v.parse::<f64>().is_ok()))
}

/// The two swept keys when there are exactly two, both numeric, and the cases are every
/// combination of their values (a full grid).
fn grid_axes(header: &[String], rows: &[Vec<String>]) -> Option<(usize, usize)> {
    let cols = swept_columns(header)?;
    if cols.len() != 2 || !numeric(rows, cols.start) || !numeric(rows, cols.start + 1) {
        return None;
    }
    let (a, b) = (cols.start, cols.start + 1);
    (levels(rows, a).len() * levels(rows, b).len() == rows.len()).then_some((a, b))
}

/// Sorted distinct values (grid steps that differ in their last bits count as one).
fn levels<'a>(rows: impl IntoIterator<Item = &'a Vec<String>>, col: usize) -> Vec<f64> {
    let mut v: Vec<f64> = rows.into_iter().filter_map(|r| r[col].parse().ok()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    v
}

/// Colour of `t` in [0, 1] on a blue-to-yellow scale (viridis' end points and middle).
fn colour(t: f64) -> String {
    const STOPS: [[f64; 3]; 3] = [[68.0, 1.0, 84.0], [33.0, 145.0, 140.0], [253.0, 231.0, 37.0]];
    let t = t.clamp(0.0, 1.0) * 2.0;
    let (i, f) = if t >= 2.0 { (1, 1.0) } else { (t.floor() as usize, t.fract()) };
    let c: Vec<u8> = (0..3).map(|k| (STOPS[i][k] + f * (STOPS[i + 1][k] - STOPS[i][k])).round() as u8).collect();
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The heat maps' HTML (empty when the sweep is not a two-key numeric grid). The best case is
/// the converged one of least metabolic rate (of least objective when no case reports one);
/// it is outlined on every map and named below them.
pub fn maps_html(header: &[String], rows: &[Vec<String>]) -> String {
    // The first key (the grid's slowest) runs up the map, the second across, as rows and
    // columns of results.csv's order.
    let Some((cy, cx)) = grid_axes(header, rows) else { return String::new() };
    let col = |name: &str| header.iter().position(|h| h == name);
    let Some(status) = col("status") else { return String::new() };
    let ok = |r: &Vec<String>| r[status] == "Optimal" || r[status] == "Acceptable";
    let (xs, ys) = (levels(rows, cx), levels(rows, cy));
    let at = |r: &Vec<String>, c: usize, lv: &[f64]| r[c].parse::<f64>().ok().and_then(|v| lv.iter().position(|l| (l - v).abs() < 1e-9));
    let value = |r: &Vec<String>, c: usize| r.get(c).and_then(|v| v.parse::<f64>().ok());
    let rank = col("metabolic_rate_w").or(col("objective"));
    let best = rank.and_then(|k| rows.iter().filter(|r| ok(r)).filter_map(|r| value(r, k).map(|v| (v, r))).min_by(|a, b| a.0.total_cmp(&b.0)).map(|(_, r)| r));
    let (cell, ml, mt) = (54.0, 70.0, 30.0);
    let (w, h) = (ml + cell * xs.len() as f64 + 70.0, mt + cell * ys.len() as f64 + 46.0);
    let mut out = String::from("<h2>Maps over the grid</h2><div class=\"plots\">");
    for q in QUANTITIES.iter() {
        let Some(qc) = col(q.column) else { continue };
        let vals: Vec<f64> = rows.iter().filter(|r| ok(r)).filter_map(|r| value(r, qc)).map(|v| v * q.factor).collect();
        if vals.is_empty() {
            continue;
        }
        let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let span = if hi - lo > 0.0 { hi - lo } else { 1.0 };
        let unit = if q.unit.is_empty() { String::new() } else { format!(" ({})", q.unit) };
        let mut s = format!(r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="10">"#);
        s.push_str(&format!(r#"<text x="{}" y="16" text-anchor="middle" font-size="13">{}{}</text>"#, w / 2.0, esc(q.title), esc(&unit)));
        for r in rows {
            let (Some(i), Some(j)) = (at(r, cx, &xs), at(r, cy, &ys)) else { continue };
            // Height grows upward: the last level at the top.
            let (x, y) = (ml + cell * i as f64, mt + cell * (ys.len() - 1 - j) as f64);
            let tip = format!("{}: {}", r[0], r[status]);
            match value(r, qc).filter(|_| ok(r)) {
                Some(v) => {
                    let v = v * q.factor;
                    let c = colour((v - lo) / span);
                    let ink = if (v - lo) / span > 0.6 { "#000" } else { "#fff" };
                    s.push_str(&format!(r##"<rect x="{x}" y="{y}" width="{cell}" height="{cell}" fill="{c}"><title>{} = {v:.4}</title></rect><text x="{}" y="{}" text-anchor="middle" fill="{ink}">{}</text>"##, esc(&tip), x + cell / 2.0, y + cell / 2.0 + 4.0, fmt(v)));
                }
                None => {
                    s.push_str(&format!(r##"<rect x="{x}" y="{y}" width="{cell}" height="{cell}" fill="#eee" stroke="#fff"><title>{}</title></rect><text x="{}" y="{}" text-anchor="middle" fill="#900" font-size="14">&#215;</text>"##, esc(&tip), x + cell / 2.0, y + cell / 2.0 + 5.0));
                }
            }
            if best.is_some_and(|b| std::ptr::eq(b, r)) {
                s.push_str(&format!(r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#e00" stroke-width="3"/>"##, x + 1.5, y + 1.5, cell - 3.0, cell - 3.0));
            }
        }
        for (i, v) in xs.iter().enumerate() {
            s.push_str(&format!(r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#, ml + cell * (i as f64 + 0.5), mt + cell * ys.len() as f64 + 14.0, fmt(*v)));
        }
        for (j, v) in ys.iter().enumerate() {
            s.push_str(&format!(r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#, ml - 4.0, mt + cell * (ys.len() - 1 - j) as f64 + cell / 2.0 + 4.0, fmt(*v)));
        }
        s.push_str(&format!(r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#, ml + cell * xs.len() as f64 / 2.0, h - 8.0, esc(&header[cx])));
        let yc = mt + cell * ys.len() as f64 / 2.0;
        s.push_str(&format!(r#"<text x="12" y="{yc}" text-anchor="middle" transform="rotate(-90 12 {yc})">{}</text>"#, esc(&header[cy])));
        s.push_str("</svg>");
        out.push_str(&s);
    }
    out.push_str("</div>");
    match best {
        Some(b) => out.push_str(&format!("<p>Outlined: the best converged case, <b>{}</b> (least {}). Crossed out: not converged or not set up (hover for the status).</p>", esc(&b[0]), esc(&header[rank.unwrap_or(0)]))),
        None => out.push_str("<p>No case converged.</p>"),
    }
    out
}

/// The measures a trend plot shows, where results.csv has them.
const TREND_COLUMNS: [&str; 10] = [
    "metabolic_rate_w",
    "sum_mean_activation",
    "sum_peak_activation",
    "sum_integrated_activation_s",
    "sum_mean_force_n",
    "sum_peak_force_n",
    "sum_mean_stress_mpa",
    "sum_peak_stress_mpa",
    "sum_mean_endurance_mpa2",
    "sum_peak_endurance_mpa2",
];

/// Trend plots (empty unless the sweep is not a full two-key grid, its first swept key is
/// numeric with at least three values, and at least three cases converged): each measure of
/// [`TREND_COLUMNS`] over that key, divided by its value at the middle converged case (the
/// median of the key's values), so 1 marks the middle case. Cases that differ in another swept
/// key that is not a number (a criterion, a muscle set) are different series of cases: each
/// such setting gets its own plot. Other numeric keys (a gear ratio set with each cadence)
/// travel with the first.
pub fn trends_html(header: &[String], rows: &[Vec<String>]) -> String {
    if grid_axes(header, rows).is_some() {
        return String::new();
    }
    let Some(cols) = swept_columns(header) else { return String::new() };
    let Some(status) = header.iter().position(|h| h == "status") else { return String::new() };
    if cols.is_empty() || !numeric(rows, cols.start) {
        return String::new();
    }
    let key = cols.start;
    // The other swept keys whose values are not all numbers (an unset value is a level too).
    let settings: Vec<usize> = (key + 1..cols.end).filter(|&c| !rows.iter().all(|r| r[c].is_empty() || r[c].parse::<f64>().is_ok())).collect();
    let mut groups: std::collections::BTreeMap<Vec<&str>, Vec<&Vec<String>>> = Default::default();
    for r in rows {
        groups.entry(settings.iter().map(|&c| r[c].as_str()).collect()).or_default().push(r);
    }
    let mut plots = String::new();
    for (setting, members) in &groups {
        let mut ok: Vec<&Vec<String>> = members.iter().copied().filter(|r| r[status] == "Optimal" || r[status] == "Acceptable").collect();
        ok.sort_by(|a, b| a[key].parse::<f64>().unwrap_or(f64::NAN).total_cmp(&b[key].parse::<f64>().unwrap_or(f64::NAN)));
        if ok.len() < 3 || levels(members.iter().copied(), key).len() < 3 {
            continue;
        }
        let middle = ok.len() / 2;
        let x: Vec<f64> = ok.iter().map(|r| r[key].parse().unwrap_or(f64::NAN)).collect();
        let mut series = vec![];
        for (k, name) in TREND_COLUMNS.iter().enumerate() {
            let Some(c) = header.iter().position(|h| h == name) else { continue };
            let v: Vec<f64> = ok.iter().map(|r| r[c].parse().unwrap_or(f64::NAN)).collect();
            let base = v[middle];
            if !(base.is_finite() && base != 0.0) {
                continue;
            }
            series.push(Series { name: name.to_string(), x: x.clone(), y: v.iter().map(|y| y / base).collect(), color: COLORS[k % COLORS.len()], dashed: k >= COLORS.len() });
        }
        if series.is_empty() {
            continue;
        }
        let named: Vec<String> = settings.iter().zip(setting).filter(|(_, v)| !v.is_empty()).map(|(&c, v)| format!("{} = {v}", header[c])).collect();
        let suffix = if named.is_empty() { String::new() } else { format!("; {}", named.join(", ")) };
        let title = format!("Normalised to {} ({} = {}){suffix}", ok[middle][0], header[key], ok[middle][key]);
        plots.push_str(&line_plot(&title, &header[key], "value / middle case's", &series, None, 640.0, 380.0));
    }
    if plots.is_empty() {
        return String::new();
    }
    format!("<h2>Trends over {}</h2><div class=\"plots\">{plots}</div>", esc(&header[key]))
}

/// Each `[[report.published]]` entry as a table: per case it names, Cadence's value of the
/// column and the published one, and with `normalise_to` both divided by that case's. A column
/// results.csv lacks is said so in the table.
pub fn published_html(published: &[cadence_studies::study::PublishedValues], header: &[String], rows: &[Vec<String>]) -> String {
    if published.is_empty() {
        return String::new();
    }
    let mut out = String::from("<h2>Published values</h2>");
    for p in published {
        out.push_str(&format!("<h3>{} ({})</h3>", esc(&p.column), esc(&p.source)));
        if let Some(n) = &p.note {
            out.push_str(&format!("<p>{}</p>", esc(n)));
        }
        let Some(col) = header.iter().position(|h| h == &p.column) else {
            out.push_str(&format!("<p><b>results.csv has no column {}</b>: nothing to compare.</p>", esc(&p.column)));
            continue;
        };
        let ours = |case: &str| rows.iter().find(|r| r[0] == case).and_then(|r| r[col].parse::<f64>().ok());
        let base = p.normalise_to.as_ref().map(|n| (ours(n), p.values[n]));
        out.push_str("<table><tr><th>case</th><th>Cadence</th><th>published</th>");
        if let Some(n) = &p.normalise_to {
            out.push_str(&format!("<th>Cadence / {0}</th><th>published / {0}</th>", esc(n)));
        }
        out.push_str("</tr>");
        // In the sweep's case order, then any case not among the results.
        let mut order: Vec<&String> = rows.iter().filter_map(|r| p.values.get_key_value(&r[0]).map(|(k, _)| k)).collect();
        order.extend(p.values.keys().filter(|k| !order.contains(k)).collect::<Vec<_>>());
        for case in order {
            let v = &p.values[case];
            let c = ours(case);
            let cell = |x: Option<f64>| x.map_or("not solved".to_string(), |x| format!("{x:.4}"));
            out.push_str(&format!("<tr><td>{}</td><td>{}</td><td>{}</td>", esc(case), cell(c), format_args!("{v:.4}")));
            if let Some((b_ours, b_pub)) = base {
                let ratio = match (c, b_ours) {
                    (Some(c), Some(b)) if b != 0.0 => Some(c / b),
                    _ => None,
                };
                out.push_str(&format!("<td>{}</td><td>{:.3}</td>", ratio.map_or("not solved".to_string(), |r| format!("{r:.3}")), v / b_pub));
            }
            out.push_str("</tr>");
        }
        out.push_str("</table>");
    }
    out
}

/// Neptune & Hull's nine measures per muscle and summed (summary.json's `muscle_quantities`),
/// one table per finished case that has them (cycling studies).
pub fn muscle_quantities_html(cases: &[(String, serde_json::Value)]) -> String {
    let names = cadence_studies::cycling::muscle_quantities::Quantities::NAMES;
    let mut out = String::new();
    for (case, summary) in cases {
        let mq = &summary["muscle_quantities"];
        let Some(muscles) = mq["muscles"].as_object().filter(|m| !m.is_empty()) else { continue };
        let header: Vec<String> = std::iter::once("muscle".to_string()).chain(names.iter().map(|n| n.to_string())).collect();
        let row = |label: &str, q: &serde_json::Value| -> Vec<String> {
            std::iter::once(label.to_string()).chain(names.iter().map(|n| q[*n].as_f64().map_or(String::new(), |v| format!("{v:.4}")))).collect()
        };
        let mut rows: Vec<Vec<String>> = muscles.iter().map(|(m, q)| row(m, q)).collect();
        rows.push(row("sum", &mq["sum"]));
        out.push_str(&format!("<h3>{}</h3>", esc(case)));
        out.push_str(&crate::report::table(&header, &rows));
    }
    if out.is_empty() {
        return out;
    }
    format!("<h2>Muscle measures per case (Neptune &amp; Hull 1999)</h2>{out}")
}

/// A cell's number: four significant digits or so.
fn fmt(v: f64) -> String {
    let a = v.abs();
    if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else if a >= 0.01 {
        format!("{v:.3}")
    } else {
        format!("{v:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn a_two_key_grid_gets_one_map_per_quantity_with_the_best_outlined() {
        let header = s(&["case", "nodes", "model.a", "model.b", "warm_start_from", "status", "iterations", "objective", "metabolic_rate_w"]);
        let rows = vec![
            s(&["a=0_b=0", "25", "0.0", "0.0", "", "Optimal", "10", "1.0", "500"]),
            s(&["a=0_b=1", "25", "0.0", "1.0", "", "Optimal", "10", "2.0", "450"]),
            s(&["a=1_b=0", "25", "1.0", "0.0", "", "infeasible: the rider cannot reach the pedal", "", "", ""]),
            s(&["a=1_b=1", "25", "1.0", "1.0", "", "MaxIterations", "1000", "0.5", "300"]),
        ];
        let html = maps_html(&header, &rows);
        assert_eq!(html.matches("<svg").count(), 2, "{html}");
        // The failed and the infeasible case are crossed out on both maps; the best converged
        // case (450 W, not the unconverged 300 W) is outlined and named.
        assert_eq!(html.matches("&#215;").count(), 4);
        assert_eq!(html.matches("stroke=\"#e00\"").count(), 2);
        assert!(html.contains("<b>a=0_b=1</b>"), "{html}");
        assert!(html.contains("cannot reach the pedal"));
        // One swept key, or a non-numeric one: no maps.
        let one = s(&["case", "nodes", "model.a", "warm_start_from", "status", "objective"]);
        assert!(maps_html(&one, &[s(&["x", "25", "1", "", "Optimal", "1"])]).is_empty());
        let text = s(&["case", "nodes", "model.a", "model.sex", "warm_start_from", "status", "objective"]);
        assert!(maps_html(&text, &[s(&["x", "25", "1", "male", "", "Optimal", "1"])]).is_empty());
    }

    #[test]
    fn cases_along_one_key_get_trends_normalised_to_the_middle_case() {
        let header = s(&["case", "nodes", "task.cadence_rpm", "task.load.gear_ratio", "warm_start_from", "status", "objective", "metabolic_rate_w", "sum_mean_activation"]);
        let rows = vec![
            s(&["75rpm", "25", "75.0", "4.0", "", "Optimal", "0.18", "784", "2.4"]),
            s(&["105rpm", "25", "105.0", "2.9", "", "Optimal", "0.13", "804", "2.5"]),
            s(&["90rpm", "25", "90.0", "3.3", "", "Optimal", "0.14", "768", "2.0"]),
        ];
        // Two numeric keys but not a full grid (three cases, not nine): no heat maps, trends.
        assert!(maps_html(&header, &rows).is_empty());
        let html = trends_html(&header, &rows);
        assert!(html.contains("Normalised to 90rpm (task.cadence_rpm = 90.0)"), "{html}");
        assert_eq!(html.matches("<polyline").count(), 2, "{html}");
        // One line per measure present (metabolic rate, summed mean activation), named.
        assert!(html.contains("<title>sum_mean_activation</title>") && html.contains("<title>metabolic_rate_w</title>"));
        // Fewer than three converged cases: nothing.
        let mut two = rows.clone();
        two[0][5] = "MaxIterations".into();
        assert!(trends_html(&header, &two).is_empty());
    }

    /// A second swept key that is not a number (here a muscle set, unset in half the cases)
    /// splits the cases into series, one plot each, each normalised to its own middle case.
    #[test]
    fn each_setting_of_a_non_numeric_key_gets_its_own_trend() {
        let header = s(&["case", "nodes", "task.cadence_rpm", "model.adductor_magnus", "warm_start_from", "status", "objective", "sum_mean_activation"]);
        let rows = vec![
            s(&["75rpm", "25", "75.0", "", "", "Optimal", "0.18", "2.4"]),
            s(&["90rpm", "25", "90.0", "", "", "Optimal", "0.14", "2.0"]),
            s(&["105rpm", "25", "105.0", "", "", "Optimal", "0.13", "2.5"]),
            s(&["75rpm_admag", "25", "75.0", "true", "", "Optimal", "0.18", "2.6"]),
            s(&["90rpm_admag", "25", "90.0", "true", "", "Optimal", "0.14", "2.5"]),
            s(&["105rpm_admag", "25", "105.0", "true", "", "Optimal", "0.13", "2.7"]),
        ];
        let html = trends_html(&header, &rows);
        assert_eq!(html.matches("<polyline").count(), 2, "{html}");
        assert!(html.contains("Normalised to 90rpm (task.cadence_rpm = 90.0)<"), "{html}");
        assert!(html.contains("Normalised to 90rpm_admag (task.cadence_rpm = 90.0); model.adductor_magnus = true"), "{html}");
    }

    #[test]
    fn colours_run_from_dark_to_light() {
        assert_eq!(colour(0.0), "#440154");
        assert_eq!(colour(1.0), "#fde725");
        assert_eq!(colour(0.5), "#21918c");
    }
}
