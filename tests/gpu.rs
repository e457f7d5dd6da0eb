//! The GPU kernel against the CPU reference: every WGSL physics function next
//! to its Rust twin on the same inputs, then whole lanes GPU versus CPU within
//! the `check` tolerances. Runs on any adapter, software ones included
//! (`WGPU_BACKEND=gl` for llvmpipe). Without an adapter the tests say loudly
//! that they were skipped; with `CI=true` they fail instead.

use tractor_sweep::batch::LaneBatch;
use tractor_sweep::check::{compare, Tolerances};
use tractor_sweep::cycle::Demand;
use tractor_sweep::gpu::dispatch::{TestFn, TestKernel, TEST_INPUTS, TEST_OUTPUTS};
use tractor_sweep::gpu::{GpuContext, GpuParams};
use tractor_sweep::maps::grid::{EffMap, Grid, MapMeta};
use tractor_sweep::maps::{Library, MachineMaps, MachineType};
use tractor_sweep::model::drivetrain::{self, DriveUnit, Drivetrain, PtoDrive};
use tractor_sweep::model::lane::{PreparedCycle, Vehicle};
use tractor_sweep::model::{driver, tire, vehicle};
use tractor_sweep::params::{
    LuGre, MagicFormula, SimParams, SoilCoefficients, TireModelKind, TireSettings, Tractor,
};
use tractor_sweep::report::CycleInfo;
use tractor_sweep::space::{Candidate, Topology};
use tractor_sweep::sweep::prepare::prepared_cycle;

fn context() -> Option<GpuContext> {
    match GpuContext::new(None, &GpuParams::default()) {
        Ok(c) => {
            eprintln!("GPU tests on {}", c.adapter);
            Some(c)
        }
        Err(e) => {
            if std::env::var("CI").as_deref() == Ok("true") {
                panic!("CI=true and no GPU adapter: {e}");
            }
            // An adapter that exists but cannot build the kernel is a failure, not a skip.
            assert!(
                tractor_sweep::gpu::context::adapters().is_empty(),
                "an adapter is present but unusable: {e}"
            );
            eprintln!("!!!!!!!! GPU TEST SKIPPED: no GPU adapter ({e}) !!!!!!!!");
            None
        }
    }
}

/// A machine whose efficiencies vary over the grid (so the bilinear twin is
/// tested for real) with an envelope of `t_max` up to `base` rpm, constant power above.
fn machine(t: MachineType, grid: Grid, t_max: f64, base_rpm: f64, p_ref_kw: f64) -> MachineMaps {
    let env: Vec<f64> = (0..grid.n_speed)
        .map(|i| {
            let n = grid.speed_rpm(i);
            if n <= base_rpm {
                t_max
            } else {
                t_max * base_rpm / n
            }
        })
        .collect();
    let map = |component: &str, f: &dyn Fn(f64, f64) -> f64| {
        let mut eta = vec![0.0; grid.n_speed * grid.n_torque];
        for j in 0..grid.n_torque {
            for i in 0..grid.n_speed {
                let u = i as f64 / (grid.n_speed - 1) as f64;
                let w = j as f64 / (grid.n_torque - 1) as f64;
                eta[j * grid.n_speed + i] = f(u, w);
            }
        }
        EffMap {
            meta: MapMeta {
                name: format!("{t}_{component}"),
                component: component.into(),
                machine: t,
                reference_power_kw: p_ref_kw,
                base_speed_rpm: base_rpm,
                max_speed_rpm: grid.max_speed_rpm(),
                max_torque_nm: t_max,
                gears: 0,
                generator: "test".into(),
            },
            grid,
            eta,
            torque_max_nm: env.clone(),
        }
    };
    MachineMaps::from_parts(
        map("motor", &|u, w| {
            0.70 + 0.25 * (1.0 - (u - 0.4).powi(2)) * (1.0 - 0.3 * (w - 0.5).powi(2))
        }),
        map("inverter", &|u, w| 0.96 + 0.02 * u - 0.01 * w),
        [
            map("gearbox", &|u, w| 0.975 - 0.01 * u + 0.005 * w),
            map("gearbox", &|u, w| 0.965 - 0.012 * u + 0.004 * w * u),
        ],
    )
}

fn library() -> Library {
    Library {
        psm: machine(
            MachineType::Psm,
            Grid {
                speed_step_rpm: 1000.0,
                torque_step_nm: 30.0,
                n_speed: 16,
                n_torque: 11,
            },
            300.0,
            5000.0,
            157.08,
        ),
        // another grid size and step, so the texture's per-machine grids are tested
        im: machine(
            MachineType::Im,
            Grid {
                speed_step_rpm: 750.0,
                torque_step_nm: 25.0,
                n_speed: 21,
                n_torque: 15,
            },
            350.0,
            4500.0,
            164.9,
        ),
        engine: tractor_sweep::maps::engine::project_engine_map(),
    }
}

/// A field pass: ramp up from 0.1 m/s, hold `v_kmh`, slow down; a PTO load when asked.
fn demand(
    name: &str,
    v_kmh: f64,
    draft_kn: f64,
    distance_m: f64,
    slope: f64,
    pto_nm: f64,
) -> Demand {
    let dx = 0.1;
    let n = (distance_m / dx).round() as usize + 1;
    let v = v_kmh / 3.6;
    let xs = (0..n).map(|k| k as f64 * dx);
    Demand {
        name: name.into(),
        width_m: Some(3.0),
        cone_index_kpa: 900.0,
        time_share: 1.0,
        recorded_duration_s: distance_m / v * 1.5,
        dx_m: dx,
        v_target_mps: xs
            .clone()
            .map(|x| (v * (x / 10.0).min((distance_m - x) / 10.0).clamp(0.0, 1.0)).max(0.1))
            .collect(),
        draft_n: xs
            .clone()
            .map(|x| draft_kn * 1e3 * (1.0 + 0.2 * (x / 7.0).sin()))
            .collect(),
        slope_rad: xs.clone().map(|x| slope * (x / 25.0).cos()).collect(),
        pto_torque_nm: vec![pto_nm; n],
        pto_speed_rpm: vec![540.0; n],
        in_work: vec![true; n],
        towed_mass_kg: 0.0,
    }
}

fn candidate(
    topology: Topology,
    m: MachineType,
    gears: u32,
    p1: f64,
    p2: f64,
    step: f64,
) -> Candidate {
    let ai = topology == Topology::AxleIndividual;
    let cm = topology == Topology::CentralMotor;
    Candidate {
        id: 0,
        topology,
        machine_front: m,
        machine_rear: m,
        gears,
        power_front_kw: if ai { p1 } else { 0.0 },
        power_rear_kw: if ai { p2 } else { 0.0 },
        power_central_kw: if cm { p1 } else { 0.0 },
        power_wheel_kw: if ai || cm { 0.0 } else { p1 },
        gear_step: step,
        power_engine_kw: 0.0,
        power_generator_kw: 0.0,
        battery_kwh: 0.0,
    }
}

struct Fixture {
    lib: Library,
    vehicle: Vehicle,
    sim: SimParams,
}

fn fixture() -> Fixture {
    let sim = SimParams::default();
    Fixture {
        lib: library(),
        vehicle: Vehicle::new(&Tractor::default(), &sim),
        sim,
    }
}

fn kernel(ctx: &GpuContext, f: &Fixture) -> TestKernel {
    ctx.test_kernel(&f.lib, &f.vehicle, &f.sim, &stage_drivetrains(f))
        .unwrap()
}

/// The drivetrains the stage tests index: AI (PSM, 2 gears), CM (IM, 2 gears), 4WID (PSM).
fn stage_drivetrains(f: &Fixture) -> Vec<Drivetrain> {
    [
        candidate(
            Topology::AxleIndividual,
            MachineType::Psm,
            2,
            45.0,
            120.0,
            2.2,
        ),
        candidate(Topology::CentralMotor, MachineType::Im, 2, 130.0, 0.0, 1.8),
        candidate(
            Topology::FourWheelIndividual,
            MachineType::Psm,
            1,
            30.0,
            0.0,
            1.0,
        ),
    ]
    .iter()
    .map(|c| c.drivetrain(&f.lib, &f.vehicle))
    .collect()
}

fn case(args: &[f64]) -> [f32; TEST_INPUTS] {
    let mut c = [0.0f32; TEST_INPUTS];
    for (k, a) in args.iter().enumerate() {
        c[k] = *a as f32;
    }
    c
}

/// The argument as the GPU saw it (rounded to f32), back in f64.
fn r(x: f64) -> f64 {
    f64::from(x as f32)
}

