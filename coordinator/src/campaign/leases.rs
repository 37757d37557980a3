//! Handing work out: leases with deadlines, kept alive by the worker,
//! expired (their uncounted actions pending again) when it goes silent.
//!
//! Leases live in memory only. Their durability buys nothing: a lease lost
//! in a crash just means its actions are pending again, which is what an
//! expired lease means too.

use std::collections::{BTreeMap, HashMap};

use super::{Campaign, LeaseOutcome};
use crate::config::TaskKey;
use crate::error::{Error, Result};
use crate::records::ActionState;
use crate::store::Changes;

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

/// A lease that is out.
#[derive(Clone, Debug)]
pub(super) struct ActiveLease {
    pub worker: String,
    pub task: usize,
    pub actions: Vec<u64>,
    /// Actions not counted yet.
    pub uncounted: usize,
    pub deadline_unix_ms: i64,
    pub needs_observation: bool,
}

/// How a lease ended (kept for clear answers to late calls).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Ended {
    Completed,
    Expired,
    /// Its shard was refused: its actions went back to pending.
    Refused,
    /// Its worker was replaced by a new one of the same name.
    Replaced,
}

/// How many ended leases are remembered for clear answers to late calls:
/// a week-long campaign ends millions, and an older one's late call just
/// hears "unknown lease" (the worker drops the batch either way).
pub const REMEMBERED_ENDED_LEASES: usize = 100_000;

/// Leases out now, and how the latest others ended.
#[derive(Debug, Default)]
pub(super) struct Leases {
    pub active: HashMap<u64, ActiveLease>,
    /// By lease id, which grows: the first is the oldest.
    pub ended: BTreeMap<u64, (String, Ended)>,
}

impl Leases {
    pub fn active_count(&self) -> usize {
        self.active.len()
    }

    fn remember_ended(&mut self, id: u64, worker: String, how: Ended) {
        self.ended.insert(id, (worker, how));
        while self.ended.len() > REMEMBERED_ENDED_LEASES {
            self.ended.pop_first();
        }
    }
}

impl Campaign {
    /// Hands out a batch of at most `max_actions` actions of one task.
    pub fn lease(&mut self, worker: &str, max_actions: u32, now_ms: i64) -> Result<LeaseOutcome> {
        self.store.check()?;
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
        self.touch(worker, now_ms);
        self.expire_leases(now_ms);
        self.sweep_workers(now_ms)?;
        let mut c = Changes::default();
        let chosen = self.choose_work(worker, max_actions as usize, &mut c);
        self.store.submit(c)?;
        let Some((task, action_ids, needs_observation)) = chosen? else {
            let n = self.tasks.len();
            if !self.phase_bootstrap() && (0..n).all(|t| self.task_finished(t)) {
                return Ok(LeaseOutcome::Done);
            }
            // Adaptive rounds wait on other workers' commits (milliseconds
            // away); the bootstrap waits on the trainer (minutes away).
            return Ok(LeaseOutcome::Retry {
                after_ms: if self.phase_bootstrap() { 1000 } else { 50 },
                reason: self.wait_reason(),
            });
        };
        if Some(task) != self.last_task.get(worker).copied() {
            self.cursor = (task + 1) % self.tasks.len();
        }
        self.last_task.insert(worker.to_string(), task);
        self.counters.next_lease += 1;
        let lease_id = self.counters.next_lease;
        let deadline = now_ms + (self.config.lease_timeout_s * 1000.0) as i64;
        let mut actions = Vec::with_capacity(action_ids.len());
        for id in &action_ids {
            self.runtime[task].pending.remove(id);
            if let Some(a) = self.actions.get_mut(id) {
                a.state = ActionState::Leased { lease: lease_id };
                actions.push((a.id, a.values, a.round, a.from_gmm));
            }
        }
        self.counters.actions_issued += actions.len() as u64;
        if needs_observation {
            self.runtime[task].observation_lease = Some(lease_id);
        }
        self.leases.active.insert(
            lease_id,
            ActiveLease {
                worker: worker.to_string(),
                task,
                uncounted: action_ids.len(),
                actions: action_ids,
                deadline_unix_ms: deadline,
                needs_observation,
            },
        );
        Ok(LeaseOutcome::Lease(GrantedLease {
            lease_id,
            task: self.tasks[task].key.clone(),
            actions,
            deadline_unix_ms: deadline,
            encoder_version: self.counters.encoder_version,
            needs_observation,
        }))
    }

    /// A task with work: the worker's previous task if it still has some
    /// (its observation and TSDF are cached there, so staying saves the
    /// set-up), else the first from the cursor on. Returns (task, actions,
    /// needs an observation first).
    fn choose_work(
        &mut self,
        worker: &str,
        max: usize,
        c: &mut Changes,
    ) -> Result<Option<(usize, Vec<u64>, bool)>> {
        let n = self.tasks.len();
        let previous = self.last_task.get(worker).copied();
        let cursor = self.cursor;
        let order = previous
            .into_iter()
            .chain((0..n).map(|step| (cursor + step) % n));
        for task in order {
            if self.tasks[task].observation.is_none() {
                if self.runtime[task].observation_lease.is_none() {
                    return Ok(Some((task, Vec::new(), true)));
                }
                continue;
            }
            if self.runtime[task].pending.is_empty() && !self.runtime[task].planning {
                self.generate(task, c)?;
            }
            let pending: Vec<u64> = self.runtime[task]
                .pending
                .iter()
                .take(max)
                .copied()
                .collect();
            if !pending.is_empty() {
                return Ok(Some((task, pending, false)));
            }
        }
        Ok(None)
    }

