//! The study outputs beside the CSVs: `efficiency.svg` (η_DE and η_TE per
//! cycle and for the mix of the best design of each topology × gears, the
//! method paper's Fig. 7) and `report.html` (one self-contained file: the
//! summary, best designs and front as tables, both plots inlined, the
//! objectives and hypervolume, the effective config and the program version).
//! Both depend only on the table and the config, so a merge writes them as a
//! single run does.

use crate::report::{hypervolume_line, pareto_svg, Row, Table};
use std::fmt::Write as _;

use crate::plot::{escape, svg_start};

/// A design's short name: topology, gears, id.
fn design_name(r: &Row) -> String {
    let c = &r.candidate;
    let mut s = format!("{} {}g #{}", c.topology, c.gears, c.id);
    if r.speed_factor != 1.0 {
        let _ = write!(s, " ×{}", r.speed_factor);
    }
    s
}

/// The best design of each topology × gears, in the table's order.
fn best_rows(t: &Table) -> Vec<&Row> {
    t.best.values().flatten().map(|&i| &t.rows[i]).collect()
}

/// Grouped bars: two panels (η_DE, η_TE), groups the cycles and the mix, one
/// bar per best design (`data-design`, `data-group`, `data-metric` on each).
pub fn efficiency_svg(t: &Table) -> String {
    let designs = best_rows(t);
    let mut groups: Vec<String> = t.cycles.iter().map(|c| c.name.clone()).collect();
    groups.push("mix".into());
    let (w, ml, mr, mt, ph, gap, mb) = (900.0, 70.0, 220.0, 40.0, 170.0, 45.0, 40.0);
    let h = mt + 2.0 * ph + gap + mb;
    let mut out = svg_start(
        w,
        h,
        "Efficiency of the best design per topology × gears, per cycle and for the mix",
    );
    if designs.is_empty() {
        return crate::plot::svg_placeholder(out, w, h, "no feasible design");
    }
    let colours = [
        "#3182bd", "#e6550d", "#31a354", "#756bb1", "#636363", "#9ecae1", "#fdae6b", "#a1d99b",
    ];
    let metrics: [(&str, &str); 2] = [
        (
            "eta_drivetrain",
            "η_DE drivetrain (wheel / battery traction)",
        ),
        ("eta_tractive", "η_TE tractive (productive / wheel)"),
    ];
    let value = |r: &Row, g: usize, m: usize| -> f64 {
        if g < r.per_cycle.len() {
            let l = &r.per_cycle[g];
            if m == 0 {
                l.eta_drivetrain()
            } else {
                l.eta_tractive()
            }
        } else if m == 0 {
            r.mix.eta_drivetrain
        } else {
            r.mix.eta_tractive
        }
    };
    let gw = (w - ml - mr) / groups.len() as f64;
    let bw = (gw * 0.8) / designs.len() as f64;
    for (m, (key, label)) in metrics.iter().enumerate() {
        let top = mt + m as f64 * (ph + gap);
        let bottom = top + ph;
        let py = |v: f64| bottom - v.clamp(0.0, 1.0) * ph;
        let _ = writeln!(
            out,
            "<g stroke=\"#444\"><line x1=\"{ml}\" y1=\"{bottom}\" x2=\"{}\" y2=\"{bottom}\"/><line x1=\"{ml}\" y1=\"{top}\" x2=\"{ml}\" y2=\"{bottom}\"/></g>",
            w - mr
        );
        for k in 0..=5 {
            let v = f64::from(k) * 0.2;
            let _ = writeln!(
                out,
                "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{ml}\" y2=\"{y:.1}\" stroke=\"#444\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{v:.1}</text>",
                ml - 5.0,
                ml - 7.0,
                py(v) + 4.0,
                y = py(v)
            );
        }
        let _ = writeln!(
            out,
            "<text transform=\"translate(16 {}) rotate(-90)\" text-anchor=\"middle\">{} (–)</text>",
            (top + bottom) / 2.0,
            escape(label)
        );
        for (g, name) in groups.iter().enumerate() {
            let x0 = ml + g as f64 * gw + 0.1 * gw;
            for (d, r) in designs.iter().enumerate() {
                let v = value(r, g, m);
                let y = py(if v.is_finite() { v } else { 0.0 });
                let _ = writeln!(
                    out,
                    "<rect data-design=\"{}\" data-group=\"{}\" data-metric=\"{key}\" x=\"{:.1}\" y=\"{y:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"{}\"><title>{}: {v:.4}</title></rect>",
                    escape(&design_name(r)),
                    escape(name),
                    x0 + d as f64 * bw,
                    bw * 0.9,
                    bottom - y,
                    colours[d % colours.len()],
                    escape(&design_name(r))
                );
            }
            if m == 1 {
                let _ = writeln!(
                    out,
                    "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                    ml + (g as f64 + 0.5) * gw,
                    bottom + 17.0,
                    escape(name)
                );
            }
        }
    }
    for (d, r) in designs.iter().enumerate() {
        let y = mt + 12.0 + 16.0 * d as f64;
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"10\" height=\"10\" fill=\"{}\"/><text x=\"{}\" y=\"{y}\">{}</text>",
            w - mr + 12.0,
            y - 9.0,
            colours[d % colours.len()],
            w - mr + 27.0,
            escape(&design_name(r))
        );
    }
    out.push_str("</svg>\n");
    out
}

