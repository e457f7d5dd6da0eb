//! A synthetic CAN log of a 10 Hz cycle, by the same standard definitions the
//! decoder reads: the round-trip tests and the example log in
//! cycles/examples/ (`tractor-sweep cycles to-can`) are made with it. Not a
//! bus simulation: every signal's group is sent once per sample, a few
//! milliseconds after the sample's time (EEC1 every `eec1_period_us`, EEC3
//! with it once per sample), and EC1 as a BAM before the first sample and
//! every 5 s, so decoding lands each 10 Hz tick on exactly one sample. The
//! cycle's torque is net (brake) torque: SPN 513 carries it plus the
//! friction that EEC3's SPN 514 carries, as an engine sends them.

use super::j1939::{
    id_for, standard, Column, PGN_EC1, PGN_EEC1, PGN_EEC3, PGN_GROUND_SPEED, PGN_REAR_HITCH,
    PGN_REAR_PTO, PGN_TP_CM, PGN_TP_DT, PGN_VEHICLE_DIRECTION_SPEED, PGN_WHEEL_SPEED,
};
use super::log::{format_us, Frame};
use super::{DISTANCE_WRAP_M, TICK_US};
use crate::cycle::recording::Sample;
use std::fmt::Write as _;

pub const ENGINE_SA: u8 = 0x00;
/// The tractor ECU, sender of the ISO 11783-7 tractor messages.
pub const TECU_SA: u8 = 0xF0;
pub const GNSS_SA: u8 = 0x1C;
/// Time from the first frame (EC1's BAM) to the first sample.
pub const LEAD_US: i64 = 500_000;
/// BAM packet spacing (J1939-21: 50 to 200 ms).
pub const BAM_GAP_US: i64 = 50_000;
/// Offsets of the groups after a sample's time; VDS is the last.
pub const OFFSETS_US: [(u32, i64); 5] = [
    (PGN_GROUND_SPEED, 2_000),
    (PGN_WHEEL_SPEED, 4_000),
    (PGN_REAR_HITCH, 6_000),
    (PGN_REAR_PTO, 8_000),
    (PGN_VEHICLE_DIRECTION_SPEED, 10_000),
];
/// EC1's length (the Vector J1939 DBC's); SPN 544 sits in bytes 20-21.
pub const EC1_LEN: usize = 40;

/// The engine's nominal friction (SPN 514) the encoder sends, in whole
/// percent of the reference torque: `idle_pct + per_1000_rpm_pct · n/1000`.
/// A plausible figure for a tractor diesel (about 11 % at 2000 rpm), not a
/// measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    pub idle_pct: f64,
    pub per_1000_rpm_pct: f64,
}

impl Friction {
    pub fn at(&self, rpm: f64) -> f64 {
        (self.idle_pct + self.per_1000_rpm_pct * rpm / 1000.0).round()
    }
}

/// The friction of the example log and of the default encoding.
pub const EXAMPLE_FRICTION: Friction = Friction {
    idle_pct: 3.0,
    per_1000_rpm_pct: 4.0,
};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncodeOptions {
    /// Time of the first frame: Unix time for candump, 0 for an ASC measurement.
    pub start_us: i64,
    /// EEC1 repetition (J1939: 10-50 ms by engine speed); a divisor of 100 ms.
    pub eec1_period_us: i64,
    /// The ground-based distance counter at the first sample, m.
    pub distance_start_m: f64,
    /// Address claims and ET1 at 1 Hz, which the decoder does not use.
    pub other_groups: bool,
    /// EEC3 with this friction (SPN 513 = net + friction); None: no EEC3,
    /// SPN 513 carries the net torque (a log only `--engine-torque
    /// indicated` imports).
    pub friction: Option<Friction>,
}

impl Default for EncodeOptions {
    fn default() -> Self {
        EncodeOptions {
            start_us: 1_700_000_000_000_000,
            eec1_period_us: 50_000,
            distance_start_m: 0.0,
            other_groups: true,
            friction: Some(EXAMPLE_FRICTION),
        }
    }
}

/// The time of sample `k`.
pub fn sample_time_us(o: &EncodeOptions, k: usize) -> i64 {
    o.start_us + LEAD_US + k as i64 * TICK_US
}

/// Little-endian `bits` of `raw` into `data` from 1-based byte/bit.
fn put(data: &mut [u8], start_byte: u32, start_bit: u32, bits: u32, raw: u64) {
    let start = (start_byte - 1) * 8 + (start_bit - 1);
    for k in 0..bits {
        let pos = start + k;
        let (byte, bit) = ((pos / 8) as usize, pos % 8);
        data[byte] = (data[byte] & !(1 << bit)) | ((((raw >> k) & 1) as u8) << bit);
    }
}

