//! Results and tables (docs/model.md §7, §8): feasibility of a candidate, the
//! reference-mix metrics, Pareto rank and crowding over the feasible
//! candidates, the best design per topology × gear count, and the CSV files
//! `sweep.csv`, `pareto.csv`, `best.csv` with a `README.md` explaining them.
//!
//! Reference mix (weights wᵢ = time shareᵢ / Σ time shares):
//!   kWh/h_mix = Σ wᵢ·kWh/hᵢ,  runtime = battery / kWh/h_mix,
//!   η_DE,mix = Σ wᵢ·wheelᵢ/tᵢ / Σ wᵢ·tractionᵢ/tᵢ,
//!   η_TE,mix = Σ wᵢ·productiveᵢ/tᵢ / Σ wᵢ·wheelᵢ/tᵢ,  η_PDE,mix = η_DE,mix·η_TE,mix
//! (efficiencies are ratios of time-share-weighted mean powers),
//!   throttle_mix = Σ wᵢ·mean throttleᵢ (the mix hour's mean throttle: what
//!   the design has in reserve is 100 % − it; a default objective).

pub mod html;
pub mod trace;

use crate::error::{Error, Result};
use crate::model::metrics::LaneMetrics;
use crate::params::SimParams;
use crate::space::{Candidate, Topology};
use std::cmp::Ordering;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;

/// What the report needs to know of one cycle (built from `cycle::Demand`).
#[derive(Debug, Clone, PartialEq)]
pub struct CycleInfo {
    /// Operation key, used as the column prefix.
    pub name: String,
    pub width_m: Option<f64>,
    pub time_share: f64,
}

impl CycleInfo {
    pub fn from_demand(d: &crate::cycle::Demand) -> Self {
        Self {
            name: d.name.clone(),
            width_m: d.width_m,
            time_share: d.time_share,
        }
    }
}

/// Feasibility thresholds per cycle (docs/model.md §7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feasibility {
    pub max_full_throttle_s: f64,
    pub max_stall_s: f64,
}

impl Feasibility {
    pub fn from_sim(sim: &SimParams) -> Self {
        Self {
            max_full_throttle_s: sim.max_full_throttle_s,
            max_stall_s: sim.max_stall_s,
        }
    }

    /// How far a lane's full-throttle or stall time, whichever is nearer,
    /// lies from its threshold (s).
    pub fn threshold_distance_s(&self, m: &LaneMetrics) -> f64 {
        (m.full_throttle_s - self.max_full_throttle_s)
            .abs()
            .min((m.stall_s - self.max_stall_s).abs())
    }
}

/// Feasible when every cycle completed with full-throttle and stalled time at
/// or below the thresholds; otherwise the reasons, joined by "; ", e.g.
/// "transport: full throttle 35.2 s > 10 s".
pub fn feasibility(
    per_cycle: &[LaneMetrics],
    cycles: &[CycleInfo],
    f: &Feasibility,
) -> (bool, String) {
    assert_eq!(per_cycle.len(), cycles.len(), "one LaneMetrics per cycle");
    let mut reasons = Vec::new();
    for (m, c) in per_cycle.iter().zip(cycles) {
        if m.full_throttle_s.is_nan() || m.full_throttle_s > f.max_full_throttle_s {
            reasons.push(format!(
                "{}: full throttle {} s > {} s",
                c.name,
                over(m.full_throttle_s, f.max_full_throttle_s),
                f.max_full_throttle_s
            ));
        }
        if m.stall_s.is_nan() || m.stall_s > f.max_stall_s {
            reasons.push(format!(
                "{}: stalled {} s > {} s",
                c.name,
                over(m.stall_s, f.max_stall_s),
                f.max_stall_s
            ));
        }
        if !m.completed {
            // Stopped by the time limit, or abandoned after stalling too long.
            reasons.push(format!(
                "{}: did not finish ({:.1} m)",
                c.name, m.distance_m
            ));
        }
    }
    (reasons.is_empty(), reasons.join("; "))
}

/// A value above its threshold with one decimal, or all its digits where one
/// decimal would not show it above (10.04 > 10 is not written "10.0 > 10").
fn over(value: f64, threshold: f64) -> String {
    let short = format!("{value:.1}");
    if short.parse::<f64>().is_ok_and(|v| v > threshold) {
        short
    } else {
        format!("{value}")
    }
}

/// Reference-mix aggregate of one candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MixMetrics {
    pub energy_kwh_per_h: f64,
    /// Operating hours on the battery at the mix consumption.
    pub runtime_h: f64,
    pub eta_drivetrain: f64,
    pub eta_tractive: f64,
    pub eta_power_delivery: f64,
    /// Hectares per hour of the mix: Σ wᵢ·(worked area / time)ᵢ over the
    /// operations with a width (transport works none).
    pub area_ha_per_h: f64,
    /// Mix energy per mix hectare, energy_kwh_per_h / area_ha_per_h.
    pub kwh_per_ha: f64,
    /// Mean driver throttle over the mix hour, Σ wᵢ·mean throttleᵢ, %.
    pub mean_throttle_pct: f64,
}

