//! The method paper's published results (Götz et al. 2025: Table 3, the
//! runtimes and PTO shares of its text, the PTO drive, Fig. 9) next to this
//! model's figures for the same designs: the `paper` command and
//! `docs/paper-comparison.md` (issue 13; tests/paper.rs fails when the
//! committed table is stale).
//!
//! Designs: the paper's optimum (AI, IM 60 + 85 kW, 2 gears, step 1.6), its
//! oversized example of Fig. 9 (CM 220 kW, 2 gears, step 3; the figure does not
//! name the machine type, IM is taken as in the optimum) and the best design per
//! topology × gears of a reduced grid ([`reduced_space`], part of the table), so
//! that the comparison runs in seconds.

use crate::cycle::synth::OpSpec;
use crate::maps::MachineType;
use crate::model::drivetrain::PtoDrive;
use crate::model::metrics::LaneMetrics;
use crate::report::{self, CycleInfo, MixMetrics, Row, Table};
use crate::space::{enumerate, Candidate, PowerRange, SpaceConfig, StepRange, Topology};
use crate::sweep::prepare::pto_mean_efficiency;
use crate::sweep::{collect_results, Inputs, Prepared};
use std::collections::BTreeMap;
use std::fmt::Write;

/// Published per-operation figures for the paper's optimal design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpTarget {
    pub key: &'static str,
    /// Table 3, kWh/ha (field operations).
    pub kwh_per_ha: Option<f64>,
    /// Table 3, kWh/km (transport).
    pub kwh_per_km: Option<f64>,
    /// Operating hours on the 100 kWh battery (text).
    pub runtime_h: Option<f64>,
    /// PTO share of the operation's battery energy (text).
    pub pto_share: Option<f64>,
}

pub const TILLAGE: OpTarget = OpTarget {
    key: "tillage",
    kwh_per_ha: Some(26.66),
    kwh_per_km: None,
    runtime_h: Some(1.4),
    pto_share: None,
};
pub const FERTILIZING: OpTarget = OpTarget {
    key: "fertilizing",
    kwh_per_ha: Some(0.53),
    kwh_per_km: None,
    runtime_h: Some(7.5),
    pto_share: None,
};
pub const SEEDING: OpTarget = OpTarget {
    key: "seed_drill",
    kwh_per_ha: Some(29.67),
    kwh_per_km: None,
    runtime_h: Some(2.4),
    pto_share: Some(0.38),
};
pub const MOWING: OpTarget = OpTarget {
    key: "mowing",
    kwh_per_ha: Some(4.00),
    kwh_per_km: None,
    runtime_h: None,
    pto_share: Some(0.54),
};
pub const TRANSPORT: OpTarget = OpTarget {
    key: "transport",
    kwh_per_ha: None,
    kwh_per_km: Some(2.88),
    runtime_h: None,
    pto_share: None,
};

/// Tillage: mean slip and tractive efficiency of the paper's design.
pub const TILLAGE_SLIP: f64 = 0.054;
pub const TILLAGE_TE: f64 = 0.77;
/// Reference mix of the paper's design: runtime and drivetrain efficiency.
pub const MIX_RUNTIME_H: f64 = 1.9;
pub const MIX_ETA_DE: f64 = 0.833;
/// The PTO drive: one PSM for all cycles, its size and mean efficiency.
pub const PTO_MACHINE: MachineType = MachineType::Psm;
pub const PTO_KW: f64 = 80.0;
pub const PTO_ETA: f64 = 0.76;
/// Fig. 9: the oversized CM and the efficient one it is compared with.
pub const OVERSIZED_ETA_DE: f64 = 0.716;
pub const BEST_CM_ETA_DE: f64 = 0.82;
/// The fertilizer's width in Table A2 (Table 1, used by the cycle: 15 m).
pub const FERTILIZER_WIDTH_A2_M: f64 = 25.0;
/// Relative tolerance on energies and runtimes, absolute on shares, slip and efficiencies.
pub const REL_TOL: f64 = 0.10;
pub const ABS_TOL: f64 = 0.03;

/// Worked area of a field cycle spec, ha (0 for transport).
pub fn area_ha(spec: &OpSpec) -> f64 {
    spec.distance_m * spec.width_m.unwrap_or(0.0) / 1e4
}

fn design(
    topology: Topology,
    m: MachineType,
    front: f64,
    rear: f64,
    central: f64,
    step: f64,
) -> Candidate {
    Candidate {
        id: usize::MAX,
        topology,
        machine_front: m,
        machine_rear: m,
        gears: 2,
        power_front_kw: front,
        power_rear_kw: rear,
        power_central_kw: central,
        power_wheel_kw: 0.0,
        gear_step: step,
        power_engine_kw: 0.0,
        power_generator_kw: 0.0,
        battery_kwh: 0.0,
    }
}

/// The paper's optimum: AI, IM 60 kW front / 85 kW rear, 2 gears, step 1.6.
pub fn paper_design() -> Candidate {
    design(
        Topology::AxleIndividual,
        MachineType::Im,
        60.0,
        85.0,
        0.0,
        1.6,
    )
}

