//! The run in the library (`study`): what a front end other than the CLI
//! (a Python package) calls. A sweep runs in memory and gives back the table
//! a run into a folder writes, byte for byte once written; any list of
//! candidates, from the space or not, evaluates on a chosen backend to its
//! metrics and feasibility; a candidate no lane can run is refused naming its
//! field; flags override the config's `[gpu]` and keep the rest of it.

mod common;

use common::cli::*;
use tractor_sweep::gpu::{BackendChoice, GpuContext};
use tractor_sweep::space::{Candidate, Topology};
use tractor_sweep::study::{Collect, Quiet, RunSettings, Study};
use tractor_sweep::sweep::run::{Backend, OnGpuFailure};
use tractor_sweep::sweep::Sources;

fn tiny_study(dir: &std::path::Path, extra: &str) -> Study {
    Study::load(Sources {
        config: Some(tiny_config(dir, extra)),
        ..Sources::default()
    })
    .unwrap()
}

#[test]
fn a_sweep_in_memory_gives_the_table_a_run_writes() {
    let dir = scratch("study-in-memory");
    let study = tiny_study(&dir, "");
    let progress = Collect::default();
    let table = study.table(BackendChoice::Cpu, &progress).unwrap();
    assert_eq!(table.rows.len(), study.inputs.candidates.len());
    assert_eq!(
        progress.lanes(),
        table.rows.len() * study.inputs.demands.len()
    );
    assert!(
        progress
            .notes()
            .iter()
            .any(|n| n.starts_with("backend: cpu")),
        "{:?}",
        progress.notes()
    );
    // nothing was written: the scratch folder holds the config only
    assert_eq!(entries(&dir), ["tiny.toml"]);

    let out = dir.join("out");
    let settings = RunSettings::in_memory(BackendChoice::Cpu).writing_to(&out);
    let written = study.plan(settings, &Quiet).unwrap().run(&Quiet).unwrap();
    assert_eq!(written.table.as_ref(), Some(&table));
    let again = dir.join("again");
    std::fs::create_dir_all(&again).unwrap();
    tractor_sweep::report::write_outputs(&table, &again).unwrap();
    for name in ["sweep.csv", "pareto.csv", "best.csv"] {
        assert_eq!(
            std::fs::read(out.join(name)).unwrap(),
            std::fs::read(again.join(name)).unwrap(),
            "{name}"
        );
    }
}

/// Two designs of the space, one that is not (powers off the grid), and the
/// first again.
fn some_candidates(study: &Study) -> Vec<Candidate> {
    let space = &study.inputs.candidates;
    let custom = Candidate {
        id: usize::MAX,
        power_central_kw: 123.0,
        ..space[0]
    };
    vec![space[3], space[space.len() - 1], custom, space[3]]
}

#[test]
fn any_candidates_evaluate_to_their_metrics_and_feasibility() {
    let dir = scratch("study-evaluate");
    let study = tiny_study(&dir, "");
    let table = study.table(BackendChoice::Cpu, &Quiet).unwrap();
    let cands = some_candidates(&study);
    let evaluated = study.evaluate(&cands, &Backend::Cpu, &Quiet).unwrap();
    assert_eq!(evaluated.len(), cands.len());
    for (e, c) in evaluated.iter().zip(&cands) {
        assert_eq!(e.candidate, *c);
        assert_eq!(e.per_cycle.len(), study.inputs.demands.len());
        match table.rows.iter().find(|r| r.candidate == *c) {
            // a design of the space: what the sweep's row says
            Some(row) => {
                assert_eq!(e.per_cycle, row.per_cycle);
                assert_eq!(
                    (e.feasible, &e.infeasible_reason),
                    (row.feasible, &row.infeasible_reason)
                );
                assert_eq!(e.mix, row.mix);
            }
            // the custom design ran every cycle to an end
            None => {
                assert!(e.per_cycle.iter().all(|m| m.time_s > 0.0), "{e:?}");
                assert!(e.mix.energy_kwh_per_h.is_finite(), "{e:?}");
                assert_eq!(e.feasible, e.infeasible_reason.is_empty());
            }
        }
    }
    assert_eq!(
        evaluated[0], evaluated[3],
        "the same design twice, the same numbers"
    );
}

