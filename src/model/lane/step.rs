//! One step of a lane, as the stages of docs/model.md §6 in order: demand → loads →
//! unit limits → driver → unit torques → tires → vehicle → energy. Each stage
//! is a function with a WGSL twin of the same name in `shaders/lane.wgsl`.
//!
//! Sums over wheels run pairwise, (FL + FR) + (RL + RR): with left and right
//! alike that is exactly twice the per-axle value, the arithmetic of the
//! two-axle loop this generalises.

// Index loops over wheels, groups and units read like their WGSL twins.
#![allow(clippy::needless_range_loop)]

use super::{LaneState, Observer, PreparedCycle, StepRecord, Vehicle};
use crate::maps::Library;
use crate::model::driver::{integrate_error, preview_acceleration, throttle};
use crate::model::drivetrain::{
    at_speed, battery_power, gear_for_speed, motor_speed_rpm, wheel_torque, ChainEta, Drivetrain,
    SpeedPoint, ETA_FLOOR, MAX_GROUPS, MAX_UNITS, MAX_WHEELS,
};
use crate::model::tire::{
    axle_slip, group_slip, lugre_peak, lugre_ratio, lugre_slip, magic_formula_slip,
    magic_formula_slope, mobility_number_with, motion_resistance_ratio, multipass_cone_index,
    traction_amplitude, wheel_speed_for_slip, TireCurve,
};
use crate::model::vehicle::{drag_force, tire_loads_sin_cos};
use crate::params::{SimParams, SlipControl, SoilCoefficients, Tractor, G};

/// Per-lane invariants, hoisted out of the loop (libm calls may write errno,
/// so the compiler would otherwise reload them every step).
#[derive(Debug, Clone)]
pub struct LaneConstants {
    pub tractor: Tractor,
    pub soil: SoilCoefficients,
    pub control: SlipControl,
    pub dt_s: f64,
    pub inv_dt: f64,
    pub v_min_mps: f64,
    pub preview_s: f64,
    pub driver_ki: f64,
    pub driver_integral_max: f64,
    pub full_throttle: f64,
    pub mass_kg: f64,
    pub towed_mass_kg: f64,
    /// Tractor with its wheels' inertia, and the trailer.
    pub inv_mass_moving: f64,
    pub mass_moving_kg: f64,
    pub v_shift_mps: f64,
    pub tire_factor_m2: [f64; 2],
    pub inv_radius: [f64; MAX_UNITS],
    pub shape_limit: f64,
    pub slip_limit: f64,
    /// The cycle's tire model.
    pub tire: TireCurve,
    /// Group of each wheel.
    pub wheel_group: [usize; MAX_WHEELS],
    /// Whether wheel w has the same slip as wheel w − 1 (left/right of one group).
    pub mirrors_left: [bool; MAX_WHEELS],
    /// The axle of a group whose wheels are all on one axle.
    pub group_axle: [Option<usize>; MAX_GROUPS],
    pub aux_electric_kw: f64,
}

impl LaneConstants {
    pub fn new(train: &Drivetrain, cycle: &PreparedCycle, veh: &Vehicle, sim: &SimParams) -> Self {
        let (wheel_group, mirrors_left) = train.wheel_tables();
        let mut inv_radius = [0.0; MAX_UNITS];
        for (u, unit) in train.units().iter().enumerate() {
            inv_radius[u] = 1.0 / unit.radius_m;
        }
        let m_move = veh.mass_eff_kg + cycle.towed_mass_kg;
        Self {
            tractor: veh.tractor.clone(),
            soil: veh.soil,
            control: sim.slip_control,
            dt_s: sim.dt_s,
            inv_dt: 1.0 / sim.dt_s,
            v_min_mps: sim.v_min_mps,
            preview_s: sim.preview_s,
            driver_ki: sim.driver_ki,
            driver_integral_max: sim.driver_integral_max,
            full_throttle: sim.full_throttle,
            mass_kg: veh.tractor.mass_kg,
            towed_mass_kg: cycle.towed_mass_kg,
            inv_mass_moving: 1.0 / m_move,
            mass_moving_kg: m_move,
            v_shift_mps: veh.v_shift_mps,
            tire_factor_m2: veh.tire_factor_m2,
            inv_radius,
            shape_limit: 1.0 - (-veh.soil.gt_c * sim.slip_limit).exp(),
            slip_limit: sim.slip_limit,
            tire: cycle.tire,
            wheel_group,
            mirrors_left,
            group_axle: train.group_axles(),
            aux_electric_kw: sim.aux_electric_kw,
        }
    }
}

/// The drivetrain's units, their count fixed at compile time for the common
/// shapes (NU > 0: the loops unroll); NU = 0 reads it from the drivetrain.
#[inline(always)]
pub fn units_of<const NU: usize>(train: &Drivetrain) -> &[crate::model::drivetrain::DriveUnit] {
    if NU == 0 {
        train.units()
    } else {
        &train.units[..NU]
    }
}

