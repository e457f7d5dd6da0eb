//! The 4WID paper's constant-draft test (Baek et al., tractive efficiency of an
//! electric tractor with a 4WID E-axle system) as a scenario: four 25 kW
//! induction-motor wheel units on the paper's tractor (`cycles/4wid/config.toml`)
//! pulling a constant draft at 7 km/h and 5 km/h, at a low and a high load
//! factor of the motors, on soft and hard soil (the paper's Magic Formula sets).
//!
//! The draft of a case is set from the load factor at 7 km/h: the wheel force
//! the four motors give at that share of their torque limit at the target
//! speed, less the rolling resistance at the static loads. At 5 km/h the same
//! implement pulls less: ASABE D497's speed dependence of a tillage tool,
//! F ∝ A + C·S² (moldboard plough, A = 652, C = 5.1, S in km/h).

use crate::config::Config;
use crate::cycle::recording::{
    load_from_str, meta_to_toml, samples_to_csv, CycleMeta, Recording, Sample,
};
use crate::error::Result;
use crate::maps::{Library, MachineType};
use crate::model::drivetrain::{motor_speed_rpm, PtoDrive};
use crate::model::lane::{simulate, Vehicle};
use crate::model::metrics::LaneMetrics;
use crate::model::tire::{mobility_number, motion_resistance_ratio};
use crate::params::{MagicFormula, SimParams, G};
use crate::space::{Candidate, Topology};
use std::fmt::Write as _;

/// The scenario's configuration: the 4WID paper's tractor and its design.
pub const CONFIG_TOML: &str = include_str!("../cycles/4wid/config.toml");

/// Soil of a case: cone index and the paper's Magic Formula set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Soil {
    Soft,
    Hard,
}

impl Soil {
    pub fn key(self) -> &'static str {
        match self {
            Soil::Soft => "soft",
            Soil::Hard => "hard",
        }
    }
    /// Cone index: a tilled field (soft) and firm untilled ground (hard).
    pub fn cone_index_kpa(self) -> f64 {
        match self {
            Soil::Soft => 700.0,
            Soil::Hard => 2000.0,
        }
    }
}

/// Load factor band of the motors: the middle of the paper's 30–50 % and 50–70 %.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Load {
    Low,
    High,
}

impl Load {
    pub fn key(self) -> &'static str {
        match self {
            Load::Low => "low",
            Load::High => "high",
        }
    }
    pub fn factor(self) -> f64 {
        match self {
            Load::Low => 0.4,
            Load::High => 0.6,
        }
    }
}

/// One run of the test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    pub soil: Soil,
    pub load: Load,
    pub speed_kmh: f64,
}

impl Case {
    /// The cycle's name, e.g. `hard_low_7kmh`.
    pub fn name(&self) -> String {
        format!(
            "{}_{}_{}kmh",
            self.soil.key(),
            self.load.key(),
            self.speed_kmh
        )
    }
    /// The paper's average tractive efficiency (%), where it publishes one.
    pub fn paper_te_pct(&self) -> Option<f64> {
        match (self.soil, self.load, self.speed_kmh as u32) {
            (Soil::Hard, Load::Low, 7) => Some(90.1),
            (Soil::Hard, Load::High, 7) => Some(89.1),
            (Soil::Soft, Load::Low, 7) => Some(85.8),
            (Soil::Soft, Load::High, 7) => Some(72.9),
            (Soil::Soft, Load::High, 5) => Some(85.1),
            _ => None,
        }
    }
}

/// Every case: hard and soft soil × low and high load × 7 and 5 km/h.
pub fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    for soil in [Soil::Hard, Soil::Soft] {
        for load in [Load::Low, Load::High] {
            for speed_kmh in [7.0, 5.0] {
                out.push(Case {
                    soil,
                    load,
                    speed_kmh,
                });
            }
        }
    }
    out
}

/// Length of each run and the recording's rate.
pub const RUN_M: f64 = 150.0;
const RATE_HZ: f64 = 10.0;

