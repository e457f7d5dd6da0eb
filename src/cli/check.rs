//! `check`: a stratified sample of lanes on the GPU and on the CPU, compared
//! metric by metric (the tolerances are in `tractor_sweep::check`). Exits
//! non-zero when a difference is beyond them.

use super::settings::InputArgs;
use anyhow::{Context, Result};
use clap::Args;
use std::process::ExitCode;
use tractor_sweep::batch::LaneBatch;
use tractor_sweep::check::{
    compare, compare_conditioned, lanes_of, rounded_demand_metrics, sample_candidates, CheckReport,
    Tolerances,
};
use tractor_sweep::gpu::GpuContext;
use tractor_sweep::model::lane::PreparedCycle;
use tractor_sweep::model::tire::TireCurve;
use tractor_sweep::params::TireModelKind;
use tractor_sweep::report::CycleInfo;
use tractor_sweep::space::Topology;
use tractor_sweep::study::Study;
use tractor_sweep::sweep::bench::{time_cpu, time_gpu};

#[derive(Args)]
pub struct CheckArgs {
    #[command(flatten)]
    pub inputs: InputArgs,
    /// GPU adapter: a substring of its name (see the list printed when none matches).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Lanes to compare: every cycle of ⌈N / cycles⌉ sampled candidates.
    #[arg(long, default_value_t = 200, value_parser = super::flags::count())]
    pub lanes: usize,
    /// Compare every lane of the design space.
    #[arg(long)]
    pub all: bool,
    /// Seed of the random part of the sample.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Time steps per GPU dispatch (overrides the config's `[gpu]`).
    #[arg(long, value_parser = super::flags::steps_per_dispatch())]
    pub steps_per_dispatch: Option<u32>,
    /// GPU workgroup size (overrides the config's `[gpu]`).
    #[arg(long, value_parser = super::flags::workgroup_size())]
    pub workgroup_size: Option<u32>,
    /// Run even when the sample exceeds the documented size (see `sweep`).
    #[arg(long)]
    pub allow_large: bool,
}

/// What every sample of one check shares.
struct Bench<'a> {
    ctx: &'a GpuContext,
    infos: Vec<CycleInfo>,
    tol: Tolerances,
}