fn put_signal(data: &mut [u8], column: Column, value: f64) {
    let d = standard(column);
    put(data, d.start_byte, d.start_bit, d.bits, d.raw_of(value));
}

/// EEC1 of a sample: SPN 513 (net torque + `friction_pct`) in 1 % steps
/// plus SPN 4154 in 0.125 % steps.
pub fn eec1(s: &Sample, friction_pct: f64) -> [u8; 8] {
    let mut d = [0xFF; 8];
    let eighths = ((s.engine_torque_pct + friction_pct) * 8.0).round() as i64;
    let (whole, fine) = (eighths.div_euclid(8), eighths.rem_euclid(8));
    d[0] = (fine as u8) << 4; // torque mode 0 (low idle governor) below
    d[2] = u8::try_from(whole + 125).expect("torque within -125..125 %");
    d[1] = d[2]; // driver's demand as the actual
    put_signal(&mut d, Column::EngineSpeed, s.engine_speed_rpm);
    d
}

fn counter_raw(m: f64) -> u64 {
    ((m.rem_euclid(DISTANCE_WRAP_M)) * 1000.0).round() as u64 % 0xFB00_0000
}

/// EEC3: SPN 514 nominal friction, the rest not available.
pub fn eec3(friction_pct: f64) -> [u8; 8] {
    let mut d = [0xFF; 8];
    put_signal(&mut d, Column::EngineFriction, friction_pct);
    d
}

/// Ground-based speed and distance; direction forward.
pub fn ground_speed(s: &Sample, counter_m: f64) -> [u8; 8] {
    let mut d = [0xFF; 8];
    put_signal(&mut d, Column::GroundSpeed, s.ground_speed_kmh);
    put(&mut d, 3, 1, 32, counter_raw(counter_m));
    d[7] = 0xFD;
    d
}

/// Wheel-based speed and distance (SPN 1863, not decoded); forward, key on.
pub fn wheel_speed(s: &Sample, wheel_m: f64) -> [u8; 8] {
    let mut d = [0xFF; 8];
    put_signal(&mut d, Column::WheelSpeed, s.wheel_speed_kmh);
    put(&mut d, 3, 1, 32, counter_raw(wheel_m));
    d[7] = 0xF5;
    d
}

/// Rear hitch status: position n/a, in-work 01/00, draft.
pub fn rear_hitch(s: &Sample) -> [u8; 8] {
    let mut d = [0xFF; 8];
    put_signal(
        &mut d,
        Column::HitchInWork,
        f64::from(u8::from(s.hitch_in_work)),
    );
    put_signal(&mut d, Column::RearDraft, s.rear_draft_kn);
    d
}

/// Rear PTO output shaft: speed, engagement from the speed.
pub fn rear_pto(s: &Sample) -> [u8; 8] {
    let mut d = [0xFF; 8];
    put_signal(&mut d, Column::PtoSpeed, s.pto_speed_rpm);
    let engaged = u64::from(s.pto_speed_rpm > 0.0);
    put(&mut d, 5, 7, 2, engaged);
    d
}

/// Vehicle direction/speed: navigation speed (1/256 km/h) and altitude.
pub fn vehicle_direction_speed(s: &Sample) -> [u8; 8] {
    let mut d = [0xFF; 8];
    put(
        &mut d,
        3,
        1,
        16,
        (s.ground_speed_kmh * 256.0).round() as u64,
    );
    put_signal(&mut d, Column::Altitude, s.altitude_m);
    d
}

/// EC1 with only the reference torque set.
pub fn ec1(ref_torque_nm: f64) -> Vec<u8> {
    let mut d = vec![0xFF; EC1_LEN];
    put_signal(&mut d, Column::EngineRefTorque, ref_torque_nm);
    d
}

/// A BAM of `data` as `pgn` from `sa`: TP.CM at `t_us`, TP.DT every 50 ms.
pub fn bam(t_us: i64, sa: u8, pgn: u32, data: &[u8]) -> Vec<Frame> {
    let packets = data.len().div_ceil(7);
    let [s0, s1] = (data.len() as u16).to_le_bytes();
    let [p0, p1, p2, _] = pgn.to_le_bytes();
    let mut out = vec![Frame::extended(
        t_us,
        id_for(7, PGN_TP_CM, sa, 0xFF),
        &[32, s0, s1, packets as u8, 0xFF, p0, p1, p2],
    )];
    for (k, chunk) in data.chunks(7).enumerate() {
        let mut d = [0xFF; 8];
        d[0] = (k + 1) as u8;
        d[1..1 + chunk.len()].copy_from_slice(chunk);
        out.push(Frame::extended(
            t_us + (k as i64 + 1) * BAM_GAP_US,
            id_for(7, PGN_TP_DT, sa, 0xFF),
            &d,
        ));
    }
    out
}

