//! The recorded-cycle format (docs/model.md §5): one CSV of 10 Hz tractor signals
//! (SAE J1939 / ISO 11783 names, units in the column names) plus a TOML
//! sidecar `<stem>.toml` with the operation's metadata. The importer checks
//! every value against the plausibility limits of [`super::limits`] and
//! refuses a cycle with any problem, naming the file, the 1-based data row,
//! the column, the value and the limit.

use super::limits::{check_sample, check_series, Cells, Limits};
use crate::error::{fmt_num, utf8_text, Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The recorded columns, in file order (docs/model.md §5). Extra columns are ignored.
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
    /// Plausibility limits relaxed for this recording (`[limits]`, keys of
    /// [`super::limits::LIMITS`]).
    #[serde(default)]
    pub limits: BTreeMap<String, f64>,
    /// How an importer made the cycle (`cycles from-can`, `from-tum`):
    /// informational, nothing reads it.
    #[serde(default)]
    pub import: Option<toml::Table>,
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

/// A validated recording: its samples, sidecar and the limits it passed.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The CSV file it was read from (or the name it was given).
    pub csv_file: PathBuf,
    pub meta: CycleMeta,
    pub samples: Vec<Sample>,
    /// The table's limits with the sidecar's `[limits]` applied.
    pub limits: Limits,
}

impl Recording {
    pub fn duration_s(&self) -> f64 {
        self.samples.last().unwrap().time_s - self.samples[0].time_s
    }
    pub fn distance_m(&self) -> f64 {
        self.samples.last().unwrap().distance_m - self.samples[0].distance_m
    }
    /// The limits this recording's sidecar relaxed, one line each, e.g.
    /// "engine_speed_rpm_max = 4000 rpm (default 3000 rpm)"; empty when none.
    pub fn relaxed_limits(&self) -> Vec<String> {
        self.limits.relaxed()
    }
}

/// The sidecar path of a cycle CSV: same stem, `.toml`.
pub fn sidecar_path(csv_path: &Path) -> PathBuf {
    csv_path.with_extension("toml")
}

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// Reads `csv_path` and its sidecar `<stem>.toml`, validating both.
pub fn load(csv_path: &Path) -> Result<Recording> {
    let toml_path = sidecar_path(csv_path);
    let csv_bytes = read(csv_path)?;
    let toml_bytes = read(&toml_path)?;
    parse(csv_path, csv_bytes, &toml_path, toml_bytes)
}

/// As [`load`], from text; `name` is the CSV's name used in errors (e.g.
/// "tillage.csv"), the sidecar is reported as the same stem with `.toml`.
pub fn load_from_str(name: &str, csv_text: &str, toml_text: &str) -> Result<Recording> {
    let csv_path = PathBuf::from(name);
    let toml_path = sidecar_path(&csv_path);
    let meta = parse_meta(&toml_path, toml_text)?;
    finish(&csv_path, csv_text, meta, toml_text)
}

/// As [`load_from_str`], from the files' bytes (which must be UTF-8).
pub fn load_from_bytes(name: &str, csv: &[u8], toml: &[u8]) -> Result<Recording> {
    let csv_path = PathBuf::from(name);
    let toml_path = sidecar_path(&csv_path);
    parse(&csv_path, csv.to_vec(), &toml_path, toml.to_vec())
}

fn parse(csv_path: &Path, csv: Vec<u8>, toml_path: &Path, toml: Vec<u8>) -> Result<Recording> {
    let toml = utf8_text(toml_path, toml, false)?;
    let meta = parse_meta(toml_path, &toml)?;
    finish(csv_path, &utf8_text(csv_path, csv, true)?, meta, &toml)
}

fn finish(csv_path: &Path, csv_text: &str, meta: CycleMeta, toml_text: &str) -> Result<Recording> {
    // parse_meta has checked the overrides.
    let limits = Limits::with_overrides(&meta.limits).unwrap_or_default();
    let samples = parse_samples(csv_path, csv_text, &limits)?;
    let rec = Recording {
        csv_file: csv_path.to_path_buf(),
        meta,
        samples,
        limits,
    };
    check_recorded_kwh_per_ha(&rec, toml_text)?;
    Ok(rec)
}

