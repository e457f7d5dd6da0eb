// The lane kernel: one invocation steps one (drivetrain, cycle) lane, mirroring
// src/model/lane/step.rs stage by stage, in f32. Every physics function below
// has a Rust twin of the same name (src/model/{tire,vehicle,driver,drivetrain}.rs,
// src/model/lane/step.rs, src/maps/grid.rs); tests/gpu.rs runs them side by side.
//
// A dispatch advances every lane of a batch by at most `batch.steps` steps; the
// lane state lives in `state_f`/`state_u` (SoA: field · stride + lane) between
// dispatches, loaded and stored by shaders/generated/state.wgsl (generated from
// src/gpu/state.rs). Sums use Kahan compensation so 10⁶ steps of f32 do not drift.
// Maps are read with textureLoad and interpolated by hand (same formula as the
// CPU's EffMap::bilinear), never with hardware filtering.

// Constants mirrored from Rust (tests/shaders.rs compares them).
const ETA_FLOOR: f32 = 1e-3;
const ETA_GENERATING_FLOOR: f32 = 0.5;
const PI: f32 = 3.14159265358979;
// The CPU flags an envelope clamp at t_ref > t_env·(1 + 1e-9) in f64; in f32 the
// command p·T_max and T_max differ by rounding alone at p = 1, hence 1e-5.
const ENVELOPE_TOLERANCE: f32 = 1e-5;
const MAX_UNITS: u32 = 4u;
const MAX_GROUPS: u32 = 4u;
// GearboxMap::Constant: the reducer's efficiency is all in eta_fixed.
const GEARBOX_CONSTANT: u32 = 2u;
// Drivetrain.group_axle of a group with wheels on both axles.
const GROUP_MIXED: u32 = 2u;
// Texture layers: machine·2 + {maps, envelope}; a maps texel holds
// (motor, inverter, gearbox 1, gearbox 2) η at one grid point, the envelope
// layer T_max at each speed point in row 0, channel x.
const LAYERS_PER_MACHINE: u32 = 2u;
const LAYER_MAPS: u32 = 0u;
const LAYER_ENVELOPE: u32 = 1u;
const CHANNEL_MOTOR: u32 = 0u;
const CHANNEL_INVERTER: u32 = 1u;
const CHANNEL_GEARBOX: u32 = 2u;

override WORKGROUP_SIZE: u32 = 64u;

