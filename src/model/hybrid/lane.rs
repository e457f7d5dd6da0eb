//! Hybrid lanes (docs/model.md §9): the series (AMT, CVT) and power-split
//! (one or two planetary sets) designs stepped over a cycle.
//!
//! A hybrid lane is the battery-electric lane's vehicle, tires and driver
//! (the stages of `lane::step`, called as they are) with a different source of
//! traction power. Its one traction motor drives both axles through the
//! transfer case (`Drivetrain::units[0]`, group 0); what differs between the
//! four designs is data in [`HybridTrain`]: the motor's ratio (AMT gear with
//! hysteresis, CVT ratio chosen for the motor's efficiency, or fixed), and
//! whether the engine's torque also reaches the wheels through a planetary set.
//!
//! Per step, in this order (each stage a function with a WGSL twin in
//! shaders/hybrid.wgsl; the vehicle's stages and the shared `step_span`,
//! `vehicle_sums` and `step_counters` are the battery-electric lane's):
//! 1. `engine_stage` (supervisor): mode and engine power from the SOC and the
//!    last step's bus demand P_d (motor electric + PTO + aux, plus η_g·ring
//!    power in a split: what the drive would ask of an engine–generator);
//! 2. engine: the best operating point for that power (in a split, within the
//!    speeds the generator on the sun can turn at), its torque following the
//!    command with the first-order lag τ; off in battery mode;
//! 3. split only: the ring's torque on the output shaft gives a wheel force
//!    F_eng, which the driver takes as given: the motor makes up the rest;
//! 4. `hybrid_drive`: driver, slip control and tires as in the battery-electric
//!    lane (the group transmits motor + engine; a cut falls on the motor),
//!    then `vehicle`;
//! 5. `hybrid_generation` and `hybrid_bus`, energy at the mid-step speeds:
//!    motor electric power, generator electric power (series: engine shaft
//!    through the generator; split: the sun's),
//!    bus balance P_bat = P_motor + P_PTO + P_aux − P_gen, the Shepherd pack's
//!    current, Coulomb-counted SOC, fuel at the engine's point.
//!
//! A bus demand the pack cannot meet (power limit, SOC bound) is unserved
//! energy and the step counts as full throttle (the drivetrain gave less than
//! asked); surplus the pack cannot take is dumped (braking resistor).

use super::battery::ShepherdPack;
use super::engine::{best_operating_point_within, fuel_at_point_kg_s, torque_step, EngineSize};
use super::generator::Generator;
use super::planetary::{single_split, PlanetarySet, SplitPoint};
use super::supervisor::{Mode, Supervisor};
use super::transmission::{stage_output_torque, Amt, Cvt};
use crate::maps::grid::{grid_cell, Cell};
use crate::maps::{Library, MachineMaps, MachineType};
use crate::model::drivetrain::ChainEta;
use crate::model::drivetrain::{
    at_speed, battery_power, motor_speed_rpm, wheel_torque, Drivetrain, ETA_FLOOR,
    ETA_GENERATING_FLOOR, MAX_UNITS,
};
use crate::model::lane::step::{
    demand, driver, slip_control, step_counters, step_span, throttle_relief, tires, vehicle,
    vehicle_sums, wheel_loads, DemandAt, LaneConstants, StepLimits, TireForces, UnitLimit,
    UnitTorque, WheelLoads,
};
use crate::model::lane::{
    running, HybridRecord, LaneState, Observer, PreparedCycle, StepRecord, Vehicle,
};
use crate::model::metrics::{HybridMetrics, LaneMetrics};
use crate::model::tire::wheel_speed_for_slip;
use crate::params::SimParams;
use std::f64::consts::PI;

const RPM: f64 = 30.0 / PI;

/// The four hybrid designs of the hybrid paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HybridKind {
    /// Engine–generator, motor through a two-gear AMT.
    SeriesAmt,
    /// Engine–generator, motor through a CVT.
    SeriesCvt,
    /// Engine on the carrier, generator on the sun, ring and motor (coupler) on the output.
    PowerSplit1,
    /// As `PowerSplit1`, the motor through a second set with its carrier held.
    PowerSplit2,
}

impl HybridKind {
    pub fn is_split(self) -> bool {
        matches!(self, HybridKind::PowerSplit1 | HybridKind::PowerSplit2)
    }
}