/// ASABE D497 speed factor of a moldboard plough, A + C·S² (S in km/h).
pub fn draft_speed_factor(speed_kmh: f64) -> f64 {
    652.0 + 5.1 * speed_kmh * speed_kmh
}

/// The scenario's config (tractor, space, tire sets per case).
pub fn config() -> Result<Config> {
    let c = Config::from_toml_str(CONFIG_TOML, "cycles/4wid/config.toml")?;
    c.validate()?;
    Ok(c)
}

/// The paper's design: four 25 kW induction-motor wheel units.
pub fn paper_design() -> Candidate {
    Candidate {
        id: 0,
        topology: Topology::FourWheelIndividual,
        machine_front: MachineType::Im,
        machine_rear: MachineType::Im,
        gears: 1,
        power_front_kw: 0.0,
        power_rear_kw: 0.0,
        power_central_kw: 0.0,
        power_wheel_kw: 25.0,
        gear_step: 1.0,
        power_engine_kw: 0.0,
        power_generator_kw: 0.0,
        battery_kwh: 0.0,
    }
}

/// Draft of a case (N): the load factor of the four motors at 7 km/h, less the
/// rolling resistance at the static loads (Brixius ρ at 10 % slip), scaled to
/// the case's speed by [`draft_speed_factor`].
pub fn draft_n(case: &Case, cfg: &Config, lib: &Library) -> f64 {
    let veh = Vehicle::new(&cfg.tractor, &cfg.sim);
    let train = paper_design().drivetrain(lib, &veh);
    let v = 7.0 / 3.6;
    let wheel_force: f64 = train
        .units()
        .iter()
        .map(|u| {
            let n = motor_speed_rpm(v, u.radius_m, u.ratio[0]);
            u.torque_max(lib.machine(u.machine), n) * u.ratio[0] * u.eta_fixed / u.radius_m
        })
        .sum();
    let t = &cfg.tractor;
    let ci_pa = case.soil.cone_index_kpa() * 1e3;
    let axle = |tire, mass_kg: f64| {
        let load = mass_kg * G;
        let bn = mobility_number(ci_pa, tire, load / 2.0);
        load * motion_resistance_ratio(bn, 0.1, &cfg.sim.soil)
    };
    let rolling = axle(&t.front_tire, t.mass_front_kg) + axle(&t.rear_tire, t.mass_rear_kg);
    (case.load.factor() * wheel_force - rolling) * draft_speed_factor(case.speed_kmh)
        / draft_speed_factor(7.0)
}

/// The recording of a case: constant speed and draft, level ground, no PTO;
/// engine signals consistent with the traction power (the format's checks
/// compare them), as a diesel tractor pulling the same draft would record.
pub fn recording(case: &Case, cfg: &Config, lib: &Library) -> Result<Recording> {
    let v = case.speed_kmh / 3.6;
    let draft_kn = draft_n(case, cfg, lib) / 1e3;
    let n = (RUN_M / v * RATE_HZ).ceil() as usize + 1;
    let samples: Vec<Sample> = (0..n)
        .map(|i| {
            let t = i as f64 / RATE_HZ;
            Sample {
                time_s: t,
                engine_speed_rpm: 1800.0,
                engine_ref_torque_nm: 600.0,
                // replaced below, once the traction power is known
                engine_torque_pct: 60.0,
                ground_speed_kmh: case.speed_kmh,
                wheel_speed_kmh: case.speed_kmh / 0.95,
                distance_m: v * t,
                rear_draft_kn: draft_kn,
                pto_speed_rpm: 0.0,
                hitch_in_work: true,
                altitude_m: 100.0,
            }
        })
        .collect();
    let meta = CycleMeta {
        operation: case.name(),
        description: format!(
            "4WID paper's test: {} soil, {} load ({:.0} % of the motors' torque at 7 km/h), {} km/h, \
             constant draft {:.2} kN",
            case.soil.key(),
            case.load.key(),
            100.0 * case.load.factor(),
            case.speed_kmh,
            draft_kn
        ),
        width_m: Some(2.0),
        cone_index_kpa: case.soil.cone_index_kpa(),
        time_share: 1.0 / 8.0,
        trailer_mass_kg: None,
        source: "synthesized by `tractor-sweep scenario 4wid --write-cycles`".into(),
        limits: Default::default(),
        import: None,
    };
    let name = format!("{}.csv", case.name());
    let first = load_from_str(&name, &samples_to_csv(&samples), &meta_to_toml(&meta))?;
    // Engine power for the traction the preprocessing infers, with the
    // recorded tractor's transmission efficiency and auxiliaries' share.
    let loads =
        crate::cycle::preprocess::sample_loads(&first, &cfg.tractor, &cfg.sim, &cfg.preprocess)?;
    let pp = &cfg.preprocess;
    let samples: Vec<Sample> = samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let drawbar = draft_kn * 1e3 * v;
            Sample {
                engine_torque_pct: crate::cycle::preprocess::traction_only_torque_pct(
                    loads.traction_power_w[i].max(drawbar),
                    s.engine_speed_rpm,
                    s.engine_ref_torque_nm,
                    pp,
                ),
                ..*s
            }
        })
        .collect();
    load_from_str(&name, &samples_to_csv(&samples), &meta_to_toml(&meta))
}

