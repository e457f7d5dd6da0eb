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

/// The panels stacked over `x` (one value per sample), `x_label` under the last.
/// Each series is a `<polyline>` with a `data-series` attribute naming it, so
/// a reader (or a test) can find it; non-finite values break the line.
pub fn panels_svg(title: &str, x_label: &str, x: &[f64], panels: &[Panel]) -> String {
    let (w, ml, mr, mt, ph, gap, mb) = (900.0, 80.0, 170.0, 40.0, 150.0, 30.0, 50.0);
    let h = mt + panels.len() as f64 * (ph + gap) - gap + mb;
    let mut out = svg_start(w, h, title);
    let finite = |v: &mut dyn Iterator<Item = f64>| {
        v.filter(|x| x.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            })
    };
    let (x0, x1) = finite(&mut x.iter().copied());
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
    let px = |v: f64| ml + (v - x0) / (x1 - x0) * (w - ml - mr);
    let (xt, xd) = nice_ticks(x0, x1, 8);
    for (k, p) in panels.iter().enumerate() {
        let top = mt + k as f64 * (ph + gap);
        let bottom = top + ph;
        let (mut y0, mut y1) = finite(&mut p.series.iter().flat_map(|s| s.values.iter().copied()));
        // no finite value, or a constant: a band of ±1 around it
        if y0.partial_cmp(&y1) != Some(std::cmp::Ordering::Less) {
            let c = if y0.is_finite() { y0 } else { 0.0 };
            (y0, y1) = (c - 1.0, c + 1.0);
        }
        let pad = 0.05 * (y1 - y0);
        let (y0, y1) = (y0 - pad, y1 + pad);
        let py = |v: f64| bottom - (v - y0) / (y1 - y0) * ph;
        let _ = writeln!(
            out,
            "<g stroke=\"#444\"><line x1=\"{ml}\" y1=\"{bottom}\" x2=\"{}\" y2=\"{bottom}\"/><line x1=\"{ml}\" y1=\"{top}\" x2=\"{ml}\" y2=\"{bottom}\"/></g>",
            w - mr
        );
        let (yt, yd) = nice_ticks(y0, y1, 4);
        for v in yt {
            let _ = writeln!(
                out,
                "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{ml}\" y2=\"{y:.1}\" stroke=\"#444\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{v:.yd$}</text>",
                ml - 5.0,
                ml - 7.0,
                py(v) + 4.0,
                y = py(v)
            );
        }
        for &v in &xt {
            let _ = writeln!(
                out,
                "<line x1=\"{x:.1}\" y1=\"{bottom}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#444\"/>",
                bottom + 4.0,
                x = px(v)
            );
            if k + 1 == panels.len() {
                let _ = writeln!(
                    out,
                    "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{v:.xd$}</text>",
                    px(v),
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
        for (n, s) in p.series.iter().enumerate() {
            let mut lines: Vec<Vec<String>> = vec![Vec::new()];
            for (xv, yv) in x.iter().zip(&s.values) {
                if xv.is_finite() && yv.is_finite() {
                    lines.last_mut().expect("one line").push(format!(
                        "{:.1},{:.1}",
                        px(*xv),
                        py(*yv)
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
            let ly = top + 12.0 + 15.0 * n as f64;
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
