//! An object ready to be instantiated in a physics world: its spec, and the
//! rapier bodies, colliders and joints that rapier3d-urdf built from its URDF.
//! Building them (meshes, convex decomposition) happens once; every episode
//! then clones the ready-made [`UrdfRobot`].

use std::path::Path;

use actaim_objects::folder::FolderSource;
use actaim_objects::library::object;
use actaim_objects::parts::MASS_RANGE_KG;
use actaim_objects::urdf_export::to_robot;
use actaim_objects::urdf_import::{DEFAULT_DENSITY_KG_PER_M3, UrdfObject, load_urdf_facing};
use actaim_objects::{Category, Front, ObjectSpec, Placement};
use rapier3d::dynamics::MassProperties;
use rapier3d::geometry::{ColliderBuilder, Group, InteractionGroups, InteractionTestMode};
use rapier3d::math::{Pose, Vector};
use rapier3d_urdf::{UrdfCollider, UrdfLoaderOptions, UrdfRobot};

use crate::config::SimConfig;
use crate::convex_cache::ConvexCache;
use crate::error::{Error, Result};
use crate::meshes::{MeshShapes, Placed, mesh_scale};
use crate::scene::Scene;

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
    /// The object as actaim sees it (DoFs, limits, damping, friction; link
    /// masses as simulated).
    pub spec: ObjectSpec,
    /// How an imported object was stood in our convention (`None`: a
    /// library object, in it by construction).
    pub placement: Option<Placement>,
    /// The world pose of the URDF's frame: the turn and shift of
    /// [`actaim_objects::placement`] (identity for library objects).
    pub world_from_urdf: Pose,
    pub(crate) robot: UrdfRobot,
    pub(crate) dofs: Vec<DofBinding>,
    /// Spec link index of each `UrdfRobot` link (for pixel labels).
    pub(crate) link_of_robot_link: Vec<usize>,
    /// What the camera sees of each `UrdfRobot` link, in its frame, when the
    /// URDF has visual meshes (`None`: the colliders are what is seen, as
    /// for the library's primitives).
    pub(crate) visuals: Option<Vec<Vec<Placed>>>,
    /// Whether any collider is a decomposed mesh (see
    /// [`SimConfig::mesh_solver_iterations`]).
    pub(crate) has_mesh_colliders: bool,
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
            placement: None,
        };
        Self::from_urdf(&urdf, config)
    }

    /// The model of a URDF file (e.g. a PartNet-Mobility `mobility.urdf`),
    /// its front chosen by the rule of [`actaim_objects::placement`].
    pub fn from_urdf_file(path: &Path, config: &SimConfig) -> Result<Self> {
        Self::from_urdf_file_facing(path, None, config)
    }

    /// The model of the object a task names: object `id` of `folder`, or,
    /// without a folder, the library's `category` and `instance`.
    pub fn of_object(
        folder: Option<&FolderSource>,
        id: &str,
        category: &str,
        instance: u32,
        config: &SimConfig,
    ) -> Result<Self> {
        match folder {
            Some(source) => Self::from_urdf_file_facing(&source.urdf_of(id)?, source.front, config),
            None => {
                let category: Category = category
                    .parse()
                    .map_err(|e: String| Error::Object(actaim_objects::Error::UnknownObject(e)))?;
                Self::from_spec(&object(category, instance)?, config)
            }
        }
    }

    /// [`Self::from_urdf_file`] with the front given (`None`: by the rule).
    pub fn from_urdf_file_facing(
        path: &Path,
        front: Option<Front>,
        config: &SimConfig,
    ) -> Result<Self> {
        let urdf = load_urdf_facing(path, front)?;
        Self::from_urdf(&urdf, config)
    }

    /// The model of a validated URDF; mesh decompositions come from the
    /// default [`ConvexCache`].
    pub fn from_urdf(urdf: &UrdfObject, config: &SimConfig) -> Result<Self> {
        Self::from_urdf_with_cache(urdf, config, &ConvexCache::default())
    }

    /// [`Self::from_urdf`] with decompositions from `cache`.
    pub fn from_urdf_with_cache(
        urdf: &UrdfObject,
        config: &SimConfig,
        cache: &ConvexCache,
    ) -> Result<Self> {
        let mut shapes = MeshShapes::new(&urdf.mesh_dir, cache);
        shapes.prefetch_collisions(&urdf.robot)?;
        // Collision meshes are decomposed here (cached, and with errors that
        // name the file: rapier3d-urdf silently drops a mesh it cannot
        // read); rapier3d-urdf builds the primitives.
        let mut mesh_colliders: Vec<Vec<Option<Placed>>> = Vec::new();
        let mut stripped = urdf.robot.clone();
        let mut has_mesh_colliders = false;
        for link in &mut stripped.links {
            let mut per_element = Vec::new();
            for c in &link.collision {
                per_element.push(match &c.geometry {
                    urdf_rs::Geometry::Mesh { filename, scale } => Some(shapes.collision(
                        &link.name,
                        filename,
                        mesh_scale(scale.as_ref()),
                        &c.origin,
                    )?),
                    _ => None,
                });
            }
            has_mesh_colliders |= per_element.iter().any(Option::is_some);
            link.collision
                .retain(|c| !matches!(c.geometry, urdf_rs::Geometry::Mesh { .. }));
            mesh_colliders.push(per_element);
        }
        let has_visual_meshes = urdf.robot.links.iter().any(|l| {
            l.visual
                .iter()
                .any(|v| matches!(v.geometry, urdf_rs::Geometry::Mesh { .. }))
        });
        let visuals = if has_visual_meshes {
            let mut all = Vec::new();
            for link in &urdf.robot.links {
                let mut items = Vec::new();
                for v in &link.visual {
                    items.extend(shapes.visual(&link.name, v)?);
                }
                all.push(items);
            }
            Some(all)
        } else {
            None
        };

        let blueprint = ColliderBuilder::default()
            .density(0.0)
            .friction(config.object_friction)
            .collision_groups(InteractionGroups::new(
                OBJECT_GROUP,
                GRIPPER_GROUP,
                InteractionTestMode::And,
            ));
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            enable_joint_collisions: false,
            // rapier3d-urdf drops the rotation of an empty root's fixed
            // joint when it squeezes that root away (PartNet-Mobility's
            // `base`, which stands the object upright): keep every link.
            squeeze_empty_fixed_links: false,
            collider_blueprint: blueprint.clone(),
            ..UrdfLoaderOptions::default()
        };
        let mut robot = UrdfRobot::from_robot(&stripped, options, &urdf.mesh_dir);
        let physics_error = |message: String| Error::Physics {
            object: urdf.spec.name.clone(),
            message,
        };
        // Put the decomposed meshes back among the primitives, in element
        // order (so collider i of a link is its shape i).
        for (i, link) in robot.links.iter_mut().enumerate() {
            if link.urdf_link_index != i {
                return Err(physics_error(format!("link {i} was reordered")));
            }
            let mut made_by_rapier = std::mem::take(&mut link.colliders).into_iter();
            for element in mesh_colliders[i].drain(..) {
                match element {
                    Some((pose, shape)) => {
                        let mut builder = blueprint.clone();
                        builder.shape = shape;
                        link.colliders.push(UrdfCollider {
                            collider: builder.position(pose).build(),
                            visual: None,
                        });
                    }
                    None => link.colliders.extend(made_by_rapier.next()),
                }
            }
            link.colliders.extend(made_by_rapier);
        }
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
        let mut spec = urdf.spec.clone();
        fill_missing_masses(&mut robot, &urdf.robot, &link_of_robot_link, &mut spec);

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
        let mut model = Self {
            spec,
            placement: urdf.placement.clone(),
            world_from_urdf: Pose::IDENTITY,
            robot,
            dofs,
            link_of_robot_link,
            visuals,
            has_mesh_colliders,
        };
        if let Some(placement) = &urdf.placement {
            model.stand(placement.front, config)?;
        }
        Ok(model)
    }

    /// Turns the object so that `front` faces +x, then shifts it so that its
    /// closed state's bounds (what the camera sees) rest on z = 0, centred
    /// in x and y. The scene puts the multibody's root there (see
    /// [`Self::world_from_urdf`]); every link follows by its joints.
    fn stand(&mut self, front: Front, config: &SimConfig) -> Result<()> {
        let turn = Pose::rotation(Vector::Z * front.yaw_to_plus_x());
        self.world_from_urdf = turn;
        // A quarter turn keeps axis-aligned bounds exact.
        let (min, max) = Scene::new(self, 0, config)?.seen_bounds();
        let shift = Vector::new(-0.5 * (min.x + max.x), -0.5 * (min.y + max.y), -min.z);
        self.world_from_urdf = Pose::translation(shift.x, shift.y, shift.z) * turn;
        Ok(())
    }

    /// Number of degrees of freedom.
    pub fn dof_count(&self) -> usize {
        self.dofs.len()
    }
}

