//! The size of a run, before it starts (`sweep::run::size_guard`): a run
//! above `sweep::run::LARGE_RUN_LANE_STEPS` (counting each step's cost), or
//! whose lanes run to their time limits would exceed
//! `LARGE_BOUND_LANE_STEPS`, is refused unless `--allow-large`; one that goes
//! ahead says so on stderr.

use tractor_sweep::sweep::run::{size_guard, RunSize};

/// Refuses a run above the documented size unless `allow_large`; says so when
/// a large run goes ahead.
pub fn guard(what: &str, size: RunSize, allow_large: bool) -> anyhow::Result<()> {
    if let Some(line) = size_guard(what, size, allow_large)? {
        eprintln!("{line}");
    }
    Ok(())
}
