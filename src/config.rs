//! The run configuration: tractor (docs/model.md §2), simulation and feasibility
//! settings (§6, §7) and the design space (§3), read from TOML.
//!
//! `Config::default()` is the embedded `src/default.toml`; a user file needs
//! only the fields it changes (every section and field has a default) and a
//! misspelt field is refused. `validate` refuses out-of-range values naming the
//! field and the value. A new section is one more field with `#[serde(default)]`
//! and one more `validate_*` call.

use crate::cycle::PreprocessParams;
use crate::error::{fmt_num, Error, Result};
use crate::gpu::GpuParams;
use crate::model::hybrid::HybridParams;
use crate::objectives::ObjectivesConfig;
use crate::params::{SimParams, SoilCoefficients, Tire, Tractor};
use crate::plausible::{range, Check, Q};
use crate::space::{PowerRange, SpaceConfig, StepRange};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The embedded default configuration file.
pub const DEFAULT_TOML: &str = include_str!("default.toml");

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    #[serde(default)]
    pub tractor: Tractor,
    #[serde(default)]
    pub sim: SimParams,
    #[serde(default)]
    pub space: SpaceConfig,
    #[serde(default)]
    pub preprocess: PreprocessParams,
    #[serde(default)]
    pub gpu: GpuParams,
    #[serde(default)]
    pub hybrid: HybridParams,
    #[serde(default)]
    pub objectives: ObjectivesConfig,
}

impl Default for Config {
    /// The embedded `default.toml` (equal to the Rust defaults; a test says so).
    fn default() -> Self {
        Self::from_toml_str(DEFAULT_TOML, "default.toml").expect("embedded default.toml parses")
    }
}

impl Config {
    /// Reads, parses and validates a TOML config file.
    pub fn from_file(path: &Path) -> Result<Config> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let text = crate::error::utf8_text(path, bytes, false)?;
        let name = path.display().to_string();
        let cfg = Self::from_toml_str(&text, &name)?;
        cfg.validate_in(&name)?;
        Ok(cfg)
    }

    /// Parses TOML text (no validation); `source_name` goes into errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Config> {
        toml::from_str(text).map_err(|e| parse_error(text, source_name, &e))
    }

    /// The config as TOML text (what `from_toml_str` reads back).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("config serializes to TOML")
    }

    /// Refuses out-of-range values with `Error::Config` naming field and value.
    pub fn validate(&self) -> Result<()> {
        self.validate_in("config")
    }

    fn validate_in(&self, source: &str) -> Result<()> {
        let c = Check::new(source);
        validate_tractor(&c, &self.tractor)?;
        validate_sim(&c, &self.sim)?;
        validate_space(&c, &self.space)?;
        self.preprocess.validate(&c)?;
        validate_hybrid(&c, &self.hybrid)?;
        validate_hybrid_space(&c, &self.space, &self.hybrid)?;
        validate_power_to_mass(&c, self)?;
        if let Some((field, value, reason)) = self.objectives.structure_error() {
            return Err(c.fail(&field, value, reason));
        }
        self.gpu.validate().map_err(|e| match e {
            Error::Config {
                field,
                value,
                reason,
                ..
            } => c.fail(&field, value, reason),
            other => other,
        })?;
        Ok(())
    }
}

/// A parse error naming the key's dotted path, its value and line, and for
/// an unknown key the nearest known names.
fn parse_error(text: &str, source_name: &str, e: &toml::de::Error) -> Error {
    let t = crate::tomlerr::TomlError::new(text, e);
    let value = match t.text.split_once('=') {
        Some((_, v)) => v.trim().to_string(),
        None => String::new(),
    };
    Error::Config {
        source_name: source_name.to_string(),
        field: if t.path.is_empty() {
            "(file)".into()
        } else {
            t.path
        },
        value,
        reason: format!("line {}: {}", t.line, t.message),
    }
}

fn validate_tire(c: &Check, name: &str, t: &Tire) -> Result<()> {
    let f = |x: &str| format!("{name}.{x}");
    c.q(Q::TireWidth, &f("width_m"), t.width_m)?;
    c.q(Q::TireDiameter, &f("diameter_m"), t.diameter_m)?;
    c.q(Q::TireDeflection, &f("deflection_m"), t.deflection_m)?;
    c.q(
        Q::TireSectionHeight,
        &f("section_height_m"),
        t.section_height_m,
    )?;
    c.q(Q::WheelMass, &f("wheel_mass_kg"), t.wheel_mass_kg)?;
    let r = t.rolling_radius_m();
    if r.is_nan() || r <= 0.0 {
        return Err(c.fail(
            &format!("{name}.deflection_m"),
            t.deflection_m,
            format!(
                "rolling radius d/2 − (2/3)·δ = {} m must be > 0",
                t.rolling_radius_m()
            ),
        ));
    }
    Ok(())
}

