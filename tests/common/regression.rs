//! The regression fixture's inputs: fixed demands built from formulas (not the
//! reference cycles, which may be recalibrated), the embedded maps, the default
//! tractor, and designs read back from the fixture file itself.

use tractor_sweep::config::Config;
use tractor_sweep::cycle::Demand;
use tractor_sweep::maps::{Library, MachineType};
use tractor_sweep::model::metrics::LaneMetrics;
use tractor_sweep::params::{TireModelKind, G};
use tractor_sweep::space::{Candidate, Topology};
use tractor_sweep::sweep::Inputs;

/// Key columns, then every `LaneMetrics` field.
pub const COLUMNS: [&str; 21] = [
    "design",
    "cycle",
    "dt_s",
    "energy_kwh",
    "traction_kwh",
    "regen_kwh",
    "pto_kwh",
    "aux_kwh",
    "friction_brake_kwh",
    "wheel_kwh",
    "productive_kwh",
    "time_s",
    "distance_m",
    "mean_throttle_pct",
    "full_throttle_s",
    "stall_s",
    "rms_speed_error_kmh",
    "mean_slip_front",
    "mean_slip_rear",
    "envelope_clamps",
    "completed",
];

/// One lane of the fixture.
#[derive(Debug, Clone, PartialEq)]
pub struct FixtureRow {
    pub design: String,
    pub cycle: String,
    pub dt_s: f64,
    pub values: Vec<f64>,
}

impl FixtureRow {
    pub fn key(&self) -> String {
        format!("[{} | {} | dt {}]", self.design, self.cycle, self.dt_s)
    }
    pub fn to_csv(&self) -> String {
        let mut s = format!("{},{},{}", self.design, self.cycle, self.dt_s);
        for v in &self.values {
            // Rust's f64 Display is the shortest string that reads back exactly.
            s.push_str(&format!(",{v}"));
        }
        s
    }
    pub fn parse(line: &str) -> Self {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), COLUMNS.len(), "fixture line: {line}");
        Self {
            design: f[0].to_string(),
            cycle: f[1].to_string(),
            dt_s: f[2].parse().unwrap(),
            values: f[3..].iter().map(|v| v.parse().unwrap()).collect(),
        }
    }
}

/// "ai psm/psm 2 front 30 rear 50 central 0 step 1.5".
pub fn design_key(c: &Candidate) -> String {
    let t = match c.topology {
        Topology::AxleIndividual => "ai",
        Topology::CentralMotor => "cm",
        Topology::FourWheelIndividual => "4wid",
        other => other.as_str(),
    };
    format!(
        "{t} {}/{} {} front {} rear {} central {} step {}",
        c.machine_front,
        c.machine_rear,
        c.gears,
        c.power_front_kw,
        c.power_rear_kw,
        c.power_central_kw,
        c.gear_step
    )
}

pub fn parse_design(key: &str) -> Candidate {
    let w: Vec<&str> = key.split(' ').collect();
    let machine = |s: &str| match s {
        "psm" => MachineType::Psm,
        "im" => MachineType::Im,
        _ => panic!("machine {s}"),
    };
    let (mf, mr) = w[1].split_once('/').unwrap();
    let num = |i: usize| -> f64 { w[i].parse().unwrap() };
    Candidate {
        id: 0,
        topology: match w[0] {
            "ai" => Topology::AxleIndividual,
            "cm" => Topology::CentralMotor,
            t => panic!("topology {t}"),
        },
        machine_front: machine(mf),
        machine_rear: machine(mr),
        gears: w[2].parse().unwrap(),
        power_front_kw: num(4),
        power_rear_kw: num(6),
        power_central_kw: num(8),
        power_wheel_kw: 0.0,
        gear_step: num(10),
        power_engine_kw: 0.0,
        power_generator_kw: 0.0,
        battery_kwh: 0.0,
    }
}

