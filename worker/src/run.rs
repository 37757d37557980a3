//! The lease loop: lease, (observe), execute, write, upload, report,
//! commit, promote; until the campaign is done or shutdown is asked for
//! (the batch in hand is finished first). See [`crate::storage`] for why
//! that order keeps the store's readers exact.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use actaim_encoder::DepthEncoder;
use actaim_proto::v1 as pb;
use actaim_shards::ShardWriter;
use actaim_store::{S3Options, ShardStore, Uploaded};

use crate::client::{Access, Client, connect, with_retry};
use crate::error::{Error, Result};
use crate::executor::{Executed, TaskContext};
use crate::settings::CampaignSettings;
use crate::storage::{self, Reconciled, failpoint};

/// How a worker runs.
#[derive(Clone, Debug)]
pub struct WorkerOptions {
    /// Coordinator URL, e.g. `http://127.0.0.1:50051`.
    pub coordinator: String,
    /// The shard store's URL: a folder, `file:///abs/dir` or
    /// `s3://bucket/prefix`.
    pub store: String,
    /// How to reach an S3 store (flags; the rest from `AWS_*`).
    pub s3: S3Options,
    /// Local folder for shards before their upload to an S3 store
    /// (default: per name under the system's temporary folder).
    pub spool: Option<PathBuf>,
    /// Simulation threads (default: the machine's cores).
    pub threads: usize,
    /// The worker's identity across restarts: unique per campaign. A new
    /// worker of the same name replaces the old one and reconciles what it
    /// left in the store.
    pub name: String,
    /// The token and, for `https://`, the CA (none: plaintext, no token).
    pub access: Access,
    /// Rotate shard files at this size.
    pub shard_max_bytes: u64,
    /// How long to keep retrying while the coordinator is away.
    pub patience: Duration,
}

impl WorkerOptions {
    /// Defaults for `coordinator` writing to the store at `store`.
    pub fn new(coordinator: &str, store: impl Into<String>) -> Self {
        Self {
            coordinator: coordinator.to_string(),
            store: store.into(),
            s3: S3Options::default(),
            spool: None,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            name: "worker".into(),
            access: Access::default(),
            shard_max_bytes: 64 << 20,
            patience: Duration::from_secs(120),
        }
    }
}

/// What a worker did.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct WorkerSummary {
    /// Its id at the coordinator.
    pub worker_id: String,
    /// Interactions counted by the coordinator.
    pub counted: u64,
    /// Shards committed.
    pub shards: u64,
    /// Batches dropped because their lease went stale.
    pub dropped_batches: u64,
    /// Seconds spent preparing tasks (model, observation, TSDF).
    pub setup_s: f64,
    /// Seconds spent waiting for work (no task had any).
    pub idle_s: f64,
    /// Seconds spent on batches (simulate, render, label, write, upload,
    /// commit).
    pub batch_s: f64,
    /// What the workers this one replaced had left in the store.
    pub reconciled: Reconciled,
}

