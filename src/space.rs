//! The full-factorial design space (docs/model.md §3): one candidate per combination
//! of topology, machine types, gear count, motor powers and gear step.
//!
//! The grid comes from `SpaceConfig` (the `[space]` section of the config), so a
//! finer step or another level list needs no code change. Grid values are
//! `min + k·step` for integer k (never accumulated), rounded to 1e-9.

use crate::maps::{Library, MachineType};
use crate::model::drivetrain::{
    DriveUnit, Drivetrain, WheelGroup, MAX_GROUPS, MAX_UNITS, MAX_WHEELS, WHEEL_AXLE,
};
use crate::model::hybrid::lane::{HybridKind, HybridTrain};
use crate::model::hybrid::HybridParams;
use crate::model::lane::Vehicle;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Topology {
    /// One motor per axle; only the rear axle has gears.
    AxleIndividual,
    /// One motor; a transfer case couples both axles.
    CentralMotor,
    /// Four identical wheel units (the 4WID paper's e-axles): one motor and a
    /// single-speed reducer per wheel.
    FourWheelIndividual,
    /// Series hybrid (the hybrid paper's benchmark): engine–generator, battery,
    /// one motor through a two-gear AMT and the transfer case.
    SeriesAmt,
    /// Series hybrid with a CVT after the motor.
    SeriesCvt,
    /// Power split with one planetary set (engine–carrier, generator–sun,
    /// ring–output) and the motor on the output through a coupler.
    #[serde(rename = "power_split_1pg")]
    PowerSplit1pg,
    /// Power split with a second set (carrier held) reducing the motor.
    #[serde(rename = "power_split_2pg")]
    PowerSplit2pg,
}

impl Topology {
    pub fn as_str(self) -> &'static str {
        match self {
            Topology::AxleIndividual => "axle_individual",
            Topology::CentralMotor => "central_motor",
            Topology::FourWheelIndividual => "four_wheel_individual",
            Topology::SeriesAmt => "series_amt",
            Topology::SeriesCvt => "series_cvt",
            Topology::PowerSplit1pg => "power_split_1pg",
            Topology::PowerSplit2pg => "power_split_2pg",
        }
    }

    /// The hybrid design of a hybrid topology.
    pub fn hybrid_kind(self) -> Option<HybridKind> {
        match self {
            Topology::SeriesAmt => Some(HybridKind::SeriesAmt),
            Topology::SeriesCvt => Some(HybridKind::SeriesCvt),
            Topology::PowerSplit1pg => Some(HybridKind::PowerSplit1),
            Topology::PowerSplit2pg => Some(HybridKind::PowerSplit2),
            _ => None,
        }
    }

    pub fn is_hybrid(self) -> bool {
        self.hybrid_kind().is_some()
    }

    pub const HYBRIDS: [Topology; 4] = [
        Topology::SeriesAmt,
        Topology::SeriesCvt,
        Topology::PowerSplit1pg,
        Topology::PowerSplit2pg,
    ];
}

impl std::fmt::Display for Topology {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One drivetrain design, as the flat record of its design variables that the
/// CSV shows. For the central motor and 4WID both machine fields hold the one
/// machine type; only the power fields of the topology are non-zero (4WID:
/// `power_wheel_kw` per wheel). Single-speed designs have `gear_step` 1.
/// [`Candidate::drivetrain`] turns it into the `Drivetrain` the loop steps.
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
    /// Per wheel (four-wheel-individual).
    #[serde(default)]
    pub power_wheel_kw: f64,
    pub gear_step: f64,
    /// Hybrids: engine and generator rated power and the pack's nominal energy
    /// (the traction motor is `power_central_kw`).
    #[serde(default)]
    pub power_engine_kw: f64,
    #[serde(default)]
    pub power_generator_kw: f64,
    #[serde(default)]
    pub battery_kwh: f64,
}

impl Candidate {
    /// The names of [`Candidate::design_variables`], as the CSV columns.
    pub const DESIGN_VARIABLE_NAMES: [&'static str; 8] = [
        "power_front_kw",
        "power_rear_kw",
        "power_central_kw",
        "power_wheel_kw",
        "gear_step",
        "power_engine_kw",
        "power_generator_kw",
        "battery_kwh",
    ];

    /// The design variables besides the categorical ones (topology, machines,
    /// gears): powers, gear step and the hybrid sizes, in a fixed order.
    pub fn design_variables(&self) -> [f64; 8] {
        [
            self.power_front_kw,
            self.power_rear_kw,
            self.power_central_kw,
            self.power_wheel_kw,
            self.gear_step,
            self.power_engine_kw,
            self.power_generator_kw,
            self.battery_kwh,
        ]
    }

