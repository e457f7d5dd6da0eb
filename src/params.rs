//! Tractor, tire–soil and simulation parameters (docs/model.md §2, §6, §7).
//! Every symbol of docs/model.md has a field here; `Default` is the docs/model.md value.

use serde::{Deserialize, Deserializer, Serialize};

pub const G: f64 = 9.81;

/// One tire (docs/model.md §2): width b, diameter d, deflection δ, section height h.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tire {
    pub width_m: f64,
    pub diameter_m: f64,
    pub deflection_m: f64,
    pub section_height_m: f64,
    pub wheel_mass_kg: f64,
}

impl Tire {
    /// The front tire of the method paper's tractor, 540/65 R24.
    pub const FRONT_540_65_R24: Tire = Tire {
        width_m: 0.532,
        diameter_m: 1.312,
        deflection_m: 0.0830,
        section_height_m: 0.3458,
        wheel_mass_kg: 171.0,
    };
    /// The rear tire, 650/60 R38.
    pub const REAR_650_60_R38: Tire = Tire {
        width_m: 0.677,
        diameter_m: 1.735,
        deflection_m: 0.1185,
        section_height_m: 0.4062,
        wheel_mass_kg: 266.0,
    };
    /// r = d/2 − (2/3)·δ.
    pub fn rolling_radius_m(&self) -> f64 {
        self.diameter_m / 2.0 - 2.0 / 3.0 * self.deflection_m
    }
    /// J = ½·m_wheel·r².
    pub fn inertia_kgm2(&self) -> f64 {
        let r = self.rolling_radius_m();
        0.5 * self.wheel_mass_kg * r * r
    }
}

/// A `[tractor.*_tire]` table whose every field is optional: missing ones are
/// the default tire's of that axle (front and rear defaults differ, so serde's
/// per-field defaults cannot express it).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialTire {
    width_m: Option<f64>,
    diameter_m: Option<f64>,
    deflection_m: Option<f64>,
    section_height_m: Option<f64>,
    wheel_mass_kg: Option<f64>,
}

impl PartialTire {
    fn over(self, base: Tire) -> Tire {
        Tire {
            width_m: self.width_m.unwrap_or(base.width_m),
            diameter_m: self.diameter_m.unwrap_or(base.diameter_m),
            deflection_m: self.deflection_m.unwrap_or(base.deflection_m),
            section_height_m: self.section_height_m.unwrap_or(base.section_height_m),
            wheel_mass_kg: self.wheel_mass_kg.unwrap_or(base.wheel_mass_kg),
        }
    }
}

fn front_tire_over_default<'de, D: Deserializer<'de>>(d: D) -> Result<Tire, D::Error> {
    Ok(PartialTire::deserialize(d)?.over(Tire::FRONT_540_65_R24))
}

fn rear_tire_over_default<'de, D: Deserializer<'de>>(d: D) -> Result<Tire, D::Error> {
    Ok(PartialTire::deserialize(d)?.over(Tire::REAR_650_60_R38))
}

/// Coefficient set of the Brixius-type tire–soil equations (docs/model.md §6):
/// GT(s) = gt_a·(1 − e^(−gt_b·Bn))·(1 − e^(−gt_c·s)) + gt_d,
/// ρ(s) = rr_a/Bn + rr_b·s/√Bn + rr_c.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SoilCoefficients {
    pub gt_a: f64,
    pub gt_b: f64,
    pub gt_c: f64,
    pub gt_d: f64,
    pub rr_a: f64,
    pub rr_b: f64,
    pub rr_c: f64,
    /// Multi-pass: CI_r = CI·(1 + mp_a·e^(−mp_b·Bn_f)).
    pub mp_a: f64,
    pub mp_b: f64,
}

