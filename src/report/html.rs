//! The study outputs beside the CSVs: `pareto.svg` (every feasible design on
//! the first two objectives, by topology, gears and machine type, and the
//! front), `efficiency.svg` (η_DE and η_TE per cycle and for the mix of the
//! best design of each topology × gears, the method paper's Fig. 7) and
//! `report.html` (one self-contained file: the summary, best designs and
//! front as tables, the plots inlined, the objectives and hypervolume, the
//! effective config and the program version). All depend only on the table
//! and the config, so a merge writes them as a single run does.

use crate::maps::plot::nice_ticks;
use crate::plot::{escape, svg_start};
use crate::report::{hypervolume_line, Row, Table};
use crate::space::{Candidate, Topology};
use std::collections::BTreeMap;
use std::fmt::Write as _;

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

/// An axis label for a sweep.csv column: its name with the unit spelled out.
fn axis_label(column: &str) -> String {
    let units = [
        ("_kwh_per_h", " (kWh/h)"),
        ("_kwh_per_ha", " (kWh/ha)"),
        ("_ha_per_h", " (ha/h)"),
        ("_kwh", " (kWh)"),
        ("_kw", " (kW)"),
        ("_pct", " (%)"),
        ("_s", " (s)"),
        ("_h", " (h)"),
        ("_kmh", " (km/h)"),
        ("_kg", " (kg)"),
        ("_m", " (m)"),
    ];
    for (suffix, unit) in units {
        if let Some(stem) = column.strip_suffix(suffix) {
            return format!("{}{unit}", stem.replace('_', " "));
        }
    }
    column.replace('_', " ")
}

/// Colour of a (topology, gear count) series in pareto.svg.
fn series_colour(t: Topology, gears: u32) -> &'static str {
    match (t, gears) {
        (Topology::AxleIndividual, 1) => "#9ecae1",
        (Topology::AxleIndividual, _) => "#3182bd",
        (Topology::CentralMotor, 1) => "#fdae6b",
        (Topology::CentralMotor, _) => "#e6550d",
        (Topology::FourWheelIndividual, _) => "#31a354",
        (Topology::SeriesAmt, _) => "#756bb1",
        (Topology::SeriesCvt, _) => "#9e9ac8",
        (Topology::PowerSplit1pg, _) => "#636363",
        (Topology::PowerSplit2pg, _) => "#bdbdbd",
    }
}

/// The plot area of pareto.svg and the data range it shows.
struct ParetoFrame {
    w: f64,
    h: f64,
    /// Margins: left, right (the legend's column), top, bottom.
    ml: f64,
    mr: f64,
    mt: f64,
    mb: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl ParetoFrame {
    /// The range of the points with a 5 % margin on each side.
    fn fit(pts: &[(f64, f64, &Row)]) -> Self {
        let span = |v: &mut dyn Iterator<Item = f64>| {
            let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            });
            let pad = ((hi - lo) * 0.05).max(1e-6 * hi.abs().max(1.0));
            (lo - pad, hi + pad)
        };
        Self {
            w: 1000.0,
            h: 520.0,
            ml: 70.0,
            mr: 200.0,
            mt: 40.0,
            mb: 55.0,
            x: span(&mut pts.iter().map(|p| p.0)),
            y: span(&mut pts.iter().map(|p| p.1)),
        }
    }
    fn px(&self, x: f64) -> f64 {
        self.ml + (x - self.x.0) / (self.x.1 - self.x.0) * (self.w - self.ml - self.mr)
    }
    fn py(&self, y: f64) -> f64 {
        self.h - self.mb - (y - self.y.0) / (self.y.1 - self.y.0) * (self.h - self.mt - self.mb)
    }

    /// Axes with round ticks (multiples of 1, 2 or 5 × 10ⁿ) and their labels.
    fn axes(&self, out: &mut String, x_label: &str, y_label: &str) {
        let (w, h, ml, mr, mt, mb) = (self.w, self.h, self.ml, self.mr, self.mt, self.mb);
        let _ = writeln!(out, "<g stroke=\"#444\"><line x1=\"{ml}\" y1=\"{}\" x2=\"{}\" y2=\"{}\"/><line x1=\"{ml}\" y1=\"{mt}\" x2=\"{ml}\" y2=\"{}\"/></g>", h - mb, w - mr, h - mb, h - mb);
        let (xt, xd) = nice_ticks(self.x.0, self.x.1, 6);
        for xv in xt {
            let _ = writeln!(
                out,
                "<line x1=\"{x:.1}\" y1=\"{}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#444\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{xv:.xd$}</text>",
                h - mb,
                h - mb + 5.0,
                h - mb + 18.0,
                x = self.px(xv),
            );
        }
        let (yt, yd) = nice_ticks(self.y.0, self.y.1, 6);
        for yv in yt {
            let _ = writeln!(
                out,
                "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{ml}\" y2=\"{y:.1}\" stroke=\"#444\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{yv:.yd$}</text>",
                ml - 5.0,
                ml - 7.0,
                self.py(yv) + 4.0,
                y = self.py(yv),
            );
        }
        let _ = writeln!(
            out,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n<text transform=\"translate(18 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
            (ml + w - mr) / 2.0,
            h - 12.0,
            escape(&axis_label(x_label)),
            (mt + h - mb) / 2.0,
            escape(&axis_label(y_label))
        );
    }
}