fn metric_values(m: &LaneMetrics) -> Vec<f64> {
    vec![
        m.energy_kwh,
        m.traction_kwh,
        m.regen_kwh,
        m.pto_kwh,
        m.aux_kwh,
        m.friction_brake_kwh,
        m.wheel_kwh,
        m.productive_kwh,
        m.time_s,
        m.distance_m,
        m.mean_throttle_pct,
        m.full_throttle_s,
        m.stall_s,
        m.rms_speed_error_kmh,
        m.mean_slip_front(),
        m.mean_slip_rear(),
        m.envelope_clamps as f64,
        f64::from(u8::from(m.completed)),
    ]
}

/// Designs of the fixture with the step each runs at: a stratified sample of
/// 200 default-space candidates at 10 ms, and the space's corner designs at 1 ms.
pub fn fixture_designs() -> Vec<(Candidate, f64)> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/lanes_ai_cm.csv"
    ));
    if std::env::var("UPDATE_FIXTURES").as_deref() != Ok("1") {
        let text = text.expect("tests/fixtures/lanes_ai_cm.csv");
        let mut out: Vec<(Candidate, f64)> = Vec::new();
        for line in text.lines().skip(1) {
            let r = FixtureRow::parse(line);
            let d = (parse_design(&r.design), r.dt_s);
            if out.last().map(|(c, dt)| (design_key(c), *dt)) != Some((r.design.clone(), r.dt_s)) {
                out.push(d);
            }
        }
        return out;
    }
    let all = tractor_sweep::space::enumerate(&Config::default().space);
    let mut out: Vec<(Candidate, f64)> =
        tractor_sweep::check::sample_candidates(&all, 5, Some(1000), 7)
            .into_iter()
            .map(|i| (all[i], 0.01))
            .collect();
    for c in &all {
        let corner = [30.0, 100.0].contains(&c.power_front_kw)
            && [50.0, 150.0].contains(&c.power_rear_kw)
            || [70.0, 220.0].contains(&c.power_central_kw);
        if corner && c.machine_front == MachineType::Psm && [1.0, 3.0].contains(&c.gear_step) {
            out.push((*c, 0.001));
        }
    }
    out
}

/// A field pass of `distance_m` at `v_kmh` with ramps at both ends; `f` gives
/// (target km/h, draft N, slope rad, PTO N·m) at x from the ramped speed.
fn pass(
    name: &str,
    distance_m: f64,
    width_m: Option<f64>,
    ci_kpa: f64,
    pto_rpm: f64,
    towed_kg: f64,
    f: &dyn Fn(f64, f64) -> (f64, f64, f64, f64),
) -> Demand {
    let dx = 0.1;
    let n = (distance_m / dx).round() as usize + 1;
    let mut d = Demand {
        name: name.into(),
        width_m,
        cone_index_kpa: ci_kpa,
        time_share: 0.2,
        recorded_duration_s: 0.0,
        dx_m: dx,
        v_target_mps: Vec::with_capacity(n),
        draft_n: Vec::with_capacity(n),
        slope_rad: Vec::with_capacity(n),
        pto_torque_nm: Vec::with_capacity(n),
        pto_speed_rpm: Vec::with_capacity(n),
        in_work: vec![true; n],
        towed_mass_kg: towed_kg,
    };
    let mut t = 0.0;
    for k in 0..n {
        let x = k as f64 * dx;
        let ramp = (x / 15.0).min((distance_m - x) / 15.0).clamp(0.0, 1.0);
        let (v_kmh, draft, slope, pto) = f(x, ramp);
        let v = (v_kmh / 3.6).max(0.1);
        t += dx / v;
        d.v_target_mps.push(v);
        d.draft_n.push(draft);
        d.slope_rad.push(slope);
        d.pto_torque_nm.push(pto);
        d.pto_speed_rpm.push(if pto > 0.0 { pto_rpm } else { 0.0 });
    }
    d.recorded_duration_s = t;
    d
}

