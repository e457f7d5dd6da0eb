//! How the load parameters of `Operation::spec` were found (issue 13): for the
//! method paper's design (AI, IM 60 + 85 kW, 2 gears, step 1.6) each
//! operation's loads are solved so that the simulated battery energy meets the
//! targets of `tractor_sweep::paper` (energy per hectare or km, PTO share).
//! Only the cycle loads vary: draft, PTO power, the road's mean grade. The PTO
//! drive is re-chosen over all five cycles after every evaluation, as a run does.
//!
//! `cargo run --release --example calibrate` prints the solved values; they are
//! written, rounded, into `src/cycle/synth.rs` and documented in cycles/README.md.
//! The argument is the number of rounds (default 2). Environment:
//! `SOLVE_TRANSPORT=1` also bisects the road's mean grade (slow);
//! `SCAN_GRADES=g1,g2,… HILLS=h1,h2` prints the transport energy per km for
//! those mean grades and hill grades (`TRAILER_T=t` with another trailer);
//! `SCAN_DRAFT=op:d1,d2,…` prints an operation's energy and mean throttle for
//! those in-work drafts (kN; Table A6, docs/paper-comparison.md);
//! `DEBUG_TRANSPORT=1` prints the samples
//! where preprocessing's trailer draft differs from the synthesizer's by > 80 N.

use tractor_sweep::config::Config;
use tractor_sweep::cycle::synth::{synthesize_spec, OpKind, OpSpec, Operation, REFERENCE_SEED};
use tractor_sweep::cycle::{preprocess, Demand};
use tractor_sweep::maps::Library;
use tractor_sweep::model::lane::{simulate, Vehicle};
use tractor_sweep::model::metrics::LaneMetrics;
use tractor_sweep::paper;
use tractor_sweep::sweep::prepare::{choose_pto, prepared_cycle};

struct World {
    config: Config,
    lib: Library,
    specs: Vec<OpSpec>,
    demands: Vec<Demand>,
}

impl World {
    fn demand(&self, i: usize, spec: &OpSpec) -> Demand {
        let op = Operation::ALL[i];
        let s = synthesize_spec(op, spec, REFERENCE_SEED);
        let c = &self.config;
        preprocess(&s.recording, &c.tractor, &c.sim, &c.preprocess).expect("preprocess")
    }

    /// Metrics of the paper's design on cycle i made with `spec` (the others as they are).
    fn eval(&mut self, i: usize, spec: &OpSpec) -> LaneMetrics {
        self.demands[i] = self.demand(i, spec);
        self.specs[i] = spec.clone();
        let (_, _, pto) = choose_pto(&self.lib, &self.demands);
        let sim = &self.config.sim;
        let veh = Vehicle::new(&self.config.tractor, sim);
        let cyc = prepared_cycle(&self.demands[i], &pto, sim);
        let train = paper::paper_design().drivetrain(&self.lib, &veh);
        let m = simulate(&train, &cyc, &veh, &self.lib, sim, &mut ());
        eprintln!(
            "  eval {}: {:?} -> {:.4} kWh (PTO {:.4}), {:.1} s",
            spec.key, spec.kind, m.energy_kwh, m.pto_kwh, m.time_s
        );
        m
    }
}

/// Secant on a scalar: f(x) = 0, relative tolerance 1e-3.
fn secant(mut f: impl FnMut(f64) -> f64, x0: f64, x1: f64) -> f64 {
    let (mut a, mut fa) = (x0, f(x0));
    let (mut b, mut fb) = (x1, f(x1));
    for _ in 0..12 {
        if fb.abs() < 1e-3 || (fb - fa).abs() < 1e-15 {
            break;
        }
        let c = b - fb * (b - a) / (fb - fa);
        a = b;
        fa = fb;
        b = c;
        fb = f(b);
    }
    b
}

fn field(spec: &mut OpSpec) -> &mut tractor_sweep::cycle::synth::FieldSpec {
    match &mut spec.kind {
        OpKind::Field(f) => f,
        OpKind::Road { .. } => unreachable!(),
    }
}

