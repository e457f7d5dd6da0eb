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
    } else if name == "lane.wgsl" || name == "hybrid.wgsl" {
        // The kernel is lane.wgsl, hybrid.wgsl and the generated lane-state accessors.
        LANE_WGSL.to_string()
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
        format!(
            "{}\n{}\n{}",
            std::fs::read_to_string(dir.join("lane.wgsl")).unwrap(),
            std::fs::read_to_string(dir.join("hybrid.wgsl")).unwrap(),
            std::fs::read_to_string(dir.join("generated/state.wgsl")).unwrap()
        ),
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

/// Every parameter block: its size, and every member on both sides (padding
/// aside) at the same offset, in both directions.
#[test]
fn wgsl_structs_have_the_rust_layout() {
    let module = validate("lane.wgsl", LANE_WGSL);
    for (wgsl, size, fields) in tractor_sweep::gpu::layout::all_layouts() {
        let (m, span) = members(&module, wgsl);
        assert_eq!(span as usize, size, "size of {wgsl}");
        let wgsl_fields: Vec<&(String, u32)> =
            m.iter().filter(|(n, _)| !n.starts_with("_pad")).collect();
        let rust_fields: Vec<&(&str, usize)> = fields
            .iter()
            .filter(|(n, _)| !n.starts_with("_pad"))
            .collect();
        for (n, off) in &wgsl_fields {
            let r = rust_fields
                .iter()
                .find(|(rn, _)| rn == n)
                .unwrap_or_else(|| panic!("{wgsl}.{n} is in WGSL, not in Rust"));
            assert_eq!(*off as usize, r.1, "offset of {wgsl}.{n}");
        }
        for (n, _) in &rust_fields {
            assert!(
                wgsl_fields.iter().any(|(wn, _)| wn == n),
                "{wgsl}.{n} is in Rust, not in WGSL"
            );
        }
    }
}

/// The SoA accessors are generated from the Rust field table, and the WGSL
/// `LaneState` has exactly the table's members.
#[test]
fn generated_lane_state_is_current() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/generated/state.wgsl");
    let want = tractor_sweep::gpu::state::state_wgsl();
    if std::env::var("UPDATE_FIXTURES").as_deref() == Ok("1") {
        std::fs::write(&path, &want).unwrap();
    }
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        want,
        "shaders/generated/state.wgsl is stale: UPDATE_FIXTURES=1 cargo test --test shaders"
    );
    let module = validate("lane.wgsl", LANE_WGSL);
    let (m, _) = members(&module, "LaneState");
    let names: Vec<&str> = m.iter().map(|(n, _)| n.as_str()).collect();
    let table: Vec<&str> = tractor_sweep::gpu::state::FIELDS
        .iter()
        .map(|f| f.0)
        .collect();
    assert_eq!(names, table, "LaneState members vs src/gpu/state.rs FIELDS");
    let (m, _) = members(&module, "HybridLaneState");
    let names: Vec<&str> = m.iter().map(|(n, _)| n.as_str()).collect();
    let table: Vec<&str> = tractor_sweep::gpu::state::HYBRID_FIELDS
        .iter()
        .map(|f| f.0)
        .collect();
    assert_eq!(
        names, table,
        "HybridLaneState members vs src/gpu/state.rs HYBRID_FIELDS"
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
    use tractor_sweep::model::drivetrain::{
        GearboxMap, ETA_FLOOR, ETA_GENERATING_FLOOR, MAX_GROUPS, MAX_UNITS,
    };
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
    assert_eq!(f("MAX_UNITS") as usize, MAX_UNITS);
    assert_eq!(f("MAX_GROUPS") as usize, MAX_GROUPS);
    assert_eq!(f("GEARBOX_CONSTANT") as u32, GearboxMap::Constant as u32);
    assert_eq!(f("GROUP_MIXED") as u32, GROUP_MIXED);
    let st = tractor_sweep::gpu::state::f32_count();
    assert_eq!(f("STATE_F32_COUNT") as u32, st);
}

