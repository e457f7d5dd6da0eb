//! benches/gpu-machine.sh, the bare GPU machine's benchmark, end to end on
//! lavapipe with a reduced grid, so that the script cannot rot before a GPU
//! machine runs it: it must find the adapter, run every step from the binary
//! alone, write every row and at most 7 files. Without lavapipe it is skipped
//! loudly; with CI=true it fails instead.

use std::path::Path;
use std::process::Command;

const REDUCED: &str = r#"
[sim]
dt_s = 0.1

[space]
topologies = ["axle_individual", "central_motor"]
machine_types = ["psm"]
gears = [1, 2]
ai_rear_kw = { min_kw = 60.0, max_kw = 150.0, step_kw = 90.0 }
ai_front_kw = { min_kw = 40.0, max_kw = 100.0, step_kw = 60.0 }
central_kw = { min_kw = 100.0, max_kw = 220.0, step_kw = 120.0 }
gear_step = { min = 1.0, max = 2.0, step = 1.0 }
"#;

fn lavapipe() -> bool {
    Path::new("/usr/share/vulkan/icd.d/lvp_icd.x86_64.json").exists()
}

#[test]
fn the_gpu_machine_script_runs_from_the_binary_alone_on_lavapipe() {
    if !lavapipe() {
        assert_ne!(
            std::env::var("CI").as_deref(),
            Ok("true"),
            "CI=true and no lavapipe (mesa-vulkan-drivers) for the GPU-machine script"
        );
        eprintln!("!!!!!!!! GPU-MACHINE SCRIPT TEST SKIPPED: no lavapipe !!!!!!!!");
        return;
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gpu-machine");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("reduced.toml"), REDUCED).unwrap();
    let out = dir.join("out");
    // the binary alone, away from the checkout: a copy with its COMMIT file
    let dist = dir.join("dist");
    std::fs::create_dir_all(&dist).unwrap();
    std::fs::copy(
        env!("CARGO_BIN_EXE_tractor-sweep"),
        dist.join("tractor-sweep"),
    )
    .unwrap();
    std::fs::write(
        dist.join("COMMIT"),
        "0123456789abcdef0123456789abcdef01234567\n",
    )
    .unwrap();
    let o = Command::new("bash")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/gpu-machine.sh"))
        .env("BIN", dist.join("tractor-sweep"))
        .env("OUT", &out)
        .env("ADAPTER", "llvmpipe")
        .env("WGPU_BACKEND", "vulkan")
        .env("CONFIG", dir.join("reduced.toml"))
        .env("CANDIDATES", "4")
        .output()
        .unwrap();
    let text = std::fs::read_to_string(out.join("gpu-machine.md")).unwrap_or_default();
    assert!(
        o.status.success(),
        "{}\n{}\n{text}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains("commit: 0123456789abcdef"), "{text}");
    assert!(text.contains("- adapter: llvmpipe"), "{text}");
    let row = |name: &str| {
        text.lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("no {name} row in\n{text}"))
            .to_string()
    };
    assert!(row("check").contains("| 0 |") && row("check").contains("check passed"));
    for name in ["bench_default", "bench_1ms", "cpu_1ms"] {
        let r = row(name);
        let cells: Vec<&str> = r.split('|').map(str::trim).collect();
        assert_eq!(cells[3], "0", "{r}");
        let rate: f64 = cells[7].parse().unwrap_or_else(|_| panic!("{r}"));
        assert!(rate > 1e3, "{r}");
    }
    // the families table follows its row
    assert!(row("families").contains("| 0 |"));
    assert!(
        text.contains("| family |") || text.contains("| topology family"),
        "{text}"
    );
    let files = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().is_file())
        .count();
    assert!(files <= 7, "{files} files in {}", out.display());

    // an adapter that is not there: refused within the preflight, exit 2
    let o = Command::new("bash")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/gpu-machine.sh"))
        .env("BIN", dist.join("tractor-sweep"))
        .env("OUT", dir.join("none"))
        .env("ADAPTER", "NoSuchCard")
        .env("WGPU_BACKEND", "vulkan")
        .env("CONFIG", dir.join("reduced.toml"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let none = std::fs::read_to_string(dir.join("none/gpu-machine.md")).unwrap();
    assert!(
        none.contains("**not found**") && none.contains("NoSuchCard"),
        "{none}"
    );
}