/// Runs `function` on the cases and compares output `k` of each with the CPU
/// values within |gpu − cpu| ≤ abs + rel·|cpu|.
fn pairs(
    ctx: &GpuContext,
    k: &TestKernel,
    function: TestFn,
    cases: &[Vec<f64>],
    cpu: impl Fn(&[f64]) -> Vec<f64>,
    rel: f64,
    abs: f64,
) {
    let input: Vec<[f32; TEST_INPUTS]> = cases.iter().map(|c| case(c)).collect();
    let out: Vec<[f32; TEST_OUTPUTS]> = k.run(ctx, function, &input).unwrap();
    for (c, o) in cases.iter().zip(&out) {
        let args: Vec<f64> = c.iter().map(|&x| r(x)).collect();
        let want = cpu(&args);
        for (i, w) in want.iter().enumerate() {
            let g = f64::from(o[i]);
            assert!(
                (g - w).abs() <= abs + rel * w.abs(),
                "{function:?} output {i} at {c:?}: GPU {g} vs CPU {w} (diff {:e})",
                g - w
            );
        }
    }
}

const SOIL: SoilCoefficients = SoilCoefficients::MODEL;

#[test]
fn tire_functions_match_their_rust_twins() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);
    let t = Tractor::default();
    let rt = t.rear_tire;
    // mobility number: 900 kPa, rear tire, 19 914 N → 60.128 (tire.rs test by hand)
    let cases: Vec<Vec<f64>> = [(900e3, 19914.3), (400e3, 30e3), (1.5e6, 8e3)]
        .iter()
        .map(|&(ci, load)| {
            vec![
                ci,
                rt.width_m,
                rt.diameter_m,
                rt.deflection_m,
                rt.section_height_m,
                load,
            ]
        })
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::MobilityNumber,
        &cases,
        |a| {
            let tire = tractor_sweep::params::Tire {
                width_m: a[1],
                diameter_m: a[2],
                deflection_m: a[3],
                section_height_m: a[4],
                wheel_mass_kg: 0.0,
            };
            vec![tire::mobility_number(a[0], &tire, a[5])]
        },
        2e-6,
        0.0,
    );
    let bns = [3.0, 10.0, 30.0, 60.0, 150.0];
    let slips = [-0.6, -0.1, -1e-3, 0.0, 1e-4, 0.02, 0.15, 0.6];
    let bn_cases: Vec<Vec<f64>> = bns.iter().map(|&b| vec![900e3, b]).collect();
    pairs(
        &ctx,
        &k,
        TestFn::MultipassConeIndex,
        &bn_cases,
        |a| vec![tire::multipass_cone_index(a[0], a[1], &SOIL)],
        2e-6,
        0.0,
    );
    let bn1: Vec<Vec<f64>> = bns.iter().map(|&b| vec![b]).collect();
    pairs(
        &ctx,
        &k,
        TestFn::TractionAmplitude,
        &bn1,
        |a| vec![tire::traction_amplitude(a[0], &SOIL)],
        2e-6,
        1e-7,
    );
    let bs: Vec<Vec<f64>> = bns
        .iter()
        .flat_map(|&b| slips.iter().map(move |&s| vec![b, s]))
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::GrossTractionRatio,
        &bs,
        |a| vec![tire::gross_traction_ratio(a[0], a[1], &SOIL)],
        1e-5,
        1e-7,
    );
    pairs(
        &ctx,
        &k,
        TestFn::MotionResistanceRatio,
        &bs,
        |a| vec![tire::motion_resistance_ratio(a[0], a[1], &SOIL)],
        2e-6,
        0.0,
    );
    // slip for traction: the inverse, at traction ratios strictly inside the curve
    let gts: Vec<Vec<f64>> = bns
        .iter()
        .flat_map(|&b| {
            [-0.5, -0.2, 0.0, 0.03, 0.031, 0.2, 0.5]
                .iter()
                .map(move |&q| vec![b, q * tire::traction_amplitude(b, &SOIL) / 0.88 + 0.0])
        })
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::SlipForTraction,
        &gts,
        |a| vec![tire::slip_for_traction(a[0], a[1], &SOIL)],
        1e-4,
        2e-6,
    );
    let ws: Vec<Vec<f64>> = [
        (0.1, 2.0),
        (-0.1, 2.0),
        (0.3, 0.05),
        (-0.3, 0.05),
        (0.9, 3.0),
        (0.0, 0.0),
    ]
    .iter()
    .map(|&(s, v)| vec![s, v, 0.1])
    .collect();
    pairs(
        &ctx,
        &k,
        TestFn::WheelSpeedForSlip,
        &ws,
        |a| vec![tire::wheel_speed_for_slip(a[0], a[1], a[2])],
        2e-6,
        1e-7,
    );
}

#[test]
fn vehicle_and_driver_functions_match_their_rust_twins() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);
    let t = &f.vehicle.tractor;
    let loads: Vec<Vec<f64>> = [
        (0.0, 0.0, 0.0, 0.0),
        (0.0, 20e3, 0.0, 0.0),
        (0.0997, 15e3, 120.0, 0.7),
        (-0.05, 0.0, 30.0, -1.5),
    ]
    .iter()
    .map(|&(s, d, a, acc)| vec![s, d, a, acc])
    .collect();
    // static loads: 2320 kg·g/2 = 11 379.6 N front, 4060·g/2 = 19 914.3 N rear
    pairs(
        &ctx,
        &k,
        TestFn::TireLoads,
        &loads,
        |a| {
            let (fw_f, fw_r) = vehicle::tire_loads(t, a[0], a[1], a[2], a[3]);
            vec![fw_f, fw_r]
        },
        2e-6,
        1e-3,
    );
    // ½·0.9·1.2·5.6·10² = 302.4 N
    let vs: Vec<Vec<f64>> = [0.0, 1.0, 10.0, 13.9].iter().map(|&v| vec![v]).collect();
    pairs(
        &ctx,
        &k,
        TestFn::DragForce,
        &vs,
        |a| vec![vehicle::drag_force(t, a[0])],
        2e-6,
        0.0,
    );
    let pa: Vec<Vec<f64>> = [(3.0, 2.0, 0.5), (0.1, 2.7, 0.5)]
        .iter()
        .map(|&(a, b, c)| vec![a, b, c])
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::PreviewAcceleration,
        &pa,
        |a| vec![driver::preview_acceleration(a[0], a[1], a[2])],
        2e-6,
        1e-6,
    );
    let ie: Vec<Vec<f64>> = [(0.0, 1.0), (0.9999, 10.0), (-0.9999, -10.0), (0.3, -0.2)]
        .iter()
        .map(|&(i, e)| vec![i, e, 0.5, 0.001, 1.0])
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::IntegrateError,
        &ie,
        |a| vec![driver::integrate_error(a[0], a[1], a[2], a[3], a[4])],
        2e-6,
        1e-9,
    );
    // motoring, saturated, regenerating, friction: (0.5, 0), (1, 0), (−0.5, 0), (−1, −800)
    let th: Vec<Vec<f64>> = [
        (500.0, 1000.0, 1200.0),
        (5000.0, 1000.0, 1200.0),
        (-600.0, 1000.0, 1200.0),
        (-2000.0, 1000.0, 1200.0),
        (10.0, 0.0, 0.0),
    ]
    .iter()
    .map(|&(a, b, c)| vec![a, b, c])
    .collect();
    pairs(
        &ctx,
        &k,
        TestFn::Throttle,
        &th,
        |a| {
            let (p, fr) = driver::throttle(a[0], a[1], a[2]);
            vec![p, fr]
        },
        2e-6,
        1e-6,
    );
}

#[test]
fn grid_and_bilinear_lookup_match_at_and_between_grid_points() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);
    // grid_cell: 2.5 steps → (2, 0.5); clamped below 0 and above n − 1
    let gc: Vec<Vec<f64>> = [
        (250.0, 100.0, 5.0),
        (-3.0, 100.0, 5.0),
        (400.0, 100.0, 5.0),
        (1e6, 100.0, 5.0),
        (0.1, 0.1, 1001.0),
    ]
    .iter()
    .map(|&(x, s, n)| vec![x, s, n])
    .collect();
    pairs(
        &ctx,
        &k,
        TestFn::GridCell,
        &gc,
        |a| {
            let (i, w) = tractor_sweep::maps::grid::grid_cell(a[0], a[1], a[2] as usize);
            vec![i as f64, w]
        },
        1e-6,
        1e-6,
    );
    for t in MachineType::ALL {
        let m = f.lib.machine(t);
        let g = m.motor.grid;
        let mut cases = Vec::new();
        // at grid points, between them, at the corners and beyond the grid
        for &(u, w) in &[
            (0.0, 0.0),
            (1.0, 1.0),
            (3.0, 2.0),
            (0.5, 0.5),
            (2.25, 7.75),
            (14.9, 9.1),
            (19.99, 13.5),
            (40.0, 30.0),
            (-1.0, -2.0),
        ] {
            for layer in 0..4 {
                cases.push(vec![
                    t.index() as f64,
                    layer as f64,
                    u * g.speed_step_rpm,
                    w * g.torque_step_nm,
                ]);
            }
        }
        let maps = [&m.motor, &m.inverter, &m.gearbox[0], &m.gearbox[1]];
        pairs(
            &ctx,
            &k,
            TestFn::Bilinear,
            &cases,
            |a| {
                let map = maps[a[1] as usize];
                let c = map.grid.cell(a[2], a[3]);
                vec![map.bilinear(c), c.i as f64, c.j as f64, c.a, c.b]
            },
            1e-6,
            1e-6,
        );
        let env: Vec<Vec<f64>> = [0.0, 2500.0, 4500.0, 7300.0, 15000.0, 40000.0]
            .iter()
            .map(|&n| vec![t.index() as f64, n])
            .collect();
        pairs(
            &ctx,
            &k,
            TestFn::EnvelopeTorqueMax,
            &env,
            |a| vec![m.motor.torque_max(a[1])],
            2e-6,
            1e-4,
        );
    }
}

