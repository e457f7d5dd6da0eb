//! SAE J1939 / ISO 11783 on top of CAN frames: the 29-bit identifier
//! (PDU1/PDU2), the transport protocol that carries parameter groups longer
//! than 8 bytes (TP.CM BAM and RTS/CTS with TP.DT, J1939-21), the
//! "not available"/"error" ranges (J1939-71), and the standard definitions of
//! the signals a cycle needs (cycles/README.md, "From a CAN log", lists them
//! with their sources).

use super::log::Frame;
use std::collections::HashMap;

pub const PGN_TP_CM: u32 = 60416;
pub const PGN_TP_DT: u32 = 60160;
pub const PGN_EEC1: u32 = 61444;
pub const PGN_EC1: u32 = 65251;
pub const PGN_EEC3: u32 = 65247;
pub const PGN_GROUND_SPEED: u32 = 65097;
pub const PGN_WHEEL_SPEED: u32 = 65096;
pub const PGN_REAR_HITCH: u32 = 65093;
pub const PGN_REAR_PTO: u32 = 65091;
pub const PGN_VEHICLE_DIRECTION_SPEED: u32 = 65256;

/// J1939-21 T1: a broadcast whose next packet is later than this is dropped.
pub const TP_TIMEOUT_US: i64 = 750_000;

/// The fields of a 29-bit identifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct J1939Id {
    pub priority: u8,
    pub pgn: u32,
    pub source_address: u8,
    /// PDU1 (PF < 240): the PS byte is a destination, not part of the PGN.
    pub destination_address: Option<u8>,
}

pub fn parse_id(id: u32) -> J1939Id {
    let sa = (id & 0xFF) as u8;
    let ps = (id >> 8) & 0xFF;
    let pf = (id >> 16) & 0xFF;
    let dp_edp = (id >> 24) & 0x3;
    let priority = ((id >> 26) & 0x7) as u8;
    let base = (dp_edp << 16) | (pf << 8);
    if pf < 240 {
        J1939Id {
            priority,
            pgn: base,
            source_address: sa,
            destination_address: Some(ps as u8),
        }
    } else {
        J1939Id {
            priority,
            pgn: base | ps,
            source_address: sa,
            destination_address: None,
        }
    }
}

/// The identifier of `pgn` from `sa`; `da` goes into PS for PDU1 PGNs.
pub fn id_for(priority: u8, pgn: u32, sa: u8, da: u8) -> u32 {
    let pf = (pgn >> 8) & 0xFF;
    let ps = if pf < 240 { u32::from(da) } else { pgn & 0xFF };
    (u32::from(priority & 7) << 26) | ((pgn & 0x3_FF00) << 8) | (ps << 8) | u32::from(sa)
}

/// A parameter group as the application sees it: the data of one frame, or
/// of a message reassembled from the transport protocol.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Message {
    /// Time of the frame that completed it.
    pub time_us: i64,
    pub pgn: u32,
    pub source_address: u8,
    /// The channel (interface) it came on, as [`Frame::channel`].
    pub channel: u16,
    pub data: Vec<u8>,
    pub line: usize,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TpStats {
    pub complete: usize,
    /// Sessions aborted, timed out, missing packets or still open at the end.
    pub incomplete: usize,
}

struct Session {
    pgn: u32,
    size: usize,
    packets: usize,
    broadcast: bool,
    data: Vec<u8>,
    received: Vec<bool>,
    next_seq: usize,
    last_us: i64,
}

/// Parameter groups from frames in time order, one frame at a time: single
/// frames as they are, TP.CM/TP.DT frames reassembled (one session per
/// channel, sender and receiver; a BAM's receiver is 0xFF); 11-bit frames
/// are skipped. Memory: at most one 1785-byte session per sender and receiver.
#[derive(Default)]
pub struct Assembler {
    sessions: HashMap<(u16, u8, u8), Session>,
    pub stats: TpStats,
}

impl Assembler {
    /// The message `f` completes, if any.
    pub fn push(&mut self, f: &Frame) -> Option<Message> {
        if !f.extended {
            return None;
        }
        let id = parse_id(f.id);
        let d = f.data();
        let key = (
            f.channel,
            id.source_address,
            id.destination_address.unwrap_or(0xFF),
        );
        let message = |pgn, data| Message {
            time_us: f.time_us,
            pgn,
            source_address: id.source_address,
            channel: f.channel,
            data,
            line: f.line,
        };
        match id.pgn {
            PGN_TP_CM if d.len() == 8 => {
                self.control(key, d, f.time_us);
                None
            }
            PGN_TP_DT if d.len() == 8 => {
                let (pgn, data) = self.packet(key, d, f.time_us)?;
                Some(message(pgn, data))
            }
            PGN_TP_CM | PGN_TP_DT => None,
            pgn => Some(message(pgn, d.to_vec())),
        }
    }

