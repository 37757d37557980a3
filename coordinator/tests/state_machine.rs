//! A property test of the campaign's state machine: random interleavings of
//! register, lease, extend, report, commit, expiry, round planning, encoder
//! publishing, bad requests and restarts never count an action twice, never
//! lose one, and a campaign driven on from any such state always finishes.
//!
//! What counts is what a reader would see: the model keeps, like a worker,
//! the shard files whose commit was acknowledged (a refused one is deleted),
//! and checks that those files hold every action at most once, and at the
//! end exactly once, and that the campaign's counts equal their contents.
//!
//! `PROPTEST_CASES` raises the number of cases (CI runs the default below).

#![allow(clippy::unwrap_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use actaim_coordinator::campaign::{GrantedLease, RoundInputs};
use actaim_coordinator::config::TaskSelection;
use actaim_coordinator::{Campaign, CampaignConfig, LeaseOutcome, ReportedResult};
use actaim_objects::Category;
use proptest::prelude::*;

const SHA: &str = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";
const LEASE_MS: i64 = 1000;
const NAMES: [&str; 3] = ["a", "b", "c"];

fn config() -> CampaignConfig {
    let mut c = CampaignConfig {
        tasks: TaskSelection {
            categories: vec![Category::StorageFurniture, Category::Door],
            instances: vec![0],
            states: vec![0],
            views: vec![2],
            train_split_only: true,
            ..TaskSelection::default()
        },
        rounds: 2,
        bootstrap_actions_per_task: 2,
        lease_timeout_s: LEASE_MS as f32 / 1000.0,
        max_batch: 4,
        ..CampaignConfig::default()
    };
    c.sampler.actions_per_round = 3;
    c
}

fn points() -> Vec<f32> {
    (0..40)
        .flat_map(|i| [0.3, -0.2 + i as f32 * 0.01, 0.5])
        .collect()
}

/// One step of a random history.
#[derive(Clone, Debug)]
enum Op {
    Register(usize),
    Lease(usize, u32),
    Observe(usize),
    /// Report the first `n` actions (all when larger) of the worker's
    /// oldest held lease into a new shard.
    Report(usize, usize),
    /// Commit the worker's oldest reported shard, honestly or claiming one
    /// interaction more than it holds.
    Commit(usize, bool),
    Extend(usize),
    /// The worker drops its oldest lease without a word (a crash).
    Forget(usize),
    Advance(i64),
    /// Planning starts off the lock; its result is installed by
    /// `FinishPlanning`, possibly after a restart.
    StartPlanning,
    FinishPlanning,
    Publish,
    Restart,
    /// Requests with bad arguments: refused, never a panic or a change.
    Garbage(usize, u8),
}

fn op() -> impl Strategy<Value = Op> {
    let w = 0..NAMES.len();
    prop_oneof![
        2 => w.clone().prop_map(Op::Register),
        6 => (w.clone(), 1u32..=4).prop_map(|(w, n)| Op::Lease(w, n)),
        3 => w.clone().prop_map(Op::Observe),
        5 => (w.clone(), 1usize..=4).prop_map(|(w, n)| Op::Report(w, n)),
        5 => (w.clone(), prop::bool::weighted(0.9)).prop_map(|(w, h)| Op::Commit(w, h)),
        2 => w.clone().prop_map(Op::Extend),
        1 => w.clone().prop_map(Op::Forget),
        3 => (0i64..(2 * LEASE_MS)).prop_map(Op::Advance),
        2 => Just(Op::StartPlanning),
        2 => Just(Op::FinishPlanning),
        1 => Just(Op::Publish),
        1 => Just(Op::Restart),
        2 => (w, any::<u8>()).prop_map(|(w, k)| Op::Garbage(w, k)),
    ]
}

/// A worker as the model sees it: its id, its leases, the shards it wrote
/// and reported into but has not committed yet.
#[derive(Default)]
struct Worker {
    id: Option<String>,
    leases: Vec<GrantedLease>,
    /// (lease id, shard name, action ids in it).
    written: Vec<(u64, String, Vec<u64>)>,
}

struct Model {
    dir: tempfile::TempDir,
    campaign: Option<Campaign>,
    now: i64,
    workers: Vec<Worker>,
    next_shard: u64,
    /// Shards whose commit was acknowledged: what a reader would read.
    kept: BTreeMap<String, Vec<u64>>,
    planning: Vec<RoundInputs>,
}

fn scratch_dir() -> tempfile::TempDir {
    // fsyncs in memory when it can: every commit waits on one.
    tempfile::tempdir_in(Path::new("/dev/shm")).unwrap_or_else(|_| tempfile::tempdir().unwrap())
}

impl Model {
    fn new() -> Self {
        let dir = scratch_dir();
        let campaign = Some(Campaign::open(config(), dir.path()).unwrap());
        Self {
            dir,
            campaign,
            now: 0,
            workers: (0..NAMES.len()).map(|_| Worker::default()).collect(),
            next_shard: 0,
            kept: BTreeMap::new(),
            planning: Vec::new(),
        }
    }

