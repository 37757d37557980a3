//! The state machine without the network: schedules, leases, exactly-once
//! counting, expiry, restart.

#![allow(clippy::unwrap_used)]

use actaim_coordinator::config::TaskSelection;
use actaim_coordinator::{Campaign, CampaignConfig, Error, LeaseOutcome, ReportedResult};
use actaim_objects::Category;

/// A checksum the tests commit with (the coordinator checks its form only).
const SHA: &str = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";

fn tiny() -> CampaignConfig {
    let mut c = CampaignConfig {
        tasks: TaskSelection {
            categories: vec![Category::StorageFurniture],
            instances: vec![0],
            states: vec![0],
            views: vec![2],
            train_split_only: true,
            ..TaskSelection::default()
        },
        rounds: 2,
        bootstrap_actions_per_task: 3,
        lease_timeout_s: 10.0,
        max_batch: 8,
        ..CampaignConfig::default()
    };
    c.sampler.actions_per_round = 4;
    c
}

fn points() -> Vec<f32> {
    (0..50)
        .flat_map(|i| [0.3, -0.2 + i as f32 * 0.008, 0.5])
        .collect()
}

fn lease(c: &mut Campaign, w: &str, now: i64) -> actaim_coordinator::campaign::GrantedLease {
    match c.lease(w, 8, now).unwrap() {
        LeaseOutcome::Lease(l) => l,
        other => panic!("expected a lease, got {other:?}"),
    }
}

fn results(
    l: &actaim_coordinator::campaign::GrantedLease,
    shard: &str,
    label: bool,
) -> Vec<ReportedResult> {
    l.actions
        .iter()
        .enumerate()
        .map(|(i, a)| ReportedResult {
            action_id: a.0,
            label,
            embedding_change: if label { 0.5 } else { 0.01 },
            labeled: l.encoder_version > 0,
            shard: shard.into(),
            index_in_shard: i as u64,
        })
        .collect()
}

#[test]
fn a_campaign_runs_bootstrap_then_rounds_and_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = Campaign::open(tiny(), dir.path()).unwrap();
    let w = c.register_worker("test", 1, 0).unwrap();
    let obs = lease(&mut c, &w, 0);
    assert!(obs.needs_observation && obs.actions.is_empty());
    c.report_observation(&w, obs.lease_id, &points(), &[2.0, 0.0, 1.0], 1)
        .unwrap();
    let boot = lease(&mut c, &w, 2);
    assert_eq!(boot.actions.len(), 3);
    assert_eq!(boot.encoder_version, 0);
    c.report(&w, boot.lease_id, &results(&boot, "s0", false), 3)
        .unwrap();
    assert_eq!(
        c.commit_shard(&w, "s0", 100, 3, "/x/s0.mcap", SHA, 4)
            .unwrap(),
        3
    );
    assert_eq!(c.status().phase, "waiting_for_encoder");
    // The worker is told why it waits and how to end the wait.
    match c.lease(&w, 8, 5).unwrap() {
        LeaseOutcome::Retry { reason, .. } => {
            assert!(reason.starts_with("waiting for an encoder"), "{reason}");
            assert!(reason.contains("3 interactions"), "{reason}");
            assert!(
                reason.contains("--publish") && reason.contains("--encoder FILE"),
                "{reason}"
            );
        }
        other => panic!("expected a retry, got {other:?}"),
    }
    assert_eq!(c.publish_encoder(vec![1, 2, 3]).unwrap(), 1);
    // Round 0: 4 random actions, labeled.
    let r0 = lease(&mut c, &w, 6);
    assert_eq!(r0.actions.len(), 4);
    assert!(r0.actions.iter().all(|a| a.2 == 0 && !a.3));
    c.report(&w, r0.lease_id, &results(&r0, "s1", true), 7)
        .unwrap();
    // Round 1 waits for round 0 to count.
    match c.lease(&w, 8, 8).unwrap() {
        LeaseOutcome::Retry { reason, .. } => {
            assert_eq!(
                reason,
                "the next rounds start when the 4 actions out with workers are in committed \
                 shards (open leases: 1)"
            );
        }
        other => panic!("expected a retry, got {other:?}"),
    }
    c.commit_shard(&w, "s1", 100, 4, "/x/s1.mcap", SHA, 9)
        .unwrap();
    let r1 = lease(&mut c, &w, 10);
    assert_eq!(r1.actions.len(), 4);
    assert!(r1.actions.iter().all(|a| a.2 == 1));
    assert!(r1.actions.iter().any(|a| a.3), "round 1 draws from the GMM");
    c.report(&w, r1.lease_id, &results(&r1, "s2", false), 11)
        .unwrap();
    c.commit_shard(&w, "s2", 100, 4, "/x/s2.mcap", SHA, 12)
        .unwrap();
    assert_eq!(c.lease(&w, 8, 13).unwrap(), LeaseOutcome::Done);
    let s = c.status();
    assert_eq!(
        (s.phase.as_str(), s.actions_completed, s.successes),
        ("done", 11, 4)
    );
    assert_eq!(c.shards().len(), 3);
}

