//! What each lane reports (docs/model.md §7), and the reference-mix aggregate.

use crate::model::drivetrain::MAX_WHEELS;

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
    /// Tractive work the slip controller gave up (∫ΔF·v dt, ≥ 0).
    pub slip_control_kwh: f64,
    pub time_s: f64,
    pub distance_m: f64,
    pub mean_throttle_pct: f64,
    pub full_throttle_s: f64,
    pub stall_s: f64,
    /// Time during which the slip controller reduced some unit's torque.
    pub slip_control_s: f64,
    pub rms_speed_error_kmh: f64,
    /// Mean slip of each wheel (front left, front right, rear left, rear right).
    pub mean_slip: [f64; MAX_WHEELS],
    /// Steps in which a map lookup clamped torque to the envelope.
    pub envelope_clamps: u64,
    /// The lane reached the end of the cycle before the time limit.
    pub completed: bool,
    /// Hybrid components (all zero for battery-electric lanes).
    pub hybrid: HybridMetrics,
}

/// Number of [`HybridMetrics::fields`].
pub const HYBRID_FIELDS: usize = 26;

/// What a hybrid lane reports besides the common metrics (docs/model.md §9).
/// A hybrid's `energy_kwh` is its SOC-corrected total energy: fuel (LHV) plus
/// the energy taken from the cells' EMF, ∫E_ocv·i dt (negative when the lane
/// ends with more charge than it began with).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HybridMetrics {
    pub fuel_kg: f64,
    /// Fuel energy at its lower heating value.
    pub fuel_kwh: f64,
    pub fuel_l_per_h: f64,
    /// Engine shaft energy.
    pub engine_kwh: f64,
    /// Generator energy into the bus (net; negative where a split's sun motors).
    pub generator_kwh: f64,
    /// Engine energy through the ring to the output shaft (power split).
    pub ring_kwh: f64,
    pub planetary_loss_kwh: f64,
    /// Battery terminal energy out (discharge) and in (charge).
    pub battery_out_kwh: f64,
    pub battery_in_kwh: f64,
    /// ∫E_ocv·i dt.
    pub battery_chem_kwh: f64,
    /// ∫R·i² dt.
    pub battery_loss_kwh: f64,
    pub soc_initial: f64,
    pub soc_final: f64,
    /// Traction motor: energy in (electric motoring + mechanical generating)
    /// and out (mechanical motoring + electric generating).
    pub motor_in_kwh: f64,
    pub motor_out_kwh: f64,
    /// Electric energy the motor gave back generating.
    pub motor_recovered_kwh: f64,
    pub motor_loss_kwh: f64,
    /// motor_out / motor_in.
    pub motor_mean_efficiency: f64,
    /// Net electric energy into the traction motor.
    pub motor_electric_kwh: f64,
    /// Generator loss (mechanical in − electric out, both directions).
    pub generator_loss_kwh: f64,
    /// Mechanical loss between the motor's shaft (and the ring) and the wheels.
    pub transmission_loss_kwh: f64,
    /// Bus demand the pack could not meet (power limit, SOC bound).
    pub unserved_kwh: f64,
    /// Surplus the pack could not take (dumped in a braking resistor).
    pub dumped_kwh: f64,
    /// Time in the supervisor's battery, hybrid and max modes.
    pub mode_s: [f64; 3],
}

impl HybridMetrics {
    /// The traction motor motoring: electric energy in and mechanical energy
    /// out, kWh (electric in = the net electric energy + what it recovered).
    pub fn motoring_kwh(&self) -> (f64, f64) {
        let electric_in = self.motor_electric_kwh + self.motor_recovered_kwh;
        (electric_in, self.motor_out_kwh - self.motor_recovered_kwh)
    }

    /// The traction motor generating: mechanical energy in and electric
    /// energy out, kWh.
    pub fn generating_kwh(&self) -> (f64, f64) {
        let electric_in = self.motor_electric_kwh + self.motor_recovered_kwh;
        (self.motor_in_kwh - electric_in, self.motor_recovered_kwh)
    }

    /// Loss and mean efficiency (out/in; NaN without energy) of a direction.
    pub fn loss_and_efficiency((e_in, e_out): (f64, f64)) -> (f64, f64) {
        let eta = if e_in > 0.0 { e_out / e_in } else { f64::NAN };
        (e_in - e_out, eta)
    }

    /// Field names and values in a fixed order (lanes.csv and sweep.csv).
    pub fn fields(&self) -> [(&'static str, f64); HYBRID_FIELDS] {
        [
            ("fuel_kg", self.fuel_kg),
            ("fuel_kwh", self.fuel_kwh),
            ("fuel_l_per_h", self.fuel_l_per_h),
            ("engine_kwh", self.engine_kwh),
            ("generator_kwh", self.generator_kwh),
            ("ring_kwh", self.ring_kwh),
            ("planetary_loss_kwh", self.planetary_loss_kwh),
            ("battery_out_kwh", self.battery_out_kwh),
            ("battery_in_kwh", self.battery_in_kwh),
            ("battery_chem_kwh", self.battery_chem_kwh),
            ("battery_loss_kwh", self.battery_loss_kwh),
            ("soc_initial", self.soc_initial),
            ("soc_final", self.soc_final),
            ("motor_in_kwh", self.motor_in_kwh),
            ("motor_out_kwh", self.motor_out_kwh),
            ("motor_recovered_kwh", self.motor_recovered_kwh),
            ("motor_loss_kwh", self.motor_loss_kwh),
            ("motor_mean_efficiency", self.motor_mean_efficiency),
            ("motor_electric_kwh", self.motor_electric_kwh),
            ("generator_loss_kwh", self.generator_loss_kwh),
            ("transmission_loss_kwh", self.transmission_loss_kwh),
            ("unserved_kwh", self.unserved_kwh),
            ("dumped_kwh", self.dumped_kwh),
            ("battery_mode_s", self.mode_s[0]),
            ("hybrid_mode_s", self.mode_s[1]),
            ("max_mode_s", self.mode_s[2]),
        ]
    }

    /// The inverse of [`Self::fields`].
    pub fn from_values(v: &[f64; HYBRID_FIELDS]) -> Self {
        Self {
            fuel_kg: v[0],
            fuel_kwh: v[1],
            fuel_l_per_h: v[2],
            engine_kwh: v[3],
            generator_kwh: v[4],
            ring_kwh: v[5],
            planetary_loss_kwh: v[6],
            battery_out_kwh: v[7],
            battery_in_kwh: v[8],
            battery_chem_kwh: v[9],
            battery_loss_kwh: v[10],
            soc_initial: v[11],
            soc_final: v[12],
            motor_in_kwh: v[13],
            motor_out_kwh: v[14],
            motor_recovered_kwh: v[15],
            motor_loss_kwh: v[16],
            motor_mean_efficiency: v[17],
            motor_electric_kwh: v[18],
            generator_loss_kwh: v[19],
            transmission_loss_kwh: v[20],
            unserved_kwh: v[21],
            dumped_kwh: v[22],
            mode_s: [v[23], v[24], v[25]],
        }
    }
}

impl LaneMetrics {
    /// Mean slip of the front axle (its left wheel; left and right run alike).
    pub fn mean_slip_front(&self) -> f64 {
        self.mean_slip[0]
    }
    pub fn mean_slip_rear(&self) -> f64 {
        self.mean_slip[2]
    }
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
