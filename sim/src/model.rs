//! An object ready to be instantiated in a physics world: its spec, and the
//! rapier bodies, colliders and joints that rapier3d-urdf built from its URDF.
//! Building them (meshes, convex decomposition) happens once; every episode
//! then clones the ready-made [`UrdfRobot`].

use std::path::Path;

use actaim_objects::ObjectSpec;
use actaim_objects::urdf_export::to_robot;
use actaim_objects::urdf_import::{UrdfObject, load_urdf};
use rapier3d::geometry::{
    ColliderBuilder, Group, InteractionGroups, InteractionTestMode, MeshConverter,
};
use rapier3d_urdf::{UrdfLoaderOptions, UrdfRobot};

use crate::config::SimConfig;
use crate::error::{Error, Result};

/// Collision group of object colliders.
pub(crate) const OBJECT_GROUP: Group = Group::GROUP_1;
/// Collision group of gripper colliders.
pub(crate) const GRIPPER_GROUP: Group = Group::GROUP_2;

/// Where a DoF lives in the rapier model.
#[derive(Clone, Debug)]
pub(crate) struct DofBinding {
    /// Index into `UrdfRobot::links` of the link the joint moves.
    pub robot_link: usize,
    /// Index of the joint's free axis in rapier's 6-vector of joint
    /// coordinates (0 = LinX for prismatic, 3 = AngX for revolute).
    pub axis_index: usize,
}

/// An object loaded once, instantiated many times.
#[derive(Clone, Debug)]
pub struct ObjectModel {
    /// The object as actaim sees it (DoFs, limits, damping, friction).
    pub spec: ObjectSpec,
    pub(crate) robot: UrdfRobot,
    pub(crate) dofs: Vec<DofBinding>,
    /// Spec link index of each `UrdfRobot` link (for pixel labels).
    pub(crate) link_of_robot_link: Vec<usize>,
}

impl ObjectModel {
    /// The model of a spec (one of the library's, or any other).
    pub fn from_spec(spec: &ObjectSpec, config: &SimConfig) -> Result<Self> {
        // Through URDF on purpose: one loading path for our objects and a
        // user's, so that what we export is exactly what we simulate.
        let urdf = UrdfObject {
            spec: spec.clone(),
            robot: to_robot(spec),
            mesh_dir: std::env::current_dir().unwrap_or_default(),
        };
        Self::from_urdf(&urdf, config)
    }

    /// The model of a URDF file (e.g. a PartNet-Mobility `mobility.urdf`).
    pub fn from_urdf_file(path: &Path, config: &SimConfig) -> Result<Self> {
        let urdf = load_urdf(path)?;
        Self::from_urdf(&urdf, config)
    }

    /// The model of a validated URDF.
    pub fn from_urdf(urdf: &UrdfObject, config: &SimConfig) -> Result<Self> {
        check_meshes(urdf)?;
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            enable_joint_collisions: false,
            // PartNet meshes are not convex: decompose them.
            mesh_converter: Some(MeshConverter::ConvexDecomposition),
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction(config.object_friction)
                .collision_groups(InteractionGroups::new(
                    OBJECT_GROUP,
                    GRIPPER_GROUP,
                    InteractionTestMode::And,
                )),
            ..UrdfLoaderOptions::default()
        };
        let robot = UrdfRobot::from_robot(&urdf.robot, options, &urdf.mesh_dir);
        let physics_error = |message: String| Error::Physics {
            object: urdf.spec.name.clone(),
            message,
        };
        let link_of_robot_link = robot
            .links
            .iter()
            .map(|l| {
                let name = &urdf.robot.links[l.urdf_link_index].name;
                urdf.spec
                    .links
                    .iter()
                    .position(|s| &s.name == name)
                    .ok_or_else(|| physics_error(format!("link '{name}' missing from the spec")))
            })
            .collect::<Result<Vec<_>>>()?;

        let mut dofs = Vec::new();
        for (urdf_index, joint) in urdf.spec.joints.iter().enumerate() {
            if !joint.is_dof() {
                continue;
            }
            let bound = robot
                .joints
                .iter()
                .find(|j| {
                    j.urdf_joint_index == urdf_index
                        || j.merged_urdf_joint_indices.contains(&urdf_index)
                })
                .ok_or_else(|| physics_error(format!("joint '{}' was not built", joint.name)))?;
            let axis_index = match joint.kind {
                actaim_objects::JointKind::Prismatic => 0,
                _ => 3,
            };
            dofs.push(DofBinding {
                robot_link: bound.link2,
                axis_index,
            });
        }
        let has_colliders = robot.links.iter().any(|l| !l.colliders.is_empty());
        if !has_colliders {
            return Err(physics_error("no collision shapes".into()));
        }
        Ok(Self {
            spec: urdf.spec.clone(),
            robot,
            dofs,
            link_of_robot_link,
        })
    }

    /// Number of degrees of freedom.
    pub fn dof_count(&self) -> usize {
        self.dofs.len()
    }
}

/// rapier3d-urdf silently drops a mesh it cannot read, which would leave a
/// part out of the physics and the pictures: read every mesh first and name
/// the one that fails.
fn check_meshes(urdf: &UrdfObject) -> Result<()> {
    for link in &urdf.robot.links {
        for c in &link.collision {
            let urdf_rs::Geometry::Mesh { filename, scale } = &c.geometry else {
                continue;
            };
            let path = urdf.mesh_dir.join(filename);
            let scale = scale.as_ref().map_or(glam::Vec3::ONE, |s| {
                glam::Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32)
            });
            let fail = |message: String| {
                Error::Object(actaim_objects::Error::Urdf {
                    path: path.clone(),
                    element: format!("link '{}'", link.name),
                    message,
                })
            };
            let shapes = rapier3d_meshloader::load_from_path(&path, &MeshConverter::TriMesh, scale)
                .map_err(|e| fail(format!("mesh cannot be read: {e}")))?;
            if shapes.is_empty() {
                return Err(fail("mesh has no triangles".into()));
            }
            if let Some(Err(e)) = shapes.into_iter().find(|s| s.is_err()) {
                return Err(fail(format!("mesh is broken: {e}")));
            }
        }
    }
    Ok(())
}
