//! The campaign's state machine: tasks and their adaptive rounds, leases
//! with deadlines, results counted exactly once, committed shards, encoders.
//! Every method is one atomic step: it changes the in-memory state and
//! writes the change to the store before returning.

use std::collections::BTreeMap;
use std::path::Path;

use actaim_sampler::{Gmm, VisibleSurface, random_action, refit, round_batch};
use glam::Vec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::config::{CampaignConfig, TaskKey};
use crate::error::{Error, Result};
use crate::records::{
    ActionOutcome, ActionRecord, ActionState, BOOTSTRAP_ROUND, Counters, LeaseRecord, LeaseState,
    ShardRecord, TaskRecord, WorkerRecord,
};
use crate::store::{Changes, Store, decode};

/// Most visible points a task's observation may carry.
pub const MAX_OBSERVATION_POINTS: usize = 200_000;

/// A lease handed to a worker.
#[derive(Clone, Debug, PartialEq)]
pub struct GrantedLease {
    /// Id.
    pub lease_id: u64,
    /// The task.
    pub task: TaskKey,
    /// (action id, values, round, from GMM).
    pub actions: Vec<(u64, [f32; 10], u32, bool)>,
    /// Deadline, Unix ms.
    pub deadline_unix_ms: i64,
    /// Encoder version to label with (0: unlabeled bootstrap).
    pub encoder_version: u32,
    /// Render the task and report its observation first.
    pub needs_observation: bool,
}

/// What a lease request gets.
#[derive(Clone, Debug, PartialEq)]
pub enum LeaseOutcome {
    /// Work.
    Lease(GrantedLease),
    /// Nothing now; ask again after this many ms.
    RetryAfterMs(u32),
    /// The campaign is finished.
    Done,
}

/// A worker's result for one action, as reported.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportedResult {
    /// The action.
    pub action_id: u64,
    /// Label.
    pub label: bool,
    /// Embedding change.
    pub embedding_change: f32,
    /// Labeled (false in bootstrap).
    pub labeled: bool,
    /// Shard file name.
    pub shard: String,
    /// Index in it.
    pub index_in_shard: u64,
}

/// Campaign progress.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Status {
    /// `bootstrap`, `waiting_for_encoder`, `adaptive` or `done`.
    pub phase: String,
    /// Actions the finished campaign will have counted.
    pub actions_total: u64,
    /// Hand-outs, re-issues included.
    pub actions_issued: u64,
    /// Counted.
    pub actions_completed: u64,
    /// Counted with label 1.
    pub successes: u64,
    /// Latest encoder.
    pub encoder_version: u32,
    /// Registered workers.
    pub workers: u32,
    /// Actions re-issued after their lease expired.
    pub lease_reissues: u64,
    /// Per task: (id, round, completed, positives).
    pub tasks: Vec<(String, u32, u64, u64)>,
}

/// The coordinator's state.
pub struct Campaign {
    config: CampaignConfig,
    tasks: Vec<TaskRecord>,
    actions: BTreeMap<u64, ActionRecord>,
    leases: BTreeMap<u64, LeaseRecord>,
    shards: BTreeMap<String, ShardRecord>,
    workers: BTreeMap<String, WorkerRecord>,
    counters: Counters,
    store: Store,
    /// Where the next task search starts, so that workers spread over tasks.
    cursor: usize,
}