/// `SCAN_DRAFT=op:d1,d2,…`: energy and mean throttle of the paper's design per draft.
fn scan_draft(w: &mut World, arg: &str) {
    let (key, list) = arg.split_once(':').expect("SCAN_DRAFT=op:d1,d2,…");
    let i = Operation::ALL
        .iter()
        .position(|o| o.key() == key)
        .expect("an operation key");
    for d in list.split(',').map(|x| x.parse::<f64>().unwrap()) {
        let mut s = w.specs[i].clone();
        field(&mut s).draft_kn = d;
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| w.eval(i, &s)));
        match r {
            Ok(m) => println!(
                "{key} draft {d} kN: {:.3} kWh/ha, {:.2} h, mean throttle {:.1} %, full throttle {:.1} s",
                m.energy_kwh / paper::area_ha(&s),
                w.config.sim.battery_kwh / m.kwh_per_h(),
                m.mean_throttle_pct,
                m.full_throttle_s
            ),
            Err(_) => println!("{key} draft {d} kN: the recorded tractor cannot keep the mean speed"),
        }
    }
}

fn main() {
    let config = Config::default();
    let lib = Library::embedded().expect("maps");
    let mut specs: Vec<OpSpec> = Operation::ALL.iter().map(|o| o.spec()).collect();
    if let OpKind::Road {
        mean_grade,
        hill_grades,
        ..
    } = &mut specs[4].kind
    {
        *mean_grade = 0.0155;
        *hill_grades = (0.0015, 0.0005);
    }
    let mut w = World {
        config,
        lib,
        specs: specs.clone(),
        demands: Vec::new(),
    };
    w.demands = (0..5)
        .map(|i| w.demand(i, &Operation::ALL[i].spec()))
        .collect();
    if std::env::var_os("DEBUG_TRANSPORT").is_some() {
        let s = tractor_sweep::cycle::synthesize(Operation::Transport, REFERENCE_SEED);
        let c = &w.config;
        let l = tractor_sweep::cycle::preprocess::sample_loads(
            &s.recording,
            &c.tractor,
            &c.sim,
            &c.preprocess,
        )
        .unwrap();
        for (i, x) in s.recording.samples.iter().enumerate() {
            let e = l.draft_n[i] - s.truth_draft_n[i];
            if e.abs() > 80.0 {
                println!(
                    "{i} x {:.2} v {:.3} draft rec {:.1} truth {:.1} acc {:.4} slope {:.5}",
                    x.distance_m,
                    x.ground_speed_kmh,
                    l.draft_n[i],
                    s.truth_draft_n[i],
                    l.accel_mps2[i],
                    l.slope_rad[i]
                );
            }
        }
        return;
    }
    if let Ok(arg) = std::env::var("SCAN_DRAFT") {
        scan_draft(&mut w, &arg);
        return;
    }
    if let Ok(list) = std::env::var("SCAN_GRADES") {
        let hills: Vec<f64> = std::env::var("HILLS")
            .unwrap()
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect();
        for g in list.split(',').map(|x| x.parse::<f64>().unwrap()) {
            let mut s = specs[4].clone();
            if let OpKind::Road {
                mean_grade,
                hill_grades,
                trailer_mass_kg,
                ..
            } = &mut s.kind
            {
                *mean_grade = g;
                *hill_grades = (hills[0], hills[1]);
                if let Ok(t) = std::env::var("TRAILER_T") {
                    *trailer_mass_kg = t.parse::<f64>().unwrap() * 1e3;
                }
            }
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| w.eval(4, &s)));
            match r {
                Ok(m) => println!(
                    "grade {g}: {:.4} kWh/km",
                    m.energy_kwh / (m.distance_m / 1e3)
                ),
                Err(_) => println!("grade {g}: too slow"),
            }
        }
        return;
    }
    w.demands[4] = w.demand(4, &specs[4]);
    let battery = w.config.sim.battery_kwh;
    let rounds: usize = std::env::args().nth(1).map_or(2, |a| a.parse().unwrap());
    for round in 0..rounds {
        // tillage: between 26.66 kWh/ha and 1.4 h (the geometric mean of the two energies)
        {
            let i = 0;
            let area = paper::area_ha(&w.specs[i]);
            let t = paper::TILLAGE;
            let d0 = field(&mut w.specs[i].clone()).draft_kn;
            let sol = secant(
                |x| {
                    let mut s = w.specs[i].clone();
                    field(&mut s).draft_kn = x;
                    let m = w.eval(i, &s);
                    let e_a = t.kwh_per_ha.unwrap() * area;
                    let e_b = battery * m.time_s / 3600.0 / t.runtime_h.unwrap();
                    m.energy_kwh / (e_a * e_b).sqrt() - 1.0
                },
                d0,
                d0 * 1.05,
            );
            let mut s = w.specs[i].clone();
            field(&mut s).draft_kn = sol;
            w.eval(i, &s);
        }
        // seed drill and mowing: PTO power for the PTO share, draft for the rest
        for (i, t) in [(2, paper::SEEDING), (3, paper::MOWING)] {
            let area = paper::area_ha(&w.specs[i]);
            let e_total = t.kwh_per_ha.unwrap() * area;
            let share = t.pto_share.unwrap();
            for _ in 0..2 {
                let p0 = field(&mut w.specs[i].clone()).pto.unwrap();
                let pto = secant(
                    |x| {
                        let mut s = w.specs[i].clone();
                        field(&mut s).pto = Some((x, p0.1));
                        let m = w.eval(i, &s);
                        m.pto_kwh / (share * e_total) - 1.0
                    },
                    p0.0,
                    p0.0 * 1.05,
                );
                let mut s = w.specs[i].clone();
                field(&mut s).pto = Some((pto, p0.1));
                w.eval(i, &s);
                let d0 = field(&mut w.specs[i].clone()).draft_kn;
                let draft = secant(
                    |x| {
                        let mut s = w.specs[i].clone();
                        field(&mut s).draft_kn = x;
                        let m = w.eval(i, &s);
                        (m.energy_kwh - m.pto_kwh) / ((1.0 - share) * e_total) - 1.0
                    },
                    d0,
                    d0 * 1.05,
                );
                let mut s = w.specs[i].clone();
                field(&mut s).draft_kn = draft;
                w.eval(i, &s);
            }
        }
        // transport: the road's mean grade for the energy per km (slow: the
        // search meets grades the tractor cannot climb at the mean speed)
        if std::env::var_os("SOLVE_TRANSPORT").is_some() {
            let i = 4;
            let t = paper::TRANSPORT;
            let km = w.specs[i].distance_m / 1e3;
            let g0 = match w.specs[i].kind {
                OpKind::Road { mean_grade, .. } => mean_grade,
                _ => unreachable!(),
            };
            let set = |s: &mut OpSpec, x: f64| {
                if let OpKind::Road { mean_grade, .. } = &mut s.kind {
                    *mean_grade = x;
                }
            };
            // bisection: a grade the recorded tractor cannot climb at the mean speed
            // makes the synthesizer refuse the plan (too much, as far as the search goes)
            let _ = g0;
            let (mut lo, mut hi) = (0.0, 0.025);
            for _ in 0..14 {
                let x = 0.5 * (lo + hi);
                let mut s = w.specs[i].clone();
                set(&mut s, x);
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| w.eval(i, &s)));
                let too_much = match r {
                    Ok(m) => m.energy_kwh / (t.kwh_per_km.unwrap() * km) > 1.0,
                    Err(_) => true,
                };
                if too_much {
                    hi = x;
                } else {
                    lo = x;
                }
            }
            let sol = lo;
            let mut s = w.specs[i].clone();
            set(&mut s, sol);
            w.eval(i, &s);
        }
        println!("round {round}:");
        let (machine, kw, _) = choose_pto(&w.lib, &w.demands);
        println!("  PTO drive {machine} {kw:.2} kW");
        for i in 0..5 {
            let spec = w.specs[i].clone();
            let m = w.eval(i, &spec);
            let per = match spec.width_m {
                Some(_) => format!("{:.3} kWh/ha", m.energy_kwh / paper::area_ha(&spec)),
                None => format!("{:.3} kWh/km", m.energy_kwh / (m.distance_m / 1e3)),
            };
            let loads = match &spec.kind {
                OpKind::Field(f) => format!("draft {:.4} kN, PTO {:?}", f.draft_kn, f.pto),
                OpKind::Road { mean_grade, .. } => format!("mean grade {mean_grade:.5}"),
            };
            println!(
                "  {}: {loads}; {per}, {:.3} h, PTO share {:.3}, slip {:.4}, TE {:.4}, throttle {:.1} %",
                spec.key,
                battery / m.kwh_per_h(),
                m.pto_kwh / m.energy_kwh,
                0.5 * (m.mean_slip_front() + m.mean_slip_rear()),
                m.eta_tractive(),
                m.mean_throttle_pct
            );
        }
    }
}