/// A hybrid drivetrain's components and ratios: plain data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridTrain {
    pub kind: HybridKind,
    pub engine: EngineSize,
    pub tau_s: f64,
    pub fuel_lhv_mj_kg: f64,
    pub fuel_density_kg_l: f64,
    pub generator: Generator,
    pub generator_machine: MachineType,
    pub pack: ShepherdPack,
    pub soc_initial: f64,
    pub supervisor: Supervisor,
    pub amt: Amt,
    pub cvt: Cvt,
    /// Speed of the shaft after the motor's ratio over the wheels' speed: the
    /// variator output (CVT), the ring (split); 1 otherwise.
    pub out_ratio: f64,
    pub set: PlanetarySet,
    /// η_diff·η_FD·η_transfer: from the output shaft to the wheels.
    pub eta_axle: f64,
    /// The traction motor's base speed over its map's (`hybrid.motor_base_speed_rpm`).
    /// The lane runs the torque-scaled map: with ratios set by n_max at v_max and a
    /// constant transmission efficiency, a map whose speed axis is scaled by s is
    /// that motor behind a lossless ratio 1/s, the same at the wheels. Only the
    /// motor's own speed (× s) and torque (÷ s) in [`HybridRecord`] are in its terms.
    pub motor_speed_scale: f64,
}

/// What a hybrid lane carries between steps besides the vehicle's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridState {
    pub soc: f64,
    pub mode: Mode,
    /// AMT gear, 0-based.
    pub gear: usize,
    pub engine_speed_rpm: f64,
    pub engine_torque_nm: f64,
    /// The supervisor's P_d for the next step (W).
    pub demand_w: f64,
    /// Torque at the variator's output in the last step (the CVT's choice).
    pub out_torque_nm: f64,
}

/// Energies (J) and counters of the hybrid components.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HybridSums {
    pub fuel_kg: f64,
    pub e_engine_j: f64,
    pub e_generator_j: f64,
    pub e_ring_j: f64,
    pub e_set_loss_j: f64,
    pub e_bat_out_j: f64,
    pub e_bat_in_j: f64,
    /// ∫E_ocv·i dt: energy taken from the cells' EMF (terminal + R·i²).
    pub e_bat_chem_j: f64,
    pub e_bat_loss_j: f64,
    pub e_motor_el_in_j: f64,
    pub e_motor_mech_out_j: f64,
    pub e_motor_mech_in_j: f64,
    pub e_motor_el_rec_j: f64,
    pub e_unserved_j: f64,
    pub e_dumped_j: f64,
    pub e_motor_el_j: f64,
    pub e_gen_loss_j: f64,
    pub e_trans_loss_j: f64,
    pub mode_steps: [u64; 3],
}

impl HybridState {
    pub fn initial(h: &HybridTrain) -> Self {
        Self {
            soc: h.soc_initial,
            mode: Mode::Battery,
            gear: 0,
            engine_speed_rpm: 0.0,
            engine_torque_nm: 0.0,
            demand_w: 0.0,
            out_torque_nm: 0.0,
        }
    }
}

/// η_inverter·η_motor of a machine (k·maps) at |n|, |T| clamped to its envelope.
pub fn machine_eta(maps: &MachineMaps, k: f64, speed_rpm: f64, torque_nm: f64) -> f64 {
    let sp = at_speed(maps, speed_rpm.abs());
    let t = (torque_nm.abs() / k).min(sp.torque_max_ref_nm);
    let g = &maps.motor.grid;
    let (j, b) = grid_cell(t, g.torque_step_nm, g.n_torque);
    let [motor, inverter, _, _] = maps.bilinear4(Cell {
        i: sp.i,
        j,
        a: sp.a,
        b,
    });
    motor * inverter
}

/// Electric power of a machine for a mechanical power it takes in (P_mech > 0:
/// generating, the bus gets P·η; < 0: motoring, the bus pays P/η).
pub fn generator_electric(p_mech_in_w: f64, eta: f64) -> f64 {
    if p_mech_in_w >= 0.0 {
        p_mech_in_w * eta
    } else {
        p_mech_in_w / eta.max(ETA_FLOOR)
    }
}

