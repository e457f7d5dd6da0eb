//! No panic on any input (issue 12): the cycle importer, the sidecar parser,
//! the map loader and the config parser fed random bytes and mutated copies
//! of the committed files (bytes, fields, rows, scaled columns) give a
//! structured error or a valid result: never a panic, never a non-finite
//! number in what they accept, no number outside its plausibility range
//! (`plausible::RANGES`), never a hang.
//!
//! `cargo test` runs a fixed-seed sample (7000 cases, seconds in release);
//! `PROPTEST_CASES=N` sets the cases per property, and the ignored `thorough`
//! test runs 20 times as many from a random seed.

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config as RunnerConfig, RngAlgorithm, TestRng, TestRunner};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::time::{Duration, Instant};
use tractor_sweep::config::{Config, DEFAULT_TOML};
use tractor_sweep::cycle::preprocess::PreprocessParams;
use tractor_sweep::cycle::recording::parse_meta;
use tractor_sweep::cycle::reference::REFERENCE_FILES;
use tractor_sweep::cycle::stats::cycle_stats;
use tractor_sweep::cycle::{load_from_bytes, preprocess, LIMITS};
use tractor_sweep::maps::format::{load_map_from_bytes, MAX_AXIS_POINTS};
use tractor_sweep::params::{SimParams, Tractor};
use tractor_sweep::plausible::{range, Q, RANGES};
use tractor_sweep::Error;

/// The slowest a single case may be: far above the milliseconds one takes.
const HANG: Duration = Duration::from_secs(5);

fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn runner(cases: u32, deterministic: bool) -> TestRunner {
    let config = RunnerConfig {
        cases,
        failure_persistence: None,
        max_shrink_iters: 200,
        ..RunnerConfig::default()
    };
    if deterministic {
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
    } else {
        TestRunner::new(config)
    }
}

// ---------- mutations ----------

/// Values a careless or hostile file might hold.
const NASTY: &[&str] = &[
    "NaN",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "infinity",
    "1e300",
    "-1e300",
    "1e-300",
    "1e308",
    "1.7976931348623157e308",
    "4.9e-324",
    "0",
    "-0",
    "0.0",
    "",
    " ",
    "x",
    "1e8",
    "-1",
    "1e15",
    "4294967296",
    "18446744073709551616",
    "0x10",
    "1,5",
    "\"\"",
    "\"a\"",
    "true",
    "[]",
    "{}",
    "=",
    ",",
    "\"",
    "'",
    "#",
    "[limits]",
    "\u{feff}",
    "é",
    "1e",
    ".",
    "-",
    "+1",
    "00.1",
];

#[derive(Debug, Clone)]
enum Edit {
    Byte(Index, u8),
    Insert(Index, Vec<u8>),
    Delete(Index, usize),
    Truncate(Index),
    /// Replace a field of a line (CSV: between commas; TOML: the value).
    Field(Index, Index, String),
    /// Multiply a field of a line by a factor.
    Scale(Index, Index, f64),
    /// Multiply a CSV column by a factor (a unit error).
    ScaleColumn(Index, f64),
    DupLine(Index),
    DelLine(Index),
    SwapLines(Index, Index),
    Append(String),
}

fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => proptest::sample::select(NASTY).prop_map(str::to_string),
        2 => any::<f64>().prop_map(|x| format!("{x:?}")),
        2 => (-1e4..1e4f64).prop_map(|x| format!("{x}")),
        1 => any::<i64>().prop_map(|x| x.to_string()),
    ]
}

