//! Helpers for the tests that run the `actaim` binary's processes.

#![allow(clippy::unwrap_used, dead_code)]

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_actaim");

/// Runs `actaim args` to the end, as a user would (no token from the
/// environment: each test says what it gives).
pub fn actaim(args: &[&str]) -> std::process::Output {
    Command::new(BIN)
        .args(args)
        .env("RUST_LOG", "warn")
        .env_remove("ACTAIM_TOKEN")
        .output()
        .unwrap()
}

/// `actaim args`' stdout; it must succeed.
pub fn ok(args: &[&str]) -> String {
    let out = actaim(args);
    assert!(
        out.status.success(),
        "actaim {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// `actaim args`' stderr; it must fail.
pub fn fails(args: &[&str]) -> String {
    let out = actaim(args);
    assert!(!out.status.success(), "actaim {args:?} should fail");
    String::from_utf8(out.stderr).unwrap()
}

pub fn campaign(dir: &Path, text: &str) -> std::path::PathBuf {
    let p = dir.join("campaign.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Kills a child process when dropped, so a failing test leaves nothing behind.
pub struct Proc(pub Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts a coordinator on a free port; returns it and its port.
pub fn start_coordinator(campaign: &Path, data: &Path, encoder: &Path) -> (Proc, u16) {
    start_coordinator_on(campaign, data, encoder, 0)
}

pub fn start_coordinator_on(
    campaign: &Path,
    data: &Path,
    encoder: &Path,
    port: u16,
) -> (Proc, u16) {
    start_coordinator_with(campaign, data, Some(encoder), port)
}

/// Starts a coordinator, with an encoder published at start or none (a
/// bootstrap campaign then waits for one).
pub fn start_coordinator_with(
    campaign: &Path,
    data: &Path,
    encoder: Option<&Path>,
    port: u16,
) -> (Proc, u16) {
    start_coordinator_args(campaign, data, encoder, port, &[])
}

/// Starts a coordinator with `extra` arguments (e.g. --tls-cert/--tls-key).
pub fn start_coordinator_args(
    campaign: &Path,
    data: &Path,
    encoder: Option<&Path>,
    port: u16,
    extra: &[&str],
) -> (Proc, u16) {
    start_coordinator_logged(campaign, data, encoder, port, extra, Stdio::null())
}

/// [`start_coordinator_args`] with the coordinator's log (stderr, at info)
/// sent to `log`.
pub fn start_coordinator_logged(
    campaign: &Path,
    data: &Path,
    encoder: Option<&Path>,
    port: u16,
    extra: &[&str],
    log: Stdio,
) -> (Proc, u16) {
    let listen = format!("127.0.0.1:{port}");
    let mut command = Command::new(BIN);
    command
        .args([
            "coordinator",
            "--campaign",
            campaign.to_str().unwrap(),
            "--listen",
            listen.as_str(),
            "--metrics",
            "127.0.0.1:0",
        ])
        .args(["--data", data.to_str().unwrap()])
        .args(extra);
    if let Some(e) = encoder {
        command.args(["--encoder", e.to_str().unwrap()]);
    }
    let mut child = command
        .env("ACTAIM_TOKEN", "secret")
        .env("RUST_LOG", "info")
        .stdout(Stdio::piped())
        .stderr(log)
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Some(addr) = line.strip_prefix("listening on ") {
                let _ = tx.send(addr.rsplit(':').next().and_then(|p| p.parse::<u16>().ok()));
            }
        }
    });
    let port = rx.recv_timeout(Duration::from_secs(60)).ok().flatten();
    let proc = Proc(child);
    (proc, port.expect("coordinator announced its address"))
}

pub fn start_worker(port: u16, out: &Path, name: &str) -> Proc {
    Proc(
        Command::new(BIN)
            .args([
                "worker",
                "--coordinator",
                &format!("http://127.0.0.1:{port}"),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--threads", "1", "--name", name])
            .env("ACTAIM_TOKEN", "secret")
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

pub fn encoder_file(dir: &Path) -> std::path::PathBuf {
    encoder_file_with_unit(dir, None)
}

/// A random encoder whose description carries `unit` as its change unit.
pub fn encoder_file_with_unit(dir: &Path, unit: Option<f32>) -> std::path::PathBuf {
    let d = actaim_encoder::EncoderDescription::default_for(128, 128).unwrap();
    let bytes = actaim_encoder::DepthEncoder::random(d, 7)
        .unwrap()
        .with_change_unit(unit)
        .unwrap()
        .to_bytes()
        .unwrap();
    let p = dir.join("encoder.safetensors");
    std::fs::write(&p, bytes).unwrap();
    p
}

pub fn wait(child: &mut Proc, limit: Duration) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = child.0.try_wait().unwrap() {
            return s;
        }
        assert!(
            start.elapsed() < limit,
            "process did not finish in {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

pub mod seaweed;

/// Starts a worker writing to the store at `store` (a folder or a URL),
/// with extra environment (S3 credentials, failpoints).
pub fn start_worker_to(port: u16, store: &str, name: &str, env: &[(&str, String)]) -> Proc {
    start_worker_logged(port, store, name, env, Stdio::inherit())
}

/// [`start_worker_to`] with the worker's log (stderr) sent to `log`, so a
/// test can show it when the worker did something unexpected.
pub fn start_worker_logged(
    port: u16,
    store: &str,
    name: &str,
    env: &[(&str, String)],
    log: Stdio,
) -> Proc {
    let mut c = Command::new(BIN);
    c.args([
        "worker",
        "--coordinator",
        &format!("http://127.0.0.1:{port}"),
        "--store",
        store,
    ])
    .args(["--threads", "1", "--name", name])
    .env("ACTAIM_TOKEN", "secret")
    .env("RUST_LOG", "warn")
    .stdout(Stdio::null())
    .stderr(log);
    for (k, v) in env {
        c.env(k, v);
    }
    Proc(c.spawn().unwrap())
}

/// The coordinator's committed list, as readers get it.
pub fn committed_entries(port: u16) -> Vec<actaim_store::ShardEntry> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let shards = rt.block_on(async {
        let mut c = actaim_proto::v1::coordinator_client::CoordinatorClient::connect(format!(
            "http://127.0.0.1:{port}"
        ))
        .await
        .unwrap();
        let mut req = tonic::Request::new(actaim_proto::v1::ListShardsRequest {});
        req.metadata_mut()
            .insert("authorization", "Bearer secret".parse().unwrap());
        c.list_shards(req).await.unwrap().into_inner().shards
    });
    shards
        .into_iter()
        .map(|s| actaim_store::ShardEntry {
            name: s.shard,
            url: s.location,
            bytes: Some(s.bytes),
            sha256: Some(s.sha256),
        })
        .collect()
}

/// How many times the trainer's reader yields each action id: every
/// sample of every split, labeled or not.
pub fn reader_counts(set: actaim_store::ShardSet) -> std::collections::BTreeMap<u64, usize> {
    use actaim_trainer::data::{Dataset, LoaderConfig};
    let input = actaim_encoder::EncoderDescription::default_for(128, 128)
        .unwrap()
        .input;
    let config = LoaderConfig {
        validation_every: 0,
        ..LoaderConfig::default()
    };
    Dataset::open(std::sync::Arc::new(set), input, config)
        .unwrap()
        .yielded_per_action()
        .into_iter()
        .map(|(id, y)| (id, y.samples as usize))
        .collect()
}

/// What the trainer's reader yields from the committed shards of a store.
pub fn store_counts(
    store: &str,
    s3: &actaim_store::S3Options,
) -> std::collections::BTreeMap<u64, usize> {
    reader_counts(actaim_store::ShardSet::from_store(store, s3).unwrap())
}

/// What the trainer's reader yields from a coordinator's committed list.
pub fn coordinator_counts(
    port: u16,
    s3: &actaim_store::S3Options,
) -> std::collections::BTreeMap<u64, usize> {
    reader_counts(actaim_store::ShardSet::from_entries(
        committed_entries(port),
        "the coordinator",
        s3,
    ))
}

/// Asserts that every one of `total` actions is yielded exactly once.
pub fn assert_exactly_once(
    counts: &std::collections::BTreeMap<u64, usize>,
    total: usize,
    what: &str,
) {
    let twice: Vec<_> = counts.iter().filter(|(_, n)| **n > 1).collect();
    assert!(
        twice.is_empty(),
        "{what}: actions present more than once: {twice:?}"
    );
    assert_eq!(counts.len(), total, "{what}: actions lost");
}

/// SIGKILL, then reap.
pub fn kill9(p: &mut Proc) {
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(p.0.id() as i32),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    let _ = p.0.wait();
}
