//! The fleet across hosts: shards in a real S3 store (SeaweedFS on
//! loopback, started by the test), read back by the trainer from the
//! coordinator's list, with outages, orphans and bad settings.

#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::seaweed::SeaweedFs;
use common::{
    BIN, assert_exactly_once, campaign, committed_entries, coordinator_counts, encoder_file,
    start_coordinator, start_worker_to, store_counts, wait,
};

const SMALL: &str = r#"
name = "s3-small"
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

const SMALL_TOTAL: usize = 2 * 2 * 2 * 8;

fn run_ok(args: &[&str], env: &[(&str, String)]) -> String {
    let mut c = Command::new(BIN);
    c.args(args)
        .env("ACTAIM_TOKEN", "secret")
        .env("RUST_LOG", "warn");
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "{args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn gc_json(port: u16, store: &str, env: &[(&str, String)], delete: bool) -> serde_json::Value {
    let url = format!("http://127.0.0.1:{port}");
    let mut args = vec![
        "shards",
        "gc",
        "--coordinator",
        &url,
        "--store",
        store,
        "--min-age-s",
        "0",
        "--json",
    ];
    if delete {
        args.push("--delete");
    }
    serde_json::from_str(&run_ok(&args, env)).unwrap()
}

#[test]
fn a_campaign_collected_into_s3_trains_from_the_coordinators_list() {
    let dir = tempfile::tempdir().unwrap();
    let s3 = SeaweedFs::start(&dir.path().join("s3")).unwrap();
    s3.create_bucket("actaim").unwrap();
    let env = s3.env();
    let store = "s3://actaim/campaigns/small";
    let c = campaign(dir.path(), SMALL);
    let enc = encoder_file(dir.path());
    let (coord, port) = start_coordinator(&c, &dir.path().join("data"), &enc);
    let mut w1 = start_worker_to(port, store, "a", &env);
    let mut w2 = start_worker_to(port, store, "b", &env);
    assert!(wait(&mut w1, Duration::from_secs(180)).success());
    assert!(wait(&mut w2, Duration::from_secs(180)).success());
    // Every committed shard names its object in the bucket, with a checksum.
    let entries = committed_entries(port);
    assert!(!entries.is_empty());
    for e in &entries {
        assert!(
            e.url.starts_with("s3://actaim/campaigns/small/"),
            "{}",
            e.url
        );
        assert_eq!(e.sha256.as_ref().map(String::len), Some(64));
    }
    let opts = s3.s3_options();
    assert_exactly_once(
        &coordinator_counts(port, &opts),
        SMALL_TOTAL,
        "coordinator list",
    );
    assert_exactly_once(&store_counts(store, &opts), SMALL_TOTAL, "bucket listing");
    let gc = gc_json(port, store, &env, false);
    assert_eq!(gc["orphans"], 0, "{gc}");
    assert_eq!(gc["committed_in_place"], entries.len(), "{gc}");
    // `shards inspect` reads the bucket.
    let inspected = run_ok(&["shards", "inspect", store, "--json"], &env);
    let inspected: serde_json::Value = serde_json::from_str(&inspected).unwrap();
    assert_eq!(inspected["interactions"], SMALL_TOTAL);
    // The trainer, from the coordinator's list: the autoencoder, then
    // ActAIM with it.
    let url = format!("http://127.0.0.1:{port}");
    let ae = dir.path().join("ae");
    run_ok(
        &[
            "train",
            "autoencoder",
            "--coordinator",
            &url,
            "--out",
            ae.to_str().unwrap(),
            "--epochs",
            "1",
        ],
        &env,
    );
    let bundle = ae.join(actaim_trainer::train::ENCODER_FILE);
    assert!(bundle.exists());
    let model = dir.path().join("actaim");
    run_ok(
        &[
            "train",
            "actaim",
            "--coordinator",
            &url,
            "--encoder",
            bundle.to_str().unwrap(),
            "--out",
            model.to_str().unwrap(),
            "--epochs",
            "1",
        ],
        &env,
    );
    assert!(model.join("actaim.safetensors").exists());
    // An object cut short in the bucket: readers name it and skip it.
    let victim = &entries[0];
    let set = actaim_store::ShardSet::from_entries(entries.clone(), "the test", &opts);
    let whole = set.open(victim).unwrap();
    let lost = whole.interaction_count() as usize;
    let raw = whole.raw().to_vec();
    let cut = dir.path().join(&victim.name);
    std::fs::write(&cut, &raw[..raw.len() / 2]).unwrap();
    let rt = tokio::runtime::Runtime::new().unwrap();
    rt.block_on(async {
        let st = actaim_store::ShardStore::open(store, &opts).unwrap();
        st.upload(&cut, &victim.name).await.unwrap();
        st.promote(&victim.name).await.unwrap();
    });
    let e = set
        .open(victim)
        .err()
        .expect("a cut object is refused")
        .to_string();
    assert!(e.contains(&victim.url) && e.contains("committed"), "{e}");
    let counts = coordinator_counts(port, &opts);
    assert_eq!(counts.len(), SMALL_TOTAL - lost);
    assert!(counts.values().all(|&n| n == 1));
    drop(coord);
}