/// A design's machine types as pareto.svg marks them: "psm", "im", or the
/// front/rear pair of a mixed axle-individual design ("psm/im").
fn machine_label(c: &Candidate) -> String {
    if c.machine_front == c.machine_rear {
        c.machine_front.to_string()
    } else {
        format!("{}/{}", c.machine_front, c.machine_rear)
    }
}

/// The mark of a machine label at (x, y), `size` times the plot's: PSM a
/// dot, IM a square, a mixed pair a triangle; painted by the enclosing group
/// ([`mark_style`]).
fn mark(out: &mut String, machine: &str, x: f64, y: f64, size: f64) {
    let _ = match machine {
        "psm" => writeln!(
            out,
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{:.1}\"/>",
            2.2 * size
        ),
        "im" => writeln!(
            out,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{d:.1}\" height=\"{d:.1}\"/>",
            x - 2.2 * size,
            y - 2.2 * size,
            d = 4.4 * size
        ),
        _ => writeln!(
            out,
            "<path d=\"M{x:.1} {:.1}l{:.1} {:.1}h{:.1}z\"/>",
            y - 3.0 * size,
            2.6 * size,
            4.5 * size,
            -5.2 * size
        ),
    };
}

/// How a machine label's marks are painted in `colour`: IM's squares open,
/// so that they stand out from the PSM dots they are drawn over.
fn mark_style(machine: &str, colour: &str) -> String {
    if machine == "im" {
        format!("fill=\"none\" stroke=\"{colour}\" stroke-opacity=\"0.8\"")
    } else {
        format!("fill=\"{colour}\" fill-opacity=\"0.6\"")
    }
}

/// Drawing order of the machine labels: PSM, mixed pairs, then IM on top.
fn machine_order(machine: &str) -> u8 {
    match machine {
        "psm" => 0,
        "im" => 2,
        _ => 1,
    }
}

/// "axle individual, 2 gears".
fn series_label(t: Topology, gears: u32) -> String {
    format!(
        "{}, {gears} gear{}",
        t.as_str().replace('_', " "),
        if gears == 1 { "" } else { "s" }
    )
}

/// The designs, one group per machine label × topology × gears
/// (`<g data-series=… data-machine=…>`, painted once), in [`machine_order`].
fn design_marks(out: &mut String, f: &ParetoFrame, pts: &[(f64, f64, &Row)]) {
    type Key = (u8, String, Topology, u32);
    let mut groups: BTreeMap<Key, Vec<(f64, f64)>> = BTreeMap::new();
    for (x, y, r) in pts {
        let c = &r.candidate;
        let m = machine_label(c);
        groups
            .entry((machine_order(&m), m, c.topology, c.gears))
            .or_default()
            .push((f.px(*x), f.py(*y)));
    }
    for ((_, machine, t, g), marks) in &groups {
        let _ = writeln!(
            out,
            "<g data-series=\"{}\" data-machine=\"{machine}\" {}>",
            series_label(*t, *g),
            mark_style(machine, series_colour(*t, *g))
        );
        for &(x, y) in marks {
            mark(out, machine, x, y, 1.0);
        }
        out.push_str("</g>\n");
    }
}

/// The front: a line through it on two objectives, rings on a projection of more.
fn front_marks(out: &mut String, f: &ParetoFrame, pts: &[(f64, f64, &Row)], two: bool) {
    let mut front: Vec<(f64, f64)> = pts
        .iter()
        .filter(|p| p.2.pareto_rank == Some(0))
        .map(|p| (p.0, p.1))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    if two {
        let line: Vec<String> = front
            .iter()
            .map(|&(x, y)| format!("{:.1},{:.1}", f.px(x), f.py(y)))
            .collect();
        let _ = writeln!(
            out,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"black\" stroke-width=\"1.5\"/>",
            line.join(" ")
        );
    } else {
        for (x, y) in &front {
            let _ = writeln!(
                out,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"none\" stroke=\"black\"/>",
                f.px(*x),
                f.py(*y)
            );
        }
    }
}

