//! Provenance in every output (issue 15, part 3): manifest.toml names the
//! program, the effective config's hash (config.toml beside it), the design
//! space, every cycle and map by hash, the step, backend, threads, times and
//! command line, and each written file's rows and SHA-256. Two identical runs
//! give identical manifests apart from the times; a changed config, cycle or
//! step changes its hash.

mod common;

use common::cli::*;
use std::path::Path;
use tractor_sweep::hash::sha256_hex;
use tractor_sweep::manifest::Manifest;

/// One candidate, so a run is quick.
const ONE: &str = r#"
[sim]
dt_s = 0.1

[space]
topologies = ["central_motor"]
machine_types = ["psm"]
gears = [1]
central_kw = { min_kw = 145.0, max_kw = 145.0, step_kw = 75.0 }
"#;

fn sweep(dir: &Path, name: &str, config: &str, extra: &[&str]) -> Manifest {
    let c = dir.join(format!("{name}.toml"));
    std::fs::write(&c, config).unwrap();
    let out = dir.join(name);
    let mut args = vec![
        "sweep",
        "--config",
        s(&c),
        "--backend",
        "cpu",
        "--threads",
        "1",
    ];
    args.extend(extra);
    args.extend(["--out", s(&out)]);
    ok(&args);
    Manifest::read(&out).unwrap()
}

/// The manifest text without its time lines and its command line (which names the folder).
fn timeless(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("manifest.toml"))
        .unwrap()
        .lines()
        .filter(|l| !l.contains("_utc = "))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn every_sweep_writes_a_manifest_whose_hashes_follow_its_inputs() {
    let dir = scratch("provenance");
    let a = sweep(&dir, "a", ONE, &[]);
    let out = dir.join("a");
    // What it names.
    assert_eq!(a.kind, "sweep");
    assert_eq!(a.program.version, env!("CARGO_PKG_VERSION"));
    assert!(!a.program.commit.is_empty());
    assert!(a.program.command_line.iter().any(|x| x == "--threads"));
    assert_eq!(a.run.backend, "cpu");
    assert_eq!(a.run.threads, 1);
    assert!(a.run.started_utc.ends_with('Z') && a.run.finished_utc >= a.run.started_utc);
    assert_eq!(a.inputs.dt_s, 0.1);
    assert_eq!(a.inputs.candidates, 1);
    let names: Vec<&str> = a.inputs.cycles.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "tillage",
            "fertilizing",
            "seed_drill",
            "mowing",
            "transport"
        ]
    );
    // Hashes a user can check with sha256sum.
    let tillage =
        std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/cycles/tillage.csv")).unwrap();
    assert_eq!(a.inputs.cycles[0].csv_sha256, sha256_hex(&tillage));
    let map = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/psm_motor.csv")).unwrap();
    assert_eq!(a.inputs.maps["psm_motor.csv"], sha256_hex(&map));
    // the eight electric maps and the engine map, three files each
    assert_eq!(a.inputs.maps.len(), 27);
    let engine = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/maps/diesel_157kw.csv"
    ))
    .unwrap();
    assert_eq!(a.inputs.maps["diesel_157kw.csv"], sha256_hex(&engine));
    assert_eq!(a.inputs.engine_map, "built-in maps/diesel_157kw");
    let config = std::fs::read(out.join("config.toml")).unwrap();
    assert_eq!(a.inputs.config_sha256, sha256_hex(&config));
    for f in &a.files {
        let bytes = std::fs::read(out.join(&f.name)).unwrap();
        assert_eq!(f.sha256, sha256_hex(&bytes), "{}", f.name);
        assert_eq!(f.bytes, bytes.len() as u64);
    }
    let sweep_csv = a.file("sweep.csv").expect("sweep.csv listed");
    assert_eq!(sweep_csv.rows, 1);
    // sweep.csv stays a plain CSV.
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert!(text.starts_with("candidate_id,"));
    // The effective config reads back as the config it hashes.
    let again = tractor_sweep::config::Config::from_toml_str(
        std::str::from_utf8(&config).unwrap(),
        "config.toml",
    )
    .unwrap();
    assert_eq!(again.to_toml_string().as_bytes(), &config[..]);

    // The same run again: the same manifest apart from the times (and the
    // folder in the command line).
    let b = sweep(&dir, "b", ONE, &[]);
    assert_eq!(a.inputs, b.inputs);
    assert_eq!(a.files, b.files);
    assert_eq!(
        timeless(&out).replace("/a", "/b"),
        timeless(&dir.join("b")),
        "identical runs, different manifests"
    );

    // A changed config: the config hash changes, not the space's.
    let c = sweep(
        &dir,
        "c",
        &ONE.replace("[sim]\n", "[sim]\nbattery_kwh = 200.0\n"),
        &[],
    );
    assert_ne!(c.inputs.config_sha256, a.inputs.config_sha256);
    assert_eq!(c.inputs.space_sha256, a.inputs.space_sha256);
    assert_eq!(c.inputs.cycles, a.inputs.cycles);
    // A changed space changes both.
    let d = sweep(&dir, "d", &ONE.replace("145.0", "150.0"), &[]);
    assert_ne!(d.inputs.space_sha256, a.inputs.space_sha256);
    assert_ne!(d.inputs.config_sha256, a.inputs.config_sha256);
    // A changed step: dt and the config hash.
    let e = sweep(&dir, "e", ONE, &["--dt", "0.05"]);
    assert_eq!(e.inputs.dt_s, 0.05);
    assert_ne!(e.inputs.config_sha256, a.inputs.config_sha256);
    assert_eq!(e.inputs.space_sha256, a.inputs.space_sha256);
    assert_eq!(e.inputs.maps, a.inputs.maps);
}