/// The drivetrain's wheel-group count, as [`units_of`].
#[inline(always)]
pub fn groups_of<const NG: usize>(train: &Drivetrain) -> usize {
    if NG == 0 {
        train.n_groups
    } else {
        NG
    }
}

/// Step bounds of a lane: the time limit and the stall abort, in steps.
#[derive(Debug, Clone, Copy)]
pub struct StepLimits {
    pub max_steps: u64,
    pub abort_stall_steps: u64,
}

impl StepLimits {
    pub fn new(cycle: &PreparedCycle, sim: &SimParams) -> Self {
        Self {
            max_steps: (cycle.time_limit_s / sim.dt_s).ceil() as u64,
            abort_stall_steps: Self::abort_stall_steps(sim),
        }
    }
    /// A lane stalled for more steps than this ends.
    pub fn abort_stall_steps(sim: &SimParams) -> u64 {
        (sim.abort_stall_s / sim.dt_s).ceil() as u64
    }
}

/// The demand at x and the forces it implies before the tires.
#[derive(Debug, Clone, Copy)]
pub struct DemandAt {
    pub v_target_mps: f64,
    /// Target speed at the preview point x + v·T_p.
    pub v_preview_mps: f64,
    pub draft_n: f64,
    pub pto_w: f64,
    pub sin_slope: f64,
    pub cos_slope: f64,
    pub f_air_n: f64,
    pub f_slope_n: f64,
}

/// Demand at the lane's position: the cycle's signals, drag and grade force.
#[inline(always)]
pub fn demand(k: &LaneConstants, cycle: &PreparedCycle, st: &LaneState) -> DemandAt {
    let [v_target, draft, slope, pto_w] = cycle.at(st.x_m);
    let v_preview = cycle.v_target_at(st.x_m + st.v_mps * k.preview_s);
    // Field cycles are mostly level: skip the libm call there.
    let (sin_th, cos_th) = if slope == 0.0 {
        (0.0, 1.0)
    } else {
        slope.sin_cos()
    };
    DemandAt {
        v_target_mps: v_target,
        v_preview_mps: v_preview,
        draft_n: draft,
        pto_w,
        sin_slope: sin_th,
        cos_slope: cos_th,
        f_air_n: drag_force(&k.tractor, st.v_mps),
        f_slope_n: k.mass_kg * G * sin_th,
    }
}

/// Vertical load, mobility number and traction amplitude of each wheel.
#[derive(Debug, Clone, Copy, Default)]
pub struct WheelLoads {
    pub load_n: [f64; MAX_WHEELS],
    pub bn: [f64; MAX_WHEELS],
    pub amplitude: [f64; MAX_WHEELS],
    /// Magic Formula and LuGre: the largest traction ratio this step and its
    /// slip (LuGre's peak moves with speed); unused by Brixius.
    pub ratio_cap: f64,
    pub slip_cap: f64,
}

/// Loads with load transfer (the trailer's inertia at the last step's
/// acceleration loads the hitch), per axle, the same on the left and right
/// wheel in straight running; the rear wheels run in the front ruts.
#[inline(always)]
pub fn wheel_loads(k: &LaneConstants, d: &DemandAt, st: &LaneState, ci_pa: f64) -> WheelLoads {
    let draft_hitch = d.draft_n + k.towed_mass_kg * st.accel_mps2;
    let (fw_f, fw_r) = tire_loads_sin_cos(
        &k.tractor,
        d.sin_slope,
        d.cos_slope,
        draft_hitch,
        d.f_air_n,
        st.accel_mps2,
    );
    let bn_f = mobility_number_with(ci_pa, k.tire_factor_m2[0], fw_f);
    let ci_r = multipass_cone_index(ci_pa, bn_f, &k.soil);
    let bn_r = mobility_number_with(ci_r, k.tire_factor_m2[1], fw_r);
    let amp_f = traction_amplitude(bn_f, &k.soil);
    let amp_r = traction_amplitude(bn_r, &k.soil);
    let (ratio_cap, slip_cap) = match &k.tire {
        TireCurve::Brixius => (0.0, 0.0),
        TireCurve::MagicFormula { y_cap, .. } => (*y_cap, k.slip_limit),
        TireCurve::LuGre(p) => lugre_peak(st.v_mps, k.v_min_mps, k.slip_limit, p),
    };
    WheelLoads {
        load_n: [fw_f, fw_f, fw_r, fw_r],
        bn: [bn_f, bn_f, bn_r, bn_r],
        amplitude: [amp_f, amp_f, amp_r, amp_r],
        ratio_cap,
        slip_cap,
    }
}

/// A unit at the start of the step: its motor speed, map cell, limit and ratio.
#[derive(Debug, Clone, Copy)]
pub struct UnitLimit {
    pub speed_rpm: f64,
    pub sp: SpeedPoint,
    pub torque_max_nm: f64,
    pub ratio: f64,
    /// 0-based gear.
    pub gear: usize,
    /// d ln T_max / d v_w: how the limit moves with the group's wheel speed
    /// (1/(m/s); negative above base speed).
    pub torque_gain: f64,
}

