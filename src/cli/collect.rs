//! `actaim coordinator`, `actaim worker` and `actaim collect`: the
//! distributed collection, as separate processes or all on this machine.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use actaim_coordinator::{Campaign, CampaignConfig, Shared, serve, serve_tls};
use actaim_worker::{WorkerOptions, run as run_worker};
use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rand::RngCore;

use super::access::{AccessArgs, ServerTlsArgs, TokenArgs};
use super::store::S3Args;

#[derive(Args, Debug)]
pub struct CoordinatorArgs {
    /// Campaign file (TOML; default: the embedded default campaign).
    #[arg(long)]
    campaign: Option<PathBuf>,
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:50051")]
    listen: String,
    /// Folder of the durable state (redb).
    #[arg(long, default_value = "runs/default/coordinator")]
    data: PathBuf,
    /// A depth encoder bundle to publish at start (e.g. a trained one).
    #[arg(long)]
    encoder: Option<PathBuf>,
    /// Address of the Prometheus text endpoint (`GET /metrics`).
    #[arg(long, default_value = "127.0.0.1:9464")]
    metrics: String,
    #[command(flatten)]
    token: TokenArgs,
    #[command(flatten)]
    tls: ServerTlsArgs,
}

#[derive(Args, Debug)]
pub struct WorkerArgs {
    /// Coordinator URL.
    #[arg(long, default_value = "http://127.0.0.1:50051")]
    coordinator: String,
    /// The shard store: a folder, file:///abs/dir or s3://bucket/prefix
    /// (default: the folder --out).
    #[arg(long)]
    store: Option<String>,
    /// Folder for shards when no --store is given.
    #[arg(long, default_value = "runs/default/shards")]
    out: PathBuf,
    /// Local folder for shards before their upload to an S3 store
    /// (default: per worker name under the system's temporary folder).
    #[arg(long)]
    spool: Option<PathBuf>,
    #[command(flatten)]
    s3: S3Args,
    /// Simulation threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// The worker's identity, unique per campaign (default: the host
    /// name). A worker started under the name of one that died replaces
    /// it and settles what it left in the store.
    #[arg(long)]
    name: Option<String>,
    /// Address of the worker's Prometheus endpoint (`GET /metrics`), e.g.
    /// 0.0.0.0:9465 (default: none).
    #[arg(long)]
    metrics: Option<String>,
    #[command(flatten)]
    access: AccessArgs,
}

/// This machine's host name (what a container or pod is called).
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_owned())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "worker".to_owned())
}

#[derive(Args, Debug)]
pub struct CollectArgs {
    /// Campaign file (default: the embedded default campaign).
    #[arg(long)]
    campaign: Option<PathBuf>,
    /// Local worker processes.
    #[arg(long, default_value_t = 2)]
    workers: usize,
    /// Run folder (coordinator/ and shards/ inside).
    #[arg(long, default_value = "runs/default")]
    out: PathBuf,
    /// Encoder bundle to label with; default: a fixed random-weights encoder
    /// (seed 0) until the trainer publishes a trained one.
    #[arg(long)]
    encoder: Option<PathBuf>,
}

pub(super) fn load_campaign(path: &Option<PathBuf>) -> anyhow::Result<CampaignConfig> {
    Ok(match path {
        Some(p) => CampaignConfig::from_toml_file(p)?,
        None => CampaignConfig::embedded_default()?,
    })
}

/// A two-thread runtime for the CLI's async parts.
pub(super) fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")
}

fn publish_initial(shared: &Shared, encoder: Option<&PathBuf>) -> anyhow::Result<()> {
    let mut c = shared.lock();
    if c.status().encoder_version > 0 {
        return Ok(());
    }
    let bytes = match encoder {
        Some(p) => std::fs::read(p).with_context(|| format!("reading encoder {}", p.display()))?,
        None => {
            if c.config().bootstrap_actions_per_task > 0 {
                return Ok(()); // Bootstrap first; the trainer publishes.
            }
            let d = actaim_encoder::EncoderDescription::default_for(128, 128)?;
            actaim_encoder::DepthEncoder::random(d, 0)?.to_bytes()?
        }
    };
    let v = c.publish_encoder(bytes)?;
    tracing::info!(version = v, "published the initial encoder");
    Ok(())
}

