//! Rows of a TUM Agricultural Load Cycles CSV file, streamed: the delimiter
//! (`;` or `,`) from the header, decimal commas, `Time_(s)` as seconds or as
//! a timedelta string, J1939 "not available" values (above the valid range)
//! as missing, and logger freezes (every value and the position unchanged for
//! 60 s while the status claims activity) marked. Anything else is refused
//! with the file, line, column and value.

use crate::error::{Error, Result};
use std::io::Read;
use std::path::Path;

/// The columns read (others are ignored), as the dataset names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Col {
    Time,
    Tractor,
    Implement,
    Width,
    WorkType,
    Status,
    EngSpeed,
    Torque,
    Gnss,
    GroundBased,
    WheelMs,
    WheelKmh,
    Pto,
    Hitch,
    Draft,
    Lat,
    Lon,
    Alt,
}

/// Header, and the valid range (J1939: above it is "not available").
pub const COLS: [(Col, &str, f64, f64); 18] = [
    (Col::Time, "Time_(s)", 0.0, 1e9),
    (Col::Tractor, "Tractor_Model_[-]", 0.0, 0.0),
    (Col::Implement, "Implement_Model_[-]", 0.0, 0.0),
    (Col::Width, "Implement_Width_(m)", 0.0, 100.0),
    (Col::WorkType, "WorkType_[-]", 0.0, 0.0),
    (Col::Status, "Status_[-]", 0.0, 0.0),
    (Col::EngSpeed, "EngSpeed_(RPM)", 0.0, 8031.875),
    (Col::Torque, "ActualEngPercentTorque_(%)", -125.0, 125.0),
    (Col::Gnss, "SpeedOverGround_(m/s)", 0.0, 64.255),
    (
        Col::GroundBased,
        "GroundBasedMachineSpeed_(m/s)",
        0.0,
        64.255,
    ),
    (Col::WheelMs, "WheelBasedMachineSpeed_(m/s)", 0.0, 64.255),
    (
        Col::WheelKmh,
        "WheelBasedVehicleSpeed _(km/h)",
        0.0,
        250.996,
    ),
    (Col::Pto, "RearPTOOutputShaftSpeed_(RPM)", 0.0, 8031.875),
    (Col::Hitch, "RearHitchInWorkIndication_[-]", 0.0, 1.0),
    (Col::Draft, "RearDraft_(N)", -320_000.0, 322_550.0),
    (Col::Lat, "Latitude_(°)", -90.0, 90.0),
    (Col::Lon, "Longitude_(°)", -180.0, 180.0),
    (Col::Alt, "Altitude_(m)", -2500.0, 9000.0),
];

pub const N: usize = COLS.len();

fn idx(c: Col) -> usize {
    c as usize
}

fn text_col(c: Col) -> bool {
    matches!(
        c,
        Col::Tractor | Col::Implement | Col::WorkType | Col::Status
    )
}

/// A header as compared: without spaces, lower case.
fn norm(h: &str) -> String {
    h.chars()
        .filter(|c| !c.is_whitespace())
        .flat_map(char::to_lowercase)
        .collect()
}

/// What `Status_[-]` says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Working,
    NotWorking,
    Road,
    Unknown,
}

impl Status {
    fn parse(s: &str) -> Status {
        match norm(s).as_str() {
            "working" => Status::Working,
            "notworking" => Status::NotWorking,
            "drivingon-road" | "drivingonroad" => Status::Road,
            _ => Status::Unknown,
        }
    }
    /// The logger claims the tractor is doing something.
    pub fn active(self) -> bool {
        matches!(self, Status::Working | Status::Road)
    }
}

/// One row: its values (None: empty or not available) and texts.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub line: usize,
    pub time_s: f64,
    pub v: [Option<f64>; N],
    pub status: Status,
    /// Values above their valid range in this row (J1939 "not available").
    pub sentinels: u32,
}

impl Row {
    pub fn get(&self, c: Col) -> Option<f64> {
        self.v[idx(c)]
    }
    /// Every value but the time the same (the position included).
    fn same_as(&self, o: &Row) -> bool {
        self.v[1..] == o.v[1..] && self.status == o.status
    }
}

