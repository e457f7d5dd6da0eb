//! Which backend runs the lanes, and running them there: `auto` (the default)
//! takes a hardware GPU when one can build the kernel; with only a software
//! adapter it measures both on the job's own lanes and takes the faster; with
//! none, the CPU. Under `auto` a GPU that fails part way keeps the lanes it
//! finished and the rest run on the CPU, where the cause allows it
//! (`gpu::falls_back`); `gpu` never falls back.

use crate::batch::LaneBatch;
use crate::gpu::{falls_back, AdapterSummary, BackendChoice, GpuContext, GpuError, GpuParams};
use crate::model::lane::PreparedCycle;
use crate::model::metrics::LaneMetrics;
use std::time::Instant;

/// Jobs estimated below this many lane-steps run on the CPU under `auto` when
/// the only adapter is a software one: about a second of work, less than what
/// building the kernel on a software adapter costs.
pub const AUTO_SOFTWARE_MIN_LANE_STEPS: f64 = 2e7;
/// The calibration of `auto`: at most this many of the job's lanes, each for
/// exactly this many steps, on both the CPU and the software adapter.
pub const CALIBRATION_LANES: usize = 512;
pub const CALIBRATION_STEPS: u32 = 1000;

/// Runs estimated above this many lane-steps are refused unless the user
/// asks for them (`--allow-large`): 11 × the full default sweep at the method
/// paper's 1 ms step (8.7e9), about 3 h on the 2-core machine of
/// BENCHMARKS.md. The default sweep (dt 20 ms) is about 4.5e8.
pub const LARGE_RUN_LANE_STEPS: f64 = 1e11;

/// Runs whose lanes, each run to its time limit, would take more than this
/// many lane-steps are refused unless `--allow-large`, however small their
/// estimate: days of work at the nominal rate (a speed factor of 1e-9 gave
/// lanes a time limit of years).
pub const LARGE_BOUND_LANE_STEPS: f64 = 1e12;

/// The cost of one lane-step relative to the battery-electric Brixius
/// lane-step of the nominal rate, on the CPU. Series and power-split hybrids:
/// BENCHMARKS.md "Per topology family" (the engine's operating-point search,
/// 4–9 × and 6–13 ×); the Magic Formula and LuGre, whose slip is found by
/// iterating their inverse: BENCHMARKS.md "Per tire model" (1.5 × and 7 ×).
pub const SERIES_HYBRID_STEP_COST: f64 = 8.0;
pub const POWER_SPLIT_STEP_COST: f64 = 6.0;
pub const MAGIC_FORMULA_STEP_COST: f64 = 1.5;
pub const LUGRE_STEP_COST: f64 = 7.0;

/// The step cost of a topology (1 for a battery-electric one).
pub fn topology_step_cost(t: crate::space::Topology) -> f64 {
    use crate::model::hybrid::lane::HybridKind;
    match t.hybrid_kind() {
        None => 1.0,
        Some(HybridKind::SeriesAmt | HybridKind::SeriesCvt) => SERIES_HYBRID_STEP_COST,
        Some(HybridKind::PowerSplit1 | HybridKind::PowerSplit2) => POWER_SPLIT_STEP_COST,
    }
}

/// The step cost of a cycle's tire model (1 for Brixius).
pub fn tire_step_cost(t: &crate::model::tire::TireCurve) -> f64 {
    use crate::model::tire::TireCurve;
    match t {
        TireCurve::Brixius => 1.0,
        TireCurve::MagicFormula { .. } => MAGIC_FORMULA_STEP_COST,
        TireCurve::LuGre(_) => LUGRE_STEP_COST,
    }
}

/// The size of a run ([`LaneBatch::run_size`]): lane-steps following the
/// target speeds, the same weighted by each step's cost (what the time
/// estimate and the size guard count), and the weighted lane-steps if every
/// lane ran to its time limit.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunSize {
    pub lane_steps: f64,
    pub work: f64,
    pub bound: f64,
}

impl RunSize {
    /// `k` times the run (both backends, another step).
    pub fn scaled(self, k: f64) -> RunSize {
        RunSize {
            lane_steps: self.lane_steps * k,
            work: self.work * k,
            bound: self.bound * k,
        }
    }
}

