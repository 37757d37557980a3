//! `actaim bench peers`: the same objects, gripper and scripted episode in
//! ours, PyBullet, MuJoCo and SAPIEN, timed in one run on one core each,
//! and ours cross-checked against them on seeded random actions.
//!
//! The work (URDFs and `work.json`) comes from `actaim_sim::peers`; each
//! peer runs `bench/peers/peers.py` in the venv of `scripts/peers-env`, in
//! its own process pinned to one CPU with `taskset`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use actaim_camera::{DepthImage, depth_colormap};
use actaim_sim::peers::{
    Agreement, Approach, DepthMatch, OursTimes, PeerRun, PeerWork, agreement, case_depths,
    closed_depth, depth_match, export_work, succeeded, time_ours,
};
use anyhow::{Context, bail};
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use serde::Serialize;

/// The engines, in the table's order.
pub const ENGINES: [&str; 3] = ["pybullet", "mujoco", "sapien"];
/// The seed of the random actions.
const SEED: u64 = 2024;
/// The CPU every engine (ours included) is measured on.
const CPU: usize = 0;
/// Disagreement pictures per peer.
const PICTURES_PER_PEER: usize = 3;

/// What `actaim bench peers` was asked.
pub struct PeersArgs {
    /// Fewer actions and shorter timings: the smoke run.
    pub quick: bool,
    /// Random actions per object.
    pub random: Option<usize>,
    /// Seconds per timing.
    pub seconds: Option<f64>,
    /// Where to keep the work, the peers' outputs and the pictures.
    pub dir: Option<PathBuf>,
    /// One JSON object instead of the table.
    pub json: bool,
}

/// The whole comparison, as `--json` prints it.
#[derive(Debug, Serialize)]
struct PeersReport {
    objects: Vec<String>,
    random_per_object: usize,
    seconds_per_timing: f64,
    /// Ours: the median of the runs timed before each peer.
    ours: OursTimes,
    ours_threads: String,
    peers: Vec<PeerReport>,
    pictures: Vec<PathBuf>,
}

#[derive(Debug, Serialize)]
struct PeerReport {
    #[serde(flatten)]
    run: PeerRun,
    /// Each engine stopping its approach at its own first touch.
    agreement: Option<Agreement>,
    /// The approach stopped after ours' step count: the same commanded
    /// palm trajectory.
    agreement_replayed: Option<Agreement>,
    /// The peer's 128x128 depth of the closed cabinet against ours.
    depth_match: Option<DepthMatch>,
    /// Ours / peer, scripted episodes per second, per object.
    episode_ratio: Vec<f64>,
    /// Ours / peer, random actions per second.
    random_ratio: f64,
    /// Ours / peer, depth images per second, per side (None: no image).
    depth_ratio: Vec<Option<f64>>,
    /// Ours, timed right before this peer: what the ratios divide.
    ours_adjacent: OursTimes,
}

/// A peer's rate over all its random cases.
fn random_rate(run: &PeerRun) -> f64 {
    let cases: f64 = run.objects.iter().map(|o| o.random.len() as f64).sum();
    let seconds: f64 = run
        .objects
        .iter()
        .map(|o| o.random.len() as f64 / o.random_per_s)
        .sum();
    cases / seconds
}

