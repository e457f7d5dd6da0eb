//! Particle swarm optimisation over the design space (the method paper's
//! search, for comparison with the exhaustive sweep; `tractor-sweep optimize`).
//!
//! The space is discrete and partly categorical, so a particle lives in
//! [0, 1]^(1 + D): coordinate 0 picks the stratum (topology × machines ×
//! gears, in enumeration order), coordinates 1..=D the level of each of the
//! stratum's D design variables (powers, gear step, hybrid sizes; their grid
//! values ascending), each rounded to the nearest level. Every stratum is a
//! full factorial, so every position is a candidate.
//!
//! Update (global-best PSO, Kennedy & Eberhart 1995 with Shi & Eberhart's
//! inertia weight): v ← w·v + c_self·r₁·(p_best − x) + c_social·r₂·(g_best − x),
//! x ← clamp(x + v, 0, 1), r₁, r₂ uniform per coordinate from the seeded
//! splitmix64; w falls linearly from `inertia_start` to `inertia_end` over the
//! iterations; |v| ≤ `v_max` per coordinate. The paper's settings are the
//! defaults: 200 particles, 20 iterations, inertia 1.1 → 0.7, self 0.5,
//! social 0.2, stop when an iteration improves the best by less than the
//! tolerance 1e-4 (docs/model.md; read as relative), after `min_iterations`. A design's cost is its mix kWh/h when feasible
//! and 10⁶ + that when not, so any feasible design beats every infeasible one.
//! Each candidate is simulated once; later visits read the cache.

use crate::error::{Error, Result};
use crate::rng::SplitMix64;
use crate::space::Candidate;
use std::collections::{BTreeMap, HashMap};

/// The cost an infeasible design adds to its mix energy.
pub const INFEASIBLE_PENALTY: f64 = 1e6;

/// The swarm's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PsoParams {
    pub particles: usize,
    pub iterations: usize,
    pub inertia_start: f64,
    pub inertia_end: f64,
    pub c_self: f64,
    pub c_social: f64,
    /// Largest step per coordinate and iteration.
    pub v_max: f64,
    /// Stop when an iteration improves the best cost by less than this share.
    pub tolerance: f64,
    /// Iterations always run before the tolerance may stop the swarm.
    pub min_iterations: usize,
    pub seed: u64,
}

impl Default for PsoParams {
    fn default() -> Self {
        Self {
            particles: 200,
            iterations: 20,
            inertia_start: 1.1,
            inertia_end: 0.7,
            c_self: 0.5,
            c_social: 0.2,
            v_max: 0.5,
            tolerance: 1e-4,
            min_iterations: 3,
            seed: 1,
        }
    }
}

impl PsoParams {
    /// Refuses settings out of range, naming the setting and value.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, value: String, reason: &str| {
            Err(Error::Config {
                source_name: "optimize".into(),
                field: field.into(),
                value,
                reason: reason.into(),
            })
        };
        if !(1..=100_000).contains(&self.particles) {
            return bad(
                "particles",
                self.particles.to_string(),
                "must be in 1..=100000",
            );
        }
        if !(1..=10_000).contains(&self.iterations) {
            return bad(
                "iterations",
                self.iterations.to_string(),
                "must be in 1..=10000",
            );
        }
        for (f, v) in [
            ("inertia_start", self.inertia_start),
            ("inertia_end", self.inertia_end),
        ] {
            if !(v > 0.0 && v <= 2.0) {
                return bad(f, v.to_string(), "must be in (0, 2]");
            }
        }
        for (f, v) in [("c_self", self.c_self), ("c_social", self.c_social)] {
            if !(0.0..=4.0).contains(&v) {
                return bad(f, v.to_string(), "must be in [0, 4]");
            }
        }
        if !(self.v_max > 0.0 && self.v_max <= 1.0) {
            return bad("v_max", self.v_max.to_string(), "must be in (0, 1]");
        }
        if !(0.0..1.0).contains(&self.tolerance) {
            return bad("tolerance", self.tolerance.to_string(), "must be in [0, 1)");
        }
        Ok(())
    }
}

/// One stratum: its variables' levels and its candidates by level indices.
struct Stratum {
    /// Levels of every variable that varies in the stratum, ascending.
    levels: Vec<(usize, Vec<f64>)>,
    by_levels: HashMap<Vec<usize>, usize>,
}

/// The design space as strata of level grids (module doc).
pub struct Landscape {
    strata: Vec<Stratum>,
    /// Coordinates of a particle: 1 + the most variables of any stratum.
    pub dims: usize,
}

