//! Watching a lane step by step (traces for `simulate`); the sweep uses `()`.

use crate::model::drivetrain::{MAX_UNITS, MAX_WHEELS};

/// One step's state, for traces.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepRecord {
    pub time_s: f64,
    pub distance_m: f64,
    pub v_target_mps: f64,
    pub v_mps: f64,
    pub throttle: f64,
    /// 1-based gear of the unit with the most gears.
    pub gear: u32,
    pub slip: [f64; MAX_WHEELS],
    pub motor_speed_rpm: [f64; MAX_UNITS],
    pub motor_torque_nm: [f64; MAX_UNITS],
    pub eta_chain: [f64; MAX_UNITS],
    /// Slip-control factor on each unit's torque.
    pub control: [f64; MAX_UNITS],
    pub battery_power_kw: f64,
    /// A hybrid lane's engine, generator and pack.
    pub hybrid: Option<HybridRecord>,
}

/// What a hybrid step adds to its record.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HybridRecord {
    /// The traction motor's own speed and torque (its base speed's terms;
    /// `motor_speed_rpm[0]` and `motor_torque_nm[0]` are the lane's).
    pub motor_speed_rpm: f64,
    pub motor_torque_nm: f64,
    pub engine_speed_rpm: f64,
    pub engine_torque_nm: f64,
    pub engine_kw: f64,
    /// Generator's electric power into the bus (a split's sun: negative motoring).
    pub generator_kw: f64,
    /// Engine power through the ring to the output shaft (power split).
    pub ring_kw: f64,
    pub soc: f64,
    /// The supervisor's mode: 0 battery, 1 hybrid, 2 max.
    pub mode: u8,
}

/// Watches the steps of a lane (a trace writer); the sweep uses `()`.
pub trait Observer {
    /// Whether this observer wants records at all (lets the loop skip building them).
    const ACTIVE: bool;
    fn step(&mut self, r: &StepRecord);
}

impl Observer for () {
    const ACTIVE: bool = false;
    #[inline]
    fn step(&mut self, _r: &StepRecord) {}
}

/// Collects every `every`-th step.
pub struct Trace {
    pub every: usize,
    pub rows: Vec<StepRecord>,
    count: usize,
}

impl Trace {
    pub fn new(every: usize) -> Self {
        Self {
            every: every.max(1),
            rows: Vec::new(),
            count: 0,
        }
    }
}

impl Observer for Trace {
    const ACTIVE: bool = true;
    fn step(&mut self, r: &StepRecord) {
        if self.count.is_multiple_of(self.every) {
            self.rows.push(*r);
        }
        self.count += 1;
    }
}