/// The reference mix weighted by time share (normalised by the sum of the
/// shares). A zero sum of shares gives NaN everywhere.
pub fn mix(per_cycle: &[LaneMetrics], cycles: &[CycleInfo], battery_kwh: f64) -> MixMetrics {
    assert_eq!(per_cycle.len(), cycles.len(), "one LaneMetrics per cycle");
    let total: f64 = cycles.iter().map(|c| c.time_share).sum();
    let (mut kwh_h, mut wheel, mut traction, mut productive) = (0.0, 0.0, 0.0, 0.0);
    let (mut ha_h, mut throttle) = (0.0, 0.0);
    for (m, c) in per_cycle.iter().zip(cycles) {
        let w = c.time_share / total;
        if w == 0.0 {
            continue; // a cycle outside the mix adds nothing, even when its time is 0
        }
        let h = m.time_s / 3600.0;
        kwh_h += w * m.energy_kwh / h;
        wheel += w * m.wheel_kwh / h;
        traction += w * m.traction_kwh / h;
        productive += w * m.productive_kwh / h;
        throttle += w * m.mean_throttle_pct;
        if let Some(width) = c.width_m {
            ha_h += w * m.distance_m * width / 1e4 / h;
        }
    }
    let eta_drivetrain = wheel / traction;
    let eta_tractive = productive / wheel;
    MixMetrics {
        energy_kwh_per_h: kwh_h,
        runtime_h: battery_kwh / kwh_h,
        eta_drivetrain,
        eta_tractive,
        eta_power_delivery: eta_drivetrain * eta_tractive,
        area_ha_per_h: ha_h,
        kwh_per_ha: kwh_h / ha_h,
        mean_throttle_pct: throttle,
    }
}

/// One simulated candidate: its metrics on every cycle, in the cycles' order.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateResult {
    pub candidate: Candidate,
    /// The cycles' target speed multiple it ran at (`[space] speed_factors`).
    pub speed_factor: f64,
    pub per_cycle: Vec<LaneMetrics>,
}

pub use crate::objectives::Objective;

/// One row of the result table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub candidate: Candidate,
    pub speed_factor: f64,
    pub per_cycle: Vec<LaneMetrics>,
    pub feasible: bool,
    /// Empty when feasible.
    pub infeasible_reason: String,
    pub mix: MixMetrics,
    /// Pareto rank among the feasible candidates; None when infeasible.
    pub pareto_rank: Option<usize>,
    pub crowding: Option<f64>,
}

/// The whole result: rows in candidate-id order.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub cycles: Vec<CycleInfo>,
    pub rows: Vec<Row>,
    pub feasibility: Feasibility,
    pub battery_kwh: f64,
    pub objectives: Vec<Objective>,
    /// Some row is a hybrid / ran at a speed factor ≠ 1 (cached: every record asks).
    pub hybrid_rows: bool,
    pub speed_rows: bool,
    /// Normalised hypervolume of the feasible designs on the objectives
    /// (`objectives::normalised_hypervolume`); None when none is feasible.
    pub hypervolume: Option<f64>,
    /// Index into `rows` of the best feasible design (lowest mix energy, then
    /// lowest installed power, then lowest id) of every topology × gear count
    /// present; None where no design of that group is feasible.
    pub best: BTreeMap<(Topology, u32), Option<usize>>,
    /// Per row, its values in `objectives`' columns (empty when infeasible):
    /// what the ranking used, kept for the plots.
    pub objective_values: Vec<Vec<f64>>,
}

/// `build_table_with` on the default objectives (mix kWh/h and mix mean
/// throttle, both minimised).
pub fn build_table(results: Vec<CandidateResult>, cycles: &[CycleInfo], sim: &SimParams) -> Table {
    build_table_with(results, cycles, sim, &Objective::defaults())
        .expect("the default objectives are columns of every table")
}

/// Feasibility, mix, Pareto rank and crowding (over the feasible candidates,
/// on `objectives`, sweep.csv columns read back from their exact text) and
/// the best design per topology × gear count. An objective that is not a
/// numeric column is refused.
pub fn build_table_with(
    mut results: Vec<CandidateResult>,
    cycles: &[CycleInfo],
    sim: &SimParams,
    objectives: &[Objective],
) -> Result<Table> {
    results.sort_by(|a, b| {
        a.candidate
            .id
            .cmp(&b.candidate.id)
            .then(a.speed_factor.total_cmp(&b.speed_factor))
    });
    let feas = Feasibility::from_sim(sim);
    let rows: Vec<Row> = results
        .into_iter()
        .map(|r| {
            let (feasible, infeasible_reason) = feasibility(&r.per_cycle, cycles, &feas);
            let mix = mix(&r.per_cycle, cycles, sim.battery_kwh);
            Row {
                candidate: r.candidate,
                speed_factor: r.speed_factor,
                per_cycle: r.per_cycle,
                feasible,
                infeasible_reason,
                mix,
                pareto_rank: None,
                crowding: None,
            }
        })
        .collect();

    let hybrids = rows.iter().any(|r| r.candidate.topology.is_hybrid());
    let speeds = rows.iter().any(|r| r.speed_factor != 1.0);
    let columns =
        crate::objectives::resolve(objectives, &header_for(cycles, hybrids, speeds), "config")?;
    let mut table = Table {
        cycles: cycles.to_vec(),
        rows,
        feasibility: feas,
        battery_kwh: sim.battery_kwh,
        objectives: objectives.to_vec(),
        hybrid_rows: hybrids,
        speed_rows: speeds,
        hypervolume: None,
        best: BTreeMap::new(),
        objective_values: Vec::new(),
    };
    let feasible: Vec<usize> = (0..table.rows.len())
        .filter(|&i| table.rows[i].feasible)
        .collect();
    let feasible_rows: Vec<&Row> = feasible.iter().map(|&i| &table.rows[i]).collect();
    let values = table.values(&feasible_rows, &columns);
    let points: Vec<Vec<f64>> = values
        .iter()
        .map(|values| crate::objectives::ranked(objectives, values))
        .collect();
    table.objective_values = vec![Vec::new(); table.rows.len()];
    for (&i, v) in feasible.iter().zip(values) {
        table.objective_values[i] = v;
    }
    table.hypervolume = crate::objectives::normalised_hypervolume(&points);
    let Table { rows, best, .. } = &mut table;
    let (rank, crowd) = crate::pareto::rank_and_crowding(&points);
    for (k, &i) in feasible.iter().enumerate() {
        rows[i].pareto_rank = Some(rank[k]);
        rows[i].crowding = Some(crowd[k]);
    }

    for (i, r) in rows.iter().enumerate() {
        let slot = best
            .entry((r.candidate.topology, r.candidate.gears))
            .or_insert(None);
        if r.feasible && slot.is_none_or(|b| better_design(r, &rows[b]) == Ordering::Less) {
            *slot = Some(i);
        }
    }
    Ok(table)
}

