//! The five reference operations (docs/model.md §5), embedded from the committed
//! files in `cycles/` so the binary runs anywhere. They are synthesized
//! stand-ins for the method paper's recordings, which are public as the TUM
//! Agricultural Load Cycles (`cycles from-tum`; see cycles/README.md).

use super::demand::Demand;
use super::preprocess::{preprocess, PreprocessParams};
use super::recording::{load_from_str, Recording};
use crate::error::Result;
use crate::params::{SimParams, Tractor};

/// (CSV name, CSV text, sidecar text), in the reference order.
pub const REFERENCE_FILES: [(&str, &str, &str); 5] = [
    (
        "tillage.csv",
        include_str!("../../cycles/tillage.csv"),
        include_str!("../../cycles/tillage.toml"),
    ),
    (
        "fertilizing.csv",
        include_str!("../../cycles/fertilizing.csv"),
        include_str!("../../cycles/fertilizing.toml"),
    ),
    (
        "seed_drill.csv",
        include_str!("../../cycles/seed_drill.csv"),
        include_str!("../../cycles/seed_drill.toml"),
    ),
    (
        "mowing.csv",
        include_str!("../../cycles/mowing.csv"),
        include_str!("../../cycles/mowing.toml"),
    ),
    (
        "transport.csv",
        include_str!("../../cycles/transport.csv"),
        include_str!("../../cycles/transport.toml"),
    ),
];

/// The embedded reference recordings, validated like any user file.
pub fn reference_recordings() -> Result<Vec<Recording>> {
    REFERENCE_FILES
        .iter()
        .map(|(name, csv, toml)| load_from_str(name, csv, toml))
        .collect()
}

/// The reference demands: tillage, fertilizing, seed_drill, mowing, transport.
pub fn reference_demands(
    tractor: &Tractor,
    sim: &SimParams,
    pp: &PreprocessParams,
) -> Result<Vec<Demand>> {
    reference_recordings()?
        .iter()
        .map(|r| preprocess(r, tractor, sim, pp))
        .collect()
}
