//! Parameter blocks shared with `shaders/lane.wgsl`, byte for byte.
//!
//! Every struct is `#[repr(C)]` + `bytemuck::Pod`, all fields 4 bytes, every
//! nested struct a multiple of 16 bytes placed at a multiple of 16, so the
//! layout is the same under WGSL's uniform and storage rules. `gpu_struct!`
//! declares each block with its field table (`GpuLayout::FIELDS`: name,
//! offset); tests/shaders.rs compares every WGSL member with it in both
//! directions, so a field added, dropped or moved on one side fails the tests.

use crate::maps::Library;
use crate::maps::MachineType;
use crate::model::drivetrain::{Drivetrain, GearboxMap, MAX_UNITS, MAX_WHEELS};
use crate::model::hybrid::battery::ShepherdPack;
use crate::model::hybrid::generator::Generator;
use crate::model::hybrid::lane::HybridTrain;
use crate::model::hybrid::planetary::PlanetarySet;
use crate::model::hybrid::supervisor::Supervisor;
use crate::model::hybrid::transmission::{Amt, Cvt};
use crate::model::lane::{PreparedCycle, Vehicle};
use crate::model::tire::TireCurve;
use crate::params::{SimParams, SlipControl, SoilCoefficients, Tire, G};
use bytemuck::{Pod, Zeroable};

/// Layers of the Rgba32Float maps texture per machine type: the maps, whose
/// texel (i, j) holds the η of the `CHANNEL_*` maps at grid point (i, j), and
/// the envelope, whose row 0 channel 0 holds T_max at each speed grid point.
pub const LAYERS_PER_MACHINE: u32 = 2;
/// Map sets in the texture: the machine types (`MachineType::index()`), then the engine.
pub const MAP_SETS: usize = 3;
/// The engine map's set: η_d in `CHANNEL_MOTOR` of its maps layer, full load in its envelope layer.
pub const ENGINE_MAP: u32 = 2;

/// Layers of the maps texture: the map sets' layers, plus an unused one
/// when that count is a multiple of 6. wgpu's GL backend makes a square
/// texture of 6·k layers a cube map, and a 2-D array view of it then reads
/// zeros (gfx-rs/wgpu#7428; llvmpipe through GL showed it).
pub const fn texture_layers() -> u32 {
    let used = MAP_SETS as u32 * LAYERS_PER_MACHINE;
    if used.is_multiple_of(6) {
        used + 1
    } else {
        used
    }
}
pub const LAYER_MAPS: u32 = 0;
pub const LAYER_ENVELOPE: u32 = 1;
pub const CHANNEL_MOTOR: u32 = 0;
pub const CHANNEL_INVERTER: u32 = 1;
/// Gearbox 1 (single-speed); gearbox 2 is the next channel.
pub const CHANNEL_GEARBOX: u32 = 2;

/// `GpuDrivetrain::group_axle` of a group with wheels on both axles.
pub const GROUP_MIXED: u32 = 2;

/// A block's WGSL-visible fields (padding excluded) and their byte offsets.
pub trait GpuLayout {
    const WGSL_NAME: &'static str;
    const FIELDS: &'static [(&'static str, usize)];
}

