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
use crate::model::lane::pto_mean_efficiency;
use crate::model::metrics::LaneMetrics;
use crate::report::{self, CycleInfo, MixMetrics};
use crate::space::{enumerate, Candidate, PowerRange, SpaceConfig, StepRange, Topology};
use crate::sweep::{collect_results, Inputs};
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

/// Everything the comparison table shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub lines: Vec<Line>,
    pub best: Vec<Best>,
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

    let mut lines = Vec::new();
    let rel = Tolerance::Relative(REL_TOL);
    let abs = Tolerance::Absolute(ABS_TOL);
    let mut push =
        |quantity: String, unit, paper: f64, model: f64, percent, tolerance, notes: &[usize]| {
            lines.push(Line {
                quantity: quantity.clone(),
                unit,
                paper,
                model,
                percent,
                tolerance,
                notes: notes.to_vec(),
                target: CALIBRATION_TARGETS.iter().any(|t| quantity.starts_with(t)),
            })
        };
    let runtime = |m: &LaneMetrics| battery / m.kwh_per_h();
    for t in [TILLAGE, FERTILIZING, SEEDING, MOWING, TRANSPORT] {
        let Some((m, width)) = per_cycle(&cycles, paper_m, t.key) else {
            continue;
        };
        let (e_notes, r_notes): (&[usize], &[usize]) = match t.key {
            "tillage" => (&[2], &[2]),
            "fertilizing" => (&[3], &[3]),
            "seed_drill" => (&[4], &[4]),
            "transport" => (&[6], &[]),
            _ => (&[], &[]),
        };
        if let (Some(p), Some(v)) = (t.kwh_per_ha, m.kwh_per_ha(width)) {
            push(
                format!("{}: energy per area (Table 3)", t.key),
                "kWh/ha",
                p,
                v,
                false,
                rel,
                e_notes,
            );
        }
        if t.key == "fertilizing" {
            let v = m.energy_kwh / (m.distance_m * FERTILIZER_WIDTH_A2_M / 1e4);
            push(
                "fertilizing: energy per area on Table A2's 25 m".into(),
                "kWh/ha",
                t.kwh_per_ha.unwrap_or(f64::NAN),
                v,
                false,
                rel,
                &[3],
            );
        }
        if let Some(p) = t.kwh_per_km {
            push(
                format!("{}: energy per km (Table 3)", t.key),
                "kWh/km",
                p,
                m.energy_kwh / (m.distance_m / 1e3),
                false,
                rel,
                e_notes,
            );
        }
        if let Some(p) = t.runtime_h {
            push(
                format!("{}: runtime on {battery} kWh", t.key),
                "h",
                p,
                runtime(m),
                false,
                rel,
                r_notes,
            );
        }
        if let Some(p) = t.pto_share {
            push(
                format!("{}: PTO share of the energy", t.key),
                "",
                p,
                m.pto_kwh / m.energy_kwh,
                true,
                abs,
                &[5],
            );
        }
        if t.key == "tillage" {
            push(
                "tillage: mean slip".into(),
                "",
                TILLAGE_SLIP,
                mean_slip(m),
                true,
                abs,
                &[],
            );
            push(
                "tillage: tractive efficiency".into(),
                "",
                TILLAGE_TE,
                m.eta_tractive(),
                true,
                abs,
                &[],
            );
        }
    }
    let mix = report::mix(paper_m, &cycles, battery);
    push(
        format!("reference mix: runtime on {battery} kWh"),
        "h",
        MIX_RUNTIME_H,
        mix.runtime_h,
        false,
        rel,
        &[7],
    );
    push(
        "reference mix: drivetrain efficiency".into(),
        "",
        MIX_ETA_DE,
        mix.eta_drivetrain,
        true,
        abs,
        &[],
    );
    push(
        format!(
            "PTO drive: rated power ({} chosen, paper {})",
            prepared.pto_machine, PTO_MACHINE
        ),
        "kW",
        PTO_KW,
        prepared.pto_rated_kw,
        false,
        rel,
        &[8],
    );
    push(
        format!(
            "PTO drive: mean efficiency ({} chosen)",
            prepared.pto_machine
        ),
        "",
        PTO_ETA,
        prepared.pto_mean_efficiency,
        true,
        abs,
        &[8],
    );
    for m in [MachineType::Psm, MachineType::Im] {
        if m != prepared.pto_machine {
            let other = PtoDrive::new(inputs.lib.machine(m), prepared.pto_rated_kw);
            push(
                format!("PTO drive: mean efficiency of a {m} of the same size"),
                "",
                PTO_ETA,
                pto_mean_efficiency(&other, &inputs.demands),
                true,
                abs,
                &[8],
            );
        }
    }
    let over_mix = report::mix(over_m, &cycles, battery);
    push(
        "Fig. 9: CM 220 kW, step 3: mix drivetrain efficiency".into(),
        "",
        OVERSIZED_ETA_DE,
        over_mix.eta_drivetrain,
        true,
        abs,
        &[9],
    );
    let mut best = Vec::new();
    for (&(topology, gears), idx) in &table.best {
        let of: Vec<_> = table
            .rows
            .iter()
            .filter(|r| r.candidate.topology == topology && r.candidate.gears == gears)
            .collect();
        best.push(Best {
            topology,
            gears,
            design: idx.map(|i| (table.rows[i].candidate, table.rows[i].mix)),
            feasible: of.iter().filter(|r| r.feasible).count(),
            total: of.len(),
        });
    }
    let best_cm = best
        .iter()
        .filter(|b| b.topology == Topology::CentralMotor)
        .filter_map(|b| b.design)
        .min_by(|a, b| a.1.energy_kwh_per_h.total_cmp(&b.1.energy_kwh_per_h));
    if let Some((_, m)) = best_cm {
        push(
            "Fig. 9: best CM (reduced grid): mix drivetrain efficiency".into(),
            "",
            BEST_CM_ETA_DE,
            m.eta_drivetrain,
            true,
            abs,
            &[9],
        );
    }
    Comparison {
        lines,
        best,
        pto_machine: prepared.pto_machine,
        pto_rated_kw: prepared.pto_rated_kw,
        pto_mean_efficiency: prepared.pto_mean_efficiency,
        pto_cycle_efficiency: inputs
            .demands
            .iter()
            .filter(|d| d.pto_torque_nm.iter().any(|&t| t > 0.0))
            .map(|d| {
                let pto = PtoDrive::new(
                    inputs.lib.machine(prepared.pto_machine),
                    prepared.pto_rated_kw,
                );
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
pub const NOTES: [&str; 9] = [
    "Tolerances (issue 13): ±10 % on energies, runtimes and the PTO size; ±3 points on shares, slip and efficiencies. \
     The cycles are calibrated stand-ins for the paper's recordings, since published as the TUM Agricultural Load Cycles \
     (doi 10.5281/zenodo.14619787; `paper --cycles` runs this comparison on them; cycles/README.md, \"Calibration\"): only \
     their loads (draft, PTO power, the road's grade) were solved for, never the model, the maps or the feasibility rule.",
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
];

impl Comparison {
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
        let _ = writeln!(s, "\n## Notes\n");
        for (i, n) in NOTES.iter().enumerate() {
            let _ = writeln!(s, "{}. {n}", i + 1);
        }
        s
    }
}
