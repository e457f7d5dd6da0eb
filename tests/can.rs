//! Cycles from CAN logs: a committed reference cycle, encoded into candump
//! and ASC logs by the standard J1939 definitions (EC1 by BAM), decodes back
//! within each signal's resolution; malformed lines, unknown PGNs,
//! out-of-order timestamps, several source addresses, missing signals,
//! not-available values and the distance counter's wrap are handled; the
//! example log in cycles/examples/ is the encoder's and decodes.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tractor_sweep::cycle::can::encode::{
    self, candump_line, to_asc, to_candump, EncodeOptions, ENGINE_SA, TECU_SA,
};
use tractor_sweep::cycle::can::j1939::{
    id_for, Column, PGN_EEC1, PGN_GROUND_SPEED, PGN_TP_CM, PGN_TP_DT,
};
use tractor_sweep::cycle::can::log::Frame;
use tractor_sweep::cycle::can::survey::OtherSender;
use tractor_sweep::cycle::can::{
    dbc, import, import_record, log, pass_starts, Import, ImportOptions, TorqueMode,
    DISTANCE_WRAP_M, TICK_US,
};
use tractor_sweep::cycle::gaps::{GapAction, GapMode, GapRules};
use tractor_sweep::cycle::recording::Sample;
use tractor_sweep::cycle::{load, Recording};

fn cycles_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/cycles"))
}

/// The shortest reference cycle (51.4 s, 97 m).
fn seed_drill() -> &'static Recording {
    static R: OnceLock<Recording> = OnceLock::new();
    R.get_or_init(|| load(&cycles_dir().join("seed_drill.csv")).unwrap())
}

fn frames(o: &EncodeOptions) -> Vec<Frame> {
    encode::encode(&seed_drill().samples, o)
}

fn decode(text: &str, opts: &ImportOptions) -> Import {
    import(Path::new("test.log"), text, "test", opts).unwrap_or_else(|e| panic!("{e}"))
}

fn refusal(text: &str, opts: &ImportOptions) -> String {
    match import(Path::new("test.log"), text, "test", opts) {
        Ok(_) => panic!("decoded a log it should refuse"),
        Err(e) => e.to_string(),
    }
}

/// Half a step of each signal on the bus plus half a step of the CSV's
/// fixed precision (both files are written with it).
fn tolerance(column: &str) -> f64 {
    let (bus, csv) = match column {
        "time_s" => (0.0, 0.0),
        "engine_speed_rpm" | "pto_speed_rpm" => (0.125, 0.1),
        "engine_ref_torque_nm" => (1.0, 1.0),
        "engine_torque_pct" => (0.125, 0.001),
        "ground_speed_kmh" | "wheel_speed_kmh" => (0.0036, 0.0001),
        "distance_m" => (0.001, 0.001),
        "rear_draft_kn" => (0.01, 0.0001),
        "altitude_m" => (0.125, 0.001),
        "hitch_in_work" => (0.0, 0.0),
        c => panic!("no tolerance for {c}"),
    };
    0.5 * (bus + csv) + 1e-9
}

fn fields(s: &Sample) -> [(&'static str, f64); 11] {
    [
        ("time_s", s.time_s),
        ("engine_speed_rpm", s.engine_speed_rpm),
        ("engine_ref_torque_nm", s.engine_ref_torque_nm),
        ("engine_torque_pct", s.engine_torque_pct),
        ("ground_speed_kmh", s.ground_speed_kmh),
        ("wheel_speed_kmh", s.wheel_speed_kmh),
        ("distance_m", s.distance_m),
        ("rear_draft_kn", s.rear_draft_kn),
        ("pto_speed_rpm", s.pto_speed_rpm),
        ("hitch_in_work", f64::from(u8::from(s.hitch_in_work))),
        ("altitude_m", s.altitude_m),
    ]
}

/// Every sample of `got` matches `want` within the signals' resolutions.
fn assert_reproduces(got: &[Sample], want: &[Sample]) {
    assert_eq!(got.len(), want.len(), "sample count");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        for ((name, a), (_, b)) in fields(g).into_iter().zip(fields(w)) {
            assert!(
                (a - b).abs() <= tolerance(name),
                "sample {k}, {name}: decoded {a}, recorded {b}"
            );
        }
    }
}

fn only_cycle(imp: &Import) -> &[Sample] {
    assert_eq!(imp.cycles.len(), 1);
    &imp.cycles[0].samples
}

fn report_of(imp: &Import, column: Column) -> &tractor_sweep::cycle::can::SignalReport {
    imp.report
        .signals
        .iter()
        .find(|r| r.column == column)
        .unwrap()
}

// ---------- round trips ----------

#[test]
fn candump_round_trip_reproduces_the_reference_cycle() {
    let o = EncodeOptions::default();
    let imp = decode(&to_candump(&frames(&o), "can0"), &ImportOptions::default());
    assert_reproduces(only_cycle(&imp), &seed_drill().samples);
    let r = &imp.report;
    // EC1 came by BAM: once before the first sample, then every 5 s.
    assert_eq!(r.tp.complete, 11);
    assert_eq!(r.tp.incomplete, 0);
    let eec1 = report_of(&imp, Column::EngineSpeed);
    assert!((eec1.rate_hz - 20.0).abs() < 0.1, "{}", eec1.rate_hz);
    assert_eq!(eec1.source_address, Some(ENGINE_SA));
    let gbsd = report_of(&imp, Column::GroundSpeed);
    assert!((gbsd.rate_hz - 10.0).abs() < 0.1);
    let n = seed_drill().samples.len();
    assert_eq!((gbsd.frames, gbsd.not_available), (n, 0));
    assert_eq!(
        r.torque_below_range + r.distance_wraps + r.distance_resets,
        0
    );
    let text = r.to_string();
    for key in [
        "SPN 1859 (GBSD, PGN 65097)",
        "11 messages reassembled",
        "65262",
    ] {
        assert!(text.contains(key), "{text}");
    }
}

#[test]
fn asc_round_trips_absolute_and_relative() {
    let f = frames(&EncodeOptions::default());
    for relative in [false, true] {
        let text = to_asc(&f, relative);
        assert!(text.starts_with("date Tue Nov 14"));
        let imp = decode(&text, &ImportOptions::default());
        assert_reproduces(only_cycle(&imp), &seed_drill().samples);
        // "Start of measurement" is an event, not a frame
        assert_eq!(imp.report.log_stats.other_events, 1);
    }
}