/// Five fixed demands: a tillage pass with a headland, a seed drill with PTO, a
/// transport with a trailer on a hilly road, a stop-and-go mowing pass, and an
/// overload that small designs cannot pull.
pub fn fixture_demands() -> Vec<Demand> {
    let pto_nm = |kw: f64, rpm: f64| kw * 1e3 / (rpm * std::f64::consts::PI / 30.0);
    vec![
        pass("tillage", 260.0, Some(3.0), 900.0, 0.0, 0.0, &|x, r| {
            let headland = (120.0..140.0).contains(&x);
            let v = if headland { 5.0 } else { 9.9 * r };
            let draft = if headland {
                0.0
            } else {
                // lowered while the tractor gets going
                17e3 * r * (1.0 + 0.15 * (x / 6.0).sin())
            };
            (v, draft, 0.0, 0.0)
        }),
        pass(
            "seed_drill",
            150.0,
            Some(3.0),
            450.0,
            1000.0,
            0.0,
            &|x, r| {
                (
                    6.8 * r,
                    9e3 * (1.0 + 0.1 * (x / 4.0).cos()),
                    0.0,
                    pto_nm(15.0, 1000.0),
                )
            },
        ),
        pass("transport", 600.0, None, 1800.0, 0.0, 10_600.0, &|x, r| {
            let th = (0.02 * (x / 60.0).sin()).atan();
            let draft = 10_600.0 * G * (0.02 * th.cos() + th.sin());
            (28.7 * r.max(0.05), draft, th, 0.0)
        }),
        pass("mowing", 200.0, Some(8.3), 1200.0, 1000.0, 0.0, &|x, r| {
            let stop = (95.0..100.0).contains(&x);
            let v = if stop { 0.0 } else { 10.1 * r };
            (
                v,
                1.5e3,
                0.01 * (x / 30.0).sin(),
                pto_nm(14.0, 1000.0) * (1.0 + 0.2 * (x / 9.0).sin()),
            )
        }),
        pass("overload", 150.0, Some(3.0), 700.0, 0.0, 0.0, &|x, r| {
            (9.0 * r, 35e3 * (1.0 + 0.1 * (x / 5.0).sin()), 0.0, 0.0)
        }),
    ]
}

/// Runs every design over every demand on the CPU, lanes in (design, cycle) order.
pub fn run_fixture(designs: Vec<(Candidate, f64)>, demands: &[Demand]) -> Vec<FixtureRow> {
    let lib = Library::embedded().expect("embedded maps");
    let mut rows = Vec::new();
    let mut dts: Vec<f64> = designs.iter().map(|d| d.1).collect();
    dts.dedup();
    for dt in dts {
        let cands: Vec<Candidate> = designs.iter().filter(|d| d.1 == dt).map(|d| d.0).collect();
        let mut config = Config::default();
        config.sim.dt_s = dt;
        let inputs = Inputs {
            config,
            demands: demands.to_vec(),
            lib: lib.clone(),
            candidates: cands.clone(),
            relaxed_limits: Vec::new(),
        };
        let prepared = inputs.prepare();
        let job = inputs.job(&cands, &prepared);
        let lanes: Vec<usize> = (0..job.n_lanes()).collect();
        let metrics = job.run_cpu(&lanes, &|_| {});
        for (l, m) in metrics.iter().enumerate() {
            let (c, y) = job.lane(l);
            rows.push(FixtureRow {
                design: design_key(&cands[c]),
                cycle: demands[y].name.clone(),
                dt_s: dt,
                values: metric_values(m),
            });
        }
    }
    rows
}

