//! Plausibility limits of a recording (docs/model.md §5; cycles/README.md "Limits"):
//! one table, [`LIMITS`], of what the importer and the preprocessing accept,
//! per signal and for quantities derived from several (speed against distance,
//! steps between samples, grade, the power balance against the recorded
//! engine, duration, length, grid size). A refusal names the file, the row,
//! the column, the value and the limit. A sidecar may relax a limit for an
//! unusual machine (`[limits] engine_speed_rpm_max = 4000`), never beyond the
//! table's loosest value; the relaxed limits are listed for the run summary.

use super::preprocess::{engine_power_w, PreprocessParams, SampleLoads};
use super::recording::{Recording, Sample};
use crate::error::{fmt_num, Error, Result};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// Which side of the value a limit bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// The value must not exceed the limit.
    Max,
    /// The value must not fall below the limit.
    Min,
}

/// The limits, in the order of [`LIMITS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lim {
    TimeStepMin,
    TimeStepMax,
    EngineSpeedMax,
    RefTorqueMax,
    TorquePctMax,
    EnginePowerMax,
    GroundSpeedMax,
    WheelSpeedMax,
    DraftMin,
    DraftMax,
    PtoSpeedMax,
    AltitudeMin,
    AltitudeMax,
    StepSpeedMax,
    AccelerationMax,
    SpeedDistanceMismatchMax,
    AltitudeSpikeMax,
    GradeMax,
    PowerBalanceMax,
    DurationMin,
    LengthMin,
    LengthMax,
    GridPointsMax,
}

/// One row of the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    pub id: Lim,
    /// The key in a sidecar's `[limits]` table.
    pub key: &'static str,
    pub bound: Bound,
    pub default: f64,
    /// The loosest value a sidecar may set; the default where it cannot be relaxed.
    pub loosest: f64,
    pub unit: &'static str,
    /// What is limited, and why the default.
    pub what: &'static str,
}

impl Limit {
    pub fn relaxable(&self) -> bool {
        self.loosest != self.default
    }
}

/// Window of the speed-against-distance check.
pub const SPEED_DISTANCE_WINDOW_S: f64 = 10.0;
/// Absolute slack of the speed-against-distance check.
pub const SPEED_DISTANCE_SLACK_M: f64 = 1.0;
/// Window of the power balance.
pub const POWER_WINDOW_S: f64 = 5.0;
/// Absolute slack of the power balance (idle and low-load windows).
pub const POWER_SLACK_KW: f64 = 5.0;

const fn lim(
    id: Lim,
    key: &'static str,
    bound: Bound,
    default: f64,
    loosest: f64,
    unit: &'static str,
    what: &'static str,
) -> Limit {
    Limit {
        id,
        key,
        bound,
        default,
        loosest,
        unit,
        what,
    }
}

use Bound::{Max, Min};

