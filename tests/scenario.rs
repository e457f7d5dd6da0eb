//! The 4WID paper's constant-draft test (src/scenario.rs): the committed cycles
//! are what the generator makes, and the trends physics demands hold — not the
//! paper's digits (README, "The 4WID paper's test").

use tractor_sweep::maps::{Library, MachineType};
use tractor_sweep::model::drivetrain::PtoDrive;
use tractor_sweep::model::lane::{simulate, Trace, Vehicle};
use tractor_sweep::scenario::{self, CaseResult};
use tractor_sweep::sweep::prepare::prepared_cycle;

fn results() -> Vec<CaseResult> {
    let cfg = scenario::config().unwrap();
    scenario::run(&cfg, &Library::embedded().unwrap()).unwrap()
}

fn by_name<'a>(r: &'a [CaseResult], name: &str) -> &'a CaseResult {
    r.iter().find(|c| c.case.name() == name).unwrap()
}

fn mean_slip(m: &tractor_sweep::model::metrics::LaneMetrics) -> f64 {
    m.mean_slip.iter().sum::<f64>() / 4.0
}

#[test]
fn the_committed_4wid_cycles_are_what_the_generator_makes() {
    let cfg = scenario::config().unwrap();
    let lib = Library::embedded().unwrap();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cycles/4wid");
    for (name, csv, toml) in scenario::cycle_files(&cfg, &lib).unwrap() {
        let read = |ext: &str| std::fs::read_to_string(dir.join(format!("{name}.{ext}"))).unwrap();
        assert_eq!(
            read("csv"),
            csv,
            "{name}.csv is stale: `scenario 4wid --write-cycles cycles/4wid`"
        );
        assert_eq!(read("toml"), toml, "{name}.toml is stale");
    }
}

#[test]
fn tractive_efficiency_follows_soil_load_and_speed() {
    let r = results();
    for c in &r {
        let m = &c.plain;
        assert!(m.completed, "{}", c.case.name());
        let te = m.eta_tractive();
        assert!(te > 0.4 && te < 0.95, "{}: TE {te}", c.case.name());
        eprintln!(
            "{}: TE {:.3}, slip {:.3}; with control TE {:.3}, slip {:.3}",
            c.case.name(),
            te,
            mean_slip(m),
            c.controlled.eta_tractive(),
            mean_slip(&c.controlled)
        );
    }
    let te = |n: &str| by_name(&r, n).plain.eta_tractive();
    let slip = |n: &str| mean_slip(&by_name(&r, n).plain);
    // softer soil and more load: more slip and less TE
    assert!(te("hard_low_7kmh") > te("soft_high_7kmh") + 0.05);
    assert!(slip("soft_high_7kmh") > slip("hard_high_7kmh"));
    assert!(slip("soft_high_7kmh") > slip("soft_low_7kmh"));
    assert!(te("hard_high_7kmh") > te("soft_high_7kmh"));
    // slower: the implement pulls less, the soft/high run slips less and gains TE
    assert!(slip("soft_high_5kmh") < slip("soft_high_7kmh"));
    assert!(te("soft_high_5kmh") > te("soft_high_7kmh"));
}

#[test]
fn slip_control_keeps_slip_in_its_band_and_does_not_lower_te() {
    let cfg = scenario::config().unwrap();
    let band = cfg.sim.slip_control;
    let r = results();
    let mut acted = 0;
    for c in &r {
        let (p, s) = (&c.plain, &c.controlled);
        assert!(
            s.eta_tractive() >= p.eta_tractive() - 1e-3,
            "{}: TE {} with control, {} without",
            c.case.name(),
            s.eta_tractive(),
            p.eta_tractive()
        );
        assert!(mean_slip(s) <= band.upper + 0.01, "{}", c.case.name());
        if s.slip_control_s > 0.0 {
            acted += 1;
            assert!(mean_slip(s) < mean_slip(p), "{}", c.case.name());
            assert!(mean_slip(s) >= band.lower - 0.01, "{}", c.case.name());
            assert!(s.slip_control_kwh > 0.0);
        }
    }
    // the soft/high run at 7 km/h slips above the band without control
    assert!(mean_slip(&by_name(&r, "soft_high_7kmh").plain) > band.upper - 0.02);
    assert!(acted >= 1, "the controller never acted");
}

