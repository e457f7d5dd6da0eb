//! Load cycles (docs/model.md §5): the importer refuses bad input and names the
//! file, row, column and value; the synthesized reference cycles match the
//! tables, are byte-stable and committed; preprocessing recovers the loads the
//! synthesizer put in.

use std::path::PathBuf;
use std::sync::OnceLock;
use tractor_sweep::cycle::preprocess::{sample_loads, PreprocessParams};
use tractor_sweep::cycle::recording::COLUMNS;
use tractor_sweep::cycle::reference::REFERENCE_FILES;
use tractor_sweep::cycle::stats::{time_weights, weighted_mean};
use tractor_sweep::cycle::synth::{
    recording_files, synthesize, OpKind, Operation, Synthesized, ENGINE_RATED_W, REFERENCE_SEED,
};
use tractor_sweep::cycle::{
    load, load_from_str, preprocess, reference_demands, reference_recordings, Recording,
};
use tractor_sweep::params::{SimParams, Tractor};
use tractor_sweep::Error;

fn synthesized() -> &'static Vec<(Operation, Synthesized)> {
    static S: OnceLock<Vec<(Operation, Synthesized)>> = OnceLock::new();
    S.get_or_init(|| {
        Operation::ALL
            .iter()
            .map(|&op| (op, synthesize(op, REFERENCE_SEED)))
            .collect()
    })
}

fn cycles_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/cycles"))
}

// ---------- importer: one refusal per kind of bad input ----------

const SIDECAR: &str = "operation = \"test_op\"\ndescription = \"a test\"\nwidth_m = 3.0\ncone_index_kpa = 900.0\ntime_share = 0.5\nsource = \"hand-written\"\n";

/// A valid 121-row cycle (12 s, 33 m); `edit(row, column)` may replace a cell
/// (row 1-based).
fn cycle_csv(edit: impl Fn(usize, &str) -> Option<String>) -> String {
    let mut s = COLUMNS.join(",") + "\n";
    for row in 1..=121 {
        let k = (row - 1) as f64;
        let cells = [
            format!("{:.1}", 0.1 * k),
            "1900.0".into(),
            "600".into(),
            "55.000".into(),
            "10.0000".into(),
            "10.8000".into(),
            format!("{:.3}", 0.278 * k),
            "17.0000".into(),
            "0.0".into(),
            "1".into(),
            "300.000".into(),
        ];
        let line: Vec<String> = COLUMNS
            .iter()
            .zip(cells)
            .map(|(c, v)| edit(row, c).unwrap_or(v))
            .collect();
        s += &line.join(",");
        s += "\n";
    }
    s
}

fn refusal(csv: &str, toml: &str) -> String {
    match load_from_str("bad_cycle.csv", csv, toml) {
        Ok(_) => panic!("accepted a bad cycle"),
        Err(e) => {
            assert!(matches!(e, Error::Input { .. }), "{e:?}");
            e.to_string()
        }
    }
}

/// The message names the file, the row, the column and the value.
fn assert_names(msg: &str, file: &str, row: usize, column: &str, value: &str) {
    for part in [
        file.to_string(),
        format!("row {row}"),
        format!("'{column}'"),
        format!("'{value}'"),
    ] {
        assert!(msg.contains(&part), "'{msg}' does not name {part}");
    }
}

fn cell(
    row: usize,
    column: &'static str,
    value: &'static str,
) -> impl Fn(usize, &str) -> Option<String> {
    move |r, c| (r == row && c == column).then(|| value.to_string())
}

#[test]
fn a_valid_cycle_reads() {
    let rec = load_from_str("ok.csv", &cycle_csv(|_, _| None), SIDECAR).unwrap();
    assert_eq!(rec.samples.len(), 121);
    assert_eq!(rec.meta.operation, "test_op");
}

#[test]
fn refuses_a_missing_column() {
    let csv = cycle_csv(|_, _| None).replacen("rear_draft_kn", "draft", 1);
    let msg = refusal(&csv, SIDECAR);
    let header = csv.lines().next().unwrap();
    assert_names(&msg, "bad_cycle.csv", 0, "rear_draft_kn", header);
}

