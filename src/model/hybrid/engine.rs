//! Diesel engine in the lane (docs/model.md §9): the map scaled to a rated power,
//! first-order torque response, fuel mass flow, and the best operating point
//! for a power.
//!
//! Scaling (as the electric machines, docs/model.md §4): T_max,P(n) = k·T_max,ref(n),
//! η_P(n, T) = η_ref(n, T/k), k = P/P_ref. For the Willans/Chen–Flynn model of
//! maps/engine.rs this is exact for a change of displacement at equal stroke and
//! speed: p_me = 4π·T/V_d and FMEP(c_m, p_me) are unchanged when T and V_d
//! scale together.

use crate::maps::engine::EngineMap;
use std::f64::consts::PI;

/// An engine of some rated power on a reference map: plain data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineSize {
    /// k = P/P_ref.
    pub k: f64,
}

impl EngineSize {
    pub fn new(map: &EngineMap, power_kw: f64) -> Self {
        Self {
            k: power_kw / map.meta.reference_power_kw,
        }
    }
    /// k·T_max,ref(n).
    pub fn torque_max(&self, map: &EngineMap, speed_rpm: f64) -> f64 {
        self.k * map.torque_max(speed_rpm)
    }
    /// η_ref(n, T/k), T clamped to the envelope.
    pub fn efficiency(&self, map: &EngineMap, speed_rpm: f64, torque_nm: f64) -> f64 {
        map.lookup(speed_rpm, torque_nm / self.k).eta
    }
}

/// One step of the first-order torque response τ·dT/dt = T_cmd − T, exact for
/// a command held over the step (any dt): T(t+dt) = T + (T_cmd − T)·(1 − e^(−dt/τ)).
#[inline]
pub fn torque_step(torque_nm: f64, torque_cmd_nm: f64, dt_s: f64, tau_s: f64) -> f64 {
    torque_nm + (torque_cmd_nm - torque_nm) * (1.0 - (-dt_s / tau_s).exp())
}

/// ṁ_f = P/(H_u·η_d) (kg/s); 0 for P ≤ 0 (engine off or motored: fuel cut).
#[inline]
pub fn fuel_mass_flow_kg_s(power_w: f64, eta: f64, fuel_lhv_mj_kg: f64) -> f64 {
    if power_w <= 0.0 {
        0.0
    } else {
        power_w / (fuel_lhv_mj_kg * 1e6 * eta.max(1e-6))
    }
}

/// Fuel mass flow of the engine running at (n, T) on its map. Below the first
/// torque grid step k·ΔT the flow is held at its value there: η is bilinear in
/// T with η(n, 0) = 0 in that cell, so T·ω/η is constant across it (the
/// Willans intercept, the fuel of a running engine at no load); this only
/// avoids the 0/0 at T = 0. Zero when the engine stands (n ≤ 0).
pub fn fuel_at_point_kg_s(
    map: &EngineMap,
    size: &EngineSize,
    speed_rpm: f64,
    torque_nm: f64,
    fuel_lhv_mj_kg: f64,
) -> f64 {
    if speed_rpm <= 0.0 {
        return 0.0;
    }
    let t = torque_nm.max(size.k * map.grid.torque_step_nm);
    let p = t * speed_rpm * PI / 30.0;
    fuel_mass_flow_kg_s(p, size.efficiency(map, speed_rpm, t), fuel_lhv_mj_kg)
}

/// Where the engine runs: speed, torque, the power they give and η_d there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingPoint {
    pub speed_rpm: f64,
    pub torque_nm: f64,
    pub power_w: f64,
    pub eta: f64,
    /// The power asked exceeded the full-load power: the point is at full load.
    pub clamped: bool,
}

impl OperatingPoint {
    pub const OFF: Self = Self {
        speed_rpm: 0.0,
        torque_nm: 0.0,
        power_w: 0.0,
        eta: 0.0,
        clamped: false,
    };
}

/// The most efficient way to give `power_w`: over the map's speed grid points
/// from idle to rated speed, T = P/ω where T ≤ T_max(n), the highest η_d(n, T)
/// (on a tie the lowest speed). A fixed grid makes it deterministic and a
/// bounded loop on the GPU: with the project's map 66 speeds, one envelope and
/// one bilinear lookup each. P ≤ 0: the engine is off. P above the full-load
/// power at every speed: full load at the lowest speed within 1e-6 of the
/// most power, `clamped`.
pub fn best_operating_point(map: &EngineMap, size: &EngineSize, power_w: f64) -> OperatingPoint {
    best_operating_point_within(
        map,
        size,
        power_w,
        map.meta.idle_speed_rpm,
        map.meta.rated_speed_rpm,
    )
}

