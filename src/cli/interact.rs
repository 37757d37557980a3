//! `actaim interact`: one action on one object; prints the joint changes and
//! the mode (ground truth), writes before/after pictures.

use std::path::PathBuf;

use actaim_camera::save_depth_colormap_png;
use actaim_sim::action::rotation_from_approach;
use actaim_sim::random_policy::random_trial;
use actaim_sim::{Action, Framing, ObserveConfig, Scene, SimConfig, execute, observe, render_view};
use anyhow::{Context, bail};
use clap::Args;
use glam::{Quat, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::select::{ObjectArgs, parse_quat, parse_vec3};

#[derive(Args, Debug)]
pub struct InteractArgs {
    #[command(flatten)]
    object: ObjectArgs,
    /// The point p (x,y,z, metres, world frame). Without it, a random
    /// action on the visible object points is drawn from --seed.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, requires = "direction")]
    point: Option<Vec3>,
    /// The gripper's approach axis (x,y,z); default: from the camera.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, conflicts_with = "quat", requires = "point")]
    approach: Option<Vec3>,
    /// The gripper orientation R as a quaternion x,y,z,w.
    #[arg(long, value_parser = parse_quat, allow_hyphen_values = true, requires = "point")]
    quat: Option<Quat>,
    /// The move direction F (x,y,z, unit).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, requires = "point")]
    direction: Option<Vec3>,
    /// Seed of the random action when no --point is given.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Folder for before.png, after.png and outcome.json.
    #[arg(long, default_value = "runs/interact")]
    out_dir: PathBuf,
}

pub fn run(a: InteractArgs) -> anyhow::Result<()> {
    let sim = SimConfig::default();
    let obs = ObserveConfig::default();
    let model = a.object.model(&sim)?;
    let mut scene = Scene::new(&model, a.object.state, &sim)?;
    let framing = Framing::of(&model, &sim, &obs)?;
    let before = observe(&scene, &framing, a.object.view, &[a.object.view], &obs)?;
    let eye = before.camera.eye_world();
    let (_action, outcome) = match (a.point, a.direction) {
        (Some(point), Some(direction)) => {
            let rotation = match (a.quat, a.approach) {
                (Some(q), _) => q,
                (None, Some(ap)) => {
                    if !ap.is_finite() || ap.length() < 1e-6 {
                        bail!("--approach must be a finite non-zero vector, got {ap}");
                    }
                    rotation_from_approach(ap, Vec3::Z)
                }
                (None, None) => rotation_from_approach(point - eye, Vec3::Z),
            };
            let action = Action::new(point, rotation, direction);
            print_action(&action);
            (action, execute(&mut scene, &action)?)
        }
        _ => {
            let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
            let trial = random_trial(
                &model,
                a.object.state,
                &sim,
                &before.cloud.points_world,
                eye,
                &mut rng,
            )?;
            let (action, _) = trial.executed.with_context(|| {
                format!(
                    "no random action could start outside the object ({} draws); try another --seed",
                    trial.rejected
                )
            })?;
            print_action(&action);
            // The trial ran in a scene of its own; replay it (deterministic)
            // in this one for the after picture.
            let replay = execute(&mut scene, &action)?;
            (action, replay)
        }
    };
    let (_, after) = render_view(&scene, &framing, a.object.view, &obs, false)?;
    std::fs::create_dir_all(&a.out_dir)
        .with_context(|| format!("creating {}", a.out_dir.display()))?;
    save_depth_colormap_png(a.out_dir.join("before.png"), &before.depth)?;
    save_depth_colormap_png(a.out_dir.join("after.png"), &after)?;
    std::fs::write(
        a.out_dir.join("outcome.json"),
        serde_json::to_string_pretty(&outcome)?,
    )?;
    for (d, (b, f)) in outcome
        .fractions_before
        .iter()
        .zip(&outcome.fractions_after)
        .enumerate()
    {
        println!(
            "dof{d}: {:.4} -> {:.4} ({:+.1} % of its range)",
            outcome.positions_before[d],
            outcome.positions_after[d],
            100.0 * (f - b)
        );
    }
    match outcome.mode {
        Some(m) => println!("success: mode {m}"),
        None => println!("no DoF moved by 10 % of its range"),
    }
    println!("pictures and outcome.json in {}", a.out_dir.display());
    Ok(())
}

fn print_action(action: &Action) {
    println!(
        "action: p = {:.3}, R = {:.4}, F = {:.3}",
        action.point, action.rotation, action.direction
    );
}