/// The legend in the right margin: each topology × gears colour, each
/// machine type's mark present, the front.
fn pareto_legend(out: &mut String, f: &ParetoFrame, t: &Table, pts: &[(f64, f64, &Row)]) {
    let x = f.w - f.mr + 15.0;
    let mut y = f.mt + 12.0;
    for &(topo, g) in t.best.keys() {
        let _ = writeln!(out, "<rect x=\"{x}\" y=\"{}\" width=\"10\" height=\"10\" fill=\"{}\"/><text x=\"{}\" y=\"{y}\">{}</text>", y - 9.0, series_colour(topo, g), x + 15.0, series_label(topo, g));
        y += 16.0;
    }
    let machines: std::collections::BTreeSet<(u8, String)> = pts
        .iter()
        .map(|p| machine_label(&p.2.candidate))
        .map(|m| (machine_order(&m), m))
        .collect();
    y += 8.0;
    for (_, m) in &machines {
        let _ = write!(out, "<g {}>", mark_style(m, "#444"));
        mark(out, m, x + 5.0, y - 4.0, 1.6);
        let text = match m.as_str() {
            "psm" => "PSM".to_string(),
            "im" => "IM".to_string(),
            pair => format!("{} front/rear", pair.to_uppercase()),
        };
        let _ = writeln!(out, "</g><text x=\"{}\" y=\"{y}\">{text}</text>", x + 15.0);
        y += 16.0;
    }
    let _ = writeln!(out, "<line x1=\"{x}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"black\" stroke-width=\"1.5\"/><text x=\"{}\" y=\"{y}\">Pareto front</text>", x + 10.0, x + 15.0, ly = y - 4.0);
}

/// The trade-off for a person to look at: every feasible design at (second
/// objective, first objective), by default (mix mean throttle, mix energy),
/// coloured by topology × gears and marked by machine type (PSM a dot, IM a
/// square, a mixed front/rear pair a triangle), and the Pareto front as a
/// line (on more than two objectives its members ringed in that projection).
pub fn pareto_svg(table: &Table) -> String {
    let (oy, ox) = (&table.objectives[0], &table.objectives[1]);
    let pts: Vec<(f64, f64, &Row)> = table
        .rows
        .iter()
        .zip(&table.objective_values)
        .filter(|(r, v)| r.feasible && v.len() >= 2)
        .map(|(r, v)| (v[1], v[0], r))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let title = format!(
        "Feasible designs: {} vs {} ({} of {} feasible)",
        oy.label(),
        ox.label(),
        pts.len(),
        table.rows.len()
    );
    let f = ParetoFrame::fit(&pts);
    let mut out = svg_start(f.w, f.h, &title);
    if pts.is_empty() {
        return crate::plot::svg_placeholder(out, f.w, f.h, "no feasible design");
    }
    f.axes(&mut out, &ox.column, &oy.column);
    design_marks(&mut out, &f, &pts);
    front_marks(&mut out, &f, &pts, table.objectives.len() == 2);
    pareto_legend(&mut out, &f, table, &pts);
    out.push_str("</svg>\n");
    out
}

// Layout of the efficiency bars, px: width, left and right margins, top
// margin, panel height, gap between the panels, bottom margin.
const BAR_W: f64 = 900.0;
const BAR_ML: f64 = 70.0;
const BAR_MR: f64 = 220.0;
const BAR_MT: f64 = 40.0;
const BAR_PH: f64 = 170.0;
const BAR_GAP: f64 = 45.0;
const BAR_MB: f64 = 40.0;

const BAR_COLOURS: [&str; 8] = [
    "#3182bd", "#e6550d", "#31a354", "#756bb1", "#636363", "#9ecae1", "#fdae6b", "#a1d99b",
];

/// Grouped bars: two panels (η_DE, η_TE), groups the cycles and the mix, one
/// bar per best design (`data-design`, `data-group`, `data-metric` on each).
pub fn efficiency_svg(t: &Table) -> String {
    let designs = best_rows(t);
    let mut groups: Vec<String> = t.cycles.iter().map(|c| c.name.clone()).collect();
    groups.push("mix".into());
    let (w, mr) = (BAR_W, BAR_MR);
    let h = BAR_MT + 2.0 * BAR_PH + BAR_GAP + BAR_MB;
    let mut out = svg_start(
        w,
        h,
        "Efficiency of the best design per topology × gears, per cycle and for the mix",
    );
    if designs.is_empty() {
        return crate::plot::svg_placeholder(out, w, h, "no feasible design");
    }
    let colours = BAR_COLOURS;
    let metrics: [(&str, &str); 2] = [
        (
            "eta_drivetrain",
            "η_DE drivetrain (wheel / battery traction)",
        ),
        ("eta_tractive", "η_TE tractive (productive / wheel)"),
    ];
    for (m, (key, label)) in metrics.iter().enumerate() {
        efficiency_panel(&mut out, m, key, label, &groups, &designs);
    }
    for (d, r) in designs.iter().enumerate() {
        let y = BAR_MT + 12.0 + 16.0 * d as f64;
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

/// Metric `m` (0: η_DE, 1: η_TE) of a design on group `g` (a cycle, or past
/// the cycles the mix).
fn efficiency_value(r: &Row, g: usize, m: usize) -> f64 {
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
}

/// Panel `m`: its axes and a bar per design in each group (group names under
/// the second panel).
fn efficiency_panel(
    out: &mut String,
    m: usize,
    key: &str,
    label: &str,
    groups: &[String],
    designs: &[&Row],
) {
    let (w, ml, mr, ph, colours) = (BAR_W, BAR_ML, BAR_MR, BAR_PH, BAR_COLOURS);
    let gw = (w - ml - mr) / groups.len() as f64;
    let bw = (gw * 0.8) / designs.len() as f64;
    let top = BAR_MT + m as f64 * (ph + BAR_GAP);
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
            let v = efficiency_value(r, g, m);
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
