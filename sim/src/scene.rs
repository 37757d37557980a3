//! A physics world holding one articulated object (base fixed, parts on
//! multibody joints) and, during an episode, the gripper.

use actaim_camera::{RenderItem, RenderScene};
use actaim_objects::state::{STATES_PER_INSTANCE, state_fractions};
use rapier3d::prelude::*;
use rapier3d_urdf::UrdfMultibodyOptions;

use crate::branches;
use crate::config::SimConfig;
use crate::error::{Error, Result};
use crate::gripper::Gripper;
use crate::meshes::Placed;
use crate::model::ObjectModel;

pub use actaim_camera::LABEL_GRIPPER;
/// Pixel label of the object's first link (the base) in a raw render; link
/// `k` is `LABEL_FIRST_LINK + k`. Per-link labels are ground truth:
/// [`crate::observe`] collapses them to [`actaim_camera::LABEL_OBJECT`].
pub const LABEL_FIRST_LINK: u16 = actaim_camera::LABEL_OBJECT;

/// An object shape placed in the world (see [`Scene::object_shapes`]).
#[derive(Clone)]
pub struct ObjectShape {
    /// Index of its link in the spec.
    pub link: usize,
    /// Index of the shape in the link's spec, when known.
    pub shape_index: Option<usize>,
    /// Where it is.
    pub world_from_shape: Pose,
    /// The shape.
    pub shape: SharedShape,
}

/// A DoF in the world.
#[derive(Clone, Debug)]
struct Dof {
    body: RigidBodyHandle,
    axis_index: usize,
    lower: f32,
    upper: f32,
}

/// One object, its joints, and maybe the gripper, in a rapier world.
pub struct Scene {
    pub(crate) world: PhysicsWorld,
    dofs: Vec<Dof>,
    /// Object colliders with their pixel labels.
    object_colliders: Vec<(ColliderHandle, u16)>,
    /// What the camera sees when the model has visual meshes: per object
    /// body, its label and its visual shapes in the body frame (empty: the
    /// colliders are seen).
    visuals: Vec<(RigidBodyHandle, u16, Vec<Placed>)>,
    /// The body of each spec link.
    link_bodies: Vec<(usize, RigidBodyHandle)>,
    /// For each object collider: (spec link index, spec shape index), the
    /// shape index only where a shape maps to exactly one collider.
    collider_sources: Vec<(usize, Option<usize>)>,
    pub(crate) gripper: Option<Gripper>,
    pub(crate) config: SimConfig,
    name: String,
    /// Whether joint limits are held by [`Self::hold_limits`] (objects with
    /// mesh colliders).
    hard_limits: bool,
}

/// Fixes the root of the multibody holding `root` at `pose` and moves
/// every link after it.
fn place_root(world: &mut PhysicsWorld, root: Option<RigidBodyHandle>, pose: Pose) {
    let Some(root) = root else { return };
    if let Some(body) = world.bodies.get_mut(root) {
        body.set_position(pose, false);
    }
    let Some(id) = world.multibody_joints.rigid_body_link(root).copied() else {
        return;
    };
    let Some(mb) = world.multibody_joints.get_multibody_mut(id.multibody) else {
        return;
    };
    // The first pass settles the root's joint type (a new multibody's root
    // starts free and becomes fixed here, at its old pose); then fix it at
    // `pose`.
    mb.forward_kinematics(&world.bodies, true);
    let fixed = FixedJointBuilder::new().local_frame1(pose).build();
    mb.root_mut().joint = MultibodyJoint::new(fixed.into(), false);
    mb.forward_kinematics(&world.bodies, false);
    mb.update_rigid_bodies(&mut world.bodies, false);
}

impl Scene {
    /// The object in initial state `state` (0..4, see `actaim_objects::state`).
    pub fn new(model: &ObjectModel, state: u32, config: &SimConfig) -> Result<Self> {
        if state >= STATES_PER_INSTANCE {
            return Err(Error::InvalidState(format!(
                "state {state} does not exist (states are 0-{})",
                STATES_PER_INSTANCE - 1
            )));
        }
        Self::with_fractions(model, &state_fractions(state, model.dof_count()), config)
    }