pub fn coordinator(a: CoordinatorArgs) -> anyhow::Result<()> {
    let config = load_campaign(&a.campaign)?;
    let token = a.token.token()?;
    let identity = a.tls.identity()?;
    let campaign = Campaign::open(config, &a.data)?;
    let shared = Shared::new(campaign);
    if let Some(p) = &a.encoder {
        publish_initial(&shared, Some(p))?;
    }
    let rt = runtime()?;
    rt.block_on(async {
        let listener = tokio::net::TcpListener::bind(&a.listen)
            .await
            .with_context(|| format!("binding {}", a.listen))?;
        let addr = listener.local_addr()?;
        let metrics = tokio::net::TcpListener::bind(&a.metrics)
            .await
            .with_context(|| format!("binding the metrics endpoint {}", a.metrics))?;
        tracing::info!(addr = %metrics.local_addr()?, "metrics at /metrics");
        tokio::spawn(actaim_coordinator::metrics::serve_metrics(metrics, shared.clone(), std::future::pending()));
        let tls = identity.is_some();
        tracing::info!(%addr, data = %a.data.display(), auth = token.is_some(), tls, "coordinator listening");
        // On stdout, for scripts and tests that start it on port 0.
        println!("listening on {addr}");
        serve_tls(listener, shared, token, identity, async {
            let _ = tokio::signal::ctrl_c().await;
        })
        .await
        .context("gRPC server")
    })
}

/// Set by `collect` (and so `run`) for the local workers it starts: the
/// process id of the collector, whose death ends them.
const PARENT_PID_VAR: &str = "ACTAIM_PARENT_PID";

