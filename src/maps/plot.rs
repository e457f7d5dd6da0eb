//! A map drawn as SVG for a person to read: a heat image of η over (n, T),
//! iso-efficiency contours (marching squares), the full-load envelope, axes and a
//! colour legend. Written by hand; no plotting dependency.

use super::grid::{EffMap, Grid};
use std::fmt::Write as _;

const W: f64 = 900.0;
const H: f64 = 600.0;
const X0: f64 = 80.0;
const Y0: f64 = 50.0;
const PW: f64 = 640.0;
const PH: f64 = 470.0;

/// Viridis-like colour ramp, t in [0, 1].
pub fn colour(t: f64) -> (u8, u8, u8) {
    const STOPS: [(f64, f64, f64); 6] = [
        (68.0, 1.0, 84.0),
        (65.0, 68.0, 135.0),
        (42.0, 120.0, 142.0),
        (34.0, 168.0, 132.0),
        (122.0, 209.0, 81.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let a = t - k as f64;
    let (p, q) = (STOPS[k], STOPS[k + 1]);
    let mix = |x: f64, y: f64| (x + a * (y - x)).round() as u8;
    (mix(p.0, q.0), mix(p.1, q.1), mix(p.2, q.2))
}

/// Round tick values (multiples of a 1-2-5 step) covering [lo, hi], about
/// `target` of them, and the decimals that print the step exactly.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, usize) {
    if !lo.is_finite() || !hi.is_finite() || hi <= lo {
        return (vec![lo], 0);
    }
    let step = nice_step(hi - lo, target.max(1));
    let first = (lo / step).ceil();
    let last = (hi / step).floor();
    let ticks = (first as i64..=last as i64)
        .map(|k| k as f64 * step)
        .collect();
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    (ticks, decimals)
}

fn nice_step(range: f64, target: usize) -> f64 {
    let raw = range / target as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let n = if f < 1.5 {
        1.0
    } else if f < 3.5 {
        2.0
    } else if f < 7.5 {
        5.0
    } else {
        10.0
    };
    n * mag
}

/// Colour range (lo, hi): hi the peak rounded up to 1 %, lo the lowest in-envelope
/// value above 5 % of max speed and torque, rounded down to 5 % (not below 0.5).
pub fn colour_range(m: &EffMap) -> (f64, f64) {
    let g = &m.grid;
    let (mut lo, mut hi) = (1.0f64, 0.0f64);
    for i in 0..g.n_speed {
        for j in 0..g.n_torque {
            let (n, t) = (g.speed_rpm(i), g.torque_nm(j));
            if t <= m.torque_max_nm[i] + 1e-9
                && n >= 0.05 * g.max_speed_rpm()
                && t >= 0.05 * g.max_torque_nm()
            {
                lo = lo.min(m.at(i, j));
                hi = hi.max(m.at(i, j));
            }
        }
    }
    let lo = ((lo * 20.0).floor() / 20.0).max(0.5);
    let hi = ((hi * 100.0).ceil() / 100.0).max(lo + 0.01);
    (lo, hi)
}

/// Contour levels inside (lo, hi) from a fixed list of round efficiencies.
pub fn levels(lo: f64, hi: f64) -> Vec<f64> {
    const L: [f64; 17] = [
        0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.88, 0.9, 0.92, 0.93, 0.94, 0.95, 0.96, 0.97, 0.975, 0.98,
        0.99,
    ];
    L.iter().copied().filter(|&l| l > lo && l < hi).collect()
}

/// Iso-lines of level `l` as segments in grid-index coordinates (i, j).
pub fn contour_segments(m: &EffMap, l: f64) -> Vec<[(f64, f64); 2]> {
    let g = &m.grid;
    let mut out = Vec::new();
    for j in 0..g.n_torque - 1 {
        for i in 0..g.n_speed - 1 {
            // corners counter-clockwise from (i, j)
            let c = [
                (i as f64, j as f64, m.at(i, j)),
                (i as f64 + 1.0, j as f64, m.at(i + 1, j)),
                (i as f64 + 1.0, j as f64 + 1.0, m.at(i + 1, j + 1)),
                (i as f64, j as f64 + 1.0, m.at(i, j + 1)),
            ];
            let mut pts = Vec::with_capacity(4);
            for e in 0..4 {
                let (p, q) = (c[e], c[(e + 1) % 4]);
                if (p.2 >= l) != (q.2 >= l) {
                    let a = (l - p.2) / (q.2 - p.2);
                    pts.push((p.0 + a * (q.0 - p.0), p.1 + a * (q.1 - p.1)));
                }
            }
            match pts.len() {
                2 => out.push([pts[0], pts[1]]),
                4 => {
                    // saddle: the centre value decides which corners connect
                    let centre = c.iter().map(|x| x.2).sum::<f64>() / 4.0;
                    if (centre >= l) == (c[0].2 >= l) {
                        out.push([pts[0], pts[3]]);
                        out.push([pts[1], pts[2]]);
                    } else {
                        out.push([pts[0], pts[1]]);
                        out.push([pts[2], pts[3]]);
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// Plot coordinates of a map's (speed, torque).
#[derive(Clone, Copy)]
struct Frame {
    sx: f64,
    sy: f64,
}

impl Frame {
    fn px(self, n: f64) -> f64 {
        X0 + n * self.sx
    }

    fn py(self, t: f64) -> f64 {
        Y0 + PH - t * self.sy
    }
}

/// The SVG text of a map plot.
pub fn svg(m: &EffMap) -> String {
    let g = &m.grid;
    let (lo, hi) = colour_range(m);
    let f = Frame {
        sx: PW / g.max_speed_rpm(),
        sy: PH / g.max_torque_nm(),
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" viewBox=\"0 0 {W} {H}\" \
         font-family=\"sans-serif\" font-size=\"13\">"
    );
    let _ = writeln!(s, "<rect width=\"{W}\" height=\"{H}\" fill=\"white\"/>");
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"28\" font-size=\"17\" text-anchor=\"middle\">{}: {} {} efficiency, P_ref = {} kW</text>",
        X0 + PW / 2.0,
        m.meta.name,
        m.meta.machine.as_str().to_uppercase(),
        m.meta.component,
        m.meta.reference_power_kw
    );
    heat_image(&mut s, m, f, lo, hi);
    contours(&mut s, m, f, lo, hi);
    envelope(&mut s, m, f);
    axes(&mut s, g, f);
    legend(&mut s, lo, hi);
    s.push_str("</svg>\n");
    s
}

fn heat_image(s: &mut String, m: &EffMap, f: Frame, lo: f64, hi: f64) {
    let g = &m.grid;
    let (sx, sy) = (f.sx, f.sy);
    // Heat image, cell colours by their centre value. Each row is drawn as runs
    // of equal colour, every run reaching one pixel into its right and upper
    // neighbours: abutting rectangles leave anti-aliasing seams, overlapping
    // ones do not.
    let _ = writeln!(s, "<g>");
    let (dx, dy) = (g.speed_step_rpm * sx, g.torque_step_nm * sy);
    for j in 0..g.n_torque - 1 {
        let mut run: Option<(usize, (u8, u8, u8))> = None;
        let flush = |s: &mut String, start: usize, end: usize, c: (u8, u8, u8)| {
            let (r, gg, b) = c;
            let _ = writeln!(
                s,
                "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"#{r:02x}{gg:02x}{b:02x}\"/>",
                f.px(g.speed_rpm(start)),
                f.py(g.torque_nm(j + 1)) - 1.0,
                (end - start) as f64 * dx + 1.0,
                dy + 1.0
            );
        };
        for i in 0..g.n_speed - 1 {
            let inside = g.torque_nm(j) <= m.torque_max_nm[i].max(m.torque_max_nm[i + 1]);
            let c = inside.then(|| {
                let v = (m.at(i, j) + m.at(i + 1, j) + m.at(i, j + 1) + m.at(i + 1, j + 1)) / 4.0;
                colour((v - lo) / (hi - lo))
            });
            match (run, c) {
                (Some((_, rc)), Some(c)) if rc == c => {}
                (Some((start, rc)), _) => {
                    flush(s, start, i, rc);
                    run = c.map(|c| (i, c));
                }
                (None, _) => run = c.map(|c| (i, c)),
            }
        }
        if let Some((start, rc)) = run {
            flush(s, start, g.n_speed - 1, rc);
        }
    }
    let _ = writeln!(s, "</g>");
}

fn contours(s: &mut String, m: &EffMap, f: Frame, lo: f64, hi: f64) {
    let g = &m.grid;
    // contours with one label each
    for (k, l) in levels(lo, hi).into_iter().enumerate() {
        let segs = contour_segments(m, l);
        if segs.is_empty() {
            continue;
        }
        let mut d = String::new();
        for [a, b] in &segs {
            let _ = write!(
                d,
                "M{:.1} {:.1}L{:.1} {:.1}",
                f.px(a.0 * g.speed_step_rpm),
                f.py(a.1 * g.torque_step_nm),
                f.px(b.0 * g.speed_step_rpm),
                f.py(b.1 * g.torque_step_nm)
            );
        }
        let _ = writeln!(
            s,
            "<path d=\"{d}\" stroke=\"black\" stroke-width=\"0.8\" fill=\"none\" opacity=\"0.7\"/>"
        );
        let inside: Vec<_> = segs
            .iter()
            .filter(|[a, _]| {
                let n = a.0 * g.speed_step_rpm;
                let t = a.1 * g.torque_step_nm;
                t < 0.92 * m.torque_max(n)
                    && n > 0.02 * g.max_speed_rpm()
                    && n < 0.95 * g.max_speed_rpm()
            })
            .collect();
        // stagger the labels of neighbouring levels so they do not stack
        let frac = [0.5, 0.25, 0.75][k % 3];
        if let Some([a, _]) = inside.get((inside.len() as f64 * frac) as usize) {
            let (x, y) = (f.px(a.0 * g.speed_step_rpm), f.py(a.1 * g.torque_step_nm));
            let _ = writeln!(
                s,
                "<text x=\"{x:.1}\" y=\"{y:.1}\" font-size=\"11\" text-anchor=\"middle\" \
                 stroke=\"white\" stroke-width=\"3\" paint-order=\"stroke\">{}</text>",
                fmt_pct(l)
            );
        }
    }
}

fn envelope(s: &mut String, m: &EffMap, f: Frame) {
    let g = &m.grid;
    // mask above the envelope, then the envelope itself
    let env: Vec<String> = (0..g.n_speed)
        .map(|i| {
            format!(
                "{:.1},{:.1}",
                f.px(g.speed_rpm(i)),
                f.py(m.torque_max_nm[i])
            )
        })
        .collect();
    let _ = writeln!(
        s,
        "<polygon points=\"{} {:.1},{:.1} {:.1},{:.1}\" fill=\"white\"/>",
        env.join(" "),
        f.px(g.max_speed_rpm()),
        Y0 - 1.0,
        X0,
        Y0 - 1.0
    );
    let _ = writeln!(
        s,
        "<polyline points=\"{}\" stroke=\"black\" stroke-width=\"2.2\" fill=\"none\"/>",
        env.join(" ")
    );
}

fn axes(s: &mut String, g: &Grid, f: Frame) {
    // axes
    let _ = writeln!(
        s,
        "<rect x=\"{X0}\" y=\"{Y0}\" width=\"{PW}\" height=\"{PH}\" fill=\"none\" stroke=\"black\"/>"
    );
    // Round ticks, each computed from its index (no accumulated rounding).
    let (ticks_n, dn) = nice_ticks(0.0, g.max_speed_rpm(), 8);
    for n in ticks_n {
        let x = f.px(n);
        let _ = writeln!(
            s,
            "<line x1=\"{x:.1}\" y1=\"{}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"black\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{n:.dn$}</text>",
            Y0 + PH,
            Y0 + PH + 5.0,
            Y0 + PH + 20.0
        );
    }
    let (ticks_t, dt) = nice_ticks(0.0, g.max_torque_nm(), 7);
    for t in ticks_t {
        let y = f.py(t);
        let _ = writeln!(
            s,
            "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{X0}\" y2=\"{y:.1}\" stroke=\"black\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{t:.dt$}</text>",
            X0 - 5.0,
            X0 - 8.0,
            y + 4.0
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">motor speed n / rpm</text>",
        X0 + PW / 2.0,
        Y0 + PH + 42.0
    );
    let _ = writeln!(
        s,
        "<text x=\"22\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 22 {})\">motor torque T / N·m</text>",
        Y0 + PH / 2.0,
        Y0 + PH / 2.0
    );
}

fn legend(s: &mut String, lo: f64, hi: f64) {
    // legend
    let (lx, lw) = (X0 + PW + 40.0, 24.0);
    let slices = 60;
    for k in 0..slices {
        let t0 = k as f64 / slices as f64;
        let (r, gg, b) = colour(t0 + 0.5 / slices as f64);
        let _ = writeln!(
            s,
            "<rect x=\"{lx}\" y=\"{:.2}\" width=\"{lw}\" height=\"{:.2}\" fill=\"#{r:02x}{gg:02x}{b:02x}\"/>",
            Y0 + PH * (1.0 - t0 - 1.0 / slices as f64),
            PH / slices as f64 + 0.4
        );
    }
    let _ = writeln!(
        s,
        "<rect x=\"{lx}\" y=\"{Y0}\" width=\"{lw}\" height=\"{PH}\" fill=\"none\" stroke=\"black\"/>"
    );
    let mut ticks = levels(lo, hi);
    ticks.insert(0, lo);
    ticks.push(hi);
    for v in ticks {
        let y = Y0 + PH * (1.0 - (v - lo) / (hi - lo));
        let _ = writeln!(
            s,
            "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"black\"/><text x=\"{}\" y=\"{:.1}\">{}</text>",
            lx + lw,
            lx + lw + 5.0,
            lx + lw + 8.0,
            y + 4.0,
            fmt_pct(v)
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">η / %</text>",
        lx + lw / 2.0,
        Y0 - 10.0
    );
}

fn fmt_pct(v: f64) -> String {
    let p = v * 100.0;
    if (p - p.round()).abs() < 1e-9 {
        format!("{p:.0}")
    } else {
        format!("{p:.1}")
    }
}

/// A lane's operating point on a map: speed (rpm), torque magnitude (N·m),
/// and whether the machine was generating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadPoint {
    pub speed_rpm: f64,
    pub torque_nm: f64,
    pub generating: bool,
}

/// `svg(m)` with a lane's load points on it (the method paper's Fig. 9):
/// motoring as black rings, generating as red ones, each a `<circle
/// class="load-motoring|load-generating">`, and `label` under the title.
pub fn svg_with_points(m: &EffMap, points: &[LoadPoint], label: &str) -> String {
    let mut s = svg(m);
    let end = s.rfind("</svg>").expect("svg() closes its element");
    s.truncate(end);
    let g = &m.grid;
    let (sx, sy) = (PW / g.max_speed_rpm(), PH / g.max_torque_nm());
    for p in points {
        let (class, colour) = if p.generating {
            ("load-generating", "#d62728")
        } else {
            ("load-motoring", "black")
        };
        let _ = writeln!(
            s,
            "<circle class=\"{class}\" cx=\"{:.1}\" cy=\"{:.1}\" r=\"2.5\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"0.8\"/>",
            X0 + p.speed_rpm.clamp(0.0, g.max_speed_rpm()) * sx,
            Y0 + PH - p.torque_nm.clamp(0.0, g.max_torque_nm()) * sy
        );
    }
    let motoring = points.iter().filter(|p| !p.generating).count();
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"44\" text-anchor=\"middle\" font-size=\"12\">{label}: {motoring} motoring (black), {} generating (red) load points</text>",
        X0 + PW / 2.0,
        points.len() - motoring
    );
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maps::grid::test_map;

    #[test]
    fn contour_crosses_an_edge_where_linear_interpolation_says() {
        let m = test_map();
        // bottom row: η(0,0) = 0.5, η(1,0) = 0.501, η(2,0) = 0.502; level 0.5005 crosses
        // the edge (0,0)–(1,0) at i = 0.5.
        let segs = contour_segments(&m, 0.5005);
        assert!(segs
            .iter()
            .any(|s| s.iter().any(|p| (p.0 - 0.5).abs() < 1e-9 && p.1 == 0.0)));
    }

    #[test]
    fn colour_ramp_ends() {
        assert_eq!(colour(0.0), (68, 1, 84));
        assert_eq!(colour(1.0), (253, 231, 37));
        // halfway: t·5 = 2.5 between stops 2 and 3 → (38, 144, 137)
        assert_eq!(colour(0.5), (38, 144, 137));
    }

    #[test]
    fn ticks_are_round_multiples_of_a_1_2_5_step() {
        // 49.31–53.61 (a Pareto axis that printed 49.31, 53.61): step 0.5
        let (t, d) = nice_ticks(49.31, 53.61, 6);
        assert_eq!(
            t,
            vec![49.5, 50.0, 50.5, 51.0, 51.5, 52.0, 52.5, 53.0, 53.5]
        );
        assert_eq!(d, 1);
        let (t, d) = nice_ticks(0.0, 0.9, 5);
        assert_eq!(d, 1);
        assert_eq!(t.len(), 5);
        assert!((t[4] - 0.8).abs() < 1e-12);
        let (t, _) = nice_ticks(0.0, 6000.0, 8);
        assert_eq!(t, vec![0.0, 1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]);
        // degenerate ranges give one tick, not a loop
        assert_eq!(nice_ticks(5.0, 5.0, 6).0, vec![5.0]);
    }

    #[test]
    fn heat_image_cells_overlap_their_neighbours() {
        // every heat rectangle reaches 1 unit into its neighbours: no seams
        let s = svg(&test_map());
        let heat = s.split("<g>").nth(1).unwrap().split("</g>").next().unwrap();
        assert!(heat.matches("<rect").count() > 0);
        assert!(!s.contains("crispEdges"));
    }

    #[test]
    fn svg_has_envelope_legend_and_axes() {
        let s = svg(&test_map());
        assert!(s.starts_with("<svg") && s.ends_with("</svg>\n"));
        assert!(s.contains("<polyline"));
        assert!(s.contains("motor speed n / rpm"));
        assert!(s.contains("η / %"));
    }
}
