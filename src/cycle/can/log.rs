//! CAN log text formats, read as a stream (memory independent of the log's
//! length): Linux `candump -l` (`(1700000000.123456) can0
//! 18FEF100#0011223344556677`), candump's display format (`can0  18FEF100
//! [8]  00 11 …`, with `-ta`, `-tz`, `-td` or `-tA` timestamps in front), and
//! Vector ASC (`date`/`base`/`timestamps` header, `0.012345 1  18FEF100x  Rx
//! d 8 00 11 …` frame lines).
//!
//! Times are kept in integer microseconds, so a 10 Hz clock laid over them
//! never lands a hair before a frame it should include. Frames come back in
//! time order: small backward steps (merged interfaces, buffered writes) are
//! sorted in a window of [`MAX_BACKWARD_US`], a larger step back is refused,
//! since it means two recordings were joined (or one stray timestamp).

use crate::error::{Error, Result};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::io::BufRead;
use std::path::{Path, PathBuf};

/// Largest backward time step that is sorted rather than refused.
pub const MAX_BACKWARD_US: i64 = 1_000_000;
/// Lines read ahead to recognise the format and the kind of timestamps.
pub const PROBE_LINES: usize = 256;
/// Distinct channels (interfaces) a log may name.
pub const MAX_CHANNELS: usize = 64;

/// One classical CAN data frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// candump: Unix time (or since the first frame); ASC: time since the
    /// start of the measurement.
    pub time_us: i64,
    pub id: u32,
    /// 29-bit identifier (J1939); false for 11-bit.
    pub extended: bool,
    pub len: u8,
    pub data: [u8; 8],
    /// 1-based line in the log (0 for frames made in memory).
    pub line: usize,
    /// Index into [`LogStats::channels`] (0 for frames made in memory).
    pub channel: u16,
}

impl Frame {
    /// A 29-bit frame; `data` is cut to 8 bytes.
    pub fn extended(time_us: i64, id: u32, data: &[u8]) -> Frame {
        let mut d = [0u8; 8];
        let len = data.len().min(8);
        d[..len].copy_from_slice(&data[..len]);
        Frame {
            time_us,
            id,
            extended: true,
            len: len as u8,
            data: d,
            line: 0,
            channel: 0,
        }
    }

    pub fn data(&self) -> &[u8] {
        &self.data[..self.len as usize]
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogFormat {
    Candump,
    /// candump's display format (`candump can0`, `candump -ta can0`).
    CandumpDisplay,
    Asc,
}

impl LogFormat {
    pub fn name(self) -> &'static str {
        match self {
            LogFormat::Candump => "candump -l",
            LogFormat::CandumpDisplay => "candump display",
            LogFormat::Asc => "Vector ASC",
        }
    }
}

/// What the reader saw besides the frames it kept.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LogStats {
    pub lines: usize,
    /// Data frames kept (both identifier lengths).
    pub frames: usize,
    /// 11-bit frames: kept, but J1939 decoding skips them.
    pub standard_frames: usize,
    pub remote_frames: usize,
    pub error_frames: usize,
    /// CAN FD frames, skipped: J1939 on classical CAN is what tractors send.
    pub fd_frames: usize,
    /// ASC events that are not frames (start of measurement, statistics, …).
    pub other_events: usize,
    /// ASC `TxRq` lines: a transmit request, not a frame on the bus.
    pub tx_requests: usize,
    /// Lines skipped as malformed under `lenient` (the first 100, 1-based) and their count.
    pub malformed_lines: Vec<usize>,
    pub malformed: usize,
    /// Frames whose time is before an earlier line's, sorted into place.
    pub out_of_order: usize,
    pub max_backward_us: i64,
    /// Channel (interface) names in order of appearance.
    pub channels: Vec<String>,
    /// How the timestamps were read, e.g. "absolute (-ta)".
    pub time_form: &'static str,
}

/// A log read whole: its frames in time order and what was skipped (for
/// tests and small logs; the importer streams with [`LogReader`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    pub format: LogFormat,
    pub frames: Vec<Frame>,
    pub stats: LogStats,
}

