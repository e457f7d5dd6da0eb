//! `converge`: a stratified sample of lanes at a sequence of time steps against
//! a fine reference on the CPU, on the CPU and the GPU, as one table (the rule
//! is in `tractor_sweep::converge`).

use super::settings::InputArgs;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::time::Instant;
use tractor_sweep::check::{lanes_of, sample_candidates};
use tractor_sweep::converge::{
    chosen_step, compare_step, near_threshold_candidates, Criteria, StepResult, Table,
};
use tractor_sweep::gpu::GpuContext;
use tractor_sweep::model::metrics::LaneMetrics;
use tractor_sweep::report::Feasibility;
use tractor_sweep::space::Candidate;
use tractor_sweep::study::{Progress, Study};

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ConvergeBackend {
    Cpu,
    Gpu,
    /// The CPU, and the GPU when an adapter can run the kernel.
    Both,
}

#[derive(Args)]
pub struct ConvergeArgs {
    #[command(flatten)]
    pub inputs: InputArgs,
    /// Lanes in the sample: every cycle of ⌈N / cycles⌉ candidates (the `check` strata).
    #[arg(long, default_value_t = 500, value_parser = super::flags::count())]
    pub lanes: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Steps to measure, in ms.
    #[arg(long, value_delimiter = ',', default_values_t = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0],
          value_parser = super::flags::step_ms)]
    pub steps_ms: Vec<f64>,
    /// Step of the reference run (CPU), in ms.
    #[arg(long, default_value_t = 0.5, value_parser = super::flags::step_ms)]
    pub reference_ms: f64,
    #[arg(long, value_enum, default_value_t = ConvergeBackend::Both)]
    pub backend: ConvergeBackend,
    #[arg(long)]
    pub adapter: Option<String>,
    /// Candidates screened at the coarsest step for times near a feasibility
    /// threshold (all of them when the space has no more; else a seeded subset);
    /// 0 turns the screening off.
    #[arg(long, default_value_t = 20_000)]
    pub screen: usize,
    /// Also write the table (Markdown) to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run even when the estimated work exceeds the documented size (see `sweep`).
    #[arg(long)]
    pub allow_large: bool,
}

