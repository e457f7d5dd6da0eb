//! From recorded signals to the simulation's demand (docs/model.md §5): engine
//! power, recorded slip, the recorded tractor's gross traction power (tire
//! model of §6 at the recorded loads), PTO power and torque, the trailer draft
//! of transport, the smoothed gradient, and the resampling onto a uniform
//! distance grid. Before it allocates the grid it bounds its size, and it
//! refuses loads that fail the limits of `limits.rs` (axle lift, grade, power
//! balance), so a demand is finite and plausible.

use super::demand::Demand;
use super::limits::{check_grade, check_grid_size, check_loads};
use super::recording::{Recording, Sample};
use crate::error::{Error, Result};
use crate::model::tire::{
    gross_traction_ratio, mobility_number, motion_resistance_ratio, multipass_cone_index, slip,
};
use crate::model::vehicle::{drag_force, tire_loads};
use crate::params::{SimParams, SoilCoefficients, Tractor, G};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Preprocessing settings; `Default` is docs/model.md §5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PreprocessParams {
    /// Nominal distance step of the demand grid; the step used is the nearest
    /// one not above it that divides the cycle's distance exactly.
    pub dx_m: f64,
    /// Transmission efficiency of the recorded tractor, η_T,F314.
    pub eta_t_f314: f64,
    /// PTO efficiency of the recorded tractor, η_pto,F314.
    pub eta_pto_f314: f64,
    /// Auxiliary power as a share of engine power, P_aux = aux_share·P_eng.
    pub aux_share: f64,
    /// Trailer rolling resistance coefficient (transport).
    pub trailer_c_rr: f64,
    /// Length of the centred altitude window the gradient is taken over.
    pub altitude_smoothing_m: f64,
    /// Below this PTO speed the PTO counts as off (no torque).
    pub pto_speed_min_rpm: f64,
}

impl PreprocessParams {
    /// The documented ranges of `[preprocess]` (src/default.toml); `preprocess`
    /// applies them too, to parameters that did not come from a config file.
    pub fn validate(&self, c: &crate::plausible::Check) -> Result<()> {
        use crate::plausible::Q;
        c.q(Q::DxM, "preprocess.dx_m", self.dx_m)?;
        c.qs(
            Q::Efficiency,
            &[
                ("preprocess.eta_t_f314", self.eta_t_f314),
                ("preprocess.eta_pto_f314", self.eta_pto_f314),
            ],
        )?;
        c.q(Q::AuxShare, "preprocess.aux_share", self.aux_share)?;
        c.q(
            Q::TrailerRollingResistance,
            "preprocess.trailer_c_rr",
            self.trailer_c_rr,
        )?;
        c.q(
            Q::AltitudeSmoothing,
            "preprocess.altitude_smoothing_m",
            self.altitude_smoothing_m,
        )?;
        c.q(
            Q::PtoSpeedMin,
            "preprocess.pto_speed_min_rpm",
            self.pto_speed_min_rpm,
        )
    }
}

impl Default for PreprocessParams {
    fn default() -> Self {
        Self {
            dx_m: 0.1,
            eta_t_f314: 0.85,
            eta_pto_f314: 0.95,
            aux_share: 0.137,
            trailer_c_rr: 0.02,
            altitude_smoothing_m: 20.0,
            pto_speed_min_rpm: 50.0,
        }
    }
}

/// P_eng = T_ref·(T_act/100)·n_eng·2π/60 (W).
pub fn engine_power_w(ref_torque_nm: f64, torque_pct: f64, speed_rpm: f64) -> f64 {
    ref_torque_nm * (torque_pct / 100.0) * speed_rpm * 2.0 * PI / 60.0
}

/// Recorded slip, s_rec = (v_wheel − v_ground)/max(v_wheel, v_min) when the
/// wheels run ahead (docs/model.md §6 mirrors it for braking).
pub fn recorded_slip(v_wheel_mps: f64, v_ground_mps: f64, v_min_mps: f64) -> f64 {
    slip(v_wheel_mps, v_ground_mps, v_min_mps)
}

