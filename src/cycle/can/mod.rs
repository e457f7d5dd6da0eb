//! Cycles from CAN logs (`tractor-sweep cycles from-can`): candump or Vector
//! ASC frames → J1939 parameter groups (transport protocol reassembled) →
//! the signals of the cycle format (docs/model.md §5), by the standard J1939 /
//! ISO 11783-7 definitions or a DBC → one 10 Hz clock by sample-and-hold →
//! samples the cycle loader accepts. cycles/README.md, "From a CAN log",
//! gives the definitions, their sources and the rules chosen here.
//!
//! The log is read twice as a stream ([`survey`] then [`clock`]): memory is
//! the output samples plus a fixed amount, whatever the log's length. Rules,
//! in short: each signal from the sender with the most valid values (or
//! `--source-address`, `--channel`); engine torque net, SPN 513 − SPN 514;
//! a held value older than its staleness limit is a gap, and gaps follow
//! [`crate::cycle::gaps`]; the clock starts when the required signals are
//! there (the constant reference torque is taken from anywhere in the log,
//! optional signals never delay it); whatever is cut is reported.

pub mod clock;
pub mod dbc;
#[doc(hidden)]
pub mod encode;
pub mod j1939;
pub mod log;
mod report;
pub mod survey;

use self::clock::{resample, Track};
use self::dbc::{DbcMap, DbcSignal};
use self::j1939::{standard, Column, Reading, SignalDef, TpStats};
use self::log::{LogFormat, LogStats};
use self::survey::{stale_us, survey, OtherSender, Survey};
use super::gaps::{cut_cycles, Gap, GapAction, GapRules};
pub use super::gaps::{pass_starts, Cycle, MIN_PASS_US};
use super::limits::Limits;
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};

pub use self::j1939::DISTANCE_WRAP_M;
pub use self::report::{import_record, set_import_table, sidecar_template, toml_list, toml_str};

/// The output clock: 10 Hz, as the reference cycles.
pub const TICK_US: i64 = 100_000;
/// A step back of the distance counter by which it could have crossed its
/// wrap point (within this many metres) is a wrap; any other step back a reset.
pub const WRAP_WINDOW_M: f64 = 100.0;
/// The default staleness limit is five message periods, at least this.
pub const STALE_MIN_S: f64 = 0.5;
/// The clock waits this long after the required signals for optional ones
/// that start with them (their first message in the same bus cycle).
pub const START_GRACE_US: i64 = 1_000_000;

/// Opens the log (again): the import reads it twice.
pub type Opener<'a> = dyn Fn() -> Result<Box<dyn BufRead + 'a>> + 'a;

/// What `engine_torque_pct` is made of.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum TorqueMode {
    /// SPN 513 − SPN 514: the brake torque the cycle format holds.
    #[default]
    Net,
    /// SPN 513 as sent (indicated: includes the engine's friction).
    Indicated,
}

impl TorqueMode {
    pub fn name(self) -> &'static str {
        match self {
            TorqueMode::Net => "net",
            TorqueMode::Indicated => "indicated",
        }
    }
}

/// How the import treats a signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Refused when absent; stale → gap; the clock waits for it.
    Required,
    /// One value per engine (reference torque): taken from anywhere in the log.
    Constant,
    /// Filled when absent or not yet sent; stale once sent → gap.
    Optional,
    /// Not read (the friction for indicated torque).
    Unused,
}

pub fn role(column: Column, mode: TorqueMode) -> Role {
    match column {
        Column::EngineRefTorque => Role::Constant,
        Column::EngineFriction if mode == TorqueMode::Indicated => Role::Unused,
        Column::EngineFriction => Role::Required,
        c if c.required() => Role::Required,
        _ => Role::Optional,
    }
}

/// How to turn one log into cycles.
#[derive(Debug, Clone, Default)]
pub struct ImportOptions {
    /// Time window in seconds since the log's first frame.
    pub from_s: Option<f64>,
    pub to_s: Option<f64>,
    /// One cycle per hitch-in-work pass (each with the headland after it).
    pub split_on_hitch: bool,
    /// Skip and count malformed lines instead of refusing the log.
    pub lenient: bool,
    /// (PGN, source address) pairs that override the most-valid rule.
    pub source_addresses: Vec<(u32, u8)>,
    /// Only frames on this channel (candump interface, ASC channel number).
    pub channel: Option<String>,
    pub dbc: Option<DbcMap>,
    pub engine_torque: TorqueMode,
    /// Staleness limit for every signal, s (default: five message periods).
    pub stale_s: Option<f64>,
    pub gaps: GapRules,
    /// `[limits]` overrides for the check (and the sidecar template).
    pub limits: BTreeMap<String, f64>,
}

