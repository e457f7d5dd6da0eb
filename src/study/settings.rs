//! What a run is asked to do beyond its inputs: the backend, the shard, the
//! chunk size, where the outputs go and whether an interrupted run resumes.
//! The CLI builds one from its flags (`cli/settings.rs`); a library caller
//! fills it in (`RunSettings::in_memory` for a run that writes no file).

use crate::error::{Error, Result};
use crate::gpu::BackendChoice;
use crate::shard::Shard;
use std::path::PathBuf;

/// How a run goes; refusals name the CLI flag of the setting.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSettings {
    /// `auto`, `cpu` or `gpu` (see `sweep::run::select`).
    pub backend: BackendChoice,
    /// Adapter name (a substring) for the GPU backend.
    pub adapter: Option<String>,
    /// One shard of the design space; None: all of it.
    pub shard: Option<Shard>,
    /// Candidates per chunk (`--checkpoint-every`); None: 1/32 of the run, at
    /// least 256 lanes on the CPU and 65,536 on a GPU (a resume keeps its
    /// checkpoint's).
    pub chunk_candidates: Option<usize>,
    /// Run even above the documented size (`--allow-large`).
    pub allow_large: bool,
    /// Where the outputs go; None: the run stays in memory (no file, no
    /// checkpoint) and its table comes back in the outcome.
    pub out: Option<OutputSettings>,
}

/// The output folder of a run that writes one.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSettings {
    pub dir: PathBuf,
    /// Continue from the folder's checkpoint (`--resume`).
    pub resume: bool,
    /// Write into a folder of files that holds no output set of this program.
    pub force: bool,
}

impl Default for RunSettings {
    fn default() -> Self {
        Self::in_memory(BackendChoice::Auto)
    }
}

impl RunSettings {
    /// The whole space on `backend`, nothing written.
    pub fn in_memory(backend: BackendChoice) -> Self {
        Self {
            backend,
            adapter: None,
            shard: None,
            chunk_candidates: None,
            allow_large: false,
            out: None,
        }
    }

    /// `dir` as the output folder (no resume, no force).
    pub fn writing_to(mut self, dir: impl Into<PathBuf>) -> Self {
        self.out = Some(OutputSettings {
            dir: dir.into(),
            resume: false,
            force: false,
        });
        self
    }

    /// Refuses settings no run can use.
    pub fn validate(&self) -> Result<()> {
        if self.chunk_candidates == Some(0) {
            return Err(Error::run(
                "--checkpoint-every",
                "value '0': must be at least 1",
            ));
        }
        Ok(())
    }
}