#[test]
fn drivetrain_functions_match_their_rust_twins() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);
    let t = &f.vehicle.tractor;
    for mt in MachineType::ALL {
        let maps = f.lib.machine(mt);
        for (gears, step) in [(1, 1.0), (2, 2.3)] {
            let d = DriveUnit::axle_motor(
                mt,
                maps,
                87.5,
                gears,
                step,
                0.7885,
                t.eta_diff * t.eta_final_drive,
                0,
                t,
            );
            let mut cases = Vec::new();
            for &n in &[0.0, 1234.0, 4999.0, 9100.0, -700.0, 14000.0] {
                // not p = ±1: at the envelope the f32 and f64 clamp flags differ by rounding alone
                for &p in &[0.0, 0.3, -0.7, 0.999, 1.5] {
                    let tq = p * d.torque_max(maps, n);
                    cases.push(vec![
                        mt.index() as f64,
                        d.gearbox as u32 as f64,
                        d.k,
                        d.eta_fixed,
                        n,
                        tq,
                    ]);
                }
            }
            pairs(
                &ctx,
                &k,
                TestFn::ChainEfficiency,
                &cases,
                |a| {
                    let dd = DriveUnit {
                        k: a[2],
                        eta_fixed: a[3],
                        ..d
                    };
                    let (eta, clamped) = dd.chain_efficiency(maps, a[4], a[5]);
                    vec![
                        eta.chain(),
                        f64::from(u8::from(clamped)),
                        dd.torque_max(maps, a[4]),
                        eta.electric,
                        eta.mechanical,
                    ]
                },
                1e-5,
                1e-5,
            );
            pairs(
                &ctx,
                &k,
                TestFn::MechanicalEfficiencyAt,
                &cases,
                |a| {
                    let dd = DriveUnit {
                        k: a[2],
                        eta_fixed: a[3],
                        ..d
                    };
                    let sp = drivetrain::at_speed(maps, a[4]);
                    vec![dd.mechanical_efficiency_at(maps, &sp, a[5])]
                },
                1e-5,
                1e-5,
            );
        }
    }
    let wt: Vec<Vec<f64>> = [(100.0, 20.0, 0.8), (-100.0, 20.0, 0.8), (50.0, 90.0, 0.0)]
        .iter()
        .map(|&(a, b, c)| vec![a, b, c])
        .collect();
    // 100·20·0.8 = 1600; −100·20/0.8 = −2500
    pairs(
        &ctx,
        &k,
        TestFn::WheelTorque,
        &wt,
        |a| vec![drivetrain::wheel_torque(a[0], a[1], a[2])],
        2e-6,
        1e-6,
    );
    // 100 N·m at 200 rad/s, η_el 0.8: 25 kW motoring, −16 kW generating; 0 at standstill
    let bp: Vec<Vec<f64>> = [(100.0, 200.0, 0.8), (-100.0, 200.0, 0.8), (100.0, 0.0, 0.0)]
        .iter()
        .map(|&(a, b, c)| vec![a, b, c])
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::BatteryPower,
        &bp,
        |a| vec![drivetrain::battery_power(a[0], a[1], a[2])],
        2e-6,
        1e-3,
    );
    let vs = 15.0 / 3.6;
    let gs: Vec<Vec<f64>> = [(vs - 1e-3, 2.0), (vs + 1e-3, 2.0), (20.0, 1.0)]
        .iter()
        .map(|&(v, g)| vec![v, vs, g])
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::GearForSpeed,
        &gs,
        |a| vec![drivetrain::gear_for_speed(a[0], a[1], a[2] as u32) as f64],
        0.0,
        0.0,
    );
    // at v_max in top gear 15 000 rpm
    let ms: Vec<Vec<f64>> = [(50.0 / 3.6, 0.7885, 89.177), (1.0, 0.6327, 100.0)]
        .iter()
        .map(|&(v, rr, i)| vec![v, rr, i])
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::MotorSpeedRpm,
        &ms,
        |a| vec![drivetrain::motor_speed_rpm(a[0], a[1], a[2])],
        2e-6,
        0.0,
    );
}

#[test]
fn axle_and_group_slip_match_their_rust_twins() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);
    // traction control caps at slip_limit; braking mirror; tiny forces
    let shape = 1.0 - (-SOIL.gt_c * 0.6f64).exp();
    let amp = |bn: f64| tire::traction_amplitude(bn, &SOIL);
    let ax: Vec<Vec<f64>> = [
        (8e3, 24e3, 30.0),
        (30e3, 24e3, 30.0),
        (-9e3, 24e3, 30.0),
        (1.0, 30e3, 80.0),
        (720.0, 24e3, 30.0),
    ]
    .iter()
    .map(|&(fz, l, bn)| vec![fz, l, amp(bn), shape])
    .collect();
    pairs(
        &ctx,
        &k,
        TestFn::AxleSlip,
        &ax,
        |a| {
            let (s, gt) = tire::axle_slip(a[0], a[1], a[2], a[3], &SOIL);
            vec![s, gt]
        },
        1e-4,
        1e-5,
    );
    let sa: Vec<Vec<f64>> = [(30.0, 0.2), (30.0, -0.2), (80.0, 0.03), (5.0, 0.1)]
        .iter()
        .map(|&(bn, gt)| vec![amp(bn), gt])
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::SlipForTractionAmplitude,
        &sa,
        |a| vec![tire::slip_for_traction_amplitude(a[0], a[1], &SOIL)],
        1e-4,
        2e-6,
    );
    // both axles of a central motor: driving, saturated at the slip limit,
    // braking, at the rolling offset
    let gs: Vec<Vec<f64>> = [15e3, 60e3, -12e3, 1860.0]
        .iter()
        .map(|&fz| {
            let (lf, lr) = (11e3, 20e3);
            vec![
                fz,
                2.0 * (lf + lr),
                2.0 * (lf * amp(25.0) + lr * amp(35.0)),
                shape,
            ]
        })
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::GroupSlip,
        &gs,
        |a| {
            let (s, y) = tire::group_slip(a[0], a[1], a[2], a[3], &SOIL);
            vec![s, y]
        },
        2e-4,
        1e-5,
    );
}

/// Inputs of a stage case: drivetrain index and stage inputs in 0..4, demand
/// [v_target, v_preview, draft, slope] in 4..8, state [v, accel, integral,
/// f_roll, group speed] in 8..13, and 13 one more input.
#[allow(clippy::too_many_arguments)]
fn stage_case(head: [f64; 4], demand: [f64; 4], state: [f64; 5], extra: f64) -> Vec<f64> {
    let mut v: Vec<f64> = head.to_vec();
    v.extend(demand);
    v.extend(state);
    v.push(extra);
    v
}

mod stage {
    use tractor_sweep::model::lane::step::DemandAt;
    use tractor_sweep::model::lane::LaneState;
    use tractor_sweep::model::vehicle::drag_force;
    use tractor_sweep::params::{Tractor, G};

    pub fn state(a: &[f64]) -> LaneState {
        let mut st = LaneState::initial(a[8]);
        st.accel_mps2 = a[9];
        st.integral = a[10];
        st.f_roll_n = a[11];
        st.group_speed_mps = [a[12]; 4];
        st
    }

    pub fn demand(a: &[f64], t: &Tractor, v: f64) -> DemandAt {
        let (s, c) = a[7].sin_cos();
        DemandAt {
            v_target_mps: a[4],
            v_preview_mps: a[5],
            draft_n: a[6],
            pto_w: 0.0,
            sin_slope: s,
            cos_slope: c,
            f_air_n: drag_force(t, v),
            f_slope_n: t.mass_kg * G * s,
        }
    }
}