/// Fig. 9's oversized example: CM 220 kW, 2 gears, step 3 (IM).
pub fn oversized_cm() -> Candidate {
    design(
        Topology::CentralMotor,
        MachineType::Im,
        0.0,
        0.0,
        220.0,
        3.0,
    )
}

/// The reduced grid the "best per topology × gears" rows come from: Table 2's
/// levels on coarser steps that still contain the paper's design (736 designs).
pub fn reduced_space() -> SpaceConfig {
    SpaceConfig {
        topologies: vec![Topology::AxleIndividual, Topology::CentralMotor],
        machine_types: vec![MachineType::Psm, MachineType::Im],
        mixed_axle_machines: false,
        gears: vec![1, 2],
        ai_rear_kw: PowerRange {
            min_kw: 55.0,
            max_kw: 145.0,
            step_kw: 15.0,
        },
        ai_front_kw: PowerRange {
            min_kw: 30.0,
            max_kw: 90.0,
            step_kw: 15.0,
        },
        central_kw: PowerRange {
            min_kw: 70.0,
            max_kw: 220.0,
            step_kw: 15.0,
        },
        gear_step: StepRange {
            min: 1.0,
            max: 2.8,
            step: 0.3,
        },
        ..SpaceConfig::default()
    }
}

/// How a row is judged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tolerance {
    /// |model/paper − 1| ≤ this.
    Relative(f64),
    /// |model − paper| ≤ this (shares, slip, efficiencies as fractions).
    Absolute(f64),
}

/// One published number and the model's.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    pub quantity: String,
    pub unit: &'static str,
    pub paper: f64,
    pub model: f64,
    /// Shown as percent (shares, slip, efficiencies).
    pub percent: bool,
    pub tolerance: Tolerance,
    /// Note numbers explaining the row.
    pub notes: Vec<usize>,
    /// One of the calibration targets of issue 13 (must be within its tolerance).
    pub target: bool,
}

/// The rows the cycles were calibrated to (by the start of their quantity).
pub const CALIBRATION_TARGETS: [&str; 10] = [
    "tillage: energy per area",
    "tillage: runtime",
    "tillage: mean slip",
    "tillage: tractive efficiency",
    "seed_drill: energy per area",
    "seed_drill: PTO share",
    "mowing: energy per area",
    "mowing: PTO share",
    "transport: energy per km",
    "PTO drive: rated power",
];

impl Line {
    pub fn within(&self) -> bool {
        match self.tolerance {
            Tolerance::Relative(r) => (self.model / self.paper - 1.0).abs() <= r,
            Tolerance::Absolute(a) => (self.model - self.paper).abs() <= a + 1e-12,
        }
    }
}

/// The best design of one topology × gear count on the reduced grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Best {
    pub topology: Topology,
    pub gears: u32,
    pub design: Option<(Candidate, MixMetrics)>,
    pub feasible: usize,
    pub total: usize,
}

/// Table A6: the mean throttle (%) of the paper's optimum of each topology ×
/// gears (columns [`A6_GROUPS`]) per cycle.
pub const TABLE_A6: [(&str, [f64; 4]); 5] = [
    ("tillage", [66.1, 56.5, 65.9, 49.4]),
    ("fertilizing", [14.7, 13.2, 14.8, 12.0]),
    ("seed_drill", [34.0, 27.5, 34.4, 24.8]),
    ("mowing", [12.2, 10.1, 12.0, 9.2]),
    ("transport", [64.4, 66.6, 63.9, 66.9]),
];
/// Table A6's columns: AI1, AI2, CM1, CM2.
pub const A6_GROUPS: [(Topology, u32); 4] = [
    (Topology::AxleIndividual, 1),
    (Topology::AxleIndividual, 2),
    (Topology::CentralMotor, 1),
    (Topology::CentralMotor, 2),
];
/// The AI2 column is the paper's design: within ± this many points, or a note.
pub const A6_TOL_POINTS: f64 = 5.0;

/// One cycle of Table A6 against the model.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrottleRow {
    pub cycle: String,
    /// Table A6, per [`A6_GROUPS`] column, %.
    pub paper: [f64; 4],
    /// The model's paper design (AI2), %.
    pub design: f64,
    /// The model's best design of each group on the reduced grid, %.
    pub best: [Option<f64>; 4],
    pub notes: Vec<usize>,
}

impl ThrottleRow {
    pub fn within(&self) -> bool {
        (self.design - self.paper[1]).abs() <= A6_TOL_POINTS
    }
}

/// Where the paper's design stands among the reduced grid's feasible designs.
#[derive(Debug, Clone, PartialEq)]
pub struct Rank {
    /// 1-based, by mix energy; None when the design is infeasible here.
    pub rank: Option<usize>,
    pub feasible: usize,
    /// Its mix energy over the best feasible design's, − 1.
    pub gap: f64,
    pub infeasible_reason: String,
}

/// A machine type's best feasible AI 2-gear design: its mix kWh/h and its
/// drivetrain efficiency per cycle.
pub type MachineBest = (MachineType, Candidate, f64, Vec<(String, f64)>);

