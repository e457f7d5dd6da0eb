//! `sweep`, `simulate` and `bench`: turn flags into a loaded job and run it.
//! A sweep runs a shard (or the whole space) in checkpointed chunks and
//! switches its outputs in as one set (see `outset`, `checkpoint`).

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tractor_sweep::checkpoint::{Checkpoint, CheckpointId};
use tractor_sweep::gpu::BackendChoice;
use tractor_sweep::lanes::LaneRow;
use tractor_sweep::manifest::{
    FileInfo, Manifest, RunInfo, ShardInfo, CONFIG_FILE_NAME, FILE_NAME as MANIFEST_FILE,
};
use tractor_sweep::maps::MachineType;
use tractor_sweep::model::lane::{simulate as simulate_lane, HybridRecord, StepRecord, Trace};
use tractor_sweep::model::metrics::LaneMetrics;
use tractor_sweep::outset::OutSet;
use tractor_sweep::params::TireModelKind;
use tractor_sweep::shard::{compact_ids, Shard};
use tractor_sweep::space::{Candidate, Topology};
use tractor_sweep::sweep::run::{select, Backend};
use tractor_sweep::sweep::{collect_factor_results, Inputs, Sources, SweepJob};

/// Where the inputs come from (embedded defaults when absent).
#[derive(Args, Clone, Default)]
pub struct InputArgs {
    /// TOML config (tractor, sim, space, preprocess); default: the embedded one.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Cycle CSV files (each with its .toml sidecar), or folders of them
    /// (every .csv inside); default: the five reference operations.
    #[arg(long, num_args = 1..)]
    pub cycles: Vec<PathBuf>,
    /// Folder of efficiency maps; default: the embedded maps.
    #[arg(long)]
    pub maps: Option<PathBuf>,
    /// Time step in s, overriding the config's `sim.dt_s` (0.001 is the method
    /// paper's step; the default was chosen by `converge`).
    #[arg(long, value_parser = super::flags::dt_s)]
    pub dt: Option<f64>,
    /// Tire model on every cycle, overriding `[sim.tire]` (its per-cycle entries too).
    #[arg(long, value_enum)]
    pub tire_model: Option<TireModelArg>,
    /// Slip-target traction control on (`[sim.slip_control]`, off by default).
    #[arg(long)]
    pub slip_control: bool,
}

/// `--cycles`: a folder stands for the .csv files in it, in name order (a
/// folder that cannot be read, or has none, is kept for the loader to refuse).
pub fn cycle_files(given: &[PathBuf]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for p in given {
        let mut inside: Vec<PathBuf> = match std::fs::read_dir(p) {
            Ok(dir) => dir
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "csv"))
                .collect(),
            Err(_) => Vec::new(),
        };
        inside.sort();
        if inside.is_empty() {
            out.push(p.clone());
        } else {
            out.extend(inside);
        }
    }
    out
}

/// `[sim.tire] model` on the command line, named as in the config.
#[derive(Clone, Copy, ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum TireModelArg {
    Brixius,
    MagicFormula,
    Lugre,
}

impl InputArgs {
    pub fn sources(&self) -> Sources {
        Sources {
            config: self.config.clone(),
            cycles: cycle_files(&self.cycles),
            maps: self.maps.clone(),
            dt_s: self.dt,
            tire_model: self.tire_model.map(|t| match t {
                TireModelArg::Brixius => TireModelKind::Brixius,
                TireModelArg::MagicFormula => TireModelKind::MagicFormula,
                TireModelArg::Lugre => TireModelKind::Lugre,
            }),
            slip_control: self.slip_control,
        }
    }
    pub fn load(&self) -> Result<Inputs> {
        Ok(Inputs::load(&self.sources())?)
    }
}

#[derive(Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub inputs: InputArgs,
    /// Output folder: sweep.csv, pareto.csv, best.csv, pareto.svg, README.md,
    /// manifest.toml, config.toml (a shard: lanes.csv, manifest.toml,
    /// config.toml). Replaced as one set when the run ends. In a shard's
    /// folder name `{k}` and `{n}` stand for its index and count.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// auto: a hardware GPU if there is one, else the faster of a software
    /// adapter and the CPU (measured on this job); cpu: the f64 reference;
    /// gpu: the WGSL kernel on an adapter.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    pub backend: BackendChoice,
    /// Adapter name (substring) for the GPU backend.
    #[arg(long)]
    pub adapter: Option<String>,
    /// Worker threads of the CPU backend (default: all cores).
    #[arg(long, value_parser = super::flags::threads())]
    pub threads: Option<usize>,
    /// Run shard K of N (1-based: 1/4 … 4/4): the candidates whose id ≡ K−1
    /// (mod N). Writes lanes.csv and manifest.toml for `merge`.
    #[arg(long, value_name = "K/N", conflicts_with = "shard_from_env")]
    pub shard: Option<String>,
    /// Take the shard from the scheduler: Slurm SLURM_ARRAY_TASK_ID/COUNT/MIN,
    /// Kubernetes JOB_COMPLETION_INDEX, AWS Batch AWS_BATCH_JOB_ARRAY_INDEX/SIZE.
    #[arg(long)]
    pub shard_from_env: bool,
    /// Number of shards where the scheduler does not export it (Kubernetes
    /// Indexed Job; or set TRACTOR_SWEEP_SHARD_COUNT).
    #[arg(long, requires = "shard_from_env")]
    pub shard_count: Option<usize>,
    /// Continue an interrupted run from its checkpoint in the output folder
    /// (refused when the config, inputs, program or backend differ); without
    /// a checkpoint the run starts from the beginning.
    #[arg(long)]
    pub resume: bool,
    /// Candidates per checkpoint chunk (default: 1/32 of the run, at least
    /// 256 lanes on the CPU, 65,536 on a GPU; a resume keeps the checkpoint's).
    #[arg(long, value_name = "N")]
    pub checkpoint_every: Option<usize>,
    /// Run even when the estimated lane-steps exceed the documented size
    /// (`sweep::run::LARGE_RUN_LANE_STEPS`, 1e11: hours of work).
    #[arg(long)]
    pub allow_large: bool,
}

