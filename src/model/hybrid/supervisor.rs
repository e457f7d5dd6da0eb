//! Rule-based supervisor of the hybrid paper (docs/model.md §9): battery, hybrid and
//! max modes from the SOC, the bus power demand and the last step's mode, and
//! the generator's planned power; the lane's engine stage (`lane::engine_stage`)
//! finds the engine's operating point for it.
//!
//! All powers are at the DC bus (W, battery discharge > 0); the engine–generator
//! gives the bus η_g·P_e for an engine power P_e (η_g = `generator_efficiency`,
//! the efficiency the supervisor plans with; the lane's generator map decides
//! what really arrives and the battery floats on the difference). With
//! P_d the demand, P_opt = η_g·P_d,opt and P_g,max = min(P_gen, η_g·P_e,max):
//!
//! Mode:
//! 1. P_d > P_opt + P_b,max                       → max
//! 2. last step battery: SOC > SOC_low and P_d ≤ P_d,min → battery
//!    last step hybrid or max: SOC ≥ SOC_upp and P_d ≤ P_d,min → battery
//! 3. otherwise                                     → hybrid
//!
//! So the engine, once started, runs until the battery is back at SOC_upp (a
//! charge-sustaining latch that needs only the last mode as state; leaving
//! battery mode at SOC_low and coming back at SOC_upp is the hysteresis that
//! keeps the engine from starting and stopping every step).
//!
//! Power per mode (P_g the generator's bus power, P_b = P_d − P_g):
//! - battery: P_g = 0, engine off.
//! - hybrid:  P_g = P_opt (P_g = min(P_opt, max(P_d, 0)) at SOC ≥ SOC_upp: no
//!   charging), then at most P_d + P_b,max (charging ≤ P_b,max) and ≥ 0.
//! - max:     P_g = min(P_g,max, P_d): the engine up to full power, the
//!   battery the rest.
//!
//! The engine then runs at `best_operating_point(P_g/η_g)`.

use super::params::SupervisorParams;

/// Supervisor mode, stored per lane as a u32.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Mode {
    Battery = 0,
    Hybrid = 1,
    Max = 2,
}

/// The supervisor's thresholds in W at the bus: plain data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Supervisor {
    pub p_d_min_w: f64,
    /// Engine shaft power in hybrid mode.
    pub p_d_opt_w: f64,
    pub soc_low: f64,
    pub soc_upp: f64,
    pub p_b_max_w: f64,
    pub eta_gen: f64,
    /// Most bus power of the engine–generator: min(P_gen, η_g·P_e,max).
    pub p_gen_max_w: f64,
}

impl Supervisor {
    pub fn new(p: &SupervisorParams, generator_kw: f64, engine_max_w: f64) -> Self {
        Self {
            p_d_min_w: p.p_d_min_kw * 1e3,
            p_d_opt_w: p.p_d_opt_kw * 1e3,
            soc_low: p.soc_low,
            soc_upp: p.soc_upp,
            p_b_max_w: p.p_b_max_kw * 1e3,
            eta_gen: p.generator_efficiency,
            p_gen_max_w: (generator_kw * 1e3).min(p.generator_efficiency * engine_max_w),
        }
    }

    /// The mode rules (module doc).
    #[inline]
    pub fn mode(&self, soc: f64, demand_w: f64, last: Mode) -> Mode {
        if demand_w > self.eta_gen * self.p_d_opt_w + self.p_b_max_w {
            return Mode::Max;
        }
        let low_demand = demand_w <= self.p_d_min_w;
        let stay_off = match last {
            Mode::Battery => soc > self.soc_low,
            Mode::Hybrid | Mode::Max => soc >= self.soc_upp,
        };
        if low_demand && stay_off {
            Mode::Battery
        } else {
            Mode::Hybrid
        }
    }