/// The measured causes of the model's optimum (docs/paper-comparison.md,
/// "Why this model's optimum differs from the paper's").
#[derive(Debug, Clone, PartialEq)]
pub struct Causes {
    /// Mix energy per 10 kW of installed power along the paper's family (AI,
    /// 2 gears, step 1.6) for each machine type: (type, % per 10 kW, designs).
    pub energy_per_10kw: Vec<(MachineType, f64, usize)>,
    /// Best feasible AI2 design of each machine type.
    pub by_machine: Vec<MachineBest>,
    /// Why the designs of the grid fail: (reason, designs), most frequent first.
    pub binding: Vec<(String, usize)>,
    /// The overall best design's largest full-throttle time and its cycle.
    pub best_margin: Option<(Candidate, String, f64)>,
}

/// Everything the comparison table shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub lines: Vec<Line>,
    pub best: Vec<Best>,
    pub throttle: Vec<ThrottleRow>,
    pub rank: Rank,
    pub causes: Causes,
    pub pto_machine: MachineType,
    pub pto_rated_kw: f64,
    pub pto_mean_efficiency: f64,
    /// The chosen PTO drive's mean efficiency per cycle with PTO work.
    pub pto_cycle_efficiency: Vec<(String, f64)>,
    pub dt_s: f64,
    pub battery_kwh: f64,
    pub grid_designs: usize,
}

fn per_cycle<'a>(
    cycles: &[CycleInfo],
    ms: &'a [LaneMetrics],
    key: &str,
) -> Option<(&'a LaneMetrics, Option<f64>)> {
    cycles
        .iter()
        .position(|c| c.name == key)
        .map(|i| (&ms[i], cycles[i].width_m))
}

fn mean_slip(m: &LaneMetrics) -> f64 {
    0.5 * (m.mean_slip_front() + m.mean_slip_rear())
}

/// Collects the rows; `target` follows [`CALIBRATION_TARGETS`].
struct Lines(Vec<Line>);

impl Lines {
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        quantity: String,
        unit: &'static str,
        paper: f64,
        model: f64,
        percent: bool,
        tolerance: Tolerance,
        notes: &[usize],
    ) {
        let target = CALIBRATION_TARGETS.iter().any(|t| quantity.starts_with(t));
        self.0.push(Line {
            quantity,
            unit,
            paper,
            model,
            percent,
            tolerance,
            notes: notes.to_vec(),
            target,
        })
    }
}

const REL: Tolerance = Tolerance::Relative(REL_TOL);
const ABS: Tolerance = Tolerance::Absolute(ABS_TOL);

/// Table 3 and the text's per-operation figures for the paper's design.
fn operation_lines(out: &mut Lines, cycles: &[CycleInfo], paper_m: &[LaneMetrics], battery: f64) {
    let runtime = |m: &LaneMetrics| battery / m.kwh_per_h();
    for t in [TILLAGE, FERTILIZING, SEEDING, MOWING, TRANSPORT] {
        let Some((m, width)) = per_cycle(cycles, paper_m, t.key) else {
            continue;
        };
        let (e_notes, r_notes): (&[usize], &[usize]) = match t.key {
            "tillage" => (&[2], &[2]),
            "fertilizing" => (&[3], &[3]),
            "seed_drill" => (&[4], &[4]),
            "transport" => (&[6], &[]),
            _ => (&[], &[]),
        };
        let key = t.key;
        if let (Some(p), Some(v)) = (t.kwh_per_ha, m.kwh_per_ha(width)) {
            let q = format!("{key}: energy per area (Table 3)");
            out.push(q, "kWh/ha", p, v, false, REL, e_notes);
        }
        if key == "fertilizing" {
            let v = m.energy_kwh / (m.distance_m * FERTILIZER_WIDTH_A2_M / 1e4);
            let q = "fertilizing: energy per area on Table A2's 25 m".to_string();
            out.push(
                q,
                "kWh/ha",
                t.kwh_per_ha.unwrap_or(f64::NAN),
                v,
                false,
                REL,
                &[3],
            );
        }
        if let Some(p) = t.kwh_per_km {
            let v = m.energy_kwh / (m.distance_m / 1e3);
            let q = format!("{key}: energy per km (Table 3)");
            out.push(q, "kWh/km", p, v, false, REL, e_notes);
        }
        if let Some(p) = t.runtime_h {
            let q = format!("{key}: runtime on {battery} kWh");
            out.push(q, "h", p, runtime(m), false, REL, r_notes);
        }
        if let Some(p) = t.pto_share {
            let q = format!("{key}: PTO share of the energy");
            out.push(q, "", p, m.pto_kwh / m.energy_kwh, true, ABS, &[5]);
        }
        if key == "tillage" {
            let q = "tillage: mean slip".to_string();
            out.push(q, "", TILLAGE_SLIP, mean_slip(m), true, ABS, &[]);
            let q = "tillage: tractive efficiency".to_string();
            out.push(q, "", TILLAGE_TE, m.eta_tractive(), true, ABS, &[]);
        }
    }
}

