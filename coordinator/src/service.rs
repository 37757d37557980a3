//! The gRPC face of the campaign: proto <-> domain conversions in one place,
//! the bearer-token check, and the server with health checking and
//! reflection (so `grpcurl` can poke it).

use std::future::Future;
use std::pin::Pin;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{SystemTime, UNIX_EPOCH};

use actaim_proto::v1::coordinator_server::{Coordinator, CoordinatorServer};
use actaim_proto::v1::{self as pb, lease_batch_response::Outcome};
use tokio::net::TcpListener;
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status, Streaming};

use crate::campaign::{Campaign, LeaseOutcome, ReportedResult, RoundInputs};
use crate::error::Error;

/// Encoder bytes per streamed chunk.
const CHUNK_BYTES: usize = 1 << 20;
use actaim_proto::{MAX_ENCODER_BYTES, MAX_MESSAGE_BYTES};

/// Milliseconds since the Unix epoch.
pub fn now_unix_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

/// The shared campaign. A std Mutex is enough: every step is short and
/// synchronous (in-memory change + one redb commit), and no lock is held
/// across an await.
#[derive(Clone)]
pub struct Shared {
    campaign: Arc<Mutex<Campaign>>,
}

impl Shared {
    /// Wraps a campaign.
    pub fn new(campaign: Campaign) -> Self {
        Self {
            campaign: Arc::new(Mutex::new(campaign)),
        }
    }

    /// Plans the rounds that may start now on a blocking thread, without
    /// the lock (GMM refits take milliseconds), then installs them; leases
    /// meanwhile go to other tasks.
    pub fn plan_ready_rounds(&self) {
        let inputs = match self.lock().rounds_to_plan() {
            Ok(v) if !v.is_empty() => v,
            Ok(_) => return,
            Err(e) => {
                tracing::warn!("planning rounds: {e}");
                return;
            }
        };
        let shared = self.clone();
        tokio::task::spawn_blocking(move || {
            let planned = inputs.into_iter().map(RoundInputs::plan).collect();
            if let Err(e) = shared.lock().install_planned(planned) {
                tracing::error!("installing planned rounds: {e}");
            }
        });
    }

    /// Says in the log that the campaign has no encoder yet, at start and
    /// every `every` while nothing moves without one, with how to give it
    /// one: workers waiting in silence look broken.
    pub fn spawn_encoder_wait_notice(
        &self,
        every: std::time::Duration,
    ) -> tokio::task::JoinHandle<()> {
        let shared = self.clone();
        tokio::spawn(async move {
            let mut last: Option<std::time::Instant> = None;
            let start = shared.lock().encoder_start_message();
            if let Some(m) = start {
                tracing::info!("{m}");
                // Said once already: the wait's notice comes a period later.
                if shared.lock().waiting_for_encoder() {
                    last = Some(std::time::Instant::now());
                }
            }
            let mut tick = tokio::time::interval(std::time::Duration::from_secs(1));
            loop {
                tick.tick().await;
                let message = {
                    let c = shared.lock();
                    c.waiting_for_encoder().then(|| c.encoder_wait_message())
                };
                match message {
                    Some(m) if last.is_none_or(|t| t.elapsed() >= every) => {
                        tracing::warn!("{m}");
                        last = Some(std::time::Instant::now());
                    }
                    Some(_) => {}
                    None => last = None,
                }
            }
        })
    }

    /// Every `every`, reopens the campaign from its store if a write failed
    /// (a full disk, say; every change is refused meanwhile), so that the
    /// coordinator resumes by itself once the disk takes writes again.
    pub fn spawn_store_recovery(&self, every: std::time::Duration) -> tokio::task::JoinHandle<()> {
        let shared = self.clone();
        tokio::spawn(async move {
            let mut announced = false;
            loop {
                tokio::time::sleep(every).await;
                let Some(failure) = shared.lock().store_failure() else {
                    continue;
                };
                if !announced {
                    tracing::error!(
                        "the store cannot write ({failure}): changes are refused; reopening it every {every:?}"
                    );
                    announced = true;
                }
                let s = shared.clone();
                let reopened = tokio::task::spawn_blocking(move || s.lock().reopen()).await;
                match reopened {
                    Ok(Ok(())) => {
                        tracing::info!(
                            "the store writes again: the campaign was reopened from disk (leases and uncommitted results are forgotten, their actions pending again)"
                        );
                        announced = false;
                        shared.plan_ready_rounds();
                    }
                    Ok(Err(e)) => tracing::debug!("reopening the store: {e}"),
                    Err(e) => tracing::warn!("reopening the store: {e}"),
                }
            }
        })
    }