/// The limits; cycles/README.md renders this table (a test compares them).
pub const LIMITS: [Limit; 23] = [
    lim(Lim::TimeStepMin, "time_step_s_min", Min, 0.001, 1e-6, "s",
        "time between two samples (time must increase; 1 kHz is faster than any CAN signal)"),
    lim(Lim::TimeStepMax, "time_step_s_max", Max, 2.0, 60.0, "s",
        "time between two samples (a longer gap is a dropout in the log)"),
    lim(Lim::EngineSpeedMax, "engine_speed_rpm_max", Max, 3000.0, 10_000.0, "rpm",
        "`engine_speed_rpm` (≥ 0; a raw SPN 190 value is 8 × the speed)"),
    lim(Lim::RefTorqueMax, "engine_ref_torque_nm_max", Max, 5000.0, 50_000.0, "N·m",
        "`engine_ref_torque_nm` (> 0)"),
    lim(Lim::TorquePctMax, "engine_torque_pct_max", Max, 110.0, 125.0, "%",
        "`engine_torque_pct` (≥ 0; SPN 513 ends at 125 %)"),
    lim(Lim::EnginePowerMax, "engine_power_kw_max", Max, 500.0, 5000.0, "kW",
        "engine power T_ref·T_act/100·n_eng·2π/60 of a sample (the largest tractors have ≈ 470 kW)"),
    lim(Lim::GroundSpeedMax, "ground_speed_kmh_max", Max, 60.0, 150.0, "km/h",
        "`ground_speed_kmh` (≥ 0)"),
    lim(Lim::WheelSpeedMax, "wheel_speed_kmh_max", Max, 60.0, 150.0, "km/h",
        "`wheel_speed_kmh` (≥ 0)"),
    lim(Lim::DraftMin, "rear_draft_kn_min", Min, -50.0, -1000.0, "kN",
        "`rear_draft_kn` (negative: the implement pushes)"),
    lim(Lim::DraftMax, "rear_draft_kn_max", Max, 200.0, 1000.0, "kN",
        "`rear_draft_kn` (a value in N or daN is 1000 or 100 × too large)"),
    lim(Lim::PtoSpeedMax, "pto_speed_rpm_max", Max, 2000.0, 10_000.0, "rpm",
        "`pto_speed_rpm` (≥ 0; standard PTOs run at 540 or 1000 rpm)"),
    lim(Lim::AltitudeMin, "altitude_m_min", Min, -500.0, -1000.0, "m",
        "`altitude_m`"),
    lim(Lim::AltitudeMax, "altitude_m_max", Max, 9000.0, 10_000.0, "m",
        "`altitude_m`"),
    lim(Lim::StepSpeedMax, "step_speed_kmh_max", Max, 120.0, 1000.0, "km/h",
        "distance step between two samples over their time step (twice the speed limit: a missed distance update doubles one step)"),
    lim(Lim::AccelerationMax, "acceleration_mps2_max", Max, 10.0, 100.0, "m/s²",
        "\\|dv/dt\\| of the ground speed by central differences, as the preprocessing takes it (1 g)"),
    lim(Lim::SpeedDistanceMismatchMax, "speed_distance_mismatch_max", Max, 0.25, 1.0, "",
        "over every 10 s: \\|∫ ground speed dt − distance advanced\\| as a share of the larger, after 1 m slack (same sensor: they must agree)"),
    lim(Lim::AltitudeSpikeMax, "altitude_spike_m_max", Max, 2.0, 100.0, "m",
        "one sample above (or below) both neighbours by more than this is a GNSS glitch"),
    lim(Lim::GradeMax, "grade_pct_max", Max, 40.0, 100.0, "%",
        "grade \\|tan θ\\| the preprocessing takes from the altitude (chord over `altitude_smoothing_m`)"),
    lim(Lim::PowerBalanceMax, "power_balance_ratio_max", Max, 2.0, 10.0, "",
        "over every 5 s: engine power the recorded loads need (traction, the larger of F_gross·v_wheel and draft·v_ground, over η_T; auxiliaries; PTO over η_pto) over the recorded engine power, after 5 kW slack"),
    lim(Lim::DurationMin, "duration_s_min", Min, 10.0, 1.0, "s",
        "duration (a shorter cycle cannot exceed the 10 s feasibility thresholds)"),
    lim(Lim::LengthMin, "length_m_min", Min, 10.0, 1.0, "m",
        "distance covered (half the default gradient window)"),
    lim(Lim::LengthMax, "length_m_max", Max, 100_000.0, 1_000_000.0, "m",
        "distance covered (one operation: the reference cycles are 97–711 m)"),
    lim(Lim::GridPointsMax, "grid_points_max", Max, 2_000_000.0, 2_000_000.0, "",
        "points of the distance grid, length/`dx_m` + 1, checked before allocating (≈ 50 bytes each)"),
];

fn fmt_value(v: f64, unit: &str) -> String {
    if unit.is_empty() {
        fmt_num(v)
    } else {
        format!("{} {unit}", fmt_num(v))
    }
}

/// The limits in force for one recording: the table's defaults with the
/// sidecar's overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    values: [f64; LIMITS.len()],
    relaxed: Vec<Lim>,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            values: LIMITS.map(|l| l.default),
            relaxed: Vec::new(),
        }
    }
}

