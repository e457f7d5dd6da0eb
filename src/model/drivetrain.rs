//! Drivetrain (docs/model.md §3, §4, §6): a motor scaled from its reference maps, its
//! gears, the chain efficiency inverter·motor·gearbox·differential·final drive
//! (·transfer case), gear choice, and the PTO drive.
//!
//! The torque command T = p·T_max(n) is the motor's shaft torque. The chain
//! efficiency η_chain = η_el·η_mech splits into the electric part (inverter·motor),
//! which the battery pays for (P_bat = T·ω_motor/η_el motoring, T·ω_motor·η_el
//! generating), and the mechanical part (gearbox·differential·final drive
//! (·transfer case)), which the torque passes (T·i·η_mech to the wheel, T·i/η_mech
//! from it). docs/model.md §6 puts the whole η_chain on the torque with P_bat = T·ω; the
//! energy per unit of wheel work is the same, but there a motor at standstill
//! (η = 0 at n = 0) gives no torque and a tractor could never start from rest.

use crate::maps::grid::{grid_cell, Cell};
use crate::maps::{MachineMaps, MachineType};
use crate::model::vehicle::top_gear_ratio;
use crate::params::Tractor;

/// Floor of a chain efficiency before it divides: maps give η = 0 where the
/// output power is zero, and the power there is zero too.
pub const ETA_FLOOR: f64 = 1e-3;

/// Wheels in fixed order: front left, front right, rear left, rear right.
/// A rear wheel runs in the rut of the front wheel on its side (index − 2).
pub const MAX_WHEELS: usize = 4;
/// At most this many drive units and wheel groups per drivetrain.
pub const MAX_UNITS: usize = 4;
pub const MAX_GROUPS: usize = 4;
/// Which axle each wheel is on (0 front, 1 rear): its tire and static load.
pub const WHEEL_AXLE: [usize; MAX_WHEELS] = [0, 0, 1, 1];

/// The gearbox map a unit's mechanical efficiency comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GearboxMap {
    /// The machine's single-speed gearbox map.
    SingleSpeed = 0,
    /// The machine's two-speed gearbox map.
    TwoSpeed = 1,
    /// No map: the reducer's efficiency is all in `eta_fixed` (e-axles).
    Constant = 2,
}

/// One drive unit: a machine through its gears to the wheels of one group.
/// Plain data (the maps are looked up by `machine` in the library), so the
/// GPU block is a cast of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveUnit {
    pub machine: MachineType,
    /// Scale k = P/P_ref of the torque axis.
    pub k: f64,
    pub gearbox: GearboxMap,
    /// 1 or 2.
    pub gears: u32,
    /// Overall motor-to-wheel ratio in gear 1 and gear 2 (equal for one gear).
    pub ratio: [f64; 2],
    /// The constant part of the chain: η_diff·η_FD (·η_transfer), or a reducer's η.
    pub eta_fixed: f64,
    /// The wheel group it drives.
    pub group: usize,
    /// Rolling radius of the wheel the ratio refers to.
    pub radius_m: f64,
}

impl DriveUnit {
    /// A motor of `power_kw` on axle gears: the top gear reaches n_max at v_max on
    /// wheels of `radius_m` through i_diff·i_FD; with two gears i_1 = step·i_top.
    #[allow(clippy::too_many_arguments)]
    pub fn axle_motor(
        machine: MachineType,
        maps: &MachineMaps,
        power_kw: f64,
        gears: u32,
        gear_step: f64,
        radius_m: f64,
        eta_fixed: f64,
        group: usize,
        t: &Tractor,
    ) -> Self {
        let i_top = top_gear_ratio(t, maps.motor.meta.max_speed_rpm, radius_m);
        let axle = t.i_diff * t.i_final_drive;
        let (ratio, gearbox) = if gears >= 2 {
            (
                [gear_step * i_top * axle, i_top * axle],
                GearboxMap::TwoSpeed,
            )
        } else {
            ([i_top * axle, i_top * axle], GearboxMap::SingleSpeed)
        };
        Self {
            machine,
            k: power_kw / maps.motor.meta.reference_power_kw,
            gearbox,
            gears: gears.clamp(1, 2),
            ratio,
            eta_fixed,
            group,
            radius_m,
        }
    }

