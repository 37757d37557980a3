//! The real gRPC server on a loopback port: every bad request gets its
//! status code and a message that says what was wrong; health and
//! reflection answer.

#![allow(clippy::unwrap_used)]

use actaim_coordinator::config::TaskSelection;
mod common;

use actaim_coordinator::{Campaign, CampaignConfig, Shared};
use actaim_objects::Category;
use actaim_proto::v1 as pb;
use actaim_proto::v1::coordinator_client::CoordinatorClient;
use common::authed;
use tonic::Code;
use tonic::transport::Channel;

async fn server(dir: &std::path::Path) -> (String, tokio::sync::oneshot::Sender<()>) {
    let mut config = CampaignConfig {
        tasks: TaskSelection {
            categories: vec![Category::Door],
            instances: vec![0],
            states: vec![0],
            views: vec![2],
            train_split_only: true,
            ..TaskSelection::default()
        },
        bootstrap_actions_per_task: 2,
        max_batch: 4,
        ..CampaignConfig::default()
    };
    config.sampler.actions_per_round = 4;
    common::serve_on_loopback(Campaign::open(config, dir).unwrap()).await
}

async fn client(url: &str) -> CoordinatorClient<Channel> {
    CoordinatorClient::connect(url.to_string()).await.unwrap()
}