/// The group-speed update of `vehicle` and the slips per newton its gain uses.
#[test]
fn group_speed_update_matches_its_rust_twin() {
    use tractor_sweep::model::lane::step;
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);
    let v_min = f.sim.v_min_mps;
    // (x, v_w, slip, v, gain, release): explicit, Newton, a positive gain
    // (ignored), the cap's release, braking and below v_min
    let ng: Vec<Vec<f64>> = [
        (3.0, 5.0, 0.4, 3.0, 0.0, 3e38),
        (3.0, 5.0, 0.4, 3.0, -2.5, 3e38),
        (3.0, 5.0, 0.4, 3.0, 0.7, 3e38),
        (3.0, 7.5, 0.6, 3.0, 0.0, 0.8),
        (4.0, 3.8, -0.05, 4.0, -0.1, 3e38),
        (0.05, 0.06, 0.3, 0.04, -0.4, 3e38),
    ]
    .iter()
    .map(|&(x, vw, s, v, g, rel)| vec![x, vw, s, v, v_min, g, rel])
    .collect();
    pairs(
        &ctx,
        &k,
        TestFn::NextGroupSpeed,
        &ng,
        |a| {
            let d = step::wheel_speed_per_slip(a[2], a[3], a[4]);
            vec![step::next_group_speed(a[0], a[1], d * a[5], a[6]), d]
        },
        1e-6,
        1e-6,
    );
    // (y, Σ load·amplitude, shape limit, ratio cap, load, dy/ds)
    let sp: Vec<Vec<f64>> = [
        (0.5, 40e3, 0.98, 0.6, 50e3, 2.0),
        (-0.3, 40e3, 0.98, 0.6, 50e3, 0.5),
        (0.98, 40e3, 0.98, 0.6, 50e3, 2.0),
        (0.6, 40e3, 0.98, 0.6, 50e3, 2.0),
        (0.2, 40e3, 0.98, 0.6, 50e3, -0.1),
    ]
    .iter()
    .map(|&(y, w, sl, cap, l, dy)| vec![y, w, sl, cap, l, dy])
    .collect();
    pairs(
        &ctx,
        &k,
        TestFn::SlipPerN,
        &sp,
        |a| {
            vec![
                step::brixius_slip_per_n(a[0], a[1], a[2], &SOIL),
                step::ratio_slip_per_n(a[0], a[3], a[4], a[5]),
            ]
        },
        1e-5,
        1e-14,
    );
}

/// The lane stages of step.rs next to their WGSL twins, on AI, CM and 4WID
/// drivetrains, with each tire model.
#[test]
fn lane_stages_match_their_rust_twins() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);
    for model in [
        TireModelKind::Brixius,
        TireModelKind::MagicFormula,
        TireModelKind::Lugre,
    ] {
        lane_stages_with(&ctx, &k, &f, model);
    }
}

fn lane_stages_with(ctx: &GpuContext, k: &TestKernel, f: &Fixture, model: TireModelKind) {
    use tractor_sweep::model::lane::step::{self, LaneConstants, UnitLimit, UnitTorque};
    let (ctx, k) = (ctx, k);
    let trains = stage_drivetrains(f);
    let d = demand("stage", 9.9, 17.0, 60.0, 0.0, 0.0);
    let pto = PtoDrive::new(&f.lib.psm, 30.0);
    let mut cycle = prepared_cycle(&d, &pto, &f.sim);
    // the WGSL side builds the same curves (test_tire_curve)
    cycle.tire = tire::TireCurve::resolve(model, &TireSettings::default(), f.sim.slip_limit);
    let tire_id = f64::from(cycle.tire.id());
    let t = f.vehicle.tractor.clone();
    // (v, accel, integral, f_roll, group speed) and (v_target, v_preview, draft, slope)
    let states = [
        [2.75, 0.0, 0.0, 1500.0, 2.9],
        [0.3, 0.4, 0.05, 800.0, 0.45],
        [7.5, -0.6, -0.1, 2500.0, 7.4],
        [5.0, 0.1, 0.3, 0.0, 5.6],
    ];
    let demands = [
        [2.75, 2.8, 17e3, 0.0],
        [0.5, 1.0, 9e3, 0.05],
        [7.0, 6.0, 1e3, -0.02],
        [5.5, 5.5, 25e3, 0.0],
    ];
    let cases = |head: &dyn Fn(usize) -> [f64; 4], extra: f64| -> Vec<Vec<f64>> {
        let mut v = Vec::new();
        for (i, (st, dm)) in states.iter().zip(&demands).enumerate() {
            let mut c = stage_case(head(i), *dm, *st, extra);
            c.push(tire_id);
            v.push(c);
        }
        v
    };
    // wheel loads: CI 900 kPa, with and without a trailer
    let wl_cases = cases(
        &|i| [900e3, if i % 2 == 0 { 0.0 } else { 10_600.0 }, 0.0, 0.0],
        0.0,
    );
    pairs(
        ctx,
        k,
        TestFn::WheelLoads,
        &wl_cases,
        |a| {
            let mut c = cycle.clone();
            c.towed_mass_kg = a[1];
            let kc = LaneConstants::new(&trains[0], &c, &f.vehicle, &f.sim);
            let st = stage::state(a);
            let wl = step::wheel_loads(&kc, &stage::demand(a, &t, st.v_mps), &st, a[0]);
            vec![
                wl.load_n[0],
                wl.load_n[2],
                wl.bn[0],
                wl.bn[2],
                wl.amplitude[0],
                wl.amplitude[2],
                wl.ratio_cap,
                wl.slip_cap,
            ]
        },
        2e-5,
        1e-3,
    );
    for (ti, train) in trains.iter().enumerate() {
        let kc = LaneConstants::new(train, &cycle, &f.vehicle, &f.sim);
        let ul: Vec<Vec<f64>> = (0..train.n_units)
            .flat_map(|u| cases(&|_| [ti as f64, u as f64, 0.0, 0.0], 0.0))
            .collect();
        pairs(
            ctx,
            k,
            TestFn::UnitLimit,
            &ul,
            |a| {
                let st = stage::state(a);
                let l = step::unit_limits::<0, 0>(train, &kc, &f.lib, &st)[a[1] as usize];
                vec![
                    l.speed_rpm,
                    l.torque_max_nm,
                    l.ratio,
                    l.gear as f64,
                    l.torque_gain,
                ]
            },
            2e-5,
            1e-3,
        );
        let m_move = f.vehicle.mass_eff_kg;
        let dr = cases(&|_| [ti as f64, 0.0, m_move, 0.0], 0.0);
        pairs(
            ctx,
            k,
            TestFn::Driver,
            &dr,
            |a| {
                let mut st = stage::state(a);
                let lim: [UnitLimit; 4] = step::unit_limits::<0, 0>(train, &kc, &f.lib, &st);
                let dm = stage::demand(a, &t, st.v_mps);
                let (p, fr) = step::driver::<0, 0>(train, &kc, &f.lib, &lim, &dm, 0.0, &mut st);
                vec![p, fr, st.integral]
            },
            2e-4,
            1e-2,
        );
        // tires at several throttles, with and without friction braking
        let tr: Vec<Vec<f64>> = [(0.3, 0.0), (1.0, 0.0), (-0.5, 0.0), (-1.0, -6e3)]
            .iter()
            .flat_map(|&(p, fr)| cases(&|_| [ti as f64, 900e3, p, fr], 0.0))
            .collect();
        let tires_case = |a: &[f64]| {
            let st = stage::state(a);
            let dm = stage::demand(a, &t, st.v_mps);
            let wl = step::wheel_loads(&kc, &dm, &st, a[1]);
            let lim = step::unit_limits::<0, 0>(train, &kc, &f.lib, &st);
            let mut cmd = [UnitTorque::default(); 4];
            for (u, unit) in train.units().iter().enumerate() {
                let tc = a[2] * lim[u].torque_max_nm;
                let (eta, _) =
                    unit.chain_efficiency_at(f.lib.machine(unit.machine), &lim[u].sp, tc);
                let tw = drivetrain::wheel_torque(tc, lim[u].ratio, eta.mechanical);
                cmd[u] = UnitTorque {
                    torque_nm: tc,
                    eta,
                    wheel_torque_nm: tw,
                    force_slope: tw * kc.inv_radius[u] * lim[u].torque_gain,
                };
            }
            step::throttle_relief::<0, 0>(train, &kc, a[2], &mut cmd);
            let out = step::tires::<0, 0>(train, &kc, &wl, &mut cmd, a[3], st.v_mps);
            (out, cmd)
        };
        pairs(
            ctx,
            k,
            TestFn::Tires,
            &tr,
            |a| {
                let (out, cmd) = tires_case(a);
                let mut v = out.wheel_slip.to_vec();
                v.extend([
                    out.gross_n,
                    out.friction_n,
                    cmd[0].torque_nm,
                    cmd[1].torque_nm,
                ]);
                v
            },
            5e-4,
            2e-2,
        );
        // the slope of the step's wheel-speed map (the group-speed update's gain)
        let gains_seen = std::cell::Cell::new(0);
        pairs(
            ctx,
            k,
            TestFn::TireGains,
            &tr,
            |a| {
                let (out, cmd) = tires_case(a);
                gains_seen
                    .set(gains_seen.get() + out.slip_gain.iter().filter(|g| **g != 0.0).count());
                let mut v = out.slip_gain.to_vec();
                v.extend([
                    out.release_dx[0].min(1e30),
                    out.release_dx[1].min(1e30),
                    cmd[0].force_slope,
                    cmd[1].force_slope,
                ]);
                v
            },
            // a gain only sizes a Newton step; the Magic Formula and LuGre slopes
            // are f32 differences of the curve over 1e-3 of slip
            1e-2,
            1e-5,
        );
        assert!(gains_seen.get() > 0, "no stage case above base speed");
        // the vehicle equation at a given gross force and slip
        let ve: Vec<Vec<f64>> = [(20e3, 0.08), (3e3, 0.01), (-4e3, -0.05)]
            .iter()
            .flat_map(|&(fg, s)| cases(&|_| [ti as f64, 900e3, fg, s], 1.0 / f.vehicle.mass_eff_kg))
            .collect();
        pairs(
            ctx,
            k,
            TestFn::Vehicle,
            &ve,
            |a| {
                let mut st = stage::state(a);
                let dm = stage::demand(a, &t, st.v_mps);
                let wl = step::wheel_loads(&kc, &dm, &st, a[1]);
                let tr = step::TireForces {
                    group_slip: [a[3]; 4],
                    wheel_slip: [a[3]; 4],
                    gross_n: a[2],
                    ..Default::default()
                };
                let v_new = step::vehicle::<0, 0>(train, &kc, &wl, &dm, &tr, &mut st);
                vec![v_new, st.accel_mps2, st.f_roll_n, st.group_speed_mps[0]]
            },
            2e-5,
            1e-3,
        );
    }
}