fn stable_task_hash(id: &str) -> u64 {
    // FNV-1a: stable across runs and machines (seeds derive from it).
    id.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

impl Campaign {
    /// Opens the campaign stored in `data_dir` (creating it from `config`
    /// on first start). A restarted coordinator resumes from the store; its
    /// campaign must be the one it was started with.
    pub fn open(mut config: CampaignConfig, data_dir: &Path) -> Result<Self> {
        config.validate()?;
        config.sampler.seed = config.seed;
        std::fs::create_dir_all(data_dir)
            .map_err(|e| Error::Store(format!("{}: {e}", data_dir.display())))?;
        let store = Store::open(&data_dir.join("coordinator.redb"))?;
        let loaded = store.load()?;
        let stored_config = loaded
            .meta
            .iter()
            .find(|(k, _)| k == "config")
            .map(|(_, v)| v.clone());
        if let Some(bytes) = stored_config {
            let stored: CampaignConfig = decode(&bytes)?;
            if stored != config {
                return Err(Error::Config(format!(
                    "{} holds another campaign ('{}'); use a new data folder or the same campaign file",
                    data_dir.display(),
                    stored.name
                )));
            }
            let counters = loaded
                .meta
                .iter()
                .find(|(k, _)| k == "counters")
                .map(|(_, v)| decode(v))
                .transpose()?
                .unwrap_or_default();
            let mut tasks: Vec<(u64, TaskRecord)> = loaded
                .tasks
                .iter()
                .map(|(k, v)| Ok((*k, decode(v)?)))
                .collect::<Result<_>>()?;
            tasks.sort_by_key(|(k, _)| *k);
            let campaign = Self {
                tasks: tasks.into_iter().map(|(_, t)| t).collect(),
                actions: loaded
                    .actions
                    .iter()
                    .map(|(k, v)| Ok((*k, decode(v)?)))
                    .collect::<Result<_>>()?,
                leases: loaded
                    .leases
                    .iter()
                    .map(|(k, v)| Ok((*k, decode(v)?)))
                    .collect::<Result<_>>()?,
                shards: loaded
                    .shards
                    .iter()
                    .map(|(k, v)| Ok((k.clone(), decode(v)?)))
                    .collect::<Result<_>>()?,
                workers: loaded
                    .workers
                    .iter()
                    .map(|(k, v)| Ok((k.clone(), decode(v)?)))
                    .collect::<Result<_>>()?,
                counters,
                store,
                cursor: 0,
                config,
            };
            tracing::info!(
                tasks = campaign.tasks.len(),
                actions = campaign.actions.len(),
                shards = campaign.shards.len(),
                "resumed the campaign from the store"
            );
            return Ok(campaign);
        }
        let tasks: Vec<TaskRecord> = config
            .task_keys()?
            .into_iter()
            .map(|key| TaskRecord {
                key,
                observation: None,
                observation_lease: None,
                bootstrap_generated: false,
                round: None,
                actions: Vec::new(),
                successes: Vec::new(),
                gmm: None,
                completed: 0,
                positives: 0,
            })
            .collect();
        let mut changes = Changes::durable();
        changes.meta("config", &config)?;
        changes.meta("counters", &Counters::default())?;
        for (i, t) in tasks.iter().enumerate() {
            changes.task(i, t)?;
        }
        store.apply(changes)?;
        tracing::info!(tasks = tasks.len(), "new campaign");
        Ok(Self {
            config,
            tasks,
            actions: BTreeMap::new(),
            leases: BTreeMap::new(),
            shards: BTreeMap::new(),
            workers: BTreeMap::new(),
            counters: Counters::default(),
            store,
            cursor: 0,
        })
    }

    /// The campaign's configuration.
    pub fn config(&self) -> &CampaignConfig {
        &self.config
    }

    /// Registers a worker; returns its id.
    pub fn register_worker(&mut self, name: &str, threads: u32, now_ms: i64) -> Result<String> {
        if name.len() > 200 {
            return Err(Error::InvalidArgument(
                "worker name longer than 200 bytes".into(),
            ));
        }
        self.counters.next_worker += 1;
        let id = format!("w{}", self.counters.next_worker);
        let record = WorkerRecord {
            id: id.clone(),
            name: name.to_string(),
            threads,
            last_seen_unix_ms: now_ms,
        };
        // Durable: a worker must still be known after a restart.
        let mut c = Changes::durable();
        c.worker(&id, &record)?;
        c.meta("counters", &self.counters)?;
        self.store.apply(c)?;
        self.workers.insert(id.clone(), record);
        Ok(id)
    }

    fn check_worker(&self, worker: &str) -> Result<()> {
        if self.workers.contains_key(worker) {
            Ok(())
        } else {
            Err(Error::NotFound(format!(
                "unknown worker '{worker}': register first"
            )))
        }
    }

    /// Expires leases past their deadline: their uncounted actions go back
    /// to pending, to be handed out again.
    fn expire_leases(&mut self, now_ms: i64, c: &mut Changes) -> Result<()> {
        let expired: Vec<u64> = self
            .leases
            .values()
            .filter(|l| l.state == LeaseState::Active && l.deadline_unix_ms < now_ms)
            .map(|l| l.id)
            .collect();
        for id in expired {
            let Some(lease) = self.leases.get_mut(&id) else {
                continue;
            };
            lease.state = LeaseState::Expired;
            c.lease(id, lease)?;
            let lease = lease.clone();
            if lease.needs_observation
                && let Some(t) = self.tasks.get_mut(lease.task)
                && t.observation_lease == Some(id)
            {
                t.observation_lease = None;
                c.task(lease.task, t)?;
            }
            let mut returned = 0;
            for a in &lease.actions {
                if let Some(action) = self.actions.get_mut(a) {
                    let mine = match &action.state {
                        ActionState::Leased { lease: l }
                        | ActionState::Reported { lease: l, .. } => *l == id,
                        _ => false,
                    };
                    if mine {
                        action.state = ActionState::Pending;
                        c.action(*a, action)?;
                        returned += 1;
                    }
                }
            }
            self.counters.lease_reissues += returned;
            tracing::warn!(lease = id, worker = %lease.worker, returned, "lease expired; its actions will be handed out again");
        }
        Ok(())
    }

    fn phase_bootstrap(&self) -> bool {
        self.counters.encoder_version == 0
    }

    fn new_action(
        &mut self,
        task: usize,
        round: u32,
        values: [f32; 10],
        from_gmm: bool,
        c: &mut Changes,
    ) -> Result<u64> {
        let id = self.counters.next_action;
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
    fn generate(&mut self, task: usize, c: &mut Changes) -> Result<bool> {
        let seed = stable_task_hash(&self.tasks[task].key.id());
        if self.phase_bootstrap() {
            if self.tasks[task].bootstrap_generated || self.config.bootstrap_actions_per_task == 0 {
                return Ok(false);
            }
            let surface = self.surface(task)?;
            let mut rng = ChaCha8Rng::seed_from_u64(actaim_sampler::schedule::round_seed(
                self.config.seed,
                seed,
                BOOTSTRAP_ROUND,
            ));
            for _ in 0..self.config.bootstrap_actions_per_task {
                let a =
                    random_action(surface.points(), surface.eye(), &mut rng).ok_or_else(|| {
                        Error::FailedPrecondition("task has no visible points".into())
                    })?;
                self.new_action(task, BOOTSTRAP_ROUND, a, false, c)?;
            }
            self.tasks[task].bootstrap_generated = true;
            c.task(task, &self.tasks[task])?;
            return Ok(true);
        }
        // Adaptive: the next round starts once every action of this one counts.
        let t = &self.tasks[task];
        let next = match t.round {
            None => 0,
            Some(r) => {
                let open = t.actions.iter().any(|a| {
                    self.actions.get(a).is_some_and(|x| {
                        x.round == r && !matches!(x.state, ActionState::Done { .. })
                    })
                });
                if open || r + 1 >= self.config.rounds {
                    return Ok(false);
                }
                r + 1
            }
        };
        // Refit on every success so far, then draw the round.
        let gmm = if next == 0 {
            None
        } else {
            let fitted = refit(
                &self.config.sampler,
                t.key.dof as usize,
                seed,
                next,
                &t.successes,
            )
            .map_err(|e| Error::Store(format!("GMM refit: {e}")))?;
            if let Some(g) = &fitted {
                self.tasks[task].gmm = Some(serde_json::to_value(g)?);
            }
            fitted
        };
        let surface = self.surface(task)?;
        let batch = round_batch(&self.config.sampler, &surface, seed, next, gmm.as_ref())
            .map_err(|e| Error::Store(format!("round batch: {e}")))?;
        for p in batch {
            let from_gmm = matches!(p.origin, actaim_sampler::Origin::Gmm { .. });
            self.new_action(task, next, p.action, from_gmm, c)?;
        }
        self.tasks[task].round = Some(next);
        c.task(task, &self.tasks[task])?;
        Ok(true)
    }

    fn pending_of(&self, task: usize, max: usize) -> Vec<u64> {
        self.tasks[task]
            .actions
            .iter()
            .filter(|a| {
                self.actions
                    .get(a)
                    .is_some_and(|x| x.state == ActionState::Pending)
            })
            .take(max)
            .copied()
            .collect()
    }

    fn task_finished(&self, task: usize) -> bool {
        let t = &self.tasks[task];
        let all_done = t.actions.iter().all(|a| {
            self.actions
                .get(a)
                .is_some_and(|x| matches!(x.state, ActionState::Done { .. }))
        });
        t.round == Some(self.config.rounds - 1) && all_done
    }

    /// Hands out a batch of at most `max_actions` actions of one task.
    pub fn lease(&mut self, worker: &str, max_actions: u32, now_ms: i64) -> Result<LeaseOutcome> {
        self.check_worker(worker)?;
        if max_actions == 0 {
            return Err(Error::InvalidArgument("max_actions must be >= 1".into()));
        }
        if max_actions > self.config.max_batch {
            return Err(Error::InvalidArgument(format!(
                "max_actions {max_actions} exceeds the campaign's max_batch {}",
                self.config.max_batch
            )));
        }
        let mut c = Changes::default();
        self.expire_leases(now_ms, &mut c)?;
        let n = self.tasks.len();
        let mut chosen: Option<(usize, Vec<u64>, bool)> = None;
        for step in 0..n {
            let task = (self.cursor + step) % n;
            if self.tasks[task].observation.is_none() {
                if self.tasks[task].observation_lease.is_none() {
                    chosen = Some((task, Vec::new(), true));
                    break;
                }
                continue;
            }
            let mut pending = self.pending_of(task, max_actions as usize);
            if pending.is_empty() && self.generate(task, &mut c)? {
                pending = self.pending_of(task, max_actions as usize);
            }
            if !pending.is_empty() {
                chosen = Some((task, pending, false));
                break;
            }
        }
        let Some((task, action_ids, needs_observation)) = chosen else {
            self.store.apply(c)?;
            if !self.phase_bootstrap() && (0..n).all(|t| self.task_finished(t)) {
                return Ok(LeaseOutcome::Done);
            }
            return Ok(LeaseOutcome::RetryAfterMs(if self.phase_bootstrap() {
                1000
            } else {
                200
            }));
        };
        self.cursor = (task + 1) % n;
        self.counters.next_lease += 1;
        let lease_id = self.counters.next_lease;
        let deadline = now_ms + (self.config.lease_timeout_s * 1000.0) as i64;
        let mut actions = Vec::with_capacity(action_ids.len());
        for id in &action_ids {
            if let Some(a) = self.actions.get_mut(id) {
                a.state = ActionState::Leased { lease: lease_id };
                c.action(*id, a)?;
                actions.push((a.id, a.values, a.round, a.from_gmm));
            }
        }
        self.counters.actions_issued += actions.len() as u64;
        if needs_observation {
            self.tasks[task].observation_lease = Some(lease_id);
            c.task(task, &self.tasks[task])?;
        }
        let record = LeaseRecord {
            id: lease_id,
            worker: worker.to_string(),
            task,
            actions: action_ids,
            deadline_unix_ms: deadline,
            state: LeaseState::Active,
            needs_observation,
        };
        c.lease(lease_id, &record)?;
        c.meta("counters", &self.counters)?;
        self.leases.insert(lease_id, record);
        self.store.apply(c)?;
        Ok(LeaseOutcome::Lease(GrantedLease {
            lease_id,
            task: self.tasks[task].key.clone(),
            actions,
            deadline_unix_ms: deadline,
            encoder_version: self.counters.encoder_version,
            needs_observation,
        }))
    }

    /// The live lease `lease_id` of `worker`, or the reason it is not.
    fn live_lease(&self, worker: &str, lease_id: u64, now_ms: i64) -> Result<&LeaseRecord> {
        self.check_worker(worker)?;
        let lease = self
            .leases
            .get(&lease_id)
            .ok_or_else(|| Error::NotFound(format!("unknown lease {lease_id}")))?;
        if lease.worker != worker {
            return Err(Error::FailedPrecondition(format!(
                "lease {lease_id} is held by another worker"
            )));
        }
        match lease.state {
            LeaseState::Active if lease.deadline_unix_ms >= now_ms => Ok(lease),
            LeaseState::Active | LeaseState::Expired => Err(Error::FailedPrecondition(format!(
                "lease {lease_id} is stale: its deadline passed and its actions went to another worker"
            ))),
            LeaseState::Completed => Err(Error::FailedPrecondition(format!(
                "lease {lease_id} is already completed"
            ))),
        }
    }

    /// Pushes a lease's deadline out.
    pub fn extend(&mut self, worker: &str, lease_id: u64, now_ms: i64) -> Result<i64> {
        self.live_lease(worker, lease_id, now_ms)?;
        let deadline = now_ms + (self.config.lease_timeout_s * 1000.0) as i64;
        let mut c = Changes::default();
        if let Some(l) = self.leases.get_mut(&lease_id) {
            l.deadline_unix_ms = deadline;
            c.lease(lease_id, l)?;
        }
        self.store.apply(c)?;
        Ok(deadline)
    }

    /// Stores the task's visible points (x y z flattened) and camera eye.
    pub fn report_observation(
        &mut self,
        worker: &str,
        lease_id: u64,
        points: &[f32],
        eye: &[f32],
        now_ms: i64,
    ) -> Result<()> {
        let lease = self.live_lease(worker, lease_id, now_ms)?.clone();
        if !lease.needs_observation {
            return Err(Error::FailedPrecondition(format!(
                "lease {lease_id} did not ask for an observation"
            )));
        }
        if points.is_empty() || !points.len().is_multiple_of(3) {
            return Err(Error::InvalidArgument(format!(
                "points must be x y z triples, got {} floats",
                points.len()
            )));
        }
        if points.len() / 3 > MAX_OBSERVATION_POINTS {
            return Err(Error::InvalidArgument(format!(
                "more than {MAX_OBSERVATION_POINTS} points"
            )));
        }
        if let Some(i) = points.iter().position(|x| !x.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "point coordinate {i} is not finite"
            )));
        }
        let [ex, ey, ez] = eye else {
            return Err(Error::InvalidArgument(format!(
                "eye must be 3 floats, got {}",
                eye.len()
            )));
        };
        if !(ex.is_finite() && ey.is_finite() && ez.is_finite()) {
            return Err(Error::InvalidArgument("eye is not finite".into()));
        }
        let mut c = Changes::default();
        let t = &mut self.tasks[lease.task];
        t.observation = Some((
            points.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect(),
            [*ex, *ey, *ez],
        ));
        t.observation_lease = None;
        c.task(lease.task, t)?;
        if let Some(l) = self.leases.get_mut(&lease_id) {
            l.state = LeaseState::Completed;
            c.lease(lease_id, l)?;
        }
        self.store.apply(c)
    }

    /// Records results under a live lease. They count when their shard is
    /// committed (at once if it already is). A repeated report of the same
    /// result is accepted and changes nothing.
    pub fn report(
        &mut self,
        worker: &str,
        lease_id: u64,
        results: &[ReportedResult],
        now_ms: i64,
    ) -> Result<u32> {
        let lease = self.live_lease(worker, lease_id, now_ms)?.clone();
        if results.len() > lease.actions.len() {
            return Err(Error::InvalidArgument(format!(
                "{} results for a lease of {} actions",
                results.len(),
                lease.actions.len()
            )));
        }
        for r in results {
            if !lease.actions.contains(&r.action_id) {
                return Err(Error::InvalidArgument(format!(
                    "action {} is not in lease {lease_id}",
                    r.action_id
                )));
            }
            if !(r.embedding_change.is_finite() && r.embedding_change >= 0.0) {
                return Err(Error::InvalidArgument(format!(
                    "action {}: embedding change {} is not a finite non-negative number",
                    r.action_id, r.embedding_change
                )));
            }
            if r.shard.is_empty() || r.shard.len() > 200 || r.shard.contains('/') {
                return Err(Error::InvalidArgument(format!(
                    "action {}: bad shard name '{}'",
                    r.action_id, r.shard
                )));
            }
        }
        let mut c = Changes::default();
        let mut accepted = 0;
        for r in results {
            let outcome = ActionOutcome {
                label: r.label,
                embedding_change: r.embedding_change,
                labeled: r.labeled,
                shard: r.shard.clone(),
                index_in_shard: r.index_in_shard,
                worker: worker.to_string(),
            };
            let Some(action) = self.actions.get_mut(&r.action_id) else {
                continue;
            };
            match &action.state {
                ActionState::Leased { lease } if *lease == lease_id => {
                    action.state = ActionState::Reported {
                        lease: lease_id,
                        result: outcome,
                    };
                    c.action(r.action_id, action)?;
                    accepted += 1;
                }
                ActionState::Reported { lease, result }
                    if *lease == lease_id && *result == outcome => {}
                _ => {
                    return Err(Error::FailedPrecondition(format!(
                        "action {} was already reported differently or counted",
                        r.action_id
                    )));
                }
            }
        }
        self.store.apply(c)?;
        // Results for a shard that is already committed count now.
        let shards: Vec<String> = results.iter().map(|r| r.shard.clone()).collect();
        for s in shards {
            if self.shards.contains_key(&shard_key(worker, &s)) {
                self.count_shard(worker, &s, true)?;
            }
        }
        Ok(accepted)
    }

    /// Counts the reported results written to `shard`; returns how many.
    fn count_shard(&mut self, worker: &str, shard: &str, durable: bool) -> Result<u64> {
        let ids: Vec<u64> = self
            .actions
            .values()
            .filter(|a| matches!(&a.state, ActionState::Reported { result, .. } if result.shard == shard && result.worker == worker))
            .map(|a| a.id)
            .collect();
        let mut c = if durable {
            Changes::durable()
        } else {
            Changes::default()
        };
        let mut touched_leases = Vec::new();
        for id in &ids {
            let Some(a) = self.actions.get_mut(id) else {
                continue;
            };
            let ActionState::Reported { lease, result } = a.state.clone() else {
                continue;
            };
            a.state = ActionState::Done {
                result: result.clone(),
            };
            c.action(*id, a)?;
            let t = &mut self.tasks[a.task];
            t.completed += 1;
            if result.labeled && result.label {
                t.positives += 1;
                if a.round != BOOTSTRAP_ROUND {
                    t.successes.push(a.values);
                }
            }
            c.task(a.task, t)?;
            touched_leases.push(lease);
        }
        touched_leases.sort_unstable();
        touched_leases.dedup();
        for l in touched_leases {
            let all_done = self.leases.get(&l).is_some_and(|lease| {
                lease.actions.iter().all(|a| {
                    self.actions
                        .get(a)
                        .is_some_and(|x| matches!(x.state, ActionState::Done { .. }))
                })
            });
            if all_done && let Some(lease) = self.leases.get_mut(&l) {
                lease.state = LeaseState::Completed;
                c.lease(l, lease)?;
            }
        }
        self.store.apply(c)?;
        Ok(ids.len() as u64)
    }

    /// A worker's shard file is complete: the results reported into it count.
    /// All or nothing: if it holds interactions whose lease expired (their
    /// actions went to another worker), it is refused and must be deleted.
    pub fn commit_shard(
        &mut self,
        worker: &str,
        shard: &str,
        bytes: u64,
        interactions: u64,
        location: &str,
        now_ms: i64,
    ) -> Result<u64> {
        self.check_worker(worker)?;
        if shard.is_empty() || shard.len() > 200 || shard.contains('/') {
            return Err(Error::InvalidArgument(format!("bad shard name '{shard}'")));
        }
        let key = shard_key(worker, shard);
        if let Some(existing) = self.shards.get(&key) {
            if existing.interactions == interactions && existing.bytes == bytes {
                return Ok(0);
            }
            return Err(Error::FailedPrecondition(format!(
                "shard '{shard}' is already committed"
            )));
        }
        let reported = self
            .actions
            .values()
            .filter(|a| {
                matches!(&a.state, ActionState::Reported { lease, result }
                    if result.shard == shard && result.worker == worker
                    && self.leases.get(lease).is_some_and(|l| l.state == LeaseState::Active))
            })
            .count() as u64;
        if reported != interactions {
            return Err(Error::FailedPrecondition(format!(
                "shard '{shard}' holds {interactions} interactions but {reported} reported results of live leases; delete it"
            )));
        }
        let record = ShardRecord {
            shard: shard.to_string(),
            worker: worker.to_string(),
            location: location.to_string(),
            bytes,
            interactions,
            committed_unix_ms: now_ms,
        };
        let mut c = Changes::durable();
        c.shard(&key, &record)?;
        self.shards.insert(key, record);
        // One durable commit covers the shard and its results.
        c.meta("counters", &self.counters)?;
        self.store.apply(c)?;
        self.count_shard(worker, shard, true)
    }

    /// Stores a new encoder; returns its version.
    pub fn publish_encoder(&mut self, bytes: Vec<u8>) -> Result<u32> {
        if bytes.is_empty() {
            return Err(Error::InvalidArgument("empty encoder".into()));
        }
        self.counters.encoder_version += 1;
        let v = self.counters.encoder_version;
        let mut c = Changes::durable();
        c.encoder(v, bytes);
        c.meta("counters", &self.counters)?;
        self.store.apply(c)?;
        tracing::info!(version = v, "encoder published");
        Ok(v)
    }

    /// The encoder of `version` (0: latest).
    pub fn encoder(&self, version: u32) -> Result<(u32, Vec<u8>)> {
        let v = if version == 0 {
            self.counters.encoder_version
        } else {
            version
        };
        if v == 0 {
            return Err(Error::NotFound("no encoder has been published yet".into()));
        }
        self.store
            .encoder(v)?
            .map(|b| (v, b))
            .ok_or_else(|| Error::NotFound(format!("unknown encoder version {version}")))
    }

    /// Committed shards, by name.
    pub fn shards(&self) -> Vec<ShardRecord> {
        self.shards.values().cloned().collect()
    }

    /// The label threshold of a task.
    pub fn lambda_for(&self, task: &TaskKey) -> f32 {
        self.config.lambda_for(task.dof)
    }

    /// Progress.
    pub fn status(&self) -> Status {
        let bootstrap = u64::from(self.config.bootstrap_actions_per_task);
        let per_task = bootstrap
            + u64::from(self.config.rounds) * self.config.sampler.actions_per_round as u64;
        let completed: u64 = self.tasks.iter().map(|t| t.completed).sum();
        let finished =
            !self.phase_bootstrap() && (0..self.tasks.len()).all(|t| self.task_finished(t));
        let bootstrap_done = self.tasks.iter().all(|t| {
            self.config.bootstrap_actions_per_task == 0
                || (t.bootstrap_generated
                    && t.actions.iter().all(|a| {
                        self.actions.get(a).is_some_and(|x| {
                            x.round != BOOTSTRAP_ROUND
                                || matches!(x.state, ActionState::Done { .. })
                        })
                    }))
        });
        let phase = if finished {
            "done"
        } else if !self.phase_bootstrap() {
            "adaptive"
        } else if bootstrap_done {
            "waiting_for_encoder"
        } else {
            "bootstrap"
        };
        Status {
            phase: phase.into(),
            actions_total: per_task * self.tasks.len() as u64,
            actions_issued: self.counters.actions_issued,
            actions_completed: completed,
            successes: self.tasks.iter().map(|t| t.positives).sum(),
            encoder_version: self.counters.encoder_version,
            workers: self.workers.len() as u32,
            lease_reissues: self.counters.lease_reissues,
            tasks: self
                .tasks
                .iter()
                .map(|t| (t.key.id(), t.round.unwrap_or(0), t.completed, t.positives))
                .collect(),
        }
    }

    /// The fitted GMM of task `index`, if any (for inspection).
    pub fn gmm_of(&self, index: usize) -> Option<Gmm> {
        self.tasks
            .get(index)?
            .gmm
            .as_ref()
            .and_then(|v| serde_json::from_value(v.clone()).ok())
    }
}

fn shard_key(worker: &str, shard: &str) -> String {
    format!("{worker}/{shard}")
}