/// The shard the flags ask for (the whole space without shard flags).
fn resolve_shard(a: &SweepArgs) -> Result<Option<Shard>> {
    if let Some(s) = &a.shard {
        return Ok(Some(Shard::parse(s)?));
    }
    if a.shard_from_env {
        let (shard, from) = Shard::from_env(&|k| std::env::var(k).ok(), a.shard_count)?;
        eprintln!("{from}");
        return Ok(Some(shard));
    }
    Ok(None)
}

/// `--out` with `{k}` and `{n}` replaced by the shard's index and count, so
/// one command line serves every task of a scheduler array.
fn shard_out(out: &Path, shard: Option<Shard>) -> Result<PathBuf> {
    let text = out.to_string_lossy();
    if !text.contains("{k}") && !text.contains("{n}") {
        return Ok(out.to_path_buf());
    }
    let Some(s) = shard else {
        bail!(
            "--out: value '{text}': {{k}} and {{n}} stand for the shard index and count;              give --shard or --shard-from-env"
        );
    };
    Ok(PathBuf::from(
        text.replace("{k}", &s.index.to_string())
            .replace("{n}", &s.count.to_string()),
    ))
}

/// Rough bytes the outputs (and the checkpoint) take.
fn estimate_bytes(candidates: usize, cycles: usize, sharded: bool) -> u64 {
    let lanes = (candidates * cycles) as u64;
    let checkpoint = lanes * 450;
    let results = if sharded {
        lanes * 450
    } else {
        (candidates as u64 * (400 + cycles as u64 * 560)) * 13 / 10
    };
    checkpoint + results + 200_000
}

