//! A Prometheus text endpoint (`GET /metrics`): actions issued and
//! completed, successes, lease re-issues, workers, active leases, and the success rate per
//! task. Plain HTTP/1.1 on its own port; anything but `GET /metrics` gets 404.

use std::fmt::Write as _;
use std::future::Future;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpListener;

use crate::campaign::Status;
use crate::service::Shared;

/// The exposition text of a status.
pub fn render(s: &Status) -> String {
    let mut out = String::new();
    let mut counter = |name: &str, help: &str, kind: &str, v: f64| {
        let _ = writeln!(
            out,
            "# HELP {name} {help}\n# TYPE {name} {kind}\n{name} {v}"
        );
    };
    counter(
        "actaim_actions_issued_total",
        "Actions handed out, re-issues included.",
        "counter",
        s.actions_issued as f64,
    );
    counter(
        "actaim_actions_completed_total",
        "Actions whose result counted (shard committed).",
        "counter",
        s.actions_completed as f64,
    );
    counter(
        "actaim_successes_total",
        "Counted actions labeled 1.",
        "counter",
        s.successes as f64,
    );
    counter(
        "actaim_lease_reissues_total",
        "Actions handed out again after their lease expired.",
        "counter",
        s.lease_reissues as f64,
    );
    counter(
        "actaim_workers",
        "Registered workers.",
        "gauge",
        f64::from(s.workers),
    );
    counter(
        "actaim_active_leases",
        "Leases out now.",
        "gauge",
        f64::from(s.active_leases),
    );
    counter(
        "actaim_encoder_version",
        "Latest published encoder version.",
        "gauge",
        f64::from(s.encoder_version),
    );
    let _ = writeln!(
        out,
        "# HELP actaim_task_success_rate Share of a task's counted actions labeled 1.\n# TYPE actaim_task_success_rate gauge"
    );
    for (task, _, completed, positives) in &s.tasks {
        if *completed > 0 {
            let _ = writeln!(
                out,
                "actaim_task_success_rate{{task=\"{task}\"}} {}",
                *positives as f64 / *completed as f64
            );
        }
    }
    out
}

/// Serves `/metrics` on `listener` until `shutdown` resolves.
pub async fn serve_metrics(
    listener: TcpListener,
    shared: Shared,
    shutdown: impl Future<Output = ()>,
) {
    tokio::pin!(shutdown);
    loop {
        let accepted = tokio::select! {
            _ = &mut shutdown => return,
            a = listener.accept() => a,
        };
        let Ok((mut stream, _)) = accepted else {
            continue;
        };
        let shared = shared.clone();
        tokio::spawn(async move {
            let mut buf = [0u8; 1024];
            let n = stream.read(&mut buf).await.unwrap_or(0);
            let request = String::from_utf8_lossy(&buf[..n]);
            let response = if request.starts_with("GET /metrics") {
                let body = render(&shared.lock().status());
                format!(
                    "HTTP/1.1 200 OK\r\nContent-Type: text/plain; version=0.0.4\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
                    body.len()
                )
            } else {
                "HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
                    .to_string()
            };
            let _ = stream.write_all(response.as_bytes()).await;
        });
    }
}
