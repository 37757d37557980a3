//! `actaim bench chaos`: the exactly-once promise under a storm of faults.
//!
//! One campaign with real coordinator and worker processes of this binary
//! on loopback, while a seeded schedule SIGKILLs workers (each restarted at
//! once under its name), SIGKILLs the coordinator (restarted on the same
//! redb and port) and SIGSTOPs either for longer than a lease. At the end,
//! what counts is what the trainer's reader yields, from the shard folder
//! and from the coordinator's committed list: every action once, none
//! lost, every committed shard decodes, and the campaign's counts equal the
//! shards' contents.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use rand::{Rng, SeedableRng};
use serde::Serialize;

use super::coordinator_process::{CoordinatorProcess, CoordinatorSpec, bench_spec};

/// How hard the storm is.
#[derive(Clone, Debug)]
pub struct ChaosPlan {
    /// Worker processes (one simulation thread each).
    pub workers: usize,
    /// Object instances per category (3 categories x 2 states each).
    pub instances: u32,
    /// Adaptive rounds per task.
    pub rounds: u32,
    /// Actions per task and round.
    pub actions_per_round: u32,
    /// Lease timeout, s; pauses last this plus a second.
    pub lease_s: f64,
    /// Faults to deliver.
    pub worker_kills: u32,
    pub coordinator_kills: u32,
    pub pauses: u32,
    /// The schedule's seed.
    pub seed: u64,
}

impl ChaosPlan {
    /// The full storm: 5,184 labeled actions, 20 worker and 5 coordinator
    /// SIGKILLs, 6 pauses longer than a lease.
    pub fn full() -> Self {
        Self {
            workers: 2,
            instances: 4,
            rounds: 4,
            actions_per_round: 54,
            lease_s: 2.0,
            worker_kills: 20,
            coordinator_kills: 5,
            pauses: 6,
            seed: 1,
        }
    }

    /// The test suite's: 1,152 actions, 8 + 2 SIGKILLs, 2 pauses.
    pub fn quick() -> Self {
        Self {
            instances: 2,
            rounds: 3,
            actions_per_round: 32,
            worker_kills: 8,
            coordinator_kills: 2,
            pauses: 2,
            ..Self::full()
        }
    }

    fn tasks(&self) -> u64 {
        3 * u64::from(self.instances) * 2
    }

    /// Actions the campaign counts.
    pub fn actions(&self) -> u64 {
        self.tasks() * u64::from(self.rounds) * u64::from(self.actions_per_round)
    }

    fn campaign(&self) -> String {
        let instances: Vec<String> = (0..self.instances).map(|i| i.to_string()).collect();
        format!(
            r#"name = "chaos"
seed = {seed}
# The random encoder's changes are ~100x smaller than a trained one's.
lambda = 0.001
rounds = {rounds}
bootstrap_actions_per_task = 0
max_batch = 8
lease_timeout_s = {lease}
[tasks]
categories = ["storage_furniture", "door", "table"]
instances = [{instances}]
states = [0, 1]
views = [2]
[sampler]
actions_per_round = {apr}
"#,
            seed = self.seed,
            rounds = self.rounds,
            lease = self.lease_s,
            instances = instances.join(", "),
            apr = self.actions_per_round,
        )
    }
}

/// What the storm did and what the readers found.
#[derive(Debug, Default, Serialize)]
pub struct ChaosReport {
    pub workers: usize,
    pub worker_kills: u32,
    pub coordinator_kills: u32,
    pub worker_pauses: u32,
    pub coordinator_pauses: u32,
    /// Each pause, s.
    pub pause_s: f64,
    pub lease_s: f64,
    /// Actions the campaign holds.
    pub actions: u64,
    /// Of them labeled (with an encoder, not bootstrap).
    pub labeled: u64,
    /// The campaign's own counts at the end.
    pub campaign_completed: u64,
    pub campaign_successes: u64,
    pub lease_reissues: u64,
    /// Committed shards (the coordinator's list), and those that failed to
    /// decode.
    pub committed_shards: usize,
    pub unreadable_shards: usize,
    /// What the trainer's reader yielded from the shard folder.
    pub folder_samples: u64,
    pub folder_positives: u64,
    /// What it yielded from the coordinator's committed list.
    pub list_samples: u64,
    pub lost: u64,
    pub duplicated: u64,
    /// Whether the campaign's completed and success counts equal the
    /// shards' contents.
    pub counts_match: bool,
    pub wall_s: f64,
}

impl ChaosReport {
    /// Whether the promise held.
    pub fn exact(&self) -> bool {
        self.lost == 0
            && self.duplicated == 0
            && self.unreadable_shards == 0
            && self.counts_match
            && self.folder_samples == self.actions
            && self.list_samples == self.actions
    }
}

struct WorkerProcess {
    name: String,
    child: Child,
}

