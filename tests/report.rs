//! Result tables (docs/model.md §7, §8): feasibility, reference mix, Pareto columns,
//! CSV files and their README. LaneMetrics here are fabricated for the tests.

mod common;

use common::cli::{ok, s};
use std::path::PathBuf;
use tractor_sweep::maps::MachineType;
use tractor_sweep::model::metrics::LaneMetrics;
use tractor_sweep::params::SimParams;
use tractor_sweep::report::{
    build_table, build_table_with, feasibility, mix, near_threshold_line, summary, write_outputs,
    CandidateResult, CycleInfo, Feasibility, Objective, TIME_UNCERTAINTY_PER_STEP,
};
use tractor_sweep::space::{Candidate, Topology};

fn cycles() -> Vec<CycleInfo> {
    vec![
        CycleInfo {
            name: "transport".into(),
            width_m: None,
            time_share: 0.3,
        },
        CycleInfo {
            name: "tillage".into(),
            width_m: Some(3.0),
            time_share: 0.1,
        },
    ]
}

/// A completed lane within the thresholds.
fn lane(energy_kwh: f64, time_s: f64) -> LaneMetrics {
    LaneMetrics {
        energy_kwh,
        traction_kwh: 0.9 * energy_kwh,
        wheel_kwh: 0.8 * energy_kwh,
        productive_kwh: 0.6 * energy_kwh,
        time_s,
        distance_m: 5000.0,
        completed: true,
        ..Default::default()
    }
}

const LIMITS: Feasibility = Feasibility {
    max_full_throttle_s: 10.0,
    max_stall_s: 10.0,
};

#[test]
fn feasibility_names_cycle_quantity_value_and_threshold() {
    let c = cycles();
    let ok = [lane(1.0, 100.0), lane(1.0, 100.0)];
    assert_eq!(feasibility(&ok, &c, &LIMITS), (true, String::new()));

    // Exactly at the threshold is still feasible.
    let mut edge = ok;
    edge[0].full_throttle_s = 10.0;
    edge[1].stall_s = 10.0;
    assert!(feasibility(&edge, &c, &LIMITS).0);

    let mut bad = ok;
    bad[0].full_throttle_s = 35.2;
    bad[1].stall_s = 12.04;
    bad[1].completed = false;
    let (feasible, reason) = feasibility(&bad, &c, &LIMITS);
    assert!(!feasible);
    assert_eq!(
        reason,
        "transport: full throttle 35.2 s > 10 s; tillage: stalled 12.0 s > 10 s; \
         tillage: did not finish (5000.0 m)"
    );

    // One decimal would hide that 10.04 is above 10.
    let mut just = ok;
    just[0].stall_s = 10.04;
    assert_eq!(
        feasibility(&just, &c, &LIMITS).1,
        "transport: stalled 10.04 s > 10 s"
    );

    let mut nan = ok;
    nan[0].full_throttle_s = f64::NAN;
    assert!(!feasibility(&nan, &c, &LIMITS).0);
}

#[test]
fn mix_weights_by_normalised_time_share() {
    // Shares 0.3 and 0.1 → weights 0.75 and 0.25.
    // transport: 20 kWh in 2 h → 10 kWh/h; wheel 14/2 = 7 kW, traction 18/2 = 9 kW, productive 9/2 = 4.5 kW
    // tillage: 3 kWh in 0.5 h → 6 kWh/h; wheel 2/0.5 = 4 kW, traction 2.5/0.5 = 5 kW, productive 1/0.5 = 2 kW
    // kWh/h = 0.75·10 + 0.25·6 = 9; runtime = 100/9 h
    // wheel = 0.75·7 + 0.25·4 = 6.25; traction = 0.75·9 + 0.25·5 = 8; productive = 0.75·4.5 + 0.25·2 = 3.875
    // η_DE = 6.25/8 = 0.78125; η_TE = 3.875/6.25 = 0.62; η_PDE = 0.484375
    // mean throttle 0.75·40 + 0.25·80 = 50 % (by time share, not by cycle duration)
    let a = LaneMetrics {
        energy_kwh: 20.0,
        wheel_kwh: 14.0,
        traction_kwh: 18.0,
        productive_kwh: 9.0,
        time_s: 7200.0,
        mean_throttle_pct: 40.0,
        ..Default::default()
    };
    let b = LaneMetrics {
        energy_kwh: 3.0,
        wheel_kwh: 2.0,
        traction_kwh: 2.5,
        productive_kwh: 1.0,
        time_s: 1800.0,
        mean_throttle_pct: 80.0,
        ..Default::default()
    };
    let m = mix(&[a, b], &cycles(), 100.0);
    let close = |x: f64, y: f64| assert!((x - y).abs() < 1e-12, "{x} vs {y}");
    close(m.energy_kwh_per_h, 9.0);
    close(m.runtime_h, 100.0 / 9.0);
    close(m.eta_drivetrain, 0.78125);
    close(m.eta_tractive, 0.62);
    close(m.eta_power_delivery, 0.484375);
    close(m.mean_throttle_pct, 50.0);
}