/// Refuses a run whose lanes, run to their time limits, would exceed
/// [`LARGE_BOUND_LANE_STEPS`] unless `allow_large`.
pub fn refuse_unbounded_run(what: &str, bound: f64, allow_large: bool) -> crate::Result<()> {
    if !bound.is_finite() || (bound > LARGE_BOUND_LANE_STEPS && !allow_large) {
        return Err(crate::Error::Size {
            what: format!("{what}: lane-steps up to the time limits"),
            value: format!("{bound:.2e}"),
            reason: format!(
                "a lane that does not keep up runs until its time limit (sim.time_limit_factor \
                 × the recorded duration, over the speed factor), and these lanes together \
                 could take {bound:.2e} lane-steps ({}), above the limit of \
                 {LARGE_BOUND_LANE_STEPS:.0e}; give --allow-large to run it anyway, or use \
                 larger speed factors, a smaller sim.time_limit_factor or a larger sim.dt_s",
                estimate_text(bound, &Backend::Cpu, None)
            ),
        });
    }
    Ok(())
}

/// Nominal CPU throughput per thread for the time estimate printed before a
/// run: BENCHMARKS.md measures 4.6e6 lane-steps/s on 2 threads (full sweep).
pub const CPU_LANE_STEPS_PER_S_PER_THREAD: f64 = 2.3e6;

/// Nominal software-adapter throughput per CPU core (BENCHMARKS.md: lavapipe,
/// 2.3–2.8e6 lane-steps/s on 2 cores), where `auto` did not calibrate.
pub const SOFTWARE_GPU_LANE_STEPS_PER_S_PER_CORE: f64 = 1.2e6;

/// Refuses a run estimated above [`LARGE_RUN_LANE_STEPS`] unless
/// `allow_large`, naming the estimate, the limit, the time it would take on
/// the CPU and how to go on; `what` names the run ("sweep", "check", …).
pub fn refuse_large_run(what: &str, lane_steps: f64, allow_large: bool) -> crate::Result<()> {
    if !lane_steps.is_finite() || (lane_steps > LARGE_RUN_LANE_STEPS && !allow_large) {
        let cpu = Backend::Cpu;
        return Err(crate::Error::Size {
            what: format!("{what}: estimated lane-steps"),
            value: format!("{lane_steps:.2e}"),
            reason: format!(
                "above the limit of {LARGE_RUN_LANE_STEPS:.0e} lane-steps ({}); give \
                 --allow-large to run it anyway, or use a coarser [space], fewer cycles \
                 or a larger sim.dt_s",
                estimate_text(lane_steps, &cpu, None)
            ),
        });
    }
    Ok(())
}

/// Lane-steps per second expected of the CPU (`adapter` None) or of an
/// adapter: `measured` where `auto` calibrated, else the nominal figures
/// above; `None` for a hardware adapter (none has been measured yet).
pub fn expected_rate(adapter: Option<&AdapterSummary>, measured: Option<f64>) -> Option<f64> {
    if let Some(r) = measured.filter(|r| r.is_finite() && *r > 0.0) {
        return Some(r);
    }
    match adapter {
        None => Some(CPU_LANE_STEPS_PER_S_PER_THREAD * rayon::current_num_threads() as f64),
        Some(a) if a.is_software() => {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            Some(SOFTWARE_GPU_LANE_STEPS_PER_S_PER_CORE * cores as f64)
        }
        Some(_) => None,
    }
}

/// "about 2 min on cpu (f64 reference, 2 threads) at 4.6e6 lane-steps/s
/// (nominal, BENCHMARKS.md)", or why there is no estimate.
pub fn estimate_text(lane_steps: f64, backend: &Backend, measured: Option<f64>) -> String {
    let adapter = match backend {
        Backend::Cpu => None,
        Backend::Gpu(ctx, _) => Some(&ctx.adapter),
    };
    estimate_text_for(lane_steps, &backend.describe(), adapter, measured)
}

/// [`estimate_text`] for a backend named `name` (`adapter` None: the CPU).
pub fn estimate_text_for(
    lane_steps: f64,
    name: &str,
    adapter: Option<&AdapterSummary>,
    measured: Option<f64>,
) -> String {
    let how = if measured.is_some() {
        "measured by the calibration"
    } else {
        "nominal, BENCHMARKS.md"
    };
    match expected_rate(adapter, measured) {
        Some(rate) => format!(
            "about {} on {name} at {rate:.1e} lane-steps/s ({how})",
            fmt_duration(lane_steps / rate),
        ),
        None => format!(
            "no time estimate for {name}: no hardware adapter has been measured yet \
             (the progress bar shows the ETA once lanes finish)"
        ),
    }
}

/// Seconds as "42 s", "3.5 min", "2.1 h" or "3.2 days".
pub fn fmt_duration(s: f64) -> String {
    if !s.is_finite() {
        "forever".to_string()
    } else if s < 10.0 {
        format!("{s:.1} s")
    } else if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.1} min", s / 60.0)
    } else if s < 2.0 * 86400.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{:.1} days", s / 86400.0)
    }
}