fn factor() -> impl Strategy<Value = f64> {
    prop_oneof![
        proptest::sample::select(
            &[
                8.0,
                0.125,
                1000.0,
                0.001,
                100.0,
                10.0,
                3.6,
                1.0 / 3.6,
                -1.0,
                0.0,
                1.5,
                9.0,
                1e300,
            ][..]
        ),
        0.5..2.0f64,
    ]
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        3 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Edit::Byte(i, b)),
        1 => (any::<Index>(), proptest::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(i, b)| Edit::Insert(i, b)),
        1 => (any::<Index>(), 1..64usize).prop_map(|(i, n)| Edit::Delete(i, n)),
        1 => any::<Index>().prop_map(Edit::Truncate),
        6 => (any::<Index>(), any::<Index>(), token()).prop_map(|(l, f, t)| Edit::Field(l, f, t)),
        3 => (any::<Index>(), any::<Index>(), factor()).prop_map(|(l, f, k)| Edit::Scale(l, f, k)),
        // a plausible perturbation, mostly accepted: the accepted side gets cases too
        8 => (any::<Index>(), any::<Index>(), 0.9..1.1f64).prop_map(|(l, f, k)| Edit::Scale(l, f, k)),
        2 => (any::<Index>(), factor()).prop_map(|(f, k)| Edit::ScaleColumn(f, k)),
        1 => any::<Index>().prop_map(Edit::DupLine),
        1 => any::<Index>().prop_map(Edit::DelLine),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        1 => token().prop_map(Edit::Append),
    ]
}

/// Where a field of a line sits: (start, end) byte offsets within the line.
fn field_span(line: &str, sep: char, k: &Index) -> (usize, usize) {
    if sep == '=' {
        return match line.find('=') {
            Some(i) => (i + 1, line.len()),
            None => (0, line.len()),
        };
    }
    let starts: Vec<usize> = std::iter::once(0)
        .chain(line.match_indices(sep).map(|(i, _)| i + 1))
        .collect();
    let s = starts[k.index(starts.len())];
    let e = line[s..].find(sep).map_or(line.len(), |i| s + i);
    (s, e)
}

/// Applies the edits; `sep` is the field separator (',' for CSV, '=' for TOML).
fn apply(text: &[u8], edits: &[Edit], sep: char) -> Vec<u8> {
    let mut b = text.to_vec();
    for e in edits {
        // Line and field edits work on text; bytes that are not UTF-8 are kept
        // as they are by working on a lossy copy only when needed.
        let as_lines = |b: &[u8]| -> Vec<String> {
            String::from_utf8_lossy(b)
                .split('\n')
                .map(str::to_string)
                .collect()
        };
        match e {
            Edit::Byte(i, v) if !b.is_empty() => {
                let at = i.index(b.len());
                b[at] = *v;
            }
            Edit::Insert(i, v) => {
                let at = i.index(b.len() + 1);
                b.splice(at..at, v.iter().copied());
            }
            Edit::Delete(i, n) if !b.is_empty() => {
                let at = i.index(b.len());
                b.drain(at..(at + n).min(b.len()));
            }
            Edit::Truncate(i) => b.truncate(i.index(b.len() + 1)),
            Edit::Field(l, f, t) => {
                let mut lines = as_lines(&b);
                let k = l.index(lines.len());
                let (s, e) = field_span(&lines[k], sep, f);
                let t = if sep == '=' {
                    format!(" {t}")
                } else {
                    t.clone()
                };
                lines[k].replace_range(s..e, &t);
                b = lines.join("\n").into_bytes();
            }
            Edit::Scale(l, f, factor) => {
                let mut lines = as_lines(&b);
                let k = l.index(lines.len());
                let (s, e) = field_span(&lines[k], sep, f);
                if let Ok(x) = lines[k][s..e].trim().parse::<f64>() {
                    lines[k].replace_range(s..e, &format!("{:?}", x * factor));
                    b = lines.join("\n").into_bytes();
                }
            }
            Edit::ScaleColumn(f, factor) if sep == ',' => {
                let mut lines = as_lines(&b);
                let n_fields = lines[0].matches(',').count() + 1;
                let col = f.index(n_fields);
                for line in lines.iter_mut().skip(1) {
                    let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
                    if let Some(c) = cells.get_mut(col) {
                        if let Ok(x) = c.parse::<f64>() {
                            *c = format!("{:?}", x * factor);
                        }
                    }
                    *line = cells.join(",");
                }
                b = lines.join("\n").into_bytes();
            }
            Edit::DupLine(l) => {
                let mut lines = as_lines(&b);
                let k = l.index(lines.len());
                let copy = lines[k].clone();
                lines.insert(k, copy);
                b = lines.join("\n").into_bytes();
            }
            Edit::DelLine(l) => {
                let mut lines = as_lines(&b);
                lines.remove(l.index(lines.len()));
                b = lines.join("\n").into_bytes();
            }
            Edit::SwapLines(x, y) => {
                let mut lines = as_lines(&b);
                let n = lines.len();
                lines.swap(x.index(n), y.index(n));
                b = lines.join("\n").into_bytes();
            }
            Edit::Append(t) => {
                b.extend_from_slice(b"\n");
                b.extend_from_slice(t.as_bytes());
            }
            _ => {}
        }
    }
    b
}

