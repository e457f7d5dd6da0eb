//! `optimize --method pso`: the method paper's particle swarm over the design
//! space, its evaluations run as lanes on the chosen backend; with
//! `--compare-seeds N` also the exhaustive sweep of the same space and the
//! swarm's result for seeds 1..=N ranked against it.

use super::settings::{set_threads, InputArgs};
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use std::fmt::Write as _;
use std::time::Instant;
use tractor_sweep::gpu::BackendChoice;
use tractor_sweep::pso::{optimize as run_pso, PsoParams, INFEASIBLE_PENALTY};
use tractor_sweep::space::Candidate;
use tractor_sweep::study::Study;
use tractor_sweep::sweep::run::Backend;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Particle swarm optimisation (the method paper's settings by default).
    Pso,
}

#[derive(Args)]
pub struct OptimizeArgs {
    #[command(flatten)]
    pub inputs: InputArgs,
    #[arg(long, value_enum, default_value_t = Method::Pso)]
    pub method: Method,
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    pub backend: BackendChoice,
    #[arg(long)]
    pub adapter: Option<String>,
    #[arg(long, value_parser = super::flags::threads())]
    pub threads: Option<usize>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value_t = 200)]
    pub particles: usize,
    #[arg(long, default_value_t = 20)]
    pub iterations: usize,
    #[arg(long, default_value_t = 1.1)]
    pub inertia_start: f64,
    #[arg(long, default_value_t = 0.7)]
    pub inertia_end: f64,
    #[arg(long, default_value_t = 0.5)]
    pub c_self: f64,
    #[arg(long, default_value_t = 0.2)]
    pub c_social: f64,
    /// Stop when an iteration improves the best by less than this share
    /// (the specification's 1e-4; "< 0.1 %" is 1e-3).
    #[arg(long, default_value_t = 1e-4)]
    pub tolerance: f64,
    /// Also run the exhaustive sweep and the swarm for seeds 1..=N against it.
    #[arg(long)]
    pub compare_seeds: Option<u64>,
    /// Write the comparison as Markdown here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Run even when the work exceeds the documented size (see `sweep`).
    #[arg(long)]
    pub allow_large: bool,
}

/// Costs (module doc of pso.rs) of candidates simulated on `backend`: the
/// reference-mix kWh/h, the penalty added where infeasible.
fn simulate_costs(
    study: &Study,
    backend: &Backend,
    cands: &[Candidate],
) -> tractor_sweep::Result<Vec<f64>> {
    let evaluated = study.evaluate(cands, backend, &super::progress::Bar::default())?;
    Ok(evaluated
        .iter()
        .map(|r| {
            let e = r.mix.energy_kwh_per_h;
            if r.feasible && e.is_finite() {
                e
            } else {
                INFEASIBLE_PENALTY + if e.is_finite() { e } else { 0.0 }
            }
        })
        .collect())
}

impl OptimizeArgs {
    fn params(&self) -> PsoParams {
        PsoParams {
            particles: self.particles,
            iterations: self.iterations,
            inertia_start: self.inertia_start,
            inertia_end: self.inertia_end,
            c_self: self.c_self,
            c_social: self.c_social,
            tolerance: self.tolerance,
            seed: self.seed,
            ..PsoParams::default()
        }
    }
}