    /// The drivetrain as data: the only place a topology becomes units and groups.
    pub fn drivetrain(&self, lib: &Library, veh: &Vehicle) -> Drivetrain {
        let t = &veh.tractor;
        let [_, r_rear] = veh.radius_m;
        let spare = DriveUnit::axle_motor(
            self.machine_rear,
            lib.machine(self.machine_rear),
            1.0,
            1,
            1.0,
            r_rear,
            1.0,
            0,
            t,
        );
        let mut units = [spare; MAX_UNITS];
        let mut groups = [WheelGroup::default(); MAX_GROUPS];
        let (n_units, n_groups) = match self.topology {
            Topology::AxleIndividual => self.axle_units(lib, veh, &mut units, &mut groups),
            Topology::CentralMotor => {
                groups[0] = WheelGroup::ALL;
                units[0] = self.central_unit(lib, veh);
                (1, 1)
            }
            Topology::FourWheelIndividual => self.wheel_units(lib, veh, &mut units, &mut groups),
            Topology::SeriesAmt
            | Topology::SeriesCvt
            | Topology::PowerSplit1pg
            | Topology::PowerSplit2pg => {
                groups[0] = WheelGroup::ALL;
                let (unit, h) = self.hybrid_train(lib, veh);
                units[0] = unit;
                return Drivetrain {
                    units,
                    n_units: 1,
                    groups,
                    n_groups: 1,
                    hybrid: Some(h),
                };
            }
        };
        Drivetrain {
            units,
            n_units,
            groups,
            n_groups,
            hybrid: None,
        }
    }

    /// Axle-individual: a motor per axle, the rear one with the gears.
    fn axle_units(
        &self,
        lib: &Library,
        veh: &Vehicle,
        units: &mut [DriveUnit; MAX_UNITS],
        groups: &mut [WheelGroup; MAX_GROUPS],
    ) -> (usize, usize) {
        let t = &veh.tractor;
        let fixed = t.eta_diff * t.eta_final_drive;
        let [r_front, r_rear] = veh.radius_m;
        groups[0] = WheelGroup::FRONT_AXLE;
        groups[1] = WheelGroup::REAR_AXLE;
        units[0] = DriveUnit::axle_motor(
            self.machine_front,
            lib.machine(self.machine_front),
            self.power_front_kw,
            1,
            1.0,
            r_front,
            fixed,
            0,
            t,
        );
        units[1] = DriveUnit::axle_motor(
            self.machine_rear,
            lib.machine(self.machine_rear),
            self.power_rear_kw,
            self.gears,
            self.gear_step,
            r_rear,
            fixed,
            1,
            t,
        );
        (2, 2)
    }

    /// Central motor: one unit driving both axles through the transfer case.
    fn central_unit(&self, lib: &Library, veh: &Vehicle) -> DriveUnit {
        let t = &veh.tractor;
        let fixed = t.eta_diff * t.eta_final_drive;
        DriveUnit::axle_motor(
            self.machine_rear,
            lib.machine(self.machine_rear),
            self.power_central_kw,
            self.gears,
            self.gear_step,
            veh.radius_m[1],
            fixed * t.eta_transfer,
            0,
            t,
        )
    }

    /// Four-wheel-individual: one wheel unit per wheel.
    fn wheel_units(
        &self,
        lib: &Library,
        veh: &Vehicle,
        units: &mut [DriveUnit; MAX_UNITS],
        groups: &mut [WheelGroup; MAX_GROUPS],
    ) -> (usize, usize) {
        let t = &veh.tractor;
        for w in 0..MAX_WHEELS {
            groups[w] = WheelGroup::wheel(w);
            units[w] = DriveUnit::wheel_motor(
                self.machine_rear,
                lib.machine(self.machine_rear),
                self.power_wheel_kw,
                t.wheel_unit_ratio,
                t.eta_wheel_unit,
                veh.radius_m[WHEEL_AXLE[w]],
                w,
                t,
            );
        }
        (MAX_WHEELS, MAX_WHEELS)
    }

    /// A hybrid's traction motor (both axles through the transfer case) and
    /// its components (docs/model.md §9). Ratios: the motor reaches n_max at
    /// v_max in the AMT's top gear, at the CVT's smallest ratio, and through
    /// the split's coupler (or second set); a split's ring turns at the
    /// engine's rated speed at `ring_at_rated_kmh`.
    fn hybrid_train(&self, lib: &Library, veh: &Vehicle) -> (DriveUnit, HybridTrain) {
        use crate::model::hybrid::{
            engine::EngineSize,
            planetary::PlanetarySet,
            supervisor::Supervisor,
            transmission::{Amt, Cvt},
        };
        let kind = self.topology.hybrid_kind().expect("a hybrid topology");
        let t = &veh.tractor;
        let hp = &veh.hybrid;
        let maps = lib.machine(self.machine_rear);
        let r = veh.radius_m[1];
        let eta_axle = t.eta_diff * t.eta_final_drive * t.eta_transfer;
        // motor-to-wheel ratio that gives n_max at v_max
        let i_top = crate::model::vehicle::top_gear_ratio(t, maps.motor.meta.max_speed_rpm, r)
            * t.i_diff
            * t.i_final_drive;
        let engine_map = &lib.engine;
        let engine = EngineSize::new(engine_map, self.power_engine_kw);
        let amt = Amt::new(&hp.amt);
        let cvt = Cvt::new(&hp.cvt);
        let set = PlanetarySet {
            k: hp.planetary.ring_sun_ratio,
            eta0: hp.planetary.basic_efficiency,
        };
        let (ratio, path_eta, out_ratio, generator) =
            self.hybrid_path(kind, lib, veh, i_top, &amt, &cvt);
        let unit = DriveUnit {
            machine: self.machine_rear,
            k: self.power_central_kw / maps.motor.meta.reference_power_kw,
            gearbox: crate::model::drivetrain::GearboxMap::Constant,
            gears: if kind == HybridKind::SeriesAmt { 2 } else { 1 },
            ratio,
            eta_fixed: eta_axle * path_eta,
            group: 0,
            radius_m: r,
        };
        let pack = self.scaled_pack(hp);
        let e_max = crate::model::hybrid::engine::max_power_w(engine_map, &engine);
        let h = HybridTrain {
            kind,
            engine,
            tau_s: hp.engine.time_constant_s,
            fuel_lhv_mj_kg: hp.engine.fuel_lhv_mj_kg,
            fuel_density_kg_l: hp.engine.fuel_density_kg_l,
            generator,
            generator_machine: hp.generator.machine,
            pack,
            soc_initial: hp.battery.soc_initial,
            supervisor: Supervisor::new(&hp.supervisor, self.power_generator_kw, e_max),
            amt,
            cvt,
            out_ratio,
            set,
            eta_axle,
            motor_speed_scale: if hp.motor_base_speed_rpm > 0.0 {
                hp.motor_base_speed_rpm / maps.motor.meta.base_speed_rpm
            } else {
                1.0
            },
        };
        (unit, h)
    }

