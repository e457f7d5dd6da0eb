// Test entry point for the per-function WGSL-versus-Rust tests (tests/gpu.rs).
// Not a shader on its own: it is compiled appended to the kernel, so it calls
// the kernel's own function text. Each invocation reads one case of 16 inputs,
// calls the function `test_case.function` names, and writes up to 8 outputs.
// The ids are `gpu::dispatch::TestFn` in Rust (tests/shaders.rs compares them).

const TF_MOBILITY_NUMBER: u32 = 0u;
const TF_MULTIPASS_CONE_INDEX: u32 = 1u;
const TF_TRACTION_AMPLITUDE: u32 = 2u;
const TF_GROSS_TRACTION_RATIO: u32 = 3u;
const TF_SLIP_FOR_TRACTION: u32 = 4u;
const TF_MOTION_RESISTANCE_RATIO: u32 = 5u;
const TF_WHEEL_SPEED_FOR_SLIP: u32 = 6u;
const TF_TIRE_LOADS: u32 = 7u;
const TF_DRAG_FORCE: u32 = 8u;
const TF_GRID_CELL: u32 = 9u;
const TF_BILINEAR: u32 = 10u;
const TF_ENVELOPE_TORQUE_MAX: u32 = 11u;
const TF_CHAIN_EFFICIENCY: u32 = 12u;
const TF_WHEEL_TORQUE: u32 = 13u;
const TF_GEAR_FOR_SPEED: u32 = 14u;
const TF_MOTOR_SPEED_RPM: u32 = 15u;
const TF_PREVIEW_ACCELERATION: u32 = 16u;
const TF_INTEGRATE_ERROR: u32 = 17u;
const TF_THROTTLE: u32 = 18u;
const TF_AXLE_SLIP: u32 = 19u;
const TF_GROUP_SLIP: u32 = 20u;
const TF_KAHAN_ADD: u32 = 21u;
const TF_SIGNUM: u32 = 22u;
const TF_SLIP_FOR_TRACTION_AMPLITUDE: u32 = 23u;
const TF_TIRE_LOADS_SIN_COS: u32 = 24u;
const TF_BATTERY_POWER: u32 = 25u;
const TF_MECHANICAL_EFFICIENCY_AT: u32 = 26u;
const TF_WHEEL_LOADS: u32 = 27u;
const TF_UNIT_LIMIT: u32 = 28u;
const TF_DRIVER: u32 = 29u;
const TF_TIRES: u32 = 30u;
const TF_VEHICLE: u32 = 31u;
const TF_SLIP_CONTROL: u32 = 32u;
const TF_MAGIC_FORMULA_RATIO: u32 = 33u;
const TF_MAGIC_FORMULA_SLIP: u32 = 34u;
const TF_LUGRE_RATIO: u32 = 35u;
const TF_LUGRE_PEAK: u32 = 36u;
const TF_LUGRE_SLIP: u32 = 37u;
const TF_SHEPHERD_OCV: u32 = 38u;
const TF_BATTERY_CURRENT_FOR_POWER: u32 = 39u;
const TF_SOC_STEP: u32 = 40u;
const TF_ENGINE_TORQUE_STEP: u32 = 41u;
const TF_FUEL_MASS_FLOW: u32 = 42u;
const TF_SUPERVISOR_MODE: u32 = 43u;
const TF_SUPERVISOR_GENERATOR_POWER: u32 = 44u;
const TF_AMT_GEAR: u32 = 45u;
const TF_STAGE_OUTPUT_TORQUE: u32 = 46u;
const TF_STAGE_INPUT_TORQUE: u32 = 47u;
const TF_COUPLE: u32 = 48u;
const TF_CVT_CHOOSE: u32 = 49u;
const TF_SINGLE_SPLIT: u32 = 50u;
const TF_GENERATOR_SHAFT_TORQUE_MAX: u32 = 51u;
const TF_GENERATOR_ELECTRIC_POWER: u32 = 52u;
const TF_MACHINE_ETA: u32 = 53u;
const TF_GENERATOR_ELECTRIC: u32 = 54u;
const TF_MOTOR_TORQUE_FOR_WHEEL: u32 = 55u;
const TF_ENGINE_TORQUE_MAX: u32 = 56u;
const TF_ENGINE_EFFICIENCY: u32 = 57u;
const TF_FUEL_AT_POINT: u32 = 58u;
const TF_BEST_OPERATING_POINT_WITHIN: u32 = 59u;
const TF_TIRE_GAINS: u32 = 60u;
const TF_NEXT_GROUP_SPEED: u32 = 61u;
const TF_SLIP_PER_N: u32 = 62u;