/// The recorded engine's energy over the worked area (width × length): a
/// width far too small for the recording (a unit slip) gives an absurd
/// energy per hectare, refused on the sidecar's `width_m` line.
fn check_recorded_kwh_per_ha(rec: &Recording, toml_text: &str) -> Result<()> {
    use crate::plausible::{range, Q};
    let Some(w) = rec.meta.width_m else {
        return Ok(());
    };
    let p = |s: &Sample| {
        super::preprocess::engine_power_w(
            s.engine_ref_torque_nm,
            s.engine_torque_pct,
            s.engine_speed_rpm,
        )
    };
    let joules: f64 = rec
        .samples
        .windows(2)
        .map(|x| 0.5 * (p(&x[0]) + p(&x[1])) * (x[1].time_s - x[0].time_s))
        .sum();
    let (kwh, ha) = (joules / 3.6e6, w * rec.distance_m() / 1e4);
    let r = range(Q::RecordedKwhPerHa);
    if r.contains(kwh / ha) {
        return Ok(());
    }
    Err(Error::input(
        sidecar_path(&rec.csv_file),
        key_line(toml_text, "width_m"),
        "width_m",
        fmt_num(w),
        format!(
            "the recorded engine gives {kwh:.2} kWh over {} m × {:.1} m = {} ha, {} kWh/ha: \
             the energy per hectare {}; is the width in m?",
            fmt_num(w),
            rec.distance_m(),
            fmt_num(ha),
            fmt_num((kwh / ha).round()),
            r.reason()
        ),
    ))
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
        let t = crate::tomlerr::TomlError::new(text, &e);
        Error::input(path, t.line, "sidecar", t.text, t.message)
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
    use crate::plausible::{check, Q};
    let mut numbers = vec![
        ("cone_index_kpa", Q::ConeIndex, meta.cone_index_kpa),
        ("time_share", Q::TimeShare, meta.time_share),
    ];
    numbers.extend(meta.width_m.map(|w| ("width_m", Q::Width, w)));
    numbers.extend(
        meta.trailer_mass_kg
            .map(|m| ("trailer_mass_kg", Q::TrailerMass, m)),
    );
    for (key, q, v) in numbers {
        if let Err(reason) = check(q, v) {
            let hint = if key == "width_m" {
                " (omit it for transport)"
            } else {
                ""
            };
            return Err(bad(key, &fmt_num(v), &format!("{reason}{hint}")));
        }
    }
    if let Err((key, reason)) = Limits::with_overrides(&meta.limits) {
        let value = meta.limits.get(&key).map_or(String::new(), |&v| fmt_num(v));
        return Err(bad(&key, &value, &format!("[limits] {key}: {reason}")));
    }
    Ok(meta)
}

/// The CSV text and where each data row starts, for the raw cell of a message.
struct Table<'a> {
    text: &'a str,
    idx: [usize; 11],
    starts: Vec<u64>,
}

impl Cells for Table<'_> {
    fn cell(&self, i: usize, column: usize) -> String {
        let Some(&start) = self.starts.get(i) else {
            return String::new();
        };
        let rest = self.text.get(start as usize..).unwrap_or("");
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(rest.as_bytes());
        rdr.records()
            .next()
            .and_then(|r| r.ok())
            .and_then(|r| r.get(self.idx[column]).map(str::to_string))
            .unwrap_or_default()
    }
}

/// Parses and checks the CSV samples against `limits` (see the module docs).
pub fn parse_samples(path: &Path, text: &str, limits: &Limits) -> Result<Vec<Sample>> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header_err = |e: csv::Error| Error::input(path, 0, "header", "", e.to_string());
    let headers = rdr.headers().map_err(header_err)?.clone();
    let idx = column_indices(path, &headers)?;
    let mut samples: Vec<Sample> = Vec::new();
    let mut starts: Vec<u64> = Vec::new();
    let mut record = csv::StringRecord::new();
    loop {
        let row = samples.len() + 1;
        match rdr.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(Error::input(path, row, "record", "", e.to_string())),
        }
        starts.push(record.position().map_or(0, |p| p.byte()));
        samples.push(parse_row(path, row, &record, &idx)?);
    }
    let table = Table { text, idx, starts };
    for (i, s) in samples.iter().enumerate() {
        check_sample(path, i, s, &table, limits)?;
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
    check_series(path, &samples, &table, limits)?;
    Ok(samples)
}