impl UnitLimit {
    /// A unit at motor speed n (its speed cell sp) through `ratio` in `gear`.
    #[inline(always)]
    pub fn at(
        unit: &crate::model::drivetrain::DriveUnit,
        speed_rpm: f64,
        sp: SpeedPoint,
        ratio: f64,
        gear: usize,
    ) -> Self {
        let dn_dvw = ratio / unit.radius_m * 30.0 / std::f64::consts::PI;
        let torque_gain = if sp.torque_max_ref_nm > 0.0 {
            sp.torque_slope_ref / sp.torque_max_ref_nm * dn_dvw
        } else {
            0.0
        };
        Self {
            speed_rpm,
            sp,
            torque_max_nm: unit.k * sp.torque_max_ref_nm,
            ratio,
            gear,
            torque_gain,
        }
    }
}

impl Default for UnitLimit {
    fn default() -> Self {
        Self {
            speed_rpm: 0.0,
            sp: SpeedPoint {
                i: 0,
                a: 0.0,
                torque_max_ref_nm: 0.0,
                torque_slope_ref: 0.0,
            },
            torque_max_nm: 0.0,
            ratio: 0.0,
            gear: 0,
            torque_gain: 0.0,
        }
    }
}

/// Motor speeds and limits from the last step's wheel speeds and gears.
#[inline(always)]
pub fn unit_limits<const NU: usize, const NG: usize>(
    train: &Drivetrain,
    k: &LaneConstants,
    lib: &Library,
    st: &LaneState,
) -> [UnitLimit; MAX_UNITS] {
    let mut out = [UnitLimit::default(); MAX_UNITS];
    for (u, unit) in units_of::<NU>(train).iter().enumerate() {
        let gear = gear_for_speed(st.v_mps, k.v_shift_mps, unit.gears);
        let ratio = unit.ratio[gear];
        let n = motor_speed_rpm(st.group_speed_mps[unit.group], unit.radius_m, ratio);
        out[u] = UnitLimit::at(unit, n, at_speed(lib.machine(unit.machine), n), ratio, gear);
    }
    out
}

/// Throttle p ∈ [−1, 1] and friction-brake force from the force needed for the
/// preview acceleration over what the drivetrain can give now: each unit at
/// full torque through its chain (the last step's efficiency would feed back
/// and make the throttle chatter). `f_given` is a wheel force the units need
/// not make (a power split's ring; 0 otherwise). Updates the integral term.
#[inline(always)]
pub fn driver<const NU: usize, const NG: usize>(
    train: &Drivetrain,
    k: &LaneConstants,
    lib: &Library,
    lim: &[UnitLimit; MAX_UNITS],
    d: &DemandAt,
    f_given: f64,
    st: &mut LaneState,
) -> (f64, f64) {
    st.integral = integrate_error(
        st.integral,
        d.v_target_mps - st.v_mps,
        k.driver_ki,
        k.dt_s,
        k.driver_integral_max,
    );
    let a_cmd = preview_acceleration(d.v_preview_mps, st.v_mps, k.preview_s) + st.integral;
    let f_need = k.mass_moving_kg * a_cmd + d.draft_n + d.f_air_n + d.f_slope_n + st.f_roll_n;
    let (mut f_mot, mut f_gen) = (0.0, 0.0);
    for (u, unit) in units_of::<NU>(train).iter().enumerate() {
        let l = &lim[u];
        let e = unit
            .mechanical_efficiency_at(lib.machine(unit.machine), &l.sp, l.torque_max_nm)
            .max(ETA_FLOOR);
        f_mot += l.torque_max_nm * l.ratio * e * k.inv_radius[u];
        f_gen += l.torque_max_nm * l.ratio / e * k.inv_radius[u];
    }
    throttle(f_need - f_given, f_mot, f_gen)
}

/// A unit's torque command and its chain efficiency.
#[derive(Debug, Clone, Copy)]
pub struct UnitTorque {
    pub torque_nm: f64,
    pub eta: ChainEta,
    /// Wheel torque through the chain.
    pub wheel_torque_nm: f64,
    /// d(wheel force)/d v_w through the limit (N per m/s of wheel speed).
    pub force_slope: f64,
}

impl Default for UnitTorque {
    fn default() -> Self {
        Self {
            torque_nm: 0.0,
            eta: ChainEta {
                electric: 0.0,
                mechanical: 0.0,
            },
            wheel_torque_nm: 0.0,
            force_slope: 0.0,
        }
    }
}