/// The order of `best`: lower mix energy, then lower installed power, then id.
pub fn better_design(a: &Row, b: &Row) -> Ordering {
    a.mix
        .energy_kwh_per_h
        .total_cmp(&b.mix.energy_kwh_per_h)
        .then(
            a.candidate
                .installed_power_kw()
                .total_cmp(&b.candidate.installed_power_kw()),
        )
        .then(a.candidate.id.cmp(&b.candidate.id))
}

impl Table {
    /// Rows of the first feasible front, best first in the first objective
    /// (then the next ones, then id): along a two-objective front, from one
    /// end to the other.
    pub fn front(&self) -> Vec<&Row> {
        let mut f: Vec<(&Row, Vec<f64>)> = self
            .rows
            .iter()
            .zip(&self.objective_values)
            .filter(|(r, _)| r.pareto_rank == Some(0))
            .map(|(r, v)| (r, crate::objectives::ranked(&self.objectives, v)))
            .collect();
        f.sort_by(|a, b| {
            let by_objectives = a.1.iter().zip(&b.1).map(|(x, y)| x.total_cmp(y));
            by_objectives
                .fold(Ordering::Equal, Ordering::then)
                .then(a.0.candidate.id.cmp(&b.0.candidate.id))
        });
        f.into_iter().map(|(r, _)| r).collect()
    }

    /// The header of every CSV file.
    pub fn header(&self) -> Vec<String> {
        header_for(&self.cycles, self.has_hybrids(), self.has_speed_factors())
    }

    /// Whether some row ran at a speed factor other than 1: then the CSVs
    /// carry the speed columns.
    pub fn has_speed_factors(&self) -> bool {
        self.speed_rows
    }

    /// Whether some row is a hybrid: then the CSVs carry the hybrid columns.
    pub fn has_hybrids(&self) -> bool {
        self.hybrid_rows
    }

    /// The given columns of each row as numbers, as sweep.csv gives them
    /// (NaN where a field is empty or not a number); rows in parallel.
    pub fn values(&self, rows: &[&Row], columns: &[usize]) -> Vec<Vec<f64>> {
        use rayon::prelude::*;
        rows.par_iter()
            .with_min_len(256)
            .map(|r| {
                let cells = self.cells(r);
                columns.iter().map(|&k| cells[k].number()).collect()
            })
            .collect()
    }

    /// A row as its CSV fields (the header's order).
    pub fn record(&self, r: &Row) -> Vec<String> {
        self.cells(r).iter().map(Cell::to_csv).collect()
    }

    /// A row's typed values (the header's order): what the CSV writer
    /// formats and a caller in memory (the Python package) takes as is.
    pub fn cells(&self, r: &Row) -> Vec<Cell> {
        let c = &r.candidate;
        let mut v = vec![
            Cell::Int(c.id as i64),
            Cell::Text(c.topology.to_string()),
            Cell::Text(c.machine_front.to_string()),
            Cell::Text(c.machine_rear.to_string()),
            Cell::Int(i64::from(c.gears)),
            Cell::Float(c.power_front_kw),
            Cell::Float(c.power_rear_kw),
            Cell::Float(c.power_central_kw),
            Cell::Float(c.power_wheel_kw),
            Cell::Float(c.gear_step),
            Cell::Float(c.installed_power_kw()),
            Cell::Bool(r.feasible),
            Cell::Text(r.infeasible_reason.clone()),
            Cell::Float(r.mix.energy_kwh_per_h),
            Cell::Float(r.mix.runtime_h),
            Cell::Float(r.mix.eta_drivetrain),
            Cell::Float(r.mix.eta_tractive),
            Cell::Float(r.mix.eta_power_delivery),
            Cell::Float(r.mix.mean_throttle_pct),
            r.pareto_rank.map_or(Cell::Empty, |x| Cell::Int(x as i64)),
            r.crowding.map_or(Cell::Empty, Cell::Float),
        ];
        let hybrids = self.has_hybrids();
        if hybrids {
            v.extend([
                Cell::Float(c.power_engine_kw),
                Cell::Float(c.power_generator_kw),
                Cell::Float(c.battery_kwh),
            ]);
        }
        if self.has_speed_factors() {
            v.extend([
                Cell::Float(r.speed_factor),
                Cell::Float(r.mix.area_ha_per_h),
                Cell::Float(r.mix.kwh_per_ha),
            ]);
        }
        for (m, cy) in r.per_cycle.iter().zip(&self.cycles) {
            v.extend(cycle_cells(m, cy, self.battery_kwh, hybrids));
        }
        v
    }
}

