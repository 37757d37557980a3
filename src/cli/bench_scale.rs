//! `actaim bench scale`: how far one coordinator goes. A coordinator
//! process (the real binary, on loopback) serves N simulated workers that
//! run the worker's protocol without simulating: lease, wait the time one
//! worker core takes on the batch, report, commit. Per N: lease grants per
//! second, the latency of grants alone (retry replies, "no work now",
//! counted apart), and the coordinator's CPU per 1,000 grants (from
//! /proc/PID/stat, the coordinator process only).

use std::path::Path;
use std::time::{Duration, Instant};

use serde::Serialize;

use super::coordinator_process::CoordinatorProcess;
use super::sim_worker::{self, Window};

/// One coordinator load.
#[derive(Debug, Serialize)]
pub struct ScaleRow {
    /// Simulated workers.
    pub workers: usize,
    /// Leases granted in the window.
    pub grants: u64,
    /// Replies "no work now, retry" in the window.
    pub retries: u64,
    /// Grants per second.
    pub grants_per_s: f64,
    /// Actions handed out per second (grants x batch).
    pub actions_per_s: f64,
    /// Grant latency median, ms.
    pub grant_p50_ms: f64,
    /// Grant latency p99, ms.
    pub grant_p99_ms: f64,
    /// Coordinator CPU seconds per 1,000 grants (their reports and commits
    /// included).
    pub cpu_s_per_1000_grants: f64,
    /// Coordinator CPU use over the window, in cores.
    pub coordinator_cores: f64,
}

/// The campaign: the default's tasks in all five views, rounds as large as
/// the public code's (8 x 200), so that work never runs out in a window.
const CAMPAIGN: &str = r#"
name = "bench-scale"
seed = 0
rounds = 8
bootstrap_actions_per_task = 0
lease_timeout_s = 30.0
max_batch = 16
[sampler]
actions_per_round = 200
eps = 0.2
"#;

/// Batch size the simulated workers ask for.
const BATCH: u32 = 16;

/// Runs `workers` simulated workers for `window` after a warm-up, each
/// spending `16 / per_core_rate` s (+-30 %) on a batch.
fn one_load(
    rt: &tokio::runtime::Runtime,
    dir: &Path,
    workers: usize,
    window: Duration,
    per_core_rate: f64,
) -> anyhow::Result<ScaleRow> {
    let spec = super::coordinator_process::bench_spec(dir, CAMPAIGN, None)?;
    let coordinator = CoordinatorProcess::start(&spec, 0)?;
    let url = coordinator.url.clone();
    // The first lease of each of the 810 tasks asks for its observation:
    // the warm-up gets them out of the window.
    let warm_up = Duration::from_secs(5);
    let t_start = Instant::now() + warm_up;
    let t_end = t_start + window;
    let handles = rt.block_on(async {
        let mut handles = Vec::new();
        for w in 0..workers {
            let url = url.clone();
            let window = Window {
                start: t_start,
                end: t_end,
                max_leases: None,
            };
            handles.push(tokio::spawn(sim_worker::run(
                url,
                w,
                window,
                per_core_rate,
                BATCH,
            )));
        }
        handles
    });
    // The window's CPU: read when it opens and when it closes.
    std::thread::sleep(t_start.saturating_duration_since(Instant::now()));
    let cpu0 = coordinator.cpu_s()?;
    std::thread::sleep(t_end.saturating_duration_since(Instant::now()));
    let cpu1 = coordinator.cpu_s()?;
    let mut seen = sim_worker::Seen::default();
    rt.block_on(async {
        for h in handles {
            let s = h.await??;
            seen.grant_ms.extend(s.grant_ms);
            seen.retries += s.retries;
        }
        anyhow::Ok(())
    })?;
    seen.grant_ms.sort_by(f64::total_cmp);
    let grants = seen.grant_ms.len() as u64;
    let secs = window.as_secs_f64();
    let cpu = cpu1 - cpu0;
    Ok(ScaleRow {
        workers,
        grants,
        retries: seen.retries,
        grants_per_s: grants as f64 / secs,
        actions_per_s: grants as f64 * f64::from(BATCH) / secs,
        grant_p50_ms: super::bench_collect::percentile(&seen.grant_ms, 0.5),
        grant_p99_ms: super::bench_collect::percentile(&seen.grant_ms, 0.99),
        cpu_s_per_1000_grants: if grants > 0 {
            cpu / grants as f64 * 1000.0
        } else {
            f64::NAN
        },
        coordinator_cores: cpu / secs,
    })
}

/// Every load in `workers`, each with a fresh coordinator.
pub fn run(workers: &[usize], window_s: f64, per_core_rate: f64) -> anyhow::Result<Vec<ScaleRow>> {
    let rt = super::collect::runtime()?;
    let dir = tempfile::tempdir()?;
    let mut rows = Vec::new();
    for &n in workers {
        let d = dir.path().join(format!("n{n}"));
        std::fs::create_dir_all(&d)?;
        let row = one_load(&rt, &d, n, Duration::from_secs_f64(window_s), per_core_rate)?;
        tracing::info!(
            workers = n,
            grants_per_s = row.grants_per_s,
            "load measured"
        );
        rows.push(row);
    }
    Ok(rows)
}