/// A base text and edits to it, or random bytes.
fn mutated(bases: Vec<String>, sep: char) -> impl Strategy<Value = Vec<u8>> {
    let n = bases.len();
    prop_oneof![
        9 => (0..n, proptest::collection::vec(edit(), 1..5))
            .prop_map(move |(k, edits)| apply(bases[k].as_bytes(), &edits, sep)),
        1 => proptest::collection::vec(any::<u8>(), 0..400),
    ]
}

/// An accepted error is one of the input kinds and says something.
fn structured(e: &Error) {
    assert!(
        matches!(
            e,
            Error::Input { .. } | Error::Config { .. } | Error::Mix { .. }
        ),
        "unexpected error kind: {e:?}"
    );
    assert!(!e.to_string().is_empty());
}

/// Counts of accepted and refused cases: a property whose mutations were all
/// refused (or all accepted) would test only one side.
#[derive(Default)]
struct Tally {
    accepted: AtomicUsize,
    refused: AtomicUsize,
}

impl Tally {
    fn ok(&self) {
        self.accepted.fetch_add(1, Relaxed);
    }
    fn err(&self, e: &Error) {
        structured(e);
        self.refused.fetch_add(1, Relaxed);
    }
    /// Prints the counts and requires at least 5 % of each.
    fn report(&self, what: &str) {
        let (a, r) = (self.accepted.load(Relaxed), self.refused.load(Relaxed));
        println!("{what}: {a} accepted, {r} refused");
        assert!(a * 20 >= a + r, "{what}: only {a} of {} accepted", a + r);
        assert!(r * 20 >= a + r, "{what}: only {r} of {} refused", a + r);
    }
}

fn timed(what: &str, f: impl FnOnce()) {
    let t0 = Instant::now();
    f();
    let took = t0.elapsed();
    assert!(took < HANG, "{what} took {took:?}");
}

// ---------- the properties ----------

fn cycle_sidecar() -> &'static str {
    REFERENCE_FILES[2].2
}

fn cycle_importer(cases: u32, deterministic: bool) {
    // the shortest committed cycles (seed drill, mowing) keep a case at milliseconds
    let bases = vec![
        REFERENCE_FILES[2].1.to_string(),
        REFERENCE_FILES[3].1.to_string(),
    ];
    let (t, sim, pp) = (
        Tractor::default(),
        SimParams::default(),
        PreprocessParams::default(),
    );
    let tally = Tally::default();
    runner(cases, deterministic)
        .run(&mutated(bases, ','), |csv| {
            timed("a cycle", || {
                match load_from_bytes("p.csv", &csv, cycle_sidecar().as_bytes()) {
                    Err(e) => tally.err(&e),
                    Ok(rec) => {
                        for s in &rec.samples {
                            let v = [
                                s.time_s,
                                s.engine_speed_rpm,
                                s.engine_ref_torque_nm,
                                s.engine_torque_pct,
                                s.ground_speed_kmh,
                                s.wheel_speed_kmh,
                                s.distance_m,
                                s.rear_draft_kn,
                                s.pto_speed_rpm,
                                s.altitude_m,
                            ];
                            assert!(v.iter().all(|x| x.is_finite()), "{s:?}");
                        }
                        assert!(rec.duration_s() > 0.0 && rec.distance_m() > 0.0);
                        match preprocess(&rec, &t, &sim, &pp) {
                            Err(e) => tally.err(&e),
                            Ok(d) => {
                                tally.ok();
                                assert!(d.len() >= 2 && d.len() <= 2_000_000);
                                assert!(d.dx_m > 0.0 && d.dx_m <= pp.dx_m);
                                for sig in [
                                    &d.v_target_mps,
                                    &d.draft_n,
                                    &d.slope_rad,
                                    &d.pto_torque_nm,
                                    &d.pto_speed_rpm,
                                ] {
                                    assert_eq!(sig.len(), d.len());
                                    assert!(sig.iter().all(|x| x.is_finite()));
                                }
                                assert!(d.v_target_mps.iter().all(|&v| v >= sim.v_min_mps));
                                let st = cycle_stats(&rec, &t, &sim, &pp).unwrap();
                                let nums = [
                                    st.duration_s,
                                    st.distance_m,
                                    st.mean_speed_kmh,
                                    st.in_work_share,
                                    st.draft_mean_kn,
                                    st.draft_max_kn,
                                    st.pto_energy_kwh,
                                    st.pto_in_work_kw,
                                    st.engine_mean_kw,
                                    st.engine_max_kw,
                                ];
                                assert!(nums.iter().all(|x| x.is_finite()), "{st:?}");
                            }
                        }
                    }
                }
            });
            Ok(())
        })
        .unwrap();
    tally.report("cycle importer");
}