impl Landscape {
    pub fn new(candidates: &[Candidate]) -> Self {
        type Key = (
            crate::space::Topology,
            crate::maps::MachineType,
            crate::maps::MachineType,
            u32,
        );
        let mut groups: BTreeMap<Key, Vec<usize>> = BTreeMap::new();
        let mut order: Vec<Key> = Vec::new();
        for (i, c) in candidates.iter().enumerate() {
            let key = (c.topology, c.machine_front, c.machine_rear, c.gears);
            if !groups.contains_key(&key) {
                order.push(key);
            }
            groups.entry(key).or_default().push(i);
        }
        let mut strata = Vec::new();
        for key in order {
            let members = &groups[&key];
            let mut levels = Vec::new();
            for k in 0..8 {
                let mut v: Vec<f64> = members
                    .iter()
                    .map(|&i| candidates[i].design_variables()[k])
                    .collect();
                v.sort_by(f64::total_cmp);
                v.dedup();
                if v.len() > 1 {
                    levels.push((k, v));
                }
            }
            let by_levels = members
                .iter()
                .map(|&i| {
                    let x = candidates[i].design_variables();
                    let idx: Vec<usize> = levels
                        .iter()
                        .map(|(k, lv)| lv.partition_point(|&l| l < x[*k]))
                        .collect();
                    (idx, i)
                })
                .collect();
            strata.push(Stratum { levels, by_levels });
        }
        let dims = 1 + strata.iter().map(|s| s.levels.len()).max().unwrap_or(0);
        Self { strata, dims }
    }

    /// The candidate (index into the enumeration) at a position in [0, 1]^dims.
    pub fn candidate_at(&self, x: &[f64]) -> usize {
        let n = self.strata.len();
        let s = &self.strata[((x[0] * n as f64) as usize).min(n - 1)];
        let idx: Vec<usize> = s
            .levels
            .iter()
            .enumerate()
            .map(|(d, (_, lv))| (x[1 + d] * (lv.len() - 1) as f64).round() as usize)
            .collect();
        s.by_levels[&idx]
    }
}

/// What a search found.
#[derive(Debug, Clone, PartialEq)]
pub struct PsoResult {
    /// Index into the candidates of the best design and its cost.
    pub best: usize,
    pub best_cost: f64,
    /// Distinct candidates simulated.
    pub evaluations: usize,
    pub iterations_run: usize,
    /// The best cost after each iteration.
    pub history: Vec<f64>,
}

/// Runs the swarm over `candidates`; `evaluate` gets the indices of
/// candidates not simulated yet and returns their costs in that order.
pub fn optimize(
    candidates: &[Candidate],
    params: &PsoParams,
    mut evaluate: impl FnMut(&[usize]) -> Result<Vec<f64>>,
) -> Result<PsoResult> {
    params.validate()?;
    let land = Landscape::new(candidates);
    let d = land.dims;
    let mut rng = SplitMix64::new(params.seed);
    let mut cache: HashMap<usize, f64> = HashMap::new();
    let mut x: Vec<Vec<f64>> = (0..params.particles)
        .map(|_| (0..d).map(|_| rng.next_f64()).collect())
        .collect();
    let mut v: Vec<Vec<f64>> = (0..params.particles)
        .map(|_| {
            (0..d)
                .map(|_| rng.range(-params.v_max, params.v_max))
                .collect()
        })
        .collect();
    let first = cost_of(&land, &x, &mut cache, &mut evaluate)?;
    let mut p_best = x.clone();
    let mut p_cost: Vec<(usize, f64)> = first.clone();
    let mut g = 0;
    for k in 1..params.particles {
        if better(p_cost[k], p_cost[g]) {
            g = k;
        }
    }
    let (mut g_x, mut g_cost) = (p_best[g].clone(), p_cost[g]);
    let mut history = vec![g_cost.1];
    let mut run = 0;
    for it in 0..params.iterations {
        run = it + 1;
        let w = inertia(params, it);
        fly(&mut x, &mut v, &p_best, &g_x, w, params, &mut rng);
        let costs = cost_of(&land, &x, &mut cache, &mut evaluate)?;
        for p in 0..params.particles {
            if better(costs[p], p_cost[p]) {
                p_cost[p] = costs[p];
                p_best[p] = x[p].clone();
            }
        }
        let before = g_cost.1;
        for p in 0..params.particles {
            if better(p_cost[p], g_cost) {
                g_cost = p_cost[p];
                g_x = p_best[p].clone();
            }
        }
        history.push(g_cost.1);
        let gain = (before - g_cost.1) / before.abs().max(f64::MIN_POSITIVE);
        if run >= params.min_iterations && gain < params.tolerance {
            break;
        }
    }
    Ok(PsoResult {
        best: g_cost.0,
        best_cost: g_cost.1,
        evaluations: cache.len(),
        iterations_run: run,
        history,
    })
}

/// Best: lowest cost, then lowest candidate index (deterministic on ties).
fn better(a: (usize, f64), b: (usize, f64)) -> bool {
    a.1 < b.1 || (a.1 == b.1 && a.0 < b.0)
}

