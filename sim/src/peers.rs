//! The work that `actaim bench peers` hands to other simulators (SAPIEN,
//! PyBullet, MuJoCo) and the same work done here: three library objects
//! exported as URDF, the gripper as URDF, one scripted episode per object,
//! seeded random actions from our sampler with what they did in ours, and
//! the cameras of the depth benchmark.
//!
//! Everything a peer needs is in [`PeerWork`] (written as `work.json` beside
//! the URDFs), so that the peers' script holds no constant of its own: the
//! step counts, distances, forces and frictions all come from [`SimConfig`]
//! and the gripper module. Ground truth (joint positions) is what this
//! benchmark compares; it never reaches training.

use std::path::Path;
use std::time::{Duration, Instant};

use actaim_camera::{CameraConfig, render};
use actaim_objects::Category;
use actaim_objects::library::object;
use actaim_objects::state::state_fractions;
use actaim_objects::urdf_export::export_urdf;
use glam::{EulerRot, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::action::{Action, rotation_from_approach};
use crate::bench::{one_thread_pool, rate};
use crate::config::SimConfig;
use crate::episode::execute;
use crate::error::{Error, Result};
use crate::gripper::{FINGER_GAINS, FINGER_STROKE_M, FINGERTIP_OFFSET_M, gripper_urdf};
use crate::model::ObjectModel;
use crate::observe::{Framing, ObserveConfig, observe};
use crate::random_policy::random_trial;
use crate::scene::Scene;

/// The view every peer renders and every random action is drawn from (the
/// frontal one, 0 degrees).
pub const PEER_VIEW: usize = 2;
/// Image sides of the depth benchmark.
pub const DEPTH_SIDES: [u32; 2] = [128, 320];
/// Near and far planes for engines whose depth needs them (ours has none).
pub const NEAR_FAR_M: (f32, f32) = (0.05, 20.0);

/// How the scripted episode grasps an object: the first shape called
/// `handle` on a moving link, approached along `approach`, the fingers
/// closing along the handle's thinner side among `closing`, then moved
/// along `direction`.
#[derive(Clone, Copy, Debug)]
struct Script {
    category: Category,
    instance: u32,
    approach: Vec3,
    direction: Vec3,
}

/// The benchmark's objects: the cabinet of `actaim bench sim` (its top
/// drawer pulled by the handle), a hinged door pulled open by its bar, and
/// a faucet's swivel lever pushed sideways from above.
const SCRIPTS: [Script; 3] = [
    Script {
        category: Category::StorageFurniture,
        instance: 0,
        approach: Vec3::NEG_X,
        direction: Vec3::X,
    },
    Script {
        category: Category::Door,
        instance: 0,
        approach: Vec3::NEG_X,
        direction: Vec3::X,
    },
    Script {
        category: Category::Faucet,
        instance: 0,
        approach: Vec3::NEG_Z,
        direction: Vec3::Y,
    },
];

/// A pose as position and quaternion (x, y, z, w).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseJson {
    /// Position, metres.
    pub xyz: [f32; 3],
    /// Rotation quaternion, xyzw.
    pub quat_xyzw: [f32; 4],
}

/// One DoF of an exported object, in the order of our outcomes' vectors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeerDof {
    /// The URDF joint's name.
    pub joint: String,
    /// `revolute` or `prismatic`.
    pub kind: String,
    /// Lower limit (rad or m).
    pub lower: f32,
    /// Upper limit.
    pub upper: f32,
}

/// An action as every engine executes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeerAction {
    /// The 10 floats of our sampler: quaternion xyzw, point, F.
    pub vector: [f32; 10],
    /// The palm's rotation as the gripper URDF's base angles (roll, pitch,
    /// yaw: `R = Rx(roll) Ry(pitch) Rz(yaw)`).
    pub roll_pitch_yaw: [f32; 3],
}

impl PeerAction {
    fn of(action: &Action) -> Self {
        let (roll, pitch, yaw) = action.rotation.to_euler(EulerRot::XYZ);
        Self {
            vector: action.to_vector(),
            roll_pitch_yaw: [roll, pitch, yaw],
        }
    }
}

