//! Signals from a DBC file (parsed with the `can-dbc` crate) instead of the
//! standard J1939 definitions: a column takes the DBC signal named on the
//! command line (`--signal COLUMN=[MESSAGE.]SIGNAL`) or, failing that, the
//! first of its usual J1939 DBC names that the file has; columns the DBC does
//! not cover keep the standard definition. Messages are matched by PGN (29-bit
//! ids; priority and source address in the DBC id are ignored, as J1939
//! DBCs intend; an id that is a bare PGN is recognised and taken as that PGN),
//! every signal's position is checked against its message's length, and the
//! signal's unit must be one the column can convert. Errors name the DBC's line.

use super::j1939::{classify, parse_id, valid_max, Column, Raw, Reading};
use crate::error::{Error, Result};
use can_dbc::{ByteOrder, Dbc, MessageId, MultiplexIndicator, ValueType};
use std::collections::BTreeMap;
use std::path::Path;

/// A DBC signal, ready to decode into its column's unit.
#[derive(Debug, Clone, PartialEq)]
pub struct DbcSignal {
    pub column: Column,
    pub message: String,
    pub name: String,
    pub pgn: u32,
    pub start_bit: u32,
    pub bits: u32,
    pub little_endian: bool,
    pub signed: bool,
    pub factor: f64,
    pub offset: f64,
    pub unit: String,
    /// Signal unit → column unit.
    pub to_column: f64,
    /// The DBC gave no unit; the column's unit is assumed.
    pub unit_assumed: bool,
}

impl DbcSignal {
    /// The value in the column's unit; None when the data is too short.
    pub fn decode(&self, data: &[u8]) -> Option<Reading> {
        let raw = if self.little_endian {
            super::j1939::bits_le(data, self.start_bit, self.bits)?
        } else {
            bits_be(data, self.start_bit, self.bits)?
        };
        // J1939 not-available/error ranges apply to unsigned fields.
        let raw = if self.signed {
            sign_extend(raw, self.bits) as f64
        } else {
            match classify(raw, self.bits, valid_max(self.bits)) {
                Raw::Value(r) => r as f64,
                Raw::NotAvailable => return Some(Reading::NotAvailable),
                Raw::Error => return Some(Reading::Error),
            }
        };
        Some(Reading::Value(
            (raw * self.factor + self.offset) * self.to_column,
        ))
    }

    pub fn describe(&self) -> String {
        format!("DBC {}.{} ({})", self.message, self.name, self.unit)
    }
}

/// Big-endian (Motorola) bits: `start` is the most significant bit in the
/// DBC's numbering (bit 7 of byte 0 is 7, bit 0 of byte 1 is 8).
pub fn bits_be(data: &[u8], start: u32, bits: u32) -> Option<u64> {
    if bits == 0 || bits > 64 {
        return None;
    }
    let mut raw = 0u64;
    let mut pos = start;
    for k in 0..bits {
        let byte = *data.get((pos / 8) as usize)?;
        raw = (raw << 1) | u64::from((byte >> (pos % 8)) & 1);
        if k + 1 < bits {
            pos = if pos.is_multiple_of(8) {
                pos + 15
            } else {
                pos - 1
            };
        }
    }
    Some(raw)
}

fn sign_extend(raw: u64, bits: u32) -> i64 {
    let shift = 64 - bits;
    ((raw << shift) as i64) >> shift
}

/// The DBC names a column is looked up under, in order.
fn usual_names(column: Column) -> &'static [&'static str] {
    match column {
        Column::EngineSpeed => &["EngSpeed", "EngineSpeed"],
        Column::EngineRefTorque => &["EngReferenceTorque", "EngineReferenceTorque"],
        Column::EngineTorque => &["ActualEngPercentTorque", "ActualEnginePercentTorque"],
        Column::EngineFriction => &["NominalFrictionPercentTorque", "NominalFrictionPercentTrq"],
        Column::GroundSpeed => &["GroundBasedMachineSpeed", "GroundBasedSpeed"],
        Column::WheelSpeed => &["WheelBasedMachineSpeed", "WheelBasedSpeed"],
        Column::Distance => &["GroundBasedMachineDistance", "GroundBasedDistance"],
        Column::RearDraft => &["RearHitchDraft", "RearDraft", "PrimaryRearHitchDraft"],
        Column::PtoSpeed => &["RearPTOOutputShaftSpeed", "RearPtoOutputShaftSpeed"],
        Column::HitchInWork => &["RearHitchInWorkIndication", "RearHitchInWork"],
        Column::Altitude => &["Altitude"],
    }
}