/// Runs the worker until the campaign is done or `stop` is set.
pub async fn run(options: WorkerOptions, stop: Arc<AtomicBool>) -> Result<WorkerSummary> {
    // A store that does not work is found before anything is leased.
    let store = ShardStore::open(&options.store, &options.s3)?;
    store.check(true).await?;
    let spool = storage::spool_dir(&store, options.spool.as_deref(), &options.name);
    std::fs::create_dir_all(&spool)
        .map_err(|e| Error::Protocol(format!("{}: {e}", spool.display())))?;
    let mut client = connect(&options.coordinator, &options.access)?;
    let reg = with_retry("register", options.patience, || {
        let mut c = client.clone();
        let req = pb::RegisterWorkerRequest {
            name: options.name.clone(),
            threads: options.threads as u32,
        };
        async move {
            c.register_worker(req)
                .await
                .map(tonic::Response::into_inner)
        }
    })
    .await?;
    let settings = CampaignSettings::from_json(&reg.settings_json)?;
    let worker_id = reg.worker_id.clone();
    tracing::info!(worker = %worker_id, threads = options.threads, store = store.describe(), "registered");
    let reconciled =
        storage::reconcile(&client, &store, &reg.predecessors, &spool, options.patience).await?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.max(1))
        .build()
        .map_err(|e| Error::Protocol(format!("thread pool: {e}")))?;
    let pool = Arc::new(pool);
    let mut tasks: HashMap<String, TaskContext> = HashMap::new();
    let mut encoders: HashMap<u32, Arc<DepthEncoder>> = HashMap::new();
    let mut summary = WorkerSummary {
        worker_id: worker_id.clone(),
        reconciled,
        ..WorkerSummary::default()
    };
    // The previous batch's upload and commit, run during this batch's
    // simulation: at most one is in flight.
    let mut in_flight: Option<tokio::task::JoinHandle<Result<(u64, u64)>>> = None;
    let batch = reg.max_batch.max(1);
    let mut waiting = WaitLog::default();
    while !stop.load(Ordering::SeqCst) {
        let resp = with_retry("lease", options.patience, || {
            let mut c = client.clone();
            let req = pb::LeaseBatchRequest {
                worker_id: worker_id.clone(),
                max_actions: batch,
            };
            async move { c.lease_batch(req).await.map(tonic::Response::into_inner) }
        })
        .await?;
        let lease = match resp.outcome {
            Some(pb::lease_batch_response::Outcome::Lease(l)) => {
                waiting.end();
                l
            }
            Some(pb::lease_batch_response::Outcome::RetryAfterMs(_)) if in_flight.is_some() => {
                // The work left may wait on this worker's own commit.
                settle(&mut summary, in_flight.take()).await?;
                continue;
            }
            Some(pb::lease_batch_response::Outcome::RetryAfterMs(ms)) => {
                waiting.tell(&resp.wait_reason);
                let wait = Duration::from_millis(u64::from(ms.clamp(10, 5000)));
                tokio::time::sleep(wait).await;
                summary.idle_s += wait.as_secs_f64();
                continue;
            }
            Some(pb::lease_batch_response::Outcome::Done(_)) => break,
            None => return Err(Error::Protocol("empty lease response".into())),
        };
        let task = lease
            .task
            .clone()
            .ok_or_else(|| Error::Protocol("lease without task".into()))?;
        if !tasks.contains_key(&task.task_id) {
            let t0 = std::time::Instant::now();
            let t = task.clone();
            let s = settings.clone();
            let ctx = run_blocking(&pool, move || TaskContext::new(&t, &s)).await?;
            tasks.insert(task.task_id.clone(), ctx);
            summary.setup_s += t0.elapsed().as_secs_f64();
        }
        if lease.needs_observation {
            let (points, eye) = tasks
                .get(&task.task_id)
                .map(TaskContext::points_and_eye)
                .unwrap_or_default();
            let reported = with_retry("observation", options.patience, || {
                let mut c = client.clone();
                let req = pb::ReportObservationRequest {
                    worker_id: worker_id.clone(),
                    lease_id: lease.lease_id,
                    points: points.clone(),
                    eye: eye.clone(),
                };
                async move { c.report_observation(req).await.map(|_| ()) }
            })
            .await;
            match reported {
                // The lease went stale or was forgotten by a restarted
                // coordinator: the observation is asked for again.
                Err(Error::Rpc(s)) if dropped(&s) => {
                    tracing::warn!(
                        lease = lease.lease_id,
                        "observation dropped: {}",
                        s.message()
                    );
                }
                other => other?,
            }
            continue;
        }
        let encoder = if lease.encoder_version > 0 {
            let enc = match encoders.entry(lease.encoder_version) {
                std::collections::hash_map::Entry::Occupied(e) => Arc::clone(e.get()),
                std::collections::hash_map::Entry::Vacant(e) => {
                    let fetched =
                        fetch_encoder(&mut client, lease.encoder_version, options.patience).await?;
                    Arc::clone(e.insert(Arc::new(fetched)))
                }
            };
            Some(enc)
        } else {
            None
        };
        let t0 = std::time::Instant::now();
        let written = execute_and_write(
            &client, &options, &spool, &worker_id, &lease, &mut tasks, encoder, &settings, &pool,
        )
        .await;
        // Commit timing may reorder the coordinator's round planning across
        // tasks; action ids name task, round and place, so the same seed
        // still gives the same interactions under the same ids.
        settle(&mut summary, in_flight.take()).await?;
        let w = written?;
        in_flight = Some(tokio::spawn(finalize(
            client.clone(),
            options.clone(),
            store.clone(),
            spool.clone(),
            worker_id.clone(),
            w,
        )));
        crate::metrics::metrics().batch_took(t0.elapsed());
        summary.batch_s += t0.elapsed().as_secs_f64();
    }
    settle(&mut summary, in_flight.take()).await?;
    tracing::info!(
        worker = %worker_id,
        counted = summary.counted,
        shards = summary.shards,
        setup_s = summary.setup_s,
        idle_s = summary.idle_s,
        batch_s = summary.batch_s,
        "worker done"
    );
    Ok(summary)
}