    /// A hybrid's motor ratios (low, high), the efficiency of its path to the
    /// axle, its output ratio and its generator.
    fn hybrid_path(
        &self,
        kind: HybridKind,
        lib: &Library,
        veh: &Vehicle,
        i_top: f64,
        amt: &crate::model::hybrid::transmission::Amt,
        cvt: &crate::model::hybrid::transmission::Cvt,
    ) -> (
        [f64; 2],
        f64,
        f64,
        crate::model::hybrid::generator::Generator,
    ) {
        use crate::model::hybrid::generator::Generator;
        let hp = &veh.hybrid;
        let r = veh.radius_m[1];
        let rated = lib.engine.meta.rated_speed_rpm;
        let gen_maps = lib.machine(hp.generator.machine);
        let wheel_rpm_at = |kmh: f64| kmh / 3.6 / r * 30.0 / std::f64::consts::PI;
        match kind {
            HybridKind::SeriesAmt => {
                let base = i_top / amt.ratios[1];
                (
                    [base * amt.ratios[0], base * amt.ratios[1]],
                    amt.eta,
                    1.0,
                    Generator::new(gen_maps, self.power_generator_kw, hp.generator.ratio, rated),
                )
            }
            HybridKind::SeriesCvt => {
                let out = i_top / cvt.ratio_min;
                (
                    [i_top, i_top],
                    cvt.eta,
                    out,
                    Generator::new(gen_maps, self.power_generator_kw, hp.generator.ratio, rated),
                )
            }
            HybridKind::PowerSplit1 | HybridKind::PowerSplit2 => {
                let out = rated / wheel_rpm_at(hp.planetary.ring_at_rated_kmh);
                let path = if kind == HybridKind::PowerSplit1 {
                    hp.planetary.coupler_efficiency
                } else {
                    hp.planetary.basic_efficiency * hp.planetary.coupler_efficiency
                };
                (
                    [i_top, i_top],
                    path,
                    out,
                    // on the sun directly
                    Generator::new(gen_maps, self.power_generator_kw, 1.0, rated),
                )
            }
        }
    }

    /// The pack scaled from the configured one to this candidate's energy:
    /// same cells and voltage, capacity, resistance and power limits scaled
    /// (a larger cell of the same chemistry and C-rate).
    fn scaled_pack(&self, hp: &HybridParams) -> crate::model::hybrid::battery::ShepherdPack {
        let mut bp = hp.battery.clone();
        let scale = self.battery_kwh / bp.pack_energy_kwh;
        bp.cell_capacity_ah *= scale;
        bp.cell_r_ohm /= scale;
        bp.discharge_power_kw *= scale;
        bp.charge_power_kw *= scale;
        bp.pack_energy_kwh = self.battery_kwh;
        crate::model::hybrid::battery::ShepherdPack::new(&bp)
    }

    /// "axle_individual psm/psm, 2 gears (step 1.5), 60 + 85 kW".
    pub fn describe(&self) -> String {
        let power = match self.topology {
            Topology::AxleIndividual => {
                format!("{} + {} kW", self.power_front_kw, self.power_rear_kw)
            }
            Topology::CentralMotor => format!("{} kW", self.power_central_kw),
            Topology::FourWheelIndividual => format!("4 × {} kW", self.power_wheel_kw),
            _ => format!(
                "motor {} kW, engine {} kW, generator {} kW, battery {} kWh",
                self.power_central_kw,
                self.power_engine_kw,
                self.power_generator_kw,
                self.battery_kwh
            ),
        };
        format!(
            "{} {}/{}, {} gear(s) (step {}), {power}",
            self.topology, self.machine_front, self.machine_rear, self.gears, self.gear_step
        )
    }