/// What an action did to the object: DoF fractions of their ranges.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeerOutcome {
    /// Fractions before the episode (0 = lower limit, 1 = upper).
    pub fractions_before: Vec<f32>,
    /// Fractions after it.
    pub fractions_after: Vec<f32>,
    /// Whether the approach stopped on contact.
    pub contact_on_approach: bool,
    /// Approach steps taken (all of them unless stopped on contact).
    pub approach_steps_taken: u32,
}

/// One seeded random action and what it did in ours.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RandomCase {
    /// The initial state (0..4) the action starts from.
    pub state: u32,
    /// Its DoF positions (rad or m), what a peer sets before the episode.
    pub initial_positions: Vec<f32>,
    /// The action.
    pub action: PeerAction,
    /// What it did here.
    pub ours: PeerOutcome,
}

/// A camera of the depth benchmark: OpenGL convention (looks along -z, y
/// up), vertical field of view.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeerCamera {
    /// Image side, pixels (square).
    pub side: u32,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// The eye, world frame.
    pub eye: [f32; 3],
    /// The point looked at.
    pub target: [f32; 3],
    /// The world's up.
    pub up: [f32; 3],
    /// The camera pose (camera frame to world).
    pub world_from_camera: PoseJson,
    /// Near and far planes (m) for engines that need them.
    pub near_far_m: [f32; 2],
}

/// One object of the benchmark.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeerObject {
    /// Library name.
    pub name: String,
    /// Category.
    pub category: String,
    /// Instance index.
    pub instance: u32,
    /// The object's URDF, relative to the work folder.
    pub urdf: String,
    /// Where the URDF's root sits in the world.
    pub world_from_urdf: PoseJson,
    /// DoFs in our order.
    pub dofs: Vec<PeerDof>,
    /// DoF positions of the scripted episode's start (state 0, closed).
    pub initial_positions: Vec<f32>,
    /// The scripted episode's action.
    pub scripted: PeerAction,
    /// What the scripted episode did here.
    pub scripted_ours: PeerOutcome,
    /// The depth benchmark's cameras (the closed object from the front).
    pub cameras: Vec<PeerCamera>,
    /// Seeded random actions from our sampler, with their outcomes here.
    pub random: Vec<RandomCase>,
}

/// The episode's timing, identical in every engine.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeerEpisode {
    /// Physics step, seconds.
    pub dt_s: f32,
    /// Distance from p at which the approach starts.
    pub standoff_m: f32,
    /// Steps of the approach (stopped early on contact).
    pub approach_steps: u32,
    /// Steps with the fingers closing.
    pub close_steps: u32,
    /// Distance moved along F.
    pub move_distance_m: f32,
    /// Steps of the move.
    pub move_steps: u32,
    /// Steps held still at the end.
    pub settle_steps: u32,
    /// Palm base to TCP along the approach axis.
    pub fingertip_offset_m: f32,
    /// Finger stroke when open.
    pub finger_stroke_m: f32,
    /// Force cap of each finger's motor.
    pub finger_force_n: f32,
    /// Finger-motor stiffness (N/m) and damping (N s/m).
    pub finger_gains: [f32; 2],
    /// Friction of the finger pads and palm.
    pub finger_friction: f32,
    /// Friction of object surfaces.
    pub object_friction: f32,
    /// Gravity on or off.
    pub gravity: bool,
    /// A DoF counts as moved when its fraction changes by at least this.
    pub moved_fraction: f32,
}

/// Everything the peers' script reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeerWork {
    /// The episode's timing and the gripper's parameters.
    pub episode: PeerEpisode,
    /// The gripper's URDF, relative to the work folder.
    pub gripper_urdf: String,
    /// The objects.
    pub objects: Vec<PeerObject>,
    /// The seed of the random actions.
    pub seed: u64,
}

/// Our own rates on the same work, one thread.
#[derive(Clone, Debug, Serialize)]
pub struct OursTimes {
    /// Scripted episodes per second, per object (reset = a fresh scene).
    pub episodes_per_s: Vec<f64>,
    /// Resets (a fresh scene in state 0) per second, per object.
    pub resets_per_s: Vec<f64>,
    /// Physics steps per second with the gripper in the scene, the palm
    /// held at the scripted start pose, per object.
    pub steps_per_s: Vec<f64>,
    /// The random actions of every object, executed per second.
    pub random_per_s: f64,
    /// Depth images per second of the first object, per side in
    /// [`DEPTH_SIDES`].
    pub depth_images_per_s: Vec<f64>,
}

