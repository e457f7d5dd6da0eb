//! The lane state on the device, declared once: the SoA field table below is
//! the source of `shaders/generated/state.wgsl` (`load_state`/`store_state`)
//! and of the offsets the read-back uses. tests/shaders.rs fails when the
//! committed WGSL differs from what `state_wgsl()` generates
//! (`UPDATE_FIXTURES=1` rewrites it). A second table, the hybrid lane's own
//! state (`HybridLaneState`), is stored after it in the same buffers.

use crate::model::hybrid::lane::{HybridState, HybridSums};
use crate::model::hybrid::supervisor::Mode;
use crate::model::lane::LaneSums;

/// How a `LaneState` member is stored: one f32, a Kahan (sum, compensation)
/// pair, a vec4 of f32, four Kahan pairs, or one u32.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    F,
    Kahan,
    Vec4,
    Kahan4,
    U,
    /// Three u32 (array<u32, 3>).
    U3,
}

impl Kind {
    /// f32 (or u32) slots the member takes.
    pub const fn slots(self) -> u32 {
        match self {
            Kind::F | Kind::U => 1,
            Kind::Kahan => 2,
            Kind::U3 => 3,
            Kind::Vec4 => 4,
            Kind::Kahan4 => 8,
        }
    }
    pub const fn is_u(self) -> bool {
        matches!(self, Kind::U | Kind::U3)
    }
}

/// Members of the WGSL `LaneState`, in storage order (f32 fields first, then u32).
pub const FIELDS: &[(&str, Kind)] = &[
    ("v", Kind::F),
    ("x", Kind::Kahan),
    ("accel", Kind::F),
    ("integral", Kind::F),
    ("f_roll", Kind::F),
    ("last_frac", Kind::F),
    ("group_speed", Kind::Vec4),
    ("control", Kind::Vec4),
    ("group_slip", Kind::Vec4),
    ("e_trac", Kind::Kahan),
    ("e_regen", Kind::Kahan),
    ("e_pto", Kind::Kahan),
    ("e_fric", Kind::Kahan),
    ("e_wheel", Kind::Kahan),
    ("e_prod", Kind::Kahan),
    ("e_ctrl", Kind::Kahan),
    ("throttle_sum", Kind::Kahan),
    ("err2", Kind::Kahan),
    ("slip_sum", Kind::Kahan4),
    ("steps", Kind::U),
    ("full_steps", Kind::U),
    ("stall_steps", Kind::U),
    ("control_steps", Kind::U),
    ("clamps", Kind::U),
];

/// Members of the WGSL `HybridLaneState` (hybrid lanes only; `HybridState`
/// and `HybridSums` of src/model/hybrid/lane.rs), stored after `FIELDS`.
pub const HYBRID_FIELDS: &[(&str, Kind)] = &[
    ("soc", Kind::Kahan),
    ("engine_speed", Kind::F),
    ("engine_torque", Kind::F),
    ("demand_w", Kind::F),
    ("out_torque", Kind::F),
    ("fuel", Kind::Kahan),
    ("e_engine", Kind::Kahan),
    ("e_generator", Kind::Kahan),
    ("e_ring", Kind::Kahan),
    ("e_set_loss", Kind::Kahan),
    ("e_bat_out", Kind::Kahan),
    ("e_bat_in", Kind::Kahan),
    ("e_bat_chem", Kind::Kahan),
    ("e_bat_loss", Kind::Kahan),
    ("e_motor_el_in", Kind::Kahan),
    ("e_motor_mech_out", Kind::Kahan),
    ("e_motor_mech_in", Kind::Kahan),
    ("e_motor_el_rec", Kind::Kahan),
    ("e_unserved", Kind::Kahan),
    ("e_dumped", Kind::Kahan),
    ("e_motor_el", Kind::Kahan),
    ("e_gen_loss", Kind::Kahan),
    ("e_trans_loss", Kind::Kahan),
    ("mode", Kind::U),
    ("gear", Kind::U),
    ("mode_steps", Kind::U3),
];

fn table_counts(table: &[(&str, Kind)]) -> (u32, u32) {
    let f = table
        .iter()
        .filter(|(_, k)| !k.is_u())
        .map(|(_, k)| k.slots())
        .sum();
    let u = table
        .iter()
        .filter(|(_, k)| k.is_u())
        .map(|(_, k)| k.slots())
        .sum();
    (f, u)
}

/// (first slot, kind) of a member of a table whose slots start at (f0, u0).
fn slot_in(table: &[(&str, Kind)], base: (u32, u32), name: &str) -> Option<(u32, Kind)> {
    let (mut f, mut u) = base;
    for &(n, k) in table {
        let at = if k.is_u() { u } else { f };
        if n == name {
            return Some((at, k));
        }
        if k.is_u() {
            u += k.slots();
        } else {
            f += k.slots();
        }
    }
    None
}

