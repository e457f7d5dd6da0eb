//! Efficiency maps (docs/model.md §4): the file format and its refusals, the committed
//! maps reproduced by the generator, lookups and scaling on a real map, and the
//! validation against the published reference maps.

use std::path::{Path, PathBuf};
use tractor_sweep::maps::{
    generate, load_map, load_map_from_str, loss, map_texts, validate, write_map, Library,
    MachineType,
};

const META: &str = "name = \"t\"\ncomponent = \"motor\"\nmachine = \"psm\"\nreference_power_kw = 10.0\n\
base_speed_rpm = 100.0\nmax_speed_rpm = 200.0\nmax_torque_nm = 20.0\ngears = 0\ngenerator = \"test\"\n";
const FULLLOAD: &str = "speed_rpm,torque_max_nm\n0,20\n100,20\n200,10\n";

/// A 3 × 3 map (speeds 0, 100, 200 rpm; torques 0, 10, 20 N·m), rows speed-major.
fn rows() -> Vec<String> {
    let mut v = Vec::new();
    for n in [0, 100, 200] {
        for t in [0, 10, 20] {
            let e = if n == 0 || t == 0 { 0.0 } else { 0.9 };
            v.push(format!("{n},{t},{e}"));
        }
    }
    v
}

fn text(rows: &[String]) -> String {
    format!("speed_rpm,torque_nm,efficiency\n{}\n", rows.join("\n"))
}

fn refuse(csv: &str, fullload: &str, want: &[&str]) {
    let err = load_map_from_str(csv, fullload, META, Path::new("bench/x.csv"))
        .expect_err("the loader must refuse this map")
        .to_string();
    for w in want {
        assert!(err.contains(w), "message '{err}' lacks '{w}'");
    }
}

#[test]
fn a_valid_small_map_loads() {
    let m = load_map_from_str(&text(&rows()), FULLLOAD, META, Path::new("x.csv")).unwrap();
    assert_eq!((m.grid.n_speed, m.grid.n_torque), (3, 3));
    assert_eq!(m.grid.speed_step_rpm, 100.0);
    assert_eq!(m.at(2, 1), 0.9);
}

#[test]
fn refuses_a_non_regular_grid() {
    let mut r = rows();
    r[6] = "250,0,0".into(); // data row 7
    refuse(
        &text(&r),
        FULLLOAD,
        &["bench/x.csv", "row 7", "speed_rpm", "'250'", "regular grid"],
    );
}

#[test]
fn refuses_efficiency_out_of_range() {
    let mut r = rows();
    r[4] = "100,10,1.2".into();
    refuse(
        &text(&r),
        FULLLOAD,
        &["bench/x.csv", "row 5", "efficiency", "'1.2'", "(0, 1]"],
    );
    // 0 is refused where the output power is not 0
    r[4] = "100,10,0".into();
    refuse(&text(&r), FULLLOAD, &["row 5", "efficiency", "'0'"]);
}

#[test]
fn refuses_nan() {
    let mut r = rows();
    r[5] = "100,20,NaN".into();
    refuse(
        &text(&r),
        FULLLOAD,
        &["bench/x.csv", "row 6", "efficiency", "'NaN'", "finite"],
    );
}

#[test]
fn refuses_a_hole_inside_the_envelope() {
    let mut r = rows();
    r.remove(4); // (100 rpm, 10 N·m); the point below it is data row 4
    refuse(
        &text(&r),
        FULLLOAD,
        &["bench/x.csv", "row 4", "torque_nm", "'10'", "hole"],
    );
}

#[test]
fn refuses_a_rising_envelope() {
    let fl = "speed_rpm,torque_max_nm\n0,10\n100,20\n200,10\n";
    refuse(
        &text(&rows()),
        fl,
        &[
            "bench/x_fullload.csv",
            "row 2",
            "torque_max_nm",
            "'20'",
            "must not rise",
        ],
    );
}

#[test]
fn refuses_a_full_load_curve_on_other_speeds() {
    let fl = "speed_rpm,torque_max_nm\n0,20\n150,20\n200,10\n";
    refuse(
        &text(&rows()),
        fl,
        &["bench/x_fullload.csv", "row 2", "speed_rpm", "'150'"],
    );
}

#[test]
fn refuses_a_missing_column() {
    let csv = text(&rows()).replace("torque_nm", "torque");
    refuse(
        &csv,
        FULLLOAD,
        &[
            "bench/x.csv",
            "row 0",
            "torque_nm",
            "speed_rpm,torque,efficiency",
            "missing column",
        ],
    );
}