    /// Traction motors' rated powers; a hybrid adds its engine's.
    pub fn installed_power_kw(&self) -> f64 {
        self.power_front_kw
            + self.power_rear_kw
            + self.power_central_kw
            + 4.0 * self.power_wheel_kw
            + self.power_engine_kw
    }

    /// Refuses a design no lane can run, naming the field and the value: the
    /// powers of its topology in their ranges (`plausible::RANGES`) and its
    /// other powers 0; the gears of its topology (four-wheel-individual and
    /// the hybrids but the series AMT one gear, the series AMT two, the
    /// others 1 or 2); a gear step in its range, 1 with one gear; one machine
    /// type where the topology has one kind of machine.
    pub fn validate(&self) -> crate::Result<()> {
        use crate::plausible::{check, Q};
        let who = match self.id {
            usize::MAX => "candidate (custom)".to_string(),
            id => format!("candidate {id}"),
        };
        let fail = |field: &str, value: String, reason: String| {
            crate::Error::run(
                format!("{who}: {field}"),
                format!("value '{value}': {reason}"),
            )
        };
        let t = self.topology;
        let (used, gears): (Vec<(&str, Q)>, &[u32]) = match t {
            Topology::AxleIndividual => (
                vec![
                    ("power_front_kw", Q::MotorPower),
                    ("power_rear_kw", Q::MotorPower),
                ],
                &[1, 2],
            ),
            Topology::CentralMotor => (vec![("power_central_kw", Q::MotorPower)], &[1, 2]),
            Topology::FourWheelIndividual => (vec![("power_wheel_kw", Q::MotorPower)], &[1]),
            _ => (
                vec![
                    ("power_central_kw", Q::HybridMotorPower),
                    ("power_engine_kw", Q::EnginePower),
                    ("power_generator_kw", Q::GeneratorPower),
                    ("battery_kwh", Q::PackEnergy),
                ],
                if t == Topology::SeriesAmt { &[2] } else { &[1] },
            ),
        };
        for (field, v) in self.sizes() {
            let num = crate::error::fmt_num(v);
            match used.iter().find(|u| u.0 == field) {
                Some(&(_, q)) => check(q, v).map_err(|r| fail(field, num, r))?,
                None if v != 0.0 => return Err(fail(field, num, format!("must be 0 for {t}"))),
                None => {}
            }
        }
        if !gears.contains(&self.gears) {
            let allowed: Vec<String> = gears.iter().map(u32::to_string).collect();
            let reason = format!("{t} has {} gear(s)", allowed.join(" or "));
            return Err(fail("gears", self.gears.to_string(), reason));
        }
        let step = crate::error::fmt_num(self.gear_step);
        if self.gears == 1 && self.gear_step != 1.0 {
            return Err(fail("gear_step", step, "must be 1 with one gear".into()));
        }
        check(Q::GearStep, self.gear_step).map_err(|r| fail("gear_step", step, r))?;
        if t != Topology::AxleIndividual && self.machine_front != self.machine_rear {
            let reason = format!(
                "{t} has one machine type; machine_front is {}",
                self.machine_front
            );
            return Err(fail("machine_rear", self.machine_rear.to_string(), reason));
        }
        Ok(())
    }

    /// The sizes by field name, in `design_variables` order (the gear step aside).
    fn sizes(&self) -> [(&'static str, f64); 7] {
        [
            ("power_front_kw", self.power_front_kw),
            ("power_rear_kw", self.power_rear_kw),
            ("power_central_kw", self.power_central_kw),
            ("power_wheel_kw", self.power_wheel_kw),
            ("power_engine_kw", self.power_engine_kw),
            ("power_generator_kw", self.power_generator_kw),
            ("battery_kwh", self.battery_kwh),
        ]
    }
}

/// A motor power range, inclusive at both ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PowerRange {
    pub min_kw: f64,
    pub max_kw: f64,
    pub step_kw: f64,
}

impl PowerRange {
    pub fn values(&self) -> Vec<f64> {
        grid_values(self.min_kw, self.max_kw, self.step_kw)
    }
}

/// A dimensionless range (the gear step i_1/i_2), inclusive at both ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRange {
    pub min: f64,
    pub max: f64,
    pub step: f64,
}

impl StepRange {
    pub fn values(&self) -> Vec<f64> {
        grid_values(self.min, self.max, self.step)
    }
}

/// Most points one range of the design space may have (a power range, the gear
/// steps): far above any useful grid (the paper's widest has 31), low enough
/// that every product of levels stays exact in `u64`.
pub const MAX_GRID_POINTS: u64 = 10_000;

/// Most candidates a design space may have: 650 × the method paper's 15,224.
/// Every candidate is a row in memory and in sweep.csv, and a lane per cycle.
pub const MAX_CANDIDATES: u64 = 10_000_000;

/// Number of grid points of [min, max] with spacing `step`:
/// round((max − min)/step) + 1, except that the last point never exceeds max
/// (a span that is not a whole number of steps stops below max). 0 for an
/// empty or invalid grid and for one above [`MAX_GRID_POINTS`] (the config
/// refuses both before anything is enumerated).
pub fn grid_count(min: f64, max: f64, step: f64) -> usize {
    checked_grid_count(min, max, step).map_or(0, |n| n as usize)
}