/// Torque commands p·T_max (times the slip controller's factor), chain
/// efficiencies and wheel torques. Returns them, whether a lookup clamped to
/// the envelope, and the wheel force the slip controller took away.
#[inline(always)]
pub fn unit_torques<const NU: usize, const NG: usize>(
    train: &Drivetrain,
    k: &LaneConstants,
    lib: &Library,
    lim: &[UnitLimit; MAX_UNITS],
    p: f64,
    st: &LaneState,
) -> ([UnitTorque; MAX_UNITS], bool, f64) {
    let mut out = [UnitTorque::default(); MAX_UNITS];
    let mut clamped = false;
    let mut loss = 0.0;
    for (u, unit) in units_of::<NU>(train).iter().enumerate() {
        let l = &lim[u];
        let f = st.control[u];
        let tc = p * l.torque_max_nm * f;
        let (eta, cl) = unit.chain_efficiency_at(lib.machine(unit.machine), &l.sp, tc);
        clamped |= cl;
        let tw = wheel_torque(tc, l.ratio, eta.mechanical);
        if f < 1.0 && tc > 0.0 {
            loss += tw * (1.0 - f) / f * k.inv_radius[u];
        }
        out[u] = UnitTorque {
            torque_nm: tc,
            eta,
            wheel_torque_nm: tw,
            force_slope: tw * k.inv_radius[u] * l.torque_gain,
        };
    }
    (out, clamped, loss)
}

/// The driver's answer to a limit that moves with wheel speed: below full
/// throttle (0 < |p| < 1) it sets p for the total force, so a group's force
/// moves only by its own slope times the other groups' share of the drive,
/// dF_g/dv_g = S_g·(1 − F_g/F) (0 with one group); at |p| = 1 the whole slope
/// stays. Scales each unit's `force_slope`, the Newton update's gain.
#[inline(always)]
pub fn throttle_relief<const NU: usize, const NG: usize>(
    train: &Drivetrain,
    k: &LaneConstants,
    p: f64,
    cmd: &mut [UnitTorque; MAX_UNITS],
) {
    if p.abs() >= 1.0 {
        return;
    }
    let mut f_group = [0.0; MAX_GROUPS];
    let mut f_all = 0.0;
    for (u, unit) in units_of::<NU>(train).iter().enumerate() {
        let f = cmd[u].wheel_torque_nm * k.inv_radius[u];
        f_group[unit.group] += f;
        f_all += f;
    }
    for (u, unit) in units_of::<NU>(train).iter().enumerate() {
        let share = if f_all != 0.0 {
            f_group[unit.group] / f_all
        } else {
            1.0
        };
        cmd[u].force_slope *= 1.0 - share;
    }
}

/// What the tires transmit this step.
#[derive(Debug, Clone, Copy)]
pub struct TireForces {
    pub group_slip: [f64; MAX_GROUPS],
    pub wheel_slip: [f64; MAX_WHEELS],
    /// Σ F_gross over the wheels.
    pub gross_n: f64,
    /// Friction-brake force actually applied (≤ 0).
    pub friction_n: f64,
    /// Force the slip controller took away from the driver's command (≥ 0 in magnitude).
    pub control_loss_n: f64,
    /// d s/d v_w of each group through its units' limits: the slope of the
    /// step's map from wheel speed to slip ([`vehicle`] solves it).
    pub slip_gain: [f64; MAX_GROUPS],
    /// A group held at its traction cap: the rise in wheel speed after which
    /// its units' limit falls below the cap (the map's kink); otherwise MAX.
    pub release_dx: [f64; MAX_GROUPS],
}

impl Default for TireForces {
    fn default() -> Self {
        Self {
            group_slip: [0.0; MAX_GROUPS],
            wheel_slip: [0.0; MAX_WHEELS],
            gross_n: 0.0,
            friction_n: 0.0,
            control_loss_n: 0.0,
            slip_gain: [0.0; MAX_GROUPS],
            release_dx: [f64::MAX; MAX_GROUPS],
        }
    }
}

/// (FL + FR) + (RL + RR).
#[inline(always)]
fn pairwise(v: &[f64; MAX_WHEELS]) -> f64 {
    (v[0] + v[1]) + (v[2] + v[3])
}

/// Sum over the wheels of one group, pairwise.
#[inline(always)]
fn group_sum(v: &[f64; MAX_WHEELS], group: usize, wheel_group: &[usize; MAX_WHEELS]) -> f64 {
    let pick = |w: usize| if wheel_group[w] == group { v[w] } else { 0.0 };
    (pick(0) + pick(1)) + (pick(2) + pick(3))
}

