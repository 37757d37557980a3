//! `actaim survey`: a look at the object library. It renders every object
//! and interacts with each (object, state) at random, writing:
//! - `objects/<name>.png`: each object's front view, closed, colour-mapped;
//! - `library.png`: all 96 of them on one sheet;
//! - `random_interaction.csv`: per (object, state) the random policy's
//!   successes and the modes it found (ground truth, evaluation only);
//! - `summary.md`: the same per category, as printed.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;

use actaim_camera::save_depth_colormap_png;
use actaim_objects::library::all_objects;
use actaim_objects::modes::{Mode, feasible_modes};
use actaim_objects::state::{STATES_PER_INSTANCE, state_fractions};
use actaim_objects::{Category, ObjectSpec, Split};
use actaim_sim::random_policy::random_trial;
use actaim_sim::{Framing, ObjectModel, ObserveConfig, Scene, SimConfig, observe};
use anyhow::Context;
use clap::Args;
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

#[derive(Args, Debug)]
pub struct SurveyArgs {
    /// Output folder.
    #[arg(long, default_value = "runs/survey")]
    out: PathBuf,
    /// Random actions per (object, state).
    #[arg(long, default_value_t = 12)]
    actions: usize,
    /// Seed of the random actions.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// What the random policy did on one (object, state).
struct TaskResult {
    category: Category,
    name: String,
    instance: u32,
    state: u32,
    split: Split,
    tried: usize,
    rejected: usize,
    successes: usize,
    found: Vec<Mode>,
    feasible: Vec<Mode>,
}

fn task_seed(seed: u64, object_index: usize, state: u32) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ ((object_index as u64) << 8 | u64::from(state))
}

fn run_object(
    index: usize,
    spec: &ObjectSpec,
    args: &SurveyArgs,
) -> actaim_sim::Result<(Vec<TaskResult>, actaim_camera::DepthImage)> {
    let sim = SimConfig::default();
    let obs = ObserveConfig::default();
    let model = ObjectModel::from_spec(spec, &sim)?;
    let framing = Framing::of(&model, &sim, &obs)?;
    let category = spec.category.unwrap_or(Category::StorageFurniture);
    let mut results = Vec::new();
    let mut front = None;
    for state in 0..STATES_PER_INSTANCE {
        let view = (index + state as usize) % 5;
        let scene = Scene::new(&model, state, &sim)?;
        let o = observe(&scene, &framing, view, &[view], &obs)?;
        if state == 0 {
            front = Some(observe(&scene, &framing, 2, &[2], &obs)?.depth);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(task_seed(args.seed, index, state));
        let (mut tried, mut successes, mut rejected) = (0, 0, 0);
        let mut found = Vec::new();
        for _ in 0..args.actions {
            let trial = random_trial(
                &model,
                state,
                &sim,
                &o.cloud.points_world,
                o.camera.eye_world(),
                &mut rng,
            )?;
            rejected += trial.rejected;
            let Some((_, outcome)) = trial.executed else {
                continue;
            };
            tried += 1;
            if let Some(m) = outcome.mode {
                successes += 1;
                if !found.contains(&m) {
                    found.push(m);
                }
            }
        }
        found.sort();
        results.push(TaskResult {
            category,
            name: spec.name.clone(),
            instance: spec.instance,
            state,
            split: Split::of(category, spec.instance, state),
            tried,
            rejected,
            successes,
            found,
            feasible: feasible_modes(&state_fractions(state, model.dof_count())),
        });
    }
    Ok((
        results,
        front.unwrap_or_else(|| actaim_camera::DepthImage::empty(0, 0)),
    ))
}

pub fn run(args: SurveyArgs) -> anyhow::Result<()> {
    let objects_dir = args.out.join("objects");
    std::fs::create_dir_all(&objects_dir)
        .with_context(|| format!("creating {}", objects_dir.display()))?;
    let specs = all_objects();
    tracing::info!(objects = specs.len(), actions = args.actions, out = %args.out.display(), "rendering and interacting with the library");
    let bar = ProgressBar::new(specs.len() as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} objects {elapsed} (eta {eta}) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let per_object: Vec<_> = specs
        .par_iter()
        .enumerate()
        .map(|(i, spec)| {
            let r = run_object(i, spec, &args).with_context(|| format!("object {}", spec.name));
            bar.inc(1);
            r
        })
        .collect::<anyhow::Result<_>>()?;
    bar.finish_and_clear();

    let mut fronts = Vec::new();
    let mut tasks = Vec::new();
    for ((results, front), spec) in per_object.into_iter().zip(&specs) {
        save_depth_colormap_png(objects_dir.join(format!("{}.png", spec.name)), &front)?;
        fronts.push(front);
        tasks.extend(results);
    }
    super::sheet::save_sheet(&args.out.join("library.png"), &fronts, 8)?;
    write_csv(&args.out.join("random_interaction.csv"), &tasks)?;
    let table = summary_table(&tasks);
    println!("{table}");
    let mut md = std::fs::File::create(args.out.join("summary.md"))?;
    writeln!(md, "# Random interaction over the object library\n")?;
    writeln!(
        md,
        "{} random actions per (object, state), seed {}. Success: a DoF moved by >= 10 % of its range; modes are ground truth (evaluation only).\n",
        args.actions, args.seed
    )?;
    writeln!(md, "```\n{table}\n```")?;
    println!(
        "pictures in {}, sheet {}, table {}",
        objects_dir.display(),
        args.out.join("library.png").display(),
        args.out.join("summary.md").display()
    );
    Ok(())
}

fn write_csv(path: &std::path::Path, tasks: &[TaskResult]) -> anyhow::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "category,object,instance,state,split,actions,rejected_starts,successes,modes_found,feasible_modes"
    )?;
    for t in tasks {
        let modes = |m: &[Mode]| m.iter().map(Mode::to_string).collect::<Vec<_>>().join(" ");
        writeln!(
            f,
            "{},{},{},{},{},{},{},{},{},{}",
            t.category,
            t.name,
            t.instance,
            t.state,
            t.split,
            t.tried,
            t.rejected,
            t.successes,
            modes(&t.found),
            modes(&t.feasible)
        )?;
    }
    Ok(())
}

fn summary_table(tasks: &[TaskResult]) -> Table {
    #[derive(Default)]
    struct Acc {
        tasks: usize,
        tried: usize,
        successes: usize,
        found: usize,
        feasible: usize,
    }
    let mut by_cat: BTreeMap<Category, Acc> = BTreeMap::new();
    for t in tasks {
        let a = by_cat.entry(t.category).or_default();
        a.tasks += 1;
        a.tried += t.tried;
        a.successes += t.successes;
        a.found += t.found.iter().filter(|m| t.feasible.contains(m)).count();
        a.feasible += t.feasible.len();
    }
    let mut table = Table::new();
    table.load_preset(UTF8_FULL_CONDENSED);
    table.set_header([
        "category",
        "tasks",
        "actions executed",
        "success rate",
        "feasible modes found",
    ]);
    for (c, a) in &by_cat {
        table.add_row([
            c.to_string(),
            a.tasks.to_string(),
            a.tried.to_string(),
            format!(
                "{:.1} %",
                100.0 * a.successes as f64 / a.tried.max(1) as f64
            ),
            format!("{:.1} %", 100.0 * a.found as f64 / a.feasible.max(1) as f64),
        ]);
    }
    table
}