/// The test entry point's `TF_*` ids are the Rust `TestFn` values.
#[test]
fn test_function_ids_agree() {
    use tractor_sweep::gpu::dispatch::TestFn;
    for f in TestFn::ALL {
        let v: u32 = wgsl_const(TEST_FUNCTIONS_WGSL, f.wgsl_name())
            .parse()
            .unwrap();
        assert_eq!(v, f as u32, "{}", f.wgsl_name());
    }
    let declared = TEST_FUNCTIONS_WGSL
        .lines()
        .filter(|l| l.starts_with("const TF_"))
        .count();
    assert_eq!(
        declared,
        TestFn::ALL.len(),
        "every TF_ constant has a TestFn"
    );
}

/// Every `const` of the production kernel (`LANE_WGSL`), as text: (name, value).
fn wgsl_consts(src: &str) -> Vec<(String, String)> {
    src.lines()
        .filter_map(|l| l.strip_prefix("const "))
        .map(|l| {
            let (name, rest) = l.split_once(':').unwrap();
            let v = rest.split_once('=').unwrap().1.trim().trim_end_matches(';');
            (name.trim().to_string(), v.trim_end_matches('u').to_string())
        })
        .collect()
}

/// The census of the kernel's constants: each is a mirror of a Rust value
/// (checked here, as f32 where the kernel computes in f32) or is the kernel's
/// own, with the reason. A new WGSL constant fails until it is listed.
#[test]
fn every_kernel_constant_is_mirrored_or_reasoned() {
    use tractor_sweep::gpu::layout::*;
    use tractor_sweep::model::drivetrain::{
        ETA_FLOOR, ETA_GENERATING_FLOOR, MAX_GROUPS, MAX_UNITS,
    };
    use tractor_sweep::model::hybrid::lane::HybridKind;
    use tractor_sweep::model::hybrid::supervisor::Mode;
    use tractor_sweep::model::tire::{TireCurve, ILLINOIS_STEPS, LUGRE_PEAK_POINTS};
    let mirrored: Vec<(&str, f64)> = vec![
        ("ETA_FLOOR", ETA_FLOOR),
        ("ETA_GENERATING_FLOOR", ETA_GENERATING_FLOOR),
        ("PI", std::f64::consts::PI),
        ("MAX_UNITS", MAX_UNITS as f64),
        ("MAX_GROUPS", MAX_GROUPS as f64),
        (
            "GEARBOX_CONSTANT",
            tractor_sweep::model::drivetrain::GearboxMap::Constant as u32 as f64,
        ),
        ("GROUP_MIXED", f64::from(GROUP_MIXED)),
        ("LAYERS_PER_MACHINE", f64::from(LAYERS_PER_MACHINE)),
        ("LAYER_MAPS", f64::from(LAYER_MAPS)),
        ("LAYER_ENVELOPE", f64::from(LAYER_ENVELOPE)),
        ("CHANNEL_MOTOR", f64::from(CHANNEL_MOTOR)),
        ("CHANNEL_INVERTER", f64::from(CHANNEL_INVERTER)),
        ("CHANNEL_GEARBOX", f64::from(CHANNEL_GEARBOX)),
        ("ENGINE_MAP", f64::from(ENGINE_MAP)),
        ("TIRE_BRIXIUS", f64::from(TireCurve::ID_BRIXIUS)),
        ("TIRE_MAGIC_FORMULA", f64::from(TireCurve::ID_MAGIC_FORMULA)),
        ("TIRE_LUGRE", f64::from(TireCurve::ID_LUGRE)),
        ("ILLINOIS_STEPS", ILLINOIS_STEPS as f64),
        ("LUGRE_PEAK_POINTS", LUGRE_PEAK_POINTS as f64),
        (
            "RATIO_SLIP_STEP",
            tractor_sweep::model::lane::step::RATIO_SLIP_STEP,
        ),
        (
            "CVT_STEPS",
            tractor_sweep::model::hybrid::transmission::CVT_STEPS as f64,
        ),
        ("MODE_BATTERY", f64::from(Mode::Battery as u8)),
        ("MODE_HYBRID", f64::from(Mode::Hybrid as u8)),
        ("MODE_MAX", f64::from(Mode::Max as u8)),
        ("HYBRID_SERIES_AMT", HybridKind::SeriesAmt as u32 as f64),
        ("HYBRID_SERIES_CVT", HybridKind::SeriesCvt as u32 as f64),
        (
            "HYBRID_POWER_SPLIT_1",
            HybridKind::PowerSplit1 as u32 as f64,
        ),
        (
            "HYBRID_POWER_SPLIT_2",
            HybridKind::PowerSplit2 as u32 as f64,
        ),
        (
            "STATE_F32_COUNT",
            f64::from(tractor_sweep::gpu::state::f32_count()),
        ),
        (
            "STATE_U32_COUNT",
            f64::from(tractor_sweep::gpu::state::u32_count()),
        ),
    ];
    let own: [(&str, &str); 3] = [
        (
            "ENVELOPE_TOLERANCE",
            "f32's margin for 'above the envelope' (the f64 twin uses 1e-9)",
        ),
        (
            "NO_RELEASE",
            "a sentinel: no release point this step (f32 near-max)",
        ),
        ("RPM", "30/π, derived from PI in the kernel"),
    ];
    let consts = wgsl_consts(LANE_WGSL);
    let mut unlisted = Vec::new();
    for (name, text) in &consts {
        if let Some((_, rust)) = mirrored.iter().find(|(n, _)| n == name) {
            let v: f64 = text.parse().unwrap_or_else(|_| panic!("{name} = {text}"));
            assert_eq!(v as f32, *rust as f32, "{name}: WGSL {text}, Rust {rust}");
        } else if !own.iter().any(|(n, _)| n == name) {
            unlisted.push(name.as_str());
        }
    }
    assert!(
        unlisted.is_empty(),
        "WGSL constants neither mirrored nor reasoned: {unlisted:?}"
    );
    for name in mirrored.iter().map(|m| m.0).chain(own.iter().map(|o| o.0)) {
        assert!(
            consts.iter().any(|(n, _)| n == name),
            "{name} is listed but not in the kernel"
        );
    }
}