/// [`best_operating_point`] over the grid speeds in [n_lo, n_hi] only (a
/// power-split set limits the engine speed through the generator's). A window
/// with no grid speed gives the grid speed nearest to it, at the torque for
/// the power (or full load), `clamped`.
pub fn best_operating_point_within(
    map: &EngineMap,
    size: &EngineSize,
    power_w: f64,
    n_lo: f64,
    n_hi: f64,
) -> OperatingPoint {
    if power_w <= 0.0 {
        return OperatingPoint::OFF;
    }
    let g = &map.grid;
    let tol = 1e-3 * g.speed_step_rpm;
    let lo = n_lo.max(map.meta.idle_speed_rpm);
    let hi = n_hi.min(map.meta.rated_speed_rpm);
    // No grid speed in the window: the one nearest to it the engine can run at.
    let nearest = || {
        let target = if lo > hi {
            lo.min(map.meta.rated_speed_rpm)
        } else {
            lo
        };
        let i = ((target / g.speed_step_rpm).round() as usize).min(g.n_speed - 1);
        let n = g.speed_rpm(i);
        let w = n * PI / 30.0;
        let t = (power_w / w).min(size.k * map.torque_max_nm[i]);
        OperatingPoint {
            speed_rpm: n,
            torque_nm: t,
            power_w: t * w,
            eta: size.efficiency(map, n, t),
            clamped: true,
        }
    };
    if lo > hi + tol {
        return nearest();
    }
    let mut best: Option<OperatingPoint> = None;
    let mut strongest = OperatingPoint::OFF;
    for i in 0..g.n_speed {
        let n = g.speed_rpm(i);
        if n < lo - tol || n > hi + tol {
            continue;
        }
        let w = n * PI / 30.0;
        let t_max = size.k * map.torque_max_nm[i];
        // Above rated torque the full load is constant power: the lowest speed
        // of that plateau, not a rounding-dependent one (the GPU twin agrees).
        if t_max * w > strongest.power_w * (1.0 + 1e-6) {
            strongest = OperatingPoint {
                speed_rpm: n,
                torque_nm: t_max,
                power_w: t_max * w,
                eta: size.efficiency(map, n, t_max),
                clamped: true,
            };
        }
        let t = power_w / w;
        if t > t_max {
            continue;
        }
        let eta = size.efficiency(map, n, t);
        if best.is_none_or(|b| eta > b.eta) {
            best = Some(OperatingPoint {
                speed_rpm: n,
                torque_nm: t,
                power_w,
                eta,
                clamped: false,
            });
        }
    }
    match best {
        Some(b) => b,
        None if strongest.power_w > 0.0 => strongest,
        None => nearest(),
    }
}

/// Full-load power of the scaled engine: the most over idle..rated speed grid points (W).
pub fn max_power_w(map: &EngineMap, size: &EngineSize) -> f64 {
    best_operating_point(map, size, f64::INFINITY).power_w
}

/// The best operating points tabulated over power (the optimal operating
/// line): speed and η_d at P_m = m·P_max/(N − 1), m = 0..N − 1, from
/// [`best_operating_point`]. A lane can read it in O(1) per step instead of
/// searching the speed grid (for a GPU twin: one small buffer per engine size).
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingLine {
    pub power_step_w: f64,
    pub speed_rpm: Vec<f64>,
    pub eta: Vec<f64>,
}

impl OperatingLine {
    pub fn new(map: &EngineMap, size: &EngineSize, points: usize) -> Self {
        let p_max = max_power_w(map, size);
        let step = p_max / (points - 1) as f64;
        let ops: Vec<OperatingPoint> = (0..points)
            .map(|m| best_operating_point(map, size, (m as f64 * step).min(p_max)))
            .collect();
        Self {
            power_step_w: step,
            speed_rpm: ops.iter().map(|o| o.speed_rpm).collect(),
            eta: ops.iter().map(|o| o.eta).collect(),
        }
    }

