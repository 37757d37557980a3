//! The distributed collection with real processes on loopback: a
//! coordinator and worker processes of the `actaim` binary.

#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use actaim_shards::ShardDir;
use common::{
    campaign, encoder_file, encoder_file_with_unit, kill9, start_coordinator, start_coordinator_on,
    start_worker, wait,
};

const SMALL: &str = r#"
name = "small"
lambda = 0.001
rounds = 2
bootstrap_actions_per_task = 0
max_batch = 8
lease_timeout_s = 3.0
[tasks]
categories = ["storage_furniture", "door"]
instances = [0]
states = [0, 1]
views = [2]
[sampler]
actions_per_round = 8
"#;

/// Action ids across the committed shards listed by the coordinator's store:
/// every shard file that exists (refused ones are deleted by their worker).
fn action_counts(shards: &Path) -> BTreeMap<u64, usize> {
    let mut counts = BTreeMap::new();
    for r in ShardDir::open(shards).unwrap().interactions() {
        *counts
            .entry(r.unwrap().interaction.action_index)
            .or_insert(0) += 1;
    }
    counts
}

/// Runs the campaign `text` to its end with a coordinator (publishing
/// `encoder`) and two workers under `dir`; returns the shard folder.
fn collect_with_two_workers(dir: &Path, text: &str, encoder: &Path) -> std::path::PathBuf {
    let c = campaign(dir, text);
    let (coord, port) = start_coordinator(&c, &dir.join("data"), encoder);
    let shards = dir.join("shards");
    let mut w1 = start_worker(port, &shards, "a");
    let mut w2 = start_worker(port, &shards, "b");
    assert!(wait(&mut w1, Duration::from_secs(120)).success());
    assert!(wait(&mut w2, Duration::from_secs(120)).success());
    drop(coord);
    shards
}

#[test]
fn a_coordinator_and_two_workers_finish_a_campaign_exactly_once() {
    let dir = tempfile::tempdir().unwrap();
    let enc = encoder_file(dir.path());
    let shards = collect_with_two_workers(dir.path(), SMALL, &enc);
    let counts = action_counts(&shards);
    // 4 tasks x 2 rounds x 8 actions, each exactly once.
    assert_eq!(counts.len(), 64);
    assert!(counts.values().all(|&n| n == 1), "duplicates: {counts:?}");
    let dir_stats: Vec<(f32, bool)> = ShardDir::open(&shards)
        .unwrap()
        .ground_truth()
        .map(|g| {
            let g = g.unwrap();
            (0.0, g.ground_truth.mode.is_some())
        })
        .collect();
    assert_eq!(dir_stats.len(), 64);
    if std::env::var("COLLECT_DEBUG").is_ok() {
        let gt: BTreeMap<u64, bool> = ShardDir::open(&shards)
            .unwrap()
            .ground_truth()
            .map(|g| {
                let g = g.unwrap();
                (g.ground_truth.action_index, g.ground_truth.mode.is_some())
            })
            .collect();
        for r in ShardDir::open(&shards).unwrap().interactions() {
            let r = r.unwrap();
            eprintln!(
                "DBG {} {:.5} {}",
                r.interaction.task_id,
                r.interaction.embedding_change,
                gt[&r.interaction.action_index]
            );
        }
    }
}