pub fn sweep(mut a: SweepArgs) -> Result<()> {
    let started = tractor_sweep::manifest::utc_now();
    set_threads(a.threads)?;
    let shard = resolve_shard(&a)?;
    a.out = shard_out(&a.out, shard)?;
    let src = a.inputs.sources();
    let inputs = Inputs::load(&src)?;
    // Objectives that are not columns of this sweep are refused before any lane runs.
    let hybrids = inputs.candidates.iter().any(|c| c.topology.is_hybrid());
    let factors = inputs.config.space.speed_factors.clone();
    let speeds = factors != [1.0];
    if speeds && shard.is_some() {
        bail!(
            "[space] speed_factors {factors:?}: shards and merge do not carry speed factors yet; \
             run the sweep unsharded (or one config per factor)"
        );
    }
    tractor_sweep::objectives::resolve(
        &inputs.config.objectives.list(),
        &tractor_sweep::report::header_for(&inputs.cycle_infos(), hybrids, speeds),
        &src.config
            .as_ref()
            .map_or("default.toml".into(), |p| p.display().to_string()),
    )?;
    let prepared = inputs.prepare_speed_factors();
    if let Some(c) = prepared
        .cycles
        .iter()
        .find(|c| c.name.contains([',', '"', '\n', '\r']))
    {
        bail!(
            "cycle '{}': an operation name with a comma, quote or line break cannot be stored in \
             the checkpoint and shard files; rename the operation in its sidecar",
            c.name
        );
    }
    let whole = shard.unwrap_or(Shard::WHOLE);
    let ids = whole.ids(inputs.candidates.len());
    let cands: Vec<Candidate> = ids.iter().map(|&i| inputs.candidates[i]).collect();
    let job = inputs.job(&cands, &prepared);
    let n_cycles = job.cycles.len();
    let all_lanes: Vec<usize> = (0..job.n_lanes()).collect();
    super::estimate::guard("sweep", job.estimated_lane_steps(&all_lanes), a.allow_large)?;
    let set = OutSet::open(
        &a.out,
        estimate_bytes(cands.len(), n_cycles, shard.is_some()),
    )
    .context("checking the output folder before simulating")?;
    for n in &set.notices {
        eprintln!("{n}");
    }
    let inputs_id = tractor_sweep::manifest::inputs_id(&inputs, &src)?;
    let lanes: Vec<usize> = (0..job.n_lanes()).collect();
    eprintln!(
        "{}{} candidates × {} cycles = {} lanes, about {:.2e} lane-steps at dt = {} s; PTO: {} {:.1} kW",
        shard.map(|s| format!("shard {s}: ")).unwrap_or_default(),
        job.candidates.len(),
        n_cycles,
        lanes.len(),
        job.estimated_lane_steps(&lanes),
        job.sim.dt_s,
        prepared.pto_machine,
        prepared.pto_rated_kw
    );
    for l in &inputs.relaxed_limits {
        eprintln!("limit relaxed: {l}");
    }

    // Checkpoint: chunks of candidates; a resume takes the finished ones.
    if a.checkpoint_every == Some(0) {
        bail!("--checkpoint-every: value '0': must be at least 1");
    }
    let checkpoint = Checkpoint::at(&set.checkpoint_dir());
    let mut id = CheckpointId {
        version: tractor_sweep::manifest::VERSION.into(),
        commit: tractor_sweep::manifest::COMMIT.into(),
        backend: String::new(),
        shard: whole.to_string(),
        chunk_candidates: a.checkpoint_every.unwrap_or(0),
        inputs: inputs_id.clone(),
    };
    let earlier = checkpoint.identity()?;
    let mut choice = a.backend;
    let mut adapter = a.adapter.clone();
    let resume_from = match (&earlier, a.resume) {
        (Some(old), true) => {
            // Without --checkpoint-every a resume keeps the checkpoint's chunks.
            if a.checkpoint_every.is_none() {
                id.chunk_candidates = old.chunk_candidates;
            }
            let d = old.differences(&id, false);
            if !d.is_empty() {
                bail!(
                    "--resume: the checkpoint in {} is from a different run; nothing was changed. \
                     Differences:\n  {}\nRun without --resume to start over (the checkpoint is \
                     then discarded).",
                    checkpoint_path(&set).display(),
                    d.join("\n  ")
                );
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
            Some(old.clone())
        }
        (None, true) => {
            eprintln!(
                "--resume: no checkpoint in {}; starting from the beginning",
                a.out.display()
            );
            None
        }
        (Some(_), false) => {
            let n = checkpoint.chunk_files()?.len();
            if n > 0 {
                eprintln!(
                    "discarding the checkpoint of an interrupted run ({n} chunks) in {}; \
                     --resume would have continued it",
                    a.out.display()
                );
            }
            None
        }
        (None, false) => None,
    };

    let sel = select(choice, adapter.as_deref(), &inputs.config.gpu, &job)?;
    if let Some(n) = &sel.notice {
        eprintln!("{n}");
    }
    super::estimate::print(job.estimated_lane_steps(&all_lanes), &sel);
    let mut backend = sel.backend;
    id.backend = backend_key(&backend);
    if id.chunk_candidates == 0 {
        id.chunk_candidates = default_chunk(&backend, cands.len(), n_cycles);
    }
    let chunk = id.chunk_candidates;
    let n_chunks = cands.len().div_ceil(chunk);
    let mut done: BTreeMap<usize, Vec<LaneRow>> = BTreeMap::new();
    let cand_ids: &[usize] = &ids;
    let keys = |k: usize| -> Option<Vec<(usize, String)>> {
        if k >= n_chunks {
            return None;
        }
        let (c0, c1) = (k * chunk, ((k + 1) * chunk).min(cands.len()));
        Some(
            (c0..c1)
                .flat_map(|ci| {
                    prepared
                        .cycles
                        .iter()
                        .map(move |y| (cand_ids[ci], y.name.clone()))
                })
                .collect(),
        )
    };
    match &resume_from {
        Some(old) => {
            if old.backend != id.backend {
                bail!(
                    "--resume: the checkpoint in {} was made on {}, this run selected {}; \
                     give the same --backend (and --adapter) or run without --resume",
                    checkpoint_path(&set).display(),
                    old.backend,
                    id.backend
                );
            }
            done = checkpoint.load_chunks(&keys)?;
            eprintln!(
                "--resume: {} of {n_chunks} chunks finished earlier are taken from the checkpoint",
                done.len()
            );
        }
        None => checkpoint.start(&id)?,
    }
    let resumed_lanes: usize = done.values().map(|r| r.len()).sum();

    let description = backend.describe();
    let mut run = run_info(&backend, &description, started, resumed_lanes);
    eprintln!("backend: {description}");
    let pb = progress_bar(&job, &lanes);
    pb.inc(resumed_lanes as u64);
    let per_lane = job.estimated_lane_steps(&lanes) / lanes.len().max(1) as f64;
    let t0 = Instant::now();
    let mut gpu_error: Option<String> = None;
    let mut finished_on_cpu = 0;
    let mut written = 0;
    let mut new_steps = 0.0;
    for k in 0..n_chunks {
        if done.contains_key(&k) {
            continue;
        }
        let (c0, c1) = (k * chunk, ((k + 1) * chunk).min(cands.len()));
        let chunk_lanes: Vec<usize> = (c0 * n_cycles..c1 * n_cycles).collect();
        let outcome = backend.run(&job, &chunk_lanes, &|n| {
            pb.inc(n as u64);
            let pos = pb.position();
            if pos.is_multiple_of(64) || n > 1 {
                let rate = (pos as usize - resumed_lanes) as f64 * per_lane
                    / t0.elapsed().as_secs_f64().max(1e-9);
                pb.set_message(format!("~{rate:.2e} lane-steps/s"));
            }
        });
        if let Some(e) = outcome.gpu_error {
            eprintln!(
                "error: the GPU failed ({e}); {} lanes were finished on the CPU, the rest run there",
                outcome.finished_on_cpu
            );
            gpu_error.get_or_insert(e);
            finished_on_cpu += outcome.finished_on_cpu;
            backend = Backend::Cpu;
        } else if gpu_error.is_some() {
            finished_on_cpu += chunk_lanes.len();
        }
        new_steps += lane_steps(&outcome.metrics, job.sim.dt_s);
        let rows: Vec<LaneRow> = chunk_lanes
            .iter()
            .zip(outcome.metrics)
            .map(|(&l, m)| {
                let (ci, yi) = job.lane(l);
                LaneRow {
                    candidate_id: cands[ci].id,
                    cycle: prepared.cycles[yi].name.clone(),
                    metrics: m,
                }
            })
            .collect();
        checkpoint.write_chunk(k, &rows)?;
        done.insert(k, rows);
        written += 1;
        tractor_sweep::outset::fault(&format!("chunk-{written}"));
    }
    pb.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let rows: Vec<LaneRow> = done.into_values().flatten().collect();
    let metrics: Vec<LaneMetrics> = rows.iter().map(|r| r.metrics).collect();
    let steps = new_steps;
    eprintln!(
        "simulated {:.3e} lane-steps in {:.1} s on {description}: {:.3e} lane-steps/s",
        steps,
        wall,
        steps / wall.max(1e-9)
    );

    let t1 = Instant::now();
    // Where the tables-and-files time goes (BENCHMARKS.md, "Full default sweep").
    let mut ranked_s = 0.0;
    let staging = set.staging()?;
    let mut names: Vec<&str> = Vec::new();
    let table = if shard.is_some() {
        let text = tractor_sweep::lanes::to_csv(&rows);
        tractor_sweep::io::write_atomic(&staging.join("lanes.csv"), |w| {
            w.write_all(text.as_bytes())
        })?;
        names.push("lanes.csv");
        None
    } else {
        let cycles = inputs.cycle_infos();
        let table = tractor_sweep::report::build_table_with(
            collect_factor_results(&job, metrics, &factors),
            &cycles,
            &job.sim,
            &inputs.config.objectives.list(),
        )?;
        ranked_s = t1.elapsed().as_secs_f64();
        let config_text = inputs.config.to_toml_string();
        tractor_sweep::report::write_outputs_with(&table, &staging, Some(&config_text))
            .with_context(|| format!("writing results to {}", a.out.display()))?;
        names.extend([
            "sweep.csv",
            "pareto.csv",
            "best.csv",
            "pareto.svg",
            "efficiency.svg",
            "report.html",
            "README.md",
        ]);
        Some(table)
    };
    let files_s = t1.elapsed().as_secs_f64();
    if let Some(e) = &gpu_error {
        run.backend_description.push_str(&format!(
            "; the GPU failed ({e}), {finished_on_cpu} lanes ran on the CPU"
        ));
    }
    write_provenance(
        &staging,
        &inputs.config,
        Manifest {
            kind: if shard.is_some() { "shard" } else { "sweep" }.into(),
            program: tractor_sweep::manifest::Program::current(),
            inputs: inputs_id,
            run,
            shard: shard.map(|s| ShardInfo {
                index: s.index,
                count: s.count,
                assignment: "strided: candidate_id % count == index - 1".into(),
                candidates: ids.len(),
                candidate_ids: compact_ids(&ids),
            }),
            merged_shards: Vec::new(),
            files: Vec::new(),
        },
        &names,
    )?;
    let manifest_s = t1.elapsed().as_secs_f64();
    tractor_sweep::outset::fault("staged");
    set.commit()
        .with_context(|| format!("switching the new results into {}", a.out.display()))?;

    match &table {
        Some(table) => {
            println!(
                "{}",
                tractor_sweep::report::summary(table, job.sim.battery_kwh)
            );
            if let Some(l) = tractor_sweep::report::near_threshold_line(table, job.sim.dt_s) {
                println!("{l}");
            }
            println!("backend: {description}; dt = {} s", job.sim.dt_s);
            println!(
                "PTO drive (every lane): {} {:.1} kW, sized for the largest PTO demand over the cycles; mean efficiency {:.1} %",
                prepared.pto_machine,
                prepared.pto_rated_kw,
                100.0 * prepared.pto_mean_efficiency
            );
            for l in &inputs.relaxed_limits {
                println!("limit relaxed in a cycle's sidecar: {l}");
            }
            println!(
                "wrote {}/sweep.csv, pareto.csv, best.csv, pareto.svg, efficiency.svg, report.html, README.md, manifest.toml, config.toml",
                a.out.display()
            );
        }
        None => println!(
            "shard {}: {} candidates × {n_cycles} cycles; wrote {}/lanes.csv, manifest.toml, \
             config.toml (combine the shards with `tractor-sweep merge`)",
            whole,
            cands.len(),
            a.out.display()
        ),
    }
    eprintln!(
        "simulation {wall:.1} s, tables and files {:.2} s (ranking {ranked_s:.2} s, \
         files {:.2} s, manifest and hashes {:.2} s)",
        t1.elapsed().as_secs_f64(),
        files_s - ranked_s,
        manifest_s - files_s
    );
    match gpu_error {
        Some(e) => Err(anyhow::anyhow!(
            "the GPU failed ({e}); {finished_on_cpu} lanes were finished on the CPU, results are complete"
        )),
        None => Ok(()),
    }
}

/// Candidates per checkpoint chunk: 1/32 of the run, but enough lanes per
/// chunk to keep the backend busy (a chunk ends when its slowest lane does):
/// 256 lanes on the CPU (independent of the thread count, so a resume on a
/// node with other cores agrees), 65,536 on a GPU, which wants many lanes in
/// flight.
fn default_chunk(backend: &Backend, candidates: usize, cycles: usize) -> usize {
    let min_lanes: usize = match backend {
        Backend::Cpu => 256,
        Backend::Gpu(_) => 65_536,
    };
    candidates
        .div_ceil(32)
        .max(min_lanes.div_ceil(cycles.max(1)))
        .clamp(1, candidates.max(1))
}

fn checkpoint_path(set: &OutSet) -> PathBuf {
    set.checkpoint_dir()
}

/// "cpu" or "gpu on <adapter name>": what a checkpoint's chunks ran on.
fn backend_key(b: &Backend) -> String {
    match b {
        Backend::Cpu => "cpu".into(),
        Backend::Gpu(ctx) => format!("gpu on {}", ctx.adapter.name),
    }
}

fn run_info(
    backend: &Backend,
    description: &str,
    started: String,
    resumed_lanes: usize,
) -> RunInfo {
    let (kind, adapter, driver) = match backend {
        Backend::Cpu => ("cpu", String::new(), String::new()),
        Backend::Gpu(ctx) => ("gpu", ctx.adapter.name.clone(), ctx.adapter.driver.clone()),
    };
    RunInfo {
        backend: kind.into(),
        backend_description: description.into(),
        adapter,
        driver,
        threads: rayon::current_num_threads(),
        host: tractor_sweep::manifest::host_name(),
        started_utc: started,
        finished_utc: String::new(),
        resumed_lanes,
    }
}

/// Writes config.toml (the effective config) and manifest.toml (with the
/// rows and hashes of `names` and config.toml) into `dir`.
pub fn write_provenance(
    dir: &Path,
    config: &tractor_sweep::config::Config,
    mut manifest: Manifest,
    names: &[&str],
) -> Result<()> {
    let text = config.to_toml_string();
    tractor_sweep::io::write_atomic(&dir.join(CONFIG_FILE_NAME), |w| {
        w.write_all(text.as_bytes())
    })?;
    for n in names.iter().chain([&CONFIG_FILE_NAME]) {
        manifest.files.push(FileInfo::of(dir, n)?);
    }
    manifest.run.finished_utc = tractor_sweep::manifest::utc_now();
    let text = manifest.to_toml();
    tractor_sweep::io::write_atomic(&dir.join(MANIFEST_FILE), |w| w.write_all(text.as_bytes()))?;
    Ok(())
}

pub(super) fn progress_bar(job: &SweepJob, lanes: &[usize]) -> ProgressBar {
    let pb = ProgressBar::new(lanes.len() as u64);
    let per_lane = job.estimated_lane_steps(lanes) / lanes.len().max(1) as f64;
    pb.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} lanes  {msg}  elapsed {elapsed_precise}  ETA {eta_precise}",
        )
        .expect("progress template"),
    );
    pb.set_message(format!("~{per_lane:.0} steps/lane"));
    pb
}