fn sidecar_parser(cases: u32, deterministic: bool) {
    let limit_lines: Vec<String> = LIMITS
        .iter()
        .map(|l| format!("[limits]\n{} = {:?}\n", l.key, l.loosest))
        .collect();
    let mut bases: Vec<String> = REFERENCE_FILES.iter().map(|f| f.2.to_string()).collect();
    bases.extend(
        limit_lines
            .iter()
            .map(|l| format!("{}\n{l}", REFERENCE_FILES[0].2)),
    );
    let tally = Tally::default();
    runner(cases, deterministic)
        .run(&mutated(bases, '='), |toml| {
            timed("a sidecar", || {
                let Ok(text) = std::str::from_utf8(&toml) else {
                    return;
                };
                match parse_meta(Path::new("p.toml"), text) {
                    Err(e) => tally.err(&e),
                    Ok(m) => {
                        tally.ok();
                        // every number in its plausibility range (finite with it)
                        let is = |q: Q, v: f64| range(q).contains(v);
                        assert!(is(Q::ConeIndex, m.cone_index_kpa), "{m:?}");
                        assert!(is(Q::TimeShare, m.time_share), "{m:?}");
                        assert!(m.width_m.is_none_or(|w| is(Q::Width, w)), "{m:?}");
                        assert!(
                            m.trailer_mass_kg.is_none_or(|w| is(Q::TrailerMass, w)),
                            "{m:?}"
                        );
                        assert!(m.limits.values().all(|v| v.is_finite()));
                    }
                }
                // the whole importer with it, on a valid CSV
                if let Err(e) = load_from_bytes("p.csv", REFERENCE_FILES[2].1.as_bytes(), &toml) {
                    structured(&e);
                }
            });
            Ok(())
        })
        .unwrap();
    tally.report("sidecar parser");
}

/// A 5 × 4 map small enough that mutations often stay loadable.
fn small_map() -> (String, String, String) {
    let mut csv = String::from("speed_rpm,torque_nm,efficiency\n");
    for n in 0..5 {
        for t in 0..4 {
            let e = if n == 0 || t == 0 {
                0.0
            } else {
                0.8 + 0.02 * f64::from(n + t)
            };
            csv += &format!("{}.0,{}.0,{e:.3}\n", 1000 * n, 10 * t);
        }
    }
    let fl = "speed_rpm,torque_max_nm\n0,30\n1000,30\n2000,30\n3000,20\n4000,15\n".to_string();
    let meta =
        "name = \"p\"\ncomponent = \"motor\"\nmachine = \"psm\"\nreference_power_kw = 10.0\n\
                base_speed_rpm = 2000.0\nmax_speed_rpm = 4000.0\nmax_torque_nm = 30.0\ngears = 0\n\
                generator = \"test\"\n"
            .to_string();
    (csv, fl, meta)
}

