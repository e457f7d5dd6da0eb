//! Runs lanes on a backend (a `batch::LaneBatch`): the loaded inputs of a run
//! (`Inputs` from `Sources`), the cycles prepared for the lanes (`prepare`),
//! the CPU backend, the backend choice and its estimates (`run`), throughput
//! (`bench`).

pub mod bench;
pub mod prepare;
pub mod run;

use crate::batch::LaneBatch;
use crate::manifest::InputsId;
use crate::maps::Library;
use crate::model::lane::{simulate, PreparedCycle, Vehicle};
use crate::model::metrics::LaneMetrics;
use crate::space::Candidate;
use rayon::prelude::*;

/// The sweep's side of a batch: its size as the guard and the estimate count
/// it, and the CPU backend.
impl LaneBatch<'_> {
    /// What the lanes will do, as the size guard and the time estimate count
    /// it: steps following the target speeds (each speed factor's cycle
    /// scaled), capped at the lane's time limit, weighted by the cost of its
    /// step (hybrids, iterative tire models), and the same if every lane ran
    /// to its time limit.
    pub fn run_size(&self, lanes: &[usize]) -> run::RunSize {
        let per_cycle: Vec<(f64, f64, f64)> = self
            .cycles
            .iter()
            .enumerate()
            .map(|(y, c)| {
                let limit = c.time_limit_s / self.sim.dt_s;
                (
                    self.estimated_steps(y).min(limit),
                    limit,
                    run::tire_step_cost(&c.tire),
                )
            })
            .collect();
        let mut size = run::RunSize::default();
        for &l in lanes {
            let (ci, yi) = self.lane(l);
            let (steps, limit, tire) = per_cycle[yi];
            let cost = run::topology_step_cost(self.candidates[ci].topology) + tire - 1.0;
            size.lane_steps += steps;
            size.work += steps * cost;
            size.bound += limit * cost;
        }
        size
    }

    /// Runs one lane on the CPU.
    pub fn run_lane_cpu(&self, l: usize) -> LaneMetrics {
        let (ci, yi) = self.lane(l);
        let train = self.candidates[ci].drivetrain(self.lib, &self.vehicle);
        simulate(
            &train,
            &self.cycles[yi],
            &self.vehicle,
            self.lib,
            &self.sim,
            &mut (),
        )
    }

    /// Runs the given lanes on the CPU with rayon; each lane is one sequential
    /// loop, so results are bit-identical whatever the thread count.
    /// `progress` is called with the number of lanes just finished.
    pub fn run_cpu(&self, lanes: &[usize], progress: &(dyn Fn(usize) + Sync)) -> Vec<LaneMetrics> {
        lanes
            .par_iter()
            .with_max_len(1)
            .map(|&l| {
                let m = self.run_lane_cpu(l);
                progress(1);
                m
            })
            .collect()
    }
}

/// The loaded inputs of a run: config, cycles' demand, maps, and what is
/// derived from them once (candidates, prepared cycles, the PTO choice).
pub struct Inputs {
    pub config: crate::config::Config,
    pub demands: Vec<crate::cycle::Demand>,
    pub lib: Library,
    pub candidates: Vec<Candidate>,
    /// Plausibility limits the cycles' sidecars relaxed ("file: limit"), for the summary.
    pub relaxed_limits: Vec<String>,
}

/// Where a run's inputs come from; `None` takes the embedded defaults.
#[derive(Debug, Clone, Default)]
pub struct Sources {
    pub config: Option<std::path::PathBuf>,
    pub cycles: Vec<std::path::PathBuf>,
    pub maps: Option<std::path::PathBuf>,
    /// Overrides the config's `sim.dt_s` (validated with it).
    pub dt_s: Option<f64>,
    /// Overrides `[sim.tire]`: this model on every cycle.
    pub tire_model: Option<crate::params::TireModelKind>,
    /// Turns `[sim.slip_control]` on.
    pub slip_control: bool,
    /// Override the config's `[gpu]` (validated with it).
    pub steps_per_dispatch: Option<u32>,
    pub workgroup_size: Option<u32>,
}