#[test]
fn connection_mode_transfer_of_ec1_is_reassembled() {
    // RTS/CTS to a logger at 0x2A instead of a BAM, with a packet resent.
    let mut f: Vec<Frame> = frames(&EncodeOptions::default())
        .into_iter()
        .filter(|f| (f.id >> 8) & 0xFFFF != 0xECFF && (f.id >> 8) & 0xFFFF != 0xEBFF)
        .collect();
    let ec1 = encode::ec1(600.0);
    let cm = id_for(7, PGN_TP_CM, ENGINE_SA, 0x2A);
    let dt = id_for(7, PGN_TP_DT, ENGINE_SA, 0x2A);
    let cts = id_for(7, PGN_TP_CM, 0x2A, ENGINE_SA);
    let mut t = f[0].time_us + 100_000;
    f.push(Frame::extended(
        t,
        cm,
        &[16, 40, 0, 6, 0xFF, 0xE3, 0xFE, 0x00],
    ));
    t += 1_000;
    f.push(Frame::extended(
        t,
        cts,
        &[17, 6, 1, 0xFF, 0xFF, 0xE3, 0xFE, 0x00],
    ));
    for seq in [1usize, 2, 3, 3, 4, 5, 6] {
        t += 2_000;
        let mut d = [0xFF; 8];
        d[0] = seq as u8;
        let chunk = &ec1[(seq - 1) * 7..(seq * 7).min(ec1.len())];
        d[1..1 + chunk.len()].copy_from_slice(chunk);
        f.push(Frame::extended(t, dt, &d));
    }
    f.sort_by_key(|f| f.time_us);
    let imp = decode(&to_candump(&f, "can0"), &ImportOptions::default());
    assert_eq!(imp.report.tp.complete, 1);
    assert!(only_cycle(&imp)
        .iter()
        .all(|s| s.engine_ref_torque_nm == 600.0));
}

// ---------- what a real log brings ----------

#[test]
fn a_malformed_line_is_refused_naming_file_and_line_or_skipped_when_lenient() {
    let mut lines: Vec<String> = to_candump(&frames(&EncodeOptions::default()), "can0")
        .lines()
        .map(String::from)
        .collect();
    lines.insert(99, "(1700000005.000000) can0 18FEF1#00".into()); // a 6-digit id
    lines.insert(200, "garbage".into());
    let text = lines.join("\n") + "\n";
    let err = refusal(&text, &ImportOptions::default());
    assert!(err.starts_with("test.log: row 100, column 'id'"), "{err}");
    let lenient = ImportOptions {
        lenient: true,
        ..Default::default()
    };
    let imp = decode(&text, &lenient);
    assert_eq!(imp.report.log_stats.malformed_lines, vec![100, 201]);
    assert_reproduces(only_cycle(&imp), &seed_drill().samples);
    assert!(imp
        .report
        .to_string()
        .contains("2 malformed lines skipped (lines 100, 201)"));
    // a bad data field, in an ASC log
    let asc = to_asc(&frames(&EncodeOptions::default()), false);
    let bad = asc.replacen(" Rx   d 8 00 ", " Rx   d 8 0G ", 1);
    let err = refusal(&bad, &ImportOptions::default());
    assert!(
        err.contains("column 'data'") && err.contains("byte 1 of 8"),
        "{err}"
    );
}

#[test]
fn unknown_pgns_are_ignored() {
    let plain = EncodeOptions {
        other_groups: false,
        ..Default::default()
    };
    let base = decode(
        &to_candump(&frames(&plain), "can0"),
        &ImportOptions::default(),
    );
    assert!(base.report.ignored_pgns.is_empty());
    // address claims, ET1 and a proprietary B group from another node
    let mut f = frames(&EncodeOptions::default());
    let t0 = f[0].time_us;
    for k in 0..500 {
        let id = id_for(6, 0xFF23, 0x80, 0xFF);
        f.push(Frame::extended(t0 + k * 100_003, id, &[k as u8; 8]));
    }
    f.sort_by_key(|f| f.time_us);
    let imp = decode(&to_candump(&f, "can0"), &ImportOptions::default());
    assert_eq!(imp.cycles[0].samples, base.cycles[0].samples);
    let ignored: Vec<u32> = imp.report.ignored_pgns.iter().map(|p| p.0).collect();
    assert_eq!(ignored, vec![0xFF23, 65262, 60928]);
}

#[test]
fn out_of_order_timestamps_are_sorted_and_a_joined_log_is_refused() {
    let text = to_candump(&frames(&EncodeOptions::default()), "can0");
    let mut lines: Vec<&str> = text.lines().collect();
    for k in (20..lines.len() - 1).step_by(13) {
        lines.swap(k, k + 1);
    }
    let imp = decode(&(lines.join("\n") + "\n"), &ImportOptions::default());
    assert_reproduces(only_cycle(&imp), &seed_drill().samples);
    let s = &imp.report.log_stats;
    assert!(s.out_of_order > 250, "{}", s.out_of_order);
    assert!(s.max_backward_us > 0 && s.max_backward_us <= 100_000);
    // a second recording appended: time jumps back by the whole log
    let doubled = format!("{text}{text}");
    let err = refusal(&doubled, &ImportOptions::default());
    let first_line_again = text.lines().count() + 1;
    assert!(
        err.starts_with(&format!(
            "test.log: row {first_line_again}, column 'timestamp'"
        )),
        "{err}"
    );
    assert!(err.contains("two recordings are joined"), "{err}");
}

#[test]
fn several_source_addresses_take_the_most_frequent_or_the_given_one() {
    // A second engine controller at 0x01 sends EEC1 once a second at 1000 rpm.
    let mut f = frames(&EncodeOptions::default());
    let first_sample = encode::sample_time_us(&EncodeOptions::default(), 0);
    let second = Sample {
        engine_speed_rpm: 1000.0,
        ..seed_drill().samples[0]
    };
    for k in 0..52 {
        let id = id_for(3, PGN_EEC1, 0x01, 0xFF);
        let t = first_sample + k * 1_000_000 - 5_000;
        f.push(Frame::extended(t, id, &encode::eec1(&second, 10.0)));
        // and a ground speed radar at a lower address than the TECU's
        let gbsd = id_for(3, PGN_GROUND_SPEED, 0x10, 0xFF);
        f.push(Frame::extended(
            t,
            gbsd,
            &encode::ground_speed(&second, 0.0),
        ));
    }
    f.sort_by_key(|f| f.time_us);
    let text = to_candump(&f, "can0");
    let imp = decode(&text, &ImportOptions::default());
    assert_reproduces(only_cycle(&imp), &seed_drill().samples);
    let r = report_of(&imp, Column::EngineSpeed);
    assert_eq!(r.source_address, Some(ENGINE_SA));
    let other = |name: &str, n: usize| OtherSender {
        name: name.into(),
        frames: n,
        valid: n,
    };
    assert_eq!(r.other_sources, vec![other("0x01", 52)]);
    let g = report_of(&imp, Column::GroundSpeed);
    assert_eq!(
        (g.source_address, g.other_sources.clone()),
        (Some(TECU_SA), vec![other("0x10", 52)])
    );
    assert!(imp
        .report
        .to_string()
        .contains("PGN 61444 also from 0x01 (52 messages, 52 valid)"));
    // --source-address 61444=1
    let given = ImportOptions {
        source_addresses: vec![(PGN_EEC1, 0x01)],
        ..Default::default()
    };
    let imp = decode(&text, &given);
    assert!(only_cycle(&imp)
        .iter()
        .all(|s| s.engine_speed_rpm == 1000.0));
    let absent = ImportOptions {
        source_addresses: vec![(PGN_EEC1, 0x07)],
        ..Default::default()
    };
    let err = refusal(&text, &absent);
    assert!(
        err.contains("61444=0x07")
            && err.contains(&format!(
                "0x00 ({}), 0x01 (52)",
                2 * seed_drill().samples.len()
            )),
        "{err}"
    );
}