/// The mix, the PTO drive and Fig. 9's rows.
fn mix_and_pto_lines(
    out: &mut Lines,
    inputs: &Inputs,
    prepared: &Prepared,
    paper_mix: &MixMetrics,
    over_mix: &MixMetrics,
) {
    let battery = inputs.config.sim.battery_kwh;
    let q = format!("reference mix: runtime on {battery} kWh");
    out.push(q, "h", MIX_RUNTIME_H, paper_mix.runtime_h, false, REL, &[7]);
    let q = "reference mix: drivetrain efficiency".to_string();
    out.push(q, "", MIX_ETA_DE, paper_mix.eta_drivetrain, true, ABS, &[]);
    let chosen = prepared.pto_machine;
    let q = format!("PTO drive: rated power ({chosen} chosen, paper {PTO_MACHINE})");
    out.push(q, "kW", PTO_KW, prepared.pto_rated_kw, false, REL, &[8]);
    let q = format!("PTO drive: mean efficiency ({chosen} chosen)");
    out.push(
        q,
        "",
        PTO_ETA,
        prepared.pto_mean_efficiency,
        true,
        ABS,
        &[8],
    );
    for m in [MachineType::Psm, MachineType::Im] {
        if m != chosen {
            let other = PtoDrive::new(inputs.lib.machine(m), prepared.pto_rated_kw);
            let eta = pto_mean_efficiency(&other, &inputs.demands);
            let q = format!("PTO drive: mean efficiency of a {m} of the same size");
            out.push(q, "", PTO_ETA, eta, true, ABS, &[8]);
        }
    }
    let q = "Fig. 9: CM 220 kW, step 3: mix drivetrain efficiency".to_string();
    out.push(
        q,
        "",
        OVERSIZED_ETA_DE,
        over_mix.eta_drivetrain,
        true,
        ABS,
        &[9],
    );
}

/// The best feasible design of every topology × gears of the grid.
fn best_per_group(table: &Table) -> Vec<Best> {
    table
        .best
        .iter()
        .map(|(&(topology, gears), idx)| {
            let of: Vec<_> = table
                .rows
                .iter()
                .filter(|r| r.candidate.topology == topology && r.candidate.gears == gears)
                .collect();
            Best {
                topology,
                gears,
                design: idx.map(|i| (table.rows[i].candidate, table.rows[i].mix)),
                feasible: of.iter().filter(|r| r.feasible).count(),
                total: of.len(),
            }
        })
        .collect()
}

/// Table A6 against the paper's design and the grid's best of each group.
fn throttle_rows(cycles: &[CycleInfo], paper_m: &[LaneMetrics], table: &Table) -> Vec<ThrottleRow> {
    let best_row = |g: (Topology, u32)| table.best.get(&g).copied().flatten();
    TABLE_A6
        .iter()
        .filter_map(|&(key, paper)| {
            let i = cycles.iter().position(|c| c.name == key)?;
            let notes = match key {
                "tillage" => vec![10],
                "seed_drill" => vec![11],
                "transport" => vec![12],
                _ => vec![],
            };
            Some(ThrottleRow {
                cycle: key.to_string(),
                paper,
                design: paper_m[i].mean_throttle_pct,
                best: A6_GROUPS
                    .map(|g| best_row(g).map(|r| table.rows[r].per_cycle[i].mean_throttle_pct)),
                notes,
            })
        })
        .collect()
}

fn is_paper_design(c: &Candidate) -> bool {
    let p = paper_design();
    c.topology == p.topology
        && c.machine_front == p.machine_front
        && c.machine_rear == p.machine_rear
        && c.gears == p.gears
        && c.power_front_kw == p.power_front_kw
        && c.power_rear_kw == p.power_rear_kw
        && (c.gear_step - p.gear_step).abs() < 1e-9
}

/// Feasible rows by mix energy (then installed power, then id), as `best`.
fn feasible_by_energy(table: &Table) -> Vec<&Row> {
    let mut f: Vec<&Row> = table.rows.iter().filter(|r| r.feasible).collect();
    f.sort_by(|a, b| crate::report::better_design(a, b));
    f
}

fn paper_rank(table: &Table) -> Rank {
    let feasible = feasible_by_energy(table);
    let row = table.rows.iter().find(|r| is_paper_design(&r.candidate));
    let best = feasible
        .first()
        .map_or(f64::NAN, |r| r.mix.energy_kwh_per_h);
    Rank {
        rank: row.and_then(|r| {
            feasible
                .iter()
                .position(|f| f.candidate.id == r.candidate.id)
                .map(|i| i + 1)
        }),
        feasible: feasible.len(),
        gap: row.map_or(f64::NAN, |r| r.mix.energy_kwh_per_h / best - 1.0),
        infeasible_reason: row.map_or("not in the grid".into(), |r| r.infeasible_reason.clone()),
    }
}

/// Least-squares slope of y over x.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