/// What a GPU failure part way through a run does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnGpuFailure {
    /// `--backend auto`: the CPU runs the lanes the GPU did not finish where
    /// [`falls_back`] allows it; on any other cause the run fails.
    Cpu,
    /// `--backend gpu`: the run fails with the cause.
    Fail,
}

/// A backend ready to run lanes.
pub enum Backend {
    Cpu,
    Gpu(Box<GpuContext>, OnGpuFailure),
}

impl Backend {
    /// "cpu (2 threads)" or the adapter with its backend and driver.
    pub fn describe(&self) -> String {
        match self {
            Backend::Cpu => format!(
                "cpu (f64 reference, {} threads)",
                rayon::current_num_threads()
            ),
            Backend::Gpu(ctx, _) => format!("gpu on {}", ctx.adapter),
        }
    }

    /// Runs `lanes` of `job`; `progress` gets the number of lanes just
    /// finished. A GPU failure fails the run unless the backend's
    /// [`OnGpuFailure`] and the cause let the CPU finish it.
    pub fn run(
        &self,
        job: &LaneBatch,
        lanes: &[usize],
        progress: &(dyn Fn(usize) + Sync),
    ) -> crate::Result<RunOutcome> {
        match self {
            Backend::Cpu => Ok(RunOutcome {
                metrics: job.run_cpu(lanes, progress),
                gpu_error: None,
                finished_on_cpu: 0,
            }),
            Backend::Gpu(ctx, on_failure) => run_gpu(ctx, *on_failure, job, lanes, progress),
        }
    }
}

/// Runs lanes on the GPU; lanes it could not finish run on the CPU where
/// `on_failure` and the cause allow.
fn run_gpu(
    ctx: &GpuContext,
    on_failure: OnGpuFailure,
    job: &LaneBatch,
    lanes: &[usize],
    progress: &(dyn Fn(usize) + Sync),
) -> crate::Result<RunOutcome> {
    let failure = match ctx.run_lanes(job, lanes, progress) {
        Ok(metrics) => {
            return Ok(RunOutcome {
                metrics,
                gpu_error: None,
                finished_on_cpu: 0,
            })
        }
        Err(failure) => *failure,
    };
    match on_failure {
        OnGpuFailure::Fail => return Err(crate::Error::Gpu(failure.error)),
        OnGpuFailure::Cpu if !falls_back(&failure.error) => {
            return Err(auto_refuses(failure.error))
        }
        OnGpuFailure::Cpu => {}
    }
    let mut out: Vec<Option<LaneMetrics>> = vec![None; job.n_lanes()];
    for (l, m) in failure.done {
        out[l] = Some(m);
    }
    let missing: Vec<usize> = lanes
        .iter()
        .copied()
        .filter(|&l| out[l].is_none())
        .collect();
    for (l, m) in missing.iter().zip(job.run_cpu(&missing, progress)) {
        out[*l] = Some(m);
    }
    Ok(RunOutcome {
        metrics: lanes
            .iter()
            .map(|&l| out[l].expect("every lane ran"))
            .collect(),
        gpu_error: Some(failure.error),
        finished_on_cpu: missing.len(),
    })
}

/// `auto`'s refusal of a cause [`falls_back`] keeps on the GPU, saying why.
fn auto_refuses(e: GpuError) -> crate::Error {
    crate::Error::During {
        doing: "--backend auto: the GPU failed for a reason a CPU run would hide (a bug or bad \
                input), so the CPU does not take over (--backend cpu runs without the GPU)"
            .into(),
        source: Box::new(crate::Error::Gpu(e)),
    }
}

/// What a run produced: metrics of every lane asked for, in order.
pub struct RunOutcome {
    pub metrics: Vec<LaneMetrics>,
    /// The GPU's error when it failed part way (the results are still complete).
    pub gpu_error: Option<GpuError>,
    /// Lanes the CPU finished after the GPU failed.
    pub finished_on_cpu: usize,
}

/// The backend `select` chose and, when it was a decision, why.
pub struct Selection {
    pub backend: Backend,
    pub notice: Option<String>,
    /// Lane-steps per second of the chosen backend where `auto` measured it.
    pub measured_rate: Option<f64>,
}

impl Selection {
    /// The chosen adapter (None: the CPU).
    pub fn adapter(&self) -> Option<&AdapterSummary> {
        match &self.backend {
            Backend::Cpu => None,
            Backend::Gpu(ctx, _) => Some(&ctx.adapter),
        }
    }

