//! Raw lane results as CSV (`lanes.csv` of a shard, the chunks of a
//! checkpoint): one row per (candidate, cycle) with every `LaneMetrics` field
//! in Rust's shortest round-trip float text, so reading a file back gives the
//! same bits and a merge or a resume builds the very table a single run
//! builds. Pareto rank and crowding are not stored: they depend on all
//! candidates and are computed after the merge.

use crate::error::{Error, Result};
use crate::model::metrics::{HybridMetrics, LaneMetrics, HYBRID_FIELDS};
use std::path::Path;

/// Columns after `candidate_id` and `cycle`, before the hybrid figures.
pub const METRIC_COLUMNS: [&str; 22] = [
    "energy_kwh",
    "traction_kwh",
    "regen_kwh",
    "pto_kwh",
    "aux_kwh",
    "friction_brake_kwh",
    "wheel_kwh",
    "productive_kwh",
    "slip_control_kwh",
    "time_s",
    "distance_m",
    "mean_throttle_pct",
    "full_throttle_s",
    "stall_s",
    "slip_control_s",
    "rms_speed_error_kmh",
    "mean_slip_fl",
    "mean_slip_fr",
    "mean_slip_rl",
    "mean_slip_rr",
    "envelope_clamps",
    "completed",
];

/// Every column after `candidate_id` and `cycle`: the metrics, the hybrid
/// figures, and `end` (a row ends with this marker so a row cut short is seen
/// as such).
pub fn columns() -> Vec<&'static str> {
    let mut c: Vec<&'static str> = METRIC_COLUMNS.to_vec();
    c.extend(HybridMetrics::default().fields().map(|f| f.0));
    c.push("end");
    c
}

/// One lane: candidate id, cycle name, metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct LaneRow {
    pub candidate_id: usize,
    pub cycle: String,
    pub metrics: LaneMetrics,
}

pub fn header() -> String {
    let mut h = vec!["candidate_id", "cycle"];
    h.extend(columns());
    h.join(",")
}

/// The CSV text of `rows` (header first, "\n" line ends).
pub fn to_csv(rows: &[LaneRow]) -> String {
    let mut s = header();
    s.push('\n');
    for r in rows {
        let m = &r.metrics;
        let f = [
            m.energy_kwh,
            m.traction_kwh,
            m.regen_kwh,
            m.pto_kwh,
            m.aux_kwh,
            m.friction_brake_kwh,
            m.wheel_kwh,
            m.productive_kwh,
            m.slip_control_kwh,
            m.time_s,
            m.distance_m,
            m.mean_throttle_pct,
            m.full_throttle_s,
            m.stall_s,
            m.slip_control_s,
            m.rms_speed_error_kmh,
            m.mean_slip[0],
            m.mean_slip[1],
            m.mean_slip[2],
            m.mean_slip[3],
        ];
        s.push_str(&r.candidate_id.to_string());
        s.push(',');
        s.push_str(&r.cycle);
        for v in f {
            s.push(',');
            s.push_str(&v.to_string());
        }
        s.push_str(&format!(",{},{}", m.envelope_clamps, m.completed));
        for (_, v) in m.hybrid.fields() {
            s.push(',');
            s.push_str(&v.to_string());
        }
        s.push_str(",end\n");
    }
    s
}

/// Reads rows written by [`to_csv`]; a malformed or cut-short row is an
/// `Input` error naming the file, row and column.
pub fn parse(path: &Path, text: &str) -> Result<Vec<LaneRow>> {
    let mut lines = text.split('\n');
    let head = lines.next().unwrap_or_default();
    if head != header() {
        return Err(Error::input(
            path,
            0,
            "header",
            head.chars().take(60).collect::<String>(),
            "not a lanes file of this program version (header differs)",
        ));
    }
    if !text.ends_with('\n') {
        return Err(Error::input(
            path,
            text.lines().count().saturating_sub(1),
            "(file)",
            "",
            "the file does not end with a line break: truncated",
        ));
    }
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.is_empty() {
            continue; // the final line break
        }
        out.push(parse_row(path, i + 1, line)?);
    }
    Ok(out)
}