/// Factor from `unit` to the column's unit; `None` for a unit it cannot take.
fn unit_factor(column: Column, unit: &str) -> Option<f64> {
    let u = unit
        .trim()
        .to_ascii_lowercase()
        .replace([' ', '·', '.', '*'], "");
    let f = match column {
        Column::EngineSpeed | Column::PtoSpeed => {
            matches!(u.as_str(), "rpm" | "1/min" | "min-1" | "r/min").then_some(1.0)
        }
        Column::EngineRefTorque => matches!(u.as_str(), "nm").then_some(1.0),
        Column::EngineTorque | Column::EngineFriction => (u == "%").then_some(1.0),
        Column::GroundSpeed | Column::WheelSpeed => match u.as_str() {
            "km/h" | "kph" | "kmh" => Some(1.0),
            "m/s" => Some(3.6),
            _ => None,
        },
        Column::Distance | Column::Altitude => match u.as_str() {
            "m" => Some(1.0),
            "km" => Some(1000.0),
            "mm" => Some(0.001),
            _ => None,
        },
        Column::RearDraft => match u.as_str() {
            "kn" => Some(1.0),
            "n" => Some(0.001),
            _ => None,
        },
        // A state: its raw value 0/1 is what the column holds.
        Column::HitchInWork => Some(1.0),
    };
    f
}

/// The columns a DBC covers.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DbcMap {
    pub signals: BTreeMap<Column, DbcSignal>,
    /// What was read in a way the file did not say (bare-PGN ids).
    pub notes: Vec<String>,
}

/// Where the DBC's messages and signals are: the raw `BO_` id and line of
/// each message, the line of each `SG_` (the parser gives neither).
#[derive(Default)]
struct Lines {
    messages: BTreeMap<String, (u64, usize)>,
    signals: BTreeMap<(String, String), usize>,
}

fn lines_of(text: &str) -> Lines {
    let mut out = Lines::default();
    let mut current = String::new();
    for (i, l) in text.lines().enumerate() {
        let mut t = l.split_whitespace();
        match t.next() {
            Some("BO_") => {
                let id = t.next().and_then(|x| x.parse::<u64>().ok()).unwrap_or(0);
                current = t.next().unwrap_or("").trim_end_matches(':').to_string();
                out.messages.insert(current.clone(), (id, i + 1));
            }
            Some("SG_") => {
                let name = t.next().unwrap_or("").to_string();
                out.signals.insert((current.clone(), name), i + 1);
            }
            _ => {}
        }
    }
    out
}

/// The largest J1939 message (transport protocol: 255 packets of 7 bytes).
pub const MAX_MESSAGE_BYTES: u64 = 1785;

/// Whether `v` has the form of a PGN (PDU2: any group extension; PDU1: the
/// low byte, a destination, 0).
fn pgn_form(v: u64) -> bool {
    v <= 0x3_FFFF && ((v >> 8) & 0xFF >= 240 || v & 0xFF == 0)
}

/// The PGN of a DBC message id: a 29-bit J1939 id, or an id that is the bare
/// PGN (priority and source address 0, as some public DBCs write it, with or
/// without the extended flag), mapped and noted; anything else refused.
fn message_pgn(
    raw: u64,
    id: MessageId,
    name: &str,
) -> std::result::Result<(u32, Option<String>), String> {
    let bare = raw & 0x7FFF_FFFF;
    let looks_bare = bare <= 0x3_FFFF && (matches!(id, MessageId::Extended(_)) || bare > 0x7FF);
    if looks_bare {
        if !pgn_form(bare) {
            return Err(format!(
                "id {raw} is neither a 29-bit J1939 id (priority, PGN, source address) nor a bare PGN ({bare:#X} has a PDU1 format with a destination byte): write the 29-bit id, e.g. {} for PGN {} from address 0",
                0x8000_0000u64 | (6 << 26) | (bare & 0x3_FF00) << 8,
                bare & 0x3_FF00
            ));
        }
        let note = format!(
            "DBC message {name}: id {raw} is a bare PGN (no priority or source address),              taken as PGN {bare} ({bare:#06X}) from any source address"
        );
        return Ok((bare as u32, Some(note)));
    }
    match id {
        MessageId::Extended(id) => Ok((parse_id(id).pgn, None)),
        MessageId::Standard(_) => {
            Err("an 11-bit message: only 29-bit (J1939) ids are decoded".into())
        }
    }
}

