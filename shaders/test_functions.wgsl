// Test entry point for the per-function WGSL-versus-Rust tests (tests/gpu.rs).
// Not a shader on its own: it is compiled appended to lane.wgsl, so it calls
// the kernel's own function text. Each invocation reads one case of 16 inputs,
// calls the function `test_case.function` names, and writes up to 8 outputs.
// The function ids are `gpu::dispatch::TestFunction` in Rust.

struct TestCase {
    function: u32,
    n_cases: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(16) var<uniform> test_case: TestCase;
@group(0) @binding(17) var<storage, read> test_in: array<f32>;
@group(0) @binding(18) var<storage, read_write> test_out: array<f32>;

fn arg(case_index: u32, k: u32) -> f32 {
    return test_in[case_index * 16u + k];
}

fn drive_arg(i: u32) -> Drive {
    // [machine, gearbox, k, eta_fixed] in inputs 0..4.
    return Drive(u32(arg(i, 0u)), u32(arg(i, 1u)), arg(i, 2u), arg(i, 3u), vec2<f32>(1.0, 1.0), 0.0, 0.0);
}

fn run_case(f: u32, i: u32) -> array<f32, 8> {
    var o: array<f32, 8>;
    let soil = globals.soil;
    switch f {
        case 0u: {
            let tire = Tire(arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u));
            o[0] = mobility_number(arg(i, 0u), tire, arg(i, 5u));
        }
        case 1u: {
            o[0] = multipass_cone_index(arg(i, 0u), arg(i, 1u), soil);
        }
        case 2u: {
            o[0] = traction_amplitude(arg(i, 0u), soil);
        }
        case 3u: {
            o[0] = gross_traction_ratio(arg(i, 0u), arg(i, 1u), soil);
        }
        case 4u: {
            o[0] = slip_for_traction(arg(i, 0u), arg(i, 1u), soil);
        }
        case 5u: {
            o[0] = motion_resistance_ratio(arg(i, 0u), arg(i, 1u), soil);
        }
        case 6u: {
            o[0] = wheel_speed_for_slip(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case 7u: {
            let fw = tire_loads(globals.tractor, arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u));
            o[0] = fw.x;
            o[1] = fw.y;
        }
        case 8u: {
            o[0] = drag_force(globals.tractor, arg(i, 0u));
        }
        case 9u: {
            let c = grid_cell(arg(i, 0u), arg(i, 1u), u32(arg(i, 2u)));
            o[0] = f32(c.i);
            o[1] = c.w;
        }
        case 10u: {
            // map (channel) 0 motor, 1 inverter, 2 gearbox 1, 3 gearbox 2
            let m = u32(arg(i, 0u));
            let c = cell(m, arg(i, 2u), arg(i, 3u));
            o[0] = bilinear(m, c)[u32(arg(i, 1u))];
            o[1] = f32(c.i);
            o[2] = f32(c.j);
            o[3] = c.a;
            o[4] = c.b;
        }
        case 11u: {
            o[0] = envelope_torque_max(u32(arg(i, 0u)), arg(i, 1u));
        }
        case 12u: {
            let d = drive_arg(i);
            let e = chain_efficiency(d, arg(i, 4u), arg(i, 5u));
            o[0] = e.eta.electric * e.eta.mechanical;
            o[1] = select(0.0, 1.0, e.clamped);
            o[2] = torque_max(d, arg(i, 4u));
            o[3] = e.eta.electric;
            o[4] = e.eta.mechanical;
        }
        case 13u: {
            o[0] = wheel_torque(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case 14u: {
            o[0] = f32(gear_for_speed(arg(i, 0u), arg(i, 1u), u32(arg(i, 2u))));
        }
        case 15u: {
            o[0] = motor_speed_rpm(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case 16u: {
            o[0] = preview_acceleration(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        case 17u: {
            o[0] = integrate_error(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u));
        }
        case 18u: {
            let p = throttle(arg(i, 0u), arg(i, 1u), arg(i, 2u));
            o[0] = p.x;
            o[1] = p.y;
        }
        case 19u: {
            let s = axle_slip(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), soil);
            o[0] = s.x;
            o[1] = s.y;
        }
        case 20u: {
            let s = coupled_slip(arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u), arg(i, 5u), soil);
            o[0] = s.x;
            o[1] = s.y;
            o[2] = s.z;
        }
        case 21u: {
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
        case 22u: {
            o[0] = signum(arg(i, 0u));
        }
        case 23u: {
            o[0] = slip_for_traction_amplitude(arg(i, 0u), arg(i, 1u), soil);
        }
        case 24u: {
            let fw = tire_loads_sin_cos(globals.tractor, arg(i, 0u), arg(i, 1u), arg(i, 2u), arg(i, 3u), arg(i, 4u));
            o[0] = fw.x;
            o[1] = fw.y;
        }
        case 25u: {
            o[0] = battery_power(arg(i, 0u), arg(i, 1u), arg(i, 2u));
        }
        default: {
            o[0] = -12345.0;
        }
    }
    return o;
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
