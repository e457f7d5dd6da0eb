//! The lane loop (docs/model.md §6, §7): one drivetrain stepped over one cycle.
//!
//! The wheel equation is stiff (time constant down to 0.25 ms at v_min), so the
//! wheels are quasi-static: the slip of each wheel group is the closed-form
//! inverse of GT(s) for the traction the group transmits, and the wheel inertia
//! J is lumped into the vehicle mass (J/r² per wheel). Traction control caps the
//! slip at `slip_limit`. The vehicle is integrated semi-implicitly; powers are
//! taken at the mid-step speed and x advances by it, so the work of every force
//! is F·Δx and the energies carry no O(dt) bias.
//!
//! `simulate` is `initial_state → while running { lane_step } → finish`; the
//! stages of `lane_step` live in `step.rs` in docs/model.md §6 order, and
//! `shaders/lane.wgsl` mirrors them function by function.

pub mod observe;
pub mod state;
pub mod step;

pub use observe::{HybridRecord, Observer, StepRecord, Trace};
pub use state::{lane_time_s, LaneState, LaneSums};

use crate::maps::Library;
use crate::model::drivetrain::Drivetrain;
use crate::model::metrics::LaneMetrics;
use crate::model::tire::{tire_mobility_factor, TireCurve};
use crate::params::{SimParams, SoilCoefficients, Tractor};

/// A cycle made ready for the lane loop: demand per grid point packed as
/// [v_target m/s, draft N, slope rad, PTO electric power W]. Made from a
/// cycle's demand and the PTO drive by `sweep::prepare::prepared_cycle`.
#[derive(Debug, Clone)]
pub struct PreparedCycle {
    pub name: String,
    pub dx_m: f64,
    pub distance_m: f64,
    pub cone_index_pa: f64,
    pub time_limit_s: f64,
    /// Trailer mass on the drawbar; its inertia adds to the draft.
    pub towed_mass_kg: f64,
    /// The cycle's tire model (`[sim.tire]`).
    pub tire: TireCurve,
    pub points: Vec<[f64; 4]>,
}

impl PreparedCycle {
    #[inline]
    fn cell(&self, x_m: f64) -> (usize, f64) {
        crate::maps::grid::grid_cell(x_m, self.dx_m, self.points.len())
    }

    /// The demand at x, linearly interpolated.
    #[inline]
    pub fn at(&self, x_m: f64) -> [f64; 4] {
        let (k, w) = self.cell(x_m);
        let a = &self.points[k];
        let b = &self.points[k + 1];
        [
            a[0] + w * (b[0] - a[0]),
            a[1] + w * (b[1] - a[1]),
            a[2] + w * (b[2] - a[2]),
            a[3] + w * (b[3] - a[3]),
        ]
    }

    #[inline]
    pub fn v_target_at(&self, x_m: f64) -> f64 {
        let (k, w) = self.cell(x_m);
        self.points[k][0] + w * (self.points[k + 1][0] - self.points[k][0])
    }
}

/// Constants of the tractor the loop reads every step.
#[derive(Debug, Clone)]
pub struct Vehicle {
    pub tractor: Tractor,
    pub soil: SoilCoefficients,
    /// Rolling radius of the front and rear tires.
    pub radius_m: [f64; 2],
    /// b·d·(1 + 5δ/h)/(1 + 3b/d) of the front and rear tires.
    pub tire_factor_m2: [f64; 2],
    /// m + the inertia of all four wheels (J/r² each).
    pub mass_eff_kg: f64,
    pub v_shift_mps: f64,
    /// Component parameters of the hybrid designs (`[hybrid]`).
    pub hybrid: crate::model::hybrid::HybridParams,
}

impl Vehicle {
    pub fn new(tractor: &Tractor, sim: &SimParams) -> Self {
        let (f, r) = (&tractor.front_tire, &tractor.rear_tire);
        Self {
            tractor: tractor.clone(),
            soil: sim.soil,
            radius_m: [f.rolling_radius_m(), r.rolling_radius_m()],
            tire_factor_m2: [tire_mobility_factor(f), tire_mobility_factor(r)],
            mass_eff_kg: tractor.mass_kg
                + 2.0 * f.inertia_kgm2() / f.rolling_radius_m().powi(2)
                + 2.0 * r.inertia_kgm2() / r.rolling_radius_m().powi(2),
            v_shift_mps: tractor.v_shift_kmh / 3.6,
            hybrid: Default::default(),
        }
    }

    /// With the `[hybrid]` parameters of a config.
    pub fn with_hybrid(mut self, h: &crate::model::hybrid::HybridParams) -> Self {
        self.hybrid = h.clone();
        self
    }
}

/// Whether the lane goes on: inside the cycle, the time limit and the stall limit.
#[inline]
pub fn running(st: &LaneState, cycle: &PreparedCycle, limits: &step::StepLimits) -> bool {
    st.x_m < cycle.distance_m
        && st.sums.steps < limits.max_steps
        && st.sums.stall_steps <= limits.abort_stall_steps
}