/// The CSV and sidecar of every case, as committed in `cycles/4wid/`.
pub fn cycle_files(cfg: &Config, lib: &Library) -> Result<Vec<(String, String, String)>> {
    cases()
        .iter()
        .map(|c| {
            let r = recording(c, cfg, lib)?;
            Ok((c.name(), samples_to_csv(&r.samples), meta_to_toml(&r.meta)))
        })
        .collect()
}

/// One case run with and without slip control.
#[derive(Debug, Clone)]
pub struct CaseResult {
    pub case: Case,
    pub draft_kn: f64,
    pub plain: LaneMetrics,
    pub controlled: LaneMetrics,
    /// Brixius (Table 2 coefficients of the 4WID paper) for comparison.
    pub brixius: LaneMetrics,
}

/// Runs the paper's design over every case (the cycles made as committed).
pub fn run(cfg: &Config, lib: &Library) -> Result<Vec<CaseResult>> {
    let design = paper_design();
    let mut out = Vec::new();
    for case in cases() {
        let rec = recording(&case, cfg, lib)?;
        let run_with = |sim: &SimParams| -> Result<LaneMetrics> {
            let d = crate::cycle::preprocess(&rec, &cfg.tractor, sim, &cfg.preprocess)?;
            let veh = Vehicle::new(&cfg.tractor, sim);
            let train = design.drivetrain(lib, &veh);
            // No PTO in this test: any drive will do.
            let pto = PtoDrive::new(lib.machine(MachineType::Im), 1.0);
            let cycle = crate::sweep::prepare::prepared_cycle(&d, &pto, sim);
            Ok(simulate(&train, &cycle, &veh, lib, sim, &mut ()))
        };
        let plain = run_with(&cfg.sim)?;
        let mut sc = cfg.sim.clone();
        sc.slip_control.enabled = true;
        let controlled = run_with(&sc)?;
        let mut bx = cfg.sim.clone();
        bx.tire.model = crate::params::TireModelKind::Brixius;
        bx.tire.cycles.clear();
        bx.soil = crate::params::SoilCoefficients::BRIXIUS_1987;
        let brixius = run_with(&bx)?;
        out.push(CaseResult {
            case,
            draft_kn: draft_n(&case, cfg, lib) / 1e3,
            plain,
            controlled,
            brixius,
        });
    }
    Ok(out)
}

/// The motion resistance ratio ρ that the paper's tractive efficiency implies
/// on a level, steady run with its Magic Formula set as the gross traction
/// ratio: TE = κ/(κ + ρ)·(1 − s), κ = draft/(m·g), GT(s) = κ + ρ. None
/// where the paper gives no TE or the set cannot carry the draft.
pub fn implied_motion_resistance(case: &Case, cfg: &Config, draft_n: f64) -> Option<f64> {
    let te = case.paper_te_pct()? / 100.0;
    let set = cfg
        .sim
        .tire
        .for_cycle(&case.name())
        .magic_formula
        .coefficients();
    rho_for_tractive_efficiency(te, draft_n / (cfg.tractor.mass_kg * G), &set)
}