/// Where a column's values come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    Standard(&'static SignalDef),
    Dbc(DbcSignal),
}

impl Source {
    pub fn pgn(&self) -> u32 {
        match self {
            Source::Standard(d) => d.pgn,
            Source::Dbc(s) => s.pgn,
        }
    }

    fn decode(&self, data: &[u8]) -> Option<Reading> {
        match self {
            Source::Standard(d) => d.decode(data),
            Source::Dbc(s) => s.decode(data),
        }
    }

    /// E.g. "SPN 190 (EEC1, PGN 61444)".
    pub fn describe(&self) -> String {
        match self {
            Source::Standard(d) => {
                let fine = d.fine.map_or(String::new(), |f| format!("+{}", f.spn));
                format!("SPN {}{fine} ({}, PGN {})", d.spn, d.group, d.pgn)
            }
            Source::Dbc(s) => format!("{} (PGN {})", s.describe(), s.pgn),
        }
    }
}

/// What the decoder saw of one column's signal.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalReport {
    pub column: Column,
    pub role: Role,
    pub source: String,
    pub pgn: u32,
    /// The source address used; None when no message of the PGN was seen.
    pub source_address: Option<u8>,
    /// "0x00", or "can0/0x00" when the log has several channels.
    pub sender: Option<String>,
    /// Messages of the PGN from that sender.
    pub frames: usize,
    pub valid: usize,
    pub not_available: usize,
    pub error: usize,
    /// Messages too short to hold the field.
    pub short: usize,
    pub rate_hz: f64,
    /// First valid value, seconds since the log's first frame.
    pub first_valid_s: Option<f64>,
    /// Longest time between two valid values.
    pub max_gap_s: f64,
    /// A held value older than this is missing (None: never, a constant).
    pub stale_s: Option<f64>,
    /// Other senders of the signal, most valid values first.
    pub other_sources: Vec<OtherSender>,
}

impl SignalReport {
    fn share(&self, n: usize) -> f64 {
        if self.frames == 0 {
            0.0
        } else {
            n as f64 / self.frames as f64
        }
    }
    pub fn not_available_share(&self) -> f64 {
        self.share(self.not_available)
    }
    pub fn error_share(&self) -> f64 {
        self.share(self.error)
    }
}

/// Everything `from-can` tells about a log.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    pub log: PathBuf,
    pub format: LogFormat,
    pub log_stats: LogStats,
    pub tp: TpStats,
    /// Last frame time − first.
    pub span_s: f64,
    pub signals: Vec<SignalReport>,
    /// Parameter groups no column uses, with message counts (most first).
    pub ignored_pgns: Vec<(u32, usize)>,
    /// Frames on other channels than `--channel`.
    pub other_channel_frames: usize,
    /// The clock's window, seconds since the first frame.
    pub start_s: f64,
    pub end_s: f64,
    pub engine_torque: TorqueMode,
    pub torque_below_range: usize,
    pub torque_above_range: usize,
    pub distance_wraps: usize,
    pub distance_resets: usize,
    /// Every stretch cut, bridged or split at, in time order.
    pub gaps: Vec<Gap>,
    pub notes: Vec<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Import {
    pub cycles: Vec<Cycle>,
    pub report: Report,
}

/// Decodes the log `text` (read from `path`) into cycles named after `name`.
pub fn import(path: &Path, text: &str, name: &str, opts: &ImportOptions) -> Result<Import> {
    let open = || -> Result<Box<dyn BufRead + '_>> { Ok(Box::new(text.as_bytes())) };
    import_with(path, &open, name, opts)
}

/// As [`import`], streaming the file at `path`.
pub fn import_file(path: &Path, name: &str, opts: &ImportOptions) -> Result<Import> {
    let open = || -> Result<Box<dyn BufRead>> {
        let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        Ok(Box::new(std::io::BufReader::with_capacity(1 << 18, f)))
    };
    import_with(path, &open, name, opts)
}

fn sources(opts: &ImportOptions) -> Vec<(Column, Source)> {
    Column::ALL
        .iter()
        .map(|&c| {
            let s = match opts.dbc.as_ref().and_then(|d| d.signals.get(&c)) {
                Some(s) => Source::Dbc(s.clone()),
                None => Source::Standard(standard(c)),
            };
            (c, s)
        })
        .collect()
}

