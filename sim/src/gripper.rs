//! A floating parallel-jaw gripper modelled on the Franka hand: a kinematic
//! palm driven by pose, and two 0.1 kg dynamic fingers on force-limited
//! prismatic motors. Grasps hold by finger friction alone (stack-facts: this
//! pulls doors and drawers open in rapier 0.36; no attach joint).
//!
//! Gripper frame: origin at the palm's base, +z the approach axis (towards
//! the fingertips), the fingers close along y. The tool centre point (TCP),
//! the point that the primitive brings to p, is [`FINGERTIP_OFFSET_M`] along
//! +z (the public ActAIM code: 0.0584 m); the finger pads reach 2 cm beyond it
//! so that they wrap around a handle whose front face is at p.

use rapier3d::prelude::*;

use crate::config::SimConfig;
use crate::model::{GRIPPER_GROUP, OBJECT_GROUP};

/// Palm base to TCP along the approach axis.
pub const FINGERTIP_OFFSET_M: f32 = 0.058;
/// Stroke of each finger (Franka: 0-0.04 m, so 0.08 m fully open).
pub const FINGER_STROKE_M: f32 = 0.04;
/// Half extents of the palm box.
pub const PALM_HALF_EXTENTS_M: Vec3 = Vec3::new(0.03, 0.10, 0.02);
/// Palm box centre in the gripper frame (its front face at z = 0.013).
const PALM_CENTER_Z_M: f32 = -0.007;
/// Half extents of one finger pad.
pub const FINGER_HALF_EXTENTS_M: Vec3 = Vec3::new(0.01, 0.01, 0.0325);
/// Finger centre along z (pads span z = 0.013 .. 0.078).
const FINGER_CENTER_Z_M: f32 = 0.0455;
/// Mass of one finger.
const FINGER_MASS_KG: f32 = 0.1;
/// Position-motor gains of the fingers; the force cap does the real work.
const FINGER_STIFFNESS: f32 = 2000.0;
const FINGER_DAMPING: f32 = 40.0;

/// The gripper's bodies and joints in a world.
#[derive(Clone, Debug)]
pub struct Gripper {
    pub(crate) palm: RigidBodyHandle,
    fingers: [RigidBodyHandle; 2],
    joints: [ImpulseJointHandle; 2],
    colliders: [ColliderHandle; 3],
}

fn gripper_groups() -> InteractionGroups {
    InteractionGroups::new(GRIPPER_GROUP, OBJECT_GROUP, InteractionTestMode::And)
}

/// Pose of finger `side` (+1 or -1) at opening `stroke_m`, in the gripper frame.
fn finger_offset(side: f32, stroke_m: f32) -> Vec3 {
    Vec3::new(
        0.0,
        side * (FINGER_HALF_EXTENTS_M.y + stroke_m),
        FINGER_CENTER_Z_M,
    )
}

impl Gripper {
    /// Inserts an open gripper with its palm at `world_from_palm`.
    pub(crate) fn insert(
        world: &mut PhysicsWorld,
        world_from_palm: Pose,
        config: &SimConfig,
    ) -> Self {
        let palm =
            world.insert_body(RigidBodyBuilder::kinematic_position_based().pose(world_from_palm));
        let palm_collider = world.insert_collider(
            ColliderBuilder::cuboid(
                PALM_HALF_EXTENTS_M.x,
                PALM_HALF_EXTENTS_M.y,
                PALM_HALF_EXTENTS_M.z,
            )
            .translation(Vector::new(0.0, 0.0, PALM_CENTER_Z_M))
            .friction(config.finger_friction)
            .collision_groups(gripper_groups()),
            Some(palm),
        );
        let mut fingers = [palm; 2];
        let mut joints = [ImpulseJointHandle::invalid(); 2];
        let mut colliders = [palm_collider; 3];
        for (i, side) in [1.0f32, -1.0].into_iter().enumerate() {
            let offset = finger_offset(side, FINGER_STROKE_M);
            let body = world.insert_body(
                RigidBodyBuilder::dynamic()
                    .pose(world_from_palm * Pose::from_translation(offset))
                    .additional_mass(FINGER_MASS_KG)
                    .ccd_enabled(false),
            );
            colliders[i + 1] = world.insert_collider(
                ColliderBuilder::cuboid(
                    FINGER_HALF_EXTENTS_M.x,
                    FINGER_HALF_EXTENTS_M.y,
                    FINGER_HALF_EXTENTS_M.z,
                )
                .density(0.0)
                .friction(config.finger_friction)
                .collision_groups(gripper_groups()),
                Some(body),
            );
            // Joint coordinate = this finger's stroke: 0 closed, 0.04 open.
            let joint = PrismaticJointBuilder::new(Vector::new(0.0, side, 0.0))
                .local_anchor1(finger_offset(side, 0.0))
                .local_anchor2(Vector::ZERO)
                .limits([0.0, FINGER_STROKE_M])
                // Force-based: stiffness in N/m, so the cap below is the grip.
                .motor_model(MotorModel::ForceBased)
                .motor_position(FINGER_STROKE_M, FINGER_STIFFNESS, FINGER_DAMPING)
                .motor_max_force(config.finger_force_n)
                .contacts_enabled(false);
            joints[i] = world.insert_impulse_joint(palm, body, joint);
            fingers[i] = body;
        }
        Self {
            palm,
            fingers,
            joints,
            colliders,
        }
    }

