//! The first pass over a log: per signal and sender (channel, source
//! address), how many messages, how many valid values, when the first came,
//! the typical message period; then the sender of each signal is chosen by
//! valid values (not by message count: a sender of "not available" must not
//! win). Memory: one tally per signal and sender, whatever the log's length.

use super::j1939::{Assembler, Column, Reading, TpStats};
use super::log::{LogFormat, LogReader, LogStats};
use super::{ImportOptions, Opener, Role, Source};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// Buckets of the message-interval histogram: quarter octaves from 1 µs.
const HIST: usize = 128;

fn bucket(dt_us: i64) -> usize {
    let x = (dt_us.max(1) as f64).log2() * 4.0;
    (x as usize).min(HIST - 1)
}

fn bucket_top_us(b: usize) -> f64 {
    2f64.powf((b + 1) as f64 / 4.0)
}

/// What one sender sent of one signal.
#[derive(Debug, Clone, PartialEq)]
pub struct Tally {
    pub frames: usize,
    pub valid: usize,
    pub not_available: usize,
    pub error: usize,
    pub short: usize,
    pub first_us: i64,
    pub last_us: i64,
    pub first_valid: Option<(i64, f64)>,
    pub last_valid_us: i64,
    pub max_gap_us: i64,
    pub min_value: f64,
    pub max_value: f64,
    hist: Vec<u32>,
}

impl Tally {
    fn new(t: i64) -> Tally {
        Tally {
            frames: 0,
            valid: 0,
            not_available: 0,
            error: 0,
            short: 0,
            first_us: t,
            last_us: t,
            first_valid: None,
            last_valid_us: t,
            max_gap_us: 0,
            min_value: f64::INFINITY,
            max_value: f64::NEG_INFINITY,
            hist: vec![0; HIST],
        }
    }

    fn add(&mut self, t: i64, r: Option<Reading>) {
        if self.frames > 0 {
            self.hist[bucket(t - self.last_us)] += 1;
        }
        self.frames += 1;
        self.last_us = t;
        match r {
            Some(Reading::Value(v)) => {
                match self.first_valid {
                    None => self.first_valid = Some((t, v)),
                    Some(_) => self.max_gap_us = self.max_gap_us.max(t - self.last_valid_us),
                }
                self.last_valid_us = t;
                self.valid += 1;
                self.min_value = self.min_value.min(v);
                self.max_value = self.max_value.max(v);
            }
            Some(Reading::NotAvailable) => self.not_available += 1,
            Some(Reading::Error) => self.error += 1,
            None => self.short += 1,
        }
    }

    /// The median time between messages, s (None below two messages).
    pub fn median_period_s(&self) -> Option<f64> {
        let n: u32 = self.hist.iter().sum();
        if n == 0 {
            return None;
        }
        let mut seen = 0;
        for (b, &c) in self.hist.iter().enumerate() {
            seen += c;
            if 2 * seen >= n {
                return Some(bucket_top_us(b) * 1e-6);
            }
        }
        None
    }

    pub fn rate_hz(&self) -> f64 {
        if self.frames < 2 || self.last_us <= self.first_us {
            return 0.0;
        }
        (self.frames - 1) as f64 / ((self.last_us - self.first_us) as f64 * 1e-6)
    }
}

/// A sender: channel index and source address.
pub type Sender = (u16, u8);

/// Everything the first pass learnt.
pub struct Survey {
    pub format: LogFormat,
    pub stats: LogStats,
    pub tp: TpStats,
    pub first_us: i64,
    pub last_us: i64,
    pub tallies: BTreeMap<(Column, Sender), Tally>,
    /// Parameter groups no column uses, with message counts.
    pub ignored: BTreeMap<u32, usize>,
    /// Frames on channels `--channel` left out.
    pub other_channel_frames: usize,
    pub channel: Option<u16>,
}