/// What group g of load `load` transmits when its units and brake ask `want`:
/// (slip, transmitted force, ds/dF: 0 where traction control caps it).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn group_traction(
    k: &LaneConstants,
    wl: &WheelLoads,
    weighted: &[f64; MAX_WHEELS],
    g: usize,
    want: f64,
    load: f64,
    v_mps: f64,
) -> (f64, f64, f64) {
    let c = &k.soil;
    match &k.tire {
        TireCurve::Brixius => {
            if let Some(a) = k.group_axle[g] {
                // Every wheel of the group on one axle: one amplitude.
                let amp = wl.amplitude[2 * a];
                let (s, gt) = axle_slip(want, load, amp, k.shape_limit, c);
                let ds = brixius_slip_per_n((gt - c.gt_d) / amp, amp * load, k.shape_limit, c);
                (s, gt * load, ds)
            } else {
                let w_sum = group_sum(weighted, g, &k.wheel_group);
                let (s, y) = group_slip(want, load, w_sum, k.shape_limit, c);
                let mut force = [0.0; MAX_WHEELS];
                for w in 0..MAX_WHEELS {
                    if k.wheel_group[w] == g {
                        force[w] = weighted[w] * y + wl.load_n[w] * c.gt_d;
                    }
                }
                let ds = brixius_slip_per_n(y, w_sum, k.shape_limit, c);
                (s, pairwise(&force), ds)
            }
        }
        TireCurve::MagicFormula { b, c, d, e, .. } => {
            let y = (want / load).clamp(-wl.ratio_cap, wl.ratio_cap);
            let s = magic_formula_slip(y, *b, *c, *d, *e, wl.slip_cap);
            // analytic: near the curve's flat top a difference loses it to rounding
            let dy = magic_formula_slope(s, *b, *c, *d, *e);
            let ds = ratio_slip_per_n(y, wl.ratio_cap, load, dy);
            (s, y * load, ds)
        }
        TireCurve::LuGre(p) => {
            let y = (want / load).clamp(-wl.ratio_cap, wl.ratio_cap);
            let s = lugre_slip(y, v_mps, k.v_min_mps, wl.slip_cap, p);
            let dy = curve_slope(s, |s| lugre_ratio(s, v_mps, k.v_min_mps, p));
            let ds = ratio_slip_per_n(y, wl.ratio_cap, load, dy);
            (s, y * load, ds)
        }
    }
}

/// Slip of each group for the traction its units and its share of the friction
/// brake (by load) ask; traction control caps it, and a unit whose group cannot
/// transmit its torque gets its command cut to what is transmitted. Magic
/// Formula and LuGre ratios do not depend on the load: a group's wheels share
/// slip and ratio y = F/ΣF_w. `v_mps` is the vehicle speed (LuGre's slip velocity).
#[inline(always)]
pub fn tires<const NU: usize, const NG: usize>(
    train: &Drivetrain,
    k: &LaneConstants,
    wl: &WheelLoads,
    cmd: &mut [UnitTorque; MAX_UNITS],
    f_fric: f64,
    v_mps: f64,
) -> TireForces {
    let load_total = pairwise(&wl.load_n);
    let mut weighted = [0.0; MAX_WHEELS];
    for w in 0..MAX_WHEELS {
        weighted[w] = wl.load_n[w] * wl.amplitude[w];
    }
    let mut out = TireForces::default();
    let mut share_left = 1.0;
    let mut fric_scaled = 0.0;
    for g in 0..groups_of::<NG>(train) {
        let load = group_sum(&wl.load_n, g, &k.wheel_group);
        // The last group takes the rest, so the shares sum to one exactly.
        let share = if g + 1 == groups_of::<NG>(train) {
            share_left
        } else {
            load / load_total
        };
        share_left -= share;
        let (mut drive, mut drive_slope) = (0.0, 0.0);
        for (u, unit) in units_of::<NU>(train).iter().enumerate() {
            if unit.group == g {
                drive += cmd[u].wheel_torque_nm * k.inv_radius[u];
                drive_slope += cmd[u].force_slope;
            }
        }
        let want = drive + f_fric * share;
        let (s, transmitted, slip_per_n) = group_traction(k, wl, &weighted, g, want, load, v_mps);
        out.slip_gain[g] = slip_per_n * drive_slope;
        // A group at its cap whose limit falls with speed: where the cap lets go.
        let release = if slip_per_n == 0.0 && drive_slope != 0.0 {
            (transmitted - want) / drive_slope
        } else {
            0.0
        };
        out.release_dx[g] = if release > 0.0 { release } else { f64::MAX };
        for w in 0..MAX_WHEELS {
            if k.wheel_group[w] == g {
                out.wheel_slip[w] = s;
            }
        }
        let scale = if want.abs() > 1e-9 {
            transmitted / want
        } else {
            1.0
        };
        for (u, unit) in units_of::<NU>(train).iter().enumerate() {
            if unit.group == g {
                cmd[u].torque_nm *= scale;
            }
        }
        fric_scaled += share * scale;
        out.group_slip[g] = s;
        out.gross_n += transmitted;
    }
    out.friction_n = f_fric * fric_scaled;
    out
}

/// The slip controller (`[sim.slip_control]`): a unit whose group slipped above
/// the upper target in the last step has its torque factor lowered at
/// `down_per_s`; below the lower target it is restored at `up_per_s`; inside
/// the band it holds. Rates per second keep it free of chatter at any step.
#[inline(always)]
pub fn slip_control<const NU: usize, const NG: usize>(
    train: &Drivetrain,
    k: &LaneConstants,
    st: &mut LaneState,
) {
    let c = &k.control;
    if !c.enabled {
        return;
    }
    for (u, unit) in units_of::<NU>(train).iter().enumerate() {
        let s = st.group_slip[unit.group].abs();
        let f = st.control[u];
        st.control[u] = if s > c.upper {
            (f - c.down_per_s * k.dt_s).max(c.min_factor)
        } else if s < c.lower {
            (f + c.up_per_s * k.dt_s).min(1.0)
        } else {
            f
        };
    }
}

