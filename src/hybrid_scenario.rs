//! The hybrid paper's case as a scenario: its tractor and components
//! (`cycles/hybrid/config.toml`) as series AMT, series CVT, single- and
//! double-planetary power split over a stand-in for the DLG PowerMix
//! ploughing cycle Z2P, beside the paper's Table 2.
//!
//! The stand-in (the recording itself is not public): 960 s, 14.5 laps, mean
//! 8 km/h, as the paper's Fig. 14 describes. A lap is a pass with the plough
//! in work at 8.8 km/h and a headland turn at 4.5 km/h with it lifted
//! (2 s cosine ramps between them); 10.2 s of turn in a 66.2 s lap gives the
//! mean of 8 km/h. Passes alternate up and down a 2 % slope. The pulling force
//! in work is 20 kN ± 15 % (a 20 s sine: the PowerMix brake vehicle's load
//! profile varies along the pass); 0 in the turns. Engine signals are those of
//! a diesel tractor giving that traction (as the 4WID scenario's), so the
//! format's consistency checks pass.

use crate::config::Config;
use crate::cycle::preprocess::traction_only_torque_pct;
use crate::cycle::recording::{
    load_from_str, meta_to_toml, samples_to_csv, CycleMeta, Recording, Sample,
};
use crate::error::Result;
use crate::maps::{Library, MachineType};
use crate::model::drivetrain::PtoDrive;
use crate::model::lane::{simulate, PreparedCycle, Vehicle};
use crate::model::metrics::{HybridMetrics, LaneMetrics};
use crate::space::{enumerate_with, Candidate, Topology};
use std::f64::consts::PI;
use std::fmt::Write as _;

pub const CONFIG_TOML: &str = include_str!("../cycles/hybrid/config.toml");
pub const CYCLE_NAME: &str = "z2p_ploughing";
pub const DURATION_S: f64 = 960.0;
pub const LAPS: f64 = 14.5;
const RATE_HZ: f64 = 10.0;
const PASS_KMH: f64 = 8.8;
const TURN_KMH: f64 = 4.5;
const TURN_S: f64 = 10.2;
const RAMP_S: f64 = 2.0;
const DRAFT_KN: f64 = 20.0;
const SLOPE: f64 = 0.02;

/// The paper's Table 2 per design: fuel kg, total energy MJ, motor energy
/// loss MJ, mean motor efficiency %.
pub const PAPER_TABLE_2: [(Topology, f64, f64, f64, f64); 4] = [
    (Topology::SeriesAmt, 4.66, 271.04, 5.16, 92.3),
    (Topology::SeriesCvt, 4.65, 270.86, 4.48, 92.9),
    (Topology::PowerSplit1pg, 4.47, 244.78, 2.68, 98.8),
    (Topology::PowerSplit2pg, 4.51, 246.15, 2.45, 94.1),
];

pub fn config() -> Result<Config> {
    let c = Config::from_toml_str(CONFIG_TOML, "cycles/hybrid/config.toml")?;
    c.validate()?;
    Ok(c)
}

/// Where in its lap a time is: (in work, target speed km/h, lap index).
fn lap_phase(t: f64) -> (bool, f64, usize) {
    let lap = DURATION_S / LAPS;
    let k = (t / lap).floor();
    let u = t - k * lap;
    let pass = lap - TURN_S;
    let ramp = |x: f64| 0.5 - 0.5 * (PI * x.clamp(0.0, 1.0)).cos();
    let v = if u < pass {
        // from the turn's speed up to the pass's at the start of the pass
        TURN_KMH + (PASS_KMH - TURN_KMH) * ramp(u / RAMP_S)
    } else {
        PASS_KMH - (PASS_KMH - TURN_KMH) * ramp((u - pass) / RAMP_S)
    };
    (u < pass, v, k as usize)
}

