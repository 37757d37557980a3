//! `actaim cluster init|health|status|drain`: what a cluster's containers
//! need that a scratch image has no shell for: the shared secrets (token,
//! CA, the coordinator's certificate) made once, a health probe for the
//! coordinator, its status, and a worker's preStop.

use std::path::{Path, PathBuf};
use std::time::Duration;

use actaim_proto::v1 as pb;
use anyhow::{Context, bail};
use clap::{Args, Subcommand};

/// Cluster helpers.
#[derive(Subcommand, Debug)]
pub enum ClusterCommand {
    /// Makes the cluster's secrets in a folder, once: the token, a CA
    /// (ca.crt) and the coordinator's certificate and key (tls.crt,
    /// tls.key) signed by it. Existing ones are kept, so that a restarted
    /// cluster keeps them.
    Init(InitArgs),
    /// Exits 0 if the coordinator answers gRPC health SERVING (the
    /// container healthcheck), 1 with the reason otherwise.
    Health(HealthArgs),
    /// The campaign's phase and counts.
    Status(StatusArgs),
    /// Asks a worker process to finish its batch in hand and stop (SIGTERM),
    /// and waits until it has: a Kubernetes preStop hook, run in the
    /// worker's container (whose process 1 is the worker).
    Drain(DrainArgs),
}

/// `actaim cluster drain`.
#[derive(Args, Debug)]
pub struct DrainArgs {
    /// The worker's process id.
    #[arg(long, default_value_t = 1)]
    pid: i32,
    /// Seconds to wait for it to stop.
    #[arg(long, default_value_t = 170.0)]
    timeout_s: f64,
}

/// `actaim cluster status`.
#[derive(Args, Debug)]
pub struct StatusArgs {
    /// The coordinator's URL.
    #[arg(long, default_value = "http://127.0.0.1:50051")]
    coordinator: String,
    /// One JSON object instead of the line.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    access: super::access::AccessArgs,
}

/// `actaim cluster init`.
#[derive(Args, Debug)]
pub struct InitArgs {
    /// The secrets folder (a volume mounted read-only by the others).
    #[arg(long)]
    secrets: PathBuf,
    /// User id that owns the secrets (the services' user).
    #[arg(long, default_value_t = 65534)]
    owner: u32,
    /// A name the coordinator is reached under (DNS name or IP address),
    /// for its certificate; repeat for several (default: compose's and
    /// deploy/k8s' service names, localhost and 127.0.0.1).
    #[arg(long = "tls-name", value_name = "NAME")]
    tls_names: Vec<String>,
}

/// `actaim cluster health`.
#[derive(Args, Debug)]
pub struct HealthArgs {
    /// The coordinator's URL.
    #[arg(long, default_value = "http://127.0.0.1:50051")]
    coordinator: String,
    /// Seconds to wait for an answer.
    #[arg(long, default_value_t = 3.0)]
    timeout_s: f64,
    /// The cluster CA's certificate, for an https:// coordinator.
    #[arg(long)]
    tls_ca: Option<PathBuf>,
}

/// Runs a cluster helper.
pub fn run(c: ClusterCommand) -> anyhow::Result<()> {
    match c {
        ClusterCommand::Init(a) => init(&a),
        ClusterCommand::Health(a) => health(&a),
        ClusterCommand::Status(a) => status(&a),
        ClusterCommand::Drain(a) => drain(&a),
    }
}