/// The slip controller on both backends: above the band it lowers a unit's
/// factor by down_per_s·dt, below it restores by up_per_s·dt, inside it holds.
#[test]
fn slip_control_matches_its_rust_twin() {
    use tractor_sweep::model::lane::step::{self, LaneConstants};
    use tractor_sweep::model::lane::LaneState;
    let Some(ctx) = context() else { return };
    let mut f = fixture();
    f.sim.slip_control.enabled = true;
    let k = kernel(&ctx, &f);
    let trains = stage_drivetrains(&f);
    let d = demand("stage", 9.9, 17.0, 60.0, 0.0, 0.0);
    let cycle = prepared_cycle(&d, &PtoDrive::new(&f.lib.psm, 30.0), &f.sim);
    let kc = LaneConstants::new(&trains[2], &cycle, &f.vehicle, &f.sim);
    let cases: Vec<Vec<f64>> = [
        (0.3, 1.0),
        (0.3, 0.2),
        (0.15, 0.7),
        (0.05, 0.7),
        (0.05, 0.995),
        (-0.4, 0.9),
    ]
    .iter()
    .map(|&(s, fac)| vec![2.0, s, fac])
    .collect();
    pairs(
        &ctx,
        &k,
        TestFn::SlipControl,
        &cases,
        |a| {
            let mut st = LaneState::initial(1.0);
            st.group_slip = [a[1]; 4];
            st.control = [a[2]; 4];
            step::slip_control::<0, 0>(&trains[2], &kc, &mut st);
            vec![st.control[0], st.control[1]]
        },
        1e-6,
        1e-6,
    );
}

#[test]
fn compensated_sums_do_not_drift_on_the_device() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);
    // 60 000 additions of 0.001 (llvmpipe stops loops at 65 535 iterations):
    // 60 in f64 (within 6e-5·0.001 of f32 0.001); plain f32 drifts by ~4e-4,
    // Kahan stays within an ulp, if the compiler kept the compensation.
    let out = k
        .run(&ctx, TestFn::KahanAdd, &[case(&[0.001, 6e4])])
        .unwrap();
    let (kahan, plain) = (f64::from(out[0][0]), f64::from(out[0][1]));
    let exact = 6e4 * f64::from(0.001f32);
    assert!(
        (kahan - exact).abs() < 1e-5,
        "Kahan sum {kahan}, plain {plain}, exact {exact}"
    );
    assert!(
        (plain - exact).abs() > 1e-3,
        "plain sum {plain} should drift from {exact}"
    );
    let s = k
        .run(
            &ctx,
            TestFn::Signum,
            &[case(&[0.0]), case(&[-2.0]), case(&[3.0])],
        )
        .unwrap();
    assert_eq!(
        [s[0][0], s[1][0], s[2][0]],
        [1.0, -1.0, 1.0],
        "f64::signum semantics"
    );
}

/// Candidates of every topology × machine × gear count, strong and undersized.
fn candidates() -> Vec<Candidate> {
    let mut v = Vec::new();
    for m in MachineType::ALL {
        v.push(candidate(Topology::AxleIndividual, m, 1, 60.0, 100.0, 1.0));
        v.push(candidate(Topology::AxleIndividual, m, 2, 45.0, 120.0, 2.2));
        v.push(candidate(Topology::CentralMotor, m, 1, 150.0, 0.0, 1.0));
        v.push(candidate(Topology::CentralMotor, m, 2, 130.0, 0.0, 1.8));
    }
    v.push(candidate(
        Topology::AxleIndividual,
        MachineType::Psm,
        1,
        30.0,
        50.0,
        1.0,
    ));
    v.push(candidate(
        Topology::CentralMotor,
        MachineType::Im,
        2,
        70.0,
        0.0,
        3.0,
    ));
    for m in MachineType::ALL {
        v.push(candidate(
            Topology::FourWheelIndividual,
            m,
            1,
            35.0,
            0.0,
            1.0,
        ));
    }
    v.push(candidate(
        Topology::FourWheelIndividual,
        MachineType::Psm,
        1,
        15.0,
        0.0,
        1.0,
    ));
    for (i, c) in v.iter_mut().enumerate() {
        c.id = i;
    }
    v
}

#[test]
fn gpu_lanes_match_the_cpu_within_the_check_tolerances() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let demands = [
        demand("tillage", 9.9, 17.0, 60.0, 0.0, 0.0),
        demand("hill", 7.0, 8.0, 40.0, 0.08, 300.0),
        demand("transport", 25.0, 1.0, 120.0, 0.02, 0.0),
    ];
    let pto = PtoDrive::new(&f.lib.psm, 30.0);
    let cycles: Vec<PreparedCycle> = demands
        .iter()
        .map(|d| prepared_cycle(d, &pto, &f.sim))
        .collect();
    let cands = candidates();
    let job = LaneBatch {
        candidates: &cands,
        cycles: &cycles,
        lib: &f.lib,
        vehicle: f.vehicle.clone(),
        sim: f.sim.clone(),
    };
    let lanes: Vec<usize> = (0..job.n_lanes()).collect();
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let gpu = ctx
        .run_lanes(&job, &lanes, &|n| {
            finished.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
        })
        .unwrap();
    assert_eq!(
        finished.into_inner(),
        lanes.len(),
        "progress counts every lane"
    );
    let cpu = job.run_cpu(&lanes, &|_| {});
    let infos: Vec<CycleInfo> = demands.iter().map(CycleInfo::from_demand).collect();
    let report = compare(&job, &lanes, &cpu, &gpu, &infos, &Tolerances::default());
    eprintln!("{report}");
    assert!(report.passed(), "{report}");
    assert!(report.pareto.is_some_and(|p| p.2), "{report}");
    // the comparison can fail: a lane with half the energy is reported
    let mut bad = gpu.clone();
    bad[3].energy_kwh *= 0.5;
    bad[3].traction_kwh *= 0.5;
    let r = compare(&job, &lanes, &cpu, &bad, &infos, &Tolerances::default());
    assert!(!r.passed());
    assert!(r.to_string().contains("lane 3"), "{r}");
}

#[test]
fn lanes_run_in_several_batches_and_dispatches_give_the_same_metrics() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let d = demand("short", 9.9, 12.0, 25.0, 0.0, 0.0);
    let pto = PtoDrive::new(&f.lib.psm, 10.0);
    let cycles = vec![prepared_cycle(&d, &pto, &f.sim)];
    let cands = candidates();
    let job = LaneBatch {
        candidates: &cands,
        cycles: &cycles,
        lib: &f.lib,
        vehicle: f.vehicle.clone(),
        sim: f.sim.clone(),
    };
    let lanes: Vec<usize> = (0..job.n_lanes()).rev().collect();
    let one = ctx.run_lanes(&job, &lanes, &|_| {}).unwrap();
    // three lanes per batch, 700 steps per dispatch, workgroups of 8
    let small = GpuParams {
        steps_per_dispatch: 700,
        workgroup_size: 8,
        max_batch_lanes: 3,
        dispatches_per_check: 2,
    };
    let ctx2 = GpuContext::new(Some(&ctx.adapter.name), &small).unwrap();
    let many = ctx2.run_lanes(&job, &lanes, &|_| {}).unwrap();
    assert_eq!(one.len(), lanes.len());
    for (a, b) in one.iter().zip(&many) {
        assert_eq!(a, b, "batching and dispatch size must not change a lane");
    }
    // results come back in the order asked: lane 0 (last here) is the first candidate
    let cpu = job.run_cpu(&lanes, &|_| {});
    for (g, c) in one.iter().zip(&cpu) {
        assert!((g.energy_kwh - c.energy_kwh).abs() <= 5e-3 * c.energy_kwh.abs() + 1e-6);
    }
    assert!(ctx.run_lanes(&job, &[job.n_lanes()], &|_| {}).is_err());
}