/// Reads a whole log from text.
pub fn parse_log(path: &Path, text: &str, lenient: bool) -> Result<Log> {
    let mut r = LogReader::new(path, std::io::Cursor::new(text.as_bytes()), lenient)?;
    let mut frames = Vec::new();
    while let Some(f) = r.next_frame()? {
        frames.push(f);
    }
    Ok(Log {
        format: r.format,
        frames,
        stats: r.stats,
    })
}

/// The format of a log from its first meaningful line.
pub fn detect_format(line: &str) -> Option<LogFormat> {
    let line = line.trim();
    let tokens: Vec<&str> = line.split_whitespace().collect();
    let bracket = |t: &&str| t.starts_with('[') && t.ends_with(']');
    if tokens.iter().any(bracket) {
        return Some(LogFormat::CandumpDisplay);
    }
    if line.starts_with('(') {
        return Some(LogFormat::Candump);
    }
    let first = tokens.first().copied().unwrap_or("");
    let asc_words = ["date", "base", "begin", "//", "internal", "no"];
    if asc_words.iter().any(|w| first.eq_ignore_ascii_case(w))
        || line.starts_with("//")
        || parse_time_us(first).is_some()
    {
        return Some(LogFormat::Asc);
    }
    None
}

/// A frame in the reordering window, ordered by time, then by line.
#[derive(PartialEq, Eq, PartialOrd, Ord)]
struct Queued(i64, usize, FrameKey);

#[derive(PartialEq, Eq, PartialOrd, Ord)]
struct FrameKey([u8; 8], u32, u8, bool, u16);

impl Queued {
    fn new(f: &Frame) -> Queued {
        Queued(
            f.time_us,
            f.line,
            FrameKey(f.data, f.id, f.len, f.extended, f.channel),
        )
    }
    fn frame(self) -> Frame {
        let Queued(time_us, line, FrameKey(data, id, len, extended, channel)) = self;
        Frame {
            time_us,
            id,
            extended,
            len,
            data,
            line,
            channel,
        }
    }
}

/// The ASC header state.
#[derive(Default)]
struct AscState {
    dec: bool,
    relative: bool,
    last_us: i64,
}

/// A streaming reader: frames in time order, one at a time.
pub struct LogReader<R> {
    path: PathBuf,
    src: R,
    lenient: bool,
    pub format: LogFormat,
    pub stats: LogStats,
    /// Lines read ahead for the probe, not yet parsed.
    probe: std::collections::VecDeque<(usize, String)>,
    line_no: usize,
    buf: Vec<u8>,
    asc: AscState,
    /// candump display: `-td` deltas (summed), else times as written.
    delta: bool,
    delta_us: i64,
    window: BinaryHeap<Reverse<Queued>>,
    latest: Option<(i64, usize)>,
    eof: bool,
}

impl<R: BufRead> LogReader<R> {
    /// Reads up to [`PROBE_LINES`] lines to tell the format (and, for the
    /// display format, the kind of timestamps).
    pub fn new(path: &Path, src: R, lenient: bool) -> Result<Self> {
        let mut r = LogReader {
            path: path.to_path_buf(),
            src,
            lenient,
            format: LogFormat::Candump,
            stats: LogStats::default(),
            probe: Default::default(),
            line_no: 0,
            buf: Vec::new(),
            asc: AscState::default(),
            delta: false,
            delta_us: 0,
            window: BinaryHeap::new(),
            latest: None,
            eof: false,
        };
        while r.probe.len() < PROBE_LINES {
            match r.read_line()? {
                Some(l) => r.probe.push_back(l),
                None => break,
            }
        }
        let first = r.probe.iter().find(|(_, l)| !l.trim().is_empty());
        r.format = match first.map(|(_, l)| detect_format(l)) {
            Some(Some(f)) => f,
            _ => {
                let (n, l) = first.cloned().unwrap_or((0, String::new()));
                return Err(Error::input(
                    path,
                    n,
                    "line",
                    l.trim(),
                    "neither a candump log (`candump -l`, or candump's display format with \
                     -ta/-tz/-td/-tA timestamps) nor a Vector ASC log",
                ));
            }
        };
        r.stats.time_form = r.probe_times()?;
        Ok(r)
    }

