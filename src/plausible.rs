//! Plausibility ranges of every number a config or a cycle's sidecar holds,
//! and of quantities derived from them (README "Refusals of a run";
//! cycles/README.md "The sidecar"): one table, [`RANGES`], in the style of
//! [`crate::cycle::limits::LIMITS`] for recordings. Each row says what is
//! bounded, the range, and why: a physical or commercial range wide enough
//! for any real tractor, narrow enough that a value in the wrong unit or a
//! typo (1e-300 m, −157 kW, 1e12 kWh) is refused naming the field, the value
//! and the range. Rules between fields (mass = front + rear, lower ≤ upper,
//! a pack that carries the motor) stay beside the checks in `config.rs`.

use crate::error::{fmt_num, Error, Result};
use std::collections::BTreeSet;
use std::fmt::Display;
use std::fmt::Write as _;

/// The quantities, in the order of [`RANGES`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Q {
    Width,
    ConeIndex,
    TimeShare,
    TrailerMass,
    RecordedKwhPerHa,
    TractorMass,
    AxleMass,
    Wheelbase,
    CogHeight,
    HitchHeight,
    DragCoefficient,
    AirDensity,
    FrontalArea,
    Efficiency,
    AxleRatio,
    TopSpeed,
    WheelUnitRatio,
    TireWidth,
    TireDiameter,
    TireDeflection,
    TireSectionHeight,
    WheelMass,
    VMin,
    Preview,
    DriverKi,
    DriverIntegralMax,
    FullThrottle,
    ThresholdTime,
    TimeLimitFactor,
    BatteryEnergy,
    AuxElectric,
    SlipLimit,
    SoilGtA,
    SoilGtB,
    SoilGtC,
    SoilGtD,
    SoilRrA,
    SoilRrB,
    SoilRrC,
    SoilMpA,
    SoilMpB,
    MfB,
    MfC,
    MfD,
    MfE,
    Friction,
    StribeckSpeed,
    LugreSigma0,
    LugreSigma2,
    PatchLength,
    RollingResistance,
    SlipBound,
    ControlRate,
    ControlMinFactor,
    MotorPower,
    MotorPowerStep,
    GearStep,
    GearStepStep,
    SpeedFactor,
    DraftCOverA,
    HybridMotorPower,
    MotorBaseSpeed,
    EnginePower,
    GeneratorPower,
    PackEnergy,
    PackEnergyStep,
    PowerToMass,
    DxM,
    AuxShare,
    TrailerRollingResistance,
    AltitudeSmoothing,
    PtoSpeedMin,
    EngineTimeConstant,
    FuelLhv,
    FuelDensity,
    GeneratorRatio,
    CellVoltage,
    CellResistance,
    CellK,
    CellA,
    CellB,
    CellCapacity,
    PackVoltage,
    PackPower,
    SupervisorPower,
    GearRatio,
    ShiftSpeed,
    CvtRatio,
    RingSunRatio,
    RingAtRated,
}

/// One row of the table: `lo`/`hi` with whether each end is excluded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub id: Q,
    /// The fields it bounds, as the docs list them.
    pub fields: &'static str,
    pub lo: f64,
    pub lo_open: bool,
    pub hi: f64,
    pub hi_open: bool,
    pub unit: &'static str,
    /// Where the range comes from.
    pub why: &'static str,
}

impl Range {
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let below = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        above && below
    }

    /// "[0.3, 60] m" or "(0, 1]".
    pub fn text(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "{}{}, {}{}{unit}",
            if self.lo_open { '(' } else { '[' },
            fmt_num(self.lo),
            fmt_num(self.hi),
            if self.hi_open { ')' } else { ']' },
        )
    }

    /// The refusal's reason: "must be in [0.3, 60] m (why)".
    pub fn reason(&self) -> String {
        format!("must be in {} ({})", self.text(), self.why)
    }
}

/// Range checks that name the config (or other source) and the field;
/// every check refuses NaN. The config types' `validate` take one.
pub struct Check<'a> {
    source: &'a str,
}

