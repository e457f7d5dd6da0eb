//! Time-series panels as SVG (hand-written, like pareto.svg and the map plots):
//! stacked panels over one shared x axis, each with its y label and unit, a
//! legend of its series, and round ticks (`maps::plot::nice_ticks`).

use crate::maps::plot::nice_ticks;
use std::fmt::Write as _;

/// One line of a panel.
pub struct Series {
    pub name: String,
    pub colour: &'static str,
    pub values: Vec<f64>,
}

/// One panel: its y-axis label (with unit) and its lines.
pub struct Panel {
    pub y_label: String,
    pub series: Vec<Series>,
}

/// Text made safe for SVG and HTML content and attributes.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The opening of every plot of the project: the element, a white page and a
/// centred title (escaped).
pub fn svg_start(w: f64, h: f64, title: &str) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        w / 2.0,
        escape(title)
    )
}

/// Closes an SVG whose plot has nothing to show with `message` in its middle.
pub fn svg_placeholder(mut out: String, w: f64, h: f64, message: &str) -> String {
    let _ = writeln!(
        out,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text></svg>",
        w / 2.0,
        h / 2.0,
        escape(message)
    );
    out
}

// Layout of the stacked panels, px: width, left and right margins, top
// margin, panel height, gap between panels, bottom margin.
const PANEL_W: f64 = 900.0;
const ML: f64 = 80.0;
const MR: f64 = 170.0;
const MT: f64 = 40.0;
const PANEL_H: f64 = 150.0;
const GAP: f64 = 30.0;
const MB: f64 = 50.0;

/// Smallest and largest finite value (∞, −∞ when none).
fn finite_range(v: &mut dyn Iterator<Item = f64>) -> (f64, f64) {
    v.filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        })
}

/// The x axis shared by the panels: its range and ticks.
struct XAxis {
    x0: f64,
    x1: f64,
    ticks: Vec<f64>,
    decimals: usize,
}

impl XAxis {
    fn px(&self, v: f64) -> f64 {
        ML + (v - self.x0) / (self.x1 - self.x0) * (PANEL_W - ML - MR)
    }
}

/// One panel's y axis: its range (padded) and where it sits.
struct YAxis {
    y0: f64,
    y1: f64,
    top: f64,
    bottom: f64,
}

impl YAxis {
    fn new(p: &Panel, top: f64) -> YAxis {
        let (mut y0, mut y1) =
            finite_range(&mut p.series.iter().flat_map(|s| s.values.iter().copied()));
        // no finite value, or a constant: a band of ±1 around it
        if y0.partial_cmp(&y1) != Some(std::cmp::Ordering::Less) {
            let c = if y0.is_finite() { y0 } else { 0.0 };
            (y0, y1) = (c - 1.0, c + 1.0);
        }
        let pad = 0.05 * (y1 - y0);
        YAxis {
            y0: y0 - pad,
            y1: y1 + pad,
            top,
            bottom: top + PANEL_H,
        }
    }

    fn py(&self, v: f64) -> f64 {
        self.bottom - (v - self.y0) / (self.y1 - self.y0) * PANEL_H
    }
}

/// The panels stacked over `x` (one value per sample), `x_label` under the last.
/// Each series is a `<polyline>` with a `data-series` attribute naming it, so
/// a reader (or a test) can find it; non-finite values break the line.
pub fn panels_svg(title: &str, x_label: &str, x: &[f64], panels: &[Panel]) -> String {
    let (w, ml, mr) = (PANEL_W, ML, MR);
    let h = MT + panels.len() as f64 * (PANEL_H + GAP) - GAP + MB;
    let mut out = svg_start(w, h, title);
    let (x0, x1) = finite_range(&mut x.iter().copied());
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
    let (ticks, decimals) = nice_ticks(x0, x1, 8);
    let xa = XAxis {
        x0,
        x1,
        ticks,
        decimals,
    };
    for (k, p) in panels.iter().enumerate() {
        let ya = YAxis::new(p, MT + k as f64 * (PANEL_H + GAP));
        panel_axes(&mut out, p, &xa, &ya, k + 1 == panels.len());
        for (n, s) in p.series.iter().enumerate() {
            series(&mut out, n, s, x, &xa, &ya);
        }
    }
    let _ = writeln!(
        out,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
        (ml + w - mr) / 2.0,
        h - 12.0,
        escape(x_label)
    );
    out.push_str("</svg>\n");
    out
}

