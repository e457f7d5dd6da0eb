//! GPU versus CPU on the same lanes (`tractor-sweep check`): a stratified
//! sample of candidates, every metric's median and largest difference, lane
//! feasibility and the sample's Pareto front, judged by documented tolerances.
//!
//! Tolerances (`Tolerances::default()`), |gpu − cpu| ≤ abs + rel·|cpu|:
//! - battery energy: median relative difference ≤ 1e-3, every lane within
//!   rel 5e-3 (abs 1e-6 kWh);
//! - η_DE and η_TE: every lane within abs 2e-3;
//! - feasibility identical, except lanes whose full-throttle or stalled time is
//!   within 0.2 s of its threshold on either backend (listed);
//! - Pareto front on (mix kWh/h, installed kW) identical, except near-ties: a
//!   candidate on one front only that no candidate of the other beats by more
//!   than 0.1 % in mix kWh/h (listed), or whose feasibility differed near a
//!   threshold.
//!
//! - a lane beyond the energy or efficiency tolerance is tolerated (listed as
//!   ill-conditioned) when the CPU itself moves beyond the same tolerance with
//!   the cycle demand rounded to f32 (`rounded_demand_metrics`): such lanes sit
//!   on a bifurcation of the model, where a rounding flips the outcome.
//!
//! The f32 kernel cannot match the f64 loop bit for bit (WGSL has no f64 and
//! may reassociate), so no comparison here is exact.

use crate::batch::LaneBatch;
use crate::maps::MachineType;
use crate::model::lane::PreparedCycle;
use crate::model::metrics::LaneMetrics;
use crate::report::{CycleInfo, Feasibility};
use crate::rng::SplitMix64;
use crate::space::{Candidate, Topology};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::{self, Write as _};

/// |gpu − cpu| ≤ abs + rel·|cpu|.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    pub rel: f64,
    pub abs: f64,
}

/// A value outside its tolerance: the lane, both values and the difference.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    pub what: String,
    pub lane: usize,
    pub gpu: f64,
    pub cpu: f64,
    pub tolerance: Tolerance,
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "lane {} {}: GPU {} vs CPU {}, difference {:.3e} (relative {:.3e}) beyond abs {:e} + rel {:e}",
            self.lane,
            self.what,
            self.gpu,
            self.cpu,
            self.gpu - self.cpu,
            relative(self.gpu, self.cpu),
            self.tolerance.abs,
            self.tolerance.rel
        )
    }
}

impl Tolerance {
    /// Both NaN counts as equal (a ratio of two zero energies on both backends).
    pub fn allows(&self, gpu: f64, cpu: f64) -> bool {
        (gpu.is_nan() && cpu.is_nan()) || (gpu - cpu).abs() <= self.abs + self.rel * cpu.abs()
    }

    pub fn check(&self, what: &str, lane: usize, gpu: f64, cpu: f64) -> Result<(), Mismatch> {
        if self.allows(gpu, cpu) {
            Ok(())
        } else {
            Err(Mismatch {
                what: what.to_string(),
                lane,
                gpu,
                cpu,
                tolerance: *self,
            })
        }
    }
}

/// |gpu − cpu|/|cpu|; 0 when both are 0 or both NaN, ∞ when only cpu is 0.
pub fn relative(gpu: f64, cpu: f64) -> f64 {
    let d = (gpu - cpu).abs();
    if (gpu.is_nan() && cpu.is_nan()) || d == 0.0 {
        0.0
    } else if cpu == 0.0 || d.is_nan() {
        f64::INFINITY
    } else {
        d / cpu.abs()
    }
}

/// What `check` accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    pub energy_median_rel: f64,
    pub energy: Tolerance,
    pub efficiency: Tolerance,
    /// Feasibility may differ where a time is this close to its threshold (s).
    pub threshold_margin_s: f64,
    /// Pareto fronts may differ by candidates beaten by less than this (relative kWh/h).
    pub pareto_tie_rel: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            energy_median_rel: 1e-3,
            energy: Tolerance {
                rel: 5e-3,
                abs: 1e-6,
            },
            efficiency: Tolerance {
                rel: 0.0,
                abs: 2e-3,
            },
            threshold_margin_s: 0.2,
            pareto_tie_rel: 1e-3,
        }
    }
}