    fn control(&mut self, key: (u16, u8, u8), d: &[u8], time_us: i64) {
        let control = d[0];
        if control == 32 || control == 16 {
            let size = usize::from(u16::from_le_bytes([d[1], d[2]]));
            let packets = usize::from(d[3]);
            let pgn = u32::from_le_bytes([d[5], d[6], d[7], 0]);
            if self.sessions.remove(&key).is_some() {
                self.stats.incomplete += 1;
            }
            if size < 9 || packets != size.div_ceil(7) {
                self.stats.incomplete += 1;
                return;
            }
            let session = Session {
                pgn,
                size,
                packets,
                broadcast: control == 32,
                data: vec![0xFF; packets * 7],
                received: vec![false; packets],
                next_seq: 1,
                last_us: time_us,
            };
            self.sessions.insert(key, session);
        } else if control == 255 && self.sessions.remove(&key).is_some() {
            self.stats.incomplete += 1;
        }
        // 17 (CTS) and 19 (end of message ack) come from the receiver.
    }

    fn packet(&mut self, key: (u16, u8, u8), d: &[u8], time_us: i64) -> Option<(u32, Vec<u8>)> {
        let s = self.sessions.get_mut(&key)?;
        let seq = usize::from(d[0]);
        let late = time_us - s.last_us > TP_TIMEOUT_US;
        let bad = seq == 0 || seq > s.packets || (s.broadcast && seq != s.next_seq);
        if late || bad {
            self.sessions.remove(&key);
            self.stats.incomplete += 1;
            return None;
        }
        s.data[(seq - 1) * 7..seq * 7].copy_from_slice(&d[1..8]);
        s.received[seq - 1] = true;
        s.next_seq = seq + 1;
        s.last_us = time_us;
        if !s.received.iter().all(|&r| r) {
            return None;
        }
        let s = self.sessions.remove(&key).unwrap();
        let mut data = s.data;
        data.truncate(s.size);
        self.stats.complete += 1;
        Some((s.pgn, data))
    }

    /// The counts, with the sessions still open counted as incomplete.
    pub fn finish(self) -> TpStats {
        TpStats {
            complete: self.stats.complete,
            incomplete: self.stats.incomplete + self.sessions.len(),
        }
    }
}

/// The parameter groups in `frames` (time order), as [`Assembler`] gives them.
pub fn messages(frames: &[Frame]) -> (Vec<Message>, TpStats) {
    let mut a = Assembler::default();
    let out = frames.iter().filter_map(|f| a.push(f)).collect();
    (out, a.finish())
}

/// A field's raw value, or why there is none (J1939-71 parameter ranges).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Raw {
    Value(u64),
    NotAvailable,
    Error,
}

/// The largest valid raw value of an `bits`-wide field (J1939-71: 0xFA.. for
/// whole bytes, 01 for two-bit states, 1101 for four-bit ones).
pub fn valid_max(bits: u32) -> u64 {
    match bits {
        2 => 1,
        4 => 13,
        b if b >= 8 && b % 8 == 0 => (0xFAu64 << (b - 8)) | ((1u64 << (b - 8)) - 1),
        b => (1u64 << b) - 1,
    }
}

/// Classifies a raw value above `max`: the top byte 0xFE (0b10 for two
/// bits, 0b1110 for four) is an error, anything else not available.
pub fn classify(raw: u64, bits: u32, max: u64) -> Raw {
    if raw <= max {
        return Raw::Value(raw);
    }
    let error = match bits {
        2 => raw == 0b10,
        4 => raw == 0b1110,
        b if b >= 8 && b % 8 == 0 => raw >> (b - 8) == 0xFE,
        _ => false,
    };
    if error {
        Raw::Error
    } else {
        Raw::NotAvailable
    }
}