impl Limits {
    /// Applies a sidecar's `[limits]` table; a refusal is (key, reason).
    pub fn with_overrides(overrides: &BTreeMap<String, f64>) -> Result<Self, (String, String)> {
        let mut out = Self::default();
        for (key, &v) in overrides {
            let Some(l) = LIMITS.iter().find(|l| l.key == key) else {
                let known: Vec<&str> = LIMITS
                    .iter()
                    .filter(|l| l.relaxable())
                    .map(|l| l.key)
                    .collect();
                return Err((
                    key.clone(),
                    format!("not a limit; the limits are {}", known.join(", ")),
                ));
            };
            if !l.relaxable() {
                return Err((
                    key.clone(),
                    "cannot be changed (it bounds memory and time)".into(),
                ));
            }
            let too_loose = match l.bound {
                Max => v > l.loosest,
                Min => v < l.loosest,
            };
            if !v.is_finite() || too_loose {
                let side = if l.bound == Max {
                    "at most"
                } else {
                    "at least"
                };
                return Err((
                    key.clone(),
                    format!("must be finite and {side} {}", fmt_value(l.loosest, l.unit)),
                ));
            }
            out.values[l.id as usize] = v;
            if v != l.default {
                out.relaxed.push(l.id);
            }
        }
        Ok(out)
    }

    pub fn get(&self, id: Lim) -> f64 {
        self.values[id as usize]
    }

    /// "engine_speed_rpm_max = 3000 rpm", with the default where relaxed.
    pub fn describe(&self, id: Lim) -> String {
        let l = &LIMITS[id as usize];
        let v = self.get(id);
        let mut s = format!("{} = {}", l.key, fmt_value(v, l.unit));
        if v != l.default {
            let _ = write!(s, " (set in the sidecar; default {})", fmt_num(l.default));
        }
        s
    }

    /// The limits a sidecar changed, as "key = value unit (default d unit)".
    pub fn relaxed(&self) -> Vec<String> {
        self.relaxed
            .iter()
            .map(|&id| {
                let l = &LIMITS[id as usize];
                format!(
                    "{} = {} (default {})",
                    l.key,
                    fmt_value(self.get(id), l.unit),
                    fmt_value(l.default, l.unit)
                )
            })
            .collect()
    }
}

/// The table as cycles/README.md shows it.
pub fn limits_markdown_table() -> String {
    let mut s =
        String::from("| key | what is limited | limit | relaxable to |\n|---|---|---|---|\n");
    for l in &LIMITS {
        let side = if l.bound == Max { '≤' } else { '≥' };
        let loosest = if l.relaxable() {
            fmt_value(l.loosest, l.unit)
        } else {
            "fixed".into()
        };
        let _ = writeln!(
            s,
            "| `{}` | {} | {side} {} | {loosest} |",
            l.key,
            l.what,
            fmt_value(l.default, l.unit)
        );
    }
    s
}

/// A measured number for a message: at most 6 decimals, no float noise.
fn short(v: f64) -> String {
    if v.abs() >= 1e15 || !v.is_finite() {
        return fmt_num(v);
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" || s.is_empty() {
        "0".into()
    } else {
        s.into()
    }
}

/// "above engine_speed_rpm_max = 3000 rpm" plus how to relax it.
fn breach(lim: &Limits, id: Lim, what: &str) -> String {
    let l = &LIMITS[id as usize];
    let side = if l.bound == Max { "above" } else { "below" };
    let hint = if l.relaxable() {
        format!(
            "; a sidecar `[limits] {} = …` relaxes it ({} {})",
            l.key,
            if l.bound == Max { "up to" } else { "down to" },
            fmt_num(l.loosest)
        )
    } else {
        String::new()
    };
    format!("{what} {side} the limit {}{hint}", lim.describe(id))
}

/// Raw cell text of a sample for messages.
pub(crate) trait Cells {
    fn cell(&self, i: usize, column: usize) -> String;
}

/// Column indices in [`super::recording::COLUMNS`].
pub(crate) mod col {
    pub const TIME: usize = 0;
    pub const ENGINE_SPEED: usize = 1;
    pub const REF_TORQUE: usize = 2;
    pub const TORQUE_PCT: usize = 3;
    pub const GROUND_SPEED: usize = 4;
    pub const WHEEL_SPEED: usize = 5;
    pub const DISTANCE: usize = 6;
    pub const DRAFT: usize = 7;
    pub const PTO_SPEED: usize = 8;
    pub const ALTITUDE: usize = 10;
}

use super::recording::COLUMNS;