/// The rows as an HTML table of a few telling columns.
fn rows_table(t: &Table, rows: &[&Row]) -> String {
    let header = t.header();
    let mut cols: Vec<&str> = vec![
        "candidate_id",
        "topology",
        "machine_front",
        "machine_rear",
        "gears",
        "installed_power_kw",
        "gear_step",
    ];
    if t.has_speed_factors() {
        cols.extend(["speed_factor", "mix_area_ha_per_h", "mix_kwh_per_ha"]);
    }
    cols.extend([
        "mix_energy_kwh_per_h",
        "mix_runtime_h",
        "mix_eta_drivetrain",
        "mix_eta_tractive",
        "pareto_rank",
    ]);
    for o in &t.objectives {
        if !cols.contains(&o.column.as_str()) {
            cols.push(o.column.as_str());
        }
    }
    let idx: Vec<usize> = cols
        .iter()
        .filter_map(|c| header.iter().position(|h| h == c))
        .collect();
    let mut s = String::from("<table>\n<tr>");
    for &k in &idx {
        let _ = write!(s, "<th>{}</th>", escape(&header[k]));
    }
    s.push_str("</tr>\n");
    for r in rows {
        let rec = t.record(r);
        s.push_str("<tr>");
        for &k in &idx {
            let v = &rec[k];
            let shown = match v.parse::<f64>() {
                Ok(x) if v.contains('.') && x.is_finite() => format!("{x:.4}"),
                _ => v.clone(),
            };
            let _ = write!(s, "<td>{}</td>", escape(&shown));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table>\n");
    s
}

/// `report.html`: self-contained, offline (no scripts, no links out).
pub fn report_html(t: &Table, config_toml: Option<&str>) -> String {
    report_html_with(t, config_toml, &pareto_svg(t), &efficiency_svg(t))
}

/// `report_html` with the two plots already drawn (the sweep writes them too).
pub fn report_html_with(
    t: &Table,
    config_toml: Option<&str>,
    pareto: &str,
    efficiency: &str,
) -> String {
    let n = t.rows.len();
    let feasible = t.rows.iter().filter(|r| r.feasible).count();
    let front = t.front();
    let mut s = String::new();
    s.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>tractor-sweep study report</title>\n<style>\nbody{font-family:sans-serif;margin:2em;max-width:1200px}\ntable{border-collapse:collapse;font-size:13px;margin:1em 0}\ntd,th{border:1px solid #bbb;padding:3px 6px;text-align:right}\nth{background:#eee}\npre{background:#f6f6f6;padding:1em;overflow:auto;font-size:12px}\n</style>\n</head>\n<body>\n");
    let _ = writeln!(s, "<h1>Design study</h1>");
    let objectives: Vec<String> = t.objectives.iter().map(|o| o.label()).collect();
    let _ = writeln!(
        s,
        "<p>{n} rows, {feasible} feasible; Pareto front on ({}) with {} designs.</p>\n<p>{}</p>",
        escape(&objectives.join(", ")),
        front.len(),
        escape(&hypervolume_line(t))
    );
    let _ = writeln!(
        s,
        "<p>Feasible: every cycle completed with full throttle ≤ {} s and stall ≤ {} s; runtimes on a {} kWh battery. Every column is explained in README.md beside this file.</p>",
        t.feasibility.max_full_throttle_s, t.feasibility.max_stall_s, t.battery_kwh
    );
    let _ = writeln!(s, "<h2>Best design per topology × gears</h2>");
    s.push_str(&rows_table(t, &best_rows(t)));
    let _ = writeln!(s, "<h2>Pareto front</h2>");
    s.push_str(pareto);
    let shown: Vec<&Row> = front.iter().copied().take(200).collect();
    if front.len() > shown.len() {
        let _ = writeln!(
            s,
            "<p>The first {} of {} (pareto.csv has all).</p>",
            shown.len(),
            front.len()
        );
    }
    s.push_str(&rows_table(t, &shown));
    let _ = writeln!(s, "<h2>Efficiencies of the best designs</h2>");
    s.push_str(efficiency);
    let _ = writeln!(
        s,
        "<h2>Cycles</h2>\n<table>\n<tr><th>cycle</th><th>width m</th><th>time share</th></tr>"
    );
    for c in &t.cycles {
        let _ = writeln!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&c.name),
            c.width_m.map_or("none".into(), |w| w.to_string()),
            c.time_share
        );
    }
    s.push_str("</table>\n");
    let _ = writeln!(
        s,
        "<h2>Provenance</h2>\n<p>tractor-sweep {} (commit {}); manifest.toml beside this file has the hashes of every input and output.</p>",
        escape(crate::manifest::VERSION),
        escape(crate::manifest::COMMIT)
    );
    if let Some(c) = config_toml {
        let _ = writeln!(
            s,
            "<h3>Effective configuration</h3>\n<pre>{}</pre>",
            escape(c)
        );
    }
    s.push_str("</body>\n</html>\n");
    s
}
