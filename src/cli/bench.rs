//! `bench`: lane-steps per second of each backend on a fixed workload (every
//! k-th candidate of the space over every cycle), or per topology family.

use super::settings::{set_threads, InputArgs};
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use tractor_sweep::gpu::BackendChoice;
use tractor_sweep::space::Topology;
use tractor_sweep::study::Study;
use tractor_sweep::sweep::run::{select, Backend};
use tractor_sweep::sweep::spread_candidates;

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
fn bench_by_family(a: &BenchArgs, study: &Study) -> Result<()> {
    let (inputs, prepared) = (&study.inputs, &study.prepared);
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
        super::estimate::guard("bench", job.run_size(&lanes), a.allow_large)?;
        let c = cpu.then(|| tractor_sweep::sweep::bench::time_cpu(&job, &lanes).0);
        let g = match &ctx {
            Some(ctx) => Some(tractor_sweep::sweep::bench::time_gpu(ctx, &job, &lanes)?.0),
            None => None,
        };
        let steps = c.as_ref().or(g.as_ref()).map_or(0, |t| t.lane_steps);
        let rate = |t: &Option<tractor_sweep::sweep::bench::Throughput>| {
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

pub fn bench(a: BenchArgs) -> Result<()> {
    set_threads(a.threads)?;
    let study = Study::load(a.inputs.sources())?;
    if a.by_family {
        return bench_by_family(&a, &study);
    }
    let (inputs, prepared) = (&study.inputs, &study.prepared);
    let cands = if a.full {
        inputs.candidates.clone()
    } else {
        spread_candidates(&inputs.candidates, a.candidates)
    };
    let job = inputs.job(&cands, prepared);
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
    super::estimate::guard("bench", job.run_size(&lanes), a.allow_large)?;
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
            Backend::Cpu => tractor_sweep::sweep::bench::time_cpu(&job, &lanes).0,
            Backend::Gpu(ctx, _) => tractor_sweep::sweep::bench::time_gpu(ctx, &job, &lanes)?.0,
        };
        println!("{t}");
        return Ok(());
    }
    if a.backend != BenchBackend::Gpu {
        let (t, _) = tractor_sweep::sweep::bench::time_cpu(&job, &lanes);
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
        let (t, _) = tractor_sweep::sweep::bench::time_gpu(&ctx, &job, &lanes)?;
        println!("{t}");
        rates.push(t.lane_steps_per_s());
    }
    if rates.len() == 2 {
        println!("gpu/cpu speed ratio: {:.2}", rates[1] / rates[0]);
    }
    Ok(())
}