    /// The generator's planned bus power in a mode (module doc).
    #[inline]
    pub fn generator_power(&self, mode: Mode, soc: f64, demand_w: f64) -> f64 {
        match mode {
            Mode::Battery => 0.0,
            Mode::Hybrid => {
                let mut p = self.eta_gen * self.p_d_opt_w;
                if soc >= self.soc_upp {
                    p = p.min(demand_w.max(0.0));
                }
                p.min(demand_w + self.p_b_max_w).max(0.0)
            }
            Mode::Max => self.p_gen_max_w.min(demand_w),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maps::engine::project_engine_map;
    use crate::model::hybrid::engine::{best_operating_point, EngineSize};

    fn sup() -> Supervisor {
        // defaults: P_d,min 30 kW, P_d,opt 110 kW, SOC 0.4–0.8, P_b,max 80 kW, η_g 0.93;
        // P_g,max = min(141 kW, 0.93·157 kW = 146.01 kW) = 141 kW
        Supervisor::new(&SupervisorParams::default(), 141.0, 157e3)
    }

    #[test]
    fn max_mode_above_opt_plus_battery() {
        let s = sup();
        // threshold 0.93·110 + 80 = 182.3 kW
        let th = 0.93 * 110e3 + 80e3;
        for last in [Mode::Battery, Mode::Hybrid, Mode::Max] {
            assert_eq!(s.mode(0.6, th + 1.0, last), Mode::Max);
            assert_eq!(s.mode(0.6, th, last), Mode::Hybrid);
        }
        // max: engine up to 141 kW at the bus, the battery the rest (200 − 141 = 59 kW)
        assert_eq!(s.generator_power(Mode::Max, 0.6, 200e3), 141e3);
        assert_eq!(s.generator_power(Mode::Max, 0.6, 120e3), 120e3);
    }

    #[test]
    fn battery_mode_boundaries() {
        let s = sup();
        // staying in battery mode: SOC > SOC_low and P_d ≤ P_d,min
        assert_eq!(s.mode(0.41, 30e3, Mode::Battery), Mode::Battery);
        assert_eq!(
            s.mode(0.40, 30e3, Mode::Battery),
            Mode::Hybrid,
            "at SOC_low the engine starts"
        );
        assert_eq!(s.mode(0.6, 30e3 + 1.0, Mode::Battery), Mode::Hybrid);
        // back to battery from hybrid only at SOC ≥ SOC_upp
        assert_eq!(s.mode(0.79, 10e3, Mode::Hybrid), Mode::Hybrid);
        assert_eq!(s.mode(0.80, 10e3, Mode::Hybrid), Mode::Battery);
        assert_eq!(s.mode(0.80, 10e3, Mode::Max), Mode::Battery);
        assert_eq!(s.mode(0.90, 30e3 + 1.0, Mode::Hybrid), Mode::Hybrid);
        // regeneration (negative demand) is low demand
        assert_eq!(s.mode(0.6, -50e3, Mode::Battery), Mode::Battery);
    }

    #[test]
    fn hybrid_power_split_by_hand() {
        let s = sup();
        // P_opt = 0.93·110 = 102.3 kW. Demand 60 kW below SOC_upp: engine at P_opt, battery charges 42.3 kW
        let g = s.generator_power(Mode::Hybrid, 0.6, 60e3);
        assert!((g - 102.3e3).abs() < 1e-6);
        // demand 10 kW: charging would be 92.3 kW > P_b,max 80: P_g = 10 + 80 = 90 kW
        assert!((s.generator_power(Mode::Hybrid, 0.6, 10e3) - 90e3).abs() < 1e-6);
        // demand −100 kW (braking): P_g = max(0, −100 + 80) = 0
        assert_eq!(s.generator_power(Mode::Hybrid, 0.6, -100e3), 0.0);
        // at SOC ≥ SOC_upp no charging: the engine follows a demand below P_opt
        assert!((s.generator_power(Mode::Hybrid, 0.85, 60e3) - 60e3).abs() < 1e-6);
        assert!((s.generator_power(Mode::Hybrid, 0.85, 150e3) - 102.3e3).abs() < 1e-6);
        assert_eq!(s.generator_power(Mode::Battery, 0.6, 20e3), 0.0);
    }

    #[test]
    fn planned_generator_efficiency_is_near_the_generator_map_at_the_hybrid_point() {
        use crate::maps::Library;
        use crate::model::hybrid::generator::Generator;
        let lib = Library::embedded().unwrap();
        let m = project_engine_map();
        let size = EngineSize::new(&m, 157.0);
        let op = best_operating_point(&m, &size, 110e3);
        let g = Generator::new(&lib.psm, 141.0, 0.0, 2300.0);
        let p = g.electric_power(&lib.psm, op.torque_nm, op.speed_rpm);
        let eta = p.electric_w / op.power_w;
        eprintln!(
            "hybrid point {:.0} rpm, {:.1} N·m: generator {:.0} rpm, {:.1} N·m, η_el {eta:.4} (planned 0.93)",
            op.speed_rpm, op.torque_nm, p.speed_rpm, p.torque_nm
        );
        assert!(!p.clamped);
        assert!((eta - 0.93).abs() < 0.01, "{eta}");
    }

    /// What the lane's engine stage asks of the supervisor (`mode`, then
    /// `generator_power`): the engine's shaft power, the battery the rest.
    #[test]
    fn the_lanes_supervisor_plans_the_engine_power_and_the_battery_rest() {
        let s = sup();
        let m = project_engine_map();
        let size = EngineSize::new(&m, 157.0);
        let mode = s.mode(0.6, 60e3, Mode::Hybrid);
        assert_eq!(mode, Mode::Hybrid);
        // engine 110 kW shaft, planned battery 60 − 102.3 = −42.3 kW (charging)
        let generator_w = s.generator_power(mode, 0.6, 60e3);
        assert!((generator_w / s.eta_gen - 110e3).abs() < 1e-6);
        assert!((60e3 - generator_w + 42.3e3).abs() < 1e-6);
        let op = best_operating_point(&m, &size, generator_w / s.eta_gen);
        assert!((op.power_w - 110e3).abs() < 1e-6);
        assert!(op.speed_rpm >= 800.0 && op.speed_rpm <= 2300.0);
        let off = s.mode(0.6, 20e3, Mode::Battery);
        assert_eq!(off, Mode::Battery);
        assert_eq!(s.generator_power(off, 0.6, 20e3), 0.0);
    }
}