pub fn optimize(a: OptimizeArgs) -> Result<()> {
    set_threads(a.threads)?;
    let params = a.params();
    params.validate()?;
    if a.compare_seeds == Some(0) {
        anyhow::bail!("--compare-seeds: value '0': give at least one seed");
    }
    let study = Study::load(a.inputs.sources())?;
    let all = &study.inputs.candidates;
    let progress = super::progress::Bar::default();
    let backend = study.backend(a.backend, a.adapter.as_deref(), all, &progress)?;
    let n_cycles = study.prepared.cycles.len();
    println!(
        "design space: {} candidates × {n_cycles} cycles; backend {}; PSO {} particles, {} iterations, inertia {} → {}, self {}, social {}, tolerance {}",
        all.len(),
        backend.describe(),
        params.particles,
        params.iterations,
        params.inertia_start,
        params.inertia_end,
        params.c_self,
        params.c_social,
        params.tolerance
    );
    let pso_s = one_swarm(&study, &backend, &params)?;
    let Some(n_seeds) = a.compare_seeds else {
        return Ok(());
    };
    let md = compare_seeds(&a, &study, &backend, &params, n_seeds, pso_s)?;
    print!("\n{md}");
    if let Some(path) = &a.out {
        tractor_sweep::io::write_atomic(path, |w| w.write_all(md.as_bytes()))
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// One swarm with real simulations, its best printed; its wall time.
fn one_swarm(study: &Study, backend: &Backend, params: &PsoParams) -> Result<f64> {
    let all = &study.inputs.candidates;
    let n_cycles = study.prepared.cycles.len();
    let t0 = Instant::now();
    let mut lanes_run = 0usize;
    let r = run_pso(all, params, |ids| {
        let cands: Vec<Candidate> = ids.iter().map(|&i| all[i]).collect();
        lanes_run += cands.len() * n_cycles;
        simulate_costs(study, backend, &cands)
    })?;
    let pso_s = t0.elapsed().as_secs_f64();
    let best = &all[r.best];
    println!(
        "seed {}: best candidate {} ({} {}/{} {} gears, {} kW installed) at {} kWh/h{}; {} candidates simulated ({} lanes, {:.1} % of the space) in {} iterations, {pso_s:.1} s",
        params.seed,
        best.id,
        best.topology,
        best.machine_front,
        best.machine_rear,
        best.gears,
        best.installed_power_kw(),
        fmt_cost(r.best_cost),
        if r.best_cost >= INFEASIBLE_PENALTY { " (infeasible)" } else { "" },
        r.evaluations,
        lanes_run,
        100.0 * r.evaluations as f64 / all.len() as f64,
        r.iterations_run
    );
    Ok(pso_s)
}

/// The exhaustive sweep of the same space, then the swarm for seeds
/// 1..=`n_seeds` on its results, as a Markdown table and a closing line.
fn compare_seeds(
    a: &OptimizeArgs,
    study: &Study,
    backend: &Backend,
    params: &PsoParams,
    n_seeds: u64,
    pso_s: f64,
) -> Result<String> {
    let all = &study.inputs.candidates;
    let n_cycles = study.prepared.cycles.len();
    let job = study.inputs.job(all, &study.prepared);
    let size = job.run_size(&(0..job.n_lanes()).collect::<Vec<_>>());
    super::estimate::guard("optimize --compare-seeds", size, a.allow_large)?;
    let t1 = Instant::now();
    let costs = simulate_costs(study, backend, all)?;
    let sweep_s = t1.elapsed().as_secs_f64();
    let mut order: Vec<usize> = (0..all.len()).collect();
    order.sort_by(|&i, &j| costs[i].total_cmp(&costs[j]).then(i.cmp(&j)));
    let rank_of = |i: usize| order.iter().position(|&k| k == i).unwrap_or(0) + 1;
    let optimum = costs[order[0]];
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Exhaustive sweep: {} candidates ({} lanes) in {sweep_s:.1} s; optimum candidate {} at {} kWh/h.\n",
        all.len(),
        all.len() * n_cycles,
        all[order[0]].id,
        fmt_cost(optimum)
    );
    let _ = writeln!(
        md,
        "| seed | best found | rank | gap to the optimum | candidates simulated | share of the space | iterations |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    let (mut found, mut gaps, mut evals) = (0, Vec::new(), Vec::new());
    for seed in 1..=n_seeds {
        let p = PsoParams {
            seed,
            ..params.clone()
        };
        let s = run_pso(all, &p, |ids| Ok(ids.iter().map(|&i| costs[i]).collect()))?;
        let rank = rank_of(s.best);
        let gap = (s.best_cost - optimum) / optimum;
        found += usize::from(rank == 1);
        gaps.push(gap);
        evals.push(s.evaluations);
        let _ = writeln!(
            md,
            "| {seed} | {} | {rank} | {:.3} % | {} | {:.1} % | {} |",
            all[s.best].id,
            100.0 * gap,
            s.evaluations,
            100.0 * s.evaluations as f64 / all.len() as f64,
            s.iterations_run
        );
    }
    gaps.sort_by(f64::total_cmp);
    evals.sort_unstable();
    let median_evals = evals[evals.len() / 2];
    let _ = writeln!(
        md,
        "\nThe optimum was found in {found} of {n_seeds} seeds; gap median {:.3} %, max {:.3} %; candidates simulated median {median_evals} ({:.1} % of the space). \
         One swarm (seed {}) with real simulations took {pso_s:.1} s against {sweep_s:.1} s for the exhaustive sweep (ratio {:.2}), on {}.",
        100.0 * gaps[gaps.len() / 2],
        100.0 * gaps[gaps.len() - 1],
        100.0 * median_evals as f64 / all.len() as f64,
        params.seed,
        pso_s / sweep_s.max(1e-9),
        backend.describe()
    );
    Ok(md)
}

fn fmt_cost(c: f64) -> String {
    if c >= INFEASIBLE_PENALTY {
        format!("{:.3}", c - INFEASIBLE_PENALTY)
    } else {
        format!("{c:.3}")
    }
}