/// The engine's commanded point for this step and the torque it reaches.
fn engine_stage(
    h: &HybridTrain,
    k: &LaneConstants,
    lib: &Library,
    hs: &mut HybridState,
    ring_rpm: f64,
) -> bool {
    let sup = &h.supervisor;
    let mode = sup.mode(hs.soc, hs.demand_w, hs.mode);
    hs.mode = mode;
    let p_e = sup.generator_power(mode, hs.soc, hs.demand_w) / sup.eta_gen;
    if mode == Mode::Battery || p_e <= 0.0 {
        hs.engine_speed_rpm = 0.0;
        hs.engine_torque_nm = 0.0;
        return false;
    }
    let map = &lib.engine;
    let gen_maps = lib.machine(h.generator_machine);
    let n_gen_max = gen_maps.motor.meta.max_speed_rpm;
    let (lo, hi) = if h.kind.is_split() {
        // |n_S| = |(1 + k)·n_C − k·n_R| ≤ n_gen,max
        let kk = h.set.k;
        (
            (kk * ring_rpm - n_gen_max) / (1.0 + kk),
            (n_gen_max + kk * ring_rpm) / (1.0 + kk),
        )
    } else {
        (0.0, f64::INFINITY)
    };
    let op = best_operating_point_within(map, &h.engine, p_e, lo, hi);
    let n = op.speed_rpm;
    // What the engine can give and the generator can hold at this speed.
    let mut t_cap = h.engine.torque_max(map, n);
    if h.kind.is_split() {
        let n_sun = (1.0 + h.set.k) * n - h.set.k * ring_rpm;
        let t_sun = h.generator.k * at_speed(gen_maps, n_sun.abs()).torque_max_ref_nm;
        t_cap = t_cap.min(t_sun * (1.0 + h.set.k));
    } else {
        t_cap = t_cap.min(h.generator.shaft_torque_max(gen_maps, n));
    }
    hs.engine_speed_rpm = n;
    hs.engine_torque_nm = torque_step(
        hs.engine_torque_nm,
        op.torque_nm.min(t_cap),
        k.dt_s,
        h.tau_s,
    )
    .min(t_cap);
    true
}

/// The motor's overall ratio this step (AMT gear, CVT choice, fixed).
fn motor_ratio(
    h: &HybridTrain,
    train: &Drivetrain,
    maps: &MachineMaps,
    hs: &mut HybridState,
    v_mps: f64,
    wheel_rpm: f64,
) -> f64 {
    let unit = &train.units[0];
    match h.kind {
        HybridKind::SeriesAmt => {
            hs.gear = h.amt.gear(v_mps, hs.gear);
            unit.ratio[hs.gear]
        }
        HybridKind::SeriesCvt => {
            let c = h
                .cvt
                .choose(maps, unit.k, wheel_rpm * h.out_ratio, hs.out_torque_nm);
            c.ratio * h.out_ratio
        }
        HybridKind::PowerSplit1 | HybridKind::PowerSplit2 => unit.ratio[0],
    }
}

/// Motor torque for a wheel force through its chain (inverse of `wheel_torque`).
pub fn motor_torque_for_wheel(force_n: f64, radius_m: f64, ratio: f64, eta_mech: f64) -> f64 {
    let tw = force_n * radius_m;
    if tw >= 0.0 {
        tw / (ratio * eta_mech.max(ETA_FLOOR))
    } else {
        tw * eta_mech.max(ETA_GENERATING_FLOOR) / ratio
    }
}

/// What the drive did in a step: the driver's throttle and the slip
/// controller's factor, the motor's torque and efficiency after the tires,
/// the tires' forces.
struct HybridDrive {
    p: f64,
    factor: f64,
    t_m: f64,
    eta_m: ChainEta,
    clamped: bool,
    tr: TireForces,
}

