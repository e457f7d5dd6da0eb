//! The end of a run: the result table built from the lanes (or, for a shard
//! into a folder, its lanes.csv for `merge`), staged with config.toml and
//! manifest.toml beside it, and switched into the output folder as one set
//! (`crate::outset`). A run in memory builds the table and writes nothing.

use super::chunks::{GpuFallback, Simulated};
use super::{Plan, Progress};
use crate::config::Config;
use crate::error::{During, Result};
use crate::manifest::{FileInfo, Manifest, RunInfo, ShardInfo, CONFIG_FILE_NAME};
use crate::model::metrics::LaneMetrics;
use crate::report::Table;
use crate::shard::compact_ids;
use crate::sweep::run::Backend;
use crate::sweep::{collect_factor_results, Prepared};
use std::path::Path;
use std::time::Instant;

/// What a run produced.
pub struct Outcome {
    /// The result table; None for a shard written into a folder (its
    /// lanes.csv waits for `merge`).
    pub table: Option<Table>,
    /// The backend the run chose, as `Backend::describe` says it.
    pub backend: String,
    /// Set when the GPU failed part way and the CPU finished (the results
    /// are complete).
    pub fallback: Option<GpuFallback>,
    /// The cycles the lanes ran, with the PTO drive they used.
    pub prepared: Prepared,
    pub timings: Timings,
}

/// Where a run's time went (BENCHMARKS.md, "Full default sweep").
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    pub simulation_s: f64,
    /// Feasibility, mix, Pareto ranking.
    pub ranking_s: f64,
    /// The result files.
    pub files_s: f64,
    /// config.toml, manifest.toml and the files' hashes.
    pub manifest_s: f64,
    /// Everything after the simulation, the switch of the set included.
    pub after_simulation_s: f64,
}

impl std::fmt::Display for Timings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "simulation {:.1} s, tables and files {:.2} s (ranking {:.2} s, files {:.2} s, \
             manifest and hashes {:.2} s)",
            self.simulation_s,
            self.after_simulation_s,
            self.ranking_s,
            self.files_s,
            self.manifest_s
        )
    }
}

/// The manifest's `[run]` for a run on `backend`.
pub(super) fn run_info(
    backend: &Backend,
    description: &str,
    plan: &Plan,
    resumed: usize,
) -> RunInfo {
    let (kind, adapter, driver) = match backend {
        Backend::Cpu => ("cpu", String::new(), String::new()),
        Backend::Gpu(ctx, _) => ("gpu", ctx.adapter.name.clone(), ctx.adapter.driver.clone()),
    };
    RunInfo {
        backend: kind.into(),
        backend_description: description.into(),
        adapter,
        driver,
        threads: rayon::current_num_threads(),
        host: crate::manifest::host_name(),
        started_utc: plan.started_utc.clone(),
        finished_utc: String::new(),
        resumed_lanes: resumed,
    }
}

/// Writes config.toml (the effective config) and manifest.toml (with the
/// rows and hashes of `names` and config.toml) into `dir`.
pub fn write_provenance(
    dir: &Path,
    config: &Config,
    mut manifest: Manifest,
    names: &[&str],
) -> Result<()> {
    let text = config.to_toml_string();
    crate::io::write_atomic(&dir.join(CONFIG_FILE_NAME), |w| {
        w.write_all(text.as_bytes())
    })?;
    for n in names.iter().chain([&CONFIG_FILE_NAME]) {
        manifest.files.push(FileInfo::of(dir, n)?);
    }
    manifest.run.finished_utc = crate::manifest::utc_now();
    let text = manifest.to_toml();
    crate::io::write_atomic(&dir.join(crate::manifest::FILE_NAME), |w| {
        w.write_all(text.as_bytes())
    })
}

