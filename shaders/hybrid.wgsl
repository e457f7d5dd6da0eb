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

// ShepherdPack::soc_step: SOC − i·dt/(3600·Q_pack).
fn soc_step(b: ShepherdPack, soc: f32, current_a: f32, dt_s: f32) -> f32 {
    return soc - current_a * dt_s / (3600.0 * b.capacity_ah);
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

fn couple(torque_1_nm: f32, ratio_1: f32, torque_2_nm: f32, ratio_2: f32, eta: f32) -> f32 {
    return stage_output_torque(torque_1_nm, ratio_1, eta) + stage_output_torque(torque_2_nm, ratio_2, eta);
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