/// Little-endian (Intel) bits `start..start+bits` of `data`, `start`
/// counted from bit 0 of byte 0; None when the data is too short.
pub fn bits_le(data: &[u8], start: u32, bits: u32) -> Option<u64> {
    if bits == 0
        || bits > 64
        || (u64::from(start) + u64::from(bits)).div_ceil(8) > data.len() as u64
    {
        return None;
    }
    let mut raw = 0u64;
    for k in 0..bits {
        let pos = start + k;
        let bit = (data[(pos / 8) as usize] >> (pos % 8)) & 1;
        raw |= u64::from(bit) << k;
    }
    Some(raw)
}

/// The cycle column a signal fills (cycles/README.md, "The CSV").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Column {
    EngineSpeed,
    EngineRefTorque,
    EngineTorque,
    /// SPN 514, subtracted from SPN 513 for the net torque; not a CSV column.
    EngineFriction,
    GroundSpeed,
    WheelSpeed,
    Distance,
    RearDraft,
    PtoSpeed,
    HitchInWork,
    Altitude,
}

impl Column {
    pub const ALL: [Column; 11] = [
        Column::EngineSpeed,
        Column::EngineRefTorque,
        Column::EngineTorque,
        Column::EngineFriction,
        Column::GroundSpeed,
        Column::WheelSpeed,
        Column::Distance,
        Column::RearDraft,
        Column::PtoSpeed,
        Column::HitchInWork,
        Column::Altitude,
    ];

    /// The CSV column name.
    pub fn name(self) -> &'static str {
        match self {
            Column::EngineSpeed => "engine_speed_rpm",
            Column::EngineRefTorque => "engine_ref_torque_nm",
            Column::EngineTorque => "engine_torque_pct",
            Column::EngineFriction => "engine_friction_pct",
            Column::GroundSpeed => "ground_speed_kmh",
            Column::WheelSpeed => "wheel_speed_kmh",
            Column::Distance => "distance_m",
            Column::RearDraft => "rear_draft_kn",
            Column::PtoSpeed => "pto_speed_rpm",
            Column::HitchInWork => "hitch_in_work",
            Column::Altitude => "altitude_m",
        }
    }

    pub fn from_name(name: &str) -> Option<Column> {
        Column::ALL.into_iter().find(|c| c.name() == name)
    }

    /// A log without this signal is refused (the friction only for net
    /// torque, see `can::TorqueMode`); the optional ones get
    /// [`Column::default_value`].
    pub fn required(self) -> bool {
        !matches!(
            self,
            Column::EngineFriction
                | Column::RearDraft
                | Column::PtoSpeed
                | Column::HitchInWork
                | Column::Altitude
        )
    }

    /// The value of an optional column the log does not carry: no draft, PTO
    /// at rest, hitch out of work, flat ground at 0 m.
    pub fn default_value(self) -> f64 {
        0.0
    }
}

/// A signal's place and scaling in its parameter group (J1939-71 /
/// ISO 11783-7); positions are 1-based as in the standards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalDef {
    pub column: Column,
    pub pgn: u32,
    /// The parameter group's acronym.
    pub group: &'static str,
    pub spn: u32,
    pub start_byte: u32,
    pub start_bit: u32,
    pub bits: u32,
    pub resolution: f64,
    pub offset: f64,
    /// The unit on the bus.
    pub unit: &'static str,
    /// Bus unit → column unit.
    pub to_column: f64,
    /// A finer field added to the value: SPN 4154, 0.125 % steps of SPN 513.
    pub fine: Option<FineField>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FineField {
    pub spn: u32,
    pub start_byte: u32,
    pub start_bit: u32,
    pub bits: u32,
    pub resolution: f64,
    pub valid_max: u64,
}

impl SignalDef {
    fn start(&self) -> u32 {
        (self.start_byte - 1) * 8 + (self.start_bit - 1)
    }

    /// The value in the column's unit; None when the data is too short.
    pub fn decode(&self, data: &[u8]) -> Option<Reading> {
        let raw = bits_le(data, self.start(), self.bits)?;
        Some(match classify(raw, self.bits, valid_max(self.bits)) {
            Raw::Value(r) => {
                let mut v = r as f64 * self.resolution + self.offset;
                if let Some(fine) = self.fine {
                    let start = (fine.start_byte - 1) * 8 + (fine.start_bit - 1);
                    if let Some(x) =
                        bits_le(data, start, fine.bits).filter(|&x| x <= fine.valid_max)
                    {
                        v += x as f64 * fine.resolution;
                    }
                }
                Reading::Value(v * self.to_column)
            }
            Raw::NotAvailable => Reading::NotAvailable,
            Raw::Error => Reading::Error,
        })
    }

