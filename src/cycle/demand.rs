//! The demand the simulation reads: every signal on a uniform distance grid
//! (docs/model.md §5: the implement works the same ground whatever the tractor's speed).

/// One cycle's demand, sampled at x_k = k·dx_m, k = 0..len.
#[derive(Debug, Clone, PartialEq)]
pub struct Demand {
    /// Operation key, e.g. "tillage"; used in column names.
    pub name: String,
    /// Implement width; None where the operation works no area (transport).
    pub width_m: Option<f64>,
    pub cone_index_kpa: f64,
    /// Time share in the reference mix (0..1).
    pub time_share: f64,
    /// Duration of the recording it came from.
    pub recorded_duration_s: f64,
    pub dx_m: f64,
    /// Target speed, floored at v_min.
    pub v_target_mps: Vec<f64>,
    /// Draft at the hitch; for a towed trailer its rolling and grade resistance only.
    pub draft_n: Vec<f64>,
    pub slope_rad: Vec<f64>,
    pub pto_torque_nm: Vec<f64>,
    pub pto_speed_rpm: Vec<f64>,
    pub in_work: Vec<bool>,
    /// Mass towed on the drawbar (0 without a trailer). Its inertia m·dv/dt
    /// follows the simulated acceleration, not the recorded one, so a tractor
    /// that cannot keep up is not held back by the recording's acceleration.
    pub towed_mass_kg: f64,
}

/// The demand of a cycle run at `factor` times its target speed (a design's
/// "speed factor", the method paper's Fig. 8):
/// - target speed × factor, except where it is at the floor v_min (stops),
///   and not below v_min;
/// - draft in work × (1 + r·(f·S)²)/(1 + r·S²), S the recorded target speed in
///   km/h and r = C/A of the operation's ASABE D497 draft A + C·S² (0: the
///   draft does not depend on speed);
/// - PTO torque × factor at the recorded PTO speed, so the PTO's energy per
///   hectare stays (the same area is worked in 1/factor of the time);
/// - the recorded duration ÷ factor (the lane's time limit follows it).
///
/// Factor 1 gives the demand unchanged, bit for bit.
pub fn scale_demand(d: &Demand, factor: f64, c_over_a: f64, v_min_mps: f64) -> Demand {
    let mut out = d.clone();
    for k in 0..d.len() {
        let v = d.v_target_mps[k];
        if v > v_min_mps {
            out.v_target_mps[k] = (v * factor).max(v_min_mps);
        }
        if d.in_work[k] && c_over_a > 0.0 {
            let s = v * 3.6;
            let fs = factor * s;
            out.draft_n[k] = d.draft_n[k] * (1.0 + c_over_a * fs * fs) / (1.0 + c_over_a * s * s);
        }
        out.pto_torque_nm[k] = d.pto_torque_nm[k] * factor;
    }
    out.recorded_duration_s = d.recorded_duration_s / factor;
    out
}

/// The demand at one position, linearly interpolated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemandPoint {
    pub v_target_mps: f64,
    pub draft_n: f64,
    pub slope_rad: f64,
    pub pto_torque_nm: f64,
    pub pto_speed_rpm: f64,
}

impl Demand {
    pub fn len(&self) -> usize {
        self.v_target_mps.len()
    }
    pub fn is_empty(&self) -> bool {
        self.v_target_mps.is_empty()
    }
    /// Distance covered by the cycle.
    pub fn distance_m(&self) -> f64 {
        (self.len().saturating_sub(1)) as f64 * self.dx_m
    }
    /// Grid cell and weight of position x, clamped to the cycle.
    #[inline]
    pub fn cell(&self, x_m: f64) -> (usize, f64) {
        crate::maps::grid::grid_cell(x_m, self.dx_m, self.len())
    }
    #[inline]
    pub fn v_target_at(&self, x_m: f64) -> f64 {
        let (k, w) = self.cell(x_m);
        lerp(&self.v_target_mps, k, w)
    }
    pub fn at(&self, x_m: f64) -> DemandPoint {
        let (k, w) = self.cell(x_m);
        DemandPoint {
            v_target_mps: lerp(&self.v_target_mps, k, w),
            draft_n: lerp(&self.draft_n, k, w),
            slope_rad: lerp(&self.slope_rad, k, w),
            pto_torque_nm: lerp(&self.pto_torque_nm, k, w),
            pto_speed_rpm: lerp(&self.pto_speed_rpm, k, w),
        }
    }
}

