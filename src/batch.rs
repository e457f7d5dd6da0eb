//! A batch of lanes as either backend takes it: the candidates, the prepared
//! cycles, the maps, the vehicle and the simulation settings. A lane is one
//! (candidate, cycle) pair; lane index l = candidate_index·n_cycles +
//! cycle_index. The CPU backend and the size estimate are `sweep`'s, the GPU
//! backend is `gpu::GpuContext::run_lanes`; neither depends on the other.

use crate::maps::Library;
use crate::model::lane::{PreparedCycle, Vehicle};
use crate::params::SimParams;
use crate::space::Candidate;

/// Everything the lanes of one batch read: lane l is candidate l / n_cycles
/// on cycle l % n_cycles.
pub struct LaneBatch<'a> {
    pub candidates: &'a [Candidate],
    pub cycles: &'a [PreparedCycle],
    pub lib: &'a Library,
    pub vehicle: Vehicle,
    pub sim: SimParams,
}

impl LaneBatch<'_> {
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

    /// Lane-steps the lanes would take following their target speeds.
    pub fn estimated_lane_steps(&self, lanes: &[usize]) -> f64 {
        let per_cycle: Vec<f64> = (0..self.cycles.len())
            .map(|y| self.estimated_steps(y))
            .collect();
        lanes.iter().map(|&l| per_cycle[self.lane(l).1]).sum()
    }
}