fn validate_tractor(c: &Check, t: &Tractor) -> Result<()> {
    c.q(Q::TractorMass, "tractor.mass_kg", t.mass_kg)?;
    c.qs(
        Q::AxleMass,
        &[
            ("tractor.mass_front_kg", t.mass_front_kg),
            ("tractor.mass_rear_kg", t.mass_rear_kg),
        ],
    )?;
    let axle_sum = t.mass_front_kg + t.mass_rear_kg;
    let off = (axle_sum - t.mass_kg).abs();
    if off.is_nan() || off > 1.0 {
        return Err(c.fail(
            "tractor.mass_kg",
            t.mass_kg,
            format!("must equal mass_front_kg + mass_rear_kg = {axle_sum} kg within 1 kg"),
        ));
    }
    c.q(Q::Wheelbase, "tractor.wheelbase_m", t.wheelbase_m)?;
    c.q(Q::CogHeight, "tractor.h_cog_m", t.h_cog_m)?;
    c.q(Q::HitchHeight, "tractor.h_hitch_m", t.h_hitch_m)?;
    validate_tire(c, "tractor.front_tire", &t.front_tire)?;
    validate_tire(c, "tractor.rear_tire", &t.rear_tire)?;
    c.q(Q::DragCoefficient, "tractor.c_w", t.c_w)?;
    c.q(Q::AirDensity, "tractor.rho_air_kg_m3", t.rho_air_kg_m3)?;
    c.q(Q::FrontalArea, "tractor.frontal_area_m2", t.frontal_area_m2)?;
    c.qs(
        Q::Efficiency,
        &[
            ("tractor.eta_diff", t.eta_diff),
            ("tractor.eta_final_drive", t.eta_final_drive),
            ("tractor.eta_transfer", t.eta_transfer),
        ],
    )?;
    c.qs(
        Q::AxleRatio,
        &[
            ("tractor.i_diff", t.i_diff),
            ("tractor.i_final_drive", t.i_final_drive),
        ],
    )?;
    c.q(Q::TopSpeed, "tractor.v_max_kmh", t.v_max_kmh)?;
    c.within(
        "tractor.v_shift_kmh",
        t.v_shift_kmh,
        0.0,
        t.v_max_kmh,
        "km/h (v_max_kmh)",
    )?;
    c.q(
        Q::WheelUnitRatio,
        "tractor.wheel_unit_ratio",
        t.wheel_unit_ratio,
    )?;
    c.q(Q::Efficiency, "tractor.eta_wheel_unit", t.eta_wheel_unit)?;
    Ok(())
}

fn validate_soil(c: &Check, s: &SoilCoefficients) -> Result<()> {
    for (q, field, v) in [
        (Q::SoilGtA, "sim.soil.gt_a", s.gt_a),
        (Q::SoilGtB, "sim.soil.gt_b", s.gt_b),
        (Q::SoilGtC, "sim.soil.gt_c", s.gt_c),
        (Q::SoilGtD, "sim.soil.gt_d", s.gt_d),
        (Q::SoilRrA, "sim.soil.rr_a", s.rr_a),
        (Q::SoilRrB, "sim.soil.rr_b", s.rr_b),
        (Q::SoilRrC, "sim.soil.rr_c", s.rr_c),
        (Q::SoilMpA, "sim.soil.mp_a", s.mp_a),
        (Q::SoilMpB, "sim.soil.mp_b", s.mp_b),
    ] {
        c.q(q, field, v)?;
    }
    Ok(())
}

fn validate_sim(c: &Check, s: &SimParams) -> Result<()> {
    // `converge` measures up to 50 ms; above 0.1 s the driver's 0.5 s preview
    // and the map lookups would be sampled too coarsely to mean anything.
    if !(s.dt_s >= 1e-5 && s.dt_s <= 0.1) {
        return Err(c.fail("sim.dt_s", fmt_num(s.dt_s), "must be in [1e-5, 0.1] s"));
    }
    c.q(Q::VMin, "sim.v_min_mps", s.v_min_mps)?;
    c.q(Q::Preview, "sim.preview_s", s.preview_s)?;
    c.q(Q::DriverKi, "sim.driver_ki", s.driver_ki)?;
    c.q(
        Q::DriverIntegralMax,
        "sim.driver_integral_max",
        s.driver_integral_max,
    )?;
    c.q(Q::FullThrottle, "sim.full_throttle", s.full_throttle)?;
    c.qs(
        Q::ThresholdTime,
        &[
            ("sim.max_full_throttle_s", s.max_full_throttle_s),
            ("sim.max_stall_s", s.max_stall_s),
        ],
    )?;
    c.q(
        Q::TimeLimitFactor,
        "sim.time_limit_factor",
        s.time_limit_factor,
    )?;
    // Above the stall threshold, or a design the rule would pass could be cut short.
    c.within(
        "sim.abort_stall_s",
        s.abort_stall_s,
        s.max_stall_s,
        range(Q::ThresholdTime).hi,
        "s (from max_stall_s)",
    )?;
    c.q(Q::BatteryEnergy, "sim.battery_kwh", s.battery_kwh)?;
    c.q(Q::AuxElectric, "sim.aux_electric_kw", s.aux_electric_kw)?;
    c.q(Q::SlipLimit, "sim.slip_limit", s.slip_limit)?;
    validate_soil(c, &s.soil)?;
    let sc = &s.slip_control;
    c.q(Q::SlipBound, "sim.slip_control.upper", sc.upper)?;
    c.within("sim.slip_control.lower", sc.lower, 0.0, sc.upper, "(upper)")?;
    c.qs(
        Q::ControlRate,
        &[
            ("sim.slip_control.down_per_s", sc.down_per_s),
            ("sim.slip_control.up_per_s", sc.up_per_s),
        ],
    )?;
    c.q(
        Q::ControlMinFactor,
        "sim.slip_control.min_factor",
        sc.min_factor,
    )?;
    validate_tire_models(c, s)?;
    Ok(())
}