/// The controller's factor moves at its rates and does not chatter: at 1 ms
/// and at the default step its direction reverses only a few times per run.
#[test]
fn slip_control_does_not_chatter_at_1_ms_or_the_default_step() {
    let cfg = scenario::config().unwrap();
    let lib = Library::embedded().unwrap();
    let case = scenario::cases()
        .into_iter()
        .find(|c| c.name() == "soft_high_7kmh")
        .unwrap();
    let rec = scenario::recording(&case, &cfg, &lib).unwrap();
    for dt in [0.001, cfg.sim.dt_s] {
        let mut sim = cfg.sim.clone();
        sim.dt_s = dt;
        sim.slip_control.enabled = true;
        let d =
            tractor_sweep::cycle::preprocess(&rec, &cfg.tractor, &sim, &cfg.preprocess).unwrap();
        let veh = Vehicle::new(&cfg.tractor, &sim);
        let train = scenario::paper_design().drivetrain(&lib, &veh);
        let pto = PtoDrive::new(lib.machine(MachineType::Im), 1.0);
        let cycle = prepared_cycle(&d, &pto, &sim);
        let mut tr = Trace::new(1);
        let m = simulate(&train, &cycle, &veh, &lib, &sim, &mut tr);
        assert!(
            m.slip_control_s > 1.0,
            "dt {dt}: control {} s",
            m.slip_control_s
        );
        let f: Vec<f64> = tr.rows.iter().map(|r| r.control[0]).collect();
        let max_step = f
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        let rate = sim.slip_control.down_per_s.max(sim.slip_control.up_per_s);
        assert!(
            max_step <= rate * dt * (1.0 + 1e-9),
            "dt {dt}: step {max_step}"
        );
        let mut reversals = 0;
        let mut last = 0.0f64;
        for w in f.windows(2) {
            let d = w[1] - w[0];
            if d != 0.0 {
                if last != 0.0 && d.signum() != last.signum() {
                    reversals += 1;
                }
                last = d;
            }
        }
        let per_s = reversals as f64 / m.time_s;
        eprintln!("dt {dt}: {reversals} reversals in {:.1} s", m.time_s);
        assert!(
            per_s < 0.5,
            "dt {dt}: {reversals} reversals in {} s",
            m.time_s
        );
    }
}

#[test]
fn the_motion_resistance_the_papers_te_implies_is_inverted_exactly() {
    use tractor_sweep::params::MagicFormula;
    let hard = MagicFormula::HARD;
    // by hand: κ = 0.25, ρ = 0.02, GT = 0.27 on the hard set (B 5.5, C 1.4,
    // D 0.94, E 1, so GT = D·sin(C·atan(atan(B·s)))): s = tan(tan(asin(0.27/0.94)/1.4))/5.5
    // = 0.038973, TE = 0.25/0.27·(1 − 0.038973) = 0.889840
    let te = scenario::tractive_efficiency(0.25, 0.02, &hard).unwrap();
    assert!((te - 0.889840).abs() < 2e-6, "{te}");
    let rho = scenario::rho_for_tractive_efficiency(te, 0.25, &hard).unwrap();
    assert!((rho - 0.02).abs() < 1e-9, "{rho}");
    // the paper's two hard-soil TEs imply about half of this model's ρ
    let cfg = scenario::config().unwrap();
    for r in results()
        .iter()
        .filter(|r| r.case.name().starts_with("hard") && r.case.paper_te_pct().is_some())
    {
        let implied = scenario::implied_motion_resistance(&r.case, &cfg, r.draft_kn * 1e3).unwrap();
        let model = scenario::model_motion_resistance(&r.case, &cfg, mean_slip(&r.plain));
        assert!(
            implied > 0.3 * model && implied < 0.7 * model,
            "{implied} vs {model}"
        );
    }
}
