//! ObjectSpec -> URDF. Every shape is written both as `<collision>` (what the
//! simulator loads) and `<visual>` (what viewers show); joint damping and
//! friction go to `<dynamics>`.

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::error::{Error, Result};
use crate::spec::{Geometry, JointKind, LinkSpec, ObjectSpec, Origin};

/// The URDF model of a spec.
pub fn to_robot(spec: &ObjectSpec) -> urdf_rs::Robot {
    urdf_rs::Robot {
        name: spec.name.clone(),
        links: spec.links.iter().map(link_to_urdf).collect(),
        joints: spec
            .joints
            .iter()
            .map(|j| urdf_rs::Joint {
                name: j.name.clone(),
                joint_type: match j.kind {
                    JointKind::Revolute => urdf_rs::JointType::Revolute,
                    JointKind::Prismatic => urdf_rs::JointType::Prismatic,
                    JointKind::Fixed => urdf_rs::JointType::Fixed,
                },
                origin: pose_to_urdf(&j.origin),
                parent: urdf_rs::LinkName {
                    link: j.parent.clone(),
                },
                child: urdf_rs::LinkName {
                    link: j.child.clone(),
                },
                axis: urdf_rs::Axis {
                    xyz: vec_to_urdf(j.axis),
                },
                limit: urdf_rs::JointLimit {
                    lower: f64::from(j.lower),
                    upper: f64::from(j.upper),
                    effort: 1000.0,
                    velocity: 10.0,
                },
                calibration: None,
                dynamics: Some(urdf_rs::Dynamics {
                    damping: f64::from(j.damping),
                    friction: f64::from(j.friction),
                }),
                mimic: None,
                safety_controller: None,
            })
            .collect(),
        materials: Vec::new(),
    }
}

/// The URDF text of a spec.
pub fn to_urdf_string(spec: &ObjectSpec) -> Result<String> {
    urdf_rs::write_to_string(&to_robot(spec)).map_err(|e| Error::Urdf {
        path: PathBuf::from(format!("<{}>", spec.name)),
        element: "robot".into(),
        message: e.to_string(),
    })
}

/// Writes `DIR/<name>/mobility.urdf` (PartNet-Mobility's layout) and returns
/// its path.
pub fn export_urdf(spec: &ObjectSpec, dir: &Path) -> Result<PathBuf> {
    let folder = dir.join(&spec.name);
    std::fs::create_dir_all(&folder).map_err(|cause| Error::Io {
        path: folder.clone(),
        cause,
    })?;
    let path = folder.join("mobility.urdf");
    let text = to_urdf_string(spec)?;
    std::fs::write(&path, text).map_err(|cause| Error::Io {
        path: path.clone(),
        cause,
    })?;
    Ok(path)
}

fn link_to_urdf(link: &LinkSpec) -> urdf_rs::Link {
    let (min, max) = link_bounds(link);
    let size = (max - min).max(Vec3::splat(1e-3));
    let m = f64::from(link.mass_kg);
    let (sx, sy, sz) = (f64::from(size.x), f64::from(size.y), f64::from(size.z));
    // Inertia of the solid box that bounds the link: a fair stand-in for
    // boards and handles, and what the loader needs for a stable simulation.
    let inertia = urdf_rs::Inertia {
        ixx: m * (sy * sy + sz * sz) / 12.0,
        iyy: m * (sx * sx + sz * sz) / 12.0,
        izz: m * (sx * sx + sy * sy) / 12.0,
        ixy: 0.0,
        ixz: 0.0,
        iyz: 0.0,
    };
    urdf_rs::Link {
        name: link.name.clone(),
        inertial: urdf_rs::Inertial {
            origin: pose_to_urdf(&Origin::at((min + max) * 0.5)),
            mass: urdf_rs::Mass { value: m },
            inertia,
        },
        visual: link
            .shapes
            .iter()
            .map(|s| urdf_rs::Visual {
                name: Some(s.name.clone()),
                origin: pose_to_urdf(&s.origin),
                geometry: geometry_to_urdf(&s.geometry),
                material: None,
            })
            .collect(),
        collision: link
            .shapes
            .iter()
            .map(|s| urdf_rs::Collision {
                name: Some(s.name.clone()),
                origin: pose_to_urdf(&s.origin),
                geometry: geometry_to_urdf(&s.geometry),
            })
            .collect(),
    }
}

/// Axis-aligned bounds of a link's shapes in the link frame.
pub fn link_bounds(link: &LinkSpec) -> (Vec3, Vec3) {
    link.shapes
        .iter()
        .map(|s| s.bounds())
        .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
        .unwrap_or((Vec3::ZERO, Vec3::ZERO))
}

fn geometry_to_urdf(g: &Geometry) -> urdf_rs::Geometry {
    match g {
        Geometry::Box { size } => urdf_rs::Geometry::Box {
            size: vec_to_urdf(*size),
        },
        Geometry::Cylinder { radius, length } => urdf_rs::Geometry::Cylinder {
            radius: f64::from(*radius),
            length: f64::from(*length),
        },
        Geometry::Sphere { radius } => urdf_rs::Geometry::Sphere {
            radius: f64::from(*radius),
        },
        Geometry::Mesh { filename, scale } => urdf_rs::Geometry::Mesh {
            filename: filename.clone(),
            scale: Some(vec_to_urdf(*scale)),
        },
    }
}

fn pose_to_urdf(o: &Origin) -> urdf_rs::Pose {
    urdf_rs::Pose {
        xyz: vec_to_urdf(o.xyz),
        rpy: vec_to_urdf(o.rpy),
    }
}

fn vec_to_urdf(v: Vec3) -> urdf_rs::Vec3 {
    urdf_rs::Vec3([f64::from(v.x), f64::from(v.y), f64::from(v.z)])
}