#[test]
fn a_missing_required_signal_is_refused_naming_pgn_and_spn() {
    let f = frames(&EncodeOptions::default());
    let without = |pgn: u32| -> String {
        let keep: Vec<Frame> = f
            .iter()
            .filter(|fr| tractor_sweep::cycle::can::j1939::parse_id(fr.id).pgn != pgn)
            .copied()
            .collect();
        to_candump(&keep, "can0")
    };
    let err = refusal(&without(PGN_GROUND_SPEED), &ImportOptions::default());
    assert!(
        err.contains("column 'ground_speed_kmh'")
            && err.contains("SPN 1859 (GBSD, PGN 65097): no message")
            && err.contains("distance_m: SPN 1860 (GBSD, PGN 65097)"),
        "{err}"
    );
    // EC1 is only there by the transport protocol
    let err = refusal(&without(PGN_TP_DT), &ImportOptions::default());
    assert!(
        err.contains("SPN 544 (EC1, PGN 65251): no message"),
        "{err}"
    );
    // present but never valid
    let mut na = f.clone();
    for fr in na.iter_mut().filter(|fr| (fr.id >> 8) & 0xFFFF == 0xF004) {
        fr.data[3] = 0xFF;
        fr.data[4] = 0xFF;
    }
    let err = refusal(&to_candump(&na, "can0"), &ImportOptions::default());
    // EEC1 at 20 Hz: two messages per 10 Hz sample
    let m = 2 * seed_drill().samples.len();
    assert!(
        err.contains(&format!(
            "SPN 190 (EEC1, PGN 61444): {m} messages, none valid ({m} not available, 0 error)"
        )),
        "{err}"
    );
    // an optional one missing is filled and said
    let imp = decode(&without(0xFE43), &ImportOptions::default());
    assert!(only_cycle(&imp).iter().all(|s| s.pto_speed_rpm == 0.0));
    assert!(imp
        .report
        .to_string()
        .contains("pto_speed_rpm: no valid SPN 1883 (RPTO, PGN 65091)"));
}

#[test]
fn not_available_and_error_values_are_missing_and_the_last_value_held() {
    let o = EncodeOptions::default();
    let mut f = frames(&o);
    let want = &seed_drill().samples;
    // Sample k's engine frames say "not available", sample k+1's "error": the
    // ticks hold sample k−1's value (k from 100 on, where the engine speed of
    // k−1 and k+1 differ, so that holding shows).
    let k0 = (100..want.len() - 3)
        .find(|&k| want[k + 1].engine_speed_rpm != want[k - 1].engine_speed_rpm)
        .unwrap();
    let t_k0 = encode::sample_time_us(&o, k0);
    for fr in f.iter_mut().filter(|fr| (fr.id >> 8) & 0xFFFF == 0xF004) {
        let k = ((fr.time_us - encode::sample_time_us(&o, 0)) / TICK_US) as usize;
        if fr.time_us >= t_k0 && k <= k0 + 1 {
            let top = if k == k0 { 0xFF } else { 0xFE };
            fr.data[3] = 0x00;
            fr.data[4] = top;
        }
    }
    let imp = decode(&to_candump(&f, "can0"), &ImportOptions::default());
    let got = only_cycle(&imp);
    assert_eq!(got[k0].engine_speed_rpm, got[k0 - 1].engine_speed_rpm);
    assert_eq!(got[k0 + 1].engine_speed_rpm, got[k0 - 1].engine_speed_rpm);
    assert_ne!(want[k0 + 1].engine_speed_rpm, want[k0 - 1].engine_speed_rpm);
    assert_reproduces(&got[k0 + 2..], &want[k0 + 2..]);
    let r = report_of(&imp, Column::EngineSpeed);
    assert_eq!((r.not_available, r.error), (2, 2));
    assert!((r.max_gap_s - 0.25).abs() < 1e-9, "{}", r.max_gap_s);
    // SPN 513 in the same frames stayed valid
    assert_eq!(report_of(&imp, Column::EngineTorque).not_available, 0);
}

#[test]
fn the_distance_counter_wraps_and_resets() {
    let o = EncodeOptions {
        distance_start_m: DISTANCE_WRAP_M - 50.0,
        ..Default::default()
    };
    let imp = decode(&to_candump(&frames(&o), "can0"), &ImportOptions::default());
    assert_reproduces(only_cycle(&imp), &seed_drill().samples);
    assert_eq!(
        (imp.report.distance_wraps, imp.report.distance_resets),
        (1, 0)
    );
    // a reset to 0 at sample 301 (the ECU restarted): nothing is added for
    // the jump, the increments after it count
    let o = EncodeOptions::default();
    let mut f = frames(&o);
    let want = &seed_drill().samples;
    for fr in f.iter_mut().filter(|fr| (fr.id >> 8) & 0xFFFF == 0xFE49) {
        let k = ((fr.time_us - encode::sample_time_us(&o, 0)) / TICK_US) as usize;
        if k > 300 {
            let mm = ((want[k].distance_m - want[301].distance_m) * 1000.0).round() as u32;
            fr.data[2..6].copy_from_slice(&mm.to_le_bytes());
        }
    }
    let imp = decode(&to_candump(&f, "can0"), &ImportOptions::default());
    let got = only_cycle(&imp);
    assert_eq!(
        (imp.report.distance_wraps, imp.report.distance_resets),
        (0, 1)
    );
    assert_reproduces(&got[..=300], &want[..=300]);
    let lost = want[301].distance_m - want[300].distance_m;
    assert!(lost > 0.0);
    for k in 301..got.len() {
        let d = got[k].distance_m - (want[k].distance_m - lost);
        assert!(d.abs() <= 2.0 * tolerance("distance_m"), "sample {k}: {d}");
    }
}

// ---------- windows and passes ----------