fn pose_json(pose: &rapier3d::prelude::Pose) -> PoseJson {
    let q = pose.rotation;
    PoseJson {
        xyz: pose.translation.to_array(),
        quat_xyzw: [q.x, q.y, q.z, q.w],
    }
}

fn outcome_json(o: &crate::Outcome) -> PeerOutcome {
    PeerOutcome {
        fractions_before: o.fractions_before.clone(),
        fractions_after: o.fractions_after.clone(),
        contact_on_approach: o.contact_on_approach,
        approach_steps_taken: o
            .phases
            .iter()
            .filter(|p| **p == crate::episode::Phase::Approach)
            .count() as u32,
    }
}

/// The scripted action of `script` on `model` in its closed state.
fn scripted_action(model: &ObjectModel, script: &Script, config: &SimConfig) -> Result<Action> {
    let scene = Scene::new(model, 0, config)?;
    let spec = &model.spec;
    let handle = scene
        .object_shapes()
        .into_iter()
        .find(|s| {
            s.link != 0
                && s.shape_index
                    .is_some_and(|i| spec.links[s.link].shapes[i].name == "handle")
        })
        .ok_or_else(|| Error::InvalidState(format!("{} has no handle to script", spec.name)))?;
    let aabb = handle.shape.compute_aabb(&handle.world_from_shape);
    let lo = Vec3::new(aabb.mins.x, aabb.mins.y, aabb.mins.z);
    let hi = Vec3::new(aabb.maxs.x, aabb.maxs.y, aabb.maxs.z);
    let centre = 0.5 * (lo + hi);
    let extent = hi - lo;
    // The grasp point: the face the approach meets, at its centre; for a
    // lever seen from above, 2 cm short of its free end.
    let a = script.approach;
    let mut point = centre - a * (0.5 * extent.dot(a.abs()));
    if a.z != 0.0 {
        point.x = hi.x - 0.02;
    }
    // Close across the handle's thinner side among the two axes that are
    // not the approach.
    let mut across = [Vec3::X, Vec3::Y, Vec3::Z]
        .into_iter()
        .filter(|axis| axis.dot(a).abs() < 0.5)
        .collect::<Vec<_>>();
    across.sort_by(|p, q| extent.dot(*p).total_cmp(&extent.dot(*q)));
    Ok(Action::new(
        point,
        rotation_from_approach(a, across[0]),
        script.direction,
    ))
}

