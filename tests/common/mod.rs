//! Helpers for the tests that run the `actaim` binary's processes.

#![allow(clippy::unwrap_used, dead_code)]

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_actaim");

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
        .args(["--data", data.to_str().unwrap()]);
    if let Some(e) = encoder {
        command.args(["--encoder", e.to_str().unwrap()]);
    }
    let mut child = command
        .env("ACTAIM_TOKEN", "secret")
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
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
    let d = actaim_encoder::EncoderDescription::default_for(128, 128).unwrap();
    let bytes = actaim_encoder::DepthEncoder::random(d, 7)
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