fn committed_map() -> (String, String, String) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps");
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    (
        read("psm_motor.csv"),
        read("psm_motor_fullload.csv"),
        read("psm_motor.toml"),
    )
}

fn map_loader(cases: u32, deterministic: bool) {
    let small = small_map();
    let big = committed_map();
    let strategy = (0..3usize, any::<bool>()).prop_flat_map(move |(which, use_big)| {
        let (c, f, m) = if use_big { big.clone() } else { small.clone() };
        let texts = [c, f, m];
        let sep = if which == 2 { '=' } else { ',' };
        (
            Just(texts.clone()),
            Just(which),
            mutated(vec![texts[which].clone()], sep),
        )
    });
    let tally = Tally::default();
    runner(cases, deterministic)
        .run(&strategy, |(texts, which, bytes)| {
            timed("a map", || {
                let mut files: Vec<Vec<u8>> =
                    texts.iter().map(|t| t.clone().into_bytes()).collect();
                files[which] = bytes;
                match load_map_from_bytes(&files[0], &files[1], &files[2], Path::new("p.csv")) {
                    Err(e) => tally.err(&e),
                    Ok(m) => {
                        tally.ok();
                        let g = &m.grid;
                        assert!(g.n_speed >= 2 && g.n_speed <= MAX_AXIS_POINTS);
                        assert!(g.n_torque >= 2 && g.n_torque <= MAX_AXIS_POINTS);
                        assert!(g.speed_step_rpm.is_finite() && g.speed_step_rpm > 0.0);
                        assert!(g.torque_step_nm.is_finite() && g.torque_step_nm > 0.0);
                        assert_eq!(m.eta.len(), g.n_speed * g.n_torque);
                        assert!(m.eta.iter().all(|e| (0.0..=1.0).contains(e)));
                        assert_eq!(m.torque_max_nm.len(), g.n_speed);
                        assert!(m.torque_max_nm.iter().all(|t| t.is_finite() && *t > 0.0));
                        let meta = &m.meta;
                        for x in [
                            meta.reference_power_kw,
                            meta.base_speed_rpm,
                            meta.max_speed_rpm,
                            meta.max_torque_nm,
                        ] {
                            assert!(x.is_finite());
                        }
                    }
                }
            });
            Ok(())
        })
        .unwrap();
    tally.report("map loader");
}

/// Every float in a TOML value.
fn floats(v: &toml::Value, out: &mut Vec<f64>) {
    match v {
        toml::Value::Float(x) => out.push(*x),
        toml::Value::Array(a) => a.iter().for_each(|x| floats(x, out)),
        toml::Value::Table(t) => t.values().for_each(|x| floats(x, out)),
        _ => {}
    }
}

/// The fields a row of `plausible::RANGES` names as full paths
/// ("tractor.mass_front_kg, mass_rear_kg": both under `tractor`).
fn paths(fields: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for part in fields.split(';').next().unwrap_or("").split(", ") {
        let part = part.trim();
        if part.contains(['*', '{', ' ', '`']) {
            continue;
        }
        match (part.contains('.'), out.last()) {
            (true, _) => out.push(part.to_string()),
            (false, Some(prev)) => {
                let parent = prev.rsplit_once('.').map_or("", |p| p.0);
                out.push(format!("{parent}.{part}"));
            }
            (false, None) => {}
        }
    }
    out
}

/// Every config number a row of the table names lies in its range.
fn in_their_ranges(config: &toml::Value) {
    for r in &RANGES {
        for path in paths(r.fields) {
            let v = path.split('.').try_fold(config, |v, k| v.get(k));
            if let Some(x) = v.and_then(|v| v.as_float()) {
                assert!(r.contains(x), "{path} = {x} outside {}", r.text());
            }
        }
    }
}

#[test]
fn the_table_names_config_paths() {
    assert_eq!(
        paths("tractor.mass_front_kg, mass_rear_kg"),
        ["tractor.mass_front_kg", "tractor.mass_rear_kg"]
    );
    let all: Vec<String> = RANGES.iter().flat_map(|r| paths(r.fields)).collect();
    assert!(all.len() >= 60, "{}", all.len());
    let value: toml::Value = toml::from_str(&Config::default().to_toml_string()).unwrap();
    let found = all
        .iter()
        .filter(|p| p.split('.').try_fold(&value, |v, k| v.get(k)).is_some())
        .count();
    assert!(found >= 60, "{found} of {} paths found", all.len());
}