/// The vehicle equation, semi-implicit: v from this step's forces, then the
/// groups' wheel speeds for their slips at the new v. Returns (v_new, f_roll).
#[inline(always)]
pub fn vehicle<const NU: usize, const NG: usize>(
    train: &Drivetrain,
    k: &LaneConstants,
    wl: &WheelLoads,
    d: &DemandAt,
    tr: &TireForces,
    st: &mut LaneState,
) -> f64 {
    let c = &k.soil;
    let mut rho = [0.0; MAX_WHEELS];
    for w in 0..MAX_WHEELS {
        rho[w] = if k.mirrors_left[w] {
            rho[w - 1]
        } else if let TireCurve::LuGre(p) = &k.tire {
            // firm ground: a constant rolling resistance
            wl.load_n[w] * p.rolling_resistance
        } else {
            wl.load_n[w] * motion_resistance_ratio(wl.bn[w], tr.wheel_slip[w], c)
        };
    }
    let f_roll = pairwise(&rho);
    let a = (tr.gross_n - f_roll - d.f_air_n - d.f_slope_n - d.draft_n) * k.inv_mass_moving;
    let v = st.v_mps;
    let v_new = (v + a * k.dt_s).max(0.0);
    st.accel_mps2 = (v_new - v) * k.inv_dt;
    st.f_roll_n = f_roll;
    for g in 0..groups_of::<NG>(train) {
        // Braking slip at standstill would turn the wheels backwards: they stop.
        let s = tr.group_slip[g];
        let vw = wheel_speed_for_slip(s, v_new, k.v_min_mps).max(0.0);
        st.group_speed_mps[g] = next_group_speed(
            st.group_speed_mps[g],
            vw,
            wheel_speed_per_slip(s, v_new, k.v_min_mps) * tr.slip_gain[g],
            tr.release_dx[g],
        );
    }
    v_new
}

/// Slip per newton of group force on the Brixius curve at shape y (W: the
/// group's Σ load·amplitude); 0 where traction control holds |y| at its cap.
#[inline(always)]
pub fn brixius_slip_per_n(y: f64, weighted_n: f64, shape_limit: f64, c: &SoilCoefficients) -> f64 {
    if y.abs() < shape_limit {
        1.0 / (c.gt_c * (1.0 - y.abs()) * weighted_n)
    } else {
        0.0
    }
}

/// Slip step of [`curve_slope`].
pub const RATIO_SLIP_STEP: f64 = 1e-3;

/// dy/ds of a ratio curve (LuGre) at |s|, a forward difference.
#[inline(always)]
fn curve_slope(s: f64, curve: impl Fn(f64) -> f64) -> f64 {
    let a = s.abs();
    (curve(a + RATIO_SLIP_STEP) - curve(a)) / RATIO_SLIP_STEP
}

/// Slip per newton on a ratio curve of slope `dy_ds`; 0 at the cap or where
/// the curve does not rise.
#[inline(always)]
pub fn ratio_slip_per_n(y: f64, cap: f64, load_n: f64, dy_ds: f64) -> f64 {
    if y.abs() < cap && dy_ds > 0.0 {
        1.0 / (dy_ds * load_n)
    } else {
        0.0
    }
}

/// d v_w / d s of [`wheel_speed_for_slip`] at vehicle speed v.
#[inline(always)]
pub fn wheel_speed_per_slip(s: f64, v: f64, v_min: f64) -> f64 {
    if s >= 0.0 {
        let vw = v / (1.0 - s);
        if vw >= v_min {
            vw / (1.0 - s)
        } else {
            v_min
        }
    } else {
        v.max(v_min)
    }
}

/// The group speed the next step's limits use. With quasi-static wheels a unit
/// above base speed closes a loop within the step (wheel speed → T_max → slip →
/// wheel speed) whose slope `gain` ≤ 0 can pass −1 near the traction limit,
/// where the plain update (x → vw) would alternate between two slips. One
/// Newton step on x = Φ(x) lands on the equilibrium the wheel's inertia would
/// settle to instead, between x and vw for any gain ≤ 0. A group at its cap
/// (gain 0) rises at most to where the cap lets go (`release_dx`), so the
/// step does not jump past the kink of Φ and back.
#[inline(always)]
pub fn next_group_speed(x: f64, vw: f64, gain: f64, release_dx: f64) -> f64 {
    x + ((vw - x) / (1.0 - gain.min(0.0))).min(release_dx)
}

/// The step's mid-step speed, advance and weight: cut at the end of the cycle
/// (frac < 1), the powers of the step count for w = dt·frac.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepSpan {
    pub v_mid: f64,
    pub dx: f64,
    pub frac: f64,
    pub w: f64,
}