#[test]
fn an_expired_lease_is_reissued_and_its_late_report_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = tiny();
    config.bootstrap_actions_per_task = 0;
    let mut c = Campaign::open(config, dir.path()).unwrap();
    c.publish_encoder(vec![0]).unwrap();
    let a = c.register_worker("a", 1, 0).unwrap();
    let b = c.register_worker("b", 1, 0).unwrap();
    let obs = lease(&mut c, &a, 0);
    c.report_observation(&a, obs.lease_id, &points(), &[2.0, 0.0, 1.0], 1)
        .unwrap();
    let first = lease(&mut c, &a, 2);
    // a goes silent past the deadline; b gets the same actions.
    let second = lease(&mut c, &b, 2 + 10_001);
    let ids = |l: &actaim_coordinator::campaign::GrantedLease| {
        l.actions.iter().map(|x| x.0).collect::<Vec<_>>()
    };
    assert_eq!(ids(&first), ids(&second));
    assert_eq!(c.status().lease_reissues, 4);
    let late = c.report(&a, first.lease_id, &results(&first, "a0", true), 10_010);
    assert!(
        matches!(late, Err(Error::FailedPrecondition(ref m)) if m.contains("stale")),
        "{late:?}"
    );
    c.report(&b, second.lease_id, &results(&second, "b0", true), 10_011)
        .unwrap();
    assert_eq!(
        c.commit_shard(&b, "b0", 10, 4, "b0", SHA, 10_012).unwrap(),
        4
    );
    // a's shard of the same actions is refused: nothing counts twice.
    assert!(c.commit_shard(&a, "a0", 10, 4, "a0", SHA, 10_013).is_err());
    assert_eq!(c.status().actions_completed, 4);
}

#[test]
fn a_restart_resumes_with_nothing_lost_or_counted_twice() {
    let dir = tempfile::tempdir().unwrap();
    let (w, pending) = {
        let mut c = Campaign::open(tiny(), dir.path()).unwrap();
        let w = c.register_worker("w", 1, 0).unwrap();
        let obs = lease(&mut c, &w, 0);
        c.report_observation(&w, obs.lease_id, &points(), &[2.0, 0.0, 1.0], 1)
            .unwrap();
        let boot = lease(&mut c, &w, 2);
        c.report(&w, boot.lease_id, &results(&boot, "s0", false), 3)
            .unwrap();
        c.commit_shard(&w, "s0", 1, 3, "s0", SHA, 4).unwrap();
        (w, c.status())
    };
    let c = Campaign::open(tiny(), dir.path()).unwrap();
    let s = c.status();
    assert_eq!(s.actions_completed, pending.actions_completed);
    assert_eq!(c.shards().len(), 1);
    assert!(c.status().workers >= 1, "{w} is remembered");
    drop(c);
    // Another campaign cannot be started on the same data.
    let mut other = tiny();
    other.rounds = 3;
    assert!(matches!(
        Campaign::open(other, dir.path()),
        Err(Error::Config(_))
    ));
}

