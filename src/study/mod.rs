//! The run in the library. A [`Study`] is the loaded inputs of one config
//! (config, cycles, maps, the design space, the prepared cycles). From
//! [`RunSettings`] it makes a [`Plan`] (`plan.rs`: the shard's candidates,
//! the refusals made before any lane runs, the output folder locked), which
//! runs with a [`Progress`] callback and ends in an [`Outcome`]:
//! - `chunks.rs`: candidates in chunks, checkpoints and `--resume`, the
//!   backend choice and the GPU → CPU fallback;
//! - `outputs.rs`: the result tables (or a shard's lanes.csv), config.toml
//!   and manifest.toml staged and switched in as one set;
//! - `merge.rs`: shard folders checked and merged into the outputs one run
//!   writes;
//! - `evaluate.rs`: any list of candidates on a chosen backend, their metrics
//!   and feasibility in memory, and the whole sweep's table without files.
//!
//! The binary only turns flags into [`Sources`] and [`RunSettings`], prints the
//! notes and draws the progress bar; `converge`, `optimize`, `check` and
//! `bench` load a `Study` and run their lanes through it.

pub mod chunks;
pub mod evaluate;
pub mod merge;
pub mod outputs;
pub mod plan;
pub mod progress;
pub mod settings;

pub use chunks::GpuFallback;
pub use evaluate::Evaluation;
pub use outputs::{Outcome, Timings};
pub use plan::Plan;
pub use progress::{Collect, Progress, Quiet};
pub use settings::{OutputSettings, RunSettings};

use crate::error::Result;
use crate::sweep::{Inputs, Prepared, Sources};

/// The inputs of a config, loaded and checked once, with the cycles prepared
/// for the lanes (the PTO drive chosen).
pub struct Study {
    pub sources: Sources,
    pub inputs: Inputs,
    /// The cycles at the recorded speed (`[space] speed_factors` aside).
    pub prepared: Prepared,
}

impl Study {
    /// Loads and checks the inputs `sources` name (the embedded defaults where
    /// they name none).
    pub fn load(sources: Sources) -> Result<Study> {
        let inputs = Inputs::load(&sources)?;
        Ok(Study::new(sources, inputs))
    }

    /// A study of inputs loaded already (from `sources`, for the manifest).
    pub fn new(sources: Sources, inputs: Inputs) -> Study {
        let prepared = inputs.prepare();
        Study {
            sources,
            inputs,
            prepared,
        }
    }

    /// The study at another time step (`converge`): `sim.dt_s` set and the
    /// config checked with it, the cycles prepared again.
    pub fn set_dt(&mut self, dt_s: f64) -> Result<()> {
        self.inputs.config.sim.dt_s = dt_s;
        self.inputs.config.validate()?;
        self.prepared = self.inputs.prepare();
        Ok(())
    }

    /// The config's name in messages: its path, or the embedded default's.
    pub fn config_name(&self) -> String {
        self.sources
            .config
            .as_ref()
            .map_or("default.toml".into(), |p| p.display().to_string())
    }
}
