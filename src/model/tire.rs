//! Tire models: the Brixius-type tire–soil model of docs/model.md §6 (as the method
//! paper uses it, the default), the 4WID paper's Magic Formula on soil, and
//! the hybrid paper's LuGre in its steady state (docs/model.md §9). Each function
//! has a WGSL twin of the same name in `shaders/`.

use crate::params::{LuGre, MagicFormula, SoilCoefficients, Tire, TireModelKind, TireSettings};

/// Mobility number Bn = (CI·b·d/F_w)·(1 + 5δ/h)/(1 + 3b/d); CI in Pa, F_w in N.
#[inline]
pub fn mobility_number(ci_pa: f64, tire: &Tire, load_n: f64) -> f64 {
    mobility_number_with(ci_pa, tire_mobility_factor(tire), load_n)
}

/// The tire's part of the mobility number, b·d·(1 + 5δ/h)/(1 + 3b/d), in m².
#[inline]
pub fn tire_mobility_factor(tire: &Tire) -> f64 {
    let b = tire.width_m;
    let d = tire.diameter_m;
    b * d * (1.0 + 5.0 * tire.deflection_m / tire.section_height_m) / (1.0 + 3.0 * b / d)
}

/// [`mobility_number`] with the tire factor known: Bn = CI·factor/F_w (the lane
/// loop computes the factor once, not every step).
#[inline]
pub fn mobility_number_with(ci_pa: f64, tire_factor_m2: f64, load_n: f64) -> f64 {
    ci_pa * tire_factor_m2 / load_n
}

/// Rear tires run in the front ruts: CI_r = CI·(1 + 1.8·e^(−0.11·Bn_f)).
pub fn multipass_cone_index(ci_pa: f64, bn_front: f64, c: &SoilCoefficients) -> f64 {
    ci_pa * (1.0 + c.mp_a * (-c.mp_b * bn_front).exp())
}

/// Amplitude 0.88·(1 − e^(−0.08·Bn)) of the gross traction curve.
pub fn traction_amplitude(bn: f64, c: &SoilCoefficients) -> f64 {
    c.gt_a * (1.0 - (-c.gt_b * bn).exp())
}

/// Gross traction ratio, odd about (0, gt_d): driving GT(s) = A·(1 − e^(−7s)) + 0.03,
/// braking the mirror GT(−|s|) = −A·(1 − e^(−7|s|)) + 0.03.
pub fn gross_traction_ratio(bn: f64, slip: f64, c: &SoilCoefficients) -> f64 {
    let a = traction_amplitude(bn, c);
    a * slip.signum() * (1.0 - (-c.gt_c * slip.abs()).exp()) + c.gt_d
}

/// Slip that gives the gross traction ratio `gt`: the closed-form inverse of
/// [`gross_traction_ratio`], used quasi-statically (the wheel equation is stiff).
/// `gt` must lie strictly inside the curve's range; callers clamp first.
pub fn slip_for_traction(bn: f64, gt: f64, c: &SoilCoefficients) -> f64 {
    slip_for_traction_amplitude(traction_amplitude(bn, c), gt, c)
}

/// [`slip_for_traction`] for a known amplitude A = 0.88·(1 − e^(−0.08·Bn)):
/// s = −sign(y)·ln(1 − |y|/A)/7 with y = GT − 0.03.
#[inline]
pub fn slip_for_traction_amplitude(amplitude: f64, gt: f64, c: &SoilCoefficients) -> f64 {
    let y = gt - c.gt_d;
    -y.signum() * (1.0 - y.abs() / amplitude).ln() / c.gt_c
}

/// Slip of wheels with one amplitude (one axle, one wheel) carrying `load_n`
/// together that transmit `force_n`, with traction control: returns (slip,
/// GT), the group transmitting GT·load. The same inverse as [`group_slip`]
/// with the ratio taken first.
#[inline]
pub fn axle_slip(
    force_n: f64,
    load_n: f64,
    amplitude: f64,
    shape_limit: f64,
    c: &SoilCoefficients,
) -> (f64, f64) {
    let gt_max = amplitude * shape_limit + c.gt_d;
    let gt_min = -amplitude * shape_limit + c.gt_d;
    let gt = (force_n / load_n).clamp(gt_min, gt_max);
    (slip_for_traction_amplitude(amplitude, gt, c), gt)
}