/// Where a message points: the file, its raw cells and the limits.
struct At<'a> {
    path: &'a Path,
    cells: &'a dyn Cells,
    lim: &'a Limits,
}

impl At<'_> {
    fn err(&self, i: usize, k: usize, reason: String) -> Error {
        Error::input(self.path, i + 1, COLUMNS[k], self.cells.cell(i, k), reason)
    }

    /// Value `x` of row `i`, column `k` against limit `id`.
    fn over(&self, i: usize, k: usize, x: f64, id: Lim, what: &str) -> Result<()> {
        let l = &LIMITS[id as usize];
        let v = self.lim.get(id);
        let bad = match l.bound {
            Max => x > v,
            Min => x < v,
        };
        if bad {
            Err(self.err(i, k, breach(self.lim, id, what)))
        } else {
            Ok(())
        }
    }
}

/// Per-sample limits of row `i` (0-based sample index).
pub(crate) fn check_sample(
    path: &Path,
    i: usize,
    s: &Sample,
    cells: &dyn Cells,
    lim: &Limits,
) -> Result<()> {
    let at = At { path, cells, lim };
    check_engine_sample(&at, i, s)?;
    check_motion_sample(&at, i, s)
}

/// Engine speed, reference torque, torque and the power they give.
fn check_engine_sample(at: &At, i: usize, s: &Sample) -> Result<()> {
    let fail = |k: usize, reason: String| Err(at.err(i, k, reason));
    if s.engine_speed_rpm < 0.0 {
        return fail(col::ENGINE_SPEED, "engine speed must be ≥ 0 rpm".into());
    }
    at.over(
        i,
        col::ENGINE_SPEED,
        s.engine_speed_rpm,
        Lim::EngineSpeedMax,
        "engine speed",
    )?;
    if s.engine_ref_torque_nm <= 0.0 {
        return fail(
            col::REF_TORQUE,
            "engine reference torque must be > 0 N·m".into(),
        );
    }
    at.over(
        i,
        col::REF_TORQUE,
        s.engine_ref_torque_nm,
        Lim::RefTorqueMax,
        "reference torque",
    )?;
    if s.engine_torque_pct < 0.0 {
        return fail(col::TORQUE_PCT, "engine torque must be ≥ 0 %".into());
    }
    at.over(
        i,
        col::TORQUE_PCT,
        s.engine_torque_pct,
        Lim::TorquePctMax,
        "engine torque",
    )?;
    let p_kw = engine_power_w(
        s.engine_ref_torque_nm,
        s.engine_torque_pct,
        s.engine_speed_rpm,
    ) / 1e3;
    if p_kw > at.lim.get(Lim::EnginePowerMax) {
        return fail(
            col::TORQUE_PCT,
            breach(
                at.lim,
                Lim::EnginePowerMax,
                &format!("engine power {} kW,", fmt_num((p_kw * 10.0).round() / 10.0)),
            ),
        );
    }
    Ok(())
}

/// Speeds, draft, PTO speed and altitude.
fn check_motion_sample(at: &At, i: usize, s: &Sample) -> Result<()> {
    for (k, v, id) in [
        (col::GROUND_SPEED, s.ground_speed_kmh, Lim::GroundSpeedMax),
        (col::WHEEL_SPEED, s.wheel_speed_kmh, Lim::WheelSpeedMax),
    ] {
        if v < 0.0 {
            return Err(at.err(i, k, "speed must be ≥ 0 km/h (no reversing)".into()));
        }
        at.over(i, k, v, id, "speed")?;
    }
    at.over(i, col::DRAFT, s.rear_draft_kn, Lim::DraftMin, "draft")?;
    at.over(i, col::DRAFT, s.rear_draft_kn, Lim::DraftMax, "draft")?;
    if s.pto_speed_rpm < 0.0 {
        return Err(at.err(i, col::PTO_SPEED, "PTO speed must be ≥ 0 rpm".into()));
    }
    at.over(
        i,
        col::PTO_SPEED,
        s.pto_speed_rpm,
        Lim::PtoSpeedMax,
        "PTO speed",
    )?;
    at.over(i, col::ALTITUDE, s.altitude_m, Lim::AltitudeMin, "altitude")?;
    at.over(i, col::ALTITUDE, s.altitude_m, Lim::AltitudeMax, "altitude")?;
    Ok(())
}