/// One cycle's columns of a row (the header's `<cycle>_…` columns, the
/// hybrid ones when `hybrids`), `battery_kwh` for the runtime.
pub fn cycle_cells(m: &LaneMetrics, cy: &CycleInfo, battery_kwh: f64, hybrids: bool) -> Vec<Cell> {
    let mut v = Vec::with_capacity(CYCLE_COLUMNS.len() + 26);
    v.extend([
        Cell::Float(m.energy_kwh),
        m.kwh_per_ha(cy.width_m).map_or(Cell::Empty, Cell::Float),
        Cell::Float(m.kwh_per_h()),
        Cell::Float(m.eta_drivetrain()),
        Cell::Float(m.eta_tractive()),
        Cell::Float(m.eta_power_delivery()),
        Cell::Float(battery_kwh / m.kwh_per_h()),
        Cell::Float(m.mean_throttle_pct),
        Cell::Float(m.full_throttle_s),
        Cell::Float(m.stall_s),
        Cell::Float(m.regen_kwh),
        Cell::Float(m.pto_kwh),
        Cell::Float(m.rms_speed_error_kmh),
        Cell::Float(m.mean_slip[0]),
        Cell::Float(m.mean_slip[1]),
        Cell::Float(m.mean_slip[2]),
        Cell::Float(m.mean_slip[3]),
        Cell::Float(m.slip_control_s),
        Cell::Float(m.slip_control_kwh),
        Cell::Float(m.traction_kwh),
        Cell::Float(m.aux_kwh),
        Cell::Float(m.friction_brake_kwh),
        Cell::Float(m.wheel_kwh),
        Cell::Float(m.productive_kwh),
        Cell::Float(m.time_s),
        Cell::Float(m.distance_m),
        Cell::Int(m.envelope_clamps as i64),
        Cell::Bool(m.completed),
    ]);
    if hybrids {
        v.extend(m.hybrid.fields().iter().map(|(_, x)| Cell::Float(*x)));
    }
    v
}

/// The names of [`cycle_cells`]' columns (without the cycle's prefix).
pub fn cycle_column_names(hybrids: bool) -> Vec<&'static str> {
    let mut v: Vec<&'static str> = CYCLE_COLUMNS.iter().map(|(s, _)| *s).collect();
    if hybrids {
        v.extend(
            crate::model::metrics::HybridMetrics::default()
                .fields()
                .iter()
                .map(|(s, _)| *s),
        );
    }
    v
}

/// The hypervolume of the feasible designs, with what it means.
pub fn hypervolume_line(t: &Table) -> String {
    let labels: Vec<String> = t.objectives.iter().map(Objective::label).collect();
    match t.hypervolume {
        Some(hv) => format!(
            "hypervolume {hv:.6} on ({}): the share of [0, {r}]^{m} that the front dominates, each objective \
             normalised to [0, 1] over the feasible designs (0 the best), reference point {r} in each",
            labels.join(", "),
            r = crate::objectives::HV_REFERENCE,
            m = t.objectives.len()
        ),
        None => "hypervolume: no feasible design".into(),
    }
}

/// The CSV header of a table over these cycles, with the hybrid columns when
/// some design is a hybrid (known before any lane runs).
pub fn header_for(cycles: &[CycleInfo], hybrids: bool, speeds: bool) -> Vec<String> {
    let mut h: Vec<String> = CANDIDATE_COLUMNS
        .iter()
        .map(|(c, _)| c.to_string())
        .collect();
    if hybrids {
        h.extend(HYBRID_CANDIDATE_COLUMNS.iter().map(|(c, _)| c.to_string()));
    }
    if speeds {
        h.extend(SPEED_COLUMNS.iter().map(|(c, _)| c.to_string()));
    }
    let per_cycle = cycle_column_names(hybrids);
    for c in cycles {
        h.extend(per_cycle.iter().map(|s| format!("{}_{s}", c.name)));
    }
    h
}

/// Rust's f64 Display: shortest text that parses back to the same value;
/// ∞ is written `inf`, NaN `NaN`.
fn num(x: f64) -> String {
    format!("{x}")
}

/// One value of a result table: the CSV writes it as text, a caller in memory
/// takes it typed (an empty field is `Empty`).
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    Int(i64),
    Float(f64),
    Bool(bool),
    Text(String),
    Empty,
}

impl Cell {
    /// As the CSV writes it (floats in Rust's shortest round-trip form).
    pub fn to_csv(&self) -> String {
        match self {
            Cell::Int(x) => x.to_string(),
            Cell::Float(x) => num(*x),
            Cell::Bool(x) => x.to_string(),
            Cell::Text(x) => x.clone(),
            Cell::Empty => String::new(),
        }
    }
    /// The value as a number; NaN for text, booleans and empty fields (as
    /// the CSV field would parse).
    pub fn number(&self) -> f64 {
        match self {
            Cell::Int(x) => *x as f64,
            Cell::Float(x) => *x,
            _ => f64::NAN,
        }
    }
}