#[test]
fn bad_requests_say_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = Campaign::open(tiny(), dir.path()).unwrap();
    assert!(matches!(c.lease("nobody", 1, 0), Err(Error::NotFound(_))));
    let w = c.register_worker("w", 1, 0).unwrap();
    assert!(matches!(c.lease(&w, 0, 0), Err(Error::InvalidArgument(_))));
    let e = c.lease(&w, 1000, 0).unwrap_err().to_string();
    assert!(e.contains("max_batch"), "{e}");
    assert!(matches!(c.report(&w, 999, &[], 0), Err(Error::NotFound(_))));
    let obs = lease(&mut c, &w, 0);
    let e = c
        .report_observation(&w, obs.lease_id, &[f32::NAN, 0.0, 0.0], &[0.0, 0.0, 0.0], 1)
        .unwrap_err();
    assert!(matches!(e, Error::InvalidArgument(_)), "{e}");
    c.report_observation(&w, obs.lease_id, &points(), &[2.0, 0.0, 1.0], 1)
        .unwrap();
    let boot = lease(&mut c, &w, 2);
    let mut bad = results(&boot, "s", false);
    bad[0].embedding_change = f32::NAN;
    assert!(matches!(
        c.report(&w, boot.lease_id, &bad, 3),
        Err(Error::InvalidArgument(_))
    ));
    let mut stranger = results(&boot, "s", false);
    stranger[0].action_id = 12345;
    let e = c
        .report(&w, boot.lease_id, &stranger, 3)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not in lease"), "{e}");
    assert!(matches!(
        c.commit_shard(&w, "s", 1, 3, "s", SHA, 4),
        Err(Error::FailedPrecondition(_))
    ));
}

#[test]
fn a_restart_forgets_leases_so_their_uncommitted_results_are_redone_once() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = tiny();
    config.bootstrap_actions_per_task = 0;
    let (w, old, before) = {
        let mut c = Campaign::open(config.clone(), dir.path()).unwrap();
        c.publish_encoder(vec![0]).unwrap();
        let w = c.register_worker("w", 1, 0).unwrap();
        let obs = lease(&mut c, &w, 0);
        c.report_observation(&w, obs.lease_id, &points(), &[2.0, 0.0, 1.0], 1)
            .unwrap();
        let l = lease(&mut c, &w, 2);
        // Reported but not committed when the coordinator goes down.
        c.report(&w, l.lease_id, &results(&l, "s0", true), 3)
            .unwrap();
        (w, l, c.status())
    };
    assert_eq!(before.actions_completed, 0);
    let mut c = Campaign::open(config, dir.path()).unwrap();
    // The old lease is unknown now; its shard is refused.
    let e = c
        .report(&w, old.lease_id, &results(&old, "s0", true), 4)
        .unwrap_err();
    assert!(
        matches!(e, Error::NotFound(ref m) if m.contains("restart")),
        "{e}"
    );
    assert!(matches!(
        c.commit_shard(&w, "s0", 1, 4, "s0", SHA, 5),
        Err(Error::FailedPrecondition(_))
    ));
    // Its actions are handed out again, under a lease id never seen before.
    let again = lease(&mut c, &w, 6);
    assert_ne!(again.lease_id, old.lease_id);
    assert_eq!(
        again.actions.iter().map(|a| a.0).collect::<Vec<_>>(),
        old.actions.iter().map(|a| a.0).collect::<Vec<_>>()
    );
    c.report(&w, again.lease_id, &results(&again, "s1", true), 7)
        .unwrap();
    assert_eq!(c.commit_shard(&w, "s1", 1, 4, "s1", SHA, 8).unwrap(), 4);
    assert_eq!(c.status().actions_completed, 4);
    // A committed shard and its counts survive the next restart together.
    drop(c);
    let c = Campaign::open(tiny_without_bootstrap(), dir.path()).unwrap();
    assert_eq!(c.status().actions_completed, 4);
    assert_eq!(c.shards().len(), 1);
}