/// How far sample k is off the line through its neighbours (extrapolated at
/// the ends).
fn off_line(x: &[f64], k: usize) -> f64 {
    let n = x.len();
    let expected = match (k.checked_sub(1), k + 1 < n) {
        (Some(a), true) => 0.5 * (x[a] + x[k + 1]),
        (None, true) if k + 2 < n => 2.0 * x[k + 1] - x[k + 2],
        (None, true) => x[k + 1],
        (Some(a), false) if a >= 1 => 2.0 * x[a] - x[a - 1],
        (Some(a), false) => x[a],
        (None, false) => x[k],
    };
    (x[k] - expected).abs()
}

/// The sample of `range` furthest off its neighbours' line (the last on a
/// tie: the row where a change shows).
fn most_off(x: &[f64], range: std::ops::Range<usize>) -> usize {
    let start = range.start;
    range.fold(start, |best, k| {
        if off_line(x, k) >= off_line(x, best) {
            k
        } else {
            best
        }
    })
}

/// Of the two samples around a step backwards (i − 1, i), the one further off
/// its neighbours' line: a single wrong value is blamed, not the correct row
/// after it.
fn culprit(x: &[f64], i: usize) -> usize {
    most_off(x, i - 1..i + 1)
}

/// The checks between samples and over the whole recording (after
/// [`check_sample`] on every row).
pub(crate) fn check_series(
    path: &Path,
    samples: &[Sample],
    cells: &dyn Cells,
    lim: &Limits,
) -> Result<()> {
    let at = At { path, cells, lim };
    let t: Vec<f64> = samples.iter().map(|s| s.time_s).collect();
    let d: Vec<f64> = samples.iter().map(|s| s.distance_m).collect();
    check_order(&at, &t, &d)?;
    check_steps(&at, &t, &d)?;
    check_extent(&at, &t, &d)?;
    let v: Vec<f64> = samples.iter().map(|s| s.ground_speed_kmh / 3.6).collect();
    check_acceleration(&at, &t, &v)?;
    check_speed_against_distance(path, &t, &d, &v, cells, lim)?;
    let alt: Vec<f64> = samples.iter().map(|s| s.altitude_m).collect();
    check_altitude_spikes(&at, &alt)
}

/// Time increasing strictly, distance never decreasing.
fn check_order(at: &At, t: &[f64], d: &[f64]) -> Result<()> {
    for i in 1..t.len() {
        if t[i] <= t[i - 1] {
            let k = culprit(t, i);
            let reason = if k == i {
                format!("time must increase strictly (previous row: {})", t[i - 1])
            } else {
                format!("time must increase strictly (next row: {})", t[i])
            };
            return Err(at.err(k, col::TIME, reason));
        }
        if d[i] < d[i - 1] {
            let k = culprit(d, i);
            let reason = if k == i {
                format!("distance must not decrease (previous row: {})", d[i - 1])
            } else {
                format!("distance must not decrease (next row: {})", d[i])
            };
            return Err(at.err(k, col::DISTANCE, reason));
        }
    }
    Ok(())
}

/// Each time step and the speed its distance step implies.
fn check_steps(at: &At, t: &[f64], d: &[f64]) -> Result<()> {
    let lim = at.lim;
    for i in 1..t.len() {
        let dt = t[i] - t[i - 1];
        let after = format!("{} s after row {i},", short(dt));
        if dt < lim.get(Lim::TimeStepMin) || dt > lim.get(Lim::TimeStepMax) {
            let id = if dt < lim.get(Lim::TimeStepMin) {
                Lim::TimeStepMin
            } else {
                Lim::TimeStepMax
            };
            return Err(at.err(i, col::TIME, breach(lim, id, &after)));
        }
        let v_kmh = (d[i] - d[i - 1]) / dt * 3.6;
        if v_kmh > lim.get(Lim::StepSpeedMax) {
            let what = format!(
                "a step of {} m in {} s after row {i} ({} km/h),",
                short(d[i] - d[i - 1]),
                short(dt),
                fmt_num((v_kmh * 10.0).round() / 10.0)
            );
            return Err(at.err(i, col::DISTANCE, breach(lim, Lim::StepSpeedMax, &what)));
        }
    }
    Ok(())
}