struct Soil {            // GpuSoil, 48 bytes
    gt_a: f32,           // 0
    gt_b: f32,           // 4
    gt_c: f32,           // 8
    gt_d: f32,           // 12
    rr_a: f32,           // 16
    rr_b: f32,           // 20
    rr_c: f32,           // 24
    mp_a: f32,           // 28
    mp_b: f32,           // 32
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

struct Tire {            // GpuTire, 16 bytes
    width_m: f32,        // 0
    diameter_m: f32,     // 4
    deflection_m: f32,   // 8
    section_height_m: f32, // 12
}

struct Tractor {         // GpuTractor, 96 bytes
    mass_kg: f32,        // 0
    mass_eff_kg: f32,    // 4
    wheelbase_m: f32,    // 8
    l_r_m: f32,          // 12
    l_f_m: f32,          // 16
    h_cog_m: f32,        // 20
    h_hitch_m: f32,      // 24
    c_w: f32,            // 28
    rho_air_kg_m3: f32,  // 32
    frontal_area_m2: f32, // 36
    r_front_m: f32,      // 40
    r_rear_m: f32,       // 44
    v_shift_mps: f32,    // 48
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
    front_tire: Tire,    // 64
    rear_tire: Tire,     // 80
}

struct Sim {             // GpuSim, 32 bytes
    dt_s: f32,           // 0
    v_min_mps: f32,      // 4
    preview_s: f32,      // 8
    driver_ki: f32,      // 12
    driver_integral_max: f32, // 16
    full_throttle: f32,  // 20
    slip_limit: f32,     // 24
    abort_stall_steps: u32, // 28
}

struct Control {         // GpuControl, 32 bytes
    enabled: u32,        // 0
    lower: f32,          // 4
    upper: f32,          // 8
    down_per_s: f32,     // 12
    up_per_s: f32,       // 16
    min_factor: f32,     // 20
    _pad0: f32,
    _pad1: f32,
}

struct Grid {            // GpuGrid, 16 bytes
    n_speed: u32,        // 0
    n_torque: u32,       // 4
    speed_step_rpm: f32, // 8
    torque_step_nm: f32, // 12
}

struct Globals {         // GpuGlobals, 272 bytes
    soil: Soil,          // 0
    tractor: Tractor,    // 48
    sim: Sim,            // 144
    control: Control,    // 176
    grids: array<Grid, 3>, // 208: psm, im, engine
    g: f32,              // 256
    // 1.0, unknown to the compiler: keeps Kahan's (t − s) − y from being
    // simplified to 0 (Mesa's NIR does that to inexact float ops).
    one: f32,            // 260
    _pad0: f32,
    _pad1: f32,
}

struct Batch {           // GpuBatch, 16 bytes
    n_lanes: u32,        // 0
    steps: u32,          // 4
    stride: u32,         // 8
    _pad0: u32,
}

struct Unit {            // GpuUnit (DriveUnit), 48 bytes
    machine: u32,        // 0
    gearbox: u32,        // 4
    group: u32,          // 8
    gears: u32,          // 12
    k: f32,              // 16
    eta_fixed: f32,      // 20
    radius_m: f32,       // 24
    inv_radius: f32,     // 28
    ratio: vec2<f32>,    // 32
    _pad0: f32,
    _pad1: f32,
}

struct Drivetrain {      // GpuDrivetrain, 256 bytes
    n_units: u32,        // 0
    n_groups: u32,       // 4
    _pad0: u32,
    _pad1: u32,
    // group of each wheel (FL, FR, RL, RR)
    wheel_group: vec4<u32>, // 16
    // 1 where a right wheel has its left twin's slip (one group)
    mirrors_left: vec4<u32>, // 32
    // axle of a group whose wheels are all on one axle, else GROUP_MIXED
    group_axle: vec4<u32>, // 48
    units: array<Unit, 4>, // 64
}

struct TireCurve {       // GpuTireCurve (TireCurve), 48 bytes
    b: f32,              // 0   Magic Formula
    c: f32,              // 4
    d: f32,              // 8
    e: f32,              // 12
    y_cap: f32,          // 16
    mu_c: f32,           // 20  LuGre
    mu_s: f32,           // 24
    v_s_mps: f32,        // 28
    sigma0_per_m: f32,   // 32
    sigma2_s_per_m: f32, // 36
    patch_length_m: f32, // 40
    rolling_resistance: f32, // 44
}

const TIRE_BRIXIUS: u32 = 0u;
const TIRE_MAGIC_FORMULA: u32 = 1u;
const TIRE_LUGRE: u32 = 2u;

struct Cycle {           // GpuCycle (PreparedCycle), 80 bytes
    offset: u32,         // 0
    n_points: u32,       // 4
    max_steps: u32,      // 8
    tire_model: u32,     // 12
    dx_m: f32,           // 16
    distance_m: f32,     // 20
    cone_index_pa: f32,  // 24
    towed_mass_kg: f32,  // 28
    tire: TireCurve,     // 32
}

@group(0) @binding(0) var<uniform> globals: Globals;
@group(0) @binding(1) var<uniform> batch: Batch;
@group(0) @binding(2) var<storage, read> drivetrains: array<Drivetrain>;
@group(0) @binding(3) var<storage, read> cycles: array<Cycle>;
// (candidate, cycle) of each lane of the batch.
@group(0) @binding(4) var<storage, read> lanes: array<vec2<u32>>;
// [v_target m/s, draft N, slope rad, PTO electric W] of every cycle, concatenated.
@group(0) @binding(5) var<storage, read> points: array<vec4<f32>>;
// Rgba32Float, layers as LAYER_* above.
@group(0) @binding(6) var maps: texture_2d_array<f32>;
@group(0) @binding(7) var<storage, read_write> state_f: array<f32>;
@group(0) @binding(8) var<storage, read_write> state_u: array<u32>;
@group(0) @binding(9) var<storage, read_write> done_count: atomic<u32>;

// ---- helpers with Rust semantics ------------------------------------------

// f64::signum: +1 for x ≥ 0 (WGSL's sign gives 0 at 0).
fn signum(x: f32) -> f32 {
    return select(1.0, -1.0, x < 0.0);
}

// Kahan summation: acc = (sum, compensation). `globals.one` hides from the
// compiler that (t − s·1) − y is algebraically 0.
fn kahan_add(acc: vec2<f32>, x: f32) -> vec2<f32> {
    let y = x - acc.y;
    let t = acc.x + y;
    return vec2<f32>(t, (t - acc.x * globals.one) - y);
}

// ---- src/maps/grid.rs ------------------------------------------------------

struct Cell1 {
    i: u32,
    w: f32,
}

// Continuous index clamped to the grid, its cell and the weight inside it.
fn grid_cell(x: f32, step: f32, n: u32) -> Cell1 {
    let u = clamp(x / step, 0.0, f32(n - 1u));
    let i = min(u32(floor(u)), n - 2u);
    return Cell1(i, u - f32(i));
}

struct Cell {
    i: u32,
    j: u32,
    a: f32,
    b: f32,
}

fn texel(layer: u32, i: u32, j: u32) -> vec4<f32> {
    return textureLoad(maps, vec2<i32>(i32(i), i32(j)), i32(layer), 0);
}

// EffMap::bilinear of machine m's four maps at once, one per channel (the same
// arithmetic per channel as the CPU's per map; one fetch serves four maps).
fn bilinear(m: u32, c: Cell) -> vec4<f32> {
    let layer = m * LAYERS_PER_MACHINE + LAYER_MAPS;
    let e00 = texel(layer, c.i, c.j);
    let e10 = texel(layer, c.i + 1u, c.j);
    let e01 = texel(layer, c.i, c.j + 1u);
    let e11 = texel(layer, c.i + 1u, c.j + 1u);
    return (1.0 - c.a) * (1.0 - c.b) * e00
        + c.a * (1.0 - c.b) * e10
        + (1.0 - c.a) * c.b * e01
        + c.a * c.b * e11;
}

// EffMap::torque_max of machine m's motor: linear between grid speeds.
fn envelope_torque_max(m: u32, speed_rpm: f32) -> f32 {
    let g = globals.grids[m];
    let c = grid_cell(speed_rpm, g.speed_step_rpm, g.n_speed);
    let layer = m * LAYERS_PER_MACHINE + LAYER_ENVELOPE;
    return (1.0 - c.w) * texel(layer, c.i, 0u).x + c.w * texel(layer, c.i + 1u, 0u).x;
}

// ---- src/model/tire.rs -----------------------------------------------------

fn mobility_number(ci_pa: f32, tire: Tire, load_n: f32) -> f32 {
    let b = tire.width_m;
    let d = tire.diameter_m;
    return (ci_pa * b * d / load_n) * (1.0 + 5.0 * tire.deflection_m / tire.section_height_m)
        / (1.0 + 3.0 * b / d);
}

fn multipass_cone_index(ci_pa: f32, bn_front: f32, c: Soil) -> f32 {
    return ci_pa * (1.0 + c.mp_a * exp(-c.mp_b * bn_front));
}

fn traction_amplitude(bn: f32, c: Soil) -> f32 {
    return c.gt_a * (1.0 - exp(-c.gt_b * bn));
}

fn slip_for_traction_amplitude(amplitude: f32, gt: f32, c: Soil) -> f32 {
    let y = gt - c.gt_d;
    return -signum(y) * log(1.0 - abs(y) / amplitude) / c.gt_c;
}

// (slip, GT) of wheels with one amplitude carrying load_n together that transmit
// force_n, with traction control (see axle_slip in tire.rs).
fn axle_slip(force_n: f32, load_n: f32, amplitude: f32, shape_limit: f32, c: Soil) -> vec2<f32> {
    let gt_max = amplitude * shape_limit + c.gt_d;
    let gt_min = -amplitude * shape_limit + c.gt_d;
    let gt = clamp(force_n / load_n, gt_min, gt_max);
    return vec2<f32>(slip_for_traction_amplitude(amplitude, gt, c), gt);
}

// (slip, y) of the wheels of a group transmitting force_n together: wheel w
// transmits F_w·A_w·y + F_w·d (see group_slip in tire.rs).
fn group_slip(
    force_n: f32,
    load_sum_n: f32,
    weighted_amplitude_n: f32,
    shape_limit: f32,
    c: Soil,
) -> vec2<f32> {
    let offset = load_sum_n * c.gt_d;
    let y = clamp((force_n - offset) / weighted_amplitude_n, -shape_limit, shape_limit);
    return vec2<f32>(-signum(y) * log(1.0 - abs(y)) / c.gt_c, y);
}

// Magic Formula GT ratio, odd in s (see magic_formula_ratio in tire.rs).
fn magic_formula_ratio(slip: f32, b: f32, c: f32, d: f32, e: f32) -> f32 {
    let x = b * abs(slip);
    return signum(slip) * d * sin(c * atan(x - e * (x - atan(x))));
}

// dGT/ds at |s| (tire::magic_formula_slope).
fn magic_formula_slope(slip: f32, b: f32, c: f32, d: f32, e: f32) -> f32 {
    let x = b * abs(slip);
    let phi = x - e * (x - atan(x));
    return d * cos(c * atan(phi)) * c / (1.0 + phi * phi) * b * (1.0 - e + e / (1.0 + x * x));
}

const ILLINOIS_STEPS: u32 = 16u;

// One Illinois step on the bracket (lo, f_lo, hi, f_hi) and side, given f(s)
// at s = the secant point (see illinois in tire.rs); returns the new state.
struct Bracket {
    lo: f32,
    f_lo: f32,
    hi: f32,
    f_hi: f32,
    side: i32,
    s: f32,
}

fn secant_point(b: Bracket) -> f32 {
    return (b.lo * b.f_hi - b.hi * b.f_lo) / (b.f_hi - b.f_lo);
}

fn illinois_update(b: Bracket, s: f32, fs: f32) -> Bracket {
    var o = b;
    o.s = s;
    if fs > 0.0 {
        o.hi = s;
        o.f_hi = fs;
        if b.side == -1 {
            o.f_lo = b.f_lo * 0.5;
        }
        o.side = -1;
    } else {
        o.lo = s;
        o.f_lo = fs;
        if b.side == 1 {
            o.f_hi = b.f_hi * 0.5;
        }
        o.side = 1;
    }
    return o;
}

// Slip for a Magic Formula ratio: closed form for E = 1, else Illinois on [0, s_limit].
fn magic_formula_slip(y: f32, b: f32, c: f32, d: f32, e: f32, slip_limit: f32) -> f32 {
    let a = abs(y);
    var s: f32;
    if e == 1.0 {
        s = tan(tan(asin(min(a / d, 1.0)) / c)) / b;
    } else {
        let f_hi = magic_formula_ratio(slip_limit, b, c, d, e) - a;
        if a <= 0.0 {
            s = 0.0;
        } else if f_hi <= 0.0 {
            s = slip_limit;
        } else {
            var br = Bracket(0.0, -a, slip_limit, f_hi, 0, 0.0);
            for (var k = 0u; k < ILLINOIS_STEPS; k++) {
                let x = secant_point(br);
                br = illinois_update(br, x, magic_formula_ratio(x, b, c, d, e) - a);
            }
            s = br.s;
        }
    }
    return signum(y) * clamp(s, 0.0, slip_limit);
}

// Steady-state LuGre ratio at vehicle speed v (see lugre_ratio in tire.rs).
fn lugre_ratio(slip: f32, v_mps: f32, v_min: f32, p: TireCurve) -> f32 {
    let s = abs(slip);
    let vr = s * max(v_mps, v_min);
    let g = p.mu_c + (p.mu_s - p.mu_c) * exp(-sqrt(vr / p.v_s_mps));
    let z = p.sigma0_per_m * p.patch_length_m * s / g;
    var shape: f32;
    if z < 0.1 {
        shape = z * (0.5 - z * (1.0 / 6.0 - z * (1.0 / 24.0 - z * (1.0 / 120.0 - z / 720.0))));
    } else {
        shape = 1.0 - (1.0 - exp(-z)) / z;
    }
    return signum(slip) * (g * shape + p.sigma2_s_per_m * vr);
}

const LUGRE_PEAK_POINTS: u32 = 16u;

// (peak ratio, its slip) on a 16-point grid of (0, slip_limit].
fn lugre_peak(v_mps: f32, v_min: f32, slip_limit: f32, p: TireCurve) -> vec2<f32> {
    var best = vec2<f32>(0.0, 0.0);
    for (var k = 1u; k <= LUGRE_PEAK_POINTS; k++) {
        let s = slip_limit * f32(k) / f32(LUGRE_PEAK_POINTS);
        let y = lugre_ratio(s, v_mps, v_min, p);
        if y > best.x {
            best = vec2<f32>(y, s);
        }
    }
    return best;
}

// Slip for a LuGre ratio: Illinois on [0, s_peak] (see lugre_slip in tire.rs).
fn lugre_slip(y: f32, v_mps: f32, v_min: f32, s_peak: f32, p: TireCurve) -> f32 {
    let a = abs(y);
    let f_hi = lugre_ratio(s_peak, v_mps, v_min, p) - a;
    if a <= 0.0 {
        return 0.0;
    }
    if f_hi <= 0.0 {
        return signum(y) * s_peak;
    }
    var br = Bracket(0.0, -a, s_peak, f_hi, 0, 0.0);
    for (var k = 0u; k < ILLINOIS_STEPS; k++) {
        let x = secant_point(br);
        br = illinois_update(br, x, lugre_ratio(x, v_mps, v_min, p) - a);
    }
    return signum(y) * br.s;
}

fn motion_resistance_ratio(bn: f32, slip: f32, c: Soil) -> f32 {
    return c.rr_a / bn + c.rr_b * abs(slip) / sqrt(bn) + c.rr_c;
}

fn wheel_speed_for_slip(slip: f32, v: f32, v_min: f32) -> f32 {
    if slip >= 0.0 {
        let vw = v / (1.0 - slip);
        if vw >= v_min {
            return vw;
        }
        return v + slip * v_min;
    }
    return v + slip * max(v, v_min);
}

// ---- src/model/vehicle.rs --------------------------------------------------

fn tire_loads_sin_cos(
    t: Tractor,
    s: f32,
    c: f32,
    draft_n: f32,
    air_n: f32,
    accel_mps2: f32,
) -> vec2<f32> {
    let m = t.mass_kg;
    let transfer = draft_n * t.h_hitch_m + (air_n + m * accel_mps2 + m * globals.g * s) * t.h_cog_m;
    let two_l = 2.0 * t.wheelbase_m;
    return vec2<f32>(
        (m * globals.g * t.l_r_m * c - transfer) / two_l,
        (m * globals.g * t.l_f_m * c + transfer) / two_l,
    );
}

fn drag_force(t: Tractor, v_mps: f32) -> f32 {
    return 0.5 * t.c_w * t.rho_air_kg_m3 * t.frontal_area_m2 * v_mps * v_mps;
}

// ---- src/model/driver.rs ---------------------------------------------------

fn preview_acceleration(v_target_preview_mps: f32, v_mps: f32, preview_s: f32) -> f32 {
    return (v_target_preview_mps - v_mps) / preview_s;
}

fn integrate_error(integral: f32, error_mps: f32, ki: f32, dt_s: f32, bound: f32) -> f32 {
    return clamp(integral + ki * error_mps * dt_s, -bound, bound);
}

// (throttle p, friction-brake force ≤ 0).
fn throttle(force_needed_n: f32, force_motoring_n: f32, force_regen_n: f32) -> vec2<f32> {
    if force_needed_n >= 0.0 {
        return vec2<f32>(min(force_needed_n / max(force_motoring_n, 1e-9), 1.0), 0.0);
    }
    let p = force_needed_n / max(force_regen_n, 1e-9);
    if p < -1.0 {
        return vec2<f32>(-1.0, force_needed_n + force_regen_n);
    }
    return vec2<f32>(p, 0.0);
}

// ---- src/model/drivetrain.rs -----------------------------------------------

// A motor speed located on the map grid: cell, weight, T_max,ref there.
struct SpeedPoint {
    i: u32,
    a: f32,
    torque_max_ref_nm: f32,
    // N·m/rpm in the cell
    torque_slope_ref: f32,
}

// at_speed: the speed cell of |n| on machine m's grid and the reference envelope there.
fn at_speed(m: u32, speed_rpm: f32) -> SpeedPoint {
    let g = globals.grids[m];
    let c = grid_cell(abs(speed_rpm), g.speed_step_rpm, g.n_speed);
    let layer = m * LAYERS_PER_MACHINE + LAYER_ENVELOPE;
    let lo = texel(layer, c.i, 0u).x;
    let hi = texel(layer, c.i + 1u, 0u).x;
    return SpeedPoint(c.i, c.w, (1.0 - c.w) * lo + c.w * hi, (hi - lo) / g.speed_step_rpm);
}

// ChainEta: the electric (inverter·motor) and mechanical (gearbox·fixed) parts.
struct ChainEta {
    electric: f32,
    mechanical: f32,
}

struct EtaClamp {
    eta: ChainEta,
    clamped: bool,
}

// DriveUnit::chain_efficiency_at a known speed cell.
fn chain_efficiency_at(u: Unit, sp: SpeedPoint, torque_nm: f32) -> EtaClamp {
    let t_ref = abs(torque_nm) / u.k;
    let t_env = sp.torque_max_ref_nm;
    let clamped = t_ref > t_env * (1.0 + ENVELOPE_TOLERANCE);
    let g = globals.grids[u.machine];
    let t = grid_cell(min(t_ref, t_env), g.torque_step_nm, g.n_torque);
    let eta = bilinear(u.machine, Cell(sp.i, t.i, sp.a, t.w));
    var gear = 1.0;
    if u.gearbox != GEARBOX_CONSTANT {
        gear = eta[CHANNEL_GEARBOX + u.gearbox];
    }
    return EtaClamp(ChainEta(eta[CHANNEL_INVERTER] * eta[CHANNEL_MOTOR], gear * u.eta_fixed), clamped);
}

// DriveUnit::mechanical_efficiency_at (the driver's capacity needs no electric part).
fn mechanical_efficiency_at(u: Unit, sp: SpeedPoint, torque_nm: f32) -> f32 {
    if u.gearbox == GEARBOX_CONSTANT {
        return u.eta_fixed;
    }
    return chain_efficiency_at(u, sp, torque_nm).eta.mechanical;
}

fn wheel_torque(torque_cmd_nm: f32, ratio: f32, eta: f32) -> f32 {
    if torque_cmd_nm >= 0.0 {
        return torque_cmd_nm * ratio * eta;
    }
    return torque_cmd_nm * ratio / max(eta, ETA_GENERATING_FLOOR);
}

// T·ω/η_el motoring, T·ω·η_el generating.
fn battery_power(torque_cmd_nm: f32, motor_speed_rad_s: f32, eta_electric: f32) -> f32 {
    let p = torque_cmd_nm * motor_speed_rad_s;
    if p >= 0.0 {
        return p / max(eta_electric, ETA_FLOOR);
    }
    return p * eta_electric;
}

// 0-based gear index.
fn gear_for_speed(v_mps: f32, v_shift_mps: f32, gears: u32) -> u32 {
    return select(0u, 1u, gears >= 2u && v_mps >= v_shift_mps);
}

fn motor_speed_rpm(wheel_speed_mps: f32, radius_m: f32, ratio: f32) -> f32 {
    return wheel_speed_mps / radius_m * ratio * 30.0 / PI;
}

// ---- src/model/lane.rs -----------------------------------------------------

// PreparedCycle::at: the demand at x, linearly interpolated.
fn cycle_at(cy: Cycle, x_m: f32) -> vec4<f32> {
    let c = grid_cell(x_m, cy.dx_m, cy.n_points);
    let a = points[cy.offset + c.i];
    let b = points[cy.offset + c.i + 1u];
    return a + c.w * (b - a);
}

// PreparedCycle::v_target_at.
fn v_target_at(cy: Cycle, x_m: f32) -> f32 {
    let c = grid_cell(x_m, cy.dx_m, cy.n_points);
    let a = points[cy.offset + c.i].x;
    let b = points[cy.offset + c.i + 1u].x;
    return a + c.w * (b - a);
}


// ---- src/model/lane/step.rs ------------------------------------------------

// The loop state of `simulate` (gears are functions of v and are not stored).
struct LaneState {
    v: f32,
    x: vec2<f32>,
    accel: f32,
    integral: f32,
    f_roll: f32,
    last_frac: f32,
    group_speed: vec4<f32>,
    control: vec4<f32>,
    group_slip: vec4<f32>,
    e_trac: vec2<f32>,
    e_regen: vec2<f32>,
    e_pto: vec2<f32>,
    e_fric: vec2<f32>,
    e_wheel: vec2<f32>,
    e_prod: vec2<f32>,
    e_ctrl: vec2<f32>,
    throttle_sum: vec2<f32>,
    err2: vec2<f32>,
    slip_sum: array<vec2<f32>, 4>,
    steps: u32,
    full_steps: u32,
    stall_steps: u32,
    control_steps: u32,
    clamps: u32,
}

fn running(st: LaneState, cy: Cycle) -> bool {
    return st.x.x < cy.distance_m && st.steps < cy.max_steps
        && st.stall_steps <= globals.sim.abort_stall_steps;
}

struct DemandAt {
    v_target_mps: f32,
    v_preview_mps: f32,
    draft_n: f32,
    pto_w: f32,
    sin_slope: f32,
    cos_slope: f32,
    f_air_n: f32,
    f_slope_n: f32,
}

fn demand(cy: Cycle, st: LaneState) -> DemandAt {
    let t = globals.tractor;
    let x = st.x.x;
    let dem = cycle_at(cy, x);
    let v_preview = v_target_at(cy, x + st.v * globals.sim.preview_s);
    // (the CPU skips sin_cos on level ground)
    let level = dem.z == 0.0;
    let sin_th = select(sin(dem.z), 0.0, level);
    let cos_th = select(cos(dem.z), 1.0, level);
    return DemandAt(
        dem.x,
        v_preview,
        dem.y,
        dem.w,
        sin_th,
        cos_th,
        drag_force(t, st.v),
        t.mass_kg * globals.g * sin_th,
    );
}

struct WheelLoads {
    load_n: vec4<f32>,
    bn: vec4<f32>,
    amplitude: vec4<f32>,
    // Magic Formula, LuGre: largest ratio this step and its slip
    ratio_cap: f32,
    slip_cap: f32,
}

fn wheel_loads(d: DemandAt, st: LaneState, cy: Cycle) -> WheelLoads {
    let t = globals.tractor;
    let c = globals.soil;
    let draft_hitch = d.draft_n + cy.towed_mass_kg * st.accel;
    let fw = tire_loads_sin_cos(t, d.sin_slope, d.cos_slope, draft_hitch, d.f_air_n, st.accel);
    let bn_f = mobility_number(cy.cone_index_pa, t.front_tire, fw.x);
    let ci_r = multipass_cone_index(cy.cone_index_pa, bn_f, c);
    let bn_r = mobility_number(ci_r, t.rear_tire, fw.y);
    let amp_f = traction_amplitude(bn_f, c);
    let amp_r = traction_amplitude(bn_r, c);
    let slip_limit = globals.sim.slip_limit;
    var cap = vec2<f32>(0.0, 0.0);
    if cy.tire_model == TIRE_MAGIC_FORMULA {
        cap = vec2<f32>(cy.tire.y_cap, slip_limit);
    } else if cy.tire_model == TIRE_LUGRE {
        cap = lugre_peak(st.v, globals.sim.v_min_mps, slip_limit, cy.tire);
    }
    return WheelLoads(
        vec4<f32>(fw.x, fw.x, fw.y, fw.y),
        vec4<f32>(bn_f, bn_f, bn_r, bn_r),
        vec4<f32>(amp_f, amp_f, amp_r, amp_r),
        cap.x,
        cap.y,
    );
}

struct UnitLimit {
    speed_rpm: f32,
    sp: SpeedPoint,
    torque_max_nm: f32,
    ratio: f32,
    gear: u32,
    // d ln T_max / d v_w
    torque_gain: f32,
}

// UnitLimit::at: a unit at motor speed n (cell sp) through ratio in gear.
fn unit_limit_at(u: Unit, n: f32, sp: SpeedPoint, ratio: f32, gear: u32) -> UnitLimit {
    let dn_dvw = ratio / u.radius_m * 30.0 / PI;
    var gain = 0.0;
    if sp.torque_max_ref_nm > 0.0 {
        gain = sp.torque_slope_ref / sp.torque_max_ref_nm * dn_dvw;
    }
    return UnitLimit(n, sp, u.k * sp.torque_max_ref_nm, ratio, gear, gain);
}

fn unit_limit(u: Unit, st: LaneState) -> UnitLimit {
    let gear = gear_for_speed(st.v, globals.tractor.v_shift_mps, u.gears);
    let ratio = u.ratio[gear];
    let n = motor_speed_rpm(st.group_speed[u.group], u.radius_m, ratio);
    return unit_limit_at(u, n, at_speed(u.machine, n), ratio, gear);
}

// (throttle p, friction-brake force ≤ 0); updates the integral term. f_given:
// a wheel force the units need not make (a power split's ring; 0 otherwise).
fn driver(dt: Drivetrain, lim: ptr<function, array<UnitLimit, 4>>, d: DemandAt, f_given: f32, st: ptr<function, LaneState>, m_move: f32) -> vec2<f32> {
    let sim = globals.sim;
    (*st).integral = integrate_error((*st).integral, d.v_target_mps - (*st).v, sim.driver_ki, sim.dt_s, sim.driver_integral_max);
    let a_cmd = preview_acceleration(d.v_preview_mps, (*st).v, sim.preview_s) + (*st).integral;
    let f_need = m_move * a_cmd + d.draft_n + d.f_air_n + d.f_slope_n + (*st).f_roll;
    var f_mot = 0.0;
    var f_gen = 0.0;
    for (var u = 0u; u < MAX_UNITS; u++) {
        if u < dt.n_units {
            let unit = dt.units[u];
            let l = (*lim)[u];
            let e = max(mechanical_efficiency_at(unit, l.sp, l.torque_max_nm), ETA_FLOOR);
            f_mot += l.torque_max_nm * l.ratio * e * unit.inv_radius;
            f_gen += l.torque_max_nm * l.ratio / e * unit.inv_radius;
        }
    }
    return throttle(f_need - f_given, f_mot, f_gen);
}

struct UnitTorque {
    torque_nm: f32,
    eta: ChainEta,
    wheel_torque_nm: f32,
    // d(wheel force)/d v_w through the limit
    force_slope: f32,
}

// The slip controller: per unit, from its group's slip in the last step.
fn slip_control(dt: Drivetrain, st: ptr<function, LaneState>) {
    let c = globals.control;
    if c.enabled == 0u {
        return;
    }
    for (var u = 0u; u < MAX_UNITS; u++) {
        if u < dt.n_units {
            let s = abs((*st).group_slip[dt.units[u].group]);
            let f = (*st).control[u];
            var nf = f;
            if s > c.upper {
                nf = max(f - c.down_per_s * globals.sim.dt_s, c.min_factor);
            } else if s < c.lower {
                nf = min(f + c.up_per_s * globals.sim.dt_s, 1.0);
            }
            (*st).control[u] = nf;
        }
    }
}

// The driver's answer to a limit moving with wheel speed (step.rs::throttle_relief):
// below full throttle a group's force slope keeps the other groups' share.
fn throttle_relief(dt: Drivetrain, p: f32, cmd: ptr<function, array<UnitTorque, 4>>) {
    if abs(p) >= 1.0 {
        return;
    }
    var f_group = vec4<f32>(0.0);
    var f_all = 0.0;
    for (var u = 0u; u < MAX_UNITS; u++) {
        if u < dt.n_units {
            let f = (*cmd)[u].wheel_torque_nm * dt.units[u].inv_radius;
            f_group[dt.units[u].group] += f;
            f_all += f;
        }
    }
    for (var u = 0u; u < MAX_UNITS; u++) {
        if u < dt.n_units {
            var share = 1.0;
            if f_all != 0.0 {
                share = f_group[dt.units[u].group] / f_all;
            }
            (*cmd)[u].force_slope *= 1.0 - share;
        }
    }
}

struct TireForces {
    group_slip: vec4<f32>,
    wheel_slip: vec4<f32>,
    gross_n: f32,
    friction_n: f32,
    control_loss_n: f32,
    // ds/dv_w of each group through its units' limits
    slip_gain: vec4<f32>,
    // a group at its cap: the wheel-speed rise that lets go of it; else BIG
    release_dx: vec4<f32>,
}

fn pairwise(v: vec4<f32>) -> f32 {
    return (v.x + v.y) + (v.z + v.w);
}

fn group_sum(v: vec4<f32>, g: u32, wheel_group: vec4<u32>) -> f32 {
    return pairwise(select(vec4<f32>(0.0), v, wheel_group == vec4<u32>(g)));
}

// What group g of load `load` transmits when asked `want`: (slip,
// transmitted force, ds/dF: 0 where traction control caps it).
fn group_traction(dt: Drivetrain, cy: Cycle, wl: WheelLoads, weighted: vec4<f32>, g: u32, want: f32, load: f32, shape_limit: f32, v: f32) -> vec3<f32> {
    let c = globals.soil;
    let in_group = dt.wheel_group == vec4<u32>(g);
    var slip: f32;
    var transmitted: f32;
    var slip_per_n: f32;
    let axle = dt.group_axle[g];
    if cy.tire_model != TIRE_BRIXIUS {
        // load-independent ratio: the group's wheels share slip and ratio
        let y = clamp(want / load, -wl.ratio_cap, wl.ratio_cap);
        let p = cy.tire;
        let vm = globals.sim.v_min_mps;
        var dy: f32;
        if cy.tire_model == TIRE_MAGIC_FORMULA {
            slip = magic_formula_slip(y, p.b, p.c, p.d, p.e, wl.slip_cap);
            dy = magic_formula_slope(slip, p.b, p.c, p.d, p.e);
        } else {
            slip = lugre_slip(y, v, vm, wl.slip_cap, p);
            let a = abs(slip);
            dy = (lugre_ratio(a + RATIO_SLIP_STEP, v, vm, p) - lugre_ratio(a, v, vm, p)) / RATIO_SLIP_STEP;
        }
        slip_per_n = ratio_slip_per_n(y, wl.ratio_cap, load, dy);
        transmitted = y * load;
    } else if axle != GROUP_MIXED {
        // every wheel of the group on one axle: one amplitude
        let amp = wl.amplitude[2u * axle];
        let sg = axle_slip(want, load, amp, shape_limit, c);
        slip = sg.x;
        transmitted = sg.y * load;
        slip_per_n = brixius_slip_per_n((sg.y - c.gt_d) / amp, amp * load, shape_limit, c);
    } else {
        let w_sum = group_sum(weighted, g, dt.wheel_group);
        let sy = group_slip(want, load, w_sum, shape_limit, c);
        slip = sy.x;
        transmitted = pairwise(select(vec4<f32>(0.0), weighted * sy.y + wl.load_n * c.gt_d, in_group));
        slip_per_n = brixius_slip_per_n(sy.y, w_sum, shape_limit, c);
    }
    return vec3<f32>(slip, transmitted, slip_per_n);
}

fn tires(dt: Drivetrain, cy: Cycle, wl: WheelLoads, cmd: ptr<function, array<UnitTorque, 4>>, f_fric: f32, shape_limit: f32, v: f32) -> TireForces {
    let c = globals.soil;
    let load_total = pairwise(wl.load_n);
    let weighted = wl.load_n * wl.amplitude;
    var out = TireForces(vec4<f32>(0.0), vec4<f32>(0.0), 0.0, 0.0, 0.0, vec4<f32>(0.0), vec4<f32>(NO_RELEASE));
    var share_left = 1.0;
    var fric_scaled = 0.0;
    for (var g = 0u; g < MAX_GROUPS; g++) {
        if g < dt.n_groups {
            let load = group_sum(wl.load_n, g, dt.wheel_group);
            var share = load / load_total;
            if g + 1u == dt.n_groups {
                share = share_left;
            }
            share_left -= share;
            var drive = 0.0;
            var drive_slope = 0.0;
            for (var u = 0u; u < MAX_UNITS; u++) {
                if u < dt.n_units && dt.units[u].group == g {
                    drive += (*cmd)[u].wheel_torque_nm * dt.units[u].inv_radius;
                    drive_slope += (*cmd)[u].force_slope;
                }
            }
            let want = drive + f_fric * share;
            let in_group = dt.wheel_group == vec4<u32>(g);
            let gt = group_traction(dt, cy, wl, weighted, g, want, load, shape_limit, v);
            let slip = gt.x;
            let transmitted = gt.y;
            let slip_per_n = gt.z;
            out.slip_gain[g] = slip_per_n * drive_slope;
            if slip_per_n == 0.0 && drive_slope != 0.0 {
                let release = (transmitted - want) / drive_slope;
                if release > 0.0 {
                    out.release_dx[g] = release;
                }
            }
            out.wheel_slip = select(out.wheel_slip, vec4<f32>(slip), in_group);
            var scale = 1.0;
            if abs(want) > 1e-9 {
                scale = transmitted / want;
            }
            for (var u = 0u; u < MAX_UNITS; u++) {
                if u < dt.n_units && dt.units[u].group == g {
                    (*cmd)[u].torque_nm *= scale;
                }
            }
            fric_scaled += share * scale;
            out.group_slip[g] = slip;
            out.gross_n += transmitted;
        }
    }
    out.friction_n = f_fric * fric_scaled;
    return out;
}

// v_new; updates accel, f_roll and the groups' wheel speeds.
fn vehicle(dt: Drivetrain, cy: Cycle, wl: WheelLoads, d: DemandAt, tr: TireForces, st: ptr<function, LaneState>, inv_m_move: f32) -> f32 {
    let c = globals.soil;
    let sim = globals.sim;
    var rho = vec4<f32>(0.0);
    for (var w = 0u; w < 4u; w++) {
        if w > 0u && dt.mirrors_left[w] != 0u {
            rho[w] = rho[w - 1u];
        } else if cy.tire_model == TIRE_LUGRE {
            // firm ground: a constant rolling resistance
            rho[w] = wl.load_n[w] * cy.tire.rolling_resistance;
        } else {
            rho[w] = wl.load_n[w] * motion_resistance_ratio(wl.bn[w], tr.wheel_slip[w], c);
        }
    }
    let f_roll = pairwise(rho);
    let a = (tr.gross_n - f_roll - d.f_air_n - d.f_slope_n - d.draft_n) * inv_m_move;
    let v = (*st).v;
    let v_new = max(v + a * sim.dt_s, 0.0);
    (*st).accel = (v_new - v) / sim.dt_s;
    (*st).f_roll = f_roll;
    for (var g = 0u; g < MAX_GROUPS; g++) {
        if g < dt.n_groups {
            // braking slip at standstill would turn the wheels backwards: they stop
            let s = tr.group_slip[g];
            let vw = max(wheel_speed_for_slip(s, v_new, sim.v_min_mps), 0.0);
            let gain = wheel_speed_per_slip(s, v_new, sim.v_min_mps) * tr.slip_gain[g];
            (*st).group_speed[g] = next_group_speed((*st).group_speed[g], vw, gain, tr.release_dx[g]);
        }
    }
    return v_new;
}

// Slip per newton on the Brixius curve at shape y (0 at the cap).
fn brixius_slip_per_n(y: f32, weighted_n: f32, shape_limit: f32, c: Soil) -> f32 {
    if abs(y) < shape_limit {
        return 1.0 / (c.gt_c * (1.0 - abs(y)) * weighted_n);
    }
    return 0.0;
}

const RATIO_SLIP_STEP: f32 = 1e-3;
// release_dx of a group not at its cap (f32::MAX of the CPU)
const NO_RELEASE: f32 = 3.0e38;

// Slip per newton on a ratio curve of slope dy/ds (0 at the cap or where it does not rise).
fn ratio_slip_per_n(y: f32, cap: f32, load_n: f32, dy_ds: f32) -> f32 {
    if abs(y) < cap && dy_ds > 0.0 {
        return 1.0 / (dy_ds * load_n);
    }
    return 0.0;
}

// d v_w / d s of wheel_speed_for_slip at vehicle speed v.
fn wheel_speed_per_slip(s: f32, v: f32, v_min: f32) -> f32 {
    if s >= 0.0 {
        let vw = v / (1.0 - s);
        if vw >= v_min {
            return vw / (1.0 - s);
        }
        return v_min;
    }
    return max(v, v_min);
}

// One Newton step on the group speed's fixed point (lane::step::next_group_speed).
fn next_group_speed(x: f32, vw: f32, gain: f32, release_dx: f32) -> f32 {
    return x + min((vw - x) / (1.0 - min(gain, 0.0)), release_dx);
}

// The step's mid-step speed, advance and weight (cut at the end of the cycle).
struct StepSpan {
    v_mid: f32,
    dx: f32,
    frac: f32,
    w: f32,
}

fn step_span(x_m: f32, v: f32, v_new: f32, distance_m: f32) -> StepSpan {
    let dt = globals.sim.dt_s;
    let v_mid = 0.5 * (v + v_new);
    let dx = v_mid * dt;
    var frac = 1.0;
    if x_m + dx > distance_m && dx > 0.0 {
        frac = (distance_m - x_m) / dx;
    }
    return StepSpan(v_mid, dx, frac, dt * frac);
}

// The lane's energy sums for a step drawing p_bat for traction and giving
// p_wheel at the wheels; advances x.
fn vehicle_sums(span: StepSpan, tr: TireForces, d: DemandAt, v: f32, v_new: f32, p_bat: f32, p_wheel: f32, cy: Cycle, st: ptr<function, LaneState>) {
    let m = globals.tractor.mass_kg;
    let v_mid = span.v_mid;
    let w = span.w;
    (*st).e_trac = kahan_add((*st).e_trac, p_bat * w);
    (*st).e_regen = kahan_add((*st).e_regen, max(-p_bat, 0.0) * w);
    (*st).e_pto = kahan_add((*st).e_pto, d.pto_w * w);
    (*st).e_fric = kahan_add((*st).e_fric, -tr.friction_n * v_mid * w);
    (*st).e_wheel = kahan_add((*st).e_wheel, p_wheel * w);
    (*st).e_ctrl = kahan_add((*st).e_ctrl, tr.control_loss_n * v_mid * w);
    // draft includes the trailer's inertia, F_acc the tractor's
    (*st).e_prod = kahan_add(
        (*st).e_prod,
        (d.draft_n + d.f_slope_n + d.f_air_n) * v_mid * w + (m + cy.towed_mass_kg) * (v_new - v) * v_mid * span.frac,
    );
    (*st).last_frac = span.frac;
    (*st).x = kahan_add((*st).x, span.dx);
}

// Powers over the step at the mid-step speed, the step cut at the end of the
// cycle; returns the battery's traction power.
fn energy(
    dt: Drivetrain,
    lim: ptr<function, array<UnitLimit, 4>>,
    cmd: ptr<function, array<UnitTorque, 4>>,
    tr: TireForces,
    d: DemandAt,
    v: f32,
    v_new: f32,
    cy: Cycle,
    st: ptr<function, LaneState>,
) -> f32 {
    let span = step_span((*st).x.x, v, v_new, cy.distance_m);
    var vw_mid = vec4<f32>(0.0);
    for (var g = 0u; g < MAX_GROUPS; g++) {
        if g < dt.n_groups {
            vw_mid[g] = max(wheel_speed_for_slip(tr.group_slip[g], span.v_mid, globals.sim.v_min_mps), 0.0);
        }
    }
    var p_bat = 0.0;
    var p_wheel = 0.0;
    for (var u = 0u; u < MAX_UNITS; u++) {
        if u < dt.n_units {
            let unit = dt.units[u];
            let om = vw_mid[unit.group] * unit.inv_radius;
            let l = (*lim)[u];
            let t = (*cmd)[u];
            p_bat += battery_power(t.torque_nm, om * l.ratio, t.eta.electric);
            p_wheel += wheel_torque(t.torque_nm, l.ratio, t.eta.mechanical) * om;
        }
    }
    vehicle_sums(span, tr, d, v, v_new, p_bat, p_wheel, cy, st);
    return p_bat;
}

// The per-step counters (full: the drive gave less than asked).
fn step_counters(st: ptr<function, LaneState>, d: DemandAt, tr: TireForces, p: f32, full: bool, clamped: bool, in_control: bool, v_new: f32) {
    let sim = globals.sim;
    (*st).clamps += select(0u, 1u, clamped);
    (*st).throttle_sum = kahan_add((*st).throttle_sum, max(p, 0.0));
    (*st).full_steps += select(0u, 1u, full);
    (*st).stall_steps += select(0u, 1u, v_new < sim.v_min_mps && d.v_target_mps > sim.v_min_mps);
    (*st).err2 = kahan_add((*st).err2, (d.v_target_mps - v_new) * (d.v_target_mps - v_new));
    (*st).control_steps += select(0u, 1u, in_control);
    for (var w = 0u; w < 4u; w++) {
        (*st).slip_sum[w] = kahan_add((*st).slip_sum[w], tr.wheel_slip[w]);
    }
    (*st).group_slip = tr.group_slip;
}

// One step of the lane: the stages in the order of step.rs::lane_step.
fn lane_step(st: ptr<function, LaneState>, dt: Drivetrain, cy: Cycle, shape_limit: f32, m_move: f32, inv_m_move: f32) {
    let sim = globals.sim;
    let d = demand(cy, *st);
    let wl = wheel_loads(d, *st, cy);
    var lim: array<UnitLimit, 4>;
    for (var u = 0u; u < MAX_UNITS; u++) {
        if u < dt.n_units {
            lim[u] = unit_limit(dt.units[u], *st);
        }
    }
    let pf = driver(dt, &lim, d, 0.0, st, m_move);
    let p = pf.x;
    slip_control(dt, st);
    var cmd: array<UnitTorque, 4>;
    var clamped = false;
    var control_loss = 0.0;
    for (var u = 0u; u < MAX_UNITS; u++) {
        if u < dt.n_units {
            let unit = dt.units[u];
            let l = lim[u];
            let f = (*st).control[u];
            let tc = p * l.torque_max_nm * f;
            let e = chain_efficiency_at(unit, l.sp, tc);
            clamped = clamped || e.clamped;
            let tw = wheel_torque(tc, l.ratio, e.eta.mechanical);
            if f < 1.0 && tc > 0.0 {
                control_loss += tw * (1.0 - f) / f * unit.inv_radius;
            }
            cmd[u] = UnitTorque(tc, e.eta, tw, tw * unit.inv_radius * l.torque_gain);
        }
    }
    throttle_relief(dt, p, &cmd);
    var tr = tires(dt, cy, wl, &cmd, pf.y, shape_limit, (*st).v);
    tr.control_loss_n = control_loss;
    let v = (*st).v;
    let v_new = vehicle(dt, cy, wl, d, tr, st, inv_m_move);
    energy(dt, &lim, &cmd, tr, d, v, v_new, cy, st);
    var any_control = false;
    for (var u = 0u; u < MAX_UNITS; u++) {
        any_control = any_control || (u < dt.n_units && (*st).control[u] < 1.0);
    }
    step_counters(st, d, tr, p, p >= sim.full_throttle, clamped, any_control, v_new);
    (*st).v = v_new;
    (*st).steps += 1u;
}

// The state before the first step of `simulate` (LaneState::initial).
fn initial_state(cy: Cycle) -> LaneState {
    var st: LaneState;
    let v = v_target_at(cy, 0.0);
    st.v = v;
    st.group_speed = vec4<f32>(v);
    st.control = vec4<f32>(1.0);
    st.last_frac = 1.0;
    return st;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn lane_init(@builtin(global_invocation_id) gid: vec3<u32>) {
    let l = gid.x;
    if l >= batch.n_lanes {
        return;
    }
    store_state(l, initial_state(cycles[lanes[l].y]));
}

// What every step of a lane reads besides its state (lane_main, hybrid_main).
struct LaneSetup {
    candidate: u32,
    cy: Cycle,
    shape_limit: f32,
    m_move: f32,
    inv_m_move: f32,
}

fn lane_setup(l: u32) -> LaneSetup {
    let ids = lanes[l];
    let cy = cycles[ids.y];
    let m_move = globals.tractor.mass_eff_kg + cy.towed_mass_kg;
    return LaneSetup(ids.x, cy, 1.0 - exp(-globals.soil.gt_c * globals.sim.slip_limit), m_move, 1.0 / m_move);
}

// Stores the state and counts the lane done when it has finished.
fn lane_end(l: u32, st: LaneState, cy: Cycle) {
    store_state(l, st);
    if !running(st, cy) {
        atomicAdd(&done_count, 1u);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn lane_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let l = gid.x;
    if l >= batch.n_lanes {
        return;
    }
    let ls = lane_setup(l);
    let dt = drivetrains[ls.candidate];
    var st = load_state(l);
    if !running(st, ls.cy) {
        atomicAdd(&done_count, 1u);
        return;
    }
    for (var k = 0u; k < batch.steps; k++) {
        if !running(st, ls.cy) {
            break;
        }
        lane_step(&st, dt, ls.cy, ls.shape_limit, ls.m_move, ls.inv_m_move);
    }
    lane_end(l, st, ls.cy);
}