    /// Locks it (a poisoned lock is still usable: every step is atomic).
    pub fn lock(&self) -> MutexGuard<'_, Campaign> {
        self.campaign
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// The Coordinator service.
pub struct CoordinatorService {
    shared: Shared,
}

fn task_to_pb(k: &crate::config::TaskKey) -> pb::Task {
    pb::Task {
        task_id: k.id(),
        object: k.object.clone(),
        category: k.category.to_string(),
        instance: k.instance,
        state: k.state,
        view: k.view,
    }
}

#[tonic::async_trait]
impl Coordinator for CoordinatorService {
    #[tracing::instrument(name = "RegisterWorker", skip_all, fields(name = %req.get_ref().name))]
    async fn register_worker(
        &self,
        req: Request<pb::RegisterWorkerRequest>,
    ) -> Result<Response<pb::RegisterWorkerResponse>, Status> {
        let r = req.into_inner();
        let (registered, durable, settings, max_batch) = {
            let mut c = self.shared.lock();
            let (registered, durable) =
                c.register_worker_deferred(&r.name, r.threads, now_unix_ms())?;
            let config = c.config();
            let settings = serde_json::json!({
                "worker": config.worker,
                "lambda": config.lambda,
                "relative_lambda": config.relative_lambda,
                "campaign": config.name,
                "objects": config.folder_source(),
            });
            (registered, durable, settings, config.max_batch)
        };
        // The id is handed out only once its record is on disk.
        durable.wait_async().await?;
        tracing::info!(worker = %registered.id, name = %r.name, threads = r.threads, replaced = ?registered.predecessors, "worker registered");
        Ok(Response::new(pb::RegisterWorkerResponse {
            worker_id: registered.id,
            settings_json: settings.to_string(),
            max_batch,
            predecessors: registered.predecessors,
        }))
    }

    #[tracing::instrument(name = "LeaseBatch", skip_all, fields(worker = %req.get_ref().worker_id))]
    async fn lease_batch(
        &self,
        req: Request<pb::LeaseBatchRequest>,
    ) -> Result<Response<pb::LeaseBatchResponse>, Status> {
        let r = req.into_inner();
        let mut c = self.shared.lock();
        let mut wait_reason = String::new();
        let outcome = match c.lease(&r.worker_id, r.max_actions, now_unix_ms())? {
            LeaseOutcome::Lease(l) => Outcome::Lease(pb::Lease {
                lease_id: l.lease_id,
                task: Some(task_to_pb(&l.task)),
                actions: l
                    .actions
                    .iter()
                    .map(|(id, values, round, gmm)| pb::Action {
                        action_id: *id,
                        values: values.to_vec(),
                        round: *round,
                        origin: if *gmm {
                            pb::ActionOrigin::Gmm as i32
                        } else {
                            pb::ActionOrigin::Random as i32
                        },
                    })
                    .collect(),
                deadline_unix_ms: l.deadline_unix_ms,
                encoder_version: l.encoder_version,
                needs_observation: l.needs_observation,
            }),
            LeaseOutcome::Retry { after_ms, reason } => {
                wait_reason = reason;
                Outcome::RetryAfterMs(after_ms)
            }
            LeaseOutcome::Done => Outcome::Done(true),
        };
        drop(c);
        Ok(Response::new(pb::LeaseBatchResponse {
            outcome: Some(outcome),
            wait_reason,
        }))
    }

    #[tracing::instrument(name = "ExtendLease", skip_all, fields(worker = %req.get_ref().worker_id, lease = req.get_ref().lease_id))]
    async fn extend_lease(
        &self,
        req: Request<pb::ExtendLeaseRequest>,
    ) -> Result<Response<pb::ExtendLeaseResponse>, Status> {
        let r = req.into_inner();
        let deadline = self
            .shared
            .lock()
            .extend(&r.worker_id, r.lease_id, now_unix_ms())?;
        Ok(Response::new(pb::ExtendLeaseResponse {
            deadline_unix_ms: deadline,
        }))
    }

    #[tracing::instrument(name = "ReportObservation", skip_all, fields(worker = %req.get_ref().worker_id, lease = req.get_ref().lease_id))]
    async fn report_observation(
        &self,
        req: Request<pb::ReportObservationRequest>,
    ) -> Result<Response<pb::ReportObservationResponse>, Status> {
        let r = req.into_inner();
        self.shared.lock().report_observation(
            &r.worker_id,
            r.lease_id,
            &r.points,
            &r.eye,
            now_unix_ms(),
        )?;
        self.shared.plan_ready_rounds();
        Ok(Response::new(pb::ReportObservationResponse {}))
    }

