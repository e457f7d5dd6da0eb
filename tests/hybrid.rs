//! The hybrid paper's designs (src/model/hybrid/lane.rs, src/hybrid_scenario.rs):
//! the committed Z2P stand-in is what the generator makes, the physical
//! orderings hold (not the paper's digits), every design's energy balance
//! closes, the SOC stays in its window, runs are bit-identical, and a sweep
//! writes the hybrid columns.

mod common;

use tractor_sweep::hybrid_scenario as hs;
use tractor_sweep::maps::Library;
use tractor_sweep::model::metrics::LaneMetrics;
use tractor_sweep::space::{Candidate, Topology};

fn results() -> Vec<(Candidate, LaneMetrics)> {
    let cfg = hs::config().unwrap();
    hs::run(&cfg, &Library::embedded().unwrap()).unwrap()
}

fn of(r: &[(Candidate, LaneMetrics)], t: Topology) -> LaneMetrics {
    r.iter().find(|(c, _)| c.topology == t).unwrap().1
}

#[test]
fn the_committed_z2p_stand_in_is_what_the_generator_makes() {
    let cfg = hs::config().unwrap();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cycles/hybrid");
    let (csv, toml) = hs::cycle_files(&cfg).unwrap();
    let read =
        |ext: &str| std::fs::read_to_string(dir.join(format!("{}.{ext}", hs::CYCLE_NAME))).unwrap();
    assert_eq!(
        read("csv"),
        csv,
        "stale: `scenario hybrid --write-cycles cycles/hybrid`"
    );
    assert_eq!(read("toml"), toml);
    // 960 s, mean 8 km/h (the paper's Fig. 14)
    let r = hs::recording(&cfg).unwrap();
    let last = r.samples.last().unwrap();
    assert!((last.time_s - 960.0).abs() < 1e-9);
    let mean_kmh = last.distance_m / last.time_s * 3.6;
    assert!((mean_kmh - 8.0).abs() < 0.2, "{mean_kmh}");
}

#[test]
fn power_split_needs_less_energy_and_the_cvt_loses_less_in_the_motor() {
    let r = results();
    assert_eq!(r.len(), 4);
    let amt = of(&r, Topology::SeriesAmt);
    let cvt = of(&r, Topology::SeriesCvt);
    for t in [Topology::PowerSplit1pg, Topology::PowerSplit2pg] {
        let s = of(&r, t);
        assert!(
            s.energy_kwh < amt.energy_kwh,
            "{t}: {} vs series AMT {}",
            s.energy_kwh,
            amt.energy_kwh
        );
        assert!(s.hybrid.fuel_kg < amt.hybrid.fuel_kg);
        // the split sends engine power to the wheels through the ring
        assert!(s.hybrid.ring_kwh > 0.3 * s.hybrid.engine_kwh, "{t}");
    }
    assert!(cvt.hybrid.motor_loss_kwh < amt.hybrid.motor_loss_kwh);
    for (c, m) in &r {
        assert!(m.completed, "{}", c.topology);
        assert!(m.rms_speed_error_kmh < 0.5, "{}: {m:?}", c.topology);
        assert_eq!(m.hybrid.unserved_kwh, 0.0, "{}", c.topology);
        assert!(m.full_throttle_s < 10.0 && m.stall_s == 0.0);
        // fuel 4–5 kg on 960 s of ploughing (the paper: 4.47–4.66 kg)
        assert!(
            (3.5..5.5).contains(&m.hybrid.fuel_kg),
            "{}",
            m.hybrid.fuel_kg
        );
    }
}

#[test]
fn the_energy_balance_of_engine_generator_battery_motor_and_wheels_closes() {
    for (c, m) in results() {
        let h = &m.hybrid;
        // engine + the cells' EMF energy (+ what the bus lacked − what it dumped)
        let input = h.engine_kwh + h.battery_chem_kwh + h.unserved_kwh - h.dumped_kwh;
        let output = m.wheel_kwh
            + h.generator_loss_kwh
            + h.planetary_loss_kwh
            + h.motor_loss_kwh
            + h.transmission_loss_kwh
            + h.battery_loss_kwh
            + m.pto_kwh
            + m.aux_kwh;
        let rel = (input - output).abs() / input;
        assert!(
            rel < 1e-3,
            "{}: in {input} out {output} ({rel:e})",
            c.topology
        );
        // the bus: battery terminal + generator = motor + PTO + aux
        let bus =
            h.battery_out_kwh - h.battery_in_kwh + h.generator_kwh + h.unserved_kwh - h.dumped_kwh;
        let load = h.motor_electric_kwh + m.pto_kwh + m.aux_kwh;
        assert!(
            (bus - load).abs() < 1e-3 * load.abs().max(1.0),
            "{}: {bus} {load}",
            c.topology
        );
        // fuel against the engine's work: a diesel's mean efficiency, 30–45 %
        let eta = h.engine_kwh / h.fuel_kwh;
        assert!((0.30..0.45).contains(&eta), "{}: η_e {eta}", c.topology);
        // every loss is a loss
        for (name, v) in [
            ("generator", h.generator_loss_kwh),
            ("planetary", h.planetary_loss_kwh),
            ("motor", h.motor_loss_kwh),
            ("transmission", h.transmission_loss_kwh),
            ("battery", h.battery_loss_kwh),
        ] {
            assert!(v >= -1e-9, "{}: {name} loss {v}", c.topology);
        }
        // SOC-corrected total = fuel + EMF energy
        assert!((m.energy_kwh - (h.fuel_kwh + h.battery_chem_kwh)).abs() < 1e-9);
    }
}