fn ai(id: usize, front: f64, rear: f64, gears: u32) -> Candidate {
    Candidate {
        id,
        topology: Topology::AxleIndividual,
        machine_front: MachineType::Psm,
        machine_rear: MachineType::Psm,
        gears,
        power_front_kw: front,
        power_rear_kw: rear,
        power_central_kw: 0.0,
        power_wheel_kw: 0.0,
        gear_step: if gears == 2 { 1.5 } else { 1.0 },
        power_engine_kw: 0.0,
        power_generator_kw: 0.0,
        battery_kwh: 0.0,
    }
}

fn cm(id: usize, power: f64) -> Candidate {
    Candidate {
        id,
        topology: Topology::CentralMotor,
        machine_front: MachineType::Im,
        machine_rear: MachineType::Im,
        gears: 1,
        power_front_kw: 0.0,
        power_rear_kw: 0.0,
        power_central_kw: power,
        power_wheel_kw: 0.0,
        gear_step: 1.0,
        power_engine_kw: 0.0,
        power_generator_kw: 0.0,
        battery_kwh: 0.0,
    }
}

/// Both cycles 1 h long, so mix kWh/h = 0.75·E_transport + 0.25·E_tillage;
/// with E equal in both cycles the mix energy is E.
fn result(c: Candidate, e: f64) -> CandidateResult {
    CandidateResult {
        candidate: c,
        speed_factor: 1.0,
        per_cycle: vec![lane(e, 3600.0), lane(e, 3600.0)],
    }
}

/// `result` with a mean throttle of `throttle` % in both cycles (so in the mix).
fn result_at(c: Candidate, e: f64, throttle: f64) -> CandidateResult {
    let mut r = result(c, e);
    for m in &mut r.per_cycle {
        m.mean_throttle_pct = throttle;
    }
    r
}

/// The method paper's pair, mix kWh/h and installed kW.
fn paper_table(input: Vec<CandidateResult>) -> tractor_sweep::report::Table {
    build_table_with(
        input,
        &cycles(),
        &SimParams::default(),
        &Objective::paper_pair(),
    )
    .unwrap()
}

/// Installed kW / mix kWh/h / mix mean throttle %; on the paper's pair
/// (kWh/h, kW):
/// 0: 80 / 30 / 20   front (lowest power)
/// 1: 120 / 20 / 40  front
/// 2: 150 / 25 / 35  dominated by 1 → rank 1
/// 3: 200 / 15 / 60  front (lowest energy among feasible); CM, IM
/// 4: 100 / 10 / 50  infeasible (transport full throttle), would dominate 1 and 2
/// 5: 160 / 22 / 30  two gears, front? 160 ≥ 120 and 22 ≥ 20 → dominated by 1 → rank 1
///
/// On the default (kWh/h, throttle): 3 (15, 60), 1 (20, 40), 5 (22, 30) and
/// 0 (30, 20) trade energy for reserve: the front; 2 (25, 35) is dominated by 5.
fn synthetic() -> Vec<CandidateResult> {
    let mut r = vec![
        result_at(ai(0, 30.0, 50.0, 1), 30.0, 20.0),
        result_at(ai(1, 40.0, 80.0, 1), 20.0, 40.0),
        result_at(ai(2, 50.0, 100.0, 1), 25.0, 35.0),
        result_at(cm(3, 200.0), 15.0, 60.0),
        result_at(ai(4, 30.0, 70.0, 1), 10.0, 50.0),
        result_at(ai(5, 60.0, 100.0, 2), 22.0, 30.0),
    ];
    r[4].per_cycle[0].full_throttle_s = 35.2;
    // out of order on purpose: the table sorts by id
    r.swap(0, 5);
    r
}

/// The hypervolume of the synthetic front on the paper's pair by hand.
/// Normalised (mix 15..30, power 80..200): front (1, 0), (1/3, 1/3), (0, 1);
/// slabs in power: [0, 1/3)·(1.1 − 1) + [1/3, 1)·(1.1 − 1/3) + [1, 1.1)·1.1,
/// over 1.1².
#[test]
fn the_paper_pairs_hypervolume_by_hand() {
    let t = paper_table(synthetic());
    let want = (0.1 / 3.0 + (1.1 - 1.0 / 3.0) * (2.0 / 3.0) + 1.1 * 0.1) / 1.21;
    let hv = t.hypervolume.unwrap();
    assert!((hv - want).abs() < 1e-12, "{hv} vs {want}");
    assert!(tractor_sweep::report::hypervolume_line(&t).contains("hypervolume 0.540"));
}