/// Driver, slip control and tires: the motor makes up what the engine's
/// force `f_eng` does not give; the group transmits both, a cut falls on the motor.
#[allow(clippy::too_many_arguments)]
fn hybrid_drive(
    train: &Drivetrain,
    k: &LaneConstants,
    lib: &Library,
    d: &DemandAt,
    wl: &WheelLoads,
    lim: &[UnitLimit; MAX_UNITS],
    f_eng: f64,
    st: &mut LaneState,
) -> HybridDrive {
    let unit = &train.units[0];
    let maps = lib.machine(unit.machine);
    let r = unit.radius_m;
    let inv_r = k.inv_radius[0];
    let UnitLimit {
        sp,
        torque_max_nm: t_max,
        ratio,
        ..
    } = lim[0];
    let sp = &sp;
    let (p, f_fric) = driver::<1, 1>(train, k, lib, lim, d, f_eng, st);
    slip_control::<1, 1>(train, k, st);
    let factor = st.control[0];
    let tc = p * t_max * factor;
    let (eta0, mut clamped) = unit.chain_efficiency_at(maps, sp, tc);
    let tw = wheel_torque(tc, ratio, eta0.mechanical);
    let control_loss = if factor < 1.0 && tc > 0.0 {
        tw * (1.0 - factor) / factor * inv_r
    } else {
        0.0
    };
    let mut cmd = [UnitTorque::default(); MAX_UNITS];
    cmd[0] = UnitTorque {
        torque_nm: tc,
        eta: eta0,
        wheel_torque_nm: tw + f_eng * r,
        force_slope: tw * inv_r * lim[0].torque_gain,
    };
    throttle_relief::<1, 1>(train, k, p, &mut cmd);
    let mut tr = tires::<1, 1>(train, k, wl, &mut cmd, f_fric, st.v_mps);
    tr.control_loss_n = control_loss;
    let want = tw * inv_r + f_eng;
    let drive_n = tr.gross_n - tr.friction_n;
    let (t_m, eta_m) = if (drive_n - want).abs() > 1e-9 * want.abs().max(1.0) {
        let t = motor_torque_for_wheel(drive_n - f_eng, r, ratio, eta0.mechanical);
        let (e, c) = unit.chain_efficiency_at(maps, sp, t);
        clamped |= c;
        (t, e)
    } else {
        (tc, eta0)
    };
    HybridDrive {
        p,
        factor,
        t_m,
        eta_m,
        clamped,
        tr,
    }
}

/// The engine side's powers over the step (engine shaft, generator electric,
/// ring; W) at the mid-step ring speed; adds the set's and generator's losses.
#[allow(clippy::too_many_arguments)]
fn hybrid_generation(
    h: &HybridTrain,
    lib: &Library,
    hs: &HybridState,
    split: Option<&SplitPoint>,
    engine_on: bool,
    om_w: f64,
    w: f64,
    hsum: &mut HybridSums,
) -> (f64, f64, f64) {
    let (n_e, t_e) = (hs.engine_speed_rpm, hs.engine_torque_nm);
    let om_e = n_e / RPM;
    let gen_maps = lib.machine(h.generator_machine);
    match split {
        Some(s) => {
            // Sun speed at the mid-step ring speed, the torques of the step.
            let om_ring = om_w * h.out_ratio;
            let om_sun = (1.0 + h.set.k) * om_e - h.set.k * om_ring;
            let p_gen_mech = -s.generator_torque_nm * om_sun;
            let eta = machine_eta(gen_maps, h.generator.k, om_sun * RPM, s.generator_torque_nm);
            let p_ring = s.ring_output_nm * om_ring;
            let p_e = t_e * om_e;
            let p_el = generator_electric(p_gen_mech, eta);
            hsum.e_set_loss_j += (p_e - p_gen_mech - p_ring) * w;
            hsum.e_gen_loss_j += (p_gen_mech - p_el) * w;
            (p_e, p_el, p_ring)
        }
        None if engine_on => {
            let g = h.generator.electric_power(gen_maps, t_e, n_e);
            // The shaft torque it takes is what it holds (its envelope clamps).
            let p_in = g.torque_nm * h.generator.ratio * om_e;
            hsum.e_gen_loss_j += (p_in - g.electric_w) * w;
            (p_in, g.electric_w, 0.0)
        }
        None => (0.0, 0.0, 0.0),
    }
}

/// The motor's mechanical and electric power and its wheel torque over the step.
struct MotorPower {
    mech_w: f64,
    electric_w: f64,
    wheel_torque_nm: f64,
}