/// A panel's frame, ticks (x tick labels on the `last` panel only) and y label.
fn panel_axes(out: &mut String, p: &Panel, xa: &XAxis, ya: &YAxis, last: bool) {
    let (w, ml, mr) = (PANEL_W, ML, MR);
    let (top, bottom) = (ya.top, ya.bottom);
    let _ = writeln!(
        out,
        "<g stroke=\"#444\"><line x1=\"{ml}\" y1=\"{bottom}\" x2=\"{}\" y2=\"{bottom}\"/><line x1=\"{ml}\" y1=\"{top}\" x2=\"{ml}\" y2=\"{bottom}\"/></g>",
        w - mr
    );
    let (yt, yd) = nice_ticks(ya.y0, ya.y1, 4);
    for v in yt {
        let _ = writeln!(
            out,
            "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{ml}\" y2=\"{y:.1}\" stroke=\"#444\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{v:.yd$}</text>",
            ml - 5.0,
            ml - 7.0,
            ya.py(v) + 4.0,
            y = ya.py(v)
        );
    }
    let xd = xa.decimals;
    for &v in &xa.ticks {
        let _ = writeln!(
            out,
            "<line x1=\"{x:.1}\" y1=\"{bottom}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#444\"/>",
            bottom + 4.0,
            x = xa.px(v)
        );
        if last {
            let _ = writeln!(
                out,
                "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{v:.xd$}</text>",
                xa.px(v),
                bottom + 17.0
            );
        }
    }
    let _ = writeln!(
        out,
        "<text transform=\"translate(18 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
        (top + bottom) / 2.0,
        escape(&p.y_label)
    );
}

/// Series `n` of a panel: its polylines and its legend entry.
fn series(out: &mut String, n: usize, s: &Series, x: &[f64], xa: &XAxis, ya: &YAxis) {
    let (w, mr) = (PANEL_W, MR);
    let mut lines: Vec<Vec<String>> = vec![Vec::new()];
    for (xv, yv) in x.iter().zip(&s.values) {
        if xv.is_finite() && yv.is_finite() {
            lines.last_mut().expect("one line").push(format!(
                "{:.1},{:.1}",
                xa.px(*xv),
                ya.py(*yv)
            ));
        } else if !lines.last().expect("one line").is_empty() {
            lines.push(Vec::new());
        }
    }
    for l in lines.iter().filter(|l| !l.is_empty()) {
        let _ = writeln!(
            out,
            "<polyline data-series=\"{}\" points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.2\"/>",
            escape(&s.name),
            l.join(" "),
            s.colour
        );
    }
    let ly = ya.top + 12.0 + 15.0 * n as f64;
    let _ = writeln!(
        out,
        "<rect x=\"{}\" y=\"{}\" width=\"10\" height=\"3\" fill=\"{}\"/><text x=\"{}\" y=\"{}\">{}</text>",
        w - mr + 10.0,
        ly - 4.0,
        s.colour,
        w - mr + 25.0,
        ly,
        escape(&s.name)
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_hold_their_series_and_labels() {
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let svg = panels_svg(
            "t",
            "distance (m)",
            &x,
            &[
                Panel {
                    y_label: "speed (km/h)".into(),
                    series: vec![
                        Series {
                            name: "target".into(),
                            colour: "black",
                            values: x.iter().map(|v| v * 0.1).collect(),
                        },
                        Series {
                            name: "actual".into(),
                            colour: "red",
                            values: x
                                .iter()
                                .map(|v| if *v == 10.0 { f64::NAN } else { v * 0.09 })
                                .collect(),
                        },
                    ],
                },
                Panel {
                    y_label: "throttle (%)".into(),
                    series: vec![Series {
                        name: "throttle".into(),
                        colour: "blue",
                        values: vec![50.0; 50],
                    }],
                },
            ],
        );
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        for s in ["speed (km/h)", "throttle (%)", "distance (m)"] {
            assert!(svg.contains(s), "{s}");
        }
        assert_eq!(svg.matches("data-series=\"target\"").count(), 1);
        // the NaN breaks "actual" into two lines
        assert_eq!(svg.matches("data-series=\"actual\"").count(), 2);
        assert_eq!(svg.matches("data-series=\"throttle\"").count(), 1);
    }
}
