//! Time-step convergence (`tractor-sweep converge`): the same stratified sample
//! of lanes at a sequence of steps against a fine reference, so the default
//! `sim.dt_s` is chosen by measurement (docs/model.md §6).
//!
//! A step passes when, over the lanes that finish at both steps, the battery
//! energy's relative difference to the reference has median ≤ 2e-4 and max
//! ≤ 1e-3, no candidate's feasibility flips unless a full-throttle or stalled
//! time is within 0.2 s of its threshold at either step, and no such time
//! (among lanes within ±50 % of its threshold at either step) moves by more
//! than twice those 0.2 s: a sample without flips says little about the full
//! space if the times that decide feasibility move enough to flip a design
//! that is outside the margin at both steps, which takes a move of more than
//! 0.4 s. A lane 7 s past a 10 s threshold whose time moves decides nothing.
//! The sample also takes the candidates of the space whose times lie closest
//! to a threshold at the coarsest step ([`near_threshold_candidates`]): a
//! stratified sample rarely holds them, and they are where a step flips
//! feasibility.

use crate::model::metrics::LaneMetrics;
use crate::report::{feasibility, CycleInfo, Feasibility};
use std::fmt;

/// What a step must meet to be accepted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Criteria {
    pub energy_median_rel: f64,
    pub energy_max_rel: f64,
    /// A feasibility flip is tolerated when a time is this close to its threshold (s).
    pub threshold_margin_s: f64,
}

impl Default for Criteria {
    fn default() -> Self {
        Self {
            energy_median_rel: 2e-4,
            energy_max_rel: 1e-3,
            threshold_margin_s: 0.2,
        }
    }
}

/// One step on one backend against the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    pub dt_s: f64,
    pub backend: String,
    /// Lanes that finished at both steps (the energy statistics are over these).
    pub lanes_compared: usize,
    pub lanes: usize,
    pub energy_median_rel: f64,
    pub energy_max_rel: f64,
    /// Lane (index into the compared lanes) of the largest energy difference.
    pub worst_lane: usize,
    /// Largest relative difference of a candidate's reference-mix kWh/h.
    pub mix_max_rel: f64,
    /// Lanes finishing at one step and not the other.
    pub completion_flips: usize,
    /// Candidates whose feasibility differs from the reference.
    pub feasibility_flips: usize,
    /// Of those, flips with no time within the margin of its threshold.
    pub flips_outside_margin: usize,
    /// Largest change of a full-throttle (stalled) time among lanes within
    /// ±[`TIME_WINDOW`] of its threshold at either step.
    pub max_full_throttle_change_s: f64,
    pub max_stall_change_s: f64,
    pub lane_steps: f64,
    pub wall_s: f64,
}

impl StepResult {
    pub fn passes(&self, c: &Criteria) -> bool {
        self.energy_median_rel <= c.energy_median_rel
            && self.energy_max_rel <= c.energy_max_rel
            && self.flips_outside_margin == 0
            && self.max_full_throttle_change_s <= c.max_time_change_s()
            && self.max_stall_change_s <= c.max_time_change_s()
    }
}

impl Criteria {
    /// Largest move of a full-throttle or stall time near its threshold: a
    /// flip outside the margin at both steps needs a move beyond twice it.
    pub fn max_time_change_s(&self) -> f64 {
        2.0 * self.threshold_margin_s
    }
}

/// Candidates whose full-throttle or stall time lies within `band_s` of its
/// threshold on some cycle, closest first, at most `max`, none of `skip`.
/// `metrics` are the lanes of `screened` (indices into the space), candidate-major.
pub fn near_threshold_candidates(
    metrics: &[LaneMetrics],
    screened: &[usize],
    n_cycles: usize,
    feas: &Feasibility,
    band_s: f64,
    max: usize,
    skip: &[usize],
) -> Vec<usize> {
    let mut near: Vec<(f64, usize)> = Vec::new();
    for (&c, lanes) in screened.iter().zip(metrics.chunks(n_cycles.max(1))) {
        if skip.contains(&c) {
            continue;
        }
        let d = lanes
            .iter()
            .map(|m| feas.threshold_distance_s(m))
            .fold(f64::INFINITY, f64::min);
        if d <= band_s {
            near.push((d, c));
        }
    }
    near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    near.into_iter().take(max).map(|(_, c)| c).collect()
}

/// The full-throttle and stall changes count for lanes within this fraction
/// of the threshold (at the step or the reference): where a change could decide.
pub const TIME_WINDOW: f64 = 0.5;

fn near_threshold(a: f64, b: f64, threshold: f64) -> bool {
    [a, b]
        .iter()
        .any(|t| (t - threshold).abs() <= TIME_WINDOW * threshold)
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / b.abs().max(1e-9)
    }
}