/// Runs `f` on the worker's rayon pool without blocking the async runtime.
async fn run_blocking<T: Send + 'static>(
    pool: &Arc<rayon::ThreadPool>,
    f: impl FnOnce() -> Result<T> + Send + 'static,
) -> Result<T> {
    let (tx, rx) = tokio::sync::oneshot::channel();
    pool.spawn(move || {
        let _ = tx.send(f());
    });
    rx.await
        .map_err(|_| Error::Protocol("simulation thread ended".into()))?
}

async fn fetch_encoder(
    client: &mut Client,
    version: u32,
    patience: Duration,
) -> Result<DepthEncoder> {
    let bytes = crate::client::fetch_encoder_bytes(client, version, patience).await?;
    Ok(DepthEncoder::from_bytes(&bytes)?)
}

/// Whether the coordinator refused a request because its lease went stale
/// or is unknown (a restart forgets leases): the work is redone elsewhere.
fn dropped(s: &tonic::Status) -> bool {
    matches!(
        s.code(),
        tonic::Code::FailedPrecondition | tonic::Code::NotFound
    )
}

/// A batch executed and written to the spool, its lease kept alive.
struct Written {
    lease_id: u64,
    results: Vec<pb::ActionResult>,
    shards: Vec<actaim_shards::ShardInfo>,
    keepalive: tokio::task::JoinHandle<()>,
}

/// Adds a finished batch's outcome to the summary. A batch whose lease went
/// stale or unknown is dropped (its actions are redone elsewhere); other
/// errors stop the worker.
async fn settle(
    summary: &mut WorkerSummary,
    batch: Option<tokio::task::JoinHandle<Result<(u64, u64)>>>,
) -> Result<()> {
    let Some(batch) = batch else {
        return Ok(());
    };
    let outcome = batch
        .await
        .map_err(|e| Error::Protocol(format!("the upload task ended: {e}")))?;
    match outcome {
        Ok((counted, shards)) => {
            crate::metrics::metrics().batch_counted(counted, shards);
            summary.counted += counted;
            summary.shards += shards;
            Ok(())
        }
        Err(Error::Rpc(s)) if dropped(&s) => {
            tracing::warn!("batch dropped: {}", s.message());
            crate::metrics::metrics().batch_dropped();
            summary.dropped_batches += 1;
            Ok(())
        }
        Err(e) => Err(e),
    }
}