impl Inputs {
    pub fn load(src: &Sources) -> crate::Result<Self> {
        let mut config = match &src.config {
            Some(p) => crate::config::Config::from_file(p)?,
            None => crate::config::Config::default(),
        };
        if let Some(dt) = src.dt_s {
            config.sim.dt_s = dt;
        }
        if let Some(m) = src.tire_model {
            config.sim.tire.model = m;
            config.sim.tire.cycles.clear();
        }
        config.sim.slip_control.enabled |= src.slip_control;
        if let Some(s) = src.steps_per_dispatch {
            config.gpu.steps_per_dispatch = s;
        }
        if let Some(w) = src.workgroup_size {
            config.gpu.workgroup_size = w;
        }
        config.validate()?;
        let pp = &config.preprocess;
        let mut relaxed_limits = Vec::new();
        let demands = if src.cycles.is_empty() {
            crate::cycle::reference_demands(&config.tractor, &config.sim, pp)?
        } else {
            src.cycles
                .iter()
                .map(|p| {
                    let rec = crate::cycle::load(p)?;
                    for l in rec.relaxed_limits() {
                        relaxed_limits.push(format!("{}: {l}", p.display()));
                    }
                    crate::cycle::preprocess(&rec, &config.tractor, &config.sim, pp)
                })
                .collect::<crate::Result<Vec<_>>>()?
        };
        crate::cycle::validate_mix(&demands)?;
        check_cycle_keys(src, &config, &demands)?;
        let lib = match &src.maps {
            Some(d) => Library::load_dir(d)?,
            None => Library::embedded()?,
        };
        // `validate` bounded the count; an empty space would overwrite
        // earlier results with empty tables.
        let candidates = crate::space::enumerate_with(&config.space, &config.hybrid);
        if candidates.is_empty() {
            return Err(crate::Error::Config {
                source_name: "config".into(),
                field: "space".into(),
                value: "0 candidates".into(),
                reason: "the design space has no candidate".into(),
            });
        }
        Ok(Self {
            config,
            demands,
            lib,
            candidates,
            relaxed_limits,
        })
    }

    /// The inputs' identity: hashes of the effective config (as written to
    /// `config.toml`), the space, each cycle and map.
    pub fn id(&self, src: &Sources) -> crate::Result<InputsId> {
        let inputs = self;
        let config_text = inputs.config.to_toml_string();
        let space_text = toml::to_string(&inputs.config.space).expect("space serializes");
        let mut cycles = Vec::new();
        for (i, d) in inputs.demands.iter().enumerate() {
            let (csv, sidecar, source) = if src.cycles.is_empty() {
                let (name, csv, toml) = crate::cycle::reference::REFERENCE_FILES[i];
                (
                    csv.as_bytes().to_vec(),
                    toml.as_bytes().to_vec(),
                    format!("embedded reference {name}"),
                )
            } else {
                let p = &src.cycles[i];
                let s = crate::cycle::recording::sidecar_path(p);
                (
                    std::fs::read(p).map_err(|e| crate::Error::io(p, e))?,
                    std::fs::read(&s).map_err(|e| crate::Error::io(&s, e))?,
                    p.display().to_string(),
                )
            };
            cycles.push(crate::manifest::CycleId {
                name: d.name.clone(),
                time_share: d.time_share,
                width_m: d.width_m,
                csv_sha256: crate::hash::sha256_hex(&csv),
                sidecar_sha256: crate::hash::sha256_hex(&sidecar),
                demand_sha256: crate::manifest::demand_sha256(d),
                source,
            });
        }
        let (maps, engine_map) = crate::manifest::maps_id(src.maps.as_deref())?;
        Ok(InputsId {
            config_sha256: crate::hash::sha256_hex(config_text.as_bytes()),
            space_sha256: crate::hash::sha256_hex(space_text.as_bytes()),
            dt_s: inputs.config.sim.dt_s,
            candidates: inputs.candidates.len(),
            cycles,
            maps,
            engine_map,
        })
    }

    /// The PTO drive every lane uses and the cycles prepared for the lane loop.
    pub fn prepare(&self) -> Prepared {
        let (pto_machine, pto_rated_kw, pto) = prepare::choose_pto(&self.lib, &self.demands);
        let cycles = self
            .demands
            .iter()
            .map(|d| prepare::prepared_cycle(d, &pto, &self.config.sim))
            .collect();
        Prepared {
            pto_machine,
            pto_rated_kw,
            pto_mean_efficiency: prepare::pto_mean_efficiency(&pto, &self.demands),
            cycles,
        }
    }

