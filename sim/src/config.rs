//! Simulation settings: the rate, the primitive's distances and speeds, the
//! gripper's force and friction. Defaults follow the public ActAIM code where
//! it is specific (dt 0.01 s, gravity off, high friction, joint damping) and
//! the measured rapier behaviour in `shared/notes/stack-facts.md`.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Everything that shapes an episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimConfig {
    /// Physics time step. 100 Hz as in the public ActAIM code (dt = 0.01 s).
    pub dt_s: f32,
    /// Gravity on or off. Off by default, like the public ActAIM code: the
    /// base is fixed and only articulated parts move, and with gravity a
    /// half-open lid, sash or kettle lid would fall back before the robot
    /// touches it, so the four initial states would not be the states seen.
    pub gravity: bool,
    /// Distance from the grasp point at which the approach starts.
    pub standoff_m: f32,
    /// Approach speed along the gripper's own axis.
    pub approach_speed_m_s: f32,
    /// Time given to the fingers to close.
    pub close_s: f32,
    /// Distance moved along F once closed (the public code moves 0.35 m;
    /// 0.25 m is enough to move any DoF of our library by >= 10 %).
    pub move_distance_m: f32,
    /// Speed of the move along F.
    pub move_speed_m_s: f32,
    /// Time held still after the move before the final state is read.
    pub settle_s: f32,
    /// Force limit of each finger's motor (the Franka hand: 70 N continuous;
    /// stack-facts: 5-10 N already holds at mu = 0.5).
    pub finger_force_n: f32,
    /// Friction coefficient of the finger pads.
    pub finger_friction: f32,
    /// Friction coefficient of object surfaces (high, like the public code).
    pub object_friction: f32,
    /// Contact stiffness (natural frequency, Hz): 120-240 keeps finger
    /// penetration under 1 mm (stack-facts).
    pub contact_natural_frequency_hz: f32,
    /// Solver iterations per step for objects with mesh colliders (imported
    /// URDFs); the library's primitive objects keep rapier's 4. A mesh part
    /// touches the gripper through many convex hulls at once, and with 4
    /// iterations the contacts won over the joint limits: a PartNet-Mobility
    /// door pushed inwards swung 0.3 rad past its lower limit (0.5 rad, and a
    /// drawer 0.14 m, on 40147). With 8 the limits held on both fixtures.
    pub mesh_solver_iterations: usize,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt_s: 0.01,
            gravity: false,
            standoff_m: 0.12,
            approach_speed_m_s: 0.5,
            close_s: 0.2,
            move_distance_m: 0.25,
            move_speed_m_s: 0.5,
            settle_s: 0.1,
            finger_force_n: 20.0,
            finger_friction: 1.5,
            object_friction: 1.0,
            contact_natural_frequency_hz: 120.0,
            mesh_solver_iterations: 8,
        }
    }
}

impl SimConfig {
    /// Rejects settings that cannot run.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("dt_s", self.dt_s),
            ("standoff_m", self.standoff_m),
            ("approach_speed_m_s", self.approach_speed_m_s),
            ("move_speed_m_s", self.move_speed_m_s),
            ("finger_force_n", self.finger_force_n),
            (
                "contact_natural_frequency_hz",
                self.contact_natural_frequency_hz,
            ),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidConfig(format!("{name} must be > 0, got {v}")));
            }
        }
        let non_negative = [
            ("close_s", self.close_s),
            ("move_distance_m", self.move_distance_m),
            ("settle_s", self.settle_s),
            ("finger_friction", self.finger_friction),
            ("object_friction", self.object_friction),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidConfig(format!(
                    "{name} must be >= 0, got {v}"
                )));
            }
        }
        if !(1..=64).contains(&self.mesh_solver_iterations) {
            return Err(Error::InvalidConfig(format!(
                "mesh_solver_iterations must be 1-64, got {}",
                self.mesh_solver_iterations
            )));
        }
        if self.dt_s > 0.05 {
            return Err(Error::InvalidConfig(format!(
                "dt_s = {} is too coarse for grasping (use <= 0.05)",
                self.dt_s
            )));
        }
        Ok(())
    }

    /// Steps needed to cover `seconds`.
    pub fn steps_for(&self, seconds: f32) -> u32 {
        (seconds / self.dt_s).ceil().max(0.0) as u32
    }
}