    #[tracing::instrument(name = "ReportBatch", skip_all, fields(worker = %req.get_ref().worker_id, lease = req.get_ref().lease_id, results = req.get_ref().results.len()))]
    async fn report_batch(
        &self,
        req: Request<pb::ReportBatchRequest>,
    ) -> Result<Response<pb::ReportBatchResponse>, Status> {
        let r = req.into_inner();
        let results: Vec<ReportedResult> = r
            .results
            .into_iter()
            .map(|x| ReportedResult {
                action_id: x.action_id,
                label: x.label,
                embedding_change: x.embedding_change,
                labeled: x.labeled,
                shard: x.shard,
                index_in_shard: x.index_in_shard,
            })
            .collect();
        let accepted =
            self.shared
                .lock()
                .report(&r.worker_id, r.lease_id, &results, now_unix_ms())?;
        Ok(Response::new(pb::ReportBatchResponse { accepted }))
    }

    #[tracing::instrument(name = "CommitShard", skip_all, fields(worker = %req.get_ref().worker_id, shard = %req.get_ref().shard))]
    async fn commit_shard(
        &self,
        req: Request<pb::CommitShardRequest>,
    ) -> Result<Response<pb::CommitShardResponse>, Status> {
        let r = req.into_inner();
        let committed = self.shared.lock().commit_shard_deferred(
            &r.worker_id,
            &r.shard,
            r.bytes,
            r.interactions,
            &r.location,
            &r.sha256,
            now_unix_ms(),
        );
        self.shared.plan_ready_rounds();
        let (counted, durable) = committed?;
        // Acknowledged only once on disk; the lock is free meanwhile, and
        // commits that arrive together share one fsync.
        if let Some(d) = durable {
            d.wait_async().await?;
        }
        Ok(Response::new(pb::CommitShardResponse { counted }))
    }

    type FetchEncoderStream = Pin<Box<dyn Stream<Item = Result<pb::EncoderChunk, Status>> + Send>>;

    #[tracing::instrument(name = "FetchEncoder", skip_all, fields(version = req.get_ref().version))]
    async fn fetch_encoder(
        &self,
        req: Request<pb::FetchEncoderRequest>,
    ) -> Result<Response<Self::FetchEncoderStream>, Status> {
        let (version, bytes) = self.shared.lock().encoder(req.into_inner().version)?;
        let chunks: Vec<Result<pb::EncoderChunk, Status>> = bytes
            .chunks(CHUNK_BYTES)
            .map(|c| {
                Ok(pb::EncoderChunk {
                    version,
                    data: c.to_vec(),
                })
            })
            .collect();
        Ok(Response::new(Box::pin(tokio_stream::iter(chunks))))
    }

    #[tracing::instrument(name = "PublishEncoder", skip_all)]
    async fn publish_encoder(
        &self,
        req: Request<Streaming<pb::EncoderChunk>>,
    ) -> Result<Response<pb::PublishEncoderResponse>, Status> {
        let mut stream = req.into_inner();
        let mut bytes = Vec::new();
        while let Some(chunk) = stream.next().await {
            bytes.extend_from_slice(&chunk?.data);
            if bytes.len() > MAX_ENCODER_BYTES {
                return Err(Error::InvalidArgument(format!(
                    "encoder larger than {MAX_ENCODER_BYTES} bytes"
                ))
                .into());
            }
        }
        let version = self.shared.lock().publish_encoder(bytes)?;
        Ok(Response::new(pb::PublishEncoderResponse { version }))
    }

    #[tracing::instrument(name = "ListShards", skip_all)]
    async fn list_shards(
        &self,
        _req: Request<pb::ListShardsRequest>,
    ) -> Result<Response<pb::ListShardsResponse>, Status> {
        let (shards, durable) = self.shared.lock().shards_durable()?;
        // Only what survives a crash is handed to readers.
        durable.wait_async().await?;
        let shards = shards
            .into_iter()
            .map(|s| pb::ShardInfo {
                shard: s.shard,
                worker_id: s.worker,
                location: s.location,
                bytes: s.bytes,
                interactions: s.interactions,
                committed_unix_ms: s.committed_unix_ms,
                sha256: s.sha256,
            })
            .collect();
        Ok(Response::new(pb::ListShardsResponse { shards }))
    }