/// The first sample with a value its field cannot hold (e.g. altitude above
/// 5531.875 m), if any.
pub fn misfit(samples: &[Sample], friction: Option<Friction>) -> Option<(usize, Column, f64)> {
    samples.iter().enumerate().find_map(|(k, s)| {
        let f = friction.map_or(0.0, |f| f.at(s.engine_speed_rpm));
        let values = [
            (Column::EngineSpeed, s.engine_speed_rpm),
            (Column::EngineRefTorque, s.engine_ref_torque_nm),
            (Column::EngineTorque, (s.engine_torque_pct + f).floor()),
            (Column::EngineFriction, f),
            (Column::GroundSpeed, s.ground_speed_kmh),
            (Column::WheelSpeed, s.wheel_speed_kmh),
            (Column::RearDraft, s.rear_draft_kn),
            (Column::PtoSpeed, s.pto_speed_rpm),
            (Column::Altitude, s.altitude_m),
        ];
        values
            .into_iter()
            .find(|&(c, v)| standard(c).try_raw(v).is_none())
            .map(|(c, v)| (k, c, v))
    })
}

/// The frames of `samples` (10 Hz), in time order; see [`misfit`] for
/// values that would panic.
pub fn encode(samples: &[Sample], o: &EncodeOptions) -> Vec<Frame> {
    assert!(
        TICK_US % o.eec1_period_us == 0,
        "EEC1 period must divide 100 ms"
    );
    let mut frames = Vec::new();
    if o.other_groups {
        for (i, sa) in [ENGINE_SA, GNSS_SA, TECU_SA].into_iter().enumerate() {
            let name = [0x01, 0x00, 0x20 + i as u8, 0x00, 0x00, 0x00, 0x20, 0xA0];
            frames.push(Frame::extended(
                o.start_us + 1_000 * i as i64,
                id_for(6, 60928, sa, 0xFF),
                &name,
            ));
        }
    }
    let ref0 = samples.first().map_or(0.0, |s| s.engine_ref_torque_nm);
    frames.extend(bam(o.start_us + 5_000, ENGINE_SA, PGN_EC1, &ec1(ref0)));
    let mut wheel_m = 0.0;
    for (k, s) in samples.iter().enumerate() {
        let t = sample_time_us(o, k);
        let friction = o.friction.map_or(0.0, |f| f.at(s.engine_speed_rpm));
        for j in 0..TICK_US / o.eec1_period_us {
            let id = id_for(3, PGN_EEC1, ENGINE_SA, 0xFF);
            frames.push(Frame::extended(
                t + j * o.eec1_period_us,
                id,
                &eec1(s, friction),
            ));
        }
        if o.friction.is_some() {
            let id = id_for(6, PGN_EEC3, ENGINE_SA, 0xFF);
            frames.push(Frame::extended(t + 1_000, id, &eec3(friction)));
        }
        let counter_m = o.distance_start_m + s.distance_m;
        if k > 0 {
            wheel_m += s.wheel_speed_kmh / 3.6 * 0.1;
        }
        for (pgn, dt) in OFFSETS_US {
            let (sa, data) = match pgn {
                PGN_GROUND_SPEED => (TECU_SA, ground_speed(s, counter_m)),
                PGN_WHEEL_SPEED => (TECU_SA, wheel_speed(s, wheel_m)),
                PGN_REAR_HITCH => (TECU_SA, rear_hitch(s)),
                PGN_REAR_PTO => (TECU_SA, rear_pto(s)),
                _ => (GNSS_SA, vehicle_direction_speed(s)),
            };
            frames.push(Frame::extended(t + dt, id_for(3, pgn, sa, 0xFF), &data));
        }
        if k % 10 == 0 && o.other_groups {
            // ET1: coolant 85 °C, fuel 60 °C, the rest n/a
            let et1 = [125, 100, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF];
            frames.push(Frame::extended(
                t + 30_000,
                id_for(6, 65262, ENGINE_SA, 0xFF),
                &et1,
            ));
        }
        if k > 0 && k % 50 == 0 {
            frames.extend(bam(
                t + 20_000,
                ENGINE_SA,
                PGN_EC1,
                &ec1(s.engine_ref_torque_nm),
            ));
        }
    }
    frames.sort_by_key(|f| f.time_us);
    frames
}

/// `samples` back and forth (forward, then backward in time with the same
/// steps) until `hours` are covered: a long synthetic recording without a
/// jump where one pass joins the next.
pub fn repeat(samples: &[Sample], hours: f64) -> Vec<Sample> {
    let n = ((hours * 36_000.0).round() as usize).max(1);
    let mut out: Vec<Sample> = Vec::with_capacity(n);
    let (mut k, mut step) = (0usize, 1isize);
    let last = samples.len() - 1;
    while out.len() < n {
        let s = samples[k];
        let d = out.last().map_or(0.0, |p| {
            let prev = samples[(k as isize - step) as usize];
            p.distance_m + (s.distance_m - prev.distance_m).abs()
        });
        out.push(Sample {
            time_s: out.len() as f64 * 0.1,
            distance_m: d,
            ..s
        });
        if (step > 0 && k == last) || (step < 0 && k == 0) {
            step = -step;
        }
        k = (k as isize + step) as usize;
    }
    out
}