fn drain(a: &DrainArgs) -> anyhow::Result<()> {
    use nix::sys::signal::{Signal, kill};
    use nix::unistd::Pid;
    let pid = Pid::from_raw(a.pid);
    kill(pid, Signal::SIGTERM).with_context(|| format!("signalling process {}", a.pid))?;
    let deadline = std::time::Instant::now() + Duration::from_secs_f64(a.timeout_s.max(0.0));
    // Signal 0 only asks whether the process is still there.
    while kill(pid, None).is_ok() {
        if std::time::Instant::now() > deadline {
            bail!("process {} still runs after {} s", a.pid, a.timeout_s);
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    println!("process {} finished its batch and stopped", a.pid);
    Ok(())
}

/// The campaign's status, asked until the coordinator answers (for at most
/// `patience`).
pub(super) async fn campaign_status(
    client: &actaim_worker::client::Client,
    patience: Duration,
) -> anyhow::Result<pb::CampaignStatusResponse> {
    Ok(actaim_worker::client::with_retry("status", patience, || {
        let mut c = client.clone();
        async move {
            c.campaign_status(pb::CampaignStatusRequest {})
                .await
                .map(tonic::Response::into_inner)
        }
    })
    .await?)
}

fn status(a: &StatusArgs) -> anyhow::Result<()> {
    let access = a.access.access()?;
    let url = a.coordinator.clone();
    let s = super::collect::runtime()?.block_on(async move {
        let client = actaim_worker::client::connect(&url, &access)?;
        campaign_status(&client, Duration::from_secs(10))
            .await
            .with_context(|| format!("asking {url} for the campaign's status"))
    })?;
    if a.json {
        let v = serde_json::json!({
            "phase": s.phase,
            "actions_total": s.actions_total,
            "actions_issued": s.actions_issued,
            "actions_completed": s.actions_completed,
            "successes": s.successes,
            "encoder_version": s.encoder_version,
            "workers": s.workers,
            "lease_reissues": s.lease_reissues,
        });
        println!("{v}");
    } else {
        println!(
            "{}: {}/{} actions counted, {} successes, {} workers, encoder {}, {} re-issues",
            s.phase,
            s.actions_completed,
            s.actions_total,
            s.successes,
            s.workers,
            s.encoder_version,
            s.lease_reissues
        );
    }
    Ok(())
}

fn init(a: &InitArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&a.secrets)
        .with_context(|| format!("creating {}", a.secrets.display()))?;
    let token = a.secrets.join("token");
    if token.exists() {
        println!("{} exists: kept", token.display());
    } else {
        let bytes: [u8; 32] = rand::random();
        let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
        write_secret(&token, &hex, a.owner, 0o400)?;
        println!("wrote a new token to {}", token.display());
    }
    let [ca, crt, key] = ["ca.crt", "tls.crt", "tls.key"].map(|f| a.secrets.join(f));
    match [&ca, &crt, &key].map(|p| p.exists()) {
        [true, true, true] => println!("{}, tls.crt and tls.key exist: kept", ca.display()),
        [false, false, false] => {
            let names = if a.tls_names.is_empty() {
                super::certs::DEFAULT_NAMES.map(String::from).to_vec()
            } else {
                a.tls_names.clone()
            };
            let tls = super::certs::make(&names)?;
            // The key last: a folder with a key has its certificate too.
            write_secret(&ca, &tls.ca_crt, a.owner, 0o444)?;
            write_secret(&crt, &tls.tls_crt, a.owner, 0o444)?;
            write_secret(&key, &tls.tls_key, a.owner, 0o400)?;
            println!(
                "wrote a new CA ({}) and the coordinator's certificate for {}",
                ca.display(),
                names.join(", ")
            );
        }
        _ => bail!(
            "{} holds only some of ca.crt, tls.crt and tls.key: remove them all to make new ones",
            a.secrets.display()
        ),
    }
    Ok(())
}

/// Writes `text` to `path` with `mode`, owned by `owner`, atomically.
fn write_secret(path: &Path, text: &str, owner: u32, mode: u32) -> anyhow::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    let tmp = path.with_extension("part");
    // A read-only leftover of an interrupted run would refuse the write.
    let _ = std::fs::remove_file(&tmp);
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::set_permissions(&tmp, std::fs::Permissions::from_mode(mode))?;
    // Not root (a local run): the file is already ours.
    if let Err(e) = std::os::unix::fs::chown(&tmp, Some(owner), Some(owner))
        && e.kind() != std::io::ErrorKind::PermissionDenied
    {
        return Err(e).with_context(|| format!("giving {} to user {owner}", tmp.display()));
    }
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn health(a: &HealthArgs) -> anyhow::Result<()> {
    use tonic_health::pb::health_check_response::ServingStatus;
    let url = a.coordinator.clone();
    let timeout = Duration::from_secs_f64(a.timeout_s.max(0.1));
    let ca = match &a.tls_ca {
        Some(p) => Some(std::fs::read(p).with_context(|| format!("reading {}", p.display()))?),
        None => None,
    };
    let status = super::collect::runtime()?.block_on(async move {
        let channel = actaim_worker::client::endpoint(&url, ca.as_deref())?
            .connect_timeout(timeout)
            .timeout(timeout)
            .connect()
            .await
            .map_err(|e| match actaim_worker::client::tls_failure(&e) {
                Some(why) => anyhow::anyhow!("TLS: {why} (is --tls-ca the cluster's CA?)"),
                None => anyhow::Error::from(e),
            })
            .with_context(|| format!("connecting to {url}"))?;
        let mut client = tonic_health::pb::health_client::HealthClient::new(channel);
        let r = client
            .check(tonic_health::pb::HealthCheckRequest {
                service: String::new(),
            })
            .await
            .with_context(|| format!("health check of {url}"))?;
        anyhow::Ok(r.into_inner().status)
    })?;
    if status != ServingStatus::Serving as i32 {
        bail!("{} is not serving (health status {status})", a.coordinator);
    }
    println!("{} is serving", a.coordinator);
    Ok(())
}