/// Candidate and mix columns with their meaning (the README lists them).
pub const CANDIDATE_COLUMNS: [(&str, &str); 21] = [
    ("candidate_id", "index of the design in the enumeration of the design space (0..N)"),
    ("topology", "axle_individual (one motor per axle), central_motor (one motor, transfer case) or four_wheel_individual (one motor and reducer per wheel)"),
    ("machine_front", "front motor type, psm or im (central_motor, four_wheel_individual: the one machine type)"),
    ("machine_rear", "rear motor type, psm or im (central_motor, four_wheel_individual: the one machine type)"),
    ("gears", "gear count, 1 or 2 (axle_individual: rear axle only; the front is single-speed; four_wheel_individual: 1)"),
    ("power_front_kw", "rated power of the front motor, kW (axle_individual only, else 0)"),
    ("power_rear_kw", "rated power of the rear motor, kW (axle_individual only, else 0)"),
    ("power_central_kw", "rated power of the central motor, kW (central_motor only, else 0)"),
    ("power_wheel_kw", "rated power of each of the four wheel motors, kW (four_wheel_individual only, else 0)"),
    ("gear_step", "i_1/i_2 of two-gear designs; 1 for single-speed designs"),
    ("installed_power_kw", "sum of the traction motors' rated powers, kW"),
    ("feasible", "true when every cycle completed with full-throttle and stalled time within the thresholds"),
    ("infeasible_reason", "why not, per cycle, joined by '; ' (empty when feasible)"),
    ("mix_energy_kwh_per_h", "reference-mix battery energy per operating hour, Σ wᵢ·kWh/hᵢ with wᵢ the normalised time shares, kWh/h"),
    ("mix_runtime_h", "operating hours on the battery at the mix consumption, h"),
    ("mix_eta_drivetrain", "η_DE of the mix: Σ wᵢ·wheel powerᵢ / Σ wᵢ·battery traction powerᵢ (mean powers)"),
    ("mix_eta_tractive", "η_TE of the mix: Σ wᵢ·productive powerᵢ / Σ wᵢ·wheel powerᵢ (mean powers)"),
    ("mix_eta_power_delivery", "η_PDE of the mix = mix_eta_drivetrain · mix_eta_tractive"),
    ("mix_mean_throttle_pct", "mean driver throttle over the mix hour, Σ wᵢ·<cycle>_mean_throttle_pctᵢ, %: how hard the design works; 100 − it is its reserve"),
    ("pareto_rank", "non-dominated front among the feasible candidates, 0 = Pareto front (empty when infeasible)"),
    ("crowding", "NSGA-II crowding distance within its front, normalised by the front's range; inf at the extremes (empty when infeasible)"),
];

/// Candidate columns of a space with hybrids, after [`CANDIDATE_COLUMNS`].
pub const HYBRID_CANDIDATE_COLUMNS: [(&str, &str); 3] = [
    ("power_engine_kw", "hybrids: the diesel's rated power, kW (0 for battery-electric designs; the traction motor is power_central_kw)"),
    ("power_generator_kw", "hybrids: the generator's rated power, kW"),
    ("battery_kwh", "hybrids: nominal energy of the Shepherd pack, kWh"),
];

/// Columns of a sweep with speed factors, after the hybrid candidate columns.
pub const SPEED_COLUMNS: [(&str, &str); 3] = [
    ("speed_factor", "the cycles' target speed multiple this row ran at (`[space] speed_factors`; draft and PTO scaled, README \"Speed factors\")"),
    ("mix_area_ha_per_h", "area capacity of the mix: Σ wᵢ·(distance × width / time)ᵢ over the operations with a width, ha per mix hour"),
    ("mix_kwh_per_ha", "mix energy per mix hectare, mix_energy_kwh_per_h / mix_area_ha_per_h, kWh/ha"),
];

/// Per-cycle hybrid column suffixes with their meaning (after [`CYCLE_COLUMNS`] of each cycle).
pub const HYBRID_CYCLE_COLUMNS: [(&str, &str); 26] = [
    ("fuel_kg", "hybrids: fuel burnt, kg"),
    ("fuel_kwh", "hybrids: fuel energy at its lower heating value, kWh"),
    ("fuel_l_per_h", "hybrids: fuel per hour, L/h"),
    ("engine_kwh", "hybrids: engine shaft energy, kWh"),
    ("generator_kwh", "hybrids: generator energy into the bus (net), kWh"),
    ("ring_kwh", "power split: engine energy through the ring to the output shaft, kWh"),
    ("planetary_loss_kwh", "power split: energy the planetary set dissipates, kWh"),
    ("battery_out_kwh", "hybrids: pack terminal energy out (discharging), kWh"),
    ("battery_in_kwh", "hybrids: pack terminal energy in (charging), kWh"),
    ("battery_chem_kwh", "hybrids: energy taken from the cells' EMF, ∫E_ocv·i dt (the SOC correction of energy_kwh), kWh"),
    ("battery_loss_kwh", "hybrids: pack resistive loss ∫R·i² dt, kWh"),
    ("soc_initial", "hybrids: SOC at the start of the cycle"),
    ("soc_final", "hybrids: SOC at the end of the cycle"),
    ("motor_in_kwh", "hybrids: traction motor energy in (electric motoring + mechanical generating), kWh"),
    ("motor_out_kwh", "hybrids: traction motor energy out (mechanical motoring + electric generating), kWh"),
    ("motor_recovered_kwh", "hybrids: electric energy the motor gave back generating, kWh"),
    ("motor_loss_kwh", "hybrids: motor_in − motor_out, kWh"),
    ("motor_mean_efficiency", "hybrids: motor_out / motor_in"),
    ("motor_electric_kwh", "hybrids: net electric energy into the traction motor, kWh"),
    ("generator_loss_kwh", "hybrids: generator loss, mechanical in − electric out, kWh"),
    ("transmission_loss_kwh", "hybrids: mechanical loss from the motor's shaft and the ring to the wheels, kWh"),
    ("unserved_kwh", "hybrids: bus demand the pack could not meet (such steps count as full throttle), kWh"),
    ("dumped_kwh", "hybrids: surplus the pack could not take, kWh"),
    ("battery_mode_s", "hybrids: time in the supervisor's battery mode (engine off), s"),
    ("hybrid_mode_s", "hybrids: time in hybrid mode (engine at P_d,opt), s"),
    ("max_mode_s", "hybrids: time in max mode (engine up to full power), s"),
];