/// The median of every figure over the runs (the table's row for ours).
fn median_times(runs: &[OursTimes]) -> OursTimes {
    let med = |f: &dyn Fn(&OursTimes) -> f64| {
        let mut v: Vec<f64> = runs.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let each = |f: &dyn Fn(&OursTimes) -> &Vec<f64>| {
        let n = runs.first().map_or(0, |r| f(r).len());
        (0..n).map(|i| med(&|r| f(r)[i])).collect::<Vec<_>>()
    };
    OursTimes {
        episodes_per_s: each(&|r| &r.episodes_per_s),
        resets_per_s: each(&|r| &r.resets_per_s),
        steps_per_s: each(&|r| &r.steps_per_s),
        random_per_s: med(&|r| r.random_per_s),
        depth_images_per_s: each(&|r| &r.depth_images_per_s),
    }
}

pub fn run(args: PeersArgs) -> anyhow::Result<()> {
    let random = args.random.unwrap_or(if args.quick { 8 } else { 200 });
    let seconds = args.seconds.unwrap_or(if args.quick { 0.2 } else { 2.0 });
    if !(seconds.is_finite() && (0.01..=600.0).contains(&seconds)) {
        bail!("--seconds must be between 0.01 and 600, got {seconds}");
    }
    if random == 0 || random > 10_000 {
        bail!("--random must be 1-10000, got {random}");
    }
    let tmp = tempfile::tempdir()?;
    let dir = args.dir.clone().unwrap_or_else(|| tmp.path().to_path_buf());
    tracing::info!(dir = %dir.display(), random, "exporting the work and running it here");
    let work = export_work(&dir, random, SEED)?;
    let python = peers_python()?;
    let mut peers = Vec::new();
    let mut pictures = Vec::new();
    let mut ours_runs = Vec::new();
    for engine in ENGINES {
        // Ours is timed again right before each peer, and each ratio is
        // taken against that adjacent run: this VM's speed drifts by tens
        // of percent over minutes.
        let ours = time_ours(&work, Duration::from_secs_f64(seconds))?;
        tracing::info!(engine, "running");
        let run = run_peer(&python, &dir, engine, seconds, "")?;
        let (agreement, agreement_replayed) = if run.error.is_none() {
            (
                Some(agreement(&work, &run, Approach::OwnContact)?),
                Some(agreement(&work, &run, Approach::Replayed)?),
            )
        } else {
            (None, None)
        };
        if let Some(a) = &agreement_replayed {
            pictures.extend(disagreement_pictures(&python, &dir, &work, engine, a)?);
        }
        let closed = dir.join(format!("{engine}-closed.f32"));
        let depth_match = match closed.is_file() {
            true => {
                let ours = closed_depth()?;
                Some(depth_match(
                    &ours,
                    &read_depth(&closed, ours.width, ours.height)?,
                ))
            }
            false => None,
        };
        let episode_ratio = ours
            .episodes_per_s
            .iter()
            .zip(&run.objects)
            .map(|(o, p)| o / p.episodes_per_s)
            .collect();
        let depth_ratio = ours
            .depth_images_per_s
            .iter()
            .zip(&run.depth)
            .map(|(o, p)| p.images_per_s.map(|r| o / r))
            .collect();
        let random_ratio = ours.random_per_s / random_rate(&run);
        peers.push(PeerReport {
            run,
            agreement,
            agreement_replayed,
            depth_match,
            episode_ratio,
            random_ratio,
            depth_ratio,
            ours_adjacent: ours.clone(),
        });
        ours_runs.push(ours);
    }
    let ours = median_times(&ours_runs);
    let report = PeersReport {
        objects: work.objects.iter().map(|o| o.name.clone()).collect(),
        random_per_object: random,
        seconds_per_timing: seconds,
        ours,
        ours_threads: "a one-thread rayon pool in this process".into(),
        peers,
        pictures,
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_tables(&report, &work);
    }
    if args.dir.is_none() && !report.pictures.is_empty() {
        // Keep the pictures the table names.
        let keep = tmp.keep();
        tracing::info!(dir = %keep.display(), "kept the work folder for its pictures");
    }
    Ok(())
}

/// The peers' venv python, from `scripts/peers-env`.
fn peers_python() -> anyhow::Result<PathBuf> {
    let script = repo().join("scripts/peers-env");
    let out = Command::new(&script)
        .output()
        .with_context(|| format!("running {}", script.display()))?;
    if !out.status.success() {
        bail!(
            "{} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let venv = String::from_utf8_lossy(&out.stdout).trim().to_string();
    Ok(Path::new(&venv).join("bin/python"))
}

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// One engine's run of `peers.py`, pinned to [`CPU`] where `taskset`
/// exists. A run that cannot even start is an error; an engine that fails
/// inside is reported in its [`PeerRun::error`].
fn run_peer(
    python: &Path,
    dir: &Path,
    engine: &str,
    seconds: f64,
    render_cases: &str,
) -> anyhow::Result<PeerRun> {
    let out = dir.join(if render_cases.is_empty() {
        format!("{engine}.json")
    } else {
        format!("{engine}-pictures.json")
    });
    let script = repo().join("bench/peers/peers.py");
    let mut cmd = if which("taskset") {
        let mut c = Command::new("taskset");
        c.arg("-c").arg(CPU.to_string()).arg(python);
        c
    } else {
        Command::new(python)
    };
    cmd.arg(&script)
        .arg("--work")
        .arg(dir.join("work.json"))
        .arg("--engine")
        .arg(engine)
        .arg("--seconds")
        .arg(seconds.to_string())
        .arg("--out")
        .arg(&out)
        .arg("--render-cases")
        .arg(render_cases);
    // The engines' own chatter (MuJoCo warns of every repeated geom name)
    // goes to a log beside the output.
    let log = out.with_extension("log");
    cmd.stdout(std::fs::File::create(&log)?)
        .stderr(std::fs::File::create(log.with_extension("stderr.log"))?);
    let status = cmd
        .status()
        .with_context(|| format!("starting {}", script.display()))?;
    let text = std::fs::read_to_string(&out).with_context(|| {
        format!(
            "{engine}: {} wrote no {} (exit {status})",
            script.display(),
            out.display()
        )
    })?;
    let run: PeerRun =
        serde_json::from_str(&text).with_context(|| format!("reading {}", out.display()))?;
    if let Some(e) = &run.error {
        tracing::warn!(engine, error = %e, log = %log.display(), "the engine failed");
    }
    Ok(run)
}

fn which(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Up to [`PICTURES_PER_PEER`] disagreements (of the replayed approach)
/// drawn as one PNG each: our depth before, ours after, the peer's after,
/// on one colour scale.
fn disagreement_pictures(
    python: &Path,
    dir: &Path,
    work: &PeerWork,
    engine: &str,
    a: &Agreement,
) -> anyhow::Result<Vec<PathBuf>> {
    // The first disagreement of each object, then the next ones, up to
    // the count: every object shown where it can be.
    let mut cases: Vec<&(usize, usize)> = Vec::new();
    for k in 0..work.objects.len() {
        cases.extend(a.disagreements.iter().find(|(o, _)| *o == k));
    }
    for d in &a.disagreements {
        if !cases.contains(&d) {
            cases.push(d);
        }
    }
    cases.truncate(PICTURES_PER_PEER);
    if cases.is_empty() {
        return Ok(Vec::new());
    }
    let list = cases
        .iter()
        .map(|(k, i)| format!("{k}:{i}"))
        .collect::<Vec<_>>()
        .join(",");
    let run = run_peer(python, dir, engine, 0.01, &list)?;
    if let Some(e) = run.error {
        tracing::warn!(engine, error = %e, "no disagreement pictures");
        return Ok(Vec::new());
    }
    let mut paths = Vec::new();
    for &&(k, i) in &cases {
        let (before, after) = case_depths(work, k, i)?;
        let raw = dir.join(format!("{engine}-{k}-{i}.f32"));
        let peer = read_depth(&raw, before.width, before.height)?;
        let path = dir.join(format!(
            "disagree-{engine}-{}-{i}.png",
            work.objects[k].name
        ));
        depth_colormap(&side_by_side(&[&before, &after, &peer]))?
            .save(&path)
            .with_context(|| format!("writing {}", path.display()))?;
        paths.push(path);
    }
    Ok(paths)
}

/// A peer's raw float32 depth (inf = nothing) as our image (0 = nothing).
fn read_depth(path: &Path, width: u32, height: u32) -> anyhow::Result<DepthImage> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let n = (width * height) as usize;
    if bytes.len() != 4 * n {
        bail!("{}: {} bytes, want {}", path.display(), bytes.len(), 4 * n);
    }
    let mut image = DepthImage::empty(width, height);
    for (k, c) in bytes.chunks_exact(4).enumerate() {
        let d = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        if d.is_finite() && d > 0.0 {
            image.depth_m[k] = d;
            image.label[k] = actaim_camera::LABEL_OBJECT;
        }
    }
    Ok(image)
}

/// Images of one height side by side, so that one colour scale spans all.
fn side_by_side(images: &[&DepthImage]) -> DepthImage {
    let height = images.iter().map(|i| i.height).max().unwrap_or(0);
    let width = images.iter().map(|i| i.width).sum();
    let mut out = DepthImage::empty(width, height);
    let mut x0 = 0;
    for image in images {
        for v in 0..image.height {
            for u in 0..image.width {
                let (src, dst) = (
                    (v * image.width + u) as usize,
                    (v * width + x0 + u) as usize,
                );
                out.depth_m[dst] = image.depth_m[src];
                out.label[dst] = image.label[src];
            }
        }
        x0 += image.width;
    }
    out
}

fn print_tables(r: &PeersReport, work: &PeerWork) {
    let fmt = |v: f64| {
        if v >= 100.0 {
            format!("{v:.0}")
        } else {
            format!("{v:.1}")
        }
    };
    let mut t = Table::new();
    t.load_preset(UTF8_FULL_CONDENSED);
    let mut header = vec!["engine".to_string(), "version".to_string()];
    header.extend(r.objects.iter().map(|o| format!("{o} episodes/s")));
    header.extend([
        "random actions/s".into(),
        "depth 128 / s".into(),
        "depth 320 / s".into(),
    ]);
    t.set_header(header);
    let mut ours = vec![
        "ours (rapier3d + parry3d), median of the runs".to_string(),
        env!("CARGO_PKG_VERSION").into(),
    ];
    ours.extend(r.ours.episodes_per_s.iter().map(|&v| fmt(v)));
    ours.push(fmt(r.ours.random_per_s));
    ours.extend(r.ours.depth_images_per_s.iter().map(|&v| fmt(v)));
    t.add_row(ours);
    for p in &r.peers {
        let mut row = vec![p.run.engine.clone(), p.run.version.clone()];
        if p.run.error.is_some() {
            row.push("failed (below)".into());
            t.add_row(row);
            continue;
        }
        for (o, ratio) in p.run.objects.iter().zip(&p.episode_ratio) {
            row.push(format!("{} (ours x{ratio:.1})", fmt(o.episodes_per_s)));
        }
        row.push(format!(
            "{} (ours x{:.1})",
            fmt(random_rate(&p.run)),
            p.random_ratio
        ));
        for (d, ratio) in p.run.depth.iter().zip(&p.depth_ratio) {
            row.push(match (d.images_per_s, ratio) {
                (Some(v), Some(x)) => format!("{} (ours x{x:.1})", fmt(v)),
                _ => "failed (below)".to_string(),
            });
        }
        t.add_row(row);
    }
    println!("{t}");
    for p in &r.peers {
        if let Some(e) = &p.run.error {
            println!("{} failed: {e}", p.run.engine);
        }
        for d in &p.run.depth {
            if let Some(e) = &d.error {
                println!("{} depth {}x{} failed: {e}", p.run.engine, d.side, d.side);
            }
        }
    }
    let mut w = Table::new();
    w.load_preset(UTF8_FULL_CONDENSED);
    w.set_header([
        format!("where the time goes, {}", r.objects[0]),
        "episodes / s".into(),
        "resets / s".into(),
        "physics steps / s (gripper in)".into(),
    ]);
    w.add_row([
        "ours".to_string(),
        fmt(r.ours.episodes_per_s[0]),
        fmt(r.ours.resets_per_s[0]),
        fmt(r.ours.steps_per_s[0]),
    ]);
    for p in &r.peers {
        if let Some(o) = p.run.objects.first() {
            w.add_row([
                p.run.engine.clone(),
                fmt(o.episodes_per_s),
                fmt(o.resets_per_s),
                fmt(o.steps_per_s),
            ]);
        }
    }
    println!("{w}");
    let mut a = Table::new();
    a.load_preset(UTF8_FULL_CONDENSED);
    a.set_header([
        "peer",
        "approach stops",
        "cases",
        "label agreement",
        "success: both / ours only / peer only",
        "displacement r",
        "scripted episodes moved (of 3)",
    ]);
    for p in &r.peers {
        let rows = [
            ("at its own first touch", &p.agreement, false),
            ("after ours' step count", &p.agreement_replayed, true),
        ];
        for (how, g, replayed) in rows {
            let Some(g) = g else { continue };
            let moved = p
                .run
                .objects
                .iter()
                .filter(|o| {
                    succeeded(if replayed {
                        &o.scripted_replayed
                    } else {
                        &o.scripted
                    })
                })
                .count();
            a.add_row([
                p.run.engine.clone(),
                how.to_string(),
                g.cases.to_string(),
                format!("{:.1} %", 100.0 * g.label_agreement),
                format!("{} / {} / {}", g.both, g.ours_only, g.peer_only),
                format!("{:.3}", g.displacement_correlation),
                moved.to_string(),
            ]);
        }
    }
    println!("{a}");
    let ours_moved = work
        .objects
        .iter()
        .filter(|o| succeeded(&o.scripted_ours))
        .count();
    println!(
        "{} random actions per object (seed {}), {} s per timing, one core each; each ratio is against ours timed right before that peer; ours moved {ours_moved} of 3 scripted objects",
        r.random_per_object, work.seed, r.seconds_per_timing
    );
    for p in &r.peers {
        if let Some(m) = &p.depth_match {
            println!(
                "depth 128 of the closed {}, {} against ours: hit IoU {:.3}, mean |difference| {:.1} mm",
                r.objects[0],
                p.run.engine,
                m.hit_iou,
                1e3 * m.mean_abs_diff_m
            );
        }
    }
    for p in &r.peers {
        println!("threads, {}: {}", p.run.engine, p.run.threads);
    }
    for path in &r.pictures {
        println!(
            "disagreement (ours before | ours after | peer after): {}",
            path.display()
        );
    }
}
