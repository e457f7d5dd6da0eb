//! The simulation of a planned run, in chunks of candidates. A run into a
//! folder writes each finished chunk to its checkpoint (`crate::checkpoint`);
//! `--resume` takes the chunks an interrupted run of the same identity
//! finished, after refusing a checkpoint of another run or backend. `auto`
//! takes the checkpoint's backend so the chunks agree. Under `auto` a GPU
//! that fails part way (for a cause `gpu::falls_back` allows) keeps the lanes
//! it finished, the CPU finishes the rest and runs the chunks after it, and
//! the outcome says so; any other failure, and any under `gpu`, ends the run.

use super::{Plan, Progress};
use crate::batch::LaneBatch;
use crate::checkpoint::{chunk_key, Checkpoint, CheckpointId};
use crate::error::{Error, Result};
use crate::gpu::{BackendChoice, GpuError};
use crate::lanes::LaneRow;
use crate::manifest::RunInfo;
use crate::sweep::run::{select, Backend, OnGpuFailure};
use std::collections::BTreeMap;
use std::time::Instant;

/// The GPU failed part way under `auto` for a cause that lets the CPU take
/// over (`gpu::falls_back`); the CPU finished the run.
#[derive(Debug, Clone, PartialEq)]
pub struct GpuFallback {
    /// The GPU's error.
    pub error: GpuError,
    /// Lanes the CPU ran after it.
    pub finished_on_cpu: usize,
}

/// The chunks of a run: their size, the backend, those finished (a resume's)
/// and where finished ones are kept.
pub(super) struct Chunks {
    pub backend: Backend,
    pub per_chunk: usize,
    pub count: usize,
    pub done: BTreeMap<usize, Vec<LaneRow>>,
    /// The checkpoint and the key its chunks are hashed with.
    pub checkpoint: Option<(Checkpoint, String)>,
}

/// The lanes simulated, and on what.
pub(super) struct Simulated {
    pub rows: Vec<LaneRow>,
    /// The backend as chosen (before any fallback).
    pub description: String,
    pub run: RunInfo,
    pub fallback: Option<GpuFallback>,
    pub wall_s: f64,
}

/// Candidates per checkpoint chunk: 1/32 of the run, but enough lanes per
/// chunk to keep the backend busy (a chunk ends when its slowest lane does):
/// 256 lanes on the CPU (independent of the thread count, so a resume on a
/// node with other cores agrees), 65,536 on a GPU, which wants many lanes in
/// flight.
pub fn default_chunk(backend: &Backend, candidates: usize, cycles: usize) -> usize {
    let min_lanes: usize = match backend {
        Backend::Cpu => 256,
        Backend::Gpu(..) => 65_536,
    };
    candidates
        .div_ceil(32)
        .max(min_lanes.div_ceil(cycles.max(1)))
        .clamp(1, candidates.max(1))
}

/// "cpu" or "gpu on <adapter name>": what a checkpoint's chunks ran on.
pub fn backend_key(b: &Backend) -> String {
    match b {
        Backend::Cpu => "cpu".into(),
        Backend::Gpu(ctx, _) => format!("gpu on {}", ctx.adapter.name),
    }
}