#[test]
fn refuses_a_non_numeric_value() {
    let msg = refusal(&cycle_csv(cell(3, "ground_speed_kmh", "fast")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 3, "ground_speed_kmh", "fast");
}

#[test]
fn refuses_nan_and_infinity() {
    let msg = refusal(&cycle_csv(cell(2, "altitude_m", "NaN")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 2, "altitude_m", "NaN");
    let msg = refusal(&cycle_csv(cell(4, "engine_speed_rpm", "inf")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 4, "engine_speed_rpm", "inf");
}

#[test]
fn refuses_time_not_increasing() {
    let msg = refusal(&cycle_csv(cell(3, "time_s", "0.1")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 3, "time_s", "0.1");
}

#[test]
fn refuses_distance_decreasing() {
    let msg = refusal(&cycle_csv(cell(4, "distance_m", "0.100")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 4, "distance_m", "0.100");
}

#[test]
fn refuses_speed_out_of_range() {
    let msg = refusal(&cycle_csv(cell(2, "wheel_speed_kmh", "75.0")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 2, "wheel_speed_kmh", "75.0");
    let msg = refusal(&cycle_csv(cell(5, "ground_speed_kmh", "-1.0")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 5, "ground_speed_kmh", "-1.0");
}

#[test]
fn refuses_draft_out_of_range() {
    let msg = refusal(&cycle_csv(cell(1, "rear_draft_kn", "250.0")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 1, "rear_draft_kn", "250.0");
}

#[test]
fn refuses_torque_out_of_range() {
    let msg = refusal(&cycle_csv(cell(2, "engine_torque_pct", "120.5")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 2, "engine_torque_pct", "120.5");
}

#[test]
fn refuses_other_implausible_values() {
    let msg = refusal(&cycle_csv(cell(3, "hitch_in_work", "0.5")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 3, "hitch_in_work", "0.5");
    let msg = refusal(&cycle_csv(cell(2, "pto_speed_rpm", "-540")), SIDECAR);
    assert_names(&msg, "bad_cycle.csv", 2, "pto_speed_rpm", "-540");
}

#[test]
fn refuses_bad_sidecar_fields() {
    let csv = cycle_csv(|_, _| None);
    let msg = refusal(&csv, &SIDECAR.replace("width_m = 3.0", "width_m = 0.0"));
    assert_names(&msg, "bad_cycle.toml", 3, "width_m", "0");
    let msg = refusal(
        &csv,
        &SIDECAR.replace("cone_index_kpa = 900.0", "cone_index_kpa = -5.0"),
    );
    assert_names(&msg, "bad_cycle.toml", 4, "cone_index_kpa", "-5");
    let msg = refusal(
        &csv,
        &SIDECAR.replace("time_share = 0.5", "time_share = 1.5"),
    );
    assert_names(&msg, "bad_cycle.toml", 5, "time_share", "1.5");
    let msg = refusal(&csv, &format!("{SIDECAR}trailer_mass_kg = -1.0\n"));
    assert_names(&msg, "bad_cycle.toml", 7, "trailer_mass_kg", "-1");
    // a misspelt or missing field is refused too, naming the line
    let msg = refusal(&csv, &SIDECAR.replace("width_m", "widht_m"));
    assert!(
        msg.contains("bad_cycle.toml") && msg.contains("widht_m"),
        "{msg}"
    );
    let msg = refusal(&csv, &SIDECAR.replace("time_share = 0.5\n", ""));
    assert!(msg.contains("time_share"), "{msg}");
}

#[test]
fn load_finds_the_sidecar_and_names_a_missing_one() {
    let dir = std::env::temp_dir().join(format!("ts-cycles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("my_field.csv");
    std::fs::write(&csv, cycle_csv(|_, _| None)).unwrap();
    let err = load(&csv).unwrap_err().to_string();
    assert!(err.contains("my_field.toml"), "{err}");
    std::fs::write(dir.join("my_field.toml"), SIDECAR).unwrap();
    let rec = load(&csv).unwrap();
    assert_eq!(rec.csv_file, csv);
    // an error in the file names its path
    std::fs::write(&csv, cycle_csv(cell(2, "rear_draft_kn", "x"))).unwrap();
    let err = load(&csv).unwrap_err().to_string();
    assert!(
        err.contains(&csv.display().to_string()) && err.contains("row 2"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------- synthesizer: the tables of docs/model.md §5 ----------

fn in_work_mean(rec: &Recording, x: &[f64]) -> f64 {
    let t: Vec<f64> = rec.samples.iter().map(|s| s.time_s).collect();
    weighted_mean(&time_weights(&t), x, |i| rec.samples[i].hitch_in_work)
}

fn in_work_share(rec: &Recording) -> f64 {
    let t: Vec<f64> = rec.samples.iter().map(|s| s.time_s).collect();
    let w = time_weights(&t);
    (0..t.len())
        .filter(|&i| rec.samples[i].hitch_in_work)
        .fold(0.0, |acc, i| acc + w[i])
        / rec.duration_s()
}

#[test]
fn synthesized_cycles_match_the_tables() {
    for (op, s) in synthesized() {
        let spec = op.spec();
        let rec = &s.recording;
        let key = spec.key;
        assert_eq!(rec.meta.operation, key);
        assert_eq!(rec.meta.width_m, spec.width_m);
        let d = rec.distance_m();
        assert!((d / spec.distance_m - 1.0).abs() < 0.01, "{key}: {d} m");
        let v = d / rec.duration_s() * 3.6;
        assert!(
            (v / spec.mean_speed_kmh - 1.0).abs() < 0.02,
            "{key}: {v} km/h"
        );
        // 10 Hz, starting and ending at rest
        for w in rec.samples.windows(2) {
            assert!((w[1].time_s - w[0].time_s - 0.1).abs() < 1e-9);
        }
        assert_eq!(rec.samples[0].ground_speed_kmh, 0.0);
        assert_eq!(rec.samples.last().unwrap().ground_speed_kmh, 0.0);
        // every engine signal within the recorded tractor's 104 kW
        for (i, x) in rec.samples.iter().enumerate() {
            let p = x.engine_ref_torque_nm * x.engine_torque_pct / 100.0
                * x.engine_speed_rpm
                * std::f64::consts::PI
                / 30.0;
            assert!(p <= ENGINE_RATED_W, "{key} row {}: {p} W", i + 1);
        }
        match &spec.kind {
            OpKind::Field(f) => {
                let share = in_work_share(rec);
                assert!(
                    (share - f.in_work_share).abs() < 0.02,
                    "{key}: in work {share}"
                );
                let draft = in_work_mean(rec, &s.truth_draft_n);
                assert!(
                    (draft / (f.draft_kn * 1e3) - 1.0).abs() < 0.02,
                    "{key}: {draft} N"
                );
                // the recorded draft column is the truth
                let col: Vec<f64> = rec.samples.iter().map(|x| x.rear_draft_kn * 1e3).collect();
                assert!((in_work_mean(rec, &col) - draft).abs() < 1.0);
                // the fluctuation of the spec about the level in the passes (the
                // median; the mean has the start from rest in it): one path over a
                // few correlation lengths, so its spread is the spec's within a wide band
                let mut in_pass: Vec<f64> = (0..rec.samples.len())
                    .filter(|&i| rec.samples[i].hitch_in_work)
                    .map(|i| s.truth_draft_n[i])
                    .collect();
                in_pass.sort_by(f64::total_cmp);
                let median = in_pass[in_pass.len() / 2];
                let max = in_pass[in_pass.len() - 1];
                let cv = f.draft_var.cv;
                let q = |p: f64| in_pass[(p * (in_pass.len() - 1) as f64) as usize];
                // the interquartile range of a normal path is 1.35 σ
                let spread = (q(0.75) - q(0.25)) / (1.35 * median);
                assert!(
                    (median / draft - 1.0).abs() < 0.07,
                    "{key}: median {median}"
                );
                assert!(
                    spread > 0.5 * cv && spread < 1.5 * cv,
                    "{key}: spread {spread}, cv {cv}"
                );
                assert!(max >= median * (1.0 + 1.5 * cv), "{key}: peak {max}");
                let pto = in_work_mean(rec, &s.truth_pto_power_w);
                match f.pto {
                    Some((kw, rpm)) => {
                        assert!((pto / (kw * 1e3) - 1.0).abs() < 0.02, "{key}: PTO {pto} W");
                        let n = rec
                            .samples
                            .iter()
                            .map(|x| x.pto_speed_rpm)
                            .fold(0.0, f64::max);
                        assert_eq!(n, rpm, "{key}");
                    }
                    None => assert_eq!(pto, 0.0),
                }
                // PTO and draft only in work
                for (i, x) in rec.samples.iter().enumerate() {
                    if !x.hitch_in_work {
                        assert!(
                            x.pto_speed_rpm == 0.0 && x.rear_draft_kn == 0.0,
                            "{key} {i}"
                        );
                        assert_eq!(s.truth_pto_power_w[i], 0.0);
                    }
                }
                // headland turns lifted at ≈ 5 km/h, and a stop in the first one
                let turn: Vec<f64> = rec
                    .samples
                    .iter()
                    .filter(|x| !x.hitch_in_work && x.ground_speed_kmh > 0.5)
                    .map(|x| x.ground_speed_kmh)
                    .collect();
                let mean_turn = turn.iter().sum::<f64>() / turn.len() as f64;
                assert!(
                    (mean_turn - 5.0).abs() < 1.0,
                    "{key}: turns at {mean_turn} km/h"
                );
                let mid = &rec.samples[1..rec.samples.len() - 1];
                assert!(
                    mid.iter().any(|x| x.ground_speed_kmh == 0.0),
                    "{key}: no stop"
                );
                // in-work engine speed as set by the hand throttle
                for x in rec
                    .samples
                    .iter()
                    .filter(|x| x.hitch_in_work && x.ground_speed_kmh > 1.0)
                {
                    assert!(
                        (1800.0..=2100.0).contains(&x.engine_speed_rpm),
                        "{key}: {x:?}"
                    );
                }
            }
            OpKind::Road {
                trailer_mass_kg, ..
            } => {
                assert_eq!(rec.meta.trailer_mass_kg, Some(*trailer_mass_kg));
                assert!(rec
                    .samples
                    .iter()
                    .all(|x| !x.hitch_in_work && x.pto_speed_rpm == 0.0));
                // grades up to ±2 %
                let pp = PreprocessParams::default();
                let loads =
                    sample_loads(rec, &Tractor::default(), &SimParams::default(), &pp).unwrap();
                let max_grade = loads
                    .slope_rad
                    .iter()
                    .fold(0.0, |m: f64, t| m.max(t.tan().abs()));
                assert!(max_grade > 0.012 && max_grade <= 0.0201, "{max_grade}");
            }
        }
    }
}

#[test]
fn transport_slows_uphill_where_the_power_runs_out() {
    let (_, s) = &synthesized()[4];
    let rec = &s.recording;
    let loads = sample_loads(
        rec,
        &Tractor::default(),
        &SimParams::default(),
        &Default::default(),
    )
    .unwrap();
    let v_max = rec
        .samples
        .iter()
        .map(|x| x.ground_speed_kmh)
        .fold(0.0, f64::max);
    // somewhere uphill at cruise the engine is at its cap and the speed below the cruise speed
    let held = (0..rec.samples.len()).any(|i| {
        loads.slope_rad[i] > 0.01
            && loads.engine_power_w[i] > 98e3
            && rec.samples[i].ground_speed_kmh < v_max - 0.05
            && rec.samples[i].ground_speed_kmh > 0.8 * v_max
    });
    assert!(held);
}

#[test]
fn synthesizer_is_deterministic() {
    let a = recording_files(&synthesize(Operation::SeedDrill, 7).recording);
    let b = recording_files(&synthesize(Operation::SeedDrill, 7).recording);
    assert_eq!(a, b);
    let c = recording_files(&synthesize(Operation::SeedDrill, 8).recording);
    assert_ne!(a.0, c.0);
}

#[test]
fn committed_cycles_are_reproduced_byte_for_byte() {
    for (i, (op, s)) in synthesized().iter().enumerate() {
        let (csv, toml) = recording_files(&s.recording);
        let dir = cycles_dir();
        let file_csv = std::fs::read_to_string(dir.join(format!("{}.csv", op.key()))).unwrap();
        let file_toml = std::fs::read_to_string(dir.join(format!("{}.toml", op.key()))).unwrap();
        assert!(
            csv == file_csv,
            "cycles/{}.csv differs: run `tractor-sweep cycles synth`",
            op.key()
        );
        assert!(toml == file_toml, "cycles/{}.toml differs", op.key());
        // and the embedded copies are the committed files
        assert_eq!(REFERENCE_FILES[i].0, format!("{}.csv", op.key()));
        assert!(REFERENCE_FILES[i].1 == csv && REFERENCE_FILES[i].2 == toml);
    }
}

// ---------- round trip: preprocessing recovers the synthesizer's loads ----------

#[test]
fn preprocessing_recovers_draft_and_pto_power() {
    let (t, sim, pp) = (
        Tractor::default(),
        SimParams::default(),
        PreprocessParams::default(),
    );
    for (op, s) in synthesized() {
        let rec = &s.recording;
        let loads = sample_loads(rec, &t, &sim, &pp).unwrap();
        let key = op.key();
        match &op.spec().kind {
            OpKind::Field(f) => {
                let (d_true, d_rec) = (
                    in_work_mean(rec, &s.truth_draft_n),
                    in_work_mean(rec, &loads.draft_n),
                );
                assert!(
                    (d_rec / d_true - 1.0).abs() < 0.02,
                    "{key}: draft {d_rec} vs {d_true}"
                );
                let (p_true, p_rec) = (
                    in_work_mean(rec, &s.truth_pto_power_w),
                    in_work_mean(rec, &loads.pto_power_w),
                );
                let mut worst = 0.0f64;
                if f.pto.is_some() {
                    assert!(
                        (p_rec / p_true - 1.0).abs() < 0.02,
                        "{key}: PTO {p_rec} vs {p_true}"
                    );
                    // pointwise wherever the PTO runs
                    for (i, x) in rec.samples.iter().enumerate() {
                        if x.pto_speed_rpm >= pp.pto_speed_min_rpm {
                            let e = (loads.pto_power_w[i] - s.truth_pto_power_w[i]).abs();
                            worst = worst.max(e / p_true);
                        }
                    }
                    assert!(worst < 0.02, "{key}: pointwise PTO error {worst}");
                } else {
                    // no PTO: nothing recovered
                    assert!(loads.pto_power_w.iter().all(|&p| p == 0.0), "{key}");
                }
                println!("{key}: draft {d_rec:.1}/{d_true:.1} N, PTO {p_rec:.1}/{p_true:.1} W, worst {worst:.5}");
            }
            OpKind::Road { .. } => {
                let tt: Vec<f64> = rec.samples.iter().map(|x| x.time_s).collect();
                let w = time_weights(&tt);
                let d_true = weighted_mean(&w, &s.truth_draft_n, |_| true);
                let d_rec = weighted_mean(&w, &loads.draft_n, |_| true);
                assert!(
                    (d_rec / d_true - 1.0).abs() < 0.02,
                    "transport draft {d_rec} vs {d_true}"
                );
                // pointwise, against the scale of the trailer force on a 2 % grade, where
                // the gradient window is whole (not within half of it of the route's ends)
                let scale = 10_600.0 * 9.81 * (0.02 + 0.02);
                let (half, end) = (pp.altitude_smoothing_m / 2.0, rec.distance_m());
                // ... and away from a step in the acceleration (the start of the
                // braking into the final stop on the climbing road), where central
                // differences give half the step to the samples on either side
                let acc = &loads.accel_mps2;
                let smooth =
                    |i: usize| i > 0 && i + 1 < acc.len() && (acc[i + 1] - acc[i - 1]).abs() < 0.05;
                let worst = (0..tt.len())
                    .filter(|&i| (half..end - half).contains(&rec.samples[i].distance_m))
                    .filter(|&i| smooth(i))
                    .map(|i| (loads.draft_n[i] - s.truth_draft_n[i]).abs() / scale)
                    .fold(0.0, f64::max);
                assert!(worst < 0.02, "transport pointwise draft error {worst}");
                assert!(loads.pto_power_w.iter().all(|&p| p < 50.0));
                println!("transport: draft {d_rec:.1}/{d_true:.1} N, worst {worst:.5}");
            }
        }
    }
}

// ---------- the embedded reference demands ----------

#[test]
fn reference_demands_in_order_on_a_distance_grid() {
    let (t, sim, pp) = (
        Tractor::default(),
        SimParams::default(),
        PreprocessParams::default(),
    );
    let recs = reference_recordings().unwrap();
    let demands = reference_demands(&t, &sim, &pp).unwrap();
    let names: Vec<&str> = demands.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "tillage",
            "fertilizing",
            "seed_drill",
            "mowing",
            "transport"
        ]
    );
    let shares: f64 = demands.iter().map(|d| d.time_share).sum();
    assert!((shares - 1.0).abs() < 1e-12);
    for (d, r) in demands.iter().zip(&recs) {
        assert!((d.distance_m() - r.distance_m()).abs() < 1e-9, "{}", d.name);
        assert!(d.dx_m <= pp.dx_m && d.dx_m > 0.99 * pp.dx_m);
        assert_eq!(d.recorded_duration_s, r.duration_s());
        assert!(d.v_target_mps.iter().all(|&v| v >= sim.v_min_mps));
        let n = d.len();
        for sig in [&d.draft_n, &d.slope_rad, &d.pto_torque_nm, &d.pto_speed_rpm] {
            assert_eq!(sig.len(), n);
            assert!(sig.iter().all(|x| x.is_finite()));
        }
        assert_eq!(d.in_work.len(), n);
        assert!(d.slope_rad.iter().all(|s| s.abs() < 0.021), "{}", d.name);
        // PTO torque in work where the PTO runs at its rated speed: 60·P/(2π·n)
        if let OpKind::Field(f) = &Operation::from_key(&d.name).unwrap().spec().kind {
            if let Some((kw, rpm)) = f.pto {
                let nominal = 60.0 * kw * 1e3 / (2.0 * std::f64::consts::PI * rpm);
                let at_rated: Vec<f64> = (0..n)
                    .filter(|&k| d.pto_speed_rpm[k] == rpm)
                    .map(|k| d.pto_torque_nm[k])
                    .collect();
                // the table's power is the in-work mean, ramps included, so at rated
                // speed the torque is a few per cent above it; a PTO peak (seed drill)
                // is part of that mean and takes time at creeping speed, so there the
                // rest runs a few per cent below it
                let mean = at_rated.iter().sum::<f64>() / at_rated.len() as f64;
                let lo = if f.pto_peak.is_some() { 0.95 } else { 1.0 };
                assert!(
                    mean > lo * nominal && mean < 1.08 * nominal,
                    "{}: {mean} vs {nominal}",
                    d.name
                );
            }
            let work = d.in_work.iter().filter(|&&w| w).count() as f64 / n as f64;
            assert!(
                work > 0.8,
                "{}: in work over {work} of the distance",
                d.name
            );
        }
    }
    // a user's cycle preprocesses the same way as the embedded ones
    let user = load(&cycles_dir().join("mowing.csv")).unwrap();
    assert_eq!(
        preprocess(&user, &t, &sim, &pp).unwrap().draft_n,
        demands[3].draft_n
    );
}

// ---------- the CLI ----------

#[test]
fn cli_info_and_synth() {
    let exe = env!("CARGO_BIN_EXE_tractor-sweep");
    let out = std::process::Command::new(exe)
        .args(["cycles", "info"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for key in [
        "tillage",
        "fertilizing",
        "seed_drill",
        "mowing",
        "transport",
        "reference mix",
    ] {
        assert!(text.contains(key), "{text}");
    }
    let dir = std::env::temp_dir().join(format!("ts-synth-{}", std::process::id()));
    let out = std::process::Command::new(exe)
        .args(["cycles", "synth", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for name in ["tillage.csv", "transport.toml"] {
        let a = std::fs::read(dir.join(name)).unwrap();
        let b = std::fs::read(cycles_dir().join(name)).unwrap();
        assert!(a == b, "{name}");
    }
    // info on a user file, and a refusal naming the file
    let out = std::process::Command::new(exe)
        .args(["cycles", "info"])
        .arg(dir.join("mowing.csv"))
        .output()
        .unwrap();
    assert!(out.status.success());
    std::fs::write(
        dir.join("mowing.toml"),
        "operation = \"mowing\"\ncone_index_kpa = 0\ntime_share = 0.1\n",
    )
    .unwrap();
    let out = std::process::Command::new(exe)
        .args(["cycles", "info"])
        .arg(dir.join("mowing.csv"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("mowing.toml") && err.contains("cone_index_kpa"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