impl SoilCoefficients {
    /// The set docs/model.md §6 gives (the method paper's).
    pub const MODEL: Self = Self {
        gt_a: 0.88,
        gt_b: 0.08,
        gt_c: 7.0,
        gt_d: 0.03,
        rr_a: 1.2,
        rr_b: 0.5,
        rr_c: 0.03,
        mp_a: 1.8,
        mp_b: 0.11,
    };
    /// Brixius (1987) original coefficients.
    pub const BRIXIUS_1987: Self = Self {
        gt_a: 0.88,
        gt_b: 0.1,
        gt_c: 7.5,
        gt_d: 0.04,
        rr_a: 1.0,
        rr_b: 0.5,
        rr_c: 0.04,
        mp_a: 1.8,
        mp_b: 0.11,
    };
}

impl Default for SoilCoefficients {
    fn default() -> Self {
        Self::MODEL
    }
}

/// The tractor of the method paper, Tables A1 and A3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Tractor {
    pub mass_kg: f64,
    pub mass_front_kg: f64,
    pub mass_rear_kg: f64,
    pub wheelbase_m: f64,
    pub h_cog_m: f64,
    pub h_hitch_m: f64,
    #[serde(deserialize_with = "front_tire_over_default")]
    pub front_tire: Tire,
    #[serde(deserialize_with = "rear_tire_over_default")]
    pub rear_tire: Tire,
    pub c_w: f64,
    pub rho_air_kg_m3: f64,
    pub frontal_area_m2: f64,
    pub eta_diff: f64,
    pub i_diff: f64,
    pub eta_final_drive: f64,
    pub i_final_drive: f64,
    pub eta_transfer: f64,
    pub v_max_kmh: f64,
    pub v_shift_kmh: f64,
    /// Overall ratio of a four-wheel-individual wheel unit (0: the motor's
    /// n_max at v_max on its wheel, as the other topologies' top gear).
    pub wheel_unit_ratio: f64,
    /// Efficiency of a wheel unit's reducer (constant; the 4WID paper's 0.94).
    pub eta_wheel_unit: f64,
}

impl Default for Tractor {
    fn default() -> Self {
        Self {
            mass_kg: 6380.0,
            mass_front_kg: 2320.0,
            mass_rear_kg: 4060.0,
            wheelbase_m: 2.42,
            h_cog_m: 0.5,
            h_hitch_m: 0.5,
            front_tire: Tire::FRONT_540_65_R24,
            rear_tire: Tire::REAR_650_60_R38,
            c_w: 0.9,
            rho_air_kg_m3: 1.2,
            frontal_area_m2: 5.6,
            eta_diff: 0.97,
            i_diff: 4.0,
            eta_final_drive: 0.98,
            i_final_drive: 7.0,
            eta_transfer: 0.96,
            v_max_kmh: 50.0,
            v_shift_kmh: 15.0,
            wheel_unit_ratio: 0.0,
            eta_wheel_unit: 0.94,
        }
    }
}

impl Tractor {
    /// COG to rear axle, l_r = L·m_front/m (docs/model.md §2 corrects the paper's table).
    pub fn l_r_m(&self) -> f64 {
        self.wheelbase_m * self.mass_front_kg / self.mass_kg
    }
    /// COG to front axle, l_f = L·m_rear/m.
    pub fn l_f_m(&self) -> f64 {
        self.wheelbase_m * self.mass_rear_kg / self.mass_kg
    }
    /// Transfer-case ratio of the central motor: equal circumferential speed.
    pub fn i_transfer(&self) -> f64 {
        self.rear_tire.rolling_radius_m() / self.front_tire.rolling_radius_m()
    }
}

/// The tire model of a cycle (`[sim.tire]`): Brixius (the default, with
/// `sim.soil`), the 4WID paper's Magic Formula on soil, or the hybrid paper's
/// LuGre in its steady state for firm ground.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TireModelKind {
    Brixius,
    MagicFormula,
    Lugre,
}

impl TireModelKind {
    pub fn as_str(self) -> &'static str {
        match self {
            TireModelKind::Brixius => "brixius",
            TireModelKind::MagicFormula => "magic_formula",
            TireModelKind::Lugre => "lugre",
        }
    }
}