    fn c(&mut self) -> &mut Campaign {
        self.campaign.as_mut().unwrap()
    }

    fn tick(&mut self) -> i64 {
        self.now += 1;
        self.now
    }

    fn apply(&mut self, op: &Op) {
        let now = self.tick();
        match *op {
            Op::Register(w) => {
                if let Ok(id) = self.c().register_worker(NAMES[w], 1, now) {
                    // The old process of this name is gone with its files
                    // that were never committed.
                    self.workers[w] = Worker {
                        id: Some(id),
                        ..Worker::default()
                    };
                }
            }
            Op::Lease(w, n) => {
                let Some(id) = self.workers[w].id.clone() else {
                    return;
                };
                if let Ok(LeaseOutcome::Lease(l)) = self.c().lease(&id, n, now) {
                    self.workers[w].leases.push(l);
                }
            }
            Op::Observe(w) => {
                let Some(id) = self.workers[w].id.clone() else {
                    return;
                };
                let Some(pos) = self.workers[w]
                    .leases
                    .iter()
                    .position(|l| l.needs_observation)
                else {
                    return;
                };
                let l = self.workers[w].leases.remove(pos);
                let _ =
                    self.c()
                        .report_observation(&id, l.lease_id, &points(), &[2.0, 0.0, 1.0], now);
            }
            Op::Report(w, n) => {
                let Some(id) = self.workers[w].id.clone() else {
                    return;
                };
                let Some(pos) = self.workers[w]
                    .leases
                    .iter()
                    .position(|l| !l.needs_observation)
                else {
                    return;
                };
                let l = self.workers[w].leases[pos].clone();
                self.next_shard += 1;
                let shard = format!("s{}", self.next_shard);
                let results: Vec<ReportedResult> = l
                    .actions
                    .iter()
                    .take(n)
                    .enumerate()
                    .map(|(i, a)| ReportedResult {
                        action_id: a.0,
                        label: a.0 % 2 == 0,
                        embedding_change: (a.0 % 7) as f32 * 0.1,
                        labeled: l.encoder_version > 0,
                        shard: shard.clone(),
                        index_in_shard: i as u64,
                    })
                    .collect();
                if self.c().report(&id, l.lease_id, &results, now).is_ok() {
                    let ids = results.iter().map(|r| r.action_id).collect();
                    self.workers[w].written.push((l.lease_id, shard, ids));
                    if n >= l.actions.len() {
                        self.workers[w].leases.remove(pos);
                    }
                }
            }
            Op::Commit(w, honest) => {
                let Some(id) = self.workers[w].id.clone() else {
                    return;
                };
                if self.workers[w].written.is_empty() {
                    return;
                }
                let (_, shard, ids) = self.workers[w].written.remove(0);
                let claimed = ids.len() as u64 + u64::from(!honest);
                let location = format!("/shards/{shard}.mcap");
                // Refused: the worker deletes the file.
                if self
                    .c()
                    .commit_shard(&id, &shard, 100, claimed, &location, SHA, now)
                    .is_ok()
                {
                    assert!(honest, "a dishonest commit of {shard} was accepted");
                    let key = format!("{id}/{shard}");
                    assert!(
                        self.kept.insert(key, ids).is_none(),
                        "{shard} acknowledged twice as new"
                    );
                }
            }
            Op::Extend(w) => {
                let Some(id) = self.workers[w].id.clone() else {
                    return;
                };
                if let Some(l) = self.workers[w].leases.first().map(|l| l.lease_id) {
                    let _ = self.c().extend(&id, l, now);
                }
            }
            Op::Forget(w) => {
                if !self.workers[w].leases.is_empty() {
                    self.workers[w].leases.remove(0);
                }
            }
            Op::Advance(ms) => self.now += ms,
            Op::StartPlanning => {
                let inputs = self.c().rounds_to_plan().unwrap();
                self.planning.extend(inputs);
            }
            Op::FinishPlanning => {
                let planned = std::mem::take(&mut self.planning)
                    .into_iter()
                    .map(RoundInputs::plan)
                    .collect();
                let _ = self.c().install_planned(planned);
            }
            Op::Publish => {
                let _ = self.c().publish_encoder(vec![1, 2, 3]);
            }
            Op::Restart => {
                // The old process is gone: drop it before the new one opens
                // the same redb (a crash releases the file lock too).
                self.campaign = None;
                self.campaign = Some(Campaign::open(config(), self.dir.path()).unwrap());
            }
            Op::Garbage(w, k) => self.garbage(w, k, now),
        }
        self.check_invariants();
    }