/// One batch, first half: execute and write one shard set into the spool.
/// Starts the lease's keepalive, which [`finalize`] stops.
#[allow(clippy::too_many_arguments)]
async fn execute_and_write(
    client: &Client,
    options: &WorkerOptions,
    spool: &std::path::Path,
    worker_id: &str,
    lease: &pb::Lease,
    tasks: &mut HashMap<String, TaskContext>,
    encoder: Option<Arc<DepthEncoder>>,
    settings: &CampaignSettings,
    pool: &Arc<rayon::ThreadPool>,
) -> Result<Written> {
    let task_id = lease
        .task
        .as_ref()
        .map(|t| t.task_id.clone())
        .unwrap_or_default();
    let mut actions = Vec::with_capacity(lease.actions.len());
    for a in &lease.actions {
        let values: [f32; 10] = a.values.as_slice().try_into().map_err(|_| {
            Error::Protocol(format!(
                "action {} has {} values, expected 10",
                a.action_id,
                a.values.len()
            ))
        })?;
        actions.push((a.action_id, values, a.round));
    }
    // Keep the lease alive while working (uploads retried through a store
    // outage included): extend at a third of its life.
    let keepalive = {
        let mut c = client.clone();
        let worker_id = worker_id.to_string();
        let lease_id = lease.lease_id;
        let now_ms = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| i64::try_from(d.as_millis()).unwrap_or(i64::MAX));
        let life_ms = (lease.deadline_unix_ms - now_ms).max(300);
        let every = Duration::from_millis((life_ms / 3).clamp(100, 3000) as u64);
        tokio::spawn(async move {
            loop {
                tokio::time::sleep(every).await;
                let req = pb::ExtendLeaseRequest {
                    worker_id: worker_id.clone(),
                    lease_id,
                };
                if let Err(s) = c.extend_lease(req).await {
                    tracing::warn!(lease = lease_id, "extend failed: {}", s.message());
                }
            }
        })
    };
    let mut ctx = tasks
        .remove(&task_id)
        .ok_or_else(|| Error::Protocol(format!("task {task_id} not prepared")))?;
    let version = lease.encoder_version;
    let settings_c = settings.clone();
    let lease_id = lease.lease_id;
    let out_dir = spool.to_path_buf();
    // Unique even if a restarted coordinator hands out a lease id again.
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis());
    let prefix = format!("{worker_id}-{stamp}-l{lease_id}");
    let prefix_of_batch = prefix.clone();
    let max_bytes = options.shard_max_bytes;
    let pool_c = Arc::clone(pool);
    let written = run_blocking(pool, move || {
        let enc = encoder.as_deref().map(|e| (version, e));
        let executed: Vec<Executed> =
            pool_c.install(|| ctx.execute_batch(&actions, lease_id, enc, &settings_c))?;
        let mut writer = ShardWriter::create(&out_dir, &prefix, max_bytes)?;
        writer.write_task(&ctx.shard_observation())?;
        let mut results = Vec::with_capacity(executed.len());
        for e in &executed {
            let pos = writer.write_interaction(&e.interaction, &e.ground_truth)?;
            results.push(pb::ActionResult {
                action_id: e.interaction.action_index,
                label: e.interaction.label,
                embedding_change: e.interaction.embedding_change,
                labeled: e.labeled,
                shard: pos.shard_file_name,
                index_in_shard: u64::from(pos.index_in_shard),
            });
        }
        let shards = writer.finish()?;
        Ok((ctx, results, shards))
    })
    .await;
    let (ctx, results, shards) = match written {
        Ok(w) => w,
        Err(e) => {
            keepalive.abort();
            // The batch is never committed: what it wrote (a `.tmp` cut
            // short by a full disk, say) is of no use and takes space.
            remove_batch_files(spool, &prefix_of_batch);
            return Err(e);
        }
    };
    tasks.insert(task_id, ctx);
    Ok(Written {
        lease_id,
        results,
        shards,
        keepalive,
    })
}

/// Deletes the files a failed batch wrote into `spool` (their names start
/// with the batch's `prefix` and a dash).
fn remove_batch_files(spool: &std::path::Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(spool) else {
        return;
    };
    let ours = format!("{prefix}-");
    for e in entries.flatten() {
        if e.file_name().to_string_lossy().starts_with(&ours)
            && let Err(err) = std::fs::remove_file(e.path())
        {
            tracing::warn!("removing {}: {err}", e.path().display());
        }
    }
}