/// A built-in Magic Formula soil set of the 4WID paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MagicFormulaSet {
    /// B 4.3, C 1.6, D 0.62, E 1.
    Soft,
    /// B 5.5, C 1.4, D 0.94, E 1.
    Hard,
}

/// GT(s) = D·sin(C·arctan(B·s − E·(B·s − arctan(B·s)))) as the gross traction
/// ratio (the 4WID paper). `set` picks a built-in set and then overrides b..e.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MagicFormula {
    pub set: Option<MagicFormulaSet>,
    pub b: f64,
    pub c: f64,
    pub d: f64,
    pub e: f64,
}

impl MagicFormula {
    pub const SOFT: Self = Self {
        set: None,
        b: 4.3,
        c: 1.6,
        d: 0.62,
        e: 1.0,
    };
    pub const HARD: Self = Self {
        set: None,
        b: 5.5,
        c: 1.4,
        d: 0.94,
        e: 1.0,
    };
    /// The coefficients in use: the named set's when `set` is given.
    pub fn coefficients(&self) -> Self {
        match self.set {
            Some(MagicFormulaSet::Soft) => Self::SOFT,
            Some(MagicFormulaSet::Hard) => Self::HARD,
            None => Self { set: None, ..*self },
        }
    }
}

impl Default for MagicFormula {
    fn default() -> Self {
        Self::SOFT
    }
}

/// LuGre in its distributed steady state as a friction–slip curve (Canudas de
/// Wit, Tsiotras, Velenis, Basset and Gissinger, "Dynamic friction models for
/// road/tire longitudinal interaction", Vehicle System Dynamics 39(3), 2003):
/// μ(s) = g·(1 − (1 − e^(−z))/z) + σ₂·v_r with z = σ₀·L·|s|/g,
/// g = μ_c + (μ_s − μ_c)·e^(−√(|v_r|/v_s)), v_r = |s|·v. Defaults are that
/// paper's dry-asphalt set; rolling resistance is a constant ratio on firm ground.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LuGre {
    pub mu_c: f64,
    pub mu_s: f64,
    pub v_s_mps: f64,
    pub sigma0_per_m: f64,
    pub sigma2_s_per_m: f64,
    pub patch_length_m: f64,
    pub rolling_resistance: f64,
}

impl Default for LuGre {
    fn default() -> Self {
        Self {
            mu_c: 0.5,
            mu_s: 0.9,
            v_s_mps: 12.5,
            sigma0_per_m: 40.0,
            sigma2_s_per_m: 0.0018,
            patch_length_m: 0.25,
            rolling_resistance: 0.02,
        }
    }
}

/// A cycle's entry in `[sim.tire.cycles]`: a model name, or a table naming the
/// model and a built-in Magic Formula set (`{ model = "magic_formula", set = "hard" }`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum CycleTire {
    Model(TireModelKind),
    Table {
        model: TireModelKind,
        #[serde(skip_serializing_if = "Option::is_none")]
        set: Option<MagicFormulaSet>,
    },
}

/// The table form of [`CycleTire`], refusing unknown keys (an untagged
/// enum's struct variant would drop a misspelt `set` silently).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CycleTireTable {
    model: TireModelKind,
    #[serde(default)]
    set: Option<MagicFormulaSet>,
}