/// Declares a `#[repr(C)]` Pod block and its `GpuLayout` table. Fields whose
/// name starts with `_pad` are left out of the table.
macro_rules! gpu_struct {
    ($(#[$meta:meta])* $name:ident as $wgsl:literal { $($(#[$fmeta:meta])* $field:ident : $ty:ty),* $(,)? }) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
        pub struct $name { $($(#[$fmeta])* pub $field: $ty),* }
        impl GpuLayout for $name {
            const WGSL_NAME: &'static str = $wgsl;
            const FIELDS: &'static [(&'static str, usize)] = &[
                $((stringify!($field), std::mem::offset_of!($name, $field))),*
            ];
        }
    };
}

gpu_struct! {
    GpuSoil as "Soil" {
        gt_a: f32, gt_b: f32, gt_c: f32, gt_d: f32, rr_a: f32, rr_b: f32, rr_c: f32,
        mp_a: f32, mp_b: f32, _pad0: f32, _pad1: f32, _pad2: f32,
    }
}

impl GpuSoil {
    pub fn new(c: &SoilCoefficients) -> Self {
        Self {
            gt_a: c.gt_a as f32,
            gt_b: c.gt_b as f32,
            gt_c: c.gt_c as f32,
            gt_d: c.gt_d as f32,
            rr_a: c.rr_a as f32,
            rr_b: c.rr_b as f32,
            rr_c: c.rr_c as f32,
            mp_a: c.mp_a as f32,
            mp_b: c.mp_b as f32,
            _pad0: 0.0,
            _pad1: 0.0,
            _pad2: 0.0,
        }
    }
}

gpu_struct! {
    GpuTire as "Tire" { width_m: f32, diameter_m: f32, deflection_m: f32, section_height_m: f32 }
}

impl GpuTire {
    pub fn new(t: &Tire) -> Self {
        Self {
            width_m: t.width_m as f32,
            diameter_m: t.diameter_m as f32,
            deflection_m: t.deflection_m as f32,
            section_height_m: t.section_height_m as f32,
        }
    }
}

gpu_struct! {
    GpuTractor as "Tractor" {
        mass_kg: f32, mass_eff_kg: f32, wheelbase_m: f32, l_r_m: f32, l_f_m: f32,
        h_cog_m: f32, h_hitch_m: f32, c_w: f32, rho_air_kg_m3: f32, frontal_area_m2: f32,
        r_front_m: f32, r_rear_m: f32, v_shift_mps: f32, _pad0: f32, _pad1: f32, _pad2: f32,
        front_tire: GpuTire, rear_tire: GpuTire,
    }
}

impl GpuTractor {
    pub fn new(v: &Vehicle) -> Self {
        let t = &v.tractor;
        Self {
            mass_kg: t.mass_kg as f32,
            mass_eff_kg: v.mass_eff_kg as f32,
            wheelbase_m: t.wheelbase_m as f32,
            l_r_m: t.l_r_m() as f32,
            l_f_m: t.l_f_m() as f32,
            h_cog_m: t.h_cog_m as f32,
            h_hitch_m: t.h_hitch_m as f32,
            c_w: t.c_w as f32,
            rho_air_kg_m3: t.rho_air_kg_m3 as f32,
            frontal_area_m2: t.frontal_area_m2 as f32,
            r_front_m: v.radius_m[0] as f32,
            r_rear_m: v.radius_m[1] as f32,
            v_shift_mps: v.v_shift_mps as f32,
            _pad0: 0.0,
            _pad1: 0.0,
            _pad2: 0.0,
            front_tire: GpuTire::new(&t.front_tire),
            rear_tire: GpuTire::new(&t.rear_tire),
        }
    }
}

gpu_struct! {
    GpuSim as "Sim" {
        dt_s: f32, v_min_mps: f32, preview_s: f32, driver_ki: f32, driver_integral_max: f32,
        full_throttle: f32, slip_limit: f32, abort_stall_steps: u32,
    }
}

impl GpuSim {
    pub fn new(s: &SimParams) -> Self {
        Self {
            dt_s: s.dt_s as f32,
            v_min_mps: s.v_min_mps as f32,
            preview_s: s.preview_s as f32,
            driver_ki: s.driver_ki as f32,
            driver_integral_max: s.driver_integral_max as f32,
            full_throttle: s.full_throttle as f32,
            slip_limit: s.slip_limit as f32,
            abort_stall_steps: crate::model::lane::step::StepLimits::abort_stall_steps(s) as u32,
        }
    }
}

gpu_struct! {
    /// The slip controller's settings (`SlipControl`).
    GpuControl as "Control" {
        enabled: u32, lower: f32, upper: f32, down_per_s: f32, up_per_s: f32, min_factor: f32,
        _pad0: f32, _pad1: f32,
    }
}

impl GpuControl {
    pub fn new(c: &SlipControl) -> Self {
        Self {
            enabled: u32::from(c.enabled),
            lower: c.lower as f32,
            upper: c.upper as f32,
            down_per_s: c.down_per_s as f32,
            up_per_s: c.up_per_s as f32,
            min_factor: c.min_factor as f32,
            _pad0: 0.0,
            _pad1: 0.0,
        }
    }
}

gpu_struct! {
    /// The grid of one machine type's maps (all its maps share it).
    GpuGrid as "Grid" { n_speed: u32, n_torque: u32, speed_step_rpm: f32, torque_step_nm: f32 }
}

gpu_struct! {
    /// Uniform block of constants every lane reads.
    GpuGlobals as "Globals" {
        soil: GpuSoil,
        tractor: GpuTractor,
        sim: GpuSim,
        control: GpuControl,
        /// Indexed by `MachineType::index()`, then `ENGINE_MAP`.
        grids: [GpuGrid; MAP_SETS],
        g: f32,
        /// 1.0, opaque to shader compilers (see `kahan_add` in lane.wgsl).
        one: f32,
        _pad0: f32,
        _pad1: f32,
    }
}

gpu_struct! {
    /// Per-batch uniform: lanes in the batch, steps per dispatch, SoA stride.
    GpuBatch as "Batch" { n_lanes: u32, steps: u32, stride: u32, _pad0: u32 }
}

gpu_struct! {
    /// One drive unit (mirror of `DriveUnit`).
    GpuUnit as "Unit" {
        machine: u32, gearbox: u32, group: u32, gears: u32, k: f32, eta_fixed: f32,
        radius_m: f32, inv_radius: f32, ratio: [f32; 2], _pad0: f32, _pad1: f32,
    }
}

gpu_struct! {
    /// One drivetrain (mirror of `Drivetrain`, with the per-lane wheel tables
    /// of `LaneConstants`).
    GpuDrivetrain as "Drivetrain" {
        n_units: u32, n_groups: u32, _pad0: u32, _pad1: u32,
        wheel_group: [u32; 4], mirrors_left: [u32; 4],
        /// Axle of a group whose wheels are all on one axle, else `GROUP_MIXED`.
        group_axle: [u32; 4],
        units: [GpuUnit; 4],
    }
}

impl GpuDrivetrain {
    /// A cast of the drivetrain with its wheel tables.
    pub fn new(d: &Drivetrain) -> Self {
        let (wheel_group_of, mirrors_left) = d.wheel_tables();
        let group_axle = d.group_axles().map(|a| a.map_or(GROUP_MIXED, |a| a as u32));
        let mut units = [GpuUnit::zeroed(); MAX_UNITS];
        for (u, unit) in d.units().iter().enumerate() {
            units[u] = GpuUnit {
                machine: unit.machine.index() as u32,
                gearbox: match unit.gearbox {
                    GearboxMap::SingleSpeed => 0,
                    GearboxMap::TwoSpeed => 1,
                    GearboxMap::Constant => 2,
                },
                group: unit.group as u32,
                gears: unit.gears,
                k: unit.k as f32,
                eta_fixed: unit.eta_fixed as f32,
                radius_m: unit.radius_m as f32,
                inv_radius: (1.0 / unit.radius_m) as f32,
                ratio: [unit.ratio[0] as f32, unit.ratio[1] as f32],
                _pad0: 0.0,
                _pad1: 0.0,
            };
        }
        let mut wheel_group = [0u32; MAX_WHEELS];
        let mut mirrors = [0u32; MAX_WHEELS];
        for w in 0..MAX_WHEELS {
            wheel_group[w] = wheel_group_of[w] as u32;
            mirrors[w] = u32::from(mirrors_left[w]);
        }
        Self {
            n_units: d.n_units as u32,
            n_groups: d.n_groups as u32,
            _pad0: 0,
            _pad1: 0,
            wheel_group,
            mirrors_left: mirrors,
            group_axle,
            units,
        }
    }
}

gpu_struct! {
    /// A cycle's tire curve (`TireCurve`): the Magic Formula's or LuGre's
    /// coefficients, whichever `Cycle.tire_model` names; zero otherwise.
    GpuTireCurve as "TireCurve" {
        b: f32, c: f32, d: f32, e: f32, y_cap: f32,
        mu_c: f32, mu_s: f32, v_s_mps: f32, sigma0_per_m: f32, sigma2_s_per_m: f32,
        patch_length_m: f32, rolling_resistance: f32,
    }
}

impl GpuTireCurve {
    pub fn new(t: &TireCurve) -> Self {
        let mut out = Self::zeroed();
        match t {
            TireCurve::Brixius => {}
            TireCurve::MagicFormula { b, c, d, e, y_cap } => {
                out.b = *b as f32;
                out.c = *c as f32;
                out.d = *d as f32;
                out.e = *e as f32;
                out.y_cap = *y_cap as f32;
            }
            TireCurve::LuGre(p) => {
                out.mu_c = p.mu_c as f32;
                out.mu_s = p.mu_s as f32;
                out.v_s_mps = p.v_s_mps as f32;
                out.sigma0_per_m = p.sigma0_per_m as f32;
                out.sigma2_s_per_m = p.sigma2_s_per_m as f32;
                out.patch_length_m = p.patch_length_m as f32;
                out.rolling_resistance = p.rolling_resistance as f32;
            }
        }
        out
    }
}

gpu_struct! {
    /// One cycle: where its points start in the concatenated point buffer.
    GpuCycle as "Cycle" {
        offset: u32, n_points: u32,
        /// ceil(time limit / dt), computed in f64.
        max_steps: u32,
        /// `TireCurve::id`: 0 Brixius, 1 Magic Formula, 2 LuGre.
        tire_model: u32, dx_m: f32, distance_m: f32, cone_index_pa: f32, towed_mass_kg: f32,
        tire: GpuTireCurve,
    }
}

impl GpuCycle {
    pub fn new(c: &PreparedCycle, offset: u32, sim: &SimParams) -> Self {
        Self {
            offset,
            n_points: c.points.len() as u32,
            max_steps: max_steps(c, sim),
            tire_model: c.tire.id(),
            dx_m: c.dx_m as f32,
            distance_m: c.distance_m as f32,
            cone_index_pa: c.cone_index_pa as f32,
            towed_mass_kg: c.towed_mass_kg as f32,
            tire: GpuTireCurve::new(&c.tire),
        }
    }
}

/// The CPU loop's step bound, saturated to u32.
pub fn max_steps(c: &PreparedCycle, sim: &SimParams) -> u32 {
    crate::model::lane::step::StepLimits::new(c, sim)
        .max_steps
        .min(u64::from(u32::MAX)) as u32
}

impl GpuGlobals {
    pub fn new(vehicle: &Vehicle, sim: &SimParams, grids: [GpuGrid; MAP_SETS]) -> Self {
        Self {
            soil: GpuSoil::new(&vehicle.soil),
            tractor: GpuTractor::new(vehicle),
            sim: GpuSim::new(sim),
            control: GpuControl::new(&sim.slip_control),
            grids,
            g: G as f32,
            one: 1.0,
            _pad0: 0.0,
            _pad1: 0.0,
        }
    }
}

/// A block's WGSL name, size and field table.
pub type LayoutEntry = (&'static str, usize, &'static [(&'static str, usize)]);

// ---- hybrid components (shaders/hybrid.wgsl) ----

gpu_struct! {
    GpuShepherdPack as "ShepherdPack" {
        n_series: f32, cell_e0_v: f32, cell_k_v: f32, cell_a_v: f32,
        cell_b_per_ah: f32, cell_capacity_ah: f32, r_pack_ohm: f32, capacity_ah: f32,
        discharge_max_w: f32, charge_max_w: f32, soc_min: f32, soc_max: f32,
    }
}

impl GpuShepherdPack {
    pub fn new(b: &ShepherdPack) -> Self {
        Self {
            n_series: b.n_series as f32,
            cell_e0_v: b.cell_e0_v as f32,
            cell_k_v: b.cell_k_v as f32,
            cell_a_v: b.cell_a_v as f32,
            cell_b_per_ah: b.cell_b_per_ah as f32,
            cell_capacity_ah: b.cell_capacity_ah as f32,
            r_pack_ohm: b.r_pack_ohm as f32,
            capacity_ah: b.capacity_ah as f32,
            discharge_max_w: b.discharge_max_w as f32,
            charge_max_w: b.charge_max_w as f32,
            soc_min: b.soc_min as f32,
            soc_max: b.soc_max as f32,
        }
    }
    /// The block as the 12 floats of its WGSL struct, in member order.
    pub fn as_floats(&self) -> [f32; 12] {
        bytemuck::cast(*self)
    }
}

gpu_struct! {
    GpuSupervisor as "Supervisor" {
        p_d_min_w: f32, p_d_opt_w: f32, soc_low: f32, soc_upp: f32,
        p_b_max_w: f32, eta_gen: f32, p_gen_max_w: f32, _pad0: f32,
    }
}

impl GpuSupervisor {
    pub fn new(s: &Supervisor) -> Self {
        Self {
            p_d_min_w: s.p_d_min_w as f32,
            p_d_opt_w: s.p_d_opt_w as f32,
            soc_low: s.soc_low as f32,
            soc_upp: s.soc_upp as f32,
            p_b_max_w: s.p_b_max_w as f32,
            eta_gen: s.eta_gen as f32,
            p_gen_max_w: s.p_gen_max_w as f32,
            _pad0: 0.0,
        }
    }
}

gpu_struct! {
    GpuAmt as "Amt" {
        ratio_1: f32, ratio_2: f32, shift_up_mps: f32, shift_down_mps: f32,
        eta: f32, _pad0: f32, _pad1: f32, _pad2: f32,
    }
}

impl GpuAmt {
    pub fn new(a: &Amt) -> Self {
        Self {
            ratio_1: a.ratios[0] as f32,
            ratio_2: a.ratios[1] as f32,
            shift_up_mps: a.shift_up_mps as f32,
            shift_down_mps: a.shift_down_mps as f32,
            eta: a.eta as f32,
            _pad0: 0.0,
            _pad1: 0.0,
            _pad2: 0.0,
        }
    }
}

gpu_struct! {
    GpuCvt as "Cvt" { ratio_min: f32, ratio_max: f32, eta: f32, _pad0: f32 }
}

impl GpuCvt {
    pub fn new(c: &Cvt) -> Self {
        Self {
            ratio_min: c.ratio_min as f32,
            ratio_max: c.ratio_max as f32,
            eta: c.eta as f32,
            _pad0: 0.0,
        }
    }
}

gpu_struct! {
    GpuPlanetarySet as "PlanetarySet" { k: f32, eta0: f32, _pad0: f32, _pad1: f32 }
}

impl GpuPlanetarySet {
    pub fn new(s: &PlanetarySet) -> Self {
        Self {
            k: s.k as f32,
            eta0: s.eta0 as f32,
            _pad0: 0.0,
            _pad1: 0.0,
        }
    }
}

gpu_struct! {
    GpuGenerator as "Generator" { k: f32, ratio: f32, machine: u32, _pad0: u32 }
}

impl GpuGenerator {
    pub fn new(g: &Generator, machine: MachineType) -> Self {
        Self {
            k: g.k as f32,
            ratio: g.ratio as f32,
            machine: machine.index() as u32,
            _pad0: 0,
        }
    }
}

gpu_struct! {
    /// One hybrid drivetrain (`HybridTrain`), indexed by candidate (zeros for
    /// battery-electric candidates).
    GpuHybrid as "HybridTrain" {
        /// `HybridKind`: 0 series AMT, 1 series CVT, 2 split 1PG, 3 split 2PG.
        kind: u32, engine_k: f32, tau_s: f32, fuel_lhv_mj_kg: f32,
        idle_rpm: f32, rated_rpm: f32, soc_initial: f32, out_ratio: f32,
        eta_axle: f32, generator_max_rpm: f32, motor_max_rpm: f32, aux_w: f32,
        generator: GpuGenerator,
        pack: GpuShepherdPack,
        supervisor: GpuSupervisor,
        amt: GpuAmt,
        cvt: GpuCvt,
        planetary: GpuPlanetarySet,
    }
}

impl GpuHybrid {
    pub fn new(train: &Drivetrain, h: &HybridTrain, lib: &Library, aux_electric_kw: f64) -> Self {
        Self {
            kind: h.kind as u32,
            engine_k: h.engine.k as f32,
            tau_s: h.tau_s as f32,
            fuel_lhv_mj_kg: h.fuel_lhv_mj_kg as f32,
            idle_rpm: lib.engine.meta.idle_speed_rpm as f32,
            rated_rpm: lib.engine.meta.rated_speed_rpm as f32,
            soc_initial: h.soc_initial as f32,
            out_ratio: h.out_ratio as f32,
            eta_axle: h.eta_axle as f32,
            generator_max_rpm: lib.machine(h.generator_machine).motor.meta.max_speed_rpm as f32,
            motor_max_rpm: lib.machine(train.units[0].machine).motor.meta.max_speed_rpm as f32,
            aux_w: (aux_electric_kw * 1e3) as f32,
            generator: GpuGenerator::new(&h.generator, h.generator_machine),
            pack: GpuShepherdPack::new(&h.pack),
            supervisor: GpuSupervisor::new(&h.supervisor),
            amt: GpuAmt::new(&h.amt),
            cvt: GpuCvt::new(&h.cvt),
            planetary: GpuPlanetarySet::new(&h.set),
        }
    }
}

/// Every block with its table, for the layout test.
pub fn all_layouts() -> Vec<LayoutEntry> {
    fn one<T: GpuLayout>() -> LayoutEntry {
        (T::WGSL_NAME, std::mem::size_of::<T>(), T::FIELDS)
    }
    vec![
        one::<GpuSoil>(),
        one::<GpuTire>(),
        one::<GpuTractor>(),
        one::<GpuSim>(),
        one::<GpuControl>(),
        one::<GpuGrid>(),
        one::<GpuGlobals>(),
        one::<GpuBatch>(),
        one::<GpuUnit>(),
        one::<GpuDrivetrain>(),
        one::<GpuTireCurve>(),
        one::<GpuCycle>(),
        one::<GpuShepherdPack>(),
        one::<GpuSupervisor>(),
        one::<GpuAmt>(),
        one::<GpuCvt>(),
        one::<GpuPlanetarySet>(),
        one::<GpuGenerator>(),
        one::<GpuHybrid>(),
    ]
}

// Uniform blocks must keep nested structs at multiples of 16 (WGSL uniform rules).
const _: () = {
    assert!(!texture_layers().is_multiple_of(6));
    use std::mem::{offset_of, size_of};
    assert!(size_of::<GpuSoil>().is_multiple_of(16) && size_of::<GpuTire>().is_multiple_of(16));
    assert!(size_of::<GpuTractor>().is_multiple_of(16) && size_of::<GpuSim>().is_multiple_of(16));
    assert!(size_of::<GpuControl>().is_multiple_of(16) && size_of::<GpuGrid>().is_multiple_of(16));
    assert!(
        offset_of!(GpuGlobals, tractor).is_multiple_of(16)
            && offset_of!(GpuGlobals, sim).is_multiple_of(16)
    );
    assert!(
        offset_of!(GpuGlobals, control).is_multiple_of(16)
            && offset_of!(GpuGlobals, grids).is_multiple_of(16)
    );
    assert!(
        size_of::<GpuUnit>().is_multiple_of(16)
            && offset_of!(GpuDrivetrain, units).is_multiple_of(16)
    );
    assert!(size_of::<GpuGlobals>().is_multiple_of(16) && size_of::<GpuCycle>().is_multiple_of(16));
    assert!(
        size_of::<GpuTireCurve>().is_multiple_of(16)
            && offset_of!(GpuCycle, tire).is_multiple_of(16)
    );
};