/// The (candidate, cost) at each position; only candidates not in `cache`
/// are evaluated, each once, in index order.
fn cost_of(
    land: &Landscape,
    xs: &[Vec<f64>],
    cache: &mut HashMap<usize, f64>,
    evaluate: &mut impl FnMut(&[usize]) -> Result<Vec<f64>>,
) -> Result<Vec<(usize, f64)>> {
    let ids: Vec<usize> = xs.iter().map(|x| land.candidate_at(x)).collect();
    let mut new: Vec<usize> = ids
        .iter()
        .copied()
        .filter(|i| !cache.contains_key(i))
        .collect();
    new.sort_unstable();
    new.dedup();
    if !new.is_empty() {
        for (i, c) in new.iter().zip(evaluate(&new)?) {
            cache.insert(*i, c);
        }
    }
    Ok(ids.iter().map(|&i| (i, cache[&i])).collect())
}

/// Inertia weight of iteration `it`, linear from start to end.
fn inertia(params: &PsoParams, it: usize) -> f64 {
    if params.iterations > 1 {
        params.inertia_start
            + (params.inertia_end - params.inertia_start) * it as f64
                / (params.iterations - 1) as f64
    } else {
        params.inertia_start
    }
}

/// One velocity and position update of every particle.
fn fly(
    x: &mut [Vec<f64>],
    v: &mut [Vec<f64>],
    p_best: &[Vec<f64>],
    g_x: &[f64],
    w: f64,
    params: &PsoParams,
    rng: &mut SplitMix64,
) {
    for p in 0..params.particles {
        for j in 0..g_x.len() {
            let (r1, r2) = (rng.next_f64(), rng.next_f64());
            let vel = w * v[p][j]
                + params.c_self * r1 * (p_best[p][j] - x[p][j])
                + params.c_social * r2 * (g_x[j] - x[p][j]);
            v[p][j] = vel.clamp(-params.v_max, params.v_max);
            x[p][j] = (x[p][j] + v[p][j]).clamp(0.0, 1.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::{enumerate, SpaceConfig};

    /// A smooth bowl over the default space with its minimum at one candidate.
    fn bowl(cands: &[Candidate], at: usize) -> impl Fn(&[usize]) -> Result<Vec<f64>> + '_ {
        let target = cands[at].design_variables();
        let t0 = cands[at].topology;
        move |ids: &[usize]| {
            Ok(ids
                .iter()
                .map(|&i| {
                    let x = cands[i].design_variables();
                    let d: f64 = x.iter().zip(&target).map(|(a, b)| (a - b).powi(2)).sum();
                    let cat = if cands[i].topology == t0 { 0.0 } else { 50.0 };
                    10.0 + d.sqrt() + cat
                })
                .collect())
        }
    }

    #[test]
    fn every_candidate_has_a_position_and_back() {
        let cands = enumerate(&SpaceConfig::default());
        let land = Landscape::new(&cands);
        // corners of the unit cube land on candidates of the first and last strata
        assert_eq!(land.candidate_at(&vec![0.0; land.dims]), 0);
        let last = land.candidate_at(&vec![1.0; land.dims]);
        assert_eq!(cands[last].topology, cands[cands.len() - 1].topology);
        // every candidate is reachable: its stratum's levels index it
        let reached: std::collections::HashSet<usize> = land
            .strata
            .iter()
            .flat_map(|s| s.by_levels.values().copied())
            .collect();
        assert_eq!(reached.len(), cands.len());
    }

    #[test]
    fn the_swarm_finds_the_bottom_of_a_bowl_and_is_deterministic() {
        let cands = enumerate(&SpaceConfig::default());
        let at = cands.len() / 3;
        // all 20 iterations: the paper's stopping rule ends a swarm early
        let p = PsoParams {
            tolerance: 0.0,
            ..Default::default()
        };
        let a = optimize(&cands, &p, bowl(&cands, at)).unwrap();
        let b = optimize(&cands, &p, bowl(&cands, at)).unwrap();
        assert_eq!(a, b);
        // at the bottom or one grid step (5 kW or 0.1 gear step) from it
        assert!(a.best_cost <= 15.0 + 1e-9, "{a:?}");
        assert_eq!(a.iterations_run, 20);
        assert!(a.evaluations < cands.len() / 2, "{}", a.evaluations);
        // costs never get worse
        assert!(a.history.windows(2).all(|w| w[1] <= w[0]));
        let c = optimize(&cands, &PsoParams { seed: 2, ..p }, bowl(&cands, at)).unwrap();
        assert_ne!(a.history, c.history);
    }

    #[test]
    fn settings_out_of_range_are_refused_by_name() {
        for (edit, field) in [
            (
                PsoParams {
                    particles: 0,
                    ..Default::default()
                },
                "particles",
            ),
            (
                PsoParams {
                    inertia_end: 0.0,
                    ..Default::default()
                },
                "inertia_end",
            ),
            (
                PsoParams {
                    c_social: -1.0,
                    ..Default::default()
                },
                "c_social",
            ),
            (
                PsoParams {
                    v_max: f64::NAN,
                    ..Default::default()
                },
                "v_max",
            ),
            (
                PsoParams {
                    tolerance: 1.0,
                    ..Default::default()
                },
                "tolerance",
            ),
        ] {
            match edit.validate() {
                Err(Error::Config { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