/// The first text of each text column, and which columns the file has.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Header {
    pub has: Vec<Col>,
    pub tractor: String,
    pub implement: String,
    pub work_type: String,
}

/// `Time_(s)`: seconds (decimal point or comma) or a timedelta,
/// "0 days 00:01:02.300000", "00:01:02.3", "1 day, 2:03:04".
pub fn parse_time(s: &str) -> Option<f64> {
    let s = s.trim();
    if let Some(x) = number(s) {
        return Some(x);
    }
    let (days, rest) = match s.split_once("day") {
        Some((d, r)) => (
            d.trim().parse::<f64>().ok()?,
            r.trim_start_matches('s').trim_start_matches(',').trim(),
        ),
        None => (0.0, s),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    let [h, m, sec] = parts[..] else {
        return None;
    };
    let (h, m, sec) = (h.parse::<f64>().ok()?, m.parse::<f64>().ok()?, number(sec)?);
    let t = days * 86_400.0 + h * 3600.0 + m * 60.0 + sec;
    t.is_finite().then_some(t)
}

/// A number with a decimal point or a decimal comma.
pub fn number(s: &str) -> Option<f64> {
    let s = s.trim();
    let x: f64 = if s.contains(',') && !s.contains('.') {
        s.replacen(',', ".", 1).parse().ok()?
    } else {
        s.parse().ok()?
    };
    x.is_finite().then_some(x)
}

/// Reads the rows of `src` (named `name` in errors), calling `f` for each
/// with whether it lies in a logger freeze; returns the header.
pub fn read_rows<R: Read>(
    name: &Path,
    src: R,
    mut f: impl FnMut(Row, bool) -> Result<()>,
) -> Result<Header> {
    let mut src = std::io::BufReader::with_capacity(1 << 16, src);
    let first = first_line(name, &mut src)?;
    let delim = if first.contains(';') {
        b';'
    } else if first.contains(',') {
        b','
    } else {
        return Err(Error::input(
            name,
            1,
            "header",
            first.trim(),
            "neither ';' nor ',' separates the header's columns: not a TUM load-cycle CSV",
        ));
    };
    let head = std::io::Cursor::new(first.into_bytes());
    let mut rdr = csv::ReaderBuilder::new()
        .delimiter(delim)
        .flexible(true)
        .from_reader(std::io::Read::chain(head, src));
    let headers = rdr
        .headers()
        .map_err(|e| Error::input(name, 1, "header", "", e.to_string()))?
        .clone();
    let at = columns(name, &headers)?;
    let mut header = Header {
        has: COLS
            .iter()
            .filter(|c| at[idx(c.0)].is_some())
            .map(|c| c.0)
            .collect(),
        ..Default::default()
    };
    let mut freeze = Freeze::default();
    let mut rec = csv::StringRecord::new();
    loop {
        match rdr.read_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => {
                let line = e.position().map_or(0, |p| p.line() as usize);
                return Err(Error::input(name, line, "record", "", e.to_string()));
            }
        }
        let line = rec.position().map_or(0, |p| p.line() as usize);
        let row = parse_row(name, line, &rec, &at, &mut header)?;
        freeze.push(row, &mut f)?;
    }
    freeze.finish(&mut f)?;
    Ok(header)
}

fn first_line<R: std::io::BufRead>(name: &Path, src: &mut R) -> Result<String> {
    let mut buf = Vec::new();
    src.read_until(b'\n', &mut buf)
        .map_err(|e| Error::io(name, e))?;
    let text = String::from_utf8_lossy(&buf);
    Ok(text.strip_prefix('\u{feff}').unwrap_or(&text).to_string())
}

/// Where each column is; the required ones refused when absent.
fn columns(name: &Path, headers: &csv::StringRecord) -> Result<[Option<usize>; N]> {
    let mut at = [None; N];
    for (i, h) in headers.iter().enumerate() {
        if let Some(c) = COLS.iter().position(|c| norm(c.1) == norm(h)) {
            at[c] = Some(i);
        }
    }
    let required = [Col::Time, Col::EngSpeed, Col::Torque];
    let wheel = at[idx(Col::WheelMs)].or(at[idx(Col::WheelKmh)]);
    let missing: Vec<&str> = required
        .iter()
        .filter(|c| at[idx(**c)].is_none())
        .map(|c| COLS[idx(*c)].1)
        .chain(wheel.is_none().then_some("WheelBasedMachineSpeed_(m/s)"))
        .collect();
    if let Some(first) = missing.first() {
        let all: Vec<&str> = headers.iter().collect();
        return Err(Error::input(
            name,
            1,
            *first,
            all.join(","),
            format!(
                "required column missing from the header ({}): not a TUM load-cycle file",
                missing.join(", ")
            ),
        ));
    }
    Ok(at)
}

