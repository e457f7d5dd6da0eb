//! Bad input never gives a number (issue 12): every refusal class of the
//! cycle importer, the preprocessing, the sidecar, the mix, the map loader
//! and the config names what is wrong and where (file, row or line, column,
//! value, limit); the limits table and the refusal table of cycles/README.md
//! are the code's; a sidecar can relax a limit, and says so.

mod common;

use std::path::Path;
use tractor_sweep::config::Config;
use tractor_sweep::cycle::limits::limits_markdown_table;
use tractor_sweep::cycle::preprocess::PreprocessParams;
use tractor_sweep::cycle::reference::REFERENCE_FILES;
use tractor_sweep::cycle::stats::cycle_stats;
use tractor_sweep::cycle::{
    load, load_from_bytes, load_from_str, preprocess, validate_mix, validate_time_shares, Recording,
};
use tractor_sweep::maps::format::load_map_from_bytes;
use tractor_sweep::maps::load_map_from_str;
use tractor_sweep::params::{SimParams, Tire, Tractor};
use tractor_sweep::Error;

const README: &str = include_str!("../cycles/README.md");

// ---------- fixtures: a committed cycle as cells to edit ----------

/// A cycle CSV as header and cells.
#[derive(Clone)]
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn parse(text: &str) -> Self {
        let mut lines = text.lines();
        let split = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
        let header = split(lines.next().unwrap());
        Self {
            header,
            rows: lines.map(split).collect(),
        }
    }
    /// A committed reference cycle: (CSV table, sidecar text).
    fn reference(stem: &str) -> (Self, String) {
        let (_, csv, toml) = REFERENCE_FILES
            .iter()
            .find(|f| f.0 == format!("{stem}.csv"))
            .unwrap();
        (Self::parse(csv), toml.to_string())
    }
    fn col(&self, name: &str) -> usize {
        self.header.iter().position(|h| h == name).unwrap()
    }
    /// Sets the cell of a 1-based data row.
    fn set(mut self, row: usize, column: &str, value: &str) -> Self {
        let c = self.col(column);
        self.rows[row - 1][c] = value.to_string();
        self
    }
    fn get(&self, row: usize, column: &str) -> f64 {
        self.rows[row - 1][self.col(column)].parse().unwrap()
    }
    /// Applies `f` to a column from 1-based row `from` on.
    fn map_from(mut self, from: usize, column: &str, f: impl Fn(f64) -> f64) -> Self {
        let c = self.col(column);
        for r in &mut self.rows[from - 1..] {
            r[c] = format!("{}", f(r[c].parse().unwrap()));
        }
        self
    }
    fn map(self, column: &str, f: impl Fn(f64) -> f64) -> Self {
        self.map_from(1, column, f)
    }
    fn text(&self) -> String {
        let mut s = self.header.join(",") + "\n";
        for r in &self.rows {
            s += &r.join(",");
            s += "\n";
        }
        s
    }
}

/// `rows` samples `dt_s` apart at a steady `v_kmh` on the flat, in work with
/// 5 kN of draft.
fn steady(rows: usize, dt_s: f64, v_kmh: f64) -> String {
    let mut csv = tractor_sweep::cycle::recording::COLUMNS.join(",") + "\n";
    for k in 0..rows {
        let (t, x) = (k as f64 * dt_s, v_kmh / 3.6 * dt_s * k as f64);
        csv += &format!(
            "{t:.1},1900,600,50,{v_kmh},{:.3},{x:.3},5,0,1,100\n",
            v_kmh * 1.005
        );
    }
    csv
}

const STEADY_TOML: &str = "operation = \"steady\"\ncone_index_kpa = 900\ntime_share = 1\n";

/// The altitude climbing `pct` % of the distance from 1-based row `from` on.
fn climb(mut t: Table, from: usize, pct: f64) -> Table {
    let (a, d) = (t.col("altitude_m"), t.col("distance_m"));
    let d0: f64 = t.rows[from - 1][d].parse().unwrap();
    for r in &mut t.rows[from - 1..] {
        let (alt, x): (f64, f64) = (r[a].parse().unwrap(), r[d].parse().unwrap());
        r[a] = format!("{:.3}", alt + pct / 100.0 * (x - d0));
    }
    t
}

/// Imports and preprocesses (as a run does) a cycle named my_field.csv.
fn run_cycle(csv: &str, toml: &str) -> Result<Recording, Error> {
    run_cycle_with(csv, toml, &PreprocessParams::default())
}

fn run_cycle_with(csv: &str, toml: &str, pp: &PreprocessParams) -> Result<Recording, Error> {
    let rec = load_from_str("my_field.csv", csv, toml)?;
    preprocess(&rec, &Tractor::default(), &SimParams::default(), pp)?;
    cycle_stats(&rec, &Tractor::default(), &SimParams::default(), pp)?;
    Ok(rec)
}

fn refused(r: Result<Recording, Error>) -> String {
    match r {
        Ok(_) => panic!("accepted bad input"),
        Err(e) => e.to_string(),
    }
}

/// The message names each part.
fn names(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "'{msg}' does not name {p}");
    }
}

fn input_at(msg: &str, file: &str, row: usize, column: &str, value: &str) {
    names(
        msg,
        &[
            file,
            &format!("row {row},"),
            &format!("column '{column}'"),
            &format!("value '{value}'"),
        ],
    );
}

// ---------- the committed cycles pass ----------

/// The config's value of `field` is refused with `value` and a reason holding `why`.
fn config_refused(toml: &str, field: &str, value: &str, why: &str) {
    match Config::from_toml_str(toml, "c.toml").and_then(|c| c.validate()) {
        Err(Error::Config {
            field: f,
            value: v,
            reason,
            ..
        }) => {
            assert_eq!((f.as_str(), v.as_str()), (field, value), "{toml}: {reason}");
            assert!(reason.contains(why), "{toml}: '{reason}' lacks '{why}'");
        }
        other => panic!("{toml}: {other:?}"),
    }
}

#[test]
fn committed_cycles_pass_every_limit() {
    for (name, csv, toml) in REFERENCE_FILES {
        let rec = run_cycle(csv, toml).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(rec.relaxed_limits().is_empty());
        // and from the folder, as a user's files
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("cycles")
            .join(name);
        assert_eq!(load(&path).unwrap().samples, rec.samples);
    }
}

// ---------- the cases of issue 12 ----------

#[test]
fn huge_engine_signals_are_refused_naming_the_limit() {
    let (t, toml) = Table::reference("seed_drill");
    for (column, limit) in [
        ("engine_speed_rpm", "engine_speed_rpm_max = 3000 rpm"),
        (
            "engine_ref_torque_nm",
            "engine_ref_torque_nm_max = 5000 N·m",
        ),
        ("pto_speed_rpm", "pto_speed_rpm_max = 2000 rpm"),
    ] {
        let msg = refused(run_cycle(
            &t.clone().set(200, column, "1e300").text(),
            &toml,
        ));
        input_at(&msg, "my_field.csv", 200, column, "1e300");
        names(&msg, &[limit]);
    }
}

#[test]
fn engine_speed_in_raw_can_units_is_refused() {
    // SPN 190 counts 0.125 rpm: a raw value is 8 × the speed
    let (t, toml) = Table::reference("tillage");
    let raw = t.clone().map("engine_speed_rpm", |n| 8.0 * n);
    let msg = refused(run_cycle(&raw.text(), &toml));
    input_at(&msg, "my_field.csv", 1, "engine_speed_rpm", "15600");
    // relaxing to the loosest allowed does not make 15 600 rpm plausible
    let relaxed = format!("{toml}\n[limits]\nengine_speed_rpm_max = 10000\n");
    refused(run_cycle(&raw.text(), &relaxed));
}

#[test]
fn a_relaxed_limit_accepts_and_is_listed() {
    // a fast-revving engine: 1.8 × the speed (3510 rpm), with the torque scaled
    // down so the power is the recording's
    let (t, toml) = Table::reference("tillage");
    let fast = t
        .map("engine_speed_rpm", |n| 1.8 * n)
        .map("engine_torque_pct", |p| p / 1.8);
    let msg = refused(run_cycle(&fast.text(), &toml));
    names(&msg, &["engine_speed_rpm_max = 3000 rpm", "[limits]"]);
    let relaxed = format!("{toml}\n[limits]\nengine_speed_rpm_max = 4000\n");
    let rec = run_cycle(&fast.text(), &relaxed).unwrap();
    assert_eq!(
        rec.relaxed_limits(),
        ["engine_speed_rpm_max = 4000 rpm (default 3000 rpm)"]
    );
}

#[test]
fn sidecar_limits_are_checked_on_their_line() {
    let (t, toml) = Table::reference("mowing");
    let line = toml.lines().count() + 3;
    for (entry, why) in [
        ("engine_speed_rpm_max = 20000", "at most 10000 rpm"),
        ("engine_speed_rpm_max = nan", "must be finite"),
        ("grid_points_max = 1e9", "cannot be changed"),
        ("engine_rpm_max = 4000", "not a limit"),
    ] {
        let side = format!("{toml}\n[limits]\n{entry}\n");
        let msg = refused(run_cycle(&t.text(), &side));
        let key = entry.split(' ').next().unwrap();
        names(
            &msg,
            &[
                "my_field.toml",
                &format!("row {line},"),
                &format!("'{key}'"),
                why,
            ],
        );
    }
}

#[test]
fn a_huge_last_distance_is_refused_before_allocating() {
    let (t, toml) = Table::reference("transport");
    let last = t.rows.len();
    for value in ["1e8", "1e300"] {
        let msg = refused(run_cycle(
            &t.clone().set(last, "distance_m", value).text(),
            &toml,
        ));
        input_at(&msg, "my_field.csv", last, "distance_m", value);
        names(&msg, &["step_speed_kmh_max"]);
    }
}

#[test]
fn the_grid_size_is_bounded_before_allocating() {
    // 2.1 km at 1 Hz and 10 km/h; at dx_m = 0.001 m that is 2.1 million points
    let (csv, toml) = (steady(757, 1.0, 10.0), STEADY_TOML);
    run_cycle(&csv, toml).unwrap();
    let fine = PreprocessParams {
        dx_m: 0.001,
        ..Default::default()
    };
    let msg = refused(run_cycle_with(&csv, toml, &fine));
    names(
        &msg,
        &[
            "grid_points_max = 2000000",
            "dx_m = 0.001",
            "column 'distance_m'",
        ],
    );
    // and a step below the config's range is refused before any cycle is read
    let tiny = PreprocessParams {
        dx_m: 1e-7,
        ..Default::default()
    };
    let msg = refused(run_cycle_with(&csv, toml, &tiny));
    names(&msg, &["preprocess.dx_m", "'1e-7'", "[0.001, 1] m"]);
}

#[test]
fn a_cycle_longer_than_one_operation_is_refused() {
    // 101.3 km at 57 km/h
    let msg = refused(run_cycle(&steady(6400, 1.0, 57.0), STEADY_TOML));
    names(
        &msg,
        &[
            "row 6400,",
            "column 'distance_m'",
            "length_m_max = 100000 m",
        ],
    );
    let relaxed = format!("{STEADY_TOML}[limits]\nlength_m_max = 200000\n");
    run_cycle(&steady(6400, 1.0, 57.0), &relaxed).unwrap();
}

#[test]
fn a_two_row_cycle_is_refused() {
    let (mut t, toml) = Table::reference("mowing");
    t.rows.truncate(2);
    let msg = refused(run_cycle(&t.text(), &toml));
    names(&msg, &["my_field.csv", "row 2,", "duration_s_min = 10 s"]);
}

