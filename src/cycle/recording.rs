//! The recorded-cycle format (MODEL.md §5): one CSV of 10 Hz tractor signals
//! (SAE J1939 / ISO 11783 names, units in the column names) plus a TOML
//! sidecar `<stem>.toml` with the operation's metadata. The importer checks
//! every value as it reads and refuses a cycle with any problem, naming the
//! file, the 1-based data row, the column and the value.

use crate::error::{Error, Result};
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The recorded columns, in file order (MODEL.md §5). Extra columns are ignored.
pub const COLUMNS: [&str; 11] = [
    "time_s",
    "engine_speed_rpm",
    "engine_ref_torque_nm",
    "engine_torque_pct",
    "ground_speed_kmh",
    "wheel_speed_kmh",
    "distance_m",
    "rear_draft_kn",
    "pto_speed_rpm",
    "hitch_in_work",
    "altitude_m",
];

/// Plausible ranges (inclusive) the importer accepts.
pub const SPEED_RANGE_KMH: (f64, f64) = (0.0, 60.0);
pub const DRAFT_RANGE_KN: (f64, f64) = (-50.0, 200.0);
pub const TORQUE_RANGE_PCT: (f64, f64) = (0.0, 110.0);
pub const ALTITUDE_RANGE_M: (f64, f64) = (-500.0, 9000.0);

/// Sidecar metadata of one cycle (`<stem>.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CycleMeta {
    /// Operation key, e.g. "tillage": lower-case letters, digits and '_'.
    pub operation: String,
    #[serde(default)]
    pub description: String,
    /// Implement working width; absent where no area is worked (transport).
    #[serde(default)]
    pub width_m: Option<f64>,
    pub cone_index_kpa: f64,
    /// Share of this operation's time in the reference mix, 0..1.
    pub time_share: f64,
    /// Mass of a towed trailer; when present the draft is computed from it.
    #[serde(default)]
    pub trailer_mass_kg: Option<f64>,
    /// Where the recording comes from.
    #[serde(default)]
    pub source: String,
}

/// One 10 Hz sample; fields as the columns of [`COLUMNS`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub time_s: f64,
    pub engine_speed_rpm: f64,
    pub engine_ref_torque_nm: f64,
    pub engine_torque_pct: f64,
    pub ground_speed_kmh: f64,
    pub wheel_speed_kmh: f64,
    pub distance_m: f64,
    pub rear_draft_kn: f64,
    pub pto_speed_rpm: f64,
    pub hitch_in_work: bool,
    pub altitude_m: f64,
}

/// A validated recording: its samples and sidecar.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The CSV file it was read from (or the name it was given).
    pub csv_file: PathBuf,
    pub meta: CycleMeta,
    pub samples: Vec<Sample>,
}

impl Recording {
    pub fn duration_s(&self) -> f64 {
        self.samples.last().unwrap().time_s - self.samples[0].time_s
    }
    pub fn distance_m(&self) -> f64 {
        self.samples.last().unwrap().distance_m - self.samples[0].distance_m
    }
}

/// The sidecar path of a cycle CSV: same stem, `.toml`.
pub fn sidecar_path(csv_path: &Path) -> PathBuf {
    csv_path.with_extension("toml")
}

/// Reads `csv_path` and its sidecar `<stem>.toml`, validating both.
pub fn load(csv_path: &Path) -> Result<Recording> {
    let toml_path = sidecar_path(csv_path);
    let csv_text = std::fs::read_to_string(csv_path).map_err(|e| Error::io(csv_path, e))?;
    let toml_text = std::fs::read_to_string(&toml_path).map_err(|e| Error::io(&toml_path, e))?;
    parse(csv_path, &csv_text, &toml_path, &toml_text)
}

/// As [`load`], from text; `name` is the CSV's name used in errors (e.g.
/// "tillage.csv"), the sidecar is reported as the same stem with `.toml`.
pub fn load_from_str(name: &str, csv_text: &str, toml_text: &str) -> Result<Recording> {
    let csv_path = PathBuf::from(name);
    let toml_path = sidecar_path(&csv_path);
    parse(&csv_path, csv_text, &toml_path, toml_text)
}

fn parse(csv_path: &Path, csv_text: &str, toml_path: &Path, toml_text: &str) -> Result<Recording> {
    let meta = parse_meta(toml_path, toml_text)?;
    let samples = parse_samples(csv_path, csv_text)?;
    Ok(Recording {
        csv_file: csv_path.to_path_buf(),
        meta,
        samples,
    })
}