    /// A wheel motor with a single-speed reducer of constant efficiency: the
    /// overall ratio `ratio` (0: n_max at v_max on this wheel).
    #[allow(clippy::too_many_arguments)]
    pub fn wheel_motor(
        machine: MachineType,
        maps: &MachineMaps,
        power_kw: f64,
        ratio: f64,
        eta_reducer: f64,
        radius_m: f64,
        group: usize,
        t: &Tractor,
    ) -> Self {
        let i = if ratio > 0.0 {
            ratio
        } else {
            let v_max = t.v_max_kmh / 3.6;
            maps.motor.meta.max_speed_rpm * std::f64::consts::PI / 30.0 * radius_m / v_max
        };
        Self {
            machine,
            k: power_kw / maps.motor.meta.reference_power_kw,
            gearbox: GearboxMap::Constant,
            gears: 1,
            ratio: [i, i],
            eta_fixed: eta_reducer,
            group,
            radius_m,
        }
    }

    /// T_max(n) of the scaled envelope: k·T_max,ref(n).
    #[inline]
    pub fn torque_max(&self, maps: &MachineMaps, speed_rpm: f64) -> f64 {
        self.k * at_speed(maps, speed_rpm).torque_max_ref_nm
    }

    /// η_chain(T, n) with |T| clamped to the envelope; the flag reports a clamp.
    #[inline]
    pub fn chain_efficiency(
        &self,
        maps: &MachineMaps,
        speed_rpm: f64,
        torque_nm: f64,
    ) -> (ChainEta, bool) {
        self.chain_efficiency_at(maps, &at_speed(maps, speed_rpm), torque_nm)
    }

    /// [`Self::chain_efficiency`] at a known speed cell.
    #[inline(always)]
    pub fn chain_efficiency_at(
        &self,
        maps: &MachineMaps,
        sp: &SpeedPoint,
        torque_nm: f64,
    ) -> (ChainEta, bool) {
        let t_ref = torque_nm.abs() / self.k;
        let t_env = sp.torque_max_ref_nm;
        let clamped = t_ref > t_env * (1.0 + 1e-9);
        let g = &maps.motor.grid;
        let (j, b) = grid_cell(t_ref.min(t_env), g.torque_step_nm, g.n_torque);
        let c = Cell {
            i: sp.i,
            j,
            a: sp.a,
            b,
        };
        let [motor, inverter, g1, g2] = maps.bilinear4(c);
        let gear = match self.gearbox {
            GearboxMap::SingleSpeed => g1,
            GearboxMap::TwoSpeed => g2,
            GearboxMap::Constant => 1.0,
        };
        (
            ChainEta {
                electric: inverter * motor,
                mechanical: gear * self.eta_fixed,
            },
            clamped,
        )
    }

    /// η_mech(T, n) alone (the driver's capacity needs no electric part).
    #[inline(always)]
    pub fn mechanical_efficiency_at(
        &self,
        maps: &MachineMaps,
        sp: &SpeedPoint,
        torque_nm: f64,
    ) -> f64 {
        let gearbox = match self.gearbox {
            GearboxMap::SingleSpeed => &maps.gearbox[0],
            GearboxMap::TwoSpeed => &maps.gearbox[1],
            GearboxMap::Constant => return self.eta_fixed,
        };
        let t_ref = (torque_nm.abs() / self.k).min(sp.torque_max_ref_nm);
        let g = &maps.motor.grid;
        let (j, b) = grid_cell(t_ref, g.torque_step_nm, g.n_torque);
        let c = Cell {
            i: sp.i,
            j,
            a: sp.a,
            b,
        };
        gearbox.bilinear(c) * self.eta_fixed
    }
}