/// Lane-steps actually simulated.
pub fn lane_steps(metrics: &[LaneMetrics], dt: f64) -> f64 {
    metrics.iter().map(|m| (m.time_s / dt).round()).sum()
}

pub fn set_threads(threads: Option<usize>) -> Result<()> {
    if let Some(n) = threads {
        if n == 0 {
            bail!("--threads: value '0': must be at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("setting the thread count")?;
    }
    Ok(())
}

#[derive(Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub inputs: InputArgs,
    /// Candidate id in the design space (see sweep.csv).
    #[arg(long)]
    pub id: Option<usize>,
    /// Or the design variables: topology…
    #[arg(long, value_enum)]
    pub topology: Option<TopologyArg>,
    /// …machine type (front and rear, central, or every wheel)…
    #[arg(long, value_enum, default_value_t = MachineArg::Psm)]
    pub machine: MachineArg,
    /// …rear machine type when it differs from the front (AI only)…
    #[arg(long, value_enum)]
    pub machine_rear: Option<MachineArg>,
    #[arg(long, default_value_t = 1, value_parser = super::flags::gears())]
    pub gears: u32,
    #[arg(long, default_value_t = 0.0, value_parser = super::flags::power_kw)]
    pub power_front_kw: f64,
    #[arg(long, default_value_t = 0.0, value_parser = super::flags::power_kw)]
    pub power_rear_kw: f64,
    #[arg(long, default_value_t = 0.0, value_parser = super::flags::power_kw)]
    pub power_central_kw: f64,
    /// Per wheel (four_wheel_individual).
    #[arg(long, default_value_t = 0.0, value_parser = super::flags::power_kw)]
    pub power_wheel_kw: f64,
    #[arg(long, default_value_t = 1.0, value_parser = super::flags::gear_step)]
    pub gear_step: f64,
    /// Cycle name (operation), e.g. tillage.
    #[arg(long, default_value = "tillage")]
    pub cycle: String,
    /// Trace CSV to write.
    #[arg(long, default_value = "out/trace.csv")]
    pub trace: PathBuf,
    /// Trace sampling interval in s (rounded to whole time steps).
    #[arg(long, default_value_t = 0.1, value_parser = super::flags::every_s)]
    pub every_s: f64,
    /// Also plot the trace over distance to this SVG: target and actual speed,
    /// wheel slips, throttle, gear and battery power.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Named as in the config (`axle_individual`, …).
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum TopologyArg {
    AxleIndividual,
    CentralMotor,
    FourWheelIndividual,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MachineArg {
    Psm,
    Im,
}

impl From<MachineArg> for MachineType {
    fn from(m: MachineArg) -> Self {
        match m {
            MachineArg::Psm => MachineType::Psm,
            MachineArg::Im => MachineType::Im,
        }
    }
}

/// A power flag: finite and > 0.
fn power(flag: &str, kw: f64) -> Result<f64> {
    if kw.is_finite() && kw > 0.0 {
        Ok(kw)
    } else {
        bail!("{flag}: value '{kw}': must be a power > 0 kW")
    }
}

impl SimulateArgs {
    fn candidate(&self, inputs: &Inputs) -> Result<Candidate> {
        if let Some(id) = self.id {
            return inputs.candidates.get(id).copied().with_context(|| {
                format!(
                    "--id: value '{id}': the design space has {} candidates",
                    inputs.candidates.len()
                )
            });
        }
        let Some(topology) = self.topology else {
            bail!("give --id or --topology with the design variables");
        };
        let front: MachineType = self.machine.into();
        let rear = self.machine_rear.map(MachineType::from).unwrap_or(front);
        let mut c = Candidate {
            id: usize::MAX,
            topology: Topology::AxleIndividual,
            machine_front: front,
            machine_rear: front,
            gears: self.gears,
            power_front_kw: 0.0,
            power_rear_kw: 0.0,
            power_central_kw: 0.0,
            power_wheel_kw: 0.0,
            gear_step: self.gear_step,
            power_engine_kw: 0.0,
            power_generator_kw: 0.0,
            battery_kwh: 0.0,
        };
        match topology {
            TopologyArg::AxleIndividual => {
                c.machine_rear = rear;
                c.power_front_kw = power("--power-front-kw", self.power_front_kw)?;
                c.power_rear_kw = power("--power-rear-kw", self.power_rear_kw)?;
            }
            TopologyArg::CentralMotor => {
                c.topology = Topology::CentralMotor;
                c.power_central_kw = power("--power-central-kw", self.power_central_kw)?;
            }
            TopologyArg::FourWheelIndividual => {
                c.topology = Topology::FourWheelIndividual;
                c.power_wheel_kw = power("--power-wheel-kw", self.power_wheel_kw)?;
                if self.gears != 1 {
                    bail!(
                        "--gears: value '{}': four_wheel_individual has single-speed reducers",
                        self.gears
                    );
                }
            }
        }
        if !(1..=2).contains(&c.gears) {
            bail!("--gears: value '{}': must be 1 or 2", c.gears);
        }
        if !(c.gear_step.is_finite() && c.gear_step >= 1.0 && c.gear_step <= 10.0) {
            bail!("--gear-step: value '{}': must be in [1, 10]", c.gear_step);
        }
        if c.gears == 1 {
            c.gear_step = 1.0;
        }
        // Match the design-space row when there is one, for its id.
        Ok(inputs
            .candidates
            .iter()
            .find(|d| {
                let mut d = **d;
                d.id = usize::MAX;
                d == c
            })
            .copied()
            .unwrap_or(c))
    }
}

pub fn simulate(a: SimulateArgs) -> Result<()> {
    let inputs = a.inputs.load()?;
    let cand = a.candidate(&inputs)?;
    let prepared = inputs.prepare();
    let Some(yi) = prepared.cycles.iter().position(|c| c.name == a.cycle) else {
        let names: Vec<_> = prepared.cycles.iter().map(|c| c.name.as_str()).collect();
        bail!(
            "--cycle: value '{}': no such cycle (have {})",
            a.cycle,
            names.join(", ")
        );
    };
    let cands = [cand];
    let job = inputs.job(&cands, &prepared);
    let train = cand.drivetrain(job.lib, &job.vehicle);
    if !(a.every_s.is_finite() && a.every_s > 0.0) {
        bail!(
            "--every-s: value '{}': must be a positive number of seconds",
            a.every_s
        );
    }
    let mut trace = Trace::new(((a.every_s / job.sim.dt_s).round() as usize).max(1));
    let m = simulate_lane(
        &train,
        &job.cycles[yi],
        &job.vehicle,
        job.lib,
        &job.sim,
        &mut trace,
    );
    write_trace(&a.trace, &trace, train.n_units)?;
    if let Some(path) = &a.plot {
        let title = format!("{} on {}", cand.describe(), a.cycle);
        let svg = trace_svg(&title, &trace);
        tractor_sweep::io::write_atomic(path, |w| w.write_all(svg.as_bytes()))
            .with_context(|| format!("writing plot {}", path.display()))?;
        println!("plot: {}", path.display());
    }
    let d = &inputs.demands[yi];
    println!(
        "candidate {}: {}",
        if cand.id == usize::MAX {
            "(custom)".to_string()
        } else {
            cand.id.to_string()
        },
        cand.describe()
    );
    if cand.topology.is_hybrid() {
        print_hybrid_metrics(&a.cycle, &m, d.width_m, &job.sim);
    } else {
        print_metrics(&a.cycle, &m, d.width_m, &job.sim);
    }
    println!("trace: {} ({} rows)", a.trace.display(), trace.rows.len());
    Ok(())
}

fn print_metrics(
    cycle: &str,
    m: &LaneMetrics,
    width_m: Option<f64>,
    sim: &tractor_sweep::params::SimParams,
) {
    println!(
        "cycle {cycle}: {:.1} s, {:.1} m, completed: {}",
        m.time_s, m.distance_m, m.completed
    );
    println!(
        "  battery energy {:.4} kWh (traction {:.4}, regenerated {:.4}, PTO {:.4}, aux {:.4}; friction-braked {:.4})",
        m.energy_kwh, m.traction_kwh, m.regen_kwh, m.pto_kwh, m.aux_kwh, m.friction_brake_kwh
    );
    let per_ha = m
        .kwh_per_ha(width_m)
        .map(|v| format!("{v:.3} kWh/ha, "))
        .unwrap_or_default();
    println!(
        "  {per_ha}{:.3} kWh/h, {:.1} h on a {} kWh battery",
        m.kwh_per_h(),
        sim.battery_kwh / m.kwh_per_h(),
        sim.battery_kwh
    );
    println!(
        "  η_drivetrain {:.4}, η_tractive {:.4}, η_power_delivery {:.4}",
        m.eta_drivetrain(),
        m.eta_tractive(),
        m.eta_power_delivery()
    );
    println!(
        "  mean throttle {:.1} %, full throttle {:.2} s (max {}), stalled {:.2} s (max {}), RMS speed error {:.3} km/h",
        m.mean_throttle_pct, m.full_throttle_s, sim.max_full_throttle_s, m.stall_s, sim.max_stall_s, m.rms_speed_error_kmh
    );
    println!(
        "  mean slip FL {:.4}, FR {:.4}, RL {:.4}, RR {:.4}; envelope clamps {}",
        m.mean_slip[0], m.mean_slip[1], m.mean_slip[2], m.mean_slip[3], m.envelope_clamps
    );
    if sim.slip_control.enabled {
        println!(
            "  slip control active {:.2} s, traction given up {:.4} kWh",
            m.slip_control_s, m.slip_control_kwh
        );
    }
}

/// A hybrid lane's summary: fuel, the pack's SOC, the engine, generator and
/// motor figures (docs/model.md §9) instead of the battery-electric runtime.
fn print_hybrid_metrics(
    cycle: &str,
    m: &LaneMetrics,
    width_m: Option<f64>,
    sim: &tractor_sweep::params::SimParams,
) {
    use tractor_sweep::model::metrics::HybridMetrics;
    let h = &m.hybrid;
    println!(
        "cycle {cycle}: {:.1} s, {:.1} m, completed: {}",
        m.time_s, m.distance_m, m.completed
    );
    let per_ha = m
        .kwh_per_ha(width_m)
        .map(|v| format!(", {v:.3} kWh/ha"))
        .unwrap_or_default();
    println!(
        "  fuel {:.3} kg ({:.2} L/h, {:.3} kWh); total energy {:.4} kWh (fuel + battery EMF){per_ha}",
        h.fuel_kg, h.fuel_l_per_h, h.fuel_kwh, m.energy_kwh
    );
    println!(
        "  battery: SOC {:.3} → {:.3}, out {:.4} kWh, in {:.4} kWh, loss {:.4} kWh",
        h.soc_initial, h.soc_final, h.battery_out_kwh, h.battery_in_kwh, h.battery_loss_kwh
    );
    println!(
        "  engine {:.4} kWh, generator {:.4} kWh (loss {:.4}), ring {:.4} kWh, planetary loss {:.4} kWh",
        h.engine_kwh, h.generator_kwh, h.generator_loss_kwh, h.ring_kwh, h.planetary_loss_kwh
    );
    let (ml, me) = HybridMetrics::loss_and_efficiency(h.motoring_kwh());
    let (gl, ge) = HybridMetrics::loss_and_efficiency(h.generating_kwh());
    println!(
        "  traction motor: loss {:.4} kWh, mean η {:.4} (motoring: loss {ml:.4} kWh, η {me:.4}; generating: loss {gl:.4} kWh, η {ge:.4})",
        h.motor_loss_kwh, h.motor_mean_efficiency
    );
    println!(
        "  modes: battery {:.1} s, hybrid {:.1} s, max {:.1} s; unserved {:.4} kWh, dumped {:.4} kWh",
        h.mode_s[0], h.mode_s[1], h.mode_s[2], h.unserved_kwh, h.dumped_kwh
    );
    println!(
        "  mean throttle {:.1} %, full throttle {:.2} s (max {}), stalled {:.2} s (max {}), RMS speed error {:.3} km/h",
        m.mean_throttle_pct, m.full_throttle_s, sim.max_full_throttle_s, m.stall_s, sim.max_stall_s, m.rms_speed_error_kmh
    );
}

/// Trace columns: a name and how to format it from a step record; the unit
/// columns repeat per drive unit (`_u0`, `_u1`, …).
type TraceColumn = (&'static str, fn(&StepRecord) -> String);

const TRACE_COLUMNS: [TraceColumn; 10] = [
    ("time_s", |r| format!("{:.3}", r.time_s)),
    ("distance_m", |r| format!("{:.3}", r.distance_m)),
    ("target_speed_kmh", |r| {
        format!("{:.3}", r.v_target_mps * 3.6)
    }),
    ("speed_kmh", |r| format!("{:.3}", r.v_mps * 3.6)),
    ("throttle", |r| format!("{:.4}", r.throttle)),
    ("gear", |r| r.gear.to_string()),
    ("slip_fl", |r| format!("{:.5}", r.slip[0])),
    ("slip_fr", |r| format!("{:.5}", r.slip[1])),
    ("slip_rl", |r| format!("{:.5}", r.slip[2])),
    ("slip_rr", |r| format!("{:.5}", r.slip[3])),
];

type UnitColumn = (&'static str, fn(&StepRecord, usize) -> String);

const UNIT_COLUMNS: [UnitColumn; 4] = [
    ("motor_speed_rpm", |r, u| {
        format!("{:.1}", r.motor_speed_rpm[u])
    }),
    ("motor_torque_nm", |r, u| {
        format!("{:.2}", r.motor_torque_nm[u])
    }),
    ("eta_chain", |r, u| format!("{:.4}", r.eta_chain[u])),
    ("slip_control_factor", |r, u| format!("{:.4}", r.control[u])),
];

/// The trace's panels over distance (the method paper's Figs. 10–11).
fn trace_svg(title: &str, trace: &Trace) -> String {
    use tractor_sweep::plot::{panels_svg, Panel, Series};
    let x: Vec<f64> = trace.rows.iter().map(|r| r.distance_m).collect();
    let col = |f: &dyn Fn(&StepRecord) -> f64| trace.rows.iter().map(f).collect::<Vec<f64>>();
    let series = |name: &str, colour: &'static str, f: &dyn Fn(&StepRecord) -> f64| Series {
        name: name.into(),
        colour,
        values: col(f),
    };
    let panels = [
        Panel {
            y_label: "speed (km/h)".into(),
            series: vec![
                series("target", "#222222", &|r| r.v_target_mps * 3.6),
                series("actual", "#d62728", &|r| r.v_mps * 3.6),
            ],
        },
        Panel {
            y_label: "slip (%)".into(),
            series: vec![
                series("front left", "#1f77b4", &|r| 100.0 * r.slip[0]),
                series("front right", "#aec7e8", &|r| 100.0 * r.slip[1]),
                series("rear left", "#ff7f0e", &|r| 100.0 * r.slip[2]),
                series("rear right", "#ffbb78", &|r| 100.0 * r.slip[3]),
            ],
        },
        Panel {
            y_label: "throttle (%)".into(),
            series: vec![series("throttle", "#2ca02c", &|r| 100.0 * r.throttle)],
        },
        Panel {
            y_label: "gear".into(),
            series: vec![series("gear", "#9467bd", &|r| f64::from(r.gear))],
        },
        Panel {
            y_label: "battery power (kW)".into(),
            series: vec![series("battery", "#8c564b", &|r| r.battery_power_kw)],
        },
    ];
    panels_svg(title, "distance (m)", &x, &panels)
}

/// A hybrid lane's trace columns after the battery-electric ones: the traction
/// motor in its own terms, engine, generator, ring, SOC and mode.
type HybridColumn = (&'static str, fn(&HybridRecord) -> String);

const HYBRID_COLUMNS: [HybridColumn; 9] = [
    ("traction_motor_speed_rpm", |h| {
        format!("{:.1}", h.motor_speed_rpm)
    }),
    ("traction_motor_torque_nm", |h| {
        format!("{:.2}", h.motor_torque_nm)
    }),
    ("engine_speed_rpm", |h| format!("{:.1}", h.engine_speed_rpm)),
    ("engine_torque_nm", |h| format!("{:.2}", h.engine_torque_nm)),
    ("engine_kw", |h| format!("{:.3}", h.engine_kw)),
    ("generator_kw", |h| format!("{:.3}", h.generator_kw)),
    ("ring_kw", |h| format!("{:.3}", h.ring_kw)),
    ("soc", |h| format!("{:.5}", h.soc)),
    ("mode", |h| {
        ["battery", "hybrid", "max"][usize::from(h.mode.min(2))].to_string()
    }),
];

fn write_trace(path: &std::path::Path, trace: &Trace, n_units: usize) -> Result<()> {
    let hybrid = trace.rows.first().is_some_and(|r| r.hybrid.is_some());
    tractor_sweep::io::write_atomic(path, |w| {
        let mut header: Vec<String> = TRACE_COLUMNS.iter().map(|c| c.0.to_string()).collect();
        for u in 0..n_units {
            header.extend(UNIT_COLUMNS.iter().map(|c| format!("{}_u{u}", c.0)));
        }
        header.push("battery_power_kw".into());
        if hybrid {
            header.extend(HYBRID_COLUMNS.iter().map(|c| c.0.to_string()));
        }
        writeln!(w, "{}", header.join(","))?;
        for r in &trace.rows {
            let mut row: Vec<String> = TRACE_COLUMNS.iter().map(|c| (c.1)(r)).collect();
            for u in 0..n_units {
                row.extend(UNIT_COLUMNS.iter().map(|c| (c.1)(r, u)));
            }
            row.push(format!("{:.3}", r.battery_power_kw));
            if let Some(h) = r.hybrid.filter(|_| hybrid) {
                row.extend(HYBRID_COLUMNS.iter().map(|c| (c.1)(&h)));
            }
            writeln!(w, "{}", row.join(","))?;
        }
        Ok(())
    })
    .with_context(|| format!("writing trace {}", path.display()))
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BenchBackend {
    /// What `sweep --backend auto` would choose for this workload.
    Auto,
    Cpu,
    Gpu,
    /// The CPU and the best adapter on the same lanes, and their ratio.
    Both,
}

#[derive(Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub inputs: InputArgs,
    #[arg(long, value_enum, default_value_t = BenchBackend::Auto)]
    pub backend: BenchBackend,
    /// Candidates in the workload: every k-th of the design space so that this many
    /// are taken, each over every cycle.
    #[arg(long, default_value_t = 64, value_parser = super::flags::count())]
    pub candidates: usize,
    /// Run the whole design space instead.
    #[arg(long)]
    pub full: bool,
    #[arg(long)]
    pub adapter: Option<String>,
    #[arg(long, value_parser = super::flags::threads())]
    pub threads: Option<usize>,
    /// Run even when the workload exceeds the documented size (see `sweep`).
    #[arg(long)]
    pub allow_large: bool,
    /// One workload per topology family (axle-individual, central motor, 4WID,
    /// series and power-split hybrids; `--candidates` of each, from the
    /// config's ranges), each on the chosen backends, as a Markdown table.
    #[arg(long)]
    pub by_family: bool,
}

/// The topology families `bench --by-family` times one by one.
pub const FAMILIES: [(&str, &[Topology]); 5] = [
    ("axle-individual", &[Topology::AxleIndividual]),
    ("central motor", &[Topology::CentralMotor]),
    ("four-wheel-individual", &[Topology::FourWheelIndividual]),
    ("series hybrid", &[Topology::SeriesAmt, Topology::SeriesCvt]),
    (
        "power-split hybrid",
        &[Topology::PowerSplit1pg, Topology::PowerSplit2pg],
    ),
];

/// `bench --by-family`: lane-steps per second of each family on each backend.
fn bench_by_family(
    a: &BenchArgs,
    inputs: &Inputs,
    prepared: &tractor_sweep::sweep::Prepared,
) -> Result<()> {
    let ctx = if a.backend == BenchBackend::Cpu {
        None
    } else {
        let c = tractor_sweep::gpu::GpuContext::new(a.adapter.as_deref(), &inputs.config.gpu)
            .context("the GPU bench needs an adapter (WGPU_BACKEND=gl selects llvmpipe)")?;
        println!("adapter: {}", c.adapter);
        Some(c)
    };
    let cpu = a.backend != BenchBackend::Gpu;
    println!(
        "dt = {} s, {} CPU threads, up to {} candidates per family × {} cycles\n",
        inputs.config.sim.dt_s,
        rayon::current_num_threads(),
        a.candidates,
        prepared.cycles.len()
    );
    println!("| family | candidates | lanes | lane-steps | CPU lane-steps/s | GPU lane-steps/s | GPU/CPU |");
    println!("|---|---|---|---|---|---|---|");
    for (name, topologies) in FAMILIES {
        let mut space = inputs.config.space.clone();
        space.topologies = topologies.to_vec();
        let all = tractor_sweep::space::enumerate_with(&space, &inputs.config.hybrid);
        let cands = spread_candidates(&all, a.candidates);
        let job = inputs.job(&cands, prepared);
        let lanes: Vec<usize> = (0..job.n_lanes()).collect();
        super::estimate::guard("bench", job.estimated_lane_steps(&lanes), a.allow_large)?;
        let c = cpu.then(|| tractor_sweep::gpu::time_cpu(&job, &lanes).0);
        let g = match &ctx {
            Some(ctx) => Some(tractor_sweep::gpu::time_gpu(ctx, &job, &lanes)?.0),
            None => None,
        };
        let steps = c.as_ref().or(g.as_ref()).map_or(0, |t| t.lane_steps);
        let rate = |t: &Option<tractor_sweep::gpu::Throughput>| {
            t.as_ref().map_or("–".to_string(), |t| {
                format!("{:.3e}", t.lane_steps_per_s())
            })
        };
        let ratio = match (&c, &g) {
            (Some(c), Some(g)) => format!("{:.2}", g.lane_steps_per_s() / c.lane_steps_per_s()),
            _ => "–".to_string(),
        };
        println!(
            "| {name} | {} | {} | {steps:.3e} | {} | {} | {ratio} |",
            cands.len(),
            lanes.len(),
            rate(&c),
            rate(&g)
        );
    }
    Ok(())
}

/// Every k-th candidate so that `n` are taken (the bench's documented workload).
pub fn spread_candidates(all: &[Candidate], n: usize) -> Vec<Candidate> {
    if n >= all.len() {
        return all.to_vec();
    }
    (0..n).map(|i| all[i * all.len() / n]).collect()
}

pub fn bench(a: BenchArgs) -> Result<()> {
    set_threads(a.threads)?;
    let inputs = a.inputs.load()?;
    let prepared = inputs.prepare();
    if a.by_family {
        return bench_by_family(&a, &inputs, &prepared);
    }
    let cands = if a.full {
        inputs.candidates.clone()
    } else {
        spread_candidates(&inputs.candidates, a.candidates)
    };
    let job = inputs.job(&cands, &prepared);
    let lanes: Vec<usize> = (0..job.n_lanes()).collect();
    println!(
        "workload: {} candidates (every {}-th of {}) × {} cycles = {} lanes, dt = {} s, {} CPU threads",
        cands.len(),
        inputs.candidates.len() / cands.len().max(1),
        inputs.candidates.len(),
        job.cycles.len(),
        lanes.len(),
        job.sim.dt_s,
        rayon::current_num_threads()
    );
    super::estimate::guard("bench", job.estimated_lane_steps(&lanes), a.allow_large)?;
    let mut rates = Vec::new();
    if a.backend == BenchBackend::Auto {
        let sel = select(
            BackendChoice::Auto,
            a.adapter.as_deref(),
            &inputs.config.gpu,
            &job,
        )?;
        if let Some(n) = &sel.notice {
            println!("{n}");
        }
        let t = match &sel.backend {
            Backend::Cpu => tractor_sweep::gpu::time_cpu(&job, &lanes).0,
            Backend::Gpu(ctx) => tractor_sweep::gpu::time_gpu(ctx, &job, &lanes)?.0,
        };
        println!("{t}");
        return Ok(());
    }
    if a.backend != BenchBackend::Gpu {
        let (t, _) = tractor_sweep::gpu::time_cpu(&job, &lanes);
        println!("{t}");
        rates.push(t.lane_steps_per_s());
    }
    if a.backend != BenchBackend::Cpu {
        let ctx = tractor_sweep::gpu::GpuContext::new(a.adapter.as_deref(), &inputs.config.gpu)
            .context("the GPU bench needs an adapter (WGPU_BACKEND=gl selects llvmpipe)")?;
        println!(
            "adapter: {} (backend {:?}, device type {:?})",
            ctx.adapter.name, ctx.adapter.backend, ctx.adapter.device_type
        );
        let (t, _) = tractor_sweep::gpu::time_gpu(&ctx, &job, &lanes)?;
        println!("{t}");
        rates.push(t.lane_steps_per_s());
    }
    if rates.len() == 2 {
        println!("gpu/cpu speed ratio: {:.2}", rates[1] / rates[0]);
    }
    Ok(())
}
