//! Results coming back: a task's observation, reported action results, and
//! the shard commit that counts them, exactly once.
//!
//! A report only records results in memory, under its live lease. The
//! shard commit then counts them all or none, and writes the shard record,
//! the counted actions and their tasks in one durable transaction: there is
//! no moment at which a shard is known but its actions are not counted.

use super::leases::Ended;
use super::{Campaign, MAX_OBSERVATION_POINTS, ReportedResult, shard_key};
use crate::error::{Error, Result};
use crate::records::{ActionOutcome, ActionState, BOOTSTRAP_ROUND, ShardRecord};
use crate::store::{Changes, Durable};

fn check_shard_name(shard: &str) -> Result<()> {
    if shard.is_empty() || shard.len() > 200 || shard.contains('/') {
        return Err(Error::InvalidArgument(format!("bad shard name '{shard}'")));
    }
    Ok(())
}

/// The longest object URL a commit may name.
const MAX_LOCATION_BYTES: usize = 2048;

/// The largest shard a commit may name (workers rotate at 64 MB; readers
/// hold one shard's index in memory).
pub const MAX_SHARD_BYTES: u64 = 4 << 30;

/// A commit names a stored object: its URL, its size and its checksum.
fn check_object(location: &str, bytes: u64, sha256: &str) -> Result<()> {
    if location.is_empty() || location.len() > MAX_LOCATION_BYTES {
        return Err(Error::InvalidArgument(format!(
            "a shard's location must be its object's URL (1 to {MAX_LOCATION_BYTES} bytes)"
        )));
    }
    if bytes == 0 {
        return Err(Error::InvalidArgument(
            "a shard of 0 bytes: upload it before committing".into(),
        ));
    }
    if bytes > MAX_SHARD_BYTES {
        return Err(Error::InvalidArgument(format!(
            "a shard of {bytes} bytes: at most {MAX_SHARD_BYTES} (rotate shards sooner)"
        )));
    }
    let hex = sha256.len() == 64
        && sha256
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
    if !hex {
        return Err(Error::InvalidArgument(format!(
            "sha256 must be 64 lowercase hex digits, got {sha256:?}"
        )));
    }
    Ok(())
}

fn check_observation(points: &[f32], eye: &[f32]) -> Result<[f32; 3]> {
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
    Ok([*ex, *ey, *ez])
}

impl Campaign {
    /// Stores the task's visible points (x y z flattened) and camera eye.
    pub fn report_observation(
        &mut self,
        worker: &str,
        lease_id: u64,
        points: &[f32],
        eye: &[f32],
        now_ms: i64,
    ) -> Result<()> {
        let lease = self.live_lease(worker, lease_id, now_ms)?;
        if !lease.needs_observation {
            return Err(Error::FailedPrecondition(format!(
                "lease {lease_id} did not ask for an observation"
            )));
        }
        let task = lease.task;
        let eye = check_observation(points, eye)?;
        self.touch(worker, now_ms);
        let observation = (
            points.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect(),
            eye,
        );
        let mut c = Changes::default();
        c.observation(task, &observation)?;
        self.store.submit(c)?;
        self.tasks[task].observation = Some(observation);
        self.round_may_start.insert(task);
        self.end_lease(lease_id, Ended::Completed);
        Ok(())
    }