#[test]
fn a_candidate_no_lane_can_run_is_refused_naming_its_field() {
    let dir = scratch("study-refused");
    let study = tiny_study(&dir, "");
    let base = study.inputs.candidates[0];
    let cases = [
        (
            Candidate {
                power_central_kw: -5.0,
                ..base
            },
            "power_central_kw: value '-5'",
        ),
        (
            Candidate {
                power_wheel_kw: 30.0,
                ..base
            },
            "power_wheel_kw: value '30': must be 0 for central_motor",
        ),
        (Candidate { gears: 3, ..base }, "gears: value '3'"),
        (
            Candidate {
                gear_step: 2.0,
                gears: 1,
                ..base
            },
            "gear_step: value '2': must be 1 with one gear",
        ),
        (
            Candidate {
                topology: Topology::FourWheelIndividual,
                power_central_kw: 0.0,
                power_wheel_kw: 40.0,
                gears: 2,
                gear_step: 2.0,
                ..base
            },
            "gears: value '2': four_wheel_individual has 1 gear(s)",
        ),
    ];
    for (c, want) in cases {
        let e = study.evaluate(&[c], &Backend::Cpu, &Quiet).unwrap_err();
        assert!(e.to_string().contains(want), "{e} (want {want})");
    }
}

#[test]
fn every_design_of_the_spaces_validates() {
    let config = tractor_sweep::config::Config::default();
    let mut space = config.space.clone();
    space.topologies = [
        Topology::AxleIndividual,
        Topology::CentralMotor,
        Topology::FourWheelIndividual,
    ]
    .into_iter()
    .chain(Topology::HYBRIDS)
    .collect();
    for c in tractor_sweep::space::enumerate_with(&space, &config.hybrid) {
        c.validate().unwrap_or_else(|e| panic!("{c:?}: {e}"));
    }
}

#[test]
fn flags_override_the_config_gpu_section_and_keep_the_rest() {
    let dir = scratch("study-gpu-section");
    let config = tiny_config(
        &dir,
        "\n[gpu]\nsteps_per_dispatch = 500\nmax_batch_lanes = 4096\n",
    );
    let load = |steps: Option<u32>| {
        Study::load(Sources {
            config: Some(config.clone()),
            steps_per_dispatch: steps,
            ..Sources::default()
        })
        .unwrap()
        .inputs
        .config
        .gpu
    };
    let from_config = load(None);
    assert_eq!(
        (from_config.steps_per_dispatch, from_config.max_batch_lanes),
        (500, 4096)
    );
    let overridden = load(Some(900));
    assert_eq!(
        (overridden.steps_per_dispatch, overridden.max_batch_lanes),
        (900, 4096)
    );
    // an override is checked as the config's own value is
    let e = Study::load(Sources {
        config: Some(config),
        steps_per_dispatch: Some(0),
        ..Sources::default()
    })
    .err()
    .expect("0 steps per dispatch");
    assert!(e.to_string().contains("gpu.steps_per_dispatch"), "{e}");
}

#[test]
fn candidates_evaluate_on_the_gpu_as_on_the_cpu() {
    let ctx = match GpuContext::new(None, &Default::default()) {
        Ok(c) => c,
        Err(e) if std::env::var("CI").as_deref() != Ok("true") => {
            eprintln!("skipped: no GPU adapter ({e})");
            return;
        }
        Err(e) => panic!("CI=true and no GPU adapter: {e}"),
    };
    let dir = scratch("study-evaluate-gpu");
    let study = tiny_study(&dir, "");
    let cands = some_candidates(&study);
    let cpu = study.evaluate(&cands, &Backend::Cpu, &Quiet).unwrap();
    let gpu = Backend::Gpu(Box::new(ctx), OnGpuFailure::Fail);
    let on_gpu = study.evaluate(&cands, &gpu, &Quiet).unwrap();
    let job = study.inputs.job(&cands, &study.prepared);
    let lanes: Vec<usize> = (0..job.n_lanes()).collect();
    let flat = |e: &[tractor_sweep::study::Evaluation]| -> Vec<_> {
        e.iter().flat_map(|e| e.per_cycle.clone()).collect()
    };
    let report = tractor_sweep::check::compare(
        &job,
        &lanes,
        &flat(&cpu),
        &flat(&on_gpu),
        &study.inputs.cycle_infos(),
        &Default::default(),
    );
    assert!(report.passed(), "{report}");
}