/// Per-cycle column suffixes with their meaning; columns are `<cycle>_<suffix>`.
pub const CYCLE_COLUMNS: [(&str, &str); 28] = [
    ("energy_kwh", "net battery energy ∫P_bat dt over the cycle, kWh"),
    ("kwh_per_ha", "battery energy per worked hectare (distance × implement width), kWh/ha; empty where the operation has no width"),
    ("kwh_per_h", "battery energy per hour, kWh/h"),
    ("eta_drivetrain", "η_DE = ∫T_wheel·ω dt / ∫P_bat,traction dt"),
    ("eta_tractive", "η_TE = ∫(F_draft + F_slope + F_acc + F_air)·v dt / ∫T_wheel·ω dt"),
    ("eta_power_delivery", "η_PDE = η_TE·η_DE"),
    ("runtime_h", "operating hours on the battery doing only this operation, h"),
    ("mean_throttle_pct", "mean driver throttle, %"),
    ("full_throttle_s", "time at full throttle, s"),
    ("stall_s", "time stalled (v < v_min while v_target > v_min), s"),
    ("regen_kwh", "energy returned to the battery by regenerative braking, kWh"),
    ("pto_kwh", "battery energy of the PTO drive, kWh"),
    ("rms_speed_error_kmh", "RMS of target minus actual speed, km/h"),
    ("mean_slip_fl", "mean slip of the front left wheel (fraction)"),
    ("mean_slip_fr", "mean slip of the front right wheel (fraction)"),
    ("mean_slip_rl", "mean slip of the rear left wheel (fraction)"),
    ("mean_slip_rr", "mean slip of the rear right wheel (fraction)"),
    ("slip_control_s", "time the slip controller reduced some unit's torque, s (0 when it is off)"),
    ("slip_control_kwh", "tractive work the slip controller gave up, ∫ΔF·v dt, kWh"),
    ("traction_kwh", "battery energy of the traction drive, net of regeneration, kWh"),
    ("aux_kwh", "battery energy of the electric auxiliaries, kWh"),
    ("friction_brake_kwh", "energy dissipated in the friction brakes, kWh"),
    ("wheel_kwh", "∫T_drive,wheel·ω dt over the driven axles, kWh"),
    ("productive_kwh", "∫(F_draft + F_slope + F_acc + F_air)·v dt, kWh"),
    ("time_s", "simulated time, s"),
    ("distance_m", "simulated distance, m"),
    ("envelope_clamps", "steps in which a map lookup clamped torque to the motor envelope"),
    ("completed", "true when the lane reached the end of the cycle within the time limit"),
];

/// Writes `sweep.csv`, `pareto.csv`, `best.csv`, `pareto.svg`,
/// `efficiency.svg`, `report.html` and `README.md` into `out_dir`, each
/// atomically (report.html without the config text).
pub fn write_outputs(table: &Table, out_dir: &Path) -> Result<()> {
    write_outputs_with(table, out_dir, None)
}

/// The result files of a run or a merge, as [`write_outputs_with`] writes
/// them (the output set, the manifest's file list and the tests read this).
pub const RESULT_FILES: [&str; 7] = [
    "sweep.csv",
    "pareto.csv",
    "best.csv",
    "pareto.svg",
    "efficiency.svg",
    "report.html",
    "README.md",
];

/// `write_outputs` with the effective config shown in report.html; writes
/// [`RESULT_FILES`].
pub fn write_outputs_with(table: &Table, out_dir: &Path, config_toml: Option<&str>) -> Result<()> {
    let mut names = BTreeSet::new();
    for c in &table.cycles {
        if c.name.is_empty() || !names.insert(c.name.as_str()) {
            return Err(Error::input(
                out_dir.join("sweep.csv"),
                0,
                "cycle name",
                &c.name,
                "cycle names must be non-empty and distinct: they prefix the per-cycle columns",
            ));
        }
    }
    let all: Vec<&Row> = table.rows.iter().collect();
    let [sweep, pareto, best_csv, pareto_svg, efficiency_svg, report, readme_md] = RESULT_FILES;
    write_csv(table, &out_dir.join(sweep), &all)?;
    write_csv(table, &out_dir.join(pareto), &table.front())?;
    let best: Vec<&Row> = table
        .best
        .values()
        .flatten()
        .map(|&i| &table.rows[i])
        .collect();
    write_csv(table, &out_dir.join(best_csv), &best)?;
    let write = |name: &str, text: &str| {
        crate::io::write_atomic(&out_dir.join(name), |w| w.write_all(text.as_bytes()))
    };
    let svg = html::pareto_svg(table);
    write(pareto_svg, &svg)?;
    let eff = html::efficiency_svg(table);
    write(efficiency_svg, &eff)?;
    write(
        report,
        &html::report_html_with(table, config_toml, &svg, &eff),
    )?;
    write(readme_md, &readme(table))
}

/// Rows a batch of [`write_csv`] formats in parallel before writing them.
const CSV_BATCH_ROWS: usize = 4096;

fn write_csv(table: &Table, path: &Path, rows: &[&Row]) -> Result<()> {
    use rayon::prelude::*;
    crate::io::write_atomic(path, |w| {
        let mut csv = csv::Writer::from_writer(&mut *w);
        csv.write_record(table.header())?;
        csv.flush()?;
        drop(csv);
        // Each piece is what one writer would emit for its rows: the same bytes.
        for batch in rows.chunks(CSV_BATCH_ROWS) {
            let pieces: Vec<Vec<u8>> = batch
                .par_chunks(256)
                .map(|part| {
                    let mut csv = csv::Writer::from_writer(Vec::new());
                    for r in part {
                        csv.write_record(table.record(r))?;
                    }
                    csv.into_inner().map_err(|e| e.into_error())
                })
                .collect::<std::io::Result<_>>()?;
            for p in pieces {
                w.write_all(&p)?;
            }
        }
        Ok(())
    })
}