/// An interaction's identity: its action id, which names task, round and
/// place in the round (not the order in which rounds were planned).
type Key = u64;

/// Interactions by action id, every decoded field but the lease id (leases
/// are numbered in hand-out order, which follows scheduling; the wall-clock
/// log times are not in the record).
fn contents(set: actaim_store::ShardSet) -> BTreeMap<Key, actaim_shards::Interaction> {
    let mut out = BTreeMap::new();
    for e in set.entries() {
        for r in set.open(e).unwrap().interactions() {
            let mut i = r.unwrap().interaction;
            i.lease_id = 0;
            assert!(out.insert(i.action_index, i).is_none(), "an action twice");
        }
    }
    out
}

/// The ids whose interactions differ, and the first difference in short.
fn differences(
    a: &BTreeMap<Key, actaim_shards::Interaction>,
    b: &BTreeMap<Key, actaim_shards::Interaction>,
) -> (Vec<Key>, String) {
    let ids: Vec<Key> = a
        .keys()
        .chain(b.keys())
        .cloned()
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .filter(|id| a.get(id) != b.get(id))
        .collect();
    let short = |i: Option<&actaim_shards::Interaction>| {
        i.map_or("missing".to_owned(), |i| {
            format!(
                "{} round {} action {:?} label {} change {} encoder {} poses {}",
                i.task_id,
                i.round,
                i.action,
                i.label,
                i.embedding_change,
                i.encoder_version,
                i.gripper_trajectory.len()
            )
        })
    };
    let first = ids.first().map_or(String::new(), |id| {
        format!("{id:?}: {} | {}", short(a.get(id)), short(b.get(id)))
    });
    (ids, first)
}

#[test]
fn the_same_collection_to_a_folder_and_to_s3_gives_the_same_interactions() {
    let dir = tempfile::tempdir().unwrap();
    let s3 = SeaweedFs::start(&dir.path().join("s3")).unwrap();
    s3.create_bucket("same").unwrap();
    let env = s3.env();
    let enc = encoder_file(dir.path());
    let c = campaign(dir.path(), SMALL);
    let folder = dir.path().join("folder");
    let runs = [
        (folder.display().to_string(), dir.path().join("d1")),
        ("s3://same/run".to_owned(), dir.path().join("d2")),
    ];
    let mut got = Vec::new();
    for (store, data) in &runs {
        let (coord, port) = start_coordinator(&c, data, &enc);
        let mut w = start_worker_to(port, store, "only", &env);
        assert!(wait(&mut w, Duration::from_secs(180)).success());
        drop(coord);
        got.push(contents(
            actaim_store::ShardSet::from_store(store, &s3.s3_options()).unwrap(),
        ));
    }
    assert_eq!(got[0].len(), SMALL_TOTAL);
    let (ids, first) = differences(&got[0], &got[1]);
    assert!(
        ids.is_empty(),
        "the folder and the bucket hold different interactions for {} actions; {first}",
        ids.len()
    );
}

/// SMALL, big enough that the outage falls mid-campaign even when the
/// second worker is slow to start: SMALL's 64 actions were once all done
/// before the store went down, and the worker that found nothing left
/// exited.
fn outage_campaign() -> String {
    let c = SMALL
        .replace("rounds = 2", "rounds = 3")
        .replace("actions_per_round = 8", "actions_per_round = 96");
    assert!(c.contains("rounds = 3") && c.contains("= 96"), "{c}");
    c
}

const OUTAGE_TOTAL: usize = 2 * 2 * 3 * 96;