#[test]
fn a_time_window_and_hitch_passes_cut_the_cycle() {
    let text = to_candump(&frames(&EncodeOptions::default()), "can0");
    let window = ImportOptions {
        from_s: Some(10.0),
        to_s: Some(20.0),
        ..Default::default()
    };
    let imp = decode(&text, &window);
    let got = only_cycle(&imp);
    assert_eq!(got.len(), 101);
    assert_eq!(got[0].distance_m, 0.0);
    assert!((imp.report.start_s - 10.0).abs() < 1e-9 && (imp.report.end_s - 20.0).abs() < 1e-9);
    // tick 10.0 s of the log holds sample 94 (at 0.5 s + 9.4 s + 2 ms)
    let want = &seed_drill().samples;
    assert!(
        (got[50].ground_speed_kmh - want[144].ground_speed_kmh).abs()
            <= tolerance("ground_speed_kmh")
    );

    let split = ImportOptions {
        split_on_hitch: true,
        ..Default::default()
    };
    let imp = decode(&text, &split);
    let flags: Vec<bool> = want.iter().map(|s| s.hitch_in_work).collect();
    let starts = pass_starts(&flags, 20);
    assert!(starts.len() >= 2, "{starts:?}");
    assert_eq!(imp.cycles.len(), starts.len());
    for (i, c) in imp.cycles.iter().enumerate() {
        assert_eq!(c.name, format!("test_{:02}", i + 1));
        assert!(c.samples[0].hitch_in_work && c.samples[0].distance_m == 0.0);
        let end = starts.get(i + 1).copied().unwrap_or(want.len());
        assert_eq!(c.samples.len(), end - starts[i]);
        let d = want[end - 1].distance_m - want[starts[i]].distance_m;
        assert!((c.samples.last().unwrap().distance_m - d).abs() < 0.002);
    }
    // a window without a pass
    let no_pass = ImportOptions {
        split_on_hitch: true,
        from_s: Some(50.0),
        ..Default::default()
    };
    let err = refusal(&text, &no_pass);
    assert!(
        err.contains("never in work") && err.contains("SPN 1877"),
        "{err}"
    );
}

// ---------- a DBC instead of the standard definitions ----------

const J1939_DBC: &str = r#"VERSION ""

NS_ :

BS_:

BU_: Engine TECU GNSS

BO_ 2364540158 EEC1: 8 Engine
 SG_ EngSpeed : 24|16@1+ (0.125,0) [0|8031.875] "rpm" Vector__XXX
 SG_ ActualEngPercentTorque : 16|8@1+ (1,-125) [-125|125] "%" Vector__XXX

BO_ 2566841342 EC1: 40 Engine
 SG_ EngReferenceTorque : 152|16@1+ (1,0) [0|64255] "Nm" Vector__XXX

BO_ 2365475326 GBSD: 8 TECU
 SG_ GroundBasedMachineSpeed : 0|16@1+ (0.001,0) [0|64.255] "m/s" Vector__XXX
 SG_ GroundBasedMachineDistance : 16|32@1+ (0.001,0) [0|4211081.215] "m" Vector__XXX

BO_ 2365475070 WBSD: 8 TECU
 SG_ WheelBasedMachineSpeed : 0|16@1+ (0.001,0) [0|64.255] "m/s" Vector__XXX

BO_ 2365474302 RHS: 8 TECU
 SG_ RearHitchInWorkIndication : 14|2@1+ (1,0) [0|3] "" Vector__XXX
 SG_ RearHitchDraft : 24|16@1+ (10,-320000) [-320000|322550] "N" Vector__XXX

BO_ 2365473790 RPTO: 8 TECU
 SG_ RearPTOOutputShaftSpeed : 0|16@1+ (0.125,0) [0|8031.875] "rpm" Vector__XXX

BO_ 2365516030 VDS: 8 GNSS
 SG_ Altitude : 48|16@1+ (0.125,-2500) [-2500|5531.875] "m" Vector__XXX
"#;

fn dbc_options(text: &str, overrides: &[(Column, &str)]) -> ImportOptions {
    let o: Vec<(Column, String)> = overrides.iter().map(|(c, s)| (*c, s.to_string())).collect();
    ImportOptions {
        dbc: Some(dbc::load(Path::new("t.dbc"), text, &o).unwrap_or_else(|e| panic!("{e}"))),
        ..Default::default()
    }
}

#[test]
fn a_dbc_decodes_the_same_cycle() {
    let opts = dbc_options(J1939_DBC, &[]);
    assert_eq!(opts.dbc.as_ref().unwrap().signals.len(), 10);
    let text = to_candump(&frames(&EncodeOptions::default()), "can0");
    let imp = decode(&text, &opts);
    // SPN 4154's 0.125 % steps are not in this DBC: 1 % resolution
    let got = only_cycle(&imp);
    let want = &seed_drill().samples;
    for (g, w) in got.iter().zip(want) {
        assert!((g.engine_torque_pct - w.engine_torque_pct).abs() <= 1.0 + 1e-9);
    }
    let strip = |s: &[Sample]| -> Vec<Sample> {
        s.iter()
            .map(|x| Sample {
                engine_torque_pct: 0.0,
                ..*x
            })
            .collect()
    };
    assert_reproduces(&strip(got), &strip(want));
    assert!(report_of(&imp, Column::RearDraft)
        .source
        .starts_with("DBC RHS.RearHitchDraft"));
}

#[test]
fn a_dbc_signal_named_on_the_command_line_and_its_unit() {
    // Draft from a proprietary message, big-endian, signed, in kN.
    let dbc = format!(
        "{J1939_DBC}\nBO_ 2566853374 PropB: 8 TECU\n SG_ Draft : 7|16@0- (0.01,0) [-300|300] \"kN\" Vector__XXX\n"
    );
    let opts = dbc_options(&dbc, &[(Column::RearDraft, "PropB.Draft")]);
    let mut f = frames(&EncodeOptions::default());
    let o = EncodeOptions::default();
    for k in 0..seed_drill().samples.len() {
        let raw = (-1234i16).to_be_bytes();
        let id = id_for(6, 0xFF12, TECU_SA, 0xFF);
        let t = encode::sample_time_us(&o, k) + 1_000;
        f.push(Frame::extended(
            t,
            id,
            &[raw[0], raw[1], 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF],
        ));
    }
    f.sort_by_key(|f| f.time_us);
    let imp = decode(&to_candump(&f, "can0"), &opts);
    assert!(only_cycle(&imp)
        .iter()
        .all(|s| (s.rear_draft_kn + 12.34).abs() < 1e-9));
    // a unit the column cannot take, and a name the DBC lacks
    let wrong = J1939_DBC.replace(
        "\"m/s\" Vector__XXX\n SG_ GroundBasedMachineDistance",
        "\"mph\" Vector__XXX\n SG_ GroundBasedMachineDistance",
    );
    let err = dbc::load(Path::new("t.dbc"), &wrong, &[])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("column 'ground_speed_kmh'") && err.contains("unit 'mph'"),
        "{err}"
    );
    let err = dbc::load(
        Path::new("t.dbc"),
        J1939_DBC,
        &[(Column::PtoSpeed, "Nope".into())],
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.starts_with("t.dbc: row 0, column 'pto_speed_rpm': value 'Nope'"),
        "{err}"
    );
}