    fn cpu(notice: Option<String>) -> Self {
        Self {
            backend: Backend::Cpu,
            notice,
            measured_rate: None,
        }
    }
}

/// `cpu` gives the CPU; `gpu` the best adapter or an error; `auto` a hardware
/// adapter, else the faster of a software adapter and the CPU measured on
/// `job` (see [`calibrate`]), else the CPU. `adapter` keeps adapters whose
/// name contains it.
///
/// `auto` falls back to the CPU, with a notice naming the cause, only where
/// [`falls_back`] says so (no adapter, a missing limit or feature, a device
/// lost or stalled, …); a validation error or a map grid the texture cannot
/// hold is refused with the message, as under `gpu`, which never falls back.
pub fn select(
    choice: BackendChoice,
    adapter: Option<&str>,
    params: &GpuParams,
    job: &LaneBatch,
) -> crate::Result<Selection> {
    params.validate()?;
    if choice != BackendChoice::Cpu {
        // A WGPU_BACKEND typo is an error, not a silent fall-back to the CPU.
        crate::gpu::context::search_backends()?;
    }
    match choice {
        BackendChoice::Cpu => Ok(Selection::cpu(None)),
        BackendChoice::Gpu => Ok(Selection {
            backend: Backend::Gpu(
                Box::new(GpuContext::new(adapter, params)?),
                OnGpuFailure::Fail,
            ),
            notice: None,
            measured_rate: None,
        }),
        BackendChoice::Auto => select_auto(adapter, params, job),
    }
}

/// `auto`: a hardware adapter, else [`software_or_cpu`], else the CPU.
fn select_auto(
    adapter: Option<&str>,
    params: &GpuParams,
    job: &LaneBatch,
) -> crate::Result<Selection> {
    let ctx = match GpuContext::new(adapter, params) {
        Ok(c) => c,
        Err(crate::Error::Gpu(e)) if falls_back(&e) => {
            return Ok(Selection::cpu(Some(format!(
                "auto: no usable GPU adapter ({e}); the CPU runs"
            ))))
        }
        Err(crate::Error::Gpu(e)) => return Err(auto_refuses(e)),
        Err(e) => return Err(e),
    };
    if !ctx.adapter.is_software() {
        return Ok(Selection {
            notice: Some(format!("auto: hardware adapter {}", ctx.adapter.name)),
            backend: Backend::Gpu(Box::new(ctx), OnGpuFailure::Cpu),
            measured_rate: None,
        });
    }
    software_or_cpu(ctx, job)
}

/// `auto` with only a software adapter: the CPU for a small job, else the
/// faster of the two on the job's own lanes.
fn software_or_cpu(ctx: GpuContext, job: &LaneBatch) -> crate::Result<Selection> {
    let lanes: Vec<usize> = (0..job.n_lanes()).collect();
    let est = job.estimated_lane_steps(&lanes);
    if est < AUTO_SOFTWARE_MIN_LANE_STEPS {
        return Ok(Selection::cpu(Some(format!(
            "auto: only a software adapter ({}) and a small job ({est:.1e} lane-steps \
             < {AUTO_SOFTWARE_MIN_LANE_STEPS:.0e}); the CPU runs",
            ctx.adapter.name
        ))));
    }
    let c = match calibrate(&ctx, job) {
        Ok(c) => c,
        Err(crate::Error::Gpu(e)) if falls_back(&e) => {
            return Ok(Selection::cpu(Some(format!(
                "auto: the software adapter failed its calibration ({e}); the CPU runs"
            ))))
        }
        Err(crate::Error::Gpu(e)) => return Err(auto_refuses(e)),
        Err(e) => return Err(e),
    };
    let notice = Some(format!(
        "auto: only a software adapter; calibration on {} lanes × {} steps: {} {:.2e} \
         lane-steps/s, CPU {:.2e} → {}",
        c.lanes,
        CALIBRATION_STEPS,
        ctx.adapter.name,
        c.gpu_lane_steps_per_s,
        c.cpu_lane_steps_per_s,
        if c.gpu_faster() {
            "the software adapter runs"
        } else {
            "the CPU runs"
        }
    ));
    Ok(Selection {
        measured_rate: Some(if c.gpu_faster() {
            c.gpu_lane_steps_per_s
        } else {
            c.cpu_lane_steps_per_s
        }),
        backend: if c.gpu_faster() {
            Backend::Gpu(Box::new(ctx), OnGpuFailure::Cpu)
        } else {
            Backend::Cpu
        },
        notice,
    })
}

/// Throughput of both backends on the same short workload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    pub lanes: usize,
    pub cpu_lane_steps_per_s: f64,
    pub gpu_lane_steps_per_s: f64,
}

