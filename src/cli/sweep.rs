//! `sweep`: flags into settings (`settings.rs`), then the library's
//! `study::Study` plans and runs it (chunks, checkpoints, resume, backend,
//! fallback, the output set); this file prints what it reports.

use anyhow::Result;
use clap::Args;
use std::path::{Path, PathBuf};
use tractor_sweep::gpu::BackendChoice;
use tractor_sweep::study::{Outcome, Study};

pub use super::settings::InputArgs;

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
    /// Write into an `--out` folder that holds files but no earlier output
    /// set of this program (its README.md, config.toml, … are replaced).
    #[arg(long)]
    pub force: bool,
}

pub fn sweep(a: SweepArgs) -> Result<()> {
    super::settings::set_threads(a.threads)?;
    let settings = super::settings::sweep(&a)?;
    let study = Study::load(a.inputs.sources())?;
    let progress = super::progress::Bar::default();
    let plan = study.plan(settings, &progress)?;
    let (shard, candidates, out) = (plan.shard, plan.candidates.len(), plan.settings.out.clone());
    let out = out.map(|o| o.dir).unwrap_or_default();
    let engine_line = plan.engine_line.clone();
    let outcome = plan.run(&progress)?;
    match &outcome.table {
        Some(table) => print_summary(table, &study, &outcome, &out),
        None => println!(
            "shard {shard}: {candidates} candidates × {} cycles; wrote {}/lanes.csv, \
             manifest.toml, config.toml (combine the shards with `tractor-sweep merge`)",
            outcome.prepared.cycles.len(),
            out.display()
        ),
    }
    if let Some(l) = &engine_line {
        println!("{l}");
    }
    eprintln!("{}", outcome.timings);
    match outcome.fallback {
        Some(f) => Err(anyhow::anyhow!(
            "the GPU failed ({}); {} lanes were finished on the CPU, results are complete",
            f.error,
            f.finished_on_cpu
        )),
        None => Ok(()),
    }
}

/// The run's summary after a whole sweep: the ranking, the backend, the PTO
/// drive, the limits the sidecars relaxed and the files written.
fn print_summary(
    table: &tractor_sweep::report::Table,
    study: &Study,
    outcome: &Outcome,
    out: &Path,
) {
    let sim = &study.inputs.config.sim;
    println!("{}", tractor_sweep::report::summary(table, sim.battery_kwh));
    if let Some(l) = tractor_sweep::report::near_threshold_line(table, sim.dt_s) {
        println!("{l}");
    }
    println!("backend: {}; dt = {} s", outcome.backend, sim.dt_s);
    let p = &outcome.prepared;
    println!(
        "PTO drive (every lane): {} {:.1} kW, sized for the largest PTO demand over the cycles; mean efficiency {:.1} %",
        p.pto_machine,
        p.pto_rated_kw,
        100.0 * p.pto_mean_efficiency
    );
    for l in &study.inputs.relaxed_limits {
        println!("limit relaxed in a cycle's sidecar: {l}");
    }
    println!(
        "wrote {}/sweep.csv, pareto.csv, best.csv, pareto.svg, efficiency.svg, report.html, README.md, manifest.toml, config.toml",
        out.display()
    );
}