/// One batch, second half: upload, report, commit, promote; deletes what a
/// refused batch left. Returns (counted, shards committed).
async fn finalize(
    mut client: Client,
    options: WorkerOptions,
    store: ShardStore,
    spool: PathBuf,
    worker_id: String,
    w: Written,
) -> Result<(u64, u64)> {
    let Written {
        lease_id,
        results,
        shards,
        keepalive,
    } = w;
    let names: Vec<String> = shards.iter().map(|s| s.file_name.clone()).collect();
    let files: Vec<PathBuf> = shards.iter().map(|s| s.path.clone()).collect();
    let mut uploaded = Vec::with_capacity(shards.len());
    for s in &shards {
        let t0 = std::time::Instant::now();
        match storage::upload(&store, &s.path, &s.file_name, options.patience).await {
            Ok(u) => {
                crate::metrics::metrics().upload_took(t0.elapsed(), s.bytes);
                uploaded.push(u);
            }
            Err(e) => {
                // Given up: the lease expires and its actions are redone.
                keepalive.abort();
                storage::discard(&store, &names, &files).await;
                return Err(e);
            }
        }
    }
    failpoint("after-upload");
    let mut committed = Vec::with_capacity(names.len());
    let outcome = report_and_commit(
        &mut client,
        &options,
        &worker_id,
        lease_id,
        results,
        &shards,
        &uploaded,
        &mut committed,
    )
    .await;
    keepalive.abort();
    if !committed.is_empty() {
        failpoint("after-commit");
    }
    // What was acknowledged is promoted, whatever happened to the rest.
    for name in &committed {
        storage::promote(&store, name, options.patience).await;
    }
    let uncommitted: Vec<String> = names
        .iter()
        .filter(|n| !committed.contains(n))
        .cloned()
        .collect();
    match &outcome {
        Ok(_) => {
            if store.local_pending_dir().as_deref() != Some(spool.as_path()) {
                for f in &files {
                    let _ = std::fs::remove_file(f);
                }
            }
        }
        // Refused: these objects must never be mistaken for committed shards.
        Err(Error::Rpc(st))
            if matches!(
                st.code(),
                tonic::Code::FailedPrecondition
                    | tonic::Code::NotFound
                    | tonic::Code::InvalidArgument
            ) =>
        {
            let files: Vec<PathBuf> = files
                .iter()
                .filter(|f| {
                    f.file_name()
                        .is_some_and(|n| uncommitted.iter().any(|u| n == u.as_str()))
                })
                .cloned()
                .collect();
            storage::discard(&store, &uncommitted, &files).await;
        }
        // No answer: the commit may have counted. The uploads stay pending
        // for this worker's successor to settle with the coordinator.
        Err(e) => {
            tracing::warn!(
                "commit unanswered ({e}); its uploads stay in pending/ for reconciliation"
            );
        }
    }
    outcome
}

#[allow(clippy::too_many_arguments)]
async fn report_and_commit(
    client: &mut Client,
    options: &WorkerOptions,
    worker_id: &str,
    lease_id: u64,
    results: Vec<pb::ActionResult>,
    shards: &[actaim_shards::ShardInfo],
    uploaded: &[Uploaded],
    committed: &mut Vec<String>,
) -> Result<(u64, u64)> {
    with_retry("report", options.patience, || {
        let mut c = client.clone();
        let req = pb::ReportBatchRequest {
            worker_id: worker_id.to_string(),
            lease_id,
            results: results.clone(),
        };
        async move { c.report_batch(req).await.map(|_| ()) }
    })
    .await?;
    let mut counted = 0;
    for (s, u) in shards.iter().zip(uploaded) {
        counted += with_retry("commit", options.patience, || {
            let mut c = client.clone();
            let req = pb::CommitShardRequest {
                worker_id: worker_id.to_string(),
                shard: s.file_name.clone(),
                bytes: u.bytes,
                interactions: u64::from(s.interactions),
                location: u.url.clone(),
                sha256: u.sha256.clone(),
            };
            async move { c.commit_shard(req).await.map(|r| r.into_inner().counted) }
        })
        .await?;
        committed.push(s.file_name.clone());
    }
    Ok((counted, shards.len() as u64))
}

/// Logs why the coordinator has no work, once a wait has lasted a few
/// seconds (short waits between rounds are normal), then when the reason
/// changes (counts aside) and every half minute while it lasts.
#[derive(Default)]
struct WaitLog {
    since: Option<std::time::Instant>,
    said: Option<(String, std::time::Instant)>,
}

impl WaitLog {
    const QUIET: Duration = Duration::from_secs(5);
    const REPEAT: Duration = Duration::from_secs(30);

    fn tell(&mut self, reason: &str) {
        let since = *self.since.get_or_insert_with(std::time::Instant::now);
        if reason.is_empty() || since.elapsed() < Self::QUIET {
            return;
        }
        let kind: String = reason.chars().filter(|c| !c.is_ascii_digit()).collect();
        let fresh = match &self.said {
            Some((k, at)) => *k != kind || at.elapsed() >= Self::REPEAT,
            None => true,
        };
        if fresh {
            tracing::info!(
                "no work for {:.0} s: {reason}",
                since.elapsed().as_secs_f64()
            );
            self.said = Some((kind, std::time::Instant::now()));
        }
    }

    fn end(&mut self) {
        *self = Self::default();
    }
}