#[test]
fn soc_stays_in_its_window_and_mode_times_add_up() {
    let cfg = hs::config().unwrap();
    let b = &cfg.hybrid.battery;
    for (c, m) in results() {
        let h = &m.hybrid;
        assert!(
            h.soc_final >= b.soc_min && h.soc_final <= b.soc_max,
            "{}: {}",
            c.topology,
            h.soc_final
        );
        assert_eq!(h.soc_initial, b.soc_initial);
        // cut at the cycle's end like every other integral
        let modes: f64 = h.mode_s.iter().sum();
        assert!((modes - m.time_s).abs() < 1e-9, "{modes} {}", m.time_s);
        // the engine runs most of a ploughing cycle
        assert!(h.mode_s[1] + h.mode_s[2] > 0.5 * m.time_s);
    }
}

#[test]
fn motoring_and_generating_split_the_motor_figures() {
    use tractor_sweep::model::metrics::HybridMetrics;
    for (c, m) in results() {
        let h = &m.hybrid;
        let (mi, mo) = h.motoring_kwh();
        let (gi, go) = h.generating_kwh();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * (1.0 + b.abs());
        assert!(close(mi + gi, h.motor_in_kwh), "{}", c.topology);
        assert!(close(mo + go, h.motor_out_kwh), "{}", c.topology);
        assert!(close(mi - go, h.motor_electric_kwh), "{}", c.topology);
        let (ml, me) = HybridMetrics::loss_and_efficiency((mi, mo));
        let (gl, ge) = HybridMetrics::loss_and_efficiency((gi, go));
        assert!(close(ml + gl, h.motor_loss_kwh), "{}", c.topology);
        // both directions lose energy; the motor drives far more than it brakes
        assert!(
            me > 0.5 && me < 1.0 && ge > 0.3 && ge < 1.0,
            "{}: {me} {ge}",
            c.topology
        );
        assert!(mi > gi, "{}", c.topology);
    }
}

#[test]
fn the_traction_motor_has_the_papers_rating() {
    let cfg = hs::config().unwrap();
    let line = hs::motor_rating(&cfg, &Library::embedded().unwrap());
    // Table 1 of the hybrid paper: 264 kW, 720 N·m, base speed 3,500 rpm
    assert!(
        line.starts_with("Traction motor: 264 kW, 720 N·m up to 3500 rpm"),
        "{line}"
    );
}

#[test]
fn simulate_of_a_hybrid_lane_reports_the_hybrid_figures_and_trace() {
    let dir = common::cli::scratch("hybrid-simulate");
    let trace = dir.join("trace.csv");
    let o = common::cli::ok(&[
        "simulate",
        "--config",
        "cycles/hybrid/config.toml",
        "--cycles",
        "cycles/hybrid/z2p_ploughing.csv",
        "--id",
        "0",
        "--cycle",
        "z2p_ploughing",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(
        out.contains("fuel ") && out.contains("SOC 0.600 → "),
        "{out}"
    );
    assert!(
        out.contains("motoring: loss") && out.contains("modes: battery"),
        "{out}"
    );
    assert!(!out.contains("on a 100 kWh battery"), "{out}");
    let text = std::fs::read_to_string(&trace).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for col in [
        "engine_speed_rpm",
        "engine_torque_nm",
        "generator_kw",
        "soc",
        "mode",
        "ring_kw",
    ] {
        assert!(header.contains(&col), "{col} missing from {header:?}");
    }
    let soc = header.iter().position(|c| *c == "soc").unwrap();
    let last: Vec<&str> = text.lines().last().unwrap().split(',').collect();
    let s: f64 = last[soc].parse().unwrap();
    assert!(s > 0.1 && s < 0.95, "{s}");
}

#[test]
fn hybrid_lanes_are_bit_identical_run_to_run() {
    assert_eq!(results(), results());
}

/// The fuel column of a hybrid sweep on one backend (its CSVs checked).
fn hybrid_sweep_fuel(backend: &str) -> Vec<f64> {
    let exe = env!("CARGO_BIN_EXE_tractor-sweep");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("ts-hybrid-{backend}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let st = std::process::Command::new(exe)
        .args(["sweep", "--backend", backend, "--config"])
        .arg(root.join("cycles/hybrid/config.toml"))
        .arg("--cycles")
        .arg(root.join("cycles/hybrid/z2p_ploughing.csv"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{backend}: {}",
        String::from_utf8_lossy(&st.stderr)
    );
    for f in ["pareto.csv", "best.csv"] {
        assert!(out.join(f).is_file(), "{backend}: {f} missing");
    }
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "power_engine_kw",
        "battery_kwh",
        "z2p_ploughing_fuel_kg",
        "z2p_ploughing_soc_final",
        "z2p_ploughing_motor_mean_efficiency",
        "z2p_ploughing_hybrid_mode_s",
    ] {
        assert!(head.contains(&col), "{backend}: {col} missing");
    }
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4);
    let fuel = head
        .iter()
        .position(|c| *c == "z2p_ploughing_fuel_kg")
        .unwrap();
    let _ = std::fs::remove_dir_all(&out);
    rows.iter()
        .map(|r| r.split(',').nth(fuel).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn a_hybrid_sweep_writes_the_hybrid_columns_on_both_backends() {
    let cpu = hybrid_sweep_fuel("cpu");
    assert!(cpu.iter().all(|&f| f > 3.0), "{cpu:?}");
    if tractor_sweep::gpu::context::adapters().is_empty() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true and no GPU adapter"
        );
        eprintln!("!!!!!!!! GPU HYBRID SWEEP SKIPPED: no GPU adapter !!!!!!!!");
        return;
    }
    let gpu = hybrid_sweep_fuel("gpu");
    for (g, c) in gpu.iter().zip(&cpu) {
        assert!((g - c).abs() <= 3e-3 * c, "fuel GPU {g} vs CPU {c}");
    }
}
