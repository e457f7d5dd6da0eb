//! Gaps in a recording on the 10 Hz clock, the same rules for every importer
//! (`cycles from-can`, `cycles from-tum`): a tick without a fresh value of a
//! signal the cycle needs is missing. A stretch of missing ticks between two
//! good ones is bridged when it is at most `max_bridge_s` long (each missing
//! value interpolated linearly between the samples either side, the values
//! the tick has kept, a missing hitch state held: distance and speed run on,
//! they do not step); a longer one ends the
//! cycle and starts the next (`GapMode::Split`) or refuses the recording
//! (`GapMode::Bridge`, the fix named). Missing ticks before the first good one
//! and after the last are cut. Every gap is reported with its times and what
//! was done.

use super::limits::{Lim, Limits};
use super::recording::{parse_samples, samples_to_csv, Sample, COLUMNS};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The clock's step.
pub const TICK_S: f64 = 0.1;
/// The largest `max_bridge_s` (a longer bridge invents the data).
pub const MAX_BRIDGE_S: f64 = 600.0;
/// Samples one import may hold (27.8 h at 10 Hz, about 400 MB on the way
/// through the checks): refused beyond, before memory runs out.
pub const MAX_SAMPLES: usize = 1_000_000;

/// What to do with a gap longer than the bridge limit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum GapMode {
    /// End the cycle at the gap and start the next after it.
    #[default]
    Split,
    /// Refuse the recording (every gap must be bridged).
    Bridge,
}