fn causes(table: &Table) -> Causes {
    let p = paper_design();
    let family = |m: MachineType| {
        let rows: Vec<&Row> = table
            .rows
            .iter()
            .filter(|r| r.feasible && r.candidate.topology == p.topology && r.candidate.gears == 2)
            .filter(|r| {
                r.candidate.machine_front == m && (r.candidate.gear_step - 1.6).abs() < 1e-9
            })
            .collect();
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .map(|r| (r.candidate.installed_power_kw(), r.mix.energy_kwh_per_h))
            .collect();
        let mean = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
        (m, 100.0 * 10.0 * slope(&pts) / mean, pts.len())
    };
    let machines = [MachineType::Psm, MachineType::Im];
    let feasible = feasible_by_energy(table);
    let by_machine = machines
        .iter()
        .filter_map(|&m| {
            let r = feasible.iter().find(|r| {
                r.candidate.topology == p.topology
                    && r.candidate.gears == 2
                    && r.candidate.machine_front == m
            })?;
            let etas = (r.per_cycle.iter().zip(&table.cycles))
                .map(|(m, c)| (c.name.clone(), m.eta_drivetrain()))
                .collect();
            Some((m, r.candidate, r.mix.energy_kwh_per_h, etas))
        })
        .collect();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for r in table.rows.iter().filter(|r| !r.feasible) {
        for reason in r.infeasible_reason.split("; ") {
            *counts.entry(report::reason_kind(reason)).or_default() += 1;
        }
    }
    let mut binding: Vec<(String, usize)> = counts.into_iter().collect();
    binding.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let best_margin = feasible.first().map(|r| {
        let (i, m) = r
            .per_cycle
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.full_throttle_s.total_cmp(&b.1.full_throttle_s))
            .expect("a cycle");
        (r.candidate, table.cycles[i].name.clone(), m.full_throttle_s)
    });
    Causes {
        energy_per_10kw: machines
            .iter()
            .map(|&m| family(m))
            .filter(|f| f.2 > 1)
            .collect(),
        by_machine,
        binding,
        best_margin,
    }
}

/// Runs the designs (CPU, deterministic) and builds the rows.
pub fn compare(inputs: &Inputs) -> Comparison {
    let prepared = inputs.prepare();
    let cycles = inputs.cycle_infos();
    let sim = &inputs.config.sim;
    let battery = sim.battery_kwh;
    let named = [paper_design(), oversized_cm()];
    let job = inputs.job(&named, &prepared);
    let lanes: Vec<usize> = (0..job.n_lanes()).collect();
    let named_results = collect_results(&job, job.run_cpu(&lanes, &|_| {}));
    let (paper_m, over_m) = (&named_results[0].per_cycle, &named_results[1].per_cycle);

    let grid = enumerate(&reduced_space());
    let job = inputs.job(&grid, &prepared);
    let lanes: Vec<usize> = (0..job.n_lanes()).collect();
    let table = report::build_table(
        collect_results(&job, job.run_cpu(&lanes, &|_| {})),
        &cycles,
        sim,
    );

    let mut lines = Lines(Vec::new());
    operation_lines(&mut lines, &cycles, paper_m, battery);
    let paper_mix = report::mix(paper_m, &cycles, battery);
    let over_mix = report::mix(over_m, &cycles, battery);
    mix_and_pto_lines(&mut lines, inputs, &prepared, &paper_mix, &over_mix);
    let best = best_per_group(&table);
    let best_cm = best
        .iter()
        .filter(|b| b.topology == Topology::CentralMotor)
        .filter_map(|b| b.design)
        .min_by(|a, b| a.1.energy_kwh_per_h.total_cmp(&b.1.energy_kwh_per_h));
    if let Some((_, m)) = best_cm {
        let q = "Fig. 9: best CM (reduced grid): mix drivetrain efficiency".to_string();
        lines.push(q, "", BEST_CM_ETA_DE, m.eta_drivetrain, true, ABS, &[9]);
    }
    let pto = PtoDrive::new(
        inputs.lib.machine(prepared.pto_machine),
        prepared.pto_rated_kw,
    );
    Comparison {
        lines: lines.0,
        throttle: throttle_rows(&cycles, paper_m, &table),
        rank: paper_rank(&table),
        causes: causes(&table),
        best,
        pto_machine: prepared.pto_machine,
        pto_rated_kw: prepared.pto_rated_kw,
        pto_mean_efficiency: prepared.pto_mean_efficiency,
        pto_cycle_efficiency: inputs
            .demands
            .iter()
            .filter(|d| d.pto_torque_nm.iter().any(|&t| t > 0.0))
            .map(|d| {
                (
                    d.name.clone(),
                    pto_mean_efficiency(&pto, std::slice::from_ref(d)),
                )
            })
            .collect(),
        dt_s: sim.dt_s,
        battery_kwh: battery,
        grid_designs: grid.len(),
    }
}

fn fmt_value(v: f64, percent: bool, unit: &str) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if percent {
        format!("{:.1} %", 100.0 * v)
    } else if unit == "kWh/ha" && v < 2.0 {
        format!("{v:.3} {unit}")
    } else {
        format!("{v:.2} {unit}").trim_end().to_string()
    }
}

