//! Lane metrics of a stratified sample of axle-individual and central-motor
//! designs on fixed test demands, held against `tests/fixtures/lanes_ai_cm.csv`
//! (written before the drivetrain-as-data redesign, at a258fae's model).
//!
//! The demands are built here from formulas, not read from `cycles/`, so a
//! recalibrated reference cycle does not invalidate the fixture. The CPU must
//! reproduce every number to a relative 1e-9; `UPDATE_FIXTURES=1` rewrites the
//! file (only when a model change is meant to move the numbers: say so in the
//! commit). A second fixture, `lanes_kinds.csv`, holds every other lane kind
//! (4WID, Magic Formula, LuGre, slip control, the four hybrids) with every
//! figure, on the same demands.

mod common;

use common::regression::{fixture_demands, fixture_designs, run_fixture, FixtureRow, COLUMNS};

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/lanes_ai_cm.csv"
);

fn read_fixture() -> Vec<FixtureRow> {
    let text =
        std::fs::read_to_string(FIXTURE).expect("fixture exists (UPDATE_FIXTURES=1 writes it)");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert_eq!(header, COLUMNS.join(","), "fixture columns");
    lines.map(FixtureRow::parse).collect()
}

#[test]
fn lane_metrics_match_the_pre_redesign_fixture() {
    let rows = run_fixture(fixture_designs(), &fixture_demands());
    if std::env::var("UPDATE_FIXTURES").as_deref() == Ok("1") {
        let mut s = COLUMNS.join(",");
        s.push('\n');
        for r in &rows {
            s.push_str(&r.to_csv());
            s.push('\n');
        }
        std::fs::write(FIXTURE, s).unwrap();
        eprintln!("rewrote {FIXTURE} ({} lanes)", rows.len());
        return;
    }
    let want = read_fixture();
    assert_eq!(rows.len(), want.len(), "lane count");
    assert!(want.len() >= 200 * 5, "at least 200 candidates × 5 demands");
    let mut worst = (0.0f64, String::new());
    for (got, want) in rows.iter().zip(&want) {
        assert_eq!(got.key(), want.key(), "lane order");
        for (k, (g, w)) in got.values.iter().zip(&want.values).enumerate() {
            let rel = if g == w {
                0.0
            } else {
                (g - w).abs() / w.abs().max(1e-12)
            };
            if rel > worst.0 {
                worst = (rel, format!("{} {}: {g} vs {w}", got.key(), COLUMNS[k + 3]));
            }
            assert!(
                rel <= 1e-9 || (g.is_nan() && w.is_nan()),
                "{} {}: {g} now, {w} in the fixture (relative {rel:.3e})",
                got.key(),
                COLUMNS[k + 3]
            );
        }
    }
    eprintln!("largest relative difference {:.3e} ({})", worst.0, worst.1);
}

const KINDS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/lanes_kinds.csv"
);

/// Every lane kind the first fixture leaves out — 4WID, Magic Formula, LuGre,
/// slip control, the four hybrids — with every figure, held at 1e-9 against
/// `tests/fixtures/lanes_kinds.csv` (written at this commit's model: a guard
/// for refactors that must not move a number).
#[test]
fn every_lane_kind_matches_its_fixture() {
    let rows = common::regression::run_kind_cases();
    let header: Vec<&str> = rows[0].1.iter().map(|(k, _)| k.as_str()).collect();
    if std::env::var("UPDATE_FIXTURES").as_deref() == Ok("1") {
        let mut s = format!("lane,{}\n", header.join(","));
        for (key, v) in &rows {
            let vals: Vec<String> = v.iter().map(|(_, x)| format!("{x}")).collect();
            s.push_str(&format!("{key},{}\n", vals.join(",")));
        }
        std::fs::write(KINDS, s).unwrap();
        eprintln!("rewrote {KINDS} ({} lanes)", rows.len());
        return;
    }
    let text = std::fs::read_to_string(KINDS).expect("fixture (UPDATE_FIXTURES=1 writes it)");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(format!("lane,{}", header.join(",")).as_str())
    );
    let want: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), want.len(), "lane count");
    let kinds: std::collections::BTreeSet<&str> = rows
        .iter()
        .map(|(k, _)| k.split(' ').next().unwrap())
        .collect();
    assert_eq!(
        kinds.len(),
        7,
        "ai, cm, 4wid and the four hybrids: {kinds:?}"
    );
    for ((key, got), want) in rows.iter().zip(&want) {
        assert_eq!(key, want[0], "lane order");
        for ((name, g), w) in got.iter().zip(&want[1..]) {
            let w: f64 = w.parse().unwrap();
            let rel = if *g == w {
                0.0
            } else {
                (g - w).abs() / w.abs().max(1e-12)
            };
            assert!(
                rel <= 1e-9 || (g.is_nan() && w.is_nan()),
                "{key} {name}: {g} now, {w} in the fixture (relative {rel:.3e})"
            );
        }
    }
}