pub fn check(a: CheckArgs) -> Result<ExitCode> {
    let sources = tractor_sweep::sweep::Sources {
        steps_per_dispatch: a.steps_per_dispatch,
        workgroup_size: a.workgroup_size,
        ..a.inputs.sources()
    };
    let study = Study::load(sources)?;
    let ctx = GpuContext::new(a.adapter.as_deref(), &study.inputs.config.gpu)
        .context("check needs a GPU adapter (software ones count: WGPU_BACKEND=gl for llvmpipe)")?;
    eprintln!(
        "adapter: {} — backend {:?}, device type {:?}",
        ctx.adapter.name, ctx.adapter.backend, ctx.adapter.device_type
    );
    let b = Bench {
        ctx: &ctx,
        infos: study.inputs.cycle_infos(),
        tol: Tolerances::default(),
    };
    let job = study.inputs.job(&study.inputs.candidates, &study.prepared);
    let (passed, lanes) = main_sample(&a, &b, &job)?;
    let extra = (lanes / 4).max(job.cycles.len());
    let passed = extra_samples(&a, &b, &study, &job, extra)? && passed;
    Ok(if passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// The sample of the config's own space, with its estimates and throughputs;
/// (passed, lanes compared).
fn main_sample(a: &CheckArgs, b: &Bench, job: &LaneBatch) -> Result<(bool, usize)> {
    let n_cycles = job.cycles.len();
    let sample = (!a.all).then_some(a.lanes);
    let picked = sample_candidates(job.candidates, n_cycles, sample, a.seed);
    let lanes = lanes_of(&picked, n_cycles);
    let est = job.estimated_lane_steps(&lanes);
    eprintln!(
        "{} candidates × {n_cycles} cycles = {} lanes, about {est:.2e} lane-steps on each backend",
        picked.len(),
        lanes.len()
    );
    // Both backends run the lanes.
    super::estimate::guard("check", job.run_size(&lanes).scaled(2.0), a.allow_large)?;
    let cpu = tractor_sweep::sweep::run::Backend::Cpu.describe();
    let gpu = format!("gpu on {}", b.ctx.adapter);
    for (name, adapter) in [(cpu, None), (gpu, Some(&b.ctx.adapter))] {
        eprintln!(
            "estimate: {}",
            tractor_sweep::sweep::run::estimate_text_for(est, &name, adapter, None)
        );
    }
    let (tg, gpu) = time_gpu(b.ctx, job, &lanes)?;
    eprintln!("{tg}");
    let (tc, cpu) = time_cpu(job, &lanes);
    eprintln!("{tc}");
    eprintln!(
        "GPU/CPU throughput: {:.2}×",
        tg.lane_steps_per_s() / tc.lane_steps_per_s()
    );
    let report = compared(b, job, &lanes, &cpu, &gpu, true);
    println!("{report}");
    Ok((report.passed(), lanes.len()))
}

/// The comparison, with the lanes beyond the tolerances rerun on the CPU
/// with f32-rounded demand and compared again.
fn compared(
    b: &Bench,
    job: &LaneBatch,
    lanes: &[usize],
    cpu: &[tractor_sweep::model::metrics::LaneMetrics],
    gpu: &[tractor_sweep::model::metrics::LaneMetrics],
    say: bool,
) -> CheckReport {
    let report = compare(job, lanes, cpu, gpu, &b.infos, &b.tol);
    if report.failing_lanes.is_empty() {
        return report;
    }
    let failing: Vec<usize> = report.failing_lanes.iter().copied().collect();
    if say {
        eprintln!(
            "{} lanes beyond the tolerances: rerunning them on the CPU with f32-rounded demand",
            failing.len()
        );
    }
    let rounded = rounded_demand_metrics(job, &failing);
    compare_conditioned(job, lanes, cpu, gpu, &b.infos, &b.tol, &rounded)
}

/// Each tire model the config does not use, on every cycle; the
/// four-wheel-individual and the hybrid designs when the config's space has
/// none. True when every sample passed.
fn extra_samples(
    a: &CheckArgs,
    b: &Bench,
    study: &Study,
    job: &LaneBatch,
    extra: usize,
) -> Result<bool> {
    let mut passed = true;
    let sim = &job.sim;
    for kind in [TireModelKind::MagicFormula, TireModelKind::Lugre] {
        let curve = TireCurve::resolve(kind, &sim.tire, sim.slip_limit);
        if job.cycles.iter().all(|c| c.tire.id() == curve.id()) {
            continue;
        }
        let cycles: Vec<PreparedCycle> = job
            .cycles
            .iter()
            .map(|c| PreparedCycle {
                tire: curve,
                ..c.clone()
            })
            .collect();
        let tjob = LaneBatch {
            cycles: &cycles,
            vehicle: job.vehicle.clone(),
            sim: job.sim.clone(),
            ..*job
        };
        let title = format!("tire model {} on every cycle", kind.as_str());
        passed &= extra_sample(b, &tjob, &title, extra, a.seed + 1)?;
    }
    let config = &study.inputs.config;
    let missing = |t: &dyn Fn(Topology) -> bool| !job.candidates.iter().any(|c| t(c.topology));
    if missing(&|t| t == Topology::FourWheelIndividual) {
        let mut space = config.space.clone();
        space.topologies = vec![Topology::FourWheelIndividual];
        let cands = tractor_sweep::space::enumerate(&space);
        let fjob = LaneBatch {
            candidates: &cands,
            vehicle: job.vehicle.clone(),
            sim: job.sim.clone(),
            ..*job
        };
        let title = "four_wheel_individual designs (not in the config's space)";
        passed &= extra_sample(b, &fjob, title, extra, a.seed + 2)?;
    }
    if missing(&|t| t.is_hybrid()) {
        let mut space = config.space.clone();
        space.topologies = Topology::HYBRIDS.to_vec();
        let cands = tractor_sweep::space::enumerate_with(&space, &config.hybrid);
        let hjob = LaneBatch {
            candidates: &cands,
            vehicle: job.vehicle.clone(),
            sim: job.sim.clone(),
            ..*job
        };
        let title = "hybrid designs (not in the config's space)";
        // at least one design of each hybrid topology (one stratum each)
        let n = extra.max(Topology::HYBRIDS.len() * job.cycles.len());
        passed &= extra_sample(b, &hjob, title, n, a.seed + 3)?;
    }
    Ok(passed)
}

/// A further sample of `n` lanes of `job`, compared and printed under `title`.
fn extra_sample(b: &Bench, job: &LaneBatch, title: &str, n: usize, seed: u64) -> Result<bool> {
    let n_cycles = job.cycles.len();
    let picked = sample_candidates(job.candidates, n_cycles, Some(n), seed);
    let lanes = lanes_of(&picked, n_cycles);
    println!("\n{title}: {} lanes", lanes.len());
    let (_, gpu) = time_gpu(b.ctx, job, &lanes)?;
    let (_, cpu) = time_cpu(job, &lanes);
    let r = compared(b, job, &lanes, &cpu, &gpu, false);
    println!("{r}");
    Ok(r.passed())
}
