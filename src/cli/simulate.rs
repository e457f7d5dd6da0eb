//! `simulate`: one candidate (by id, or by its design variables) on one
//! cycle, its time series written as a trace CSV (and plotted), its lane
//! figures printed.

use super::settings::InputArgs;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use tractor_sweep::maps::MachineType;
use tractor_sweep::model::lane::{simulate as simulate_lane, HybridRecord, StepRecord, Trace};
use tractor_sweep::model::metrics::LaneMetrics;
use tractor_sweep::space::{Candidate, Topology};
use tractor_sweep::sweep::Inputs;

#[derive(Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub inputs: InputArgs,
    /// Candidate id in the design space (see sweep.csv).
    #[arg(long)]
    pub id: Option<usize>,
    /// Or the design variables: topology…
    #[arg(long, value_enum)]
    pub topology: Option<TopologyArg>,
    /// …machine type (front and rear, central, or every wheel)…
    #[arg(long, value_enum, default_value_t = MachineArg::Psm)]
    pub machine: MachineArg,
    /// …rear machine type when it differs from the front (AI only)…
    #[arg(long, value_enum)]
    pub machine_rear: Option<MachineArg>,
    #[arg(long, default_value_t = 1, value_parser = super::flags::gears())]
    pub gears: u32,
    #[arg(long, default_value_t = 0.0, value_parser = super::flags::power_kw)]
    pub power_front_kw: f64,
    #[arg(long, default_value_t = 0.0, value_parser = super::flags::power_kw)]
    pub power_rear_kw: f64,
    #[arg(long, default_value_t = 0.0, value_parser = super::flags::power_kw)]
    pub power_central_kw: f64,
    /// Per wheel (four_wheel_individual).
    #[arg(long, default_value_t = 0.0, value_parser = super::flags::power_kw)]
    pub power_wheel_kw: f64,
    #[arg(long, default_value_t = 1.0, value_parser = super::flags::gear_step)]
    pub gear_step: f64,
    /// Cycle name (operation), e.g. tillage.
    #[arg(long, default_value = "tillage")]
    pub cycle: String,
    /// Trace CSV to write.
    #[arg(long, default_value = "out/trace.csv")]
    pub trace: PathBuf,
    /// Trace sampling interval in s (rounded to whole time steps).
    #[arg(long, default_value_t = 0.1, value_parser = super::flags::every_s)]
    pub every_s: f64,
    /// Also plot the trace over distance to this SVG: target and actual speed,
    /// wheel slips, throttle, gear and battery power.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Named as in the config (`axle_individual`, …).
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum TopologyArg {
    AxleIndividual,
    CentralMotor,
    FourWheelIndividual,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MachineArg {
    Psm,
    Im,
}

impl From<MachineArg> for MachineType {
    fn from(m: MachineArg) -> Self {
        match m {
            MachineArg::Psm => MachineType::Psm,
            MachineArg::Im => MachineType::Im,
        }
    }
}

/// A power flag: finite and > 0.
fn power(flag: &str, kw: f64) -> Result<f64> {
    if kw.is_finite() && kw > 0.0 {
        Ok(kw)
    } else {
        bail!("{flag}: value '{kw}': must be a power > 0 kW")
    }
}

impl SimulateArgs {
    fn candidate(&self, inputs: &Inputs) -> Result<Candidate> {
        if let Some(id) = self.id {
            return inputs.candidates.get(id).copied().with_context(|| {
                format!(
                    "--id: value '{id}': the design space has {} candidates",
                    inputs.candidates.len()
                )
            });
        }
        let Some(topology) = self.topology else {
            bail!("give --id or --topology with the design variables");
        };
        let front: MachineType = self.machine.into();
        let rear = self.machine_rear.map(MachineType::from).unwrap_or(front);
        let mut c = Candidate {
            id: usize::MAX,
            topology: Topology::AxleIndividual,
            machine_front: front,
            machine_rear: front,
            gears: self.gears,
            power_front_kw: 0.0,
            power_rear_kw: 0.0,
            power_central_kw: 0.0,
            power_wheel_kw: 0.0,
            gear_step: self.gear_step,
            power_engine_kw: 0.0,
            power_generator_kw: 0.0,
            battery_kwh: 0.0,
        };
        match topology {
            TopologyArg::AxleIndividual => {
                c.machine_rear = rear;
                c.power_front_kw = power("--power-front-kw", self.power_front_kw)?;
                c.power_rear_kw = power("--power-rear-kw", self.power_rear_kw)?;
            }
            TopologyArg::CentralMotor => {
                c.topology = Topology::CentralMotor;
                c.power_central_kw = power("--power-central-kw", self.power_central_kw)?;
            }
            TopologyArg::FourWheelIndividual => {
                c.topology = Topology::FourWheelIndividual;
                c.power_wheel_kw = power("--power-wheel-kw", self.power_wheel_kw)?;
                if self.gears != 1 {
                    bail!(
                        "--gears: value '{}': four_wheel_individual has single-speed reducers",
                        self.gears
                    );
                }
            }
        }
        if !(1..=2).contains(&c.gears) {
            bail!("--gears: value '{}': must be 1 or 2", c.gears);
        }
        if !(c.gear_step.is_finite() && c.gear_step >= 1.0 && c.gear_step <= 10.0) {
            bail!("--gear-step: value '{}': must be in [1, 10]", c.gear_step);
        }
        if c.gears == 1 {
            c.gear_step = 1.0;
        }
        // Match the design-space row when there is one, for its id.
        Ok(inputs
            .candidates
            .iter()
            .find(|d| {
                let mut d = **d;
                d.id = usize::MAX;
                d == c
            })
            .copied()
            .unwrap_or(c))
    }
}

pub fn simulate(a: SimulateArgs) -> Result<()> {
    let inputs = a.inputs.load()?;
    let cand = a.candidate(&inputs)?;
    let prepared = inputs.prepare();
    let Some(yi) = prepared.cycles.iter().position(|c| c.name == a.cycle) else {
        let names: Vec<_> = prepared.cycles.iter().map(|c| c.name.as_str()).collect();
        bail!(
            "--cycle: value '{}': no such cycle (have {})",
            a.cycle,
            names.join(", ")
        );
    };
    let cands = [cand];
    let job = inputs.job(&cands, &prepared);
    let train = cand.drivetrain(job.lib, &job.vehicle);
    if !(a.every_s.is_finite() && a.every_s > 0.0) {
        bail!(
            "--every-s: value '{}': must be a positive number of seconds",
            a.every_s
        );
    }
    let mut trace = Trace::new(((a.every_s / job.sim.dt_s).round() as usize).max(1));
    let m = simulate_lane(
        &train,
        &job.cycles[yi],
        &job.vehicle,
        job.lib,
        &job.sim,
        &mut trace,
    );
    write_trace(&a.trace, &trace, train.n_units)?;
    if let Some(path) = &a.plot {
        let title = format!("{} on {}", cand.describe(), a.cycle);
        let svg = trace_svg(&title, &trace);
        tractor_sweep::io::write_atomic(path, |w| w.write_all(svg.as_bytes()))
            .with_context(|| format!("writing plot {}", path.display()))?;
        println!("plot: {}", path.display());
    }
    let d = &inputs.demands[yi];
    println!(
        "candidate {}: {}",
        if cand.id == usize::MAX {
            "(custom)".to_string()
        } else {
            cand.id.to_string()
        },
        cand.describe()
    );
    if cand.topology.is_hybrid() {
        print_hybrid_metrics(&a.cycle, &m, d.width_m, &job.sim);
    } else {
        print_metrics(&a.cycle, &m, d.width_m, &job.sim);
    }
    println!("trace: {} ({} rows)", a.trace.display(), trace.rows.len());
    Ok(())
}

fn print_metrics(
    cycle: &str,
    m: &LaneMetrics,
    width_m: Option<f64>,
    sim: &tractor_sweep::params::SimParams,
) {
    println!(
        "cycle {cycle}: {:.1} s, {:.1} m, completed: {}",
        m.time_s, m.distance_m, m.completed
    );
    println!(
        "  battery energy {:.4} kWh (traction {:.4}, regenerated {:.4}, PTO {:.4}, aux {:.4}; friction-braked {:.4})",
        m.energy_kwh, m.traction_kwh, m.regen_kwh, m.pto_kwh, m.aux_kwh, m.friction_brake_kwh
    );
    let per_ha = m
        .kwh_per_ha(width_m)
        .map(|v| format!("{v:.3} kWh/ha, "))
        .unwrap_or_default();
    println!(
        "  {per_ha}{:.3} kWh/h, {:.1} h on a {} kWh battery",
        m.kwh_per_h(),
        sim.battery_kwh / m.kwh_per_h(),
        sim.battery_kwh
    );
    println!(
        "  η_drivetrain {:.4}, η_tractive {:.4}, η_power_delivery {:.4}",
        m.eta_drivetrain(),
        m.eta_tractive(),
        m.eta_power_delivery()
    );
    println!(
        "  mean throttle {:.1} %, full throttle {:.2} s (max {}), stalled {:.2} s (max {}), RMS speed error {:.3} km/h",
        m.mean_throttle_pct, m.full_throttle_s, sim.max_full_throttle_s, m.stall_s, sim.max_stall_s, m.rms_speed_error_kmh
    );
    println!(
        "  mean slip FL {:.4}, FR {:.4}, RL {:.4}, RR {:.4}; envelope clamps {}",
        m.mean_slip[0], m.mean_slip[1], m.mean_slip[2], m.mean_slip[3], m.envelope_clamps
    );
    if sim.slip_control.enabled {
        println!(
            "  slip control active {:.2} s, traction given up {:.4} kWh",
            m.slip_control_s, m.slip_control_kwh
        );
    }
}

/// A hybrid lane's summary: fuel, the pack's SOC, the engine, generator and
/// motor figures (docs/model.md §9) instead of the battery-electric runtime.
fn print_hybrid_metrics(
    cycle: &str,
    m: &LaneMetrics,
    width_m: Option<f64>,
    sim: &tractor_sweep::params::SimParams,
) {
    use tractor_sweep::model::metrics::HybridMetrics;
    let h = &m.hybrid;
    println!(
        "cycle {cycle}: {:.1} s, {:.1} m, completed: {}",
        m.time_s, m.distance_m, m.completed
    );
    let per_ha = m
        .kwh_per_ha(width_m)
        .map(|v| format!(", {v:.3} kWh/ha"))
        .unwrap_or_default();
    println!(
        "  fuel {:.3} kg ({:.2} L/h, {:.3} kWh); total energy {:.4} kWh (fuel + battery EMF){per_ha}",
        h.fuel_kg, h.fuel_l_per_h, h.fuel_kwh, m.energy_kwh
    );
    println!(
        "  battery: SOC {:.3} → {:.3}, out {:.4} kWh, in {:.4} kWh, loss {:.4} kWh",
        h.soc_initial, h.soc_final, h.battery_out_kwh, h.battery_in_kwh, h.battery_loss_kwh
    );
    println!(
        "  engine {:.4} kWh, generator {:.4} kWh (loss {:.4}), ring {:.4} kWh, planetary loss {:.4} kWh",
        h.engine_kwh, h.generator_kwh, h.generator_loss_kwh, h.ring_kwh, h.planetary_loss_kwh
    );
    let (ml, me) = HybridMetrics::loss_and_efficiency(h.motoring_kwh());
    let (gl, ge) = HybridMetrics::loss_and_efficiency(h.generating_kwh());
    println!(
        "  traction motor: loss {:.4} kWh, mean η {:.4} (motoring: loss {ml:.4} kWh, η {me:.4}; generating: loss {gl:.4} kWh, η {ge:.4})",
        h.motor_loss_kwh, h.motor_mean_efficiency
    );
    println!(
        "  modes: battery {:.1} s, hybrid {:.1} s, max {:.1} s; unserved {:.4} kWh, dumped {:.4} kWh",
        h.mode_s[0], h.mode_s[1], h.mode_s[2], h.unserved_kwh, h.dumped_kwh
    );
    println!(
        "  mean throttle {:.1} %, full throttle {:.2} s (max {}), stalled {:.2} s (max {}), RMS speed error {:.3} km/h",
        m.mean_throttle_pct, m.full_throttle_s, sim.max_full_throttle_s, m.stall_s, sim.max_stall_s, m.rms_speed_error_kmh
    );
}

/// Trace columns: a name and how to format it from a step record; the unit
/// columns repeat per drive unit (`_u0`, `_u1`, …).
type TraceColumn = (&'static str, fn(&StepRecord) -> String);

const TRACE_COLUMNS: [TraceColumn; 10] = [
    ("time_s", |r| format!("{:.3}", r.time_s)),
    ("distance_m", |r| format!("{:.3}", r.distance_m)),
    ("target_speed_kmh", |r| {
        format!("{:.3}", r.v_target_mps * 3.6)
    }),
    ("speed_kmh", |r| format!("{:.3}", r.v_mps * 3.6)),
    ("throttle", |r| format!("{:.4}", r.throttle)),
    ("gear", |r| r.gear.to_string()),
    ("slip_fl", |r| format!("{:.5}", r.slip[0])),
    ("slip_fr", |r| format!("{:.5}", r.slip[1])),
    ("slip_rl", |r| format!("{:.5}", r.slip[2])),
    ("slip_rr", |r| format!("{:.5}", r.slip[3])),
];

type UnitColumn = (&'static str, fn(&StepRecord, usize) -> String);

const UNIT_COLUMNS: [UnitColumn; 4] = [
    ("motor_speed_rpm", |r, u| {
        format!("{:.1}", r.motor_speed_rpm[u])
    }),
    ("motor_torque_nm", |r, u| {
        format!("{:.2}", r.motor_torque_nm[u])
    }),
    ("eta_chain", |r, u| format!("{:.4}", r.eta_chain[u])),
    ("slip_control_factor", |r, u| format!("{:.4}", r.control[u])),
];

/// The trace's panels over distance (the method paper's Figs. 10–11).
fn trace_svg(title: &str, trace: &Trace) -> String {
    use tractor_sweep::plot::{panels_svg, Panel, Series};
    let x: Vec<f64> = trace.rows.iter().map(|r| r.distance_m).collect();
    let col = |f: &dyn Fn(&StepRecord) -> f64| trace.rows.iter().map(f).collect::<Vec<f64>>();
    let series = |name: &str, colour: &'static str, f: &dyn Fn(&StepRecord) -> f64| Series {
        name: name.into(),
        colour,
        values: col(f),
    };
    let panels = [
        Panel {
            y_label: "speed (km/h)".into(),
            series: vec![
                series("target", "#222222", &|r| r.v_target_mps * 3.6),
                series("actual", "#d62728", &|r| r.v_mps * 3.6),
            ],
        },
        Panel {
            y_label: "slip (%)".into(),
            series: vec![
                series("front left", "#1f77b4", &|r| 100.0 * r.slip[0]),
                series("front right", "#aec7e8", &|r| 100.0 * r.slip[1]),
                series("rear left", "#ff7f0e", &|r| 100.0 * r.slip[2]),
                series("rear right", "#ffbb78", &|r| 100.0 * r.slip[3]),
            ],
        },
        Panel {
            y_label: "throttle (%)".into(),
            series: vec![series("throttle", "#2ca02c", &|r| 100.0 * r.throttle)],
        },
        Panel {
            y_label: "gear".into(),
            series: vec![series("gear", "#9467bd", &|r| f64::from(r.gear))],
        },
        Panel {
            y_label: "battery power (kW)".into(),
            series: vec![series("battery", "#8c564b", &|r| r.battery_power_kw)],
        },
    ];
    panels_svg(title, "distance (m)", &x, &panels)
}

/// A hybrid lane's trace columns after the battery-electric ones: the traction
/// motor in its own terms, engine, generator, ring, SOC and mode.
type HybridColumn = (&'static str, fn(&HybridRecord) -> String);

const HYBRID_COLUMNS: [HybridColumn; 9] = [
    ("traction_motor_speed_rpm", |h| {
        format!("{:.1}", h.motor_speed_rpm)
    }),
    ("traction_motor_torque_nm", |h| {
        format!("{:.2}", h.motor_torque_nm)
    }),
    ("engine_speed_rpm", |h| format!("{:.1}", h.engine_speed_rpm)),
    ("engine_torque_nm", |h| format!("{:.2}", h.engine_torque_nm)),
    ("engine_kw", |h| format!("{:.3}", h.engine_kw)),
    ("generator_kw", |h| format!("{:.3}", h.generator_kw)),
    ("ring_kw", |h| format!("{:.3}", h.ring_kw)),
    ("soc", |h| format!("{:.5}", h.soc)),
    ("mode", |h| {
        ["battery", "hybrid", "max"][usize::from(h.mode.min(2))].to_string()
    }),
];

fn write_trace(path: &std::path::Path, trace: &Trace, n_units: usize) -> Result<()> {
    let hybrid = trace.rows.first().is_some_and(|r| r.hybrid.is_some());
    tractor_sweep::io::write_atomic(path, |w| {
        let mut header: Vec<String> = TRACE_COLUMNS.iter().map(|c| c.0.to_string()).collect();
        for u in 0..n_units {
            header.extend(UNIT_COLUMNS.iter().map(|c| format!("{}_u{u}", c.0)));
        }
        header.push("battery_power_kw".into());
        if hybrid {
            header.extend(HYBRID_COLUMNS.iter().map(|c| c.0.to_string()));
        }
        writeln!(w, "{}", header.join(","))?;
        for r in &trace.rows {
            let mut row: Vec<String> = TRACE_COLUMNS.iter().map(|c| (c.1)(r)).collect();
            for u in 0..n_units {
                row.extend(UNIT_COLUMNS.iter().map(|c| (c.1)(r, u)));
            }
            row.push(format!("{:.3}", r.battery_power_kw));
            if let Some(h) = r.hybrid.filter(|_| hybrid) {
                row.extend(HYBRID_COLUMNS.iter().map(|c| (c.1)(&h)));
            }
            writeln!(w, "{}", row.join(","))?;
        }
        Ok(())
    })
    .with_context(|| format!("writing trace {}", path.display()))
}
