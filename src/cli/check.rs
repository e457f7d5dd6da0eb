//! `check`: a stratified sample of lanes on the GPU and on the CPU, compared
//! metric by metric (the tolerances are in `tractor_sweep::check`). Exits
//! non-zero when a difference is beyond them.

use super::sweep::InputArgs;
use anyhow::{Context, Result};
use clap::Args;
use std::process::ExitCode;
use tractor_sweep::check::{
    compare, compare_conditioned, lanes_of, rounded_demand_metrics, sample_candidates, Tolerances,
};
use tractor_sweep::gpu::{time_cpu, time_gpu, GpuContext, GpuParams};
use tractor_sweep::model::lane::PreparedCycle;
use tractor_sweep::model::tire::TireCurve;
use tractor_sweep::params::TireModelKind;
use tractor_sweep::space::Topology;
use tractor_sweep::sweep::SweepJob;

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
    /// Time steps per GPU dispatch.
    #[arg(long, value_parser = super::flags::steps_per_dispatch())]
    pub steps_per_dispatch: Option<u32>,
    /// GPU workgroup size.
    #[arg(long, value_parser = super::flags::workgroup_size())]
    pub workgroup_size: Option<u32>,
    /// Run even when the sample exceeds the documented size (see `sweep`).
    #[arg(long)]
    pub allow_large: bool,
}

pub fn check(a: CheckArgs) -> Result<ExitCode> {
    let mut params = GpuParams::default();
    if let Some(s) = a.steps_per_dispatch {
        params.steps_per_dispatch = s;
    }
    if let Some(w) = a.workgroup_size {
        params.workgroup_size = w;
    }
    let ctx = GpuContext::new(a.adapter.as_deref(), &params)
        .context("check needs a GPU adapter (software ones count: WGPU_BACKEND=gl for llvmpipe)")?;
    eprintln!(
        "adapter: {} — backend {:?}, device type {:?}",
        ctx.adapter.name, ctx.adapter.backend, ctx.adapter.device_type
    );
    let inputs = a.inputs.load()?;
    let prepared = inputs.prepare();
    let job = inputs.job(&inputs.candidates, &prepared);
    let n_cycles = job.cycles.len();
    let picked = sample_candidates(
        job.candidates,
        n_cycles,
        (!a.all).then_some(a.lanes),
        a.seed,
    );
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
    let gpu = format!("gpu on {}", ctx.adapter);
    for (name, adapter) in [(cpu, None), (gpu, Some(&ctx.adapter))] {
        eprintln!(
            "estimate: {}",
            tractor_sweep::sweep::run::estimate_text_for(est, &name, adapter, None)
        );
    }
    let (tg, gpu) = time_gpu(&ctx, &job, &lanes)?;
    eprintln!("{tg}");
    let (tc, cpu) = time_cpu(&job, &lanes);
    eprintln!("{tc}");
    eprintln!(
        "GPU/CPU throughput: {:.2}×",
        tg.lane_steps_per_s() / tc.lane_steps_per_s()
    );
    let infos = inputs.cycle_infos();
    let tol = Tolerances::default();
    let mut report = compare(&job, &lanes, &cpu, &gpu, &infos, &tol);
    if !report.failing_lanes.is_empty() {
        let failing: Vec<usize> = report.failing_lanes.iter().copied().collect();
        eprintln!(
            "{} lanes beyond the tolerances: rerunning them on the CPU with f32-rounded demand",
            failing.len()
        );
        let rounded = rounded_demand_metrics(&job, &failing);
        report = compare_conditioned(&job, &lanes, &cpu, &gpu, &infos, &tol, &rounded);
    }
    println!("{report}");
    let mut passed = report.passed();
    let extra = (lanes.len() / 4).max(n_cycles);
    // Each tire model the config does not use, on every cycle.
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
        let tjob = SweepJob {
            cycles: &cycles,
            vehicle: job.vehicle.clone(),
            sim: job.sim.clone(),
            ..job
        };
        let title = format!("tire model {} on every cycle", kind.as_str());
        passed &= extra_sample(&ctx, &tjob, &title, extra, a.seed + 1, &infos, &tol)?;
    }
    // Four-wheel-individual designs when the config's space has none.
    if !job
        .candidates
        .iter()
        .any(|c| c.topology == Topology::FourWheelIndividual)
    {
        let mut space = inputs.config.space.clone();
        space.topologies = vec![Topology::FourWheelIndividual];
        let cands = tractor_sweep::space::enumerate(&space);
        let fjob = SweepJob {
            candidates: &cands,
            vehicle: job.vehicle.clone(),
            sim: job.sim.clone(),
            ..job
        };
        let title = "four_wheel_individual designs (not in the config's space)";
        passed &= extra_sample(&ctx, &fjob, title, extra, a.seed + 2, &infos, &tol)?;
    }
    // The hybrid designs when the config's space has none.
    if !job.candidates.iter().any(|c| c.topology.is_hybrid()) {
        let mut space = inputs.config.space.clone();
        space.topologies = Topology::HYBRIDS.to_vec();
        let cands = tractor_sweep::space::enumerate_with(&space, &inputs.config.hybrid);
        let hjob = SweepJob {
            candidates: &cands,
            vehicle: job.vehicle.clone(),
            sim: job.sim.clone(),
            ..job
        };
        let title = "hybrid designs (not in the config's space)";
        // at least one design of each hybrid topology (one stratum each)
        let n = extra.max(Topology::HYBRIDS.len() * n_cycles);
        passed &= extra_sample(&ctx, &hjob, title, n, a.seed + 3, &infos, &tol)?;
    }
    Ok(if passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// A further sample of `n` lanes of `job`, compared and printed under `title`.
fn extra_sample(
    ctx: &GpuContext,
    job: &SweepJob,
    title: &str,
    n: usize,
    seed: u64,
    infos: &[tractor_sweep::report::CycleInfo],
    tol: &Tolerances,
) -> Result<bool> {
    let n_cycles = job.cycles.len();
    let picked = sample_candidates(job.candidates, n_cycles, Some(n), seed);
    let lanes = lanes_of(&picked, n_cycles);
    println!("\n{title}: {} lanes", lanes.len());
    let (_, gpu) = time_gpu(ctx, job, &lanes)?;
    let (_, cpu) = time_cpu(job, &lanes);
    let mut r = compare(job, &lanes, &cpu, &gpu, infos, tol);
    if !r.failing_lanes.is_empty() {
        let failing: Vec<usize> = r.failing_lanes.iter().copied().collect();
        let rounded = rounded_demand_metrics(job, &failing);
        r = compare_conditioned(job, &lanes, &cpu, &gpu, infos, tol, &rounded);
    }
    println!("{r}");
    Ok(r.passed())
}