struct TestCase {
    function: u32,
    n_cases: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(16) var<uniform> test_case: TestCase;
@group(0) @binding(17) var<storage, read> test_in: array<f32>;
@group(0) @binding(18) var<storage, read_write> test_out: array<f32>;
@group(0) @binding(19) var<storage, read> test_drivetrains: array<Drivetrain>;

fn arg(case_index: u32, k: u32) -> f32 {
    return test_in[case_index * 16u + k];
}

fn unit_arg(i: u32) -> Unit {
    // [machine, gearbox, k, eta_fixed] in inputs 0..4.
    return Unit(u32(arg(i, 0u)), u32(arg(i, 1u)), 0u, 1u, arg(i, 2u), arg(i, 3u), 1.0, 1.0, vec2<f32>(1.0, 1.0), 0.0, 0.0);
}

// A lane state for the stage tests: v, accel, integral, f_roll in inputs
// 8..12, the same speed for every group, control factors 1.
fn state_arg(i: u32) -> LaneState {
    var st: LaneState;
    st.v = arg(i, 8u);
    st.accel = arg(i, 9u);
    st.integral = arg(i, 10u);
    st.f_roll = arg(i, 11u);
    st.group_speed = vec4<f32>(arg(i, 12u));
    st.control = vec4<f32>(1.0);
    st.last_frac = 1.0;
    return st;
}

// A demand for the stage tests: [v_target, v_preview, draft, slope] in inputs 4..8.
fn demand_arg(i: u32, v: f32) -> DemandAt {
    let t = globals.tractor;
    let s = arg(i, 7u);
    return DemandAt(arg(i, 4u), arg(i, 5u), arg(i, 6u), 0.0, sin(s), cos(s), drag_force(t, v), t.mass_kg * globals.g * sin(s));
}

// LuGre coefficients in inputs 8..15: μ_c, μ_s, v_s, σ₀, σ₂, L, rolling.
fn lugre_arg(i: u32) -> TireCurve {
    return TireCurve(0.0, 0.0, 0.0, 0.0, 0.0, arg(i, 8u), arg(i, 9u), arg(i, 10u), arg(i, 11u), arg(i, 12u), arg(i, 13u), arg(i, 14u));
}

// The stage tests' tire curves by model id (input 14): the Magic Formula's soft
// set and the default LuGre, as the Rust side builds them from
// MagicFormula::SOFT and LuGre::default().
fn test_tire_curve(model: u32) -> TireCurve {
    if model == TIRE_MAGIC_FORMULA {
        let y_cap = magic_formula_ratio(globals.sim.slip_limit, 4.3, 1.6, 0.62, 1.0);
        return TireCurve(4.3, 1.6, 0.62, 1.0, y_cap, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    }
    if model == TIRE_LUGRE {
        return TireCurve(0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.9, 12.5, 40.0, 0.0018, 0.25, 0.02);
    }
    return TireCurve(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
}

fn test_cycle(ci_pa: f32, towed: f32, tire_model: u32) -> Cycle {
    return Cycle(0u, 2u, 1u, tire_model, 1.0, 1.0, ci_pa, towed, test_tire_curve(tire_model));
}

// Hybrid component blocks from inputs: a pack in inputs 0..12, a supervisor in 0..7.
fn pack_arg(i: u32) -> ShepherdPack {
    return ShepherdPack(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u), arg(i, 5u), arg(i, 6u), arg(i, 7u), arg(i, 8u), arg(i, 9u), arg(i, 10u), arg(i, 11u));
}

fn supervisor_arg(i: u32) -> Supervisor {
    return Supervisor(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u), arg(i, 5u), arg(i, 6u), 0.0);
}

fn run_case(f: u32, i: u32) -> array<f32, 8> {
    var o: array<f32, 8>;
    let soil = globals.soil;
    switch f {
        case TF_MOBILITY_NUMBER: {
            let tire = Tire(arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u));
            o[0] = mobility_number(arg(i, 0u), tire, arg(i, 5u));
        }
        case TF_MULTIPASS_CONE_INDEX: {
            o[0] = multipass_cone_index(arg(i, 0u), arg(i, 1u), soil);
        }
        case TF_TRACTION_AMPLITUDE: {
            o[0] = traction_amplitude(arg(i, 0u), soil);
        }
        case TF_GROSS_TRACTION_RATIO: {
            o[0] = gross_traction_ratio(arg(i, 0u), arg(i, 1u), soil);
        }
        case TF_SLIP_FOR_TRACTION: {
            o[0] = slip_for_traction(arg(i, 0u), arg(i, 1u), soil);
        }
        case TF_MOTION_RESISTANCE_RATIO: {
            o[0] = motion_resistance_ratio(arg(i, 0u), arg(i, 1u), soil);
        }
        case TF_WHEEL_SPEED_FOR_SLIP: {
            o[0] = wheel_speed_for_slip(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case TF_TIRE_LOADS: {
            let fw = tire_loads(globals.tractor, arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u));
            o[0] = fw.x;
            o[1] = fw.y;
        }
        case TF_DRAG_FORCE: {
            o[0] = drag_force(globals.tractor, arg(i, 0u));
        }
        case TF_GRID_CELL: {
            let c = grid_cell(arg(i, 0u), arg(i, 1u), u32(arg(i, 2u)));
            o[0] = f32(c.i);
            o[1] = c.w;
        }
        case TF_BILINEAR: {
            // map (channel) 0 motor, 1 inverter, 2 gearbox 1, 3 gearbox 2
            let m = u32(arg(i, 0u));
            let c = cell(m, arg(i, 2u), arg(i, 3u));
            o[0] = bilinear(m, c)[u32(arg(i, 1u))];
            o[1] = f32(c.i);
            o[2] = f32(c.j);
            o[3] = c.a;
            o[4] = c.b;
        }
        case TF_ENVELOPE_TORQUE_MAX: {
            o[0] = envelope_torque_max(u32(arg(i, 0u)), arg(i, 1u));
        }
        case TF_CHAIN_EFFICIENCY: {
            let u = unit_arg(i);
            let e = chain_efficiency(u, arg(i, 4u), arg(i, 5u));
            o[0] = e.eta.electric * e.eta.mechanical;
            o[1] = select(0.0, 1.0, e.clamped);
            o[2] = torque_max(u, arg(i, 4u));
            o[3] = e.eta.electric;
            o[4] = e.eta.mechanical;
        }
        case TF_WHEEL_TORQUE: {
            o[0] = wheel_torque(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case TF_GEAR_FOR_SPEED: {
            o[0] = f32(gear_for_speed(arg(i, 0u), arg(i, 1u), u32(arg(i, 2u))));
        }
        case TF_MOTOR_SPEED_RPM: {
            o[0] = motor_speed_rpm(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case TF_PREVIEW_ACCELERATION: {
            o[0] = preview_acceleration(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case TF_INTEGRATE_ERROR: {
            o[0] = integrate_error(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u));
        }
        case TF_THROTTLE: {
            let p = throttle(arg(i, 0u), arg(i, 1u), arg(i, 2u));
            o[0] = p.x;
            o[1] = p.y;
        }
        case TF_AXLE_SLIP: {
            let s = axle_slip(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), soil);
            o[0] = s.x;
            o[1] = s.y;
        }
        case TF_GROUP_SLIP: {
            let s = group_slip(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), soil);
            o[0] = s.x;
            o[1] = s.y;
        }
        case TF_KAHAN_ADD: {
            // n additions of x, compensated and plain.
            var acc = vec2<f32>(0.0);
            var plain = 0.0;
            let n = u32(arg(i, 1u));
            for (var k = 0u; k < n; k++) {
                acc = kahan_add(acc, arg(i, 0u));
                plain += arg(i, 0u);
            }
            o[0] = acc.x;
            o[1] = plain;
        }
        case TF_SIGNUM: {
            o[0] = signum(arg(i, 0u));
        }
        case TF_SLIP_FOR_TRACTION_AMPLITUDE: {
            o[0] = slip_for_traction_amplitude(arg(i, 0u), arg(i, 1u), soil);
        }
        case TF_TIRE_LOADS_SIN_COS: {
            let fw = tire_loads_sin_cos(globals.tractor, arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u));
            o[0] = fw.x;
            o[1] = fw.y;
        }
        case TF_BATTERY_POWER: {
            o[0] = battery_power(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case TF_MECHANICAL_EFFICIENCY_AT: {
            let u = unit_arg(i);
            o[0] = mechanical_efficiency_at(u, at_speed(u.machine, arg(i, 4u)), arg(i, 5u));
        }
        case TF_WHEEL_LOADS: {
            // inputs: 0 ci, 1 towed mass; demand 4..8; state 8..13
            let st = state_arg(i);
            let wl = wheel_loads(demand_arg(i, st.v), st, test_cycle(arg(i, 0u), arg(i, 1u), u32(arg(i, 14u))));
            o[0] = wl.load_n.x;
            o[1] = wl.load_n.z;
            o[2] = wl.bn.x;
            o[3] = wl.bn.z;
            o[4] = wl.amplitude.x;
            o[5] = wl.amplitude.z;
            o[6] = wl.ratio_cap;
            o[7] = wl.slip_cap;
        }
        case TF_UNIT_LIMIT: {
            // input 0: drivetrain, 1: unit; state 8..13
            let u = test_drivetrains[u32(arg(i, 0u))].units[u32(arg(i, 1u))];
            let l = unit_limit(u, state_arg(i));
            o[0] = l.speed_rpm;
            o[1] = l.torque_max_nm;
            o[2] = l.ratio;
            o[3] = f32(l.gear);
            o[4] = l.torque_gain;
        }
        case TF_DRIVER: {
            // input 0: drivetrain; demand 4..8; state 8..13; input 2: m_move
            let dt = test_drivetrains[u32(arg(i, 0u))];
            var st = state_arg(i);
            var lim: array<UnitLimit, 4>;
            for (var u = 0u; u < MAX_UNITS; u++) {
                if u < dt.n_units {
                    lim[u] = unit_limit(dt.units[u], st);
                }
            }
            let pf = driver(dt, &lim, demand_arg(i, st.v), 0.0, &st, arg(i, 2u));
            o[0] = pf.x;
            o[1] = pf.y;
            o[2] = st.integral;
        }
        case TF_TIRES: {
            let tc = tires_case(i);
            o[0] = tc.tr.wheel_slip.x;
            o[1] = tc.tr.wheel_slip.y;
            o[2] = tc.tr.wheel_slip.z;
            o[3] = tc.tr.wheel_slip.w;
            o[4] = tc.tr.gross_n;
            o[5] = tc.tr.friction_n;
            o[6] = tc.cmd[0].torque_nm;
            o[7] = tc.cmd[1].torque_nm;
        }
        case TF_TIRE_GAINS: {
            // the inputs of TF_TIRES
            let tc = tires_case(i);
            o[0] = tc.tr.slip_gain.x;
            o[1] = tc.tr.slip_gain.y;
            o[2] = tc.tr.slip_gain.z;
            o[3] = tc.tr.slip_gain.w;
            o[4] = min(tc.tr.release_dx.x, 1e30);
            o[5] = min(tc.tr.release_dx.y, 1e30);
            o[6] = tc.cmd[0].force_slope;
            o[7] = tc.cmd[1].force_slope;
        }
        case TF_NEXT_GROUP_SPEED: {
            // input 0: x, 1: v_w, 2: slip, 3: v, 4: v_min, 5: slip gain, 6: release
            let dvw = wheel_speed_per_slip(arg(i, 2u), arg(i, 3u), arg(i, 4u));
            o[0] = next_group_speed(arg(i, 0u), arg(i, 1u), dvw * arg(i, 5u), arg(i, 6u));
            o[1] = dvw;
        }
        case TF_SLIP_PER_N: {
            // input 0: y, 1: Σ load·amplitude, 2: shape limit, 3: ratio cap, 4: load, 5: dy/ds
            o[0] = brixius_slip_per_n(arg(i, 0u), arg(i, 1u), arg(i, 2u), soil);
            o[1] = ratio_slip_per_n(arg(i, 0u), arg(i, 3u), arg(i, 4u), arg(i, 5u));
        }
        case TF_VEHICLE: {
            // input 0: drivetrain, 1: ci, 2: gross force, 3: slip of every wheel;
            // demand 4..8; state 8..13; input 13: 1/m_move
            let dt = test_drivetrains[u32(arg(i, 0u))];
            var st = state_arg(i);
            let d = demand_arg(i, st.v);
            let cy = test_cycle(arg(i, 1u), 0.0, u32(arg(i, 14u)));
            let wl = wheel_loads(d, st, cy);
            let s = arg(i, 3u);
            let tr = TireForces(vec4<f32>(s), vec4<f32>(s), arg(i, 2u), 0.0, 0.0, vec4<f32>(0.0), vec4<f32>(NO_RELEASE));
            let v_new = vehicle(dt, cy, wl, d, tr, &st, arg(i, 13u));
            o[0] = v_new;
            o[1] = st.accel;
            o[2] = st.f_roll;
            o[3] = st.group_speed.x;
        }
        case TF_SLIP_CONTROL: {
            // input 0: drivetrain, 1: slip of every group, 2: factor before
            let dt = test_drivetrains[u32(arg(i, 0u))];
            var st: LaneState;
            st.group_slip = vec4<f32>(arg(i, 1u));
            st.control = vec4<f32>(arg(i, 2u));
            slip_control(dt, &st);
            o[0] = st.control.x;
            o[1] = st.control.y;
        }
        case TF_MAGIC_FORMULA_RATIO: {
            // inputs: slip, b, c, d, e
            o[0] = magic_formula_ratio(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u));
            o[1] = magic_formula_slope(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u));
        }
        case TF_MAGIC_FORMULA_SLIP: {
            // inputs: y, b, c, d, e, slip limit
            o[0] = magic_formula_slip(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u), arg(i, 5u));
        }
        case TF_LUGRE_RATIO: {
            // inputs: slip, v, v_min; coefficients 8..15
            o[0] = lugre_ratio(arg(i, 0u), arg(i, 1u), arg(i, 2u), lugre_arg(i));
        }
        case TF_LUGRE_PEAK: {
            // inputs: v, v_min, slip limit; coefficients 8..15
            let pk = lugre_peak(arg(i, 0u), arg(i, 1u), arg(i, 2u), lugre_arg(i));
            o[0] = pk.x;
            o[1] = pk.y;
        }
        case TF_LUGRE_SLIP: {
            // inputs: y, v, v_min, peak slip; coefficients 8..15
            o[0] = lugre_slip(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), lugre_arg(i));
        }
        case TF_SHEPHERD_OCV: {
            // pack 0..12, soc 12
            o[0] = shepherd_ocv(pack_arg(i), arg(i, 12u));
        }
        case TF_BATTERY_CURRENT_FOR_POWER: {
            // pack 0..12, soc 12, power 13
            let b = battery_current_for_power(pack_arg(i), arg(i, 12u), arg(i, 13u));
            o[0] = b.current_a;
            o[1] = b.ocv_v;
            o[2] = b.voltage_v;
            o[3] = b.power_w;
            o[4] = b.loss_w;
            o[5] = select(0.0, 1.0, b.limited);
        }
        case TF_SOC_STEP: {
            // pack 0..12, soc 12, current 13, dt 14
            o[0] = soc_step(pack_arg(i), arg(i, 12u), arg(i, 13u), arg(i, 14u));
        }
        case TF_ENGINE_TORQUE_STEP: {
            o[0] = engine_torque_step(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u));
        }
        case TF_FUEL_MASS_FLOW: {
            o[0] = fuel_mass_flow(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case TF_SUPERVISOR_MODE: {
            // supervisor 0..7, soc 8, demand 9, last mode 10
            o[0] = f32(supervisor_mode(supervisor_arg(i), arg(i, 8u), arg(i, 9u), u32(arg(i, 10u))));
        }
        case TF_SUPERVISOR_GENERATOR_POWER: {
            // supervisor 0..7, mode 8, soc 9, demand 10
            o[0] = supervisor_generator_power(supervisor_arg(i), u32(arg(i, 8u)), arg(i, 9u), arg(i, 10u));
        }
        case TF_AMT_GEAR: {
            // ratios 0..2, up 2, down 3, eta 4, v 5, gear before 6
            let a = Amt(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u), 0.0, 0.0, 0.0);
            o[0] = f32(amt_gear(a, arg(i, 5u), u32(arg(i, 6u))));
        }
        case TF_STAGE_OUTPUT_TORQUE: {
            o[0] = stage_output_torque(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case TF_STAGE_INPUT_TORQUE: {
            o[0] = stage_input_torque(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case TF_COUPLE: {
            o[0] = couple(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u));
        }
        case TF_CVT_CHOOSE: {
            // machine 0, k 1, ratio min 2, max 3, eta 4, n_max 5, output speed 6, torque 7
            let c = Cvt(arg(i, 2u), arg(i, 3u), arg(i, 4u), 0.0);
            let ch = cvt_choose(c, u32(arg(i, 0u)), arg(i, 1u), arg(i, 5u), arg(i, 6u), arg(i, 7u));
            o[0] = f32(ch.index);
            o[1] = ch.ratio;
            o[2] = ch.motor_speed_rpm;
            o[3] = ch.motor_torque_nm;
            o[4] = ch.eta_electric;
            o[5] = select(0.0, 1.0, ch.feasible);
        }
        case TF_SINGLE_SPLIT: {
            // k 0, eta0 1, engine speed 2, engine torque 3, ring speed 4
            let sp = single_split(PlanetarySet(arg(i, 0u), arg(i, 1u), 0.0, 0.0), arg(i, 2u), arg(i, 3u), arg(i, 4u));
            o[0] = sp.generator_speed_rpm;
            o[1] = sp.generator_torque_nm;
            o[2] = sp.ring_output_nm;
        }
        case TF_GENERATOR_SHAFT_TORQUE_MAX: {
            // machine 0, k 1, ratio 2, engine speed 3
            let g = Generator(arg(i, 1u), arg(i, 2u), u32(arg(i, 0u)), 0u);
            o[0] = generator_shaft_torque_max(g, arg(i, 3u));
        }
        case TF_GENERATOR_ELECTRIC_POWER: {
            // machine 0, k 1, ratio 2, shaft torque 3, engine speed 4
            let g = Generator(arg(i, 1u), arg(i, 2u), u32(arg(i, 0u)), 0u);
            let p = generator_electric_power(g, arg(i, 3u), arg(i, 4u));
            o[0] = p.electric_w;
            o[1] = p.speed_rpm;
            o[2] = p.torque_nm;
            o[3] = p.eta_electric;
            o[4] = select(0.0, 1.0, p.clamped);
        }
        case TF_MACHINE_ETA: {
            // machine 0, k 1, speed 2, torque 3
            o[0] = machine_eta(u32(arg(i, 0u)), arg(i, 1u), arg(i, 2u), arg(i, 3u));
        }
        case TF_GENERATOR_ELECTRIC: {
            o[0] = generator_electric(arg(i, 0u), arg(i, 1u));
        }
        case TF_MOTOR_TORQUE_FOR_WHEEL: {
            o[0] = motor_torque_for_wheel(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u));
        }
        case TF_ENGINE_TORQUE_MAX: {
            // k 0, speed 1
            o[0] = engine_torque_max(arg(i, 0u), arg(i, 1u));
        }
        case TF_ENGINE_EFFICIENCY: {
            // k 0, speed 1, torque 2
            o[0] = engine_efficiency(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case TF_FUEL_AT_POINT: {
            // k 0, fuel LHV 1, speed 2, torque 3
            o[0] = fuel_at_point(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u));
        }
        case TF_BEST_OPERATING_POINT_WITHIN: {
            // k 0, idle 1, rated 2, power 3, window 4..6
            let op = best_operating_point_within(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u), arg(i, 5u));
            o[0] = op.speed_rpm;
            o[1] = op.torque_nm;
            o[2] = op.power_w;
            o[3] = op.eta;
            o[4] = select(0.0, 1.0, op.clamped);
        }
        default: {
            o[0] = -12345.0;
        }
    }
    return o;
}

struct TiresCase {
    tr: TireForces,
    cmd: array<UnitTorque, 4>,
}

// TF_TIRES and TF_TIRE_GAINS: input 0: drivetrain, 1: ci; 2: throttle,
// 3: friction force; demand 4..8; state 8..13
fn tires_case(i: u32) -> TiresCase {
    let soil = globals.soil;
    let dt = test_drivetrains[u32(arg(i, 0u))];
    let st = state_arg(i);
    let cy = test_cycle(arg(i, 1u), 0.0, u32(arg(i, 14u)));
    let wl = wheel_loads(demand_arg(i, st.v), st, cy);
    var cmd: array<UnitTorque, 4>;
    for (var u = 0u; u < MAX_UNITS; u++) {
        if u < dt.n_units {
            let l = unit_limit(dt.units[u], st);
            let tc = arg(i, 2u) * l.torque_max_nm;
            let e = chain_efficiency_at(dt.units[u], l.sp, tc);
            let tw = wheel_torque(tc, l.ratio, e.eta.mechanical);
            cmd[u] = UnitTorque(tc, e.eta, tw, tw * dt.units[u].inv_radius * l.torque_gain);
        }
    }
    throttle_relief(dt, arg(i, 2u), &cmd);
    let tr = tires(dt, cy, wl, &cmd, arg(i, 3u), 1.0 - exp(-soil.gt_c * globals.sim.slip_limit), st.v);
    return TiresCase(tr, cmd);
}

@compute @workgroup_size(64)
fn test_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= test_case.n_cases {
        return;
    }
    let o = run_case(test_case.function, i);
    for (var k = 0u; k < 8u; k++) {
        test_out[i * 8u + k] = o[k];
    }
}

// ---- kernel functions only the per-function tests call ----------------------
// The lane runs fused or cheaper forms of these (e.g. tire_loads_sin_cos,
// the Kahan SOC update); each is kept to test its Rust twin against, outside
// the production kernel (tests/shaders.rs: every kernel function is reachable).

// Grid::cell of machine m's grid.
fn cell(m: u32, speed_rpm: f32, torque_nm: f32) -> Cell {
    let g = globals.grids[m];
    let s = grid_cell(speed_rpm, g.speed_step_rpm, g.n_speed);
    let t = grid_cell(torque_nm, g.torque_step_nm, g.n_torque);
    return Cell(s.i, t.i, s.w, t.w);
}

// DriveUnit::chain_efficiency: η_chain(T, n) with |T| clamped to the envelope.
fn chain_efficiency(u: Unit, speed_rpm: f32, torque_nm: f32) -> EtaClamp {
    return chain_efficiency_at(u, at_speed(u.machine, speed_rpm), torque_nm);
}

fn gross_traction_ratio(bn: f32, slip: f32, c: Soil) -> f32 {
    let a = traction_amplitude(bn, c);
    return a * signum(slip) * (1.0 - exp(-c.gt_c * abs(slip))) + c.gt_d;
}

fn slip_for_traction(bn: f32, gt: f32, c: Soil) -> f32 {
    return slip_for_traction_amplitude(traction_amplitude(bn, c), gt, c);
}

// (front, rear) vertical load per tire.
fn tire_loads(t: Tractor, slope_rad: f32, draft_n: f32, air_n: f32, accel_mps2: f32) -> vec2<f32> {
    return tire_loads_sin_cos(t, sin(slope_rad), cos(slope_rad), draft_n, air_n, accel_mps2);
}

// DriveUnit::torque_max: k·T_max,ref(|n|).
fn torque_max(u: Unit, speed_rpm: f32) -> f32 {
    return u.k * at_speed(u.machine, speed_rpm).torque_max_ref_nm;
}

fn couple(torque_1_nm: f32, ratio_1: f32, torque_2_nm: f32, ratio_2: f32, eta: f32) -> f32 {
    return stage_output_torque(torque_1_nm, ratio_1, eta) + stage_output_torque(torque_2_nm, ratio_2, eta);
}

// ShepherdPack::soc_step: SOC − i·dt/(3600·Q_pack).
fn soc_step(b: ShepherdPack, soc: f32, current_a: f32, dt_s: f32) -> f32 {
    return soc - current_a * dt_s / (3600.0 * b.capacity_ah);
}
