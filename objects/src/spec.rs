//! The serde data model of an articulated object: links made of primitive
//! shapes (or meshes), and the joints between them. It maps one to one onto
//! URDF (see `urdf_export` and `urdf_import`), so a spec can always be written
//! out, inspected and loaded back.
//!
//! Conventions: metres, radians, kilograms; z up; an object's front faces +x
//! (the cameras look at it from +x); `links[0]` is the base, fixed to the world.

use glam::{EulerRot, Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::Category;

/// One articulated object instance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectSpec {
    /// Unique name, e.g. `storage_furniture_3`; the URDF robot name.
    pub name: String,
    /// The category it was generated for (`None` for a user's URDF).
    pub category: Option<Category>,
    /// Instance index within the category.
    pub instance: u32,
    /// Rigid parts; `links[0]` is the fixed base.
    pub links: Vec<LinkSpec>,
    /// Joints; every non-fixed joint is one degree of freedom, in this order.
    pub joints: Vec<JointSpec>,
}

/// A rigid part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkSpec {
    /// Unique link name.
    pub name: String,
    /// Mass of the whole link (the base's mass is irrelevant: it is fixed).
    pub mass_kg: f32,
    /// Collision (and visual) shapes, in the link frame.
    pub shapes: Vec<ShapeSpec>,
}

/// A shape placed in its link's frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeSpec {
    /// What the shape is for, e.g. `panel`, `handle`, `knob`, `frame`. Tests
    /// and evaluation use it (a handle is where a scripted grasp goes); the
    /// training path never sees it.
    pub name: String,
    /// The geometry.
    pub geometry: Geometry,
    /// Pose of the shape in the link frame.
    pub origin: Origin,
}

/// Shape geometry, as URDF knows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Geometry {
    /// A box with full side lengths `size`.
    Box { size: Vec3 },
    /// A cylinder along the local z axis (URDF convention).
    Cylinder { radius: f32, length: f32 },
    /// A sphere.
    Sphere { radius: f32 },
    /// A mesh file (OBJ), relative to the URDF's folder, scaled per axis.
    Mesh { filename: String, scale: Vec3 },
}

/// A pose as URDF writes it: translation and fixed-axis roll-pitch-yaw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Origin {
    /// Translation in metres.
    pub xyz: Vec3,
    /// Roll, pitch, yaw in radians (rotation = Rz(yaw) Ry(pitch) Rx(roll)).
    pub rpy: Vec3,
}

impl Origin {
    /// A pure translation.
    pub fn at(xyz: Vec3) -> Self {
        Self {
            xyz,
            rpy: Vec3::ZERO,
        }
    }

    /// A translation and a roll-pitch-yaw rotation.
    pub fn new(xyz: Vec3, rpy: Vec3) -> Self {
        Self { xyz, rpy }
    }

    /// The rotation as a quaternion.
    pub fn rotation(&self) -> Quat {
        Quat::from_euler(EulerRot::ZYX, self.rpy.z, self.rpy.y, self.rpy.x)
    }
}

/// Joint types the simulator supports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// Rotation about `axis`, within limits (continuous joints are clamped to +-pi).
    Revolute,
    /// Translation along `axis`, within limits.
    Prismatic,
    /// Rigid attachment (no DoF).
    Fixed,
}

/// A joint between two links.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointSpec {
    /// Unique joint name.
    pub name: String,
    /// Type.
    pub kind: JointKind,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Pose of the child (joint) frame in the parent frame at q = 0.
    pub origin: Origin,
    /// Unit axis in the joint frame.
    pub axis: Vec3,
    /// Lower limit (rad or m). By convention the "closed" or rest state.
    pub lower: f32,
    /// Upper limit (rad or m).
    pub upper: f32,
    /// Viscous damping (N s/m or N m s/rad).
    pub damping: f32,
    /// Coulomb friction (N or N m).
    pub friction: f32,
}

impl ShapeSpec {
    /// Axis-aligned bounds `(min, max)` in the link frame (exact for boxes
    /// at any rotation; meshes, whose vertices are not loaded here, count as
    /// their origin).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let half = match self.geometry {
            Geometry::Box { size } => size * 0.5,
            Geometry::Cylinder { radius, length } => Vec3::new(radius, radius, 0.5 * length),
            Geometry::Sphere { radius } => Vec3::splat(radius),
            Geometry::Mesh { .. } => Vec3::ZERO,
        };
        let m = glam::Mat3::from_quat(self.origin.rotation());
        // Extent of the rotated box: |R| * half.
        let ext = m.x_axis.abs() * half.x + m.y_axis.abs() * half.y + m.z_axis.abs() * half.z;
        (self.origin.xyz - ext, self.origin.xyz + ext)
    }
}

impl JointSpec {
    /// Whether this joint is a degree of freedom.
    pub fn is_dof(&self) -> bool {
        self.kind != JointKind::Fixed
    }

    /// Width of the joint range.
    pub fn range(&self) -> f32 {
        self.upper - self.lower
    }
}

impl ObjectSpec {
    /// The degrees of freedom (non-fixed joints), in order.
    pub fn dofs(&self) -> impl Iterator<Item = &JointSpec> {
        self.joints.iter().filter(|j| j.is_dof())
    }

    /// Number of degrees of freedom.
    pub fn dof_count(&self) -> usize {
        self.dofs().count()
    }

    /// A link by name.
    pub fn link(&self, name: &str) -> Option<&LinkSpec> {
        self.links.iter().find(|l| l.name == name)
    }
}