fn validate_tire_models(c: &Check, s: &SimParams) -> Result<()> {
    let t = &s.tire;
    let m = &t.magic_formula;
    let f = |x: &str| format!("sim.tire.magic_formula.{x}");
    c.q(Q::MfB, &f("b"), m.b)?;
    c.q(Q::MfC, &f("c"), m.c)?;
    c.q(Q::MfD, &f("d"), m.d)?;
    c.q(Q::MfE, &f("e"), m.e)?;
    // The inverse (slip for a traction) needs a rising curve up to the slip limit.
    if !crate::model::tire::magic_formula_is_monotone(m, s.slip_limit) {
        let k = m.coefficients();
        return Err(c.fail(
            &f("c"),
            fmt_num(k.c),
            format!(
                "the curve (B {}, C {}, D {}, E {}) must rise on [0, slip_limit {}]: \
                 past its peak a traction has two slips",
                k.b, k.c, k.d, k.e, s.slip_limit
            ),
        ));
    }
    let l = &t.lugre;
    let f = |x: &str| format!("sim.tire.lugre.{x}");
    c.q(Q::Friction, &f("mu_c"), l.mu_c)?;
    c.within(&f("mu_s"), l.mu_s, l.mu_c, range(Q::Friction).hi, "(mu_c)")?;
    c.q(Q::StribeckSpeed, &f("v_s_mps"), l.v_s_mps)?;
    c.q(Q::LugreSigma0, &f("sigma0_per_m"), l.sigma0_per_m)?;
    c.q(Q::LugreSigma2, &f("sigma2_s_per_m"), l.sigma2_s_per_m)?;
    c.q(Q::PatchLength, &f("patch_length_m"), l.patch_length_m)?;
    c.q(
        Q::RollingResistance,
        &f("rolling_resistance"),
        l.rolling_resistance,
    )?;
    Ok(())
}

/// A grid {min, max, step} whose fields passed their ranges: max ≥ min, and
/// at most `MAX_GRID_POINTS` points (counted without overflow).
fn grid_size(
    c: &Check,
    field: &str,
    names: [&str; 3],
    min: f64,
    max: f64,
    step: f64,
) -> Result<()> {
    use crate::space::{checked_grid_count, grid_points_f64, MAX_GRID_POINTS};
    let [n_min, n_max, n_step] = names;
    if max.is_nan() || min.is_nan() || max < min {
        return Err(c.fail(
            &format!("{field}.{n_max}"),
            fmt_num(max),
            format!("must be ≥ {n_min} ({})", fmt_num(min)),
        ));
    }
    if checked_grid_count(min, max, step).is_none() {
        return Err(c.fail(
            &format!("{field}.{n_step}"),
            fmt_num(step),
            format!(
                "({} − {}) / {} + 1 = {} grid points, above the limit of \
                 {MAX_GRID_POINTS} per range",
                fmt_num(max),
                fmt_num(min),
                fmt_num(step),
                match grid_points_f64(min, max, step).floor() {
                    n if n < 1e15 => format!("{n}"),
                    n => format!("{n:.1e}"),
                }
            ),
        ));
    }
    Ok(())
}

/// A power range of `[space]`: each end in the range of `q`, the step in
/// (0, 1000] kW, max ≥ min and at most `MAX_GRID_POINTS` points.
fn validate_power_range(c: &Check, field: &str, r: &PowerRange, q: Q) -> Result<()> {
    let f = |x: &str| format!("{field}.{x}");
    c.q(q, &f("min_kw"), r.min_kw)?;
    c.q(q, &f("max_kw"), r.max_kw)?;
    c.q(Q::MotorPowerStep, &f("step_kw"), r.step_kw)?;
    grid_size(
        c,
        field,
        ["min_kw", "max_kw", "step_kw"],
        r.min_kw,
        r.max_kw,
        r.step_kw,
    )
}

/// A dimensionless or energy range of `[space]` (`min`, `max`, `step`).
fn validate_step_range(c: &Check, field: &str, r: &StepRange, q: Q, step: Q) -> Result<()> {
    let f = |x: &str| format!("{field}.{x}");
    c.q(q, &f("min"), r.min)?;
    c.q(q, &f("max"), r.max)?;
    c.q(step, &f("step"), r.step)?;
    grid_size(c, field, ["min", "max", "step"], r.min, r.max, r.step)
}