/// Gives every moving link whose URDF has no mass (PartNet-Mobility has no
/// `<inertial>`) the mass of its collision volume at
/// [`DEFAULT_DENSITY_KG_PER_M3`], within [`MASS_RANGE_KG`], with the inertia
/// of that volume; records it in the spec.
fn fill_missing_masses(
    robot: &mut UrdfRobot,
    source: &urdf_rs::Robot,
    spec_link: &[usize],
    spec: &mut ObjectSpec,
) {
    let children: std::collections::HashSet<&str> = source
        .joints
        .iter()
        .map(|j| j.child.link.as_str())
        .collect();
    for (i, link) in robot.links.iter_mut().enumerate() {
        let urdf_link = &source.links[link.urdf_link_index];
        let is_root = !children.contains(urdf_link.name.as_str());
        if is_root || urdf_link.inertial.mass.value > 0.0 {
            continue;
        }
        let props_at = |density: f32| {
            link.colliders
                .iter()
                .map(|c| {
                    c.collider
                        .shape()
                        .mass_properties(density)
                        .transform_by(c.collider.position())
                })
                .fold(MassProperties::default(), |a, b| a + b)
        };
        let volume = props_at(1.0).mass();
        let mass = (volume * DEFAULT_DENSITY_KG_PER_M3).clamp(MASS_RANGE_KG.0, MASS_RANGE_KG.1);
        let props = if volume > 0.0 {
            props_at(mass / volume)
        } else {
            // Nothing to weigh: a small point mass keeps the joint alive.
            MassProperties::new(Vector::ZERO, mass, Vector::splat(1e-4 * mass))
        };
        link.body.set_additional_mass_properties(props, false);
        spec.links[spec_link[i]].mass_kg = mass;
    }
}