/// Tractive efficiency of a level, steady run at net traction ratio κ with
/// motion resistance ratio ρ on a Magic Formula GT curve (None: out of reach).
pub fn tractive_efficiency(kappa: f64, rho: f64, set: &MagicFormula) -> Option<f64> {
    let gt = |s: f64| crate::model::tire::magic_formula_ratio(s, set.b, set.c, set.d, set.e);
    // GT rises on [0, 0.5] for the published sets; bisection for its inverse
    let y = kappa + rho;
    let (mut lo, mut hi) = (0.0, 0.5);
    if gt(hi) < y {
        return None;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if gt(mid) < y {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(kappa / y * (1.0 - 0.5 * (lo + hi)))
}

/// The ρ at which [`tractive_efficiency`] is `te` (it falls as ρ rises).
pub fn rho_for_tractive_efficiency(te: f64, kappa: f64, set: &MagicFormula) -> Option<f64> {
    let (mut lo, mut hi) = (0.0, 0.3);
    if tractive_efficiency(kappa, lo, set)? < te {
        return None;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        match tractive_efficiency(kappa, mid, set) {
            Some(t) if t > te => lo = mid,
            _ => hi = mid,
        }
    }
    Some(0.5 * (lo + hi))
}

/// This model's motion resistance ratio on a case (Brixius ρ at the static
/// wheel load, the case's cone index and the run's mean slip).
pub fn model_motion_resistance(case: &Case, cfg: &Config, slip: f64) -> f64 {
    let t = &cfg.tractor;
    let load = t.mass_kg * G / 4.0;
    let bn = mobility_number(case.soil.cone_index_kpa() * 1e3, &t.rear_tire, load);
    motion_resistance_ratio(bn, slip, &cfg.sim.soil)
}

/// The hard-soil lines under the table: the ρ the paper's TE implies against
/// this model's, and why its Tables 4 and 5 cannot both hold.
pub fn motion_resistance_notes(results: &[CaseResult], cfg: &Config) -> String {
    let mut s = String::new();
    for r in results.iter().filter(|r| r.case.soil == Soil::Hard) {
        let Some(rho) = implied_motion_resistance(&r.case, cfg, r.draft_kn * 1e3) else {
            continue;
        };
        let slip = r.plain.mean_slip.iter().sum::<f64>() / 4.0;
        let _ = writeln!(
            s,
            "- {}: the paper's TE implies a motion resistance ratio ρ = {rho:.3} with its hard Magic \
             Formula set; this model applies {:.3} (Brixius at CI {} kPa and the run's slip).",
            r.case.name(),
            model_motion_resistance(&r.case, cfg, slip),
            r.case.soil.cone_index_kpa()
        );
    }
    s
}

fn pct(x: f64) -> String {
    format!("{:.1}", 100.0 * x)
}

/// The comparison table (Markdown): the paper's tractive efficiency beside this
/// model's, with and without slip control, and the mean slip.
pub fn table(results: &[CaseResult]) -> String {
    let mut s = String::new();
    s.push_str(
        "| case | draft kN | paper TE % | TE % | slip % | TE % (slip control) | slip % (slip control) | time in control s | TE % (Brixius) | slip % (Brixius) |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let slip = |m: &LaneMetrics| m.mean_slip.iter().sum::<f64>() / 4.0;
        let _ = writeln!(
            s,
            "| {} | {:.2} | {} | {} | {} | {} | {} | {:.1} | {} | {} |",
            r.case.name(),
            r.draft_kn,
            r.case
                .paper_te_pct()
                .map_or("–".into(), |v| format!("{v:.1}")),
            pct(r.plain.eta_tractive()),
            pct(slip(&r.plain)),
            pct(r.controlled.eta_tractive()),
            pct(slip(&r.controlled)),
            r.controlled.slip_control_s,
            pct(r.brixius.eta_tractive()),
            pct(slip(&r.brixius)),
        );
    }
    s
}