fn validate_space(c: &Check, s: &SpaceConfig) -> Result<()> {
    c.non_empty("space.topologies", &s.topologies)?;
    c.unique("space.topologies", &s.topologies)?;
    c.non_empty("space.machine_types", &s.machine_types)?;
    c.unique("space.machine_types", &s.machine_types)?;
    c.non_empty("space.gears", &s.gears)?;
    c.unique("space.gears", &s.gears)?;
    if let Some(&g) = s.gears.iter().find(|&&g| g != 1 && g != 2) {
        return Err(c.fail("space.gears", g, "gear counts must be 1 or 2"));
    }
    for (field, r) in [
        ("space.ai_rear_kw", &s.ai_rear_kw),
        ("space.ai_front_kw", &s.ai_front_kw),
        ("space.central_kw", &s.central_kw),
        ("space.wheel_kw", &s.wheel_kw),
    ] {
        validate_power_range(c, field, r, Q::MotorPower)?;
    }
    validate_step_range(
        c,
        "space.gear_step",
        &s.gear_step,
        Q::GearStep,
        Q::GearStepStep,
    )?;
    for (field, r, q) in [
        (
            "space.hybrid_motor_kw",
            &s.hybrid_motor_kw,
            Q::HybridMotorPower,
        ),
        ("space.engine_kw", &s.engine_kw, Q::EnginePower),
        ("space.generator_kw", &s.generator_kw, Q::GeneratorPower),
    ] {
        if let Some(r) = r {
            validate_power_range(c, field, r, q)?;
        }
    }
    if let Some(r) = &s.battery_kwh {
        validate_step_range(c, "space.battery_kwh", r, Q::PackEnergy, Q::PackEnergyStep)?;
    }
    c.non_empty("space.speed_factors", &s.speed_factors)?;
    for (k, &f) in s.speed_factors.iter().enumerate() {
        c.q(Q::SpeedFactor, "space.speed_factors", f)?;
        if s.speed_factors[..k].contains(&f) {
            return Err(c.fail("space.speed_factors", fmt_num(f), "is listed twice"));
        }
    }
    for (op, &r) in &s.draft_c_over_a {
        c.q(Q::DraftCOverA, &format!("space.draft_c_over_a.{op}"), r)?;
    }
    validate_space_size(c, s)
}

/// Upper bound of every motor power of the design space (per unit).
pub const MAX_MOTOR_KW: f64 = crate::plausible::RANGES[Q::MotorPower as usize].hi;

/// The candidate count, exact and before anything is enumerated, against
/// [`space::MAX_CANDIDATES`](crate::space::MAX_CANDIDATES).
fn validate_space_size(c: &Check, s: &SpaceConfig) -> Result<()> {
    use crate::space::{count_by_topology, MAX_CANDIDATES};
    let by = count_by_topology(s);
    let total = by
        .iter()
        .try_fold(0u64, |acc, (_, n)| acc.checked_add((*n)?));
    match total {
        Some(n) if n <= MAX_CANDIDATES => Ok(()),
        _ => {
            let parts: Vec<String> = by
                .iter()
                .map(|(t, n)| match n {
                    Some(n) => format!("{t} {n}"),
                    None => format!("{t} more than 2^64"),
                })
                .collect();
            Err(c.fail(
                "space",
                total.map_or_else(|| "more than 2^64".to_string(), |n| n.to_string()),
                format!(
                    "candidates ({}), above the limit of {MAX_CANDIDATES} candidates; \
                     use coarser steps or fewer levels",
                    parts.join(", ")
                ),
            ))
        }
    }
}

/// `[hybrid]` (issue 9): each field's range, then the rules between fields:
/// the SOC bounds in order, a pack of at least one string, a discharge limit
/// the Shepherd pack can give and that with the generator carries the motor,
/// and supervisor powers the battery and engine can give.
fn validate_hybrid(c: &Check, h: &HybridParams) -> Result<()> {
    validate_hybrid_ranges(c, h)?;
    validate_hybrid_soc(c, h)?;
    validate_hybrid_transmissions(c, h)?;
    validate_hybrid_pack(c, h)
}

/// Each `[hybrid]` number of the engine, generator, battery and supervisor
/// in its plausibility range.
fn validate_hybrid_ranges(c: &Check, h: &HybridParams) -> Result<()> {
    let (e, g, b, s) = (&h.engine, &h.generator, &h.battery, &h.supervisor);
    for (q, field, value) in [
        (Q::HybridMotorPower, "motor_kw", h.motor_kw),
        (Q::EnginePower, "engine.power_kw", e.power_kw),
        (
            Q::EngineTimeConstant,
            "engine.time_constant_s",
            e.time_constant_s,
        ),
        (Q::FuelLhv, "engine.fuel_lhv_mj_kg", e.fuel_lhv_mj_kg),
        (
            Q::FuelDensity,
            "engine.fuel_density_kg_l",
            e.fuel_density_kg_l,
        ),
        (Q::GeneratorPower, "generator.power_kw", g.power_kw),
        (Q::GeneratorRatio, "generator.ratio", g.ratio),
        (Q::CellVoltage, "battery.cell_e0_v", b.cell_e0_v),
        (Q::CellResistance, "battery.cell_r_ohm", b.cell_r_ohm),
        (Q::CellK, "battery.cell_k_v", b.cell_k_v),
        (Q::CellA, "battery.cell_a_v", b.cell_a_v),
        (Q::CellB, "battery.cell_b_per_ah", b.cell_b_per_ah),
        (
            Q::CellCapacity,
            "battery.cell_capacity_ah",
            b.cell_capacity_ah,
        ),
        (Q::PackVoltage, "battery.pack_voltage_v", b.pack_voltage_v),
        (Q::PackEnergy, "battery.pack_energy_kwh", b.pack_energy_kwh),
        (
            Q::PackPower,
            "battery.discharge_power_kw",
            b.discharge_power_kw,
        ),
        (Q::PackPower, "battery.charge_power_kw", b.charge_power_kw),
        (Q::SupervisorPower, "supervisor.p_d_min_kw", s.p_d_min_kw),
        (Q::SupervisorPower, "supervisor.p_d_opt_kw", s.p_d_opt_kw),
        (Q::SupervisorPower, "supervisor.p_b_max_kw", s.p_b_max_kw),
        (
            Q::Efficiency,
            "supervisor.generator_efficiency",
            s.generator_efficiency,
        ),
    ] {
        c.q(q, &format!("hybrid.{field}"), value)?;
    }
    // 0: the map's base speed
    if h.motor_base_speed_rpm != 0.0 {
        c.q(
            Q::MotorBaseSpeed,
            "hybrid.motor_base_speed_rpm",
            h.motor_base_speed_rpm,
        )?;
    }
    Ok(())
}