    /// Palm, finger, finger colliders.
    pub(crate) fn colliders(&self) -> [ColliderHandle; 3] {
        self.colliders
    }

    /// Drives the palm to `world_from_palm` over the next step.
    pub(crate) fn drive_palm(&self, world: &mut PhysicsWorld, world_from_palm: Pose) {
        if let Some(b) = world.bodies.get_mut(self.palm) {
            b.set_next_kinematic_position(world_from_palm);
        }
    }

    /// Sets both fingers' motor target stroke (0 = closed).
    pub(crate) fn set_finger_target(&self, world: &mut PhysicsWorld, stroke_m: f32) {
        for &j in &self.joints {
            if let Some(joint) = world.impulse_joints.get_mut(j, true) {
                joint.data.set_motor_position(
                    JointAxis::LinX,
                    stroke_m,
                    FINGER_STIFFNESS,
                    FINGER_DAMPING,
                );
            }
        }
    }

    /// Current palm pose.
    pub(crate) fn palm_pose(&self, world: &PhysicsWorld) -> Pose {
        world
            .bodies
            .get(self.palm)
            .map(|b| *b.position())
            .unwrap_or(Pose::IDENTITY)
    }

    /// Current distance between the finger pads' inner faces.
    pub(crate) fn opening_m(&self, world: &PhysicsWorld) -> f32 {
        let palm = self.palm_pose(world);
        let y = |b: RigidBodyHandle| {
            world
                .bodies
                .get(b)
                .map(|body| palm.inverse_transform_point(body.translation()).y)
                .unwrap_or(0.0)
        };
        (y(self.fingers[0]) - y(self.fingers[1]) - 2.0 * FINGER_HALF_EXTENTS_M.y).max(0.0)
    }

    /// The shapes of an open gripper at a palm pose, for overlap tests before
    /// it is inserted.
    pub(crate) fn open_shapes(world_from_palm: Pose) -> [(Pose, SharedShape); 3] {
        let palm = SharedShape::cuboid(
            PALM_HALF_EXTENTS_M.x,
            PALM_HALF_EXTENTS_M.y,
            PALM_HALF_EXTENTS_M.z,
        );
        let finger = SharedShape::cuboid(
            FINGER_HALF_EXTENTS_M.x,
            FINGER_HALF_EXTENTS_M.y,
            FINGER_HALF_EXTENTS_M.z,
        );
        [
            (
                world_from_palm * Pose::from_translation(Vec3::new(0.0, 0.0, PALM_CENTER_Z_M)),
                palm,
            ),
            (
                world_from_palm * Pose::from_translation(finger_offset(1.0, FINGER_STROKE_M)),
                finger.clone(),
            ),
            (
                world_from_palm * Pose::from_translation(finger_offset(-1.0, FINGER_STROKE_M)),
                finger,
            ),
        ]
    }
}

/// Mass of the palm in engines that drive it through joints (ours is
/// kinematic and has none).
const PALM_MASS_KG: f32 = 0.5;
/// Travel of each of the peers' base joints: metres for x, y, z, radians
/// for roll, pitch, yaw.
const BASE_TRAVEL: f32 = 7.0;