/// The default objectives, mix kWh/h against mix mean throttle, by hand.
/// Front 3 (15, 60), 1 (20, 40), 5 (22, 30), 0 (30, 20); 2 (25, 35) rank 1.
/// Crowding: kWh/h range 15..30: 1 gets (22 − 15)/15, 5 (30 − 20)/15;
/// throttle range 20..60: 5 gets (40 − 20)/40, 1 (60 − 30)/40.
/// Hypervolume, normalised (kWh/h − 15)/15 and (throttle − 20)/40: 0 (1, 0),
/// 5 (7/15, 1/4), 1 (1/3, 1/2), 3 (0, 1); slabs in throttle, over 1.1².
#[test]
fn the_default_objectives_trade_energy_for_reserve_by_hand() {
    let t = build_table(synthetic(), &cycles(), &SimParams::default());
    let cols: Vec<&str> = t.objectives.iter().map(|o| o.column.as_str()).collect();
    assert_eq!(cols, ["mix_energy_kwh_per_h", "mix_mean_throttle_pct"]);
    assert!(t.objectives.iter().all(|o| !o.maximise));
    let rank: Vec<Option<usize>> = t.rows.iter().map(|r| r.pareto_rank).collect();
    assert_eq!(
        rank,
        vec![Some(0), Some(0), Some(1), Some(0), None, Some(0)]
    );
    let close = |x: Option<f64>, y: f64| {
        let x = x.unwrap();
        assert!((x - y).abs() < 1e-12, "{x} vs {y}")
    };
    close(t.rows[1].crowding, 7.0 / 15.0 + 30.0 / 40.0);
    close(t.rows[5].crowding, 10.0 / 15.0 + 20.0 / 40.0);
    assert_eq!(t.rows[0].crowding, Some(f64::INFINITY));
    assert_eq!(t.rows[3].crowding, Some(f64::INFINITY));
    let want =
        (0.25 * 0.1 + 0.25 * (1.1 - 7.0 / 15.0) + 0.5 * (1.1 - 1.0 / 3.0) + 0.1 * 1.1) / 1.21;
    close(t.hypervolume, want);
    // the front from the least energy to the most reserve
    let front: Vec<usize> = t.front().iter().map(|r| r.candidate.id).collect();
    assert_eq!(front, vec![3, 1, 5, 0]);
    // on the paper's pair the same designs' front is 3, 1, 0 (by energy)
    let t = paper_table(synthetic());
    let front: Vec<usize> = t.front().iter().map(|r| r.candidate.id).collect();
    assert_eq!(front, vec![3, 1, 0]);
}

/// Objectives from the config rank on any numeric column, maximised ones too:
/// more power and less energy. (power, mix) feasible: 0 (80, 30), 1 (120, 20),
/// 2 (150, 25), 3 (200, 15), 5 (160, 22). 3 dominates all; then 1 and 5;
/// then 2 (dominated by 5); then 0 (dominated by 2).
#[test]
fn objectives_from_the_config_rank_any_numeric_column() {
    let objectives = [
        Objective {
            column: "mix_energy_kwh_per_h".into(),
            maximise: false,
        },
        Objective {
            column: "installed_power_kw".into(),
            maximise: true,
        },
    ];
    let t = build_table_with(synthetic(), &cycles(), &SimParams::default(), &objectives).unwrap();
    let rank: Vec<Option<usize>> = t.rows.iter().map(|r| r.pareto_rank).collect();
    assert_eq!(
        rank,
        vec![Some(3), Some(1), Some(2), Some(0), None, Some(1)]
    );
    // a single design on the front at both ideals: the whole box
    assert!((t.hypervolume.unwrap() - 1.0).abs() < 1e-12);
    // a per-cycle column works as well; a missing one is refused by name
    let per_cycle = [
        Objective {
            column: "tillage_kwh_per_ha".into(),
            maximise: false,
        },
        Objective {
            column: "gears".into(),
            maximise: false,
        },
    ];
    assert!(build_table_with(synthetic(), &cycles(), &SimParams::default(), &per_cycle).is_ok());
    let missing = [
        Objective {
            column: "mowing_kwh_per_ha".into(),
            maximise: false,
        },
        per_cycle[1].clone(),
    ];
    let e = build_table_with(synthetic(), &cycles(), &SimParams::default(), &missing).unwrap_err();
    assert!(e.to_string().contains("mowing_kwh_per_ha"), "{e}");
}

