//! `optimize --method pso` from the command line: the swarm against the
//! exhaustive sweep on a small space, deterministic per seed, and settings
//! out of range refused by name.

const EXE: &str = env!("CARGO_BIN_EXE_tractor-sweep");

const SMALL: &str = "[space]\nai_rear_kw = { min_kw = 50.0, max_kw = 150.0, step_kw = 25.0 }\n\
ai_front_kw = { min_kw = 30.0, max_kw = 100.0, step_kw = 35.0 }\n\
central_kw = { min_kw = 70.0, max_kw = 220.0, step_kw = 50.0 }\n\
gear_step = { min = 1.0, max = 3.0, step = 1.0 }\n";

fn run(dir: &std::path::Path, extra: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(EXE)
        .current_dir(dir)
        .args(["optimize", "--backend", "cpu", "--config", "small.toml"])
        .args(extra)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_swarm_is_ranked_against_the_exhaustive_sweep() {
    let dir = std::env::temp_dir().join(format!("ts-pso-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("small.toml"), SMALL).unwrap();
    let (ok, stdout, stderr) = run(&dir, &["--compare-seeds", "3", "--out", "pso.md"]);
    assert!(ok, "{stderr}");
    let md = std::fs::read_to_string(dir.join("pso.md")).unwrap();
    let rows: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| seed"))
        .collect();
    assert_eq!(rows.len(), 3, "{md}");
    for (k, r) in rows.iter().enumerate() {
        let cells: Vec<&str> = r.split('|').map(str::trim).collect();
        assert_eq!(cells[1], (k + 1).to_string());
        let rank: usize = cells[3].parse().unwrap();
        assert!(rank >= 1);
        let gap: f64 = cells[4].trim_end_matches(" %").parse().unwrap();
        assert!(gap >= 0.0 && (rank > 1 || gap == 0.0), "{r}");
    }
    assert!(md.contains("The optimum was found in"), "{md}");
    assert!(stdout.contains("seed 1: best candidate"), "{stdout}");
    // the same seed gives the same swarm
    let (_, again, _) = run(&dir, &["--compare-seeds", "3"]);
    let table = |s: &str| -> Vec<String> {
        s.lines()
            .filter(|l| l.starts_with("| ") && !l.contains("seed |"))
            .map(String::from)
            .collect()
    };
    assert_eq!(table(&stdout), table(&again));
    for (flag, value, field) in [
        ("--particles", "0", "particles"),
        ("--inertia-end", "3", "inertia_end"),
        ("--c-social=-1", "-1", "c_social"),
        ("--tolerance", "1", "tolerance"),
    ] {
        // `--flag=-1`: a negative value is not taken for a flag
        let args: Vec<&str> = if flag.contains('=') {
            vec![flag]
        } else {
            vec![flag, value]
        };
        let (ok, _, err) = run(&dir, &args);
        assert!(
            !ok && err.contains(field) && err.contains(value),
            "{flag}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