/// The field of each of [`COLUMNS`]; each must be there exactly once.
fn column_indices(path: &Path, headers: &csv::StringRecord) -> Result<[usize; 11]> {
    let header_line = headers.iter().collect::<Vec<_>>().join(",");
    let mut idx = [0usize; 11];
    for (k, name) in COLUMNS.iter().enumerate() {
        let mut at = headers.iter().enumerate().filter(|(_, h)| h == name);
        idx[k] = at.next().map(|(i, _)| i).ok_or_else(|| {
            Error::input(
                path,
                0,
                *name,
                &header_line,
                "required column missing from the header",
            )
        })?;
        if let Some((second, _)) = at.next() {
            return Err(Error::input(
                path,
                0,
                *name,
                &header_line,
                format!(
                    "column given twice (fields {} and {}): which one is meant?",
                    idx[k] + 1,
                    second + 1
                ),
            ));
        }
    }
    Ok(idx)
}

/// One CSV record (data row `row`, 1-based) as a sample.
fn parse_row(
    path: &Path,
    row: usize,
    record: &csv::StringRecord,
    idx: &[usize; 11],
) -> Result<Sample> {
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
    if v[9] != 0.0 && v[9] != 1.0 {
        let raw = record.get(idx[9]).unwrap_or("");
        return Err(Error::input(
            path,
            row,
            COLUMNS[9],
            raw,
            "hitch in-work must be 0 or 1",
        ));
    }
    Ok(Sample {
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
    })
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
    if !meta.limits.is_empty() {
        out.push_str("\n[limits]\n");
        for (k, v) in &meta.limits {
            writeln!(out, "{k} = {v:?}").unwrap();
        }
    }
    if let Some(t) = &meta.import {
        out.push_str("\n[import]\n");
        out.push_str(&toml::to_string(t).expect("a TOML table serializes"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOML: &str =
        "operation = \"tillage\"\ncone_index_kpa = 900.0\ntime_share = 0.45\nwidth_m = 3.0\n";

    /// 12 s at 10 km/h in work, an extra column at the end.
    fn csv_text() -> String {
        let mut s = COLUMNS.join(",") + ",extra\n";
        for k in 0..=120 {
            let (t, x) = (0.1 * k as f64, 10.0 / 36.0 * k as f64);
            s += &format!(
                "{t:.1},1900.0,600,55.000,10.0000,10.8000,{x:.3},17.0000,0.0,1,100.000,x{k}\n"
            );
        }
        s
    }

    #[test]
    fn reads_a_valid_cycle_and_ignores_extra_columns() {
        let r = load_from_str("t.csv", &csv_text(), TOML).unwrap();
        assert_eq!(r.samples.len(), 121);
        assert_eq!(r.samples[1].distance_m, 0.278);
        assert!(r.samples[1].hitch_in_work);
        assert_eq!(r.meta.width_m, Some(3.0));
        assert_eq!(r.meta.trailer_mass_kg, None);
        assert!(r.relaxed_limits().is_empty());
        // writing and re-reading gives the same numbers
        let again = load_from_str("t.csv", &samples_to_csv(&r.samples), &meta_to_toml(&r.meta));
        assert_eq!(again.unwrap().samples, r.samples);
    }

    #[test]
    fn relaxed_limits_round_trip_through_the_sidecar() {
        let toml = format!("{TOML}\n[limits]\nengine_speed_rpm_max = 4000.0\n");
        let r = load_from_str("t.csv", &csv_text(), &toml).unwrap();
        assert_eq!(
            r.relaxed_limits(),
            ["engine_speed_rpm_max = 4000 rpm (default 3000 rpm)"]
        );
        let again = load_from_str("t.csv", &csv_text(), &meta_to_toml(&r.meta)).unwrap();
        assert_eq!(again.limits, r.limits);
    }

    #[test]
    fn key_line_finds_the_key() {
        assert_eq!(key_line(TOML, "time_share"), 3);
        assert_eq!(key_line(TOML, "trailer_mass_kg"), 0);
    }
}