    fn read_line(&mut self) -> Result<Option<(usize, String)>> {
        self.buf.clear();
        let n = self
            .src
            .read_until(b'\n', &mut self.buf)
            .map_err(|e| Error::io(&self.path, e))?;
        if n == 0 {
            return Ok(None);
        }
        self.line_no += 1;
        self.stats.lines = self.line_no;
        Ok(Some((
            self.line_no,
            String::from_utf8_lossy(&self.buf).into_owned(),
        )))
    }

    /// How the timestamps are written; for the display format, `-td` deltas
    /// are told from the others by going back by more than 1 ms on more than
    /// one line in 20 of the probe.
    fn probe_times(&mut self) -> Result<&'static str> {
        Ok(match self.format {
            LogFormat::Candump => "absolute (candump -l)",
            LogFormat::Asc => "as the ASC header says",
            LogFormat::CandumpDisplay => {
                let stamps: Vec<(usize, Option<i64>)> = self
                    .probe
                    .iter()
                    .filter(|(_, l)| !l.trim().is_empty())
                    .map(|(n, l)| (*n, display_stamp(l).map(|(t, _)| t)))
                    .collect();
                let Some(&(n, _)) = stamps.iter().find(|(_, t)| t.is_none()) else {
                    let t: Vec<i64> = stamps.iter().filter_map(|s| s.1).collect();
                    // Deltas fall back on many lines (after each long
                    // interval); a log of times goes back rarely and little.
                    let back = t.windows(2).filter(|w| w[1] < w[0] - 1_000).count();
                    self.delta = t.len() > 20 && back * 20 > t.len();
                    return Ok(if self.delta {
                        "deltas (candump -td), summed"
                    } else {
                        "as written (candump -ta, -tz or -tA)"
                    });
                };
                let line = self.probe.iter().find(|p| p.0 == n).map(|p| p.1.trim());
                return Err(Error::input(
                    &self.path,
                    n,
                    "timestamp",
                    line.unwrap_or(""),
                    "candump's display format without a timestamp: there is no time to put \
                     the frames on a clock; record with `candump -l` (a log file) or \
                     `candump -ta` (timestamps in front)",
                ));
            }
        })
    }

    /// The next frame in time order, or None at the end of the log.
    pub fn next_frame(&mut self) -> Result<Option<Frame>> {
        loop {
            if let Some(Reverse(q)) = self.window.peek() {
                let ready = self.eof || self.latest.is_some_and(|l| q.0 < l.0 - MAX_BACKWARD_US);
                if ready {
                    let Reverse(q) = self.window.pop().unwrap();
                    self.stats.frames += 1;
                    return Ok(Some(q.frame()));
                }
            }
            if self.eof {
                return Ok(None);
            }
            let next = match self.probe.pop_front() {
                Some(l) => Some(l),
                None => self.read_line()?,
            };
            let Some((n, text)) = next else {
                self.eof = true;
                continue;
            };
            if let Some(f) = self.parse_line(n, &text)? {
                self.queue(f)?;
            }
        }
    }

    fn queue(&mut self, f: Frame) -> Result<()> {
        if let Some((latest, at)) = self.latest {
            if f.time_us < latest {
                let back = latest - f.time_us;
                if back > MAX_BACKWARD_US {
                    return Err(Error::input(
                        &self.path,
                        f.line,
                        "timestamp",
                        format_us(f.time_us),
                        format!(
                            "time goes back {:.3} s from line {at} ({}): more than {} s, so two \
                             recordings are joined (split the log) or one of the two lines has a \
                             stray timestamp (remove it)",
                            back as f64 * 1e-6,
                            format_us(latest),
                            MAX_BACKWARD_US as f64 * 1e-6
                        ),
                    ));
                }
                self.stats.out_of_order += 1;
                self.stats.max_backward_us = self.stats.max_backward_us.max(back);
            }
        }
        if self.latest.is_none_or(|l| f.time_us > l.0) {
            self.latest = Some((f.time_us, f.line));
        }
        self.window.push(Reverse(Queued::new(&f)));
        Ok(())
    }

    /// A malformed line: an error, or counted when lenient.
    fn malformed(&mut self, line: usize, column: &str, value: &str, reason: &str) -> Result<()> {
        if self.lenient {
            self.stats.malformed += 1;
            if self.stats.malformed_lines.len() < 100 {
                self.stats.malformed_lines.push(line);
            }
            Ok(())
        } else {
            Err(Error::input(
                &self.path,
                line,
                column,
                value,
                format!("{reason} (--lenient skips such lines)"),
            ))
        }
    }

    fn parse_line(&mut self, n: usize, raw: &str) -> Result<Option<Frame>> {
        let l = raw.trim();
        if l.is_empty() {
            return Ok(None);
        }
        match self.format {
            LogFormat::Candump => self.candump(n, l),
            LogFormat::CandumpDisplay => self.display(n, l),
            LogFormat::Asc => self.asc(n, l),
        }
    }

    fn channel(&mut self, n: usize, name: &str) -> Result<Option<u16>> {
        if let Some(i) = self.stats.channels.iter().position(|c| c == name) {
            return Ok(Some(i as u16));
        }
        if self.stats.channels.len() >= MAX_CHANNELS {
            self.malformed(
                n,
                "channel",
                name,
                &format!("more than {MAX_CHANNELS} channels"),
            )?;
            return Ok(None);
        }
        self.stats.channels.push(name.to_string());
        Ok(Some((self.stats.channels.len() - 1) as u16))
    }

    fn candump(&mut self, n: usize, l: &str) -> Result<Option<Frame>> {
        const SHAPE: &str = "expected '(seconds.micros) interface ID#DATA'";
        let Some((ts, rest)) = l.strip_prefix('(').and_then(|r| r.split_once(')')) else {
            self.malformed(n, "line", l, SHAPE)?;
            return Ok(None);
        };
        let Some(time_us) = parse_time_us(ts) else {
            self.malformed(n, "timestamp", ts, "not a time in seconds")?;
            return Ok(None);
        };
        // Tokens after the frame (direction flags of newer candump) are ignored.
        let mut tokens = rest.split_whitespace();
        let (Some(iface), Some(frame)) = (tokens.next(), tokens.next()) else {
            self.malformed(n, "line", l, SHAPE)?;
            return Ok(None);
        };
        let Some((id_hex, data_hex)) = frame.split_once('#') else {
            self.malformed(n, "frame", frame, "expected ID#DATA")?;
            return Ok(None);
        };
        if data_hex.starts_with('#') {
            self.stats.fd_frames += 1;
            return Ok(None);
        }
        let Some((id, extended)) = self.candump_id(n, id_hex)? else {
            return Ok(None);
        };
        if data_hex.starts_with(['R', 'r']) {
            self.stats.remote_frames += 1;
            return Ok(None);
        }
        let Some(bytes) = hex_bytes(data_hex) else {
            let why = "data must be 0 to 8 bytes of two hex digits each";
            self.malformed(n, "data", data_hex, why)?;
            return Ok(None);
        };
        let Some(ch) = self.channel(n, iface)? else {
            return Ok(None);
        };
        Ok(Some(self.frame(time_us, id, extended, &bytes, n, ch)))
    }

    /// A candump id (3 or 8 hex digits); None for an error frame or a bad id.
    fn candump_id(&mut self, n: usize, id_hex: &str) -> Result<Option<(u32, bool)>> {
        let extended = match id_hex.len() {
            3 => false,
            8 => true,
            _ => {
                self.malformed(n, "id", id_hex, "a CAN id has 3 or 8 hex digits")?;
                return Ok(None);
            }
        };
        let Ok(id) = u32::from_str_radix(id_hex, 16) else {
            self.malformed(n, "id", id_hex, "not a hex CAN id")?;
            return Ok(None);
        };
        if extended && id & 0x2000_0000 != 0 {
            self.stats.error_frames += 1;
            return Ok(None);
        }
        Ok(Some((id & 0x1FFF_FFFF, extended)))
    }

    /// `(stamp)  can0  18FEF100   [8]  00 11 22 33 44 55 66 77  '..."..'`.
    fn display(&mut self, n: usize, l: &str) -> Result<Option<Frame>> {
        let Some((t, rest)) = display_stamp(l) else {
            self.malformed(n, "timestamp", l, "no timestamp in front of the frame")?;
            return Ok(None);
        };
        let time_us = if self.delta {
            self.delta_us = self.delta_us.saturating_add(t);
            self.delta_us
        } else {
            t
        };
        let tokens: Vec<&str> = rest.split_whitespace().collect();
        let Some(k) = tokens.iter().position(|t| t.starts_with('[')) else {
            self.malformed(n, "line", l, "expected 'interface ID [LEN] BYTES…'")?;
            return Ok(None);
        };
        // `-x` adds "RX - -" between interface and id.
        let (Some(iface), Some(id_hex)) = (tokens.first(), k.checked_sub(1).map(|i| tokens[i]))
        else {
            self.malformed(n, "line", l, "expected 'interface ID [LEN] BYTES…'")?;
            return Ok(None);
        };
        let Some((id, extended)) = self.candump_id(n, id_hex)? else {
            return Ok(None);
        };
        let len_tok = tokens[k];
        let Some(len) = len_tok
            .strip_prefix('[')
            .and_then(|t| t.strip_suffix(']'))
            .and_then(|t| t.parse::<usize>().ok())
        else {
            self.malformed(n, "dlc", len_tok, "expected [0] to [8]")?;
            return Ok(None);
        };
        if len > 8 {
            self.stats.fd_frames += 1;
            return Ok(None);
        }
        let after = &tokens[k + 1..];
        if after
            .first()
            .is_some_and(|w| w.eq_ignore_ascii_case("remote"))
        {
            self.stats.remote_frames += 1;
            return Ok(None);
        }
        let bytes: Option<Vec<u8>> = (0..len)
            .map(|i| {
                let t = after.get(i)?;
                (t.len() == 2).then(|| u8::from_str_radix(t, 16).ok())?
            })
            .collect();
        let Some(bytes) = bytes else {
            let why = format!("[{len}] needs {len} bytes of two hex digits");
            self.malformed(n, "data", l, &why)?;
            return Ok(None);
        };
        let Some(ch) = self.channel(n, iface)? else {
            return Ok(None);
        };
        Ok(Some(self.frame(time_us, id, extended, &bytes, n, ch)))
    }

    fn asc(&mut self, n: usize, l: &str) -> Result<Option<Frame>> {
        if l.starts_with("//") {
            return Ok(None);
        }
        let mut tokens = l.split_whitespace();
        let first = tokens.next().unwrap_or("");
        match first.to_ascii_lowercase().as_str() {
            "date" | "begin" | "end" | "internal" | "no" => return Ok(None),
            "base" => {
                self.asc_base(n, l)?;
                return Ok(None);
            }
            _ => {}
        }
        let Some(t) = parse_time_us(first) else {
            self.malformed(n, "line", l, "not an ASC header or event line")?;
            return Ok(None);
        };
        let time_us = if self.asc.relative {
            match self.asc.last_us.checked_add(t) {
                Some(x) => x,
                None => {
                    self.malformed(n, "timestamp", first, "relative times add up past 10^12 s")?;
                    return Ok(None);
                }
            }
        } else {
            t
        };
        self.asc.last_us = time_us;
        let rest: Vec<&str> = tokens.collect();
        self.asc_event(n, l, time_us, &rest)
    }

    /// "base hex|dec  timestamps absolute|relative".
    fn asc_base(&mut self, n: usize, l: &str) -> Result<()> {
        let words: Vec<String> = l
            .split_whitespace()
            .skip(1)
            .map(|t| t.to_ascii_lowercase())
            .collect();
        match words.first().map(String::as_str) {
            Some("hex") => self.asc.dec = false,
            Some("dec") => self.asc.dec = true,
            _ => return self.malformed(n, "base", l, "expected 'base hex' or 'base dec'"),
        }
        if let Some(k) = words.iter().position(|w| w == "timestamps") {
            match words.get(k + 1).map(String::as_str) {
                Some("absolute") => self.asc.relative = false,
                Some("relative") => self.asc.relative = true,
                _ => {
                    let why = "expected 'timestamps absolute' or 'timestamps relative'";
                    return self.malformed(n, "timestamps", l, why);
                }
            }
        }
        Ok(())
    }

    /// One ASC event after its timestamp: a frame on a numbered channel, or
    /// something else (counted).
    fn asc_event(&mut self, n: usize, l: &str, time_us: i64, t: &[&str]) -> Result<Option<Frame>> {
        let is_channel = t
            .first()
            .is_some_and(|c| c.bytes().all(|b| b.is_ascii_digit()));
        if !is_channel {
            if t.first().is_some_and(|c| c.eq_ignore_ascii_case("canfd")) {
                self.stats.fd_frames += 1;
            } else {
                self.stats.other_events += 1;
            }
            return Ok(None);
        }
        let dir = t.get(2).map(|d| d.to_ascii_lowercase());
        match dir.as_deref() {
            Some("rx" | "tx") => {}
            Some("txrq") => {
                self.stats.tx_requests += 1;
                return Ok(None);
            }
            _ => {
                if t.get(1)
                    .is_some_and(|w| w.eq_ignore_ascii_case("errorframe"))
                {
                    self.stats.error_frames += 1;
                } else {
                    self.stats.other_events += 1;
                }
                return Ok(None);
            }
        }
        let Some((id, extended)) = self.asc_id(n, t[1])? else {
            return Ok(None);
        };
        match t.get(3).map(|k| k.to_ascii_lowercase()).as_deref() {
            Some("r") => {
                self.stats.remote_frames += 1;
                Ok(None)
            }
            Some("d") => {
                let Some(bytes) = self.asc_data(n, l, &t[4..])? else {
                    return Ok(None);
                };
                let Some(ch) = self.channel(n, t[0])? else {
                    return Ok(None);
                };
                Ok(Some(self.frame(time_us, id, extended, &bytes, n, ch)))
            }
            _ => {
                self.malformed(n, "line", l, "a frame line needs 'd DLC BYTES…' or 'r'")?;
                Ok(None)
            }
        }
    }

    fn asc_id(&mut self, n: usize, id_tok: &str) -> Result<Option<(u32, bool)>> {
        let (digits, extended) = match id_tok.strip_suffix(['x', 'X']) {
            Some(d) => (d, true),
            None => (id_tok, false),
        };
        let radix = if self.asc.dec { 10 } else { 16 };
        let Ok(id) = u32::from_str_radix(digits, radix) else {
            self.malformed(n, "id", id_tok, "not a CAN id in the log's base")?;
            return Ok(None);
        };
        if id > if extended { 0x1FFF_FFFF } else { 0x7FF } {
            self.malformed(n, "id", id_tok, "CAN id out of range")?;
            return Ok(None);
        }
        Ok(Some((id, extended)))
    }

    /// `DLC BYTES… [Length = …]`: the DLC in the log's base (hex 9–F mean 8
    /// bytes on classical CAN), then exactly that many bytes.
    fn asc_data(&mut self, n: usize, l: &str, t: &[&str]) -> Result<Option<Vec<u8>>> {
        let radix = if self.asc.dec { 10 } else { 16 };
        let dlc_tok = t.first().copied().unwrap_or("");
        let Some(dlc) = u8::from_str_radix(dlc_tok, radix).ok().filter(|&d| d <= 15) else {
            self.malformed(
                n,
                "dlc",
                dlc_tok,
                "not a DLC (0 to 8, or 9 to F for 8 bytes)",
            )?;
            return Ok(None);
        };
        let len = usize::from(dlc.min(8));
        let is_byte =
            |tok: &str| (self.asc.dec || tok.len() <= 2) && u8::from_str_radix(tok, radix).is_ok();
        let listed = t[1..].iter().take_while(|b| is_byte(b)).count();
        if listed != len {
            let why = match t.get(1 + listed) {
                Some(tok) if listed < len && !tok.chars().all(char::is_alphabetic) => {
                    format!("byte {} of {len}: '{tok}' is not a byte", listed + 1)
                }
                _ if listed < len => format!("byte {} of {len} missing", listed + 1),
                _ => format!(
                    "DLC {dlc_tok} means {len} data bytes but the line lists {listed}: which \
                     is right? (fix the logger's export)"
                ),
            };
            self.malformed(n, "data", l, &why)?;
            return Ok(None);
        }
        Ok(Some(
            t[1..=len]
                .iter()
                .map(|b| u8::from_str_radix(b, radix).unwrap())
                .collect(),
        ))
    }

    fn frame(&mut self, t: i64, id: u32, ext: bool, bytes: &[u8], line: usize, ch: u16) -> Frame {
        if !ext {
            self.stats.standard_frames += 1;
        }
        let mut f = Frame::extended(t, id, bytes);
        f.extended = ext;
        f.line = line;
        f.channel = ch;
        f
    }
}