/// The stand-in recording (module doc).
pub fn recording(cfg: &Config) -> Result<Recording> {
    let n = (DURATION_S * RATE_HZ).round() as usize + 1;
    let mut samples = Vec::with_capacity(n);
    let (mut x, mut alt) = (0.0, 100.0);
    let mut v_prev = lap_phase(0.0).1 / 3.6;
    for i in 0..n {
        let t = i as f64 / RATE_HZ;
        let (work, kmh, lap) = lap_phase(t);
        let v = kmh / 3.6;
        if i > 0 {
            let ds = 0.5 * (v + v_prev) / RATE_HZ;
            x += ds;
            if work {
                alt += if lap % 2 == 0 { SLOPE } else { -SLOPE } * ds;
            }
        }
        v_prev = v;
        let draft = if work {
            DRAFT_KN * (1.0 + 0.15 * (2.0 * PI * t / 20.0).sin())
        } else {
            0.0
        };
        samples.push(Sample {
            time_s: (t * 10.0).round() / 10.0,
            engine_speed_rpm: 1900.0,
            engine_ref_torque_nm: 1000.0,
            engine_torque_pct: 50.0,
            ground_speed_kmh: (kmh * 1e4).round() / 1e4,
            wheel_speed_kmh: ((kmh / if work { 0.9 } else { 0.97 }) * 1e4).round() / 1e4,
            distance_m: (x * 1e3).round() / 1e3,
            rear_draft_kn: (draft * 1e4).round() / 1e4,
            pto_speed_rpm: 0.0,
            hitch_in_work: work,
            altitude_m: (alt * 1e3).round() / 1e3,
        });
    }
    let meta = CycleMeta {
        operation: CYCLE_NAME.into(),
        description: format!(
            "stand-in for the DLG PowerMix ploughing cycle Z2P: {DURATION_S} s, {LAPS} laps, \
             passes at {PASS_KMH} km/h with {DRAFT_KN} kN ± 15 % draft, alternately up and down \
             {} % , headland turns at {TURN_KMH} km/h",
            SLOPE * 100.0
        ),
        width_m: Some(1.75),
        cone_index_kpa: 1200.0,
        time_share: 1.0,
        trailer_mass_kg: None,
        source: "synthesized by `tractor-sweep scenario hybrid --write-cycles`".into(),
        limits: Default::default(),
        import: None,
    };
    let name = format!("{CYCLE_NAME}.csv");
    let first = load_from_str(&name, &samples_to_csv(&samples), &meta_to_toml(&meta))?;
    let loads =
        crate::cycle::preprocess::sample_loads(&first, &cfg.tractor, &cfg.sim, &cfg.preprocess)?;
    let pp = &cfg.preprocess;
    let samples: Vec<Sample> = samples
        .iter()
        .enumerate()
        .map(|(i, s)| Sample {
            engine_torque_pct: traction_only_torque_pct(
                loads.traction_power_w[i].max(0.0),
                s.engine_speed_rpm,
                s.engine_ref_torque_nm,
                pp,
            ),
            ..*s
        })
        .collect();
    load_from_str(&name, &samples_to_csv(&samples), &meta_to_toml(&meta))
}

/// The CSV and sidecar, as committed in `cycles/hybrid/`.
pub fn cycle_files(cfg: &Config) -> Result<(String, String)> {
    let r = recording(cfg)?;
    Ok((samples_to_csv(&r.samples), meta_to_toml(&r.meta)))
}

/// The four designs at the paper's sizes (the config's one grid point each).
pub fn designs(cfg: &Config) -> Vec<Candidate> {
    enumerate_with(&cfg.space, &cfg.hybrid)
}

/// Runs every design over the stand-in cycle.
pub fn run(cfg: &Config, lib: &Library) -> Result<Vec<(Candidate, LaneMetrics)>> {
    let (veh, cycle, designs) = prepared(cfg, lib)?;
    Ok(designs
        .into_iter()
        .map(|c| {
            let train = c.drivetrain(lib, &veh);
            let m = simulate(&train, &cycle, &veh, lib, &cfg.sim, &mut ());
            (c, m)
        })
        .collect())
}