#[test]
fn a_changed_cycle_changes_that_cycle_s_hashes_only() {
    let dir = scratch("provenance-cycles");
    let cyc = dir.join("cycles");
    std::fs::create_dir_all(&cyc).unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("cycles");
    let names = [
        "tillage",
        "fertilizing",
        "seed_drill",
        "mowing",
        "transport",
    ];
    for n in names {
        for ext in ["csv", "toml"] {
            std::fs::copy(
                src.join(format!("{n}.{ext}")),
                cyc.join(format!("{n}.{ext}")),
            )
            .unwrap();
        }
    }
    let paths: Vec<String> = names
        .iter()
        .map(|n| s(&cyc.join(format!("{n}.csv"))).to_string())
        .collect();
    let mut args: Vec<&str> = vec!["--cycles"];
    args.extend(paths.iter().map(|p| p.as_str()));
    let a = sweep(&dir, "a", ONE, &args);
    // The committed files hash as the embedded reference did.
    let reference = sweep(&dir, "ref", ONE, &[]);
    for (x, y) in a.inputs.cycles.iter().zip(&reference.inputs.cycles) {
        assert_eq!(x.csv_sha256, y.csv_sha256);
        assert_eq!(x.demand_sha256, y.demand_sha256);
    }
    // Mowing's soil changes: its sidecar and demand hashes change, nothing else.
    let sidecar = cyc.join("mowing.toml");
    let text = std::fs::read_to_string(&sidecar).unwrap();
    let cone = text
        .lines()
        .find(|l| l.starts_with("cone_index_kpa"))
        .expect("a cone index")
        .to_string();
    std::fs::write(&sidecar, text.replace(&cone, "cone_index_kpa = 777.0")).unwrap();
    let b = sweep(&dir, "b", ONE, &args);
    for (i, (x, y)) in a.inputs.cycles.iter().zip(&b.inputs.cycles).enumerate() {
        if names[i] == "mowing" {
            assert_eq!(x.csv_sha256, y.csv_sha256);
            assert_ne!(x.sidecar_sha256, y.sidecar_sha256);
            assert_ne!(x.demand_sha256, y.demand_sha256);
        } else {
            assert_eq!(x, y, "{} changed", names[i]);
        }
    }
    assert_eq!(a.inputs.config_sha256, b.inputs.config_sha256);
    assert_ne!(a.inputs, b.inputs);
}