#[test]
fn a_refused_shard_ends_its_lease_and_frees_its_actions_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = Campaign::open(tiny_without_bootstrap(), dir.path()).unwrap();
    c.publish_encoder(vec![0]).unwrap();
    let w = c.register_worker("w", 1, 0).unwrap();
    let obs = lease(&mut c, &w, 0);
    c.report_observation(&w, obs.lease_id, &points(), &[2.0, 0.0, 1.0], 1)
        .unwrap();
    let l = lease(&mut c, &w, 2);
    c.report(&w, l.lease_id, &results(&l, "s0", true), 3)
        .unwrap();
    // The file claims more interactions than were reported into it.
    let e = c.commit_shard(&w, "s0", 1, 9, "s0", SHA, 4).unwrap_err();
    assert!(e.to_string().contains("delete it"), "{e}");
    let again = lease(&mut c, &w, 5);
    assert_eq!(again.actions.len(), l.actions.len());
    assert!(
        c.report(&w, l.lease_id, &results(&l, "s0", true), 6)
            .is_err()
    );
}

fn tiny_without_bootstrap() -> CampaignConfig {
    let mut config = tiny();
    config.bootstrap_actions_per_task = 0;
    config
}

#[test]
fn a_worker_registering_under_its_name_again_retires_the_old_one() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = tiny();
    config.bootstrap_actions_per_task = 0;
    let mut c = Campaign::open(config, dir.path()).unwrap();
    c.publish_encoder(vec![0]).unwrap();
    let (old, _) = c.register_worker_deferred("host-1", 1, 0).unwrap();
    assert!(old.predecessors.is_empty());
    let obs = lease(&mut c, &old.id, 0);
    c.report_observation(&old.id, obs.lease_id, &points(), &[2.0, 0.0, 1.0], 1)
        .unwrap();
    let first = lease(&mut c, &old.id, 2);
    c.report(&old.id, first.lease_id, &results(&first, "o0", true), 3)
        .unwrap();
    // The old process died after reporting; its successor registers.
    let (new, durable) = c.register_worker_deferred("host-1", 1, 4).unwrap();
    durable.wait().unwrap();
    assert_eq!(new.predecessors, vec![old.id.clone()]);
    assert_eq!(c.status().workers, 1);
    // The old one's late commit is refused, so its shard never counts...
    let e = c
        .commit_shard(&old.id, "o0", 10, 4, "o0", SHA, 5)
        .unwrap_err();
    assert!(
        matches!(e, Error::FailedPrecondition(ref m) if m.contains("replaced")),
        "{e}"
    );
    // ...and its actions are handed out again at once, with no deadline to
    // wait for.
    let again = lease(&mut c, &new.id, 6);
    let ids = |l: &actaim_coordinator::campaign::GrantedLease| {
        l.actions.iter().map(|x| x.0).collect::<Vec<_>>()
    };
    assert_eq!(ids(&again), ids(&first));
    c.report(&new.id, again.lease_id, &results(&again, "n0", true), 7)
        .unwrap();
    assert_eq!(
        c.commit_shard(&new.id, "n0", 10, 4, "n0", SHA, 8).unwrap(),
        4
    );
    assert_eq!(c.status().actions_completed, 4);
    // A third registration names both earlier ones.
    let (third, _) = c.register_worker_deferred("host-1", 1, 9).unwrap();
    assert_eq!(third.predecessors.len(), 2);
    // An anonymous worker retires nobody.
    let (a, _) = c.register_worker_deferred("", 1, 10).unwrap();
    let (b, _) = c.register_worker_deferred("", 1, 10).unwrap();
    assert!(a.predecessors.is_empty() && b.predecessors.is_empty());
}