/// The notes: how each inconsistency of the paper was resolved.
pub const NOTES: [&str; 12] = [
    "Tolerances (issue 13): ±10 % on energies, runtimes and the PTO size; ±3 points on shares, slip and efficiencies; \
     ±5 points on Table A6's mean throttle. The cycles are calibrated stand-ins for the paper's recordings, since \
     published as the TUM Agricultural Load Cycles (doi 10.5281/zenodo.14619787; `paper --cycles` runs this comparison \
     on them; cycles/README.md, \"Calibration\"): only their loads (draft and its fluctuation, PTO power, the road's \
     grade) were solved for, never the model, the maps or the feasibility rule.",
    "Tillage: 26.66 kWh/ha (Table 3) and 1.4 h (text) disagree by 11 % (26.66 kWh/ha on 3 m at the cycle's pace is about \
     80 kW, 1.25 h). Rule: two figures less than 20 % apart are both met within ±10 %; the draft was solved for the \
     geometric mean of the two energies.",
    "Fertilizing: 0.53 kWh/ha on Table 1's 15 m is about 7.5 kW, 13 h on 100 kWh, not the 7.5 h of the text; on Table A2's \
     25 m the two agree (about 12.6 kW, 7.9 h). Rule: a figure two others confirm wins, so the runtime 7.5 h (with Table \
     A2's width) is the target. It is not reachable: the 6.38 t tractor alone, rolling on CI 700 kPa at 9.5 km/h with the \
     cycle's headland turns, takes more from the battery than 13.3 kW. The loads stay at the estimates (0.3 kN, 2.5 kW); \
     the rows stay outside and are not calibration targets. The one PTO drive sized for the seed drill's 80 kW also \
     runs the spreader's 2.5 kW at a few per cent of its rating, at a poor efficiency (the PTO line above), which adds to \
     the gap.",
    "Seed drill: 29.67 kWh/ha (Table 3) on 3 m at 6.8 km/h is about 60 kW, 1.6 h, not the 2.4 h of the text (58 % apart). \
     Rule: Table 3, the paper's table of results, wins over a runtime of its text that no other figure confirms; the \
     runtime row is outside and follows from the energy.",
    "PTO shares (text: seed drill 38 %, mowing 54 % of the operation's battery energy) are met with the PTO drive below; \
     the PTO power in work was solved for the share, the draft for the rest of the energy.",
    "Transport: 2.88 kWh/km at 28.7 km/h is about 83 kW from the battery, about 95 kW of the recorded tractor's engine. \
     The trailer (10.6 t, c_rr 0.02, docs/model.md §5) stays; the road climbs (mean grade solved for), with the engine held \
     at or below its 104 kW rating (the synthesizer's cap is 103 kW) in every sample. A steeper road cannot be climbed \
     at the mean speed of 28.7 km/h within that rating, so 2.88 kWh/km is met only within the tolerance.",
    "Reference mix: the paper's own per-operation figures, weighted by its time shares (45/12/10/15/18 %), give 62.5 kW \
     (1.60 h) from Table 3's energies and 57.8 kW (1.73 h) with the text's runtimes where it gives them, not 52.6 kW \
     (1.9 h); the mix runtime is no calibration target and follows from the operations.",
    "PTO drive (docs/model.md §3, as the paper sizes it): one drive for all cycles, rated for the largest PTO demand over all \
     cycles, machine type with the smaller PTO energy. The paper's 80 kW is its largest PTO demand: the seed drill's \
     power harrow digging in at the start of the first pass, while the tractor moves off (the only place where the \
     104 kW tractor has 80 kW to spare for its PTO). Mean efficiency = PTO shaft energy over PTO battery energy, all cycles. The \
     efficiency comes from the project's generated maps (never calibrated) at the PTO's part loads (2.5–25 kW of \
     80 kW in work): below the paper's 76 % for both machine types, an open difference.",
    "Fig. 9: the paper compares its oversized CM (220 kW, gear step 3, 71.6 %) with an efficient CM at 82 %; the model's \
     efficient CM is the best CM of the reduced grid. The figure does not give the machine type: IM, as the optimum.",
    "Table A6, tillage: the mean throttle follows the force in work over the drive's force at that speed \
     (throttle = F/F_max below base speed, where the disc harrow works), and the force in work is what Table 3's energy \
     fixes: at the lower edge of Table 3's band (24.1 kWh/ha, draft 18.5 kN) the paper's design is still at 62.0 % \
     (`SCAN_DRAFT=tillage:18.5,18.8,19.43 cargo run --release --example calibrate`). 56.5 % needs 10–15 % more \
     force capacity at the same force than this model's maps and ratios give, which no load can change. Rule: Table 3 (both \
     figures) wins; the row is outside.",
    "Table A6, seed drill: 29.67 kWh/ha with a 38 % PTO share fixes the traction force in work (the draft and the rolling \
     resistance on CI 450 kPa), at which the paper's design runs at 55 % throttle in gear 1 and 44 % over the cycle; \
     with 17 % less draft (27.5 kWh/ha, −7 %) it is at 39 % (`SCAN_DRAFT=seed_drill:11,12,13.2 cargo run --release --example \
     calibrate`). 27.5 % would need 60 % more force capacity. The text's runtime of 2.4 h (37 % less energy, note 4) agrees with Table A6, Table 3 with neither; Table 3 \
     stays the target (it is the paper's table of results), and both other figures are outside.",
    "Table A6, transport: on the road the drive runs above base speed, where the throttle is the power asked over the \
     power the motors have. The recorded tractor gives at most 104 kW × (1 − 0.137) × 0.85 = 76 kW at the wheels \
     (every sample within its rating, docs/model.md §5); the paper's 145 kW of motors give 139 kW there, so no recording \
     of that tractor can ask more than 55 % for long (this cycle: 51 %, the cruise at 56 %). 66.6 % would need a tractor \
     of about 125 kW. The trailer stays at 10.6 t: with Table 1's 13 t the recorded tractor cannot keep 28.7 km/h on a \
     road steep enough for 2.88 kWh/km (at most 2.57 kWh/km, at a mean grade of 0.95 %; `TRAILER_T=13 \
     SCAN_GRADES=0.008,0.0095,0.01 HILLS=0.0015,0.0005 cargo run --release --example calibrate`).",
];