/// The log's `[limits]` for the check, from `--limit`.
fn limits_of(path: &Path, opts: &ImportOptions) -> Result<Limits> {
    Limits::with_overrides(&opts.limits).map_err(|(key, reason)| {
        let v = opts.limits.get(&key).copied().unwrap_or(f64::NAN);
        Error::input(path, 0, "--limit", format!("{key}={v}"), reason)
    })
}

fn import_with(path: &Path, open: &Opener, name: &str, opts: &ImportOptions) -> Result<Import> {
    let limits = limits_of(path, opts)?;
    let sources = sources(opts);
    let survey = survey(path, open, &sources, opts)?;
    let rel_s = |t: i64| (t - survey.first_us) as f64 * 1e-6;
    let (tracks, signals) = choose_all(path, &survey, &sources, opts)?;
    let (t0, to_us, waited) = window(path, &survey, &tracks, opts)?;
    let mut notes = fill_notes(&signals, &tracks, rel_s(t0));
    let (pieces, mut gaps, cs) = resample(path, open, &survey, tracks, (t0, to_us), opts, &limits)?;
    if let Some(g) = waited {
        gaps.insert(0, g);
    }
    let last_tick = t0 + (to_us - t0) / TICK_US * TICK_US;
    let cycles = cut_cycles(path, name, pieces, opts.split_on_hitch, &limits, &mut notes)?;
    let mut ignored_pgns: Vec<(u32, usize)> = survey.ignored.clone().into_iter().collect();
    ignored_pgns.sort_by_key(|&(p, n)| (std::cmp::Reverse(n), p));
    let report = Report {
        log: path.to_path_buf(),
        format: survey.format,
        log_stats: survey.stats.clone(),
        tp: survey.tp,
        span_s: rel_s(survey.last_us),
        signals,
        ignored_pgns,
        other_channel_frames: survey.other_channel_frames,
        start_s: rel_s(t0),
        end_s: rel_s(last_tick),
        engine_torque: opts.engine_torque,
        torque_below_range: cs.torque_below_range,
        torque_above_range: cs.torque_above_range,
        distance_wraps: cs.distance_wraps,
        distance_resets: cs.distance_resets,
        gaps,
        notes,
    };
    Ok(Import { cycles, report })
}

/// The sender, staleness and fill of every column, and the refusal of a log
/// without a required signal.
fn choose_all(
    path: &Path,
    survey: &Survey,
    sources: &[(Column, Source)],
    opts: &ImportOptions,
) -> Result<(Vec<Track>, Vec<SignalReport>)> {
    let mut tracks = Vec::new();
    let mut signals = Vec::new();
    for (column, source) in sources {
        let role = role(*column, opts.engine_torque);
        let sender = match role {
            Role::Unused => None,
            _ => survey.choose(path, *column, source.pgn(), opts)?,
        };
        let tally = sender.and_then(|s| survey.tallies.get(&(*column, s)));
        let mut track = Track::new(*column, role, source.clone(), sender);
        if let Some(t) = tally {
            track.stale_us = stale_us(role, t, opts);
            track.present = t.valid > 0;
            let keeps_first = role == Role::Constant || *column == Column::Altitude;
            if let (true, Some((_, v))) = (keeps_first, t.first_valid) {
                track.fill = v;
            }
        }
        let rel = |us: i64| (us - survey.first_us) as f64 * 1e-6;
        let others = survey
            .senders(*column)
            .into_iter()
            .filter(|(s, _)| Some(*s) != sender)
            .map(|(s, t)| OtherSender {
                name: survey.sender_name(s),
                frames: t.frames,
                valid: t.valid,
            })
            .collect();
        signals.push(SignalReport {
            column: *column,
            role,
            source: source.describe(),
            pgn: source.pgn(),
            source_address: sender.map(|s| s.1),
            sender: sender.map(|s| survey.sender_name(s)),
            frames: tally.map_or(0, |t| t.frames),
            valid: tally.map_or(0, |t| t.valid),
            not_available: tally.map_or(0, |t| t.not_available),
            error: tally.map_or(0, |t| t.error),
            short: tally.map_or(0, |t| t.short),
            rate_hz: tally.map_or(0.0, |t| t.rate_hz()),
            first_valid_s: tally.and_then(|t| t.first_valid).map(|v| rel(v.0)),
            max_gap_s: tally.map_or(0.0, |t| t.max_gap_us as f64 * 1e-6),
            stale_s: (track.stale_us < i64::MAX).then_some(track.stale_us as f64 * 1e-6),
            other_sources: others,
        });
        tracks.push(track);
    }
    refuse_missing(path, &signals, opts)?;
    Ok((tracks, signals))
}