#[test]
fn speed_contradicting_distance_is_refused() {
    let (t, toml) = Table::reference("seed_drill");
    // distance nine times what the speed says
    let msg = refused(run_cycle(
        &t.clone().map("distance_m", |x| 9.0 * x).text(),
        &toml,
    ));
    names(
        &msg,
        &[
            "my_field.csv",
            "column 'distance_m'",
            "speed_distance_mismatch_max = 0.25",
        ],
    );
    // and the speed nine times too small
    let slow = t
        .map("ground_speed_kmh", |v| v / 9.0)
        .map("wheel_speed_kmh", |v| v / 9.0);
    let msg = refused(run_cycle(&slow.text(), &toml));
    names(&msg, &["speed_distance_mismatch_max"]);
}

#[test]
fn a_100_km_jump_is_blamed_on_the_row_it_lands_on() {
    let (t, toml) = Table::reference("tillage");
    let msg = refused(run_cycle(
        &t.map_from(1000, "distance_m", |x| x + 100_000.0).text(),
        &toml,
    ));
    names(
        &msg,
        &[
            "row 1000,",
            "column 'distance_m'",
            "step_speed_kmh_max = 120 km/h",
        ],
    );
}

#[test]
fn a_one_sample_altitude_spike_is_refused() {
    let (t, toml) = Table::reference("transport");
    let alt = t.get(400, "altitude_m");
    for spike in [50.0, -3.0] {
        let v = format!("{:.3}", alt + spike);
        let msg = refused(run_cycle(
            &t.clone().set(400, "altitude_m", &v).text(),
            &toml,
        ));
        input_at(&msg, "my_field.csv", 400, "altitude_m", &v);
        names(&msg, &["altitude_spike_m_max = 2 m"]);
    }
    // a step of the same height that stays is no spike, but far too steep a grade
    let steep = t.map_from(400, "altitude_m", |a| a + 50.0);
    let msg = refused(run_cycle(&steep.text(), &toml));
    names(&msg, &["column 'altitude_m'"]);
}

#[test]
fn a_sudden_speed_change_is_refused() {
    let (t, toml) = Table::reference("mowing");
    let msg = refused(run_cycle(
        &t.set(300, "ground_speed_kmh", "45").text(),
        &toml,
    ));
    names(
        &msg,
        &[
            "column 'ground_speed_kmh'",
            "acceleration_mps2_max = 10 m/s²",
        ],
    );
}

#[test]
fn loads_the_engine_could_not_deliver_are_refused() {
    // wheel speed 1.3 × too high: a slip of 30 % needs more than twice the engine
    let (t, toml) = Table::reference("mowing");
    let msg = refused(run_cycle(
        &t.map("wheel_speed_kmh", |v| 1.3 * v).text(),
        &toml,
    ));
    names(
        &msg,
        &["column 'wheel_speed_kmh'", "power_balance_ratio_max = 2"],
    );
    // draft in daN (× 10): the tractor would tip or need 400 kW at the drawbar
    let (t, toml) = Table::reference("tillage");
    let msg = refused(run_cycle(
        &t.map("rear_draft_kn", |d| 10.0 * d).text(),
        &toml,
    ));
    names(&msg, &["column 'rear_draft_kn'"]);
}

#[test]
fn loads_against_an_engine_at_no_power_name_no_ratio() {
    // torque zeroed while the tractor pulls: a ratio over 0 kW would be 1e300
    let (t, toml) = Table::reference("tillage");
    let msg = refused(run_cycle(
        &t.map("engine_torque_pct", |_| 0.0).text(),
        &toml,
    ));
    names(
        &msg,
        &[
            "gives 0.0 kW",
            "no ratio (the engine gives no power)",
            "power_balance_ratio_max = 2",
        ],
    );
    assert!(!msg.contains("a ratio of"), "{msg}");
}