#[test]
fn fills_points_above_the_envelope_of_a_published_style_map() {
    // (200 rpm, 20 N·m) is above T_max(200) = 10 and not listed: it takes the
    // value at the envelope of its column, η(200, 10) = 0.8.
    let mut r = rows();
    r[7] = "200,10,0.8".into();
    r.remove(8);
    let m = load_map_from_str(&text(&r), FULLLOAD, META, Path::new("x.csv")).unwrap();
    assert_eq!(m.at(2, 2), 0.8);
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ts-maps-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn refuses_a_machine_set_on_two_grids() {
    let dir = temp_dir("grids");
    for m in generate::all_maps() {
        write_map(&m, &dir).unwrap();
    }
    // psm_gearbox_2 on every other speed point: 51 points of 320 rpm
    let mut g = generate::gearbox_map(MachineType::Psm, 2);
    let keep: Vec<usize> = (0..g.grid.n_speed).step_by(2).collect();
    let mut eta = Vec::new();
    for j in 0..g.grid.n_torque {
        for &i in &keep {
            eta.push(g.at(i, j));
        }
    }
    g.torque_max_nm = keep.iter().map(|&i| g.torque_max_nm[i]).collect();
    g.grid.n_speed = keep.len();
    g.grid.speed_step_rpm *= 2.0;
    g.eta = eta;
    write_map(&g, &dir).unwrap();
    let err = Library::load_dir(&dir).unwrap_err().to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    for w in [
        "psm_gearbox_2.csv",
        "row 0",
        "speed_rpm",
        "'51 points, step 320'",
        "psm_motor.csv",
    ] {
        assert!(err.contains(w), "message '{err}' lacks '{w}'");
    }
}

fn committed() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("maps")
}

#[test]
fn generator_reproduces_the_committed_maps_byte_for_byte() {
    for m in generate::all_maps() {
        let (csv, fl, toml) = map_texts(&m);
        let name = &m.meta.name;
        for (suffix, want) in [(".csv", csv), ("_fullload.csv", fl), (".toml", toml)] {
            let p = committed().join(format!("{name}{suffix}"));
            let have = std::fs::read_to_string(&p).unwrap();
            assert!(have == want, "{} differs from `maps generate`", p.display());
        }
    }
}

#[test]
fn embedded_library_equals_the_folder_and_shares_one_grid_per_machine() {
    let lib = Library::embedded().unwrap();
    assert_eq!(lib, Library::load_dir(&committed()).unwrap());
    for t in MachineType::ALL {
        let mm = lib.machine(t);
        for m in mm.iter() {
            assert_eq!(m.grid, mm.motor.grid, "{}", m.meta.name);
            assert_eq!(m.torque_max_nm, mm.motor.torque_max_nm, "{}", m.meta.name);
            assert!(m.grid.n_speed >= 90 && m.grid.n_speed <= 130);
        }
    }
}

#[test]
fn generated_envelope_is_constant_torque_then_constant_power() {
    let m = load_map(&committed().join("psm_motor.csv")).unwrap();
    // T_max = 310 N·m up to 150 kW/310 N·m = 483.87 rad/s = 4620.6 rpm
    assert_eq!(m.torque_max(4480.0), 310.0);
    // at 16000 rpm: 150000/1675.516 = 89.5247 N·m (written with 4 decimals)
    assert!((m.torque_max(16000.0) - 89.5247).abs() < 1e-4);
    assert!((m.meta.base_speed_rpm - 4620.6).abs() < 0.05);
}

#[test]
fn lookup_on_the_psm_map_at_and_between_grid_points() {
    let m = load_map(&committed().join("psm_motor.csv")).unwrap();
    let p = loss::PsmParams::default();
    // grid point (i = 20, j = 50): 3200 rpm, 155 N·m; stored with 6 decimals
    let at = m.lookup(3200.0, 155.0).eta;
    assert_eq!(at, m.at(20, 50));
    assert!((at - loss::psm_point(&p, 3200.0, 155.0).efficiency()).abs() <= 5e-7);
    // between: 3240 rpm (a = 0.25), 156.55 N·m (b = 0.5)
    let want = 0.75 * 0.5 * m.at(20, 50)
        + 0.25 * 0.5 * m.at(21, 50)
        + 0.75 * 0.5 * m.at(20, 51)
        + 0.25 * 0.5 * m.at(21, 51);
    assert!((m.lookup(3240.0, 156.55).eta - want).abs() < 1e-12);
    // and it stays close to the model itself (the map is smooth there)
    assert!((want - loss::psm_point(&p, 3240.0, 156.55).efficiency()).abs() < 2e-4);
}

