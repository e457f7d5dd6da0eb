//! Lane-steps per second of either backend on the same lanes (for
//! `tractor-sweep bench`): the set-up (context, job) stays outside the timing.

use crate::batch::LaneBatch;
use crate::error::Result;
use crate::gpu::GpuContext;
use crate::model::metrics::LaneMetrics;
use std::time::Instant;

/// One timed run.
#[derive(Debug, Clone, PartialEq)]
pub struct Throughput {
    /// "cpu (N threads)" or the adapter.
    pub backend: String,
    pub lanes: usize,
    /// Σ steps over the lanes (time_s/dt of each lane).
    pub lane_steps: u64,
    pub seconds: f64,
}

impl Throughput {
    pub fn lane_steps_per_s(&self) -> f64 {
        self.lane_steps as f64 / self.seconds.max(1e-12)
    }
}

impl std::fmt::Display for Throughput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} lanes, {} lane-steps in {:.3} s = {:.3e} lane-steps/s",
            self.backend,
            self.lanes,
            self.lane_steps,
            self.seconds,
            self.lane_steps_per_s()
        )
    }
}

/// Σ steps of the lanes: each lane's time over dt, rounded.
pub fn lane_steps(metrics: &[LaneMetrics], dt_s: f64) -> u64 {
    metrics
        .iter()
        .map(|m| (m.time_s / dt_s).round() as u64)
        .sum()
}

/// Times `job.run_cpu(lanes)` (rayon, all threads).
pub fn time_cpu(job: &LaneBatch, lanes: &[usize]) -> (Throughput, Vec<LaneMetrics>) {
    let t0 = Instant::now();
    let m = job.run_cpu(lanes, &|_| {});
    let seconds = t0.elapsed().as_secs_f64();
    (
        Throughput {
            backend: format!("cpu ({} threads)", rayon::current_num_threads()),
            lanes: lanes.len(),
            lane_steps: lane_steps(&m, job.sim.dt_s),
            seconds,
        },
        m,
    )
}

/// Times `ctx.run_lanes(job, lanes)`, upload and read-back included (what a sweep pays).
pub fn time_gpu(
    ctx: &GpuContext,
    job: &LaneBatch,
    lanes: &[usize],
) -> Result<(Throughput, Vec<LaneMetrics>)> {
    let t0 = Instant::now();
    let m = ctx.run_lanes(job, lanes, &|_| {}).map_err(|f| f.error)?;
    let seconds = t0.elapsed().as_secs_f64();
    Ok((
        Throughput {
            backend: ctx.adapter.to_string(),
            lanes: lanes.len(),
            lane_steps: lane_steps(&m, job.sim.dt_s),
            seconds,
        },
        m,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_steps_sum_time_over_dt() {
        // 2.5 s and 0.0015 s at 1 ms: 2500 + 2 (1.5 rounds to 2)
        let a = LaneMetrics {
            time_s: 2.5,
            ..Default::default()
        };
        let b = LaneMetrics {
            time_s: 0.0015,
            ..Default::default()
        };
        assert_eq!(lane_steps(&[a, b], 0.001), 2502);
        let t = Throughput {
            backend: "x".into(),
            lanes: 2,
            lane_steps: 2000,
            seconds: 0.5,
        };
        assert_eq!(t.lane_steps_per_s(), 4000.0);
    }
}
