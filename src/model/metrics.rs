//! What each lane reports (MODEL.md §7), and the reference-mix aggregate.

/// Integrals and counters of one (candidate, cycle) lane.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LaneMetrics {
    /// Net battery energy ∫P_bat dt.
    pub energy_kwh: f64,
    /// ∫P_bat,traction dt, net of regeneration.
    pub traction_kwh: f64,
    /// Energy returned to the battery by regenerative braking (≥ 0).
    pub regen_kwh: f64,
    pub pto_kwh: f64,
    pub aux_kwh: f64,
    /// Energy dissipated in the friction brakes (≥ 0).
    pub friction_brake_kwh: f64,
    /// ∫T_drive,wheel·ω dt over the driven axles.
    pub wheel_kwh: f64,
    /// ∫(F_draft + F_slope + F_acc + F_air)·v dt.
    pub productive_kwh: f64,
    pub time_s: f64,
    pub distance_m: f64,
    pub mean_throttle_pct: f64,
    pub full_throttle_s: f64,
    pub stall_s: f64,
    pub rms_speed_error_kmh: f64,
    pub mean_slip_front: f64,
    pub mean_slip_rear: f64,
    /// Steps in which a map lookup clamped torque to the envelope.
    pub envelope_clamps: u64,
    /// The lane reached the end of the cycle before the time limit.
    pub completed: bool,
}

impl LaneMetrics {
    /// η_DE = ∫T·ω dt / ∫P_bat,traction dt.
    pub fn eta_drivetrain(&self) -> f64 {
        ratio(self.wheel_kwh, self.traction_kwh)
    }
    /// η_TE = productive energy / wheel energy.
    pub fn eta_tractive(&self) -> f64 {
        ratio(self.productive_kwh, self.wheel_kwh)
    }
    /// η_PDE = η_TE·η_DE.
    pub fn eta_power_delivery(&self) -> f64 {
        self.eta_tractive() * self.eta_drivetrain()
    }
    pub fn kwh_per_h(&self) -> f64 {
        ratio(self.energy_kwh, self.time_s / 3600.0)
    }
    /// Energy per worked hectare; None without an implement width.
    pub fn kwh_per_ha(&self, width_m: Option<f64>) -> Option<f64> {
        width_m.map(|w| ratio(self.energy_kwh, self.distance_m * w / 1e4))
    }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b.abs() > 0.0 {
        a / b
    } else {
        f64::NAN
    }
}