/// The SOC bounds in order, supervisor powers the battery and engine can give.
fn validate_hybrid_soc(c: &Check, h: &HybridParams) -> Result<()> {
    let (e, b) = (&h.engine, &h.battery);
    let f = |x: &str| format!("hybrid.battery.{x}");
    if !(b.soc_min > 0.0 && b.soc_min < 1.0) {
        return Err(c.fail(&f("soc_min"), fmt_num(b.soc_min), "must be in (0, 1)"));
    }
    c.above_to(&f("soc_max"), b.soc_max, b.soc_min, 1.0, "(soc_min)")?;
    c.within(
        &f("soc_initial"),
        b.soc_initial,
        b.soc_min,
        b.soc_max,
        "(soc_min, soc_max)",
    )?;
    let s = &h.supervisor;
    let f = |x: &str| format!("hybrid.supervisor.{x}");
    c.within(
        &f("p_d_min_kw"),
        s.p_d_min_kw,
        0.0,
        b.discharge_power_kw,
        "kW (battery.discharge_power_kw)",
    )?;
    c.above_to(
        &f("p_d_opt_kw"),
        s.p_d_opt_kw,
        0.0,
        e.power_kw,
        "kW (engine.power_kw)",
    )?;
    c.above_to(
        &f("p_b_max_kw"),
        s.p_b_max_kw,
        0.0,
        b.discharge_power_kw.min(b.charge_power_kw),
        "kW (the smaller battery power limit)",
    )?;
    if !(s.soc_low > b.soc_min && s.soc_low < b.soc_max) {
        return Err(c.fail(
            &f("soc_low"),
            fmt_num(s.soc_low),
            format!(
                "must be in (battery.soc_min {}, battery.soc_max {})",
                b.soc_min, b.soc_max
            ),
        ));
    }
    if !(s.soc_upp > s.soc_low && s.soc_upp < b.soc_max) {
        return Err(c.fail(
            &f("soc_upp"),
            fmt_num(s.soc_upp),
            format!(
                "must be in (soc_low {}, battery.soc_max {}): the SOC bounds must be in order",
                s.soc_low, b.soc_max
            ),
        ));
    }
    Ok(())
}

/// The transmissions' ranges, AMT gears in order with a shift gap, CVT
/// ratios in order.
fn validate_hybrid_transmissions(c: &Check, h: &HybridParams) -> Result<()> {
    let (a, v, p) = (&h.amt, &h.cvt, &h.planetary);
    for (q, field, value) in [
        (Q::GearRatio, "amt.gear_1_ratio", a.gear_1_ratio),
        (Q::GearRatio, "amt.gear_2_ratio", a.gear_2_ratio),
        (Q::ShiftSpeed, "amt.shift_up_kmh", a.shift_up_kmh),
        (Q::Efficiency, "amt.efficiency", a.efficiency),
        (Q::CvtRatio, "cvt.ratio_min", v.ratio_min),
        (Q::CvtRatio, "cvt.ratio_max", v.ratio_max),
        (Q::Efficiency, "cvt.efficiency", v.efficiency),
        (
            Q::RingSunRatio,
            "planetary.ring_sun_ratio",
            p.ring_sun_ratio,
        ),
        (
            Q::RingSunRatio,
            "planetary.second_ring_sun_ratio",
            p.second_ring_sun_ratio,
        ),
        (
            Q::Efficiency,
            "planetary.basic_efficiency",
            p.basic_efficiency,
        ),
        (
            Q::Efficiency,
            "planetary.coupler_efficiency",
            p.coupler_efficiency,
        ),
        (
            Q::RingAtRated,
            "planetary.ring_at_rated_kmh",
            p.ring_at_rated_kmh,
        ),
    ] {
        c.q(q, &format!("hybrid.{field}"), value)?;
    }
    let f = |x: &str| format!("hybrid.amt.{x}");
    c.above_to(
        &f("gear_2_ratio"),
        a.gear_2_ratio,
        0.0,
        a.gear_1_ratio,
        "(gear_1_ratio)",
    )?;
    if !(a.shift_down_kmh >= 0.0 && a.shift_down_kmh < a.shift_up_kmh) {
        return Err(c.fail(
            &f("shift_down_kmh"),
            fmt_num(a.shift_down_kmh),
            format!(
                "must be in [0, shift_up_kmh {}) km/h: without a gap the gear would chatter",
                a.shift_up_kmh
            ),
        ));
    }
    c.within(
        "hybrid.cvt.ratio_max",
        v.ratio_max,
        v.ratio_min,
        range(Q::CvtRatio).hi,
        "(ratio_min)",
    )
}