/// With an encoder that carries a change unit, workers label at
/// `relative_lambda / DoF x unit`, not at the raw `0.1 / DoF`.
#[test]
fn workers_threshold_labels_in_the_encoders_change_unit() {
    let unit = 0.004;
    let dir = tempfile::tempdir().unwrap();
    let text = SMALL.replace("lambda = 0.001", "relative_lambda = 0.5");
    let enc = encoder_file_with_unit(dir.path(), Some(unit));
    let shards = collect_with_two_workers(dir.path(), &text, &enc);
    let dir = ShardDir::open(&shards).unwrap();
    let (mut checked, mut raw_would_miss) = (0, 0);
    for (r, g) in dir.interactions().zip(dir.ground_truth()) {
        let (r, g) = (r.unwrap().interaction, g.unwrap().ground_truth);
        assert_eq!(r.action_index, g.action_index);
        // The DoF count read from the ground truth, only to check.
        let dof = g.positions_before.len() as f32;
        let threshold = 0.5 / dof * unit;
        assert_eq!(
            r.label,
            r.embedding_change >= threshold,
            "{} change {} threshold {threshold}",
            r.task_id,
            r.embedding_change
        );
        checked += 1;
        raw_would_miss += usize::from(r.label && r.embedding_change < 0.1 / dof);
    }
    assert_eq!(checked, 64);
    assert!(raw_would_miss > 0, "no label depends on the unit");
    // The sweep over stored changes, at the campaign's own relative lambda,
    // gives back exactly the round-0 labels the workers wrote.
    let labeled_round0 = dir
        .interactions()
        .map(|r| r.unwrap().interaction)
        .filter(|i| i.round == 0 && i.label)
        .count() as u64;
    let out = common::actaim(&[
        "shards",
        "labels",
        shards.to_str().unwrap(),
        "--encoder",
        enc.to_str().unwrap(),
        "--relative",
        "0.5,1e6",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["change_unit"].as_f64().unwrap() as f32, unit);
    let row = &v["round0"][0];
    let labeled = row["true_positive"].as_u64().unwrap() + row["false_positive"].as_u64().unwrap();
    assert_eq!(labeled, labeled_round0);
    assert_eq!(v["round0"][1]["true_positive"], 0);
    // An encoder without a unit is refused with a reason.
    let raw_dir = shards.with_file_name("raw");
    std::fs::create_dir_all(&raw_dir).unwrap();
    let raw = encoder_file(&raw_dir);
    let out = common::actaim(&[
        "shards",
        "labels",
        shards.to_str().unwrap(),
        "--encoder",
        raw.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no change unit"));
}

const ADAPTIVE: &str = r#"
name = "adaptive"
lambda = 0.001
rounds = 4
bootstrap_actions_per_task = 0
max_batch = 16
[tasks]
categories = ["storage_furniture", "door", "table", "refrigerator", "safe", "box"]
instances = [0, 1]
states = [1]
views = [2]
[sampler]
actions_per_round = 32
"#;

/// The paper's Fig. 2 claim, measured with ground truth (here only): the
/// GMM rounds raise the share of the rarer modes among successful
/// interactions compared with the random round on the same tasks.
#[test]
fn adaptive_rounds_raise_the_share_of_rare_modes() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path(), ADAPTIVE);
    let enc = encoder_file(dir.path());
    let (coord, port) = start_coordinator(&c, &dir.path().join("data"), &enc);
    let shards = dir.path().join("shards");
    let mut w1 = start_worker(port, &shards, "a");
    let mut w2 = start_worker(port, &shards, "b");
    assert!(wait(&mut w1, Duration::from_secs(600)).success());
    assert!(wait(&mut w2, Duration::from_secs(600)).success());
    drop(coord);
    // Per task: mode counts among GT successes, random round vs GMM rounds.
    let mut random: BTreeMap<String, BTreeMap<(u32, bool), usize>> = BTreeMap::new();
    let mut adaptive: BTreeMap<String, BTreeMap<(u32, bool), usize>> = BTreeMap::new();
    for g in ShardDir::open(&shards).unwrap().ground_truth() {
        let g = g.unwrap();
        let Some(mode) = g.ground_truth.mode else {
            continue;
        };
        let side = if g.round == 0 {
            &mut random
        } else {
            &mut adaptive
        };
        *side
            .entry(g.ground_truth.task_id.clone())
            .or_default()
            .entry(mode)
            .or_default() += 1;
    }
    // The share of each task's most common random-round mode, before and after.
    let (mut before, mut after, mut tasks) = (0.0, 0.0, 0);
    for (task, r) in &random {
        let Some(a) = adaptive.get(task) else {
            continue;
        };
        let (top, n_top) = r
            .iter()
            .max_by_key(|(_, n)| **n)
            .map(|(m, n)| (*m, *n))
            .unwrap();
        let total_r: usize = r.values().sum();
        let total_a: usize = a.values().sum();
        if total_r < 2 || total_a < 2 {
            continue;
        }
        before += n_top as f64 / total_r as f64;
        after += *a.get(&top).unwrap_or(&0) as f64 / total_a as f64;
        tasks += 1;
        eprintln!("{task}: random {r:?} adaptive {a:?}");
    }
    assert!(tasks >= 4, "too few tasks with successes in both: {tasks}");
    let (before, after) = (before / f64::from(tasks), after / f64::from(tasks));
    eprintln!("dominant mode share: random {before:.3}, adaptive {after:.3} over {tasks} tasks");
    assert!(
        after < before,
        "the rare modes did not gain: dominant share {before:.3} -> {after:.3}"
    );
}

/// What the trainer's reader yields, both ways: from the coordinator's
/// committed list and from the store folder itself; each action exactly
/// once either way.
fn assert_readers_exact(port: u16, shards: &Path, total: usize) {
    let s3 = actaim_store::S3Options::default();
    common::assert_exactly_once(
        &common::coordinator_counts(port, &s3),
        total,
        "coordinator list",
    );
    common::assert_exactly_once(
        &common::store_counts(&shards.display().to_string(), &s3),
        total,
        "store folder",
    );
}

const KILLS: &str = r#"
name = "kills"
lambda = 0.001
rounds = 2
bootstrap_actions_per_task = 0
max_batch = 8
lease_timeout_s = 2.0
[tasks]
categories = ["storage_furniture", "door", "table"]
instances = [0, 1]
states = [0, 1]
views = [2]
[sampler]
actions_per_round = 8
"#;

const KILLS_TOTAL: usize = 3 * 2 * 2 * 2 * 8;

/// Committed (promoted) shards in a store folder.
fn shard_files(dir: &Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |d| {
        d.filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "mcap"))
        })
        .count()
    })
}