    #[tracing::instrument(name = "CampaignStatus", skip_all)]
    async fn campaign_status(
        &self,
        _req: Request<pb::CampaignStatusRequest>,
    ) -> Result<Response<pb::CampaignStatusResponse>, Status> {
        let s = self.shared.lock().status();
        Ok(Response::new(pb::CampaignStatusResponse {
            phase: s.phase,
            actions_total: s.actions_total,
            actions_issued: s.actions_issued,
            actions_completed: s.actions_completed,
            successes: s.successes,
            encoder_version: s.encoder_version,
            workers: s.workers,
            lease_reissues: s.lease_reissues,
            tasks: s
                .tasks
                .into_iter()
                .map(|(task_id, round, completed, successes)| pb::TaskStatus {
                    task_id,
                    round,
                    completed,
                    successes,
                })
                .collect(),
        }))
    }
}

/// The shared-token check: every call must carry `authorization: Bearer
/// <token>`, else UNAUTHENTICATED. `None` turns it off (local runs only).
#[derive(Clone)]
pub struct TokenCheck {
    expected: Option<Arc<str>>,
}

impl TokenCheck {
    /// Checks for `token`, or nothing when `None`.
    pub fn new(token: Option<String>) -> Self {
        Self {
            expected: token.map(Arc::from),
        }
    }
}

impl tonic::service::Interceptor for TokenCheck {
    fn call(&mut self, req: Request<()>) -> Result<Request<()>, Status> {
        let Some(expected) = &self.expected else {
            return Ok(req);
        };
        let given = req
            .metadata()
            .get("authorization")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "));
        match given {
            Some(t) if constant_time_eq(t.as_bytes(), expected.as_bytes()) => Ok(req),
            Some(_) => Err(Status::unauthenticated("wrong token")),
            None => Err(Status::unauthenticated(
                "missing 'authorization: Bearer <token>' metadata",
            )),
        }
    }
}

fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// Serves the campaign in plaintext on `listener` until `shutdown`
/// resolves (loopback and tests); see [`serve_tls`].
pub async fn serve(
    listener: TcpListener,
    shared: Shared,
    token: Option<String>,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<(), tonic::transport::Error> {
    serve_tls(listener, shared, token, None, shutdown).await
}

/// Serves the campaign on `listener` until `shutdown` resolves: the
/// Coordinator service behind the token check, gRPC health (`actaim.v1.
/// Coordinator` SERVING) and server reflection, over TLS with `identity`
/// (the coordinator's certificate chain and key) when given.
pub async fn serve_tls(
    listener: TcpListener,
    shared: Shared,
    token: Option<String>,
    identity: Option<tonic::transport::Identity>,
    shutdown: impl Future<Output = ()> + Send,
) -> Result<(), tonic::transport::Error> {
    let (health_reporter, health) = tonic_health::server::health_reporter();
    health_reporter
        .set_serving::<CoordinatorServer<CoordinatorService>>()
        .await;
    // Both reflection versions: grpcurl speaks v1, Python's grpcio-reflection
    // client, grpcui and older grpcurl speak v1alpha.
    let descriptors = || {
        tonic_reflection::server::Builder::configure()
            .register_encoded_file_descriptor_set(actaim_proto::FILE_DESCRIPTOR_SET)
            .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
    };
    let reflection_v1 = descriptors()
        .build_v1()
        .inspect_err(|e| tracing::warn!("server reflection v1 is off: {e}"))
        .ok();
    let reflection_v1alpha = descriptors()
        .build_v1alpha()
        .inspect_err(|e| tracing::warn!("server reflection v1alpha is off: {e}"))
        .ok();
    let recovery = shared.spawn_store_recovery(std::time::Duration::from_secs(1));
    let notice = shared.spawn_encoder_wait_notice(std::time::Duration::from_secs(30));
    let service = tonic::service::interceptor::InterceptedService::new(
        CoordinatorServer::new(CoordinatorService { shared })
            .max_decoding_message_size(MAX_MESSAGE_BYTES)
            .max_encoding_message_size(MAX_MESSAGE_BYTES),
        TokenCheck::new(token),
    );
    // TCP_NODELAY: without it every unary call waits ~40 ms (stack-facts).
    let incoming = tonic::transport::server::TcpIncoming::from(listener).with_nodelay(Some(true));
    let mut builder = tonic::transport::Server::builder();
    if let Some(identity) = identity {
        builder =
            builder.tls_config(tonic::transport::ServerTlsConfig::new().identity(identity))?;
    }
    let mut router = builder.add_service(health).add_service(service);
    if let Some(r) = reflection_v1 {
        router = router.add_service(r);
    }
    if let Some(r) = reflection_v1alpha {
        router = router.add_service(r);
    }
    let served = router
        .serve_with_incoming_shutdown(incoming, shutdown)
        .await;
    recovery.abort();
    notice.abort();
    served
}