impl<'a> Check<'a> {
    pub fn new(source: &'a str) -> Self {
        Check { source }
    }
    /// The source named in refusals.
    pub fn source(&self) -> &str {
        self.source
    }
    pub fn fail(&self, field: &str, value: impl Display, reason: impl Into<String>) -> Error {
        Error::Config {
            source_name: self.source.to_string(),
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
    /// `v` in the plausibility range of `q` ([`crate::plausible::RANGES`]).
    pub fn q(&self, q: Q, field: &str, v: f64) -> Result<()> {
        crate::plausible::check(q, v).map_err(|reason| self.fail(field, fmt_num(v), reason))
    }
    /// Several fields of one range.
    pub fn qs(&self, q: Q, fields: &[(&str, f64)]) -> Result<()> {
        fields.iter().try_for_each(|&(f, v)| self.q(q, f, v))
    }
    /// lo ≤ v ≤ hi, or lo < v ≤ hi with `open_lo`; `unit` goes into the message.
    pub fn range(
        &self,
        field: &str,
        v: f64,
        lo: f64,
        hi: f64,
        open_lo: bool,
        unit: &str,
    ) -> Result<()> {
        let above = if open_lo { v > lo } else { v >= lo };
        if above && v <= hi {
            Ok(())
        } else {
            let (b, u) = (
                if open_lo { '(' } else { '[' },
                if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                },
            );
            Err(self.fail(field, fmt_num(v), format!("must be in {b}{lo}, {hi}]{u}")))
        }
    }
    /// [lo, hi].
    pub fn within(&self, field: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
        self.range(field, v, lo, hi, false, unit)
    }
    /// (lo, hi].
    pub fn above_to(&self, field: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
        self.range(field, v, lo, hi, true, unit)
    }
    pub fn non_empty<T>(&self, field: &str, v: &[T]) -> Result<()> {
        if v.is_empty() {
            Err(self.fail(field, "[]", "must not be empty"))
        } else {
            Ok(())
        }
    }
    pub fn unique<T: Ord + Display + Copy>(&self, field: &str, v: &[T]) -> Result<()> {
        let mut seen = BTreeSet::new();
        for &x in v {
            if !seen.insert(x) {
                return Err(self.fail(field, x, "listed twice"));
            }
        }
        Ok(())
    }
}

/// The row of `q`.
pub fn range(q: Q) -> &'static Range {
    &RANGES[q as usize]
}

/// Refuses `v` outside the range of `q` (NaN included) with its reason.
pub fn check(q: Q, v: f64) -> Result<(), String> {
    let r = range(q);
    if r.contains(v) {
        Ok(())
    } else {
        Err(r.reason())
    }
}

#[allow(clippy::too_many_arguments)]
const fn row(
    id: Q,
    fields: &'static str,
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
    unit: &'static str,
    why: &'static str,
) -> Range {
    Range {
        id,
        fields,
        lo,
        lo_open,
        hi,
        hi_open,
        unit,
        why,
    }
}

/// [lo, hi].
const fn closed(
    id: Q,
    fields: &'static str,
    lo: f64,
    hi: f64,
    unit: &'static str,
    why: &'static str,
) -> Range {
    row(id, fields, lo, false, hi, false, unit, why)
}

/// (lo, hi].
const fn above(
    id: Q,
    fields: &'static str,
    lo: f64,
    hi: f64,
    unit: &'static str,
    why: &'static str,
) -> Range {
    row(id, fields, lo, true, hi, false, unit, why)
}

/// Rows whose fields begin with this belong to a cycle's sidecar (cycles/README.md).
pub const SIDECAR: &str = "sidecar";