impl Calibration {
    pub fn gpu_faster(&self) -> bool {
        self.gpu_lane_steps_per_s > self.cpu_lane_steps_per_s
    }
}

/// Runs up to [`CALIBRATION_LANES`] of the job's lanes, spread over its
/// candidates and cycles, for [`CALIBRATION_STEPS`] steps each (the cycles'
/// time limit cut to that) on the CPU and on `ctx`, and times both.
pub fn calibrate(ctx: &GpuContext, job: &LaneBatch) -> crate::Result<Calibration> {
    let cycles: Vec<PreparedCycle> = job
        .cycles
        .iter()
        .map(|c| PreparedCycle {
            time_limit_s: f64::from(CALIBRATION_STEPS) * job.sim.dt_s,
            ..c.clone()
        })
        .collect();
    let short = LaneBatch {
        candidates: job.candidates,
        cycles: &cycles,
        lib: job.lib,
        vehicle: job.vehicle.clone(),
        sim: job.sim.clone(),
    };
    let n = short.n_lanes();
    let take = n.min(CALIBRATION_LANES);
    let lanes: Vec<usize> = (0..take).map(|k| k * n / take).collect();
    let rate = |m: &[LaneMetrics], s: f64| -> f64 {
        m.iter()
            .map(|m| (m.time_s / job.sim.dt_s).round())
            .sum::<f64>()
            / s.max(1e-9)
    };
    let t0 = Instant::now();
    let gpu = ctx
        .run_lanes(&short, &lanes, &|_| {})
        .map_err(|f| f.error)?;
    let gpu_s = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let cpu = short.run_cpu(&lanes, &|_| {});
    let cpu_s = t0.elapsed().as_secs_f64();
    Ok(Calibration {
        lanes: take,
        cpu_lane_steps_per_s: rate(&cpu, cpu_s),
        gpu_lane_steps_per_s: rate(&gpu, gpu_s),
    })
}

/// Refuses a run above the documented size unless `allow_large`
/// ([`refuse_large_run`], [`refuse_unbounded_run`]); a large run that goes
/// ahead gets a line saying so.
pub fn size_guard(what: &str, size: RunSize, allow_large: bool) -> crate::Result<Option<String>> {
    refuse_large_run(what, size.work, allow_large)?;
    refuse_unbounded_run(what, size.bound, allow_large)?;
    Ok((size.work > LARGE_RUN_LANE_STEPS).then(|| {
        format!(
            "{what}: {:.2e} lane-steps, above {LARGE_RUN_LANE_STEPS:.0e}: running as --allow-large asks",
            size.work
        )
    }))
}

/// "estimate: 4.52e8 lane-steps, about 98 s on cpu (…) at 4.6e6 lane-steps/s
/// (nominal …)", with the weighted count where steps cost more than a
/// battery-electric Brixius one, and the time if every lane ran to its limit.
pub fn estimate_line(size: RunSize, sel: &Selection) -> String {
    let weighted = if size.work > size.lane_steps * (1.0 + 1e-9) {
        format!(
            " ({:.2e} as battery-electric Brixius lane-steps: hybrid steps and iterative tire \
             models cost more)",
            size.work
        )
    } else {
        String::new()
    };
    // a calibration measured this job's own lanes, their costs included
    let (steps, bound) = match sel.measured_rate {
        Some(_) => (
            size.lane_steps,
            size.bound * size.lane_steps / size.work.max(1e-300),
        ),
        None => (size.work, size.bound),
    };
    let rate = expected_rate(sel.adapter(), sel.measured_rate);
    let up_to = rate.map_or(String::new(), |r| {
        format!(
            "; up to {} if every lane ran to its time limit",
            fmt_duration(bound / r)
        )
    });
    format!(
        "estimate: {:.2e} lane-steps{weighted}, {}{up_to}",
        size.lane_steps,
        estimate_text(steps, &sel.backend, sel.measured_rate)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_refusal_prints_the_cause_once_after_why() {
        let cause = GpuError::MapGrid {
            map: "psm inverter".into(),
            reason: "grid differs".into(),
        };
        assert!(!falls_back(&cause));
        let chain = format!("{:#}", anyhow::Error::new(auto_refuses(cause.clone())));
        assert!(chain.starts_with("--backend auto: "), "{chain}");
        assert!(chain.ends_with(&format!(": GPU: {cause}")), "{chain}");
        assert_eq!(chain.matches("psm inverter map").count(), 1, "{chain}");
        assert_eq!(chain.matches("GPU:").count(), 1, "{chain}");
    }
}