/// The functions a WGSL source defines, each with the names it calls
/// (comments stripped; a call is a defined name followed by `(`).
fn wgsl_call_graph(src: &str) -> std::collections::BTreeMap<String, Vec<String>> {
    let code: String = src
        .lines()
        .map(|l| l.split("//").next().unwrap())
        .collect::<Vec<_>>()
        .join("\n");
    let starts: Vec<(usize, String)> = code
        .match_indices("fn ")
        .filter(|(i, _)| *i == 0 || !code.as_bytes()[i - 1].is_ascii_alphanumeric())
        .filter_map(|(i, _)| {
            let name: String = code[i + 3..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            (!name.is_empty()).then_some((i, name))
        })
        .collect();
    let names: std::collections::BTreeSet<&str> = starts.iter().map(|(_, n)| n.as_str()).collect();
    let mut graph = std::collections::BTreeMap::new();
    for (k, (start, name)) in starts.iter().enumerate() {
        let end = starts.get(k + 1).map_or(code.len(), |s| s.0);
        let body = &code[start + 3 + name.len()..end];
        let mut calls = Vec::new();
        let mut word = String::new();
        for c in body.chars() {
            if c.is_alphanumeric() || c == '_' {
                word.push(c);
                continue;
            }
            if c == '(' && names.contains(word.as_str()) && word != *name {
                calls.push(word.clone());
            }
            word.clear();
        }
        graph.insert(name.clone(), calls);
    }
    graph
}

/// Test-only WGSL is not in the production kernel: every function of
/// `LANE_WGSL` is reached from an entry point; the functions only the
/// per-function tests call live in shaders/test_functions.wgsl.
#[test]
fn every_kernel_function_is_reached_from_an_entry_point() {
    let g = wgsl_call_graph(LANE_WGSL);
    let entries = ["lane_init", "lane_main", "hybrid_init", "hybrid_main"];
    let mut seen = std::collections::BTreeSet::new();
    let mut stack: Vec<&str> = entries.to_vec();
    while let Some(f) = stack.pop() {
        if seen.insert(f) {
            stack.extend(g[f].iter().map(String::as_str));
        }
    }
    let unused: Vec<&str> = g
        .keys()
        .map(String::as_str)
        .filter(|f| !seen.contains(f))
        .collect();
    assert!(
        unused.is_empty(),
        "kernel functions no entry point calls: {unused:?}"
    );
    // The reader sees calls: the test-only functions call kernel ones.
    let t = wgsl_call_graph(&format!("{LANE_WGSL}\n{TEST_FUNCTIONS_WGSL}"));
    assert!(t["tire_loads"].contains(&"tire_loads_sin_cos".to_string()));
    assert!(g["lane_main"].len() > 3, "{:?}", g["lane_main"]);
}