fn readme(t: &Table) -> String {
    let mut s = String::new();
    let objectives: Vec<String> = t.objectives.iter().map(Objective::label).collect();
    let _ = writeln!(s, "# Sweep results\n");
    let _ = writeln!(
        s,
        "- `sweep.csv`: one row per candidate ({} rows).\n\
         - `pareto.csv`: the Pareto front (pareto_rank 0) of the feasible candidates, sorted by the first \
         objective (best first; ties by the next ones, then candidate_id).\n\
         - `best.csv`: per topology × gear count, the feasible design with the lowest mix_energy_kwh_per_h \
         (ties: lower installed power, then lower id); a group with no feasible design has no row.\n\
         - `pareto.svg`: every feasible design at (second objective, first objective), coloured by \
         topology and gear count and marked by machine type (PSM a dot, IM an open square, a mixed \
         front/rear pair a triangle), with the Pareto front as a line (ringed on more than two objectives).\n\
         - `efficiency.svg`: η_DE and η_TE per cycle and for the mix of each best design.\n\
         - `report.html`: one self-contained page (offline) with the best designs, the front, both plots, \
         the objectives and hypervolume, the effective configuration and the program version.\n\
         - `manifest.toml`: provenance — program version and commit, SHA-256 of the effective \
         configuration (`config.toml`, after defaults), the design space, every cycle and map, the \
         time step, backend and adapter, threads, start and end time, command line, and the rows and \
         SHA-256 of every file here.\n",
        t.rows.len()
    );
    let _ = writeln!(
        s,
        "The Pareto front is taken over the feasible candidates on ({}) (config `[objectives]`; a maximised \
         column is ranked as its negative).\n",
        objectives.join(", ")
    );
    let _ = writeln!(s, "{}\n", hypervolume_line(t));
    let _ = writeln!(
        s,
        "A candidate is feasible when, in every cycle, the lane completed, full-throttle time ≤ {} s and stalled time ≤ {} s. \
         Runtimes are on a {} kWh battery.\n",
        t.feasibility.max_full_throttle_s, t.feasibility.max_stall_s, t.battery_kwh
    );
    let _ = writeln!(
        s,
        "Numbers are written with the shortest digits that read back to the same f64; `inf` is infinity, \
         `NaN` a ratio with a zero denominator, an empty cell a value that does not apply.\n"
    );
    let _ = writeln!(s, "## Cycles (reference mix)\n");
    let _ = writeln!(
        s,
        "| cycle | implement width (m) | time share |\n|---|---|---|"
    );
    for c in &t.cycles {
        let w = c
            .width_m
            .map(|w| w.to_string())
            .unwrap_or_else(|| "none".into());
        let _ = writeln!(s, "| {} | {} | {} |", c.name, w, c.time_share);
    }
    let _ = writeln!(s, "\n## Columns\n\n| column | meaning |\n|---|---|");
    for (c, m) in CANDIDATE_COLUMNS {
        let _ = writeln!(s, "| `{c}` | {m} |");
    }
    if t.has_hybrids() {
        for (c, m) in HYBRID_CANDIDATE_COLUMNS {
            let _ = writeln!(s, "| `{c}` | {m} |");
        }
    }
    if t.has_speed_factors() {
        for (c, m) in SPEED_COLUMNS {
            let _ = writeln!(s, "| `{c}` | {m} |");
        }
    }
    let _ = writeln!(s, "\nThen, for every cycle `<cycle>` above, in that order:\n\n| column | meaning |\n|---|---|");
    for (c, m) in CYCLE_COLUMNS {
        let _ = writeln!(s, "| `<cycle>_{c}` | {m} |");
    }
    if t.has_hybrids() {
        for (c, m) in HYBRID_CYCLE_COLUMNS {
            let _ = writeln!(s, "| `<cycle>_{c}` | {m} |");
        }
        let _ = writeln!(s, "\nFor hybrids `energy_kwh` is the SOC-corrected total energy: fuel (LHV) + ∫E_ocv·i dt.");
    }
    s
}

/// How far a full-throttle or stall time may sit from its value at a zero
/// step, per second of step: 17·dt, 0.34 s at 20 ms (BENCHMARKS.md, "Step
/// size by convergence": over the whole default space such a time moves by up
/// to 0.17 s from 10 to 20 ms, and the error is first order in the step).
pub const TIME_UNCERTAINTY_PER_STEP: f64 = 17.0;

/// The designs whose feasibility the step could decide: a full-throttle or
/// stall time on some cycle within the step's uncertainty of its threshold.
/// None when there are none.
pub fn near_threshold_line(table: &Table, dt_s: f64) -> Option<String> {
    let band = TIME_UNCERTAINTY_PER_STEP * dt_s;
    let f = &table.feasibility;
    let near_cycle = |r: &Row| {
        r.per_cycle
            .iter()
            .position(|m| f.threshold_distance_s(m) <= band)
    };
    let rows: Vec<(&Row, usize)> = table
        .rows
        .iter()
        .filter_map(|r| near_cycle(r).map(|y| (r, y)))
        .collect();
    let &(first, y) = rows.first()?;
    let feasible = rows.iter().filter(|(r, _)| r.feasible).count();
    Some(format!(
        "{} designs ({feasible} feasible) have a full-throttle or stall time within {band:.2} s \
         of its threshold, what the step of {dt_s} s may move it by: confirm them at the paper's \
         step, e.g. `simulate --id {} --cycle {} --dt 0.001`",
        rows.len(),
        first.candidate.id,
        table.cycles.get(y).map_or("", |c| c.name.as_str())
    ))
}

