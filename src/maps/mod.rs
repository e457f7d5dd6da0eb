//! Efficiency maps (MODEL.md §4): format, loader, generators, validation, plots.

pub mod grid;

pub use grid::{EffMap, Grid, Lookup, MachineType, MapMeta, Scaled};

/// The maps of one machine type, all on one grid so a lookup computes its cell once:
/// motor, inverter, and the gearbox with one and with two gears (over motor-side speed and torque).
#[derive(Debug, Clone, PartialEq)]
pub struct MachineMaps {
    pub motor: EffMap,
    pub inverter: EffMap,
    /// Index 0: single-speed gearbox, 1: two-speed gearbox.
    pub gearbox: [EffMap; 2],
}

/// All maps the simulation uses, one set per machine type.
#[derive(Debug, Clone, PartialEq)]
pub struct Library {
    pub psm: MachineMaps,
    pub im: MachineMaps,
}

impl Library {
    pub fn machine(&self, t: MachineType) -> &MachineMaps {
        match t {
            MachineType::Psm => &self.psm,
            MachineType::Im => &self.im,
        }
    }
}