/// The recording's duration and length.
fn check_extent(at: &At, t: &[f64], d: &[f64]) -> Result<()> {
    let (path, lim, n) = (at.path, at.lim, t.len());
    let duration = t[n - 1] - t[0];
    if duration < lim.get(Lim::DurationMin) {
        return Err(Error::input(
            path,
            n,
            COLUMNS[col::TIME],
            duration,
            breach(
                lim,
                Lim::DurationMin,
                &format!("the cycle lasts {} s ({n} samples),", short(duration)),
            ),
        ));
    }
    let length = d[n - 1] - d[0];
    if length.is_nan()
        || length <= 0.0
        || length < lim.get(Lim::LengthMin)
        || length > lim.get(Lim::LengthMax)
    {
        let id = if length > lim.get(Lim::LengthMax) {
            Lim::LengthMax
        } else {
            Lim::LengthMin
        };
        return Err(Error::input(
            path,
            n,
            COLUMNS[col::DISTANCE],
            length,
            breach(lim, id, &format!("the cycle covers {} m,", short(length))),
        ));
    }
    Ok(())
}

fn check_acceleration(at: &At, t: &[f64], v: &[f64]) -> Result<()> {
    let n = t.len();
    let accel = super::preprocess::accelerations(t, v);
    let a_max = at.lim.get(Lim::AccelerationMax);
    if let Some(i) = (0..n).find(|&i| accel[i].abs() > a_max) {
        let what = format!("ground speed changing at {:.1} m/s²,", accel[i]);
        // a one-sample glitch raises the acceleration at its neighbours too
        let k = most_off(v, i.saturating_sub(1)..(i + 2).min(n));
        return Err(at.err(
            k,
            col::GROUND_SPEED,
            breach(at.lim, Lim::AccelerationMax, &what),
        ));
    }
    Ok(())
}

fn check_altitude_spikes(at: &At, alt: &[f64]) -> Result<()> {
    let spike = at.lim.get(Lim::AltitudeSpikeMax);
    for i in 1..alt.len().saturating_sub(1) {
        let (up, down) = (alt[i] - alt[i - 1], alt[i] - alt[i + 1]);
        if up * down > 0.0 && up.abs().min(down.abs()) > spike {
            let what = format!(
                "a one-sample spike ({up:+.3} m from row {i}, {:+.3} m back to row {}),",
                -down,
                i + 2
            );
            return Err(at.err(
                i,
                col::ALTITUDE,
                breach(at.lim, Lim::AltitudeSpikeMax, &what),
            ));
        }
    }
    Ok(())
}

/// Cumulative trapezoid integral of y over t.
fn cumulative(t: &[f64], y: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(t.len());
    let mut acc = 0.0;
    out.push(0.0);
    for i in 1..t.len() {
        acc += 0.5 * (y[i] + y[i - 1]) * (t[i] - t[i - 1]);
        out.push(acc);
    }
    out
}

/// Windows [t_i, t_j] of at least `len` (the whole recording when shorter):
/// calls `f(i, j)` for each start i.
fn windows(t: &[f64], len: f64, mut f: impl FnMut(usize, usize) -> Result<()>) -> Result<()> {
    let n = t.len();
    let mut j = 0;
    for i in 0..n {
        j = j.max(i);
        while j + 1 < n && t[j] - t[i] < len {
            j += 1;
        }
        if t[j] - t[i] < len && i > 0 {
            break;
        }
        f(i, j)?;
    }
    Ok(())
}

fn check_speed_against_distance(
    path: &Path,
    t: &[f64],
    d: &[f64],
    v_mps: &[f64],
    cells: &dyn Cells,
    lim: &Limits,
) -> Result<()> {
    let integral = cumulative(t, v_mps);
    let share = lim.get(Lim::SpeedDistanceMismatchMax);
    windows(t, SPEED_DISTANCE_WINDOW_S, |i, j| {
        let (by_speed, by_distance) = (integral[j] - integral[i], d[j] - d[i]);
        let off = (by_speed - by_distance).abs() - SPEED_DISTANCE_SLACK_M;
        if off > share * by_speed.max(by_distance) {
            let what = format!(
                "from row {} to row {} ({:.1} s) distance_m advances {by_distance:.1} m but \
                 ground_speed_kmh integrates to {by_speed:.1} m: a mismatch of {:.2},",
                i + 1,
                j + 1,
                t[j] - t[i],
                off / by_speed.max(by_distance)
            );
            return Err(Error::input(
                path,
                i + 1,
                COLUMNS[col::DISTANCE],
                cells.cell(j, col::DISTANCE),
                breach(lim, Lim::SpeedDistanceMismatchMax, &what),
            ));
        }
        Ok(())
    })
}