    /// The raw field value of `value` (column unit), if the field holds it.
    pub fn try_raw(&self, value: f64) -> Option<u64> {
        let raw = ((value / self.to_column - self.offset) / self.resolution).round();
        (raw >= 0.0 && raw <= valid_max(self.bits) as f64).then_some(raw as u64)
    }

    /// As [`SignalDef::try_raw`]; panics when the field cannot hold `value`.
    pub fn raw_of(&self, value: f64) -> u64 {
        self.try_raw(value).unwrap_or_else(|| {
            panic!(
                "{} = {value} does not fit SPN {}",
                self.column.name(),
                self.spn
            )
        })
    }
}

/// A decoded value, or why there is none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    Value(f64),
    NotAvailable,
    Error,
}

/// The standard definitions, one per column (cycles/README.md lists them
/// with their sources and where those disagree).
pub const STANDARD: [SignalDef; 11] = [
    SignalDef {
        column: Column::EngineSpeed,
        pgn: PGN_EEC1,
        group: "EEC1",
        spn: 190,
        start_byte: 4,
        start_bit: 1,
        bits: 16,
        resolution: 0.125,
        offset: 0.0,
        unit: "rpm",
        to_column: 1.0,
        fine: None,
    },
    SignalDef {
        column: Column::EngineRefTorque,
        pgn: PGN_EC1,
        group: "EC1",
        spn: 544,
        start_byte: 20,
        start_bit: 1,
        bits: 16,
        resolution: 1.0,
        offset: 0.0,
        unit: "N·m",
        to_column: 1.0,
        fine: None,
    },
    SignalDef {
        column: Column::EngineTorque,
        pgn: PGN_EEC1,
        group: "EEC1",
        spn: 513,
        start_byte: 3,
        start_bit: 1,
        bits: 8,
        resolution: 1.0,
        offset: -125.0,
        unit: "%",
        to_column: 1.0,
        fine: Some(FineField {
            spn: 4154,
            start_byte: 1,
            start_bit: 5,
            bits: 4,
            resolution: 0.125,
            valid_max: 7,
        }),
    },
    SignalDef {
        column: Column::EngineFriction,
        pgn: PGN_EEC3,
        group: "EEC3",
        spn: 514,
        start_byte: 1,
        start_bit: 1,
        bits: 8,
        resolution: 1.0,
        offset: -125.0,
        unit: "%",
        to_column: 1.0,
        fine: None,
    },
    SignalDef {
        column: Column::GroundSpeed,
        pgn: PGN_GROUND_SPEED,
        group: "GBSD",
        spn: 1859,
        start_byte: 1,
        start_bit: 1,
        bits: 16,
        resolution: 0.001,
        offset: 0.0,
        unit: "m/s",
        to_column: 3.6,
        fine: None,
    },
    SignalDef {
        column: Column::WheelSpeed,
        pgn: PGN_WHEEL_SPEED,
        group: "WBSD",
        spn: 1862,
        start_byte: 1,
        start_bit: 1,
        bits: 16,
        resolution: 0.001,
        offset: 0.0,
        unit: "m/s",
        to_column: 3.6,
        fine: None,
    },
    SignalDef {
        column: Column::Distance,
        pgn: PGN_GROUND_SPEED,
        group: "GBSD",
        spn: 1860,
        start_byte: 3,
        start_bit: 1,
        bits: 32,
        resolution: 0.001,
        offset: 0.0,
        unit: "m",
        to_column: 1.0,
        fine: None,
    },
    SignalDef {
        column: Column::RearDraft,
        pgn: PGN_REAR_HITCH,
        group: "RHS",
        spn: 1879,
        start_byte: 4,
        start_bit: 1,
        bits: 16,
        resolution: 10.0,
        offset: -320_000.0,
        unit: "N",
        to_column: 0.001,
        fine: None,
    },
    SignalDef {
        column: Column::PtoSpeed,
        pgn: PGN_REAR_PTO,
        group: "RPTO",
        spn: 1883,
        start_byte: 1,
        start_bit: 1,
        bits: 16,
        resolution: 0.125,
        offset: 0.0,
        unit: "rpm",
        to_column: 1.0,
        fine: None,
    },
    SignalDef {
        column: Column::HitchInWork,
        pgn: PGN_REAR_HITCH,
        group: "RHS",
        spn: 1877,
        start_byte: 2,
        start_bit: 7,
        bits: 2,
        resolution: 1.0,
        offset: 0.0,
        unit: "state",
        to_column: 1.0,
        fine: None,
    },
    SignalDef {
        column: Column::Altitude,
        pgn: PGN_VEHICLE_DIRECTION_SPEED,
        group: "VDS",
        spn: 580,
        start_byte: 7,
        start_bit: 1,
        bits: 16,
        resolution: 0.125,
        offset: -2500.0,
        unit: "m",
        to_column: 1.0,
        fine: None,
    },
];

