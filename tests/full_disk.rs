//! A full disk, on a small filesystem each test makes itself: a worker whose
//! shard folder fills stops with a clear error and commits nothing
//! truncated; a coordinator whose redb cannot write refuses changes with a
//! clear status and resumes by itself when space returns, with every action
//! still counted once where the trainer reads.
//!
//! Each test reruns itself inside its own user and mount namespace
//! (`unshare`, from util-linux; no root needed), where it mounts a tmpfs of
//! a few MB that only it and the processes it starts see.

#![allow(clippy::unwrap_used)]

mod common;

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{BIN, Proc, campaign, encoder_file, wait};

const INSIDE: &str = "ACTAIM_TEST_SMALL_FS";

/// Outside the namespace: runs the test `name` again inside one and
/// returns false (the caller returns). Inside: true.
fn inside_own_namespace(name: &str) -> bool {
    if std::env::var_os(INSIDE).is_some() {
        return true;
    }
    let out = Command::new("unshare")
        .args(["--user", "--map-root-user", "--mount"])
        .arg(std::env::current_exe().unwrap())
        .args(["--exact", name, "--nocapture", "--test-threads=1"])
        .env(INSIDE, "1")
        .output()
        .expect("running unshare (util-linux)");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{name} in its namespace:\n{text}");
    eprintln!("{text}");
    assert!(
        text.contains("1 passed"),
        "{name} did not run in its namespace:\n{text}"
    );
    false
}

/// Mounts a tmpfs of `bytes` at `dir` (only this namespace sees it).
fn mount_small(dir: &Path, bytes: u64) {
    std::fs::create_dir_all(dir).unwrap();
    let st = Command::new("mount")
        .args([
            "-t",
            "tmpfs",
            "-o",
            &format!("size={bytes}"),
            "actaim-small",
        ])
        .arg(dir)
        .status()
        .unwrap();
    assert!(st.success(), "mounting a tmpfs at {}", dir.display());
}

/// Writes zeros into `path` until the filesystem is full; returns the bytes.
fn fill(path: &Path) -> u64 {
    let mut f = std::fs::File::create(path).unwrap();
    let chunk = vec![0u8; 16 << 10];
    let mut n = 0;
    while f.write_all(&chunk).is_ok() {
        n += chunk.len() as u64;
    }
    // What fits of a last partial chunk.
    while f.write_all(&[0u8; 512]).is_ok() {
        n += 512;
    }
    n
}

fn start_coordinator_logged(c: &Path, data: &Path, enc: &Path, log: &Path) -> (Proc, u16) {
    use std::io::BufRead;
    let mut child = Command::new(BIN)
        .args(["coordinator", "--campaign", c.to_str().unwrap()])
        .args(["--listen", "127.0.0.1:0", "--metrics", "127.0.0.1:0"])
        .args(["--data", data.to_str().unwrap()])
        .args(["--encoder", enc.to_str().unwrap()])
        .env("ACTAIM_TOKEN", "secret")
        .env("RUST_LOG", "info")
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(log).unwrap())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let port = line
        .trim()
        .rsplit(':')
        .next()
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| {
            panic!(
                "coordinator said {line:?}; its log:\n{}",
                std::fs::read_to_string(log).unwrap_or_default()
            )
        });
    (Proc(child), port)
}

fn status(port: u16) -> actaim_proto::v1::CampaignStatusResponse {
    rpc(port, |mut c| async move {
        c.campaign_status(authed(actaim_proto::v1::CampaignStatusRequest {}))
            .await
            .map(tonic::Response::into_inner)
    })
    .unwrap()
}

type Client = actaim_proto::v1::coordinator_client::CoordinatorClient<tonic::transport::Channel>;

fn rpc<T, F, Fut>(port: u16, f: F) -> Result<T, tonic::Status>
where
    F: FnOnce(Client) -> Fut,
    Fut: std::future::Future<Output = Result<T, tonic::Status>>,
{
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let c = Client::connect(format!("http://127.0.0.1:{port}"))
            .await
            .unwrap();
        f(c).await
    })
}

fn authed<T>(m: T) -> tonic::Request<T> {
    let mut r = tonic::Request::new(m);
    r.metadata_mut()
        .insert("authorization", "Bearer secret".parse().unwrap());
    r
}

const LONG: &str = r#"
name = "disk"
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
actions_per_round = 40
"#;
const LONG_TOTAL: usize = 2 * 2 * 2 * 40;

