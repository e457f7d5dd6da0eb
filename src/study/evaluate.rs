//! Lanes in memory, for a caller that wants numbers rather than files: any
//! list of candidates (from the space or made up) evaluated on a chosen
//! backend, each with its metrics per cycle, feasibility and reference-mix
//! figures; and the whole sweep of the config as the `report::Table` a run
//! writes, without writing it.

use super::{Progress, RunSettings, Study};
use crate::error::{Error, Result};
use crate::gpu::BackendChoice;
use crate::model::metrics::LaneMetrics;
use crate::report::{feasibility, mix, Feasibility, MixMetrics, Table};
use crate::space::Candidate;
use crate::sweep::run::{select, Backend};

/// One candidate over the study's cycles.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub candidate: Candidate,
    /// In the order of the study's cycles.
    pub per_cycle: Vec<LaneMetrics>,
    /// Every cycle completed within the full-throttle and stall thresholds.
    pub feasible: bool,
    /// Why not, "; "-joined; empty when feasible.
    pub infeasible_reason: String,
    /// The reference mix (time-share weighted) of the cycles.
    pub mix: MixMetrics,
}

impl Study {
    /// The backend `choice` gives for runs of `candidates` over the study's
    /// cycles (`auto` may calibrate on them), its decision noted; the config's
    /// `[gpu]` sizes the dispatches.
    pub fn backend(
        &self,
        choice: BackendChoice,
        adapter: Option<&str>,
        candidates: &[Candidate],
        progress: &dyn Progress,
    ) -> Result<Backend> {
        let job = self.inputs.job(candidates, &self.prepared);
        let sel = select(choice, adapter, &self.inputs.config.gpu, &job)?;
        if let Some(n) = &sel.notice {
            progress.note(n);
        }
        Ok(sel.backend)
    }

    /// Runs every candidate over every cycle of the study on `backend` and
    /// returns them in the order given. Each candidate is checked first
    /// (`Candidate::validate`), so one that is not of the enumerated space
    /// runs as it is or is refused naming its field. A GPU that fails part
    /// way leaves the rest to the CPU, with a note, where the backend's
    /// `OnGpuFailure` and the cause allow (`Backend::run`); else the error.
    pub fn evaluate(
        &self,
        candidates: &[Candidate],
        backend: &Backend,
        progress: &dyn Progress,
    ) -> Result<Vec<Evaluation>> {
        for c in candidates {
            c.validate()?;
        }
        let job = self.inputs.job(candidates, &self.prepared);
        let lanes: Vec<usize> = (0..job.n_lanes()).collect();
        let out = backend.run(&job, &lanes, &|n| progress.advance(n))?;
        if let Some(e) = &out.gpu_error {
            progress.note(&format!(
                "the GPU failed ({e}); {} lanes were finished on the CPU",
                out.finished_on_cpu
            ));
        }
        let cycles = self.inputs.cycle_infos();
        let sim = &self.inputs.config.sim;
        let feas = Feasibility::from_sim(sim);
        let per_candidate = out.metrics.chunks(cycles.len().max(1));
        Ok(candidates
            .iter()
            .zip(per_candidate)
            .map(|(c, m)| {
                let (feasible, infeasible_reason) = feasibility(m, &cycles, &feas);
                Evaluation {
                    candidate: *c,
                    per_cycle: m.to_vec(),
                    feasible,
                    infeasible_reason,
                    mix: mix(m, &cycles, sim.battery_kwh),
                }
            })
            .collect())
    }

    /// The whole sweep of the config on `backend` as the table a run writes
    /// (the same rows, ranks and best designs), with no file written.
    pub fn table(&self, backend: BackendChoice, progress: &dyn Progress) -> Result<Table> {
        let outcome = self
            .plan(RunSettings::in_memory(backend), progress)?
            .run(progress)?;
        outcome
            .table
            .ok_or_else(|| Error::run("sweep", "a run in memory builds its table"))
    }
}

/// One candidate's lane on one cycle with its trace (`simulate`).
pub struct Traced {
    pub candidate: Candidate,
    pub metrics: LaneMetrics,
    pub trace: crate::model::lane::Trace,
    /// Drive units of the candidate's drivetrain (the trace's `_uN` columns).
    pub n_units: usize,
}

impl Study {
    /// The index of the study's cycle `name`; refused naming `what` (the
    /// caller's name of the setting) and the cycles there are.
    pub fn cycle_index(&self, what: &str, name: &str) -> Result<usize> {
        let cycles = &self.prepared.cycles;
        cycles.iter().position(|c| c.name == name).ok_or_else(|| {
            let names: Vec<_> = cycles.iter().map(|c| c.name.as_str()).collect();
            Error::run(
                what,
                format!("value '{name}': no such cycle (have {})", names.join(", ")),
            )
        })
    }

    /// The candidate with the id of the design-space row it equals (its own
    /// id otherwise).
    pub fn with_space_id(&self, c: Candidate) -> Candidate {
        let key = |mut d: Candidate| {
            d.id = usize::MAX;
            d
        };
        let k = key(c);
        self.inputs
            .candidates
            .iter()
            .find(|d| key(**d) == k)
            .copied()
            .unwrap_or(c)
    }

    /// Runs `candidate` on the study's cycle `cycle` on the CPU reference,
    /// recording a step every `every_s` seconds (rounded to whole steps).
    pub fn trace(&self, candidate: &Candidate, cycle: usize, every_s: f64) -> Result<Traced> {
        if !(every_s.is_finite() && every_s > 0.0 && every_s <= 3600.0) {
            return Err(Error::run(
                "every_s",
                format!("value '{every_s}': must be > 0 s (at most 3600)"),
            ));
        }
        candidate.validate()?;
        let cands = [*candidate];
        let job = self.inputs.job(&cands, &self.prepared);
        let train = candidate.drivetrain(job.lib, &job.vehicle);
        let every = ((every_s / job.sim.dt_s).round() as usize).max(1);
        let mut trace = crate::model::lane::Trace::new(every);
        let metrics = crate::model::lane::simulate(
            &train,
            &job.cycles[cycle],
            &job.vehicle,
            job.lib,
            &job.sim,
            &mut trace,
        );
        Ok(Traced {
            candidate: *candidate,
            metrics,
            trace,
            n_units: train.n_units,
        })
    }
}

impl Study {
    /// `candidates` (in any order, ids their own) evaluated on `backend` as
    /// the rows of a result table: feasibility, the mix, and Pareto rank and
    /// crowding among themselves on the config's objectives (rows by id).
    /// A caller that evaluates batch after batch keeps the backend
    /// ([`Study::backend`]) rather than choosing it again each time.
    pub fn evaluate_table(
        &self,
        candidates: &[Candidate],
        backend: &Backend,
        progress: &dyn Progress,
    ) -> Result<Table> {
        progress.start(candidates.len() * self.prepared.cycles.len(), 0, 0.0);
        let evals = self.evaluate(candidates, backend, progress)?;
        progress.finish();
        let results = evals
            .into_iter()
            .map(|e| crate::report::CandidateResult {
                candidate: e.candidate,
                speed_factor: 1.0,
                per_cycle: e.per_cycle,
            })
            .collect();
        let config = &self.inputs.config;
        crate::report::build_table_with(
            results,
            &self.inputs.cycle_infos(),
            &config.sim,
            &config.objectives.list(),
        )
    }
}