/// A local worker of `collect` ends with it. Otherwise a collector killed
/// (SIGKILL, or a SIGTERM, which it does not handle) left its workers
/// retrying its vanished coordinator for ever. They are killed, not asked
/// to stop: with their coordinator gone, finishing the batch in hand would
/// only retry for the whole patience, and a batch cut short loses nothing
/// (its shard is never committed; the fault tests cover SIGKILL). Linux
/// only (the parent-death signal); a worker started by hand or in a
/// cluster has no such parent and is not affected.
fn end_with_parent() -> anyhow::Result<()> {
    let Some(parent) = std::env::var(PARENT_PID_VAR)
        .ok()
        .and_then(|v| v.parse::<i32>().ok())
    else {
        return Ok(());
    };
    #[cfg(target_os = "linux")]
    {
        nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGKILL)
            .context("asking to end with the collector")?;
        // The collector may have died before the signal was asked for.
        if nix::unistd::getppid().as_raw() != parent {
            anyhow::bail!("the collector that started this worker (pid {parent}) is gone");
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = parent;
    Ok(())
}

pub fn worker(a: WorkerArgs) -> anyhow::Result<()> {
    end_with_parent()?;
    let access = a.access.access()?;
    let store = a
        .store
        .clone()
        .unwrap_or_else(|| a.out.display().to_string());
    let mut options = WorkerOptions::new(&a.coordinator, store);
    options.s3 = a.s3.options();
    options.spool = a.spool.clone();
    if let Some(t) = a.threads {
        options.threads = t.max(1);
    }
    options.name = a.name.clone().unwrap_or_else(host_name);
    options.access = access;
    let stop = Arc::new(AtomicBool::new(false));
    let rt = runtime()?;
    rt.block_on(async {
        if let Some(addr) = &a.metrics {
            let listener = tokio::net::TcpListener::bind(addr)
                .await
                .with_context(|| format!("binding the metrics endpoint {addr}"))?;
            tracing::info!(addr = %listener.local_addr()?, "metrics at /metrics");
            tokio::spawn(actaim_worker::metrics::serve(
                listener,
                std::future::pending(),
            ));
        }
        // SIGTERM (and Ctrl-C): finish the batch in hand, then stop. That
        // can take up to the retry patience when the coordinator is away,
        // so a second signal stops at once: as safe as SIGKILL, which the
        // fault tests cover (the batch is leased again when its lease
        // expires, and a shard left uncommitted is never read).
        let s = Arc::clone(&stop);
        let mut signals = Shutdown::listen();
        tokio::spawn(async move {
            signals.next().await;
            tracing::info!("stopping after the current batch (signal again to stop at once)");
            s.store(true, Ordering::SeqCst);
            signals.next().await;
            tracing::warn!(
                "stopping at once: the batch in hand is not committed; \
                 the coordinator leases it again when its lease expires"
            );
            std::process::exit(STOPPED_AT_ONCE);
        });
        let summary = run_worker(options, stop).await?;
        println!("{}", serde_json::to_string(&summary)?);
        Ok(())
    })
}

/// The exit status of a worker stopped by a second signal.
const STOPPED_AT_ONCE: i32 = 130;

/// SIGTERM and Ctrl-C, listened for from creation on, so that a second
/// signal sent while the first is handled is not missed.
struct Shutdown {
    #[cfg(unix)]
    streams: Option<(tokio::signal::unix::Signal, tokio::signal::unix::Signal)>,
}

impl Shutdown {
    fn listen() -> Self {
        #[cfg(unix)]
        {
            use tokio::signal::unix::{SignalKind, signal};
            let streams = signal(SignalKind::terminate())
                .and_then(|t| Ok((t, signal(SignalKind::interrupt())?)));
            if let Err(e) = &streams {
                tracing::warn!("cannot listen for SIGTERM and Ctrl-C ({e}): they stop at once");
            }
            Self {
                streams: streams.ok(),
            }
        }
        #[cfg(not(unix))]
        Self {}
    }

    /// Resolves at the next signal.
    async fn next(&mut self) {
        #[cfg(unix)]
        match self.streams.as_mut() {
            Some((term, int)) => {
                tokio::select! {
                    _ = term.recv() => {}
                    _ = int.recv() => {}
                }
            }
            None => std::future::pending::<()>().await,
        }
        #[cfg(not(unix))]
        let _ = tokio::signal::ctrl_c().await;
    }
}

fn spawn_worker(
    port: u16,
    out: &std::path::Path,
    token: &str,
    index: usize,
) -> anyhow::Result<Child> {
    let exe = std::env::current_exe().context("finding the actaim binary")?;
    Command::new(exe)
        .args([
            "worker",
            "--coordinator",
            &format!("http://127.0.0.1:{port}"),
            "--out",
            &out.display().to_string(),
            "--threads",
            "1",
            "--name",
            &format!("local-{index}"),
        ])
        .env("ACTAIM_TOKEN", token)
        .env(PARENT_PID_VAR, std::process::id().to_string())
        .env(
            "RUST_LOG",
            std::env::var("RUST_LOG").unwrap_or_else(|_| "warn".into()),
        )
        .stdout(Stdio::null())
        .spawn()
        .context("starting a worker process")
}

/// The label threshold that goes with the fixed random-weights encoder: its
/// embedding changes are about 100x smaller than a trained autoencoder's
/// (measured: moved parts 1e-3 to 3e-3, misses below 1e-4).
const RANDOM_ENCODER_LAMBDA: f32 = 1e-3;

pub fn collect(a: CollectArgs) -> anyhow::Result<()> {
    let mut config = load_campaign(&a.campaign)?;
    if a.encoder.is_none() && config.bootstrap_actions_per_task == 0 && config.lambda.is_none() {
        config.lambda = Some(RANDOM_ENCODER_LAMBDA);
    }
    let (status, shards) = collect_campaign(config, &a.out, a.workers, a.encoder.as_ref(), |_| {
        Err(anyhow::anyhow!(
            "bootstrap finished: publish a trained encoder (actaim train autoencoder --publish) or rerun with --encoder"
        ))
    })?;
    println!(
        "collected {} interactions ({} successes, {:.1} %) over {} tasks into {} shards under {}",
        status.actions_completed,
        status.successes,
        100.0 * status.successes as f64 / status.actions_completed.max(1) as f64,
        status.tasks.len(),
        shards.entries().len(),
        a.out.join("shards").display()
    );
    Ok(())
}

fn collection_bar(total: u64) -> ProgressBar {
    ProgressBar::new(total).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} actions {msg} {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    )
}

