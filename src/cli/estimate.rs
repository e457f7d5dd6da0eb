//! The size of a run, before it starts: the estimated lane-steps and the time
//! they take on the chosen backend are always printed, and a run above
//! `sweep::run::LARGE_RUN_LANE_STEPS` (counting each step's cost: hybrids,
//! iterative tire models), or whose lanes run to their time limits would
//! exceed `LARGE_BOUND_LANE_STEPS`, is refused unless `--allow-large`.

use tractor_sweep::sweep::run::{
    estimate_text, fmt_duration, refuse_large_run, refuse_unbounded_run, RunSize, Selection,
    LARGE_RUN_LANE_STEPS,
};

/// Refuses a run above the documented size unless `allow_large`; says so when
/// a large run goes ahead.
pub fn guard(what: &str, size: RunSize, allow_large: bool) -> anyhow::Result<()> {
    refuse_large_run(what, size.work, allow_large)?;
    refuse_unbounded_run(what, size.bound, allow_large)?;
    if size.work > LARGE_RUN_LANE_STEPS {
        eprintln!(
            "{what}: {:.2e} lane-steps, above {LARGE_RUN_LANE_STEPS:.0e}: running as --allow-large asks",
            size.work
        );
    }
    Ok(())
}

/// "estimate: 4.52e8 lane-steps, about 98 s on cpu (…) at 4.6e6 lane-steps/s
/// (nominal …)", with the weighted count where steps cost more than a
/// battery-electric Brixius one, and the time if every lane ran to its limit.
pub fn print(size: RunSize, sel: &Selection) {
    let weighted = if size.work > size.lane_steps * (1.0 + 1e-9) {
        format!(
            " ({:.2e} as battery-electric Brixius lane-steps: hybrid steps and iterative tire \
             models cost more)",
            size.work
        )
    } else {
        String::new()
    };
    // a calibration measured this job's own lanes, their costs included
    let (steps, bound) = match sel.measured_rate {
        Some(_) => (
            size.lane_steps,
            size.bound * size.lane_steps / size.work.max(1e-300),
        ),
        None => (size.work, size.bound),
    };
    let rate = tractor_sweep::sweep::run::expected_rate(sel.adapter(), sel.measured_rate);
    let up_to = rate.map_or(String::new(), |r| {
        format!(
            "; up to {} if every lane ran to its time limit",
            fmt_duration(bound / r)
        )
    });
    eprintln!(
        "estimate: {:.2e} lane-steps{weighted}, {}{up_to}",
        size.lane_steps,
        estimate_text(steps, &sel.backend, sel.measured_rate)
    );
}