fn refuse_missing(path: &Path, signals: &[SignalReport], opts: &ImportOptions) -> Result<()> {
    let needed = |r: &&SignalReport| matches!(r.role, Role::Required | Role::Constant);
    let missing: Vec<&SignalReport> = signals
        .iter()
        .filter(needed)
        .filter(|r| r.valid == 0)
        .collect();
    let Some(first) = missing.first() else {
        return Ok(());
    };
    let text: Vec<String> = missing
        .iter()
        .map(|r| {
            let seen = if r.frames == 0 {
                "no message".to_string()
            } else {
                format!(
                    "{} messages, none valid ({} not available, {} error)",
                    r.frames, r.not_available, r.error
                )
            };
            format!("{}: {}: {seen}", r.column.name(), r.source)
        })
        .collect();
    let mut reason = format!("required signal missing from the log: {}", text.join("; "));
    if missing.iter().any(|r| r.column == Column::EngineFriction) {
        reason.push_str(
            "; the net (brake) torque the cycle format holds is SPN 513 − SPN 514 (J1939-71): \
             give --engine-torque indicated to write SPN 513 as it is (engine power then \
             includes the engine's friction, and the sidecar says so)",
        );
    }
    if opts.channel.is_none() && opts.source_addresses.is_empty() {
        reason.push_str("; --channel and --source-address pick another sender");
    }
    Err(Error::input(path, 0, first.column.name(), "", reason))
}

/// The first tick (when the required signals are there, and those optional
/// ones that start with them), the last, and the cut before the first.
fn window(
    path: &Path,
    survey: &Survey,
    tracks: &[Track],
    opts: &ImportOptions,
) -> Result<(i64, i64, Option<Gap>)> {
    let first_valid = |t: &Track| {
        let tally = survey.tallies.get(&(t.column, t.sender?))?;
        tally.first_valid.map(|v| v.0)
    };
    let required: Vec<(&Track, i64)> = tracks
        .iter()
        .filter(|t| t.role == Role::Required)
        .filter_map(|t| Some((t, first_valid(t)?)))
        .collect();
    let t_req = required
        .iter()
        .map(|r| r.1)
        .max()
        .unwrap_or(survey.first_us);
    let with_them = tracks
        .iter()
        .filter(|t| t.role == Role::Optional)
        .filter_map(first_valid)
        .filter(|&f| f <= t_req + START_GRACE_US);
    let rel_s = |t: i64| (t - survey.first_us) as f64 * 1e-6;
    let from_us = survey.first_us + opts.from_s.map_or(0, |s| (s * 1e6).round() as i64);
    let to_us = opts.to_s.map_or(survey.last_us, |s| {
        survey
            .last_us
            .min(survey.first_us + (s * 1e6).round() as i64)
    });
    let t0 = with_them.fold(t_req, i64::max).max(from_us);
    if t0 > to_us {
        return Err(Error::input(
            path,
            0,
            "time",
            format!("{:.3}", rel_s(to_us)),
            format!(
                "no 10 Hz sample in the window: the required signals have a value only from \
                 {:.3} s (seconds since the first frame; log spans {:.3} s): widen --from/--to",
                rel_s(t_req),
                rel_s(survey.last_us)
            ),
        ));
    }
    let waited: Vec<String> = required
        .iter()
        .filter(|r| r.1 > from_us)
        .map(|(t, f)| format!("{} (first at {:.3} s)", t.column.name(), rel_s(*f)))
        .collect();
    let cut = (t0 > from_us).then(|| Gap {
        from_s: rel_s(from_us),
        to_s: rel_s(t0),
        action: GapAction::CutStart,
        why: if waited.is_empty() {
            "the first message of the optional signals".to_string()
        } else {
            format!("waiting for {}", waited.join(", "))
        },
    });
    Ok((t0, to_us, cut))
}

