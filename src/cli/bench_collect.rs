//! `actaim bench collect`: the collection measured end to end (worker
//! processes against an in-process coordinator on loopback), the
//! coordinator's lease latency under 64 concurrent simulated workers, and
//! the GMM refit.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use actaim_coordinator::{Campaign, CampaignConfig, Shared, serve};
use anyhow::Context;
use rand::{Rng, SeedableRng};
use serde::Serialize;

use super::sim_worker::{self, Window};

const TOKEN: &str = "bench";

/// The figures.
#[derive(Debug, Serialize)]
pub struct CollectBench {
    /// Labeled interactions per second by one single-threaded worker process.
    pub interactions_per_s_per_core: f64,
    /// The same actions (every interaction of that run's shards) executed
    /// bare on one thread in this process: a fresh scene and the episode,
    /// no observation, rendering, encoding, writing or reporting.
    pub bare_episodes_per_s: f64,
    /// End to end over bare: the share of a worker core that goes to the
    /// simulation itself.
    pub end_to_end_vs_bare: f64,
    /// Two processes' rate over twice one process's rate.
    pub scaling_1_to_2: f64,
    /// Lease hand-out p99 with 64 concurrent simulated workers.
    pub lease_p99_ms: f64,
    /// Lease hand-out median, same run.
    pub lease_p50_ms: f64,
    /// GMM refit on 1,600 successes, K up to 7 by BIC.
    pub gmm_refit_ms: f64,
    /// Interactions per end-to-end run.
    pub interactions_per_run: u64,
    /// The one-worker rate writing to S3 (SeaweedFS on loopback), same run.
    pub s3_interactions_per_s_per_core: f64,
    /// S3 rate over the folder rate.
    pub s3_vs_folder: f64,
    /// Bytes written to the store per second by one worker core (the S3
    /// run's committed shards over its time).
    pub s3_bytes_per_s_per_core: f64,
    /// The trainer's loader over the S3 campaign, read via the
    /// coordinator's list (fetch, checksum, decode, shuffle, batch).
    pub s3_loader_samples_per_s: f64,
    /// The ActAIM training step on the same batches, samples/s.
    pub training_step_samples_per_s: f64,
    /// Loader over training step.
    pub s3_loader_headroom: f64,
}

fn bench_campaign(tasks: usize) -> anyhow::Result<CampaignConfig> {
    let mut c = CampaignConfig::embedded_default()?;
    c.name = "bench".into();
    c.rounds = 2;
    c.lambda = Some(1e-3);
    c.max_batch = 16;
    c.sampler.actions_per_round = 24;
    let keys = c.task_keys()?;
    let keep: Vec<actaim_objects::Category> = keys
        .iter()
        .filter_map(|k| k.category.parse().ok())
        .collect();
    let mut cats = keep;
    cats.dedup();
    // Two instances x three states per category.
    c.tasks.categories = cats.into_iter().take(tasks.div_ceil(6).max(1)).collect();
    c.tasks.instances = vec![0, 1];
    Ok(c)
}

pub(super) fn random_encoder_bytes() -> anyhow::Result<Vec<u8>> {
    let d = actaim_encoder::EncoderDescription::default_for(128, 128)?;
    Ok(actaim_encoder::DepthEncoder::random(d, 0)?.to_bytes()?)
}

/// Collects the bench campaign with two worker processes into
/// `dir/shards` (real shards for the trainer's bench).
#[cfg(feature = "torch")]
pub fn collect_shards(dir: &Path) -> anyhow::Result<std::path::PathBuf> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let shards = dir.join("shards");
    end_to_end(&rt, dir, 2, &Store::folder(&shards))?;
    Ok(shards)
}