/// The lane kinds beyond the battery-electric Brixius lanes of the first
/// fixture: (label, candidate, tire model, slip control).
pub fn kind_cases() -> Vec<(String, Candidate, TireModelKind, bool)> {
    use TireModelKind::{Brixius, Lugre, MagicFormula};
    let blank = parse_design("ai psm/psm 2 front 60 rear 85 central 0 step 1.6");
    let ai = blank;
    let cm = Candidate {
        topology: Topology::CentralMotor,
        machine_front: MachineType::Im,
        machine_rear: MachineType::Im,
        power_front_kw: 0.0,
        power_rear_kw: 0.0,
        power_central_kw: 140.0,
        gear_step: 1.4,
        ..blank
    };
    let wid = Candidate {
        topology: Topology::FourWheelIndividual,
        gears: 1,
        power_front_kw: 0.0,
        power_rear_kw: 0.0,
        power_wheel_kw: 40.0,
        gear_step: 1.0,
        ..blank
    };
    let mut cases = Vec::new();
    for (name, c) in [("ai", ai), ("cm", cm), ("4wid", wid)] {
        for tire in [Brixius, MagicFormula, Lugre] {
            for slip in [false, true] {
                // CM under LuGre adds no path; AI and CM on Brixius without
                // slip control are the first fixture's.
                let in_first = tire == Brixius && !slip && name != "4wid";
                if !(in_first || name == "cm" && tire == Lugre) {
                    cases.push((name.to_string(), c, tire, slip));
                }
            }
        }
    }
    let mut space = Config::default().space;
    space.topologies = vec![
        Topology::SeriesAmt,
        Topology::SeriesCvt,
        Topology::PowerSplit1pg,
        Topology::PowerSplit2pg,
    ];
    for c in tractor_sweep::space::enumerate_with(&space, &Config::default().hybrid) {
        cases.push((c.topology.as_str().to_string(), c, Brixius, false));
    }
    cases
}

/// Every `LaneMetrics` figure of a lane, named: the first fixture's, the four
/// wheels' slips, slip control and the hybrid sums.
pub fn all_metric_values(m: &LaneMetrics) -> Vec<(String, f64)> {
    let mut v: Vec<(String, f64)> = COLUMNS[3..]
        .iter()
        .map(|c| c.to_string())
        .zip(metric_values(m))
        .collect();
    for (w, s) in ["fl", "fr", "rl", "rr"].iter().zip(m.mean_slip) {
        v.push((format!("mean_slip_{w}"), s));
    }
    v.push(("slip_control_s".into(), m.slip_control_s));
    v.push(("slip_control_kwh".into(), m.slip_control_kwh));
    v.extend(m.hybrid.fields().iter().map(|(k, x)| (k.to_string(), *x)));
    v
}

/// The kind cases over the fixture demands at 10 ms on the CPU: (key, figures).
pub fn run_kind_cases() -> Vec<(String, Vec<(String, f64)>)> {
    let lib = Library::embedded().expect("embedded maps");
    let demands = fixture_demands();
    let mut rows = Vec::new();
    for (label, c, tire, slip) in kind_cases() {
        let mut config = Config::default();
        config.sim.dt_s = 0.01;
        config.sim.tire.model = tire;
        config.sim.tire.cycles.clear();
        config.sim.slip_control.enabled = slip;
        let inputs = Inputs {
            config,
            demands: demands.clone(),
            lib: lib.clone(),
            candidates: vec![c],
            relaxed_limits: Vec::new(),
        };
        let prepared = inputs.prepare();
        let cands = [c];
        let job = inputs.job(&cands, &prepared);
        let lanes: Vec<usize> = (0..job.n_lanes()).collect();
        for (l, m) in job.run_cpu(&lanes, &|_| {}).iter().enumerate() {
            let key = format!(
                "{label} {} wheel {} engine {} generator {} pack {} | {} slip control {} | {}",
                design_key(&c),
                c.power_wheel_kw,
                c.power_engine_kw,
                c.power_generator_kw,
                c.battery_kwh,
                tire.as_str(),
                if slip { "on" } else { "off" },
                demands[job.lane(l).1].name
            );
            rows.push((key, all_metric_values(m)));
        }
    }
    rows
}
