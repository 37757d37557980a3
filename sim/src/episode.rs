//! Executes one action in a scene: place, approach until contact or p, close,
//! move along F, settle; and records what happened.

use actaim_objects::modes::{Mode, achieved_mode};
use glam::{Quat, Vec3};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::action::{Action, ActionError};
use crate::error::{Error, Result};
use crate::gripper::{FINGERTIP_OFFSET_M, Gripper};
use crate::scene::Scene;

/// How far beyond a limit (in fractions of the DoF's range) a joint may end
/// before the episode counts as diverged.
pub const OUT_OF_RANGE: f32 = 1.0;

/// One sample of the gripper's trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GripperSample {
    /// Time since the episode started.
    pub t_s: f32,
    /// Palm position, world frame.
    pub palm_position: Vec3,
    /// Palm orientation, world frame.
    pub palm_rotation: Quat,
    /// Distance between the finger pads.
    pub opening_m: f32,
}

/// Which phase of the primitive a sample belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Moving along the approach axis.
    Approach,
    /// Closing the fingers.
    Close,
    /// Moving along F.
    Move,
    /// Holding still.
    Settle,
}

/// What an action did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Joint positions before (rad or m). Ground truth: evaluation only.
    pub positions_before: Vec<f32>,
    /// Joint positions after. Ground truth: evaluation only.
    pub positions_after: Vec<f32>,
    /// Normalized positions before (0 = lower limit, 1 = upper).
    pub fractions_before: Vec<f32>,
    /// Normalized positions after.
    pub fractions_after: Vec<f32>,
    /// The mode achieved (a DoF moved >= 10 % of its range), if any.
    pub mode: Option<Mode>,
    /// Whether the approach stopped on contact (rather than at p).
    pub contact_on_approach: bool,
    /// Finger opening after closing: 0 means the fingers closed on nothing.
    pub grasp_width_m: f32,
    /// The gripper's trajectory, one sample per step.
    pub trajectory: Vec<GripperSample>,
    /// Phase of each trajectory sample.
    pub phases: Vec<Phase>,
}

impl Outcome {
    /// Whether any DoF moved by at least 10 % of its range.
    pub fn success(&self) -> bool {
        self.mode.is_some()
    }
}

