//! The second pass over a log: the chosen sender's values of each signal
//! onto the 10 Hz clock by sample-and-hold, a held value older than its
//! staleness limit being missing; missing ticks go to the gap rules
//! ([`crate::cycle::gaps`]). Ticks are made as the messages stream past, and a
//! run of missing ticks is handed over as one count, so a gap of any length
//! costs nothing.

use super::j1939::{Assembler, Column, Reading};
use super::log::LogReader;
use super::survey::{Sender, Survey};
use super::{ImportOptions, Odometer, Opener, Role, Source, TorqueMode, TICK_US};
use crate::cycle::gaps::{field_bit, Assembler as Gaps, Gap, GapError, Missing, Piece};
use crate::cycle::limits::{Lim, Limits};
use crate::cycle::recording::Sample;
use crate::error::{Error, Result};
use std::path::Path;

/// One signal on its way to the clock.
pub struct Track {
    pub column: Column,
    pub role: Role,
    pub source: Source,
    pub sender: Option<Sender>,
    pub stale_us: i64,
    /// Value before the first valid one: the first valid (reference torque,
    /// altitude) or the column's default.
    pub fill: f64,
    /// The signal has a valid value somewhere in the log.
    pub present: bool,
    last: Option<(i64, f64)>,
    odometer: Option<Odometer>,
}

impl Track {
    pub fn new(column: Column, role: Role, source: Source, sender: Option<Sender>) -> Track {
        let odometer = (column == Column::Distance).then(|| Odometer::new(&source));
        Track {
            column,
            role,
            source,
            sender,
            stale_us: i64::MAX,
            fill: column.default_value(),
            present: false,
            last: None,
            odometer,
        }
    }
}

/// What the clock counted besides the pieces.
#[derive(Debug, Default)]
pub struct ClockStats {
    pub torque_below_range: usize,
    pub torque_above_range: usize,
    pub distance_wraps: usize,
    pub distance_resets: usize,
}

struct Clock<'a> {
    tracks: Vec<Track>,
    t0: i64,
    to_us: i64,
    /// Next tick to make.
    k: i64,
    gaps: Gaps,
    mode: TorqueMode,
    t_ref: i64,
    stats: ClockStats,
    limits: &'a Limits,
}

/// Reads the log again and returns the pieces and gaps on a clock from `t0`
/// to `to_us` (log µs).
#[allow(clippy::too_many_arguments)]
pub fn resample(
    path: &Path,
    open: &Opener,
    survey: &Survey,
    tracks: Vec<Track>,
    (t0, to_us): (i64, i64),
    opts: &ImportOptions,
    limits: &Limits,
) -> Result<(Vec<Piece>, Vec<Gap>, ClockStats)> {
    let origin_s = (t0 - survey.first_us) as f64 * 1e-6;
    let mut c = Clock {
        tracks,
        t0,
        to_us,
        k: 0,
        gaps: Gaps::new(opts.gaps, origin_s),
        mode: opts.engine_torque,
        t_ref: survey.first_us,
        stats: ClockStats::default(),
        limits,
    };
    let refuse =
        |e: GapError, line: usize| Error::input(path, line, "time", "", e.reason(&opts.gaps));
    let mut r = LogReader::new(path, open()?, opts.lenient)?;
    let mut asm = Assembler::default();
    while let Some(f) = r.next_frame()? {
        if f.time_us > to_us {
            break;
        }
        if survey.channel.is_some_and(|ch| ch != f.channel) {
            continue;
        }
        let Some(m) = asm.push(&f) else { continue };
        let sender = Some((m.channel, m.source_address));
        let hits: Vec<usize> = (0..c.tracks.len())
            .filter(|&i| c.tracks[i].source.pgn() == m.pgn && c.tracks[i].sender == sender)
            .collect();
        if hits.is_empty() {
            continue;
        }
        c.emit_until(m.time_us).map_err(|e| refuse(e, m.line))?;
        for i in hits {
            if let Some(Reading::Value(v)) = c.tracks[i].source.decode(&m.data) {
                c.update(i, m.time_us, v);
            }
        }
    }
    c.emit_until(to_us + 1).map_err(|e| refuse(e, 0))?;
    for t in &c.tracks {
        if let Some(o) = &t.odometer {
            c.stats.distance_wraps += o.wraps;
            c.stats.distance_resets += o.resets;
        }
    }
    let (pieces, gaps) = c.gaps.finish();
    Ok((pieces, gaps, c.stats))
}