// ---------- the example log and the CLI ----------

fn example_log() -> PathBuf {
    cycles_dir().join("examples/seed_drill.candump.log")
}

#[test]
fn the_example_log_is_the_encoders_and_decodes() {
    let text = std::fs::read_to_string(example_log()).unwrap();
    let made = to_candump(&frames(&EncodeOptions::default()), "can0");
    assert!(
        text == made,
        "cycles/examples/seed_drill.candump.log differs: run `tractor-sweep cycles to-can \
         cycles/seed_drill.csv --out cycles/examples/seed_drill.candump.log`"
    );
    assert!(text.len() < 250_000, "{} bytes", text.len());
    let imp = decode(&text, &ImportOptions::default());
    assert_reproduces(only_cycle(&imp), &seed_drill().samples);
    // one line as the candump format has it
    assert_eq!(
        candump_line(
            &Frame::extended(1_700_000_000_000_001, 0x18FEF100, &[0, 0x11]),
            "can0"
        ),
        "(1700000000.000001) can0 18FEF100#0011"
    );
}

#[test]
fn cli_from_can_writes_cycle_and_template_and_checks_them() {
    let exe = env!("CARGO_BIN_EXE_tractor-sweep");
    let dir = std::env::temp_dir().join(format!("ts-can-{}", std::process::id()));
    let run = |extra: &[&str]| {
        std::process::Command::new(exe)
            .args(["cycles", "from-can"])
            .arg(example_log())
            .arg("--out")
            .arg(&dir)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for key in [
        "SPN 190 (EEC1, PGN 61444)",
        "wrote",
        "template",
        "check (as `cycles info`)",
        "reference mix",
    ] {
        assert!(text.contains(key), "{key}: {text}");
    }
    let rec = load(&dir.join("seed_drill.csv")).unwrap();
    assert_reproduces(&rec.samples, &seed_drill().samples);
    assert_eq!(rec.meta.operation, "seed_drill");
    // a second run keeps an edited sidecar
    std::fs::write(
        dir.join("seed_drill.toml"),
        std::fs::read(cycles_dir().join("seed_drill.toml")).unwrap(),
    )
    .unwrap();
    let out = run(&["--split-on-hitch", "--name", "sd"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("sd_01.csv").exists() && dir.join("sd_01.toml").exists());
    let out = run(&[]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("kept"));
    assert_eq!(
        load(&dir.join("seed_drill.csv"))
            .unwrap()
            .meta
            .cone_index_kpa,
        450.0
    );
    // refusals name what is wrong
    let out = run(&["--source-address", "61444=zz"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected PGN=SA"));
    let out = run(&["--signal", "rear_draft_kn=X"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--signal needs --dbc"));
    // the loader's refusal names --limit, which relaxes it into the new sidecar
    let out = run(&["--to", "6", "--name", "short"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(
            "below the limit duration_s_min = 10 s; `--limit duration_s_min=…` relaxes it"
        ),
        "{err}"
    );
    assert!(!dir.join("short.csv").exists());
    let out = run(&[
        "--to",
        "6",
        "--name",
        "short",
        "--limit",
        "duration_s_min=2",
        "--limit",
        "length_m_min=1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = load(&dir.join("short.csv")).unwrap();
    assert_eq!(
        rec.relaxed_limits(),
        [
            "duration_s_min = 2 s (default 10 s)",
            "length_m_min = 1 m (default 10 m)"
        ]
    );
    let table = rec.meta.import.unwrap();
    assert_eq!(
        table["engine_torque"].as_str().unwrap().split(':').next(),
        Some("net")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------- issue 23: what users' real logs need ----------

fn options(f: impl FnOnce(&mut ImportOptions)) -> ImportOptions {
    let mut o = ImportOptions::default();
    f(&mut o);
    o
}

fn pgn_of(f: &Frame) -> u32 {
    tractor_sweep::cycle::can::j1939::parse_id(f.id).pgn
}

/// Sample k's time on the bus.
fn sample_k(f: &Frame) -> i64 {
    (f.time_us - encode::sample_time_us(&EncodeOptions::default(), 0)).div_euclid(TICK_US)
}

#[test]
fn engine_torque_is_net_of_the_nominal_friction() {
    // 15 % friction at every speed: SPN 513 = net + 15, SPN 514 = 15.
    let o = EncodeOptions {
        friction: Some(encode::Friction {
            idle_pct: 15.0,
            per_1000_rpm_pct: 0.0,
        }),
        ..Default::default()
    };
    let text = to_candump(&frames(&o), "can0");
    let net = decode(&text, &ImportOptions::default());
    assert_reproduces(only_cycle(&net), &seed_drill().samples);
    assert_eq!(
        report_of(&net, Column::EngineFriction).valid,
        seed_drill().samples.len()
    );
    let ind = decode(&text, &options(|o| o.engine_torque = TorqueMode::Indicated));
    for (i, n) in only_cycle(&ind).iter().zip(only_cycle(&net)) {
        assert!((i.engine_torque_pct - (n.engine_torque_pct + 15.0).min(110.0)).abs() < 1e-9);
    }
    let power = |s: &[Sample]| -> f64 {
        s.iter()
            .map(|x| x.engine_ref_torque_nm * x.engine_torque_pct / 100.0 * x.engine_speed_rpm)
            .sum()
    };
    let over = power(only_cycle(&ind)) / power(only_cycle(&net));
    assert!(over > 1.2, "indicated torque over-loads by {over}");
    // a log without EEC3 (the example log's form before): refused naming
    // SPN 514 and the flag; with the flag it imports as it did
    let old = to_candump(
        &frames(&EncodeOptions {
            friction: None,
            ..Default::default()
        }),
        "can0",
    );
    let err = refusal(&old, &ImportOptions::default());
    assert!(
        err.contains("engine_friction_pct: SPN 514 (EEC3, PGN 65247): no message")
            && err.contains("--engine-torque indicated"),
        "{err}"
    );
    let imp = decode(&old, &options(|o| o.engine_torque = TorqueMode::Indicated));
    assert_reproduces(only_cycle(&imp), &seed_drill().samples);
    let table = import_record(&imp.report, &imp.cycles[0], &Default::default(), "x.log");
    assert!(
        table.contains("engine_torque = \"net: SPN 513 − SPN 514"),
        "{table}"
    );
}

#[test]
fn the_clock_waits_only_for_required_signals() {
    // EC1 only from 30 s on, altitude only from 20 s on: nothing is cut.
    let o = EncodeOptions::default();
    let f: Vec<Frame> = frames(&o)
        .into_iter()
        .filter(|f| {
            let tp = matches!(pgn_of(f), PGN_TP_CM | PGN_TP_DT);
            let vds = pgn_of(f) == 65256;
            !(tp && sample_k(f) < 300 || vds && sample_k(f) < 200)
        })
        .collect();
    let imp = decode(&to_candump(&f, "can0"), &ImportOptions::default());
    let got = only_cycle(&imp);
    let want = &seed_drill().samples;
    assert_eq!(got.len(), want.len());
    assert!(got.iter().all(|s| s.engine_ref_torque_nm == 600.0));
    // without VDS at the start the ticks fall before its frames: each holds
    // the altitude of the sample before
    let strip = |s: &[Sample]| -> Vec<Sample> {
        s.iter()
            .map(|x| Sample {
                altitude_m: 0.0,
                ..*x
            })
            .collect()
    };
    assert_reproduces(&strip(got), &strip(want));
    for k in 201..want.len() {
        assert!((got[k].altitude_m - want[k - 1].altitude_m).abs() <= tolerance("altitude_m"));
    }
    assert!(got[..200]
        .iter()
        .all(|s| s.altitude_m == got[200].altitude_m));
    let text = imp.report.to_string();
    for key in [
        "engine_ref_torque_nm: first valid value at 30.",
        "(a constant of the engine, used from the start)",
        "altitude_m: first valid value at 20.5 s; 0.5–20.5 s written as",
        "gap: 0.0–0.5 s (0.5 s) cut (start): waiting for engine_speed_rpm (first at 0.500 s)",
    ] {
        assert!(text.contains(key), "{key}: {text}");
    }
}

#[test]
fn each_signal_comes_from_the_sender_with_most_valid_values() {
    // 0x01 sends EEC1 at 100 Hz, all "not available": more messages, no value.
    let mut f = frames(&EncodeOptions::default());
    let t0 = f[0].time_us;
    for k in 0..5_300 {
        let d = [0xFF; 8];
        f.push(Frame::extended(
            t0 + k * 10_000,
            id_for(3, PGN_EEC1, 0x01, 0xFF),
            &d,
        ));
    }
    f.sort_by_key(|f| f.time_us);
    let imp = decode(&to_candump(&f, "can0"), &ImportOptions::default());
    // the log runs on 1 s: the last values are held for their staleness limit
    let got = only_cycle(&imp);
    let n = seed_drill().samples.len();
    assert!((n..=n + 6).contains(&got.len()), "{}", got.len());
    assert_reproduces(&got[..n], &seed_drill().samples);
    let r = report_of(&imp, Column::EngineSpeed);
    assert_eq!((r.source_address, r.valid), (Some(ENGINE_SA), 2 * n));
    assert_eq!(
        r.other_sources,
        vec![OtherSender {
            name: "0x01".into(),
            frames: 5_300,
            valid: 0
        }]
    );
}

#[test]
fn a_second_channel_is_another_sender_and_channel_picks_one() {
    // can1 carries a second engine at 1000 rpm with the same addresses.
    let f = frames(&EncodeOptions::default());
    let second: Vec<Sample> = seed_drill()
        .samples
        .iter()
        .map(|s| Sample {
            engine_speed_rpm: 1000.0,
            ..*s
        })
        .collect();
    let g = encode::encode(&second[..300], &EncodeOptions::default());
    let mut lines: Vec<(i64, String)> = f
        .iter()
        .map(|x| (x.time_us, candump_line(x, "can0")))
        .chain(g.iter().map(|x| (x.time_us + 3, candump_line(x, "can1"))))
        .collect();
    lines.sort();
    let text: String = lines.into_iter().map(|l| l.1 + "\n").collect();
    let imp = decode(&text, &ImportOptions::default());
    assert_reproduces(only_cycle(&imp), &seed_drill().samples);
    let r = report_of(&imp, Column::EngineSpeed);
    assert_eq!(r.sender.as_deref(), Some("can0/0x00"));
    assert_eq!(r.other_sources[0].name, "can1/0x00");
    assert!(imp.report.to_string().contains("channels: can0, can1"));
    let one = decode(&text, &options(|o| o.channel = Some("can1".into())));
    let got = only_cycle(&one);
    assert!(got.iter().all(|s| s.engine_speed_rpm == 1000.0));
    // the last values are held for their staleness limit (0.55 s)
    assert!((300..=306).contains(&got.len()), "{}", got.len());
    assert_eq!(one.report.other_channel_frames, f.len());
    let err = refusal(&text, &options(|o| o.channel = Some("can7".into())));
    assert!(
        err.contains("--channel can7: no frame on this channel; the log has can0, can1"),
        "{err}"
    );
    // ASC channels by number
    let asc = to_asc(&f, false);
    let two = asc.replace(" 1  CF00400x", " 2  CF00400x");
    let err = refusal(&two, &options(|o| o.channel = Some("2".into())));
    assert!(err.contains("required signal missing"), "{err}");
}

/// Frames of `pgn` from sample `a` to `b` (exclusive) say "not available".
fn not_available(f: &mut [Frame], pgn: u32, a: i64, b: i64) {
    for fr in f.iter_mut().filter(|x| pgn_of(x) == pgn) {
        if (a..b).contains(&sample_k(fr)) {
            fr.data = [0xFF; 8];
        }
    }
}

#[test]
fn a_stale_value_is_a_gap_split_bridged_or_refused() {
    // The PTO says "not available" for 20 s (samples 150..350) while it runs.
    let mut f = frames(&EncodeOptions::default());
    not_available(&mut f, 0xFE43, 150, 350);
    let text = to_candump(&f, "can0");
    let want = &seed_drill().samples;
    assert!(want[150..350].iter().any(|s| s.pto_speed_rpm > 100.0));
    let imp = decode(&text, &ImportOptions::default());
    assert_eq!(imp.cycles.len(), 2);
    assert_eq!(imp.cycles[0].name, "test_01");
    assert_reproduces(&imp.cycles[0].samples, &rebased(&want[..155]));
    let gap = imp
        .report
        .gaps
        .iter()
        .find(|g| g.action == GapAction::Split)
        .unwrap();
    // the last PTO value at 15.402 s goes stale 0.55 s later
    assert!(
        (gap.from_s - 16.01).abs() < 0.051 && (gap.to_s - 35.51).abs() < 0.051,
        "{gap:?}"
    );
    assert!(
        gap.why.contains("pto_speed_rpm (last at 15.4 s)"),
        "{}",
        gap.why
    );
    // refused when every gap must be bridged, naming the times and the fix
    let bridge = |s: f64| {
        options(|o| {
            o.gaps = GapRules {
                mode: GapMode::Bridge,
                max_bridge_s: s,
            }
        })
    };
    let err = refusal(&text, &bridge(2.0));
    assert!(
        err.contains("a gap of 19.5 s from 16.0 s to 35.5 s")
            && err.contains("--gaps split")
            && err.contains("--max-bridge of at least 19.5 s"),
        "{err}"
    );
    // bridged: the PTO runs on between the values either side, and the sidecar says so
    let imp = decode(&text, &bridge(30.0));
    let got = only_cycle(&imp);
    assert_eq!(got.len(), want.len());
    let k = 250;
    let (a, b) = (got[155].pto_speed_rpm, got[350].pto_speed_rpm);
    assert!(got[k].pto_speed_rpm > a.min(b) - 1e-9 && got[k].pto_speed_rpm < a.max(b) + 1e-9);
    assert_reproduces(&got[..155], &want[..155]);
    let table = import_record(&imp.report, &imp.cycles[0], &bridge(30.0), "test.log");
    assert!(
        table.contains("bridged = [\n  \"16.0–35.5 s (19.5 s) bridged"),
        "{table}"
    );
    // --stale: a tighter limit finds the 0.1 s steps of the GBSD fine
    let tight = decode(&text, &options(|o| o.stale_s = Some(0.15)));
    assert_eq!(tight.cycles.len(), 2);
}

fn rebased(s: &[Sample]) -> Vec<Sample> {
    tractor_sweep::cycle::gaps::rebase(s)
}

#[test]
fn a_short_dropout_is_bridged_distance_and_speed_interpolated() {
    // GBSD (speed and distance) missing for 1.5 s: bridged by default.
    let mut f = frames(&EncodeOptions::default());
    f.retain(|x| !(pgn_of(x) == PGN_GROUND_SPEED && (200..215).contains(&sample_k(x))));
    let imp = decode(&to_candump(&f, "can0"), &ImportOptions::default());
    let got = only_cycle(&imp);
    let want = &seed_drill().samples;
    assert_eq!(got.len(), want.len());
    let bridged: Vec<_> = imp
        .report
        .gaps
        .iter()
        .filter(|g| g.action == GapAction::Bridged)
        .collect();
    assert_eq!(bridged.len(), 1, "{:?}", imp.report.gaps);
    let (a, b) = (got[204].distance_m, got[215].distance_m);
    for (k, s) in got.iter().enumerate().take(215).skip(205) {
        let expect = a + (b - a) * (k - 204) as f64 / 11.0;
        assert!((s.distance_m - expect).abs() < 0.002, "sample {k}");
    }
    assert_reproduces(&got[215..], &want[215..]);
    assert_eq!(imp.cycles[0].bridged.len(), 1);
}

#[test]
fn no_log_crashes_or_allocates_from_its_timestamps() {
    let f = frames(&EncodeOptions::default());
    let text = to_candump(&f, "can0");
    // the log resumes after 10^7 s: split, the second part too short
    let later: Vec<Frame> = f
        .iter()
        .take(200)
        .map(|x| Frame {
            time_us: x.time_us + 10_000_000_000_000,
            ..*x
        })
        .collect();
    let joined = format!("{text}{}", to_candump(&later, "can0"));
    let start = std::time::Instant::now();
    let imp = decode(&joined, &ImportOptions::default());
    assert_eq!(imp.cycles.len(), 1);
    assert!(imp
        .report
        .to_string()
        .contains("too short for a cycle, left out"));
    let err = refusal(&joined, &options(|o| o.gaps.mode = GapMode::Bridge));
    // the gap runs from the end of the first part (within a second or two of the
    // cycle's end) to the resumed log, within its first second 10^7 s later
    let num = |after: &str| -> f64 {
        let rest = &err[err.find(after).expect(after) + after.len()..];
        rest[..rest.find(' ').unwrap()].parse().unwrap()
    };
    let (gap, from, to) = (num("a gap of "), num(" s from "), num(" s to "));
    let end = seed_drill().duration_s();
    assert!(from > end && from < end + 2.0, "{err}");
    assert!((1e7..1e7 + 1.0).contains(&to), "{err}");
    assert!(
        (gap - (to - from)).abs() < 0.06 && err.contains("--gaps split"),
        "{err}"
    );
    // one stray frame with a 12-digit timestamp at the end: cut, said
    let stray = format!("{text}(999999999999.000000) can0 0CF00400#FFFFFFFFFFFFFFFF\n");
    let imp = decode(&stray, &ImportOptions::default());
    let got = only_cycle(&imp);
    let n = seed_drill().samples.len();
    assert!((n..=n + 6).contains(&got.len()), "{}", got.len());
    assert_reproduces(&got[..n], &seed_drill().samples);
    assert!(imp
        .report
        .gaps
        .iter()
        .any(|g| g.action == GapAction::CutEnd));
    // … in the middle: refused naming both lines
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(100, "(999999999999.000000) can0 0CF00400#FFFFFFFFFFFFFFFF");
    let err = refusal(&(lines.join("\n") + "\n"), &ImportOptions::default());
    assert!(
        err.contains("row 102") && err.contains("from line 101") && err.contains("stray"),
        "{err}"
    );
    // ASC relative times that add up past the range: a line error, not a panic
    let mut asc = "base hex  timestamps relative\n".to_string();
    for _ in 0..20 {
        asc += "999999999999.0 1  CF00400x  Rx   d 8 00 00 00 00 00 00 00 00\n";
    }
    let err = refusal(&asc, &ImportOptions::default());
    assert!(err.contains("relative times add up"), "{err}");
    assert!(start.elapsed().as_secs() < 10);
}

#[test]
fn a_dbc_field_out_of_range_is_refused_with_file_and_line() {
    for start in ["4294967290", "4294967320"] {
        let bad = J1939_DBC.replace(
            "SG_ EngSpeed : 24|16",
            &format!("SG_ EngSpeed : {start}|16"),
        );
        let err = dbc::load(Path::new("t.dbc"), &bad, &[])
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("t.dbc: row 10, column 'engine_speed_rpm'")
                && err.contains(&format!(
                    "start bit {start} with 16 bits lies outside the message's 8 bytes"
                )),
            "{err}"
        );
    }
}

#[test]
fn a_dbc_with_bare_pgn_ids_is_mapped_and_says_so() {
    // public agricultural DBCs write "BO_ 61444 EEC1" (the PGN) or the PGN
    // with the extended flag: both are the PGN
    let bare = J1939_DBC
        .replace("BO_ 2364540158 EEC1", "BO_ 61444 EEC1")
        .replace(
            "BO_ 2566841342 EC1",
            &format!("BO_ {} EC1", 0x8000_0000u32 | 65251),
        );
    let opts = dbc_options(&bare, &[]);
    let notes = &opts.dbc.as_ref().unwrap().notes;
    assert_eq!(notes.len(), 2, "{notes:?}");
    assert!(notes[0].contains("id 61444 is a bare PGN"), "{notes:?}");
    let text = to_candump(&frames(&EncodeOptions::default()), "can0");
    let with_ids = decode(&text, &dbc_options(J1939_DBC, &[]));
    assert_eq!(decode(&text, &opts).cycles, with_ids.cycles);
    let neither = J1939_DBC.replace("BO_ 2364540158 EEC1", "BO_ 61202 EEC1");
    let err = dbc::load(Path::new("t.dbc"), &neither, &[])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("row 10") && err.contains("neither a 29-bit J1939 id"),
        "{err}"
    );
}

/// candump's display format of a frame with `stamp` in front.
fn display_line(f: &Frame, stamp: &str) -> String {
    let bytes: Vec<String> = f.data().iter().map(|b| format!("{b:02X}")).collect();
    format!(
        "{stamp}  can0  {:08X}   [{}]  {}",
        f.id,
        f.len,
        bytes.join(" ")
    )
}

#[test]
fn candumps_display_format_with_every_kind_of_timestamp() {
    let f = frames(&EncodeOptions::default());
    let t0 = f[0].time_us;
    type Stamp<'a> = Box<dyn Fn(usize, &Frame) -> String + 'a>;
    let forms: [(&str, Stamp); 4] = [
        (
            "-ta",
            Box::new(|_, x| format!("({})", log::format_us(x.time_us))),
        ),
        (
            "-tz",
            Box::new(|_, x| format!("({})", log::format_us(x.time_us - t0))),
        ),
        (
            "-td",
            Box::new(|k, x| {
                let prev = if k == 0 { x.time_us } else { f[k - 1].time_us };
                format!("({})", log::format_us(x.time_us - prev))
            }),
        ),
        (
            "-tA",
            Box::new(|_, x| {
                // 1700000000 s is 2023-11-14 22:13:20 UTC
                let us = x.time_us - 1_700_000_000_000_000 + 20_000_000;
                let (s, frac) = (us / 1_000_000, us % 1_000_000);
                format!("(2023-11-14 22:{:02}:{:02}.{frac:06})", 13 + s / 60, s % 60)
            }),
        ),
    ];
    for (flag, stamp) in &forms {
        let text: String = f
            .iter()
            .enumerate()
            .map(|(k, x)| display_line(x, &stamp(k, x)) + "\n")
            .collect();
        let imp = import(Path::new("t.log"), &text, "t", &ImportOptions::default())
            .unwrap_or_else(|e| panic!("{flag}: {e}"));
        assert_reproduces(only_cycle(&imp), &seed_drill().samples);
        assert_eq!(imp.report.format, log::LogFormat::CandumpDisplay, "{flag}");
        if *flag == "-td" {
            assert!(imp.report.log_stats.time_form.contains("-td"));
        }
    }
    // without timestamps there is no clock: refused with the way to record one
    let bare: String = f
        .iter()
        .take(50)
        .map(|x| display_line(x, "") + "\n")
        .collect();
    let err = refusal(&bare, &ImportOptions::default());
    assert!(
        err.contains("row 1") && err.contains("candump -ta"),
        "{err}"
    );
}

#[test]
fn vector_hex_dlcs_and_transmit_requests() {
    let f = frames(&EncodeOptions::default());
    let asc = to_asc(&f, false);
    // DLC 13 ('D') on classical CAN: 8 bytes; every frame also as a TxRq line
    let mut out = String::new();
    for l in asc.lines() {
        if l.contains(" Rx   d 8 ") {
            out += &(l.replace(" Rx   d 8 ", " TxRq d 8 ") + "\n");
            out += &(l.replace(" Rx   d 8 ", " Rx   d D ") + "\n");
        } else {
            out += &(l.to_string() + "\n");
        }
    }
    let imp = decode(&out, &ImportOptions::default());
    assert_reproduces(only_cycle(&imp), &seed_drill().samples);
    assert_eq!(
        imp.report.log_stats.tx_requests,
        imp.report.log_stats.frames
    );
    // a DLC of 4 with 8 bytes listed is refused naming the line, not cut
    let bad = asc.replacen(" Rx   d 8 ", " Rx   d 4 ", 1);
    let err = refusal(&bad, &ImportOptions::default());
    assert!(
        err.contains("DLC 4 means 4 data bytes but the line lists 8") && err.contains("--lenient"),
        "{err}"
    );
}

#[test]
fn a_failed_import_leaves_no_files() {
    let exe = env!("CARGO_BIN_EXE_tractor-sweep");
    let dir = std::env::temp_dir().join(format!("ts-can-fail-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.log");
    std::fs::write(&bad, "(1.0) can0 18FEF1#00\n").unwrap();
    let out_dir = dir.join("out");
    let out = std::process::Command::new(exe)
        .args(["cycles", "from-can"])
        .arg(example_log())
        .arg(&bad)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.log: row 1, column 'id'") && err.contains("--lenient"),
        "{err}"
    );
    assert!(!out_dir.exists(), "a failed import wrote files");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn memory_is_bounded_by_the_output_not_the_log() {
    // 30 minutes of log (7.5 MB, 150 000 frames): the import's peak
    // resident memory, check included, stays within 25 MB (the 50 MB per
    // hour of the target; BENCHMARKS.md has the 10-hour figure).
    let samples = encode::repeat(&seed_drill().samples, 0.5);
    let text = to_candump(&encode::encode(&samples, &EncodeOptions::default()), "can0");
    let dir = std::env::temp_dir().join(format!("ts-can-rss-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("half_hour.log");
    std::fs::write(&log, &text).unwrap();
    drop(text);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tractor-sweep"))
        .args(["cycles", "from-can"])
        .arg(&log)
        .arg("--out")
        .arg(dir.join("out"))
        .env("TRACTOR_SWEEP_PEAK_RSS", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let kb: f64 = err
        .lines()
        .find_map(|l| {
            l.strip_prefix("peak RSS: ")?
                .strip_suffix(" kB")?
                .parse()
                .ok()
        })
        .unwrap_or_else(|| panic!("no peak RSS in {err}"));
    let rss_mb = kb / 1024.0;
    assert!(
        rss_mb < 25.0,
        "peak RSS {rss_mb:.1} MB for 30 minutes of log"
    );
    let rec = load(&dir.join("out/half_hour.csv")).unwrap();
    assert_eq!(rec.samples.len(), 18_000);
    std::fs::remove_dir_all(&dir).unwrap();
}