/// The scenario's vehicle, its prepared Z2P cycle and the four designs.
pub fn prepared(cfg: &Config, lib: &Library) -> Result<(Vehicle, PreparedCycle, Vec<Candidate>)> {
    let rec = recording(cfg)?;
    let d = crate::cycle::preprocess(&rec, &cfg.tractor, &cfg.sim, &cfg.preprocess)?;
    let veh = Vehicle::new(&cfg.tractor, &cfg.sim).with_hybrid(&cfg.hybrid);
    // No PTO in Z2P: any drive will do.
    let pto = PtoDrive::new(lib.machine(MachineType::Psm), 1.0);
    let cycle = crate::sweep::prepare::prepared_cycle(&d, &pto, &cfg.sim);
    Ok((veh, cycle, designs(cfg)))
}

/// The traction motor's rating as the lanes see it: the map's torque axis
/// scaled to `motor_kw`, its speed axis to `motor_base_speed_rpm`.
pub fn motor_rating(cfg: &Config, lib: &Library) -> String {
    let h = &cfg.hybrid;
    let meta = &lib.machine(h.motor_machine).motor.meta;
    let s = if h.motor_base_speed_rpm > 0.0 {
        h.motor_base_speed_rpm / meta.base_speed_rpm
    } else {
        1.0
    };
    let k = h.motor_kw / meta.reference_power_kw;
    format!(
        "Traction motor: {} kW, {:.0} N·m up to {:.0} rpm, n_max {:.0} rpm (the {} map's torque axis × {:.3}, \
         speed axis × {:.3}; paper: 264 kW, 720 N·m, 3,500 rpm).",
        h.motor_kw,
        meta.max_torque_nm * k / s,
        meta.base_speed_rpm * s,
        meta.max_speed_rpm * s,
        h.motor_machine,
        k / s,
        s
    )
}

/// Table 2 of the paper beside this model's figures, improvements relative to
/// the series AMT.
pub fn table(results: &[(Candidate, LaneMetrics)]) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "| design | fuel kg (paper) | total energy MJ (paper) | vs series AMT (paper) | motor loss MJ (paper) | mean motor η % (paper) | motoring: loss MJ, η % | generating: loss MJ, η % | final SOC | time s | rms speed error km/h |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|---|");
    let mj = |kwh: f64| kwh * 3.6;
    let base = results
        .iter()
        .find(|(c, _)| c.topology == Topology::SeriesAmt)
        .map(|(_, m)| mj(m.energy_kwh));
    for (c, m) in results {
        let p = PAPER_TABLE_2.iter().find(|p| p.0 == c.topology);
        let h = &m.hybrid;
        let total = mj(m.energy_kwh);
        let rel = base.map_or(String::new(), |b| {
            format!("{:+.1} %", 100.0 * (total / b - 1.0))
        });
        let (pf, pt, prel, pl, pe) = p.map_or(Default::default(), |p| {
            (
                format!("{:.2}", p.1),
                format!("{:.2}", p.2),
                format!("{:+.1} %", 100.0 * (p.2 / 271.04 - 1.0)),
                format!("{:.2}", p.3),
                format!("{:.1}", p.4),
            )
        });
        let (ml, me) = HybridMetrics::loss_and_efficiency(h.motoring_kwh());
        let (gl, ge) = HybridMetrics::loss_and_efficiency(h.generating_kwh());
        let _ = writeln!(
            o,
            "| {} | {:.2} ({pf}) | {:.1} ({pt}) | {rel} ({prel}) | {:.2} ({pl}) | {:.1} ({pe}) | {:.2}, {:.1} | {:.2}, {:.1} | {:.3} | {:.0} | {:.2} |",
            c.topology,
            h.fuel_kg,
            total,
            mj(h.motor_loss_kwh),
            100.0 * h.motor_mean_efficiency,
            mj(ml),
            100.0 * me,
            mj(gl),
            100.0 * ge,
            h.soc_final,
            m.time_s,
            m.rms_speed_error_kmh
        );
    }
    let _ = writeln!(
        o,
        "\nMotor loss and mean motor η, as compared with the paper's Table 2: energy in − energy out and \
         out / in over both directions (in: electric motoring + mechanical generating; out: mechanical \
         motoring + electric generating). The two directions on their own beside them."
    );
    o
}