/// The timestamp in front of a display-format line and the rest: `(1700000000.123456)`,
/// `(000.000123)` or `(2023-11-14 22:13:20.123456)` (as UTC).
fn display_stamp(l: &str) -> Option<(i64, &str)> {
    let (ts, rest) = l.trim().strip_prefix('(')?.split_once(')')?;
    let t = match ts.trim().split_once(' ') {
        None => parse_time_us(ts.trim())?,
        Some((date, time)) => date_time_us(date, time)?,
    };
    Some((t, rest))
}

/// "2023-11-14" "22:13:20.123456" → Unix µs (UTC).
fn date_time_us(date: &str, time: &str) -> Option<i64> {
    let d: Vec<i64> = date
        .split('-')
        .map(|x| x.parse().ok())
        .collect::<Option<_>>()?;
    let (hms, frac) = time.split_once('.').unwrap_or((time, "0"));
    let h: Vec<i64> = hms
        .split(':')
        .map(|x| x.parse().ok())
        .collect::<Option<_>>()?;
    let (&[y, m, day], &[hh, mm, ss]) = (d.as_slice(), h.as_slice()) else {
        return None;
    };
    if !(1..=12).contains(&m) || !(1..=31).contains(&day) || hh > 23 || mm > 59 || ss > 60 {
        return None;
    }
    // days from civil (H. Hinnant)
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    let frac_us = parse_time_us(&format!("0.{frac}"))?;
    Some((days * 86_400 + hh * 3600 + mm * 60 + ss) * 1_000_000 + frac_us)
}

