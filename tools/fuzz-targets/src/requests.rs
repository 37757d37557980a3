//! The coordinator's request handling, driven by bytes: each input is a
//! sequence of requests (the first byte of each picks the call, the next
//! ones its arguments, out-of-range values included) against a fresh
//! campaign. Besides never panicking, the campaign must never count more
//! actions than it has, nor change its counts on a refused request.

use actaim_coordinator::campaign::GrantedLease;
use actaim_coordinator::config::TaskSelection;
use actaim_coordinator::{Campaign, CampaignConfig, LeaseOutcome, ReportedResult};
use actaim_objects::Category;

const SHA: &str = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";

fn config() -> CampaignConfig {
    let mut c = CampaignConfig {
        tasks: TaskSelection {
            categories: vec![Category::Door],
            instances: vec![0],
            states: vec![0, 1],
            views: vec![2],
            train_split_only: true,
            ..TaskSelection::default()
        },
        rounds: 2,
        bootstrap_actions_per_task: 2,
        lease_timeout_s: 1.0,
        max_batch: 4,
        ..CampaignConfig::default()
    };
    c.sampler.actions_per_round = 3;
    c
}

/// The bytes, read one value at a time (zeros once they run out).
struct Input<'a>(&'a [u8]);

impl Input<'_> {
    fn u8(&mut self) -> u8 {
        let (first, rest) = self.0.split_first().unwrap_or((&0, &[]));
        self.0 = rest;
        *first
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn f32(&mut self) -> f32 {
        f32::from_bits(self.u32())
    }
    fn text(&mut self) -> String {
        let n = usize::from(self.u8() % 16);
        (0..n).map(|_| char::from(self.u8() % 96 + 32)).collect()
    }
}

/// Runs the requests `data` encodes.
pub fn requests(data: &[u8]) {
    let Some(dir) = super::scratch() else {
        return;
    };
    let Ok(mut c) = Campaign::open(config(), dir.path()) else {
        return;
    };
    let mut input = Input(data);
    let mut now: i64 = 0;
    let mut workers: Vec<String> = Vec::new();
    let mut leases: Vec<(String, GrantedLease)> = Vec::new();
    let total = c.status().actions_total;
    for _ in 0..256 {
        if input.0.is_empty() {
            break;
        }
        now += i64::from(input.u8()) * 10;
        let before = c.status();
        let worker = match input.u8() % 4 {
            0 => input.text(),
            k => workers
                .get(usize::from(k) % workers.len().max(1))
                .cloned()
                .unwrap_or_default(),
        };
        let lease = leases
            .get(usize::from(input.u8()) % leases.len().max(1))
            .cloned();
        let lease_id = match (&lease, input.u8() % 3) {
            (Some((_, l)), 0 | 1) => l.lease_id,
            _ => u64::from(input.u32()),
        };
        let refused = match input.u8() % 9 {
            0 => match c.register_worker(&input.text(), input.u32(), now) {
                Ok(id) => {
                    workers.push(id);
                    false
                }
                Err(_) => true,
            },
            1 => match c.lease(&worker, input.u32() % 8, now) {
                Ok(LeaseOutcome::Lease(l)) => {
                    leases.push((worker.clone(), l));
                    false
                }
                Ok(_) => false,
                Err(_) => true,
            },
            2 => {
                let n = usize::from(input.u8()) * 3 + usize::from(input.u8() % 3);
                let points: Vec<f32> = (0..n).map(|_| input.f32()).collect();
                let eye = [input.f32(), input.f32(), input.f32()];
                c.report_observation(&worker, lease_id, &points, &eye, now)
                    .is_err()
            }
            3 => {
                let ids: Vec<u64> = match &lease {
                    Some((_, l)) => l.actions.iter().map(|a| a.0).collect(),
                    None => vec![u64::from(input.u32())],
                };
                let shard = input.text();
                let results: Vec<ReportedResult> = ids
                    .iter()
                    .enumerate()
                    .map(|(i, id)| ReportedResult {
                        action_id: *id,
                        label: input.u8() % 2 == 0,
                        embedding_change: input.f32(),
                        labeled: input.u8() % 2 == 0,
                        shard: shard.clone(),
                        index_in_shard: i as u64,
                    })
                    .collect();
                c.report(&worker, lease_id, &results, now).is_err()
            }
            4 => {
                let shard = input.text();
                let bytes = u64::from(input.u32());
                let n = u64::from(input.u8() % 6);
                let sha = if input.u8() % 4 == 0 {
                    input.text()
                } else {
                    SHA.to_string()
                };
                let location = input.text();
                c.commit_shard(&worker, &shard, bytes, n, &location, &sha, now)
                    .is_err()
            }
            5 => c.extend(&worker, lease_id, now).is_err(),
            6 => {
                let n = usize::from(input.u8());
                c.publish_encoder(vec![1; n]).is_err()
            }
            7 => {
                let planned = c
                    .rounds_to_plan()
                    .unwrap_or_default()
                    .into_iter()
                    .map(actaim_coordinator::campaign::RoundInputs::plan)
                    .collect();
                let _ = c.install_planned(planned);
                false
            }
            _ => {
                drop(c);
                let Ok(reopened) = Campaign::open(config(), dir.path()) else {
                    return;
                };
                c = reopened;
                leases.clear();
                false
            }
        };
        let after = c.status();
        assert!(after.actions_completed <= total, "{after:?}");
        if refused {
            assert_eq!(
                (before.actions_completed, before.successes),
                (after.actions_completed, after.successes),
                "a refused request changed the counts"
            );
        }
    }
}