/// (first slot, kind) of a `LaneState` member; f32 and u32 members count separately.
pub fn slot(name: &str) -> (u32, Kind) {
    slot_in(FIELDS, (0, 0), name).unwrap_or_else(|| panic!("no lane-state field {name}"))
}

/// (first slot, kind) of a `HybridLaneState` member (after the lane state's slots).
pub fn hybrid_slot(name: &str) -> (u32, Kind) {
    slot_in(HYBRID_FIELDS, table_counts(FIELDS), name)
        .unwrap_or_else(|| panic!("no hybrid-state field {name}"))
}

/// f32 slots per lane (lane state and hybrid state).
pub fn f32_count() -> u32 {
    table_counts(FIELDS).0 + table_counts(HYBRID_FIELDS).0
}

/// u32 slots per lane (lane state and hybrid state).
pub fn u32_count() -> u32 {
    table_counts(FIELDS).1 + table_counts(HYBRID_FIELDS).1
}

/// Load and store statements of one table's members.
fn accessors(table: &[(&str, Kind)], slot: impl Fn(&str) -> (u32, Kind)) -> (String, String) {
    let mut load = String::new();
    let mut store = String::new();
    for &(name, kind) in table {
        let (s, _) = slot(name);
        match kind {
            Kind::F => {
                load += &format!("    st.{name} = sf({s}u, l);\n");
                store += &format!("    put_f({s}u, l, st.{name});\n");
            }
            Kind::Kahan => {
                load += &format!("    st.{name} = sf2({s}u, l);\n");
                store += &format!("    put_f2({s}u, l, st.{name});\n");
            }
            Kind::Vec4 => {
                load += &format!("    st.{name} = sf4({s}u, l);\n");
                store += &format!("    put_f4({s}u, l, st.{name});\n");
            }
            Kind::Kahan4 => {
                for k in 0..4 {
                    load += &format!("    st.{name}[{k}] = sf2({}u, l);\n", s + 2 * k);
                    store += &format!("    put_f2({}u, l, st.{name}[{k}]);\n", s + 2 * k);
                }
            }
            Kind::U => {
                load += &format!("    st.{name} = su({s}u, l);\n");
                store += &format!("    put_u({s}u, l, st.{name});\n");
            }
            Kind::U3 => {
                for k in 0..3 {
                    load += &format!("    st.{name}[{k}] = su({}u, l);\n", s + k);
                    store += &format!("    put_u({}u, l, st.{name}[{k}]);\n", s + k);
                }
            }
        }
    }
    (load, store)
}

/// The WGSL of `shaders/generated/state.wgsl`.
pub fn state_wgsl() -> String {
    let (load, store) = accessors(FIELDS, slot);
    let (hload, hstore) = accessors(HYBRID_FIELDS, hybrid_slot);
    format!(
        "// Generated by src/gpu/state.rs (tests/shaders.rs checks it; UPDATE_FIXTURES=1 rewrites it).
// The lane state in the SoA buffers: field · stride + lane.

const STATE_F32_COUNT: u32 = {f}u;
const STATE_U32_COUNT: u32 = {u}u;

fn sf(field: u32, l: u32) -> f32 {{
    return state_f[field * batch.stride + l];
}}

fn sf2(field: u32, l: u32) -> vec2<f32> {{
    return vec2<f32>(sf(field, l), sf(field + 1u, l));
}}

fn sf4(field: u32, l: u32) -> vec4<f32> {{
    return vec4<f32>(sf(field, l), sf(field + 1u, l), sf(field + 2u, l), sf(field + 3u, l));
}}

fn su(field: u32, l: u32) -> u32 {{
    return state_u[field * batch.stride + l];
}}

fn put_f(field: u32, l: u32, value: f32) {{
    state_f[field * batch.stride + l] = value;
}}

fn put_f2(field: u32, l: u32, value: vec2<f32>) {{
    put_f(field, l, value.x);
    put_f(field + 1u, l, value.y);
}}

fn put_f4(field: u32, l: u32, value: vec4<f32>) {{
    put_f(field, l, value.x);
    put_f(field + 1u, l, value.y);
    put_f(field + 2u, l, value.z);
    put_f(field + 3u, l, value.w);
}}

fn put_u(field: u32, l: u32, value: u32) {{
    state_u[field * batch.stride + l] = value;
}}

fn load_state(l: u32) -> LaneState {{
    var st: LaneState;
{load}    return st;
}}

fn store_state(l: u32, st: LaneState) {{
{store}}}

fn load_hybrid_state(l: u32) -> HybridLaneState {{
    var st: HybridLaneState;
{hload}    return st;
}}

fn store_hybrid_state(l: u32, st: HybridLaneState) {{
{hstore}}}
",
        f = f32_count(),
        u = u32_count(),
    )
}

