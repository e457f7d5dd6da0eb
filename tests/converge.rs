//! `converge` end to end on a tiny space: the sample gains the screened
//! near-threshold candidates, the table has every step, `--screen 0` turns the
//! screening off.

mod common;

use common::cli::*;

#[test]
fn converge_screens_the_space_and_reports_every_step() {
    let dir = scratch("converge-screen");
    let config = tiny_config(&dir, "");
    let out = dir.join("converge.md");
    let args = |screen: &'static str| {
        vec![
            "converge",
            "--backend",
            "cpu",
            "--config",
            s(&config),
            "--lanes",
            "5",
            "--steps-ms",
            "20,50",
            "--reference-ms",
            "5",
            "--screen",
            screen,
            "--out",
            s(&out),
        ]
    };
    let o = ok(&args("20000"));
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    for row in ["| 20 | cpu |", "| 50 | cpu |"] {
        assert!(table.contains(row), "{row} missing:\n{table}");
    }
    assert!(
        table.contains("largest step passing") || table.contains("no step passes"),
        "{table}"
    );
    let text = std::fs::read_to_string(&out).unwrap();
    // every candidate of the tiny space screened, at the coarsest step
    let note = text.lines().next().unwrap();
    let counts: Vec<usize> = note
        .split(" candidates screened")
        .next()
        .unwrap()
        .rsplit("; ")
        .next()
        .unwrap()
        .split(" of ")
        .map(|n| n.trim().parse().unwrap())
        .collect();
    assert_eq!(counts.len(), 2, "{note}");
    assert_eq!(counts[0], counts[1], "{note}");
    assert!(counts[0] > 1, "{note}");
    assert!(note.contains("screened at 50 ms"), "{note}");
    ok(&args("0"));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.lines().next().unwrap().ends_with("; no screening"),
        "{text}"
    );
}
