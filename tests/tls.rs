//! gRPC over TLS with the material `actaim cluster init` makes: a
//! coordinator serving its certificate, clients that trust the cluster's
//! CA, and clear refusals of a wrong CA, a missing token and mixed-up
//! schemes.

#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use common::{BIN, campaign, encoder_file, fails, ok, start_coordinator_args, wait};

const TINY: &str = r#"
name = "tiny"
lambda = 0.001
rounds = 1
bootstrap_actions_per_task = 0
max_batch = 8
[tasks]
categories = ["door"]
instances = [0]
states = [1]
views = [2]
[sampler]
actions_per_round = 8
"#;

fn init(dir: &Path, extra: &[&str]) -> String {
    let s = dir.to_str().unwrap();
    ok(&[&["cluster", "init", "--secrets", s], extra].concat())
}

/// [`ok`] and [`fails`] for arguments built as owned strings.
fn ok_with(args: Vec<String>) -> String {
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

fn fails_with(args: Vec<String>) -> String {
    fails(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

fn mode(p: &Path) -> u32 {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).unwrap().permissions().mode() & 0o777
}

#[test]
fn cluster_init_makes_a_ca_and_a_coordinator_certificate_once() {
    let dir = tempfile::tempdir().unwrap();
    let secrets = dir.path().join("secrets");
    let said = init(&secrets, &[]);
    assert!(said.contains("wrote a new CA"), "{said}");
    assert!(
        said.contains("coordinator.actaim.svc.cluster.local"),
        "{said}"
    );
    let read = |f: &str| std::fs::read_to_string(secrets.join(f)).unwrap();
    let (ca, crt, key) = (read("ca.crt"), read("tls.crt"), read("tls.key"));
    assert!(ca.starts_with("-----BEGIN CERTIFICATE-----"), "{ca}");
    assert!(crt.starts_with("-----BEGIN CERTIFICATE-----"), "{crt}");
    assert!(key.contains("PRIVATE KEY-----"), "the key is PEM");
    assert_ne!(ca, crt);
    // Certificates are public; the key and the token are not.
    assert_eq!(mode(&secrets.join("ca.crt")), 0o444);
    assert_eq!(mode(&secrets.join("tls.key")), 0o400);
    assert_eq!(mode(&secrets.join("token")), 0o400);
    // A restarted cluster keeps them: running workers stay trusted.
    assert!(init(&secrets, &[]).contains("exist: kept"));
    assert_eq!(read("ca.crt"), ca);
    assert_eq!(read("tls.key"), key);
    // Half a set is refused rather than mixed with new files.
    std::fs::remove_file(secrets.join("tls.crt")).unwrap();
    let e = fails(&["cluster", "init", "--secrets", secrets.to_str().unwrap()]);
    assert!(e.contains("holds only some of ca.crt"), "{e}");
    // A name that is neither a DNS name nor an address is refused.
    let other = dir.path().join("other");
    let e = fails(&[
        "cluster",
        "init",
        "--secrets",
        other.to_str().unwrap(),
        "--tls-name",
        "not a name",
    ]);
    assert!(e.contains("certificate names"), "{e}");
}

#[test]
fn a_coordinator_serving_tls_is_reached_with_the_cluster_ca_and_refuses_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let ours = dir.path().join("ours");
    let theirs = dir.path().join("theirs");
    init(&ours, &[]);
    init(&theirs, &[]);
    let c = campaign(dir.path(), TINY);
    let enc = encoder_file(dir.path());
    let cert = ours.join("tls.crt");
    let key = ours.join("tls.key");
    // A key that is not the certificate's is refused before the port opens.
    let e = fails(&[
        "coordinator",
        "--campaign",
        c.to_str().unwrap(),
        "--listen",
        "127.0.0.1:0",
        "--metrics",
        "127.0.0.1:0",
        "--data",
        dir.path().join("unused").to_str().unwrap(),
        "--insecure-no-auth",
        "--tls-cert",
        theirs.join("tls.crt").to_str().unwrap(),
        "--tls-key",
        key.to_str().unwrap(),
    ]);
    assert!(e.contains("--tls-cert") && e.contains("KeyMismatch"), "{e}");
    let (_coord, port) = start_coordinator_args(
        &c,
        &dir.path().join("data"),
        Some(&enc),
        0,
        &[
            "--token-file",
            ours.join("token").to_str().unwrap(),
            "--tls-cert",
            cert.to_str().unwrap(),
            "--tls-key",
            key.to_str().unwrap(),
        ],
    );
    let https = format!("https://127.0.0.1:{port}");
    let by_name = format!("https://localhost:{port}");
    let ca = ours.join("ca.crt");
    let wrong_ca = theirs.join("ca.crt");
    let token = ours.join("token");
    let (ca, wrong_ca, token) = (
        ca.to_str().unwrap(),
        wrong_ca.to_str().unwrap(),
        token.to_str().unwrap(),
    );

    let status_args = |url: &str, ca: &str| -> Vec<String> {
        [
            "cluster",
            "status",
            "--coordinator",
            url,
            "--tls-ca",
            ca,
            "--token-file",
            token,
        ]
        .map(String::from)
        .to_vec()
    };
    let health = ok(&["cluster", "health", "--coordinator", &https, "--tls-ca", ca]);
    assert!(health.contains("is serving"), "{health}");
    let status = ok_with(status_args(&by_name, ca));
    assert!(status.contains("0/8 actions counted"), "{status}");

    // A CA that did not sign the coordinator's certificate: refused at
    // once (not retried as if the coordinator were away), saying why.
    let e = fails_with(status_args(&https, wrong_ca));
    assert!(e.contains("invalid peer certificate: UnknownIssuer"), "{e}");
    assert!(e.contains("--tls-ca"), "{e}");
    // The same plain words from the probe and from the readers' list.
    let e = fails(&[
        "cluster",
        "health",
        "--coordinator",
        &https,
        "--tls-ca",
        wrong_ca,
    ]);
    assert!(
        e.contains("TLS: invalid peer certificate: UnknownIssuer"),
        "{e}"
    );
    let e = fails(&[
        "shards",
        "verify",
        "--coordinator",
        &https,
        "--tls-ca",
        wrong_ca,
        "--token-file",
        token,
    ]);
    assert!(
        e.contains("TLS with the coordinator: invalid peer certificate"),
        "{e}"
    );
    let shards = dir.path().join("shards");
    let shards = shards.to_str().unwrap();
    let worker = |coordinator: &str, extra: &[&str]| -> Vec<String> {
        let base = ["worker", "--coordinator", coordinator, "--out", shards];
        [&base[..], &["--threads", "1", "--name", "w"], extra]
            .concat()
            .into_iter()
            .map(String::from)
            .collect()
    };
    let e = fails_with(worker(
        &https,
        &["--tls-ca", wrong_ca, "--token-file", token],
    ));
    assert!(
        e.contains("TLS with the coordinator: invalid peer certificate"),
        "{e}"
    );
    // The right CA but no token: the coordinator refuses.
    let e = fails_with(worker(&https, &["--tls-ca", ca, "--insecure-no-auth"]));
    assert!(e.contains("missing 'authorization: Bearer <token>'"), "{e}");
    // Schemes that do not match the flags are refused before any call.
    let e = fails_with(worker(&https, &["--token-file", token]));
    assert!(e.contains("give --tls-ca FILE"), "{e}");
    let plain = format!("http://127.0.0.1:{port}");
    let e = fails_with(worker(&plain, &["--tls-ca", ca, "--token-file", token]));
    assert!(e.contains("is not https://"), "{e}");
    // Plaintext at the TLS port gets no answer.
    let e = fails(&[
        "cluster",
        "health",
        "--coordinator",
        &plain,
        "--timeout-s",
        "2",
    ]);
    assert!(e.contains(&plain), "{e}");

    // And with all of it right, a worker runs the campaign to the end.
    let mut w = common::Proc(
        Command::new(BIN)
            .args(worker(&https, &["--tls-ca", ca, "--token-file", token]))
            .env("RUST_LOG", "warn")
            .spawn()
            .unwrap(),
    );
    assert!(wait(&mut w, Duration::from_secs(120)).success());
    let status = ok_with(status_args(&https, ca));
    assert!(status.starts_with("done: 8/8 actions counted"), "{status}");
}