impl<'de> Deserialize<'de> for CycleTire {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{value::MapAccessDeserializer, IntoDeserializer, MapAccess, Visitor};
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = CycleTire;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a tire model (\"brixius\", \"magic_formula\", \"lugre\") or a table \
                     { model = …, set = … }",
                )
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<CycleTire, E> {
                TireModelKind::deserialize(s.into_deserializer()).map(CycleTire::Model)
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<CycleTire, A::Error> {
                let t = CycleTireTable::deserialize(MapAccessDeserializer::new(map))?;
                Ok(CycleTire::Table {
                    model: t.model,
                    set: t.set,
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// `[sim.tire]`: the model for every cycle, per-cycle exceptions, and the
/// Magic Formula and LuGre coefficients.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TireSettings {
    pub model: TireModelKind,
    /// Cycle name → model, e.g. `transport = "lugre"`.
    pub cycles: std::collections::BTreeMap<String, CycleTire>,
    pub magic_formula: MagicFormula,
    pub lugre: LuGre,
}

impl Default for TireSettings {
    fn default() -> Self {
        Self {
            model: TireModelKind::Brixius,
            cycles: Default::default(),
            magic_formula: MagicFormula::default(),
            lugre: LuGre::default(),
        }
    }
}

impl TireSettings {
    /// The model of a cycle.
    pub fn model_for(&self, cycle: &str) -> TireModelKind {
        match self.cycles.get(cycle) {
            Some(CycleTire::Model(m)) | Some(CycleTire::Table { model: m, .. }) => *m,
            None => self.model,
        }
    }
    /// The settings a cycle runs with: its Magic Formula set applied.
    pub fn for_cycle(&self, cycle: &str) -> TireSettings {
        let mut out = self.clone();
        if let Some(CycleTire::Table { set: Some(s), .. }) = self.cycles.get(cycle) {
            out.magic_formula.set = Some(*s);
        }
        out
    }
}

/// Slip-target traction control (the 4WID paper): a unit whose wheels slip
/// above `upper` has its torque lowered until the slip is back in
/// [`lower`, `upper`], then restored. Off by default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SlipControl {
    pub enabled: bool,
    pub lower: f64,
    pub upper: f64,
    /// Rate at which the torque factor falls while the slip is above `upper` (1/s).
    pub down_per_s: f64,
    /// Rate at which it is restored while the slip is below `lower` (1/s).
    pub up_per_s: f64,
    /// The factor never falls below this.
    pub min_factor: f64,
}

impl Default for SlipControl {
    fn default() -> Self {
        Self {
            enabled: false,
            lower: 0.10,
            upper: 0.20,
            down_per_s: 2.0,
            up_per_s: 1.0,
            min_factor: 0.2,
        }
    }
}

/// Driver, numerics, feasibility and battery settings (docs/model.md §6, §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    pub dt_s: f64,
    pub v_min_mps: f64,
    /// Preview time T_p of the single-point preview driver.
    pub preview_s: f64,
    /// Integral gain on the speed error, (m/s²) per (m/s·s).
    pub driver_ki: f64,
    /// Anti-windup bound of the integral term, m/s².
    pub driver_integral_max: f64,
    /// Throttle at or above this counts as full throttle.
    pub full_throttle: f64,
    /// Feasibility thresholds per cycle.
    pub max_full_throttle_s: f64,
    pub max_stall_s: f64,
    /// A lane stops after this multiple of the recorded duration (a stalled
    /// design would otherwise never reach the end of the cycle).
    pub time_limit_factor: f64,
    /// A lane stalled for longer than this ends there (it is infeasible either
    /// way; simulating it to the time limit only costs time).
    pub abort_stall_s: f64,
    pub battery_kwh: f64,
    pub aux_electric_kw: f64,
    /// Slip at which traction control limits the drive torque.
    pub slip_limit: f64,
    pub soil: SoilCoefficients,
    pub tire: TireSettings,
    pub slip_control: SlipControl,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt_s: 0.02,
            v_min_mps: 0.1,
            preview_s: 0.5,
            driver_ki: 0.5,
            driver_integral_max: 1.0,
            full_throttle: 0.999,
            max_full_throttle_s: 10.0,
            max_stall_s: 10.0,
            time_limit_factor: 3.0,
            abort_stall_s: 60.0,
            battery_kwh: 100.0,
            aux_electric_kw: 0.0,
            slip_limit: 0.6,
            soil: SoilCoefficients::MODEL,
            tire: TireSettings::default(),
            slip_control: SlipControl::default(),
        }
    }
}