/// Checks that a signal lies inside its message (both byte orders).
fn check_position(
    start: u64,
    size: u64,
    msg_bytes: u64,
    little_endian: bool,
) -> std::result::Result<(), String> {
    if msg_bytes == 0 || msg_bytes > MAX_MESSAGE_BYTES {
        return Err(format!(
            "message length {msg_bytes} bytes: a J1939 message has 1 to {MAX_MESSAGE_BYTES}"
        ));
    }
    if size == 0 || size > 64 {
        return Err(format!("signal length {size} bits: must be 1 to 64"));
    }
    let bits = 8 * msg_bytes;
    // Motorola: the start is the most significant bit; count on in the
    // byte-sequential order to the least significant one.
    let last = if little_endian {
        start.checked_add(size - 1)
    } else {
        (start < bits)
            .then(|| (start / 8) * 8 + (7 - start % 8))
            .and_then(|msb| msb.checked_add(size - 1))
    };
    match last {
        Some(l) if start < bits && l < bits => Ok(()),
        _ => Err(format!(
            "start bit {start} with {size} bits lies outside the message's {msg_bytes} bytes ({bits} bits)"
        )),
    }
}

/// Parses `text` (the DBC at `path`) and maps columns to its signals:
/// `overrides` first (an error when the named signal is missing), then the
/// usual names.
pub fn load(path: &Path, text: &str, overrides: &[(Column, String)]) -> Result<DbcMap> {
    let dbc = Dbc::try_from(text).map_err(|e| {
        Error::input(
            path,
            0,
            "dbc",
            "",
            format!("not a DBC file the parser reads: {e}"),
        )
    })?;
    let lines = lines_of(text);
    let mut map = DbcMap::default();
    for column in Column::ALL {
        let given = overrides.iter().find(|(c, _)| *c == column);
        let find = |name: &str| find(path, &dbc, &lines, column, name);
        let found = match given {
            Some((_, name)) => Some(find(name)?.ok_or_else(|| {
                Error::input(
                    path,
                    0,
                    column.name(),
                    name,
                    "no such signal in the DBC (give SIGNAL or MESSAGE.SIGNAL)",
                )
            })?),
            None => {
                let mut hit = None;
                for name in usual_names(column) {
                    if let Some(s) = find(name)? {
                        hit = Some(s);
                        break;
                    }
                }
                hit
            }
        };
        if let Some((s, note)) = found {
            if let Some(n) = note.filter(|n| !map.notes.contains(n)) {
                map.notes.push(n);
            }
            map.signals.insert(column, s);
        }
    }
    Ok(map)
}

/// The signals `name` (`SIGNAL` or `MESSAGE.SIGNAL`, case-insensitive) names.
fn matches<'a>(dbc: &'a Dbc, name: &str) -> Vec<(&'a can_dbc::Message, &'a can_dbc::Signal)> {
    let (msg_name, sig_name) = match name.split_once('.') {
        Some((m, s)) => (Some(m), s),
        None => (None, name),
    };
    let mut hits = Vec::new();
    for m in &dbc.messages {
        if msg_name.is_some_and(|n| !n.eq_ignore_ascii_case(&m.name)) {
            continue;
        }
        for s in &m.signals {
            if s.name.eq_ignore_ascii_case(sig_name) {
                hits.push((m, s));
            }
        }
    }
    hits
}