/// Smooth start and stop (3t^2 - 2t^3): a move that starts at full speed
/// would need ~100 N in its first step to accelerate a drawer, far beyond
/// what finger friction holds, and every grasp would slip at once.
fn smoothstep(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The palm pose that puts the TCP at `tcp` with orientation `rotation`.
fn palm_pose_for_tcp(tcp: Vec3, rotation: Quat) -> Pose {
    Pose::from_parts(tcp - rotation * Vec3::Z * FINGERTIP_OFFSET_M, rotation)
}

/// Runs `action` in `scene`. The scene is changed (the object moved, the
/// gripper stays where it ended); run each action in a fresh scene.
///
/// An invalid action (not finite, non-unit R or F, start pose inside the
/// object) is rejected with an error before anything moves.
pub fn execute(scene: &mut Scene, action: &Action) -> Result<Outcome> {
    action.validate()?;
    let cfg = scene.config.clone();
    let approach = action.approach_axis();
    let start_tcp = action.point - approach * cfg.standoff_m;
    let start = palm_pose_for_tcp(start_tcp, action.rotation);
    if Gripper::open_shapes(start)
        .iter()
        .any(|(pose, shape)| scene.intersects_object(shape.as_ref(), pose))
    {
        return Err(ActionError::StartInsideObject(start_tcp).into());
    }
    if let Some(old) = scene.gripper.take() {
        scene.world.remove_body(old.palm);
    }
    let positions_before = scene.positions();
    let fractions_before = scene.fractions();
    let gripper = Gripper::insert(&mut scene.world, start, &cfg);
    scene.gripper = Some(gripper.clone());

    let dt = cfg.dt_s;
    let mut trajectory = Vec::new();
    let mut phases = Vec::new();
    let mut t_s = 0.0f32;
    let mut record = |scene: &Scene, phase: Phase, t_s: f32| {
        let pose = gripper.palm_pose(&scene.world);
        trajectory.push(GripperSample {
            t_s,
            palm_position: pose.translation,
            palm_rotation: pose.rotation,
            opening_m: gripper.opening_m(&scene.world),
        });
        phases.push(phase);
    };

    // Approach: along +z of the gripper until contact or the TCP is at p.
    let approach_steps = cfg
        .steps_for(cfg.standoff_m / cfg.approach_speed_m_s)
        .max(1);
    let mut tcp = start_tcp;
    let mut contact_on_approach = false;
    for i in 1..=approach_steps {
        let s = smoothstep(i as f32 / approach_steps as f32);
        tcp = start_tcp + approach * (cfg.standoff_m * s);
        gripper.drive_palm(&mut scene.world, palm_pose_for_tcp(tcp, action.rotation));
        scene.step();
        t_s += dt;
        record(scene, Phase::Approach, t_s);
        if scene.gripper_in_contact() {
            contact_on_approach = true;
            break;
        }
    }

    // Close: the motors pull both fingers in until the force cap or contact.
    let hold = palm_pose_for_tcp(tcp, action.rotation);
    gripper.set_finger_target(&mut scene.world, 0.0);
    for _ in 0..cfg.steps_for(cfg.close_s) {
        gripper.drive_palm(&mut scene.world, hold);
        scene.step();
        t_s += dt;
        record(scene, Phase::Close, t_s);
    }
    let grasp_width_m = gripper.opening_m(&scene.world);

    // Move: a straight line along F at constant speed, orientation kept.
    let move_steps = cfg.steps_for(cfg.move_distance_m / cfg.move_speed_m_s);
    for i in 1..=move_steps {
        let s = smoothstep(i as f32 / move_steps as f32);
        let target = tcp + action.direction * (cfg.move_distance_m * s);
        gripper.drive_palm(&mut scene.world, palm_pose_for_tcp(target, action.rotation));
        scene.step();
        t_s += dt;
        record(scene, Phase::Move, t_s);
    }
    let end = palm_pose_for_tcp(
        tcp + action.direction * cfg.move_distance_m,
        action.rotation,
    );
    for _ in 0..cfg.steps_for(cfg.settle_s) {
        gripper.drive_palm(&mut scene.world, end);
        scene.step();
        t_s += dt;
        record(scene, Phase::Settle, t_s);
    }

    let positions_after = scene.positions();
    let fractions_after = scene.fractions();
    // A joint more than its whole range beyond a limit is the solver blowing
    // up as surely as a NaN: a random action spun faucet_0's lever to -1e6
    // ranges, and pushed door_0's leaf five ranges round its hinge
    // (`actaim bench peers` found both; the peers kept them in range).
    let diverged = if !positions_after.iter().all(|p| p.is_finite()) {
        Some("a joint position is not finite")
    } else if !trajectory
        .iter()
        .all(|s| s.palm_position.is_finite() && s.palm_rotation.is_finite())
    {
        Some("the gripper's pose is not finite")
    } else if fractions_after
        .iter()
        .any(|f| !(-OUT_OF_RANGE..=1.0 + OUT_OF_RANGE).contains(f))
    {
        Some("a joint ended more than its range beyond a limit")
    } else {
        None
    };
    if let Some(what) = diverged {
        return Err(Error::Diverged {
            object: scene.name().to_string(),
            what: what.to_string(),
        });
    }
    let mode = achieved_mode(&fractions_before, &fractions_after);
    Ok(Outcome {
        positions_before,
        positions_after,
        fractions_before,
        fractions_after,
        mode,
        contact_on_approach,
        grasp_width_m,
        trajectory,
        phases,
    })
}