#[test]
fn table_ranks_only_feasible_candidates() {
    let t = paper_table(synthetic());
    let ids: Vec<usize> = t.rows.iter().map(|r| r.candidate.id).collect();
    assert_eq!(ids, vec![0, 1, 2, 3, 4, 5]);
    let rank: Vec<Option<usize>> = t.rows.iter().map(|r| r.pareto_rank).collect();
    assert_eq!(
        rank,
        vec![Some(0), Some(0), Some(1), Some(0), None, Some(1)]
    );
    assert!(!t.rows[4].feasible);
    assert_eq!(
        t.rows[4].infeasible_reason,
        "transport: full throttle 35.2 s > 10 s"
    );
    assert_eq!(t.rows[4].crowding, None);
    // Front 0 by power: 80/30, 120/20, 200/15. Middle: (200−80)/(200−80) + (30−15)/(30−15) = 2.
    assert_eq!(t.rows[0].crowding, Some(f64::INFINITY));
    assert_eq!(t.rows[1].crowding, Some(2.0));
    assert_eq!(t.rows[3].crowding, Some(f64::INFINITY));
    // Front 1: 150/25 and 160/22, two points → ∞.
    assert_eq!(t.rows[2].crowding, Some(f64::INFINITY));
    assert_eq!(t.rows[1].mix.energy_kwh_per_h, 20.0);
    // Best: AI 1 gear → id 1 (20 kWh/h; id 4 has 10 but is infeasible); AI 2 → 5; CM 1 → 3.
    let best: Vec<(Topology, u32, Option<usize>)> = t
        .best
        .iter()
        .map(|(&(tp, g), b)| (tp, g, b.map(|i| t.rows[i].candidate.id)))
        .collect();
    assert_eq!(
        best,
        vec![
            (Topology::AxleIndividual, 1, Some(1)),
            (Topology::AxleIndividual, 2, Some(5)),
            (Topology::CentralMotor, 1, Some(3)),
        ]
    );
}

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ts-report-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const CANDIDATE_HEADER: [&str; 21] = [
    "candidate_id",
    "topology",
    "machine_front",
    "machine_rear",
    "gears",
    "power_front_kw",
    "power_rear_kw",
    "power_central_kw",
    "power_wheel_kw",
    "gear_step",
    "installed_power_kw",
    "feasible",
    "infeasible_reason",
    "mix_energy_kwh_per_h",
    "mix_runtime_h",
    "mix_eta_drivetrain",
    "mix_eta_tractive",
    "mix_eta_power_delivery",
    "mix_mean_throttle_pct",
    "pareto_rank",
    "crowding",
];
const CYCLE_HEADER: [&str; 28] = [
    "energy_kwh",
    "kwh_per_ha",
    "kwh_per_h",
    "eta_drivetrain",
    "eta_tractive",
    "eta_power_delivery",
    "runtime_h",
    "mean_throttle_pct",
    "full_throttle_s",
    "stall_s",
    "regen_kwh",
    "pto_kwh",
    "rms_speed_error_kmh",
    "mean_slip_fl",
    "mean_slip_fr",
    "mean_slip_rl",
    "mean_slip_rr",
    "slip_control_s",
    "slip_control_kwh",
    "traction_kwh",
    "aux_kwh",
    "friction_brake_kwh",
    "wheel_kwh",
    "productive_kwh",
    "time_s",
    "distance_m",
    "envelope_clamps",
    "completed",
];

fn expected_header() -> Vec<String> {
    let mut h: Vec<String> = CANDIDATE_HEADER.iter().map(|s| s.to_string()).collect();
    for c in ["transport", "tillage"] {
        h.extend(CYCLE_HEADER.iter().map(|s| format!("{c}_{s}")));
    }
    h
}

/// pareto.svg's mark groups: (series, machine, element, count), in order.
fn pareto_marks(svg: &str) -> Vec<(String, String, &'static str, usize)> {
    let attr = |g: &str, name: &str| {
        let start = g.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        g[start..start + g[start..].find('"').unwrap()].to_string()
    };
    svg.split("<g data-series=")
        .skip(1)
        .map(|g| {
            let g = &g[..g.find("</g>").unwrap()];
            let g = format!("data-series={g}");
            let element = ["<circle", "<rect", "<path"]
                .into_iter()
                .find(|e| g.contains(e))
                .unwrap();
            let count = g.matches(element).count();
            // one kind of mark per group
            assert_eq!(count, g.matches('<').count(), "{g}");
            (
                attr(&g, "data-series"),
                attr(&g, "data-machine"),
                element,
                count,
            )
        })
        .collect()
}

fn read(path: &std::path::Path) -> (Vec<String>, Vec<csv::StringRecord>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r.records().map(|x| x.unwrap()).collect();
    (h, rows)
}

