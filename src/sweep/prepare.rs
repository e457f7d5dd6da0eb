//! The demand of each cycle made ready for the lane loop (docs/model.md §3,
//! §6): the PTO drive every lane uses, chosen over all cycles, and each
//! cycle's demand per grid point with that drive's electric power. This is
//! where a `cycle::Demand` meets the model; `model` itself knows no cycle.

use crate::cycle::Demand;
use crate::maps::{Library, MachineType};
use crate::model::drivetrain::PtoDrive;
use crate::model::lane::PreparedCycle;
use crate::model::tire::TireCurve;
use crate::params::SimParams;

/// The cycle of `d` for the lane loop: its demand per grid point with the PTO
/// drive's electric power, its time limit and tire model from `sim`.
pub fn prepared_cycle(d: &Demand, pto: &PtoDrive, sim: &SimParams) -> PreparedCycle {
    let mut points: Vec<[f64; 4]> = (0..d.len())
        .map(|k| {
            [
                d.v_target_mps[k],
                d.draft_n[k],
                d.slope_rad[k],
                pto.electric_power_w(d.pto_torque_nm[k], d.pto_speed_rpm[k]),
            ]
        })
        .collect();
    // The lookups need two points; a preprocessed demand has them, a
    // hand-built one may not: its lane then ends at once, not in a panic.
    while points.len() < 2 {
        points.push(
            points
                .last()
                .copied()
                .unwrap_or([sim.v_min_mps, 0.0, 0.0, 0.0]),
        );
    }
    PreparedCycle {
        name: d.name.clone(),
        dx_m: d.dx_m,
        distance_m: d.distance_m(),
        cone_index_pa: d.cone_index_kpa * 1e3,
        time_limit_s: sim.time_limit_factor * d.recorded_duration_s.max(1.0),
        towed_mass_kg: d.towed_mass_kg,
        tire: TireCurve::resolve(
            sim.tire.model_for(&d.name),
            &sim.tire.for_cycle(&d.name),
            sim.slip_limit,
        ),
        points,
    }
}

/// PTO drive used in every lane: both machine types sized for the largest PTO demand
/// over all cycles, the one with less PTO energy over the cycles wins (docs/model.md §3).
pub fn choose_pto<'a>(lib: &'a Library, demands: &[Demand]) -> (MachineType, f64, PtoDrive<'a>) {
    let rated_kw = demands
        .iter()
        .flat_map(|d| {
            d.pto_torque_nm
                .iter()
                .zip(&d.pto_speed_rpm)
                .map(|(t, n)| t * n * std::f64::consts::PI / 30.0 / 1e3)
        })
        .fold(0.0, f64::max);
    let energy = |pto: &PtoDrive| -> f64 {
        demands
            .iter()
            .map(|d| {
                (0..d.len())
                    .map(|k| {
                        pto.electric_power_w(d.pto_torque_nm[k], d.pto_speed_rpm[k]) * d.dx_m
                            / d.v_target_mps[k].max(1e-3)
                    })
                    .sum::<f64>()
            })
            .sum()
    };
    let psm = PtoDrive::new(lib.machine(MachineType::Psm), rated_kw);
    let im = PtoDrive::new(lib.machine(MachineType::Im), rated_kw);
    if energy(&im) < energy(&psm) {
        (MachineType::Im, rated_kw, im)
    } else {
        (MachineType::Psm, rated_kw, psm)
    }
}

/// Mean efficiency of a PTO drive over the cycles: PTO shaft energy over its
/// battery energy, each point weighted by its time at the target speed (as
/// `choose_pto` weighs the energies).
pub fn pto_mean_efficiency(pto: &PtoDrive, demands: &[Demand]) -> f64 {
    let (mut mech, mut el) = (0.0, 0.0);
    for d in demands {
        for k in 0..d.len() {
            let dt = d.dx_m / d.v_target_mps[k].max(1e-3);
            mech += d.pto_torque_nm[k] * d.pto_speed_rpm[k] * std::f64::consts::PI / 30.0 * dt;
            el += pto.electric_power_w(d.pto_torque_nm[k], d.pto_speed_rpm[k]) * dt;
        }
    }
    if el > 0.0 {
        mech / el
    } else {
        f64::NAN
    }
}