pub fn standard(column: Column) -> &'static SignalDef {
    STANDARD.iter().find(|d| d.column == column).unwrap()
}

/// The ground-based distance counter's modulus: it counts 0..=0xFAFFFFFF mm
/// and starts again at 0.
pub const DISTANCE_WRAP_M: f64 = (0xFAFF_FFFFu64 + 1) as f64 * 0.001;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pdu1_and_pdu2_identifiers() {
        // PDU2: PS is the group extension.
        let id = parse_id(0x18FE_F100);
        assert_eq!((id.pgn, id.source_address, id.priority), (0xFEF1, 0x00, 6));
        assert_eq!(id.destination_address, None);
        let eec1 = parse_id(0x0CF0_04EE);
        assert_eq!(
            (eec1.pgn, eec1.source_address, eec1.priority),
            (61444, 0xEE, 3)
        );
        // PDU1: PS is the destination, not part of the PGN.
        let bam = parse_id(0x1CEC_FF00);
        assert_eq!((bam.pgn, bam.destination_address), (PGN_TP_CM, Some(0xFF)));
        let rts = parse_id(0x1CEC_2A17);
        assert_eq!(
            (rts.pgn, rts.source_address, rts.destination_address),
            (PGN_TP_CM, 0x17, Some(0x2A))
        );
        // data page
        assert_eq!(parse_id(0x19FE_F100).pgn, 0x1_FEF1);
        for (p, pgn, sa, da) in [
            (6, 0xFEF1, 0, 0xFF),
            (7, PGN_TP_DT, 0x1C, 0x2A),
            (3, 0x1_FE00, 5, 0),
        ] {
            let id = parse_id(id_for(p, pgn, sa, da));
            assert_eq!((id.priority, id.pgn, id.source_address), (p, pgn, sa));
        }
    }

    #[test]
    fn not_available_and_error_ranges() {
        assert_eq!(valid_max(8), 0xFA);
        assert_eq!(valid_max(16), 0xFAFF);
        assert_eq!(valid_max(32), 0xFAFF_FFFF);
        assert_eq!(classify(0xFAFF, 16, valid_max(16)), Raw::Value(0xFAFF));
        assert_eq!(classify(0xFE12, 16, valid_max(16)), Raw::Error);
        assert_eq!(classify(0xFFFF, 16, valid_max(16)), Raw::NotAvailable);
        assert_eq!(classify(0xFB00, 16, valid_max(16)), Raw::NotAvailable);
        assert_eq!(classify(0b10, 2, 1), Raw::Error);
        assert_eq!(classify(0b11, 2, 1), Raw::NotAvailable);
        assert_eq!(classify(0xFE, 8, valid_max(8)), Raw::Error);
    }

    #[test]
    fn standard_fields_decode() {
        // EEC1: torque 30 % + 3 × 0.125 %, 1500 rpm
        let eec1 = [0x30, 0xFF, 155, 0xE0, 0x2E, 0xFF, 0xFF, 0xFF];
        let t = standard(Column::EngineTorque).decode(&eec1).unwrap();
        assert_eq!(t, Reading::Value(30.375));
        let n = standard(Column::EngineSpeed).decode(&eec1).unwrap();
        assert_eq!(n, Reading::Value(1500.0));
        // hitch: in work (01 in bits 7-8 of byte 2), draft 320 000 N + 1.5 kN
        let draft_raw: u16 = 32_150;
        let [lo, hi] = draft_raw.to_le_bytes();
        let rhs = [0xFF, 0x7F, 0xFF, lo, hi, 0xFF, 0xFF, 0xFF];
        assert_eq!(
            standard(Column::HitchInWork).decode(&rhs),
            Some(Reading::Value(1.0))
        );
        assert_eq!(
            standard(Column::RearDraft).decode(&rhs),
            Some(Reading::Value(1.5))
        );
        let ec1 = [0xFFu8; 6];
        assert_eq!(standard(Column::EngineRefTorque).decode(&ec1), None);
    }
}
