//! `actaim bench`: the hot paths measured on one core, as a table or JSON.

use std::time::Duration;

use actaim_sim::bench::run_sim_bench;
use clap::Subcommand;
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// End-to-end collection, lease latency, GMM refit.
    Collect {
        /// One JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Training samples/s (autoencoder, ActAIM), the same step in PyTorch,
    /// and the data loader's rate.
    #[cfg(feature = "torch")]
    Train {
        /// One JSON object instead of the table.
        #[arg(long)]
        json: bool,
        /// Shards to load (default: collect the bench campaign first).
        #[arg(long)]
        shards: Option<std::path::PathBuf>,
    },
    /// The exactly-once promise under a storm: a campaign of real
    /// processes while a seeded schedule SIGKILLs and SIGSTOPs workers and
    /// the coordinator; counted where the trainer reads.
    #[cfg(feature = "torch")]
    Chaos {
        /// The test suite's smaller storm (1,152 actions, 12 faults).
        #[arg(long)]
        quick: bool,
        /// The schedule's seed (default: the plan's).
        #[arg(long)]
        seed: Option<u64>,
        /// Where to keep the campaign, shards and logs (default: a
        /// temporary folder, kept only on failure).
        #[arg(long)]
        dir: Option<std::path::PathBuf>,
        /// One JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// How far one coordinator goes: N simulated workers against a
    /// coordinator process; grants/s, grant latency, CPU per 1,000 grants.
    Scale {
        /// Simulated worker counts, one load each.
        #[arg(long, value_delimiter = ',', default_value = "16,64,256,1000")]
        workers: Vec<usize>,
        /// Seconds each load is measured (after a 5 s warm-up).
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Interactions per second one worker core labels (sets the time a
        /// simulated worker spends on a batch; `bench collect` measures it).
        #[arg(long, default_value_t = 266.0)]
        per_core_rate: f64,
        /// One JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Loading one URDF on one core: into an empty convex cache, from the
    /// cache, without it; and a depth image of it.
    Urdf {
        /// The URDF file (e.g. a PartNet-Mobility mobility.urdf).
        urdf: std::path::PathBuf,
        /// Where its front faces in its URDF frame (default: by the rule).
        #[arg(long)]
        front: Option<actaim_objects::Front>,
        /// Loads from the cache to take the median of.
        #[arg(long, default_value_t = 5)]
        repeats: usize,
        /// One JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Against the peers: the same objects, gripper and scripted episode
    /// in ours, PyBullet, MuJoCo and SAPIEN (from PyPI, installed by
    /// scripts/peers-env), one core each; ours cross-checked on seeded
    /// random actions.
    Peers {
        /// The smoke run: 8 random actions per object, 0.2 s per timing.
        #[arg(long)]
        quick: bool,
        /// Random actions per object (default 200).
        #[arg(long)]
        random: Option<usize>,
        /// Seconds per timing (default 2).
        #[arg(long)]
        seconds: Option<f64>,
        /// Where to keep the exported work, the peers' outputs and the
        /// disagreement pictures (default: a temporary folder, kept when it
        /// holds pictures).
        #[arg(long)]
        dir: Option<std::path::PathBuf>,
        /// One JSON object instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// Episodes, depth images and TSDF fusion per second on one core.
    Sim {
        /// One JSON object instead of the table.
        #[arg(long)]
        json: bool,
        /// Seconds spent on each measurement.
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
    },
}

pub fn run(cmd: BenchCommand) -> anyhow::Result<()> {
    match cmd {
        #[cfg(feature = "torch")]
        BenchCommand::Chaos {
            quick,
            seed,
            dir,
            json,
        } => super::bench_chaos::bench(quick, seed, dir, json),
        #[cfg(feature = "torch")]
        BenchCommand::Train { json, shards } => {
            let tmp = tempfile::tempdir()?;
            let shards = match shards {
                Some(s) => s,
                None => super::bench_collect::collect_shards(tmp.path())?,
            };
            let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
            let r = actaim_trainer::bench::run(&shards, root)?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
                return Ok(());
            }
            let mut t = Table::new();
            t.load_preset(UTF8_FULL_CONDENSED);
            t.set_header(["measure (CPU)", "value", "target"]);
            t.add_row([
                "autoencoder training samples / s (batch 16)".to_string(),
                format!("{:.0}", r.ae_samples_per_s),
                "-".into(),
            ]);
            t.add_row([
                "same step in eager PyTorch, samples / s".to_string(),
                format!("{:.0}", r.pytorch_ae_samples_per_s),
                "-".into(),
            ]);
            t.add_row([
                "tch time / PyTorch time".to_string(),
                format!("{:.2}", r.tch_vs_pytorch_ratio),
                "<= 1.1".into(),
            ]);
            t.add_row([
                "ActAIM training samples / s (batch 64)".to_string(),
                format!("{:.0}", r.actaim_samples_per_s),
                "-".into(),
            ]);
            t.add_row([
                "loader samples / s (decode, shuffle, batch)".to_string(),
                format!(
                    "{:.0} (x{:.1} the faster step)",
                    r.loader_samples_per_s, r.loader_headroom
                ),
                ">= 10x".into(),
            ]);
            println!("{t}");
            println!("libtorch threads: {}", r.threads);
            Ok(())
        }
        BenchCommand::Peers {
            quick,
            random,
            seconds,
            dir,
            json,
        } => super::bench_peers::run(super::bench_peers::PeersArgs {
            quick,
            random,
            seconds,
            dir,
            json,
        }),
        BenchCommand::Scale {
            workers,
            seconds,
            per_core_rate,
            json,
        } => {
            let rows = super::bench_scale::run(&workers, seconds, per_core_rate)?;
            if json {
                println!("{}", serde_json::to_string(&rows)?);
                return Ok(());
            }
            let mut t = Table::new();
            t.load_preset(UTF8_FULL_CONDENSED);
            t.set_header([
                "workers",
                "grants / s",
                "actions / s",
                "grant p50 / p99 (ms)",
                "retry replies",
                "coordinator CPU s / 1,000 grants",
                "coordinator cores",
            ]);
            for r in &rows {
                t.add_row([
                    r.workers.to_string(),
                    format!("{:.0}", r.grants_per_s),
                    format!("{:.0}", r.actions_per_s),
                    format!("{:.2} / {:.2}", r.grant_p50_ms, r.grant_p99_ms),
                    r.retries.to_string(),
                    format!("{:.3}", r.cpu_s_per_1000_grants),
                    format!("{:.2}", r.coordinator_cores),
                ]);
            }
            println!("{t}");
            println!(
                "simulated batches of 16 at {per_core_rate} interactions/s per worker core, {seconds} s per load"
            );
            Ok(())
        }
        BenchCommand::Collect { json } => {
            let r = super::bench_collect::run()?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
                return Ok(());
            }
            let mut t = Table::new();
            t.load_preset(UTF8_FULL_CONDENSED);
            t.set_header(["measure", "value", "target"]);
            t.add_row([
                "labeled interactions / s, one worker core".to_string(),
                format!("{:.0}", r.interactions_per_s_per_core),
                ">= 100".into(),
            ]);
            t.add_row([
                "bare episodes / s of the same actions, one core".to_string(),
                format!(
                    "{:.0} (end to end is {:.0} % of it)",
                    r.bare_episodes_per_s,
                    100.0 * r.end_to_end_vs_bare
                ),
                ">= 90 %".into(),
            ]);
            t.add_row([
                "scaling, 1 -> 2 worker processes".to_string(),
                format!("{:.0} %", 100.0 * r.scaling_1_to_2),
                ">= 90 %".into(),
            ]);
            t.add_row([
                "lease p50 / p99, 64 concurrent workers (ms)".to_string(),
                format!("{:.2} / {:.2}", r.lease_p50_ms, r.lease_p99_ms),
                "p99 <= 2".into(),
            ]);
            t.add_row([
                "GMM refit, 1,600 samples, K <= 7 (ms)".to_string(),
                format!("{:.1}", r.gmm_refit_ms),
                "<= 20".into(),
            ]);
            t.add_row([
                "labeled interactions / s, one worker core, to S3 (loopback)".to_string(),
                format!(
                    "{:.0} ({:.0} % of the folder's)",
                    r.s3_interactions_per_s_per_core,
                    100.0 * r.s3_vs_folder
                ),
                ">= 90 %".into(),
            ]);
            t.add_row([
                "bytes / s to the store, one worker core (MB / s)".to_string(),
                format!("{:.2}", r.s3_bytes_per_s_per_core / 1e6),
                "-".into(),
            ]);
            t.add_row([
                "trainer loader from S3 via the coordinator's list (samples / s)".to_string(),
                format!(
                    "{:.0} ({:.1}x the training step's {:.0})",
                    r.s3_loader_samples_per_s, r.s3_loader_headroom, r.training_step_samples_per_s
                ),
                ">= 10x".into(),
            ]);
            println!("{t}");
            println!(
                "{} interactions per end-to-end run (process start and task set-up included)",
                r.interactions_per_run
            );
            Ok(())
        }
        BenchCommand::Urdf {
            urdf,
            front,
            repeats,
            json,
        } => {
            let r = actaim_sim::bench::run_urdf_bench(&urdf, front, repeats)?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
                return Ok(());
            }
            let mut t = Table::new();
            t.load_preset(UTF8_FULL_CONDENSED);
            t.set_header(["measure (one core)", "value", "target"]);
            t.add_row([
                format!("{}: collision meshes / visual items", r.object),
                format!("{} / {}", r.collision_meshes, r.visual_items),
                "-".into(),
            ]);
            t.add_row([
                "first load, empty convex cache (s)".to_string(),
                format!("{:.2}", r.cold_load_s),
                "-".into(),
            ]);
            t.add_row([
                "load from the cache, median (s)".to_string(),
                format!(
                    "{:.3} (x{:.0} faster than uncached)",
                    r.warm_load_s,
                    r.uncached_load_s / r.warm_load_s
                ),
                "<= 1".into(),
            ]);
            t.add_row([
                "baseline: load without a cache (s)".to_string(),
                format!("{:.2}", r.uncached_load_s),
                "-".into(),
            ]);
            t.add_row([
                "depth 128x128 of view 2 (ms)".to_string(),
                format!("{:.2}", r.depth128_ms),
                "-".into(),
            ]);
            println!("{t}");
            Ok(())
        }
        BenchCommand::Sim { json, seconds } => {
            if !(seconds.is_finite() && (0.01..=600.0).contains(&seconds)) {
                anyhow::bail!("--seconds must be between 0.01 and 600, got {seconds}");
            }
            let r = run_sim_bench(Duration::from_secs_f64(seconds))?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
                return Ok(());
            }
            let mut t = Table::new();
            t.load_preset(UTF8_FULL_CONDENSED);
            t.set_header(["measure (one core)", "value", "target"]);
            t.add_row([
                "cabinet episodes / s".to_string(),
                format!("{:.0}", r.episodes_per_s),
                ">= 150".into(),
            ]);
            t.add_row([
                "depth 128x128 images / s".to_string(),
                format!("{:.0}", r.depth128_images_per_s),
                ">= 1000".into(),
            ]);
            t.add_row([
                "depth 320x320 images / s".to_string(),
                format!("{:.0}", r.depth320_images_per_s),
                "-".into(),
            ]);
            t.add_row([
                "baseline: brute-force depth 128 / s".to_string(),
                format!(
                    "{:.0} (x{:.1} slower)",
                    r.depth128_bruteforce_images_per_s,
                    r.depth128_images_per_s / r.depth128_bruteforce_images_per_s
                ),
                "-".into(),
            ]);
            t.add_row([
                "TSDF fusion, 128 view into 40^3 (ms)".to_string(),
                format!("{:.3}", r.tsdf_view_ms),
                "<= 1".into(),
            ]);
            println!("{t}");
            println!(
                "scene: {} shapes; benchmark episode opened the drawer: {}",
                r.scene_shapes, r.episode_succeeds
            );
            Ok(())
        }
    }
}