#[inline]
pub fn lerp(v: &[f64], k: usize, w: f64) -> f64 {
    (1.0 - w) * v[k] + w * v[k + 1]
}

/// The cycles of a mix: at least one, each time share finite in [0, 1], their
/// sum > 0 (the mix weights are share / sum), and the names distinct (they
/// prefix the result columns). Returns the sum of the shares.
pub fn validate_time_shares<'a>(
    cycles: impl IntoIterator<Item = (&'a str, f64)>,
) -> crate::Result<f64> {
    let cycles: Vec<(&str, f64)> = cycles.into_iter().collect();
    let fail = |value: String, reason: &str| crate::Error::Mix {
        value,
        reason: reason.into(),
    };
    if cycles.is_empty() {
        return Err(fail("none".into(), "no cycles to simulate"));
    }
    for (i, &(name, share)) in cycles.iter().enumerate() {
        if !(0.0..=1.0).contains(&share) {
            return Err(fail(
                format!("{name}: time_share {}", crate::error::fmt_num(share)),
                "a time share must lie in [0, 1]",
            ));
        }
        if cycles[..i].iter().any(|&(other, _)| other == name) {
            return Err(fail(
                format!("operation {name}"),
                "two cycles have the same operation; the result columns need distinct ones",
            ));
        }
    }
    let sum: f64 = cycles.iter().map(|c| c.1).sum();
    if sum.is_nan() || sum <= 0.0 {
        let all: Vec<String> = cycles
            .iter()
            .map(|&(n, s)| format!("{n} time_share {}", crate::error::fmt_num(s)))
            .collect();
        return Err(fail(
            all.join(", "),
            "the time shares sum to 0, so the mix has no weights: give at least one cycle's \
             sidecar a time_share > 0",
        ));
    }
    Ok(sum)
}

/// [`validate_time_shares`] of the demands a run simulates.
pub fn validate_mix(demands: &[Demand]) -> crate::Result<f64> {
    validate_time_shares(demands.iter().map(|d| (d.name.as_str(), d.time_share)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demand() -> Demand {
        Demand {
            name: "tillage".into(),
            width_m: Some(3.0),
            cone_index_kpa: 900.0,
            time_share: 1.0,
            recorded_duration_s: 100.0,
            dx_m: 1.0,
            v_target_mps: vec![0.1, 2.5, 3.0],
            draft_n: vec![0.0, 10_000.0, 12_000.0],
            slope_rad: vec![0.0; 3],
            pto_torque_nm: vec![0.0, 100.0, 200.0],
            pto_speed_rpm: vec![540.0; 3],
            in_work: vec![false, true, false],
            towed_mass_kg: 0.0,
        }
    }

    #[test]
    fn scaling_by_hand() {
        let d = demand();
        let r = 16.0 / 309.0;
        let s = scale_demand(&d, 1.2, r, 0.1);
        // the stop stays at v_min; 2.5 → 3.0 m/s
        assert_eq!(s.v_target_mps[0], 0.1);
        assert!((s.v_target_mps[1] - 3.0).abs() < 1e-12);
        // in work at 9 km/h → 10.8 km/h: 10 kN·(1 + r·10.8²)/(1 + r·9²)
        // = 10 kN·7.0393/5.1942 = 13.552 kN
        let want = 10_000.0 * (1.0 + r * 10.8 * 10.8) / (1.0 + r * 81.0);
        assert!((s.draft_n[1] - want).abs() < 1e-9, "{}", s.draft_n[1]);
        assert!((s.draft_n[1] - 13_552.0).abs() < 1.0);
        // out of work the draft is kept; PTO torque × 1.2; duration ÷ 1.2
        assert_eq!(s.draft_n[2], 12_000.0);
        assert!((s.pto_torque_nm[2] - 240.0).abs() < 1e-12);
        assert!((s.recorded_duration_s - 100.0 / 1.2).abs() < 1e-12);
        // a speed-independent operation keeps its draft; factor 1 changes nothing
        assert_eq!(scale_demand(&d, 0.8, 0.0, 0.1).draft_n, d.draft_n);
        let same = scale_demand(&d, 1.0, r, 0.1);
        assert_eq!(same.v_target_mps, d.v_target_mps);
        assert_eq!(same.draft_n, d.draft_n);
        assert_eq!(same.pto_torque_nm, d.pto_torque_nm);
        // slower: never below v_min
        assert_eq!(scale_demand(&d, 0.01, r, 0.1).v_target_mps[1], 0.1);
    }
}