/// The speed cell of a machine's maps and its reference envelope there; the
/// lane loop computes it once per unit and step for the limit and the efficiency.
#[inline]
pub fn at_speed(maps: &MachineMaps, speed_rpm: f64) -> SpeedPoint {
    let m = &maps.motor;
    let (i, a) = grid_cell(speed_rpm.abs(), m.grid.speed_step_rpm, m.grid.n_speed);
    let env = &m.torque_max_nm[i..i + 2];
    SpeedPoint {
        i,
        a,
        torque_max_ref_nm: (1.0 - a) * env[0] + a * env[1],
        torque_slope_ref: (env[1] - env[0]) / m.grid.speed_step_rpm,
    }
}

/// Wheels that share one slip: one wheel, one axle, or both axles through a
/// transfer case (equal circumferential speed). Bit w is wheel w.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WheelGroup {
    pub wheels: u8,
}

impl WheelGroup {
    pub const FRONT_AXLE: Self = Self { wheels: 0b0011 };
    pub const REAR_AXLE: Self = Self { wheels: 0b1100 };
    pub const ALL: Self = Self { wheels: 0b1111 };
    pub fn wheel(w: usize) -> Self {
        Self { wheels: 1 << w }
    }
    #[inline]
    pub fn has(&self, w: usize) -> bool {
        self.wheels & (1 << w) != 0
    }
}

/// A drivetrain as data: its drive units and the wheel groups they drive.
/// Axle-individual, central motor and four-wheel-individual are values of it
/// (see `space::Candidate::drivetrain`); the lane loop has no topology branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drivetrain {
    pub units: [DriveUnit; MAX_UNITS],
    pub n_units: usize,
    pub groups: [WheelGroup; MAX_GROUPS],
    pub n_groups: usize,
    /// The engine, generator, pack and transmission of a hybrid (its traction
    /// motor is `units[0]`); None for battery-electric drivetrains.
    pub hybrid: Option<crate::model::hybrid::lane::HybridTrain>,
}

impl Drivetrain {
    /// The group of each wheel (every wheel is in exactly one group).
    pub fn group_of_wheel(&self) -> [usize; MAX_WHEELS] {
        let mut g = [0; MAX_WHEELS];
        for (w, gw) in g.iter_mut().enumerate() {
            *gw = (0..self.n_groups)
                .find(|&k| self.groups[k].has(w))
                .unwrap_or(0);
        }
        g
    }
    /// The group of each wheel, and whether a right wheel shares its left
    /// twin's group (and so its slip and motion resistance).
    pub fn wheel_tables(&self) -> ([usize; MAX_WHEELS], [bool; MAX_WHEELS]) {
        let g = self.group_of_wheel();
        let mut mirrors = [false; MAX_WHEELS];
        for w in [1, 3] {
            mirrors[w] = g[w] == g[w - 1];
        }
        (g, mirrors)
    }
    /// The axle of each group whose wheels are all on one axle (one tire, one
    /// amplitude: the per-axle closed form applies), else None.
    pub fn group_axles(&self) -> [Option<usize>; MAX_GROUPS] {
        let g = self.group_of_wheel();
        std::array::from_fn(|k| {
            let axles: Vec<usize> = (0..MAX_WHEELS)
                .filter(|&w| k < self.n_groups && g[w] == k)
                .map(|w| WHEEL_AXLE[w])
                .collect();
            (!axles.is_empty() && axles.iter().all(|&a| a == axles[0])).then(|| axles[0])
        })
    }
    /// The most gears of any unit (the gear a trace reports).
    pub fn gears(&self) -> u32 {
        self.units[..self.n_units]
            .iter()
            .map(|u| u.gears)
            .max()
            .unwrap_or(1)
    }
    pub fn units(&self) -> &[DriveUnit] {
        &self.units[..self.n_units]
    }
}

/// The chain efficiency in its electric (inverter·motor) and mechanical
/// (gearbox·differential·final drive·transfer) parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainEta {
    pub electric: f64,
    pub mechanical: f64,
}

impl ChainEta {
    /// η_chain = η_el·η_mech.
    pub fn chain(&self) -> f64 {
        self.electric * self.mechanical
    }
}