#[test]
fn a_worker_killed_mid_batch_loses_nothing_and_duplicates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path(), KILLS);
    let enc = encoder_file(dir.path());
    let (_coord, port) = start_coordinator(&c, &dir.path().join("data"), &enc);
    let shards = dir.path().join("shards");
    let mut victim = start_worker(port, &shards, "victim");
    let start = Instant::now();
    while shard_files(&shards) < 3 {
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    kill9(&mut victim);
    let mut w = start_worker(port, &shards, "survivor");
    assert!(wait(&mut w, Duration::from_secs(300)).success());
    assert_readers_exact(port, &shards, KILLS_TOTAL);
}

#[test]
fn a_coordinator_killed_and_restarted_resumes_the_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path(), KILLS);
    let enc = encoder_file(dir.path());
    let data = dir.path().join("data");
    let (mut coord, port) = start_coordinator(&c, &data, &enc);
    let shards = dir.path().join("shards");
    let mut w1 = start_worker(port, &shards, "a");
    let mut w2 = start_worker(port, &shards, "b");
    let start = Instant::now();
    while shard_files(&shards) < 6 {
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    kill9(&mut coord);
    std::thread::sleep(Duration::from_millis(500));
    let (_coord, port2) = start_coordinator_on(&c, &data, &enc, port);
    assert_eq!(port, port2);
    assert!(wait(&mut w1, Duration::from_secs(300)).success());
    assert!(wait(&mut w2, Duration::from_secs(300)).success());
    assert_readers_exact(port, &shards, KILLS_TOTAL);
}

#[test]
fn sigterm_lets_a_worker_finish_its_batch_and_stop() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path(), KILLS);
    let enc = encoder_file(dir.path());
    let (_coord, port) = start_coordinator(&c, &dir.path().join("data"), &enc);
    let shards = dir.path().join("shards");
    let mut first = start_worker(port, &shards, "first");
    let start = Instant::now();
    while shard_files(&shards) < 2 {
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(first.0.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let status = wait(&mut first, Duration::from_secs(60));
    assert!(
        status.success(),
        "a worker stops cleanly on SIGTERM: {status}"
    );
    let mut second = start_worker(port, &shards, "second");
    assert!(wait(&mut second, Duration::from_secs(300)).success());
    assert_readers_exact(port, &shards, KILLS_TOTAL);
    // Its batch was finished, committed and promoted, not left for the
    // lease to expire: nothing is pending.
    let pending = shards.join(actaim_store::PENDING);
    assert_eq!(
        pending.read_dir().map_or(0, Iterator::count),
        0,
        "left in {}",
        pending.display()
    );
}

/// A worker asked to stop finishes its batch in hand first, which, with its
/// coordinator gone, means retrying for its whole patience (120 s). A
/// second SIGTERM stops it at once, in words, and loses nothing: a new
/// coordinator and worker finish the campaign with every action once.
#[test]
fn a_second_sigterm_stops_a_worker_whose_coordinator_is_gone() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path(), KILLS);
    let enc = encoder_file(dir.path());
    let data = dir.path().join("data");
    let (mut coord, port) = start_coordinator(&c, &data, &enc);
    let shards = dir.path().join("shards");
    let log_path = dir.path().join("worker.log");
    let log = std::fs::File::create(&log_path).unwrap();
    let mut w = common::start_worker_logged(
        port,
        shards.to_str().unwrap(),
        "orphan",
        &[],
        std::process::Stdio::from(log),
    );
    let start = Instant::now();
    while shard_files(&shards) < 2 {
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    kill9(&mut coord);
    let pid = nix::unistd::Pid::from_raw(w.0.id() as i32);
    let term = || {
        nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM).unwrap();
    };
    term();
    std::thread::sleep(Duration::from_secs(1));
    assert!(
        w.0.try_wait().unwrap().is_none(),
        "with its coordinator gone, the worker waits to finish its batch"
    );
    term();
    let status = wait(&mut w, Duration::from_secs(10));
    let log = std::fs::read_to_string(&log_path).unwrap();
    assert_eq!(status.code(), Some(130), "{log}");
    assert!(log.contains("stopping at once"), "{log}");
    let (_coord, port2) = start_coordinator_on(&c, &data, &enc, port);
    let mut next = start_worker(port2, &shards, "next");
    assert!(wait(&mut next, Duration::from_secs(300)).success());
    assert_readers_exact(port2, &shards, KILLS_TOTAL);
}