fn config_parser(cases: u32, deterministic: bool) {
    let partial = "[tractor.front_tire]\nwidth_m = 0.6\n\n[sim]\nbattery_kwh = 80\n\n[sim.soil]\ngt_a = 0.9\n\n[preprocess]\ndx_m = 0.05\n";
    let bases = vec![DEFAULT_TOML.to_string(), partial.to_string()];
    let tally = Tally::default();
    runner(cases, deterministic)
        .run(&mutated(bases, '='), |toml| {
            timed("a config", || {
                let Ok(text) = std::str::from_utf8(&toml) else {
                    return;
                };
                match Config::from_toml_str(text, "p.toml").and_then(|c| c.validate().map(|_| c)) {
                    Err(e) => tally.err(&e),
                    Ok(c) => {
                        tally.ok();
                        let value: toml::Value = toml::from_str(&c.to_toml_string()).unwrap();
                        let mut xs = Vec::new();
                        floats(&value, &mut xs);
                        assert!(xs.iter().all(|x| x.is_finite()), "{c:?}");
                        in_their_ranges(&value);
                        let back = Config::from_toml_str(&c.to_toml_string(), "rt").unwrap();
                        assert_eq!(back, c);
                    }
                }
            });
            Ok(())
        })
        .unwrap();
    tally.report("config parser");
}

// ---------- the lane and the design-space count ----------

use tractor_sweep::cycle::Demand;
use tractor_sweep::maps::{Library, MachineType};
use tractor_sweep::model::drivetrain::PtoDrive;
use tractor_sweep::model::lane::{simulate, Vehicle};
use tractor_sweep::model::metrics::LaneMetrics;
use tractor_sweep::space::{candidate_count, enumerate, Candidate, SpaceConfig, Topology};
use tractor_sweep::sweep::prepare::prepared_cycle;

/// `knots` spread evenly over `n` points, linearly interpolated.
fn spread(knots: &[f64], n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let u = k as f64 / (n - 1).max(1) as f64 * (knots.len() - 1) as f64;
            let i = (u as usize).min(knots.len() - 2);
            knots[i] + (u - i as f64) * (knots[i + 1] - knots[i])
        })
        .collect()
}

/// A random valid demand: 2 to 1500 points 0.1 m apart; target speed, draft,
/// grade and PTO load wandering (piecewise linear) within what the cycle
/// limits let through.
fn demand() -> impl Strategy<Value = Demand> {
    let knots = |lo: f64, hi: f64| proptest::collection::vec(lo..hi, 2..8);
    (
        2usize..1500,
        (knots(0.1, 12.0), knots(0.0, 30e3), knots(-0.15, 0.15)),
        (knots(0.0, 600.0), knots(0.0, 1000.0)),
        (200.0..3000.0f64, 0.0..8000.0f64, 0.5..3.0f64, any::<bool>()),
    )
        .prop_map(
            |(n, (v, draft, slope), (pto_t, pto_n), (ci, towed, slack, work))| {
                let v_target_mps = spread(&v, n);
                let dx_m = 0.1;
                let nominal_s: f64 = v_target_mps
                    .windows(2)
                    .map(|w| 2.0 * dx_m / (w[0] + w[1]))
                    .sum();
                Demand {
                    name: "random".into(),
                    width_m: work.then_some(3.0),
                    cone_index_kpa: ci,
                    time_share: 1.0,
                    recorded_duration_s: nominal_s * slack,
                    dx_m,
                    v_target_mps,
                    draft_n: spread(&draft, n),
                    slope_rad: spread(&slope, n),
                    pto_torque_nm: spread(&pto_t, n),
                    pto_speed_rpm: spread(&pto_n, n),
                    in_work: vec![work; n],
                    towed_mass_kg: towed,
                }
            },
        )
}