/// Exports the work into `dir` (`work.json`, the gripper's and each
/// object's URDF), executing everything here once to record our outcomes.
/// `random_per_object` seeded random actions per object, drawn as the main
/// job draws them (states 0-3 in turn, the frontal view's visible points).
pub fn export_work(dir: &Path, random_per_object: usize, seed: u64) -> Result<PeerWork> {
    let config = SimConfig::default();
    let observe_config = ObserveConfig::default();
    let io = |path: &Path, cause| Error::Io {
        path: path.to_path_buf(),
        cause,
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let gripper_path = dir.join("gripper.urdf");
    std::fs::write(&gripper_path, gripper_urdf()).map_err(|e| io(&gripper_path, e))?;
    let mut objects = Vec::new();
    for (k, script) in SCRIPTS.iter().enumerate() {
        let spec = object(script.category, script.instance)?;
        let urdf_path = export_urdf(&spec, dir)?;
        let model = ObjectModel::from_spec(&spec, &config)?;
        let framing = Framing::of(&model, &config, &observe_config)?;
        let dofs = spec
            .dofs()
            .map(|j| PeerDof {
                joint: j.name.clone(),
                kind: format!("{:?}", j.kind).to_lowercase(),
                lower: j.lower,
                upper: j.upper,
            })
            .collect::<Vec<_>>();
        let positions_of = |state: u32| -> Vec<f32> {
            state_fractions(state, dofs.len())
                .iter()
                .zip(&dofs)
                .map(|(f, d)| d.lower + f * (d.upper - d.lower))
                .collect()
        };
        let action = scripted_action(&model, script, &config)?;
        let scripted_ours = execute(&mut Scene::new(&model, 0, &config)?, &action)?;
        let cameras = DEPTH_SIDES
            .iter()
            .map(|&side| {
                let camera_config = CameraConfig {
                    width: side,
                    height: side,
                    ..observe_config.camera
                };
                let camera = framing.camera(PEER_VIEW, &camera_config)?;
                Ok(PeerCamera {
                    side,
                    fov_y_deg: camera.fov_y_rad.to_degrees(),
                    eye: camera.eye_world().to_array(),
                    target: framing.target_world.to_array(),
                    up: [0.0, 0.0, 1.0],
                    world_from_camera: pose_json(&camera.world_from_camera),
                    near_far_m: [NEAR_FAR_M.0, NEAR_FAR_M.1],
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (k as u64).wrapping_mul(0x9e37_79b9));
        let mut random = Vec::new();
        let mut attempts = 0;
        while random.len() < random_per_object && attempts < 4 * random_per_object + 8 {
            let state = (attempts % 4) as u32;
            attempts += 1;
            let scene = Scene::new(&model, state, &config)?;
            let seen = observe(&scene, &framing, PEER_VIEW, &[PEER_VIEW], &observe_config)?;
            let trial = random_trial(
                &model,
                state,
                &config,
                &seen.cloud.points_world,
                seen.camera.eye_world(),
                &mut rng,
            )?;
            if let Some((action, outcome)) = trial.executed {
                random.push(RandomCase {
                    state,
                    initial_positions: positions_of(state),
                    action: PeerAction::of(&action),
                    ours: outcome_json(&outcome),
                });
            }
        }
        objects.push(PeerObject {
            name: spec.name.clone(),
            category: script.category.name().to_string(),
            instance: script.instance,
            urdf: urdf_path
                .strip_prefix(dir)
                .unwrap_or(&urdf_path)
                .to_string_lossy()
                .into_owned(),
            world_from_urdf: pose_json(&model.world_from_urdf),
            initial_positions: positions_of(0),
            dofs,
            scripted: PeerAction::of(&action),
            scripted_ours: outcome_json(&scripted_ours),
            cameras,
            random,
        });
    }
    let work = PeerWork {
        episode: PeerEpisode {
            dt_s: config.dt_s,
            standoff_m: config.standoff_m,
            approach_steps: config
                .steps_for(config.standoff_m / config.approach_speed_m_s)
                .max(1),
            close_steps: config.steps_for(config.close_s),
            move_distance_m: config.move_distance_m,
            move_steps: config.steps_for(config.move_distance_m / config.move_speed_m_s),
            settle_steps: config.steps_for(config.settle_s),
            fingertip_offset_m: FINGERTIP_OFFSET_M,
            finger_stroke_m: FINGER_STROKE_M,
            finger_force_n: config.finger_force_n,
            finger_gains: [FINGER_GAINS.0, FINGER_GAINS.1],
            finger_friction: config.finger_friction,
            object_friction: config.object_friction,
            gravity: config.gravity,
            moved_fraction: actaim_objects::modes::SUCCESS_FRACTION,
        },
        gripper_urdf: "gripper.urdf".into(),
        objects,
        seed,
    };
    let work_path = dir.join("work.json");
    let text = serde_json::to_string_pretty(&work)
        .map_err(|e| Error::InvalidConfig(format!("work.json: {e}")))?;
    std::fs::write(&work_path, text).map_err(|e| io(&work_path, e))?;
    Ok(work)
}

/// Times the work here on one thread: each object's scripted episode
/// (about `budget` each), every random action once, and the depth images
/// of the first object's cameras.
pub fn time_ours(work: &PeerWork, budget: Duration) -> Result<OursTimes> {
    let pool = one_thread_pool()?;
    pool.install(|| {
        let config = SimConfig::default();
        let mut models = Vec::new();
        for (o, script) in work.objects.iter().zip(SCRIPTS.iter()) {
            let spec = object(script.category, script.instance)?;
            models.push((o, ObjectModel::from_spec(&spec, &config)?));
        }
        let (mut episodes_per_s, mut resets_per_s, mut steps_per_s) =
            (Vec::new(), Vec::new(), Vec::new());
        for (o, model) in &models {
            let action = Action::from_vector(&o.scripted.vector);
            episodes_per_s.push(rate(budget, || {
                execute(&mut Scene::new(model, 0, &config)?, &action).map(|_| ())
            })?);
            resets_per_s.push(rate(budget, || {
                std::hint::black_box(Scene::new(model, 0, &config)?);
                Ok(())
            })?);
            let mut scene = Scene::new(model, 0, &config)?;
            let start = action.point - action.approach_axis() * config.standoff_m;
            let palm = rapier3d::prelude::Pose::from_parts(
                start - action.rotation * Vec3::Z * FINGERTIP_OFFSET_M,
                action.rotation,
            );
            let gripper = crate::gripper::Gripper::insert(&mut scene.world, palm, &config);
            const STEPS: u32 = 100;
            steps_per_s.push(
                f64::from(STEPS)
                    * rate(budget, || {
                        for _ in 0..STEPS {
                            gripper.drive_palm(&mut scene.world, palm);
                            scene.step();
                        }
                        Ok(())
                    })?,
            );
        }
        let start = Instant::now();
        let mut n = 0usize;
        for (o, model) in &models {
            for case in &o.random {
                let action = Action::from_vector(&case.action.vector);
                std::hint::black_box(execute(
                    &mut Scene::new(model, case.state, &config)?,
                    &action,
                )?);
                n += 1;
            }
        }
        let random_per_s = n as f64 / start.elapsed().as_secs_f64().max(1e-9);
        let (_, model) = models
            .first()
            .ok_or_else(|| Error::InvalidState("no objects in the work".into()))?;
        let framing = Framing::of(model, &config, &ObserveConfig::default())?;
        let scene = Scene::new(model, 0, &config)?.render_scene(false);
        let mut depth_images_per_s = Vec::new();
        for side in DEPTH_SIDES {
            let camera_config = CameraConfig {
                width: side,
                height: side,
                ..ObserveConfig::default().camera
            };
            let camera = framing.camera(PEER_VIEW, &camera_config)?;
            depth_images_per_s.push(rate(budget, || {
                std::hint::black_box(render(&scene, &camera));
                Ok(())
            })?);
        }
        Ok(OursTimes {
            episodes_per_s,
            resets_per_s,
            steps_per_s,
            random_per_s,
            depth_images_per_s,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scripted episodes are worth comparing only if they do what they
    /// say here: each opens (moves) its object.
    #[test]
    fn every_scripted_episode_moves_its_object() {
        let dir = tempfile::tempdir().unwrap();
        let work = export_work(dir.path(), 4, 7).unwrap();
        assert_eq!(work.objects.len(), 3);
        for o in &work.objects {
            let moved = o
                .scripted_ours
                .fractions_before
                .iter()
                .zip(&o.scripted_ours.fractions_after)
                .any(|(b, a)| (a - b).abs() >= work.episode.moved_fraction);
            assert!(moved, "{}: {:?}", o.name, o.scripted_ours);
            assert_eq!(o.random.len(), 4, "{}", o.name);
            assert!(dir.path().join(&o.urdf).is_file());
        }
        assert!(dir.path().join("gripper.urdf").is_file());
        let again = export_work(dir.path(), 4, 7).unwrap();
        assert_eq!(again, work, "the same seed gives the same work");
    }

    /// The URDF's base angles give back the action's rotation.
    #[test]
    fn base_angles_compose_to_the_rotation() {
        let q = rotation_from_approach(Vec3::new(-1.0, 0.3, -0.2).normalize(), Vec3::Z);
        let a = PeerAction::of(&Action::new(Vec3::ZERO, q, Vec3::X));
        let [r, p, y] = a.roll_pitch_yaw;
        let back = glam::Quat::from_rotation_x(r)
            * glam::Quat::from_rotation_y(p)
            * glam::Quat::from_rotation_z(y);
        assert!(back.dot(q).abs() > 1.0 - 1e-5, "{back:?} vs {q:?}");
    }
}

/// What one peer engine measured (what `bench/peers/peers.py` writes).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PeerRun {
    /// `pybullet`, `mujoco` or `sapien`.
    pub engine: String,
    /// The engine's own version string.
    #[serde(default)]
    pub version: String,
    /// How its thread count was held at one.
    #[serde(default)]
    pub threads: String,
    /// Why it could not run at all, if so.
    #[serde(default)]
    pub error: Option<String>,
    /// Per object, in the work's order.
    #[serde(default)]
    pub objects: Vec<PeerRunObject>,
    /// Depth images per second of the first object, per camera.
    #[serde(default)]
    pub depth: Vec<PeerDepthRate>,
}

/// One object in a peer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeerRunObject {
    /// The object's name.
    pub name: String,
    /// The scripted episode's outcome there.
    pub scripted: PeerOutcome,
    /// Scripted episodes (reset included) per second.
    pub episodes_per_s: f64,
    /// Resets to the scripted episode's start per second.
    #[serde(default)]
    pub resets_per_s: f64,
    /// Physics steps per second, the gripper held at that start.
    #[serde(default)]
    pub steps_per_s: f64,
    /// The random cases' outcomes there, in the work's order, each
    /// engine stopping its approach where it reports a touch.
    pub random: Vec<PeerOutcome>,
    /// The same cases with the approach stopped after as many steps as
    /// ours took: the same commanded palm trajectory in every engine.
    pub random_replayed: Vec<PeerOutcome>,
    /// The scripted episode replayed likewise.
    pub scripted_replayed: PeerOutcome,
    /// Random cases executed per second.
    pub random_per_s: f64,
}

/// Depth images per second at one size, or why none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeerDepthRate {
    /// Image side.
    pub side: u32,
    /// Images per second.
    #[serde(default)]
    pub images_per_s: Option<f64>,
    /// Why the engine could not render.
    #[serde(default)]
    pub error: Option<String>,
}

/// How far a peer agrees with ours on the random cases.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Agreement {
    /// Cases compared.
    pub cases: usize,
    /// Share of cases with the same success label.
    pub label_agreement: f64,
    /// Successes in both.
    pub both: usize,
    /// Successes here only.
    pub ours_only: usize,
    /// Successes in the peer only.
    pub peer_only: usize,
    /// Pearson correlation of the DoFs' final displacements (fractions of
    /// their ranges, clipped to +-1), over every (case, DoF).
    pub displacement_correlation: f64,
    /// (object, case) of every disagreement, in order.
    pub disagreements: Vec<(usize, usize)>,
}

/// A success as the main job labels one: some DoF moved by at least
/// [`actaim_objects::modes::SUCCESS_FRACTION`] of its range.
pub fn succeeded(o: &PeerOutcome) -> bool {
    actaim_objects::modes::achieved_mode(&o.fractions_before, &o.fractions_after).is_some()
}

/// Which of a peer's runs of the random cases to compare.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Approach {
    /// Each engine stops the approach where it reports a touch.
    OwnContact,
    /// Every engine stops after as many steps as ours took.
    Replayed,
}

/// Compares a peer's outcomes of the random cases with ours.
pub fn agreement(work: &PeerWork, run: &PeerRun, approach: Approach) -> Result<Agreement> {
    let mut a = Agreement {
        cases: 0,
        label_agreement: f64::NAN,
        both: 0,
        ours_only: 0,
        peer_only: 0,
        displacement_correlation: f64::NAN,
        disagreements: Vec::new(),
    };
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let mut agreeing = 0;
    for (k, (o, r)) in work.objects.iter().zip(&run.objects).enumerate() {
        let outcomes = match approach {
            Approach::OwnContact => &r.random,
            Approach::Replayed => &r.random_replayed,
        };
        if o.random.len() != outcomes.len() {
            return Err(Error::InvalidState(format!(
                "{} ran {} of {}'s {} cases",
                run.engine,
                outcomes.len(),
                o.name,
                o.random.len()
            )));
        }
        for (i, (case, theirs)) in o.random.iter().zip(outcomes).enumerate() {
            let (ours, peer) = (succeeded(&case.ours), succeeded(theirs));
            a.cases += 1;
            match (ours, peer) {
                (true, true) => a.both += 1,
                (true, false) => a.ours_only += 1,
                (false, true) => a.peer_only += 1,
                (false, false) => {}
            }
            if ours == peer {
                agreeing += 1;
            } else {
                a.disagreements.push((k, i));
            }
            // Clipped to one range each way: a joint that ended beyond its
            // limits (every peer lets a few levers spin past them) moved its
            // whole range, not ten.
            let moved = |p: &PeerOutcome| {
                p.fractions_after
                    .iter()
                    .zip(&p.fractions_before)
                    .map(|(x, y)| f64::from(x - y).clamp(-1.0, 1.0))
                    .collect::<Vec<_>>()
            };
            xs.extend(moved(&case.ours));
            ys.extend(moved(theirs));
        }
    }
    if a.cases > 0 {
        a.label_agreement = f64::from(agreeing) / a.cases as f64;
        a.displacement_correlation = pearson(&xs, &ys);
    }
    Ok(a)
}

/// Pearson's r; NaN when either side has no spread or any value is not
/// finite.
pub fn pearson(xs: &[f64], ys: &[f64]) -> f64 {
    let n = xs.len().min(ys.len()) as f64;
    if n < 2.0 || xs.iter().chain(ys).any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in xs.iter().zip(ys) {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    if sxx == 0.0 || syy == 0.0 {
        return f64::NAN;
    }
    sxy / (sxx * syy).sqrt()
}

/// How a peer's depth image of a scene matches ours.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DepthMatch {
    /// Pixels hit in both over pixels hit in either.
    pub hit_iou: f64,
    /// Mean |depth difference| over pixels hit in both, metres.
    pub mean_abs_diff_m: f64,
}

/// Compares two depth images of one camera (0 = no hit).
pub fn depth_match(
    ours: &actaim_camera::DepthImage,
    theirs: &actaim_camera::DepthImage,
) -> DepthMatch {
    let (mut both, mut either, mut diff) = (0usize, 0usize, 0.0f64);
    for (a, b) in ours.depth_m.iter().zip(&theirs.depth_m) {
        let (ha, hb) = (*a > 0.0, *b > 0.0);
        if ha || hb {
            either += 1;
        }
        if ha && hb {
            both += 1;
            diff += f64::from((a - b).abs());
        }
    }
    DepthMatch {
        hit_iou: both as f64 / either.max(1) as f64,
        mean_abs_diff_m: diff / both.max(1) as f64,
    }
}

/// Our 128x128 depth of the first object, closed, gripper out of the
/// picture: what every peer's depth benchmark renders.
pub fn closed_depth() -> Result<actaim_camera::DepthImage> {
    let script = &SCRIPTS[0];
    let config = SimConfig::default();
    let observe_config = ObserveConfig::default();
    let model = ObjectModel::from_spec(&object(script.category, script.instance)?, &config)?;
    let framing = Framing::of(&model, &config, &observe_config)?;
    let scene = Scene::new(&model, 0, &config)?;
    Ok(crate::observe::render_view(&scene, &framing, PEER_VIEW, &observe_config, false)?.1)
}

/// Our 128x128 depth of random case `case` of object `object`: before the
/// action and after it (gripper out of the picture), for the README's
/// disagreement pictures.
pub fn case_depths(
    work: &PeerWork,
    object_index: usize,
    case: usize,
) -> Result<(actaim_camera::DepthImage, actaim_camera::DepthImage)> {
    let script = SCRIPTS
        .get(object_index)
        .ok_or_else(|| Error::InvalidState(format!("no object {object_index}")))?;
    let c = work
        .objects
        .get(object_index)
        .and_then(|o| o.random.get(case))
        .ok_or_else(|| Error::InvalidState(format!("no case {case} of object {object_index}")))?;
    let config = SimConfig::default();
    let observe_config = ObserveConfig::default();
    let model = ObjectModel::from_spec(&object(script.category, script.instance)?, &config)?;
    let framing = Framing::of(&model, &config, &observe_config)?;
    let mut scene = Scene::new(&model, c.state, &config)?;
    let (_, before) =
        crate::observe::render_view(&scene, &framing, PEER_VIEW, &observe_config, false)?;
    execute(&mut scene, &Action::from_vector(&c.action.vector))?;
    let (_, after) =
        crate::observe::render_view(&scene, &framing, PEER_VIEW, &observe_config, false)?;
    Ok((before, after))
}