pub fn converge(a: ConvergeArgs) -> Result<()> {
    if a.inputs.dt.is_some() {
        bail!("--dt: converge sets the step itself (use --steps-ms and --reference-ms)");
    }
    for &ms in a.steps_ms.iter().chain([&a.reference_ms]) {
        if !(ms.is_finite() && ms > 0.0) {
            bail!("--steps-ms / --reference-ms: value '{ms}': must be a positive number of ms");
        }
    }
    let mut study = Study::load(a.inputs.sources())?;
    let n_cycles = study.inputs.demands.len();
    let mut picked = sample_candidates(&study.inputs.candidates, n_cycles, Some(a.lanes), a.seed);
    let feas = Feasibility::from_sim(&study.inputs.config.sim);
    let coarsest = a.steps_ms.iter().copied().fold(a.reference_ms, f64::max);
    let screen_note = screen(&a, &mut study, &mut picked, coarsest, &feas)?;
    let cands: Vec<Candidate> = picked.iter().map(|&i| study.inputs.candidates[i]).collect();
    let lanes = lanes_of(&(0..cands.len()).collect::<Vec<_>>(), n_cycles);
    eprintln!(
        "{} candidates × {n_cycles} cycles = {} lanes; reference {} ms on the CPU",
        cands.len(),
        lanes.len(),
        a.reference_ms
    );
    let ctx = gpu_context(&a, &study)?;
    if let Some(c) = &ctx {
        eprintln!("adapter: {}", c.adapter);
    }
    guard_and_estimate(&a, &study, &cands, &lanes, ctx.is_some())?;
    let run = Run {
        cands: &cands,
        lanes: &lanes,
        ctx: ctx.as_ref(),
    };
    let (reference, ref_s, _) = run.at(&mut study, a.reference_ms, false, None)?;
    eprintln!("reference: {ref_s:.1} s");
    let results = measure(&a, &mut study, &run, &reference, &feas)?;
    let criteria = Criteria::default();
    let table = Table(&results, criteria).to_string();
    println!("{table}");
    let verdict = match chosen_step(&results, &criteria) {
        Some(dt) => format!(
            "largest step passing on every backend (and every smaller one passing): {} ms \
             (energy median ≤ {:e}, max ≤ {:e}, no feasibility flip outside {} s of a threshold)",
            dt * 1e3,
            criteria.energy_median_rel,
            criteria.energy_max_rel,
            criteria.threshold_margin_s
        ),
        None => "no step passes".to_string(),
    };
    println!("{verdict}");
    if let Some(p) = &a.out {
        let text = format!(
            "{} lanes ({} candidates × {n_cycles} cycles), reference {} ms on the CPU ({ref_s:.1} s); {screen_note}\n\n{table}\n{verdict}\n",
            lanes.len(),
            cands.len(),
            a.reference_ms
        );
        tractor_sweep::io::write_atomic(p, |w| w.write_all(text.as_bytes()))
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

/// The GPU context `--backend` asks for: none for `cpu`; for `both` none
/// when no adapter can run the kernel for a cause `auto` falls back on (a
/// notice), but a `WGPU_BACKEND` typo or a kernel that fails validation is
/// an error, not a quiet CPU-only table.
fn gpu_context(a: &ConvergeArgs, study: &Study) -> Result<Option<GpuContext>> {
    let gpu = &study.inputs.config.gpu;
    Ok(match a.backend {
        ConvergeBackend::Cpu => None,
        ConvergeBackend::Gpu => Some(
            GpuContext::new(a.adapter.as_deref(), gpu).context("--backend gpu needs an adapter")?,
        ),
        ConvergeBackend::Both => match GpuContext::new(a.adapter.as_deref(), gpu) {
            Ok(c) => Some(c),
            // as `sweep --backend auto`: a bug or bad input is not a notice
            Err(tractor_sweep::Error::Gpu(e)) if tractor_sweep::gpu::falls_back(&e) => {
                eprintln!("notice: no usable GPU adapter ({e}); the CPU only");
                None
            }
            Err(e) => return Err(e.into()),
        },
    })
}

/// The backends the steps run on (`true`: the GPU).
fn backends(a: &ConvergeArgs, gpu: bool) -> Vec<bool> {
    match (gpu, a.backend) {
        (_, ConvergeBackend::Cpu) => vec![false],
        (true, ConvergeBackend::Gpu) => vec![true],
        (true, _) => vec![false, true],
        (false, _) => vec![false],
    }
}

/// Holds the whole measurement (the reference, then every step on each
/// backend) to the documented size, and prints its estimate.
fn guard_and_estimate(
    a: &ConvergeArgs,
    study: &Study,
    cands: &[Candidate],
    lanes: &[usize],
    gpu: bool,
) -> Result<()> {
    let job = study.inputs.job(cands, &study.prepared);
    let size = job.run_size(lanes);
    let at = |ms: f64| job.sim.dt_s / (ms / 1e3); // the run at `ms` over this one
    let n_backends = backends(a, gpu).len() as f64;
    let k = at(a.reference_ms) + n_backends * a.steps_ms.iter().map(|&ms| at(ms)).sum::<f64>();
    let est = size.scaled(k);
    super::estimate::guard("converge", est, a.allow_large)?;
    eprintln!(
        "estimate: {:.2e} lane-steps in all, the reference {}",
        est.lane_steps,
        tractor_sweep::sweep::run::estimate_text(
            size.scaled(at(a.reference_ms)).work,
            &tractor_sweep::sweep::run::Backend::Cpu,
            None
        )
    );
    Ok(())
}

/// Every step on each backend against the reference, a line each.
fn measure(
    a: &ConvergeArgs,
    study: &mut Study,
    run: &Run,
    reference: &[LaneMetrics],
    feas: &Feasibility,
) -> Result<Vec<StepResult>> {
    let cycles = study.inputs.cycle_infos();
    let battery = study.inputs.config.sim.battery_kwh;
    let n_cycles = cycles.len();
    let mut steps = a.steps_ms.clone();
    steps.sort_by(f64::total_cmp);
    let mut results: Vec<StepResult> = Vec::new();
    for gpu in backends(a, run.ctx.is_some()) {
        for &ms in &steps {
            let (m, wall, name) = run.at(study, ms, gpu, None)?;
            let r = compare_step(
                ms / 1e3,
                &name,
                &m,
                reference,
                &cycles,
                feas,
                battery,
                &Criteria::default(),
                wall,
            );
            let (c, y) = (r.worst_lane / n_cycles, r.worst_lane % n_cycles);
            eprintln!(
                "{} ms on {name}: energy median {:.2e}, max {:.2e} ({} on {}), flips {} ({} outside), {wall:.1} s",
                ms,
                r.energy_median_rel,
                r.energy_max_rel,
                run.cands[c].describe(),
                cycles[y].name,
                r.feasibility_flips,
                r.flips_outside_margin
            );
            results.push(r);
        }
    }
    Ok(results)
}

/// Times within this of a threshold at the coarsest step mark a candidate for the sample.
const SCREEN_BAND_S: f64 = 1.0;

/// Adds to `picked` the candidates whose full-throttle or stall time at the
/// coarsest step is nearest a threshold (up to a fifth of the sample more):
/// a stratified sample rarely holds them, and they are where a step flips
/// feasibility. Returns a line saying what was screened and added.
fn screen(
    a: &ConvergeArgs,
    study: &mut Study,
    picked: &mut Vec<usize>,
    coarsest_ms: f64,
    feas: &Feasibility,
) -> Result<String> {
    let n_cycles = study.inputs.demands.len();
    let n = study.inputs.candidates.len();
    if a.screen == 0 || n == picked.len() {
        return Ok("no screening".to_string());
    }
    let screened: Vec<usize> = if n <= a.screen {
        (0..n).collect()
    } else {
        let mut rng = tractor_sweep::rng::SplitMix64::new(a.seed ^ 0x5c4ee7);
        let mut set = std::collections::BTreeSet::new();
        while set.len() < a.screen {
            set.insert(rng.below(n as u64) as usize);
        }
        set.into_iter().collect()
    };
    let cands: Vec<Candidate> = screened
        .iter()
        .map(|&i| study.inputs.candidates[i])
        .collect();
    let lanes = lanes_of(&(0..cands.len()).collect::<Vec<_>>(), n_cycles);
    let saved = study.inputs.config.sim.dt_s;
    let run = Run {
        cands: &cands,
        lanes: &lanes,
        ctx: None,
    };
    let (metrics, wall_s, _) = run.at(study, coarsest_ms, false, Some(a.allow_large))?;
    study.set_dt(saved)?;
    let max = picked.len().div_ceil(5).max(1);
    let added = near_threshold_candidates(
        &metrics,
        &screened,
        n_cycles,
        feas,
        SCREEN_BAND_S,
        max,
        picked,
    );
    let note = format!(
        "{} of {n} candidates screened at {coarsest_ms} ms ({:.1} s): {} added, their full-throttle or stall time within {SCREEN_BAND_S} s of a threshold",
        screened.len(),
        wall_s,
        added.len()
    );
    eprintln!("{note}");
    picked.extend(added);
    picked.sort_unstable();
    Ok(note)
}

/// The lanes a measurement runs, and the GPU context if any.
struct Run<'a> {
    cands: &'a [Candidate],
    lanes: &'a [usize],
    ctx: Option<&'a GpuContext>,
}

impl Run<'_> {
    /// The lanes at a step of `dt_ms` on the GPU (`gpu` and a context) or
    /// the CPU, with a progress bar: (metrics, wall s, backend name). With
    /// `guard` the run is first held to the documented size (`--allow-large`
    /// when true).
    fn at(
        &self,
        study: &mut Study,
        dt_ms: f64,
        gpu: bool,
        guard: Option<bool>,
    ) -> Result<(Vec<LaneMetrics>, f64, String)> {
        study
            .set_dt(dt_ms / 1e3)
            .with_context(|| format!("step {dt_ms} ms"))?;
        let job = study.inputs.job(self.cands, &study.prepared);
        if let Some(allow_large) = guard {
            super::estimate::guard("converge", job.run_size(self.lanes), allow_large)?;
        }
        let t0 = Instant::now();
        let bar = super::progress::Bar::default();
        let all = job.estimated_lane_steps(self.lanes);
        bar.start(self.lanes.len(), 0, all / self.lanes.len().max(1) as f64);
        let progress = |n: usize| bar.advance(n);
        let (m, name) = match self.ctx.filter(|_| gpu) {
            Some(c) => (
                c.run_lanes(&job, self.lanes, &progress)
                    .map_err(|f| anyhow::anyhow!("{}", f.error))?,
                c.adapter.name.clone(),
            ),
            None => (job.run_cpu(self.lanes, &progress), "cpu".to_string()),
        };
        bar.finish();
        Ok((m, t0.elapsed().as_secs_f64(), name))
    }
}