fn start_worker(url: &str, shards: &Path, name: &str, log: &Path) -> anyhow::Result<WorkerProcess> {
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)?;
    let child = Command::new(std::env::current_exe()?)
        .args(["worker", "--coordinator", url, "--threads", "1"])
        .arg("--out")
        .arg(shards)
        .args(["--name", name, "--insecure-no-auth"])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::from(log))
        .spawn()
        .context("starting a worker")?;
    Ok(WorkerProcess {
        name: name.to_string(),
        child,
    })
}

fn signal(pid: u32, s: Signal) {
    // The process may have just exited: nothing to do then.
    let _ = kill(Pid::from_raw(pid as i32), s);
}

fn kill9(child: &mut Child) {
    signal(child.id(), Signal::SIGKILL);
    let _ = child.wait();
}

/// The last lines of a log, for an error message.
fn tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(15)..].join("\n")
}

/// One fault of the schedule.
#[derive(Clone, Copy, Debug)]
enum Fault {
    KillWorker(usize),
    KillCoordinator,
    PauseWorker(usize),
    PauseCoordinator,
}

/// Runs the storm in `dir` (kept: shards, redb and logs).
pub fn run(plan: &ChaosPlan, dir: &Path) -> anyhow::Result<ChaosReport> {
    std::fs::create_dir_all(dir)?;
    if std::fs::read_dir(dir)?.next().is_some() {
        bail!(
            "{} is not empty: the storm needs a fresh folder",
            dir.display()
        );
    }
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs)?;
    let spec = CoordinatorSpec {
        log_filter: "warn",
        ..bench_spec(dir, &plan.campaign(), Some(logs.join("coordinator.log")))?
    };
    let shards = dir.join("shards");
    let start = Instant::now();
    let mut coordinator = CoordinatorProcess::start(&spec, 0)?;
    let (url, port) = (coordinator.url.clone(), coordinator.port);
    let worker_log = |name: &str| logs.join(format!("{name}.log"));
    let mut workers: Vec<WorkerProcess> = (0..plan.workers)
        .map(|i| {
            let name = format!("w{i}");
            start_worker(&url, &shards, &name, &worker_log(&name))
        })
        .collect::<anyhow::Result<_>>()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(plan.seed);
    let mut report = ChaosReport {
        workers: plan.workers,
        lease_s: plan.lease_s,
        pause_s: plan.lease_s + 1.0,
        actions: plan.actions(),
        ..ChaosReport::default()
    };
    let pause = Duration::from_secs_f64(report.pause_s);
    let progress = indicatif::ProgressBar::new(u64::from(
        plan.worker_kills + plan.coordinator_kills + plan.pauses,
    ))
    .with_style(
        indicatif::ProgressStyle::with_template("{elapsed} faults {bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut finished = vec![false; plan.workers];
    let limit = Duration::from_secs(3600);
    let faults = plan.worker_kills + plan.coordinator_kills + plan.pauses;
    let rt = super::collect::runtime()?;
    // The process stopped now and when it resumes. A pause does not hold
    // the schedule up: the other processes go on, and so do the faults.
    let mut paused: Option<(u32, Instant)> = None;
    while !finished.iter().all(|f| *f) {
        if start.elapsed() > limit {
            bail!(
                "the campaign did not finish in {limit:?} (logs in {})",
                logs.display()
            );
        }
        std::thread::sleep(Duration::from_millis(rng.random_range(50..300)));
        if let Some((pid, until)) = paused
            && Instant::now() >= until
        {
            signal(pid, Signal::SIGCONT);
            paused = None;
        }
        for (i, w) in workers.iter_mut().enumerate() {
            if let Some(status) = w.child.try_wait()? {
                if !status.success() {
                    bail!(
                        "worker {} failed ({status}); its log:\n{}",
                        w.name,
                        tail(&worker_log(&w.name))
                    );
                }
                finished[i] = true;
            }
        }
        if finished.iter().any(|f| *f) {
            // The campaign is ending; what is left is its last batches.
            continue;
        }
        let left = [
            plan.worker_kills - report.worker_kills,
            plan.coordinator_kills - report.coordinator_kills,
            plan.pauses - (report.worker_pauses + report.coordinator_pauses),
        ];
        let total: u32 = left.iter().sum();
        if total == 0 {
            continue;
        }
        // Paced by the campaign's progress, not the clock: fault k (from 1)
        // waits until k / faults of the first FAULTS_WITHIN of the actions
        // are done, so a fast machine gets the same storm as a slow one (at
        // 100-1000 ms apart, the campaign outran the schedule on a fast
        // CPU). A coordinator that does not answer (down, restarting,
        // paused) just delays it.
        let delivered = faults - total;
        let share = FAULTS_WITHIN * f64::from(delivered + 1) / f64::from(faults);
        let due = (plan.actions() as f64 * share) as u64;
        match completed_actions(&rt, &url) {
            Some(done) if done >= due => {}
            _ => continue,
        }
        let mut pick = rng.random_range(0..total);
        let w = rng.random_range(0..plan.workers);
        let fault = if pick < left[0] {
            Fault::KillWorker(w)
        } else {
            pick -= left[0];
            if pick < left[1] {
                Fault::KillCoordinator
            } else if rng.random_bool(0.75) {
                Fault::PauseWorker(w)
            } else {
                Fault::PauseCoordinator
            }
        };
        match fault {
            Fault::KillWorker(i) => {
                kill9(&mut workers[i].child);
                let name = workers[i].name.clone();
                workers[i] = start_worker(&url, &shards, &name, &worker_log(&name))?;
                report.worker_kills += 1;
            }
            Fault::KillCoordinator => {
                kill9(&mut coordinator.child);
                std::thread::sleep(Duration::from_millis(rng.random_range(100..800)));
                coordinator = CoordinatorProcess::start(&spec, port)?;
                report.coordinator_kills += 1;
            }
            // One pause at a time; a process killed while stopped is gone,
            // and its resume signal finds nothing.
            Fault::PauseWorker(_) | Fault::PauseCoordinator if paused.is_some() => continue,
            Fault::PauseWorker(i) => {
                let pid = workers[i].child.id();
                signal(pid, Signal::SIGSTOP);
                paused = Some((pid, Instant::now() + pause));
                report.worker_pauses += 1;
            }
            Fault::PauseCoordinator => {
                let pid = coordinator.child.id();
                signal(pid, Signal::SIGSTOP);
                paused = Some((pid, Instant::now() + pause));
                report.coordinator_pauses += 1;
            }
        }
        tracing::debug!(?fault, "delivered");
        progress.inc(1);
        progress.set_message(format!("{fault:?}"));
    }
    if let Some((pid, _)) = paused {
        signal(pid, Signal::SIGCONT);
    }
    progress.finish_and_clear();
    report.wall_s = start.elapsed().as_secs_f64();
    let delivered = report.worker_kills
        + report.coordinator_kills
        + report.worker_pauses
        + report.coordinator_pauses;
    if delivered < plan.worker_kills + plan.coordinator_kills + plan.pauses {
        bail!(
            "the campaign finished after {delivered} of the schedule's faults: give it more actions"
        );
    }
    count(&url, &shards, &mut report)?;
    drop(coordinator);
    Ok(report)
}

/// The share of the campaign's actions over which the faults are spread:
/// the rest leaves room for a pause (the other worker goes on) and for the
/// redone work after the last kill, before the campaign can end.
const FAULTS_WITHIN: f64 = 0.4;

/// The campaign's completed actions, if its coordinator answers within a
/// second.
fn completed_actions(rt: &tokio::runtime::Runtime, url: &str) -> Option<u64> {
    use actaim_proto::v1::CampaignStatusRequest;
    use actaim_proto::v1::coordinator_client::CoordinatorClient;
    rt.block_on(async {
        tokio::time::timeout(Duration::from_secs(1), async {
            let mut c = CoordinatorClient::connect(url.to_string()).await.ok()?;
            let status = c.campaign_status(CampaignStatusRequest {}).await.ok()?;
            Some(status.into_inner().actions_completed)
        })
        .await
        .ok()
        .flatten()
    })
}

/// Fills in what the readers yield and the campaign's own counts.
fn count(url: &str, shards: &Path, report: &mut ChaosReport) -> anyhow::Result<()> {
    use actaim_proto::v1::coordinator_client::CoordinatorClient;
    use actaim_proto::v1::{CampaignStatusRequest, ListShardsRequest};
    let rt = super::collect::runtime()?;
    let (status, listed) = rt.block_on(async {
        let mut c = CoordinatorClient::connect(url.to_string()).await?;
        let status = c
            .campaign_status(CampaignStatusRequest {})
            .await?
            .into_inner();
        let listed = c
            .list_shards(ListShardsRequest {})
            .await?
            .into_inner()
            .shards;
        anyhow::Ok((status, listed))
    })?;
    report.campaign_completed = status.actions_completed;
    report.campaign_successes = status.successes;
    report.lease_reissues = status.lease_reissues;
    report.committed_shards = listed.len();
    let s3 = actaim_store::S3Options::default();
    let entries: Vec<actaim_store::ShardEntry> = listed
        .into_iter()
        .map(|s| actaim_store::ShardEntry {
            name: s.shard,
            url: s.location,
            bytes: Some(s.bytes),
            sha256: Some(s.sha256),
        })
        .collect();
    // Every committed shard decodes in full.
    let set = actaim_store::ShardSet::from_entries(entries, "the coordinator's list", &s3);
    for e in set.entries() {
        let whole = set.open(e).map_err(anyhow::Error::from).and_then(|r| {
            r.interactions()
                .try_for_each(|i| i.map(|_| ()).map_err(Into::into))
        });
        if let Err(err) = whole {
            tracing::error!("committed shard {} does not decode: {err:#}", e.url);
            report.unreadable_shards += 1;
        }
    }
    let folder = reader_counts(actaim_store::ShardSet::from_store(
        &shards.display().to_string(),
        &s3,
    )?)?;
    let list = reader_counts(set)?;
    report.folder_samples = folder.values().map(|c| c.samples).sum();
    report.folder_positives = folder.values().map(|c| c.positives).sum();
    report.list_samples = list.values().map(|c| c.samples).sum();
    report.labeled = folder.values().map(|c| c.labeled).sum();
    report.duplicated = folder
        .values()
        .chain(list.values())
        .map(|c| c.samples.saturating_sub(1))
        .sum();
    let expected = report.actions;
    report.lost =
        expected.saturating_sub(folder.len() as u64) + expected.saturating_sub(list.len() as u64);
    report.counts_match = report.campaign_completed == folder.len() as u64
        && report.campaign_successes == report.folder_positives;
    Ok(())
}

/// Per action id, what the trainer's data loader yields.
fn reader_counts(
    set: actaim_store::ShardSet,
) -> anyhow::Result<BTreeMap<u64, actaim_trainer::data::Yielded>> {
    use actaim_trainer::data::{Dataset, LoaderConfig};
    let input = actaim_encoder::EncoderDescription::default_for(128, 128)?.input;
    let config = LoaderConfig {
        validation_every: 0,
        ..LoaderConfig::default()
    };
    Ok(Dataset::open(std::sync::Arc::new(set), input, config)?.yielded_per_action())
}

/// The table `bench chaos` prints.
pub fn table(r: &ChaosReport) -> comfy_table::Table {
    let mut t = comfy_table::Table::new();
    t.load_preset(comfy_table::presets::UTF8_FULL_CONDENSED);
    t.set_header(["measure", "value"]);
    let rows: Vec<(&str, String)> = vec![
        ("workers (1 thread each)", r.workers.to_string()),
        ("SIGKILLs of a worker", r.worker_kills.to_string()),
        (
            "SIGKILLs of the coordinator",
            r.coordinator_kills.to_string(),
        ),
        (
            "SIGSTOP pauses (worker / coordinator)",
            format!(
                "{} / {} of {:.1} s (lease {:.1} s)",
                r.worker_pauses, r.coordinator_pauses, r.pause_s, r.lease_s
            ),
        ),
        ("actions in the campaign", r.actions.to_string()),
        ("labeled samples the trainer read", r.labeled.to_string()),
        ("committed shards", r.committed_shards.to_string()),
        (
            "committed shards that do not decode",
            r.unreadable_shards.to_string(),
        ),
        (
            "samples read from the folder / the list",
            format!("{} / {}", r.folder_samples, r.list_samples),
        ),
        ("actions lost", r.lost.to_string()),
        ("actions present twice", r.duplicated.to_string()),
        (
            "campaign counts = shards' contents",
            format!(
                "{} ({} completed, {} successes)",
                r.counts_match, r.campaign_completed, r.campaign_successes
            ),
        ),
        ("lease re-issues", r.lease_reissues.to_string()),
        ("wall time, s", format!("{:.0}", r.wall_s)),
    ];
    for (k, v) in rows {
        t.add_row([k.to_string(), v]);
    }
    t
}

/// `actaim bench chaos`: runs the storm in `dir` (default: a temporary
/// folder), prints the table or JSON; fails unless the promise held.
pub fn bench(
    quick: bool,
    seed: Option<u64>,
    dir: Option<PathBuf>,
    json: bool,
) -> anyhow::Result<()> {
    let mut plan = if quick {
        ChaosPlan::quick()
    } else {
        ChaosPlan::full()
    };
    if let Some(s) = seed {
        plan.seed = s;
    }
    let tmp = tempfile::tempdir()?;
    let dir = dir.unwrap_or_else(|| tmp.path().join("chaos"));
    let report = match run(&plan, &dir) {
        Ok(r) => r,
        Err(e) => {
            // Its logs and shards are what tells why.
            let _ = tmp.keep();
            return Err(e.context(format!("the storm's folder is kept: {}", dir.display())));
        }
    };
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", table(&report));
    }
    if !report.exact() {
        let _ = tmp.keep();
        bail!(
            "the storm broke exactly-once: {} lost, {} twice, {} unreadable shards, counts match: {} (kept in {})",
            report.lost,
            report.duplicated,
            report.unreadable_shards,
            report.counts_match,
            dir.display()
        );
    }
    Ok(())
}
