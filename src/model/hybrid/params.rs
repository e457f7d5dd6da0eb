//! The `[hybrid]` configuration section: component sizes of the hybrid paper's
//! design point, engine, generator, battery, supervisor and transmission
//! parameters. Ranges and their reasons are in src/default.toml and enforced by
//! `config::validate_hybrid`.

use crate::maps::MachineType;
use serde::{Deserialize, Serialize};

/// `[hybrid]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HybridParams {
    /// Traction motor rated power (the paper's 264 kW).
    pub motor_kw: f64,
    pub motor_machine: MachineType,
    /// Traction motor base speed (the paper's 3,500 rpm; 0: the map's): the
    /// map's speed axis is scaled to it as its torque axis is to `motor_kw`.
    pub motor_base_speed_rpm: f64,
    pub engine: EngineParams,
    pub generator: GeneratorParams,
    pub battery: ShepherdParams,
    pub supervisor: SupervisorParams,
    pub amt: AmtParams,
    pub cvt: CvtParams,
    pub planetary: PlanetaryParams,
}

impl Default for HybridParams {
    fn default() -> Self {
        Self {
            motor_kw: 264.0,
            motor_machine: MachineType::Psm,
            motor_base_speed_rpm: 3500.0,
            engine: EngineParams::default(),
            generator: GeneratorParams::default(),
            battery: ShepherdParams::default(),
            supervisor: SupervisorParams::default(),
            amt: AmtParams::default(),
            cvt: CvtParams::default(),
            planetary: PlanetaryParams::default(),
        }
    }
}

/// `[hybrid.engine]`: the diesel, its map scaled to `power_kw` (torque axis
/// ×k = P/P_ref, as the electric machines), first-order torque response, fuel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineParams {
    pub power_kw: f64,
    /// τ of T += (T_cmd − T)·(1 − e^(−dt/τ)).
    pub time_constant_s: f64,
    pub fuel_lhv_mj_kg: f64,
    pub fuel_density_kg_l: f64,
}

impl Default for EngineParams {
    fn default() -> Self {
        Self {
            power_kw: 157.0,
            time_constant_s: 0.3,
            fuel_lhv_mj_kg: 43.0,
            fuel_density_kg_l: 0.835,
        }
    }
}

/// `[hybrid.generator]`: a PSM/IM machine from the electric maps, scaled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeneratorParams {
    pub power_kw: f64,
    pub machine: MachineType,
    /// Generator speed over engine speed (0: the generator's n_max at the
    /// engine's rated speed).
    pub ratio: f64,
}

impl Default for GeneratorParams {
    fn default() -> Self {
        Self {
            power_kw: 141.0,
            machine: MachineType::Psm,
            ratio: 0.0,
        }
    }
}

/// `[hybrid.battery]`: Shepherd cell and pack (see battery.rs for the layout).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShepherdParams {
    /// Cell constant voltage E₀.
    pub cell_e0_v: f64,
    /// Cell internal resistance R.
    pub cell_r_ohm: f64,
    /// Polarisation voltage K.
    pub cell_k_v: f64,
    /// Exponential-zone amplitude A and inverse time constant B.
    pub cell_a_v: f64,
    pub cell_b_per_ah: f64,
    /// Cell capacity Q (Ah).
    pub cell_capacity_ah: f64,
    pub pack_voltage_v: f64,
    pub pack_energy_kwh: f64,
    pub discharge_power_kw: f64,
    pub charge_power_kw: f64,
    /// Usable SOC window of the pack (the supervisor's band lies inside it).
    pub soc_min: f64,
    pub soc_max: f64,
    pub soc_initial: f64,
}

impl Default for ShepherdParams {
    fn default() -> Self {
        Self {
            cell_e0_v: 2.5466,
            cell_r_ohm: 0.355e-3,
            cell_k_v: 4.3891e-4,
            cell_a_v: 0.2,
            cell_b_per_ah: 3.2,
            cell_capacity_ah: 18.94,
            pack_voltage_v: 792.0,
            pack_energy_kwh: 15.0,
            discharge_power_kw: 158.0,
            charge_power_kw: 158.0,
            soc_min: 0.1,
            soc_max: 0.95,
            soc_initial: 0.6,
        }
    }
}

/// `[hybrid.supervisor]`: the rule-based energy management (supervisor.rs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorParams {
    /// Below this bus demand the engine may stay off (battery mode).
    pub p_d_min_kw: f64,
    /// The engine's power in hybrid mode.
    pub p_d_opt_kw: f64,
    pub soc_low: f64,
    pub soc_upp: f64,
    /// Most battery power (either way) in hybrid mode; above P_d,opt + P_b,max: max mode.
    pub p_b_max_kw: f64,
    /// Generator-path efficiency the supervisor plans with (bus power = η·engine power).
    pub generator_efficiency: f64,
}

impl Default for SupervisorParams {
    fn default() -> Self {
        Self {
            p_d_min_kw: 30.0,
            p_d_opt_kw: 110.0,
            soc_low: 0.4,
            soc_upp: 0.8,
            p_b_max_kw: 80.0,
            generator_efficiency: 0.93,
        }
    }
}

/// `[hybrid.amt]`: two-gear automated manual transmission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AmtParams {
    pub gear_1_ratio: f64,
    pub gear_2_ratio: f64,
    pub shift_up_kmh: f64,
    pub shift_down_kmh: f64,
    pub efficiency: f64,
}

impl Default for AmtParams {
    fn default() -> Self {
        Self {
            gear_1_ratio: 1.5,
            gear_2_ratio: 1.3,
            shift_up_kmh: 12.0,
            shift_down_kmh: 10.0,
            efficiency: 0.97,
        }
    }
}

/// `[hybrid.cvt]`: variator ratio range and efficiency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CvtParams {
    pub ratio_min: f64,
    pub ratio_max: f64,
    pub efficiency: f64,
}

impl Default for CvtParams {
    fn default() -> Self {
        Self {
            ratio_min: 1.2,
            ratio_max: 7.0,
            efficiency: 0.97,
        }
    }
}

/// `[hybrid.planetary]`: planetary gear sets and the torque coupler.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanetaryParams {
    /// k = z_R/z_S of the power-split set (the paper's 2.53).
    pub ring_sun_ratio: f64,
    /// k of the double arrangement's second set (motor reduction, carrier fixed).
    pub second_ring_sun_ratio: f64,
    /// Basic (carrier-fixed) efficiency η₀ of one set: two meshes.
    pub basic_efficiency: f64,
    pub coupler_efficiency: f64,
    /// Vehicle speed at which the ring (output shaft) turns at the engine's
    /// rated speed: fixes the output ratio of the power-split designs.
    pub ring_at_rated_kmh: f64,
}

impl Default for PlanetaryParams {
    fn default() -> Self {
        Self {
            ring_sun_ratio: 2.53,
            second_ring_sun_ratio: 2.53,
            basic_efficiency: 0.97,
            coupler_efficiency: 0.98,
            ring_at_rated_kmh: 20.0,
        }
    }
}