/// Reads the whole log once.
pub fn survey(
    path: &Path,
    open: &Opener,
    sources: &[(Column, Source)],
    opts: &ImportOptions,
) -> Result<Survey> {
    let mut r = LogReader::new(path, open()?, opts.lenient)?;
    let mut asm = Assembler::default();
    let mut s = Survey {
        format: r.format,
        stats: LogStats::default(),
        tp: TpStats::default(),
        first_us: i64::MAX,
        last_us: i64::MIN,
        tallies: BTreeMap::new(),
        ignored: BTreeMap::new(),
        other_channel_frames: 0,
        channel: None,
    };
    while let Some(f) = r.next_frame()? {
        s.first_us = s.first_us.min(f.time_us);
        s.last_us = s.last_us.max(f.time_us);
        if let Some(want) = &opts.channel {
            if r.stats.channels[f.channel as usize] != *want {
                s.other_channel_frames += 1;
                continue;
            }
            s.channel = Some(f.channel);
        }
        let Some(m) = asm.push(&f) else { continue };
        let mut used = false;
        for (column, source) in sources.iter().filter(|(_, src)| src.pgn() == m.pgn) {
            used = true;
            let sender = (m.channel, m.source_address);
            s.tallies
                .entry((*column, sender))
                .or_insert_with(|| Tally::new(m.time_us))
                .add(m.time_us, source.decode(&m.data));
        }
        if !used {
            *s.ignored.entry(m.pgn).or_default() += 1;
        }
    }
    s.stats = r.stats;
    s.tp = asm.finish();
    if s.stats.frames == 0 {
        return Err(Error::input(
            path,
            0,
            "frame",
            "",
            "the log has no CAN data frame",
        ));
    }
    if let (Some(want), None) = (&opts.channel, s.channel) {
        return Err(Error::input(
            path,
            0,
            "channel",
            want,
            format!(
                "--channel {want}: no frame on this channel; the log has {}",
                s.stats.channels.join(", ")
            ),
        ));
    }
    Ok(s)
}

/// Another sender of a signal, for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct OtherSender {
    /// "0x01", or "can1/0x01" when the log has several channels.
    pub name: String,
    pub frames: usize,
    pub valid: usize,
}

impl Survey {
    /// "0x01" or "can1/0x01".
    pub fn sender_name(&self, (ch, sa): Sender) -> String {
        if self.stats.channels.len() > 1 {
            format!("{}/0x{sa:02X}", self.stats.channels[ch as usize])
        } else {
            format!("0x{sa:02X}")
        }
    }

    /// The senders of `column`, most valid values first (then most messages,
    /// then the lower address and channel).
    pub fn senders(&self, column: Column) -> Vec<(Sender, &Tally)> {
        let mut v: Vec<(Sender, &Tally)> = self
            .tallies
            .iter()
            .filter(|((c, _), _)| *c == column)
            .map(|((_, s), t)| (*s, t))
            .collect();
        v.sort_by_key(|((ch, sa), t)| {
            (
                std::cmp::Reverse(t.valid),
                std::cmp::Reverse(t.frames),
                *sa,
                *ch,
            )
        });
        v
    }

    /// The sender used for `column`: `--source-address` for its PGN if
    /// given (refused when that address never sent it), else the most valid.
    pub fn choose(
        &self,
        path: &Path,
        column: Column,
        pgn: u32,
        opts: &ImportOptions,
    ) -> Result<Option<Sender>> {
        let all = self.senders(column);
        let Some(&(_, sa)) = opts.source_addresses.iter().find(|(p, _)| *p == pgn) else {
            return Ok(all.first().map(|s| s.0));
        };
        if let Some((s, _)) = all.iter().find(|((_, a), _)| *a == sa) {
            return Ok(Some(*s));
        }
        let seen: Vec<String> = all
            .iter()
            .map(|(s, t)| format!("{} ({})", self.sender_name(*s), t.frames))
            .collect();
        let seen = if seen.is_empty() {
            "none".to_string()
        } else {
            seen.join(", ")
        };
        Err(Error::input(
            path,
            0,
            "source_address",
            format!("{pgn}=0x{sa:02X}"),
            format!(
                "no message of PGN {pgn} from this source address; seen (messages): {seen}; \
                 give one of them to --source-address"
            ),
        ))
    }
}

/// The staleness limit of a signal: `--stale`, or five of its message
/// periods (at least 0.5 s); constant signals never go stale.
pub fn stale_us(role: Role, tally: &Tally, opts: &ImportOptions) -> i64 {
    if role == Role::Constant {
        return i64::MAX;
    }
    let s = match opts.stale_s {
        Some(s) => s,
        None => (5.0 * tally.median_period_s().unwrap_or(0.1)).max(super::STALE_MIN_S),
    };
    (s * 1e6).round() as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_period_and_rate() {
        let mut t = Tally::new(0);
        for k in 0..100 {
            t.add(k * 50_000, Some(Reading::Value(1.0)));
        }
        t.add(100 * 50_000 + 10_000_000, Some(Reading::NotAvailable));
        let p = t.median_period_s().unwrap();
        assert!((0.05..0.06).contains(&p), "{p}");
        assert_eq!((t.valid, t.not_available, t.max_gap_us), (100, 1, 50_000));
        assert!((t.rate_hz() - 100.0 / 15.0).abs() < 1e-6);
    }
}