/// The bus over the step: P_bat = P_motor + P_PTO + P_aux − P_gen through the
/// Shepherd pack (SOC, current), fuel, the supervisor's next demand and every
/// hybrid sum. Returns the pack's power and whether demand went unserved.
#[allow(clippy::too_many_arguments)]
fn hybrid_bus(
    h: &HybridTrain,
    k: &LaneConstants,
    lib: &Library,
    d: &DemandAt,
    motor: &MotorPower,
    gen: (f64, f64, f64),
    engine_on: bool,
    w: f64,
    hs: &mut HybridState,
    hm: &mut HybridSums,
) -> (f64, bool) {
    let (p_engine, p_gen_el, p_ring) = gen;
    let p_motor_el = motor.electric_w;
    let aux_w = k.aux_electric_kw * 1e3;
    let p_load = p_motor_el + d.pto_w + aux_w - p_gen_el;
    let b = h.pack.current_for_power(hs.soc, p_load);
    let short = p_load - b.power_w;
    // A relative margin for the pack's solve round-off only (f64: ~1e-12).
    // The WGSL twin uses 1e-5: its f32 solve is good to a few 1e-7, and a
    // false 'unserved' step would count as full throttle (feasibility).
    let unserved = short > 1e-6 * p_load.abs().max(1.0);
    hs.soc = h.pack.soc_step(hs.soc, b.current_a, w);
    let fuel = if engine_on {
        let (n_e, t_e) = (hs.engine_speed_rpm, hs.engine_torque_nm);
        fuel_at_point_kg_s(&lib.engine, &h.engine, n_e, t_e.max(0.0), h.fuel_lhv_mj_kg)
    } else {
        0.0
    };
    hs.demand_w = p_motor_el + d.pto_w + aux_w + h.supervisor.eta_gen * p_ring;
    hm.fuel_kg += fuel * w;
    hm.e_engine_j += p_engine * w;
    hm.e_generator_j += p_gen_el * w;
    hm.e_ring_j += p_ring * w;
    hm.e_bat_out_j += b.power_w.max(0.0) * w;
    hm.e_bat_in_j += (-b.power_w).max(0.0) * w;
    hm.e_bat_chem_j += b.ocv_v * b.current_a * w;
    hm.e_bat_loss_j += b.loss_w * w;
    if motor.mech_w >= 0.0 {
        hm.e_motor_el_in_j += p_motor_el * w;
        hm.e_motor_mech_out_j += motor.mech_w * w;
    } else {
        hm.e_motor_mech_in_j += -motor.mech_w * w;
        hm.e_motor_el_rec_j += -p_motor_el * w;
    }
    if short > 0.0 {
        hm.e_unserved_j += short * w;
    } else {
        hm.e_dumped_j += -short * w;
    }
    hm.mode_steps[hs.mode as usize] += 1;
    hm.e_motor_el_j += p_motor_el * w;
    (b.power_w, unserved)
}

/// The trace record of a hybrid step: the motor as unit 0 (the lane's terms),
/// the engine, generator, ring, pack and mode in [`HybridRecord`].
#[allow(clippy::too_many_arguments)]
fn hybrid_record(
    time_s: f64,
    x_m: f64,
    d: &DemandAt,
    dr: &HybridDrive,
    hs: &HybridState,
    h: &HybridTrain,
    motor_rpm: f64,
    v_new: f64,
    p_bat_w: f64,
    gen: (f64, f64, f64),
) -> StepRecord {
    let mut rec = StepRecord {
        time_s,
        distance_m: x_m,
        v_target_mps: d.v_target_mps,
        v_mps: v_new,
        throttle: dr.p,
        gear: hs.gear as u32 + 1,
        slip: dr.tr.wheel_slip,
        battery_power_kw: p_bat_w / 1e3,
        ..StepRecord::default()
    };
    rec.motor_speed_rpm[0] = motor_rpm;
    rec.motor_torque_nm[0] = dr.t_m;
    rec.eta_chain[0] = dr.eta_m.chain();
    rec.control[0] = dr.factor;
    rec.hybrid = Some(HybridRecord {
        motor_speed_rpm: motor_rpm * h.motor_speed_scale,
        motor_torque_nm: dr.t_m / h.motor_speed_scale,
        engine_speed_rpm: hs.engine_speed_rpm,
        engine_torque_nm: hs.engine_torque_nm,
        engine_kw: gen.0 / 1e3,
        generator_kw: gen.1 / 1e3,
        ring_kw: gen.2 / 1e3,
        soc: hs.soc,
        mode: hs.mode as u8,
    });
    rec
}

/// The hybrid's operating point at the step's start (see [`hybrid_stage`]).
struct HybridStage {
    ratio: f64,
    n_m: f64,
    lim: [UnitLimit; MAX_UNITS],
    engine_on: bool,
    split: Option<SplitPoint>,
    f_eng: f64,
}

