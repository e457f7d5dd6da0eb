// Hybrid lane components (src/model/hybrid, docs/model.md §9), f32 twins of
// the Rust functions of the same name; tests/gpu.rs pairs each one. Compiled
// into the kernel after lane.wgsl (it uses the machine-map lookups there).

const CVT_STEPS: u32 = 32u;
// The engine map's set in the maps texture and `globals.grids` (after the machines).
const ENGINE_MAP: u32 = 2u;
const MODE_BATTERY: u32 = 0u;
const MODE_HYBRID: u32 = 1u;
const MODE_MAX: u32 = 2u;

struct ShepherdPack {     // GpuShepherdPack (battery::ShepherdPack), 48 bytes
    n_series: f32,
    cell_e0_v: f32,
    cell_k_v: f32,
    cell_a_v: f32,
    cell_b_per_ah: f32,
    cell_capacity_ah: f32,
    r_pack_ohm: f32,
    capacity_ah: f32,
    discharge_max_w: f32,
    charge_max_w: f32,
    soc_min: f32,
    soc_max: f32,
}

struct Supervisor {       // GpuSupervisor (supervisor::Supervisor), 32 bytes
    p_d_min_w: f32,
    p_d_opt_w: f32,
    soc_low: f32,
    soc_upp: f32,
    p_b_max_w: f32,
    eta_gen: f32,
    p_gen_max_w: f32,
    _pad0: f32,
}