/// The Magic Formula and LuGre curves and their inverses on both backends: the
/// soft and hard sets, an E ≠ 1 set (bisection), LuGre at walking and road speed.
#[test]
fn tire_curve_functions_match_their_rust_twins() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);
    let sets = [
        MagicFormula::SOFT,
        MagicFormula::HARD,
        MagicFormula {
            e: 0.4,
            ..MagicFormula::SOFT
        },
    ];
    let slips = [-0.5, -0.08, 0.0, 0.004, 0.05, 0.2, 0.45, 0.6];
    let mut ratio = Vec::new();
    let mut inverse = Vec::new();
    for m in &sets {
        for &s in &slips {
            ratio.push(vec![s, m.b, m.c, m.d, m.e]);
            let y = tire::magic_formula_ratio(s, m.b, m.c, m.d, m.e);
            inverse.push(vec![y, m.b, m.c, m.d, m.e, 0.6]);
        }
        // beyond the curve's range: clamped to the slip limit, never NaN
        inverse.push(vec![1.5, m.b, m.c, m.d, m.e, 0.6]);
    }
    pairs(
        &ctx,
        &k,
        TestFn::MagicFormulaRatio,
        &ratio,
        |a| {
            vec![
                tire::magic_formula_ratio(a[0], a[1], a[2], a[3], a[4]),
                tire::magic_formula_slope(a[0], a[1], a[2], a[3], a[4]),
            ]
        },
        1e-5,
        1e-5,
    );
    // f32 inverse: the slip of a steep curve near zero is ill-conditioned
    pairs(
        &ctx,
        &k,
        TestFn::MagicFormulaSlip,
        &inverse,
        |a| vec![tire::magic_formula_slip(a[0], a[1], a[2], a[3], a[4], a[5])],
        2e-3,
        2e-4,
    );
    let p = LuGre::default();
    let coeffs = [
        p.mu_c,
        p.mu_s,
        p.v_s_mps,
        p.sigma0_per_m,
        p.sigma2_s_per_m,
        p.patch_length_m,
        p.rolling_resistance,
    ];
    let with = |head: [f64; 4]| {
        let mut v = head.to_vec();
        v.extend([0.0; 4]);
        v.extend(coeffs);
        v
    };
    let lp = |a: &[f64]| LuGre {
        mu_c: a[8],
        mu_s: a[9],
        v_s_mps: a[10],
        sigma0_per_m: a[11],
        sigma2_s_per_m: a[12],
        patch_length_m: a[13],
        rolling_resistance: a[14],
    };
    let mut lr = Vec::new();
    let mut ls = Vec::new();
    let mut lk = Vec::new();
    for &v in &[0.05, 1.9, 8.0, 14.0] {
        lk.push(with([v, 0.1, 0.6, 0.0]));
        let (_, s_pk) = tire::lugre_peak(v, 0.1, 0.6, &p);
        for &s in &slips {
            lr.push(with([s, v, 0.1, 0.0]));
            if s.abs() <= s_pk {
                let y = tire::lugre_ratio(s, v, 0.1, &p);
                ls.push(with([y, v, 0.1, s_pk]));
            }
        }
    }
    pairs(
        &ctx,
        &k,
        TestFn::LugreRatio,
        &lr,
        |a| vec![tire::lugre_ratio(a[0], a[1], a[2], &lp(a))],
        1e-4,
        1e-6,
    );
    pairs(
        &ctx,
        &k,
        TestFn::LugrePeak,
        &lk,
        |a| {
            let (y, s) = tire::lugre_peak(a[0], a[1], a[2], &lp(a));
            vec![y, s]
        },
        1e-4,
        1e-6,
    );
    pairs(
        &ctx,
        &k,
        TestFn::LugreSlip,
        &ls,
        |a| vec![tire::lugre_slip(a[0], a[1], a[2], a[3], &lp(a))],
        2e-3,
        2e-4,
    );
}

/// Lanes with an iterative tire inverse (LuGre; a Magic Formula with E ≠ 1) run
/// to the end on the device and agree with the CPU: llvmpipe caps the loop
/// iterations of an invocation, inner loops included, and cut such lanes
/// short at the default steps per dispatch before their dispatches were shortened.
#[test]
fn lanes_with_iterative_tire_curves_finish_and_match_the_cpu() {
    let Some(ctx) = context() else { return };
    let f = fixture();
    let pto = PtoDrive::new(&f.lib.psm, 30.0);
    let d = demand("tillage", 9.9, 17.0, 60.0, 0.0, 0.0);
    let road = demand("transport", 25.0, 1.0, 120.0, 0.02, 0.0);
    let settings = TireSettings {
        magic_formula: MagicFormula {
            e: 0.3,
            ..MagicFormula::SOFT
        },
        ..TireSettings::default()
    };
    let with = |d: &Demand, kind| {
        let mut c = prepared_cycle(d, &pto, &f.sim);
        c.tire = tire::TireCurve::resolve(kind, &settings, f.sim.slip_limit);
        c
    };
    let cycles = vec![
        with(&d, TireModelKind::MagicFormula),
        with(&road, TireModelKind::Lugre),
    ];
    let cands = candidates();
    let job = LaneBatch {
        candidates: &cands,
        cycles: &cycles,
        lib: &f.lib,
        vehicle: f.vehicle.clone(),
        sim: f.sim.clone(),
    };
    let lanes: Vec<usize> = (0..job.n_lanes()).collect();
    let gpu = ctx.run_lanes(&job, &lanes, &|_| {}).unwrap();
    let cpu = job.run_cpu(&lanes, &|_| {});
    assert!(cpu.iter().any(|m| m.completed));
    let infos: Vec<CycleInfo> = [&d, &road]
        .iter()
        .map(|d| CycleInfo::from_demand(d))
        .collect();
    let report = compare(&job, &lanes, &cpu, &gpu, &infos, &Tolerances::default());
    eprintln!("{report}");
    assert!(report.passed(), "{report}");
}