/// Transmission, motor limit, engine; a split's ring force at the wheels.
fn hybrid_stage(
    st: &LaneState,
    hs: &mut HybridState,
    train: &Drivetrain,
    h: &HybridTrain,
    k: &LaneConstants,
    lib: &Library,
) -> HybridStage {
    let unit = &train.units[0];
    let maps = lib.machine(unit.machine);
    let r = unit.radius_m;
    let inv_r = k.inv_radius[0];
    let wheel_rpm = st.group_speed_mps[0] * inv_r * RPM;
    let ratio = motor_ratio(h, train, maps, hs, st.v_mps, wheel_rpm);
    let n_m = motor_speed_rpm(st.group_speed_mps[0], r, ratio);
    let sp = at_speed(maps, n_m);
    let ring_rpm = wheel_rpm * h.out_ratio;
    let engine_on = engine_stage(h, k, lib, hs, ring_rpm);
    let (n_e, t_e) = (hs.engine_speed_rpm, hs.engine_torque_nm);
    let split = (h.kind.is_split() && engine_on).then(|| single_split(&h.set, n_e, t_e, ring_rpm));
    let f_eng = split.map_or(0.0, |s| {
        wheel_torque(s.ring_output_nm, h.out_ratio, h.eta_axle) * inv_r
    });
    let mut lim = [UnitLimit::default(); MAX_UNITS];
    lim[0] = UnitLimit::at(unit, n_m, sp, ratio, hs.gear);
    HybridStage {
        ratio,
        n_m,
        lim,
        engine_on,
        split,
        f_eng,
    }
}

/// One step of a hybrid lane (module doc).
#[allow(clippy::too_many_arguments)]
pub fn hybrid_step<O: Observer>(
    st: &mut LaneState,
    hs: &mut HybridState,
    hsum: &mut HybridSums,
    train: &Drivetrain,
    h: &HybridTrain,
    k: &LaneConstants,
    cycle: &PreparedCycle,
    lib: &Library,
    obs: &mut O,
) {
    let r = train.units[0].radius_m;
    let inv_r = k.inv_radius[0];
    let d = demand(k, cycle, st);
    let wl = wheel_loads(k, &d, st, cycle.cone_index_pa);
    let HybridStage {
        ratio,
        n_m,
        lim,
        engine_on,
        split,
        f_eng,
    } = hybrid_stage(st, hs, train, h, k, lib);
    let dr = hybrid_drive(train, k, lib, &d, &wl, &lim, f_eng, st);
    let v = st.v_mps;
    let x = st.x_m;
    let v_new = vehicle::<1, 1>(train, k, &wl, &d, &dr.tr, st);

    // Energy at the mid-step speeds (as lane::step::energy).
    let span = step_span(k, st.x_m, v, v_new, cycle.distance_m);
    let w = span.w;
    let vw_mid = wheel_speed_for_slip(dr.tr.group_slip[0], span.v_mid, k.v_min_mps).max(0.0);
    let om_w = vw_mid * inv_r;
    let om_m = om_w * ratio;
    let motor = MotorPower {
        mech_w: dr.t_m * om_m,
        electric_w: battery_power(dr.t_m, om_m, dr.eta_m.electric),
        wheel_torque_nm: wheel_torque(dr.t_m, ratio, dr.eta_m.mechanical),
    };
    let gen = hybrid_generation(h, lib, hs, split.as_ref(), engine_on, om_w, w, hsum);
    let (p_bat, unserved) = hybrid_bus(h, k, lib, &d, &motor, gen, engine_on, w, hs, hsum);
    hs.out_torque_nm = stage_output_torque(dr.t_m, ratio / h.out_ratio, h.cvt.eta);
    // Motor path: T·ω_m − T_w·ω_w; ring path: T_R·ω_R·(1 − η_axle) forward.
    let p_wheel_eng = f_eng * r * om_w;
    hsum.e_trans_loss_j += (motor.mech_w - motor.wheel_torque_nm * om_w + gen.2 - p_wheel_eng) * w;
    let p_wheel = (motor.wheel_torque_nm + f_eng * r) * om_w;
    vehicle_sums(
        k,
        &span,
        &dr.tr,
        &d,
        v,
        v_new,
        motor.electric_w,
        p_wheel,
        st,
    );
    let full = dr.p >= k.full_throttle || unserved;
    step_counters(
        k,
        st,
        &d,
        &dr.tr,
        dr.p,
        full,
        dr.clamped,
        dr.factor < 1.0,
        v_new,
    );
    if O::ACTIVE {
        let time_s = st.sums.steps as f64 * k.dt_s;
        obs.step(&hybrid_record(
            time_s, x, &d, &dr, hs, h, n_m, v_new, p_bat, gen,
        ));
    }
    st.v_mps = v_new;
    st.sums.steps += 1;
}

