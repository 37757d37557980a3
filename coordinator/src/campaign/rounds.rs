//! What work exists: the bootstrap batch (before any encoder), then the
//! adaptive rounds, each drawn once the previous one is fully counted, from
//! a GMM refitted on every success so far.

use actaim_sampler::{VisibleSurface, random_action, refit, round_batch};
use glam::Vec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Campaign, stable_task_hash};
use crate::error::{Error, Result};
use crate::records::{
    ActionRecord, ActionState, BOOTSTRAP_ROUND, MAX_ACTIONS_PER_TASK_ROUND, MAX_TASKS, action_id,
};
use crate::store::Changes;

impl Campaign {
    fn new_action(
        &mut self,
        task: usize,
        round: u32,
        index: usize,
        values: [f32; 10],
        from_gmm: bool,
        c: &mut Changes,
    ) -> Result<u64> {
        if task > MAX_TASKS || index >= MAX_ACTIONS_PER_TASK_ROUND as usize {
            return Err(Error::FailedPrecondition(format!(
                "action {index} of task {task}: beyond the id space \
                 ({MAX_TASKS} tasks, {MAX_ACTIONS_PER_TASK_ROUND} actions per round)"
            )));
        }
        let id = action_id(task, round, index as u32);
        if self.actions.contains_key(&id) {
            return Err(Error::Store(format!("action id {id} made twice")));
        }
        self.counters.next_action += 1;
        let record = ActionRecord {
            id,
            task,
            round,
            values,
            from_gmm,
            state: ActionState::Pending,
        };
        c.action(id, &record)?;
        self.actions.insert(id, record);
        self.tasks[task].actions.push(id);
        let rt = &mut self.runtime[task];
        rt.pending.insert(id);
        *rt.open_by_round.entry(round).or_insert(0) += 1;
        Ok(id)
    }

    fn surface(&self, task: usize) -> Result<VisibleSurface> {
        let (points, eye) = self.tasks[task]
            .observation
            .clone()
            .ok_or_else(|| Error::FailedPrecondition("task has no observation yet".into()))?;
        VisibleSurface::new(
            points.into_iter().map(Vec3::from).collect(),
            Vec3::from(eye),
        )
        .map_err(|e| Error::InvalidArgument(e.to_string()))
    }

    /// Makes more work for `task` if its schedule allows; true if it did.
    /// The new actions and the task go into `c` with the counters.
    pub(super) fn generate(&mut self, task: usize, c: &mut Changes) -> Result<bool> {
        let made = if self.phase_bootstrap() {
            self.generate_bootstrap(task, c)?
        } else {
            self.generate_round(task, c)?
        };
        if made {
            c.task(task, &self.tasks[task])?;
            c.meta("counters", &self.counters)?;
        }
        Ok(made)
    }

    fn generate_bootstrap(&mut self, task: usize, c: &mut Changes) -> Result<bool> {
        if self.tasks[task].bootstrap_generated || self.config.bootstrap_actions_per_task == 0 {
            return Ok(false);
        }
        let seed = stable_task_hash(&self.tasks[task].key.id());
        let surface = self.surface(task)?;
        let mut rng = ChaCha8Rng::seed_from_u64(actaim_sampler::schedule::round_seed(
            self.config.seed,
            seed,
            BOOTSTRAP_ROUND,
        ));
        for i in 0..self.config.bootstrap_actions_per_task as usize {
            let a = random_action(surface.points(), surface.eye(), &mut rng)
                .ok_or_else(|| Error::FailedPrecondition("task has no visible points".into()))?;
            self.new_action(task, BOOTSTRAP_ROUND, i, a, false, c)?;
        }
        self.tasks[task].bootstrap_generated = true;
        Ok(true)
    }

    fn generate_round(&mut self, task: usize, c: &mut Changes) -> Result<bool> {
        let Some(inputs) = self.round_inputs(task)? else {
            return Ok(false);
        };
        let planned = inputs.plan()?;
        self.install_round(planned, c)
    }