/// Grid points of a cycle of `length_m` at step `dx_m`, refused above the
/// limit before anything is allocated.
pub(crate) fn check_grid_size(rec: &Recording, dx_m: f64) -> Result<()> {
    let length = rec.distance_m();
    let points = (length / dx_m - 1e-9).ceil().max(1.0) + 1.0;
    let max = rec.limits.get(Lim::GridPointsMax);
    if points.is_nan() || points > max {
        return Err(Error::input(
            &rec.csv_file,
            rec.samples.len(),
            COLUMNS[col::DISTANCE],
            length,
            breach(
                &rec.limits,
                Lim::GridPointsMax,
                &format!(
                    "{} m at preprocess.dx_m = {} m gives {} grid points,",
                    short(length),
                    fmt_num(dx_m),
                    fmt_num(points)
                ),
            ),
        ));
    }
    Ok(())
}

/// The grade at each sample against its limit (before the loads, which a
/// wrong altitude would make implausible too).
pub(crate) fn check_grade(rec: &Recording, slope_rad: &[f64], pp: &PreprocessParams) -> Result<()> {
    let (s, lim) = (&rec.samples, &rec.limits);
    let at = |i: usize, column: &str, value: f64, reason: String| {
        Error::input(&rec.csv_file, i + 1, column, value, reason)
    };
    let n = s.len();
    let grade = lim.get(Lim::GradeMax) / 100.0;
    if let Some(i) = (0..n).find(|&i| slope_rad[i].tan().abs() > grade) {
        let what = format!(
            "a grade of {:.1} % over {} m around this sample,",
            100.0 * slope_rad[i].tan(),
            pp.altitude_smoothing_m
        );
        return Err(at(
            i,
            COLUMNS[col::ALTITUDE],
            s[i].altitude_m,
            breach(lim, Lim::GradeMax, &what),
        ));
    }
    Ok(())
}

/// The checks on the preprocessed loads: finite everywhere, and the power
/// balance against the recorded engine.
pub(crate) fn check_loads(
    rec: &Recording,
    loads: &SampleLoads,
    pp: &PreprocessParams,
) -> Result<()> {
    check_finite_loads(rec, loads)?;
    check_power_balance(rec, loads, pp)
}

fn check_finite_loads(rec: &Recording, loads: &SampleLoads) -> Result<()> {
    for (name, sig) in [
        ("slip", &loads.slip),
        ("gradient", &loads.slope_rad),
        ("draft", &loads.draft_n),
        ("traction power", &loads.traction_power_w),
        ("PTO power", &loads.pto_power_w),
        ("PTO torque", &loads.pto_torque_nm),
    ] {
        if let Some(i) = sig.iter().position(|x| !x.is_finite()) {
            return Err(Error::input(
                &rec.csv_file,
                i + 1,
                name,
                sig[i],
                format!("the preprocessing gives a non-finite {name} at this sample"),
            ));
        }
    }
    Ok(())
}