#[inline(always)]
pub fn step_span(k: &LaneConstants, x_m: f64, v: f64, v_new: f64, distance_m: f64) -> StepSpan {
    let dt = k.dt_s;
    let v_mid = 0.5 * (v + v_new);
    let dx = v_mid * dt;
    let frac = if x_m + dx > distance_m && dx > 0.0 {
        (distance_m - x_m) / dx
    } else {
        1.0
    };
    StepSpan {
        v_mid,
        dx,
        frac,
        w: dt * frac,
    }
}

/// The lane's energy sums for a step whose drive draws `p_bat` from the bus
/// for traction and gives `p_wheel` at the wheels; advances x.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn vehicle_sums(
    k: &LaneConstants,
    span: &StepSpan,
    tr: &TireForces,
    d: &DemandAt,
    v: f64,
    v_new: f64,
    p_bat: f64,
    p_wheel: f64,
    st: &mut LaneState,
) {
    let StepSpan { v_mid, dx, frac, w } = *span;
    let s = &mut st.sums;
    s.e_traction_j += p_bat * w;
    s.e_regen_j += (-p_bat).max(0.0) * w;
    s.e_pto_j += d.pto_w * w;
    s.e_friction_j += -tr.friction_n * v_mid * w;
    s.e_wheel_j += p_wheel * w;
    s.e_slip_control_j += tr.control_loss_n * v_mid * w;
    // Draft includes the trailer's inertia, F_acc the tractor's.
    s.e_productive_j += (d.draft_n + d.f_slope_n + d.f_air_n) * v_mid * w
        + (k.mass_kg + k.towed_mass_kg) * (v_new - v) * v_mid * frac;
    st.last_frac = frac;
    st.x_m += dx;
}

/// Powers over the step at the mid-step speed, the step cut at the end of the
/// cycle; with x advanced by the mean speed the work of every force is F·Δx and
/// the kinetic part telescopes to Δ(½·m·v²). Returns the battery's traction power.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn energy<const NU: usize, const NG: usize>(
    train: &Drivetrain,
    k: &LaneConstants,
    lim: &[UnitLimit; MAX_UNITS],
    cmd: &[UnitTorque; MAX_UNITS],
    tr: &TireForces,
    d: &DemandAt,
    v: f64,
    v_new: f64,
    distance_m: f64,
    st: &mut LaneState,
) -> f64 {
    let span = step_span(k, st.x_m, v, v_new, distance_m);
    let mut vw_mid = [0.0; MAX_GROUPS];
    for g in 0..groups_of::<NG>(train) {
        vw_mid[g] = wheel_speed_for_slip(tr.group_slip[g], span.v_mid, k.v_min_mps).max(0.0);
    }
    let (mut p_bat, mut p_wheel) = (0.0, 0.0);
    for (u, unit) in units_of::<NU>(train).iter().enumerate() {
        let om = vw_mid[unit.group] * k.inv_radius[u];
        let l = &lim[u];
        let t = &cmd[u];
        p_bat += battery_power(t.torque_nm, om * l.ratio, t.eta.electric);
        p_wheel += wheel_torque(t.torque_nm, l.ratio, t.eta.mechanical) * om;
    }
    vehicle_sums(k, &span, tr, d, v, v_new, p_bat, p_wheel, st);
    p_bat
}

/// The per-step counters: clamps, throttle, full-throttle (`full`: the drive
/// gave less than asked), stall, speed error, slip control, slips.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn step_counters(
    k: &LaneConstants,
    st: &mut LaneState,
    d: &DemandAt,
    tr: &TireForces,
    p: f64,
    full: bool,
    clamped: bool,
    in_control: bool,
    v_new: f64,
) {
    let s = &mut st.sums;
    s.clamps += u64::from(clamped);
    s.throttle_sum += p.max(0.0);
    s.full_steps += u64::from(full);
    s.stall_steps += u64::from(v_new < k.v_min_mps && d.v_target_mps > k.v_min_mps);
    s.speed_error2_sum += (d.v_target_mps - v_new) * (d.v_target_mps - v_new);
    s.slip_control_steps += u64::from(in_control);
    for w in 0..MAX_WHEELS {
        s.slip_sum[w] += tr.wheel_slip[w];
    }
    st.group_slip = tr.group_slip;
}