/// One `candump -l` line.
pub fn candump_line(f: &Frame, iface: &str) -> String {
    let hex: String = f.data().iter().map(|b| format!("{b:02X}")).collect();
    let id = if f.extended {
        format!("{:08X}", f.id)
    } else {
        format!("{:03X}", f.id)
    };
    format!("({}) {iface} {id}#{hex}", format_us(f.time_us))
}

/// A `candump -l` log of `frames`.
pub fn to_candump(frames: &[Frame], iface: &str) -> String {
    let mut out = String::with_capacity(frames.len() * 48);
    for f in frames {
        out.push_str(&candump_line(f, iface));
        out.push('\n');
    }
    out
}

/// One ASC frame line at `t_us` (absolute or relative, as the header says).
pub fn asc_line(f: &Frame, t_us: i64) -> String {
    let id = if f.extended {
        format!("{:X}x", f.id)
    } else {
        format!("{:X}", f.id)
    };
    let bytes: Vec<String> = f.data().iter().map(|b| format!("{b:02X}")).collect();
    format!(
        "{:>11} 1  {id:<15} Rx   d {} {}",
        format_us(t_us),
        f.len,
        bytes.join(" ")
    )
}

/// A Vector ASC log of `frames`; times from the first frame, absolute (since
/// the start of the measurement) or relative (since the previous event).
pub fn to_asc(frames: &[Frame], relative: bool) -> String {
    let t0 = frames.first().map_or(0, |f| f.time_us);
    let date = asc_date(t0);
    let mut out = String::new();
    writeln!(out, "date {date}").unwrap();
    let stamps = if relative { "relative" } else { "absolute" };
    writeln!(out, "base hex  timestamps {stamps}").unwrap();
    writeln!(out, "internal events logged").unwrap();
    writeln!(out, "// version 9.0.0").unwrap();
    writeln!(out, "Begin Triggerblock {date}").unwrap();
    writeln!(out, "{:>11} Start of measurement", format_us(0)).unwrap();
    let mut prev = t0;
    for f in frames {
        let t = if relative {
            f.time_us - prev
        } else {
            f.time_us - t0
        };
        prev = f.time_us;
        out.push_str(&asc_line(f, t));
        out.push('\n');
    }
    writeln!(out, "End TriggerBlock").unwrap();
    out
}

/// "Tue Nov 14 10:13:20.000 pm 2023" for a Unix time in µs (UTC).
fn asc_date(t_us: i64) -> String {
    let secs = t_us.div_euclid(1_000_000);
    let (days, sod) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // civil-from-days (H. Hinnant)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let weekday = ["Thu", "Fri", "Sat", "Sun", "Mon", "Tue", "Wed"][days.rem_euclid(7) as usize];
    let months = [
        "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
    ];
    let (h, m, s) = (sod / 3600, sod / 60 % 60, sod % 60);
    let (h12, ampm) = match h {
        0 => (12, "am"),
        1..=11 => (h, "am"),
        12 => (12, "pm"),
        _ => (h - 12, "pm"),
    };
    format!(
        "{weekday} {} {day} {h12:02}:{m:02}:{s:02}.{:03} {ampm} {year}",
        months[(month - 1) as usize],
        t_us.rem_euclid(1_000_000) / 1000
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates() {
        assert_eq!(
            asc_date(1_700_000_000_000_000),
            "Tue Nov 14 10:13:20.000 pm 2023"
        );
        assert_eq!(asc_date(0), "Thu Jan 1 12:00:00.000 am 1970");
    }

    #[test]
    fn bam_packets_carry_the_message() {
        let data: Vec<u8> = (0..40).collect();
        let frames = bam(0, 0x00, PGN_EC1, &data);
        assert_eq!(frames.len(), 7);
        assert_eq!(frames[0].data(), &[32, 40, 0, 6, 0xFF, 0xE3, 0xFE, 0x00]);
        assert_eq!(frames[6].data(), &[6, 35, 36, 37, 38, 39, 0xFF, 0xFF]);
        let (msgs, tp) = super::super::j1939::messages(&frames);
        assert_eq!((msgs.len(), tp.complete, tp.incomplete), (1, 1, 0));
        assert_eq!(msgs[0].data, data);
        assert_eq!(msgs[0].pgn, PGN_EC1);
    }
}
