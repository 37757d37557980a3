//! The campaign's Prometheus metrics (`GET /metrics`): actions issued and
//! completed, successes, lease re-issues, workers, active leases, and the
//! success rate per task. Served by actaim-telemetry on its own port.

use std::future::Future;

use actaim_telemetry::Exposition;
use tokio::net::TcpListener;

use crate::campaign::Status;
use crate::service::Shared;

/// The exposition text of a status.
pub fn render(s: &Status) -> String {
    let mut e = Exposition::new();
    e.counter(
        "actaim_actions_issued_total",
        "Actions handed out, re-issues included.",
        s.actions_issued as f64,
    )
    .counter(
        "actaim_actions_completed_total",
        "Actions whose result counted (shard committed).",
        s.actions_completed as f64,
    )
    .counter(
        "actaim_successes_total",
        "Counted actions labeled 1.",
        s.successes as f64,
    )
    .counter(
        "actaim_lease_reissues_total",
        "Actions handed out again after their lease expired.",
        s.lease_reissues as f64,
    )
    .gauge(
        "actaim_workers",
        "Registered workers.",
        f64::from(s.workers),
    )
    .gauge(
        "actaim_active_leases",
        "Leases out now.",
        f64::from(s.active_leases),
    )
    .gauge(
        "actaim_encoder_version",
        "Latest published encoder version.",
        f64::from(s.encoder_version),
    )
    .gauge_by(
        "actaim_task_success_rate",
        "Share of a task's counted actions labeled 1.",
        "task",
        s.tasks
            .iter()
            .filter(|(_, _, completed, _)| *completed > 0)
            .map(|(task, _, completed, positives)| {
                (task.as_str(), *positives as f64 / *completed as f64)
            }),
    );
    e.finish()
}

/// Serves `/metrics` on `listener` until `shutdown` resolves.
pub async fn serve_metrics(
    listener: TcpListener,
    shared: Shared,
    shutdown: impl Future<Output = ()>,
) {
    actaim_telemetry::serve(listener, move || render(&shared.lock().status()), shutdown).await;
}