/// The bug this guards against: a worker killed after its shard reached the
/// store but before its commit was acknowledged left a shard the trainer
/// read, while another worker redid the batch: the same action twice in the
/// training data. `bench chaos --quick` runs a campaign while a seeded
/// schedule SIGKILLs workers and the coordinator (each restarted at once,
/// workers under their own names) and SIGSTOPs one of them for longer than
/// a lease; what counts is what the trainer's reader yields.
#[test]
fn a_storm_of_sigkills_and_pauses_leaves_readers_exactly_the_committed_interactions() {
    let dir = tempfile::tempdir().unwrap();
    let storm = dir.path().join("storm");
    let out = common::actaim(&[
        "bench",
        "chaos",
        "--quick",
        "--json",
        "--dir",
        storm.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "bench chaos failed:\n{stderr}");
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    eprintln!("storm: {r}");
    let n = |k: &str| r[k].as_u64().unwrap_or_else(|| panic!("no {k} in {r}"));
    assert!(n("worker_kills") >= 8 && n("coordinator_kills") >= 2, "{r}");
    assert!(n("worker_pauses") + n("coordinator_pauses") >= 2, "{r}");
    assert_eq!(n("actions"), 1152);
    assert_eq!(
        (n("lost"), n("duplicated"), n("unreadable_shards")),
        (0, 0, 0)
    );
    assert_eq!((n("folder_samples"), n("list_samples")), (1152, 1152));
    assert_eq!(n("campaign_completed"), 1152);
    assert_eq!(n("labeled"), 1152, "every action was labeled");
    assert_eq!(r["counts_match"], true);
    // And independently of the bench's own count: the folder as the
    // trainer's reader yields it.
    let counts = common::store_counts(
        storm.join("shards").to_str().unwrap(),
        &actaim_store::S3Options::default(),
    );
    common::assert_exactly_once(&counts, 1152, "the shard folder");
}

#[test]
fn a_campaign_over_a_folder_of_partnet_style_objects_collects_on_them() {
    let dir = tempfile::tempdir().unwrap();
    for id in ["100", "200"] {
        actaim_objects::testing::write_partnet_like_cabinet(&dir.path().join("objects"), id)
            .unwrap();
    }
    let text = r#"
name = "folder"
lambda = 0.001
rounds = 1
bootstrap_actions_per_task = 0
max_batch = 8
[tasks]
urdf_dir = "objects"
states = [0, 1]
views = [2]
[sampler]
actions_per_round = 8
"#;
    let enc = encoder_file(dir.path());
    let shards = collect_with_two_workers(dir.path(), text, &enc);
    let mut per_task: BTreeMap<String, usize> = BTreeMap::new();
    for r in ShardDir::open(&shards).unwrap().interactions() {
        *per_task.entry(r.unwrap().interaction.task_id).or_insert(0) += 1;
    }
    let expected: BTreeMap<String, usize> = ["100/s0/v2", "100/s1/v2", "200/s0/v2", "200/s1/v2"]
        .into_iter()
        .map(|t| (t.to_string(), 8))
        .collect();
    assert_eq!(per_task, expected);
    assert_eq!(action_counts(&shards).len(), 32, "each action once");
}

/// The README's "run them apart" start without `--encoder`: the workers
/// collect the bootstrap, then wait, and both logs say why and how to end
/// the wait.
#[test]
fn a_campaign_without_an_encoder_says_why_its_workers_wait() {
    let dir = tempfile::tempdir().unwrap();
    let text = SMALL.replace(
        "bootstrap_actions_per_task = 0",
        "bootstrap_actions_per_task = 2",
    );
    let c = campaign(dir.path(), &text);
    let coordinator_log = dir.path().join("coordinator.log");
    let worker_log = dir.path().join("worker.log");
    let (_coord, port) = common::start_coordinator_logged(
        &c,
        &dir.path().join("data"),
        None,
        0,
        &[],
        std::fs::File::create(&coordinator_log).unwrap().into(),
    );
    let shards = dir.path().join("shards");
    let _worker = common::start_worker_logged(
        port,
        shards.to_str().unwrap(),
        "a",
        &[("RUST_LOG", "info".to_string())],
        std::fs::File::create(&worker_log).unwrap().into(),
    );
    let read = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();
    let start = Instant::now();
    while !read(&worker_log).contains("waiting for an encoder")
        || !read(&coordinator_log).contains("waiting for an encoder")
    {
        assert!(
            start.elapsed() < Duration::from_secs(90),
            "no word of the wait in 90 s\n-- coordinator:\n{}\n-- worker:\n{}",
            read(&coordinator_log),
            read(&worker_log)
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let coordinator = read(&coordinator_log);
    // At start: what will happen. While waiting: how to give it an encoder.
    assert!(
        coordinator.contains(
            "no encoder yet: workers collect the bootstrap (2 unlabeled actions per task, 8 in all)"
        ),
        "{coordinator}"
    );
    let worker = read(&worker_log);
    let line = worker
        .lines()
        .find(|l| l.contains("waiting for an encoder"))
        .unwrap();
    assert!(
        line.contains("the bootstrap is collected (8 interactions in committed shards)"),
        "{line}"
    );
    assert!(
        line.contains("--publish URL") && line.contains("--encoder FILE"),
        "{line}"
    );
}

/// A process's state letter and parent id, from /proc/PID/stat ("pid
/// (comm) state ppid ..."; comm may hold spaces, so the fields are read
/// after its closing bracket). None once the process is gone.
#[cfg(target_os = "linux")]
fn state_and_parent(pid: u32) -> Option<(String, u32)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let (_, rest) = stat.rsplit_once(')')?;
    let mut fields = rest.split_whitespace();
    let state = fields.next()?.to_string();
    let parent = fields.next()?.parse().ok()?;
    Some((state, parent))
}

/// Whether `pid` runs (exists and is not a zombie).
#[cfg(target_os = "linux")]
fn alive(pid: u32) -> bool {
    state_and_parent(pid).is_some_and(|(state, _)| state != "Z")
}

/// The running processes whose parent is `pid`.
#[cfg(target_os = "linux")]
fn live_children(pid: u32) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().to_string_lossy().parse::<u32>().ok())
        .filter(|&child| {
            state_and_parent(child).is_some_and(|(state, parent)| parent == pid && state != "Z")
        })
        .collect()
}

/// The bug this guards against: `actaim collect` (and so `actaim run`)
/// killed, its two local workers lived on, retrying the vanished
/// coordinator for ever. Now they end with it.
#[cfg(target_os = "linux")]
#[test]
fn killing_the_collector_ends_its_local_workers() {
    let dir = tempfile::tempdir().unwrap();
    // Long enough that it is still collecting when killed.
    let long = SMALL
        .replace("rounds = 2", "rounds = 20")
        .replace("actions_per_round = 8", "actions_per_round = 64");
    let c = campaign(dir.path(), &long);
    let mut collector = std::process::Command::new(env!("CARGO_BIN_EXE_actaim"))
        .args(["collect", "--workers", "2", "--campaign"])
        .arg(&c)
        .arg("--out")
        .arg(dir.path().join("run"))
        .env("RUST_LOG", "warn")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let workers = loop {
        let w = live_children(collector.id());
        if w.len() == 2 {
            break w;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no workers: {w:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    collector.kill().unwrap();
    collector.wait().unwrap();
    let start = Instant::now();
    while workers.iter().any(|w| alive(*w)) {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "workers {workers:?} outlived their collector"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}