/// Line (1-based) of `key = ...` in a TOML text, 0 if not found.
fn key_line(text: &str, key: &str) -> usize {
    text.lines()
        .position(|l| {
            let l = l.trim_start();
            l.strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map_or(0, |i| i + 1)
}

/// Parses and range-checks a sidecar. Errors use the TOML line as the row.
pub fn parse_meta(path: &Path, text: &str) -> Result<CycleMeta> {
    let meta: CycleMeta = toml::from_str(text).map_err(|e| {
        let line = e.span().map_or(0, |s| {
            text[..s.start.min(text.len())].lines().count().max(1)
        });
        let value = text
            .lines()
            .nth(line.saturating_sub(1))
            .unwrap_or("")
            .trim();
        Error::input(path, line, "sidecar", value, e.message().to_string())
    })?;
    let bad = |key: &str, value: &dyn std::fmt::Display, reason: &str| {
        Error::input(path, key_line(text, key), key, value, reason)
    };
    let op = &meta.operation;
    if op.is_empty()
        || !op
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
    {
        return Err(bad(
            "operation",
            op,
            "must be non-empty lower-case letters, digits or '_'",
        ));
    }
    if let Some(w) = meta.width_m {
        if !(w.is_finite() && w > 0.0) {
            return Err(bad("width_m", &w, "must be > 0 (omit it for transport)"));
        }
    }
    let ci = meta.cone_index_kpa;
    if !(ci.is_finite() && ci > 0.0) {
        return Err(bad("cone_index_kpa", &ci, "must be > 0"));
    }
    let share = meta.time_share;
    if !(0.0..=1.0).contains(&share) {
        return Err(bad("time_share", &share, "must lie in [0, 1]"));
    }
    if let Some(m) = meta.trailer_mass_kg {
        if !(m.is_finite() && m > 0.0) {
            return Err(bad("trailer_mass_kg", &m, "must be > 0"));
        }
    }
    Ok(meta)
}

/// Parses and checks the CSV samples (see the module docs for the rules).
pub fn parse_samples(path: &Path, text: &str) -> Result<Vec<Sample>> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header_err = |e: csv::Error| Error::input(path, 0, "header", "", e.to_string());
    let headers = rdr.headers().map_err(header_err)?.clone();
    let header_line = headers.iter().collect::<Vec<_>>().join(",");
    let mut idx = [0usize; 11];
    for (k, name) in COLUMNS.iter().enumerate() {
        idx[k] = headers.iter().position(|h| h == *name).ok_or_else(|| {
            Error::input(
                path,
                0,
                *name,
                &header_line,
                "required column missing from the header",
            )
        })?;
    }
    let mut samples: Vec<Sample> = Vec::new();
    for (i, record) in rdr.records().enumerate() {
        let row = i + 1;
        let record = record.map_err(|e| Error::input(path, row, "record", "", e.to_string()))?;
        let mut v = [0.0f64; 11];
        for k in 0..11 {
            let raw = record.get(idx[k]).unwrap_or("");
            let x: f64 = raw
                .parse()
                .map_err(|_| Error::input(path, row, COLUMNS[k], raw, "not a number"))?;
            if !x.is_finite() {
                return Err(Error::input(path, row, COLUMNS[k], raw, "not finite"));
            }
            v[k] = x;
        }
        let s = Sample {
            time_s: v[0],
            engine_speed_rpm: v[1],
            engine_ref_torque_nm: v[2],
            engine_torque_pct: v[3],
            ground_speed_kmh: v[4],
            wheel_speed_kmh: v[5],
            distance_m: v[6],
            rear_draft_kn: v[7],
            pto_speed_rpm: v[8],
            hitch_in_work: v[9] == 1.0,
            altitude_m: v[10],
        };
        let out = |k: usize, reason: &str| {
            Error::input(
                path,
                row,
                COLUMNS[k],
                record.get(idx[k]).unwrap_or(""),
                reason,
            )
        };
        let within = |x: f64, (lo, hi): (f64, f64)| (lo..=hi).contains(&x);
        if let Some(prev) = samples.last() {
            if s.time_s <= prev.time_s {
                return Err(out(0, "time must increase strictly"));
            }
            if s.distance_m < prev.distance_m {
                return Err(out(6, "distance must not decrease"));
            }
        }
        if s.engine_speed_rpm < 0.0 {
            return Err(out(1, "engine speed must be >= 0 rpm"));
        }
        if s.engine_ref_torque_nm <= 0.0 {
            return Err(out(2, "engine reference torque must be > 0 N·m"));
        }
        if !within(s.engine_torque_pct, TORQUE_RANGE_PCT) {
            return Err(out(3, "engine torque must lie in 0..110 %"));
        }
        if !within(s.ground_speed_kmh, SPEED_RANGE_KMH) {
            return Err(out(4, "speed must lie in 0..60 km/h"));
        }
        if !within(s.wheel_speed_kmh, SPEED_RANGE_KMH) {
            return Err(out(5, "speed must lie in 0..60 km/h"));
        }
        if !within(s.rear_draft_kn, DRAFT_RANGE_KN) {
            return Err(out(7, "draft must lie in -50..200 kN"));
        }
        if s.pto_speed_rpm < 0.0 {
            return Err(out(8, "PTO speed must be >= 0 rpm"));
        }
        if v[9] != 0.0 && v[9] != 1.0 {
            return Err(out(9, "hitch in-work must be 0 or 1"));
        }
        if !within(s.altitude_m, ALTITUDE_RANGE_M) {
            return Err(out(10, "altitude must lie in -500..9000 m"));
        }
        samples.push(s);
    }
    if samples.len() < 2 {
        return Err(Error::input(
            path,
            samples.len(),
            "time_s",
            samples.len(),
            "a cycle needs at least 2 samples",
        ));
    }
    let (first, last) = (samples[0], samples[samples.len() - 1]);
    if last.distance_m <= first.distance_m {
        return Err(Error::input(
            path,
            samples.len(),
            "distance_m",
            last.distance_m,
            "the cycle covers no distance",
        ));
    }
    Ok(samples)
}

/// The CSV text of samples with fixed precision per column, so that the same
/// numbers always give the same bytes (and re-reading gives the same numbers).
pub fn samples_to_csv(samples: &[Sample]) -> String {
    let mut out = COLUMNS.join(",");
    out.push('\n');
    for s in samples {
        writeln!(
            out,
            "{:.1},{:.1},{:.0},{:.3},{:.4},{:.4},{:.3},{:.4},{:.1},{},{:.3}",
            s.time_s,
            s.engine_speed_rpm,
            s.engine_ref_torque_nm,
            s.engine_torque_pct,
            s.ground_speed_kmh,
            s.wheel_speed_kmh,
            s.distance_m,
            s.rear_draft_kn,
            s.pto_speed_rpm,
            u8::from(s.hitch_in_work),
            s.altitude_m,
        )
        .unwrap();
    }
    out
}

/// The sidecar text of `meta`, fields in a fixed order.
pub fn meta_to_toml(meta: &CycleMeta) -> String {
    let q = |s: &str| format!("{:?}", s);
    let mut out = String::new();
    writeln!(out, "operation = {}", q(&meta.operation)).unwrap();
    writeln!(out, "description = {}", q(&meta.description)).unwrap();
    if let Some(w) = meta.width_m {
        writeln!(out, "width_m = {w:?}").unwrap();
    }
    writeln!(out, "cone_index_kpa = {:?}", meta.cone_index_kpa).unwrap();
    writeln!(out, "time_share = {:?}", meta.time_share).unwrap();
    if let Some(m) = meta.trailer_mass_kg {
        writeln!(out, "trailer_mass_kg = {m:?}").unwrap();
    }
    writeln!(out, "source = {}", q(&meta.source)).unwrap();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOML: &str =
        "operation = \"tillage\"\ncone_index_kpa = 900.0\ntime_share = 0.45\nwidth_m = 3.0\n";

    fn csv_text() -> String {
        let mut s = COLUMNS.join(",") + ",extra\n";
        s += "0.0,1900.0,600,50.000,10.0000,11.0000,0.000,17.0000,0.0,1,100.000,x\n";
        s += "0.1,1900.0,600,50.000,10.0000,11.0000,0.278,17.0000,0.0,1,100.001,y\n";
        s
    }

    #[test]
    fn reads_a_valid_cycle_and_ignores_extra_columns() {
        let r = load_from_str("t.csv", &csv_text(), TOML).unwrap();
        assert_eq!(r.samples.len(), 2);
        assert_eq!(r.samples[1].distance_m, 0.278);
        assert!(r.samples[1].hitch_in_work);
        assert_eq!(r.meta.width_m, Some(3.0));
        assert_eq!(r.meta.trailer_mass_kg, None);
        // writing and re-reading gives the same numbers
        let again = load_from_str("t.csv", &samples_to_csv(&r.samples), &meta_to_toml(&r.meta));
        assert_eq!(again.unwrap().samples, r.samples);
    }

    #[test]
    fn key_line_finds_the_key() {
        assert_eq!(key_line(TOML, "time_share"), 3);
        assert_eq!(key_line(TOML, "trailer_mass_kg"), 0);
    }
}