/// Shared slip of the wheels of one group that together transmit `force_n`
/// (docs/model.md §6 with quasi-static wheels). The wheels share the slip and the
/// shape 1 − e^(−c·|s|), so Σ F_w·GT_w(s) = W·sign(s)·(1 − e^(−c|s|)) + L·d
/// with W = Σ F_w·A_w and L = Σ F_w: the closed-form inverse applies to the
/// sum, and traction control caps |y| at `shape_limit` = 1 − e^(−c·s_limit).
/// Returns (slip, y); wheel w transmits F_w·A_w·y + F_w·d.
#[inline]
pub fn group_slip(
    force_n: f64,
    load_sum_n: f64,
    weighted_amplitude_n: f64,
    shape_limit: f64,
    c: &SoilCoefficients,
) -> (f64, f64) {
    let offset = load_sum_n * c.gt_d;
    let y = ((force_n - offset) / weighted_amplitude_n).clamp(-shape_limit, shape_limit);
    (-y.signum() * (1.0 - y.abs()).ln() / c.gt_c, y)
}

/// Motion resistance ratio ρ(s) = 1.2/Bn + 0.5·|s|/√Bn + 0.03 (resists in both directions).
pub fn motion_resistance_ratio(bn: f64, slip: f64, c: &SoilCoefficients) -> f64 {
    c.rr_a / bn + c.rr_b * slip.abs() / bn.sqrt() + c.rr_c
}

/// The tire model of one cycle, resolved from `[sim.tire]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TireCurve {
    /// GT(Bn, s) and ρ(Bn, s) with `sim.soil` (docs/model.md §6).
    Brixius,
    /// GT(s) independent of the load; ρ from Brixius (soil). `y_cap` = GT(s_limit).
    MagicFormula {
        b: f64,
        c: f64,
        d: f64,
        e: f64,
        y_cap: f64,
    },
    /// μ(s, v) steady-state LuGre; constant rolling resistance ratio.
    LuGre(LuGre),
}

impl TireCurve {
    /// The curve of `kind` with the coefficients of `settings`, traction
    /// control at `slip_limit`.
    pub fn resolve(kind: TireModelKind, settings: &TireSettings, slip_limit: f64) -> Self {
        match kind {
            TireModelKind::Brixius => TireCurve::Brixius,
            TireModelKind::MagicFormula => {
                let m = settings.magic_formula.coefficients();
                TireCurve::MagicFormula {
                    b: m.b,
                    c: m.c,
                    d: m.d,
                    e: m.e,
                    y_cap: magic_formula_ratio(slip_limit, m.b, m.c, m.d, m.e),
                }
            }
            TireModelKind::Lugre => TireCurve::LuGre(settings.lugre),
        }
    }
    /// The curve with its coefficients rounded to f32, as the GPU reads them.
    pub fn rounded_f32(&self) -> Self {
        let r = |x: f64| f64::from(x as f32);
        match *self {
            TireCurve::Brixius => TireCurve::Brixius,
            TireCurve::MagicFormula { b, c, d, e, y_cap } => TireCurve::MagicFormula {
                b: r(b),
                c: r(c),
                d: r(d),
                e: r(e),
                y_cap: r(y_cap),
            },
            TireCurve::LuGre(p) => TireCurve::LuGre(LuGre {
                mu_c: r(p.mu_c),
                mu_s: r(p.mu_s),
                v_s_mps: r(p.v_s_mps),
                sigma0_per_m: r(p.sigma0_per_m),
                sigma2_s_per_m: r(p.sigma2_s_per_m),
                patch_length_m: r(p.patch_length_m),
                rolling_resistance: r(p.rolling_resistance),
            }),
        }
    }
    /// 0 Brixius, 1 Magic Formula, 2 LuGre (the GPU's `Cycle.tire_model`).
    /// The kernel's tire ids (`TIRE_*` in lane.wgsl; tests/shaders.rs).
    pub const ID_BRIXIUS: u32 = 0;
    pub const ID_MAGIC_FORMULA: u32 = 1;
    pub const ID_LUGRE: u32 = 2;