impl Plan<'_> {
    /// The checkpoint's identity for this run (backend and chunk size still open).
    fn checkpoint_id(&self) -> Option<(Checkpoint, CheckpointId)> {
        let (set, inputs) = (self.set.as_ref()?, self.inputs_id.as_ref()?);
        let id = CheckpointId {
            version: crate::manifest::VERSION.into(),
            commit: crate::manifest::COMMIT.into(),
            backend: String::new(),
            shard: self.shard.to_string(),
            chunk_candidates: self.settings.chunk_candidates.unwrap_or(0),
            inputs: inputs.clone(),
        };
        Some((Checkpoint::at(&set.checkpoint_dir()), id))
    }

    /// The checkpoint to resume from, if `--resume` and one of this run is
    /// there; the backend `auto` then takes (the checkpoint's).
    fn resume_from(
        &self,
        checkpoint: &Checkpoint,
        id: &mut CheckpointId,
        progress: &dyn Progress,
    ) -> Result<(BackendChoice, Option<String>, Option<CheckpointId>)> {
        let (mut choice, mut adapter) = (self.settings.backend, self.settings.adapter.clone());
        let resume = self.settings.out.as_ref().is_some_and(|o| o.resume);
        let dir = checkpoint.dir().display();
        let out_dir = self.set.as_ref().map(|s| s.target().display().to_string());
        let out_dir = out_dir.unwrap_or_default();
        let old = match (checkpoint.identity()?, resume) {
            (Some(old), true) => old,
            (None, true) => {
                progress.note(&format!(
                    "--resume: no checkpoint in {out_dir}; starting from the beginning"
                ));
                return Ok((choice, adapter, None));
            }
            (Some(_), false) => {
                let n = checkpoint.chunk_files()?.len();
                if n > 0 {
                    progress.note(&format!(
                        "discarding the checkpoint of an interrupted run ({n} chunks) in \
                         {out_dir}; --resume would have continued it"
                    ));
                }
                return Ok((choice, adapter, None));
            }
            (None, false) => return Ok((choice, adapter, None)),
        };
        // Without --checkpoint-every a resume keeps the checkpoint's chunks.
        if self.settings.chunk_candidates.is_none() {
            id.chunk_candidates = old.chunk_candidates;
        }
        let d = old.differences(id, false);
        if !d.is_empty() {
            return Err(Error::run(
                "--resume",
                format!(
                    "the checkpoint in {dir} is from a different run; nothing was changed. \
                     Differences:\n  {}\nRun without --resume to start over (the checkpoint is \
                     then discarded).",
                    d.join("\n  ")
                ),
            ));
        }
        // `auto` takes the checkpoint's backend so the chunks agree.
        if choice == BackendChoice::Auto {
            if old.backend == "cpu" {
                choice = BackendChoice::Cpu;
            } else if let Some(name) = old.backend.strip_prefix("gpu on ") {
                choice = BackendChoice::Gpu;
                adapter = Some(name.to_string());
            }
        }
        Ok((choice, adapter, Some(old)))
    }

    /// The (candidate id, cycle) keys of chunk `k`, None past the last.
    fn chunk_keys(&self, k: usize, per_chunk: usize) -> Option<Vec<(usize, String)>> {
        let n = self.candidates.len();
        if k >= n.div_ceil(per_chunk) {
            return None;
        }
        let (c0, c1) = (k * per_chunk, ((k + 1) * per_chunk).min(n));
        Some(
            (c0..c1)
                .flat_map(|ci| {
                    self.prepared
                        .cycles
                        .iter()
                        .map(move |y| (self.ids[ci], y.name.clone()))
                })
                .collect(),
        )
    }

    /// Decides resume and backend, sizes the chunks, and starts the
    /// checkpoint or loads the chunks it holds.
    pub(super) fn chunks(&self, progress: &dyn Progress) -> Result<Chunks> {
        let job = self.job();
        let mut cp = self.checkpoint_id();
        let (choice, adapter, resume_from) = match &mut cp {
            Some((checkpoint, id)) => self.resume_from(checkpoint, id, progress)?,
            None => (self.settings.backend, self.settings.adapter.clone(), None),
        };
        let gpu = &self.study.inputs.config.gpu;
        let mut sel = select(choice, adapter.as_deref(), gpu, &job)?;
        // A resumed `auto` run asks for the checkpoint's adapter as `gpu`
        // does, but keeps auto's fallback to the CPU.
        if let (BackendChoice::Auto, Backend::Gpu(_, on_failure)) =
            (self.settings.backend, &mut sel.backend)
        {
            *on_failure = OnGpuFailure::Cpu;
        }
        if let Some(n) = &sel.notice {
            progress.note(n);
        }
        let all: Vec<usize> = (0..job.n_lanes()).collect();
        progress.note(&crate::sweep::run::estimate_line(job.run_size(&all), &sel));
        let backend = sel.backend;
        let n = self.candidates.len();
        let per_chunk = match cp.as_ref().map_or(self.settings.chunk_candidates, |c| {
            Some(c.1.chunk_candidates).filter(|&k| k > 0)
        }) {
            Some(k) => k,
            None => default_chunk(&backend, n, job.cycles.len()),
        };
        let mut chunks = Chunks {
            per_chunk,
            count: n.div_ceil(per_chunk),
            done: BTreeMap::new(),
            checkpoint: None,
            backend,
        };
        if let Some((checkpoint, mut id)) = cp {
            id.backend = backend_key(&chunks.backend);
            id.chunk_candidates = per_chunk;
            self.take_checkpoint(&mut chunks, checkpoint, id, resume_from, progress)?;
        }
        Ok(chunks)
    }

    /// A resume's finished chunks loaded (after refusing another backend), or
    /// a fresh checkpoint started.
    fn take_checkpoint(
        &self,
        chunks: &mut Chunks,
        checkpoint: Checkpoint,
        id: CheckpointId,
        resume_from: Option<CheckpointId>,
        progress: &dyn Progress,
    ) -> Result<()> {
        match &resume_from {
            Some(old) => {
                if old.backend != id.backend {
                    return Err(Error::run(
                        "--resume",
                        format!(
                            "the checkpoint in {} was made on {}, this run selected {}; give the \
                             same --backend (and --adapter) or run without --resume",
                            checkpoint.dir().display(),
                            old.backend,
                            id.backend
                        ),
                    ));
                }
                let per_chunk = chunks.per_chunk;
                let (done, notices) =
                    checkpoint.load_chunks(&|k| self.chunk_keys(k, per_chunk), &chunk_key(old))?;
                for n in notices {
                    progress.note(&n);
                }
                progress.note(&format!(
                    "--resume: {} of {} chunks finished earlier are taken from the checkpoint",
                    done.len(),
                    chunks.count
                ));
                chunks.done = done;
            }
            None => checkpoint.start(&id)?,
        }
        let key = chunk_key(resume_from.as_ref().unwrap_or(&id));
        chunks.checkpoint = Some((checkpoint, key));
        Ok(())
    }

    /// The rows of `lanes` of `job` with their metrics.
    fn lane_rows(
        &self,
        job: &crate::batch::LaneBatch,
        lanes: &[usize],
        metrics: Vec<crate::model::metrics::LaneMetrics>,
    ) -> Vec<LaneRow> {
        lanes
            .iter()
            .zip(metrics)
            .map(|(&l, metrics)| {
                let (ci, yi) = job.lane(l);
                LaneRow {
                    candidate_id: self.candidates[ci].id,
                    cycle: self.prepared.cycles[yi].name.clone(),
                    metrics,
                }
            })
            .collect()
    }

    /// Runs every chunk not finished yet, checkpointing each; after a GPU
    /// failure the CPU took over (`Backend::run`) the rest run on the CPU.
    pub(super) fn simulate(
        &self,
        chunks: &mut Chunks,
        progress: &dyn Progress,
    ) -> Result<Simulated> {
        let job = self.job();
        let lanes = job.n_lanes();
        let description = chunks.backend.describe();
        let resumed: usize = chunks.done.values().map(Vec::len).sum();
        let run = super::outputs::run_info(&chunks.backend, &description, self, resumed);
        progress.note(&format!("backend: {description}"));
        let all: Vec<usize> = (0..lanes).collect();
        progress.start(
            lanes,
            resumed,
            job.estimated_lane_steps(&all) / lanes.max(1) as f64,
        );
        let t0 = Instant::now();
        let mut fallback: Option<GpuFallback> = None;
        let (mut written, mut steps) = (0, 0.0);
        for k in 0..chunks.count {
            if chunks.done.contains_key(&k) {
                continue;
            }
            let (rows, chunk_steps) = self.run_chunk(&job, chunks, k, &mut fallback, progress)?;
            steps += chunk_steps;
            if let Some((checkpoint, key)) = &chunks.checkpoint {
                checkpoint.write_chunk(k, &rows, key)?;
            }
            chunks.done.insert(k, rows);
            written += 1;
            crate::io::fault(&format!("chunk-{written}"));
        }
        progress.finish();
        let wall_s = t0.elapsed().as_secs_f64();
        progress.note(&format!(
            "simulated {steps:.3e} lane-steps in {wall_s:.1} s on {description}: {:.3e} lane-steps/s",
            steps / wall_s.max(1e-9)
        ));
        Ok(Simulated {
            rows: std::mem::take(&mut chunks.done)
                .into_values()
                .flatten()
                .collect(),
            description,
            run,
            fallback,
            wall_s,
        })
    }
    /// Runs the lanes of chunk `k`: its rows and lane-steps. On a GPU failure
    /// the backend becomes the CPU and `fallback` records it.
    fn run_chunk(
        &self,
        job: &LaneBatch,
        chunks: &mut Chunks,
        k: usize,
        fallback: &mut Option<GpuFallback>,
        progress: &dyn Progress,
    ) -> Result<(Vec<LaneRow>, f64)> {
        let n_cycles = job.cycles.len();
        let c1 = ((k + 1) * chunks.per_chunk).min(self.candidates.len());
        let chunk_lanes: Vec<usize> = (k * chunks.per_chunk * n_cycles..c1 * n_cycles).collect();
        let outcome = chunks
            .backend
            .run(job, &chunk_lanes, &|n| progress.advance(n))?;
        if let Some(e) = outcome.gpu_error {
            progress.note(&format!(
                "error: the GPU failed ({e}); {} lanes were finished on the CPU, the rest run there",
                outcome.finished_on_cpu
            ));
            let f = fallback.get_or_insert(GpuFallback {
                error: e,
                finished_on_cpu: 0,
            });
            f.finished_on_cpu += outcome.finished_on_cpu;
            chunks.backend = Backend::Cpu;
        } else if let Some(f) = fallback {
            f.finished_on_cpu += chunk_lanes.len();
        }
        let steps = crate::sweep::bench::lane_steps(&outcome.metrics, job.sim.dt_s) as f64;
        let rows = self.lane_rows(job, &chunk_lanes, outcome.metrics);
        Ok((rows, steps))
    }
}