/// The ranges; README.md and cycles/README.md render this table (tests compare them).
#[rustfmt::skip]
pub const RANGES: [Range; 90] = [
    // a cycle's sidecar
    closed(Q::Width, "sidecar `width_m`", 0.3, 60.0, "m",
        "a one-row hoe ≈ 0.3 m to the widest sprayer booms ≈ 50 m; a width in cm or mm is far above"),
    closed(Q::ConeIndex, "sidecar `cone_index_kpa`", 50.0, 10_000.0, "kPa",
        "soil too wet to carry a tractor ≈ 100 kPa to dry compacted ground ≈ 5000 kPa; below, the tire model finds no traction and the preprocessing would invent PTO power"),
    closed(Q::TimeShare, "sidecar `time_share`", 0.0, 1.0, "",
        "a share of the mix's time"),
    closed(Q::TrailerMass, "sidecar `trailer_mass_kg`", 100.0, 60_000.0, "kg",
        "a light trailer to the 40–60 t gross of the largest road trains"),
    closed(Q::RecordedKwhPerHa, "sidecar `width_m` against the recording: recorded engine energy over width × length", 0.0, 5000.0, "kWh/ha",
        "ploughing takes 50–100 kWh/ha at the engine, the reference cycles 20–180: a width 50 × too small is refused"),
    // [tractor]
    closed(Q::TractorMass, "tractor.mass_kg", 100.0, 50_000.0, "kg",
        "a 100 kg field robot to the largest articulated tractors, ≈ 30 t ballasted"),
    closed(Q::AxleMass, "tractor.mass_front_kg, mass_rear_kg", 50.0, 50_000.0, "kg",
        "one axle of the tractors above"),
    closed(Q::Wheelbase, "tractor.wheelbase_m", 0.5, 6.0, "m",
        "compact tractors ≈ 1.5 m to articulated ones ≈ 4 m"),
    closed(Q::CogHeight, "tractor.h_cog_m", 0.1, 3.0, "m",
        "a centre of gravity between the axles' height and the cab roof"),
    closed(Q::HitchHeight, "tractor.h_hitch_m", 0.0, 2.0, "m",
        "drawbar and hitch points sit 0.3–1 m above the ground"),
    closed(Q::DragCoefficient, "tractor.c_w", 0.0, 2.0, "",
        "0 turns air drag off; a flat plate has ≈ 1.2"),
    closed(Q::AirDensity, "tractor.rho_air_kg_m3", 0.5, 1.5, "kg/m³",
        "air at 5000 m altitude (0.74) to −40 °C (1.5)"),
    closed(Q::FrontalArea, "tractor.frontal_area_m2", 0.3, 20.0, "m²",
        "a field robot to the widest tractor with duals"),
    closed(Q::Efficiency, "every η (eta_*, efficiency, generator_efficiency)", 0.5, 1.0, "",
        "one gear stage, converter or PTO loses 1–10 %; below 50 % it is a broken one or a percentage"),
    closed(Q::AxleRatio, "tractor.i_diff, i_final_drive", 0.5, 30.0, "",
        "tractor differentials 3–6, final drives 4–10"),
    closed(Q::TopSpeed, "tractor.v_max_kmh", 5.0, 80.0, "km/h",
        "tractors are rated 25–60 km/h, the fastest ≈ 70"),
    closed(Q::WheelUnitRatio, "tractor.wheel_unit_ratio", 0.0, 200.0, "",
        "0 is automatic; hub reducers reach 50–60 (the 4WID paper's 51.8)"),
    // [tractor.*_tire]
    closed(Q::TireWidth, "tractor.*_tire.width_m", 0.1, 1.5, "m",
        "agricultural tire sections 200–1250 mm"),
    closed(Q::TireDiameter, "tractor.*_tire.diameter_m", 0.3, 3.0, "m",
        "garden tractor wheels ≈ 0.5 m to flotation tires ≈ 2.3 m"),
    closed(Q::TireDeflection, "tractor.*_tire.deflection_m", 0.0, 0.3, "m",
        "a loaded tire deflects a few cm, at most ≈ 20 % of its section height"),
    closed(Q::TireSectionHeight, "tractor.*_tire.section_height_m", 0.05, 1.0, "m",
        "aspect ratio × section width: 0.1–0.8 m"),
    closed(Q::WheelMass, "tractor.*_tire.wheel_mass_kg", 5.0, 2000.0, "kg",
        "a compact's 20 kg wheel to a ballasted dual wheel ≈ 1 t"),
    // [sim]
    closed(Q::VMin, "sim.v_min_mps", 0.001, 0.5, "m/s",
        "a floor of target speeds and of the slip's denominator, below any working speed"),
    closed(Q::Preview, "sim.preview_s", 0.01, 10.0, "s",
        "a driver looks 0.5–2 s ahead"),
    closed(Q::DriverKi, "sim.driver_ki", 0.0, 100.0, "",
        "integral gain of the speed controller; 0 turns it off"),
    closed(Q::DriverIntegralMax, "sim.driver_integral_max", 0.0, 10.0, "m/s²",
        "anti-windup bound, at most 1 g"),
    closed(Q::FullThrottle, "sim.full_throttle", 0.5, 1.0, "",
        "the throttle counted as full"),
    closed(Q::ThresholdTime, "sim.max_full_throttle_s, max_stall_s, abort_stall_s", 0.0, 3600.0, "s",
        "feasibility thresholds of the method paper are 10 s; an hour is a cycle's length"),
    closed(Q::TimeLimitFactor, "sim.time_limit_factor", 1.0, 100.0, "",
        "a lane ends after this multiple of the recorded duration; the run estimate counts it"),
    closed(Q::BatteryEnergy, "sim.battery_kwh", 1.0, 2000.0, "kWh",
        "electric tractors carry 20–500 kWh"),
    closed(Q::AuxElectric, "sim.aux_electric_kw", 0.0, 200.0, "kW",
        "cab, cooling and hydraulics auxiliaries take a few kW to tens of kW"),
    closed(Q::SlipLimit, "sim.slip_limit", 0.05, 1.0, "",
        "traction control acts at 10–30 % slip; 1 is full spin"),
    // [sim.soil]: the fitted coefficients' plausible spans (Brixius 1987, docs/model.md §6)
    closed(Q::SoilGtA, "sim.soil.gt_a", 0.1, 1.0, "",
        "the gross traction ratio's ceiling, ≈ 0.88"),
    closed(Q::SoilGtB, "sim.soil.gt_b", 0.01, 1.0, "",
        "mobility exponent, ≈ 0.1"),
    closed(Q::SoilGtC, "sim.soil.gt_c", 0.5, 50.0, "",
        "slip exponent, ≈ 7.5"),
    closed(Q::SoilGtD, "sim.soil.gt_d", 0.0, 0.5, "",
        "offset, ≈ 0.04"),
    closed(Q::SoilRrA, "sim.soil.rr_a", 0.0, 10.0, "",
        "motion resistance over Bn, ≈ 1"),
    closed(Q::SoilRrB, "sim.soil.rr_b", 0.0, 10.0, "",
        "slip term, ≈ 0.5"),
    closed(Q::SoilRrC, "sim.soil.rr_c", 0.0, 0.5, "",
        "offset, ≈ 0.04"),
    closed(Q::SoilMpA, "sim.soil.mp_a", 0.0, 10.0, "",
        "multi-pass cone index gain, ≈ 1.8"),
    closed(Q::SoilMpB, "sim.soil.mp_b", 0.0, 1.0, "",
        "multi-pass exponent, ≈ 0.11"),
    // [sim.tire.*]
    closed(Q::MfB, "sim.tire.magic_formula.b", 0.1, 100.0, "",
        "stiffness factor: the 4WID paper's 4.3–5.5, road tires ≈ 10"),
    closed(Q::MfC, "sim.tire.magic_formula.c", 0.1, 3.0, "",
        "shape factor, 1.3–1.7"),
    closed(Q::MfD, "sim.tire.magic_formula.d", 0.05, 2.0, "",
        "peak traction ratio, 0.6–1.2"),
    closed(Q::MfE, "sim.tire.magic_formula.e", -10.0, 1.0, "",
        "curvature factor, ≤ 1"),
    closed(Q::Friction, "sim.tire.lugre.mu_c, mu_s", 0.05, 2.0, "",
        "friction coefficients from ice ≈ 0.1 to racing tires ≈ 1.7"),
    closed(Q::StribeckSpeed, "sim.tire.lugre.v_s_mps", 0.01, 100.0, "m/s",
        "Stribeck speed, ≈ 12.5 m/s on asphalt"),
    closed(Q::LugreSigma0, "sim.tire.lugre.sigma0_per_m", 1.0, 1000.0, "1/m",
        "bristle stiffness over normal load, ≈ 40"),
    closed(Q::LugreSigma2, "sim.tire.lugre.sigma2_s_per_m", 0.0, 1.0, "s/m",
        "viscous term, ≈ 0.002"),
    closed(Q::PatchLength, "sim.tire.lugre.patch_length_m", 0.01, 2.0, "m",
        "contact patch 0.1–0.5 m"),
    closed(Q::RollingResistance, "sim.tire.lugre.rolling_resistance", 0.0, 0.5, "",
        "0.01 on asphalt to 0.3 in deep sand"),
    // [sim.slip_control]
    closed(Q::SlipBound, "sim.slip_control.lower, upper", 0.0, 1.0, "",
        "slips"),
    above(Q::ControlRate, "sim.slip_control.down_per_s, up_per_s", 0.0, 100.0, "1/s",
        "torque factor per second; 100 is a step within one 10 ms cycle"),
    closed(Q::ControlMinFactor, "sim.slip_control.min_factor", 0.0, 1.0, "",
        "a share of the torque"),
    // [space]
    closed(Q::MotorPower, "space.{ai_rear,ai_front,central,wheel}_kw.min_kw, max_kw", 1.0, 1000.0, "kW",
        "per motor: below 1 kW no traction motor, above 1000 kW none a tractor has"),
    above(Q::MotorPowerStep, "space.*_kw.step_kw, space.hybrid_motor_kw, engine_kw, generator_kw .step_kw", 0.0, 1000.0, "kW",
        "a grid step; each range has at most 10 000 points"),
    closed(Q::GearStep, "space.gear_step.min, max", 1.0, 10.0, "",
        "i₁/i₂ of a two-speed gearbox"),
    above(Q::GearStepStep, "space.gear_step.step", 0.0, 9.0, "",
        "a grid step; at most 10 000 points"),
    closed(Q::SpeedFactor, "space.speed_factors", 0.1, 3.0, "",
        "a tenth of the recorded speed to three times it; each factor multiplies the run's time by up to 1/factor"),
    closed(Q::DraftCOverA, "space.draft_c_over_a.*", 0.0, 1.0, "per (km/h)²",
        "ASABE D497: C/A is 0–0.1 for tillage tools"),
    closed(Q::HybridMotorPower, "space.hybrid_motor_kw.min_kw, max_kw; hybrid.motor_kw", 1.0, 2000.0, "kW",
        "a hybrid's traction motor, up to 4 × the largest tractor's engine"),
    closed(Q::MotorBaseSpeed, "hybrid.motor_base_speed_rpm (0: the map's)", 100.0, 20_000.0, "rpm",
        "traction motors reach their base speed at 1000–6000 rpm (the hybrid paper's 3500)"),
    closed(Q::EnginePower, "space.engine_kw.min_kw, max_kw; hybrid.engine.power_kw", 10.0, 1000.0, "kW",
        "tractor engines give 20–500 kW; below 10 kW none drives a tractor"),
    closed(Q::GeneratorPower, "space.generator_kw.min_kw, max_kw; hybrid.generator.power_kw", 1.0, 2000.0, "kW",
        "the engine's generator, sized like a traction motor"),
    closed(Q::PackEnergy, "space.battery_kwh.min, max; hybrid.battery.pack_energy_kwh", 1.0, 2000.0, "kWh",
        "hybrid packs hold 5–100 kWh, electric tractors up to 500"),
    above(Q::PackEnergyStep, "space.battery_kwh.step", 0.0, 2000.0, "kWh",
        "a grid step; at most 10 000 points"),
    closed(Q::PowerToMass, "installed power (motors and engine) of the space's weakest and strongest design over `tractor.mass_kg`", 1.0, 500.0, "kW/t",
        "tractors have 20–60 kW/t; a sports car ≈ 300"),
    // [preprocess]
    closed(Q::DxM, "preprocess.dx_m", 0.001, 1.0, "m",
        "distance step of the demand grid"),
    closed(Q::AuxShare, "preprocess.aux_share", 0.0, 0.5, "",
        "auxiliaries take 5–15 % of a diesel tractor's engine power"),
    closed(Q::TrailerRollingResistance, "preprocess.trailer_c_rr", 0.0, 0.3, "",
        "0.01 on asphalt to 0.3 in deep sand"),
    closed(Q::AltitudeSmoothing, "preprocess.altitude_smoothing_m", 1.0, 1000.0, "m",
        "window of the gradient"),
    closed(Q::PtoSpeedMin, "preprocess.pto_speed_min_rpm", 0.0, 500.0, "rpm",
        "below the 540 rpm standard speed"),
    // [hybrid]
    closed(Q::EngineTimeConstant, "hybrid.engine.time_constant_s", 0.01, 10.0, "s",
        "a diesel's torque response takes 0.1–1 s"),
    closed(Q::FuelLhv, "hybrid.engine.fuel_lhv_mj_kg", 10.0, 150.0, "MJ/kg",
        "methanol 20, diesel 43, hydrogen 120"),
    closed(Q::FuelDensity, "hybrid.engine.fuel_density_kg_l", 0.05, 1.5, "kg/L",
        "liquid hydrogen 0.07, diesel 0.835"),
    closed(Q::GeneratorRatio, "hybrid.generator.ratio", 0.0, 100.0, "",
        "0 is automatic"),
    closed(Q::CellVoltage, "hybrid.battery.cell_e0_v", 0.5, 5.0, "V",
        "cells from NiMH 1.2 V to Li-ion 4.2 V"),
    closed(Q::CellResistance, "hybrid.battery.cell_r_ohm", 1e-5, 1.0, "Ω",
        "cells have 0.1–100 mΩ"),
    closed(Q::CellK, "hybrid.battery.cell_k_v", 0.0, 0.1, "V",
        "Shepherd polarisation voltage"),
    closed(Q::CellA, "hybrid.battery.cell_a_v", 0.0, 5.0, "V",
        "Shepherd exponential zone amplitude"),
    closed(Q::CellB, "hybrid.battery.cell_b_per_ah", 0.0, 1000.0, "1/Ah",
        "Shepherd exponential zone time constant"),
    closed(Q::CellCapacity, "hybrid.battery.cell_capacity_ah", 0.1, 2000.0, "Ah",
        "cells hold 1–300 Ah"),
    closed(Q::PackVoltage, "hybrid.battery.pack_voltage_v", 12.0, 2000.0, "V",
        "12 V to 1500 V DC traction buses"),
    closed(Q::PackPower, "hybrid.battery.discharge_power_kw, charge_power_kw", 1.0, 10_000.0, "kW",
        "a pack's power limit"),
    closed(Q::SupervisorPower, "hybrid.supervisor.p_d_min_kw, p_d_opt_kw, p_b_max_kw", 0.0, 2000.0, "kW",
        "powers of the engine and battery above"),
    closed(Q::GearRatio, "hybrid.amt.gear_1_ratio, gear_2_ratio", 0.1, 20.0, "",
        "gearbox ratios"),
    above(Q::ShiftSpeed, "hybrid.amt.shift_up_kmh", 0.0, 100.0, "km/h",
        "below the top speed"),
    closed(Q::CvtRatio, "hybrid.cvt.ratio_min, ratio_max", 0.1, 100.0, "",
        "variator ratios"),
    above(Q::RingSunRatio, "hybrid.planetary.ring_sun_ratio, second_ring_sun_ratio", 1.0, 10.0, "",
        "z_R/z_S of a planetary set is above 1, in practice 1.5–4"),
    closed(Q::RingAtRated, "hybrid.planetary.ring_at_rated_kmh", 1.0, 100.0, "km/h",
        "a travel speed"),
];