    /// The cycles at every `[space] speed_factors` (factor-major: cycle
    /// f·n + i is cycle i at factor f; `cycle::scale_demand`), with the PTO
    /// drive sized over all of them. The space's factors [1] give `prepare()`.
    pub fn prepare_speed_factors(&self) -> Prepared {
        let space = &self.config.space;
        if space.speed_factors == [1.0] {
            return self.prepare();
        }
        let v_min = self.config.sim.v_min_mps;
        let scaled: Vec<crate::cycle::Demand> = space
            .speed_factors
            .iter()
            .flat_map(|&f| {
                self.demands.iter().map(move |d| {
                    let r = space.draft_c_over_a.get(&d.name).copied().unwrap_or(0.0);
                    crate::cycle::scale_demand(d, f, r, v_min)
                })
            })
            .collect();
        let (pto_machine, pto_rated_kw, pto) = prepare::choose_pto(&self.lib, &scaled);
        Prepared {
            pto_machine,
            pto_rated_kw,
            pto_mean_efficiency: prepare::pto_mean_efficiency(&pto, &scaled),
            // "tillage@0.8": lane keys (checkpoints) stay unique per factor
            cycles: scaled
                .iter()
                .enumerate()
                .map(|(k, d)| {
                    let mut c = prepare::prepared_cycle(d, &pto, &self.config.sim);
                    let f = space.speed_factors[k / self.demands.len()];
                    c.name = format!("{}@{f}", c.name);
                    c
                })
                .collect(),
        }
    }

    /// A job over `candidates` (a subset or all of `self.candidates`).
    pub fn job<'a>(&'a self, candidates: &'a [Candidate], prepared: &'a Prepared) -> LaneBatch<'a> {
        LaneBatch {
            candidates,
            cycles: &prepared.cycles,
            lib: &self.lib,
            vehicle: Vehicle::new(&self.config.tractor, &self.config.sim)
                .with_hybrid(&self.config.hybrid),
            sim: self.config.sim.clone(),
        }
    }

    pub fn cycle_infos(&self) -> Vec<crate::report::CycleInfo> {
        self.demands
            .iter()
            .map(crate::report::CycleInfo::from_demand)
            .collect()
    }
}

/// Keys of `[sim.tire.cycles]` and `[space.draft_c_over_a]` name a cycle of
/// the run (a misspelt one would silently leave its cycle on the defaults);
/// the default draft entry may stay when its operation is not run.
fn check_cycle_keys(
    src: &Sources,
    config: &crate::config::Config,
    demands: &[crate::cycle::Demand],
) -> crate::Result<()> {
    let names: Vec<String> = demands.iter().map(|d| d.name.clone()).collect();
    let default_draft = crate::space::SpaceConfig::default().draft_c_over_a;
    let tire = config
        .sim
        .tire
        .cycles
        .keys()
        .map(|k| ("sim.tire.cycles", k));
    let draft = config
        .space
        .draft_c_over_a
        .iter()
        .filter(|(k, v)| default_draft.get(*k) != Some(v))
        .map(|(k, _)| ("space.draft_c_over_a", k));
    for (table, name) in tire.chain(draft) {
        if names.contains(name) {
            continue;
        }
        let near = crate::tomlerr::nearest(name, &names);
        let hint = if near.is_empty() {
            String::new()
        } else {
            format!("did you mean `{}`? ", near.join("` or `"))
        };
        return Err(crate::Error::Config {
            source_name: src
                .config
                .as_ref()
                .map_or("config".into(), |p| p.display().to_string()),
            field: format!("{table}.{name}"),
            value: name.clone(),
            reason: format!(
                "no cycle of that name; {hint}(cycles: {})",
                names.join(", ")
            ),
        });
    }
    Ok(())
}

/// Cycles prepared with the chosen PTO drive.
pub struct Prepared {
    pub pto_machine: crate::maps::MachineType,
    pub pto_rated_kw: f64,
    /// PTO shaft energy over PTO battery energy over all cycles.
    pub pto_mean_efficiency: f64,
    pub cycles: Vec<PreparedCycle>,
}

/// Groups lane results (in lane order over all of `job.candidates`) per candidate.
pub fn collect_results(
    job: &LaneBatch,
    metrics: Vec<LaneMetrics>,
) -> Vec<crate::report::CandidateResult> {
    collect_factor_results(job, metrics, &[1.0])
}

/// As `collect_results` for a job over `prepare_speed_factors()` cycles: one
/// result per candidate × factor, each with the base cycles' metrics.
pub fn collect_factor_results(
    job: &LaneBatch,
    metrics: Vec<LaneMetrics>,
    factors: &[f64],
) -> Vec<crate::report::CandidateResult> {
    let nc = job.cycles.len() / factors.len().max(1);
    let mut it = metrics.into_iter();
    job.candidates
        .iter()
        .flat_map(|c| {
            factors
                .iter()
                .map(|&f| crate::report::CandidateResult {
                    candidate: *c,
                    speed_factor: f,
                    per_cycle: it.by_ref().take(nc).collect(),
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Every k-th candidate so that `n` are taken (the bench's documented workload).
pub fn spread_candidates(all: &[Candidate], n: usize) -> Vec<Candidate> {
    if n >= all.len() {
        return all.to_vec();
    }
    (0..n).map(|i| all[i * all.len() / n]).collect()
}