/// A pack of at least one string, a discharge limit the Shepherd pack can
/// give and that with the generator carries the motor.
fn validate_hybrid_pack(c: &Check, h: &HybridParams) -> Result<()> {
    use crate::model::hybrid::battery::{parallel_strings, series_cells, ShepherdPack};
    let (b, g) = (&h.battery, &h.generator);
    // the pack: at least one string of N_s cells
    let n_s = series_cells(b.pack_voltage_v, b.cell_e0_v);
    if parallel_strings(b.pack_energy_kwh, n_s, b) < 1 {
        return Err(c.fail(&f_b("pack_energy_kwh"), fmt_num(b.pack_energy_kwh), format!(
            "is less than half a string of {n_s} cells of {} V, {} Ah ({:.3} kWh): the pack needs at least one string",
            b.cell_e0_v, b.cell_capacity_ah, n_s as f64 * b.cell_e0_v * b.cell_capacity_ah / 1e3)));
    }
    let pack = ShepherdPack::new(b);
    let e_low = pack.ocv(b.soc_min);
    if e_low.is_nan() || e_low <= 0.0 {
        return Err(c.fail(
            &f_b("cell_k_v"),
            fmt_num(b.cell_k_v),
            format!(
                "gives an open-circuit voltage E₀ − K/SOC + A·e^(−B·Q·(1 − SOC)) ≤ 0 at soc_min {}",
                b.soc_min
            ),
        ));
    }
    let p_top_kw = e_low * e_low / (4.0 * pack.r_pack_ohm) / 1e3;
    if b.discharge_power_kw > p_top_kw {
        return Err(c.fail(&f_b("discharge_power_kw"), fmt_num(b.discharge_power_kw), format!(
            "exceeds what the pack can give at soc_min, E²/(4R) = {p_top_kw:.1} kW (E {e_low:.1} V, R {:.4} Ω)", pack.r_pack_ohm)));
    }
    if b.discharge_power_kw + g.power_kw < h.motor_kw {
        return Err(c.fail(
            &f_b("discharge_power_kw"),
            fmt_num(b.discharge_power_kw),
            format!(
                "with the generator's {} kW cannot carry the motor's {} kW (max mode)",
                g.power_kw, h.motor_kw
            ),
        ));
    }
    Ok(())
}

/// Every hybrid size of the space can run max mode: the weakest pack (its
/// discharge power scales with its energy) and generator still carry the
/// strongest motor.
fn validate_hybrid_space(c: &Check, s: &SpaceConfig, h: &HybridParams) -> Result<()> {
    if !s.topologies.iter().any(|t| t.is_hybrid()) {
        return Ok(());
    }
    let l = crate::space::HybridLevels::new(s, h);
    let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (b_min, g_min, m_max) = (lo(&l.battery_kwh), lo(&l.generator_kw), hi(&l.motor_kw));
    let bp = &h.battery;
    let discharge = bp.discharge_power_kw * b_min / bp.pack_energy_kwh;
    if discharge + g_min < m_max {
        let (field, value) = if s.hybrid_motor_kw.is_some() {
            ("space.hybrid_motor_kw.max_kw", m_max)
        } else if s.battery_kwh.is_some() {
            ("space.battery_kwh.min", b_min)
        } else {
            ("space.generator_kw.min_kw", g_min)
        };
        return Err(c.fail(
            field,
            fmt_num(value),
            format!(
                "gives a design whose pack ({b_min} kWh, {discharge:.1} kW discharge) and generator ({g_min} kW) cannot carry its {m_max} kW motor (max mode)"
            ),
        ));
    }
    Ok(())
}

/// The installed power of the space's weakest and strongest design over the
/// tractor's mass (a derived quantity: each power and the mass may be
/// plausible alone and absurd together).
fn validate_power_to_mass(c: &Check, cfg: &Config) -> Result<()> {
    let (lo, hi) = crate::space::installed_power_span(&cfg.space, &cfg.hybrid);
    let t = cfg.tractor.mass_kg / 1e3;
    let r = range(Q::PowerToMass);
    for (kw, which) in [(lo, "weakest"), (hi, "strongest")] {
        if !r.contains(kw / t) {
            return Err(c.fail(
                "space",
                format!("{} kW/t", fmt_num((kw / t * 10.0).round() / 10.0)),
                format!(
                    "the {which} design has {} kW installed on a tractor of {} kg: the power \
                     over the mass {}",
                    fmt_num(kw),
                    fmt_num(cfg.tractor.mass_kg),
                    r.reason()
                ),
            ));
        }
    }
    Ok(())
}