/// The hybrid lane's components (shaders/hybrid.wgsl) next to their Rust twins.
#[test]
fn hybrid_component_functions_match_their_rust_twins() {
    use tractor_sweep::gpu::layout::GpuShepherdPack;
    use tractor_sweep::model::hybrid::battery::ShepherdPack;
    use tractor_sweep::model::hybrid::engine::{fuel_mass_flow_kg_s, torque_step};
    use tractor_sweep::model::hybrid::generator::Generator;
    use tractor_sweep::model::hybrid::lane::{
        generator_electric, machine_eta, motor_torque_for_wheel,
    };
    use tractor_sweep::model::hybrid::params::{ShepherdParams, SupervisorParams};
    use tractor_sweep::model::hybrid::planetary::{single_split, PlanetarySet};
    use tractor_sweep::model::hybrid::supervisor::{Mode, Supervisor};
    use tractor_sweep::model::hybrid::transmission::{
        couple, stage_input_torque, stage_output_torque, Amt, Cvt,
    };
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);

    // Shepherd pack: the paper's 792 V / 15 kWh pack, its SOC window and limits.
    let pack = ShepherdPack::new(&ShepherdParams::default());
    let head: Vec<f64> = GpuShepherdPack::new(&pack)
        .as_floats()
        .iter()
        .map(|&x| f64::from(x))
        .collect();
    // The CPU pack from the rounded inputs, so SOC bounds compare alike on both sides.
    let pack_of = |a: &[f64]| ShepherdPack {
        n_series: a[0] as u32,
        n_parallel: 1,
        cell_e0_v: a[1],
        cell_k_v: a[2],
        cell_a_v: a[3],
        cell_b_per_ah: a[4],
        cell_capacity_ah: a[5],
        r_pack_ohm: a[6],
        capacity_ah: a[7],
        discharge_max_w: a[8],
        charge_max_w: a[9],
        soc_min: a[10],
        soc_max: a[11],
    };
    let with = |extra: &[f64]| [head.as_slice(), extra].concat();
    let socs = [0.1, 0.15, 0.4, 0.6, 0.95, 1.0];
    let soc_cases: Vec<Vec<f64>> = socs.iter().map(|&s| with(&[s])).collect();
    pairs(
        &ctx,
        &k,
        TestFn::ShepherdOcv,
        &soc_cases,
        |a| vec![pack_of(a).ocv(a[12])],
        2e-6,
        0.0,
    );
    let mut power_cases = Vec::new();
    for &s in &socs {
        for &p in &[0.0, 1e3, 1e5, -5e4, 3e5, -3e5, 2.5e6] {
            power_cases.push(with(&[s, p]));
        }
    }
    pairs(
        &ctx,
        &k,
        TestFn::BatteryCurrentForPower,
        &power_cases,
        |a| {
            let b = pack_of(a).current_for_power(a[12], a[13]);
            vec![
                b.current_a,
                b.ocv_v,
                b.voltage_v,
                b.power_w,
                b.loss_w,
                f64::from(u8::from(b.limited)),
            ]
        },
        2e-5,
        1e-4,
    );
    let step_cases: Vec<Vec<f64>> = [(0.6, 128.6, 0.02), (0.3, -200.0, 0.001), (0.9, 0.0, 0.5)]
        .iter()
        .map(|&(s, i, dt)| with(&[s, i, dt]))
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::SocStep,
        &step_cases,
        |a| vec![pack_of(a).soc_step(a[12], a[13], a[14])],
        1e-6,
        0.0,
    );

    // Engine: torque lag and fuel flow.
    let lag: Vec<Vec<f64>> = [
        (0.0, 600.0, 0.02, 0.3),
        (400.0, 100.0, 0.001, 0.2),
        (250.0, 250.0, 0.05, 0.3),
        (100.0, 900.0, 2.0, 0.3),
    ]
    .iter()
    .map(|&(t, c, dt, tau)| vec![t, c, dt, tau])
    .collect();
    pairs(
        &ctx,
        &k,
        TestFn::EngineTorqueStep,
        &lag,
        |a| vec![torque_step(a[0], a[1], a[2], a[3])],
        1e-5,
        1e-3,
    );
    let fuel: Vec<Vec<f64>> = [(0.0, 0.4), (-5e3, 0.3), (1e5, 0.42), (157e3, 1e-9)]
        .iter()
        .map(|&(p, e)| vec![p, e, 43.0])
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::FuelMassFlow,
        &fuel,
        |a| vec![fuel_mass_flow_kg_s(a[0], a[1], a[2])],
        1e-6,
        0.0,
    );

    // Supervisor: every mode from every mode, demands away from the thresholds.
    let sup = Supervisor::new(&SupervisorParams::default(), 141.0, 157e3);
    let sup_head = [
        sup.p_d_min_w,
        sup.p_d_opt_w,
        sup.soc_low,
        sup.soc_upp,
        sup.p_b_max_w,
        sup.eta_gen,
        sup.p_gen_max_w,
        0.0,
    ];
    let sup_of = |a: &[f64]| Supervisor {
        p_d_min_w: a[0],
        p_d_opt_w: a[1],
        soc_low: a[2],
        soc_upp: a[3],
        p_b_max_w: a[4],
        eta_gen: a[5],
        p_gen_max_w: a[6],
    };
    let mode_of = |x: f64| match x as u32 {
        0 => Mode::Battery,
        1 => Mode::Hybrid,
        _ => Mode::Max,
    };
    let top = sup.eta_gen * sup.p_d_opt_w + sup.p_b_max_w;
    let demands = [
        -2e4,
        0.0,
        0.5 * sup.p_d_min_w,
        sup.p_d_min_w,
        2.0 * sup.p_d_min_w,
        0.95 * top,
        1.05 * top,
    ];
    let mut mode_cases = Vec::new();
    let mut power_cases = Vec::new();
    for &s in &[0.2, 0.4, 0.6, 0.8, 0.9] {
        for &d in &demands {
            for m in 0..3 {
                mode_cases.push([sup_head.as_slice(), &[s, d, f64::from(m)]].concat());
                power_cases.push([sup_head.as_slice(), &[f64::from(m), s, d]].concat());
            }
        }
    }
    pairs(
        &ctx,
        &k,
        TestFn::SupervisorMode,
        &mode_cases,
        |a| vec![sup_of(a).mode(a[8], a[9], mode_of(a[10])) as u32 as f64],
        0.0,
        0.0,
    );
    pairs(
        &ctx,
        &k,
        TestFn::SupervisorGeneratorPower,
        &power_cases,
        |a| vec![sup_of(a).generator_power(mode_of(a[8]), a[9], a[10])],
        1e-6,
        1e-3,
    );

    // Transmissions: AMT hysteresis, stage torques, coupler, CVT choice.
    let amt_cases: Vec<Vec<f64>> = [1.0, 2.9, 3.0, 3.2, 3.4, 8.0]
        .iter()
        .flat_map(|&v| {
            (0..2).map(move |g| vec![1.5, 1.3, 12.0 / 3.6, 10.0 / 3.6, 0.97, v, f64::from(g)])
        })
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::AmtGear,
        &amt_cases,
        |a| {
            let amt = Amt {
                ratios: [a[0], a[1]],
                shift_up_mps: a[2],
                shift_down_mps: a[3],
                eta: a[4],
            };
            vec![amt.gear(a[5], a[6] as usize) as f64]
        },
        0.0,
        0.0,
    );
    let stage: Vec<Vec<f64>> = [(300.0, 2.53, 0.97), (-300.0, 2.53, 0.97), (0.0, 1.5, 0.9)]
        .iter()
        .map(|&(t, r, e)| vec![t, r, e])
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::StageOutputTorque,
        &stage,
        |a| vec![stage_output_torque(a[0], a[1], a[2])],
        1e-6,
        0.0,
    );
    pairs(
        &ctx,
        &k,
        TestFn::StageInputTorque,
        &stage,
        |a| vec![stage_input_torque(a[0], a[1], a[2])],
        1e-6,
        0.0,
    );
    let coupled: Vec<Vec<f64>> = [(300.0, 1.0, 200.0, 2.53), (-150.0, 1.3, 400.0, 1.0)]
        .iter()
        .map(|&(t1, r1, t2, r2)| vec![t1, r1, t2, r2, 0.98])
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::Couple,
        &coupled,
        |a| vec![couple(a[0], a[1], a[2], a[3], a[4])],
        1e-6,
        1e-4,
    );
    let cvt = Cvt {
        ratio_min: 1.2,
        ratio_max: 7.0,
        eta: 0.97,
    };
    for mt in MachineType::ALL {
        let maps = f.lib.machine(mt);
        let kk = 1.6;
        let n_max = maps.motor.meta.max_speed_rpm;
        let mut cases = Vec::new();
        for &n_out in &[0.0, 300.0, 1100.0, 2400.0, 20000.0] {
            for &t_out in &[0.0, 450.0, -900.0, 2200.0, 1e5] {
                cases.push(vec![
                    mt.index() as f64,
                    kk,
                    cvt.ratio_min,
                    cvt.ratio_max,
                    cvt.eta,
                    n_max,
                    n_out,
                    t_out,
                ]);
            }
        }
        let input: Vec<[f32; TEST_INPUTS]> = cases.iter().map(|c| case(c)).collect();
        let out = k.run(&ctx, TestFn::CvtChoose, &input).unwrap();
        for (c, o) in cases.iter().zip(&out) {
            let want = cvt.choose(maps, r(c[1]), r(c[6]), r(c[7]));
            // The choice is an argmax: on a near-tie f32 may pick a neighbour of
            // equal efficiency; the efficiency and feasibility must agree.
            assert_eq!(o[5] == 1.0, want.feasible, "{mt} {c:?}");
            assert!(
                (f64::from(o[4]) - want.eta_electric).abs() <= 1e-5,
                "{mt} {c:?}: η GPU {} vs CPU {}",
                o[4],
                want.eta_electric
            );
            if o[0] as usize == want.index {
                for (g, w) in [
                    (o[1], want.ratio),
                    (o[2], want.motor_speed_rpm),
                    (o[3], want.motor_torque_nm),
                ] {
                    assert!(
                        (f64::from(g) - w).abs() <= 1e-5 * w.abs() + 1e-4,
                        "{mt} {c:?}: GPU {g} vs CPU {w}"
                    );
                }
            }
        }
    }

    // Planetary power split: both loss directions and a stopped ring.
    let split: Vec<Vec<f64>> = [
        (1500.0, 600.0, 200.0),
        (1200.0, 400.0, 900.0),
        (1800.0, 0.0, 100.0),
        (1000.0, 500.0, 0.0),
        (900.0, -200.0, 300.0),
    ]
    .iter()
    .map(|&(n, t, ring)| vec![2.53, 0.98, n, t, ring])
    .collect();
    pairs(
        &ctx,
        &k,
        TestFn::SingleSplit,
        &split,
        |a| {
            let s = single_split(
                &PlanetarySet {
                    k: a[0],
                    eta0: a[1],
                },
                a[2],
                a[3],
                a[4],
            );
            vec![
                s.generator_speed_rpm,
                s.generator_torque_nm,
                s.ring_output_nm,
            ]
        },
        1e-5,
        1e-3,
    );

    // Generator and machine efficiency on the test maps (both machine types).
    for mt in MachineType::ALL {
        let maps = f.lib.machine(mt);
        let g = Generator::new(maps, 141.0, 0.0, 2300.0);
        let mut cases = Vec::new();
        for &n in &[0.0, 800.0, 1500.0, 2300.0] {
            for &frac in &[0.0, 0.4, 0.9, 1.3] {
                let t = frac * g.shaft_torque_max(maps, n);
                cases.push(vec![mt.index() as f64, g.k, g.ratio, t, n]);
            }
        }
        let gen_of = |a: &[f64]| Generator {
            k: a[1],
            ratio: a[2],
        };
        let max_cases: Vec<Vec<f64>> = cases.iter().map(|c| vec![c[0], c[1], c[2], c[4]]).collect();
        pairs(
            &ctx,
            &k,
            TestFn::GeneratorShaftTorqueMax,
            &max_cases,
            |a| vec![gen_of(a).shaft_torque_max(maps, a[3])],
            1e-5,
            1e-3,
        );
        pairs(
            &ctx,
            &k,
            TestFn::GeneratorElectricPower,
            &cases,
            |a| {
                let p = gen_of(a).electric_power(maps, a[3], a[4]);
                vec![
                    p.electric_w,
                    p.speed_rpm,
                    p.torque_nm,
                    p.eta_electric,
                    f64::from(u8::from(p.clamped)),
                ]
            },
            2e-5,
            1e-2,
        );
        let eta_cases: Vec<Vec<f64>> = [
            (0.0, 0.0),
            (3000.0, 120.0),
            (-7000.0, -300.0),
            (12000.0, 80.0),
            (4000.0, 5000.0),
        ]
        .iter()
        .map(|&(n, t)| vec![mt.index() as f64, 1.7, n, t])
        .collect();
        pairs(
            &ctx,
            &k,
            TestFn::MachineEta,
            &eta_cases,
            |a| vec![machine_eta(maps, a[1], a[2], a[3])],
            1e-5,
            1e-6,
        );
    }
    let el: Vec<Vec<f64>> = [(5e4, 0.9), (-5e4, 0.9), (1e4, 0.0), (-1e4, 0.0)]
        .iter()
        .map(|&(p, e)| vec![p, e])
        .collect();
    pairs(
        &ctx,
        &k,
        TestFn::GeneratorElectric,
        &el,
        |a| vec![generator_electric(a[0], a[1])],
        1e-6,
        1e-3,
    );
    let wheel: Vec<Vec<f64>> = [
        (12e3, 0.8, 20.0, 0.95),
        (-8e3, 0.8, 20.0, 0.95),
        (5e3, 0.7, 15.0, 0.0),
        (-5e3, 0.7, 15.0, 0.2),
    ]
    .iter()
    .map(|&(f, rad, i, e)| vec![f, rad, i, e])
    .collect();
    pairs(
        &ctx,
        &k,
        TestFn::MotorTorqueForWheel,
        &wheel,
        |a| vec![motor_torque_for_wheel(a[0], a[1], a[2], a[3])],
        1e-6,
        1e-4,
    );
}