    /// The object with DoF `d` at fraction `fractions[d]` of its range.
    pub fn with_fractions(
        model: &ObjectModel,
        fractions: &[f32],
        config: &SimConfig,
    ) -> Result<Self> {
        config.validate()?;
        if fractions.len() != model.dof_count() {
            return Err(Error::InvalidState(format!(
                "{} has {} DoFs, got {} positions",
                model.spec.name,
                model.dof_count(),
                fractions.len()
            )));
        }
        if let Some(f) = fractions.iter().find(|f| !(0.0..=1.0).contains(*f)) {
            return Err(Error::InvalidState(format!(
                "fraction {f} is outside [0, 1]"
            )));
        }
        let mut world = PhysicsWorld::new();
        world.gravity = if config.gravity {
            Vector::new(0.0, 0.0, -9.81)
        } else {
            Vector::ZERO
        };
        world.integration_parameters.dt = config.dt_s;
        if model.has_mesh_colliders {
            world.integration_parameters.num_solver_iterations = config.mesh_solver_iterations;
        }
        world
            .integration_parameters
            .contact_softness
            .natural_frequency = config.contact_natural_frequency_hz;

        let handles = branches::insert(
            model.robot.clone(),
            &mut world,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        // Each multibody's root sits where the model was placed; rapier
        // roots it at the identity whatever its body's pose.
        for &(root, urdf_pose) in &handles.roots {
            place_root(&mut world, Some(root), model.world_from_urdf * urdf_pose);
        }
        // Mass properties are otherwise only computed at the first step.
        for link in &handles.links {
            if let Some(body) = world.bodies.get_mut(link.body) {
                body.recompute_mass_properties_from_colliders(&world.colliders);
            }
        }
        let mut object_colliders = Vec::new();
        let mut collider_sources = Vec::new();
        let mut visuals = Vec::new();
        let mut link_bodies = Vec::new();
        for (robot_link, link) in handles.links.iter().enumerate() {
            let spec_link = model.link_of_robot_link[robot_link];
            link_bodies.push((spec_link, link.body));
            let label = LABEL_FIRST_LINK.saturating_add(spec_link.min(u16::MAX as usize) as u16);
            if let Some(seen) = model.visuals.as_ref().and_then(|v| v.get(robot_link)) {
                visuals.push((link.body, label, seen.clone()));
            }
            let one_to_one = link.colliders.len() == model.spec.links[spec_link].shapes.len();
            for (i, c) in link.colliders.iter().enumerate() {
                object_colliders.push((c.handle, label));
                collider_sources.push((spec_link, one_to_one.then_some(i)));
            }
        }
        let dof_specs: Vec<_> = model.spec.dofs().collect();
        let dofs = model
            .dofs
            .iter()
            .zip(&dof_specs)
            .map(|(b, s)| Dof {
                body: handles.links[b.robot_link].body,
                axis_index: b.axis_index,
                lower: s.lower,
                upper: s.upper,
            })
            .collect();
        let mut scene = Self {
            world,
            dofs,
            object_colliders,
            visuals,
            link_bodies,
            collider_sources,
            gripper: None,
            config: config.clone(),
            name: model.spec.name.clone(),
            hard_limits: model.has_mesh_colliders,
        };
        // rapier3d-urdf ignores <dynamics>: apply damping and friction here.
        for (dof, spec) in scene.dofs.clone().iter().zip(&dof_specs) {
            let (mb, assembly, _) = scene.multibody_dof_mut(dof)?;
            mb.damping_mut()[assembly] = spec.damping;
            mb.frictions_mut()[assembly] = spec.friction;
        }
        let targets: Vec<f32> = scene
            .dofs
            .iter()
            .zip(fractions)
            .map(|(d, f)| d.lower + f * (d.upper - d.lower))
            .collect();
        scene.set_positions(&targets)?;
        Ok(scene)
    }

    /// The object's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of DoFs.
    pub fn dof_count(&self) -> usize {
        self.dofs.len()
    }

    /// The multibody of a DoF, the DoF's index in its generalized coordinates,
    /// and its link index.
    fn multibody_dof_mut(&mut self, dof: &Dof) -> Result<(&mut Multibody, usize, usize)> {
        let link_id = *self
            .world
            .multibody_joints
            .rigid_body_link(dof.body)
            .ok_or_else(|| self.physics_error("a DoF body is not in a multibody"))?;
        let name = self.name.clone();
        let mb = self
            .world
            .multibody_joints
            .get_multibody_mut(link_id.multibody)
            .ok_or_else(|| Error::Physics {
                object: name.clone(),
                message: "multibody vanished".into(),
            })?;
        let assembly = mb
            .link(link_id.id)
            .map(|l| l.assembly_id())
            .ok_or_else(|| Error::Physics {
                object: name,
                message: "multibody link vanished".into(),
            })?;
        Ok((mb, assembly, link_id.id))
    }

    fn physics_error(&self, message: &str) -> Error {
        Error::Physics {
            object: self.name.clone(),
            message: message.into(),
        }
    }

    /// Joint positions (rad or m), ground truth: evaluation and tests only.
    pub fn positions(&self) -> Vec<f32> {
        self.dofs
            .iter()
            .map(|d| {
                self.world
                    .multibody_joints
                    .rigid_body_link(d.body)
                    .and_then(|id| {
                        let mb = self.world.multibody_joints.get_multibody(id.multibody)?;
                        mb.link(id.id).map(|l| l.joint.coords()[d.axis_index])
                    })
                    .unwrap_or(f32::NAN)
            })
            .collect()
    }

    /// Normalized joint positions (0 = lower limit, 1 = upper), ground truth.
    pub fn fractions(&self) -> Vec<f32> {
        self.positions()
            .iter()
            .zip(&self.dofs)
            .map(|(q, d)| (q - d.lower) / (d.upper - d.lower))
            .collect()
    }

    /// Puts every DoF at `targets` (rad or m), at rest.
    pub fn set_positions(&mut self, targets: &[f32]) -> Result<()> {
        let current = self.positions();
        for ((dof, q), target) in self.dofs.iter().zip(current).zip(targets) {
            let world = &mut self.world;
            let Some(link_id) = world.multibody_joints.rigid_body_link(dof.body).copied() else {
                continue;
            };
            let Some(mb) = world.multibody_joints.get_multibody_mut(link_id.multibody) else {
                continue;
            };
            if let Some(link) = mb.link_mut(link_id.id) {
                link.joint.apply_displacement(&[target - q]);
            }
            mb.generalized_velocity_mut().fill(0.0);
            mb.forward_kinematics(&world.bodies, false);
            mb.update_rigid_bodies(&mut world.bodies, false);
        }
        Ok(())
    }

    /// Advances the simulation by one step.
    pub(crate) fn step(&mut self) {
        self.world.step();
        if self.hard_limits {
            self.hold_limits();
        }
    }

    /// Puts every DoF past a limit back on it, at rest along that DoF.
    ///
    /// For objects with mesh colliders only: the gripper's palm is
    /// kinematic, and pushing a closed part of many convex hulls against its
    /// limit is a contest the solver's soft joint limit loses (a pushed
    /// PartNet-Mobility door swung 0.4 rad past it, even at 8 solver
    /// iterations): the limit is a hard stop here, and the palm sinks into
    /// the part instead, as into any immovable obstacle. The library's
    /// objects never needed it, and their simulation stays as it was.
    fn hold_limits(&mut self) {
        let positions = self.positions();
        for (dof, q) in self.dofs.iter().zip(positions) {
            let held = q.clamp(dof.lower, dof.upper);
            if held == q || !q.is_finite() {
                continue;
            }
            let world = &mut self.world;
            let Some(link_id) = world.multibody_joints.rigid_body_link(dof.body).copied() else {
                continue;
            };
            let Some(mb) = world.multibody_joints.get_multibody_mut(link_id.multibody) else {
                continue;
            };
            let Some(assembly) = mb.link_mut(link_id.id).map(|link| {
                link.joint.apply_displacement(&[held - q]);
                link.assembly_id()
            }) else {
                continue;
            };
            if let Some(v) = mb.generalized_velocity_mut().get_mut(assembly) {
                *v = 0.0;
            }
            mb.forward_kinematics(&world.bodies, false);
            mb.update_rigid_bodies(&mut world.bodies, false);
        }
    }

    /// Whether any gripper collider touches the object.
    pub(crate) fn gripper_in_contact(&self) -> bool {
        let Some(g) = &self.gripper else {
            return false;
        };
        g.colliders().iter().any(|&c| {
            self.world
                .narrow_phase
                .contact_pairs_with(c)
                .any(|pair| pair.has_any_active_contact())
        })
    }

    /// World pose of a collider from its body's current pose, so that it is
    /// right even before the next step has synchronised the colliders.
    fn collider_pose(&self, handle: ColliderHandle) -> Option<(Pose, &Collider)> {
        let collider = self.world.colliders.get(handle)?;
        let pose = match (collider.parent(), collider.position_wrt_parent()) {
            (Some(body), Some(local)) => *self.world.bodies.get(body)?.position() * *local,
            _ => *collider.position(),
        };
        Some((pose, collider))
    }

    /// Whether `shape` at `pose` overlaps any object collider.
    pub(crate) fn intersects_object(&self, shape: &dyn parry3d::shape::Shape, pose: &Pose) -> bool {
        self.object_colliders.iter().any(|&(h, _)| {
            self.collider_pose(h).is_some_and(|(p, c)| {
                parry3d::query::intersection_test(pose, shape, &p, c.shape())
                    .is_ok_and(|hit| hit.intersecting)
            })
        })
    }

    /// What the camera sees: the object (its visual meshes, else its
    /// colliders), and the gripper if asked and present.
    pub fn render_scene(&self, with_gripper: bool) -> RenderScene {
        let mut items: Vec<RenderItem> = if self.visuals.is_empty() {
            self.object_colliders
                .iter()
                .filter_map(|&(h, label)| {
                    let (pose, c) = self.collider_pose(h)?;
                    Some(RenderItem {
                        shape: c.shared_shape().clone(),
                        world_from_shape: pose,
                        label,
                    })
                })
                .collect()
        } else {
            self.visuals
                .iter()
                .filter_map(|(body, label, seen)| {
                    let at = *self.world.bodies.get(*body)?.position();
                    Some(seen.iter().map(move |(local, shape)| RenderItem {
                        shape: shape.clone(),
                        world_from_shape: at * *local,
                        label: *label,
                    }))
                })
                .flatten()
                .collect()
        };
        if with_gripper && let Some(g) = &self.gripper {
            items.extend(g.colliders().iter().filter_map(|&h| {
                let (pose, c) = self.collider_pose(h)?;
                Some(RenderItem {
                    shape: c.shared_shape().clone(),
                    world_from_shape: pose,
                    label: LABEL_GRIPPER,
                })
            }));
        }
        RenderScene { items }
    }

    /// World-frame bounds of the object (min, max corners).
    pub fn object_bounds(&self) -> (Vec3, Vec3) {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for &(h, _) in &self.object_colliders {
            if let Some((pose, c)) = self.collider_pose(h) {
                let aabb = c.shape().compute_aabb(&pose);
                min = min.min(aabb.mins);
                max = max.max(aabb.maxs);
            }
        }
        (min, max)
    }

    /// World-frame bounds of what the camera sees of the object (its visual
    /// meshes, else its colliders).
    pub fn seen_bounds(&self) -> (Vec3, Vec3) {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for item in self.render_scene(false).items {
            let aabb = item.shape.compute_aabb(&item.world_from_shape);
            min = min.min(aabb.mins);
            max = max.max(aabb.maxs);
        }
        (min, max)
    }

    /// World poses of every object link (spec link index, pose), ground
    /// truth: for tests.
    pub fn link_poses(&self) -> Vec<(usize, Pose)> {
        self.link_bodies
            .iter()
            .filter_map(|&(link, body)| Some((link, *self.world.bodies.get(body)?.position())))
            .collect()
    }

    /// Limits of each DoF as rapier enforces them (rad or m): for checking
    /// that loading kept what the URDF says.
    pub fn simulated_limits(&self) -> Vec<Option<[f32; 2]>> {
        self.dofs
            .iter()
            .map(|d| {
                let id = self.world.multibody_joints.rigid_body_link(d.body)?;
                let mb = self.world.multibody_joints.get_multibody(id.multibody)?;
                let axis = if d.axis_index == 0 {
                    JointAxis::LinX
                } else {
                    JointAxis::AngX
                };
                let limits = mb.link(id.id)?.joint.data.limits(axis)?;
                Some([limits.min, limits.max])
            })
            .collect()
    }

    /// Mass of the body each DoF moves, as rapier simulates it.
    pub fn simulated_masses(&self) -> Vec<f32> {
        self.dofs
            .iter()
            .map(|d| self.world.bodies.get(d.body).map_or(f32::NAN, |b| b.mass()))
            .collect()
    }

    /// Every object shape where it is now. Ground truth (which link, which
    /// spec shape): for tests, scripted searches and evaluation only.
    pub fn object_shapes(&self) -> Vec<ObjectShape> {
        self.object_colliders
            .iter()
            .zip(&self.collider_sources)
            .filter_map(|(&(h, _), &(link, shape))| {
                let (pose, c) = self.collider_pose(h)?;
                Some(ObjectShape {
                    link,
                    shape_index: shape,
                    world_from_shape: pose,
                    shape: c.shared_shape().clone(),
                })
            })
            .collect()
    }

    /// The joint frame of DoF `dof` in the world: a point on its axis and
    /// the unit axis (ground truth: tests and evaluation only).
    pub fn dof_axis_world(&self, dof: usize) -> Option<(Vec3, Vec3)> {
        let d = self.dofs.get(dof)?;
        let id = self.world.multibody_joints.rigid_body_link(d.body)?;
        let mb = self.world.multibody_joints.get_multibody(id.multibody)?;
        let link = mb.link(id.id)?;
        let parent = mb.link(link.parent_id()?)?;
        let parent_pose = *self
            .world
            .bodies
            .get(parent.rigid_body_handle())?
            .position();
        let frame = parent_pose * link.joint.data.local_frame1;
        Some((frame.translation, frame.rotation * Vec3::X))
    }

    /// Object colliders and their labels (read-only view for tests).
    pub fn object_labels(&self) -> impl Iterator<Item = u16> + '_ {
        self.object_colliders.iter().map(|&(_, l)| l)
    }
}