    /// Records results under a live lease; they count when their shard is
    /// committed. A repeated report of the same result is accepted and
    /// changes nothing. Returns how many were new.
    pub fn report(
        &mut self,
        worker: &str,
        lease_id: u64,
        results: &[ReportedResult],
        now_ms: i64,
    ) -> Result<u32> {
        self.touch(worker, now_ms);
        let lease = self.live_lease(worker, lease_id, now_ms)?;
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
            check_shard_name(&r.shard)
                .map_err(|e| Error::InvalidArgument(format!("action {}: {e}", r.action_id)))?;
            if self.shards.contains_key(&shard_key(worker, &r.shard)) {
                return Err(Error::FailedPrecondition(format!(
                    "action {}: shard '{}' is already committed",
                    r.action_id, r.shard
                )));
            }
        }
        // Check every result before changing anything: all or nothing.
        let outcome = |r: &ReportedResult| ActionOutcome {
            label: r.label,
            embedding_change: r.embedding_change,
            labeled: r.labeled,
            shard: r.shard.clone(),
            index_in_shard: r.index_in_shard,
            worker: worker.to_string(),
        };
        for r in results {
            match self.actions.get(&r.action_id).map(|a| &a.state) {
                Some(ActionState::Leased { lease }) if *lease == lease_id => {}
                Some(ActionState::Reported { lease, result })
                    if *lease == lease_id && *result == outcome(r) => {}
                _ => {
                    return Err(Error::FailedPrecondition(format!(
                        "action {} was already reported differently or counted",
                        r.action_id
                    )));
                }
            }
        }
        let mut accepted = 0;
        for r in results {
            let Some(action) = self.actions.get_mut(&r.action_id) else {
                continue;
            };
            if matches!(action.state, ActionState::Leased { .. }) {
                action.state = ActionState::Reported {
                    lease: lease_id,
                    result: outcome(r),
                };
                self.reported
                    .entry((worker.to_string(), r.shard.clone()))
                    .or_default()
                    .push(r.action_id);
                accepted += 1;
            }
        }
        Ok(accepted)
    }

    /// A worker's shard file is complete: the results reported into it
    /// count, once the returned commit is on disk. Returns how many.
    #[allow(clippy::too_many_arguments)] // the commit's fields, as the RPC has them
    pub fn commit_shard(
        &mut self,
        worker: &str,
        shard: &str,
        bytes: u64,
        interactions: u64,
        location: &str,
        sha256: &str,
        now_ms: i64,
    ) -> Result<u64> {
        let (counted, durable) = self.commit_shard_deferred(
            worker,
            shard,
            bytes,
            interactions,
            location,
            sha256,
            now_ms,
        )?;
        if let Some(d) = durable {
            d.wait()?;
        }
        Ok(counted)
    }

    /// [`Campaign::commit_shard`] without the wait: the caller waits on the
    /// receipt (outside the lock) before it acknowledges the commit. All or
    /// nothing: a shard that does not hold exactly the results reported
    /// into it under live leases is refused (and must be deleted), and the
    /// leases behind it end, their actions pending again.
    #[allow(clippy::too_many_arguments)] // the commit's fields, as the RPC has them
    pub fn commit_shard_deferred(
        &mut self,
        worker: &str,
        shard: &str,
        bytes: u64,
        interactions: u64,
        location: &str,
        sha256: &str,
        now_ms: i64,
    ) -> Result<(u64, Option<Durable>)> {
        self.store.check()?;
        self.check_worker(worker)?;
        check_shard_name(shard)?;
        check_object(location, bytes, sha256)?;
        self.touch(worker, now_ms);
        let key = shard_key(worker, shard);
        if let Some(existing) = self.shards.get(&key) {
            if existing.interactions == interactions
                && existing.bytes == bytes
                && existing.sha256 == sha256
            {
                return Ok((0, None));
            }
            return Err(Error::FailedPrecondition(format!(
                "shard '{shard}' is already committed"
            )));
        }
        let index_key = (worker.to_string(), shard.to_string());
        let ids = self.reported.get(&index_key).cloned().unwrap_or_default();
        let live = ids.len() as u64;
        if live != interactions {
            let mut leases: Vec<u64> = ids
                .iter()
                .filter_map(|a| match self.actions.get(a).map(|x| &x.state) {
                    Some(ActionState::Reported { lease, .. }) => Some(*lease),
                    _ => None,
                })
                .collect();
            leases.sort_unstable();
            leases.dedup();
            for l in leases {
                self.end_lease(l, Ended::Refused);
            }
            return Err(Error::FailedPrecondition(format!(
                "shard '{shard}' holds {interactions} interactions but {live} reported results of live leases; delete it"
            )));
        }
        self.reported.remove(&index_key);
        let mut c = Changes::durable();
        let mut touched = std::collections::BTreeSet::new();
        for id in &ids {
            touched.extend(self.count(*id, &mut c)?);
        }
        for t in touched {
            c.task(t, &self.tasks[t])?;
        }
        let record = ShardRecord {
            shard: shard.to_string(),
            worker: worker.to_string(),
            location: location.to_string(),
            bytes,
            interactions,
            committed_unix_ms: now_ms,
            sha256: sha256.to_string(),
        };
        c.shard(&key, &record)?;
        c.meta("counters", &self.counters)?;
        self.shards.insert(key, record);
        let durable = self.submit_durable(c)?;
        Ok((live, Some(durable)))
    }

    /// Counts one reported action: Done, its task's tallies, its lease.
    /// Returns its task (whose record the caller writes).
    fn count(&mut self, id: u64, c: &mut Changes) -> Result<Option<usize>> {
        let Some(a) = self.actions.get_mut(&id) else {
            return Ok(None);
        };
        let ActionState::Reported { lease, result } = a.state.clone() else {
            return Ok(None);
        };
        let labeled_success = result.labeled && result.label;
        a.state = ActionState::Done { result };
        c.action(id, a)?;
        let (task, round, values) = (a.task, a.round, a.values);
        let t = &mut self.tasks[task];
        t.completed += 1;
        if labeled_success {
            t.positives += 1;
            if round != BOOTSTRAP_ROUND {
                t.successes.push(values);
            }
        }
        if let Some(open) = self.runtime[task].open_by_round.get_mut(&round) {
            *open = open.saturating_sub(1);
            if *open == 0 {
                self.round_may_start.insert(task);
            }
        }
        let finished = self.leases.active.get_mut(&lease).is_some_and(|l| {
            l.uncounted = l.uncounted.saturating_sub(1);
            l.uncounted == 0
        });
        if finished {
            self.end_lease(lease, Ended::Completed);
        }
        Ok(Some(task))
    }
}