#[test]
fn a_worker_whose_shard_folder_fills_stops_clearly_and_commits_nothing_truncated() {
    if !inside_own_namespace(
        "a_worker_whose_shard_folder_fills_stops_clearly_and_commits_nothing_truncated",
    ) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let small = dir.path().join("small");
    mount_small(&small, 3 << 20);
    let shards = small.join("shards");
    let c = campaign(dir.path(), LONG);
    let enc = encoder_file(dir.path());
    let (_coord, port) = common::start_coordinator(&c, &dir.path().join("data"), &enc);
    let log = dir.path().join("worker.log");
    let mut worker = Proc(
        Command::new(BIN)
            .args([
                "worker",
                "--coordinator",
                &format!("http://127.0.0.1:{port}"),
            ])
            .args(["--out", shards.to_str().unwrap(), "--threads", "1"])
            .args(["--name", "small"])
            .env("ACTAIM_TOKEN", "secret")
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    let st = wait(&mut worker, Duration::from_secs(300));
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        !st.success(),
        "the worker should stop on a full disk:\n{text}"
    );
    assert!(
        text.contains("No space left on device") && text.contains(shards.to_str().unwrap()),
        "the error names the cause and the folder:\n{text}"
    );
    assert!(!text.contains("panicked"), "{text}");
    eprintln!("the worker said: {}", text.lines().last().unwrap_or(""));
    // What was committed decodes in full and is exactly what the
    // coordinator counted; nothing half-written is visible to readers.
    let counts = common::store_counts(
        shards.to_str().unwrap(),
        &actaim_store::S3Options::default(),
    );
    let listed = common::coordinator_counts(port, &actaim_store::S3Options::default());
    assert!(
        !counts.is_empty(),
        "some shards were committed before it filled"
    );
    assert!(counts.len() < LONG_TOTAL, "the disk filled before the end");
    assert_eq!(
        counts, listed,
        "the folder holds exactly the committed list"
    );
    assert!(counts.values().all(|&n| n == 1));
    assert_eq!(status(port).actions_completed, counts.len() as u64);
}

#[test]
fn a_coordinator_whose_disk_fills_refuses_changes_and_resumes_when_space_returns() {
    if !inside_own_namespace(
        "a_coordinator_whose_disk_fills_refuses_changes_and_resumes_when_space_returns",
    ) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let small = dir.path().join("small");
    mount_small(&small, 64 << 20);
    let c = campaign(dir.path(), LONG);
    let enc = encoder_file(dir.path());
    let log = dir.path().join("coordinator.log");
    let (_coord, port) = start_coordinator_logged(&c, &small.join("data"), &enc, &log);
    let shards = dir.path().join("shards");
    let mut worker = common::start_worker(port, &shards, "a");
    // Some work is counted, then the coordinator's disk fills.
    let start = Instant::now();
    while status(port).actions_completed == 0 {
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(100));
    }
    let junk = small.join("junk");
    fill(&junk);
    // A change that must reach the disk is refused with a clear status.
    let start = Instant::now();
    let refused = loop {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the coordinator never refused a change on a full disk"
        );
        let r = rpc(port, |mut c| async move {
            c.register_worker(authed(actaim_proto::v1::RegisterWorkerRequest {
                name: String::new(),
                threads: 1,
            }))
            .await
        });
        match r {
            Err(s) => break s,
            Ok(_) => std::thread::sleep(Duration::from_millis(200)),
        }
    };
    assert_eq!(refused.code(), tonic::Code::Unavailable, "{refused:?}");
    assert!(
        refused.message().contains("No space left on device")
            && refused.message().contains("refused until"),
        "{}",
        refused.message()
    );
    // It stays full a while (a commit that finds free pages inside redb's
    // file still counts, durably; the others are refused and redone).
    std::thread::sleep(Duration::from_secs(2));
    // Space returns: it resumes by itself and the campaign finishes.
    std::fs::remove_file(&junk).unwrap();
    assert!(wait(&mut worker, Duration::from_secs(300)).success());
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.contains("the store cannot write"), "{text}");
    assert!(text.contains("the store writes again"), "{text}");
    let s = status(port);
    assert_eq!(
        (s.phase.as_str(), s.actions_completed),
        ("done", LONG_TOTAL as u64)
    );
    let counts = common::store_counts(
        shards.to_str().unwrap(),
        &actaim_store::S3Options::default(),
    );
    common::assert_exactly_once(&counts, LONG_TOTAL, "the shard folder");
    let listed = common::coordinator_counts(port, &actaim_store::S3Options::default());
    common::assert_exactly_once(&listed, LONG_TOTAL, "the coordinator's list");
}
