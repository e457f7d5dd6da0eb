//! The size of a run, before it starts: the estimated lane-steps and the time
//! they take on the chosen backend are always printed, and a run above
//! `sweep::run::LARGE_RUN_LANE_STEPS` is refused unless `--allow-large`.

use tractor_sweep::sweep::run::{estimate_text, refuse_large_run, Selection};

/// Refuses a run above the documented size unless `allow_large`; says so when
/// a large run goes ahead.
pub fn guard(what: &str, lane_steps: f64, allow_large: bool) -> anyhow::Result<()> {
    refuse_large_run(what, lane_steps, allow_large)?;
    if lane_steps > tractor_sweep::sweep::run::LARGE_RUN_LANE_STEPS {
        eprintln!(
            "{what}: {lane_steps:.2e} lane-steps, above {:.0e}: running as --allow-large asks",
            tractor_sweep::sweep::run::LARGE_RUN_LANE_STEPS
        );
    }
    Ok(())
}

/// "estimate: 4.52e8 lane-steps, about 98 s on cpu (…) at 4.6e6 lane-steps/s (nominal …)".
pub fn print(lane_steps: f64, sel: &Selection) {
    eprintln!(
        "estimate: {lane_steps:.2e} lane-steps, {}",
        estimate_text(lane_steps, &sel.backend, sel.measured_rate)
    );
}