/// A batch's state read back, one lane at a time.
pub struct ReadBack<'a> {
    pub f: &'a [f32],
    pub u: &'a [u32],
    pub stride: usize,
}

impl ReadBack<'_> {
    fn f(&self, slot: u32, l: usize) -> f64 {
        f64::from(self.f[slot as usize * self.stride + l])
    }
    /// A Kahan pair (t, c): c is what t holds in excess of the exact sum, so t − c.
    fn kahan(&self, name: &str, l: usize, k: u32) -> f64 {
        let (s, _) = slot(name);
        self.f(s + 2 * k, l) - self.f(s + 2 * k + 1, l)
    }
    fn one(&self, name: &str, l: usize) -> f64 {
        self.f(slot(name).0, l)
    }
    fn count(&self, name: &str, l: usize) -> u64 {
        u64::from(self.u[slot(name).0 as usize * self.stride + l])
    }

    /// The lane's position, last step fraction and sums in f64.
    pub fn lane(&self, l: usize) -> (f64, f64, LaneSums) {
        let sums = LaneSums {
            e_traction_j: self.kahan("e_trac", l, 0),
            e_regen_j: self.kahan("e_regen", l, 0),
            e_pto_j: self.kahan("e_pto", l, 0),
            e_friction_j: self.kahan("e_fric", l, 0),
            e_wheel_j: self.kahan("e_wheel", l, 0),
            e_productive_j: self.kahan("e_prod", l, 0),
            e_slip_control_j: self.kahan("e_ctrl", l, 0),
            throttle_sum: self.kahan("throttle_sum", l, 0),
            speed_error2_sum: self.kahan("err2", l, 0),
            slip_sum: [0, 1, 2, 3].map(|k| self.kahan("slip_sum", l, k)),
            steps: self.count("steps", l),
            full_steps: self.count("full_steps", l),
            stall_steps: self.count("stall_steps", l),
            slip_control_steps: self.count("control_steps", l),
            clamps: self.count("clamps", l),
        };
        // The position's Kahan pair: the sum alone decides completion, as on the device.
        (self.one("x", l), self.one("last_frac", l), sums)
    }

    fn hybrid_kahan(&self, name: &str, l: usize) -> f64 {
        let (s, _) = hybrid_slot(name);
        self.f(s, l) - self.f(s + 1, l)
    }
    fn hybrid_count(&self, name: &str, l: usize, k: u32) -> u32 {
        self.u[(hybrid_slot(name).0 + k) as usize * self.stride + l]
    }

    /// A hybrid lane's own state and sums in f64.
    pub fn hybrid(&self, l: usize) -> (HybridState, HybridSums) {
        let mode = match self.hybrid_count("mode", l, 0) {
            0 => Mode::Battery,
            1 => Mode::Hybrid,
            _ => Mode::Max,
        };
        let f = |n: &str| self.f(hybrid_slot(n).0, l);
        let state = HybridState {
            soc: self.hybrid_kahan("soc", l),
            mode,
            gear: self.hybrid_count("gear", l, 0) as usize,
            engine_speed_rpm: f("engine_speed"),
            engine_torque_nm: f("engine_torque"),
            demand_w: f("demand_w"),
            out_torque_nm: f("out_torque"),
        };
        let k = |n: &str| self.hybrid_kahan(n, l);
        let sums = HybridSums {
            fuel_kg: k("fuel"),
            e_engine_j: k("e_engine"),
            e_generator_j: k("e_generator"),
            e_ring_j: k("e_ring"),
            e_set_loss_j: k("e_set_loss"),
            e_bat_out_j: k("e_bat_out"),
            e_bat_in_j: k("e_bat_in"),
            e_bat_chem_j: k("e_bat_chem"),
            e_bat_loss_j: k("e_bat_loss"),
            e_motor_el_in_j: k("e_motor_el_in"),
            e_motor_mech_out_j: k("e_motor_mech_out"),
            e_motor_mech_in_j: k("e_motor_mech_in"),
            e_motor_el_rec_j: k("e_motor_el_rec"),
            e_unserved_j: k("e_unserved"),
            e_dumped_j: k("e_dumped"),
            e_motor_el_j: k("e_motor_el"),
            e_gen_loss_j: k("e_gen_loss"),
            e_trans_loss_j: k("e_trans_loss"),
            mode_steps: [0, 1, 2].map(|m| u64::from(self.hybrid_count("mode_steps", l, m))),
        };
        (state, sums)
    }
}
