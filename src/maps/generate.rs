//! Samples the loss models on each machine's grid and writes the project's maps
//! (`tractor-sweep maps generate`). All four maps of a machine share one grid
//! (speed 0..n_max, torque 0..T_max of the reference motor) and one envelope;
//! the grid is full: points above the envelope carry the extrapolated model.

use super::grid::{EffMap, Grid, MachineType, MapMeta};
use super::loss::{self, GearboxParams, ImParams, InverterParams, MotorPoint, PsmParams};
use std::f64::consts::PI;

/// Points per axis of the generated grids (100 steps).
pub const GRID_POINTS: usize = 101;

/// The reference motor a machine type's maps are generated for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rating {
    pub power_kw: f64,
    pub max_torque_nm: f64,
    pub max_speed_rpm: f64,
}

impl Rating {
    pub fn of(t: MachineType) -> Rating {
        match t {
            MachineType::Psm => Rating {
                power_kw: 150.0,
                max_torque_nm: 310.0,
                max_speed_rpm: 16_000.0,
            },
            MachineType::Im => Rating {
                power_kw: 150.0,
                max_torque_nm: 300.0,
                max_speed_rpm: 12_000.0,
            },
        }
    }
    /// Corner speed of the envelope: P/T_max.
    pub fn base_speed_rpm(&self) -> f64 {
        self.power_kw * 1000.0 / self.max_torque_nm * 30.0 / PI
    }
    pub fn grid(&self) -> Grid {
        Grid {
            speed_step_rpm: self.max_speed_rpm / (GRID_POINTS - 1) as f64,
            torque_step_nm: self.max_torque_nm / (GRID_POINTS - 1) as f64,
            n_speed: GRID_POINTS,
            n_torque: GRID_POINTS,
        }
    }
    /// T_max(n) = min(T_max, P/ω): constant torque, then constant power.
    pub fn envelope(&self, speed_rpm: f64) -> f64 {
        let w = loss::omega(speed_rpm);
        if w <= 0.0 {
            self.max_torque_nm
        } else {
            self.max_torque_nm.min(self.power_kw * 1000.0 / w)
        }
    }
}

fn motor_point(t: MachineType, n: f64, tq: f64) -> MotorPoint {
    match t {
        MachineType::Psm => loss::psm_point(&PsmParams::default(), n, tq),
        MachineType::Im => loss::im_point(&ImParams::default(), n, tq),
    }
}

fn sample(
    t: MachineType,
    component: &str,
    gears: u32,
    generator: &str,
    f: impl Fn(f64, f64) -> f64,
) -> EffMap {
    let r = Rating::of(t);
    let grid = r.grid();
    let mut eta = vec![0.0; grid.n_speed * grid.n_torque];
    for j in 0..grid.n_torque {
        for i in 0..grid.n_speed {
            eta[j * grid.n_speed + i] = f(grid.speed_rpm(i), grid.torque_nm(j));
        }
    }
    let name = if component == "gearbox" {
        format!("{t}_gearbox_{gears}")
    } else {
        format!("{t}_{component}")
    };
    EffMap {
        meta: MapMeta {
            name,
            component: component.into(),
            machine: t,
            reference_power_kw: r.power_kw,
            base_speed_rpm: r.base_speed_rpm(),
            max_speed_rpm: r.max_speed_rpm,
            max_torque_nm: r.max_torque_nm,
            gears,
            generator: generator.into(),
        },
        grid,
        eta,
        torque_max_nm: (0..grid.n_speed)
            .map(|i| r.envelope(grid.speed_rpm(i)))
            .collect(),
    }
}

pub fn motor_map(t: MachineType) -> EffMap {
    let gen = match t {
        MachineType::Psm => "tractor-sweep maps generate: PSM loss model (copper, iron, friction/windage), maps/README.md",
        MachineType::Im => "tractor-sweep maps generate: IM loss model (stator/rotor copper, iron, additional, mechanical), maps/README.md",
    };
    sample(t, "motor", 0, gen, |n, tq| {
        motor_point(t, n, tq).efficiency()
    })
}

pub fn inverter_map(t: MachineType) -> EffMap {
    let p = InverterParams::default();
    sample(
        t,
        "inverter",
        0,
        "tractor-sweep maps generate: IGBT inverter (conduction + switching) on the motor's current and voltage, maps/README.md",
        |n, tq| loss::inverter_efficiency(&p, &motor_point(t, n, tq)),
    )
}

pub fn gearbox_map(t: MachineType, gears: u32) -> EffMap {
    let p = GearboxParams::with_gears(gears);
    sample(
        t,
        "gearbox",
        gears,
        "tractor-sweep maps generate: two-shaft spur gearbox (mesh + bearing/churning drag), maps/README.md",
        |n, tq| loss::gearbox_efficiency(&p, n, tq),
    )
}

/// The eight maps of the project in file order: per machine motor, inverter, gearbox 1, 2.
pub fn all_maps() -> Vec<EffMap> {
    MachineType::ALL
        .iter()
        .flat_map(|&t| {
            [
                motor_map(t),
                inverter_map(t),
                gearbox_map(t, 1),
                gearbox_map(t, 2),
            ]
        })
        .collect()
}