    /// What planning `task`'s next round needs, if that round may start
    /// now (every action of the current one counted) and is not being
    /// planned already.
    fn round_inputs(&self, task: usize) -> Result<Option<RoundInputs>> {
        if self.phase_bootstrap() || self.runtime[task].planning {
            return Ok(None);
        }
        let t = &self.tasks[task];
        let next = match t.round {
            None => 0,
            Some(r) => {
                if self.runtime[task].open_in(r) > 0 || r + 1 >= self.config.rounds {
                    return Ok(None);
                }
                r + 1
            }
        };
        if t.observation.is_none() {
            return Ok(None);
        }
        Ok(Some(RoundInputs {
            task,
            round: next,
            sampler: self.config.sampler.clone(),
            dof: t.key.dof as usize,
            seed: stable_task_hash(&t.key.id()),
            successes: t.successes.clone(),
            surface: self.surface(task)?,
        }))
    }

    /// Rounds that may start now, marked as being planned: plan them off
    /// the lock ([`RoundInputs::plan`]) and hand them back with
    /// [`Campaign::install_planned`]. Leases skip a task while it is planned.
    pub fn rounds_to_plan(&mut self) -> Result<Vec<RoundInputs>> {
        let mut out = Vec::new();
        for task in std::mem::take(&mut self.round_may_start) {
            if let Some(inputs) = self.round_inputs(task)? {
                self.runtime[task].planning = true;
                out.push(inputs);
            }
        }
        Ok(out)
    }

    /// Installs rounds planned off the lock.
    pub fn install_planned(&mut self, planned: Vec<Result<PlannedRound>>) -> Result<()> {
        let mut c = Changes::default();
        let mut first_error = None;
        for p in planned {
            match p {
                Ok(p) => {
                    self.runtime[p.task].planning = false;
                    if self.install_round(p, &mut c)? {
                        c.meta("counters", &self.counters)?;
                    }
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        self.store.submit(c)?;
        match first_error {
            // The task stays marked: planning it again would fail the same way.
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Adds a planned round's actions; false if the task moved on meanwhile.
    fn install_round(&mut self, p: PlannedRound, c: &mut Changes) -> Result<bool> {
        let expected = self.tasks[p.task].round.map_or(0, |r| r + 1);
        if p.round != expected {
            return Ok(false);
        }
        if let Some(g) = p.gmm {
            self.tasks[p.task].gmm = Some(g);
        }
        for (i, (action, from_gmm)) in p.actions.into_iter().enumerate() {
            self.new_action(p.task, p.round, i, action, from_gmm, c)?;
        }
        self.tasks[p.task].round = Some(p.round);
        c.task(p.task, &self.tasks[p.task])?;
        Ok(true)
    }
}

/// A snapshot of what one task's next round is drawn from.
#[derive(Clone, Debug)]
pub struct RoundInputs {
    task: usize,
    round: u32,
    sampler: actaim_sampler::SamplerConfig,
    dof: usize,
    seed: u64,
    successes: Vec<[f32; 10]>,
    surface: VisibleSurface,
}

/// A round drawn from its [`RoundInputs`].
#[derive(Clone, Debug)]
pub struct PlannedRound {
    task: usize,
    round: u32,
    gmm: Option<serde_json::Value>,
    actions: Vec<([f32; 10], bool)>,
}

impl RoundInputs {
    /// Refits the GMM on every success so far and draws the round: pure and
    /// deterministic, the heavy part of a round (milliseconds), so it runs
    /// without the campaign's lock.
    pub fn plan(self) -> Result<PlannedRound> {
        let gmm = if self.round == 0 {
            None
        } else {
            refit(
                &self.sampler,
                self.dof,
                self.seed,
                self.round,
                &self.successes,
            )
            .map_err(|e| Error::Store(format!("GMM refit: {e}")))?
        };
        let batch = round_batch(
            &self.sampler,
            &self.surface,
            self.seed,
            self.round,
            gmm.as_ref(),
        )
        .map_err(|e| Error::Store(format!("round batch: {e}")))?;
        Ok(PlannedRound {
            task: self.task,
            round: self.round,
            gmm: gmm.as_ref().map(serde_json::to_value).transpose()?,
            actions: batch
                .into_iter()
                .map(|p| {
                    let from_gmm = matches!(p.origin, actaim_sampler::Origin::Gmm { .. });
                    (p.action, from_gmm)
                })
                .collect(),
        })
    }
}