/// [`grid_count`] without a silent 0: `None` for a grid with no point (a step
/// not > 0, max < min, a NaN) or with more than [`MAX_GRID_POINTS`] points
/// (an infinite or huge span included), so that no float-to-integer
/// conversion can saturate or wrap.
pub fn checked_grid_count(min: f64, max: f64, step: f64) -> Option<u64> {
    if !(step > 0.0 && min.is_finite() && max.is_finite() && max >= min) {
        return None;
    }
    let span = (max - min) / step;
    // Also refuses span = inf (a step of 1e-300) and NaN.
    if span.is_nan() || span >= MAX_GRID_POINTS as f64 {
        return None;
    }
    let mut n = span.round();
    if n > span + 1e-9 * span.max(1.0) {
        n -= 1.0;
    }
    // 0 ≤ n < MAX_GRID_POINTS: the conversion is exact.
    Some(n as u64 + 1)
}

/// The span's grid points as a float, for a message about a grid too large to
/// count ((max − min)/step + 1; may be inf).
pub fn grid_points_f64(min: f64, max: f64, step: f64) -> f64 {
    (max - min) / step + 1.0
}

/// Grid points min + k·step, k = 0..grid_count, each rounded to 1e-9 so that
/// 1.0 + 3·0.1 is written as 1.3 and not 1.3000000000000003.
pub fn grid_values(min: f64, max: f64, step: f64) -> Vec<f64> {
    (0..grid_count(min, max, step))
        .map(|k| round_1e9(min + k as f64 * step))
        .collect()
}

fn round_1e9(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

/// The levels and ranges of the full-factorial design (docs/model.md §3, Table 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpaceConfig {
    pub topologies: Vec<Topology>,
    pub machine_types: Vec<MachineType>,
    /// Let the AI front and rear machine types differ (doubles AI).
    pub mixed_axle_machines: bool,
    /// Gear counts; each is 1 or 2. In AI only the rear axle has gears.
    pub gears: Vec<u32>,
    #[serde(deserialize_with = "ai_rear_over_default")]
    pub ai_rear_kw: PowerRange,
    #[serde(deserialize_with = "ai_front_over_default")]
    pub ai_front_kw: PowerRange,
    #[serde(deserialize_with = "central_over_default")]
    pub central_kw: PowerRange,
    /// Per-wheel motor power of four-wheel-individual designs.
    #[serde(deserialize_with = "wheel_over_default")]
    pub wheel_kw: PowerRange,
    /// Gear step i_1/i_2 of two-gear designs.
    #[serde(deserialize_with = "gear_step_over_default")]
    pub gear_step: StepRange,
    /// Hybrid sizes: traction motor, engine, generator (kW) and pack energy
    /// (kWh, `min`/`max`/`step`); absent: the one point of `[hybrid]`.
    pub hybrid_motor_kw: Option<PowerRange>,
    pub engine_kw: Option<PowerRange>,
    pub generator_kw: Option<PowerRange>,
    pub battery_kwh: Option<StepRange>,
    /// Each design at these multiples of the cycles' target speed
    /// (`cycle::scale_demand`): one result row per design × factor.
    pub speed_factors: Vec<f64>,
    /// Speed dependence of the draft per operation, C/A of ASABE D497's
    /// F ∝ A + C·S² (S in km/h); operations not listed keep their draft.
    pub draft_c_over_a: BTreeMap<String, f64>,
}

/// C/A of ASABE D497.7 for a tandem disk harrow (A 309, C 16 N per m, S in km/h).
pub const TILLAGE_DRAFT_C_OVER_A: f64 = 16.0 / 309.0;

/// A range table of `[space]` whose every field is optional: missing ones
/// are the default range's (`ai_rear_kw = { step_kw = 2.5 }` keeps 50–150 kW).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialPower {
    min_kw: Option<f64>,
    max_kw: Option<f64>,
    step_kw: Option<f64>,
}

fn power_over<'de, D: Deserializer<'de>>(
    d: D,
    base: impl FnOnce(SpaceConfig) -> PowerRange,
) -> Result<PowerRange, D::Error> {
    let p = PartialPower::deserialize(d)?;
    let b = base(SpaceConfig::default());
    Ok(PowerRange {
        min_kw: p.min_kw.unwrap_or(b.min_kw),
        max_kw: p.max_kw.unwrap_or(b.max_kw),
        step_kw: p.step_kw.unwrap_or(b.step_kw),
    })
}