/// Runs a two-task campaign with two workers; with `slow_first`, the
/// first task's round 0 is reported a turn late, as by a slow worker, so
/// that the other task's round 1 is planned first. Every action made:
/// id -> (task, round, values).
fn two_tasks_committed(
    slow_first: bool,
) -> std::collections::BTreeMap<u64, (String, u32, Vec<u32>)> {
    let dir = tempfile::tempdir().unwrap();
    let mut config = tiny_without_bootstrap();
    config.tasks.instances = vec![0, 1];
    let mut c = Campaign::open(config, dir.path()).unwrap();
    c.publish_encoder(vec![0]).unwrap();
    let workers = [
        c.register_worker("a", 1, 0).unwrap(),
        c.register_worker("b", 1, 0).unwrap(),
    ];
    let mut made = std::collections::BTreeMap::new();
    let mut late = Vec::new();
    let mut first_task = None;
    let mut now = 1;
    for turn in 0.. {
        assert!(turn < 100, "the campaign does not finish");
        let mut held = Vec::new();
        let mut done = 0;
        for w in &workers {
            match c.lease(w, 8, now).unwrap() {
                LeaseOutcome::Lease(l) => held.push((w, l)),
                LeaseOutcome::Done => done += 1,
                LeaseOutcome::Retry { .. } => {}
            }
            now += 1;
        }
        if done == workers.len() && late.is_empty() {
            break;
        }
        let mut now_late = Vec::new();
        for (w, l) in held {
            let first = first_task.get_or_insert_with(|| l.task.id()).clone();
            if slow_first && !l.needs_observation && l.task.id() == first && l.actions[0].2 == 0 {
                now_late.push((w, l));
            } else {
                late.push((w, l));
            }
        }
        for (w, l) in std::mem::replace(&mut late, now_late) {
            if l.needs_observation {
                c.report_observation(w, l.lease_id, &points(), &[2.0, 0.0, 1.0], now)
                    .unwrap();
                continue;
            }
            let shard = format!("s{}", l.lease_id);
            let mut r = results(&l, &shard, false);
            for (x, a) in r.iter_mut().zip(&l.actions) {
                x.label = a.1[0] > a.1[1];
                x.embedding_change = if x.label { 0.5 } else { 0.01 };
            }
            c.report(w, l.lease_id, &r, now).unwrap();
            c.commit_shard(w, &shard, 10, r.len() as u64, &shard, SHA, now)
                .unwrap();
            for a in &l.actions {
                let bits = a.1.iter().map(|v| v.to_bits()).collect();
                made.insert(a.0, (l.task.id(), a.2, bits));
            }
            now += 1;
        }
    }
    made
}

#[test]
fn action_ids_name_what_an_action_is_not_when_it_was_planned() {
    let even = two_tasks_committed(false);
    let uneven = two_tasks_committed(true);
    assert_eq!(even.len(), 16, "2 tasks x 2 rounds x 4 actions");
    assert_eq!(
        even, uneven,
        "the same seed gave other ids when a task's commits came late"
    );
}

#[test]
fn a_campaign_over_a_folder_of_urdf_objects_splits_them_by_id_category_and_state() {
    let dir = tempfile::tempdir().unwrap();
    let objects = dir.path().join("objects");
    for id in ["100", "200", "300"] {
        actaim_objects::testing::write_partnet_like_cabinet(&objects, id).unwrap();
    }
    // 300 has no meta.json: its category comes from the campaign.
    std::fs::remove_file(objects.join("300/meta.json")).unwrap();
    let toml = r#"
name = "mine"
[tasks]
urdf_dir = "objects"
category = "cupboard"
states = [0, 1, 2, 3]
views = [2]
[tasks.split]
test_objects = ["200"]
test_categories = ["cupboard"]
"#;
    let file = dir.path().join("campaign.toml");
    std::fs::write(&file, toml).unwrap();
    let config = CampaignConfig::from_toml_file(&file).unwrap();
    let source = config.folder_source().unwrap();
    assert!(source.dir.is_absolute() && source.dir.ends_with("objects"));
    let keys = config.task_keys().unwrap();
    // Only 100 is a training object, and its state 3 is a test state.
    let ids: Vec<String> = keys.iter().map(|k| k.id()).collect();
    assert_eq!(ids, ["100/s0/v2", "100/s1/v2", "100/s2/v2"]);
    assert!(
        keys.iter()
            .all(|k| k.category == "storage_furniture" && k.dof == 2)
    );

    // Unknown ids and missing categories are clear errors.
    let bad = toml.replace("[tasks.split]", "objects = [\"999\"]\n[tasks.split]");
    std::fs::write(&file, bad).unwrap();
    let e = CampaignConfig::from_toml_file(&file)
        .unwrap()
        .task_keys()
        .unwrap_err();
    assert!(e.to_string().contains("object '999' is not in"), "{e}");
    let no_category = toml.replace("category = \"cupboard\"\n", "");
    std::fs::write(&file, no_category).unwrap();
    let e = CampaignConfig::from_toml_file(&file)
        .unwrap()
        .task_keys()
        .unwrap_err();
    assert!(e.to_string().contains("object 300: no meta.json"), "{e}");
    std::fs::write(&file, toml.replace("\"objects\"", "\"nowhere\"")).unwrap();
    let e = CampaignConfig::from_toml_file(&file).unwrap_err();
    assert!(e.to_string().contains("is not a folder"), "{e}");
}