/// Per-tire load and mobility number, front then rear; the rear tires see the
/// multi-pass cone index of the front ruts.
#[allow(clippy::too_many_arguments)]
pub fn axle_tire_states(
    t: &Tractor,
    soil: &SoilCoefficients,
    ci_kpa: f64,
    slope_rad: f64,
    draft_n: f64,
    air_n: f64,
    accel_mps2: f64,
) -> [(f64, f64); 2] {
    let (fw_f, fw_r) = tire_loads(t, slope_rad, draft_n, air_n, accel_mps2);
    let ci = ci_kpa * 1e3;
    let bn_f = mobility_number(ci, &t.front_tire, fw_f);
    let ci_r = multipass_cone_index(ci, bn_f, soil);
    let bn_r = mobility_number(ci_r, &t.rear_tire, fw_r);
    [(fw_f, bn_f), (fw_r, bn_r)]
}

/// F_gross = Σ_axles 2·F_w·GT(Bn, s), both axles at the same slip (the recorded
/// tractor is 4WD).
pub fn gross_traction_n(states: &[(f64, f64); 2], slip: f64, soil: &SoilCoefficients) -> f64 {
    states
        .iter()
        .map(|&(fw, bn)| 2.0 * fw * gross_traction_ratio(bn, slip, soil))
        .sum()
}

/// F_roll = Σ_axles 2·F_w·ρ(Bn, s).
pub fn rolling_resistance_n(states: &[(f64, f64); 2], slip: f64, soil: &SoilCoefficients) -> f64 {
    states
        .iter()
        .map(|&(fw, bn)| 2.0 * fw * motion_resistance_ratio(bn, slip, soil))
        .sum()
}

/// P_trac = F_gross·v_wheel (W).
pub fn traction_power_w(gross_n: f64, v_wheel_mps: f64) -> f64 {
    gross_n * v_wheel_mps
}

/// P_pto = (P_eng − P_trac/η_T − P_aux)·η_pto with P_aux = aux_share·P_eng,
/// clamped at 0 and zero when the PTO is off. Braking traction (P_trac < 0)
/// takes nothing from the engine.
pub fn pto_power_w(
    engine_w: f64,
    traction_w: f64,
    pto_speed_rpm: f64,
    pp: &PreprocessParams,
) -> f64 {
    if pto_speed_rpm < pp.pto_speed_min_rpm {
        return 0.0;
    }
    let aux = pp.aux_share * engine_w;
    ((engine_w - traction_w.max(0.0) / pp.eta_t_f314 - aux) * pp.eta_pto_f314).max(0.0)
}

/// The engine torque (% of the reference, rounded to 0.01 as a recording
/// stores it) of a tractor whose only loads are traction and auxiliaries:
/// P_eng = P_trac/η_T/(1 − aux_share), the inverse of `pto_power_w` with no PTO.
/// The scenario synthesizers write their recordings' engine signal with it.
pub fn traction_only_torque_pct(
    traction_w: f64,
    engine_speed_rpm: f64,
    ref_torque_nm: f64,
    pp: &PreprocessParams,
) -> f64 {
    let p_eng = traction_w / pp.eta_t_f314 / (1.0 - pp.aux_share);
    let omega = engine_speed_rpm * std::f64::consts::PI / 30.0;
    (100.0 * p_eng / (ref_torque_nm * omega) * 100.0).round() / 100.0
}

/// T_pto = 60·P_pto/(2π·n_pto); 0 when the PTO stands.
pub fn pto_torque_nm(pto_power_w: f64, pto_speed_rpm: f64) -> f64 {
    if pto_speed_rpm > 0.0 {
        60.0 * pto_power_w / (2.0 * PI * pto_speed_rpm)
    } else {
        0.0
    }
}