/// One data line (`row`, 1-based after the header).
fn parse_row(path: &Path, row: usize, line: &str) -> Result<LaneRow> {
    let f: Vec<&str> = line.split(',').collect();
    let cols = columns();
    let n = 2 + cols.len();
    if f.len() != n || f[n - 1] != "end" {
        return Err(Error::input(
            path,
            row,
            "(row)",
            format!("{} fields", f.len()),
            format!("expected {n} fields ending with 'end': the row is cut short or malformed"),
        ));
    }
    let col = |k: usize| -> &str {
        if k < 2 {
            ["candidate_id", "cycle"][k]
        } else {
            cols[k - 2]
        }
    };
    let num = |k: usize| -> Result<f64> {
        f[k].parse::<f64>()
            .map_err(|_| Error::input(path, row, col(k), f[k], "not a number"))
    };
    let candidate_id = f[0]
        .parse::<usize>()
        .map_err(|_| Error::input(path, row, "candidate_id", f[0], "not a candidate id"))?;
    let mut v = [0.0; 20];
    for (k, slot) in v.iter_mut().enumerate() {
        *slot = num(k + 2)?;
    }
    let envelope_clamps = f[22]
        .parse::<u64>()
        .map_err(|_| Error::input(path, row, "envelope_clamps", f[22], "not a count"))?;
    let mut hv = [0.0; HYBRID_FIELDS];
    for (k, slot) in hv.iter_mut().enumerate() {
        *slot = num(24 + k)?;
    }
    let completed = match f[23] {
        "true" => true,
        "false" => false,
        other => {
            return Err(Error::input(
                path,
                row,
                "completed",
                other,
                "expected true or false",
            ))
        }
    };
    Ok(LaneRow {
        candidate_id,
        cycle: f[1].to_string(),
        metrics: metrics_from(&v, envelope_clamps, completed, &hv),
    })
}

/// The metrics of a row from its numbers, in [`columns`] order.
fn metrics_from(
    v: &[f64; 20],
    envelope_clamps: u64,
    completed: bool,
    hv: &[f64; HYBRID_FIELDS],
) -> LaneMetrics {
    LaneMetrics {
        energy_kwh: v[0],
        traction_kwh: v[1],
        regen_kwh: v[2],
        pto_kwh: v[3],
        aux_kwh: v[4],
        friction_brake_kwh: v[5],
        wheel_kwh: v[6],
        productive_kwh: v[7],
        slip_control_kwh: v[8],
        time_s: v[9],
        distance_m: v[10],
        mean_throttle_pct: v[11],
        full_throttle_s: v[12],
        stall_s: v[13],
        slip_control_s: v[14],
        rms_speed_error_kmh: v[15],
        mean_slip: [v[16], v[17], v[18], v[19]],
        envelope_clamps,
        completed,
        hybrid: HybridMetrics::from_values(hv),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tractor_hybrid() -> HybridMetrics {
        let mut v = [0.0; HYBRID_FIELDS];
        for (k, x) in v.iter_mut().enumerate() {
            *x = 1.0 / (k as f64 + 3.0);
        }
        HybridMetrics::from_values(&v)
    }

    #[test]
    fn rows_read_back_bit_for_bit() {
        let m = LaneMetrics {
            energy_kwh: 0.1 + 0.2,
            traction_kwh: -0.0,
            regen_kwh: f64::INFINITY,
            pto_kwh: 1e-300,
            mean_slip: [0.1, 0.2, 1.0 / 3.0, 7e22],
            envelope_clamps: 12,
            completed: true,
            hybrid: tractor_hybrid(),
            ..Default::default()
        };
        let rows = vec![LaneRow {
            candidate_id: 7,
            cycle: "tillage".into(),
            metrics: m,
        }];
        let text = to_csv(&rows);
        let back = parse(Path::new("x.csv"), &text).unwrap();
        assert_eq!(back, rows);
        assert_eq!(back[0].metrics.traction_kwh.to_bits(), (-0.0f64).to_bits());
        let cut = &text[..text.len() - 6];
        assert!(parse(Path::new("x.csv"), cut).is_err());
        let cut = format!("{}\n", &text[..text.len() - 6]);
        let e = parse(Path::new("x.csv"), &cut).unwrap_err().to_string();
        assert!(e.contains("row 1") && e.contains("cut short"), "{e}");
    }
}