/// The sidecar's rows (`sidecar`) or the others as a Markdown table:
/// cycles/README.md shows the sidecar's, README.md the config's.
pub fn ranges_markdown_table(sidecar: bool) -> String {
    let mut s = String::from("| quantity | range | why |\n|---|---|---|\n");
    for r in RANGES
        .iter()
        .filter(|r| r.fields.starts_with(SIDECAR) == sidecar)
    {
        let _ = writeln!(s, "| {} | {} | {} |", r.fields, r.text(), r.why);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_in_enum_order_and_each_range_is_not_empty() {
        for (i, r) in RANGES.iter().enumerate() {
            assert_eq!(r.id as usize, i, "{}", r.fields);
            assert!(r.lo < r.hi, "{}", r.fields);
            assert!(!r.why.is_empty() && !r.why.contains('|'), "{}", r.fields);
        }
    }

    #[test]
    fn open_and_closed_ends_and_nan() {
        let r = range(Q::MotorPowerStep);
        assert!(!r.contains(0.0) && r.contains(1000.0) && !r.contains(f64::NAN));
        assert_eq!(r.text(), "(0, 1000] kW");
        assert!(check(Q::Width, 1e-300)
            .unwrap_err()
            .starts_with("must be in [0.3, 60] m ("));
        assert!(check(Q::Width, 3.0).is_ok());
    }
}