/// Trailer draft F = m·(g·(c_rr·cos θ + sin θ) + dv/dt).
pub fn trailer_draft_n(mass_kg: f64, c_rr: f64, slope_rad: f64, accel_mps2: f64) -> f64 {
    let (s, c) = slope_rad.sin_cos();
    mass_kg * (G * (c_rr * c + s) + accel_mps2)
}

/// dv/dt by central differences in time (one-sided at the ends).
pub fn accelerations(time_s: &[f64], v_mps: &[f64]) -> Vec<f64> {
    let n = v_mps.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (v_mps[b] - v_mps[a]) / (time_s[b] - time_s[a])
        })
        .collect()
}

/// Uniform distance grid over [0, length]: the largest step ≤ `dx_m` that
/// divides the length, and the number of points (bounded by the caller:
/// `limits::check_grid_size`).
pub fn distance_grid(length_m: f64, dx_m: f64) -> (f64, usize) {
    let cells = (length_m / dx_m - 1e-9).ceil().max(1.0) as usize;
    (length_m / cells as f64, cells + 1)
}

/// Samples at the same distance (stops) are averaged into one: returns the
/// distinct distances and, for each signal, its averaged values.
pub fn merge_stops(distance_m: &[f64], signals: &[&[f64]]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let mut xs: Vec<f64> = Vec::new();
    let mut sums: Vec<Vec<f64>> = vec![Vec::new(); signals.len()];
    let mut counts: Vec<f64> = Vec::new();
    for (i, &x) in distance_m.iter().enumerate() {
        if xs.last() != Some(&x) {
            xs.push(x);
            counts.push(0.0);
            sums.iter_mut().for_each(|s| s.push(0.0));
        }
        *counts.last_mut().unwrap() += 1.0;
        for (s, sig) in sums.iter_mut().zip(signals) {
            *s.last_mut().unwrap() += sig[i];
        }
    }
    for s in &mut sums {
        for (v, c) in s.iter_mut().zip(&counts) {
            *v /= c;
        }
    }
    (xs, sums)
}

/// Piecewise-linear interpolation of (xs, ys) at x, clamped to the ends;
/// xs strictly increasing.
pub fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    let j = xs.partition_point(|&xi| xi <= x);
    let (x0, x1) = (xs[j - 1], xs[j]);
    let w = (x - x0) / (x1 - x0);
    (1.0 - w) * ys[j - 1] + w * ys[j]
}

/// Gradient θ(x) from altitude over distance, smoothed: the slope of the
/// chord over a centred window of `length_m` (shortened at the ends).
pub fn smoothed_gradient(xs: &[f64], alt: &[f64], grid_x: &[f64], length_m: f64) -> Vec<f64> {
    let (x0, x1) = (xs[0], xs[xs.len() - 1]);
    grid_x
        .iter()
        .map(|&x| {
            let lo = (x - length_m / 2.0).max(x0);
            let hi = (x + length_m / 2.0).min(x1);
            if hi - lo <= 0.0 {
                return 0.0;
            }
            ((interp(xs, alt, hi) - interp(xs, alt, lo)) / (hi - lo)).atan()
        })
        .collect()
}

/// What preprocessing recovers at each recorded sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleLoads {
    pub engine_power_w: Vec<f64>,
    pub slip: Vec<f64>,
    pub accel_mps2: Vec<f64>,
    pub slope_rad: Vec<f64>,
    /// Draft at the hitch, or of the trailer when the sidecar names one.
    pub draft_n: Vec<f64>,
    pub traction_power_w: Vec<f64>,
    pub pto_power_w: Vec<f64>,
    pub pto_torque_nm: Vec<f64>,
}

fn check_params(rec: &Recording, pp: &PreprocessParams) -> Result<()> {
    let source = format!("preprocess for {}", rec.csv_file.display());
    pp.validate(&crate::plausible::Check::new(&source))
}