    pub fn id(&self) -> u32 {
        match self {
            TireCurve::Brixius => Self::ID_BRIXIUS,
            TireCurve::MagicFormula { .. } => Self::ID_MAGIC_FORMULA,
            TireCurve::LuGre(_) => Self::ID_LUGRE,
        }
    }
}

/// Magic Formula gross traction ratio, odd in s:
/// GT(s) = D·sin(C·arctan(B·s − E·(B·s − arctan(B·s)))).
#[inline]
pub fn magic_formula_ratio(slip: f64, b: f64, c: f64, d: f64, e: f64) -> f64 {
    let x = b * slip.abs();
    slip.signum() * d * (c * (x - e * (x - x.atan())).atan()).sin()
}

/// dGT/ds of the Magic Formula at |s| (even in s): with x = B·|s| and
/// φ = x − E·(x − arctan x), D·cos(C·arctan φ)·C/(1 + φ²)·B·(1 − E + E/(1 + x²)).
#[inline]
pub fn magic_formula_slope(slip: f64, b: f64, c: f64, d: f64, e: f64) -> f64 {
    let x = b * slip.abs();
    let phi = x - e * (x - x.atan());
    d * (c * phi.atan()).cos() * c / (1.0 + phi * phi) * b * (1.0 - e + e / (1.0 + x * x))
}

/// Iterations of [`illinois`]: from a bracket of 0.6 to below 1e-12 on these
/// smooth curves (tests), at a third of bisection's cost.
pub const ILLINOIS_STEPS: usize = 16;

/// The root of the rising f on [0, hi] with f(0) ≤ 0 (regula falsi with the
/// Illinois step, Dowell and Jarratt 1971); `hi` when f(hi) ≤ 0.
#[inline(always)]
pub fn illinois(f: impl Fn(f64) -> f64, hi: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, hi);
    let (mut f_lo, mut f_hi) = (f(lo), f(hi));
    if f_lo >= 0.0 {
        return 0.0;
    }
    if f_hi <= 0.0 {
        return hi;
    }
    let mut side = 0i32;
    let mut s = lo;
    for _ in 0..ILLINOIS_STEPS {
        s = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
        let fs = f(s);
        if fs > 0.0 {
            hi = s;
            f_hi = fs;
            if side == -1 {
                f_lo *= 0.5;
            }
            side = -1;
        } else {
            lo = s;
            f_lo = fs;
            if side == 1 {
                f_hi *= 0.5;
            }
            side = 1;
        }
    }
    s
}

/// Slip for a Magic Formula traction ratio y (|y| ≤ GT(s_limit)): for E = 1,
/// GT = D·sin(C·atan(atan(B·s))) inverts in closed form; otherwise
/// [`illinois`] on [0, s_limit] (the curve rises there; `config` checks it).
#[inline]
pub fn magic_formula_slip(y: f64, b: f64, c: f64, d: f64, e: f64, slip_limit: f64) -> f64 {
    let a = y.abs();
    let s = if e == 1.0 {
        ((a / d).min(1.0).asin() / c).tan().tan() / b
    } else {
        illinois(|s| magic_formula_ratio(s, b, c, d, e) - a, slip_limit)
    };
    y.signum() * s.clamp(0.0, slip_limit)
}

/// Whether the Magic Formula rises strictly on [0, s_limit] (its inverse needs it).
pub fn magic_formula_is_monotone(m: &MagicFormula, slip_limit: f64) -> bool {
    let m = m.coefficients();
    let n = 1000;
    (1..=n).all(|k| {
        let s0 = slip_limit * (k - 1) as f64 / n as f64;
        let s1 = slip_limit * k as f64 / n as f64;
        magic_formula_ratio(s1, m.b, m.c, m.d, m.e) > magic_formula_ratio(s0, m.b, m.c, m.d, m.e)
    })
}