/// The engine map in the texture (its own grid after the machines) and the
/// engine functions on it, next to their Rust twins.
#[test]
fn engine_functions_match_their_rust_twins() {
    use tractor_sweep::model::hybrid::engine::{
        best_operating_point_within, fuel_at_point_kg_s, EngineSize,
    };
    let Some(ctx) = context() else { return };
    let f = fixture();
    let k = kernel(&ctx, &f);
    let map = &f.lib.engine;
    let (idle, rated) = (map.meta.idle_speed_rpm, map.meta.rated_speed_rpm);
    for size in [1.0, 0.62] {
        let e = EngineSize { k: size };
        let speeds = [0.0, 800.0, 1234.5, 1777.0, 2300.0, 2611.0, 9000.0];
        let tmax: Vec<Vec<f64>> = speeds.iter().map(|&n| vec![size, n]).collect();
        pairs(
            &ctx,
            &k,
            TestFn::EngineTorqueMax,
            &tmax,
            |a| vec![EngineSize { k: a[0] }.torque_max(map, a[1])],
            1e-6,
            1e-3,
        );
        let mut points = Vec::new();
        for &n in &speeds[1..6] {
            for &frac in &[0.0, 0.03, 0.37, 0.81, 1.0 - 1e-3, 1.4] {
                points.push(vec![size, n, frac * e.torque_max(map, n)]);
            }
        }
        pairs(
            &ctx,
            &k,
            TestFn::EngineEfficiency,
            &points,
            |a| vec![EngineSize { k: a[0] }.efficiency(map, a[1], a[2])],
            1e-5,
            1e-6,
        );
        let mut fuel: Vec<Vec<f64>> = points
            .iter()
            .map(|p| vec![p[0], 43.0, p[1], p[2]])
            .collect();
        fuel.push(vec![size, 43.0, 0.0, 300.0]);
        pairs(
            &ctx,
            &k,
            TestFn::FuelAtPoint,
            &fuel,
            |a| {
                vec![fuel_at_point_kg_s(
                    map,
                    &EngineSize { k: a[0] },
                    a[2],
                    a[3],
                    a[1],
                )]
            },
            2e-5,
            1e-9,
        );
        let mut cases = Vec::new();
        for &p in &[0.0, 5e3, 40e3, 110e3, 150e3, 4e5] {
            for &(lo, hi) in &[
                (0.0, f64::INFINITY),
                (1210.0, 1630.0),
                (2500.0, 3000.0),
                (0.0, 500.0),
                (1501.0, 1502.0),
            ] {
                cases.push(vec![size, idle, rated, p, lo, hi]);
            }
        }
        let input: Vec<[f32; TEST_INPUTS]> = cases.iter().map(|c| case(c)).collect();
        let out = k
            .run(&ctx, TestFn::BestOperatingPointWithin, &input)
            .unwrap();
        for (c, o) in cases.iter().zip(&out) {
            let want = best_operating_point_within(
                map,
                &EngineSize { k: r(c[0]) },
                r(c[3]),
                r(c[4]),
                r(c[5]),
            );
            // An argmax over grid speeds: on a near-tie f32 may pick a
            // neighbour of equal efficiency; η, power and the flag must agree.
            let what = format!("k {size} {c:?}: GPU {o:?} vs CPU {want:?}");
            assert_eq!(o[4] == 1.0, want.clamped, "{what}");
            assert!((f64::from(o[3]) - want.eta).abs() <= 1e-5, "{what}");
            assert!(
                (f64::from(o[2]) - want.power_w).abs() <= 2e-5 * want.power_w + 1e-3,
                "{what}"
            );
            if f64::from(o[0]) == want.speed_rpm {
                assert!(
                    (f64::from(o[1]) - want.torque_nm).abs() <= 2e-5 * want.torque_nm + 1e-3,
                    "{what}"
                );
            }
        }
    }
}

/// The hybrid paper's four designs over the Z2P stand-in (960 s) on the
/// device against the CPU: totals within the check tolerance, the hybrid
/// figures (fuel, SOC, motor loss, time per mode) close.
#[test]
fn hybrid_lanes_match_the_cpu() {
    use tractor_sweep::hybrid_scenario as hs;
    let Some(ctx) = context() else { return };
    let cfg = hs::config().unwrap();
    let lib = Library::embedded().unwrap();
    let (vehicle, cycle, designs) = hs::prepared(&cfg, &lib).unwrap();
    let cycles = [cycle];
    let job = LaneBatch {
        candidates: &designs,
        cycles: &cycles,
        lib: &lib,
        vehicle,
        sim: cfg.sim.clone(),
    };
    let lanes: Vec<usize> = (0..job.n_lanes()).collect();
    let gpu = ctx.run_lanes(&job, &lanes, &|_| {}).unwrap();
    let cpu = job.run_cpu(&lanes, &|_| {});
    for ((c, g), w) in designs.iter().zip(&gpu).zip(&cpu) {
        let t = c.topology;
        eprintln!(
            "{t}: energy {:.4} vs {:.4} kWh, fuel {:.4} vs {:.4} kg, SOC {:.4} vs {:.4}, motor loss {:.4} vs {:.4} kWh, modes {:?} vs {:?}",
            g.energy_kwh,
            w.energy_kwh,
            g.hybrid.fuel_kg,
            w.hybrid.fuel_kg,
            g.hybrid.soc_final,
            w.hybrid.soc_final,
            g.hybrid.motor_loss_kwh,
            w.hybrid.motor_loss_kwh,
            g.hybrid.mode_s,
            w.hybrid.mode_s
        );
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-12);
        assert_eq!(g.completed, w.completed, "{t}");
        assert!(rel(g.energy_kwh, w.energy_kwh) <= 2e-3, "{t}: energy");
        assert!(rel(g.hybrid.fuel_kg, w.hybrid.fuel_kg) <= 3e-3, "{t}: fuel");
        assert!(
            (g.hybrid.soc_final - w.hybrid.soc_final).abs() <= 2e-3,
            "{t}: SOC"
        );
        assert!(
            rel(g.hybrid.motor_loss_kwh, w.hybrid.motor_loss_kwh) <= 1e-2,
            "{t}: motor loss"
        );
        assert!(
            rel(g.hybrid.engine_kwh, w.hybrid.engine_kwh) <= 3e-3,
            "{t}: engine"
        );
        for m in 0..3 {
            assert!(
                (g.hybrid.mode_s[m] - w.hybrid.mode_s[m]).abs() <= 5.0,
                "{t}: mode {m} time"
            );
        }
        assert!((g.time_s - w.time_s).abs() <= 0.1, "{t}: time");
    }
}