/// Feasible/infeasible counts with the most common reasons, and the best
/// design per topology × gears, as an aligned text table.
pub fn summary(table: &Table, battery_kwh: f64) -> String {
    let mut s = String::new();
    let n = table.rows.len();
    let feasible = table.rows.iter().filter(|r| r.feasible).count();
    let _ = writeln!(
        s,
        "{n} candidates: {feasible} feasible, {} infeasible",
        n - feasible
    );
    for (k, c) in common_reasons(table).iter().take(5) {
        let _ = writeln!(s, "  {c:>7} × {k}");
    }
    let _ = writeln!(s, "{}", hypervolume_line(table));
    let _ = writeln!(
        s,
        "\nbest design per topology × gears (lowest mix energy among feasible):"
    );
    let header = [
        "topology",
        "gears",
        "id",
        "machines",
        "power_kw",
        "step",
        "mix_kwh_per_h",
        "eta_DE",
        "eta_TE",
        "eta_PDE",
        "runtime_h",
    ];
    let mut lines: Vec<Vec<String>> = vec![header.iter().map(|h| h.to_string()).collect()];
    for (&(topo, gears), best) in &table.best {
        lines.push(match *best {
            Some(i) => best_line(topo, gears, &table.rows[i], battery_kwh),
            None => vec![
                topo.to_string(),
                gears.to_string(),
                "no feasible design".into(),
            ],
        });
    }
    write_aligned(&mut s, &lines, header.len());
    s
}

/// Each "<cycle>: <quantity>" of the infeasible rows (once per candidate,
/// without the values), the most common first.
fn common_reasons(table: &Table) -> Vec<(String, usize)> {
    let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
    for r in table.rows.iter().filter(|r| !r.feasible) {
        let kinds: BTreeSet<String> = r.infeasible_reason.split("; ").map(reason_kind).collect();
        for k in kinds {
            *reasons.entry(k).or_insert(0) += 1;
        }
    }
    let mut reasons: Vec<(String, usize)> = reasons.into_iter().collect();
    reasons.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    reasons
}

/// The summary's line of the best design `r` of (topo, gears).
fn best_line(topo: Topology, gears: u32, r: &Row, battery_kwh: f64) -> Vec<String> {
    let c = &r.candidate;
    let (machines, power) = match topo {
        Topology::AxleIndividual => (
            format!("{}/{}", c.machine_front, c.machine_rear),
            format!("{}+{}", c.power_front_kw, c.power_rear_kw),
        ),
        Topology::CentralMotor => (c.machine_front.to_string(), c.power_central_kw.to_string()),
        Topology::FourWheelIndividual => (
            c.machine_front.to_string(),
            format!("4x{}", c.power_wheel_kw),
        ),
        _ => (
            c.machine_front.to_string(),
            format!(
                "m{}/e{}/g{}/b{}kWh",
                c.power_central_kw, c.power_engine_kw, c.power_generator_kw, c.battery_kwh
            ),
        ),
    };
    vec![
        topo.to_string(),
        gears.to_string(),
        c.id.to_string(),
        machines,
        power,
        format!("{:.1}", c.gear_step),
        format!("{:.3}", r.mix.energy_kwh_per_h),
        format!("{:.4}", r.mix.eta_drivetrain),
        format!("{:.4}", r.mix.eta_tractive),
        format!("{:.4}", r.mix.eta_power_delivery),
        format!("{:.2}", battery_kwh / r.mix.energy_kwh_per_h),
    ]
}

/// The lines in columns of `n` cells (text left, numbers right); a shorter
/// line's last cell runs on unpadded.
fn write_aligned(s: &mut String, lines: &[Vec<String>], n: usize) {
    let widths: Vec<usize> = (0..n)
        .map(|k| {
            lines
                .iter()
                .filter(|l| l.len() == n)
                .map(|l| l[k].chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    for l in lines {
        let cells: Vec<String> = l
            .iter()
            .enumerate()
            .map(|(k, cell)| {
                if l.len() < n && k == l.len() - 1 {
                    cell.clone()
                } else if k < 2 || k == 3 {
                    format!("{cell:<w$}", w = widths[k])
                } else {
                    format!("{cell:>w$}", w = widths[k])
                }
            })
            .collect();
        let _ = writeln!(s, "  {}", cells.join("  ").trim_end());
    }
}

/// "transport: full throttle 35.2 s > 10 s" → "transport: full throttle".
pub(crate) fn reason_kind(reason: &str) -> String {
    match reason.split_once(": ") {
        Some((cycle, what)) => {
            let end = what
                .find(|c: char| c.is_ascii_digit())
                .unwrap_or(what.len());
            format!("{cycle}: {}", what[..end].trim_end_matches([' ', '(']))
        }
        None => reason.to_string(),
    }
}

#[cfg(test)]
mod hybrid_column_tests {
    #[test]
    fn hybrid_columns_are_documented_in_field_order() {
        let names: Vec<&str> = crate::model::metrics::HybridMetrics::default()
            .fields()
            .iter()
            .map(|f| f.0)
            .collect();
        let doc: Vec<&str> = super::HYBRID_CYCLE_COLUMNS.iter().map(|c| c.0).collect();
        assert_eq!(names, doc);
    }
}