/// A motor speed located on the map grid: cell index, weight, and T_max,ref there
/// with its slope over speed (N·m/rpm) in the cell.
#[derive(Debug, Clone, Copy)]
pub struct SpeedPoint {
    pub i: usize,
    pub a: f64,
    pub torque_max_ref_nm: f64,
    pub torque_slope_ref: f64,
}

/// Floor of the chain efficiency when generating. Maps give η → 0 at zero torque
/// (no output, finite losses), where 1/η would turn a vanishing brake command into a
/// finite brake torque and make the throttle chatter around zero; with the floor the
/// wheel torque goes to zero with the command.
pub const ETA_GENERATING_FLOOR: f64 = 0.5;

/// Wheel torque of a torque command: T·i·η_mech in motoring, T·i/η_mech in generating.
#[inline]
pub fn wheel_torque(torque_cmd_nm: f64, ratio: f64, eta: f64) -> f64 {
    if torque_cmd_nm >= 0.0 {
        torque_cmd_nm * ratio * eta
    } else {
        torque_cmd_nm * ratio / eta.max(ETA_GENERATING_FLOOR)
    }
}

/// Battery power of a motor: T·ω/η_el in motoring, T·ω·η_el in generating. Near
/// standstill η_el ∝ n, so the quotient stays finite (the copper losses).
#[inline]
pub fn battery_power(torque_cmd_nm: f64, motor_speed_rad_s: f64, eta_electric: f64) -> f64 {
    let p = torque_cmd_nm * motor_speed_rad_s;
    if p >= 0.0 {
        p / eta_electric.max(ETA_FLOOR)
    } else {
        p * eta_electric
    }
}

/// Gear engaged at a vehicle speed: gear 1 below v_shift, gear 2 at or above (0-based index).
#[inline]
pub fn gear_for_speed(v_mps: f64, v_shift_mps: f64, gears: u32) -> usize {
    usize::from(gears >= 2 && v_mps >= v_shift_mps)
}

/// Motor speed (rpm) of a wheel turning at `wheel_speed_mps` on radius r through ratio i.
#[inline]
pub fn motor_speed_rpm(wheel_speed_mps: f64, radius_m: f64, ratio: f64) -> f64 {
    wheel_speed_mps / radius_m * ratio * 30.0 / std::f64::consts::PI
}

/// The PTO drive: inverter + motor + single gear, ratio so that 1100 rpm at the PTO
/// is the motor's n_max, rated for the largest PTO demand (docs/model.md §3).
#[derive(Debug, Clone, Copy)]
pub struct PtoDrive<'a> {
    pub maps: &'a MachineMaps,
    pub k: f64,
    /// Motor speed over PTO speed.
    pub ratio: f64,
}

pub const PTO_SPEED_AT_NMAX_RPM: f64 = 1100.0;

impl<'a> PtoDrive<'a> {
    pub fn new(maps: &'a MachineMaps, rated_kw: f64) -> Self {
        Self {
            maps,
            k: rated_kw.max(1e-3) / maps.motor.meta.reference_power_kw,
            ratio: maps.motor.meta.max_speed_rpm / PTO_SPEED_AT_NMAX_RPM,
        }
    }