/// "1700000000.123456" → µs, exactly (digits past the sixth are rounded).
pub fn parse_time_us(s: &str) -> Option<i64> {
    let (neg, s) = match s.strip_prefix('-') {
        Some(r) => (true, r),
        None => (false, s),
    };
    let (int, frac) = s.split_once('.').unwrap_or((s, ""));
    if int.is_empty() && frac.is_empty() {
        return None;
    }
    let digits = |t: &str| t.bytes().all(|b| b.is_ascii_digit());
    if !digits(int) || !digits(frac) || int.len() > 12 {
        return None;
    }
    let whole: i64 = if int.is_empty() { 0 } else { int.parse().ok()? };
    let mut micros = 0i64;
    for (k, b) in frac.bytes().take(6).enumerate() {
        micros += i64::from(b - b'0') * 10i64.pow(5 - k as u32);
    }
    if frac.as_bytes().get(6).is_some_and(|&b| b >= b'5') {
        micros += 1;
    }
    let us = whole * 1_000_000 + micros;
    Some(if neg { -us } else { us })
}

/// µs → "seconds.micros".
pub fn format_us(us: i64) -> String {
    let sign = if us < 0 { "-" } else { "" };
    let a = us.unsigned_abs();
    format!("{sign}{}.{:06}", a / 1_000_000, a % 1_000_000)
}

