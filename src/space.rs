//! The full-factorial design space (MODEL.md §3): one candidate per combination
//! of topology, machine types, gear count, motor powers and gear step.

use crate::maps::MachineType;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Topology {
    /// One motor per axle; only the rear axle has gears.
    AxleIndividual,
    /// One motor; a transfer case couples both axles.
    CentralMotor,
}

impl Topology {
    pub fn as_str(self) -> &'static str {
        match self {
            Topology::AxleIndividual => "axle_individual",
            Topology::CentralMotor => "central_motor",
        }
    }
}

impl std::fmt::Display for Topology {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One drivetrain design. For the central motor both machine fields hold the
/// central machine's type and only `power_central_kw` is non-zero; for the
/// axle-individual topology `power_central_kw` is 0. Single-speed designs have
/// `gear_step` 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    pub id: usize,
    pub topology: Topology,
    pub machine_front: MachineType,
    pub machine_rear: MachineType,
    pub gears: u32,
    pub power_front_kw: f64,
    pub power_rear_kw: f64,
    pub power_central_kw: f64,
    pub gear_step: f64,
}

impl Candidate {
    pub fn installed_power_kw(&self) -> f64 {
        self.power_front_kw + self.power_rear_kw + self.power_central_kw
    }
}