/// A random candidate within the default space's ranges, any topology.
fn candidate() -> impl Strategy<Value = Candidate> {
    (
        0..3u8,
        any::<bool>(),
        any::<bool>(),
        1..=2u32,
        (
            30.0..100.0f64,
            50.0..150.0f64,
            70.0..220.0f64,
            15.0..50.0f64,
        ),
        1.0..3.0f64,
    )
        .prop_map(|(t, m1, m2, gears, (pf, pr, pc, pw), step)| {
            let m = |b: bool| if b { MachineType::Psm } else { MachineType::Im };
            let topology = [
                Topology::AxleIndividual,
                Topology::CentralMotor,
                Topology::FourWheelIndividual,
            ][t as usize];
            let (ai, cm, wid) = (t == 0, t == 1, t == 2);
            let gears = if wid { 1 } else { gears };
            Candidate {
                id: 0,
                topology,
                machine_front: m(m1),
                machine_rear: if ai { m(m2) } else { m(m1) },
                gears,
                power_front_kw: if ai { pf } else { 0.0 },
                power_rear_kw: if ai { pr } else { 0.0 },
                power_central_kw: if cm { pc } else { 0.0 },
                power_wheel_kw: if wid { pw } else { 0.0 },
                gear_step: if gears == 2 { step } else { 1.0 },
                power_engine_kw: 0.0,
                power_generator_kw: 0.0,
                battery_kwh: 0.0,
            }
        })
}

/// Simulation settings a config may hold: the step, the tire model, slip
/// control on or off.
fn sim() -> impl Strategy<Value = SimParams> {
    use tractor_sweep::params::TireModelKind;
    (
        prop::sample::select(vec![0.005, 0.01, 0.02, 0.05]),
        prop::sample::select(vec![
            TireModelKind::Brixius,
            TireModelKind::MagicFormula,
            TireModelKind::Lugre,
        ]),
        any::<bool>(),
    )
        .prop_map(|(dt_s, model, slip)| {
            let mut s = SimParams {
                dt_s,
                ..SimParams::default()
            };
            s.tire.model = model;
            s.slip_control.enabled = slip;
            s
        })
}

/// Every number a lane reports is finite (the efficiencies too, wherever
/// their denominator is not exactly 0).
fn finite_metrics(m: &LaneMetrics) {
    let fields = [
        m.energy_kwh,
        m.traction_kwh,
        m.regen_kwh,
        m.pto_kwh,
        m.aux_kwh,
        m.friction_brake_kwh,
        m.wheel_kwh,
        m.productive_kwh,
        m.slip_control_kwh,
        m.time_s,
        m.distance_m,
        m.mean_throttle_pct,
        m.full_throttle_s,
        m.stall_s,
        m.slip_control_s,
        m.rms_speed_error_kmh,
    ];
    assert!(
        fields.iter().chain(&m.mean_slip).all(|x| x.is_finite()),
        "{m:?}"
    );
    assert!(m.time_s > 0.0 && m.kwh_per_h().is_finite(), "{m:?}");
    assert!(
        m.traction_kwh == 0.0 || m.eta_drivetrain().is_finite(),
        "{m:?}"
    );
    assert!(m.wheel_kwh == 0.0 || m.eta_tractive().is_finite(), "{m:?}");
}

fn run_lane(lib: &Library, c: &Candidate, d: &Demand, sim: &SimParams) -> LaneMetrics {
    let veh = Vehicle::new(&Tractor::default(), sim);
    let pto_kw = d
        .pto_torque_nm
        .iter()
        .zip(&d.pto_speed_rpm)
        .map(|(t, n)| t * n * std::f64::consts::PI / 30.0 / 1e3)
        .fold(1.0, f64::max);
    let pto = PtoDrive::new(lib.machine(c.machine_rear), pto_kw);
    let cycle = prepared_cycle(d, &pto, sim);
    simulate(&c.drivetrain(lib, &veh), &cycle, &veh, lib, sim, &mut ())
}

fn lane_metrics(cases: u32, deterministic: bool) {
    let lib = Library::embedded().unwrap();
    runner(cases, deterministic)
        .run(&(candidate(), demand(), sim()), |(c, d, sim)| {
            timed("a lane", || finite_metrics(&run_lane(&lib, &c, &d, &sim)));
            Ok(())
        })
        .unwrap();
}

