//! `simulate`: one candidate (by id, or by its design variables) on one
//! cycle, its time series written as a trace CSV (and plotted), its lane
//! figures printed.

use super::settings::InputArgs;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use tractor_sweep::maps::MachineType;
use tractor_sweep::model::lane::{StepRecord, Trace};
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
    let study = tractor_sweep::study::Study::load(a.inputs.sources())?;
    let cand = a.candidate(&study.inputs)?;
    let yi = study.cycle_index("--cycle", &a.cycle)?;
    let tractor_sweep::study::evaluate::Traced {
        metrics: m,
        trace,
        n_units,
        ..
    } = study.trace(&cand, yi, a.every_s)?;
    let inputs = &study.inputs;
    let sim = &inputs.config.sim;
    write_trace(&a.trace, &trace, n_units)?;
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
        print_hybrid_metrics(&a.cycle, &m, d.width_m, sim);
    } else {
        print_metrics(&a.cycle, &m, d.width_m, sim);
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

fn write_trace(path: &std::path::Path, trace: &Trace, n_units: usize) -> Result<()> {
    tractor_sweep::io::write_atomic(path, |w| {
        tractor_sweep::report::trace::write_csv(w, trace, n_units)
    })
    .with_context(|| format!("writing trace {}", path.display()))
}
