//! tractor-sweep: full-factorial sweep of electric tractor drivetrains over
//! real-world load cycles (see docs/model.md for the model).
//!
//! Data flow: cycle → demand → lane → step → metrics → Pareto → CSV.

pub mod batch;
pub mod check;
pub mod checkpoint;
pub mod config;
pub mod converge;
pub mod cycle;
pub mod error;
pub mod gpu;
pub mod hash;
pub mod hybrid_scenario;
pub mod io;
pub mod lanes;
pub mod manifest;
pub mod maps;
pub mod model;
pub mod objectives;
pub mod outset;
pub mod paper;
pub mod params;
pub mod pareto;
pub mod plausible;
pub mod plot;
pub mod pso;
pub mod report;
pub mod rng;
pub mod scenario;
pub mod shard;
pub mod space;
pub mod study;
pub mod sweep;
pub mod tomlerr;

pub use error::{Error, Result};