/// The gripper as a URDF, for engines that take one (`actaim bench peers`):
/// a fixed `world` link, six position-controlled base joints (x, y, z
/// prismatic, then roll, pitch, yaw revolute, so that the palm's rotation is
/// `Rx(roll) Ry(pitch) Rz(yaw)`), the palm, and the two fingers on prismatic
/// joints whose coordinate is the stroke, as in [`Gripper::insert`].
/// Joint names: `base_x`, `base_y`, `base_z`, `base_roll`, `base_pitch`,
/// `base_yaw`, `finger_left` (+y), `finger_right` (-y).
pub fn gripper_urdf() -> String {
    let dummy = |name: &str| {
        format!(
            r#"  <link name="{name}">
    <inertial><mass value="0.01"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
"#
        )
    };
    let boxed = |name: &str, mass: f32, half: Vec3, z: f32| {
        let s = 2.0 * half;
        let i = |a: f32, b: f32| mass * (a * a + b * b) / 12.0;
        format!(
            r#"  <link name="{name}">
    <inertial><origin xyz="0 0 {z}"/><mass value="{mass}"/><inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/></inertial>
    <visual><origin xyz="0 0 {z}"/><geometry><box size="{} {} {}"/></geometry></visual>
    <collision><origin xyz="0 0 {z}"/><geometry><box size="{} {} {}"/></geometry></collision>
  </link>
"#,
            i(s.y, s.z),
            i(s.x, s.z),
            i(s.x, s.y),
            s.x,
            s.y,
            s.z,
            s.x,
            s.y,
            s.z
        )
    };
    let joint = |name: &str,
                 kind: &str,
                 parent: &str,
                 child: &str,
                 origin: Vec3,
                 axis: Vec3,
                 lo: f32,
                 hi: f32,
                 effort: f32| {
        format!(
            r#"  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{} {} {}" rpy="0 0 0"/><axis xyz="{} {} {}"/>
    <limit lower="{lo}" upper="{hi}" effort="{effort}" velocity="10"/>
  </joint>
"#,
            origin.x, origin.y, origin.z, axis.x, axis.y, axis.z
        )
    };
    let mut urdf = String::from("<?xml version=\"1.0\"?>\n<robot name=\"actaim_gripper\">\n");
    urdf.push_str(&dummy("world"));
    let chain = [
        ("base_x", "prismatic", Vec3::X, "slide_x"),
        ("base_y", "prismatic", Vec3::Y, "slide_y"),
        ("base_z", "prismatic", Vec3::Z, "slide_z"),
        ("base_roll", "revolute", Vec3::X, "turn_roll"),
        ("base_pitch", "revolute", Vec3::Y, "turn_pitch"),
        ("base_yaw", "revolute", Vec3::Z, "palm"),
    ];
    let mut parent = "world";
    for (name, kind, axis, child) in chain {
        if child == "palm" {
            urdf.push_str(&boxed(
                "palm",
                PALM_MASS_KG,
                PALM_HALF_EXTENTS_M,
                PALM_CENTER_Z_M,
            ));
        } else {
            urdf.push_str(&dummy(child));
        }
        urdf.push_str(&joint(
            name,
            kind,
            parent,
            child,
            Vec3::ZERO,
            axis,
            -BASE_TRAVEL,
            BASE_TRAVEL,
            1.0e4,
        ));
        parent = child;
    }
    for (name, side) in [("finger_left", 1.0f32), ("finger_right", -1.0)] {
        let link = format!("{name}_pad");
        urdf.push_str(&boxed(&link, FINGER_MASS_KG, FINGER_HALF_EXTENTS_M, 0.0));
        urdf.push_str(&joint(
            name,
            "prismatic",
            "palm",
            &link,
            finger_offset(side, 0.0),
            Vec3::new(0.0, side, 0.0),
            0.0,
            FINGER_STROKE_M,
            1.0e3,
        ));
    }
    urdf.push_str("</robot>\n");
    urdf
}

/// Finger-motor gains (stiffness N/m, damping N s/m): what peers use for
/// the fingers' position control.
pub const FINGER_GAINS: (f32, f32) = (FINGER_STIFFNESS, FINGER_DAMPING);