#[allow(clippy::too_many_arguments)]
fn run_steps<O: Observer, const NU: usize, const NG: usize>(
    st: &mut LaneState,
    train: &Drivetrain,
    k: &step::LaneConstants,
    cycle: &PreparedCycle,
    lib: &Library,
    limits: &step::StepLimits,
    obs: &mut O,
) {
    while running(st, cycle, limits) {
        step::lane_step::<O, NU, NG>(st, train, k, cycle, lib, obs);
    }
}

/// Runs one lane to the end of the cycle (or the time or stall limit) and returns its metrics.
pub fn simulate<O: Observer>(
    train: &Drivetrain,
    cycle: &PreparedCycle,
    veh: &Vehicle,
    lib: &Library,
    sim: &SimParams,
    obs: &mut O,
) -> LaneMetrics {
    if let Some(h) = &train.hybrid {
        return crate::model::hybrid::lane::simulate_hybrid(train, h, cycle, veh, lib, sim, obs);
    }
    let k = step::LaneConstants::new(train, cycle, veh, sim);
    let limits = step::StepLimits::new(cycle, sim);
    let mut st = LaneState::initial(cycle.v_target_at(0.0));
    // The common shapes with their loops unrolled; any other reads its counts.
    match (train.n_units, train.n_groups) {
        (1, 1) => run_steps::<O, 1, 1>(&mut st, train, &k, cycle, lib, &limits, obs),
        (2, 2) => run_steps::<O, 2, 2>(&mut st, train, &k, cycle, lib, &limits, obs),
        (4, 4) => run_steps::<O, 4, 4>(&mut st, train, &k, cycle, lib, &limits, obs),
        _ => run_steps::<O, 0, 0>(&mut st, train, &k, cycle, lib, &limits, obs),
    }
    st.sums.finish(
        st.x_m,
        st.last_frac,
        cycle.distance_m,
        sim.dt_s,
        sim.aux_electric_kw,
    )
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::cycle::Demand;
    use crate::maps::MachineType;
    use crate::model::drivetrain::tests::flat_machine;
    use crate::model::drivetrain::PtoDrive;
    use crate::space::{Candidate, Topology};
    use crate::sweep::prepare::prepared_cycle;

    pub fn flat_library() -> Library {
        Library {
            psm: flat_machine(),
            im: flat_machine(),
            engine: crate::maps::engine::project_engine_map(),
        }
    }

    /// A field pass: accelerate from v_min to `v_kmh`, hold, slow down at the end.
    pub fn test_demand(v_kmh: f64, draft_kn: f64, distance_m: f64, ci_kpa: f64) -> Demand {
        let dx = 0.1;
        let n = (distance_m / dx).round() as usize + 1;
        let v = v_kmh / 3.6;
        let v_target: Vec<f64> = (0..n)
            .map(|k| {
                let x = k as f64 * dx;
                let ramp = (x / 10.0).min((distance_m - x) / 10.0).clamp(0.0, 1.0);
                (v * ramp).max(0.1)
            })
            .collect();
        Demand {
            name: "test".into(),
            width_m: Some(3.0),
            cone_index_kpa: ci_kpa,
            time_share: 1.0,
            recorded_duration_s: distance_m / v * 1.5,
            dx_m: dx,
            v_target_mps: v_target,
            draft_n: vec![draft_kn * 1e3; n],
            slope_rad: vec![0.0; n],
            pto_torque_nm: vec![0.0; n],
            pto_speed_rpm: vec![0.0; n],
            in_work: vec![true; n],
            towed_mass_kg: 0.0,
        }
    }

    pub fn candidate(topology: Topology, gears: u32, p1: f64, p2: f64, step: f64) -> Candidate {
        let ai = topology == Topology::AxleIndividual;
        let cm = topology == Topology::CentralMotor;
        Candidate {
            id: 0,
            topology,
            machine_front: MachineType::Psm,
            machine_rear: MachineType::Psm,
            gears,
            power_front_kw: if ai { p1 } else { 0.0 },
            power_rear_kw: if ai { p2 } else { 0.0 },
            power_central_kw: if cm { p1 } else { 0.0 },
            power_wheel_kw: if ai || cm { 0.0 } else { p1 },
            gear_step: step,
            power_engine_kw: 0.0,
            power_generator_kw: 0.0,
            battery_kwh: 0.0,
        }
    }

    fn run(c: &Candidate, d: &Demand, sim: &SimParams) -> LaneMetrics {
        let lib = flat_library();
        let veh = Vehicle::new(&Tractor::default(), sim);
        let pto = PtoDrive::new(&lib.psm, 10.0);
        let cyc = prepared_cycle(d, &pto, sim);
        simulate(&c.drivetrain(&lib, &veh), &cyc, &veh, &lib, sim, &mut ())
    }

    #[test]
    fn throttle_relief_by_hand() {
        use step::{throttle_relief, LaneConstants, UnitTorque};
        let lib = flat_library();
        let sim = SimParams::default();
        let veh = Vehicle::new(&Tractor::default(), &sim);
        let cyc = prepared_cycle(
            &test_demand(9.9, 17.0, 200.0, 900.0),
            &PtoDrive::new(&lib.psm, 10.0),
            &sim,
        );
        let cmd_of = |forces: &[f64], k: &LaneConstants| {
            let mut cmd = [UnitTorque::default(); 4];
            for u in 0..forces.len() {
                cmd[u].wheel_torque_nm = forces[u] / k.inv_radius[u];
                cmd[u].force_slope = -100.0;
            }
            cmd
        };
        let ai = candidate(Topology::AxleIndividual, 1, 60.0, 90.0, 1.0).drivetrain(&lib, &veh);
        let k = LaneConstants::new(&ai, &cyc, &veh, &sim);
        // front 3 kN of 12 kN: below full throttle the front keeps 3/4 of its slope
        let mut cmd = cmd_of(&[3e3, 9e3], &k);
        throttle_relief::<0, 0>(&ai, &k, 0.4, &mut cmd);
        assert!(
            (cmd[0].force_slope + 75.0).abs() < 1e-9,
            "{}",
            cmd[0].force_slope
        );
        assert!(
            (cmd[1].force_slope + 25.0).abs() < 1e-9,
            "{}",
            cmd[1].force_slope
        );
        // regenerating below full braking: the same shares
        let mut cmd = cmd_of(&[-3e3, -9e3], &k);
        throttle_relief::<0, 0>(&ai, &k, -0.4, &mut cmd);
        assert!((cmd[0].force_slope + 75.0).abs() < 1e-9);
        // at full throttle the driver cannot answer: the whole slope
        let mut cmd = cmd_of(&[3e3, 9e3], &k);
        throttle_relief::<0, 0>(&ai, &k, 1.0, &mut cmd);
        assert_eq!(cmd[0].force_slope, -100.0);
        // one group (central motor): the driver takes it all
        let cm = candidate(Topology::CentralMotor, 1, 150.0, 0.0, 1.0).drivetrain(&lib, &veh);
        let k = LaneConstants::new(&cm, &cyc, &veh, &sim);
        let mut cmd = cmd_of(&[12e3], &k);
        throttle_relief::<0, 0>(&cm, &k, 0.4, &mut cmd);
        assert_eq!(cmd[0].force_slope, 0.0);
    }

    #[test]
    fn a_strong_tractor_follows_a_tillage_pass_and_balances_its_energy() {
        let sim = SimParams::default();
        let d = test_demand(9.9, 17.0, 200.0, 900.0);
        for c in [
            candidate(Topology::AxleIndividual, 2, 60.0, 100.0, 2.0),
            candidate(Topology::CentralMotor, 2, 150.0, 0.0, 2.0),
        ] {
            let m = run(&c, &d, &sim);
            assert!(m.completed, "{m:?}");
            assert!(m.rms_speed_error_kmh < 0.5, "{m:?}");
            assert!(m.full_throttle_s < 1.0 && m.stall_s < 1.0, "{m:?}");
            let te = m.eta_tractive();
            assert!((0.5..0.9).contains(&te), "η_TE {te} {m:?}");
            // flat maps: η_chain = 0.98·0.9·0.97 (or 0.96 two-speed)·0.97·0.98 (·0.96 CM)
            // (the AI front axle is single-speed: 0.97)
            let cm = if c.topology == Topology::CentralMotor {
                0.96
            } else {
                1.0
            };
            let lo = 0.98 * 0.9 * 0.96 * 0.97 * 0.98 * cm;
            let hi = if cm < 1.0 { lo } else { lo * 0.97 / 0.96 };
            let de = m.eta_drivetrain();
            assert!(
                de > 0.999 * lo && de < 1.001 * hi,
                "η_DE {de} vs {lo}..{hi}"
            );
            // the draft work alone: 17 kN · 200 m = 0.944 kWh
            assert!(m.productive_kwh > 0.9 * 17e3 * 200.0 / 3.6e6, "{m:?}");
        }
    }

    #[test]
    fn an_undersized_tractor_runs_at_full_throttle() {
        let sim = SimParams::default();
        let d = test_demand(9.9, 40.0, 200.0, 900.0);
        let m = run(
            &candidate(Topology::AxleIndividual, 1, 30.0, 50.0, 1.0),
            &d,
            &sim,
        );
        assert!(m.full_throttle_s > 10.0, "{m:?}");
    }

    #[test]
    fn lane_is_bit_identical_run_to_run() {
        let sim = SimParams::default();
        let d = test_demand(9.9, 17.0, 100.0, 900.0);
        let c = candidate(Topology::CentralMotor, 2, 120.0, 0.0, 1.5);
        assert_eq!(run(&c, &d, &sim), run(&c, &d, &sim));
    }
}