impl Plan<'_> {
    /// Runs the plan: the chunks (resumed where asked), then the outputs.
    pub fn run(self, progress: &dyn Progress) -> Result<Outcome> {
        let mut chunks = self.chunks(progress)?;
        let simulated = self.simulate(&mut chunks, progress)?;
        self.finish(simulated)
    }

    /// The table (unless a shard into a folder), the files staged and switched in.
    fn finish(mut self, sim: Simulated) -> Result<Outcome> {
        let t1 = Instant::now();
        let mut timings = Timings {
            simulation_s: sim.wall_s,
            ..Timings::default()
        };
        let table = match self.writes_shard() {
            true => None,
            false => Some(self.table(sim.rows.iter().map(|r| r.metrics).collect())?),
        };
        timings.ranking_s = t1.elapsed().as_secs_f64();
        if let Some(set) = self.set.take() {
            let staging = set.staging()?;
            let names = self.write_results(&staging, table.as_ref(), &sim)?;
            timings.files_s = t1.elapsed().as_secs_f64() - timings.ranking_s;
            self.write_manifest(&staging, &sim, &names)?;
            timings.manifest_s = t1.elapsed().as_secs_f64() - timings.ranking_s - timings.files_s;
            crate::io::fault("staged");
            let dir = set.target().to_path_buf();
            set.commit()
                .during(|| format!("switching the new results into {}", dir.display()))?;
        }
        timings.after_simulation_s = t1.elapsed().as_secs_f64();
        Ok(Outcome {
            table,
            backend: sim.description,
            fallback: sim.fallback,
            prepared: self.prepared,
            timings,
        })
    }

    /// Feasibility, mix and ranking of the lanes (in lane order), one row per
    /// candidate × speed factor.
    fn table(&self, metrics: Vec<LaneMetrics>) -> Result<Table> {
        let inputs = &self.study.inputs;
        crate::report::build_table_with(
            collect_factor_results(&self.job(), metrics, &inputs.config.space.speed_factors),
            &inputs.cycle_infos(),
            &inputs.config.sim,
            &inputs.config.objectives.list(),
        )
    }

    /// The result files (or the shard's lanes.csv) in `staging`; their names.
    fn write_results(
        &self,
        staging: &Path,
        table: Option<&Table>,
        sim: &Simulated,
    ) -> Result<Vec<&'static str>> {
        let Some(table) = table else {
            let text = crate::lanes::to_csv(&sim.rows);
            crate::io::write_atomic(&staging.join("lanes.csv"), |w| w.write_all(text.as_bytes()))?;
            return Ok(vec!["lanes.csv"]);
        };
        let config_text = self.study.inputs.config.to_toml_string();
        crate::report::write_outputs_with(table, staging, Some(&config_text)).during(|| {
            let dir = self
                .settings
                .out
                .as_ref()
                .map(|o| o.dir.display().to_string());
            format!("writing results to {}", dir.unwrap_or_default())
        })?;
        Ok(crate::report::RESULT_FILES.to_vec())
    }

    /// config.toml and manifest.toml (kind, program, inputs, run, shard, files).
    fn write_manifest(&self, staging: &Path, sim: &Simulated, names: &[&str]) -> Result<()> {
        let mut run = sim.run.clone();
        if let Some(f) = &sim.fallback {
            run.backend_description.push_str(&format!(
                "; the GPU failed ({}), {} lanes ran on the CPU",
                f.error, f.finished_on_cpu
            ));
        }
        let shard = self.settings.shard;
        let manifest = Manifest {
            kind: if shard.is_some() { "shard" } else { "sweep" }.into(),
            program: crate::manifest::Program::current(),
            inputs: self
                .inputs_id
                .clone()
                .expect("a run into a folder hashed its inputs"),
            run,
            shard: shard.map(|s| ShardInfo {
                index: s.index,
                count: s.count,
                assignment: "strided: candidate_id % count == index - 1".into(),
                candidates: self.ids.len(),
                candidate_ids: compact_ids(&self.ids),
            }),
            merged_shards: Vec::new(),
            files: Vec::new(),
        };
        write_provenance(staging, &self.study.inputs.config, manifest, names)
    }
}
