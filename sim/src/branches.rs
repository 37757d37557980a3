//! Puts an object's URDF links into a world with one multibody per moving
//! branch of its fixed base, rather than one multibody for the whole object.
//!
//! Why: the base is fixed, so the branches hanging from it (a cabinet's
//! drawers and doors) are dynamically independent: the object's mass matrix
//! is block-diagonal. As one multibody, every branch wakes with the one the
//! gripper touches, and each solver substep builds and factors the mass
//! matrix of all of them. As separate multibodies, each rooted at its own
//! fixed anchor at the base's pose, only the touched branch is awake and its
//! matrix is one block. The equations solved are the same.

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfColliderHandle, UrdfLinkHandle, UrdfMultibodyOptions, UrdfRobot};

/// What [`insert`] put in the world.
pub(crate) struct Inserted {
    /// Each URDF link's body and colliders, in the robot's link order.
    pub links: Vec<UrdfLinkHandle>,
    /// The bodies that root a multibody or stand alone, fixed, with the pose
    /// they have in the URDF's frame: the scene places each in the world.
    pub roots: Vec<(RigidBodyHandle, Pose)>,
}

/// Whether a joint locks every axis (a URDF `fixed` joint).
fn is_fixed(joint: &GenericJoint) -> bool {
    joint.locked_axes == JointAxesMask::LOCKED_FIXED_AXES
}

/// Inserts `robot` (its roots already fixed by the loader) into `world`.
pub(crate) fn insert(
    robot: UrdfRobot,
    world: &mut PhysicsWorld,
    options: UrdfMultibodyOptions,
) -> Inserted {
    let link_count = robot.links.len();
    let urdf_poses: Vec<Pose> = robot.links.iter().map(|l| *l.body.position()).collect();
    let links: Vec<UrdfLinkHandle> = robot
        .links
        .into_iter()
        .map(|link| {
            let body = world.bodies.insert(link.body);
            let colliders = link
                .colliders
                .into_iter()
                .map(|co| UrdfColliderHandle {
                    handle: world.colliders.insert_with_parent(
                        co.collider,
                        body,
                        &mut world.bodies,
                    ),
                    visual: co.visual,
                })
                .collect();
            UrdfLinkHandle { body, colliders }
        })
        .collect();
    // The base: the roots and every link welded to them by fixed joints.
    let mut is_child = vec![false; link_count];
    for j in &robot.joints {
        is_child[j.link2] = true;
    }
    let mut in_base: Vec<bool> = is_child.iter().map(|c| !c).collect();
    loop {
        let mut grew = false;
        for j in &robot.joints {
            if in_base[j.link1] && !in_base[j.link2] && is_fixed(&j.joint) {
                in_base[j.link2] = true;
                grew = true;
            }
        }
        if !grew {
            break;
        }
    }
    let mut roots: Vec<(RigidBodyHandle, Pose)> = (0..link_count)
        .filter(|&i| !is_child[i])
        .map(|i| (links[i].body, urdf_poses[i]))
        .collect();
    let self_contacts = !options.contains(UrdfMultibodyOptions::DISABLE_SELF_CONTACTS);
    for j in robot.joints {
        let mut parent = links[j.link1].body;
        // A moving joint off the base starts a branch of its own, rooted at
        // a collider-less fixed anchor where its base link is.
        if in_base[j.link1] && !in_base[j.link2] {
            let pose = urdf_poses[j.link1];
            parent = world
                .bodies
                .insert(RigidBodyBuilder::fixed().pose(pose).build());
            roots.push((parent, pose));
        }
        if let Some(handle) =
            world
                .multibody_joints
                .insert(parent, links[j.link2].body, j.joint, false)
            && let Some((mb, _)) = world.multibody_joints.get_mut(handle)
        {
            mb.set_self_contacts_enabled(self_contacts);
        }
    }
    Inserted { links, roots }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use actaim_objects::Category;
    use actaim_objects::library::object;

    use crate::config::SimConfig;
    use crate::model::ObjectModel;
    use crate::scene::Scene;

    /// storage_furniture_4's six drawers hang from its fixed body: six
    /// one-DoF multibodies, not one of six DoFs, and every drawer where its
    /// state puts it.
    #[test]
    fn each_branch_of_the_base_is_its_own_multibody() {
        let config = SimConfig::default();
        let spec = object(Category::StorageFurniture, 4).unwrap();
        let model = ObjectModel::from_spec(&spec, &config).unwrap();
        let scene = Scene::new(&model, 1, &config).unwrap();
        let dofs: Vec<usize> = scene
            .world
            .multibody_joints
            .multibodies()
            .map(|mb| mb.ndofs())
            .collect();
        assert_eq!(dofs, vec![1; 6]);
        let fractions = actaim_objects::state::state_fractions(1, 6);
        for (got, want) in scene.fractions().iter().zip(&fractions) {
            assert!((got - want).abs() < 1e-4, "{got} != {want}");
        }
    }
}
