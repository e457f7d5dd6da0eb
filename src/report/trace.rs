//! The columns of a lane's trace (`simulate --trace`, the Python package's
//! `simulate`): each declared once with its name, its CSV precision and its
//! value, so the CSV writer and a caller in memory read the same list.

use super::Cell;
use crate::model::lane::{HybridRecord, StepRecord, Trace};

/// A trace column: its name and its value in a step record.
pub struct TraceColumn {
    pub name: String,
    /// Decimals in the CSV (`None`: written as the cell is).
    pub decimals: Option<usize>,
    value: Value,
}

enum Value {
    Step(fn(&StepRecord) -> f64),
    Unit(usize, fn(&StepRecord, usize) -> f64),
    Hybrid(fn(&HybridRecord) -> f64),
    Gear,
    Mode,
}

type StepColumn = (&'static str, usize, fn(&StepRecord) -> f64);
type UnitColumn = (&'static str, usize, fn(&StepRecord, usize) -> f64);
type HybridColumn = (&'static str, usize, fn(&HybridRecord) -> f64);

const STEP_COLUMNS: [StepColumn; 4] = [
    ("time_s", 3, |r| r.time_s),
    ("distance_m", 3, |r| r.distance_m),
    ("target_speed_kmh", 3, |r| r.v_target_mps * 3.6),
    ("speed_kmh", 3, |r| r.v_mps * 3.6),
];

const SLIP_COLUMNS: [StepColumn; 4] = [
    ("slip_fl", 5, |r| r.slip[0]),
    ("slip_fr", 5, |r| r.slip[1]),
    ("slip_rl", 5, |r| r.slip[2]),
    ("slip_rr", 5, |r| r.slip[3]),
];

/// Repeated per drive unit (`_u0`, `_u1`, …).
const UNIT_COLUMNS: [UnitColumn; 4] = [
    ("motor_speed_rpm", 1, |r, u| r.motor_speed_rpm[u]),
    ("motor_torque_nm", 2, |r, u| r.motor_torque_nm[u]),
    ("eta_chain", 4, |r, u| r.eta_chain[u]),
    ("slip_control_factor", 4, |r, u| r.control[u]),
];

/// A hybrid lane's columns after the battery-electric ones: the traction
/// motor in its own terms, engine, generator, ring and SOC (then the mode).
const HYBRID_COLUMNS: [HybridColumn; 8] = [
    ("traction_motor_speed_rpm", 1, |h| h.motor_speed_rpm),
    ("traction_motor_torque_nm", 2, |h| h.motor_torque_nm),
    ("engine_speed_rpm", 1, |h| h.engine_speed_rpm),
    ("engine_torque_nm", 2, |h| h.engine_torque_nm),
    ("engine_kw", 3, |h| h.engine_kw),
    ("generator_kw", 3, |h| h.generator_kw),
    ("ring_kw", 3, |h| h.ring_kw),
    ("soc", 5, |h| h.soc),
];

/// The supervisor's modes, by `HybridRecord::mode`.
pub const MODES: [&str; 3] = ["battery", "hybrid", "max"];

fn col(name: impl Into<String>, decimals: Option<usize>, value: Value) -> TraceColumn {
    TraceColumn {
        name: name.into(),
        decimals,
        value,
    }
}

/// The columns of a trace of a lane with `n_units` drive units (the hybrid
/// columns when its records are a hybrid's).
pub fn columns(trace: &Trace, n_units: usize) -> Vec<TraceColumn> {
    let mut v: Vec<TraceColumn> = STEP_COLUMNS
        .iter()
        .map(|&(n, d, f)| col(n, Some(d), Value::Step(f)))
        .collect();
    v.push(col("throttle", Some(4), Value::Step(|r| r.throttle)));
    v.push(col("gear", None, Value::Gear));
    v.extend(
        SLIP_COLUMNS
            .iter()
            .map(|&(n, d, f)| col(n, Some(d), Value::Step(f))),
    );
    for u in 0..n_units {
        v.extend(
            UNIT_COLUMNS
                .iter()
                .map(|&(n, d, f)| col(format!("{n}_u{u}"), Some(d), Value::Unit(u, f))),
        );
    }
    v.push(col(
        "battery_power_kw",
        Some(3),
        Value::Step(|r| r.battery_power_kw),
    ));
    if trace.rows.first().is_some_and(|r| r.hybrid.is_some()) {
        v.extend(
            HYBRID_COLUMNS
                .iter()
                .map(|&(n, d, f)| col(n, Some(d), Value::Hybrid(f))),
        );
        v.push(col("mode", None, Value::Mode));
    }
    v
}

impl TraceColumn {
    /// The column's value in a record (a hybrid column of a record without
    /// hybrid values is empty).
    pub fn cell(&self, r: &StepRecord) -> Cell {
        match &self.value {
            Value::Step(f) => Cell::Float(f(r)),
            Value::Unit(u, f) => Cell::Float(f(r, *u)),
            Value::Gear => Cell::Int(i64::from(r.gear)),
            Value::Hybrid(f) => r.hybrid.map_or(Cell::Empty, |h| Cell::Float(f(&h))),
            Value::Mode => r.hybrid.map_or(Cell::Empty, |h| {
                Cell::Text(MODES[usize::from(h.mode.min(2))].to_string())
            }),
        }
    }

    /// The value as the trace CSV writes it.
    pub fn csv(&self, r: &StepRecord) -> String {
        match (self.cell(r), self.decimals) {
            (Cell::Float(x), Some(d)) => format!("{x:.d$}"),
            (c, _) => c.to_csv(),
        }
    }
}

/// The trace as CSV text: a header, then a line per record.
pub fn write_csv(w: &mut dyn std::io::Write, trace: &Trace, n_units: usize) -> std::io::Result<()> {
    let cols = columns(trace, n_units);
    let header: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
    writeln!(w, "{}", header.join(","))?;
    for r in &trace.rows {
        let row: Vec<String> = cols.iter().map(|c| c.csv(r)).collect();
        writeln!(w, "{}", row.join(","))?;
    }
    Ok(())
}
