//! The TUM Agricultural Load Cycles reader (`cycles from-tum`) on files the
//! tests write in each form the dataset comes in: `;` and `,`, decimal
//! commas, seconds and timedelta times, sentinels, a frozen stretch, a towed
//! implement, a tractor without GNSS speed, a zip (with a .pkl beside the
//! CSVs); an imported cycle passes `cycles info` and a sweep; the README's
//! walk-through runs command by command on a generated `Fendt 314.zip`.

use std::io::Write;
use std::path::{Path, PathBuf};
use tractor_sweep::cycle::gaps::GapAction;
use tractor_sweep::cycle::recording::Sample;
use tractor_sweep::cycle::tum::{self, Dataset, TumOptions};
use tractor_sweep::cycle::{load, Recording};

fn stand_in(op: &str) -> Recording {
    load(&PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/cycles")).join(format!("{op}.csv")))
        .unwrap()
}

/// How a generated file is written.
#[derive(Clone)]
struct Form {
    semicolon: bool,
    timedelta: bool,
    gnss: bool,
    work_type: &'static str,
    implement: &'static str,
    width: f64,
    /// Rows (index) whose RearDraft_(N) is the sentinel 327670.
    draft_sentinels: std::ops::Range<usize>,
    /// Rows whose EngSpeed_(RPM) is the sentinel 8191.875.
    speed_sentinels: std::ops::Range<usize>,
    /// Rows repeated (frozen logger) after row `.0`, `.1` times.
    freeze: Option<(usize, usize)>,
    draft_scale: f64,
}

fn form(work_type: &'static str) -> Form {
    Form {
        semicolon: true,
        timedelta: false,
        gnss: true,
        work_type,
        implement: "Implement X",
        width: 3.0,
        draft_sentinels: 0..0,
        speed_sentinels: 0..0,
        freeze: None,
        draft_scale: 1.0,
    }
}

const HEADER: &str = "Time_(s),Tractor_Model_[-],Implement_Model_[-],Implement_Width_(m),WorkType_[-],Status_[-],EngSpeed_(RPM),ActualEngPercentTorque_(%),EngPercentLoadAtCurrentSpeed_(%),EngFuelRate_(L/h),AccelPedalPos1_(%),SpeedOverGround_(m/s),GroundBasedMachineSpeed_(m/s),WheelBasedMachineSpeed_(m/s),WheelBasedVehicleSpeed _(km/h),FrontAxleSpeed_(km/h),RearPTOOutputShaftSpeed_(RPM),RearHitchPosition_[-],RearHitchInWorkIndication_[-],RearNominalLowerLinkForce_(%),RearDraft_(N),Latitude_(°),Longitude_(°),Altitude_(m)";

fn timedelta(t: f64) -> String {
    let (h, rest) = ((t / 3600.0).floor(), t % 3600.0);
    let (m, s) = ((rest / 60.0).floor(), rest % 60.0);
    format!("0 days {:02}:{:02}:{:09.6}", h as u64, m as u64, s)
}

/// One row's cells.
fn cells(s: &Sample, t: f64, k: usize, f: &Form, tractor: &str) -> Vec<String> {
    let status = if f.work_type == "Transport" {
        "Driving On-Road"
    } else if s.hitch_in_work {
        "working"
    } else {
        "not working"
    };
    let speed = if f.speed_sentinels.contains(&k) {
        8191.875
    } else {
        s.engine_speed_rpm
    };
    let draft = if f.draft_sentinels.contains(&k) {
        327_670.0
    } else {
        s.rear_draft_kn * 1000.0 * f.draft_scale
    };
    let gnss = if f.gnss {
        format!("{:.4}", s.ground_speed_kmh / 3.6)
    } else {
        String::new()
    };
    let time = if f.timedelta {
        timedelta(t)
    } else {
        format!("{t:.1}")
    };
    vec![
        time,
        tractor.into(),
        f.implement.into(),
        format!("{:.1}", f.width),
        f.work_type.into(),
        status.into(),
        format!("{speed:.3}"),
        // the dataset's torque is indicated: the stand-in's net torque + friction
        format!("{:.3}", s.engine_torque_pct + FRICTION_PCT),
        "50".into(),
        if k.is_multiple_of(7) {
            "3276.75".into()
        } else {
            "12.5".into()
        },
        "40".into(),
        gnss,
        format!("{:.4}", s.ground_speed_kmh / 3.6),
        format!("{:.4}", s.wheel_speed_kmh / 3.6),
        format!("{:.4}", s.wheel_speed_kmh),
        format!("{:.4}", s.wheel_speed_kmh),
        format!("{:.1}", s.pto_speed_rpm),
        "80".into(),
        u8::from(s.hitch_in_work).to_string(),
        "10".into(),
        format!("{draft:.1}"),
        format!("{:.7}", 48.1 + s.distance_m * 1e-5),
        format!("{:.7}", 11.5 + s.distance_m * 1e-6),
        format!("{:.3}", s.altitude_m),
    ]
}

/// A TUM-form CSV of `samples` from `t0` s on.
fn tum_csv(samples: &[Sample], t0: f64, f: &Form, tractor: &str) -> String {
    let sep = if f.semicolon { ";" } else { "," };
    let mut out = HEADER.replace(',', sep) + "\n";
    let mut t = t0;
    for (k, s) in samples.iter().enumerate() {
        let repeat = match f.freeze {
            Some((at, n)) if at == k => n + 1,
            _ => 1,
        };
        for _ in 0..repeat {
            let mut row = cells(s, t, k, f, tractor);
            if f.semicolon {
                for c in row.iter_mut().filter(|c| !c.starts_with("0 days")) {
                    *c = c.replace('.', ",");
                }
            }
            out += &row.join(sep);
            out.push('\n');
            t += 0.1;
        }
    }
    out
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ts-tum-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

/// The nominal friction the generated files carry in their indicated torque
/// (the README walk-through's 12 %).
const FRICTION_PCT: f64 = 12.0;

fn opts() -> TumOptions {
    TumOptions {
        engine_ref_torque_nm: 600.0,
        friction_pct: FRICTION_PCT,
        ..Default::default()
    }
}

fn import_one(dir: &Path, o: &TumOptions) -> tum::TumImport {
    let ds = Dataset::open(dir).unwrap_or_else(|e| panic!("{e}"));
    let e = ds
        .entries
        .iter()
        .find(|e| e.field.is_some())
        .unwrap()
        .clone();
    tum::import(&ds, &e, "x", o).unwrap_or_else(|e| panic!("{e}"))
}

/// Every sample matches the stand-in's within the written precision
/// (distance from the integrated speed, within 1 %).
fn assert_close(got: &[Sample], want: &[Sample]) {
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        let pairs = [
            (g.engine_speed_rpm, w.engine_speed_rpm, 0.01),
            (g.engine_torque_pct, w.engine_torque_pct, 0.01),
            (g.ground_speed_kmh, w.ground_speed_kmh, 0.001),
            (g.wheel_speed_kmh, w.wheel_speed_kmh, 0.001),
            (g.rear_draft_kn, w.rear_draft_kn, 0.001),
            (g.pto_speed_rpm, w.pto_speed_rpm, 0.1),
            (g.altitude_m, w.altitude_m, 0.001),
            (g.distance_m, w.distance_m, 0.01 * w.distance_m + 0.3),
        ];
        for (i, (a, b, tol)) in pairs.into_iter().enumerate() {
            assert!((a - b).abs() <= tol, "sample {k}, value {i}: {a} vs {b}");
        }
        assert_eq!(g.hitch_in_work, w.hitch_in_work, "sample {k}");
    }
}

#[test]
fn both_delimiters_decimal_commas_and_both_time_forms_read_the_same() {
    let rec = stand_in("seed_drill");
    let mut results = Vec::new();
    for (semicolon, timedelta) in [(true, false), (false, true), (true, true)] {
        let dir = tmp(&format!("forms-{semicolon}-{timedelta}"));
        let f = Form {
            semicolon,
            timedelta,
            ..form("Seed Drill")
        };
        write(
            &dir.join("Fendt 314/Seed Drill/Field_2.csv"),
            &tum_csv(&rec.samples, 100.0, &f, "Fendt 314"),
        );
        let imp = import_one(&dir, &opts());
        assert_eq!(imp.cycles.len(), 1);
        assert_close(&imp.cycles[0].samples, &rec.samples);
        results.push(imp.cycles[0].samples.clone());
        std::fs::remove_dir_all(&dir).unwrap();
    }
    assert_eq!(results[0], results[1]);
    assert_eq!(results[1], results[2]);
}

#[test]
fn sentinels_are_gaps_bridged_or_split() {
    let rec = stand_in("tillage");
    let dir = tmp("sentinels");
    let f = Form {
        draft_sentinels: 100..105,
        speed_sentinels: 1000..1300,
        ..form("Disc Harrow")
    };
    write(
        &dir.join("Fendt 314/Disc Harrow/Field_1.csv"),
        &tum_csv(&rec.samples, 0.0, &f, "Fendt 314"),
    );
    let imp = import_one(&dir, &opts());
    let actions: Vec<GapAction> = imp.gaps.iter().map(|g| g.action).collect();
    assert_eq!(
        actions,
        vec![GapAction::Bridged, GapAction::Split],
        "{:?}",
        imp.gaps
    );
    assert!(
        imp.gaps[0].why.contains("RearDraft_(N)"),
        "{}",
        imp.gaps[0].why
    );
    assert!(
        imp.gaps[1].why.contains("EngSpeed_(RPM)"),
        "{}",
        imp.gaps[1].why
    );
    assert!((imp.gaps[1].from_s - 100.0).abs() < 1e-6 && (imp.gaps[1].to_s - 130.0).abs() < 1e-6);
    assert_eq!(imp.cycles.len(), 2);
    // the bridged draft lies between its neighbours, the rest kept
    let c = &imp.cycles[0].samples;
    let (a, b) = (c[99].rear_draft_kn, c[105].rear_draft_kn);
    assert!(c[102].rear_draft_kn >= a.min(b) - 1e-9 && c[102].rear_draft_kn <= a.max(b) + 1e-9);
    assert!((c[102].engine_speed_rpm - rec.samples[102].engine_speed_rpm).abs() < 0.01);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_frozen_stretch_is_cut_and_reported() {
    let rec = stand_in("tillage");
    let dir = tmp("frozen");
    let f = Form {
        freeze: Some((1500, 700)),
        ..form("Disc Harrow")
    };
    write(
        &dir.join("Fendt 314/Disc Harrow/Field_1.csv"),
        &tum_csv(&rec.samples, 0.0, &f, "Fendt 314"),
    );
    let imp = import_one(&dir, &opts());
    assert_eq!(imp.survey.frozen_rows, 700);
    let g = imp
        .gaps
        .iter()
        .find(|g| g.action == GapAction::Split)
        .unwrap();
    assert!(g.why.contains("logger frozen"), "{}", g.why);
    assert!((g.seconds() - 70.0).abs() < 1e-6, "{g:?}");
    assert_eq!(imp.cycles.len(), 2);
    assert_close(&imp.cycles[0].samples, &rec.samples[..1501]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_towed_implement_and_a_tractor_without_gnss_speed() {
    let rec = stand_in("fertilizing");
    let dir = tmp("towed");
    let f = Form {
        gnss: false,
        draft_scale: 0.0,
        width: 15.0,
        ..form("Fertilizing")
    };
    write(
        &dir.join("Fendt 820/Fertilizing/Field_4.csv"),
        &tum_csv(&rec.samples, 0.0, &f, "Fendt 820"),
    );
    let imp = import_one(&dir, &opts());
    assert_eq!(imp.survey.ground, tum::GroundSpeed::GroundBased);
    let text = imp.notes.join("\n");
    assert!(
        text.contains("no GNSS speed") && text.contains("towed"),
        "{text}"
    );
    assert!(imp.cycles[0].samples.iter().all(|s| s.rear_draft_kn == 0.0));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn anything_else_is_refused_with_file_line_column_and_value() {
    let dir = tmp("refused");
    let rec = stand_in("seed_drill");
    let p = dir.join("Fendt 314/Seed Drill/Field_1.csv");
    let good = tum_csv(&rec.samples[..200], 0.0, &form("Seed Drill"), "Fendt 314");
    let bad = good.replacen(";1950,000;", ";fast;", 1);
    write(&p, &bad);
    let ds = Dataset::open(&dir).unwrap();
    let err = tum::import(&ds, &ds.entries[0], "x", &opts())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("Field_1.csv: row 2, column 'EngSpeed_(RPM)': value 'fast'"),
        "{err}"
    );
    write(&p, "a|b|c\n1|2|3\n");
    let err = tum::import(&ds, &ds.entries[0], "x", &opts())
        .unwrap_err()
        .to_string();
    assert!(err.contains("neither ';' nor ','"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `Fendt 314.zip` with the method paper's five operations (from the
/// stand-ins), a full log and a pickle.
fn fendt_314_zip(path: &Path) {
    let file = std::fs::File::create(path).unwrap();
    let mut z = zip::ZipWriter::new(file);
    let o = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let ops = [
        ("tillage", "Disc Harrow", 3.0),
        ("fertilizing", "Fertilizing", 15.0),
        ("seed_drill", "Seed Drill", 3.0),
        ("mowing", "Mowing", 8.3),
        ("transport", "Transport", 0.0),
    ];
    let mut all = String::new();
    for (k, (op, wt, width)) in ops.into_iter().enumerate() {
        let f = Form {
            width,
            draft_scale: if op == "transport" { 0.0 } else { 1.0 },
            ..form(wt)
        };
        let text = tum_csv(&stand_in(op).samples, 1000.0 * k as f64, &f, "Fendt 314");
        z.start_file(format!("Fendt 314/{wt}/Field_{}.csv", k + 1), o)
            .unwrap();
        z.write_all(text.as_bytes()).unwrap();
        all += &text[if k == 0 { 0 } else { HEADER.len() + 1 }..];
    }
    z.start_file("Fendt 314/Fendt 314.csv", o).unwrap();
    z.write_all(all.as_bytes()).unwrap();
    z.start_file("Fendt 314/Disc Harrow/Field_1.pkl", o)
        .unwrap();
    z.write_all(b"\x80\x04not to be unpickled").unwrap();
    z.finish().unwrap();
}

fn run(dir: &Path, args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tractor-sweep"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    let (o, e) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{args:?}:\n{o}\n{e}");
    o.into_owned()
}

#[test]
fn from_tum_refuses_without_a_friction_choice() {
    let dir = tmp("no-friction");
    fendt_314_zip(&dir.join("Fendt 314.zip"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tractor-sweep"))
        .current_dir(&dir)
        .args([
            "cycles",
            "from-tum",
            "Fendt 314.zip",
            "--work-type",
            "tillage",
        ])
        .args(["--out", "c", "--engine-ref-torque", "600"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("--friction-pct PCT is needed") && err.contains("SPN 514"),
        "{err}"
    );
    assert!(!dir.join("c").exists(), "a refused import writes nothing");
}

#[test]
fn a_zip_is_read_in_place_and_its_cycles_pass_info_and_a_sweep() {
    let dir = tmp("zip");
    fendt_314_zip(&dir.join("Fendt 314.zip"));
    let ds = Dataset::open(&dir.join("Fendt 314.zip")).unwrap();
    assert_eq!((ds.entries.len(), ds.pickles), (6, 1));
    let list = run(&dir, &["cycles", "from-tum", "Fendt 314.zip", "--list"]);
    for key in [
        "Disc Harrow",
        "Field_1",
        "(full log)",
        "tillage",
        "Implement X",
        "never unpickled",
    ] {
        assert!(list.contains(key), "{key}: {list}");
    }
    let out = run(
        &dir,
        &[
            "cycles",
            "from-tum",
            "Fendt 314.zip",
            "--work-type",
            "tillage",
            "--out",
            "c",
            "--engine-ref-torque",
            "600",
            "--friction-pct",
            "12",
        ],
    );
    assert!(out.contains("check (as `cycles info`)"), "{out}");
    let csv = dir.join("c/fendt_314_disc_harrow_field_1.csv");
    let rec = load(&csv).unwrap();
    assert_eq!(rec.meta.operation, "tillage");
    assert_eq!(
        (rec.meta.width_m, rec.meta.cone_index_kpa),
        (Some(3.0), 900.0)
    );
    assert!(
        rec.meta.source.contains("10.5281/zenodo.14619787")
            && rec.meta.source.contains("CC BY 4.0")
    );
    let import = rec.meta.import.as_ref().unwrap();
    // net: the friction given subtracted, and the sidecar says so
    let torque = import["engine_torque"].as_str().unwrap();
    assert!(
        torque.starts_with("net") && torque.contains("12 %"),
        "{torque}"
    );
    run(&dir, &["cycles", "info", csv.to_str().unwrap()]);
    std::fs::write(
        dir.join("small.toml"),
        "[space]\nai_rear_kw = { min_kw = 50.0, max_kw = 150.0, step_kw = 100.0 }\n\
         ai_front_kw = { min_kw = 30.0, max_kw = 100.0, step_kw = 70.0 }\n\
         central_kw = { min_kw = 70.0, max_kw = 220.0, step_kw = 150.0 }\n\
         gear_step = { min = 1.0, max = 2.0, step = 1.0 }\n",
    )
    .unwrap();
    run(
        &dir,
        &[
            "sweep",
            "--config",
            "small.toml",
            "--cycles",
            "c",
            "--backend",
            "cpu",
            "--out",
            "res",
        ],
    );
    assert!(dir.join("res/sweep.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The commands of the README's walk-through (the block after its heading).
fn walkthrough() -> Vec<Vec<String>> {
    let readme = include_str!("../README.md");
    let at = readme
        .find("### Walk-through: the Fendt 314's five operations")
        .expect("README lacks the TUM walk-through");
    let block = readme[at..]
        .split("```sh")
        .nth(1)
        .unwrap()
        .split("```")
        .next()
        .unwrap();
    block
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("tractor-sweep "))
        .map(|l| {
            let mut words = Vec::new();
            let mut cur = String::new();
            let mut quoted = false;
            for c in l.split('#').next().unwrap().chars() {
                match c {
                    '"' => quoted = !quoted,
                    ' ' if !quoted => {
                        if !cur.is_empty() {
                            words.push(std::mem::take(&mut cur));
                        }
                    }
                    c => cur.push(c),
                }
            }
            if !cur.is_empty() {
                words.push(cur);
            }
            words[1..].to_vec()
        })
        .collect()
}

#[test]
fn the_readme_walkthrough_runs_on_a_generated_zip() {
    let dir = tmp("readme");
    fendt_314_zip(&dir.join("Fendt 314.zip"));
    let steps = walkthrough();
    assert!(steps.len() >= 4, "{steps:?}");
    for args in &steps {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = run(&dir, &args);
        if args.contains(&"--passes") {
            assert!(out.contains("pass from"), "{out}");
        }
        if args.first() == Some(&"paper") {
            assert!(out.contains("tillage: energy per area"), "{out}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