/// The power the recorded loads need against what the recorded engine gives,
/// over windows of [`POWER_WINDOW_S`].
fn check_power_balance(rec: &Recording, loads: &SampleLoads, pp: &PreprocessParams) -> Result<()> {
    let s = &rec.samples;
    let n = s.len();
    let lim = &rec.limits;
    let t: Vec<f64> = s.iter().map(|x| x.time_s).collect();
    let drawbar: Vec<f64> = (0..n)
        .map(|i| loads.draft_n[i] * s[i].ground_speed_kmh / 3.6)
        .collect();
    let need: Vec<f64> = (0..n)
        .map(|i| {
            let traction = loads.traction_power_w[i].max(drawbar[i]).max(0.0);
            traction / pp.eta_t_f314
                + pp.aux_share * loads.engine_power_w[i]
                + loads.pto_power_w[i] / pp.eta_pto_f314
        })
        .collect();
    let (e_need, e_eng) = (cumulative(&t, &need), cumulative(&t, &loads.engine_power_w));
    let (e_trac, e_draw) = (
        cumulative(&t, &loads.traction_power_w),
        cumulative(&t, &drawbar),
    );
    let ratio = lim.get(Lim::PowerBalanceMax);
    windows(&t, POWER_WINDOW_S, |i, j| {
        let span = t[j] - t[i];
        let (need_kw, eng_kw) = (
            (e_need[j] - e_need[i]) / span / 1e3,
            (e_eng[j] - e_eng[i]) / span / 1e3,
        );
        if need_kw.is_nan() || need_kw > ratio * eng_kw + POWER_SLACK_KW {
            let drawbar_rules = e_draw[j] - e_draw[i] > e_trac[j] - e_trac[i];
            let column = if drawbar_rules {
                COLUMNS[col::DRAFT]
            } else {
                COLUMNS[col::WHEEL_SPEED]
            };
            // an engine at (next to) zero power has no meaningful ratio
            let excess = if eng_kw >= 0.05 {
                format!("a ratio of {:.2}", (need_kw - POWER_SLACK_KW) / eng_kw)
            } else {
                "no ratio (the engine gives no power)".to_string()
            };
            let what = format!(
                "from row {} to row {} ({span:.1} s) the recorded loads need {need_kw:.1} kW \
                 from an engine that gives {eng_kw:.1} kW (traction from {}): {excess},",
                i + 1,
                j + 1,
                if drawbar_rules {
                    "draft·ground speed"
                } else {
                    "the slip of wheel against ground speed"
                },
            );
            return Err(Error::input(
                &rec.csv_file,
                i + 1,
                column,
                (need_kw * 10.0).round() / 10.0,
                breach(lim, Lim::PowerBalanceMax, &what),
            ));
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_in_enum_order_with_unique_keys() {
        for (i, l) in LIMITS.iter().enumerate() {
            assert_eq!(l.id as usize, i, "{}", l.key);
            assert!(LIMITS[..i].iter().all(|o| o.key != l.key), "{}", l.key);
            let loose_ok = match l.bound {
                Max => l.loosest >= l.default,
                Min => l.loosest <= l.default,
            };
            assert!(loose_ok, "{}", l.key);
        }
    }

    #[test]
    fn overrides_relax_within_the_loosest_value() {
        let mut m = BTreeMap::new();
        m.insert("engine_speed_rpm_max".to_string(), 4000.0);
        let l = Limits::with_overrides(&m).unwrap();
        assert_eq!(l.get(Lim::EngineSpeedMax), 4000.0);
        assert_eq!(
            l.relaxed(),
            ["engine_speed_rpm_max = 4000 rpm (default 3000 rpm)"]
        );
        m.insert("engine_speed_rpm_max".to_string(), 20_000.0);
        assert!(Limits::with_overrides(&m)
            .unwrap_err()
            .1
            .contains("at most 10000 rpm"));
        m.clear();
        m.insert("grid_points_max".to_string(), 1e9);
        assert!(Limits::with_overrides(&m)
            .unwrap_err()
            .1
            .contains("cannot be changed"));
        m.clear();
        m.insert("duration_s_min".to_string(), f64::NAN);
        assert!(Limits::with_overrides(&m).is_err());
        m.clear();
        m.insert("engine_rpm_max".to_string(), 1.0);
        assert!(Limits::with_overrides(&m)
            .unwrap_err()
            .1
            .contains("not a limit"));
    }

    #[test]
    fn culprit_is_the_value_off_its_neighbours() {
        // row 3 (index 2) too large: the step back is at index 3, the blame at 2
        assert_eq!(culprit(&[0.0, 0.1, 0.35, 0.3, 0.4], 3), 2);
        // a repeated value: the second one
        assert_eq!(culprit(&[0.0, 0.1, 0.1, 0.3, 0.4], 2), 2);
        // a value too small at the end, and at the start
        assert_eq!(culprit(&[0.0, 0.1, 0.2, 0.3, 0.05], 4), 4);
        assert_eq!(culprit(&[5.0, 0.1, 0.2, 0.3], 1), 0);
    }
}