fn parse_row(
    name: &Path,
    line: usize,
    rec: &csv::StringRecord,
    at: &[Option<usize>; N],
    header: &mut Header,
) -> Result<Row> {
    let mut row = Row {
        line,
        time_s: 0.0,
        v: [None; N],
        status: Status::Unknown,
        sentinels: 0,
    };
    for (k, &(c, head, lo, hi)) in COLS.iter().enumerate() {
        let Some(cell) = at[k].and_then(|i| rec.get(i)).map(str::trim) else {
            continue;
        };
        if text_col(c) {
            let keep = match c {
                Col::Tractor => &mut header.tractor,
                Col::Implement => &mut header.implement,
                Col::WorkType => &mut header.work_type,
                _ => {
                    row.status = Status::parse(cell);
                    continue;
                }
            };
            if keep.is_empty() {
                *keep = cell.to_string();
            }
            continue;
        }
        if c == Col::Time {
            row.time_s = parse_time(cell).ok_or_else(|| {
                Error::input(
                    name,
                    line,
                    head,
                    cell,
                    "not a time (seconds, or a timedelta such as 0 days 00:01:02.3)",
                )
            })?;
            continue;
        }
        if cell.is_empty() || cell.eq_ignore_ascii_case("nan") {
            continue;
        }
        let x = number(cell).ok_or_else(|| Error::input(name, line, head, cell, "not a number"))?;
        if x > hi || x < lo {
            row.sentinels += 1;
        } else {
            row.v[k] = Some(x);
        }
    }
    row.v[idx(Col::Time)] = Some(row.time_s);
    Ok(row)
}

/// A freeze is [`FREEZE_ROWS`] rows or more the same as the one before them.
pub const FREEZE_ROWS: usize = 600;

/// Holds at most [`FREEZE_ROWS`] rows to tell a freeze.
#[derive(Default)]
struct Freeze {
    anchor: Option<Row>,
    held: Vec<Row>,
    frozen: bool,
}

impl Freeze {
    fn push(&mut self, row: Row, f: &mut impl FnMut(Row, bool) -> Result<()>) -> Result<()> {
        let same = self
            .anchor
            .as_ref()
            .is_some_and(|a| row.same_as(a) && row.status.active());
        if !same {
            self.finish(f)?;
            self.anchor = Some(row.clone());
            return f(row, false);
        }
        if self.frozen {
            return f(row, true);
        }
        self.held.push(row);
        if self.held.len() >= FREEZE_ROWS {
            self.frozen = true;
            for r in self.held.drain(..) {
                f(r, true)?;
            }
        }
        Ok(())
    }

    fn finish(&mut self, f: &mut impl FnMut(Row, bool) -> Result<()>) -> Result<()> {
        self.frozen = false;
        for r in self.held.drain(..) {
            f(r, false)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_and_numbers_in_every_form() {
        assert_eq!(parse_time("12.3"), Some(12.3));
        assert_eq!(parse_time("12,3"), Some(12.3));
        assert_eq!(parse_time("0 days 00:01:02.300000"), Some(62.3));
        assert_eq!(parse_time("00:01:02.3"), Some(62.3));
        assert_eq!(parse_time("1 day, 0:00:01"), Some(86_401.0));
        assert_eq!(parse_time("yesterday"), None);
        assert_eq!(number("3276,75"), Some(3276.75));
        assert_eq!(number("1.5"), Some(1.5));
        assert_eq!(number("inf"), None);
        assert_eq!(
            norm("WheelBasedVehicleSpeed _(km/h)"),
            "wheelbasedvehiclespeed_(km/h)"
        );
    }
}