struct Amt {              // GpuAmt (transmission::Amt), 32 bytes
    ratio_1: f32,
    ratio_2: f32,
    shift_up_mps: f32,
    shift_down_mps: f32,
    eta: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

struct Cvt {              // GpuCvt (transmission::Cvt), 16 bytes
    ratio_min: f32,
    ratio_max: f32,
    eta: f32,
    _pad0: f32,
}

struct PlanetarySet {     // GpuPlanetarySet (planetary::PlanetarySet), 16 bytes
    k: f32,
    eta0: f32,
    _pad0: f32,
    _pad1: f32,
}

struct Generator {        // GpuGenerator (generator::Generator), 16 bytes
    k: f32,
    ratio: f32,
    machine: u32,
    _pad0: u32,
}

// ---- battery.rs -------------------------------------------------------------

// ShepherdPack::ocv: N_s·(E₀ − K/SOC + A·e^(−B·Q·(1 − SOC))).
fn shepherd_ocv(b: ShepherdPack, soc: f32) -> f32 {
    let it = (1.0 - soc) * b.cell_capacity_ah;
    return b.n_series * (b.cell_e0_v - b.cell_k_v / soc + b.cell_a_v * exp(-b.cell_b_per_ah * it));
}

struct BatteryPoint {
    current_a: f32,
    ocv_v: f32,
    voltage_v: f32,
    power_w: f32,
    loss_w: f32,
    limited: bool,
}

// ShepherdPack::current_for_power: limits, then i = 2P/(E + √(E² − 4RP)).
fn battery_current_for_power(b: ShepherdPack, soc: f32, power_w: f32) -> BatteryPoint {
    var p = clamp(power_w, -b.charge_max_w, b.discharge_max_w);
    if (p > 0.0 && soc <= b.soc_min) || (p < 0.0 && soc >= b.soc_max) {
        p = 0.0;
    }
    let e = shepherd_ocv(b, soc);
    let r = b.r_pack_ohm;
    p = min(p, e * e / (4.0 * r));
    let d = max(e * e - 4.0 * r * p, 0.0);
    let i = 2.0 * p / (e + sqrt(d));
    return BatteryPoint(i, e, e - r * i, p, r * i * i, p != power_w);
}

// ---- engine.rs --------------------------------------------------------------

// torque_step: T + (T_cmd − T)·(1 − e^(−dt/τ)).
fn engine_torque_step(torque_nm: f32, torque_cmd_nm: f32, dt_s: f32, tau_s: f32) -> f32 {
    return torque_nm + (torque_cmd_nm - torque_nm) * (1.0 - exp(-dt_s / tau_s));
}

// fuel_mass_flow_kg_s: P/(H_u·η), 0 for P ≤ 0.
fn fuel_mass_flow(power_w: f32, eta: f32, fuel_lhv_mj_kg: f32) -> f32 {
    if power_w <= 0.0 {
        return 0.0;
    }
    return power_w / (fuel_lhv_mj_kg * 1e6 * max(eta, 1e-6));
}

// EngineSize::torque_max: k·T_max,ref(n), linear between grid speeds.
fn engine_torque_max(k: f32, speed_rpm: f32) -> f32 {
    return k * envelope_torque_max(ENGINE_MAP, speed_rpm);
}

// EngineSize::efficiency: η_ref(n, T/k), T/k clamped to [0, T_max,ref(n)].
fn engine_efficiency(k: f32, speed_rpm: f32, torque_nm: f32) -> f32 {
    let sp = at_speed(ENGINE_MAP, speed_rpm);
    let g = globals.grids[ENGINE_MAP];
    let t = grid_cell(clamp(torque_nm / k, 0.0, sp.torque_max_ref_nm), g.torque_step_nm, g.n_torque);
    return bilinear(ENGINE_MAP, Cell(sp.i, t.i, sp.a, t.w))[CHANNEL_MOTOR];
}

// fuel_at_point_kg_s: the flow at (n, T), T held at ≥ k·ΔT; 0 when n ≤ 0.
fn fuel_at_point(k: f32, fuel_lhv_mj_kg: f32, speed_rpm: f32, torque_nm: f32) -> f32 {
    if speed_rpm <= 0.0 {
        return 0.0;
    }
    let t = max(torque_nm, k * globals.grids[ENGINE_MAP].torque_step_nm);
    return fuel_mass_flow(t * speed_rpm * PI / 30.0, engine_efficiency(k, speed_rpm, t), fuel_lhv_mj_kg);
}

struct OperatingPoint {
    speed_rpm: f32,
    torque_nm: f32,
    power_w: f32,
    eta: f32,
    clamped: bool,
}

// best_operating_point_within: over the map's grid speeds in [max(n_lo, idle),
// min(n_hi, rated)], T = P/ω within full load, the highest η (the lowest speed
// on a tie); none carries P: full load at the lowest speed within 1e-6 of the
// most power; an empty
// window: the grid speed nearest to it.
fn best_operating_point_within(k: f32, idle_rpm: f32, rated_rpm: f32, power_w: f32, n_lo: f32, n_hi: f32) -> OperatingPoint {
    if power_w <= 0.0 {
        return OperatingPoint(0.0, 0.0, 0.0, 0.0, false);
    }
    let g = globals.grids[ENGINE_MAP];
    let env = ENGINE_MAP * LAYERS_PER_MACHINE + LAYER_ENVELOPE;
    let tol = 1e-3 * g.speed_step_rpm;
    let lo = max(n_lo, idle_rpm);
    let hi = min(n_hi, rated_rpm);
    if lo <= hi + tol {
        var best = OperatingPoint(0.0, 0.0, 0.0, 0.0, false);
        var have_best = false;
        var strongest = OperatingPoint(0.0, 0.0, 0.0, 0.0, true);
        for (var i = 0u; i < g.n_speed; i++) {
            let n = f32(i) * g.speed_step_rpm;
            if n < lo - tol || n > hi + tol {
                continue;
            }
            let w = n * PI / 30.0;
            let t_max = k * texel(env, i, 0u).x;
            if t_max * w > strongest.power_w * (1.0 + 1e-6) {
                strongest = OperatingPoint(n, t_max, t_max * w, engine_efficiency(k, n, t_max), true);
            }
            let t = power_w / w;
            if t > t_max {
                continue;
            }
            let eta = engine_efficiency(k, n, t);
            if !have_best || eta > best.eta {
                best = OperatingPoint(n, t, power_w, eta, false);
                have_best = true;
            }
        }
        if have_best {
            return best;
        }
        if strongest.power_w > 0.0 {
            return strongest;
        }
    }
    var n_target = lo;
    if lo > hi {
        n_target = min(lo, rated_rpm);
    }
    let i = min(u32(round(n_target / g.speed_step_rpm)), g.n_speed - 1u);
    let n = f32(i) * g.speed_step_rpm;
    let w = n * PI / 30.0;
    let t = min(power_w / w, k * texel(env, i, 0u).x);
    return OperatingPoint(n, t, t * w, engine_efficiency(k, n, t), true);
}

// ---- supervisor.rs ----------------------------------------------------------

// Supervisor::mode.
fn supervisor_mode(s: Supervisor, soc: f32, demand_w: f32, last: u32) -> u32 {
    if demand_w > s.eta_gen * s.p_d_opt_w + s.p_b_max_w {
        return MODE_MAX;
    }
    var stay_off = soc >= s.soc_upp;
    if last == MODE_BATTERY {
        stay_off = soc > s.soc_low;
    }
    return select(MODE_HYBRID, MODE_BATTERY, demand_w <= s.p_d_min_w && stay_off);
}

// Supervisor::generator_power.
fn supervisor_generator_power(s: Supervisor, mode: u32, soc: f32, demand_w: f32) -> f32 {
    if mode == MODE_BATTERY {
        return 0.0;
    }
    if mode == MODE_MAX {
        return min(s.p_gen_max_w, demand_w);
    }
    var p = s.eta_gen * s.p_d_opt_w;
    if soc >= s.soc_upp {
        p = min(p, max(demand_w, 0.0));
    }
    return max(min(p, demand_w + s.p_b_max_w), 0.0);
}

// ---- transmission.rs --------------------------------------------------------

fn stage_output_torque(torque_in_nm: f32, ratio: f32, eta: f32) -> f32 {
    if torque_in_nm >= 0.0 {
        return torque_in_nm * ratio * eta;
    }
    return torque_in_nm * ratio / eta;
}

fn stage_input_torque(torque_out_nm: f32, ratio: f32, eta: f32) -> f32 {
    if torque_out_nm >= 0.0 {
        return torque_out_nm / (ratio * eta);
    }
    return torque_out_nm * eta / ratio;
}

// Amt::gear (0-based), with hysteresis between the two thresholds.
fn amt_gear(a: Amt, v_mps: f32, gear_prev: u32) -> u32 {
    if gear_prev == 0u {
        return select(0u, 1u, v_mps >= a.shift_up_mps);
    }
    return select(1u, 0u, v_mps < a.shift_down_mps);
}

// Cvt::ratio: r_min·(r_max/r_min)^(m/(N − 1)).
fn cvt_ratio(c: Cvt, m: u32) -> f32 {
    return c.ratio_min * pow(c.ratio_max / c.ratio_min, f32(m) / f32(CVT_STEPS - 1u));
}

struct CvtChoice {
    index: u32,
    ratio: f32,
    motor_speed_rpm: f32,
    motor_torque_nm: f32,
    eta_electric: f32,
    feasible: bool,
}

// η_inverter·η_motor of machine m at the speed cell sp and reference torque t_ref.
fn electric_eta_at(m: u32, sp: SpeedPoint, t_ref: f32) -> f32 {
    let g = globals.grids[m];
    let t = grid_cell(t_ref, g.torque_step_nm, g.n_torque);
    let eta = bilinear(m, Cell(sp.i, t.i, sp.a, t.w));
    return eta[CHANNEL_MOTOR] * eta[CHANNEL_INVERTER];
}

// Cvt::choose: the most efficient grid ratio that carries the torque within
// n_max (the first on a tie); else the strongest within n_max; else r_min.
fn cvt_choose(c: Cvt, m: u32, k: f32, n_max: f32, out_speed_rpm: f32, out_torque_nm: f32) -> CvtChoice {
    var best = CvtChoice(0u, c.ratio_min, abs(out_speed_rpm) * c.ratio_min, 0.0, 0.0, false);
    var have_best = false;
    var strongest = best;
    var capacity_best = 0.0;
    var have_strongest = false;
    for (var i = 0u; i < CVT_STEPS; i++) {
        let r = cvt_ratio(c, i);
        let n = abs(out_speed_rpm) * r;
        if n > n_max * (1.0 + 1e-6) {
            continue;
        }
        let sp = at_speed(m, n);
        let t_env = k * sp.torque_max_ref_nm;
        let t_m = stage_input_torque(out_torque_nm, r, c.eta);
        if abs(t_m) <= t_env * (1.0 + ENVELOPE_TOLERANCE) {
            let eta = electric_eta_at(m, sp, abs(t_m) / k);
            if !have_best || eta > best.eta_electric {
                best = CvtChoice(i, r, n, t_m, eta, true);
                have_best = true;
            }
        } else {
            let capacity = stage_output_torque(t_env, r, c.eta);
            if !have_strongest || capacity > capacity_best {
                capacity_best = capacity;
                let t_sign = select(t_env, -t_env, t_m < 0.0);
                strongest = CvtChoice(i, r, n, t_sign, electric_eta_at(m, sp, t_env / k), false);
                have_strongest = true;
            }
        }
    }
    if have_best {
        return best;
    }
    return strongest;
}

// ---- planetary.rs -----------------------------------------------------------

struct SplitPoint {
    generator_speed_rpm: f32,
    generator_torque_nm: f32,
    ring_output_nm: f32,
}

// single_split: engine on the carrier, generator on the sun, ring on the output.
// ω_S = (1 + k)·ω_C − k·ω_R; T_S = −T_C/(1 + k·η^±1), T_R = k·η^±1·T_S with the
// loss on the side the carrier-frame power flows.
fn single_split(ps: PlanetarySet, engine_speed_rpm: f32, engine_torque_nm: f32, ring_speed_rpm: f32) -> SplitPoint {
    let sun = (1.0 + ps.k) * engine_speed_rpm - ps.k * ring_speed_rpm;
    let rel = -engine_torque_nm * (sun - engine_speed_rpm);
    var ratio = ps.k;
    if rel > 0.0 {
        ratio = ps.k * ps.eta0;
    } else if rel < 0.0 {
        ratio = ps.k / ps.eta0;
    }
    let t_sun = -engine_torque_nm / (1.0 + ratio);
    return SplitPoint(sun, t_sun, -ratio * t_sun);
}

// ---- generator.rs and the hybrid lane's helpers (lane.rs) -------------------

// Generator::shaft_torque_max: k·T_max(n·i)·i on the engine side.
fn generator_shaft_torque_max(g: Generator, engine_speed_rpm: f32) -> f32 {
    return g.k * at_speed(g.machine, engine_speed_rpm * g.ratio).torque_max_ref_nm * g.ratio;
}

struct GeneratorPoint {
    electric_w: f32,
    speed_rpm: f32,
    torque_nm: f32,
    eta_electric: f32,
    clamped: bool,
}

// Generator::electric_power: T_g·ω_g·η_el for an engine-side torque ≥ 0.
fn generator_electric_power(g: Generator, shaft_torque_nm: f32, engine_speed_rpm: f32) -> GeneratorPoint {
    let n = engine_speed_rpm * g.ratio;
    let sp = at_speed(g.machine, n);
    let t_env = g.k * sp.torque_max_ref_nm;
    let t0 = max(shaft_torque_nm / g.ratio, 0.0);
    let clamped = t0 > t_env * (1.0 + ENVELOPE_TOLERANCE);
    let t = min(t0, t_env);
    let eta = electric_eta_at(g.machine, sp, t / g.k);
    return GeneratorPoint(t * n * PI / 30.0 * eta, n, t, eta, clamped);
}

// machine_eta: η_inverter·η_motor of machine m scaled by k at |n|, |T| clamped.
fn machine_eta(m: u32, k: f32, speed_rpm: f32, torque_nm: f32) -> f32 {
    let sp = at_speed(m, abs(speed_rpm));
    return electric_eta_at(m, sp, min(abs(torque_nm) / k, sp.torque_max_ref_nm));
}

// generator_electric: P·η generating (P > 0 in), P/η motoring.
fn generator_electric(p_mech_in_w: f32, eta: f32) -> f32 {
    if p_mech_in_w >= 0.0 {
        return p_mech_in_w * eta;
    }
    return p_mech_in_w / max(eta, ETA_FLOOR);
}

// motor_torque_for_wheel: the inverse of wheel_torque for a wheel force.
fn motor_torque_for_wheel(force_n: f32, radius_m: f32, ratio: f32, eta_mech: f32) -> f32 {
    let tw = force_n * radius_m;
    if tw >= 0.0 {
        return tw / (ratio * max(eta_mech, ETA_FLOOR));
    }
    return tw * max(eta_mech, ETA_GENERATING_FLOOR) / ratio;
}

// ---- lane.rs: the hybrid lane ----------------------------------------------

const HYBRID_SERIES_AMT: u32 = 0u;
const HYBRID_SERIES_CVT: u32 = 1u;
const HYBRID_POWER_SPLIT_1: u32 = 2u;
const HYBRID_POWER_SPLIT_2: u32 = 3u;
const RPM: f32 = 30.0 / PI;

struct HybridTrain {      // GpuHybrid (HybridTrain), 208 bytes
    kind: u32,
    engine_k: f32,
    tau_s: f32,
    fuel_lhv_mj_kg: f32,
    idle_rpm: f32,
    rated_rpm: f32,
    soc_initial: f32,
    out_ratio: f32,
    eta_axle: f32,
    generator_max_rpm: f32,
    motor_max_rpm: f32,
    aux_w: f32,
    generator: Generator,
    pack: ShepherdPack,
    supervisor: Supervisor,
    amt: Amt,
    cvt: Cvt,
    planetary: PlanetarySet,
}

// Indexed by candidate, as `drivetrains`.
@group(0) @binding(10) var<storage, read> hybrids: array<HybridTrain>;

// HybridState and HybridSums (SOC and sums as Kahan pairs).
struct HybridLaneState {
    soc: vec2<f32>,
    engine_speed: f32,
    engine_torque: f32,
    demand_w: f32,
    out_torque: f32,
    fuel: vec2<f32>,
    e_engine: vec2<f32>,
    e_generator: vec2<f32>,
    e_ring: vec2<f32>,
    e_set_loss: vec2<f32>,
    e_bat_out: vec2<f32>,
    e_bat_in: vec2<f32>,
    e_bat_chem: vec2<f32>,
    e_bat_loss: vec2<f32>,
    e_motor_el_in: vec2<f32>,
    e_motor_mech_out: vec2<f32>,
    e_motor_mech_in: vec2<f32>,
    e_motor_el_rec: vec2<f32>,
    e_unserved: vec2<f32>,
    e_dumped: vec2<f32>,
    e_motor_el: vec2<f32>,
    e_gen_loss: vec2<f32>,
    e_trans_loss: vec2<f32>,
    mode: u32,
    gear: u32,
    mode_steps: array<u32, 3>,
}

fn is_split(h: HybridTrain) -> bool {
    return h.kind == HYBRID_POWER_SPLIT_1 || h.kind == HYBRID_POWER_SPLIT_2;
}

// engine_stage: the supervisor's mode and power, the engine's point (in a
// split within the speeds the sun's generator can turn at) and its lagged
// torque; false when the engine is off.
fn hybrid_engine(h: HybridTrain, hs: ptr<function, HybridLaneState>, ring_rpm: f32) -> bool {
    let sup = h.supervisor;
    let soc = (*hs).soc.x;
    let mode = supervisor_mode(sup, soc, (*hs).demand_w, (*hs).mode);
    (*hs).mode = mode;
    let p_e = supervisor_generator_power(sup, mode, soc, (*hs).demand_w) / sup.eta_gen;
    if mode == MODE_BATTERY || p_e <= 0.0 {
        (*hs).engine_speed = 0.0;
        (*hs).engine_torque = 0.0;
        return false;
    }
    var lo = 0.0;
    var hi = 3.0e38;
    let kk = h.planetary.k;
    if is_split(h) {
        lo = (kk * ring_rpm - h.generator_max_rpm) / (1.0 + kk);
        hi = (h.generator_max_rpm + kk * ring_rpm) / (1.0 + kk);
    }
    let op = best_operating_point_within(h.engine_k, h.idle_rpm, h.rated_rpm, p_e, lo, hi);
    let n = op.speed_rpm;
    var t_cap = engine_torque_max(h.engine_k, n);
    if is_split(h) {
        let n_sun = (1.0 + kk) * n - kk * ring_rpm;
        let t_sun = h.generator.k * at_speed(h.generator.machine, abs(n_sun)).torque_max_ref_nm;
        t_cap = min(t_cap, t_sun * (1.0 + kk));
    } else {
        t_cap = min(t_cap, generator_shaft_torque_max(h.generator, n));
    }
    (*hs).engine_speed = n;
    (*hs).engine_torque = min(engine_torque_step((*hs).engine_torque, min(op.torque_nm, t_cap), globals.sim.dt_s, h.tau_s), t_cap);
    return true;
}

// motor_ratio: the AMT's gear, the CVT's choice or the fixed ratio.
fn hybrid_motor_ratio(h: HybridTrain, u: Unit, hs: ptr<function, HybridLaneState>, v_mps: f32, wheel_rpm: f32) -> f32 {
    if h.kind == HYBRID_SERIES_AMT {
        (*hs).gear = amt_gear(h.amt, v_mps, (*hs).gear);
        return u.ratio[(*hs).gear];
    }
    if h.kind == HYBRID_SERIES_CVT {
        let c = cvt_choose(h.cvt, u.machine, u.k, h.motor_max_rpm, wheel_rpm * h.out_ratio, (*hs).out_torque);
        return c.ratio * h.out_ratio;
    }
    return u.ratio[0];
}

// The engine side's powers over the step: (engine shaft, generator electric,
// ring) in W; adds the set's and generator's losses.
fn hybrid_generation(h: HybridTrain, hs: ptr<function, HybridLaneState>, engine_on: bool, sp: SplitPoint, om_w: f32, w: f32) -> vec3<f32> {
    if !engine_on {
        return vec3<f32>(0.0);
    }
    let n_e = (*hs).engine_speed;
    let t_e = (*hs).engine_torque;
    let om_e = n_e / RPM;
    if is_split(h) {
        // the sun's speed at the mid-step ring speed, the torques of the step
        let om_ring = om_w * h.out_ratio;
        let om_sun = (1.0 + h.planetary.k) * om_e - h.planetary.k * om_ring;
        let p_gen_mech = -sp.generator_torque_nm * om_sun;
        let eta = machine_eta(h.generator.machine, h.generator.k, om_sun * RPM, sp.generator_torque_nm);
        let p_ring = sp.ring_output_nm * om_ring;
        let p_e = t_e * om_e;
        let p_el = generator_electric(p_gen_mech, eta);
        (*hs).e_set_loss = kahan_add((*hs).e_set_loss, (p_e - p_gen_mech - p_ring) * w);
        (*hs).e_gen_loss = kahan_add((*hs).e_gen_loss, (p_gen_mech - p_el) * w);
        return vec3<f32>(p_e, p_el, p_ring);
    }
    let g = generator_electric_power(h.generator, t_e, n_e);
    // the shaft torque it takes is what it holds (its envelope clamps)
    let p_in = g.torque_nm * h.generator.ratio * om_e;
    (*hs).e_gen_loss = kahan_add((*hs).e_gen_loss, (p_in - g.electric_w) * w);
    return vec3<f32>(p_in, g.electric_w, 0.0);
}

struct HybridDrive {
    p: f32,
    factor: f32,
    t_m: f32,
    eta_m: ChainEta,
    clamped: bool,
    tr: TireForces,
}

// hybrid_drive: driver, slip control and tires; the motor makes up what the
// engine's force f_eng does not give, a cut falls on the motor.
fn hybrid_drive(dt: Drivetrain, cy: Cycle, d: DemandAt, wl: WheelLoads, lim: ptr<function, array<UnitLimit, 4>>, f_eng: f32, shape_limit: f32, m_move: f32, st: ptr<function, LaneState>) -> HybridDrive {
    let unit = dt.units[0];
    let r = unit.radius_m;
    let inv_r = unit.inv_radius;
    let spd = (*lim)[0].sp;
    let t_max = (*lim)[0].torque_max_nm;
    let ratio = (*lim)[0].ratio;
    let pf = driver(dt, lim, d, f_eng, st, m_move);
    let p = pf.x;
    slip_control(dt, st);
    let factor = (*st).control[0];
    let tc = p * t_max * factor;
    let e0 = chain_efficiency_at(unit, spd, tc);
    var clamped = e0.clamped;
    let tw = wheel_torque(tc, ratio, e0.eta.mechanical);
    var control_loss = 0.0;
    if factor < 1.0 && tc > 0.0 {
        control_loss = tw * (1.0 - factor) / factor * inv_r;
    }
    var cmd: array<UnitTorque, 4>;
    cmd[0] = UnitTorque(tc, e0.eta, tw + f_eng * r, tw * inv_r * (*lim)[0].torque_gain);
    throttle_relief(dt, p, &cmd);
    var tr = tires(dt, cy, wl, &cmd, pf.y, shape_limit, (*st).v);
    tr.control_loss_n = control_loss;
    let want = tw * inv_r + f_eng;
    let drive_n = tr.gross_n - tr.friction_n;
    var t_m = tc;
    var eta_m = e0.eta;
    // (f32: a relative change above rounding, the CPU's 1e-9 in f64)
    if abs(drive_n - want) > 1e-6 * max(abs(want), 1.0) {
        t_m = motor_torque_for_wheel(drive_n - f_eng, r, ratio, e0.eta.mechanical);
        let e1 = chain_efficiency_at(unit, spd, t_m);
        clamped = clamped || e1.clamped;
        eta_m = e1.eta;
    }
    return HybridDrive(p, factor, t_m, eta_m, clamped, tr);
}

// hybrid_bus: P_bat = P_motor + P_PTO + P_aux − P_gen through the pack (SOC),
// fuel, the supervisor's next demand and the hybrid sums; (pack power,
// unserved ? 1 : 0).
fn hybrid_bus(h: HybridTrain, d: DemandAt, motor_mech_w: f32, motor_el_w: f32, gen: vec3<f32>, engine_on: bool, w: f32, hs: ptr<function, HybridLaneState>) -> vec2<f32> {
    let p_load = motor_el_w + d.pto_w + h.aux_w - gen.y;
    let b = battery_current_for_power(h.pack, (*hs).soc.x, p_load);
    let short = p_load - b.power_w;
    // 1e-5, not the CPU's 1e-6: the f32 solve is good to a few 1e-7 relative,
    // and a false 'unserved' step counts as full throttle (feasibility).
    let unserved = short > 1e-5 * max(abs(p_load), 1.0);
    (*hs).soc = kahan_add((*hs).soc, -b.current_a * w / (3600.0 * h.pack.capacity_ah));
    var fuel = 0.0;
    if engine_on {
        fuel = fuel_at_point(h.engine_k, h.fuel_lhv_mj_kg, (*hs).engine_speed, max((*hs).engine_torque, 0.0));
    }
    (*hs).demand_w = motor_el_w + d.pto_w + h.aux_w + h.supervisor.eta_gen * gen.z;
    (*hs).fuel = kahan_add((*hs).fuel, fuel * w);
    (*hs).e_engine = kahan_add((*hs).e_engine, gen.x * w);
    (*hs).e_generator = kahan_add((*hs).e_generator, gen.y * w);
    (*hs).e_ring = kahan_add((*hs).e_ring, gen.z * w);
    (*hs).e_bat_out = kahan_add((*hs).e_bat_out, max(b.power_w, 0.0) * w);
    (*hs).e_bat_in = kahan_add((*hs).e_bat_in, max(-b.power_w, 0.0) * w);
    (*hs).e_bat_chem = kahan_add((*hs).e_bat_chem, b.ocv_v * b.current_a * w);
    (*hs).e_bat_loss = kahan_add((*hs).e_bat_loss, b.loss_w * w);
    if motor_mech_w >= 0.0 {
        (*hs).e_motor_el_in = kahan_add((*hs).e_motor_el_in, motor_el_w * w);
        (*hs).e_motor_mech_out = kahan_add((*hs).e_motor_mech_out, motor_mech_w * w);
    } else {
        (*hs).e_motor_mech_in = kahan_add((*hs).e_motor_mech_in, -motor_mech_w * w);
        (*hs).e_motor_el_rec = kahan_add((*hs).e_motor_el_rec, -motor_el_w * w);
    }
    if short > 0.0 {
        (*hs).e_unserved = kahan_add((*hs).e_unserved, short * w);
    } else {
        (*hs).e_dumped = kahan_add((*hs).e_dumped, -short * w);
    }
    (*hs).mode_steps[(*hs).mode] += 1u;
    (*hs).e_motor_el = kahan_add((*hs).e_motor_el, motor_el_w * w);
    return vec2<f32>(b.power_w, select(0.0, 1.0, unserved));
}

// One step of a hybrid lane: hybrid_step of lane.rs, stage for stage.
fn hybrid_step(st: ptr<function, LaneState>, hs: ptr<function, HybridLaneState>, dt: Drivetrain, h: HybridTrain, cy: Cycle, shape_limit: f32, m_move: f32, inv_m_move: f32) {
    let sim = globals.sim;
    let unit = dt.units[0];
    let r = unit.radius_m;
    let inv_r = unit.inv_radius;
    let d = demand(cy, *st);
    let wl = wheel_loads(d, *st, cy);

    // Transmission, motor limit, engine; a split's ring force at the wheels.
    let wheel_rpm = (*st).group_speed[0] * inv_r * RPM;
    let ratio = hybrid_motor_ratio(h, unit, hs, (*st).v, wheel_rpm);
    let n_m = motor_speed_rpm((*st).group_speed[0], r, ratio);
    let spd = at_speed(unit.machine, n_m);
    let ring_rpm = wheel_rpm * h.out_ratio;
    let engine_on = hybrid_engine(h, hs, ring_rpm);
    var sp = SplitPoint(0.0, 0.0, 0.0);
    var f_eng = 0.0;
    if is_split(h) && engine_on {
        sp = single_split(h.planetary, (*hs).engine_speed, (*hs).engine_torque, ring_rpm);
        f_eng = wheel_torque(sp.ring_output_nm, h.out_ratio, h.eta_axle) * inv_r;
    }

    var lim: array<UnitLimit, 4>;
    lim[0] = unit_limit_at(unit, n_m, spd, ratio, (*hs).gear);
    let dr = hybrid_drive(dt, cy, d, wl, &lim, f_eng, shape_limit, m_move, st);
    let v = (*st).v;
    let v_new = vehicle(dt, cy, wl, d, dr.tr, st, inv_m_move);

    // Energy at the mid-step speeds.
    let span = step_span((*st).x.x, v, v_new, cy.distance_m);
    let vw_mid = max(wheel_speed_for_slip(dr.tr.group_slip[0], span.v_mid, sim.v_min_mps), 0.0);
    let om_w = vw_mid * inv_r;
    let om_m = om_w * ratio;
    let motor_mech = dr.t_m * om_m;
    let motor_el = battery_power(dr.t_m, om_m, dr.eta_m.electric);
    let tw_m = wheel_torque(dr.t_m, ratio, dr.eta_m.mechanical);
    let gen = hybrid_generation(h, hs, engine_on, sp, om_w, span.w);
    let bus = hybrid_bus(h, d, motor_mech, motor_el, gen, engine_on, span.w, hs);
    (*hs).out_torque = stage_output_torque(dr.t_m, ratio / h.out_ratio, h.cvt.eta);
    // motor path T·ω_m − T_w·ω_w; ring path T_R·ω_R·(1 − η_axle)
    let p_wheel_eng = f_eng * r * om_w;
    (*hs).e_trans_loss = kahan_add((*hs).e_trans_loss, (motor_mech - tw_m * om_w + gen.z - p_wheel_eng) * span.w);
    vehicle_sums(span, dr.tr, d, v, v_new, motor_el, (tw_m + f_eng * r) * om_w, cy, st);
    step_counters(st, d, dr.tr, dr.p, dr.p >= sim.full_throttle || bus.y > 0.0, dr.clamped, dr.factor < 1.0, v_new);
    (*st).v = v_new;
    (*st).steps += 1u;
}

// HybridState::initial.
fn hybrid_initial(h: HybridTrain) -> HybridLaneState {
    var hs: HybridLaneState;
    hs.soc = vec2<f32>(h.soc_initial, 0.0);
    hs.mode = MODE_BATTERY;
    return hs;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn hybrid_init(@builtin(global_invocation_id) gid: vec3<u32>) {
    let l = gid.x;
    if l >= batch.n_lanes {
        return;
    }
    let ids = lanes[l];
    store_state(l, initial_state(cycles[ids.y]));
    store_hybrid_state(l, hybrid_initial(hybrids[ids.x]));
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn hybrid_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let l = gid.x;
    if l >= batch.n_lanes {
        return;
    }
    let ls = lane_setup(l);
    let dt = drivetrains[ls.candidate];
    let h = hybrids[ls.candidate];
    var st = load_state(l);
    if !running(st, ls.cy) {
        atomicAdd(&done_count, 1u);
        return;
    }
    var hs = load_hybrid_state(l);
    for (var k = 0u; k < batch.steps; k++) {
        if !running(st, ls.cy) {
            break;
        }
        hybrid_step(&st, &hs, dt, h, ls.cy, ls.shape_limit, ls.m_move, ls.inv_m_move);
    }
    store_hybrid_state(l, hs);
    lane_end(l, st, ls.cy);
}