impl fmt::Display for Tolerances {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "energy median rel ≤ {:e}, max rel ≤ {:e} (abs {:e} kWh); η_DE, η_TE abs ≤ {:e}; \
             feasibility identical except within {} s of a threshold; Pareto identical except \
             near-ties within {} %",
            self.energy_median_rel,
            self.energy.rel,
            self.energy.abs,
            self.efficiency.abs,
            self.threshold_margin_s,
            100.0 * self.pareto_tie_rel
        )
    }
}

/// Median and largest difference of one metric over the lanes.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricStats {
    pub name: &'static str,
    pub median_rel: f64,
    pub max_rel: f64,
    pub median_abs: f64,
    pub max_abs: f64,
    /// Lane of the largest absolute difference.
    pub worst_lane: usize,
}

/// Reads one metric off a lane.
pub type MetricOf = fn(&LaneMetrics) -> f64;

/// The metrics compared, with how to read them off a lane.
pub const METRICS: [(&str, MetricOf); 11] = [
    ("energy kWh", |m| m.energy_kwh),
    ("traction kWh", |m| m.traction_kwh),
    ("regen kWh", |m| m.regen_kwh),
    ("pto kWh", |m| m.pto_kwh),
    ("wheel kWh", |m| m.wheel_kwh),
    ("productive kWh", |m| m.productive_kwh),
    ("η_DE", |m| m.eta_drivetrain()),
    ("η_TE", |m| m.eta_tractive()),
    ("full throttle s", |m| m.full_throttle_s),
    ("stall s", |m| m.stall_s),
    ("rms error km/h", |m| m.rms_speed_error_kmh),
];

/// The outcome of a comparison; `passed()` is what the exit code says.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    pub lanes: usize,
    pub tolerances: Tolerances,
    pub stats: Vec<MetricStats>,
    /// Lanes whose feasibility agrees, of all lanes.
    pub feasibility_agree: usize,
    /// Tolerated differences (near a threshold, near-ties), one line each.
    pub tolerated: Vec<String>,
    /// Differences beyond the tolerances, one line each.
    pub failures: Vec<String>,
    /// Whether the Pareto fronts were compared, and their sizes (cpu, gpu).
    pub pareto: Option<(usize, usize, bool)>,
    /// Lanes with an energy, efficiency or feasibility difference beyond the
    /// tolerances (tolerated as ill-conditioned or not).
    pub failing_lanes: BTreeSet<usize>,
}

impl CheckReport {
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} lanes compared, GPU vs CPU", self.lanes)?;
        writeln!(
            f,
            "{:<18} {:>11} {:>11} {:>11} {:>11} {:>7}",
            "metric", "median rel", "max rel", "median abs", "max abs", "lane"
        )?;
        for s in &self.stats {
            writeln!(
                f,
                "{:<18} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>7}",
                s.name, s.median_rel, s.max_rel, s.median_abs, s.max_abs, s.worst_lane
            )?;
        }
        writeln!(
            f,
            "feasibility agrees on {} of {} lanes",
            self.feasibility_agree, self.lanes
        )?;
        match self.pareto {
            Some((c, g, same)) => writeln!(
                f,
                "Pareto front: {c} candidates (CPU), {g} (GPU), {}",
                if same { "identical" } else { "different" }
            )?,
            None => writeln!(
                f,
                "Pareto front: not compared (no candidate has every cycle)"
            )?,
        }
        writeln!(f, "tolerances: {}", self.tolerances)?;
        for t in &self.tolerated {
            writeln!(f, "tolerated: {t}")?;
        }
        for e in &self.failures {
            writeln!(f, "FAIL: {e}")?;
        }
        write!(
            f,
            "{}",
            if self.passed() {
                "check passed"
            } else {
                "check FAILED"
            }
        )
    }
}