impl GapMode {
    pub fn name(self) -> &'static str {
        match self {
            GapMode::Split => "split",
            GapMode::Bridge => "bridge",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapRules {
    pub mode: GapMode,
    /// Gaps up to this long are bridged, s.
    pub max_bridge_s: f64,
}

impl Default for GapRules {
    fn default() -> Self {
        GapRules {
            mode: GapMode::Split,
            max_bridge_s: 2.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GapAction {
    Bridged,
    Split,
    /// Before the first good sample.
    CutStart,
    /// After the last good sample.
    CutEnd,
}

impl GapAction {
    pub fn name(self) -> &'static str {
        match self {
            GapAction::Bridged => "bridged",
            GapAction::Split => "split",
            GapAction::CutStart => "cut (start)",
            GapAction::CutEnd => "cut (end)",
        }
    }
}

/// One stretch of missing ticks.
#[derive(Debug, Clone, PartialEq)]
pub struct Gap {
    /// Time of the first missing tick, s (the importer's time base).
    pub from_s: f64,
    /// Time of the first tick after it (the next good sample, or the end).
    pub to_s: f64,
    pub action: GapAction,
    /// Which signals were missing, as the importer says it.
    pub why: String,
}

impl Gap {
    pub fn seconds(&self) -> f64 {
        self.to_s - self.from_s
    }

    /// "123.4–193.6 s (70.2 s) bridged: why".
    pub fn describe(&self) -> String {
        format!(
            "{:.1}–{:.1} s ({:.1} s) {}: {}",
            self.from_s,
            self.to_s,
            self.seconds(),
            self.action.name(),
            self.why
        )
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum GapError {
    /// A gap above the bridge limit in `GapMode::Bridge`.
    Unbridged(Gap),
    /// More than [`MAX_SAMPLES`] at this time.
    TooMany { at_s: f64 },
}

impl GapError {
    /// The reason for a refusal, with the fix.
    pub fn reason(&self, rules: &GapRules) -> String {
        match self {
            GapError::Unbridged(g) => format!(
                "a gap of {:.1} s from {:.1} s to {:.1} s ({}), longer than --max-bridge {} s: \
                 give --gaps split to end the cycle there, or a --max-bridge of at least {:.1} s \
                 to bridge it (up to {MAX_BRIDGE_S} s)",
                g.seconds(),
                g.from_s,
                g.to_s,
                g.why,
                rules.max_bridge_s,
                g.seconds()
            ),
            GapError::TooMany { at_s } => format!(
                "more than {MAX_SAMPLES} samples ({:.1} h at 10 Hz) at {at_s:.1} s: cut the \
                 recording with --from/--to",
                MAX_SAMPLES as f64 * TICK_S / 3600.0
            ),
        }
    }
}

/// A stretch of good (and bridged) samples.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Piece {
    /// `time_s` on the importer's time base; distance as it came.
    pub samples: Vec<Sample>,
    /// Gaps bridged inside it.
    pub bridged: Vec<Gap>,
}

/// The values a missing tick lacks: bit `i` for the `i`-th column after
/// `time_s` of [`COLUMNS`].
pub type Missing = u16;
pub const ALL_MISSING: Missing = (1 << (COLUMNS.len() - 1)) - 1;

/// The mask bit of a field (by its CSV column name).
pub fn field_bit(name: &str) -> Missing {
    COLUMNS[1..]
        .iter()
        .position(|f| *f == name)
        .map_or(0, |i| 1 << i)
}

fn values(s: &Sample) -> [f64; 10] {
    [
        s.engine_speed_rpm,
        s.engine_ref_torque_nm,
        s.engine_torque_pct,
        s.ground_speed_kmh,
        s.wheel_speed_kmh,
        s.distance_m,
        s.rear_draft_kn,
        s.pto_speed_rpm,
        f64::from(u8::from(s.hitch_in_work)),
        s.altitude_m,
    ]
}

fn from_values(time_s: f64, v: [f64; 10]) -> Sample {
    Sample {
        time_s,
        engine_speed_rpm: v[0],
        engine_ref_torque_nm: v[1],
        engine_torque_pct: v[2],
        ground_speed_kmh: v[3],
        wheel_speed_kmh: v[4],
        distance_m: v[5],
        rear_draft_kn: v[6],
        pto_speed_rpm: v[7],
        hitch_in_work: v[8] == 1.0,
        altitude_m: v[9],
    }
}

/// A missing tick's sample: the missing values interpolated at `f` between
/// `a` and `b` (the hitch as in `a`), the others as `kept` has them.
fn bridge(a: &Sample, b: &Sample, kept: Option<&(Sample, Missing)>, f: f64) -> Sample {
    let (va, vb) = (values(a), values(b));
    let (vk, missing) = kept.map_or(([0.0; 10], ALL_MISSING), |(s, m)| (values(s), *m));
    let mut v = [0.0; 10];
    for i in 0..10 {
        v[i] = match (missing >> i & 1 == 1, i) {
            (false, _) => vk[i],
            (true, 8) => va[8],
            (true, _) => va[i] + f * (vb[i] - va[i]),
        };
    }
    from_values(0.0, v)
}

/// A stretch of missing ticks not yet resolved.
struct Pending {
    first: i64,
    n: i64,
    why: String,
    /// What each tick kept, while the stretch can still be bridged.
    kept: Vec<Option<(Sample, Missing)>>,
}

/// Collects ticks, good or missing, into pieces by [`GapRules`].
pub struct Assembler {
    rules: GapRules,
    origin_s: f64,
    pieces: Vec<Piece>,
    current: Piece,
    pending: Option<Pending>,
    last: Option<(i64, Sample)>,
    gaps: Vec<Gap>,
    total: usize,
}

impl Assembler {
    /// Tick `k` is at `origin_s + k·0.1 s`.
    pub fn new(rules: GapRules, origin_s: f64) -> Assembler {
        Assembler {
            rules,
            origin_s,
            pieces: Vec::new(),
            current: Piece::default(),
            pending: None,
            last: None,
            gaps: Vec::new(),
            total: 0,
        }
    }

    fn time(&self, tick: i64) -> f64 {
        self.origin_s + tick as f64 * TICK_S
    }

    fn bridge_ticks(&self) -> i64 {
        (self.rules.max_bridge_s / TICK_S + 1e-6).floor() as i64
    }

    /// Whether the stretch being collected could still be bridged (if not,
    /// the caller may hand the rest over in one count, without values).
    pub fn bridgeable(&self) -> bool {
        self.pending
            .as_ref()
            .is_none_or(|p| p.n < self.bridge_ticks())
    }

    /// `n` missing ticks from `tick` on, each with what it `kept` (its fresh
    /// values and the mask of the missing ones) where known; a later call
    /// continuing them merges.
    pub fn gap(
        &mut self,
        tick: i64,
        n: i64,
        kept: Option<(Sample, Missing)>,
        why: impl FnOnce() -> String,
    ) {
        let limit = self.bridge_ticks();
        match &mut self.pending {
            // ticks skipped between two calls are missing too
            Some(p) if tick >= p.first + p.n => {
                let hole = tick - (p.first + p.n);
                p.n += hole;
                if p.n <= limit {
                    p.kept.extend(std::iter::repeat_n(None, hole as usize));
                }
            }
            _ => {
                self.pending = Some(Pending {
                    first: tick,
                    n: 0,
                    why: why(),
                    kept: Vec::new(),
                })
            }
        }
        let Some(p) = self.pending.as_mut() else {
            return;
        };
        p.n += n;
        if p.n <= limit {
            p.kept.extend(std::iter::repeat_n(kept, n as usize));
        } else {
            p.kept = Vec::new();
        }
    }

    /// A good sample at `tick` (after every earlier tick); its `time_s` is set.
    pub fn row(&mut self, tick: i64, mut s: Sample) -> Result<(), GapError> {
        s.time_s = self.time(tick);
        if let Some((last, _)) = self.last {
            let expected = last + 1;
            if tick > expected && self.pending.is_none() {
                self.gap(expected, tick - expected, None, || "no sample".into());
            }
        }
        if let Some(p) = self.pending.take() {
            self.resolve(p, tick, &s)?;
        }
        self.push(s)?;
        self.last = Some((tick, s));
        Ok(())
    }

    fn resolve(&mut self, p: Pending, tick: i64, next: &Sample) -> Result<(), GapError> {
        let mut gap = Gap {
            from_s: self.time(p.first),
            to_s: self.time(tick),
            action: GapAction::CutStart,
            why: p.why,
        };
        let Some((last_tick, before)) = self.last else {
            self.gaps.push(gap);
            return Ok(());
        };
        let hole = tick - last_tick - 1;
        if hole <= self.bridge_ticks() {
            gap.action = GapAction::Bridged;
            for k in 1..=hole {
                let f = k as f64 / (hole + 1) as f64;
                let at = (last_tick + k - p.first) as usize;
                let kept = p.kept.get(at).and_then(Option::as_ref);
                let mut s = bridge(&before, next, kept, f);
                s.time_s = self.time(last_tick + k);
                self.push(s)?;
            }
            self.current.bridged.push(gap.clone());
        } else if self.rules.mode == GapMode::Split {
            gap.action = GapAction::Split;
            let done = std::mem::take(&mut self.current);
            self.pieces.push(done);
        } else {
            return Err(GapError::Unbridged(gap));
        }
        self.gaps.push(gap);
        Ok(())
    }

    fn push(&mut self, s: Sample) -> Result<(), GapError> {
        self.total += 1;
        if self.total > MAX_SAMPLES {
            return Err(GapError::TooMany { at_s: s.time_s });
        }
        self.current.samples.push(s);
        Ok(())
    }

    /// The pieces (non-empty) and every gap, in time order.
    pub fn finish(mut self) -> (Vec<Piece>, Vec<Gap>) {
        if let Some(p) = self.pending.take() {
            let action = if self.last.is_some() {
                GapAction::CutEnd
            } else {
                GapAction::CutStart
            };
            self.gaps.push(Gap {
                from_s: self.time(p.first),
                to_s: self.time(p.first + p.n),
                action,
                why: p.why,
            });
        }
        self.pieces.push(self.current);
        self.pieces.retain(|p| !p.samples.is_empty());
        (self.pieces, self.gaps)
    }
}

/// `--split-on-hitch`: in-work stretches shorter than this are no pass, and
/// out-of-work gaps shorter than this do not end one.
pub const MIN_PASS_US: i64 = 2_000_000;
const MIN_PASS_TICKS: usize = 20;

/// One decoded cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct Cycle {
    /// File stem: the log's (or `--name`), `_01`, `_02`, … when split.
    pub name: String,
    /// First and last sample, seconds since the log's first frame.
    pub start_s: f64,
    pub end_s: f64,
    /// As the loader reads them back from the CSV.
    pub samples: Vec<Sample>,
    /// Gaps bridged inside it.
    pub bridged: Vec<Gap>,
}

/// Cycles from the pieces: per hitch pass with `--split-on-hitch`, too
/// short ones left out (when there are others), each checked as the loader would.
pub fn cut_cycles(
    path: &Path,
    name: &str,
    pieces: Vec<Piece>,
    split_on_hitch: bool,
    limits: &Limits,
    notes: &mut Vec<String>,
) -> Result<Vec<Cycle>> {
    let mut parts: Vec<(Vec<Sample>, Vec<Gap>)> = Vec::new();
    for p in &pieces {
        if split_on_hitch {
            parts.extend(passes(p, notes));
        } else {
            parts.push((p.samples.clone(), p.bridged.clone()));
        }
    }
    drop(pieces);
    let several = parts.len() > 1 || split_on_hitch;
    let mut cycles = Vec::new();
    for (i, (part, bridged)) in parts.into_iter().enumerate() {
        let stem = if several {
            format!("{name}_{:02}", i + 1)
        } else {
            name.to_string()
        };
        let local = rebase(&part);
        let span = |s: &[Sample]| s.last().map_or((0.0, 0.0), |l| (l.time_s, l.distance_m));
        let (secs, metres) = span(&local);
        let short = local.len() < 2
            || secs < limits.get(Lim::DurationMin)
            || metres < limits.get(Lim::LengthMin);
        if short && several {
            notes.push(format!(
                "{stem}: {:.1} s from {:.1} s, {metres:.1} m: too short for a cycle, left out",
                secs, part[0].time_s
            ));
            continue;
        }
        let csv_name = PathBuf::from(format!("{stem}.csv"));
        let samples = parse_samples(&csv_name, &samples_to_csv(&local), limits)
            .map_err(|e| with_limit_hint(path, e))?;
        cycles.push(Cycle {
            name: stem,
            start_s: part[0].time_s,
            end_s: part[part.len() - 1].time_s,
            samples,
            bridged,
        });
    }
    if cycles.is_empty() {
        return Err(Error::input(
            path,
            0,
            "distance_m",
            "",
            format!("no stretch of the log makes a cycle: {}", notes.join("; ")),
        ));
    }
    Ok(cycles)
}

/// The loader's refusal of a decoded cycle, with `--limit` as the fix.
pub fn with_limit_hint(path: &Path, e: Error) -> Error {
    match e {
        Error::Input {
            file,
            row,
            column,
            value,
            reason,
        } => Error::Input {
            file: PathBuf::from(format!("{} → {}", path.display(), file.display())),
            row,
            column,
            value,
            reason: reason.replace("a sidecar `[limits] ", "`--limit ").replace(
                " = …` relaxes it",
                "=…` relaxes it (and writes it into the sidecar)",
            ),
        },
        e => e,
    }
}

/// `--split-on-hitch`: one part per hitch pass of a piece.
fn passes(p: &Piece, notes: &mut Vec<String>) -> Vec<(Vec<Sample>, Vec<Gap>)> {
    let flags: Vec<bool> = p.samples.iter().map(|s| s.hitch_in_work).collect();
    let starts = pass_starts(&flags, MIN_PASS_TICKS);
    if starts.first().is_some_and(|&a| a > 0) {
        notes.push(format!(
            "--split-on-hitch: the {:.1} s from {:.1} s before the first pass are left out",
            starts[0] as f64 * 0.1,
            p.samples[0].time_s
        ));
    }
    if starts.is_empty() {
        notes.push(format!(
            "--split-on-hitch: the hitch is never in work for {} s in {:.1}–{:.1} s ({})",
            MIN_PASS_TICKS as f64 * TICK_S,
            p.samples[0].time_s,
            p.samples[p.samples.len() - 1].time_s,
            "SPN 1877, RHS, PGN 65093"
        ));
    }
    starts
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            let b = starts.get(i + 1).copied().unwrap_or(p.samples.len());
            let (t_a, t_b) = (p.samples[a].time_s, p.samples[b - 1].time_s);
            let bridged = p
                .bridged
                .iter()
                .filter(|g| g.from_s >= t_a && g.to_s <= t_b + 1e-9)
                .cloned()
                .collect();
            (p.samples[a..b].to_vec(), bridged)
        })
        .collect()
}

/// Tick indices where a pass starts: in-work runs at least `min` ticks long,
/// after joining runs separated by fewer than `min` ticks out of work.
pub fn pass_starts(in_work: &[bool], min: usize) -> Vec<usize> {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut k = 0;
    while k < in_work.len() {
        if in_work[k] {
            let a = k;
            while k < in_work.len() && in_work[k] {
                k += 1;
            }
            match runs.last_mut() {
                Some(r) if a - r.1 < min => r.1 = k,
                _ => runs.push((a, k)),
            }
        } else {
            k += 1;
        }
    }
    runs.into_iter()
        .filter(|(a, b)| b - a >= min)
        .map(|r| r.0)
        .collect()
}

/// A piece on its own clock: time from 0, distance from 0.
pub fn rebase(samples: &[Sample]) -> Vec<Sample> {
    let Some(first) = samples.first() else {
        return Vec::new();
    };
    samples
        .iter()
        .enumerate()
        .map(|(k, s)| Sample {
            time_s: k as f64 * TICK_S,
            distance_m: s.distance_m - first.distance_m,
            ..*s
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(d: f64, v: f64) -> Sample {
        Sample {
            time_s: 0.0,
            engine_speed_rpm: 1500.0,
            engine_ref_torque_nm: 600.0,
            engine_torque_pct: 40.0,
            ground_speed_kmh: v,
            wheel_speed_kmh: v,
            distance_m: d,
            rear_draft_kn: 0.0,
            pto_speed_rpm: 0.0,
            hitch_in_work: true,
            altitude_m: 100.0,
        }
    }

    #[test]
    fn short_gaps_are_interpolated_long_ones_split_or_refused() {
        let rules = GapRules {
            mode: GapMode::Split,
            max_bridge_s: 0.5,
        };
        let mut a = Assembler::new(rules, 10.0);
        a.gap(0, 3, None, || "waiting".into());
        a.row(3, at(0.0, 3.6)).unwrap();
        // tick 5 kept all but the PTO
        a.gap(4, 1, None, || "x stale".into());
        let mut kept = at(9.0, 99.0);
        kept.pto_speed_rpm = 12345.0;
        a.gap(
            5,
            1,
            Some((kept, field_bit("pto_speed_rpm"))),
            || unreachable!(),
        );
        a.gap(6, 1, None, || unreachable!());
        a.row(7, at(0.4, 7.2)).unwrap();
        a.gap(8, 10, None, || "y stale".into());
        a.row(18, at(5.0, 3.6)).unwrap();
        a.row(20, at(5.2, 3.6)).unwrap(); // tick 19 missing: no sample
        a.gap(21, 5, None, || "end".into());
        let (pieces, gaps) = a.finish();
        assert_eq!(pieces.len(), 2);
        let d: Vec<f64> = pieces[0].samples.iter().map(|s| s.distance_m).collect();
        assert_eq!(d, vec![0.0, 0.1, 9.0, 0.30000000000000004, 0.4]);
        assert!((pieces[0].samples[1].ground_speed_kmh - 4.5).abs() < 1e-12);
        assert_eq!(pieces[0].samples[2].ground_speed_kmh, 99.0);
        assert_eq!(pieces[0].samples[2].pto_speed_rpm, 0.0);
        assert!((pieces[0].samples[4].time_s - 10.7).abs() < 1e-9);
        assert_eq!(pieces[1].samples.len(), 3);
        let actions: Vec<GapAction> = gaps.iter().map(|g| g.action).collect();
        use GapAction::*;
        assert_eq!(actions, vec![CutStart, Bridged, Split, Bridged, CutEnd]);
        assert!((gaps[2].from_s - 10.8).abs() < 1e-9 && (gaps[2].to_s - 11.8).abs() < 1e-9);
        assert_eq!(gaps[3].why, "no sample");
        assert_eq!(pieces[1].bridged.len(), 1);

        let mut b = Assembler::new(
            GapRules {
                mode: GapMode::Bridge,
                ..rules
            },
            0.0,
        );
        b.row(0, at(0.0, 3.6)).unwrap();
        b.gap(1, 10, None, || "y stale".into());
        assert!(!b.bridgeable());
        let err = b.row(11, at(1.0, 3.6)).unwrap_err();
        let text = err.reason(&rules);
        assert!(
            text.contains("a gap of 1.0 s from 0.1 s to 1.1 s (y stale)"),
            "{text}"
        );
        assert!(
            text.contains("--gaps split") && text.contains("--max-bridge"),
            "{text}"
        );
    }

    #[test]
    fn the_sample_count_is_bounded() {
        let mut a = Assembler::new(
            GapRules {
                mode: GapMode::Bridge,
                max_bridge_s: MAX_BRIDGE_S,
            },
            0.0,
        );
        let mut k = 0;
        let err = loop {
            if let Err(e) = a.row(k, at(k as f64, 3.6)) {
                break e;
            }
            k += 6000;
        };
        assert!(matches!(err, GapError::TooMany { .. }));
        assert!(k as usize <= MAX_SAMPLES + 6000);
    }
}