    /// Why a lease request finds no work.
    fn wait_reason(&self) -> String {
        if self.waiting_for_encoder() {
            return self.encoder_wait_message();
        }
        let open = self.leases.active_count();
        // Handed out (leased, or reported) but not yet in a committed shard.
        let out: u32 = self
            .runtime
            .iter()
            .flat_map(|r| r.open_by_round.values())
            .sum();
        if self.phase_bootstrap() {
            return format!(
                "the bootstrap's last {out} actions are out with workers (open leases: {open}) \
                 until their shards are committed"
            );
        }
        let planning = self.runtime.iter().filter(|r| r.planning).count();
        if planning > 0 {
            format!("the next rounds of {planning} tasks are being planned (open leases: {open})")
        } else {
            format!(
                "the next rounds start when the {out} actions out with workers are in committed \
                 shards (open leases: {open})"
            )
        }
    }

    /// Expires leases past their deadline: their uncounted actions go back
    /// to pending, to be handed out again.
    pub(super) fn expire_leases(&mut self, now_ms: i64) {
        let expired: Vec<u64> = self
            .leases
            .active
            .iter()
            .filter(|(_, l)| l.deadline_unix_ms < now_ms)
            .map(|(id, _)| *id)
            .collect();
        for id in expired {
            let returned = self.end_lease(id, super::leases::Ended::Expired);
            self.counters.lease_reissues += returned;
        }
    }

    /// Ends lease `id`: its actions that are not counted are pending again.
    /// Returns how many.
    pub(super) fn end_lease(&mut self, id: u64, how: Ended) -> u64 {
        let Some(lease) = self.leases.active.remove(&id) else {
            return 0;
        };
        let rt = &mut self.runtime[lease.task];
        if rt.observation_lease == Some(id) {
            rt.observation_lease = None;
        }
        let mut returned = 0;
        for a in &lease.actions {
            let Some(action) = self.actions.get_mut(a) else {
                continue;
            };
            match &action.state {
                ActionState::Leased { lease: l } if *l == id => {}
                ActionState::Reported { lease: l, result } if *l == id => {
                    let key = (lease.worker.clone(), result.shard.clone());
                    if let Some(ids) = self.reported.get_mut(&key) {
                        ids.retain(|x| x != a);
                        if ids.is_empty() {
                            self.reported.remove(&key);
                        }
                    }
                }
                _ => continue,
            }
            action.state = ActionState::Pending;
            rt.pending.insert(*a);
            returned += 1;
        }
        if how != Ended::Completed {
            tracing::warn!(lease = id, worker = %lease.worker, returned, reason = ?how, "lease ended; its actions will be handed out again");
        }
        self.leases.remember_ended(id, lease.worker, how);
        returned
    }

    /// The live lease `lease_id` of `worker`, or the reason it is not.
    pub(super) fn live_lease(
        &self,
        worker: &str,
        lease_id: u64,
        now_ms: i64,
    ) -> Result<&ActiveLease> {
        self.store.check()?;
        self.check_worker(worker)?;
        let held_by_other =
            || Error::FailedPrecondition(format!("lease {lease_id} is held by another worker"));
        if let Some(lease) = self.leases.active.get(&lease_id) {
            if lease.worker != worker {
                return Err(held_by_other());
            }
            if lease.deadline_unix_ms >= now_ms {
                return Ok(lease);
            }
            return Err(Error::FailedPrecondition(format!(
                "lease {lease_id} is stale: its deadline passed and its actions go to another worker"
            )));
        }
        match self.leases.ended.get(&lease_id) {
            Some((w, _)) if w != worker => Err(held_by_other()),
            Some((_, Ended::Completed)) => Err(Error::FailedPrecondition(format!(
                "lease {lease_id} is already completed"
            ))),
            Some((_, Ended::Expired)) => Err(Error::FailedPrecondition(format!(
                "lease {lease_id} is stale: its deadline passed and its actions went to another worker"
            ))),
            Some((_, Ended::Refused)) => Err(Error::FailedPrecondition(format!(
                "lease {lease_id} ended when its shard was refused"
            ))),
            Some((_, Ended::Replaced)) => Err(Error::FailedPrecondition(format!(
                "lease {lease_id} ended when its worker was replaced"
            ))),
            None => Err(Error::NotFound(format!(
                "unknown lease {lease_id} (leases do not survive a coordinator restart)"
            ))),
        }
    }

    /// Pushes a lease's deadline out.
    pub fn extend(&mut self, worker: &str, lease_id: u64, now_ms: i64) -> Result<i64> {
        self.live_lease(worker, lease_id, now_ms)?;
        self.touch(worker, now_ms);
        let deadline = now_ms + (self.config.lease_timeout_s * 1000.0) as i64;
        if let Some(l) = self.leases.active.get_mut(&lease_id) {
            l.deadline_unix_ms = deadline;
        }
        Ok(deadline)
    }
}