impl Clock<'_> {
    fn update(&mut self, i: usize, t: i64, v: f64) {
        let track = &mut self.tracks[i];
        let v = match &mut track.odometer {
            Some(o) => o.next(v),
            None => v,
        };
        track.last = Some((t, v));
    }

    fn tick_time(&self, k: i64) -> i64 {
        self.t0 + k * TICK_US
    }

    /// Makes every tick before `t_us` (and not after `to_us`).
    fn emit_until(&mut self, t_us: i64) -> Result<(), GapError> {
        let end = (t_us - 1).min(self.to_us);
        while self.tick_time(self.k) <= end {
            let t = self.tick_time(self.k);
            let (s, missing, why) = self.row(t);
            if missing == 0 {
                self.gaps.row(self.k, s)?;
                self.k += 1;
            } else if self.gaps.bridgeable() {
                self.gaps.gap(self.k, 1, Some((s, missing)), || why);
                self.k += 1;
            } else {
                // Too long to bridge, and nothing changes before the next
                // message: missing up to it, in one count.
                let n = (end - t) / TICK_US + 1;
                self.gaps.gap(self.k, n, None, || why);
                self.k += n;
            }
        }
        Ok(())
    }

    /// The value of every column at `t`; the mask of the stale ones and
    /// what they are (empty when none).
    fn row(&mut self, t: i64) -> (Sample, Missing, String) {
        let mut v = [0.0; Column::ALL.len()];
        let mut stale = Vec::new();
        let mut missing: Missing = 0;
        for (i, track) in self.tracks.iter().enumerate() {
            v[i] = match (track.role, track.last) {
                (Role::Unused, _) => 0.0,
                (Role::Constant, last) => last.map_or(track.fill, |l| l.1),
                (Role::Optional, None) => track.fill,
                (_, Some((at, x))) if t - at <= track.stale_us => x,
                (_, last) => {
                    let since = last.map_or("none yet".to_string(), |(at, _)| {
                        format!("last at {:.1} s", (at - self.t_ref) as f64 * 1e-6)
                    });
                    stale.push(format!("{} ({since})", track.column.name()));
                    missing |= match track.column {
                        Column::EngineFriction => field_bit(Column::EngineTorque.name()),
                        c => field_bit(c.name()),
                    };
                    0.0
                }
            };
        }
        let at = |c: Column| v[Column::ALL.iter().position(|&x| x == c).unwrap()];
        let mut pct = at(Column::EngineTorque);
        if self.mode == TorqueMode::Net {
            pct -= at(Column::EngineFriction);
        }
        let (lo, hi) = (0.0, self.limits.get(Lim::TorquePctMax));
        if missing == 0 {
            self.stats.torque_below_range += usize::from(pct < lo);
            self.stats.torque_above_range += usize::from(pct > hi);
        }
        let why = format!("no fresh {}", stale.join(", "));
        let s = Sample {
            time_s: 0.0,
            engine_speed_rpm: at(Column::EngineSpeed),
            engine_ref_torque_nm: at(Column::EngineRefTorque),
            engine_torque_pct: pct.clamp(lo, hi),
            ground_speed_kmh: at(Column::GroundSpeed),
            wheel_speed_kmh: at(Column::WheelSpeed),
            distance_m: at(Column::Distance),
            rear_draft_kn: at(Column::RearDraft),
            pto_speed_rpm: at(Column::PtoSpeed),
            hitch_in_work: at(Column::HitchInWork).round() == 1.0,
            altitude_m: at(Column::Altitude),
        };
        (s, missing, why)
    }
}