    /// A bad request of kind `k`: it must be refused and change nothing
    /// that counts.
    fn garbage(&mut self, w: usize, k: u8, now: i64) {
        let before = self.c().status();
        let id = self.workers[w].id.clone().unwrap_or_else(|| "w999".into());
        let lease = self.workers[w].leases.first().cloned();
        let action = lease.as_ref().and_then(|l| l.actions.first().map(|a| a.0));
        let bad = |change: f32, shard: &str| ReportedResult {
            action_id: action.unwrap_or(u64::MAX),
            label: true,
            embedding_change: change,
            labeled: true,
            shard: shard.into(),
            index_in_shard: 0,
        };
        let lease_id = lease.as_ref().map_or(u64::MAX, |l| l.lease_id);
        let c = self.c();
        let refused = match k % 8 {
            0 => c.lease(&id, 0, now).is_err(),
            1 => c.lease(&id, 1000, now).is_err(),
            2 => c.lease("nobody", 1, now).is_err(),
            3 => c.report(&id, lease_id, &[bad(f32::NAN, "g")], now).is_err(),
            4 => c.report(&id, lease_id, &[bad(-1.0, "g")], now).is_err(),
            5 => c.report(&id, lease_id, &[bad(0.1, "../g")], now).is_err(),
            6 => c
                .commit_shard(&id, "g", 100, 1, "/g.mcap", "not-hex", now)
                .is_err(),
            _ => c
                .report_observation(&id, lease_id, &[f32::NAN; 6], &[0.0; 3], now)
                .is_err(),
        };
        assert!(refused, "a bad request of kind {} was accepted", k % 8);
        let after = self.c().status();
        assert_eq!(
            (before.actions_completed, before.successes),
            (after.actions_completed, after.successes),
            "a refused request changed the counts"
        );
    }

    /// What readers see holds each action at most once, and the campaign
    /// counted exactly what they see.
    fn check_invariants(&mut self) {
        let mut seen = BTreeSet::new();
        for (shard, ids) in &self.kept {
            for id in ids {
                assert!(seen.insert(*id), "action {id} twice (again in {shard})");
            }
        }
        let s = self.c().status();
        assert_eq!(
            s.actions_completed,
            seen.len() as u64,
            "the campaign's count differs from the acknowledged shards"
        );
        assert!(s.actions_completed <= s.actions_total);
    }

    /// Drives the campaign on with one honest worker (and the trainer's
    /// encoder when it waits for one) until it is done.
    fn finish(&mut self) {
        let planned = std::mem::take(&mut self.planning)
            .into_iter()
            .map(RoundInputs::plan)
            .collect();
        let _ = self.c().install_planned(planned);
        let now = self.tick();
        let id = self.c().register_worker("finisher", 1, now).unwrap();
        for _ in 0..10_000 {
            // Time passes: what the crashed workers held expires.
            self.now += LEASE_MS / 4;
            let now = self.now;
            if self.c().status().phase == "waiting_for_encoder" {
                self.c().publish_encoder(vec![4, 5, 6]).unwrap();
            }
            let planned = self
                .c()
                .rounds_to_plan()
                .unwrap()
                .into_iter()
                .map(RoundInputs::plan)
                .collect();
            self.c().install_planned(planned).unwrap();
            match self.c().lease(&id, 4, now).unwrap() {
                LeaseOutcome::Done => {
                    self.check_invariants();
                    return;
                }
                LeaseOutcome::Retry { .. } => {}
                LeaseOutcome::Lease(l) if l.needs_observation => {
                    self.c()
                        .report_observation(&id, l.lease_id, &points(), &[2.0, 0.0, 1.0], now)
                        .unwrap();
                }
                LeaseOutcome::Lease(l) => {
                    self.next_shard += 1;
                    let shard = format!("f{}", self.next_shard);
                    let results: Vec<ReportedResult> = l
                        .actions
                        .iter()
                        .enumerate()
                        .map(|(i, a)| ReportedResult {
                            action_id: a.0,
                            label: a.0 % 3 == 0,
                            embedding_change: 0.2,
                            labeled: l.encoder_version > 0,
                            shard: shard.clone(),
                            index_in_shard: i as u64,
                        })
                        .collect();
                    self.c().report(&id, l.lease_id, &results, now).unwrap();
                    let n = results.len() as u64;
                    let location = format!("/shards/{shard}.mcap");
                    let counted = self
                        .c()
                        .commit_shard(&id, &shard, 100, n, &location, SHA, now)
                        .unwrap();
                    assert_eq!(counted, n);
                    self.kept.insert(
                        format!("{id}/{shard}"),
                        results.iter().map(|r| r.action_id).collect(),
                    );
                }
            }
            self.check_invariants();
        }
        panic!("the campaign did not finish: {:?}", self.c().status());
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        max_shrink_iters: 2000,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn no_history_counts_an_action_twice_or_loses_one(ops in prop::collection::vec(op(), 1..80)) {
        let mut m = Model::new();
        for op in &ops {
            m.apply(op);
        }
        m.finish();
        let total = m.c().status().actions_total;
        let all: BTreeSet<u64> = m.kept.values().flatten().copied().collect();
        prop_assert_eq!(all.len() as u64, total, "every action counted once at the end");
        // And it is all on disk: a restart reads back the same counts.
        let before = m.c().status();
        m.apply(&Op::Restart);
        let after = m.c().status();
        prop_assert_eq!(
            (before.phase, before.actions_completed, before.successes),
            (after.phase, after.actions_completed, after.successes)
        );
    }
}