/// Compares `metrics` (lanes in candidate-major order, `cycles.len()` per
/// candidate) with `reference` on the same lanes.
#[allow(clippy::too_many_arguments)]
pub fn compare_step(
    dt_s: f64,
    backend: &str,
    metrics: &[LaneMetrics],
    reference: &[LaneMetrics],
    cycles: &[CycleInfo],
    feas: &Feasibility,
    battery_kwh: f64,
    criteria: &Criteria,
    wall_s: f64,
) -> StepResult {
    assert_eq!(metrics.len(), reference.len());
    let nc = cycles.len().max(1);
    let mut energy = Vec::new();
    let mut completion_flips = 0;
    let (mut d_full, mut d_stall) = (0.0f64, 0.0f64);
    let mut worst = (0.0f64, 0usize);
    for (l, (m, r)) in metrics.iter().zip(reference).enumerate() {
        if m.completed && r.completed {
            let e = rel(m.energy_kwh, r.energy_kwh);
            if e > worst.0 {
                worst = (e, l);
            }
            energy.push(e);
        } else if m.completed != r.completed {
            completion_flips += 1;
        }
        // Only where a change could decide feasibility (a design at full
        // throttle for minutes is out either way).
        if near_threshold(
            m.full_throttle_s,
            r.full_throttle_s,
            feas.max_full_throttle_s,
        ) {
            d_full = d_full.max((m.full_throttle_s - r.full_throttle_s).abs());
        }
        if near_threshold(m.stall_s, r.stall_s, feas.max_stall_s) {
            d_stall = d_stall.max((m.stall_s - r.stall_s).abs());
        }
    }
    let near = |m: &LaneMetrics| feas.threshold_distance_s(m) <= criteria.threshold_margin_s;
    let (mut flips, mut outside, mut mix_max) = (0, 0, 0.0f64);
    for (m, r) in metrics.chunks(nc).zip(reference.chunks(nc)) {
        let fm = feasibility(m, cycles, feas).0;
        let fr = feasibility(r, cycles, feas).0;
        if fm != fr {
            flips += 1;
            if !m.iter().chain(r).any(near) {
                outside += 1;
            }
        } else if fm {
            let a = crate::report::mix(m, cycles, battery_kwh).energy_kwh_per_h;
            let b = crate::report::mix(r, cycles, battery_kwh).energy_kwh_per_h;
            mix_max = mix_max.max(rel(a, b));
        }
    }
    StepResult {
        dt_s,
        backend: backend.to_string(),
        lanes_compared: energy.len(),
        lanes: metrics.len(),
        energy_median_rel: median(energy.clone()),
        energy_max_rel: worst.0,
        worst_lane: worst.1,
        mix_max_rel: mix_max,
        completion_flips,
        feasibility_flips: flips,
        flips_outside_margin: outside,
        max_full_throttle_change_s: d_full,
        max_stall_change_s: d_stall,
        lane_steps: metrics
            .iter()
            .map(|m| (m.time_s / dt_s).round())
            .sum::<f64>(),
        wall_s,
    }
}

/// The largest step that passes on every backend it was run on, with every
/// smaller step passing too; None when the smallest fails.
pub fn chosen_step(results: &[StepResult], c: &Criteria) -> Option<f64> {
    let mut steps: Vec<f64> = results.iter().map(|r| r.dt_s).collect();
    steps.sort_by(f64::total_cmp);
    steps.dedup();
    steps
        .into_iter()
        .take_while(|&dt| results.iter().filter(|r| r.dt_s == dt).all(|r| r.passes(c)))
        .last()
}

/// The results as one Markdown table.
pub struct Table<'a>(pub &'a [StepResult], pub Criteria);