fn median(v: &mut [f64]) -> f64 {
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

fn lane_feasible(m: &LaneMetrics, f: &Feasibility) -> bool {
    m.completed && m.full_throttle_s <= f.max_full_throttle_s && m.stall_s <= f.max_stall_s
}

fn near_threshold(a: &LaneMetrics, b: &LaneMetrics, f: &Feasibility, margin: f64) -> bool {
    [a, b].iter().any(|m| f.threshold_distance_s(m) <= margin)
}

/// Compares GPU and CPU metrics of `lanes` (same order). With `cycles` (one
/// per job cycle, for the mix), candidates whose every cycle is among the
/// lanes also get their Pareto fronts compared.
pub fn compare(
    job: &LaneBatch,
    lanes: &[usize],
    cpu: &[LaneMetrics],
    gpu: &[LaneMetrics],
    cycles: &[CycleInfo],
    tol: &Tolerances,
) -> CheckReport {
    compare_conditioned(job, lanes, cpu, gpu, cycles, tol, &BTreeMap::new())
}

/// The CPU metrics of `lanes` with every cycle's demand rounded to f32, as the
/// GPU reads it. A lane whose CPU result moves beyond the tolerances under
/// this rounding is ill-conditioned (it sits on a bifurcation, e.g. just at the
/// power limit): no f32 kernel can be held to the f64 result there.
pub fn rounded_demand_metrics(job: &LaneBatch, lanes: &[usize]) -> BTreeMap<usize, LaneMetrics> {
    let cycles: Vec<PreparedCycle> = job
        .cycles
        .iter()
        .map(|c| PreparedCycle {
            points: c
                .points
                .iter()
                .map(|p| p.map(|v| f64::from(v as f32)))
                .collect(),
            dx_m: f64::from(c.dx_m as f32),
            cone_index_pa: f64::from(c.cone_index_pa as f32),
            tire: c.tire.rounded_f32(),
            ..c.clone()
        })
        .collect();
    let rounded = LaneBatch {
        candidates: job.candidates,
        cycles: &cycles,
        lib: job.lib,
        vehicle: job.vehicle.clone(),
        sim: job.sim.clone(),
    };
    lanes
        .iter()
        .copied()
        .zip(rounded.run_cpu(lanes, &|_| {}))
        .collect()
}

/// [`compare`], where a lane's energy and efficiency differences are tolerated
/// (and listed) when `rounded` (from [`rounded_demand_metrics`]) shows the CPU
/// itself differs beyond the same tolerances with f32-rounded demand.
pub fn compare_conditioned(
    job: &LaneBatch,
    lanes: &[usize],
    cpu: &[LaneMetrics],
    gpu: &[LaneMetrics],
    cycles: &[CycleInfo],
    tol: &Tolerances,
    rounded: &BTreeMap<usize, LaneMetrics>,
) -> CheckReport {
    assert_eq!(lanes.len(), cpu.len(), "one CPU result per lane");
    assert_eq!(lanes.len(), gpu.len(), "one GPU result per lane");
    let mut lines = Lines::default();
    let stats = METRICS
        .iter()
        .map(|(name, get)| metric_stats(name, *get, lanes, cpu, gpu))
        .collect::<Vec<_>>();
    if let Some(e) = stats.first() {
        if e.median_rel > tol.energy_median_rel {
            lines.failures.push(format!(
                "energy median relative difference {:.3e} > {:e}",
                e.median_rel, tol.energy_median_rel
            ));
        }
    }
    let feas = Feasibility::from_sim(&job.sim);
    let mut agree = 0;
    let mut excused_candidates = BTreeSet::new();
    let mut failing_lanes = BTreeSet::new();
    for ((&l, c), g) in lanes.iter().zip(cpu).zip(gpu) {
        if check_values(l, c, g, tol, rounded, &mut lines) {
            failing_lanes.insert(l);
        }
        match check_feasibility(l, c, g, &feas, tol, &mut lines) {
            Feasible::Agree => agree += 1,
            Feasible::NearThreshold => {
                excused_candidates.insert(job.lane(l).0);
            }
            Feasible::Differ => {
                failing_lanes.insert(l);
            }
        }
    }
    let Lines {
        mut tolerated,
        mut failures,
    } = lines;
    let pareto = compare_fronts(job, lanes, cpu, gpu, cycles, tol, &excused_candidates).map(
        |(c, g, same, tol_lines, fail_lines)| {
            tolerated.extend(tol_lines);
            failures.extend(fail_lines);
            (c, g, same)
        },
    );
    CheckReport {
        lanes: lanes.len(),
        tolerances: *tol,
        stats,
        feasibility_agree: agree,
        tolerated,
        failures,
        pareto,
        failing_lanes,
    }
}

/// Tolerated and failed differences, in the order found.
#[derive(Default)]
struct Lines {
    tolerated: Vec<String>,
    failures: Vec<String>,
}

/// Median and largest difference of one metric over the lanes.
fn metric_stats(
    name: &'static str,
    get: MetricOf,
    lanes: &[usize],
    cpu: &[LaneMetrics],
    gpu: &[LaneMetrics],
) -> MetricStats {
    let mut rel: Vec<f64> = Vec::with_capacity(lanes.len());
    let mut abs: Vec<f64> = Vec::with_capacity(lanes.len());
    let (mut worst, mut worst_lane) = (-1.0, lanes.first().copied().unwrap_or(0));
    for ((&l, c), g) in lanes.iter().zip(cpu).zip(gpu) {
        let (c, g) = (get(c), get(g));
        let d = if c.is_nan() && g.is_nan() {
            0.0
        } else {
            (g - c).abs()
        };
        let d = if d.is_nan() { f64::INFINITY } else { d };
        if d > worst {
            worst = d;
            worst_lane = l;
        }
        rel.push(relative(g, c));
        abs.push(d);
    }
    let max_rel = rel.iter().copied().fold(0.0, f64::max);
    let max_abs = abs.iter().copied().fold(0.0, f64::max);
    MetricStats {
        name,
        median_rel: median(&mut rel),
        max_rel,
        median_abs: median(&mut abs),
        max_abs,
        worst_lane,
    }
}

/// Energy and efficiency of lane `l`; true when any differs beyond the
/// tolerances (listed as tolerated when `rounded` shows it ill-conditioned).
fn check_values(
    l: usize,
    c: &LaneMetrics,
    g: &LaneMetrics,
    tol: &Tolerances,
    rounded: &BTreeMap<usize, LaneMetrics>,
    lines: &mut Lines,
) -> bool {
    let checks = [
        tol.energy
            .check("energy kWh", l, g.energy_kwh, c.energy_kwh),
        tol.efficiency
            .check("η_DE", l, g.eta_drivetrain(), c.eta_drivetrain()),
        tol.efficiency
            .check("η_TE", l, g.eta_tractive(), c.eta_tractive()),
    ];
    let mismatches: Vec<Mismatch> = checks.into_iter().filter_map(|r| r.err()).collect();
    if mismatches.is_empty() {
        return false;
    }
    let ill = rounded.get(&l).filter(|r| {
        !tol.energy.allows(r.energy_kwh, c.energy_kwh)
            || !tol
                .efficiency
                .allows(r.eta_drivetrain(), c.eta_drivetrain())
            || !tol.efficiency.allows(r.eta_tractive(), c.eta_tractive())
    });
    match ill {
        Some(r) => lines.tolerated.extend(mismatches.iter().map(|m| {
            format!(
                "{m}: ill-conditioned, the CPU with f32-rounded demand gives energy {} kWh, η_DE {}",
                r.energy_kwh,
                r.eta_drivetrain()
            )
        })),
        None => lines
            .failures
            .extend(mismatches.iter().map(|m| m.to_string())),
    }
    true
}

enum Feasible {
    Agree,
    NearThreshold,
    Differ,
}

/// Feasibility of lane `l` on both backends; a difference is tolerated near a threshold.
fn check_feasibility(
    l: usize,
    c: &LaneMetrics,
    g: &LaneMetrics,
    feas: &Feasibility,
    tol: &Tolerances,
    lines: &mut Lines,
) -> Feasible {
    let (fc, fg) = (lane_feasible(c, feas), lane_feasible(g, feas));
    if fc == fg {
        return Feasible::Agree;
    }
    let line = format!(
        "lane {l} feasible CPU {fc} GPU {fg}: full throttle {:.3} / {:.3} s, stalled {:.3} / {:.3} s, completed {} / {}",
        c.full_throttle_s, g.full_throttle_s, c.stall_s, g.stall_s, c.completed, g.completed
    );
    if c.completed == g.completed && near_threshold(c, g, feas, tol.threshold_margin_s) {
        lines.tolerated.push(format!(
            "{line} (within {} s of a threshold)",
            tol.threshold_margin_s
        ));
        Feasible::NearThreshold
    } else {
        lines.failures.push(line);
        Feasible::Differ
    }
}

type FrontComparison = (usize, usize, bool, Vec<String>, Vec<String>);

/// A candidate's metrics on every cycle, (CPU, GPU) each.
type Covered = (usize, Vec<(LaneMetrics, LaneMetrics)>);

/// (candidate, feasible, [kWh/h, kW]) on one backend.
type FrontPoint = (usize, bool, [f64; 2]);

/// Fronts of the fully covered candidates on (mix kWh/h, installed kW).
fn compare_fronts(
    job: &LaneBatch,
    lanes: &[usize],
    cpu: &[LaneMetrics],
    gpu: &[LaneMetrics],
    cycles: &[CycleInfo],
    tol: &Tolerances,
    excused: &BTreeSet<usize>,
) -> Option<FrontComparison> {
    let n_cycles = job.cycles.len();
    if cycles.len() != n_cycles || n_cycles == 0 {
        return None;
    }
    let full = fully_covered(job, lanes, cpu, gpu);
    if full.is_empty() {
        return None;
    }
    let feas = Feasibility::from_sim(&job.sim);
    let pc = front_points(job, &full, cycles, &feas, |p| p.0);
    let pg = front_points(job, &full, cycles, &feas, |p| p.1);
    let (fc, fg) = (front(&pc), front(&pg));
    let mut lines = Lines::default();
    for &c in fc.difference(&fg) {
        judge_front_only(c, "CPU", &pg, tol, excused, &mut lines);
    }
    for &c in fg.difference(&fc) {
        judge_front_only(c, "GPU", &pc, tol, excused, &mut lines);
    }
    Some((
        fc.len(),
        fg.len(),
        fc == fg,
        lines.tolerated,
        lines.failures,
    ))
}

/// The candidates all of whose cycles are among the lanes, in candidate order.
fn fully_covered(
    job: &LaneBatch,
    lanes: &[usize],
    cpu: &[LaneMetrics],
    gpu: &[LaneMetrics],
) -> Vec<Covered> {
    let n_cycles = job.cycles.len();
    let mut per: BTreeMap<usize, Vec<Option<(LaneMetrics, LaneMetrics)>>> = BTreeMap::new();
    for ((&l, c), g) in lanes.iter().zip(cpu).zip(gpu) {
        let (ci, yi) = job.lane(l);
        per.entry(ci).or_insert_with(|| vec![None; n_cycles])[yi] = Some((*c, *g));
    }
    per.into_iter()
        .filter_map(|(ci, v)| v.into_iter().collect::<Option<Vec<_>>>().map(|v| (ci, v)))
        .collect()
}

fn front_points(
    job: &LaneBatch,
    full: &[Covered],
    cycles: &[CycleInfo],
    feas: &Feasibility,
    pick: fn(&(LaneMetrics, LaneMetrics)) -> LaneMetrics,
) -> Vec<FrontPoint> {
    full.iter()
        .map(|(ci, v)| {
            let m: Vec<LaneMetrics> = v.iter().map(pick).collect();
            let (ok, _) = crate::report::feasibility(&m, cycles, feas);
            let mix = crate::report::mix(&m, cycles, job.sim.battery_kwh);
            (
                *ci,
                ok,
                [
                    mix.energy_kwh_per_h,
                    job.candidates[*ci].installed_power_kw(),
                ],
            )
        })
        .collect()
}

/// The feasible points of rank 0.
fn front(pts: &[FrontPoint]) -> BTreeSet<usize> {
    let feasible: Vec<&FrontPoint> = pts.iter().filter(|p| p.1).collect();
    let obj: Vec<Vec<f64>> = feasible.iter().map(|p| p.2.to_vec()).collect();
    let (rank, _) = crate::pareto::rank_and_crowding(&obj);
    feasible
        .iter()
        .zip(rank)
        .filter(|(_, r)| *r == 0)
        .map(|(p, _)| p.0)
        .collect()
}

/// c on `on` only: tolerated when no feasible candidate of `other` beats it by a margin.
fn judge_front_only(
    c: usize,
    on: &str,
    other: &[FrontPoint],
    tol: &Tolerances,
    excused: &BTreeSet<usize>,
    lines: &mut Lines,
) {
    let me = other
        .iter()
        .find(|p| p.0 == c)
        .expect("candidate in both sets");
    let beaten_by = other.iter().find(|p| {
        p.0 != c && p.1 && p.2[0] < me.2[0] * (1.0 - tol.pareto_tie_rel) && p.2[1] <= me.2[1]
    });
    let line = format!(
        "candidate {c} on the {on} Pareto front only (mix {:.6} kWh/h, {} kW)",
        me.2[0], me.2[1]
    );
    if excused.contains(&c) {
        lines
            .tolerated
            .push(format!("{line}: its feasibility differed near a threshold"));
    } else if !me.1 {
        lines
            .failures
            .push(format!("{line}: infeasible on the other backend"));
    } else if let Some(b) = beaten_by {
        lines.failures.push(format!(
            "{line}: candidate {} beats it by more than {} % ({:.6} kWh/h)",
            b.0,
            100.0 * tol.pareto_tie_rel,
            b.2[0]
        ));
    } else {
        lines.tolerated.push(format!(
            "{line}: a near-tie within {} %",
            100.0 * tol.pareto_tie_rel
        ));
    }
}

type Stratum = (Topology, MachineType, MachineType, u32);

fn stratum(c: &Candidate) -> Stratum {
    (c.topology, c.machine_front, c.machine_rear, c.gears)
}

/// Candidate indices for a check of about `max_lanes` lanes (every cycle of each
/// candidate): one of every topology × machine × gear count first, then the
/// corners of each stratum's power and gear-step ranges, then a seeded random
/// fill. `None` takes them all. Sorted ascending.
pub fn sample_candidates(
    candidates: &[Candidate],
    n_cycles: usize,
    max_lanes: Option<usize>,
    seed: u64,
) -> Vec<usize> {
    let Some(max_lanes) = max_lanes else {
        return (0..candidates.len()).collect();
    };
    let want = max_lanes
        .div_ceil(n_cycles.max(1))
        .max(1)
        .min(candidates.len());
    let mut strata: BTreeMap<Stratum, Vec<usize>> = BTreeMap::new();
    for (i, c) in candidates.iter().enumerate() {
        strata.entry(stratum(c)).or_default().push(i);
    }
    // corners of each stratum: every varied dimension at its min or max
    let dims = Candidate::design_variables;
    let mut corners: Vec<Vec<usize>> = Vec::new();
    for members in strata.values() {
        let mut lo = [f64::INFINITY; 8];
        let mut hi = [f64::NEG_INFINITY; 8];
        for &i in members {
            for (k, v) in dims(&candidates[i]).into_iter().enumerate() {
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
            }
        }
        corners.push(
            members
                .iter()
                .copied()
                .filter(|&i| {
                    dims(&candidates[i])
                        .into_iter()
                        .enumerate()
                        .all(|(k, v)| v == lo[k] || v == hi[k])
                })
                .collect(),
        );
    }
    let mut chosen: Vec<usize> = Vec::new();
    let mut seen = BTreeSet::new();
    let mut take = |i: usize, chosen: &mut Vec<usize>| {
        if chosen.len() < want && seen.insert(i) {
            chosen.push(i);
        }
    };
    // round-robin over the strata's corners so every stratum is in before any repeats
    let longest = corners.iter().map(Vec::len).max().unwrap_or(0);
    for k in 0..longest {
        for c in &corners {
            if let Some(&i) = c.get(k) {
                take(i, &mut chosen);
            }
        }
    }
    let mut rng = SplitMix64::new(seed);
    while chosen.len() < want {
        let i = rng.below(candidates.len() as u64) as usize;
        take(i, &mut chosen);
    }
    chosen.sort_unstable();
    chosen
}

/// Lanes of the given candidates: every cycle of each (l = candidate·n_cycles + cycle).
pub fn lanes_of(candidates: &[usize], n_cycles: usize) -> Vec<usize> {
    candidates
        .iter()
        .flat_map(|&c| (0..n_cycles).map(move |y| c * n_cycles + y))
        .collect()
}

/// One line: lanes, energy differences, verdict.
pub fn summary_line(r: &CheckReport) -> String {
    let mut s = String::new();
    let e = &r.stats[0];
    let _ = write!(
        s,
        "{} lanes: energy median rel {:.2e}, max rel {:.2e}; {}",
        r.lanes,
        e.median_rel,
        e.max_rel,
        if r.passed() { "passed" } else { "FAILED" }
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::{enumerate, SpaceConfig};

    #[test]
    fn tolerance_has_relative_and_absolute_parts_and_names_the_lane() {
        let t = Tolerance {
            rel: 1e-3,
            abs: 0.01,
        };
        // 0.01 + 1e-3·100 = 0.11
        assert!(t.allows(100.11, 100.0));
        assert!(!t.allows(100.12, 100.0));
        assert!(t.allows(f64::NAN, f64::NAN));
        assert!(!t.allows(f64::NAN, 1.0));
        let e = t
            .check("energy kWh", 42, 100.5, 100.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("lane 42")
                && e.contains("100.5")
                && e.contains("100")
                && e.contains("5.000e-1"),
            "{e}"
        );
    }

    #[test]
    fn relative_difference_by_hand() {
        assert_eq!(relative(1.01, 1.0), 0.010000000000000009);
        assert_eq!(relative(0.0, 0.0), 0.0);
        assert_eq!(relative(1.0, 0.0), f64::INFINITY);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
    }

    #[test]
    fn splitmix64_sequence_is_fixed() {
        // reference values of splitmix64 from seed 0 (Vigna's splitmix64.c)
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        let mut r = SplitMix64::new(7);
        assert!((0..1000).all(|_| r.below(10) < 10));
    }

    #[test]
    fn sample_covers_every_stratum_and_its_corners() {
        let cands = enumerate(&SpaceConfig::default());
        let s = sample_candidates(&cands, 5, Some(200), 1);
        assert_eq!(s.len(), 40); // 200 lanes / 5 cycles
        let strata: BTreeSet<Stratum> = s.iter().map(|&i| stratum(&cands[i])).collect();
        // AI and CM × psm, im × 1, 2 gears
        assert_eq!(strata.len(), 8);
        // both ends of the central power range and of the gear step are in
        let cm2: Vec<&Candidate> = s
            .iter()
            .map(|&i| &cands[i])
            .filter(|c| c.topology == Topology::CentralMotor && c.gears == 2)
            .collect();
        for (p, g) in [(70.0, 1.0), (220.0, 3.0), (70.0, 3.0), (220.0, 1.0)] {
            assert!(
                cm2.iter()
                    .any(|c| c.power_central_kw == p && c.gear_step == g),
                "corner {p} kW, step {g}"
            );
        }
        // the same seed gives the same sample; --all gives all
        assert_eq!(s, sample_candidates(&cands, 5, Some(200), 1));
        assert_eq!(sample_candidates(&cands, 5, None, 1).len(), cands.len());
        assert_eq!(lanes_of(&[2, 5], 3), vec![6, 7, 8, 15, 16, 17]);
    }
}
