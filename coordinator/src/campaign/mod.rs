//! The campaign's state machine: tasks and their adaptive rounds, leases
//! with deadlines, results counted exactly once, committed shards, encoders.
//!
//! Every method is one atomic step on the in-memory state; the part of the
//! change that must survive a restart is queued to the [`Store`] in the same
//! step. Steps are O(1) or O(batch) thanks to the indexes in [`TaskRuntime`]
//! and [`Leases`]: no step scans every action.
//!
//! - [`rounds`]: what work exists (bootstrap, adaptive rounds, GMM refits).
//! - [`leases`]: handing it out, deadlines, expiry.
//! - [`results`]: observations, reports, shard commits (the counting).

mod leases;
mod results;
mod rounds;

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use actaim_sampler::Gmm;
use serde::Serialize;

pub use self::leases::GrantedLease;
use self::leases::Leases;
pub use self::rounds::{PlannedRound, RoundInputs};

/// A new worker's id and the earlier workers of its name it retired.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Registered {
    /// The new worker's id.
    pub id: String,
    /// Every earlier worker registered under the same name, oldest first.
    pub predecessors: Vec<String>,
}
use crate::config::CampaignConfig;
use crate::error::{Error, Result};
use crate::records::{
    ActionRecord, ActionState, BOOTSTRAP_ROUND, Counters, Observation, ShardRecord, TaskRecord,
    WorkerRecord,
};
use crate::store::{Changes, Durable, Store, decode};

/// Most visible points a task's observation may carry.
pub const MAX_OBSERVATION_POINTS: usize = 200_000;

/// Most workers registered at once: a client registering without end gets
/// RESOURCE_EXHAUSTED instead of the coordinator's memory and disk.
pub const MAX_WORKERS: usize = 10_000;

/// A worker silent this long (no lease, extend, report or commit) and
/// holding no lease is forgotten: a real worker asks at least every few
/// seconds, so this only clears registrations nobody uses.
pub fn worker_expiry_ms(lease_timeout_s: f32) -> i64 {
    (f64::from(lease_timeout_s) * 10_000.0).max(120_000.0) as i64
}

/// What a lease request gets.
#[derive(Clone, Debug, PartialEq)]
pub enum LeaseOutcome {
    /// Work.
    Lease(GrantedLease),
    /// Nothing now; ask again after `after_ms`. `reason` says why, in
    /// words for the worker's log.
    Retry {
        /// How long to wait.
        after_ms: u32,
        /// Why there is no work.
        reason: String,
    },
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
    /// Leases out now.
    pub active_leases: u32,
    /// Per task: (id, round, completed, positives).
    pub tasks: Vec<(String, u32, u64, u64)>,
}

/// Per-task indexes, rebuilt from the actions at start (never stored).
#[derive(Clone, Debug, Default)]
struct TaskRuntime {
    /// Pending action ids, in generation order.
    pending: BTreeSet<u64>,
    /// Per round, the actions not counted yet.
    open_by_round: BTreeMap<u32, u32>,
    /// The lease currently asked to report the observation.
    observation_lease: Option<u64>,
    /// Its next round is being planned off the lock.
    planning: bool,
}

impl TaskRuntime {
    fn open_in(&self, round: u32) -> u32 {
        self.open_by_round.get(&round).copied().unwrap_or(0)
    }

    fn any_open(&self) -> bool {
        self.open_by_round.values().any(|&n| n > 0)
    }
}

/// The coordinator's state.
pub struct Campaign {
    config: CampaignConfig,
    /// Where its store lives (reopened from there after a failed write).
    data_dir: PathBuf,
    tasks: Vec<TaskRecord>,
    runtime: Vec<TaskRuntime>,
    actions: BTreeMap<u64, ActionRecord>,
    leases: Leases,
    /// Reported, not yet counted results by (worker, shard): what a shard
    /// commit counts.
    reported: HashMap<(String, String), Vec<u64>>,
    shards: BTreeMap<String, ShardRecord>,
    workers: BTreeMap<String, WorkerRecord>,
    counters: Counters,
    store: Store,
    /// Where the next task search starts, so that workers spread over tasks.
    cursor: usize,
    /// Each worker's task of its last lease.
    last_task: HashMap<String, usize>,
    /// Tasks whose round was just fully counted or whose observation just
    /// came in: candidates for [`Campaign::rounds_to_plan`].
    round_may_start: BTreeSet<usize>,
    /// Each live worker's last call, Unix ms (memory only: after a restart
    /// the clock starts at the first sweep).
    seen: HashMap<String, i64>,
    /// When stale workers are next looked for.
    next_sweep_ms: i64,
}