/// Notes on values the log did not give where they were needed.
fn fill_notes(signals: &[SignalReport], tracks: &[Track], t0_s: f64) -> Vec<String> {
    let mut notes = Vec::new();
    for (r, t) in signals.iter().zip(tracks) {
        match r.role {
            Role::Optional if r.valid == 0 => notes.push(format!(
                "{}: no valid {} in the log, written as {}",
                r.column.name(),
                r.source,
                r.column.default_value()
            )),
            Role::Optional | Role::Constant => {
                let Some(first) = r.first_valid_s.filter(|&f| f > t0_s + 1e-9) else {
                    continue;
                };
                let what = if r.role == Role::Constant {
                    "a constant of the engine, used from the start"
                } else {
                    "the value before it"
                };
                notes.push(format!(
                    "{}: first valid value at {first:.1} s; {} written as {} ({what})",
                    r.column.name(),
                    format_args!("{:.1}–{first:.1} s", t0_s),
                    t.fill
                ));
            }
            _ => {}
        }
    }
    notes
}

/// A continuous distance from a counter, one value at a time: steps back
/// across the wrap point (within [`WRAP_WINDOW_M`]) count the way round,
/// other steps back (a reset, e.g. after key-off) add nothing.
#[derive(Debug, Clone)]
pub struct Odometer {
    modulus: Option<f64>,
    prev: Option<f64>,
    odo: f64,
    pub wraps: usize,
    pub resets: usize,
}

impl Odometer {
    pub fn with_modulus(modulus: Option<f64>) -> Odometer {
        Odometer {
            modulus,
            prev: None,
            odo: 0.0,
            wraps: 0,
            resets: 0,
        }
    }

    /// The counter's modulus: it starts again at 0 after its largest valid value.
    pub fn new(source: &Source) -> Odometer {
        Odometer::with_modulus(match source {
            Source::Standard(_) => Some(DISTANCE_WRAP_M),
            Source::Dbc(s) if !s.signed => {
                Some((j1939::valid_max(s.bits) + 1) as f64 * s.factor * s.to_column)
            }
            Source::Dbc(_) => None,
        })
    }

    pub fn next(&mut self, x: f64) -> f64 {
        if let Some(prev) = self.prev {
            let step = x - prev;
            if step >= 0.0 {
                self.odo += step;
            } else if let Some(m) = self.modulus.filter(|m| m - prev + x <= WRAP_WINDOW_M) {
                self.odo += m - prev + x;
                self.wraps += 1;
            } else {
                self.resets += 1;
            }
        }
        self.prev = Some(x);
        self.odo
    }
}

/// [`Odometer`] over a series. Returns the odometer, wraps and resets.
pub fn odometer(raw: &[(i64, f64)], modulus: Option<f64>) -> (Vec<(i64, f64)>, usize, usize) {
    let mut o = Odometer::with_modulus(modulus);
    let out = raw.iter().map(|&(t, x)| (t, o.next(x))).collect();
    (out, o.wraps, o.resets)
}

/// A lower-case operation key from a file stem ('_' for anything else).
pub fn operation_key(stem: &str) -> String {
    let key: String = stem
        .chars()
        .map(|c| {
            let c = c.to_ascii_lowercase();
            if c.is_ascii_lowercase() || c.is_ascii_digit() {
                c
            } else {
                '_'
            }
        })
        .collect();
    if key.is_empty() {
        "cycle".into()
    } else {
        key
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odometer_wraps_and_resets() {
        let m = DISTANCE_WRAP_M;
        let raw = [
            (0, m - 0.5),
            (1, m - 0.2),
            (2, 0.3),
            (3, 1.0),
            (4, 0.0),
            (5, 0.25),
        ];
        let (odo, w, r) = odometer(&raw, Some(m));
        let d: Vec<f64> = odo.iter().map(|x| (x.1 * 1e6).round() / 1e6).collect();
        assert_eq!(d, vec![0.0, 0.3, 0.8, 1.5, 1.5, 1.75]);
        assert_eq!((w, r), (1, 1));
    }

    #[test]
    fn passes_join_short_gaps_and_skip_short_runs() {
        let f = |s: &str| s.chars().map(|c| c == '1').collect::<Vec<_>>();
        assert_eq!(pass_starts(&f("0011110001111100011"), 3), vec![2, 9]);
        assert_eq!(pass_starts(&f("0111101111000"), 3), vec![1]);
        assert_eq!(pass_starts(&f("00100"), 3), Vec::<usize>::new());
    }

    #[test]
    fn the_template_loads() {
        let t = sidecar_template("Field 12 (east)", "a\"b.log");
        let meta = crate::cycle::recording::parse_meta(Path::new("x.toml"), &t).unwrap();
        assert_eq!(meta.operation, "field_12__east_");
        assert_eq!((meta.width_m, meta.trailer_mass_kg), (None, None));
        assert_eq!(meta.time_share, 1.0);
    }
}