#[test]
fn an_s3_outage_mid_campaign_is_waited_out_and_nothing_is_lost_or_doubled() {
    let dir = tempfile::tempdir().unwrap();
    let mut s3 = SeaweedFs::start(&dir.path().join("s3")).unwrap();
    s3.create_bucket("outage").unwrap();
    let env = s3.env();
    let store = "s3://outage/c";
    let c = campaign(dir.path(), &outage_campaign());
    let enc = encoder_file(dir.path());
    let (coord, port) = start_coordinator(&c, &dir.path().join("data"), &enc);
    let log = |name: &str| {
        let path = dir.path().join(format!("worker-{name}.log"));
        (Stdio::from(std::fs::File::create(&path).unwrap()), path)
    };
    let (log_a, path_a) = log("a");
    let (log_b, path_b) = log("b");
    let mut w1 = common::start_worker_logged(port, store, "a", &env, log_a);
    let mut w2 = common::start_worker_logged(port, store, "b", &env, log_b);
    let start = Instant::now();
    // Both workers past their start-up check (which refuses a store that
    // is down), and some shards in.
    while committed_entries(port).len() < 2 || coordinator_status(port).workers < 2 {
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
    s3.stop();
    let at_outage = coordinator_status(port);
    assert!(
        at_outage.actions_completed < at_outage.actions_total,
        "the campaign finished before the outage began ({} of {} actions): it tests nothing",
        at_outage.actions_completed,
        at_outage.actions_total
    );
    std::thread::sleep(Duration::from_secs(30));
    // The workers waited: nobody gave up or finished without the store.
    for (w, name, path) in [(&mut w1, "a", &path_a), (&mut w2, "b", &path_b)] {
        if let Some(status) = w.0.try_wait().unwrap() {
            panic!(
                "worker {name} exited ({status}) during the outage, which began at {} of {} \
                 actions; its log:\n{}",
                at_outage.actions_completed,
                at_outage.actions_total,
                std::fs::read_to_string(path).unwrap_or_default()
            );
        }
    }
    s3.resume().unwrap();
    assert!(wait(&mut w1, Duration::from_secs(240)).success());
    assert!(wait(&mut w2, Duration::from_secs(240)).success());
    let opts = s3.s3_options();
    // Every committed shard is there, decodes and checks out.
    assert_exactly_once(
        &coordinator_counts(port, &opts),
        OUTAGE_TOTAL,
        "coordinator list",
    );
    assert_exactly_once(&store_counts(store, &opts), OUTAGE_TOTAL, "bucket listing");
    drop(coord);
}

#[test]
fn a_worker_killed_between_upload_and_commit_leaves_an_orphan_that_is_never_read() {
    let dir = tempfile::tempdir().unwrap();
    let s3 = SeaweedFs::start(&dir.path().join("s3")).unwrap();
    s3.create_bucket("orphans").unwrap();
    let env = s3.env();
    let store = "s3://orphans/c";
    let c = campaign(dir.path(), SMALL);
    let enc = encoder_file(dir.path());
    let (coord, port) = start_coordinator(&c, &dir.path().join("data"), &enc);
    // Dies right after its first upload, as a SIGKILL there would.
    let mut fail_env = env.clone();
    fail_env.push(("ACTAIM_WORKER_FAILPOINT", "after-upload".to_owned()));
    let mut doomed = start_worker_to(port, store, "doomed", &fail_env);
    assert!(!wait(&mut doomed, Duration::from_secs(120)).success());
    let gc = gc_json(port, store, &env, false);
    assert_eq!(gc["orphans"], 1, "{gc}");
    // Another worker (another name: nobody reconciles for the dead one)
    // finishes; the trainer's readers never see the orphan.
    let mut w = start_worker_to(port, store, "other", &env);
    assert!(wait(&mut w, Duration::from_secs(180)).success());
    let opts = s3.s3_options();
    assert_exactly_once(
        &coordinator_counts(port, &opts),
        SMALL_TOTAL,
        "coordinator list",
    );
    assert_exactly_once(&store_counts(store, &opts), SMALL_TOTAL, "bucket listing");
    // gc --delete removes it; then there is nothing left to collect.
    let gc = gc_json(port, store, &env, true);
    assert_eq!(gc["orphans"], 1, "{gc}");
    let gc = gc_json(port, store, &env, false);
    assert_eq!(gc["orphans"], 0, "{gc}");
    drop(coord);
}

#[test]
fn a_worker_killed_after_its_commit_is_settled_by_its_successor() {
    let dir = tempfile::tempdir().unwrap();
    let c = campaign(dir.path(), SMALL);
    let enc = encoder_file(dir.path());
    let (coord, port) = start_coordinator(&c, &dir.path().join("data"), &enc);
    let folder = dir.path().join("shards");
    let store = folder.display().to_string();
    let fail = [("ACTAIM_WORKER_FAILPOINT", "after-commit".to_owned())];
    let mut doomed = start_worker_to(port, &store, "host-1", &fail);
    assert!(!wait(&mut doomed, Duration::from_secs(120)).success());
    // Committed but still pending: the coordinator's readers find it, the
    // folder's do not yet.
    let none = actaim_store::S3Options::default();
    let listed = coordinator_counts(port, &none);
    assert!(!listed.is_empty());
    assert!(folder_has_no_shard(&folder));
    // The same host comes back: it promotes what was committed.
    let mut again = start_worker_to(port, &store, "host-1", &[]);
    assert!(wait(&mut again, Duration::from_secs(180)).success());
    assert_exactly_once(
        &coordinator_counts(port, &none),
        SMALL_TOTAL,
        "coordinator list",
    );
    assert_exactly_once(&store_counts(&store, &none), SMALL_TOTAL, "store folder");
    drop(coord);
}

fn folder_has_no_shard(dir: &Path) -> bool {
    actaim_store::ShardSet::from_store(&dir.display().to_string(), &Default::default())
        .map_or(true, |s| s.entries().is_empty())
}

/// Runs a worker against `store` and returns its stderr; it must fail.
fn worker_error(port: u16, store: &str, env: &[(&str, String)]) -> String {
    let mut c = Command::new(BIN);
    c.args([
        "worker",
        "--coordinator",
        &format!("http://127.0.0.1:{port}"),
        "--store",
        store,
        "--name",
        "misconfigured",
    ])
    .env("ACTAIM_TOKEN", "secret")
    .env("RUST_LOG", "warn")
    .stdout(Stdio::null());
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().unwrap();
    assert!(!out.status.success(), "a misconfigured worker ran");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bad_store_settings_are_clear_errors_before_any_work_is_leased() {
    let dir = tempfile::tempdir().unwrap();
    let s3 = SeaweedFs::start(&dir.path().join("s3")).unwrap();
    s3.create_bucket("real").unwrap();
    let c = campaign(dir.path(), SMALL);
    let enc = encoder_file(dir.path());
    let (coord, port) = start_coordinator(&c, &dir.path().join("data"), &enc);
    let good = s3.env();
    let endpoint = s3.endpoint();
    // A bucket that does not exist.
    let e = worker_error(port, "s3://missing/c", &good);
    assert!(e.contains("missing") && e.contains(&endpoint), "{e}");
    assert!(e.contains("bucket does not exist"), "{e}");
    // Wrong credentials.
    let mut wrong = good.clone();
    wrong.retain(|(k, _)| *k != "AWS_SECRET_ACCESS_KEY");
    wrong.push(("AWS_SECRET_ACCESS_KEY", "not-the-secret".to_owned()));
    let e = worker_error(port, "s3://real/c", &wrong);
    assert!(e.contains("real") && e.contains(&endpoint), "{e}");
    assert!(e.contains("credentials were refused"), "{e}");
    // An endpoint nobody listens on.
    let mut away = good.clone();
    away.retain(|(k, _)| *k != "AWS_ENDPOINT_URL");
    away.push(("AWS_ENDPOINT_URL", "http://127.0.0.1:9".to_owned()));
    let e = worker_error(port, "s3://real/c", &away);
    assert!(e.contains("127.0.0.1:9") && e.contains("real"), "{e}");
    assert!(e.contains("cannot be reached"), "{e}");
    // A scheme that is not a store.
    let e = worker_error(port, "gs://real/c", &good);
    assert!(e.contains("not a shard store"), "{e}");
    // None of them leased anything or even registered.
    let status = coordinator_status(port);
    assert_eq!(status.actions_issued, 0);
    assert_eq!(status.workers, 0);
    drop(coord);
}

fn coordinator_status(port: u16) -> actaim_proto::v1::CampaignStatusResponse {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let mut c = actaim_proto::v1::coordinator_client::CoordinatorClient::connect(format!(
            "http://127.0.0.1:{port}"
        ))
        .await
        .unwrap();
        let mut req = tonic::Request::new(actaim_proto::v1::CampaignStatusRequest {});
        req.metadata_mut()
            .insert("authorization", "Bearer secret".parse().unwrap());
        c.campaign_status(req).await.unwrap().into_inner()
    })
}