#[test]
fn scaling_a_generated_map() {
    let lib = Library::embedded().unwrap();
    let m = &lib.im.motor; // 150 kW reference
    let s = m.scaled(75.0); // k = 0.5
    assert_eq!(s.k, 0.5);
    // envelope halves: 150 N·m below base, 0.5·150000/ω above (at 12000 rpm 59.68 N·m)
    assert!((s.torque_max(2000.0) - 150.0).abs() < 1e-9);
    assert!((s.torque_max(12000.0) - 0.5 * 119.3662).abs() < 1e-4);
    // η_P(n, T) = η_ref(n, T/k)
    assert_eq!(s.lookup(5000.0, 60.0).eta, m.lookup(5000.0, 120.0).eta);
    // outside the scaled envelope the lookup clamps and says so
    let l = s.lookup(12000.0, 100.0);
    assert!(l.clamped);
    assert_eq!(l.eta, m.lookup(12000.0, m.torque_max(12000.0)).eta);
}

/// Against the published maps' committed figures (maps/reference/: every 7th
/// speed and torque of each 160 × 160 grid, the peak and the full-load curve).
#[test]
fn motor_maps_match_the_published_maps() {
    let lib = Library::embedded().unwrap();
    for t in MachineType::ALL {
        let m = &lib.machine(t).motor;
        let r = validate::Reference::embedded(t).unwrap();
        let v = validate::validate(m, &r);
        let dpeak = (v.peak_ours.0 - v.peak_ref.0) * 100.0;
        eprintln!(
            "{t}: peak Δ {dpeak:+.2} points, mean |Δη| {:.2} points over {} of {}, IoU {:.3}",
            v.mean_abs_diff * 100.0,
            v.n_common,
            r.points.len(),
            v.iou
        );
        assert!(dpeak.abs() <= 1.5, "{t}: peak differs by {dpeak} points");
        assert!(
            v.mean_abs_diff <= 0.03,
            "{t}: mean |Δη| = {}",
            v.mean_abs_diff
        );
        // The full grids' > 10 000 common points: over half of the published points.
        assert!(
            2 * v.n_common > r.points.len(),
            "{t}: only {} of {} points in common",
            v.n_common,
            r.points.len()
        );
        assert!(v.iou >= 0.5, "{t}: near-peak IoU {}", v.iou);
    }
}

/// The committed figures are what maps/reference/README.md says: a few
/// hundred points on a subgrid of at most 24 speeds, the published peak, and
/// the whole full-load curve (160 points up to the published maximum torque).
#[test]
fn committed_reference_figures_are_the_published_ones_sampled() {
    for (t, peak, t_max, n_max) in [
        (MachineType::Psm, 0.9832, 301.3302, 16000.0),
        (MachineType::Im, 0.9625, 302.284, 11985.965),
    ] {
        let r = validate::Reference::embedded(t).unwrap();
        assert!(
            (300..600).contains(&r.points.len()),
            "{t}: {}",
            r.points.len()
        );
        let mut speeds: Vec<u64> = r.points.iter().map(|p| p.0.to_bits()).collect();
        speeds.sort_unstable();
        speeds.dedup();
        // 160 speeds, every 7th and the last: 24, and the peak's own one.
        assert!(speeds.len() <= 25, "{t}: {} speeds", speeds.len());
        assert!((r.peak().0 - peak).abs() < 5e-5, "{t}: peak {:?}", r.peak());
        assert_eq!((r.max_torque_nm, r.max_speed_rpm), (t_max, n_max), "{t}");
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/reference");
        let text = std::fs::read_to_string(
            dir.join(format!("{}_fullload.csv", validate::reference_name(t))),
        )
        .unwrap();
        assert_eq!(text.lines().count(), 161, "{t}: header and 160 points");
        // what `maps info --reference maps/reference` reads is what is compiled in
        let loaded = validate::Reference::load(&dir, validate::reference_name(t)).unwrap();
        assert_eq!(loaded.points, r.points);
    }
}

// ---------- the diesel engine map (issue 9) ----------

mod engine_map {
    use super::committed;
    use std::path::Path;
    use tractor_sweep::maps::engine::{
        bsfc_g_per_kwh, embedded_engine_map, engine_map_texts, load_engine_map,
        load_engine_map_from_str, project_engine_map, ENGINE_MAP_NAME,
    };

    const META: &str = "name = \"e\"\ncomponent = \"engine\"\nreference_power_kw = 10.0\n\
rated_speed_rpm = 200.0\nidle_speed_rpm = 100.0\nmax_torque_nm = 20.0\nfuel_lhv_mj_kg = 43.0\n\
generator = \"test\"\n";
    // full-load power T·n: 0, 2000, 3000 (N·m·rpm), not falling
    const FULLLOAD: &str = "speed_rpm,torque_max_nm\n0,10\n100,20\n200,15\n";