/// The signal `name` (`SIGNAL` or `MESSAGE.SIGNAL`, case-insensitive) in an
/// extended-id message; an error when it is ambiguous or cannot be used.
fn find(
    path: &Path,
    dbc: &Dbc,
    lines: &Lines,
    column: Column,
    name: &str,
) -> Result<Option<(DbcSignal, Option<String>)>> {
    let hits = matches(dbc, name);
    let Some(&(m, s)) = hits.first() else {
        return Ok(None);
    };
    let (raw_id, msg_line) = lines.messages.get(&m.name).copied().unwrap_or((0, 0));
    let line = lines
        .signals
        .get(&(m.name.clone(), s.name.clone()))
        .copied()
        .unwrap_or(msg_line);
    let bad =
        |value: String, reason: String| Error::input(path, line, column.name(), value, reason);
    if hits.len() > 1 {
        let names: Vec<String> = hits
            .iter()
            .map(|(m, s)| format!("{}.{}", m.name, s.name))
            .collect();
        return Err(bad(
            name.to_string(),
            format!(
                "signal in several messages ({}): give MESSAGE.SIGNAL",
                names.join(", ")
            ),
        ));
    }
    let full = format!("{}.{}", m.name, s.name);
    let (pgn, note) = message_pgn(raw_id, m.id, &m.name).map_err(|r| bad(full.clone(), r))?;
    if !matches!(s.multiplexer_indicator, MultiplexIndicator::Plain) {
        return Err(bad(full, "a multiplexed signal: not supported".into()));
    }
    let little_endian = matches!(s.byte_order, ByteOrder::LittleEndian);
    check_position(s.start_bit, s.size, m.size, little_endian).map_err(|r| {
        bad(
            format!(
                "{full} {}|{}@{}",
                s.start_bit,
                s.size,
                u8::from(little_endian)
            ),
            r,
        )
    })?;
    let unit_assumed = s.unit.trim().is_empty();
    let to_column = if unit_assumed {
        1.0
    } else {
        unit_factor(column, &s.unit).ok_or_else(|| {
            bad(
                format!("{full} [{}]", s.unit),
                format!("unit '{}' cannot be converted for this column", s.unit),
            )
        })?
    };
    let signal = DbcSignal {
        column,
        message: m.name.clone(),
        name: s.name.clone(),
        pgn,
        start_bit: s.start_bit as u32,
        bits: s.size as u32,
        little_endian,
        signed: matches!(s.value_type, ValueType::Signed),
        factor: s.factor,
        offset: s.offset,
        unit: s.unit.clone(),
        to_column,
        unit_assumed,
    };
    Ok(Some((signal, note)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motorola_and_signed_fields() {
        // 16-bit big-endian starting at bit 7 of byte 0: bytes 0..2 as written
        assert_eq!(bits_be(&[0x12, 0x34], 7, 16), Some(0x1234));
        // 12 bits from bit 3 of byte 0 (MSB) → low 4 bits of byte 0, all of byte 1
        assert_eq!(bits_be(&[0xAB, 0xCD], 3, 12), Some(0xBCD));
        assert_eq!(bits_be(&[0xAB], 3, 12), None);
        assert_eq!(sign_extend(0xFFFE, 16), -2);
        assert_eq!(sign_extend(0x7FFE, 16), 0x7FFE);
    }

    #[test]
    fn positions_are_checked_against_the_message() {
        assert!(check_position(24, 16, 8, true).is_ok());
        assert!(check_position(56, 8, 8, true).is_ok());
        assert!(check_position(57, 8, 8, true).is_err());
        assert!(check_position(4_294_967_290, 16, 8, true).is_err());
        assert!(check_position((1 << 32) + 24, 16, 8, true).is_err());
        assert!(check_position(u64::MAX, 2, 8, true).is_err());
        // Motorola: bit 7 is the MSB of byte 0, 16 bits end in byte 1
        assert!(check_position(7, 16, 2, false).is_ok());
        assert!(check_position(7, 17, 2, false).is_err());
        assert!(check_position(0, 8, 0, true).is_err());
        assert!(check_position(0, 65, 8, true).is_err());
    }

    #[test]
    fn bare_pgn_ids_are_recognised() {
        let (p, note) = message_pgn(65265, MessageId::Standard(65265), "CCVS").unwrap();
        assert_eq!(p, 65265);
        assert!(note.unwrap().contains("bare PGN"));
        let (p, _) =
            message_pgn(0x8000_0000 | 0x1_FEF1, MessageId::Extended(0x1_FEF1), "X").unwrap();
        assert_eq!(p, 0x1_FEF1);
        // a real 29-bit id
        let (p, note) = message_pgn(2364540158, MessageId::Extended(0x0CF0_04FE), "EEC1").unwrap();
        assert_eq!((p, note), (61444, None));
        // PDU1 with a destination byte: neither
        assert!(message_pgn(0x8000_EF12, MessageId::Extended(0xEF12), "P").is_err());
        assert!(message_pgn(0x123, MessageId::Standard(0x123), "S").is_err());
    }

    #[test]
    fn units_convert_or_refuse() {
        assert_eq!(unit_factor(Column::GroundSpeed, "m/s"), Some(3.6));
        assert_eq!(unit_factor(Column::RearDraft, "N"), Some(0.001));
        assert_eq!(unit_factor(Column::EngineRefTorque, "N·m"), Some(1.0));
        assert_eq!(unit_factor(Column::EngineSpeed, "rad/s"), None);
    }
}