#[test]
fn zero_time_shares_and_repeated_operations_are_refused_for_the_mix() {
    let e = validate_time_shares([("tillage", 0.0), ("mowing", 0.0)]).unwrap_err();
    assert!(matches!(e, Error::Mix { .. }), "{e:?}");
    names(
        &e.to_string(),
        &["sum to 0", "tillage time_share 0", "mowing"],
    );
    let e = validate_time_shares([("a", 0.5), ("a", 0.5)]).unwrap_err();
    names(&e.to_string(), &["same operation", "a"]);
    let e = validate_time_shares([("a", f64::NAN)]).unwrap_err();
    names(&e.to_string(), &["NaN"]);
    assert!(validate_time_shares([]).is_err());
    assert_eq!(
        validate_time_shares([("a", 0.0), ("b", 0.25)]).unwrap(),
        0.25
    );
    // the reference demands pass
    let demands = tractor_sweep::cycle::reference_demands(
        &Tractor::default(),
        &SimParams::default(),
        &PreprocessParams::default(),
    )
    .unwrap();
    assert!((validate_mix(&demands).unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn nan_anywhere_is_refused() {
    let (t, toml) = Table::reference("fertilizing");
    for c in tractor_sweep::cycle::recording::COLUMNS {
        let msg = refused(run_cycle(&t.clone().set(7, c, "NaN").text(), &toml));
        input_at(&msg, "my_field.csv", 7, c, "NaN");
    }
    for key in ["width_m", "cone_index_kpa", "time_share"] {
        let bad: String = toml
            .lines()
            .map(|l| {
                if l.starts_with(key) {
                    format!("{key} = nan\n")
                } else {
                    format!("{l}\n")
                }
            })
            .collect();
        let msg = refused(run_cycle(&t.text(), &bad));
        names(&msg, &["my_field.toml", &format!("'{key}'"), "NaN"]);
    }
    let e = Config::from_toml_str("[sim]\nv_min_mps = nan\n", "c.toml")
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    names(&e, &["sim.v_min_mps", "NaN"]);
}

// ---------- exact locations ----------

#[test]
fn sidecar_unknown_and_duplicate_keys_are_on_their_line() {
    let (t, toml) = Table::reference("mowing");
    // line 3 is width_m
    let typo = toml.replacen("width_m", "widht_m", 1);
    assert!(typo.lines().nth(2).unwrap().starts_with("widht_m"));
    let msg = refused(run_cycle(&t.text(), &typo));
    names(&msg, &["my_field.toml", "row 3,", "widht_m"]);
    let dup = format!("{toml}width_m = 4.0\n");
    let line = toml.lines().count() + 1;
    let msg = refused(run_cycle(&t.text(), &dup));
    names(
        &msg,
        &[
            "my_field.toml",
            &format!("row {line},"),
            "width_m",
            "duplicate",
        ],
    );
}

#[test]
fn a_bad_time_or_distance_is_blamed_on_its_own_row() {
    let (t, toml) = Table::reference("seed_drill");
    // row 100's time between rows 100 and 101's: row 101 is correct
    let t101 = t.get(101, "time_s");
    let bad = format!("{}", t101 + 0.05);
    let msg = refused(run_cycle(&t.clone().set(100, "time_s", &bad).text(), &toml));
    input_at(&msg, "my_field.csv", 100, "time_s", &bad);
    // a time too small
    let msg = refused(run_cycle(
        &t.clone().set(100, "time_s", "0.0").text(),
        &toml,
    ));
    input_at(&msg, "my_field.csv", 100, "time_s", "0.0");
    // a distance too large, then too small
    let d = t.get(200, "distance_m");
    let big = format!("{:.3}", d + 2.0);
    let msg = refused(run_cycle(
        &t.clone().set(200, "distance_m", &big).text(),
        &toml,
    ));
    input_at(&msg, "my_field.csv", 200, "distance_m", &big);
    let msg = refused(run_cycle(&t.set(200, "distance_m", "1.000").text(), &toml));
    input_at(&msg, "my_field.csv", 200, "distance_m", "1.000");
}

#[test]
fn a_duplicated_column_is_refused() {
    let (mut t, toml) = Table::reference("mowing");
    t.header.push("rear_draft_kn".into());
    for r in &mut t.rows {
        r.push("0".into());
    }
    let msg = refused(run_cycle(&t.text(), &toml));
    names(
        &msg,
        &[
            "row 0,",
            "column 'rear_draft_kn'",
            "given twice (fields 8 and 12)",
        ],
    );
}

#[test]
fn non_utf8_gives_the_byte_offset_and_row() {
    let (t, toml) = Table::reference("mowing");
    let text = t.text();
    // a Latin-1 'µ' in row 3, column engine_torque_pct
    let line3: usize = text.lines().take(3).map(|l| l.len() + 1).sum();
    let field = text
        .lines()
        .nth(3)
        .unwrap()
        .match_indices(',')
        .nth(2)
        .unwrap()
        .0
        + 1;
    let mut bytes = text.into_bytes();
    bytes.insert(line3 + field, 0xb5);
    let e = load_from_bytes("my_field.csv", &bytes, toml.as_bytes()).unwrap_err();
    let offset = line3 + field;
    names(
        &e.to_string(),
        &[
            "my_field.csv",
            "row 3,",
            "column 'engine_torque_pct'",
            "\\xb5",
            &format!("byte offset {offset} (line 4)"),
        ],
    );
    let mut side = toml.clone().into_bytes();
    side.extend_from_slice(b"source = \"caf\xe9\"\n");
    let e = load_from_bytes("my_field.csv", t.text().as_bytes(), &side).unwrap_err();
    let line = toml.lines().count() + 1;
    names(
        &e.to_string(),
        &["my_field.toml", &format!("row {line},"), "\\xe9"],
    );
}

// ---------- maps ----------

const MAP_META: &str = "name = \"t\"\ncomponent = \"motor\"\nmachine = \"psm\"\nreference_power_kw = 10.0\n\
base_speed_rpm = 100.0\nmax_speed_rpm = 300.0\nmax_torque_nm = 20.0\ngears = 0\ngenerator = \"test\"\n";
const MAP_FULLLOAD: &str = "speed_rpm,torque_max_nm\n0,20\n100,20\n200,20\n300,10\n";

/// A 4 × 3 map (speeds 0..300 by 100, torques 0, 10, 20), one cell moved by `edit`.
fn map_csv(edit: impl Fn(usize, String) -> String) -> String {
    let mut s = String::from("speed_rpm,torque_nm,efficiency\n");
    let mut row = 0;
    for n in [0, 100, 200, 300] {
        for t in [0, 10, 20] {
            row += 1;
            let e = if n == 0 || t == 0 { 0.0 } else { 0.9 };
            s += &edit(row, format!("{n},{t},{e}"));
            s += "\n";
        }
    }
    s
}

fn map_refusal(csv: &str) -> String {
    load_map_from_str(csv, MAP_FULLLOAD, MAP_META, Path::new("m.csv"))
        .expect_err("refused")
        .to_string()
}

#[test]
fn a_non_regular_map_grid_is_blamed_on_the_offending_value() {
    load_map_from_str(
        &map_csv(|_, l| l),
        MAP_FULLLOAD,
        MAP_META,
        Path::new("m.csv"),
    )
    .unwrap();
    // the first step itself wrong (110 for 100 at data row 5): 110 is named, not 200
    let msg = map_refusal(&map_csv(
        |r, l| if r == 5 { "110,10,0.9".into() } else { l },
    ));
    names(
        &msg,
        &[
            "m.csv",
            "row 5,",
            "'speed_rpm'",
            "'110'",
            "nearest point 100",
        ],
    );
    // a whole speed line shifted (100 → 110 in rows 4–6)
    let msg = map_refusal(&map_csv(|r, l| {
        if (4..=6).contains(&r) {
            l.replacen("100,", "110,", 1)
        } else {
            l
        }
    }));
    names(&msg, &["row 4,", "'110'"]);
    // a whole speed line missing: blamed on the value after the gap
    let msg = map_refusal(&map_csv(|r, l| {
        if (7..=9).contains(&r) {
            l.replacen("200,", "300,", 1)
        } else {
            l
        }
    }));
    names(&msg, &["'speed_rpm'", "no point at 200"]);
}

#[test]
fn a_map_with_a_duplicated_column_or_bad_bytes_is_refused() {
    let csv = map_csv(|_, l| l + ",0.5").replacen("efficiency", "efficiency,efficiency", 1);
    names(
        &map_refusal(&csv),
        &["row 0,", "'efficiency'", "given twice"],
    );
    let mut bytes = map_csv(|_, l| l).into_bytes();
    bytes[40] = 0xff;
    let e = load_map_from_bytes(
        &bytes,
        MAP_FULLLOAD.as_bytes(),
        MAP_META.as_bytes(),
        Path::new("m.csv"),
    )
    .unwrap_err()
    .to_string();
    names(&e, &["m.csv", "byte offset 40", "\\xff"]);
    // a map TOML error is on the line of its key (the 10th)
    let meta = format!("{MAP_META}gears = 1\n");
    let e = load_map_from_str(&map_csv(|_, l| l), MAP_FULLLOAD, &meta, Path::new("m.csv"))
        .unwrap_err()
        .to_string();
    names(&e, &["m.toml", "row 10,", "gears"]);
}

// ---------- config ----------

#[test]
fn a_partial_tire_table_takes_the_axles_defaults() {
    let c = Config::from_toml_str("[tractor.front_tire]\nwidth_m = 0.6\n", "c.toml").unwrap();
    c.validate().unwrap();
    assert_eq!(c.tractor.front_tire.width_m, 0.6);
    assert_eq!(
        c.tractor.front_tire.diameter_m,
        Tire::FRONT_540_65_R24.diameter_m
    );
    assert_eq!(c.tractor.rear_tire, Tire::REAR_650_60_R38);
    let c = Config::from_toml_str("[tractor.rear_tire]\nwheel_mass_kg = 300\n", "c.toml").unwrap();
    assert_eq!(c.tractor.rear_tire.wheel_mass_kg, 300.0);
    assert_eq!(c.tractor.rear_tire.width_m, Tire::REAR_650_60_R38.width_m);
    assert_eq!(c.tractor.front_tire, Tire::FRONT_540_65_R24);
    // a typo inside the table is still refused, on its line
    let e = Config::from_toml_str("[tractor.front_tire]\n\nwidht_m = 0.6\n", "c.toml")
        .unwrap_err()
        .to_string();
    names(&e, &["widht_m", "line 3"]);
}

#[test]
fn config_numbers_out_of_their_documented_range_are_refused() {
    for (toml, field, value) in [
        ("[sim]\nv_min_mps = 50\n", "sim.v_min_mps", "50"),
        ("[sim]\nbattery_kwh = 1e300\n", "sim.battery_kwh", "1e300"),
        ("[sim]\nmax_stall_s = inf\n", "sim.max_stall_s", "inf"),
        (
            "[sim]\ntime_limit_factor = 1e9\n",
            "sim.time_limit_factor",
            "1000000000",
        ),
        ("[sim.soil]\ngt_a = -1\n", "sim.soil.gt_a", "-1"),
        ("[preprocess]\ndx_m = 1e-7\n", "preprocess.dx_m", "1e-7"),
        (
            "[preprocess]\naux_share = 1.0\n",
            "preprocess.aux_share",
            "1",
        ),
        ("[tractor]\nv_shift_kmh = 60\n", "tractor.v_shift_kmh", "60"),
        (
            "[tractor.front_tire]\ndiameter_m = 1e300\n",
            "tractor.front_tire.diameter_m",
            "1e300",
        ),
    ] {
        config_refused(toml, field, value, "");
    }
}

/// A documented range: field, lower bound and whether included, upper ditto,
/// and whether the field is an integer (its default has no decimal point).
type Range = (String, f64, bool, f64, bool, bool);

/// The range comments of src/default.toml, numeric bounds only.
fn documented_ranges() -> Vec<Range> {
    let mut section = String::new();
    let mut out = Vec::new();
    for line in tractor_sweep::config::DEFAULT_TOML.lines() {
        if let Some(h) = line.strip_prefix('[') {
            section = h.trim_end_matches(']').to_string();
            continue;
        }
        let (Some((key, value)), Some((_, comment))) = (line.split_once('='), line.split_once('#'))
        else {
            continue;
        };
        let integer = !value.split('#').next().unwrap().contains(['.', 'e']);
        let comment = comment.trim();
        let closed = match comment.chars().next() {
            Some('[') => true,
            Some('(') => false,
            _ => continue,
        };
        let Some((lo, rest)) = comment[1..].split_once(',') else {
            continue;
        };
        let Some(end) = rest.find([']', ')']) else {
            continue;
        };
        let hi_closed = rest[end..].starts_with(']');
        if let (Ok(lo), Ok(hi)) = (lo.trim().parse(), rest[..end].trim().parse()) {
            out.push((
                format!("{section}.{}", key.trim()),
                lo,
                closed,
                hi,
                hi_closed,
                integer,
            ));
        }
    }
    out
}

#[test]
fn default_toml_ranges_are_the_ones_enforced() {
    let ranges = documented_ranges();
    assert!(ranges.len() >= 40, "{} ranges", ranges.len());
    // Fields tied to another field: at a bound the other check may refuse.
    let tied = [
        "tractor.mass_kg",
        "tractor.mass_front_kg",
        "tractor.mass_rear_kg",
        "sim.max_stall_s",
        // v_shift_kmh ≤ v_max_kmh
        "tractor.v_max_kmh",
        // ≥ min: at its lower bound below the default min
        "space.ai_rear_kw.max_kw",
        "space.ai_front_kw.max_kw",
        "space.central_kw.max_kw",
        "space.wheel_kw.max_kw",
        // ≤ max: at its upper bound above the default max
        "space.ai_rear_kw.min_kw",
        "space.ai_front_kw.min_kw",
        "space.central_kw.min_kw",
        "space.wheel_kw.min_kw",
        "space.gear_step.min",
        // the Magic Formula must rise up to the slip limit: b, c and e together
        "sim.tire.magic_formula.b",
        "sim.tire.magic_formula.c",
        "sim.tire.magic_formula.e",
        "sim.tire.lugre.mu_c",
        // hybrid: the pack needs a string, the Shepherd pack its discharge
        // limit, and battery + generator must carry the motor
        "hybrid.motor_kw",
        "hybrid.battery.cell_r_ohm",
        "hybrid.battery.cell_capacity_ah",
        "hybrid.battery.pack_voltage_v",
        "hybrid.battery.discharge_power_kw",
        "hybrid.battery.pack_energy_kwh",
        "hybrid.generator.power_kw",
        "hybrid.cvt.ratio_min",
        // the supervisor's powers: p_d_opt ≤ the engine, p_b_max ≤ the charge limit
        "hybrid.engine.power_kw",
        "hybrid.battery.charge_power_kw",
        // gear_2_ratio ≤ gear_1_ratio
        "hybrid.amt.gear_1_ratio",
    ];
    for section in ["space", "gpu"] {
        assert!(
            ranges.iter().any(|r| r.0.starts_with(section)),
            "[{section}] has no documented ranges"
        );
    }
    let check = |field: &str, v: f64, integer: bool| {
        let (section, key) = field.rsplit_once('.').unwrap();
        let v = if integer {
            format!("{v}")
        } else {
            format!("{v:?}")
        };
        let text = format!("[{section}]\n{key} = {v}\n");
        match Config::from_toml_str(&text, "c.toml").and_then(|c| c.validate()) {
            Ok(()) => None,
            // a parse error (a negative count) names the key of its line
            Err(Error::Config { field: f, .. }) if !f.contains('.') => {
                Some(format!("{section}.{f}"))
            }
            Err(Error::Config { field: f, .. }) => Some(f),
            Err(e) => panic!("{e}"),
        }
    };
    for (field, lo, closed, hi, hi_closed, integer) in ranges {
        let check = |field: &str, v: f64| check(field, v, integer);
        let step = |x: f64| {
            if integer {
                1.0
            } else {
                1e-6 * x.abs().max(1.0)
            }
        };
        assert_eq!(
            check(&field, lo - step(lo)).as_deref(),
            Some(field.as_str()),
            "below {field}"
        );
        assert_eq!(
            check(&field, hi + step(hi)).as_deref(),
            Some(field.as_str()),
            "above {field}"
        );
        if closed {
            if !tied.contains(&field.as_str()) {
                assert_eq!(check(&field, lo), None, "{field} at {lo}");
            }
        } else {
            assert_eq!(
                check(&field, lo).as_deref(),
                Some(field.as_str()),
                "{field} at {lo}"
            );
        }
        if !hi_closed {
            assert_eq!(
                check(&field, hi).as_deref(),
                Some(field.as_str()),
                "{field} at {hi}"
            );
        } else if !tied.contains(&field.as_str()) {
            assert_eq!(check(&field, hi), None, "{field} at {hi}");
        }
    }
}

#[test]
fn a_config_file_that_is_not_utf8_gives_the_line() {
    let dir = std::env::temp_dir().join(format!("ts-config-utf8-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("c.toml");
    std::fs::write(&path, b"[sim]\n# \xe9t\xe9\nbattery_kwh = 80\n").unwrap();
    let e = Config::from_file(&path).unwrap_err().to_string();
    names(&e, &["c.toml", "row 2,", "byte offset 8 (line 2)", "\\xe9"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------- the CLI applies the same checks ----------

#[test]
fn cycles_info_refuses_what_a_run_refuses() {
    let exe = env!("CARGO_BIN_EXE_tractor-sweep");
    let dir = std::env::temp_dir().join(format!("ts-bad-input-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (t, toml) = Table::reference("seed_drill");
    let info = |csv: &str, side: &str| {
        std::fs::write(dir.join("my_field.csv"), csv).unwrap();
        std::fs::write(dir.join("my_field.toml"), side).unwrap();
        std::process::Command::new(exe)
            .args(["cycles", "info"])
            .arg(dir.join("my_field.csv"))
            .output()
            .unwrap()
    };
    let out = info(
        &t.clone().set(10, "engine_speed_rpm", "1e300").text(),
        &toml,
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    names(&err, &["my_field.csv", "row 10,", "engine_speed_rpm_max"]);
    let zero = toml.replace("time_share = 0.1", "time_share = 0.0");
    assert_ne!(zero, toml);
    let out = info(&t.text(), &zero);
    assert!(!out.status.success());
    names(&String::from_utf8_lossy(&out.stderr), &["sum to 0"]);
    // a relaxed limit is printed
    let relaxed = format!("{toml}\n[limits]\npto_speed_rpm_max = 2500\n");
    let out = info(&t.text(), &relaxed);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    names(
        &String::from_utf8_lossy(&out.stdout),
        &["seed_drill: limits relaxed in the sidecar: pto_speed_rpm_max = 2500 rpm (default 2000 rpm)"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------- the README tables are the code's ----------

#[test]
fn readme_limits_table_is_the_code_table() {
    let table = limits_markdown_table();
    assert!(
        README.contains(&table),
        "cycles/README.md lacks the limits table; it should read:\n{table}"
    );
}

/// One example of each refusal class of the importer, preprocessing, mix, maps
/// and config, as the README's table shows them.
fn refusal_examples() -> Vec<(&'static str, String)> {
    let (t, toml) = Table::reference("seed_drill");
    let csv = |t: Table| {
        run_cycle(&t.text(), &toml)
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let side = |s: &str| run_cycle(&t.text(), s).map(|_| ()).unwrap_err().to_string();
    let dir = std::env::temp_dir().join(format!("ts-refusals-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = |s: &str| {
        let path = dir.join("my.toml");
        std::fs::write(&path, s).unwrap();
        let msg = Config::from_file(&path).unwrap_err().to_string();
        msg.replace(&format!("{}/", dir.display()), "")
    };
    let mut dup = t.clone();
    dup.header.push("distance_m".into());
    dup.rows.iter_mut().for_each(|r| r.push("0".into()));
    let mut short = t.clone();
    short.rows.truncate(2);
    let mut bytes = t.text().into_bytes();
    let at = bytes.iter().position(|&b| b == b'\n').unwrap() + 5;
    bytes[at] = 0xb5;
    let out = vec![
        (
            "not a number",
            csv(t.clone().set(12, "ground_speed_kmh", "fast")),
        ),
        (
            "not finite (NaN, inf)",
            csv(t.clone().set(12, "altitude_m", "NaN")),
        ),
        (
            "missing column",
            csv(Table {
                header: t
                    .header
                    .iter()
                    .map(|h| h.replace("rear_draft_kn", "draft"))
                    .collect(),
                ..t.clone()
            }),
        ),
        ("duplicated column", csv(dup)),
        (
            "not UTF-8",
            load_from_bytes("my_field.csv", &bytes, toml.as_bytes())
                .map(|_| ())
                .unwrap_err()
                .to_string(),
        ),
        (
            "signal above its limit",
            csv(t.clone().set(12, "engine_speed_rpm", "1e300")),
        ),
        (
            "raw CAN units",
            csv(t.clone().map("engine_speed_rpm", |n| 8.0 * n)),
        ),
        (
            "signal below its limit",
            csv(t.clone().set(12, "rear_draft_kn", "-80")),
        ),
        (
            "hitch not 0/1",
            csv(t.clone().set(12, "hitch_in_work", "0.5")),
        ),
        (
            "time not increasing",
            csv(t.clone().set(12, "time_s", "1.25")),
        ),
        (
            "distance decreasing",
            csv(t.clone().set(12, "distance_m", "0.500")),
        ),
        (
            "gap in the log",
            csv(t.clone().map_from(12, "time_s", |x| x + 5.0)),
        ),
        (
            "jump between samples",
            csv(t.clone().map_from(12, "distance_m", |x| x + 100_000.0)),
        ),
        (
            "sudden speed change",
            csv(t.clone().set(300, "ground_speed_kmh", "45")),
        ),
        (
            "speed contradicts distance",
            csv(t.clone().map("distance_m", |x| 9.0 * x)),
        ),
        (
            "altitude spike",
            csv(t.clone().set(12, "altitude_m", "350")),
        ),
        ("too short", csv(short)),
        (
            "too long",
            run_cycle(&steady(6400, 1.0, 57.0), STEADY_TOML)
                .map(|_| ())
                .unwrap_err()
                .to_string(),
        ),
        ("grade too steep", csv(climb(t.clone(), 200, 60.0))),
        (
            "axle lifted",
            csv(t.clone().map("rear_draft_kn", |d| 15.0 * d)),
        ),
        (
            "power balance",
            csv(t.clone().map("wheel_speed_kmh", |v| 1.5 * v)),
        ),
        (
            "grid too large",
            run_cycle_with(
                &steady(757, 1.0, 10.0),
                STEADY_TOML,
                &PreprocessParams {
                    dx_m: 0.001,
                    ..Default::default()
                },
            )
            .map(|_| ())
            .unwrap_err()
            .to_string(),
        ),
        (
            "sidecar: unknown key",
            side(&toml.replacen("width_m", "widht_m", 1)),
        ),
        (
            "sidecar: duplicate key",
            side(&format!("{toml}width_m = 4.0\n")),
        ),
        (
            "sidecar: out of range",
            side(&toml.replacen("cone_index_kpa = 450.0", "cone_index_kpa = 0.0", 1)),
        ),
        (
            "sidecar: limit too loose",
            side(&format!("{toml}\n[limits]\nengine_speed_rpm_max = 20000\n")),
        ),
        (
            "sidecar: fixed limit",
            side(&format!("{toml}\n[limits]\ngrid_points_max = 1e9\n")),
        ),
        (
            "mix: shares sum to 0",
            validate_time_shares([("tillage", 0.0), ("mowing", 0.0)])
                .unwrap_err()
                .to_string(),
        ),
        (
            "mix: operation twice",
            validate_time_shares([("mowing", 0.5), ("mowing", 0.5)])
                .unwrap_err()
                .to_string(),
        ),
        ("config: out of range", config("[sim]\nv_min_mps = 50\n")),
        ("config: unknown key", config("[preprocess]\ndx = 0.1\n")),
        (
            "map: off the regular grid",
            map_refusal(&map_csv(
                |r, l| if r == 5 { "110,10,0.9".into() } else { l },
            )),
        ),
    ];
    std::fs::remove_dir_all(&dir).unwrap();
    out
}

#[test]
fn readme_refusal_table_shows_the_messages() {
    let mut table = String::from("| refusal | example message |\n|---|---|\n");
    for (class, msg) in refusal_examples() {
        table += &format!("| {class} | {} |\n", msg.replace('|', "\\|"));
    }
    assert!(
        README.contains(&table),
        "cycles/README.md lacks the refusal table; it should read:\n{table}"
    );
}

// ---------- the run side: bounded sizes, flags, adapters (issue 12) ----------

const EXE: &str = env!("CARGO_BIN_EXE_tractor-sweep");

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ts-run-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs the CLI in `dir` with `env` set: (exit code, stderr, stdout).
fn cli(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let mut cmd = std::process::Command::new(EXE);
    cmd.current_dir(dir).args(args).env_remove("WGPU_BACKEND");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

/// The manifest that marks a folder as an output set of this program.
const EARLIER_MANIFEST: &str = "kind = \"sweep\"\n[program]\nname = \"tractor-sweep\"\n";

/// An output folder holding one earlier result, to see that a refusal leaves it alone.
fn earlier_results(dir: &Path) -> std::path::PathBuf {
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("sweep.csv"), "earlier\n").unwrap();
    std::fs::write(out.join("manifest.toml"), EARLIER_MANIFEST).unwrap();
    out
}

fn untouched(out: &Path) {
    let mut names: Vec<_> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["manifest.toml", "sweep.csv"], "{}", out.display());
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.csv")).unwrap(),
        "earlier\n"
    );
}

/// One candidate (central motor, 150 kW, one gear): 5 lanes, well under a second.
const ONE_CANDIDATE: &str =
    "[space]\ntopologies = [\"central_motor\"]\nmachine_types = [\"psm\"]\n\
gears = [1]\ncentral_kw = { min_kw = 150.0, max_kw = 150.0, step_kw = 5.0 }\n";

/// The cases of issue 12's space: the config, the field and value named, a part of the reason.
const SPACE_CASES: &[(&str, &str, &str, &str)] = &[
    (
        "[space.ai_rear_kw]\nmax_kw = 1e300\n",
        "space.ai_rear_kw.max_kw",
        "1e300",
        "must be in [1, 1000] kW",
    ),
    (
        "[space]\nai_rear_kw = { step_kw = 1e-300 }\n",
        "space.ai_rear_kw.step_kw",
        "1e-300",
        "(150 − 50) / 1e-300 + 1 = 1.0e302 grid points, above the limit of 10000 per range",
    ),
    (
        "[space.central_kw]\nstep_kw = 1e-7\n",
        "space.central_kw.step_kw",
        "1e-7",
        "(220 − 70) / 1e-7 + 1 = 1500000001 grid points",
    ),
    (
        "[space.gear_step]\nstep = 1e-12\n",
        "space.gear_step.step",
        "1e-12",
        "above the limit of 10000 per range",
    ),
    (
        "[space.wheel_kw]\nmin_kw = nan\n",
        "space.wheel_kw.min_kw",
        "NaN",
        "must be in [1, 1000] kW",
    ),
    // 1001 rear × 701 front powers × (1 + 21 gear steps): 15.4 million
    (
        "[space]\ntopologies = [\"axle_individual\"]\nmachine_types = [\"psm\"]\n\
         [space.ai_rear_kw]\nstep_kw = 0.1\n[space.ai_front_kw]\nstep_kw = 0.1\n",
        "space",
        "15437422",
        "candidates (axle_individual 15437422), above the limit of 10000000 candidates",
    ),
    (
        "[gpu]\nworkgroup_size = 4096\n",
        "gpu.workgroup_size",
        "4096",
        "must be in [1, 1024]",
    ),
];

#[test]
fn a_design_space_too_large_is_refused_before_anything_is_enumerated() {
    let t0 = std::time::Instant::now();
    for &(toml, field, value, why) in SPACE_CASES {
        config_refused(toml, field, value, why);
    }
    // counted, not enumerated: 15 million candidates would take seconds and GBs
    assert!(t0.elapsed().as_secs_f64() < 1.0, "{:?}", t0.elapsed());
    use tractor_sweep::space::{candidate_count, enumerate, MAX_CANDIDATES};
    let c = Config::default();
    assert_eq!(candidate_count(&c.space), Some(15_224));
    assert!(candidate_count(&c.space).unwrap() <= MAX_CANDIDATES);
    // a partial range table keeps the default range's other fields
    let c = Config::from_toml_str("[space]\nai_rear_kw = { step_kw = 25 }\n", "c.toml").unwrap();
    c.validate().unwrap();
    assert_eq!(
        c.space.ai_rear_kw.values(),
        [50.0, 75.0, 100.0, 125.0, 150.0]
    );
    assert_eq!(
        candidate_count(&c.space),
        Some(enumerate(&c.space).len() as u64)
    );
}

#[test]
fn space_and_sweep_refuse_a_bad_space_and_write_nothing() {
    let dir = scratch("space");
    for (k, &(toml, field, value, why)) in SPACE_CASES.iter().enumerate() {
        let name = format!("c{k}.toml");
        std::fs::write(dir.join(&name), toml).unwrap();
        let (code, err, _) = cli(&dir, &["space", "--config", &name], &[]);
        assert_eq!(code, 1, "{toml}: {err}");
        names(
            &err,
            &[&name, &format!("'{field}'"), &format!("'{value}'"), why],
        );
        let out = earlier_results(&dir);
        let (code, err, _) = cli(&dir, &["sweep", "--config", &name, "--out", "out"], &[]);
        assert_eq!(code, 1, "{toml}: {err}");
        names(&err, &[&name, &format!("'{field}'")]);
        untouched(&out);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_above_the_documented_size_needs_allow_large() {
    use tractor_sweep::sweep::run::{refuse_large_run, LARGE_RUN_LANE_STEPS};
    assert!(refuse_large_run("sweep", 0.5 * LARGE_RUN_LANE_STEPS, false).is_ok());
    assert!(refuse_large_run("sweep", 2.0 * LARGE_RUN_LANE_STEPS, true).is_ok());
    assert!(refuse_large_run("sweep", f64::NAN, true).is_err());
    let e = refuse_large_run("sweep", 2.0 * LARGE_RUN_LANE_STEPS, false).unwrap_err();
    assert!(matches!(e, Error::Size { .. }), "{e:?}");
    names(
        &e.to_string(),
        &["'2.00e11'", "limit of 1e11 lane-steps", "--allow-large"],
    );
    // the default space at the smallest step the config allows: 2000 × the default run
    let dir = scratch("large");
    let out = earlier_results(&dir);
    let (code, err, _) = cli(
        &dir,
        &["sweep", "--dt", "1e-5", "--threads", "2", "--out", "out"],
        &[],
    );
    assert_eq!(code, 1, "{err}");
    names(
        &err,
        &[
            "sweep: estimated lane-steps: value '8.",
            "above the limit of 1e11 lane-steps",
            "on cpu (f64 reference",
            "--allow-large",
        ],
    );
    untouched(&out);
    // a run below it says what it is about to do, and on which backend
    std::fs::write(dir.join("one.toml"), ONE_CANDIDATE).unwrap();
    let (code, err, _) = cli(
        &dir,
        &[
            "sweep",
            "--config",
            "one.toml",
            "--backend",
            "cpu",
            "--out",
            "one",
        ],
        &[],
    );
    assert_eq!(code, 0, "{err}");
    names(
        &err,
        &[
            "estimate: ",
            " lane-steps, about ",
            " on cpu (f64 reference",
            // how long it could take (issue 26)
            "; up to ",
            " if every lane ran to its time limit",
        ],
    );
    assert!(dir.join("one/sweep.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every numeric flag refuses NaN, infinities and values out of its range,
/// naming the flag and the value, before anything is read or written.
#[test]
fn numeric_flags_refuse_non_finite_and_out_of_range_values() {
    let dir = scratch("flags");
    let cm = [
        "simulate",
        "--topology",
        "central_motor",
        "--power-central-kw",
        "150",
        "--trace",
        "t.csv",
    ];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut v = cm.to_vec();
        v.extend_from_slice(extra);
        v
    };
    let cases: Vec<(Vec<&str>, &str, &str)> = vec![
        (
            vec![
                "simulate",
                "--topology",
                "central_motor",
                "--power-central-kw",
                "NaN",
            ],
            "--power-central-kw",
            "NaN",
        ),
        (
            vec![
                "simulate",
                "--topology",
                "axle_individual",
                "--power-front-kw",
                "inf",
            ],
            "--power-front-kw",
            "inf",
        ),
        (with(&["--power-rear-kw=-5"]), "--power-rear-kw", "-5"),
        (
            with(&["--power-wheel-kw", "1e300"]),
            "--power-wheel-kw",
            "1e300",
        ),
        (
            with(&["--gears", "2", "--gear-step", "NaN"]),
            "--gear-step",
            "NaN",
        ),
        (with(&["--gear-step", "0.5"]), "--gear-step", "0.5"),
        (with(&["--gears", "3"]), "--gears", "3"),
        (with(&["--every-s", "0"]), "--every-s", "0"),
        (with(&["--dt", "NaN"]), "--dt", "NaN"),
        (vec!["sweep", "--dt", "1e-9"], "--dt", "1e-9"),
        (vec!["sweep", "--threads", "0"], "--threads", "0"),
        (vec!["bench", "--candidates", "0"], "--candidates", "0"),
        (vec!["check", "--lanes", "0"], "--lanes", "0"),
        (
            vec!["check", "--steps-per-dispatch", "70000"],
            "--steps-per-dispatch",
            "70000",
        ),
        (
            vec!["check", "--workgroup-size", "4096"],
            "--workgroup-size",
            "4096",
        ),
        (vec!["converge", "--steps-ms", "1,NaN"], "--steps-ms", "NaN"),
        (
            vec!["converge", "--reference-ms", "inf"],
            "--reference-ms",
            "inf",
        ),
        (
            vec!["cycles", "from-can", "x.log", "--out", "o", "--to=-inf"],
            "--to",
            "-inf",
        ),
    ];
    for (args, flag, value) in cases {
        let (code, err, _) = cli(&dir, &args, &[]);
        assert_eq!(code, 2, "{args:?}: {err}");
        names(
            &err,
            &[&format!("invalid value '{value}'"), &format!("'{flag} <")],
        );
    }
    // a zero power of the topology is refused by name too
    let (code, err, _) = cli(
        &dir,
        &[
            "simulate",
            "--topology",
            "central_motor",
            "--trace",
            "t.csv",
        ],
        &[],
    );
    assert_eq!(code, 1, "{err}");
    names(&err, &["--power-central-kw: value '0'", "> 0 kW"]);
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "nothing written"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn wgpu_backend_is_named_when_it_is_the_reason() {
    use tractor_sweep::gpu::context::parse_wgpu_backend;
    assert_eq!(
        parse_wgpu_backend("GL, vulkan").unwrap(),
        wgpu::Backends::GL | wgpu::Backends::VULKAN
    );
    for bad in ["nonsense", "", "gl,", "cuda"] {
        let e = parse_wgpu_backend(bad).unwrap_err();
        assert!(matches!(e, Error::Env { .. }), "{e:?}");
        names(
            &e.to_string(),
            &[
                "environment variable WGPU_BACKEND",
                &format!("value '{bad}'"),
                "accepted: vulkan (vk), metal (mtl), dx12 (d3d12), gl (gles, opengl)",
            ],
        );
    }
    let dir = scratch("adapter");
    std::fs::write(dir.join("one.toml"), ONE_CANDIDATE).unwrap();
    let out = earlier_results(&dir);
    // `auto` does not fall back to the CPU over a typo either
    for backend in ["gpu", "auto"] {
        let (code, err, _) = cli(
            &dir,
            &[
                "sweep",
                "--config",
                "one.toml",
                "--backend",
                backend,
                "--out",
                "out",
            ],
            &[("WGPU_BACKEND", "nonsense")],
        );
        assert_eq!(code, 1, "{err}");
        names(
            &err,
            &[
                "environment variable WGPU_BACKEND: value 'nonsense'",
                "not a wgpu backend",
            ],
        );
        untouched(&out);
    }
    // no adapter: the message says what was searched and why
    if cfg!(target_os = "linux") {
        let (code, err, _) = cli(
            &dir,
            &[
                "sweep",
                "--config",
                "one.toml",
                "--backend",
                "gpu",
                "--out",
                "out",
            ],
            &[("WGPU_BACKEND", "metal")],
        );
        assert_eq!(code, 1, "{err}");
        names(
            &err,
            &[
                "no adapter found",
                "WGPU_BACKEND=metal limits the search to no backend",
                "metal not available on this platform",
            ],
        );
        untouched(&out);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_lane_on_a_degenerate_cycle_ends_without_a_panic() {
    use tractor_sweep::cycle::Demand;
    use tractor_sweep::maps::{Library, MachineType};
    use tractor_sweep::model::drivetrain::PtoDrive;
    use tractor_sweep::model::lane::{simulate, Vehicle};
    use tractor_sweep::sweep::prepare::prepared_cycle;
    let lib = Library::embedded().unwrap();
    let sim = SimParams::default();
    let veh = Vehicle::new(&Tractor::default(), &sim);
    let pto = PtoDrive::new(lib.machine(MachineType::Psm), 10.0);
    let cand = tractor_sweep::space::enumerate(&Config::default().space)[100];
    let train = cand.drivetrain(&lib, &veh);
    for n in [0, 1, 2] {
        let d = Demand {
            name: "degenerate".into(),
            width_m: None,
            cone_index_kpa: 900.0,
            time_share: 1.0,
            recorded_duration_s: 1.0,
            dx_m: 0.1,
            v_target_mps: vec![1.0; n],
            draft_n: vec![0.0; n],
            slope_rad: vec![0.0; n],
            pto_torque_nm: vec![0.0; n],
            pto_speed_rpm: vec![0.0; n],
            in_work: vec![false; n],
            towed_mass_kg: 0.0,
        };
        let cycle = prepared_cycle(&d, &pto, &sim);
        // far beyond the grid, and NaN: clamped to its ends
        for x in [1e300, f64::INFINITY, -1e300, f64::NAN] {
            assert!(
                cycle.at(x).iter().all(|v| v.is_finite()),
                "{n} points, x {x}"
            );
        }
        let m = simulate(&train, &cycle, &veh, &lib, &sim, &mut ());
        assert!(m.energy_kwh.is_finite() && m.time_s.is_finite(), "{m:?}");
    }
}

/// README.md's table of run refusals: each row's command run for real in a
/// scratch folder (configs as `my.toml`), its message as printed.
fn run_refusal_examples() -> Vec<(&'static str, String, String)> {
    let dir = scratch("readme");
    let config = |toml: &str| {
        std::fs::write(dir.join("my.toml"), toml).unwrap();
    };
    let mut rows = Vec::new();
    let mut run = |class: &'static str, toml: Option<&str>, args: &[&str], env: &[(&str, &str)]| {
        if let Some(t) = toml {
            config(t);
        }
        let (code, err, _) = cli(&dir, args, env);
        assert_ne!(code, 0, "{class}: accepted");
        // the error and the lines after it up to a blank one (a list of
        // differences), on one line
        let at = err
            .find("error: ")
            .unwrap_or_else(|| panic!("{class}: {err}"));
        let msg = err[at + 7..]
            .lines()
            .map(str::trim)
            .take_while(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join(" ");
        let env: String = env.iter().map(|(k, v)| format!("{k}={v} ")).collect();
        rows.push((class, format!("{env}tractor-sweep {}", args.join(" ")), msg));
    };
    let space = |k: usize| Some(SPACE_CASES[k].0);
    let sweep = ["sweep", "--config", "my.toml"];
    run("power range out of bounds", space(0), &sweep, &[]);
    run("range with too many points", space(2), &sweep, &[]);
    run("range step that overflows", space(1), &sweep, &[]);
    run(
        "too many candidates",
        space(5),
        &["space", "--config", "my.toml"],
        &[],
    );
    run("[gpu] out of range", space(6), &sweep, &[]);
    run(
        "run above the documented size",
        None,
        &["sweep", "--dt", "1e-5", "--threads", "2"],
        &[],
    );
    run(
        "flag not finite",
        None,
        &[
            "simulate",
            "--topology",
            "central_motor",
            "--power-central-kw",
            "NaN",
        ],
        &[],
    );
    run("flag out of range", None, &["sweep", "--dt", "1e-9"], &[]);
    run(
        "count flag out of range",
        None,
        &["sweep", "--threads", "0"],
        &[],
    );
    config(ONE_CANDIDATE);
    run(
        "WGPU_BACKEND not a backend",
        None,
        &["sweep", "--config", "my.toml", "--backend", "gpu"],
        &[("WGPU_BACKEND", "nonsense")],
    );
    if cfg!(target_os = "linux") {
        run(
            "no adapter on the backends searched",
            None,
            &["sweep", "--config", "my.toml", "--backend", "gpu"],
            &[("WGPU_BACKEND", "metal")],
        );
    }
    // issue 26
    let hybrid = |range: &str| format!("[space]\ntopologies = [\"series_amt\"]\n{range}\n");
    run(
        "hybrid size out of range",
        Some(&hybrid(
            "engine_kw = { min_kw = -157.0, max_kw = 157.0, step_kw = 157.0 }",
        )),
        &sweep,
        &[],
    );
    run(
        "hybrid range with a NaN",
        Some(&hybrid(
            "generator_kw = { min_kw = nan, max_kw = 141.0, step_kw = 10.0 }",
        )),
        &sweep,
        &[],
    );
    run(
        "speed factor out of range",
        Some("[space]\nspeed_factors = [1e-9]\n"),
        &sweep,
        &[],
    );
    run(
        "design implausible as a whole",
        Some(
            "[space]\ntopologies = [\"four_wheel_individual\"]\n\
             wheel_kw = { min_kw = 500.0, max_kw = 1000.0, step_kw = 500.0 }\n",
        ),
        &sweep,
        &[],
    );
    run(
        "unknown key, with the nearest names",
        Some("[sim.tire.cycles]\ntillage = { model = \"magic_formula\", sett = \"hard\" }\n"),
        &sweep,
        &[],
    );
    run(
        "key naming no cycle",
        Some("[space.draft_c_over_a]\ntilage = 0.1\n"),
        &sweep,
        &[],
    );
    run(
        "lanes at their time limits",
        Some("[space]\nspeed_factors = [0.1]\n[sim]\ntime_limit_factor = 100\n"),
        &[
            "sweep",
            "--config",
            "my.toml",
            "--dt",
            "0.005",
            "--threads",
            "2",
        ],
        &[],
    );
    std::fs::create_dir_all(dir.join("mine")).unwrap();
    for f in ["README.md", "config.toml", "notes.txt"] {
        std::fs::write(dir.join("mine").join(f), "mine\n").unwrap();
    }
    run(
        "--out holds the user's files",
        Some(ONE_CANDIDATE),
        &["sweep", "--config", "my.toml", "--out", "mine"],
        &[],
    );
    // hybrid shards and a checkpoint with another engine map
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("cycles/hybrid");
    for f in ["config.toml", "z2p_ploughing.csv", "z2p_ploughing.toml"] {
        std::fs::copy(root.join(f), dir.join(f.replace("config", "hybrid"))).unwrap();
    }
    maps_dir(&dir, true);
    let hy = |out: &'static str, extra: &[&'static str]| {
        hybrid_sweep(("hybrid.toml", "z2p_ploughing.csv"), out, extra)
    };
    for args in [
        hy("a", &["--shard", "1/2"]),
        hy("b", &["--shard", "2/2", "--maps", "maps-other-engine"]),
    ] {
        assert_eq!(cli(&dir, &args, &[]).0, 0, "{args:?}");
    }
    run(
        "merge of shards with another engine map",
        None,
        &["merge", "a", "b", "--out", "merged"],
        &[],
    );
    let first = hy("r", &["--checkpoint-every", "1"]);
    assert_ne!(
        cli(&dir, &first, &[("TRACTOR_SWEEP_FAULT", "chunk-1")]).0,
        0
    );
    let mut resume = first.clone();
    resume.extend(["--resume", "--maps", "maps-other-engine"]);
    run("resume with another engine map", None, &resume, &[]);
    std::fs::remove_dir_all(&dir).unwrap();
    rows
}

#[test]
fn readme_run_refusal_table_shows_the_messages() {
    const MAIN_README: &str = include_str!("../README.md");
    let mut table = String::from("| refusal | command | message |\n|---|---|---|\n");
    for (class, command, msg) in run_refusal_examples() {
        table += &format!(
            "| {class} | `{}` | {} |\n",
            command.replace('|', "\\|"),
            msg.replace('|', "\\|")
        );
    }
    if cfg!(target_os = "linux") {
        assert!(
            MAIN_README.contains(&table),
            "README.md lacks the run refusal table; it should read:\n{table}"
        );
    }
}

/// Non-physical tire sets are refused with the field and value (issue 8): a
/// Magic Formula that folds back before the slip limit, D ≤ 0, μ_s < μ_c, and a
/// per-cycle entry that names no cycle.
#[test]
fn non_physical_tire_sets_are_refused_with_field_and_value() {
    for (toml, field, value) in [
        (
            "[sim.tire.magic_formula]\nb = 40.0\n",
            "sim.tire.magic_formula.c",
            "1.6",
        ),
        (
            "[sim.tire.magic_formula]\nd = 0.0\n",
            "sim.tire.magic_formula.d",
            "0",
        ),
        (
            "[sim.tire.lugre]\nmu_s = 0.4\n",
            "sim.tire.lugre.mu_s",
            "0.4",
        ),
        (
            "[sim.tire.lugre]\nsigma0_per_m = -1.0\n",
            "sim.tire.lugre.sigma0_per_m",
            "-1",
        ),
    ] {
        config_refused(toml, field, value, "");
    }
    let e = Config::from_toml_str("[sim.tire.magic_formula]\nb = 40.0\n", "c.toml")
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("must rise on [0, slip_limit"), "{e}");
    // a per-cycle model for a cycle that is not there
    let dir = std::env::temp_dir().join(format!("ts-tire-cycles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, "[sim.tire.cycles]\ntilage = \"lugre\"\n").unwrap();
    let err = tractor_sweep::sweep::Inputs::load(&tractor_sweep::sweep::Sources {
        config: Some(cfg.clone()),
        ..Default::default()
    })
    .err()
    .expect("refused")
    .to_string();
    assert!(
        err.contains("sim.tire.cycles.tilage") && err.contains("tillage"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Objectives that cannot rank (not a column, non-numeric, too few, twice) are
/// refused with the field and value, before any lane runs; nothing is written.
#[test]
fn bad_objectives_are_refused_before_simulating() {
    let dir = scratch("objectives");
    let out = earlier_results(&dir);
    let cases = [
        (
            "minimise = [\"mix_energy_kwh_per_h\", \"kwh_per_ha\"]\n",
            "objectives.minimise",
            "kwh_per_ha",
            "similar: tillage_kwh_per_ha",
        ),
        (
            "minimise = [\"mix_energy_kwh_per_h\"]\nmaximise = [\"topology\"]\n",
            "objectives.maximise",
            "topology",
            "not a numeric design measure",
        ),
        (
            "minimise = []\n",
            "objectives",
            "0 objectives",
            "give 2 to 4 objectives",
        ),
        (
            "minimise = [\"gears\", \"gears\"]\n",
            "objectives.minimise",
            "gears",
            "listed twice",
        ),
        (
            "minimise = [\"mix_energy_kwh_per_h\"]\nmaximise = [\"tillage_completed\"]\n",
            "objectives.maximise",
            "tillage_completed",
            "not a numeric design measure",
        ),
    ];
    for (objectives, field, value, reason) in cases {
        let cfg = dir.join("c.toml");
        std::fs::write(&cfg, format!("{ONE_CANDIDATE}[objectives]\n{objectives}")).unwrap();
        let (code, err, _) = cli(
            &dir,
            &[
                "sweep",
                "--backend",
                "cpu",
                "--config",
                "c.toml",
                "--out",
                "out",
            ],
            &[],
        );
        assert_ne!(code, 0, "{objectives}");
        for part in [field, value, reason] {
            assert!(err.contains(part), "{objectives}: '{part}' not in {err}");
        }
        assert!(!err.contains("simulation"), "ran before refusing: {err}");
        untouched(&out);
    }
}

// ---------- issue 26: nothing absurd gets through ----------

#[test]
fn implausible_hybrid_sizes_are_refused_naming_field_value_and_range() {
    let sized = |range: &str| format!("[space]\ntopologies = [\"series_amt\"]\n{range}\n");
    let engine = "must be in [10, 1000] kW (tractor engines";
    for (toml, field, value, why) in [
        // the −157 kW engine that ran as a feasible design of 264 − 157 kW
        (
            sized("engine_kw = { min_kw = -157.0, max_kw = 157.0, step_kw = 157.0 }"),
            "space.engine_kw.min_kw",
            "-157",
            engine,
        ),
        (
            sized("engine_kw = { min_kw = 157.0, max_kw = 1e9, step_kw = 1e8 }"),
            "space.engine_kw.max_kw",
            "1000000000",
            engine,
        ),
        (
            sized("engine_kw = { min_kw = 0.0, max_kw = 0.0, step_kw = 1.0 }"),
            "space.engine_kw.min_kw",
            "0",
            engine,
        ),
        (
            sized("battery_kwh = { min = 15.0, max = 1e12, step = 5.0 }"),
            "space.battery_kwh.max",
            "1000000000000",
            "must be in [1, 2000] kWh",
        ),
        // NaN, a zero step and min > max were "more than 2^64 candidates"
        (
            sized("generator_kw = { min_kw = nan, max_kw = 141.0, step_kw = 10.0 }"),
            "space.generator_kw.min_kw",
            "NaN",
            "must be in [1, 2000] kW",
        ),
        (
            sized("hybrid_motor_kw = { min_kw = 200.0, max_kw = 264.0, step_kw = 0.0 }"),
            "space.hybrid_motor_kw.step_kw",
            "0",
            "must be in (0, 1000] kW",
        ),
        (
            sized("engine_kw = { min_kw = 200.0, max_kw = 100.0, step_kw = 10.0 }"),
            "space.engine_kw.max_kw",
            "100",
            "must be ≥ min_kw (200)",
        ),
        (
            "[hybrid.engine]\npower_kw = -157.0\n".into(),
            "hybrid.engine.power_kw",
            "-157",
            engine,
        ),
        (
            "[hybrid.battery]\npack_energy_kwh = 1e12\n".into(),
            "hybrid.battery.pack_energy_kwh",
            "1000000000000",
            "must be in [1, 2000] kWh",
        ),
    ] {
        config_refused(&toml, field, value, why);
    }
}

#[test]
fn implausible_config_numbers_are_refused_naming_field_value_and_range() {
    for (toml, field, value, why) in [
        (
            "[space]\nspeed_factors = [1e-9]\n",
            "space.speed_factors",
            "1e-9",
            "must be in [0.1, 3] (a tenth",
        ),
        (
            "[tractor.rear_tire]\nwidth_m = 1e-300\n",
            "tractor.rear_tire.width_m",
            "1e-300",
            "must be in [0.1, 1.5] m",
        ),
        (
            "[tractor]\nwheelbase_m = 1e-9\n",
            "tractor.wheelbase_m",
            "1e-9",
            "must be in [0.5, 6] m",
        ),
        (
            "[tractor]\neta_diff = 0.0001\n",
            "tractor.eta_diff",
            "0.0001",
            "must be in [0.5, 1] (one gear stage",
        ),
        (
            "[sim.tire.lugre]\nsigma0_per_m = 1e-9\n",
            "sim.tire.lugre.sigma0_per_m",
            "1e-9",
            "must be in [1, 1000] 1/m",
        ),
        (
            "[sim.slip_control]\ndown_per_s = 1e9\n",
            "sim.slip_control.down_per_s",
            "1000000000",
            "must be in (0, 100] 1/s",
        ),
        // each motor plausible, the design not: 4 × 1000 kW on 6.38 t
        (
            "[space]\ntopologies = [\"four_wheel_individual\"]\n\
             wheel_kw = { min_kw = 500.0, max_kw = 1000.0, step_kw = 500.0 }\n",
            "space",
            "627 kW/t",
            "the strongest design has 4000 kW installed on a tractor of 6380 kg",
        ),
    ] {
        config_refused(toml, field, value, why);
    }
    // every committed config passes
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for f in [
        "cycles/4wid/config.toml",
        "cycles/hybrid/config.toml",
        "cycles/studies/energy_vs_capacity.toml",
        "benches/families.toml",
        "benches/fine.toml",
    ] {
        Config::from_file(&root.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
}

#[test]
fn implausible_sidecar_numbers_are_refused_on_their_line() {
    let (t, toml) = Table::reference("seed_drill");
    let line = |key: &str| toml.lines().position(|l| l.starts_with(key)).unwrap() + 1;
    for (key, from, to, why) in [
        // kWh/ha was 6e302
        (
            "width_m",
            "width_m = 3.0",
            "width_m = 1e-300",
            "must be in [0.3, 60] m",
        ),
        // the preprocessing invented 48 kW of PTO power
        (
            "cone_index_kpa",
            "cone_index_kpa = 450.0",
            "cone_index_kpa = 1e-6",
            "must be in [50, 10000] kPa",
        ),
    ] {
        let side = toml.replace(from, to);
        assert_ne!(side, toml);
        let msg = refused(run_cycle(&t.text(), &side));
        let value = to.split(" = ").nth(1).unwrap();
        names(
            &msg,
            &[
                "my_field.toml",
                &format!("row {},", line(key)),
                &format!("'{key}'"),
                &format!("'{value}'"),
                why,
            ],
        );
    }
    let side = format!("{STEADY_TOML}trailer_mass_kg = 1e9\n");
    let msg = refused(run_cycle(&steady(200, 0.1, 5.0), &side));
    names(
        &msg,
        &["'trailer_mass_kg'", "'1000000000'", "[100, 60000] kg"],
    );
    // derived: 60 kW for 200 s over 0.3 m × 16.7 m is 6600 kWh/ha
    let side = format!("{STEADY_TOML}width_m = 0.3\n");
    let msg = refused(run_cycle(&steady(2001, 0.1, 0.3), &side));
    names(
        &msg,
        &[
            "my_field.toml",
            "row 4,",
            "'width_m'",
            "kWh/ha: the energy per hectare must be in [0, 5000] kWh/ha",
        ],
    );
}

#[test]
fn readme_range_tables_are_the_code_table() {
    use tractor_sweep::plausible::ranges_markdown_table;
    const MAIN_README: &str = include_str!("../README.md");
    for (doc, text, sidecar) in [
        ("README.md", MAIN_README, false),
        ("cycles/README.md", README, true),
    ] {
        let table = ranges_markdown_table(sidecar);
        assert!(
            text.contains(&table),
            "{doc} lacks the plausibility table; it should read:\n{table}"
        );
    }
}

/// Every subcommand with hostile arguments in each path or name slot (a
/// byte that is not UTF-8, empty, missing, a folder, "-") ends with an error
/// or a result, never a panic (exit 101) nor a signal.
#[cfg(unix)]
#[test]
fn hostile_arguments_never_panic() {
    use std::ffi::OsString;
    use std::os::unix::ffi::OsStringExt;
    let dir = scratch("hostile");
    std::fs::write(
        dir.join("tiny.toml"),
        format!("{ONE_CANDIDATE}[sim]\ndt_s = 0.1\n"),
    )
    .unwrap();
    let log = Path::new(env!("CARGO_MANIFEST_DIR")).join("cycles/examples/seed_drill.candump.log");
    let log = log.to_str().unwrap();
    let folder = dir.join("a-folder");
    std::fs::create_dir_all(&folder).unwrap();
    let hostile: Vec<OsString> = vec![
        OsString::from_vec(b"bad\xff".to_vec()),
        "".into(),
        "/nonexistent/x".into(),
        folder.clone().into(),
        "-".into(),
    ];
    let cpu = ["--backend", "cpu"];
    let tiny = ["--config", "tiny.toml"];
    let templates: Vec<Vec<&str>> = vec![
        vec!["cycles", "info", "H"],
        vec!["cycles", "from-can", "H", "--out", "can"],
        vec!["cycles", "from-can", log, "--out", "H"],
        vec!["cycles", "from-can", log, "--out", "can", "--dbc", "H"],
        vec!["cycles", "from-can", log, "--out", "can", "--name", "H"],
        vec!["maps", "info", "--dir", "H"],
        vec!["maps", "engine", "--dir", "H"],
        vec!["maps", "plot", "H"],
        vec!["maps", "plot", "psm_motor", "--out", "H"],
        vec!["space", "--config", "H"],
        [&["sweep"], &tiny[..], &cpu, &["--out", "H"]].concat(),
        [&["sweep"], &cpu[..], &["--config", "H", "--out", "o"]].concat(),
        [
            &["sweep"],
            &tiny[..],
            &cpu,
            &["--cycles", "H", "--out", "o"],
        ]
        .concat(),
        [&["sweep"], &tiny[..], &cpu, &["--maps", "H", "--out", "o"]].concat(),
        [&["sweep"], &tiny[..], &cpu, &["--shard", "H", "--out", "o"]].concat(),
        [
            &["sweep"],
            &tiny[..],
            &cpu,
            &["--shard", "1/2", "--out", "H{k}"],
        ]
        .concat(),
        vec!["merge", "H", "--out", "m"],
        vec!["merge", "o", "--out", "H"],
        [
            &["simulate"],
            &tiny[..],
            &["--id", "0", "--cycle", "tillage", "--trace", "H"],
        ]
        .concat(),
        [
            &["simulate"],
            &tiny[..],
            &["--id", "0", "--cycle", "H", "--trace", "t.csv"],
        ]
        .concat(),
        [&["bench"], &cpu[..], &["--config", "H"]].concat(),
        vec!["check", "--config", "H"],
        vec!["converge", "--config", "H"],
        vec!["optimize", "--config", "H"],
        vec!["paper", "--config", "H"],
        vec!["scenario", "4wid", "--write-cycles", "H"],
    ];
    let t0 = std::time::Instant::now();
    for t in &templates {
        for h in &hostile {
            // "H" stands for the hostile argument, "H{k}" for it with a suffix
            let args: Vec<OsString> = t
                .iter()
                .map(|a| match a.strip_prefix('H') {
                    Some(rest) => {
                        let mut x = h.clone();
                        x.push(rest);
                        x
                    }
                    None => OsString::from(a),
                })
                .collect();
            let out = std::process::Command::new(EXE)
                .current_dir(&dir)
                .args(&args)
                .env_remove("WGPU_BACKEND")
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(
                out.status.code().is_some_and(|c| c != 101),
                "{args:?}: {:?}\n{err}",
                out.status
            );
        }
    }
    // a sweep into a folder and over a cycle whose names are not UTF-8
    // finishes (it panicked after the whole simulation, exit 101)
    let ref_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("cycles");
    let stem = OsString::from_vec(b"till\xffage".to_vec());
    for ext in ["csv", "toml"] {
        let mut name = stem.clone();
        name.push(format!(".{ext}"));
        std::fs::copy(ref_dir.join(format!("tillage.{ext}")), dir.join(name)).unwrap();
    }
    let mut csv = stem.clone();
    csv.push(".csv");
    let out_dir = OsString::from_vec(b"out\xff".to_vec());
    let out = std::process::Command::new(EXE)
        .current_dir(&dir)
        .args([
            "sweep",
            "--config",
            "tiny.toml",
            "--backend",
            "cpu",
            "--cycles",
        ])
        .arg(&csv)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let manifest = std::fs::read_to_string(dir.join(&out_dir).join("manifest.toml")).unwrap();
    assert!(manifest.contains("till\u{fffd}age.csv"), "{manifest}");
    assert!(t0.elapsed().as_secs() < 120, "{:?}", t0.elapsed());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Unknown keys at every level of every TOML the program reads are refused
/// with the key's dotted path and the nearest known names: a typo inside
/// `[sim.tire.cycles]` or `[space.draft_c_over_a]` no longer drops silently.
#[test]
fn unknown_keys_are_refused_at_every_level_with_the_nearest_names() {
    for (toml, field, why) in [
        (
            "[sim.tire.cycles]\ntillage = { model = \"magic_formula\", sett = \"hard\" }\n",
            "sim.tire.cycles.tillage.sett",
            "line 2: unknown field `sett`, expected `model` or `set`; did you mean `set`?",
        ),
        (
            "[sim.tire.cycles.tillage]\nmodel = \"lugre\"\nsett = \"hard\"\n",
            "sim.tire.cycles.tillage.sett",
            "line 3: unknown field `sett`",
        ),
        (
            "[space]\nai_rear_kw = { min_kw = 50.0, max = 100.0 }\n",
            "space.ai_rear_kw.max",
            "did you mean `max_kw`?",
        ),
        (
            "[tractor.front_tyre]\nwidth_m = 0.6\n",
            "tractor.front_tyre",
            "did you mean `front_tire`?",
        ),
        (
            "[hybrid.battery]\nsoc_mn = 0.2\n",
            "hybrid.battery.soc_mn",
            "did you mean `soc_min`?",
        ),
    ] {
        match Config::from_toml_str(toml, "c.toml") {
            Err(Error::Config {
                field: f, reason, ..
            }) => {
                assert_eq!(f, field, "{toml}");
                assert!(reason.contains(why), "{toml}: {reason}");
            }
            other => panic!("{toml}: {other:?}"),
        }
    }
    // keys that name a cycle: checked against the run's cycles
    let dir = scratch("cycle-keys");
    for (toml, field) in [
        (
            "[space.draft_c_over_a]\ntilage = 0.1\n",
            "space.draft_c_over_a.tilage",
        ),
        (
            "[sim.tire.cycles]\nmowng = \"lugre\"\n",
            "sim.tire.cycles.mowng",
        ),
    ] {
        let cfg = dir.join("c.toml");
        std::fs::write(&cfg, toml).unwrap();
        let err = tractor_sweep::sweep::Inputs::load(&tractor_sweep::sweep::Sources {
            config: Some(cfg),
            ..Default::default()
        })
        .err()
        .expect("refused")
        .to_string();
        names(
            &err,
            &[&format!("'{field}'"), "no cycle of that name; did you mean"],
        );
    }
    // the default tillage entry may stay when no tillage cycle is run
    let (t, side) = Table::reference("mowing");
    std::fs::write(dir.join("mowing.csv"), t.text()).unwrap();
    std::fs::write(dir.join("mowing.toml"), side).unwrap();
    assert!(
        tractor_sweep::sweep::Inputs::load(&tractor_sweep::sweep::Sources {
            cycles: vec![dir.join("mowing.csv")],
            ..Default::default()
        })
        .is_ok()
    );
    // a map's and a sidecar's metadata
    let meta = MAP_META.replace("reference_power_kw", "reference_power_kW");
    let e = load_map_from_str(&map_csv(|_, l| l), MAP_FULLLOAD, &meta, Path::new("m.csv"))
        .unwrap_err()
        .to_string();
    names(
        &e,
        &[
            "m.toml",
            "reference_power_kW",
            "did you mean `reference_power_kw`?",
        ],
    );
    let (t, toml) = Table::reference("mowing");
    let typo = toml.replacen("cone_index_kpa", "cone_index_kPa", 1);
    names(
        &refused(run_cycle(&t.text(), &typo)),
        &[
            "my_field.toml",
            "cone_index_kPa",
            "did you mean `cone_index_kpa`?",
        ],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------- issue 26: every input identified; merge and resume refuse what differs ----------

/// The committed maps copied into `dir`, the engine map's sidecar changed
/// (another engine map) or left out (`engine` false).
fn maps_dir(dir: &Path, engine: bool) -> std::path::PathBuf {
    let to = dir.join(if engine {
        "maps-other-engine"
    } else {
        "maps-no-engine"
    });
    std::fs::create_dir_all(&to).unwrap();
    let from = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps");
    for e in std::fs::read_dir(&from).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        let is_engine = name.starts_with("diesel_157kw");
        if (name.ends_with(".csv") || name.ends_with(".toml")) && (engine || !is_engine) {
            let mut text = std::fs::read_to_string(from.join(&name)).unwrap();
            if is_engine && name.ends_with(".toml") {
                text = text.replacen("generator = \"", "generator = \"re-measured: ", 1);
            }
            std::fs::write(to.join(&name), text).unwrap();
        }
    }
    to
}

/// The committed hybrid config and its cycle.
const HYBRID: (&str, &str) = (
    concat!(env!("CARGO_MANIFEST_DIR"), "/cycles/hybrid/config.toml"),
    concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cycles/hybrid/z2p_ploughing.csv"
    ),
);

/// A sweep of the hybrid paper's four designs (`files`: config and cycle)
/// at dt = 0.1 s (a second).
fn hybrid_sweep<'a>(files: (&'a str, &'a str), out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "sweep",
        "--config",
        files.0,
        "--cycles",
        files.1,
        "--dt",
        "0.1",
        "--backend",
        "cpu",
        "--out",
        out,
    ];
    v.extend_from_slice(extra);
    v
}

#[test]
fn merge_and_resume_refuse_another_engine_map_naming_it() {
    use common::cli::{cmd, fails, ok, s};
    let dir = scratch("engine-map");
    let other = maps_dir(&dir, true);
    let (a, b) = (dir.join("a"), dir.join("b"));
    ok(&hybrid_sweep(HYBRID, s(&a), &["--shard", "1/2"]));
    ok(&hybrid_sweep(
        HYBRID,
        s(&b),
        &["--shard", "2/2", "--maps", s(&other)],
    ));
    let err = fails(&["merge", s(&a), s(&b), "--out", s(&dir.join("m"))]);
    names(
        &err,
        &[
            "the shards are not of one sweep; nothing was written",
            "map diesel_157kw.toml: ",
        ],
    );
    assert!(!dir.join("m").exists());
    // a hybrid run killed after its first chunk, resumed with the other map
    let out = dir.join("r");
    let first = hybrid_sweep(HYBRID, s(&out), &["--checkpoint-every", "1"]);
    let o = cmd(&first)
        .env("TRACTOR_SWEEP_FAULT", "chunk-1")
        .output()
        .unwrap();
    assert!(!o.status.success());
    let mut resume = first.clone();
    resume.extend(["--resume", "--maps", s(&other)]);
    let err = fails(&resume);
    names(
        &err,
        &[
            "--resume: the checkpoint in",
            "is from a different run; nothing was changed",
            "map diesel_157kw.toml: ",
        ],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_maps_folder_without_an_engine_map_is_recorded() {
    use common::cli::{ok, s};
    let dir = scratch("no-engine-map");
    let maps = maps_dir(&dir, false);
    let out = dir.join("out");
    let o = ok(&hybrid_sweep(HYBRID, s(&out), &["--maps", s(&maps)]));
    let line = format!(
        "engine map (hybrid designs): built-in maps/diesel_157kw (the --maps folder {} has no \
         diesel_157kw.csv)",
        maps.display()
    );
    names(&String::from_utf8_lossy(&o.stdout), &[&line]);
    names(&String::from_utf8_lossy(&o.stderr), &[&line]);
    let m = tractor_sweep::manifest::Manifest::read(&out).unwrap();
    assert!(
        m.inputs
            .engine_map
            .starts_with("built-in maps/diesel_157kw (the --maps"),
        "{}",
        m.inputs.engine_map
    );
    // its hash is the built-in map's
    let sha =
        tractor_sweep::hash::sha256_hex(tractor_sweep::maps::engine::EMBEDDED_ENGINE.2.as_bytes());
    assert_eq!(m.inputs.maps["diesel_157kw.toml"], sha);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The tiny sweep's arguments (12 candidates, chunks of 2).
fn tiny_sweep<'a>(config: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "sweep",
        "--config",
        config,
        "--backend",
        "cpu",
        "--checkpoint-every",
        "2",
        "--out",
        out,
    ];
    v.extend_from_slice(extra);
    v
}

#[test]
fn a_changed_or_foreign_checkpoint_chunk_is_run_again_never_used() {
    use common::cli::{cmd, ok, results, s, scratch, tiny_config};
    use std::os::unix::process::ExitStatusExt;
    let dir = scratch("bad-chunks");
    let config = tiny_config(&dir, "");
    let cfg = s(&config);
    let whole = dir.join("whole");
    ok(&tiny_sweep(cfg, s(&whole), &[]));
    let want = results(&whole);
    let killed = |out: &Path, after: &str, extra: &[&str]| {
        let o = cmd(&tiny_sweep(cfg, s(out), extra))
            .env("TRACTOR_SWEEP_FAULT", format!("chunk-{after}"))
            .output()
            .unwrap();
        assert_eq!(o.status.signal(), Some(9));
        out.join(".tractor-sweep/checkpoint")
    };
    // a chunk edited to hold NaN
    let out = dir.join("nan");
    let chunk = killed(&out, "2", &[]).join("chunk-000000.csv");
    let text = std::fs::read_to_string(&chunk).unwrap();
    let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    let edited = text.replacen(
        &row[..4].join(","),
        &format!("{},NaN,{}", row[..2].join(","), row[3]),
        1,
    );
    assert_ne!(edited, text);
    std::fs::write(&chunk, edited).unwrap();
    let o = ok(&tiny_sweep(cfg, s(&out), &["--resume"]));
    let err = String::from_utf8_lossy(&o.stderr);
    names(
        &err,
        &[
            "chunk-000000.csv: its hash does not verify",
            "its candidates are run again",
            "1 of 6 chunks finished earlier are taken from the checkpoint",
        ],
    );
    assert_eq!(results(&out), want);
    // a chunk of a LuGre run copied into a Brixius run's checkpoint
    let lugre = killed(&dir.join("lugre"), "2", &["--tire-model", "lugre"]);
    let out = dir.join("brixius");
    let brixius = killed(&out, "1", &[]);
    std::fs::copy(
        lugre.join("chunk-000001.csv"),
        brixius.join("chunk-000001.csv"),
    )
    .unwrap();
    let o = ok(&tiny_sweep(cfg, s(&out), &["--resume"]));
    names(
        &String::from_utf8_lossy(&o.stderr),
        &[
            "chunk-000001.csv: its hash does not verify",
            "copied from another run",
            "1 of 6 chunks finished earlier",
        ],
    );
    assert_eq!(results(&out), want);
}

/// The run estimate counts what the run will do: the speed factors' slower
/// cycles, the time limits, the cost of hybrid steps and iterative tire
/// models; a run whose lanes could run for days at their time limits is
/// refused before it starts (`speed_factors = [1e-9]` ran for days on an
/// estimate of seconds).
#[test]
fn the_run_estimate_counts_what_the_run_will_do() {
    use tractor_sweep::params::TireModelKind;
    use tractor_sweep::sweep::run::{LUGRE_STEP_COST, SERIES_HYBRID_STEP_COST};
    use tractor_sweep::sweep::{Inputs, Sources};
    let dir = scratch("estimate");
    let size = |toml: &str, tire: Option<TireModelKind>| {
        let cfg = dir.join("c.toml");
        std::fs::write(&cfg, toml).unwrap();
        let inputs = Inputs::load(&Sources {
            config: Some(cfg),
            tire_model: tire,
            ..Default::default()
        })
        .unwrap();
        let prepared = inputs.prepare_speed_factors();
        let job = inputs.job(&inputs.candidates, &prepared);
        job.run_size(&(0..job.n_lanes()).collect::<Vec<_>>())
    };
    let base = size(ONE_CANDIDATE, None);
    assert_eq!(base.work, base.lane_steps);
    // every lane may run to 3 × its recorded duration
    assert!((2.5..4.0).contains(&(base.bound / base.work)), "{base:?}");
    let slow = size(&format!("{ONE_CANDIDATE}speed_factors = [0.5]\n"), None);
    assert!(
        (1.9..2.2).contains(&(slow.lane_steps / base.lane_steps)),
        "{slow:?}"
    );
    assert!((1.9..2.2).contains(&(slow.bound / base.bound)), "{slow:?}");
    let lugre = size(ONE_CANDIDATE, Some(TireModelKind::Lugre));
    assert_eq!(lugre.lane_steps, base.lane_steps);
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b;
    assert!(
        near(lugre.work, LUGRE_STEP_COST * base.lane_steps),
        "{lugre:?}"
    );
    let series = size("[space]\ntopologies = [\"series_amt\"]\n", None);
    assert!(
        near(series.work, SERIES_HYBRID_STEP_COST * series.lane_steps),
        "{series:?}"
    );
    // up to the time limits: 76 120 slow lanes × 100 × their duration
    std::fs::write(
        dir.join("slow.toml"),
        "[space]\nspeed_factors = [0.1]\n[sim]\ntime_limit_factor = 100\n",
    )
    .unwrap();
    let out = earlier_results(&dir);
    let (code, err, _) = cli(
        &dir,
        &[
            "sweep",
            "--config",
            "slow.toml",
            "--dt",
            "0.005",
            "--out",
            "out",
        ],
        &[],
    );
    assert_eq!(code, 1, "{err}");
    names(
        &err,
        &[
            "sweep: lane-steps up to the time limits: value '1.",
            "runs until its time limit",
            "above the limit of 1e12",
            "--allow-large",
        ],
    );
    untouched(&out);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--out` refuses a folder of the user's own files (no manifest of this
/// program) before simulating, unless `--force`; a folder holding an earlier
/// output set, or only an interrupted run's checkpoint, is written as before.
#[test]
fn out_refuses_a_folder_of_the_user_s_files_unless_forced() {
    let dir = scratch("user-folder");
    std::fs::write(dir.join("one.toml"), ONE_CANDIDATE).unwrap();
    let mine = dir.join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    let own = [
        ("README.md", "my notes\n"),
        ("config.toml", "# mine\n"),
        ("sweep.csv", "a,b\n"),
    ];
    for (name, text) in own {
        std::fs::write(mine.join(name), text).unwrap();
    }
    let sweep = |out: &str, extra: &[&str]| {
        let mut args = vec![
            "sweep",
            "--config",
            "one.toml",
            "--backend",
            "cpu",
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        cli(&dir, &args, &[])
    };
    let (code, err, _) = sweep("mine", &[]);
    assert_eq!(code, 1, "{err}");
    names(
        &err,
        &[
            "mine: holds files (README.md, config.toml, sweep.csv) but no output set of tractor-sweep",
            "the run would replace sweep.csv, README.md, config.toml",
            "--force",
        ],
    );
    assert!(
        !err.contains("simulated"),
        "refused only after simulating: {err}"
    );
    for (name, text) in own {
        assert_eq!(std::fs::read_to_string(mine.join(name)).unwrap(), text);
    }
    // merge refuses it too
    let (code, err, _) = cli(&dir, &["merge", "mine", "--out", "mine"], &[]);
    assert_ne!(code, 0, "{err}");
    // --force writes into it; files that are not outputs stay
    std::fs::write(mine.join("notes.txt"), "keep\n").unwrap();
    let (code, err, _) = sweep("mine", &["--force"]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read_to_string(mine.join("README.md")).unwrap() != "my notes\n");
    assert_eq!(
        std::fs::read_to_string(mine.join("notes.txt")).unwrap(),
        "keep\n"
    );
    // now it holds an output set: written again without --force
    let (code, err, _) = sweep("mine", &[]);
    assert_eq!(code, 0, "{err}");
    // an empty folder, and one holding only a checkpoint folder
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    assert_eq!(sweep("empty", &[]).0, 0);
    std::fs::create_dir_all(dir.join("killed/.tractor-sweep/checkpoint")).unwrap();
    let (code, err, _) = sweep("killed", &["--resume"]);
    assert_eq!(code, 0, "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