    fn csv(e: [f64; 9]) -> String {
        let mut s = String::from("speed_rpm,torque_nm,efficiency\n");
        let mut k = 0;
        for n in [0, 100, 200] {
            for t in [0, 10, 20] {
                s.push_str(&format!("{n},{t},{}\n", e[k]));
                k += 1;
            }
        }
        s
    }

    const GOOD: [f64; 9] = [0.0, 0.0, 0.0, 0.0, 0.3, 0.35, 0.0, 0.32, 0.36];

    fn refuse(csv: &str, fullload: &str, want: &[&str]) {
        let err = load_engine_map_from_str(csv, fullload, META, Path::new("bench/e.csv"))
            .expect_err("the loader must refuse this engine map")
            .to_string();
        for w in want {
            assert!(err.contains(w), "message '{err}' lacks '{w}'");
        }
    }

    #[test]
    fn a_valid_small_engine_map_loads() {
        let m = load_engine_map_from_str(&csv(GOOD), FULLLOAD, META, Path::new("e.csv")).unwrap();
        assert_eq!((m.grid.n_speed, m.grid.n_torque), (3, 3));
        assert_eq!(m.torque_max(150.0), 17.5);
    }

    #[test]
    fn refuses_a_full_load_power_that_falls_with_speed() {
        // 200 rpm · 9 N·m = 1800 < 100 rpm · 20 N·m = 2000
        let fl = "speed_rpm,torque_max_nm\n0,10\n100,20\n200,9\n";
        refuse(
            &csv(GOOD),
            fl,
            &[
                "bench/e_fullload.csv",
                "row 3",
                "torque_max_nm",
                "'9'",
                "must not fall",
            ],
        );
    }

    #[test]
    fn refuses_a_full_load_torque_that_is_not_positive_or_not_finite() {
        let fl = "speed_rpm,torque_max_nm\n0,0\n100,20\n200,15\n";
        refuse(
            &csv(GOOD),
            fl,
            &["bench/e_fullload.csv", "row 1", "torque_max_nm", "'0'"],
        );
        let fl = "speed_rpm,torque_max_nm\n0,10\n100,inf\n200,15\n";
        refuse(&csv(GOOD), fl, &["row 2", "torque_max_nm", "finite"]);
    }

    #[test]
    fn refuses_an_efficiency_outside_0_to_half() {
        let mut e = GOOD;
        e[4] = 0.6; // (100 rpm, 10 N·m), data row 5
        refuse(
            &csv(e),
            FULLLOAD,
            &["bench/e.csv", "row 5", "efficiency", "'0.6'", "(0, 0.5]"],
        );
        e[4] = 0.0;
        refuse(&csv(e), FULLLOAD, &["row 5", "efficiency", "'0'"]);
    }

    #[test]
    fn refuses_a_metadata_file_of_another_component() {
        let meta = META.replace("\"engine\"", "\"motor\"");
        let err = load_engine_map_from_str(&csv(GOOD), FULLLOAD, &meta, Path::new("bench/e.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("bench/e.toml") && err.contains("component"),
            "{err}"
        );
    }

    #[test]
    fn generator_reproduces_the_committed_engine_map_byte_for_byte() {
        let m = project_engine_map();
        let (csv, fl, toml) = engine_map_texts(&m);
        for (suffix, want) in [(".csv", csv), ("_fullload.csv", fl), (".toml", toml)] {
            let p = committed().join(format!("{ENGINE_MAP_NAME}{suffix}"));
            let have = std::fs::read_to_string(&p).unwrap();
            assert!(have == want, "{} differs from `maps generate`", p.display());
        }
        let folder = load_engine_map(&committed().join(format!("{ENGINE_MAP_NAME}.csv"))).unwrap();
        assert_eq!(embedded_engine_map().unwrap(), folder);
    }

    #[test]
    fn engine_map_peak_bsfc_is_in_the_published_range() {
        // Published best BSFC of 150–160 kW tractor diesels: about 195–215 g/kWh.
        let m = embedded_engine_map().unwrap();
        let (eta, n, t) = m.peak();
        let bsfc = bsfc_g_per_kwh(eta, m.meta.fuel_lhv_mj_kg);
        eprintln!("peak η {eta:.4} at {n} rpm, {t} N·m: {bsfc:.1} g/kWh");
        assert!((195.0..=215.0).contains(&bsfc), "{bsfc} g/kWh");
        // the full-load curve: 157 kW at rated speed, 900 N·m peak
        assert!((m.power_max_w(2300.0) - 157e3).abs() < 1.0);
        assert_eq!(m.torque_max_nm.iter().cloned().fold(0.0, f64::max), 900.0);
    }
}
