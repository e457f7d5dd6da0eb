//! A run planned: the candidates of the shard asked for, and every refusal
//! that can be made before a lane runs (objectives that are not columns,
//! speed factors with shards, operation names a checkpoint cannot store, the
//! size guard, an output folder that cannot be used), made in that order.

use super::{Progress, RunSettings, Study};
use crate::batch::LaneBatch;
use crate::error::{During, Error, Result};
use crate::manifest::InputsId;
use crate::outset::OutSet;
use crate::shard::Shard;
use crate::space::Candidate;
use crate::sweep::Prepared;

/// What a run will do, ready to [`run`](Plan::run).
pub struct Plan<'s> {
    pub study: &'s Study,
    pub settings: RunSettings,
    /// The shard run ([`Shard::WHOLE`] without one).
    pub shard: Shard,
    /// Ids (in the design space) of the candidates run, ascending.
    pub ids: Vec<usize>,
    pub candidates: Vec<Candidate>,
    /// The cycles at every speed factor, with the PTO drive sized over them.
    pub prepared: Prepared,
    /// "engine map (hybrid designs): …" where hybrids run into a folder.
    pub engine_line: Option<String>,
    pub(super) started_utc: String,
    /// The output folder, locked (a run that writes files).
    pub(super) set: Option<OutSet>,
    pub(super) inputs_id: Option<InputsId>,
}

impl Study {
    /// Plans a run of this study as `settings` ask; `progress` gets the notes
    /// (output folder notices, the run's size).
    pub fn plan(&self, settings: RunSettings, progress: &dyn Progress) -> Result<Plan<'_>> {
        settings.validate()?;
        let started_utc = crate::manifest::utc_now();
        self.refuse_unrankable(&settings)?;
        let prepared = self.inputs.prepare_speed_factors();
        if settings.out.is_some() {
            refuse_unstorable_names(&prepared)?;
        }
        let shard = settings.shard.unwrap_or(Shard::WHOLE);
        let ids = shard.ids(self.inputs.candidates.len());
        let candidates = ids.iter().map(|&i| self.inputs.candidates[i]).collect();
        let mut plan = Plan {
            study: self,
            settings,
            shard,
            ids,
            candidates,
            prepared,
            engine_line: None,
            started_utc,
            set: None,
            inputs_id: None,
        };
        let job = plan.job();
        let size = job.run_size(&(0..job.n_lanes()).collect::<Vec<_>>());
        if let Some(l) = crate::sweep::run::size_guard("sweep", size, plan.settings.allow_large)? {
            progress.note(&l);
        }
        plan.open_outputs(progress)?;
        plan.note_size(progress);
        Ok(plan)
    }

    /// Speed factors with shards, and objectives that are not columns of
    /// this sweep, are refused before any lane runs.
    fn refuse_unrankable(&self, settings: &RunSettings) -> Result<()> {
        let config = &self.inputs.config;
        let factors = &config.space.speed_factors;
        let speeds = *factors != [1.0];
        if speeds && settings.shard.is_some() {
            return Err(Error::run(
                format!("[space] speed_factors {factors:?}"),
                "shards and merge do not carry speed factors yet; run the sweep unsharded (or \
                 one config per factor)",
            ));
        }
        let hybrids = self.has_hybrids();
        crate::objectives::resolve(
            &config.objectives.list(),
            &crate::report::header_for(&self.inputs.cycle_infos(), hybrids, speeds),
            &self.config_name(),
        )?;
        Ok(())
    }

    /// Some candidate of the space is a hybrid.
    pub fn has_hybrids(&self) -> bool {
        self.inputs
            .candidates
            .iter()
            .any(|c| c.topology.is_hybrid())
    }
}

/// Operation names are keys of the checkpoint and shard files.
fn refuse_unstorable_names(prepared: &Prepared) -> Result<()> {
    match prepared
        .cycles
        .iter()
        .find(|c| c.name.contains([',', '"', '\n', '\r']))
    {
        Some(c) => Err(Error::run(
            format!("cycle '{}'", c.name),
            "an operation name with a comma, quote or line break cannot be stored in the \
             checkpoint and shard files; rename the operation in its sidecar",
        )),
        None => Ok(()),
    }
}

/// Rough bytes the outputs (and the checkpoint) take.
fn estimate_bytes(candidates: usize, cycles: usize, sharded: bool) -> u64 {
    let lanes = (candidates * cycles) as u64;
    let checkpoint = lanes * 450;
    let results = if sharded {
        lanes * 450
    } else {
        (candidates as u64 * (400 + cycles as u64 * 560)) * 13 / 10
    };
    checkpoint + results + 200_000
}

impl Plan<'_> {
    /// The lanes of the plan: its candidates over its prepared cycles.
    pub fn job(&self) -> LaneBatch<'_> {
        self.study.inputs.job(&self.candidates, &self.prepared)
    }

    /// A shard run writing into a folder leaves lanes.csv for `merge`, not tables.
    pub fn writes_shard(&self) -> bool {
        self.settings.shard.is_some() && self.settings.out.is_some()
    }

    /// Opens and locks the output folder (checked before simulating) and
    /// hashes the inputs for the checkpoint and the manifest.
    fn open_outputs(&mut self, progress: &dyn Progress) -> Result<()> {
        let Some(out) = &self.settings.out else {
            return Ok(());
        };
        let bytes = estimate_bytes(
            self.candidates.len(),
            self.prepared.cycles.len(),
            self.settings.shard.is_some(),
        );
        let set = OutSet::open(&out.dir, bytes, out.force)
            .during(|| "checking the output folder before simulating".into())?;
        for n in &set.notices {
            progress.note(n);
        }
        self.set = Some(set);
        let id = self.study.inputs.id(&self.study.sources)?;
        // the built-in engine map under a --maps folder without one is said, not silent
        if self.study.has_hybrids() {
            let line = format!("engine map (hybrid designs): {}", id.engine_map);
            progress.note(&line);
            self.engine_line = Some(line);
        }
        self.inputs_id = Some(id);
        Ok(())
    }

    /// "shard 1/4: 3 candidates × 5 cycles = 15 lanes, about … lane-steps at
    /// dt = … s; PTO: …", and the limits the cycles' sidecars relaxed.
    fn note_size(&self, progress: &dyn Progress) {
        let job = self.job();
        let lanes: Vec<usize> = (0..job.n_lanes()).collect();
        progress.note(&format!(
            "{}{} candidates × {} cycles = {} lanes, about {:.2e} lane-steps at dt = {} s; PTO: {} {:.1} kW",
            self.settings
                .shard
                .map(|s| format!("shard {s}: "))
                .unwrap_or_default(),
            job.candidates.len(),
            job.cycles.len(),
            lanes.len(),
            job.estimated_lane_steps(&lanes),
            job.sim.dt_s,
            self.prepared.pto_machine,
            self.prepared.pto_rated_kw
        ));
        for l in &self.study.inputs.relaxed_limits {
            progress.note(&format!("limit relaxed: {l}"));
        }
    }
}