#[test]
fn a_silent_worker_is_forgotten_in_memory_and_on_disk() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = tiny();
    config.bootstrap_actions_per_task = 0;
    let expiry = actaim_coordinator::campaign::worker_expiry_ms(config.lease_timeout_s);
    let mut c = Campaign::open(config.clone(), dir.path()).unwrap();
    c.publish_encoder(vec![0]).unwrap();
    let idle = c.register_worker("idle", 1, 0).unwrap();
    let busy = c.register_worker("busy", 1, 0).unwrap();
    assert_eq!(c.status().workers, 2);
    // The busy one keeps asking; the idle one says nothing.
    let mut now = 0;
    while now <= expiry + 2000 {
        now += 1000;
        c.lease(&busy, 8, now).unwrap();
    }
    assert_eq!(c.status().workers, 1, "the silent worker is forgotten");
    let e = c.lease(&idle, 8, now).unwrap_err();
    assert!(
        matches!(e, Error::NotFound(ref m) if m.contains("unknown worker") && m.contains("silent")),
        "{e}"
    );
    drop(c);
    let c = Campaign::open(config, dir.path()).unwrap();
    assert_eq!(c.status().workers, 1, "and gone from the store");
}

/// Found by the property test: an encoder published before any bootstrap
/// was drawn (given at start) means the bootstrap never happens, and the
/// campaign's total must not promise its actions.
#[test]
fn an_encoder_given_before_the_bootstrap_leaves_the_total_what_will_be_counted() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = Campaign::open(tiny(), dir.path()).unwrap();
    assert_eq!(c.status().actions_total, 3 + 2 * 4);
    c.publish_encoder(vec![0]).unwrap();
    assert_eq!(c.status().actions_total, 2 * 4);
    let w = c.register_worker("w", 1, 0).unwrap();
    let mut now = 0;
    let mut n = 0;
    loop {
        now += 1;
        let planned = c
            .rounds_to_plan()
            .unwrap()
            .into_iter()
            .map(actaim_coordinator::campaign::RoundInputs::plan)
            .collect();
        c.install_planned(planned).unwrap();
        match c.lease(&w, 8, now).unwrap() {
            LeaseOutcome::Done => break,
            LeaseOutcome::Retry { .. } => {}
            LeaseOutcome::Lease(l) if l.needs_observation => c
                .report_observation(&w, l.lease_id, &points(), &[2.0, 0.0, 1.0], now)
                .unwrap(),
            LeaseOutcome::Lease(l) => {
                n += 1;
                let shard = format!("s{n}");
                c.report(&w, l.lease_id, &results(&l, &shard, false), now)
                    .unwrap();
                let k = l.actions.len() as u64;
                c.commit_shard(&w, &shard, 100, k, "/x.mcap", SHA, now)
                    .unwrap();
            }
        }
    }
    let s = c.status();
    assert_eq!((s.actions_completed, s.actions_total), (8, 8));
}