/// Random candidates and settings over the five reference cycles, full length.
fn full_length_lanes(cases: u32, deterministic: bool) {
    let lib = Library::embedded().unwrap();
    let demands = tractor_sweep::cycle::reference_demands(
        &Tractor::default(),
        &SimParams::default(),
        &PreprocessParams::default(),
    )
    .unwrap();
    runner(cases, deterministic)
        .run(&(candidate(), 0..demands.len(), sim()), |(c, k, sim)| {
            finite_metrics(&run_lane(&lib, &c, &demands[k], &sim));
            Ok(())
        })
        .unwrap();
}

/// A random small space: the exact count is what enumerating gives.
fn space_count(cases: u32, deterministic: bool) {
    let range = || (1.0..200.0f64, 0.0..100.0f64, 1.0..40.0f64);
    let space = (
        proptest::sample::subsequence(
            vec![
                Topology::AxleIndividual,
                Topology::CentralMotor,
                Topology::FourWheelIndividual,
                Topology::SeriesAmt,
                Topology::PowerSplit2pg,
            ],
            1..=5,
        ),
        proptest::sample::subsequence(vec![MachineType::Psm, MachineType::Im], 1..=2),
        any::<bool>(),
        proptest::sample::subsequence(vec![1u32, 2], 1..=2),
        (range(), range(), range(), range()),
        (1.0..3.0f64, 0.0..2.0f64, 0.05..1.0f64),
    )
        .prop_map(
            |(topologies, machine_types, mixed, gears, (r, f, c, w), g)| {
                let p = |(min, span, step): (f64, f64, f64)| tractor_sweep::space::PowerRange {
                    min_kw: min,
                    max_kw: min + span,
                    step_kw: step,
                };
                SpaceConfig {
                    topologies,
                    machine_types,
                    mixed_axle_machines: mixed,
                    gears,
                    ai_rear_kw: p(r),
                    ai_front_kw: p(f),
                    central_kw: p(c),
                    wheel_kw: p(w),
                    gear_step: tractor_sweep::space::StepRange {
                        min: g.0,
                        max: g.0 + g.1,
                        step: g.2,
                    },
                    // a hybrid range where the generated engine range goes
                    engine_kw: Some(p(c)),
                    ..SpaceConfig::default()
                }
            },
        );
    runner(cases, deterministic)
        .run(&space, |s| {
            prop_assert_eq!(candidate_count(&s), Some(enumerate(&s).len() as u64));
            Ok(())
        })
        .unwrap();
}

#[test]
fn random_valid_lanes_never_give_a_non_finite_metric() {
    lane_metrics(cases(300), true);
}

#[test]
fn the_candidate_count_is_what_enumerating_gives() {
    space_count(cases(300), true);
}

#[test]
fn the_cycle_importer_never_panics_nor_accepts_a_nan() {
    cycle_importer(cases(2000), true);
}

#[test]
fn the_sidecar_parser_never_panics_nor_accepts_a_nan() {
    sidecar_parser(cases(2000), true);
}

#[test]
fn the_map_loader_never_panics_nor_accepts_a_nan() {
    map_loader(cases(1000), true);
}

#[test]
fn the_config_parser_never_panics_nor_accepts_a_nan() {
    config_parser(cases(2000), true);
}

/// 20 times the cases, from a random seed: `cargo test --release --test
/// properties -- --ignored`.
#[test]
#[ignore]
fn thorough() {
    cycle_importer(20 * cases(2000), false);
    sidecar_parser(20 * cases(2000), false);
    map_loader(20 * cases(1000), false);
    config_parser(20 * cases(2000), false);
    lane_metrics(20 * cases(300), false);
    space_count(20 * cases(300), false);
}

/// Random candidates on the full-length reference cycles (1–2 minutes):
/// `cargo test --release --test properties -- --ignored`.
#[test]
#[ignore]
fn full_length_lanes_never_give_a_non_finite_metric() {
    full_length_lanes(cases(2000), false);
}
