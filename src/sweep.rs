//! Runs lanes on a backend. A lane is one (candidate, cycle) pair; lane index
//! l = candidate_index·n_cycles + cycle_index.

use crate::maps::Library;
use crate::model::lane::{simulate, Lane, PreparedCycle, Vehicle};
use crate::model::metrics::LaneMetrics;
use crate::params::SimParams;
use crate::space::Candidate;
use rayon::prelude::*;

/// Everything the lanes of one sweep read.
pub struct SweepJob<'a> {
    pub candidates: &'a [Candidate],
    pub cycles: &'a [PreparedCycle],
    pub lib: &'a Library,
    pub vehicle: Vehicle,
    pub sim: SimParams,
}

impl SweepJob<'_> {
    pub fn n_lanes(&self) -> usize {
        self.candidates.len() * self.cycles.len()
    }
    /// (candidate index, cycle index) of a lane.
    pub fn lane(&self, l: usize) -> (usize, usize) {
        (l / self.cycles.len(), l % self.cycles.len())
    }
    /// Time steps a lane would take if it followed its target speed exactly
    /// (an estimate for progress and throughput figures).
    pub fn estimated_steps(&self, cycle: usize) -> f64 {
        let c = &self.cycles[cycle];
        let t: f64 = c
            .points
            .windows(2)
            .map(|w| c.dx_m * 2.0 / (w[0][0] + w[1][0]).max(1e-3))
            .sum();
        t / self.sim.dt_s
    }

    /// Runs one lane on the CPU.
    pub fn run_lane_cpu(&self, l: usize) -> LaneMetrics {
        let (ci, yi) = self.lane(l);
        let lane = Lane::new(&self.candidates[ci], self.lib, &self.vehicle);
        simulate(&lane, &self.cycles[yi], &self.vehicle, &self.sim, &mut ())
    }

    /// Runs the given lanes on the CPU with rayon; each lane is one sequential
    /// loop, so results are bit-identical whatever the thread count.
    /// `progress` is called with the number of lanes just finished.
    pub fn run_cpu(&self, lanes: &[usize], progress: &(dyn Fn(usize) + Sync)) -> Vec<LaneMetrics> {
        lanes
            .par_iter()
            .with_max_len(1)
            .map(|&l| {
                let m = self.run_lane_cpu(l);
                progress(1);
                m
            })
            .collect()
    }
}
