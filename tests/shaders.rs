//! Every shader validates with naga (no GPU needed), and the WGSL mirrors of the
//! parameter blocks and constants agree with Rust.
//!
//! `shaders/test_*.wgsl` are fragments: they are validated appended to
//! `lane.wgsl`, the way tests/gpu.rs compiles them.

use std::path::{Path, PathBuf};
use tractor_sweep::gpu::{LANE_WGSL, TEST_FUNCTIONS_WGSL};

fn shader_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "wgsl"))
        .collect();
    files.sort();
    files
}

fn validate(name: &str, src: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(src)));
    module
}

fn composed(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let name = path.file_name().unwrap().to_string_lossy();
    if name.starts_with("test_") {
        format!("{LANE_WGSL}\n{text}")
    } else {
        text
    }
}

#[test]
fn every_shader_parses_and_validates() {
    let files = shader_files();
    assert!(!files.is_empty(), "no shaders/*.wgsl");
    assert!(files.iter().any(|p| p.ends_with("lane.wgsl")));
    for p in &files {
        validate(&p.display().to_string(), &composed(p));
    }
}

#[test]
fn embedded_shaders_are_the_files() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    assert_eq!(
        std::fs::read_to_string(dir.join("lane.wgsl")).unwrap(),
        LANE_WGSL
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("test_functions.wgsl")).unwrap(),
        TEST_FUNCTIONS_WGSL
    );
}

/// (member name, byte offset) of a WGSL struct, as naga lays it out.
fn members(module: &naga::Module, name: &str) -> (Vec<(String, u32)>, u32) {
    for (_, ty) in module.types.iter() {
        if ty.name.as_deref() == Some(name) {
            if let naga::TypeInner::Struct { members, span } = &ty.inner {
                return (
                    members
                        .iter()
                        .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                        .collect(),
                    *span,
                );
            }
        }
    }
    panic!("struct {name} not in lane.wgsl");
}

macro_rules! check_layout {
    ($module:expr, $wgsl:literal, $rust:ty, [$($field:ident),* $(,)?]) => {{
        let (m, span) = members($module, $wgsl);
        assert_eq!(span as usize, std::mem::size_of::<$rust>(), "size of {}", $wgsl);
        $(
            let f = stringify!($field);
            let off = m.iter().find(|(n, _)| n == f)
                .unwrap_or_else(|| panic!("{}.{f} missing in WGSL", $wgsl)).1;
            assert_eq!(off as usize, std::mem::offset_of!($rust, $field), "{}.{f}", $wgsl);
        )*
    }};
}

#[test]
fn wgsl_structs_have_the_rust_layout() {
    use tractor_sweep::gpu::layout::*;
    let module = validate("lane.wgsl", LANE_WGSL);
    let m = &module;
    check_layout!(
        m,
        "Soil",
        GpuSoil,
        [gt_a, gt_b, gt_c, gt_d, rr_a, rr_b, rr_c, mp_a, mp_b]
    );
    check_layout!(
        m,
        "Tire",
        GpuTire,
        [width_m, diameter_m, deflection_m, section_height_m]
    );
    check_layout!(
        m,
        "Tractor",
        GpuTractor,
        [
            mass_kg,
            mass_eff_kg,
            wheelbase_m,
            l_r_m,
            l_f_m,
            h_cog_m,
            h_hitch_m,
            c_w,
            rho_air_kg_m3,
            frontal_area_m2,
            r_front_m,
            r_rear_m,
            v_shift_mps,
            front_tire,
            rear_tire
        ]
    );
    check_layout!(
        m,
        "Sim",
        GpuSim,
        [
            dt_s,
            v_min_mps,
            preview_s,
            driver_ki,
            driver_integral_max,
            full_throttle,
            slip_limit,
            abort_stall_steps
        ]
    );
    check_layout!(
        m,
        "Grid",
        GpuGrid,
        [n_speed, n_torque, speed_step_rpm, torque_step_nm]
    );
    check_layout!(
        m,
        "Globals",
        GpuGlobals,
        [soil, tractor, sim, grids, g, one]
    );
    check_layout!(m, "Batch", GpuBatch, [n_lanes, steps, stride]);
    check_layout!(
        m,
        "Drive",
        GpuDrive,
        [machine, gearbox, k, eta_fixed, ratio]
    );
    check_layout!(m, "Candidate", GpuCandidate, [topology, gears, front, rear]);
    check_layout!(
        m,
        "Cycle",
        GpuCycle,
        [offset, n_points, max_steps, dx_m, distance_m, cone_index_pa]
    );
}

/// `const NAME: T = VALUE;` of a WGSL source, as text.
fn wgsl_const(src: &str, name: &str) -> String {
    let key = format!("const {name}:");
    let line = src
        .lines()
        .find(|l| l.trim_start().starts_with(&key))
        .unwrap_or_else(|| panic!("const {name} not in lane.wgsl"));
    let v = line.split('=').nth(1).unwrap().trim().trim_end_matches(';');
    v.trim_end_matches('u').to_string()
}

#[test]
fn wgsl_constants_equal_the_rust_constants() {
    use tractor_sweep::gpu::layout::*;
    use tractor_sweep::model::drivetrain::{ETA_FLOOR, ETA_GENERATING_FLOOR};
    let f = |n: &str| wgsl_const(LANE_WGSL, n).parse::<f64>().unwrap();
    assert_eq!(f("ETA_FLOOR") as f32, ETA_FLOOR as f32);
    assert_eq!(
        f("ETA_GENERATING_FLOOR") as f32,
        ETA_GENERATING_FLOOR as f32
    );
    assert_eq!(f("PI") as f32, std::f32::consts::PI);
    assert_eq!(f("LAYERS_PER_MACHINE") as u32, LAYERS_PER_MACHINE);
    assert_eq!(f("LAYER_MAPS") as u32, LAYER_MAPS);
    assert_eq!(f("LAYER_ENVELOPE") as u32, LAYER_ENVELOPE);
    assert_eq!(f("CHANNEL_MOTOR") as u32, CHANNEL_MOTOR);
    assert_eq!(f("CHANNEL_INVERTER") as u32, CHANNEL_INVERTER);
    assert_eq!(f("CHANNEL_GEARBOX") as u32, CHANNEL_GEARBOX);
    // field indices of the SoA state in load_state/store_state
    for (name, idx) in [
        ("st.v = sf(", field::V),
        ("st.x = sf2(", field::X),
        ("st.accel = sf(", field::ACCEL),
        ("st.integral = sf(", field::INTEGRAL),
        ("st.f_roll = sf(", field::F_ROLL),
        ("st.e_trac = sf2(", field::E_TRAC),
        ("st.e_prod = sf2(", field::E_PROD),
        ("st.slip_r_sum = sf2(", field::SLIP_R_SUM),
        ("st.steps = su(", field::STEPS),
        ("st.clamps = su(", field::CLAMPS),
    ] {
        let line = LANE_WGSL
            .lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap_or_else(|| panic!("{name} not in lane.wgsl"));
        let n: u32 = line.trim_start()[name.len()..]
            .split('u')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(n, idx, "{line}");
    }
}