/// Steady-state LuGre friction ratio μ(s) at vehicle speed v, odd in s:
/// μ = g·(1 − (1 − e^(−z))/z) + σ₂·v_r, z = σ₀·L·|s|/g,
/// g = μ_c + (μ_s − μ_c)·e^(−√(v_r/v_s)), slip velocity v_r = |s|·max(v, v_min).
#[inline]
pub fn lugre_ratio(slip: f64, v_mps: f64, v_min: f64, p: &LuGre) -> f64 {
    let s = slip.abs();
    let vr = s * v_mps.max(v_min);
    let g = p.mu_c + (p.mu_s - p.mu_c) * (-(vr / p.v_s_mps).sqrt()).exp();
    let z = p.sigma0_per_m * p.patch_length_m * s / g;
    // 1 − (1 − e^(−z))/z cancels for small z (badly in f32): its series there.
    let shape = if z < 0.1 {
        z * (0.5 - z * (1.0 / 6.0 - z * (1.0 / 24.0 - z * (1.0 / 120.0 - z / 720.0))))
    } else {
        1.0 - (1.0 - (-z).exp()) / z
    };
    slip.signum() * (g * shape + p.sigma2_s_per_m * vr)
}

/// LuGre points searched for the curve's peak on [0, s_limit].
pub const LUGRE_PEAK_POINTS: usize = 16;

/// The largest LuGre ratio on a 16-point grid of (0, s_limit] and its slip:
/// past the peak the curve falls (Stribeck), so traction is capped there.
#[inline]
pub fn lugre_peak(v_mps: f64, v_min: f64, slip_limit: f64, p: &LuGre) -> (f64, f64) {
    let mut best = (0.0f64, 0.0f64);
    for k in 1..=LUGRE_PEAK_POINTS {
        let s = slip_limit * k as f64 / LUGRE_PEAK_POINTS as f64;
        let y = lugre_ratio(s, v_mps, v_min, p);
        if y > best.0 {
            best = (y, s);
        }
    }
    best
}

/// Slip for a LuGre ratio y (|y| ≤ the peak): [`illinois`] on [0, s_peak].
#[inline]
pub fn lugre_slip(y: f64, v_mps: f64, v_min: f64, s_peak: f64, p: &LuGre) -> f64 {
    let a = y.abs();
    y.signum() * illinois(|s| lugre_ratio(s, v_mps, v_min, p) - a, s_peak)
}

/// Slip from wheel and vehicle speed: driving s = (v_w − v)/max(v_w, v_min),
/// braking (wheel slower) s = (v_w − v)/max(v, v_min).
pub fn slip(v_wheel: f64, v: f64, v_min: f64) -> f64 {
    if v_wheel >= v {
        (v_wheel - v) / v_wheel.max(v_min)
    } else {
        (v_wheel - v) / v.max(v_min)
    }
}