/// One step of the lane: the stages above in docs/model.md §6 order, then the
/// per-step counters.
#[inline(always)]
pub fn lane_step<O: Observer, const NU: usize, const NG: usize>(
    st: &mut LaneState,
    train: &Drivetrain,
    k: &LaneConstants,
    cycle: &PreparedCycle,
    lib: &Library,
    obs: &mut O,
) {
    let d = demand(k, cycle, st);
    let wl = wheel_loads(k, &d, st, cycle.cone_index_pa);
    let lim = unit_limits::<NU, NG>(train, k, lib, st);
    let (p, f_fric) = driver::<NU, NG>(train, k, lib, &lim, &d, 0.0, st);
    slip_control::<NU, NG>(train, k, st);
    let (mut cmd, clamped, control_loss) = unit_torques::<NU, NG>(train, k, lib, &lim, p, st);
    throttle_relief::<NU, NG>(train, k, p, &mut cmd);
    let mut tr = tires::<NU, NG>(train, k, &wl, &mut cmd, f_fric, st.v_mps);
    tr.control_loss_n = control_loss;
    let v = st.v_mps;
    let x = st.x_m;
    let v_new = vehicle::<NU, NG>(train, k, &wl, &d, &tr, st);
    let p_bat = energy::<NU, NG>(
        train,
        k,
        &lim,
        &cmd,
        &tr,
        &d,
        v,
        v_new,
        cycle.distance_m,
        st,
    );

    let in_control = st.control[..units_of::<NU>(train).len()]
        .iter()
        .any(|&f| f < 1.0);
    step_counters(
        k,
        st,
        &d,
        &tr,
        p,
        p >= k.full_throttle,
        clamped,
        in_control,
        v_new,
    );
    if O::ACTIVE {
        let mut r = StepRecord {
            time_s: st.sums.steps as f64 * k.dt_s,
            distance_m: x,
            v_target_mps: d.v_target_mps,
            v_mps: v_new,
            throttle: p,
            gear: 1,
            slip: tr.wheel_slip,
            battery_power_kw: (p_bat + d.pto_w) / 1e3 + k.aux_electric_kw,
            ..StepRecord::default()
        };
        for (u, unit) in units_of::<NU>(train).iter().enumerate() {
            r.motor_speed_rpm[u] = lim[u].speed_rpm;
            r.motor_torque_nm[u] = cmd[u].torque_nm;
            r.eta_chain[u] = cmd[u].eta.chain();
            r.control[u] = st.control[u];
            if unit.gears == train.gears() {
                r.gear = lim[u].gear as u32 + 1;
            }
        }
        obs.step(&r);
    }
    st.v_mps = v_new;
    st.sums.steps += 1;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_speed_update_by_hand() {
        // gain 0: the plain update; −1: halfway; a positive gain is ignored
        assert_eq!(next_group_speed(2.0, 4.0, 0.0, f64::MAX), 4.0);
        assert_eq!(next_group_speed(2.0, 4.0, -1.0, f64::MAX), 3.0);
        assert_eq!(next_group_speed(2.0, 4.0, 0.5, f64::MAX), 4.0);
        // at the cap: no further than where the cap lets go
        assert_eq!(next_group_speed(2.0, 4.0, 0.0, 0.5), 2.5);
        // falling speeds are not held by the release
        assert_eq!(next_group_speed(4.0, 2.0, -1.0, 0.5), 3.0);
    }

    #[test]
    fn wheel_speed_per_slip_by_hand() {
        // v_w = v/(1 − s): dv_w/ds = v/(1 − s)² = 2/0.25
        assert!((wheel_speed_per_slip(0.5, 2.0, 0.1) - 8.0).abs() < 1e-12);
        // below v_min, v_w = v + s·v_min
        assert_eq!(wheel_speed_per_slip(0.5, 0.01, 0.1), 0.1);
        // braking: v_w = v + s·max(v, v_min)
        assert_eq!(wheel_speed_per_slip(-0.1, 2.0, 0.1), 2.0);
        // the derivative against a difference of wheel_speed_for_slip
        let h = 1e-7;
        let fd =
            (wheel_speed_for_slip(0.3 + h, 3.0, 0.1) - wheel_speed_for_slip(0.3, 3.0, 0.1)) / h;
        assert!((fd - wheel_speed_per_slip(0.3, 3.0, 0.1)).abs() < 1e-5);
    }

    #[test]
    fn slips_per_newton_by_hand() {
        let c = SoilCoefficients::MODEL;
        // s = −ln(1 − y)/c over y = (F − L·d)/W: ds/dF = 1/(c·(1 − y)·W)
        let w = 40e3;
        let got = brixius_slip_per_n(0.5, w, 0.98, &c);
        assert!((got - 1.0 / (c.gt_c * 0.5 * w)).abs() < 1e-15);
        let (y0, y1) = (0.5, 0.5 + 1e-7);
        let fd = (-(1.0f64 - y1).ln() + (1.0f64 - y0).ln()) / c.gt_c / (1e-7 * w);
        assert!((fd - got).abs() < 1e-6 * got);
        // at the cap the slip no longer moves with the force
        assert_eq!(brixius_slip_per_n(0.98, w, 0.98, &c), 0.0);
        assert_eq!(ratio_slip_per_n(0.3, 0.6, 50e3, 2.0), 1.0 / 100e3);
        assert_eq!(ratio_slip_per_n(0.6, 0.6, 50e3, 2.0), 0.0);
        assert_eq!(ratio_slip_per_n(0.3, 0.6, 50e3, -0.1), 0.0);
    }
}