/// Where an end-to-end run's workers write.
struct Store {
    url: String,
    env: Vec<(&'static str, String)>,
}

impl Store {
    fn folder(dir: &Path) -> Self {
        Self {
            url: dir.display().to_string(),
            env: Vec::new(),
        }
    }
}

/// One end-to-end run with `workers` single-threaded worker processes;
/// returns (interactions, seconds, the committed shards).
fn end_to_end(
    rt: &tokio::runtime::Runtime,
    dir: &Path,
    workers: usize,
    store: &Store,
) -> anyhow::Result<(u64, f64, Vec<actaim_store::ShardEntry>)> {
    let config = bench_campaign(36)?;
    let shared = Shared::new(Campaign::open(config, &dir.join("coordinator"))?);
    shared.lock().publish_encoder(random_encoder_bytes()?)?;
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let port = rt.block_on(async {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await?;
        let port = listener.local_addr()?.port();
        let s = shared.clone();
        tokio::spawn(serve(listener, s, Some(TOKEN.into()), async {
            let _ = stop_rx.await;
        }));
        anyhow::Ok(port)
    })?;
    let exe = std::env::current_exe()?;
    let start = Instant::now();
    let mut children = Vec::new();
    for i in 0..workers {
        children.push(
            Command::new(&exe)
                .args([
                    "worker",
                    "--coordinator",
                    &format!("http://127.0.0.1:{port}"),
                ])
                .args(["--store", &store.url, "--threads", "1"])
                .args(["--name", &format!("bench-{i}")])
                .envs(store.env.iter().map(|(k, v)| (*k, v.as_str())))
                .env("ACTAIM_TOKEN", TOKEN)
                .env("RUST_LOG", "error")
                .stdout(Stdio::null())
                .spawn()
                .context("starting a worker")?,
        );
    }
    for mut c in children {
        c.wait()?;
    }
    let seconds = start.elapsed().as_secs_f64();
    let done = shared.lock().status().actions_completed;
    let committed = shared
        .lock()
        .shards()
        .into_iter()
        .map(super::store::entry_of)
        .collect();
    let _ = stop_tx.send(());
    Ok((done, seconds, committed))
}

/// Re-executes every interaction of the shards in `dir` on one thread: the
/// scene of its task built fresh and the episode run, nothing else. The
/// models are built before the clock starts.
fn bare_episodes_per_s(dir: &Path) -> anyhow::Result<f64> {
    let config = bench_campaign(36)?;
    let sim: actaim_sim::SimConfig = match config.worker.get("sim") {
        Some(v) => serde_json::from_value(v.clone())?,
        None => actaim_sim::SimConfig::default(),
    };
    let mut models = std::collections::BTreeMap::new();
    let mut work = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.extension().is_none_or(|e| e != "mcap") {
            continue;
        }
        let reader = actaim_shards::ShardReader::open(&path)?;
        for record in reader.interactions() {
            let record = record?;
            let t = &record.task.task;
            let key = (t.category.clone(), t.instance);
            if !models.contains_key(&key) {
                let model = actaim_sim::ObjectModel::of_object(
                    None,
                    &t.object,
                    &t.category,
                    t.instance,
                    &sim,
                )?;
                models.insert(key.clone(), model);
            }
            work.push((key, t.state, record.interaction.action));
        }
    }
    if work.is_empty() {
        anyhow::bail!("no interactions in {}", dir.display());
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(|| {
        let start = Instant::now();
        for (key, state, action) in &work {
            let mut scene = actaim_sim::Scene::new(&models[key], *state, &sim)?;
            // Rejected and diverged actions cost what they cost the worker.
            let _ = std::hint::black_box(actaim_sim::execute(
                &mut scene,
                &actaim_sim::Action::from_vector(action),
            ));
        }
        Ok(work.len() as f64 / start.elapsed().as_secs_f64())
    })
}

/// 64 simulated workers run the worker's protocol (lease, report fake
/// results, commit) without simulating: each spends the time one worker core
/// would take on its batch (`per_core_rate` interactions/s, measured in the
/// same run) between lease and report. Returns the latencies of granted
/// leases in ms.
fn lease_latencies(
    rt: &tokio::runtime::Runtime,
    dir: &Path,
    per_core_rate: f64,
) -> anyhow::Result<Vec<f64>> {
    let mut config = CampaignConfig::embedded_default()?;
    config.name = "bench-leases".into();
    let shared = Shared::new(Campaign::open(config, dir)?);
    shared.lock().publish_encoder(vec![1])?;
    rt.block_on(async {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await?;
        let url = format!("http://{}", listener.local_addr()?);
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        tokio::spawn(serve(listener, shared.clone(), None, async {
            let _ = stop_rx.await;
        }));
        let window = Window {
            start: Instant::now(),
            end: Instant::now() + Duration::from_secs(3600),
            max_leases: Some(40),
        };
        let handles: Vec<_> = (0..64)
            .map(|w| tokio::spawn(sim_worker::run(url.clone(), w, window, per_core_rate, 16)))
            .collect();
        let mut all = Vec::new();
        for h in handles {
            all.extend(h.await??.grant_ms);
        }
        let _ = stop_tx.send(());
        anyhow::Ok(all)
    })
}

fn gmm_refit_ms() -> anyhow::Result<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let centers: Vec<[f32; 10]> = (0..5)
        .map(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0)))
        .collect();
    let samples: Vec<[f32; 10]> = (0..1600)
        .map(|i| {
            let c = centers[i % 5];
            std::array::from_fn(|d| c[d] + rng.random_range(-0.05..0.05))
        })
        .collect();
    let config = actaim_sampler::SamplerConfig::default();
    let mut times = Vec::new();
    for round in 0..5 {
        let t0 = Instant::now();
        std::hint::black_box(actaim_sampler::refit(&config, 3, 7, round, &samples)?);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

/// Interleaved folder and S3 runs.
const STORE_ROUNDS: usize = 3;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub(super) fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// Runs every measurement.
pub fn run() -> anyhow::Result<CollectBench> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let gmm = gmm_refit_ms()?;
    let dir = tempfile::tempdir()?;
    // One worker into a folder and into a real S3 store on loopback,
    // alternated: this VM's speed drifts by 10-20 % between runs, so the
    // ratio is one of medians over interleaved runs.
    let s3 = actaim_store::seaweed::SeaweedFs::start(&dir.path().join("seaweedfs"))
        .map_err(|e| anyhow::anyhow!("starting SeaweedFS: {e}"))?;
    s3.create_bucket("bench")
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let (mut folder_rates, mut s3_rates, mut s3_byte_rates) = (Vec::new(), Vec::new(), Vec::new());
    let mut committed = Vec::new();
    let mut n1 = 0;
    for round in 0..STORE_ROUNDS {
        let one = dir.path().join(format!("one-{round}"));
        let (n, s, _) = end_to_end(&rt, &one, 1, &Store::folder(&one.join("shards")))?;
        folder_rates.push(n as f64 / s);
        n1 = n;
        let s3_store = Store {
            url: format!("s3://bench/one-{round}"),
            env: s3.env(),
        };
        let (n, s, c) = end_to_end(&rt, &dir.path().join(format!("s3-{round}")), 1, &s3_store)?;
        s3_rates.push(n as f64 / s);
        s3_byte_rates.push(c.iter().filter_map(|e| e.bytes).sum::<u64>() as f64 / s);
        committed = c;
    }
    let rate1 = median(&mut folder_rates);
    let bare = bare_episodes_per_s(&dir.path().join("one-0/shards"))?;
    let rate_s3 = median(&mut s3_rates);
    let two = dir.path().join("two");
    let (n2, s2, _) = end_to_end(&rt, &two, 2, &Store::folder(&two.join("shards")))?;
    let rate2 = n2 as f64 / s2;
    let set = actaim_store::ShardSet::from_entries(
        committed,
        "the bench's coordinator",
        &s3.s3_options(),
    );
    #[cfg(feature = "torch")]
    let (loader, step) = actaim_trainer::bench::loader_against_step(std::sync::Arc::new(set))?;
    // Without libtorch there is no training step to compare with.
    #[cfg(not(feature = "torch"))]
    let (loader, step) = {
        drop(set);
        (f64::NAN, f64::NAN)
    };
    let mut lat = lease_latencies(&rt, &dir.path().join("leases"), rate1)?;
    lat.sort_by(f64::total_cmp);
    Ok(CollectBench {
        interactions_per_s_per_core: rate1,
        bare_episodes_per_s: bare,
        end_to_end_vs_bare: rate1 / bare,
        scaling_1_to_2: rate2 / (2.0 * rate1),
        lease_p99_ms: percentile(&lat, 0.99),
        lease_p50_ms: percentile(&lat, 0.5),
        gmm_refit_ms: gmm,
        interactions_per_run: n1,
        s3_interactions_per_s_per_core: rate_s3,
        s3_vs_folder: rate_s3 / rate1,
        s3_bytes_per_s_per_core: median(&mut s3_byte_rates),
        s3_loader_samples_per_s: loader,
        training_step_samples_per_s: step,
        s3_loader_headroom: loader / step,
    })
}