/// Wheel circumferential speed for a slip, the inverse of [`slip`] at vehicle speed v.
pub fn wheel_speed_for_slip(slip: f64, v: f64, v_min: f64) -> f64 {
    if slip >= 0.0 {
        let vw = v / (1.0 - slip);
        if vw >= v_min {
            vw
        } else {
            // Below v_min the slip denominator is v_min: s = (v_w − v)/v_min.
            v + slip * v_min
        }
    } else {
        v + slip * v.max(v_min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Tractor;

    const C: SoilCoefficients = SoilCoefficients::MODEL;

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b} (tol {tol})");
    }

    #[test]
    fn mobility_number_rear_tire_static_load_by_hand() {
        // 650/60 R38 at 900 kPa, 19 914.3 N (4060 kg / 2 · 9.81):
        // 900e3·0.677·1.735/19914.3 = 53.0838; (1 + 5·0.1185/0.4062) = 2.458641;
        // (1 + 3·0.677/1.735) = 2.170605; Bn = 53.0838·2.458641/2.170605 = 60.1282.
        let t = Tractor::default().rear_tire;
        close(
            mobility_number(900e3, &t, 4060.0 * 9.81 / 2.0),
            60.1282,
            1e-3,
        );
    }

    #[test]
    fn multipass_cone_index_by_hand() {
        // Bn_f = 10: 1 + 1.8·0.332871 = 1.599168.
        close(multipass_cone_index(1000.0, 10.0, &C), 1599.168, 1e-3);
    }

    #[test]
    fn gross_traction_ratio_by_hand() {
        // Bn = 30, s = 0.1: 0.88·(1 − e^(−2.4))·(1 − e^(−0.7)) + 0.03
        //   = 0.88·0.909282·0.503415 + 0.03 = 0.432816.
        close(gross_traction_ratio(30.0, 0.1, &C), 0.432816, 1e-6);
        close(gross_traction_ratio(30.0, 0.0, &C), 0.03, 1e-12);
        // braking mirror: −0.402816 + 0.03
        close(gross_traction_ratio(30.0, -0.1, &C), -0.372816, 1e-6);
        // Brixius 1987: 0.88·(1 − e^(−3))·(1 − e^(−0.75)) + 0.04 = 0.88·0.950213·0.527633 + 0.04
        let b = SoilCoefficients::BRIXIUS_1987;
        close(gross_traction_ratio(30.0, 0.1, &b), 0.481200, 1e-6);
    }

    #[test]
    fn motion_resistance_ratio_by_hand() {
        // 1.2/25 + 0.5·0.2/5 + 0.03 = 0.048 + 0.02 + 0.03
        close(motion_resistance_ratio(25.0, 0.2, &C), 0.098, 1e-12);
        close(motion_resistance_ratio(25.0, -0.2, &C), 0.098, 1e-12);
        // Brixius 1987: 1/25 + 0.02 + 0.04
        close(
            motion_resistance_ratio(25.0, 0.2, &SoilCoefficients::BRIXIUS_1987),
            0.1,
            1e-12,
        );
    }

    #[test]
    fn slip_inverse_recovers_slip() {
        for &s in &[-0.5, -0.1, -0.01, 0.0, 0.02, 0.15, 0.4, 0.8] {
            let gt = gross_traction_ratio(40.0, s, &C);
            close(slip_for_traction(40.0, gt, &C), s, 1e-12);
        }
    }

    #[test]
    fn magic_formula_slope_is_the_curves_derivative() {
        for m in [MagicFormula::SOFT, MagicFormula::HARD] {
            for s in [0.0f64, 0.01, 0.1, 0.3, 0.55, -0.2] {
                let h = 1e-6;
                // the curve is odd and smooth through 0: a central difference at |s|
                let a = s.abs();
                let fd = (magic_formula_ratio(a + h, m.b, m.c, m.d, m.e)
                    - magic_formula_ratio(a - h, m.b, m.c, m.d, m.e))
                    / (2.0 * h);
                let got = magic_formula_slope(s, m.b, m.c, m.d, m.e);
                assert!(
                    (got - fd).abs() < 1e-6 * fd.abs().max(1.0),
                    "s {s}: {got} vs {fd}"
                );
            }
        }
        // at 0: D·C·B
        let m = MagicFormula::SOFT;
        close(
            magic_formula_slope(0.0, m.b, m.c, m.d, m.e),
            m.d * m.c * m.b,
            1e-12,
        );
    }

    #[test]
    fn magic_formula_by_hand_and_its_inverse() {
        // soft set at s = 0.2: x = 0.86; atan(atan(0.86)) = atan(0.7101) = 0.6175;
        // 0.62·sin(1.6·0.6175) = 0.62·sin(0.98800) = 0.62·0.83505 = 0.51773
        let m = MagicFormula::SOFT;
        close(magic_formula_ratio(0.2, m.b, m.c, m.d, m.e), 0.51773, 1e-4);
        close(
            magic_formula_ratio(-0.2, m.b, m.c, m.d, m.e),
            -0.51773,
            1e-4,
        );
        assert_eq!(magic_formula_ratio(0.0, m.b, m.c, m.d, m.e), 0.0);
        for set in [MagicFormula::SOFT, MagicFormula::HARD] {
            for e in [set.e, 0.5, -1.0] {
                // the inverse holds where the curve rises (config refuses the rest)
                if !magic_formula_is_monotone(&MagicFormula { e, ..set }, 0.6) {
                    assert!(e != set.e, "set {set:?}");
                    continue;
                }
                for &s in &[-0.5, -0.1, 0.0, 0.01, 0.15, 0.4, 0.6] {
                    let y = magic_formula_ratio(s, set.b, set.c, set.d, e);
                    close(magic_formula_slip(y, set.b, set.c, set.d, e, 0.6), s, 1e-9);
                }
            }
        }
        // no NaN anywhere, even beyond the curve's range
        for &y in &[-5.0, -0.7, 0.7, 5.0, f64::MIN_POSITIVE] {
            assert!(magic_formula_slip(y, 4.3, 1.6, 0.62, 1.0, 0.6).is_finite());
            assert!(magic_formula_slip(y, 4.3, 1.6, 0.62, 0.3, 0.6).is_finite());
        }
        assert!(magic_formula_is_monotone(&MagicFormula::SOFT, 0.6));
        assert!(magic_formula_is_monotone(&MagicFormula::HARD, 0.6));
        // C > 2 folds the curve back: not monotone
        let folded = MagicFormula {
            c: 2.5,
            b: 20.0,
            ..MagicFormula::SOFT
        };
        assert!(!magic_formula_is_monotone(&folded, 0.6));
    }

    #[test]
    fn lugre_by_hand_peak_and_inverse() {
        let p = LuGre::default();
        // s = 0.1 at 5 m/s: v_r = 0.5; g = 0.5 + 0.4·e^(−√0.04) = 0.5 + 0.4·0.81873 = 0.82749;
        // z = 40·0.25·0.1/0.82749 = 1.20848; 1 − (1 − e^(−z))/z = 1 − 0.70134/1.20848 = 0.41965;
        // μ = 0.82749·0.41965 + 0.0018·0.5 = 0.34816
        close(lugre_ratio(0.1, 5.0, 0.1, &p), 0.34816, 1e-4);
        close(lugre_ratio(-0.1, 5.0, 0.1, &p), -0.34816, 1e-4);
        // small slip: slope σ₀·L/2 = 5
        close(lugre_ratio(1e-4, 5.0, 0.1, &p) / 1e-4, 5.0, 1e-2);
        let (cap, s_pk) = lugre_peak(5.0, 0.1, 0.6, &p);
        assert!(cap > 0.6 && cap < p.mu_s && s_pk > 0.1, "{cap} at {s_pk}");
        for &s in &[0.0f64, 0.02, 0.1, -0.2] {
            if s.abs() <= s_pk {
                let y = lugre_ratio(s, 5.0, 0.1, &p);
                close(lugre_slip(y, 5.0, 0.1, s_pk, &p), s, 1e-9);
            }
        }
        assert!(lugre_slip(2.0, 5.0, 0.1, s_pk, &p).is_finite());
    }

    #[test]
    fn slip_driving_and_braking_by_hand() {
        close(slip(2.0, 1.8, 0.1), 0.1, 1e-12);
        close(slip(1.8, 2.0, 0.1), -0.1, 1e-12);
        close(slip(0.05, 0.0, 0.1), 0.5, 1e-12); // v_min floor
        close(slip(0.0, 0.05, 0.1), -0.5, 1e-12);
        for &(s, v) in &[
            (0.1, 2.0),
            (-0.1, 2.0),
            (0.3, 0.05),
            (-0.3, 0.05),
            (0.9, 3.0),
        ] {
            close(slip(wheel_speed_for_slip(s, v, 0.1), v, 0.1), s, 1e-12);
        }
    }
}