/// Runs a campaign on this machine: the coordinator in this process (state
/// under `out/coordinator`, resumed if there), `workers` local worker
/// processes writing `out/shards`. When the bootstrap is done and no
/// encoder exists, `on_bootstrap` is called with the workers idle (e.g. to
/// train and publish one); the collection then goes on. Returns the final
/// status and the committed shards (exactly the coordinator's list, which
/// includes a shard whose worker died before promoting it).
pub(super) fn collect_campaign(
    config: CampaignConfig,
    out: &std::path::Path,
    workers: usize,
    encoder: Option<&PathBuf>,
    mut on_bootstrap: impl FnMut(&Shared) -> anyhow::Result<()>,
) -> anyhow::Result<(actaim_coordinator::Status, Arc<actaim_store::ShardSet>)> {
    let campaign = Campaign::open(config, &out.join("coordinator"))?;
    let shared = Shared::new(campaign);
    publish_initial(&shared, encoder)?;
    let mut raw = [0u8; 16];
    rand::rng().fill_bytes(&mut raw);
    let token: String = raw.iter().map(|b| format!("{b:02x}")).collect();
    let shards = out.join("shards");
    let rt = runtime()?;
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let (port, server) = rt.block_on(async {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await?;
        let port = listener.local_addr()?.port();
        let s = shared.clone();
        let t = token.clone();
        let server = tokio::spawn(async move {
            serve(listener, s, Some(t), async {
                let _ = stop_rx.await;
            })
            .await
        });
        anyhow::Ok((port, server))
    })?;
    let mut children: Vec<Child> = (0..workers.max(1))
        .map(|i| spawn_worker(port, &shards, &token, i))
        .collect::<anyhow::Result<_>>()?;
    let total = shared.lock().status().actions_total;
    let mut bar = collection_bar(total);
    let result = loop {
        std::thread::sleep(Duration::from_millis(300));
        let s = shared.lock().status();
        bar.set_length(s.actions_total);
        bar.set_position(s.actions_completed);
        bar.set_message(format!(
            "success {:.1} % | {} | reissued {}",
            100.0 * s.successes as f64 / s.actions_completed.max(1) as f64,
            s.phase,
            s.lease_reissues
        ));
        if s.phase == "done" {
            break Ok(s);
        }
        if s.phase == "waiting_for_encoder" {
            bar.finish_and_clear();
            if let Err(e) = on_bootstrap(&shared) {
                break Err(e);
            }
            if shared.lock().status().phase == "waiting_for_encoder" {
                break Err(anyhow::anyhow!(
                    "no encoder was published after the bootstrap"
                ));
            }
            bar = collection_bar(s.actions_total);
            continue;
        }
        // Restart workers that died (the campaign does not depend on them).
        for (i, c) in children.iter_mut().enumerate() {
            if let Ok(Some(status)) = c.try_wait() {
                tracing::warn!(worker = i, %status, "worker exited early; starting another");
                *c = spawn_worker(port, &shards, &token, i)?;
            }
        }
    };
    bar.finish_and_clear();
    if result.is_err() {
        // Workers of an unfinished campaign would wait forever: stop them.
        for c in &mut children {
            let _ = c.kill();
        }
    }
    for c in &mut children {
        let _ = c.wait();
    }
    let _ = stop_tx.send(());
    let _ = rt.block_on(server);
    let s = result?;
    let committed = super::store::committed_in(&shared, "the run's coordinator");
    Ok((s, committed))
}