#[tokio::test]
async fn bad_requests_get_their_codes_and_messages() {
    let dir = tempfile::tempdir().unwrap();
    let (url, _stop) = server(dir.path()).await;
    let mut c = client(&url).await;

    // No token, wrong token.
    let e = c
        .campaign_status(pb::CampaignStatusRequest {})
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::Unauthenticated, "{e}");
    let mut wrong = tonic::Request::new(pb::CampaignStatusRequest {});
    wrong
        .metadata_mut()
        .insert("authorization", "Bearer nope".parse().unwrap());
    assert_eq!(
        c.campaign_status(wrong).await.unwrap_err().code(),
        Code::Unauthenticated
    );

    // Unknown worker.
    let e = c
        .lease_batch(authed(pb::LeaseBatchRequest {
            worker_id: "w99".into(),
            max_actions: 1,
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::NotFound);
    assert!(e.message().contains("unknown worker"), "{}", e.message());

    let w = c
        .register_worker(authed(pb::RegisterWorkerRequest {
            name: "t".into(),
            threads: 1,
        }))
        .await
        .unwrap()
        .into_inner()
        .worker_id;
    // Oversize batch.
    let e = c
        .lease_batch(authed(pb::LeaseBatchRequest {
            worker_id: w.clone(),
            max_actions: 99,
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert!(e.message().contains("max_batch"), "{}", e.message());

    // The first lease asks for the observation; NaN points are refused.
    let lease = match c
        .lease_batch(authed(pb::LeaseBatchRequest {
            worker_id: w.clone(),
            max_actions: 4,
        }))
        .await
        .unwrap()
        .into_inner()
        .outcome
        .unwrap()
    {
        pb::lease_batch_response::Outcome::Lease(l) => l,
        other => panic!("{other:?}"),
    };
    assert!(lease.needs_observation);
    let bad = pb::ReportObservationRequest {
        worker_id: w.clone(),
        lease_id: lease.lease_id,
        points: vec![f32::NAN, 0.0, 0.0],
        eye: vec![1.0, 0.0, 0.0],
    };
    let e = c.report_observation(authed(bad)).await.unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert!(e.message().contains("not finite"), "{}", e.message());
    let points: Vec<f32> = (0..30).flat_map(|i| [0.3, i as f32 * 0.01, 0.5]).collect();
    c.report_observation(authed(pb::ReportObservationRequest {
        worker_id: w.clone(),
        lease_id: lease.lease_id,
        points,
        eye: vec![2.0, 0.0, 1.0],
    }))
    .await
    .unwrap();

    // Unknown lease; a report for an action that is not in the lease; NaN.
    let e = c
        .report_batch(authed(pb::ReportBatchRequest {
            worker_id: w.clone(),
            lease_id: 12345,
            results: vec![],
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::NotFound);
    let lease = match c
        .lease_batch(authed(pb::LeaseBatchRequest {
            worker_id: w.clone(),
            max_actions: 4,
        }))
        .await
        .unwrap()
        .into_inner()
        .outcome
        .unwrap()
    {
        pb::lease_batch_response::Outcome::Lease(l) => l,
        other => panic!("{other:?}"),
    };
    let result = |id: u64, change: f32| pb::ActionResult {
        action_id: id,
        label: false,
        embedding_change: change,
        labeled: false,
        shard: "s0.mcap".into(),
        index_in_shard: 0,
    };
    let e = c
        .report_batch(authed(pb::ReportBatchRequest {
            worker_id: w.clone(),
            lease_id: lease.lease_id,
            results: vec![result(999_999, 0.0)],
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    let id = lease.actions[0].action_id;
    let e = c
        .report_batch(authed(pb::ReportBatchRequest {
            worker_id: w.clone(),
            lease_id: lease.lease_id,
            results: vec![result(id, f32::NAN)],
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    // A shard that claims interactions nobody reported.
    let e = c
        .commit_shard(authed(pb::CommitShardRequest {
            worker_id: w.clone(),
            shard: "s9.mcap".into(),
            bytes: 10,
            interactions: 3,
            location: "s3://b/s9.mcap".into(),
            sha256: "ab".repeat(32),
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::FailedPrecondition);
    // A commit must name its object's checksum.
    let e = c
        .commit_shard(authed(pb::CommitShardRequest {
            worker_id: w.clone(),
            shard: "s9.mcap".into(),
            bytes: 10,
            interactions: 3,
            location: "s3://b/s9.mcap".into(),
            sha256: "not-a-checksum".into(),
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert!(e.message().contains("sha256"), "{}", e.message());
    // Another worker's lease is a stale one for it.
    let other = c
        .register_worker(authed(pb::RegisterWorkerRequest {
            name: "o".into(),
            threads: 1,
        }))
        .await
        .unwrap()
        .into_inner()
        .worker_id;
    let e = c
        .extend_lease(authed(pb::ExtendLeaseRequest {
            worker_id: other,
            lease_id: lease.lease_id,
        }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::FailedPrecondition);
    // No encoder yet.
    let e = c
        .fetch_encoder(authed(pb::FetchEncoderRequest { version: 0 }))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::NotFound);
}

/// Lists the services over one reflection version and fetches the file
/// that defines the Coordinator; both versions share their message shapes.
macro_rules! reflect {
    ($url:expr, $pb:path) => {{
        use $pb as r;
        let channel = Channel::from_shared($url.to_string())
            .unwrap()
            .connect()
            .await
            .unwrap();
        let mut client = r::server_reflection_client::ServerReflectionClient::new(channel);
        let ask = |m| r::ServerReflectionRequest {
            host: String::new(),
            message_request: Some(m),
        };
        let requests = vec![
            ask(r::server_reflection_request::MessageRequest::ListServices(
                String::new(),
            )),
            ask(
                r::server_reflection_request::MessageRequest::FileContainingSymbol(
                    "actaim.v1.Coordinator".into(),
                ),
            ),
        ];
        let mut answers = client
            .server_reflection_info(tokio_stream::iter(requests))
            .await
            .unwrap()
            .into_inner();
        let mut services = Vec::new();
        let mut files = 0;
        while let Some(a) = tokio_stream::StreamExt::next(&mut answers).await {
            match a.unwrap().message_response.unwrap() {
                r::server_reflection_response::MessageResponse::ListServicesResponse(l) => {
                    services.extend(l.service.into_iter().map(|s| s.name));
                }
                r::server_reflection_response::MessageResponse::FileDescriptorResponse(f) => {
                    files += f.file_descriptor_proto.len();
                }
                other => panic!("unexpected reflection answer {other:?}"),
            }
        }
        (services, files)
    }};
}

#[tokio::test]
async fn reflection_answers_in_v1_and_v1alpha() {
    let dir = tempfile::tempdir().unwrap();
    let (url, _stop) = server(dir.path()).await;
    let v1 = reflect!(url, tonic_reflection::pb::v1);
    // v1alpha is what Python's grpcio-reflection, grpcui and older grpcurl speak.
    let v1alpha = reflect!(url, tonic_reflection::pb::v1alpha);
    for (services, files) in [v1, v1alpha] {
        assert!(
            services.iter().any(|s| s == "actaim.v1.Coordinator"),
            "{services:?}"
        );
        assert!(
            services.iter().any(|s| s == "grpc.health.v1.Health"),
            "{services:?}"
        );
        assert!(files >= 1, "no descriptor for actaim.v1.Coordinator");
    }
}

#[tokio::test]
async fn encoders_round_trip_and_health_answers() {
    let dir = tempfile::tempdir().unwrap();
    let (url, _stop) = server(dir.path()).await;
    let mut c = client(&url).await;
    let blob: Vec<u8> = (0..3_000_000u32).map(|i| (i % 251) as u8).collect();
    let chunks: Vec<pb::EncoderChunk> = blob
        .chunks(1 << 20)
        .map(|d| pb::EncoderChunk {
            version: 0,
            data: d.to_vec(),
        })
        .collect();
    let v = c
        .publish_encoder(authed(tokio_stream::iter(chunks)))
        .await
        .unwrap()
        .into_inner()
        .version;
    assert_eq!(v, 1);
    let mut stream = c
        .fetch_encoder(authed(pb::FetchEncoderRequest { version: 1 }))
        .await
        .unwrap()
        .into_inner();
    let mut got = Vec::new();
    while let Some(chunk) = tokio_stream::StreamExt::next(&mut stream).await {
        got.extend(chunk.unwrap().data);
    }
    assert_eq!(got, blob);
    let channel = Channel::from_shared(url).unwrap().connect().await.unwrap();
    let mut health = tonic_health::pb::health_client::HealthClient::new(channel);
    let r = health
        .check(tonic_health::pb::HealthCheckRequest {
            service: "actaim.v1.Coordinator".into(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(
        r.status,
        tonic_health::pb::health_check_response::ServingStatus::Serving as i32
    );
}

#[tokio::test]
async fn the_metrics_endpoint_speaks_prometheus_text() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let dir = tempfile::tempdir().unwrap();
    let shared = Shared::new(Campaign::open(CampaignConfig::default(), dir.path()).unwrap());
    shared.lock().register_worker("w", 1, 0).unwrap();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(actaim_coordinator::metrics::serve_metrics(
        listener,
        shared,
        std::future::pending(),
    ));
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    s.write_all(b"GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n")
        .await
        .unwrap();
    let mut body = String::new();
    s.read_to_string(&mut body).await.unwrap();
    assert!(body.starts_with("HTTP/1.1 200 OK"), "{body}");
    for name in [
        "actaim_actions_issued_total 0",
        "actaim_actions_completed_total 0",
        "actaim_lease_reissues_total 0",
        "actaim_workers 1",
        "# TYPE actaim_task_success_rate gauge",
    ] {
        assert!(body.contains(name), "missing {name} in {body}");
    }
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    s.write_all(b"GET /other HTTP/1.1\r\n\r\n").await.unwrap();
    let mut body = String::new();
    s.read_to_string(&mut body).await.unwrap();
    assert!(body.starts_with("HTTP/1.1 404"), "{body}");
}