fn hex_bytes(s: &str) -> Option<Vec<u8>> {
    if !s.len().is_multiple_of(2) || s.len() > 16 {
        return None;
    }
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(s.get(i..i + 2)?, 16).ok())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_parse_exactly() {
        assert_eq!(
            parse_time_us("1700000000.123456"),
            Some(1_700_000_000_123_456)
        );
        assert_eq!(parse_time_us("0.1"), Some(100_000));
        assert_eq!(parse_time_us("2.0000005"), Some(2_000_001));
        assert_eq!(parse_time_us("12"), Some(12_000_000));
        assert_eq!(parse_time_us("x1"), None);
        assert_eq!(parse_time_us("."), None);
        assert_eq!(format_us(1_700_000_000_000_001), "1700000000.000001");
        assert_eq!(
            date_time_us("2023-11-14", "22:13:20.5"),
            Some(1_700_000_000_500_000)
        );
    }

    #[test]
    fn candump_lines() {
        let text = "(1.000000) can0 18FEF100#0011223344556677\n\
                    (1.000100) can0 123#DEAD\n\
                    (1.000200) can0 18FEF100#R\n\
                    (1.000300) can0 20000080#0000000000000000\n\
                    (1.000400) can1 18FEF100##1001122\n";
        let log = parse_log(Path::new("a.log"), text, false).unwrap();
        assert_eq!(log.format, LogFormat::Candump);
        assert_eq!(log.frames.len(), 2);
        assert_eq!(log.frames[0].id, 0x18FEF100);
        assert_eq!(
            log.frames[0].data(),
            &[0, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77]
        );
        assert!(!log.frames[1].extended);
        assert_eq!(log.stats.standard_frames, 1);
        assert_eq!(log.stats.remote_frames, 1);
        assert_eq!(log.stats.error_frames, 1);
        assert_eq!(log.stats.fd_frames, 1);
        assert_eq!(log.stats.channels, vec!["can0".to_string()]);
    }

    #[test]
    fn asc_relative_and_decimal() {
        let text = "date Tue Nov 14 22:13:20.000 2023\n\
                    base dec  timestamps relative\n\
                    Begin Triggerblock\n\
                    0.500000 Start of measurement\n\
                    0.012345 1  419361024x       Rx   d 2 17 255\n\
                    0.010000 1  ErrorFrame\n\
                    0.010000 1  256              Tx   r\n\
                    End TriggerBlock\n";
        let log = parse_log(Path::new("a.asc"), text, false).unwrap();
        assert_eq!(log.format, LogFormat::Asc);
        assert_eq!(log.frames.len(), 1);
        let f = log.frames[0];
        assert_eq!((f.time_us, f.id, f.extended), (512_345, 419_361_024, true));
        assert_eq!(f.data(), &[17, 255]);
        assert_eq!(f.line, 5);
        assert_eq!(
            (
                log.stats.other_events,
                log.stats.error_frames,
                log.stats.remote_frames
            ),
            (1, 1, 1)
        );
    }

    #[test]
    fn the_window_sorts_and_releases_in_order() {
        let text = "(1.000000) can0 123#00\n(0.500000) can0 123#01\n(2.000000) can0 123#02\n\
                    (1.900000) can0 123#03\n(3.000000) can0 123#04\n";
        let log = parse_log(Path::new("a.log"), text, false).unwrap();
        let order: Vec<u8> = log.frames.iter().map(|f| f.data[0]).collect();
        assert_eq!(order, vec![1, 0, 3, 2, 4]);
        assert_eq!(log.stats.out_of_order, 2);
    }
}