impl fmt::Display for Table<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "| dt (ms) | backend | lanes compared | energy median rel | energy max rel | mix max rel | \
             completion flips | feasibility flips (outside 0.2 s) | max Δ full-throttle s (threshold ± 50 %) | max Δ stall s (threshold ± 50 %) | \
             lane-steps | wall s | passes |"
        )?;
        writeln!(f, "|---|---|---|---|---|---|---|---|---|---|---|---|---|")?;
        for r in self.0 {
            writeln!(
                f,
                "| {} | {} | {} of {} | {:.2e} | {:.2e} | {:.2e} | {} | {} ({}) | {:.2} | {:.2} | {:.3e} | {:.1} | {} |",
                r.dt_s * 1e3,
                r.backend,
                r.lanes_compared,
                r.lanes,
                r.energy_median_rel,
                r.energy_max_rel,
                r.mix_max_rel,
                r.completion_flips,
                r.feasibility_flips,
                r.flips_outside_margin,
                r.max_full_throttle_change_s,
                r.max_stall_change_s,
                r.lane_steps,
                r.wall_s,
                if r.passes(&self.1) { "yes" } else { "no" }
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lane(e: f64, full: f64, done: bool) -> LaneMetrics {
        LaneMetrics {
            energy_kwh: e,
            full_throttle_s: full,
            completed: done,
            time_s: 100.0,
            ..Default::default()
        }
    }

    #[test]
    fn a_step_passes_by_median_max_and_flips_away_from_thresholds() {
        let cycles = vec![CycleInfo {
            name: "a".into(),
            width_m: None,
            time_share: 1.0,
        }];
        let feas = Feasibility {
            max_full_throttle_s: 10.0,
            max_stall_s: 10.0,
        };
        let c = Criteria::default();
        let reference = vec![
            lane(1.0, 0.0, true),
            lane(2.0, 9.95, true),
            lane(3.0, 0.0, true),
        ];
        // 1e-4 and 5e-4 differences; a flip at 10.05 s vs 9.95 s is near the threshold
        let m = vec![
            lane(1.0001, 0.0, true),
            lane(2.001, 10.05, true),
            lane(3.0, 0.0, true),
        ];
        let r = compare_step(0.01, "cpu", &m, &reference, &cycles, &feas, 100.0, &c, 1.0);
        assert_eq!(r.lanes_compared, 3);
        assert!((r.energy_median_rel - 1e-4).abs() < 1e-9, "{r:?}");
        assert!((r.energy_max_rel - 5e-4).abs() < 1e-9, "{r:?}");
        assert_eq!((r.feasibility_flips, r.flips_outside_margin), (1, 0));
        assert!(r.passes(&c));
        // a flip far from the threshold fails the step
        let m2 = vec![lane(1.0, 12.0, true), reference[1], reference[2]];
        let r2 = compare_step(0.02, "cpu", &m2, &reference, &cycles, &feas, 100.0, &c, 1.0);
        assert_eq!(r2.flips_outside_margin, 1);
        assert!(!r2.passes(&c));
        // too large a max difference fails it too
        let m3 = vec![lane(1.002, 0.0, true), reference[1], reference[2]];
        let r3 = compare_step(0.05, "cpu", &m3, &reference, &cycles, &feas, 100.0, &c, 1.0);
        assert!(!r3.passes(&c));
        assert_eq!(chosen_step(&[r.clone(), r2, r3], &c), Some(0.01));
        assert_eq!(chosen_step(&[], &c), None);
        // a full-throttle time moving by 0.3 s counts near the threshold (9 s)
        // and not 7 s past it (17 s), where it decides nothing
        let far = vec![lane(1.0, 17.0, true), reference[1], reference[2]];
        let m4 = vec![lane(1.0, 17.3, true), reference[1], reference[2]];
        let r4 = compare_step(0.02, "cpu", &m4, &far, &cycles, &feas, 100.0, &c, 1.0);
        assert!(
            (r4.max_full_throttle_change_s - 0.0).abs() < 1e-12,
            "{r4:?}"
        );
        assert!(r4.passes(&c));
        let near = vec![lane(1.0, 9.0, true), reference[1], reference[2]];
        let m5 = vec![lane(1.0, 9.3, true), reference[1], reference[2]];
        let r5 = compare_step(0.02, "cpu", &m5, &near, &cycles, &feas, 100.0, &c, 1.0);
        assert!((r5.max_full_throttle_change_s - 0.3).abs() < 1e-9, "{r5:?}");
        // 0.3 s cannot flip a design outside 0.2 s of the threshold at both steps; 0.5 s can
        assert!(r5.passes(&c));
        let m6 = vec![lane(1.0, 9.5, true), reference[1], reference[2]];
        let r6 = compare_step(0.02, "cpu", &m6, &near, &cycles, &feas, 100.0, &c, 1.0);
        assert!(!r6.passes(&c));
    }

    #[test]
    fn screening_picks_the_candidates_closest_to_a_threshold() {
        let feas = Feasibility {
            max_full_throttle_s: 10.0,
            max_stall_s: 10.0,
        };
        let stall = |s: f64| LaneMetrics {
            stall_s: s,
            ..lane(1.0, 0.0, true)
        };
        // candidates 4, 7, 9, 12 screened over two cycles each
        let metrics = vec![
            lane(1.0, 9.7, true), // 4: 0.3 s
            lane(1.0, 0.0, true),
            lane(1.0, 3.0, true), // 7: far
            lane(1.0, 20.0, true),
            lane(1.0, 0.0, true), // 9: 0.1 s (stall)
            stall(10.1),
            lane(1.0, 10.5, true), // 12: 0.5 s
            lane(1.0, 0.0, true),
        ];
        let screened = [4, 7, 9, 12];
        let pick = |band, max, skip: &[usize]| {
            near_threshold_candidates(&metrics, &screened, 2, &feas, band, max, skip)
        };
        assert_eq!(pick(1.0, 10, &[]), vec![9, 4, 12]);
        assert_eq!(pick(1.0, 2, &[]), vec![9, 4]);
        assert_eq!(pick(0.4, 10, &[]), vec![9, 4]);
        // already in the sample
        assert_eq!(pick(1.0, 10, &[9]), vec![4, 12]);
    }
}