fn f_b(x: &str) -> String {
    format!("hybrid.battery.{x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_default_equals_rust_defaults() {
        let c = Config::default();
        assert_eq!(c.tractor, Tractor::default());
        assert_eq!(c.sim, SimParams::default());
        assert_eq!(c.space, SpaceConfig::default());
        assert_eq!(c.hybrid, HybridParams::default());
        c.validate().unwrap();
    }

    #[test]
    fn empty_and_partial_files_take_defaults() {
        let empty = Config::from_toml_str("", "empty").unwrap();
        assert_eq!(empty, Config::default());
        let partial = Config::from_toml_str("[sim]\ndt_s = 0.0005\n", "p").unwrap();
        assert_eq!(partial.sim.dt_s, 0.0005);
        assert_eq!(partial.sim.battery_kwh, 100.0);
        assert_eq!(partial.tractor, Tractor::default());
    }

    #[test]
    fn typo_is_refused_naming_line_and_field() {
        let e = Config::from_toml_str("[sim]\ndt_s = 0.001\nbatery_kwh = 80\n", "my.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("my.toml"), "{e}");
        assert!(e.contains("batery_kwh"), "{e}");
        assert!(e.contains("line 3"), "{e}");
        let e = Config::from_toml_str("[simm]\n", "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("simm"), "{e}");
    }

    #[test]
    fn round_trips_through_toml() {
        let c = Config::default();
        let back = Config::from_toml_str(&c.to_toml_string(), "rt").unwrap();
        assert_eq!(back, c);
    }

    fn refused(edit: impl FnOnce(&mut Config), field: &str, value: &str) {
        let mut c = Config::default();
        edit(&mut c);
        match c.validate() {
            Err(Error::Config {
                field: f, value: v, ..
            }) => {
                assert_eq!(f, field);
                assert_eq!(v, value);
            }
            other => panic!("expected a config error on {field}, got {other:?}"),
        }
    }

    #[test]
    fn out_of_range_values_are_refused() {
        refused(|c| c.sim.dt_s = 0.0, "sim.dt_s", "0");
        refused(|c| c.sim.dt_s = 0.2, "sim.dt_s", "0.2");
        refused(|c| c.sim.dt_s = 1e-9, "sim.dt_s", "1e-9");
        refused(|c| c.sim.dt_s = f64::NAN, "sim.dt_s", "NaN");
        refused(|c| c.sim.v_min_mps = -0.1, "sim.v_min_mps", "-0.1");
        refused(|c| c.tractor.mass_kg = 0.0, "tractor.mass_kg", "0");
        refused(
            |c| c.tractor.mass_rear_kg = -1.0,
            "tractor.mass_rear_kg",
            "-1",
        );
        // 2320 + 4060 = 6380; 6382 is 2 kg off.
        refused(|c| c.tractor.mass_kg = 6382.0, "tractor.mass_kg", "6382");
        refused(|c| c.tractor.eta_diff = 1.01, "tractor.eta_diff", "1.01");
        refused(
            |c| c.tractor.eta_transfer = 0.0,
            "tractor.eta_transfer",
            "0",
        );
        refused(|c| c.tractor.i_diff = 0.0, "tractor.i_diff", "0");
        refused(
            |c| c.tractor.i_final_drive = -7.0,
            "tractor.i_final_drive",
            "-7",
        );
        refused(
            |c| c.tractor.rear_tire.wheel_mass_kg = 0.0,
            "tractor.rear_tire.wheel_mass_kg",
            "0",
        );
        refused(|c| c.sim.max_stall_s = -1.0, "sim.max_stall_s", "-1");
        refused(
            |c| c.sim.max_full_throttle_s = -0.5,
            "sim.max_full_throttle_s",
            "-0.5",
        );
        refused(|c| c.sim.battery_kwh = 0.0, "sim.battery_kwh", "0");
        refused(
            |c| c.space.ai_rear_kw.step_kw = 0.0,
            "space.ai_rear_kw.step_kw",
            "0",
        );
        refused(
            |c| c.space.central_kw.max_kw = 60.0,
            "space.central_kw.max_kw",
            "60",
        );
        refused(
            |c| c.space.ai_front_kw.min_kw = 0.0,
            "space.ai_front_kw.min_kw",
            "0",
        );
        refused(
            |c| c.space.gear_step.min = 0.9,
            "space.gear_step.min",
            "0.9",
        );
        refused(
            |c| c.space.gear_step.step = -0.1,
            "space.gear_step.step",
            "-0.1",
        );
        refused(|c| c.space.gears = vec![1, 3], "space.gears", "3");
        refused(|c| c.space.gears = vec![2, 2], "space.gears", "2");
        refused(|c| c.space.gears.clear(), "space.gears", "[]");
        refused(|c| c.space.topologies.clear(), "space.topologies", "[]");
        refused(
            |c| c.space.machine_types.clear(),
            "space.machine_types",
            "[]",
        );
    }

    #[test]
    fn hybrid_soc_bounds_and_planetary_ratios_that_cannot_work_are_refused() {
        // SOC bounds out of order
        refused(
            |c| c.hybrid.supervisor.soc_upp = 0.3,
            "hybrid.supervisor.soc_upp",
            "0.3",
        );
        refused(
            |c| c.hybrid.supervisor.soc_low = 0.05,
            "hybrid.supervisor.soc_low",
            "0.05",
        );
        refused(
            |c| c.hybrid.supervisor.soc_upp = 0.96,
            "hybrid.supervisor.soc_upp",
            "0.96",
        );
        refused(
            |c| c.hybrid.battery.soc_max = 0.1,
            "hybrid.battery.soc_max",
            "0.1",
        );
        refused(
            |c| c.hybrid.battery.soc_initial = 0.99,
            "hybrid.battery.soc_initial",
            "0.99",
        );
        // a planetary ratio ≤ 1
        refused(
            |c| c.hybrid.planetary.ring_sun_ratio = 1.0,
            "hybrid.planetary.ring_sun_ratio",
            "1",
        );
        refused(
            |c| c.hybrid.planetary.second_ring_sun_ratio = 0.8,
            "hybrid.planetary.second_ring_sun_ratio",
            "0.8",
        );
    }

    #[test]
    fn speed_factors_and_draft_coefficients_out_of_range_are_refused() {
        // speed factors ≤ 0, above 3, twice; a negative draft coefficient
        refused(
            |c| c.space.speed_factors = vec![1.0, 0.0],
            "space.speed_factors",
            "0",
        );
        refused(
            |c| c.space.speed_factors = vec![3.5],
            "space.speed_factors",
            "3.5",
        );
        refused(
            |c| c.space.speed_factors = vec![0.9, 0.9],
            "space.speed_factors",
            "0.9",
        );
        refused(
            |c| c.space.speed_factors.clear(),
            "space.speed_factors",
            "[]",
        );
        refused(
            |c| {
                c.space.draft_c_over_a.insert("tillage".into(), -0.1);
            },
            "space.draft_c_over_a.tillage",
            "-0.1",
        );
    }

    #[test]
    fn hybrid_spaces_whose_pack_cannot_carry_the_motor_are_refused() {
        // a space whose smallest pack and generator cannot carry its largest motor:
        // 158·5/15 + 141 = 193.7 < 264
        refused(
            |c| {
                c.space.topologies = vec![crate::space::Topology::SeriesAmt];
                c.space.battery_kwh = Some(crate::space::StepRange {
                    min: 5.0,
                    max: 15.0,
                    step: 5.0,
                });
            },
            "space.battery_kwh.min",
            "5",
        );
        refused(
            |c| {
                c.space.topologies = vec![crate::space::Topology::PowerSplit1pg];
                c.space.hybrid_motor_kw = Some(crate::space::PowerRange {
                    min_kw: 200.0,
                    max_kw: 320.0,
                    step_kw: 60.0,
                });
            },
            "space.hybrid_motor_kw.max_kw",
            "320",
        );
    }

    #[test]
    fn hybrid_batteries_and_supervisors_beyond_the_pack_are_refused() {
        // a battery that with the generator cannot carry the motor: 100 + 141 < 264
        refused(
            |c| c.hybrid.battery.discharge_power_kw = 100.0,
            "hybrid.battery.discharge_power_kw",
            "100",
        );
        // a discharge limit beyond E²/(4R) of the pack (R ×1000: 110 Ω, E²/4R ≈ 1.4 kW)
        refused(
            |c| c.hybrid.battery.cell_r_ohm = 0.355,
            "hybrid.battery.discharge_power_kw",
            "158",
        );
        // a supervisor asking more than the battery can give
        refused(
            |c| c.hybrid.supervisor.p_b_max_kw = 200.0,
            "hybrid.supervisor.p_b_max_kw",
            "200",
        );
        refused(
            |c| c.hybrid.supervisor.p_d_min_kw = 160.0,
            "hybrid.supervisor.p_d_min_kw",
            "160",
        );
        refused(
            |c| c.hybrid.supervisor.p_d_opt_kw = 160.0,
            "hybrid.supervisor.p_d_opt_kw",
            "160",
        );
        // a pack smaller than half a string: 311 cells of 18.94 Ah hold 15 kWh
        refused(
            |c| c.hybrid.battery.pack_energy_kwh = 5.0,
            "hybrid.battery.pack_energy_kwh",
            "5",
        );
    }

    #[test]
    fn hybrid_transmissions_and_engine_lag_that_cannot_work_are_refused() {
        // AMT gears the wrong way round, shift speeds without a gap
        refused(
            |c| c.hybrid.amt.gear_2_ratio = 1.6,
            "hybrid.amt.gear_2_ratio",
            "1.6",
        );
        refused(
            |c| c.hybrid.amt.shift_down_kmh = 12.0,
            "hybrid.amt.shift_down_kmh",
            "12",
        );
        refused(
            |c| c.hybrid.cvt.ratio_max = 1.0,
            "hybrid.cvt.ratio_max",
            "1",
        );
        refused(
            |c| c.hybrid.engine.time_constant_s = 0.0,
            "hybrid.engine.time_constant_s",
            "0",
        );
    }

    #[test]
    fn from_file_validates_and_names_the_file() {
        let dir = std::env::temp_dir().join(format!("ts-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.toml");
        std::fs::write(&p, "[sim]\ndt_s = 0.5\n").unwrap();
        let e = Config::from_file(&p).unwrap_err().to_string();
        assert!(
            e.contains("bad.toml") && e.contains("sim.dt_s") && e.contains("0.5"),
            "{e}"
        );
        std::fs::write(&p, "[space]\ngears = [2]\n").unwrap();
        assert_eq!(Config::from_file(&p).unwrap().space.gears, vec![2]);
        let missing = Config::from_file(&dir.join("none.toml")).unwrap_err();
        assert!(matches!(missing, Error::Io { .. }));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
