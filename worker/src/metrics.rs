//! The worker's Prometheus metrics (`GET /metrics` on `--metrics`):
//! interactions counted and their rate, batch and upload seconds, and
//! retries against the coordinator and the store. Process-wide counters:
//! one worker runs per process, and the retry loops that count are generic
//! helpers with no worker at hand.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use actaim_telemetry::Exposition;

/// Counters of this process's worker.
#[derive(Debug, Default)]
pub struct Metrics {
    interactions: AtomicU64,
    shards: AtomicU64,
    batches: AtomicU64,
    dropped_batches: AtomicU64,
    batch_us: AtomicU64,
    upload_us: AtomicU64,
    uploaded_bytes: AtomicU64,
    rpc_retries: AtomicU64,
    store_retries: AtomicU64,
}

static METRICS: Metrics = Metrics {
    interactions: AtomicU64::new(0),
    shards: AtomicU64::new(0),
    batches: AtomicU64::new(0),
    dropped_batches: AtomicU64::new(0),
    batch_us: AtomicU64::new(0),
    upload_us: AtomicU64::new(0),
    uploaded_bytes: AtomicU64::new(0),
    rpc_retries: AtomicU64::new(0),
    store_retries: AtomicU64::new(0),
};
static STARTED: OnceLock<Instant> = OnceLock::new();

/// This process's counters.
pub fn metrics() -> &'static Metrics {
    STARTED.get_or_init(Instant::now);
    &METRICS
}

fn add(c: &AtomicU64, n: u64) {
    c.fetch_add(n, Ordering::Relaxed);
}

fn micros(d: Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX)
}

impl Metrics {
    /// A batch whose interactions counted.
    pub fn batch_counted(&self, interactions: u64, shards: u64) {
        add(&self.interactions, interactions);
        add(&self.shards, shards);
    }

    /// A batch dropped (its lease went stale).
    pub fn batch_dropped(&self) {
        add(&self.dropped_batches, 1);
    }

    /// A batch's simulation, rendering, labeling and writing.
    pub fn batch_took(&self, d: Duration) {
        add(&self.batches, 1);
        add(&self.batch_us, micros(d));
    }

    /// One shard's upload.
    pub fn upload_took(&self, d: Duration, bytes: u64) {
        add(&self.upload_us, micros(d));
        add(&self.uploaded_bytes, bytes);
    }

    /// A call to the coordinator retried.
    pub fn rpc_retried(&self) {
        add(&self.rpc_retries, 1);
    }

    /// A call to the store retried.
    pub fn store_retried(&self) {
        add(&self.store_retries, 1);
    }

    /// The exposition text.
    pub fn render(&self) -> String {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed) as f64;
        let up = STARTED.get().map_or(0.0, |t| t.elapsed().as_secs_f64());
        let mut e = Exposition::new();
        e.counter(
            "actaim_worker_interactions_total",
            "Interactions of this worker that the coordinator counted.",
            get(&self.interactions),
        )
        .gauge(
            "actaim_worker_interactions_per_second",
            "Counted interactions per second since the worker started.",
            if up > 0.0 {
                get(&self.interactions) / up
            } else {
                0.0
            },
        )
        .counter(
            "actaim_worker_shards_total",
            "Shards committed.",
            get(&self.shards),
        )
        .counter(
            "actaim_worker_batches_total",
            "Batches executed and written.",
            get(&self.batches),
        )
        .counter(
            "actaim_worker_dropped_batches_total",
            "Batches dropped because their lease went stale.",
            get(&self.dropped_batches),
        )
        .counter(
            "actaim_worker_batch_seconds_total",
            "Seconds spent simulating, rendering, labeling and writing batches.",
            get(&self.batch_us) / 1e6,
        )
        .counter(
            "actaim_worker_upload_seconds_total",
            "Seconds spent uploading shards to the store.",
            get(&self.upload_us) / 1e6,
        )
        .counter(
            "actaim_worker_uploaded_bytes_total",
            "Bytes of shards uploaded.",
            get(&self.uploaded_bytes),
        )
        .counter(
            "actaim_worker_rpc_retries_total",
            "Calls to the coordinator retried because it was away.",
            get(&self.rpc_retries),
        )
        .counter(
            "actaim_worker_store_retries_total",
            "Calls to the shard store retried because it failed.",
            get(&self.store_retries),
        );
        e.finish()
    }
}

/// Serves this worker's metrics on `listener` until `shutdown` resolves.
pub async fn serve(
    listener: tokio::net::TcpListener,
    shutdown: impl std::future::Future<Output = ()>,
) {
    let m = metrics();
    actaim_telemetry::serve(listener, move || m.render(), shutdown).await;
}
