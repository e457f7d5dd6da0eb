//! The comparison with the method paper (issue 13): docs/paper-comparison.md is
//! what `tractor-sweep paper` prints now, and the calibration targets are met
//! or explained.

use tractor_sweep::paper::{compare, Comparison, NOTES};
use tractor_sweep::sweep::{Inputs, Sources};

fn comparison() -> Comparison {
    compare(&Inputs::load(&Sources::default()).unwrap())
}

#[test]
fn committed_paper_comparison_is_current_and_targets_are_met_or_explained() {
    let c = comparison();
    let md = c.to_markdown();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/paper-comparison.md");
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if md != committed {
        let fresh = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-comparison.md");
        std::fs::write(&fresh, &md).unwrap();
        panic!(
            "docs/paper-comparison.md is stale (the current table is in {}): run \
             `cargo run --release -- paper --out docs/paper-comparison.md`",
            fresh.display()
        );
    }
    // every row outside its tolerance points to a note
    for l in &c.lines {
        assert!(
            l.within() || !l.notes.is_empty(),
            "{}: {} vs {} outside tolerance, without a note",
            l.quantity,
            l.model,
            l.paper
        );
        assert!(l.notes.iter().all(|&n| n >= 1 && n <= NOTES.len()));
        // the calibration targets of issue 13 are met
        assert!(
            !l.target || l.within(),
            "{}: {} vs paper {}: a calibration target outside its tolerance",
            l.quantity,
            l.model,
            l.paper
        );
    }
    let targets = c.lines.iter().filter(|l| l.target).count();
    assert_eq!(targets, tractor_sweep::paper::CALIBRATION_TARGETS.len());
}

#[test]
fn table_a6_rows_are_within_or_explained_and_the_papers_design_is_ranked() {
    let c = comparison();
    let cycles: Vec<&str> = c.throttle.iter().map(|r| r.cycle.as_str()).collect();
    assert_eq!(
        cycles,
        [
            "tillage",
            "fertilizing",
            "seed_drill",
            "mowing",
            "transport"
        ]
    );
    for r in &c.throttle {
        assert!(
            r.design > 0.0 && r.design < 100.0,
            "{}: {}",
            r.cycle,
            r.design
        );
        assert!(
            r.within() || !r.notes.is_empty(),
            "{}: {} % against the paper's {} % without a note",
            r.cycle,
            r.design,
            r.paper[1]
        );
    }
    // the paper's design is in the reduced grid and feasible on the stand-ins
    let rank = c.rank.rank.expect("the paper's design is feasible");
    assert!(rank >= 1 && rank <= c.rank.feasible, "{rank}");
    assert!(c.rank.gap >= 0.0);
    // the measured causes: energy rises with size along the paper's family
    assert!(c
        .causes
        .energy_per_10kw
        .iter()
        .all(|(_, pct, n)| *pct > 0.0 && *n > 2));
    assert!(!c.causes.binding.is_empty());
}