fn ai_rear_over_default<'de, D: Deserializer<'de>>(d: D) -> Result<PowerRange, D::Error> {
    power_over(d, |s| s.ai_rear_kw)
}
fn ai_front_over_default<'de, D: Deserializer<'de>>(d: D) -> Result<PowerRange, D::Error> {
    power_over(d, |s| s.ai_front_kw)
}
fn central_over_default<'de, D: Deserializer<'de>>(d: D) -> Result<PowerRange, D::Error> {
    power_over(d, |s| s.central_kw)
}
fn wheel_over_default<'de, D: Deserializer<'de>>(d: D) -> Result<PowerRange, D::Error> {
    power_over(d, |s| s.wheel_kw)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialStep {
    min: Option<f64>,
    max: Option<f64>,
    step: Option<f64>,
}

fn gear_step_over_default<'de, D: Deserializer<'de>>(d: D) -> Result<StepRange, D::Error> {
    let p = PartialStep::deserialize(d)?;
    let b = SpaceConfig::default().gear_step;
    Ok(StepRange {
        min: p.min.unwrap_or(b.min),
        max: p.max.unwrap_or(b.max),
        step: p.step.unwrap_or(b.step),
    })
}

impl Default for SpaceConfig {
    fn default() -> Self {
        Self {
            topologies: vec![Topology::AxleIndividual, Topology::CentralMotor],
            machine_types: vec![MachineType::Psm, MachineType::Im],
            mixed_axle_machines: false,
            gears: vec![1, 2],
            ai_rear_kw: PowerRange {
                min_kw: 50.0,
                max_kw: 150.0,
                step_kw: 5.0,
            },
            ai_front_kw: PowerRange {
                min_kw: 30.0,
                max_kw: 100.0,
                step_kw: 5.0,
            },
            central_kw: PowerRange {
                min_kw: 70.0,
                max_kw: 220.0,
                step_kw: 5.0,
            },
            wheel_kw: PowerRange {
                min_kw: 15.0,
                max_kw: 50.0,
                step_kw: 2.5,
            },
            gear_step: StepRange {
                min: 1.0,
                max: 3.0,
                step: 0.1,
            },
            hybrid_motor_kw: None,
            engine_kw: None,
            generator_kw: None,
            battery_kwh: None,
            speed_factors: vec![1.0],
            draft_c_over_a: BTreeMap::from([("tillage".to_string(), TILLAGE_DRAFT_C_OVER_A)]),
        }
    }
}

/// The hybrid size levels of a space: its ranges, or the `[hybrid]` point.
pub struct HybridLevels {
    pub motor_kw: Vec<f64>,
    pub engine_kw: Vec<f64>,
    pub generator_kw: Vec<f64>,
    pub battery_kwh: Vec<f64>,
}

impl HybridLevels {
    pub fn new(space: &SpaceConfig, h: &HybridParams) -> Self {
        let p = |r: &Option<PowerRange>, d: f64| r.map_or(vec![d], |r| r.values());
        Self {
            motor_kw: p(&space.hybrid_motor_kw, h.motor_kw),
            engine_kw: p(&space.engine_kw, h.engine.power_kw),
            generator_kw: p(&space.generator_kw, h.generator.power_kw),
            battery_kwh: space
                .battery_kwh
                .map_or(vec![h.battery.pack_energy_kwh], |r| r.values()),
        }
    }
}

/// Every candidate of the space, ids 0..N in this fixed order:
/// topology (config order), then for AI: front machine, rear machine (equal to
/// the front unless `mixed_axle_machines`), gear count (config order), rear
/// power, front power, gear step; for CM: machine, gear count, central power,
/// gear step; for 4WID: machine, wheel power (one gear). Powers and gear steps
/// ascend. One-gear designs have gear step 1.
pub fn enumerate(space: &SpaceConfig) -> Vec<Candidate> {
    enumerate_with(space, &HybridParams::default())
}

/// [`enumerate`] with the hybrid sizes of `[hybrid]` where `[space]` gives
/// none. Hybrids: `[hybrid] motor_machine`, then motor, engine, generator
/// power and pack energy ascending; the AMT has 2 gears (its ratios are in
/// `[hybrid.amt]`, gear step 1 here), the others 1.
pub fn enumerate_with(space: &SpaceConfig, hybrid: &HybridParams) -> Vec<Candidate> {
    let hl = HybridLevels::new(space, hybrid);
    let mut out = Vec::new();
    for &topology in &space.topologies {
        match topology {
            Topology::AxleIndividual => enumerate_axle_individual(space, &mut out),
            Topology::CentralMotor => enumerate_central_motor(space, &mut out),
            Topology::FourWheelIndividual => enumerate_four_wheel(space, &mut out),
            Topology::SeriesAmt
            | Topology::SeriesCvt
            | Topology::PowerSplit1pg
            | Topology::PowerSplit2pg => enumerate_hybrid(topology, &hl, hybrid, &mut out),
        }
    }
    out
}

/// Appends `c` with the next id.
fn push_candidate(out: &mut Vec<Candidate>, c: Candidate) {
    out.push(Candidate { id: out.len(), ..c });
}

/// The gear steps of a design with `gears` (1 for one gear).
fn steps_for(space: &SpaceConfig, gears: u32) -> Vec<f64> {
    if gears >= 2 {
        space.gear_step.values()
    } else {
        vec![1.0]
    }
}

fn enumerate_axle_individual(space: &SpaceConfig, out: &mut Vec<Candidate>) {
    let rear = space.ai_rear_kw.values();
    let front = space.ai_front_kw.values();
    for &mf in &space.machine_types {
        let rear_types: Vec<MachineType> = if space.mixed_axle_machines {
            space.machine_types.clone()
        } else {
            vec![mf]
        };
        for &mr in &rear_types {
            for &gears in &space.gears {
                for &pr in &rear {
                    for &pf in &front {
                        for &gear_step in &steps_for(space, gears) {
                            push_candidate(
                                out,
                                Candidate {
                                    id: 0,
                                    topology: Topology::AxleIndividual,
                                    machine_front: mf,
                                    machine_rear: mr,
                                    gears,
                                    power_front_kw: pf,
                                    power_rear_kw: pr,
                                    power_central_kw: 0.0,
                                    power_wheel_kw: 0.0,
                                    gear_step,
                                    ..HYBRID_NONE
                                },
                            );
                        }
                    }
                }
            }
        }
    }
}

fn enumerate_central_motor(space: &SpaceConfig, out: &mut Vec<Candidate>) {
    let central = space.central_kw.values();
    for &m in &space.machine_types {
        for &gears in &space.gears {
            for &pc in &central {
                for &gear_step in &steps_for(space, gears) {
                    push_candidate(
                        out,
                        Candidate {
                            id: 0,
                            topology: Topology::CentralMotor,
                            machine_front: m,
                            machine_rear: m,
                            gears,
                            power_front_kw: 0.0,
                            power_rear_kw: 0.0,
                            power_central_kw: pc,
                            power_wheel_kw: 0.0,
                            gear_step,
                            ..HYBRID_NONE
                        },
                    );
                }
            }
        }
    }
}

fn enumerate_four_wheel(space: &SpaceConfig, out: &mut Vec<Candidate>) {
    // Single-speed reducers: the gear levels do not apply.
    for &m in &space.machine_types {
        for pw in space.wheel_kw.values() {
            push_candidate(
                out,
                Candidate {
                    id: 0,
                    topology: Topology::FourWheelIndividual,
                    machine_front: m,
                    machine_rear: m,
                    gears: 1,
                    power_front_kw: 0.0,
                    power_rear_kw: 0.0,
                    power_central_kw: 0.0,
                    power_wheel_kw: pw,
                    gear_step: 1.0,
                    ..HYBRID_NONE
                },
            );
        }
    }
}

fn enumerate_hybrid(
    topology: Topology,
    hl: &HybridLevels,
    hybrid: &HybridParams,
    out: &mut Vec<Candidate>,
) {
    let m = hybrid.motor_machine;
    for &pm in &hl.motor_kw {
        for &pe in &hl.engine_kw {
            for &pg in &hl.generator_kw {
                for &eb in &hl.battery_kwh {
                    push_candidate(
                        out,
                        Candidate {
                            id: 0,
                            topology,
                            machine_front: m,
                            machine_rear: m,
                            gears: if topology == Topology::SeriesAmt {
                                2
                            } else {
                                1
                            },
                            power_front_kw: 0.0,
                            power_rear_kw: 0.0,
                            power_central_kw: pm,
                            power_wheel_kw: 0.0,
                            gear_step: 1.0,
                            power_engine_kw: pe,
                            power_generator_kw: pg,
                            battery_kwh: eb,
                        },
                    );
                }
            }
        }
    }
}

/// The hybrid fields of a battery-electric candidate.
const HYBRID_NONE: Candidate = Candidate {
    id: 0,
    topology: Topology::CentralMotor,
    machine_front: MachineType::Psm,
    machine_rear: MachineType::Psm,
    gears: 1,
    power_front_kw: 0.0,
    power_rear_kw: 0.0,
    power_central_kw: 0.0,
    power_wheel_kw: 0.0,
    gear_step: 1.0,
    power_engine_kw: 0.0,
    power_generator_kw: 0.0,
    battery_kwh: 0.0,
};

/// The installed power (motors and engine, kW) of the weakest and the
/// strongest design of a validated space, from its ranges' ends.
pub fn installed_power_span(space: &SpaceConfig, h: &HybridParams) -> (f64, f64) {
    let ends = |v: Vec<f64>| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        (lo, v.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    };
    let levels = HybridLevels::new(space, h);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for t in &space.topologies {
        let (a, b) = match t {
            Topology::AxleIndividual => {
                let (r, f) = (
                    ends(space.ai_rear_kw.values()),
                    ends(space.ai_front_kw.values()),
                );
                (r.0 + f.0, r.1 + f.1)
            }
            Topology::CentralMotor => ends(space.central_kw.values()),
            Topology::FourWheelIndividual => {
                let w = ends(space.wheel_kw.values());
                (4.0 * w.0, 4.0 * w.1)
            }
            _ => {
                let (m, e) = (
                    ends(levels.motor_kw.clone()),
                    ends(levels.engine_kw.clone()),
                );
                (m.0 + e.0, m.1 + e.1)
            }
        };
        (lo, hi) = (lo.min(a), hi.max(b));
    }
    (lo, hi)
}

/// Candidates of each topology of the space, in exact integer arithmetic
/// (checked products in `u64`) and without enumerating: what [`enumerate`]
/// would give. `None` for a topology whose levels include an invalid or
/// oversized grid (see [`checked_grid_count`]) or whose count overflows.
pub fn count_by_topology(space: &SpaceConfig) -> Vec<(Topology, Option<u64>)> {
    let n = |r: (f64, f64, f64)| checked_grid_count(r.0, r.1, r.2);
    let p = |r: &PowerRange| n((r.min_kw, r.max_kw, r.step_kw));
    let steps = n((
        space.gear_step.min,
        space.gear_step.max,
        space.gear_step.step,
    ));
    let machines = space.machine_types.len() as u64;
    // Σ over gear counts of (gear steps of that count): 1 for one gear.
    let per_gears = || -> Option<u64> {
        space.gears.iter().try_fold(0u64, |acc, &g| {
            acc.checked_add(if g >= 2 { steps? } else { 1 })
        })
    };
    let count = |t: Topology| -> Option<u64> {
        match t {
            Topology::AxleIndividual => {
                let pairs = if space.mixed_axle_machines {
                    machines.checked_mul(machines)?
                } else {
                    machines
                };
                pairs
                    .checked_mul(p(&space.ai_rear_kw)?)?
                    .checked_mul(p(&space.ai_front_kw)?)?
                    .checked_mul(per_gears()?)
            }
            Topology::CentralMotor => machines
                .checked_mul(p(&space.central_kw)?)?
                .checked_mul(per_gears()?),
            Topology::FourWheelIndividual => machines.checked_mul(p(&space.wheel_kw)?),
            _ => {
                let o = |r: &Option<PowerRange>| r.as_ref().map_or(Some(1), p);
                let b = space
                    .battery_kwh
                    .map_or(Some(1), |r| n((r.min, r.max, r.step)));
                o(&space.hybrid_motor_kw)?
                    .checked_mul(o(&space.engine_kw)?)?
                    .checked_mul(o(&space.generator_kw)?)?
                    .checked_mul(b?)
            }
        }
    };
    space.topologies.iter().map(|&t| (t, count(t))).collect()
}

/// Total candidates of the space (exact; `None` where a level is invalid or
/// oversized, or the sum overflows): `enumerate(space).len()` without
/// enumerating.
pub fn candidate_count(space: &SpaceConfig) -> Option<u64> {
    count_by_topology(space)
        .into_iter()
        .try_fold(0u64, |acc, (_, n)| acc.checked_add(n?))
}

/// Number of candidates per (topology, gear count).
pub fn counts(candidates: &[Candidate]) -> BTreeMap<(Topology, u32), usize> {
    let mut m = BTreeMap::new();
    for c in candidates {
        *m.entry((c.topology, c.gears)).or_insert(0) += 1;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_values_do_not_accumulate() {
        // 1.0 + 20·0.1 = 3.0: 21 values; accumulation would give 2.9999999999999996.
        let v = grid_values(1.0, 3.0, 0.1);
        assert_eq!(v.len(), 21);
        assert_eq!(v[3], 1.3);
        assert_eq!(v[20], 3.0);
        // (150 − 50)/5 + 1 = 21
        assert_eq!(grid_count(50.0, 150.0, 5.0), 21);
        // 50, 57, …, 148: (150 − 50)/7 = 14.29 → 15 values, the last below max
        assert_eq!(grid_count(50.0, 150.0, 7.0), 15);
        // 14.5 steps would round up past max: stop at 14 steps.
        assert_eq!(grid_values(0.0, 14.5, 1.0).last(), Some(&14.0));
        assert_eq!(grid_count(5.0, 5.0, 1.0), 1);
        assert_eq!(grid_count(5.0, 4.0, 1.0), 0);
        assert_eq!(grid_count(5.0, 6.0, 0.0), 0);
    }

    #[test]
    fn grid_counts_never_wrap_nor_saturate() {
        // once: 1e300/5 saturated to usize::MAX and + 1 wrapped to 0 candidates
        for (min, max, step) in [
            (50.0, 1e300, 5.0),
            (50.0, 150.0, 1e-300),
            (50.0, 150.0, 1e-7),
            (-1e308, 1e308, 1.0),
            (0.0, f64::INFINITY, 1.0),
            (0.0, 1.0, f64::NAN),
            (0.0, 1.0, -1.0),
        ] {
            assert_eq!(checked_grid_count(min, max, step), None, "{max} {step}");
            assert_eq!(grid_count(min, max, step), 0);
        }
        assert_eq!(checked_grid_count(0.0, 9998.0, 1.0), Some(9999));
        assert_eq!(checked_grid_count(0.0, 9999.0, 1.0), Some(10_000));
        assert_eq!(checked_grid_count(0.0, 10_000.0, 1.0), None);
    }

    #[test]
    fn counting_is_enumerating_without_the_allocation() {
        let mut s = SpaceConfig::default();
        assert_eq!(candidate_count(&s), Some(15_224));
        s.topologies.push(Topology::FourWheelIndividual);
        s.mixed_axle_machines = true;
        s.gears = vec![2];
        assert_eq!(candidate_count(&s), Some(enumerate(&s).len() as u64));
        let by: Vec<_> = count_by_topology(&s);
        assert_eq!(by[2], (Topology::FourWheelIndividual, Some(2 * 15)));
        s.ai_front_kw.step_kw = 1e-7;
        assert_eq!(candidate_count(&s), None);
        assert_eq!(
            count_by_topology(&s)[1],
            (Topology::CentralMotor, Some(2 * 31 * 21))
        );
    }
}