/// Refuses a sample whose loads would lift an axle of the recorded tractor:
/// the tire model has no answer there, and it is a sign of a wrong unit.
fn check_axle_loads(
    rec: &Recording,
    i: usize,
    tractor: &Tractor,
    states: &[(f64, f64); 2],
    draft_n: f64,
    slope_rad: f64,
    accel_mps2: f64,
) -> Result<()> {
    let [(front, _), (rear, _)] = *states;
    if front > 0.0 && rear > 0.0 {
        return Ok(());
    }
    // Blame the largest contribution to the load transfer.
    let m = tractor.mass_kg;
    let parts = [
        (
            "rear_draft_kn",
            (draft_n * tractor.h_hitch_m).abs(),
            rec.samples[i].rear_draft_kn,
        ),
        (
            "ground_speed_kmh",
            (m * accel_mps2 * tractor.h_cog_m).abs(),
            rec.samples[i].ground_speed_kmh,
        ),
        (
            "altitude_m",
            (m * G * slope_rad.sin() * tractor.h_cog_m).abs(),
            rec.samples[i].altitude_m,
        ),
    ];
    let (column, _, value) = parts
        .iter()
        .copied()
        .fold(parts[0], |a, b| if b.1 > a.1 { b } else { a });
    Err(Error::input(
        &rec.csv_file,
        i + 1,
        column,
        value,
        format!(
            "the loads of this sample (draft {:.1} kN, acceleration {accel_mps2:.2} m/s², grade \
             {:.1} %) would lift an axle of the {} kg tractor (tire loads front {front:.0} N, rear \
             {rear:.0} N)",
            draft_n / 1e3,
            100.0 * slope_rad.tan(),
            m
        ),
    ))
}

/// Per-sample loads of a recording (the first steps of [`preprocess`]).
pub fn sample_loads(
    rec: &Recording,
    tractor: &Tractor,
    sim: &SimParams,
    pp: &PreprocessParams,
) -> Result<SampleLoads> {
    check_params(rec, pp)?;
    check_grid_size(rec, pp.dx_m)?;
    let s: &[Sample] = &rec.samples;
    let time: Vec<f64> = s.iter().map(|s| s.time_s).collect();
    let dist: Vec<f64> = s.iter().map(|x| x.distance_m - s[0].distance_m).collect();
    let v: Vec<f64> = s.iter().map(|s| s.ground_speed_kmh / 3.6).collect();
    let alt: Vec<f64> = s.iter().map(|s| s.altitude_m).collect();
    let accel = accelerations(&time, &v);
    let (xs, merged) = merge_stops(&dist, &[&alt]);
    let slope_at_x = smoothed_gradient(&xs, &merged[0], &xs, pp.altitude_smoothing_m);
    let slope: Vec<f64> = dist.iter().map(|&x| interp(&xs, &slope_at_x, x)).collect();
    check_grade(rec, &slope, pp)?;
    let n = s.len();
    let mut out = SampleLoads {
        engine_power_w: Vec::with_capacity(n),
        slip: Vec::with_capacity(n),
        accel_mps2: accel.clone(),
        slope_rad: slope.clone(),
        draft_n: Vec::with_capacity(n),
        traction_power_w: Vec::with_capacity(n),
        pto_power_w: Vec::with_capacity(n),
        pto_torque_nm: Vec::with_capacity(n),
    };
    for i in 0..n {
        let smp = &s[i];
        let p_eng = engine_power_w(
            smp.engine_ref_torque_nm,
            smp.engine_torque_pct,
            smp.engine_speed_rpm,
        );
        let v_wheel = smp.wheel_speed_kmh / 3.6;
        let s_rec = recorded_slip(v_wheel, v[i], sim.v_min_mps);
        let draft = match rec.meta.trailer_mass_kg {
            Some(m) => trailer_draft_n(m, pp.trailer_c_rr, slope[i], accel[i]),
            None => smp.rear_draft_kn * 1e3,
        };
        let states = axle_tire_states(
            tractor,
            &sim.soil,
            rec.meta.cone_index_kpa,
            slope[i],
            draft,
            drag_force(tractor, v[i]),
            accel[i],
        );
        check_axle_loads(rec, i, tractor, &states, draft, slope[i], accel[i])?;
        let p_trac = traction_power_w(gross_traction_n(&states, s_rec, &sim.soil), v_wheel);
        let p_pto = pto_power_w(p_eng, p_trac, smp.pto_speed_rpm, pp);
        out.engine_power_w.push(p_eng);
        out.slip.push(s_rec);
        out.draft_n.push(draft);
        out.traction_power_w.push(p_trac);
        out.pto_power_w.push(p_pto);
        out.pto_torque_nm
            .push(pto_torque_nm(p_pto, smp.pto_speed_rpm));
    }
    check_loads(rec, &out, pp)?;
    Ok(out)
}