    /// The tabulated speed at the grid power at or above P (so the torque
    /// P/ω stays within the envelope of that point's speed), clamped to the
    /// table; 0 for P ≤ 0.
    pub fn speed_for(&self, power_w: f64) -> f64 {
        if power_w <= 0.0 {
            return 0.0;
        }
        let m = ((power_w / self.power_step_w).ceil() as usize).min(self.speed_rpm.len() - 1);
        self.speed_rpm[m]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maps::engine::{bsfc_g_per_kwh, embedded_engine_map, project_engine_map};

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b} (tol {tol})");
    }

    #[test]
    fn operating_line_agrees_with_the_search_at_its_points() {
        let m = project_engine_map();
        let s = EngineSize::new(&m, 157.0);
        let line = OperatingLine::new(&m, &s, 101);
        // P_max = 157 kW (the constant-power branch): step 1.57 kW
        close(line.power_step_w * 100.0, max_power_w(&m, &s), 1e-6);
        for k in [1usize, 10, 50, 71, 100] {
            let p = k as f64 * line.power_step_w;
            let op = best_operating_point(&m, &s, p);
            assert_eq!(line.speed_for(p), op.speed_rpm, "P = {p}");
            assert_eq!(line.eta[k], op.eta);
        }
        // between points: the speed of the next point up, whose envelope carries P
        let p = 70.5 * line.power_step_w;
        let n = line.speed_for(p);
        assert_eq!(n, line.speed_rpm[71]);
        assert!(p / (n * PI / 30.0) <= s.torque_max(&m, n));
        assert_eq!(line.speed_for(0.0), 0.0);
    }

    #[test]
    fn torque_response_is_exact_for_any_step() {
        // τ = 0.3 s, from 100 to 500 N·m: after 0.3 s, 100 + 400·(1 − e^−1) = 352.848
        close(torque_step(100.0, 500.0, 0.3, 0.3), 352.8482, 1e-4);
        // ten steps of 0.03 s give the same (exponentials multiply)
        let mut t = 100.0;
        for _ in 0..10 {
            t = torque_step(t, 500.0, 0.03, 0.3);
        }
        close(t, torque_step(100.0, 500.0, 0.3, 0.3), 1e-9 * 500.0);
        // a huge step lands on the command, no overshoot
        close(torque_step(100.0, 500.0, 1e3, 0.3), 500.0, 1e-12);
        assert_eq!(torque_step(200.0, 200.0, 0.1, 0.3), 200.0);
    }

    #[test]
    fn fuel_flow_by_hand() {
        // 100 kW at η 0.4: 1e5/(43e6·0.4) = 5.8140e-3 kg/s = 20.93 kg/h
        close(fuel_mass_flow_kg_s(1e5, 0.4, 43.0), 5.813953e-3, 1e-9);
        assert_eq!(fuel_mass_flow_kg_s(0.0, 0.0, 43.0), 0.0);
        assert_eq!(fuel_mass_flow_kg_s(-5e3, 0.4, 43.0), 0.0);
    }

    #[test]
    fn fuel_below_the_first_torque_step_is_the_no_load_flow() {
        let m = project_engine_map();
        let s = EngineSize { k: 1.0 };
        // ΔT = 9 N·m: flow at 0, 4.5 and 9 N·m is the same (T·ω/η constant in the cell)
        let at = |t: f64| fuel_at_point_kg_s(&m, &s, 1219.0 + 4.0, t, 43.0);
        close(at(0.0), at(9.0), 1e-12);
        close(at(4.5), at(9.0), 1e-9 * at(9.0));
        assert!(at(18.0) > at(9.0));
        assert_eq!(fuel_at_point_kg_s(&m, &s, 0.0, 100.0, 43.0), 0.0);
    }

    #[test]
    fn peak_bsfc_is_in_the_published_range_for_the_class() {
        // Published full-load minimum BSFC of current 6–7 L tractor diesels: about 195–215 g/kWh.
        let m = embedded_engine_map().unwrap();
        let (eta, n, t) = m.peak();
        let bsfc = bsfc_g_per_kwh(eta, m.meta.fuel_lhv_mj_kg);
        assert!((195.0..=215.0).contains(&bsfc), "peak BSFC {bsfc} g/kWh");
        // where: 1219 rpm (53·23), 873 N·m (97·9): 3.6e6/(43e3·0.414914) = 201.78 g/kWh
        assert_eq!((n, t), (1219.0, 873.0));
        close(bsfc, 201.78, 0.02);
        // rated point 2300 rpm, 651.84 N·m: 157 kW, η 0.3922 → 213.5 g/kWh (above the peak)
        let rated = bsfc_g_per_kwh(m.lookup(2300.0, 651.8433).eta, 43.0);
        assert!(rated > bsfc && rated < 230.0, "{rated}");
    }

    #[test]
    fn best_operating_point_picks_the_most_efficient_speed() {
        let m = project_engine_map();
        let s = EngineSize::new(&m, 157.0);
        // the map's peak (1219 rpm, 873 N·m) gives 873·1219·π/30 = 111.44 kW: asking that power finds it
        let p = 873.0 * 1219.0 * PI / 30.0;
        let op = best_operating_point(&m, &s, p);
        assert_eq!(op.speed_rpm, 1219.0);
        close(op.torque_nm, 873.0, 1e-9);
        assert!(!op.clamped);
        close(op.power_w, p, 1e-9);
        // every other speed in idle..rated is no better at that power
        for i in 35..=100 {
            let n = 23.0 * i as f64;
            let t = p / (n * PI / 30.0);
            if t <= s.torque_max(&m, n) {
                assert!(s.efficiency(&m, n, t) <= op.eta + 1e-15, "{n} rpm");
            }
        }
        // off and over the top
        assert_eq!(best_operating_point(&m, &s, 0.0), OperatingPoint::OFF);
        let top = best_operating_point(&m, &s, 500e3);
        assert!(top.clamped);
        close(top.power_w, 157e3, 1.0);
        close(max_power_w(&m, &s), 157e3, 1.0);
        // a half-size engine gives half the power at the same speeds
        let half = EngineSize::new(&m, 78.5);
        let op2 = best_operating_point(&m, &half, p / 2.0);
        assert_eq!(op2.speed_rpm, 1219.0);
        close(op2.eta, op.eta, 1e-12);
    }
}