impl Comparison {
    /// Table A6 against the model, and the rank of the paper's design.
    fn throttle_section(&self, s: &mut String) {
        let _ = writeln!(
            s,
            "\n## Mean throttle (Table A6)\n\n\
             The paper's Table A6 gives the mean throttle of its optimum of each topology × gears per cycle; its AI2 \
             column is the paper's design, the row to match (±{A6_TOL_POINTS} points, or a note). The other columns are \
             beside the model's best design of that group on the reduced grid (below), for information.\n"
        );
        let _ = writeln!(
            s,
            "| cycle | paper AI2 | paper's design | difference | within | notes | AI1 paper / best | CM1 paper / best | CM2 paper / best |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
        let cell = |p: f64, m: Option<f64>| match m {
            Some(m) => format!("{p:.1} / {m:.1} %"),
            None => format!("{p:.1} / – %"),
        };
        for r in &self.throttle {
            let notes: Vec<String> = r.notes.iter().map(|n| n.to_string()).collect();
            let _ = writeln!(
                s,
                "| {} | {:.1} % | {:.1} % | {:+.1} points | {} | {} | {} | {} | {} |",
                r.cycle,
                r.paper[1],
                r.design,
                r.design - r.paper[1],
                if r.within() { "yes" } else { "no" },
                notes.join(", "),
                cell(r.paper[0], r.best[0]),
                cell(r.paper[2], r.best[2]),
                cell(r.paper[3], r.best[3]),
            );
        }
        let k = &self.rank;
        let _ = match k.rank {
            Some(rank) => writeln!(
                s,
                "\nThe paper's design ranks {rank} of the {} feasible designs of the reduced grid by mix energy, \
                 {:+.1} % above the best.",
                k.feasible,
                100.0 * k.gap
            ),
            None => writeln!(
                s,
                "\nThe paper's design is not feasible on these cycles: {}.",
                k.infeasible_reason
            ),
        };
    }

    /// The best design per topology × gears of the reduced grid.
    fn best_section(&self, s: &mut String) {
        let _ = writeln!(
        s,
        "\n## Best design per topology × gears (reduced grid)\n\n\
         Lowest reference-mix energy among the feasible designs of a reduced grid of Table 2 \
         ({} designs: PSM and IM; AI front 30–90 kW and rear 55–145 kW in steps of 15 kW; CM 70–220 kW in \
         steps of 15 kW; 1 or 2 gears, gear step 1.0–2.8 in steps of 0.3; it contains the paper's design). \
         The paper's optimum over the full grid is its AI design above (mix η_DE 83.3 %).\n",
        self.grid_designs
    );
        let _ = writeln!(
            s,
            "| topology | gears | design | mix kWh/h | mix runtime | mix η_DE | feasible |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for b in &self.best {
            match &b.design {
                Some((c, m)) => {
                    let _ = writeln!(
                        s,
                        "| {} | {} | {} | {:.2} | {:.2} h | {:.1} % | {} of {} |",
                        b.topology,
                        b.gears,
                        c.describe(),
                        m.energy_kwh_per_h,
                        m.runtime_h,
                        100.0 * m.eta_drivetrain,
                        b.feasible,
                        b.total
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "| {} | {} | none feasible | – | – | – | 0 of {} |",
                        b.topology, b.gears, b.total
                    );
                }
            }
        }
    }

    /// The measured causes of the model's optimum.
    fn causes_section(&self, s: &mut String) {
        let c = &self.causes;
        let _ = writeln!(
            s,
            "\n## Why this model's optimum differs from the paper's\n\n\
             Measured on the reduced grid above, on the stand-in cycles (regenerated with this file).\n"
        );
        let slopes: Vec<String> = c
            .energy_per_10kw
            .iter()
            .map(|(m, pct, n)| format!("{m} {pct:+.2} % ({n} designs)"))
            .collect();
        let fails: Vec<String> = c.binding.iter().map(|(r, n)| format!("{r} {n}")).collect();
        let _ = writeln!(
            s,
            "- **Feasibility decides, not efficiency.** Along the paper's family (AI, 2 gears, step 1.6) the mix \
             energy changes per 10 kW of installed power by {} (least squares over the feasible designs): a larger \
             drive is not more efficient here, so the lowest-energy design is the smallest that passes the \
             feasibility rule. The grid's designs fail on (designs): {}.",
            slopes.join(", "),
            fails.join("; ")
        );
        if let Some((cand, cycle, t)) = &c.best_margin {
            let _ = writeln!(
                s,
                "- **The best design sits on that edge**: {} is at full throttle for {t:.1} s in {cycle} (the \
                 threshold is 10 s). The draft peaks of the disc harrow (docs/model.md §5) set the edge, so the \
                 optimum needs a gear step that gives force at low speed as much as power.",
                cand.describe()
            );
        }
        for (m, cand, kwh, etas) in &c.by_machine {
            let per: Vec<String> = etas
                .iter()
                .map(|(n, e)| format!("{n} {:.1} %", 100.0 * e))
                .collect();
            let _ = writeln!(
                s,
                "- **{m}**: best feasible AI 2-gear design {}, {kwh:.2} kWh/h; drivetrain efficiency {}.",
                cand.describe(),
                per.join(", ")
            );
        }
        let group = |t: Topology, g: u32| {
            self.best
                .iter()
                .find(|b| b.topology == t && b.gears == g)
                .and_then(|b| b.design.map(|d| d.1.energy_kwh_per_h))
        };
        for t in [Topology::AxleIndividual, Topology::CentralMotor] {
            if let (Some(one), Some(two)) = (group(t, 1), group(t, 2)) {
                let _ = writeln!(
                    s,
                    "- **What the second gear buys ({t})**: {:+.2} % mix energy against the best single-speed \
                     design, and the feasible designs of the table above.",
                    100.0 * (two / one - 1.0)
                );
            }
        }
        let _ = writeln!(
            s,
            "- **The paper's reasons**: it finds larger machines for their efficiency and for the transport's \
             accelerations. In this model energy does not fall with size (first point), and transport limits only \
             the smallest designs: a recording of a 104 kW tractor cannot ask more of a 145 kW drive on the road \
             (note 12)."
        );
    }

    /// The Markdown of docs/paper-comparison.md.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# This model against the method paper\n");
        let _ = writeln!(
            s,
            "Generated by `tractor-sweep paper --out docs/paper-comparison.md` (CPU backend, dt = {} s, \
             {} kWh battery, the embedded reference cycles, maps and config); `tests/paper.rs` fails when this file \
             is stale. Paper: Götz et al., \"Electrify the Field\", World Electr. Veh. J. 2025, 16(8), 463. \
             Design: the paper's optimum, AI, IM 60 kW front / 85 kW rear, 2 gears, gear step 1.6, unless the row \
             says otherwise.\n",
            self.dt_s, self.battery_kwh
        );
        let _ = writeln!(
            s,
            "PTO drive: {} {:.1} kW, mean efficiency {:.1} % ({}; paper: {} {PTO_KW} kW, {:.0} %). \
             \"target\": a calibration target of issue 13, to be within its tolerance.\n",
            self.pto_machine,
            self.pto_rated_kw,
            100.0 * self.pto_mean_efficiency,
            self.pto_cycle_efficiency
                .iter()
                .map(|(n, e)| format!("{n} {:.1} %", 100.0 * e))
                .collect::<Vec<_>>()
                .join(", "),
            PTO_MACHINE,
            100.0 * PTO_ETA
        );
        let _ = writeln!(
            s,
            "| quantity | paper | this model | difference | tolerance | within | target | notes |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
        for l in &self.lines {
            let diff = if l.percent {
                format!("{:+.1} points", 100.0 * (l.model - l.paper))
            } else {
                format!("{:+.1} %", 100.0 * (l.model / l.paper - 1.0))
            };
            let tol = match l.tolerance {
                Tolerance::Relative(r) => format!("±{:.0} %", 100.0 * r),
                Tolerance::Absolute(a) => format!("±{:.0} points", 100.0 * a),
            };
            let notes: Vec<String> = l.notes.iter().map(|n| n.to_string()).collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} | {diff} | {tol} | {} | {} | {} |",
                l.quantity,
                fmt_value(l.paper, l.percent, l.unit),
                fmt_value(l.model, l.percent, l.unit),
                if l.within() { "yes" } else { "no" },
                if l.target { "target" } else { "–" },
                notes.join(", ")
            );
        }
        self.throttle_section(&mut s);
        self.best_section(&mut s);
        self.causes_section(&mut s);
        let _ = writeln!(s, "\n## Notes\n");
        for (i, n) in NOTES.iter().enumerate() {
            let _ = writeln!(s, "{}. {n}", i + 1);
        }
        s
    }
}