    /// P_pto,el = T_pto·ω_pto/η_pto-chain(T, n) for a PTO load.
    pub fn electric_power_w(&self, pto_torque_nm: f64, pto_speed_rpm: f64) -> f64 {
        let p_mech = pto_torque_nm * pto_speed_rpm * std::f64::consts::PI / 30.0;
        if p_mech <= 0.0 {
            return 0.0;
        }
        let n = pto_speed_rpm * self.ratio;
        let t_ref = pto_torque_nm / self.ratio / self.k;
        let c = self
            .maps
            .motor
            .grid
            .cell(n, t_ref.min(self.maps.motor.torque_max(n)));
        let eta = self.maps.inverter.bilinear(c)
            * self.maps.motor.bilinear(c)
            * self.maps.gearbox[0].bilinear(c);
        p_mech / eta.max(ETA_FLOOR)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::maps::grid::{EffMap, Grid, MapMeta};
    use crate::maps::MachineType;

    /// A machine set with constant efficiencies (motor 0.9, inverter 0.98, gearbox 0.97)
    /// and an envelope of 300 N·m to 5000 rpm, constant power to 15 000 rpm.
    pub fn flat_machine() -> MachineMaps {
        let grid = Grid {
            speed_step_rpm: 1000.0,
            torque_step_nm: 30.0,
            n_speed: 16,
            n_torque: 11,
        };
        let env: Vec<f64> = (0..16)
            .map(|i| {
                if i <= 5 {
                    300.0
                } else {
                    300.0 * 5.0 / i as f64
                }
            })
            .collect();
        let map = |eta: f64, component: &str| EffMap {
            meta: MapMeta {
                name: format!("flat_{component}"),
                component: component.into(),
                machine: MachineType::Psm,
                reference_power_kw: 157.08,
                base_speed_rpm: 5000.0,
                max_speed_rpm: 15000.0,
                max_torque_nm: 300.0,
                gears: 0,
                generator: "test".into(),
            },
            grid,
            eta: vec![eta; 16 * 11],
            torque_max_nm: env.clone(),
        };
        MachineMaps::from_parts(
            map(0.9, "motor"),
            map(0.98, "inverter"),
            [map(0.97, "gearbox"), map(0.96, "gearbox")],
        )
    }

    fn unit(m: &MachineMaps, power_kw: f64, gears: u32, step: f64, eta_fixed: f64) -> DriveUnit {
        let t = Tractor::default();
        DriveUnit::axle_motor(
            MachineType::Psm,
            m,
            power_kw,
            gears,
            step,
            0.7885,
            eta_fixed,
            0,
            &t,
        )
    }

    #[test]
    fn chain_efficiency_is_the_product_along_the_chain() {
        let m = flat_machine();
        let t = Tractor::default();
        let d = unit(&m, 157.08, 1, 1.0, t.eta_diff * t.eta_final_drive);
        let (eta, clamped) = d.chain_efficiency(&m, 3000.0, 150.0);
        // 0.98·0.9 electric, 0.97·0.97·0.98 mechanical
        assert!((eta.electric - 0.98 * 0.9).abs() < 1e-12);
        assert!((eta.mechanical - 0.97 * 0.97 * 0.98).abs() < 1e-12);
        assert!((eta.chain() - 0.98 * 0.9 * 0.97 * 0.97 * 0.98).abs() < 1e-12);
        assert!(!clamped);
        assert!(
            d.chain_efficiency(&m, 10000.0, 200.0).1,
            "150 N·m is the limit at 10 000 rpm"
        );
        let d2 = unit(&m, 157.08, 2, 2.0, 1.0);
        assert!(
            (d2.chain_efficiency(&m, 3000.0, -150.0).0.chain() - 0.98 * 0.9 * 0.96).abs() < 1e-12
        );
        // an e-axle reducer: its constant efficiency replaces the gearbox map
        let w = DriveUnit::wheel_motor(MachineType::Psm, &m, 157.08, 51.815, 0.94, 0.7, 0, &t);
        let (e, _) = w.chain_efficiency(&m, 3000.0, 150.0);
        assert!((e.mechanical - 0.94).abs() < 1e-12 && (e.electric - 0.98 * 0.9).abs() < 1e-12);
        let sp = at_speed(&m, 3000.0);
        assert_eq!(w.mechanical_efficiency_at(&m, &sp, 100.0), 0.94);
        assert_eq!(w.ratio, [51.815, 51.815]);
    }

    #[test]
    fn gear_ratios_from_top_speed_and_gear_step() {
        let m = flat_machine();
        let t = Tractor::default();
        // i_top = 15000·π/30·0.7885/(13.8889·28) = 3.18490; overall ×28
        let d = unit(&m, 100.0, 2, 2.5, 1.0);
        assert!((d.ratio[1] / 28.0 - 3.18490).abs() < 1e-4);
        assert!((d.ratio[0] / d.ratio[1] - 2.5).abs() < 1e-12);
        assert!((d.k - 100.0 / 157.08).abs() < 1e-12);
        // at v_max in top gear the motor turns at n_max
        let n = motor_speed_rpm(50.0 / 3.6, 0.7885, d.ratio[1]);
        assert!((n - 15000.0).abs() < 1e-6);
        assert_eq!(d.gearbox, GearboxMap::TwoSpeed);
        // a wheel motor without a given ratio: n_max at v_max on its own wheel
        let w = DriveUnit::wheel_motor(MachineType::Psm, &m, 25.0, 0.0, 0.94, 0.6, 2, &t);
        assert!((motor_speed_rpm(50.0 / 3.6, 0.6, w.ratio[0]) - 15000.0).abs() < 1e-6);
    }

    #[test]
    fn motor_torque_limit_scales_with_power() {
        let m = flat_machine();
        let d = unit(&m, 2.0 * 157.08, 1, 1.0, 1.0);
        assert!((d.torque_max(&m, 2000.0) - 600.0).abs() < 1e-9);
        // 7500 rpm: 300·5/7.5 between grid points 7000 (214.29) and 8000 (187.5) → 200.89; ×2
        assert!((d.torque_max(&m, 7500.0) - 2.0 * 0.5 * (300.0 * 5.0 / 7.0 + 187.5)).abs() < 1e-9);
    }

    #[test]
    fn wheel_groups_and_their_wheels() {
        assert!(WheelGroup::FRONT_AXLE.has(0) && WheelGroup::FRONT_AXLE.has(1));
        assert!(!WheelGroup::FRONT_AXLE.has(2));
        assert!((0..4).all(|w| WheelGroup::ALL.has(w)));
        assert_eq!(WheelGroup::wheel(3), WheelGroup { wheels: 8 });
    }

    #[test]
    fn wheel_torque_in_motoring_and_generating() {
        assert!((wheel_torque(100.0, 20.0, 0.8) - 1600.0).abs() < 1e-9);
        assert!((wheel_torque(-100.0, 20.0, 0.8) + 2500.0).abs() < 1e-9);
        // near zero torque the map's η → 0: the floor keeps T·i/η → 0
        assert!((wheel_torque(-1e-3, 20.0, 1e-3) + 0.04).abs() < 1e-12);
        assert_eq!(wheel_torque(0.0, 20.0, 0.0), 0.0);
    }

    #[test]
    fn battery_power_in_motoring_and_generating() {
        // 100 N·m at 200 rad/s: 20 kW shaft; η_el 0.8 → 25 kW motoring, 16 kW generating
        assert!((battery_power(100.0, 200.0, 0.8) - 25e3).abs() < 1e-9);
        assert!((battery_power(-100.0, 200.0, 0.8) + 16e3).abs() < 1e-9);
        // at standstill no power flows, whatever η
        assert_eq!(battery_power(100.0, 0.0, 0.0), 0.0);
    }

    #[test]
    fn gear_choice_at_shift_speed() {
        let vs = 15.0 / 3.6;
        assert_eq!(gear_for_speed(vs - 1e-9, vs, 2), 0);
        assert_eq!(gear_for_speed(vs, vs, 2), 1);
        assert_eq!(gear_for_speed(20.0, vs, 1), 0);
    }

    #[test]
    fn pto_power_by_hand() {
        let m = flat_machine();
        let pto = PtoDrive::new(&m, 20.0);
        // 100 N·m at 1000 rpm = 10.472 kW mechanical; η = 0.98·0.9·0.97
        let p = pto.electric_power_w(100.0, 1000.0);
        assert!(
            (p - 100.0 * 1000.0 * std::f64::consts::PI / 30.0 / (0.98 * 0.9 * 0.97)).abs() < 1e-6
        );
        assert_eq!(pto.electric_power_w(0.0, 1000.0), 0.0);
        assert!((pto.ratio - 15000.0 / 1100.0).abs() < 1e-12);
    }
}
