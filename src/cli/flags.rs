//! Value parsers of the numeric flags: every number finite and in its
//! documented range, refused by clap naming the flag and the value
//! ("invalid value 'NaN' for '--gear-step <GEAR_STEP>': not a finite number;
//! must be in [1, 10]"), before anything is read or written.

use clap::builder::RangedU64ValueParser;
use tractor_sweep::error::fmt_num;

/// A finite f64 in [lo, hi] (`unit` in the message).
fn finite_in(s: &str, lo: f64, hi: f64, unit: &str) -> Result<f64, String> {
    let (lo_s, hi_s) = (fmt_num(lo), fmt_num(hi));
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("not a number; must be in [{lo_s}, {hi_s}]{unit}"))?;
    if !v.is_finite() {
        return Err(format!(
            "not a finite number; must be in [{lo_s}, {hi_s}]{unit}"
        ));
    }
    if !(lo..=hi).contains(&v) {
        return Err(format!("must be in [{lo_s}, {hi_s}]{unit}"));
    }
    Ok(v)
}

/// `--dt`: the range of `sim.dt_s`.
pub fn dt_s(s: &str) -> Result<f64, String> {
    finite_in(s, 1e-5, 0.1, "s")
}

/// `--steps-ms`, `--reference-ms`: the range of `sim.dt_s` in ms.
pub fn step_ms(s: &str) -> Result<f64, String> {
    finite_in(s, 0.01, 100.0, "ms")
}

/// A motor power flag (0: not given), the range of the `[space]` powers.
pub fn power_kw(s: &str) -> Result<f64, String> {
    finite_in(s, 0.0, tractor_sweep::config::MAX_MOTOR_KW, "kW")
}

/// `--gear-step`: i₁/i₂, the range of `space.gear_step`.
pub fn gear_step(s: &str) -> Result<f64, String> {
    finite_in(s, 1.0, 10.0, "")
}

/// `--every-s`: a trace interval.
pub fn every_s(s: &str) -> Result<f64, String> {
    let v = finite_in(s, 0.0, 3600.0, "s")?;
    if v == 0.0 {
        return Err("must be > 0 s (at most 3600)".into());
    }
    Ok(v)
}

/// Seconds into a log or a cycle (`--from`, `--to`, `--seconds`).
pub fn seconds(s: &str) -> Result<f64, String> {
    finite_in(s, 0.0, 1e7, "s")
}

/// `--threads`.
pub fn threads() -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::<usize>::new().range(1..=4096)
}

/// A count of lanes or candidates: at least 1.
pub fn count() -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::<usize>::new().range(1..=u32::MAX as u64)
}

/// `--gears`.
pub fn gears() -> RangedU64ValueParser<u32> {
    RangedU64ValueParser::<u32>::new().range(1..=2)
}

/// `--steps-per-dispatch`: the range of `gpu.steps_per_dispatch`.
pub fn steps_per_dispatch() -> RangedU64ValueParser<u32> {
    RangedU64ValueParser::<u32>::new().range(1..=65_000)
}

/// `--workgroup-size`: the range of `gpu.workgroup_size`.
pub fn workgroup_size() -> RangedU64ValueParser<u32> {
    RangedU64ValueParser::<u32>::new().range(1..=1024)
}

/// `--stale`: a staleness limit, s.
pub fn stale_s(s: &str) -> Result<f64, String> {
    finite_in(s, 0.05, 3600.0, "s")
}

/// `--max-bridge`: the longest gap bridged, s.
pub fn bridge_s(s: &str) -> Result<f64, String> {
    finite_in(s, 0.0, tractor_sweep::cycle::gaps::MAX_BRIDGE_S, "s")
}

/// `to-can --hours`.
pub fn hours(s: &str) -> Result<f64, String> {
    finite_in(s, 0.001, 24.0, "h")
}

/// `from-tum --engine-ref-torque`: the range of `engine_ref_torque_nm`.
pub fn ref_torque_nm(s: &str) -> Result<f64, String> {
    let v = finite_in(s, 0.0, 50_000.0, "N·m")?;
    if v == 0.0 {
        return Err("must be > 0 N·m (at most 50000)".into());
    }
    Ok(v)
}

/// `from-tum --friction-pct`.
pub fn friction_pct(s: &str) -> Result<f64, String> {
    finite_in(s, 0.0, 50.0, "%")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_and_out_of_range_values_are_refused() {
        for s in ["NaN", "nan", "inf", "-inf", "1e300", "x", ""] {
            assert!(power_kw(s).is_err(), "{s}");
            assert!(gear_step(s).is_err(), "{s}");
            assert!(dt_s(s).is_err(), "{s}");
        }
        assert!(dt_s("1e-9").is_err());
        assert_eq!(dt_s("0.02"), Ok(0.02));
        assert_eq!(power_kw("0"), Ok(0.0));
        assert!(power_kw("-1").is_err());
        assert!(every_s("0").is_err());
        assert_eq!(every_s("0.1"), Ok(0.1));
        assert!(gear_step("0.9").unwrap_err().contains("[1, 10]"));
    }
}