fn stable_task_hash(id: &str) -> u64 {
    // Seeds derive from it: stable across runs and machines.
    actaim_objects::stable_hash(id)
}

fn decode_all<K: Clone + Ord, V: serde::de::DeserializeOwned>(
    rows: &[(K, Vec<u8>)],
) -> Result<BTreeMap<K, V>> {
    rows.iter()
        .map(|(k, v)| Ok((k.clone(), decode(v)?)))
        .collect()
}

/// The ways to give a campaign its encoder, for the messages that say it
/// waits for one.
const HOW_TO_GIVE_AN_ENCODER: &str = "publish one with `actaim train autoencoder --shards DIR \
    --out DIR --publish URL` (or run `actaim train campaign --coordinator URL`, which does it), \
    or restart the coordinator with `--encoder FILE`";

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
        let meta: BTreeMap<String, Vec<u8>> = loaded.meta.iter().cloned().collect();
        let mut campaign = match meta.get("config") {
            None => Self::create(config, store, data_dir)?,
            Some(bytes) => {
                let stored: CampaignConfig = decode(bytes)?;
                if stored != config {
                    return Err(Error::Config(format!(
                        "{} holds another campaign ('{}'); use a new data folder or the same campaign file",
                        data_dir.display(),
                        stored.name
                    )));
                }
                let counters: Counters = meta
                    .get("counters")
                    .map(|v| decode(v))
                    .transpose()?
                    .unwrap_or_default();
                let mut tasks: Vec<TaskRecord> = decode_all(&loaded.tasks)?.into_values().collect();
                let observations: BTreeMap<u64, Observation> = decode_all(&loaded.observations)?;
                for (i, t) in tasks.iter_mut().enumerate() {
                    t.observation = observations.get(&(i as u64)).cloned();
                }
                let mut actions: BTreeMap<u64, ActionRecord> = decode_all(&loaded.actions)?;
                for a in actions.values_mut() {
                    if !matches!(a.state, ActionState::Done { .. }) {
                        a.state = ActionState::Pending;
                    }
                }
                let c = Self {
                    data_dir: data_dir.to_path_buf(),
                    runtime: Vec::new(),
                    tasks,
                    actions,
                    leases: Leases::default(),
                    reported: HashMap::new(),
                    shards: decode_all(&loaded.shards)?,
                    workers: decode_all(&loaded.workers)?,
                    counters,
                    store,
                    cursor: 0,
                    last_task: HashMap::new(),
                    round_may_start: BTreeSet::new(),
                    seen: HashMap::new(),
                    next_sweep_ms: 0,
                    config,
                };
                tracing::info!(
                    tasks = c.tasks.len(),
                    actions = c.actions.len(),
                    shards = c.shards.len(),
                    "resumed the campaign from the store"
                );
                c
            }
        };
        campaign.rebuild_runtime()?;
        // A new epoch for lease ids, on disk before any lease of it exists.
        campaign.counters.epoch += 1;
        campaign.counters.next_lease = campaign.counters.epoch << 32;
        let mut c = Changes::durable();
        c.meta("counters", &campaign.counters)?;
        campaign.store.apply(c)?;
        Ok(campaign)
    }

    fn create(config: CampaignConfig, store: Store, data_dir: &Path) -> Result<Self> {
        let tasks: Vec<TaskRecord> = config
            .task_keys()?
            .into_iter()
            .map(|key| TaskRecord {
                key,
                observation: None,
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
        for (i, t) in tasks.iter().enumerate() {
            changes.task(i, t)?;
        }
        store.apply(changes)?;
        tracing::info!(tasks = tasks.len(), "new campaign");
        Ok(Self {
            config,
            data_dir: data_dir.to_path_buf(),
            tasks,
            runtime: Vec::new(),
            actions: BTreeMap::new(),
            leases: Leases::default(),
            reported: HashMap::new(),
            shards: BTreeMap::new(),
            workers: BTreeMap::new(),
            counters: Counters::default(),
            store,
            cursor: 0,
            last_task: HashMap::new(),
            round_may_start: BTreeSet::new(),
            seen: HashMap::new(),
            next_sweep_ms: 0,
        })
    }

    fn rebuild_runtime(&mut self) -> Result<()> {
        self.runtime = vec![TaskRuntime::default(); self.tasks.len()];
        for a in self.actions.values() {
            let rt = self.runtime.get_mut(a.task).ok_or_else(|| {
                Error::Store(format!("action {} names unknown task {}", a.id, a.task))
            })?;
            if !matches!(a.state, ActionState::Done { .. }) {
                rt.pending.insert(a.id);
                *rt.open_by_round.entry(a.round).or_insert(0) += 1;
            }
        }
        Ok(())
    }

    /// The campaign's configuration.
    pub fn config(&self) -> &CampaignConfig {
        &self.config
    }

    /// What the store's failed write said, if one failed: every change is
    /// then refused until [`Campaign::reopen`] succeeds.
    pub fn store_failure(&self) -> Option<String> {
        self.store.failure()
    }

    /// Replaces this campaign by the one on disk, as a restart would: what
    /// memory held beyond the disk (counts whose write failed, leases,
    /// uncommitted reports) is dropped, and their actions are pending
    /// again. On an error (the disk still full, say) the campaign stays
    /// closed, refusing every change, and may be reopened again later.
    ///
    /// # Errors
    /// The store cannot be opened or read.
    pub fn reopen(&mut self) -> Result<()> {
        // redb locks its file: the old handle goes first.
        self.store.close();
        *self = Self::open(self.config.clone(), &self.data_dir.clone())?;
        Ok(())
    }

    /// Registers a worker; returns its id once its record is on disk.
    pub fn register_worker(&mut self, name: &str, threads: u32, now_ms: i64) -> Result<String> {
        let (registered, durable) = self.register_worker_deferred(name, threads, now_ms)?;
        durable.wait()?;
        Ok(registered.id)
    }

    /// Registers a worker; the id may be handed out once `Durable` resolves
    /// (wait on it outside the campaign's lock).
    ///
    /// A name is a worker's identity across restarts: registering under the
    /// name of earlier workers retires them (their leases end now, their
    /// actions go back to pending, and whatever they send later is
    /// refused), so the new worker can reconcile what they left in the
    /// store without racing them. An empty name retires nobody.
    pub fn register_worker_deferred(
        &mut self,
        name: &str,
        threads: u32,
        now_ms: i64,
    ) -> Result<(Registered, Durable)> {
        if name.len() > 200 {
            return Err(Error::InvalidArgument(
                "worker name longer than 200 bytes".into(),
            ));
        }
        self.sweep_workers(now_ms)?;
        let live = self.workers.values().filter(|w| !w.retired).count();
        if live >= MAX_WORKERS
            && !self
                .workers
                .values()
                .any(|w| !w.retired && w.name == name && !name.is_empty())
        {
            return Err(Error::ResourceExhausted(format!(
                "{live} workers are registered, the most one coordinator keeps; a new one is refused until silent ones expire ({} s without a call)",
                worker_expiry_ms(self.config.lease_timeout_s) / 1000
            )));
        }
        self.counters.next_worker += 1;
        let id = format!("w{}", self.counters.next_worker);
        let record = WorkerRecord {
            id: id.clone(),
            name: name.to_string(),
            threads,
            last_seen_unix_ms: now_ms,
            retired: false,
        };
        // Durable: a worker must still be known after a restart, and so
        // must the retirement of its predecessors.
        let mut c = Changes::durable();
        let mut predecessors = Vec::new();
        if !name.is_empty() {
            let same_name: Vec<String> = self
                .workers
                .values()
                .filter(|w| w.name == name)
                .map(|w| w.id.clone())
                .collect();
            for old in same_name {
                self.retire_worker(&old, &mut c)?;
                predecessors.push(old);
            }
        }
        c.worker(&id, &record)?;
        c.meta("counters", &self.counters)?;
        let durable = self.submit_durable(c)?;
        self.workers.insert(id.clone(), record);
        self.seen.insert(id.clone(), now_ms);
        Ok((Registered { id, predecessors }, durable))
    }

    /// Ends every lease of `worker` (its actions go back to pending, its
    /// uncommitted results are dropped) and marks it retired.
    fn retire_worker(&mut self, worker: &str, c: &mut Changes) -> Result<()> {
        let leases: Vec<u64> = self
            .leases
            .active
            .iter()
            .filter(|(_, l)| l.worker == worker)
            .map(|(id, _)| *id)
            .collect();
        for l in leases {
            self.end_lease(l, leases::Ended::Replaced);
        }
        if let Some(w) = self.workers.get_mut(worker)
            && !w.retired
        {
            w.retired = true;
            c.worker(worker, w)?;
            tracing::info!(worker, name = %w.name, "retired: a new worker registered under its name");
        }
        Ok(())
    }

    fn submit_durable(&self, c: Changes) -> Result<Durable> {
        self.store
            .submit(c)?
            .ok_or_else(|| Error::Store("a durable change got no receipt".into()))
    }

    /// Notes a call of `worker`, if it is registered.
    fn touch(&mut self, worker: &str, now_ms: i64) {
        if let Some(t) = self.seen.get_mut(worker) {
            *t = now_ms;
        } else if self.workers.contains_key(worker) {
            self.seen.insert(worker.to_string(), now_ms);
        }
    }

    /// Forgets, at most once a second, the workers (retired ones included)
    /// silent for longer than [`worker_expiry_ms`] that hold no lease:
    /// their records leave memory and the store. A late call of one hears that
    /// it is unknown, and a worker drops its batch then.
    fn sweep_workers(&mut self, now_ms: i64) -> Result<()> {
        if now_ms < self.next_sweep_ms {
            return Ok(());
        }
        self.next_sweep_ms = now_ms + 1000;
        let expiry = worker_expiry_ms(self.config.lease_timeout_s);
        let holding: BTreeSet<&str> = self
            .leases
            .active
            .values()
            .map(|l| l.worker.as_str())
            .collect();
        let mut stale = Vec::new();
        for id in self.workers.keys() {
            let last = *self.seen.entry(id.clone()).or_insert(now_ms);
            if !holding.contains(id.as_str()) && now_ms - last > expiry {
                stale.push(id.clone());
            }
        }
        if stale.is_empty() {
            return Ok(());
        }
        let mut c = Changes::default();
        for id in &stale {
            self.workers.remove(id);
            self.seen.remove(id);
            self.last_task.remove(id);
            c.remove_worker(id);
        }
        tracing::info!(workers = stale.len(), "forgot silent or retired workers");
        self.store.submit(c)?;
        Ok(())
    }

    fn check_worker(&self, worker: &str) -> Result<()> {
        match self.workers.get(worker) {
            Some(w) if w.retired => Err(Error::FailedPrecondition(format!(
                "worker '{worker}' was replaced by a newer worker named '{}': this process is stale",
                w.name
            ))),
            Some(_) => Ok(()),
            None => Err(Error::NotFound(format!(
                "unknown worker '{worker}': register first (a worker silent for {} s is forgotten)",
                worker_expiry_ms(self.config.lease_timeout_s) / 1000
            ))),
        }
    }

    fn phase_bootstrap(&self) -> bool {
        self.counters.encoder_version == 0
    }

    /// No encoder yet and every bootstrap action counted: nothing moves
    /// until one is published.
    pub fn waiting_for_encoder(&self) -> bool {
        self.phase_bootstrap()
            && (self.config.bootstrap_actions_per_task == 0
                || self
                    .tasks
                    .iter()
                    .zip(&self.runtime)
                    .all(|(t, rt)| t.bootstrap_generated && rt.open_in(BOOTSTRAP_ROUND) == 0))
    }

    /// At start, without an encoder: what the workers will do, and what
    /// the campaign then waits for.
    pub fn encoder_start_message(&self) -> Option<String> {
        if !self.phase_bootstrap() {
            return None;
        }
        let per_task = self.config.bootstrap_actions_per_task;
        Some(if per_task == 0 {
            self.encoder_wait_message()
        } else {
            format!(
                "no encoder yet: workers collect the bootstrap ({per_task} unlabeled actions \
                 per task, {} in all), then wait until an encoder is given: {HOW_TO_GIVE_AN_ENCODER}",
                u64::from(per_task) * self.tasks.len() as u64
            )
        })
    }

    /// What a person must do for a campaign waiting for an encoder.
    pub fn encoder_wait_message(&self) -> String {
        let how = HOW_TO_GIVE_AN_ENCODER;
        if self.config.bootstrap_actions_per_task == 0 {
            format!(
                "waiting for an encoder: this campaign has no bootstrap \
                 (bootstrap_actions_per_task = 0), so it needs one given: {how}"
            )
        } else {
            let committed: u64 = self.tasks.iter().map(|t| t.completed).sum();
            format!(
                "waiting for an encoder: the bootstrap is collected ({committed} interactions \
                 in committed shards) and adaptive rounds need an encoder to label with: {how}"
            )
        }
    }

    fn task_finished(&self, task: usize) -> bool {
        self.tasks[task].round == Some(self.config.rounds - 1) && !self.runtime[task].any_open()
    }

    /// Stores a new encoder; returns its version once it is on disk. It
    /// waits under the lock on purpose (publishing is rare): no lease may
    /// name a version that a worker cannot fetch yet.
    pub fn publish_encoder(&mut self, bytes: Vec<u8>) -> Result<u32> {
        if bytes.is_empty() {
            return Err(Error::InvalidArgument("empty encoder".into()));
        }
        if bytes.len() > actaim_proto::MAX_ENCODER_BYTES {
            return Err(Error::InvalidArgument(format!(
                "encoder larger than {} bytes",
                actaim_proto::MAX_ENCODER_BYTES
            )));
        }
        let v = self.counters.encoder_version + 1;
        let mut counters = self.counters.clone();
        counters.encoder_version = v;
        let mut c = Changes::durable();
        c.encoder(v, bytes);
        c.meta("counters", &counters)?;
        self.store.apply(c)?;
        self.counters = counters;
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

    /// Every committed shard, with a receipt that resolves once all of them
    /// are on disk (a commit is listed as soon as it is accepted, before
    /// its fsync): what readers outside the process are given.
    ///
    /// # Errors
    /// The store failed earlier.
    pub fn shards_durable(&self) -> Result<(Vec<ShardRecord>, Durable)> {
        Ok((self.shards(), self.submit_durable(Changes::durable())?))
    }

    /// Progress.
    pub fn status(&self) -> Status {
        let bootstrap = u64::from(self.config.bootstrap_actions_per_task);
        let rounds = u64::from(self.config.rounds) * self.config.sampler.actions_per_round as u64;
        // An encoder published before a task's bootstrap was drawn (given
        // at start, say) means that task never has one.
        let bootstrap_tasks = self
            .tasks
            .iter()
            .filter(|t| t.bootstrap_generated || self.phase_bootstrap())
            .count() as u64;
        let finished =
            !self.phase_bootstrap() && (0..self.tasks.len()).all(|t| self.task_finished(t));
        let phase = if finished {
            "done"
        } else if !self.phase_bootstrap() {
            "adaptive"
        } else if self.waiting_for_encoder() {
            "waiting_for_encoder"
        } else {
            "bootstrap"
        };
        Status {
            phase: phase.into(),
            actions_total: rounds * self.tasks.len() as u64 + bootstrap * bootstrap_tasks,
            actions_issued: self.counters.actions_issued,
            actions_completed: self.tasks.iter().map(|t| t.completed).sum(),
            successes: self.tasks.iter().map(|t| t.positives).sum(),
            encoder_version: self.counters.encoder_version,
            workers: self.workers.values().filter(|w| !w.retired).count() as u32,
            lease_reissues: self.counters.lease_reissues,
            active_leases: self.leases.active_count() as u32,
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