#[test]
fn csv_files_parse_back_with_the_exact_header() {
    let mut input = synthetic();
    // a value that needs all 17 digits to round-trip
    input[1].per_cycle[0].regen_kwh = 0.1 + 0.2;
    let t = build_table(input, &cycles(), &SimParams::default());
    let dir = out_dir("csv");
    write_outputs(&t, &dir).unwrap();

    let (h, rows) = read(&dir.join("sweep.csv"));
    assert_eq!(h, expected_header());
    assert_eq!(rows.len(), 6);
    // The plot beside the tables: one mark per feasible design, by machine
    // type (PSM dots, the IM central motor a square), the front as a line.
    let svg = std::fs::read_to_string(dir.join("pareto.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    let marks = pareto_marks(&svg);
    assert_eq!(
        marks,
        vec![
            ("axle individual, 1 gear".into(), "psm".into(), "<circle", 3),
            (
                "axle individual, 2 gears".into(),
                "psm".into(),
                "<circle",
                1
            ),
            ("central motor, 1 gear".into(), "im".into(), "<rect", 1),
        ]
    );
    assert_eq!(svg.matches("<polyline").count(), 1);
    assert!(svg.contains(">PSM</text>") && svg.contains(">IM</text>"));
    assert!(svg.contains(">mix mean throttle (%)</text>"), "x axis");
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let r3 = &rows[3];
    assert_eq!(&r3[col("candidate_id")], "3");
    assert_eq!(&r3[col("topology")], "central_motor");
    assert_eq!(&r3[col("machine_front")], "im");
    assert_eq!(&r3[col("power_front_kw")], "0");
    assert_eq!(&r3[col("power_central_kw")], "200");
    assert_eq!(&r3[col("installed_power_kw")], "200");
    assert_eq!(&r3[col("feasible")], "true");
    assert_eq!(&r3[col("infeasible_reason")], "");
    assert_eq!(&r3[col("pareto_rank")], "0");
    assert_eq!(&r3[col("crowding")], "inf");
    let throttle: f64 = r3[col("mix_mean_throttle_pct")].parse().unwrap();
    assert!((throttle - 60.0).abs() < 1e-12, "{throttle}");
    // runtime on 100 kWh at 0.75·15 + 0.25·15 = 15 kWh/h (to rounding)
    let mix_e: f64 = r3[col("mix_energy_kwh_per_h")].parse().unwrap();
    assert!((mix_e - 15.0).abs() < 1e-12, "{mix_e}");
    let runtime: f64 = r3[col("mix_runtime_h")].parse().unwrap();
    assert_eq!(runtime, 100.0 / mix_e);
    // transport has no width → empty; tillage: 15 kWh over 5000 m × 3 m = 1.5 ha → 10 kWh/ha
    assert_eq!(&r3[col("transport_kwh_per_ha")], "");
    assert_eq!(r3[col("tillage_kwh_per_ha")].parse::<f64>().unwrap(), 10.0);
    // η_DE = 0.8/0.9 of the fabricated lane, written to round-trip exactly
    assert_eq!(
        r3[col("tillage_eta_drivetrain")].parse::<f64>().unwrap(),
        (0.8 * 15.0) / (0.9 * 15.0)
    );
    assert_eq!(
        rows[1][col("transport_regen_kwh")].parse::<f64>().unwrap(),
        0.1 + 0.2
    );
    let r4 = &rows[4];
    assert_eq!(&r4[col("feasible")], "false");
    assert_eq!(
        &r4[col("infeasible_reason")],
        "transport: full throttle 35.2 s > 10 s"
    );
    assert_eq!((&r4[col("pareto_rank")], &r4[col("crowding")]), ("", ""));

    // pareto.csv: the feasible rank-0 designs by mix energy: 15, 20, 22, 30 kWh/h
    let (hp, front) = read(&dir.join("pareto.csv"));
    assert_eq!(hp, expected_header());
    let ids: Vec<&str> = front.iter().map(|r| &r[0]).collect();
    assert_eq!(ids, vec!["3", "1", "5", "0"]);

    // best.csv: one row per topology × gears
    let (hb, best) = read(&dir.join("best.csv"));
    assert_eq!(hb, expected_header());
    let best: Vec<(&str, &str, &str)> = best.iter().map(|r| (&r[0], &r[1], &r[4])).collect();
    assert_eq!(
        best,
        vec![
            ("1", "axle_individual", "1"),
            ("5", "axle_individual", "2"),
            ("3", "central_motor", "1")
        ]
    );

    // the README explains every column, names the objectives and the hypervolume
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    assert!(readme.contains("(min mix_energy_kwh_per_h, min mix_mean_throttle_pct)"));
    assert!(readme.contains("hypervolume 0.559"), "{readme}");
    for c in CANDIDATE_HEADER {
        assert!(readme.contains(&format!("`{c}`")), "README lacks {c}");
    }
    for c in CYCLE_HEADER {
        assert!(
            readme.contains(&format!("`<cycle>_{c}`")),
            "README lacks {c}"
        );
    }
    assert!(readme.contains("| tillage | 3 | 0.1 |"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn atomic_writes_leave_no_partial_files() {
    let t = build_table(synthetic(), &cycles(), &SimParams::default());
    let dir = out_dir("atomic");
    write_outputs(&t, &dir).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "README.md",
            "best.csv",
            "efficiency.svg",
            "pareto.csv",
            "pareto.svg",
            "report.html",
            "sweep.csv"
        ]
    );

    // A directory where pareto.csv should go makes its rename fail: the error
    // names the file, sweep.csv stays whole and no temporary file is left.
    let dir2 = out_dir("atomic-fail");
    std::fs::create_dir_all(dir2.join("pareto.csv")).unwrap();
    let e = write_outputs(&t, &dir2).unwrap_err().to_string();
    assert!(e.contains("pareto.csv"), "{e}");
    let (_, rows) = read(&dir2.join("sweep.csv"));
    assert_eq!(rows.len(), 6);
    let left: Vec<String> = std::fs::read_dir(&dir2)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&dir2).unwrap();
}

#[test]
fn duplicate_cycle_names_are_refused() {
    let mut c = cycles();
    c[1].name = "transport".into();
    let t = build_table(synthetic(), &c, &SimParams::default());
    let dir = out_dir("dup");
    let e = write_outputs(&t, &dir).unwrap_err().to_string();
    assert!(e.contains("transport") && e.contains("distinct"), "{e}");
    assert!(!dir.join("sweep.csv").exists());
}

#[test]
fn summary_counts_and_lists_the_best_designs() {
    let t = build_table(synthetic(), &cycles(), &SimParams::default());
    let s = summary(&t, 100.0);
    eprintln!("{s}");
    assert!(s.contains("6 candidates: 5 feasible, 1 infeasible"), "{s}");
    assert!(s.contains("1 × transport: full throttle"), "{s}");
    let table: Vec<&str> = s
        .lines()
        .skip_while(|l| !l.trim_start().starts_with("topology "))
        .collect();
    assert_eq!(table.len(), 4, "{s}");
    // CM best: id 3 at 15 kWh/h → 100/15 = 6.67 h on the battery
    let cm = table.iter().find(|l| l.contains("central_motor")).unwrap();
    assert!(cm.contains("15.000") && cm.contains("6.67"), "{cm}");
    // aligned: every line has the same width up to the last column's end
    let widths: Vec<usize> = table.iter().map(|l| l.chars().count()).collect();
    assert!(widths.iter().all(|&w| w == widths[0]), "{s}");
}

#[test]
fn designs_near_a_threshold_are_named_with_the_steps_uncertainty() {
    let mut input = synthetic();
    let t = build_table(input.clone(), &cycles(), &SimParams::default());
    // 17·dt: 0.34 s at 20 ms
    assert!((TIME_UNCERTAINTY_PER_STEP * 0.02 - 0.34).abs() < 1e-12);
    let base = near_threshold_line(&t, 0.02);
    // candidate 2 at 9.8 s of full throttle on a cycle: within 0.34 s, not within 0.017 s
    let c2 = input.iter_mut().find(|r| r.candidate.id == 2).unwrap();
    c2.per_cycle[0].full_throttle_s = 9.8;
    let t = build_table(input, &cycles(), &SimParams::default());
    let line = near_threshold_line(&t, 0.02).expect("a design near the threshold");
    let count = |l: &Option<String>| {
        l.as_deref().map_or(0, |l| {
            l.split(' ').next().unwrap().parse::<usize>().unwrap()
        })
    };
    assert_eq!(count(&Some(line.clone())), count(&base) + 1, "{line}");
    assert!(
        line.contains("within 0.34 s") && line.contains("--dt 0.001"),
        "{line}"
    );
    assert_eq!(count(&near_threshold_line(&t, 0.001)), 0);
}

#[test]
fn summary_names_groups_without_a_feasible_design() {
    let mut input = synthetic();
    let cm = input.iter_mut().find(|r| r.candidate.id == 3).unwrap();
    cm.per_cycle[1].completed = false;
    let t = build_table(input, &cycles(), &SimParams::default());
    assert_eq!(t.best[&(Topology::CentralMotor, 1)], None);
    let s = summary(&t, 100.0);
    assert!(s.contains("6 candidates: 4 feasible, 2 infeasible"), "{s}");
    assert!(s.contains("1 × tillage: did not finish\n"), "{s}");
    let cm = s.lines().find(|l| l.contains("central_motor")).unwrap();
    assert!(cm.contains("no feasible design"), "{s}");
    // and best.csv leaves the group out
    let dir = out_dir("nofeasible");
    write_outputs(&t, &dir).unwrap();
    let (_, best) = read(&dir.join("best.csv"));
    assert_eq!(best.len(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A sweep with speed factors: one row per design × factor with the speed
/// columns; faster work gives more hectares per hour; the documented study's
/// objectives rank on them; shards are refused.
#[test]
fn speed_factors_give_a_row_per_design_and_factor() {
    let exe = env!("CARGO_BIN_EXE_tractor-sweep");
    let dir = out_dir("speed-factors");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("c.toml");
    std::fs::write(
        &cfg,
        "[space]\ntopologies = [\"central_motor\"]\nmachine_types = [\"psm\"]\ngears = [1]\n\
         central_kw = { min_kw = 200.0, max_kw = 250.0, step_kw = 50.0 }\n\
         speed_factors = [0.9, 1.0, 1.1]\n\
         [objectives]\nminimise = [\"mix_kwh_per_ha\"]\nmaximise = [\"mix_area_ha_per_h\"]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let st = std::process::Command::new(exe)
        .args(["sweep", "--backend", "cpu", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let (head, rows) = read(&out.join("sweep.csv"));
    let col = |n: &str| {
        head.iter()
            .position(|h| h == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    let (f, ha, id) = (
        col("speed_factor"),
        col("mix_area_ha_per_h"),
        col("candidate_id"),
    );
    col("mix_kwh_per_ha");
    assert_eq!(rows.len(), 6);
    for pair in rows.chunks(3) {
        let factors: Vec<f64> = pair.iter().map(|r| r[f].parse().unwrap()).collect();
        assert_eq!(factors, vec![0.9, 1.0, 1.1]);
        assert!(pair.iter().all(|r| r[id] == pair[0][id]));
        // designs strong enough to follow 1.1 × the speed through the disc
        // harrow's draft peaks (a single-speed 150 kW CM stalls there) work faster
        let area: Vec<f64> = pair.iter().map(|r| r[ha].parse().unwrap()).collect();
        assert!(area[0] < area[1] && area[1] < area[2], "{area:?}");
    }
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(readme.contains("`speed_factor`") && readme.contains("max mix_area_ha_per_h"));
    let st = std::process::Command::new(exe)
        .args(["sweep", "--backend", "cpu", "--shard", "1/2", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("shard"))
        .output()
        .unwrap();
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("speed_factors"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// efficiency.svg holds a bar per best design × (cycles + mix) × metric, and
/// report.html is one offline page with both plots and the tables.
#[test]
fn the_study_plots_and_report_hold_their_series() {
    let t = build_table(synthetic(), &cycles(), &SimParams::default());
    let svg = tractor_sweep::report::html::efficiency_svg(&t);
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    let designs = t.best.values().flatten().count();
    assert_eq!(designs, 3);
    // 3 designs × (2 cycles + mix) × 2 metrics
    assert_eq!(svg.matches("<rect data-design=").count(), 3 * 3 * 2);
    for m in ["eta_drivetrain", "eta_tractive"] {
        assert_eq!(svg.matches(&format!("data-metric=\"{m}\"")).count(), 9);
    }
    assert!(svg.contains("data-group=\"mix\"") && svg.contains("η_DE"));
    let html = tractor_sweep::report::html::report_html(&t, Some("[sim]\ndt_s = 0.02\n"));
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert_eq!(html.matches("<svg").count(), 2, "both plots inlined");
    assert!(!html.contains("<script") && !html.contains("href="));
    assert!(html.contains("Best design per topology") && html.contains("dt_s = 0.02"));
    assert!(html.contains("hypervolume 0.559"));
    // every best design appears in the best table
    for i in t.best.values().flatten() {
        assert!(html.contains(&format!("<td>{}</td>", t.rows[*i].candidate.id)));
    }
}

/// sweep.csv is formatted in parallel batches; its bytes are what one CSV
/// writer gives row after row, across batch and piece boundaries (5,000 rows
/// in order, with infeasible reasons and non-round numbers).
#[test]
fn sweep_csv_in_parallel_batches_is_one_writers_bytes() {
    let results: Vec<CandidateResult> = (0..5000)
        .map(|i| {
            let mut r = result(
                ai(
                    i,
                    30.0 + (i % 15) as f64,
                    50.0 + (i % 21) as f64,
                    1 + (i % 2) as u32,
                ),
                10.0 + (i as f64).sqrt() / 7.0,
            );
            if i % 3 == 0 {
                r.per_cycle[0].full_throttle_s = 10.0 + i as f64 / 9.0;
                r.per_cycle[1].stall_s = 12.5;
            }
            r
        })
        .collect();
    let t = build_table(results, &cycles(), &SimParams::default());
    assert!(t.rows.iter().any(|r| r.infeasible_reason.contains(';')));
    let dir = out_dir("batches");
    write_outputs(&t, &dir).unwrap();
    let mut one = csv::Writer::from_writer(Vec::new());
    one.write_record(t.header()).unwrap();
    for r in &t.rows {
        one.write_record(t.record(r)).unwrap();
    }
    let want = one.into_inner().unwrap();
    let got = std::fs::read(dir.join("sweep.csv")).unwrap();
    assert_eq!(got.len(), want.len());
    assert!(got == want, "sweep.csv differs from one writer's output");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The nearer of the full-throttle and stall times to its threshold.
#[test]
fn threshold_distance_is_the_nearer_of_the_two_times() {
    let m = LaneMetrics {
        full_throttle_s: 12.5,
        stall_s: 9.0,
        ..lane(1.0, 3600.0)
    };
    assert_eq!(LIMITS.threshold_distance_s(&m), 1.0);
    let m = LaneMetrics { stall_s: 0.0, ..m };
    assert_eq!(LIMITS.threshold_distance_s(&m), 2.5);
}

/// The default objectives on a real (small) sweep: mix_mean_throttle_pct is
/// the time-share-weighted mean of the cycles' mean throttles; the front
/// trades energy for reserve (energy up, throttle down along pareto.csv) and
/// holds more designs than the method paper's pair on the same grid;
/// pareto.svg marks every feasible design by its machine type.
#[test]
fn the_default_front_trades_energy_for_reserve_on_a_real_sweep() {
    let dir = out_dir("default-front");
    std::fs::create_dir_all(&dir).unwrap();
    let space = "[space]\ntopologies = [\"axle_individual\"]\ngears = [2]\n\
         ai_rear_kw = { min_kw = 60.0, max_kw = 150.0, step_kw = 30.0 }\n\
         ai_front_kw = { min_kw = 30.0, max_kw = 90.0, step_kw = 30.0 }\n\
         gear_step = { min = 1.2, max = 1.8, step = 0.3 }\n";
    let run = |name: &str, extra: &str| {
        let cfg = dir.join(format!("{name}.toml"));
        std::fs::write(&cfg, format!("{space}{extra}")).unwrap();
        let out = dir.join(name);
        ok(&[
            "sweep",
            "--backend",
            "cpu",
            "--config",
            s(&cfg),
            "--out",
            s(&out),
        ]);
        out
    };
    let out = run("default", "");
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(readme.contains("(min mix_energy_kwh_per_h, min mix_mean_throttle_pct)"));
    // the cycles' time shares, from the README's table
    let shares: Vec<(String, f64)> = readme
        .lines()
        .skip_while(|l| !l.starts_with("## Cycles"))
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let share = cells.get(3)?.parse().ok()?;
            (cells.len() == 5).then(|| (cells[1].to_string(), share))
        })
        .collect();
    assert_eq!(shares.len(), 5, "{readme}");
    let total: f64 = shares.iter().map(|s| s.1).sum();
    let (head, rows) = read(&out.join("sweep.csv"));
    let col = |n: &str| head.iter().position(|h| h == n).unwrap();
    let num = |r: &csv::StringRecord, n: &str| r[col(n)].parse::<f64>().unwrap();
    for r in &rows {
        let want: f64 = shares
            .iter()
            .map(|(c, w)| w / total * num(r, &format!("{c}_mean_throttle_pct")))
            .sum();
        let got = num(r, "mix_mean_throttle_pct");
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
    }
    let (_, front) = read(&out.join("pareto.csv"));
    assert!(front.len() >= 5, "{} designs on the front", front.len());
    for pair in front.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert!(num(a, "mix_energy_kwh_per_h") <= num(b, "mix_energy_kwh_per_h"));
        assert!(num(a, "mix_mean_throttle_pct") > num(b, "mix_mean_throttle_pct"));
    }
    let paper = run(
        "paper",
        "[objectives]\nminimise = [\"mix_energy_kwh_per_h\", \"installed_power_kw\"]\n",
    );
    let (_, paper_front) = read(&paper.join("pareto.csv"));
    assert!(paper_front.len() < front.len(), "{}", paper_front.len());
    // one mark per feasible design, in a group of its machine type
    let svg = std::fs::read_to_string(out.join("pareto.svg")).unwrap();
    for m in ["psm", "im"] {
        let feasible = rows
            .iter()
            .filter(|r| &r[col("feasible")] == "true" && &r[col("machine_front")] == m)
            .count();
        let marked: usize = pareto_marks(&svg)
            .iter()
            .filter(|g| g.1 == m)
            .map(|g| g.3)
            .sum();
        assert!(feasible > 0, "{m}");
        assert_eq!(marked, feasible, "{m}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