/// The demand of a recording on a uniform distance grid (docs/model.md §5).
pub fn preprocess(
    rec: &Recording,
    tractor: &Tractor,
    sim: &SimParams,
    pp: &PreprocessParams,
) -> Result<Demand> {
    let loads = sample_loads(rec, tractor, sim, pp)?;
    let s = &rec.samples;
    let dist: Vec<f64> = s.iter().map(|x| x.distance_m - s[0].distance_m).collect();
    let v: Vec<f64> = s.iter().map(|x| x.ground_speed_kmh / 3.6).collect();
    let pto_rpm: Vec<f64> = s
        .iter()
        .map(|x| {
            if x.pto_speed_rpm < pp.pto_speed_min_rpm {
                0.0
            } else {
                x.pto_speed_rpm
            }
        })
        .collect();
    let hitch: Vec<f64> = s
        .iter()
        .map(|x| f64::from(u8::from(x.hitch_in_work)))
        .collect();
    let alt: Vec<f64> = s.iter().map(|x| x.altitude_m).collect();
    // A trailer's inertia is the simulation's (Demand::towed_mass_kg): here only
    // its rolling and grade resistance.
    let draft: Vec<f64> = match rec.meta.trailer_mass_kg {
        Some(mass) => loads
            .slope_rad
            .iter()
            .map(|&th| trailer_draft_n(mass, pp.trailer_c_rr, th, 0.0))
            .collect(),
        None => loads.draft_n.clone(),
    };
    let (xs, m) = merge_stops(
        &dist,
        &[&v, &draft, &loads.pto_torque_nm, &pto_rpm, &hitch, &alt],
    );
    let (dx, n) = distance_grid(xs[xs.len() - 1], pp.dx_m);
    let grid: Vec<f64> = (0..n).map(|k| k as f64 * dx).collect();
    let at = |sig: &[f64]| -> Vec<f64> { grid.iter().map(|&x| interp(&xs, sig, x)).collect() };
    Ok(Demand {
        name: rec.meta.operation.clone(),
        width_m: rec.meta.width_m,
        cone_index_kpa: rec.meta.cone_index_kpa,
        time_share: rec.meta.time_share,
        recorded_duration_s: rec.duration_s(),
        dx_m: dx,
        v_target_mps: at(&m[0])
            .into_iter()
            .map(|v| v.max(sim.v_min_mps))
            .collect(),
        draft_n: at(&m[1]),
        slope_rad: smoothed_gradient(&xs, &m[5], &grid, pp.altitude_smoothing_m),
        pto_torque_nm: at(&m[2]),
        pto_speed_rpm: at(&m[3]),
        in_work: at(&m[4]).into_iter().map(|h| h >= 0.5).collect(),
        towed_mass_kg: rec.meta.trailer_mass_kg.unwrap_or(0.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b} (tol {tol})");
    }

    #[test]
    fn traction_only_torque_by_hand() {
        // 42.5 kW at the wheels: 50 kW after η_T 0.85, 57.937 kW with 13.7 % aux;
        // at 2000 rpm (209.44 rad/s) on 600 N·m: 46.105 % → 46.11
        let pp = PreprocessParams::default();
        assert_eq!(traction_only_torque_pct(42.5e3, 2000.0, 600.0, &pp), 46.11);
        assert_eq!(traction_only_torque_pct(0.0, 2000.0, 600.0, &pp), 0.0);
    }

    #[test]
    fn engine_power_by_hand() {
        // 600 N·m · 0.5 · 2000 rpm · 2π/60 = 300 · 209.4395 = 62 831.85 W
        close(engine_power_w(600.0, 50.0, 2000.0), 62_831.853, 1e-3);
    }

    #[test]
    fn recorded_slip_by_hand() {
        // (3.0 − 2.7)/3.0 = 0.1; standing wheels: floor v_min = 0.1: (0.05 − 0)/0.1 = 0.5
        close(recorded_slip(3.0, 2.7, 0.1), 0.1, 1e-12);
        close(recorded_slip(0.05, 0.0, 0.1), 0.5, 1e-12);
        close(recorded_slip(0.0, 0.0, 0.1), 0.0, 1e-12);
    }

    #[test]
    fn gross_traction_by_hand() {
        // Static tractor on the flat, CI 900 kPa, s = 0.1.
        // Front: F_w = 2320·9.81/2 = 11 379.6 N; Bn_f = 900e3·0.532·1.312/11379.6
        //   ·(1 + 5·0.083/0.3458)/(1 + 3·0.532/1.312) = 55.2031·2.200116/2.216463 = 54.7960.
        // Multi-pass CI_r = 900e3·(1 + 1.8·e^(−0.11·54.796)) = 900e3·1.004341 = 903 907 Pa.
        // Rear: F_w = 19 914.3 N; Bn_r = 60.1282·1.004341 = 60.3894.
        // GT_f = 0.88·(1 − e^(−4.38368))·(1 − e^(−0.7)) + 0.03 = 0.88·0.987521·0.503415 + 0.03 = 0.467476
        // GT_r = 0.88·(1 − e^(−4.83102))·0.503415 + 0.03 = 0.88·0.992021·0.503415 + 0.03 = 0.469469
        // F_gross = 2·11379.6·0.467476 + 2·19914.3·0.469469 = 10 639.4 + 18 698.3 = 29 337.7 N
        let t = Tractor::default();
        let c = SoilCoefficients::MODEL;
        let st = axle_tire_states(&t, &c, 900.0, 0.0, 0.0, 0.0, 0.0);
        close(st[0].0, 11_379.6, 1e-6);
        close(st[0].1, 54.7960, 1e-3);
        close(st[1].1, 60.3894, 1e-3);
        close(gross_traction_n(&st, 0.1, &c), 29_337.7, 1.0);
        // ρ_f = 1.2/54.796 + 0.5·0.1/√54.796 + 0.03 = 0.021899 + 0.006755 + 0.03 = 0.058654
        // ρ_r = 1.2/60.3894 + 0.05/7.77107 + 0.03 = 0.019872 + 0.006434 + 0.03 = 0.056306
        // F_roll = 2·11379.6·0.058654 + 2·19914.3·0.056306 = 1334.9 + 2242.6 = 3577.5 N
        close(rolling_resistance_n(&st, 0.1, &c), 3577.5, 1.0);
        // P_trac = F_gross·v_wheel
        close(traction_power_w(29_337.7, 3.0), 88_013.1, 1e-6);
    }

    #[test]
    fn pto_power_and_torque_by_hand() {
        let pp = PreprocessParams::default();
        // (80 000 − 40 000/0.85 − 0.137·80 000)·0.95 = (80 000 − 47 058.82 − 10 960)·0.95
        //   = 21 981.18·0.95 = 20 882.12 W
        close(pto_power_w(80e3, 40e3, 1000.0, &pp), 20_882.118, 1e-3);
        // PTO off, and clamp at 0
        assert_eq!(pto_power_w(80e3, 40e3, 0.0, &pp), 0.0);
        assert_eq!(pto_power_w(50e3, 60e3, 1000.0, &pp), 0.0);
        // braking traction takes nothing: (50 000 − 6 850)·0.95 = 40 992.5
        close(pto_power_w(50e3, -20e3, 540.0, &pp), 40_992.5, 1e-6);
        // 15 kW at 1000 rpm: 60·15 000/(2π·1000) = 143.2394 N·m
        close(pto_torque_nm(15e3, 1000.0), 143.2394, 1e-4);
        assert_eq!(pto_torque_nm(15e3, 0.0), 0.0);
    }

    #[test]
    fn trailer_draft_by_hand() {
        // 10 600·(9.81·(0.02·cos θ + sin θ) + 0.1) with tan θ = 0.02:
        // cos θ = 0.999800, sin θ = 0.019996: 9.81·(0.019996 + 0.019996) + 0.1 = 0.492321
        // → 5218.6 N; on the flat at rest 10 600·9.81·0.02 = 2079.72 N
        close(
            trailer_draft_n(10_600.0, 0.02, 0.02f64.atan(), 0.1),
            5218.6,
            0.5,
        );
        close(trailer_draft_n(10_600.0, 0.02, 0.0, 0.0), 2079.72, 1e-9);
    }

    #[test]
    fn accelerations_by_hand() {
        // v = 0, 1, 4 at t = 0, 0.1, 0.2: ends one-sided (10, 30), middle (4−0)/0.2 = 20
        let a = accelerations(&[0.0, 0.1, 0.2], &[0.0, 1.0, 4.0]);
        close(a[0], 10.0, 1e-9);
        close(a[1], 20.0, 1e-9);
        close(a[2], 30.0, 1e-9);
    }

    #[test]
    fn distance_grid_divides_the_length() {
        // 1.05 m at 0.1: 11 cells of 0.0954545 m, 12 points; 1.0 m: 10 cells exactly
        let (dx, n) = distance_grid(1.05, 0.1);
        assert_eq!(n, 12);
        close(dx * 11.0, 1.05, 1e-12);
        assert_eq!(distance_grid(1.0, 0.1).1, 11);
    }

    #[test]
    fn stops_are_averaged() {
        // three samples standing at 5 m with speeds 0.3, 0, 0 → one sample 0.1
        let (xs, m) = merge_stops(&[0.0, 5.0, 5.0, 5.0, 6.0], &[&[1.0, 0.3, 0.0, 0.0, 2.0]]);
        assert_eq!(xs, vec![0.0, 5.0, 6.0]);
        close(m[0][1], 0.1, 1e-12);
        close(interp(&xs, &m[0], 5.5), 1.05, 1e-12);
        close(interp(&xs, &m[0], -1.0), 1.0, 0.0);
    }

    #[test]
    fn smoothed_gradient_by_hand() {
        // altitude rising 2 m per 100 m: the chord over any window is 2 %, at the
        // ends too (the window is shortened there)
        let xs: Vec<f64> = (0..=100).map(f64::from).collect();
        let alt: Vec<f64> = xs.iter().map(|x| 0.02 * x).collect();
        let th = smoothed_gradient(&xs, &alt, &[0.0, 30.0, 100.0], 20.0);
        for t in th {
            close(t, 0.02f64.atan(), 1e-12);
        }
        // a step of 0.2 m between 49 and 51 m seen from x = 50 over 20 m: (0.2)/20 = 0.01 extra
        let alt2: Vec<f64> = xs
            .iter()
            .map(|&x| 0.02 * x + if x > 50.0 { 0.2 } else { 0.0 })
            .collect();
        let th = smoothed_gradient(&xs, &alt2, &[50.0], 20.0);
        close(th[0], 0.03f64.atan(), 1e-12);
    }
}