/// Runs a hybrid lane to the end of the cycle (or a limit): its metrics, with
/// `energy_kwh` the SOC-corrected total energy (fuel + ∫E_ocv·i dt).
pub fn simulate_hybrid<O: Observer>(
    train: &Drivetrain,
    h: &HybridTrain,
    cycle: &PreparedCycle,
    veh: &Vehicle,
    lib: &Library,
    sim: &SimParams,
    obs: &mut O,
) -> LaneMetrics {
    // The stages run with the 1-unit, 1-group shape (`::<1, 1>`).
    assert_eq!(
        (train.n_units, train.n_groups),
        (1, 1),
        "a hybrid train drives one group with one motor"
    );
    let k = LaneConstants::new(train, cycle, veh, sim);
    let limits = StepLimits::new(cycle, sim);
    let mut st = LaneState::initial(cycle.v_target_at(0.0));
    let mut hs = HybridState::initial(h);
    let mut sums = HybridSums::default();
    while running(&st, cycle, &limits) {
        hybrid_step(&mut st, &mut hs, &mut sums, train, h, &k, cycle, lib, obs);
    }
    let mut m = st.sums.finish(
        st.x_m,
        st.last_frac,
        cycle.distance_m,
        sim.dt_s,
        sim.aux_electric_kw,
    );
    finish_hybrid(&mut m, &sums, &hs, h, sim.dt_s);
    m
}

/// The hybrid figures of a lane and its totals on the hybrid's terms.
pub fn finish_hybrid(
    m: &mut LaneMetrics,
    s: &HybridSums,
    hs: &HybridState,
    h: &HybridTrain,
    dt_s: f64,
) {
    let kwh = 1.0 / 3.6e6;
    // The last step is cut at the cycle's end (`m.time_s`): so is its mode's time.
    let mut mode_s = s.mode_steps.map(|n| n as f64 * dt_s);
    let cut = mode_s.iter().sum::<f64>() - m.time_s;
    mode_s[hs.mode as usize] = (mode_s[hs.mode as usize] - cut).max(0.0);
    let fuel_j = s.fuel_kg * h.fuel_lhv_mj_kg * 1e6;
    let total = fuel_j + s.e_bat_chem_j;
    let hours = m.time_s / 3600.0;
    let motor_in = s.e_motor_el_in_j + s.e_motor_mech_in_j;
    let motor_out = s.e_motor_mech_out_j + s.e_motor_el_rec_j;
    m.energy_kwh = total * kwh;
    m.traction_kwh = m.energy_kwh - m.pto_kwh - m.aux_kwh;
    m.regen_kwh = s.e_motor_el_rec_j * kwh;
    m.hybrid = HybridMetrics {
        fuel_kg: s.fuel_kg,
        fuel_kwh: fuel_j * kwh,
        fuel_l_per_h: if hours > 0.0 {
            s.fuel_kg / h.fuel_density_kg_l / hours
        } else {
            f64::NAN
        },
        engine_kwh: s.e_engine_j * kwh,
        generator_kwh: s.e_generator_j * kwh,
        ring_kwh: s.e_ring_j * kwh,
        planetary_loss_kwh: s.e_set_loss_j * kwh,
        battery_out_kwh: s.e_bat_out_j * kwh,
        battery_in_kwh: s.e_bat_in_j * kwh,
        battery_chem_kwh: s.e_bat_chem_j * kwh,
        battery_loss_kwh: s.e_bat_loss_j * kwh,
        soc_initial: h.soc_initial,
        soc_final: hs.soc,
        motor_in_kwh: motor_in * kwh,
        motor_out_kwh: motor_out * kwh,
        motor_recovered_kwh: s.e_motor_el_rec_j * kwh,
        motor_loss_kwh: (motor_in - motor_out) * kwh,
        motor_mean_efficiency: if motor_in > 0.0 {
            motor_out / motor_in
        } else {
            f64::NAN
        },
        motor_electric_kwh: s.e_motor_el_j * kwh,
        generator_loss_kwh: s.e_gen_loss_j * kwh,
        transmission_loss_kwh: s.e_trans_loss_j * kwh,
        unserved_kwh: s.e_unserved_j * kwh,
        dumped_kwh: s.e_dumped_j * kwh,
        mode_s,
    };
}
