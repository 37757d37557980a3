//! URDF -> validated model. Reads a user's URDF (e.g. a PartNet-Mobility
//! folder: `mobility.urdf` plus OBJ meshes) or one of ours, checks everything
//! the simulator relies on, and returns both the cleaned `urdf_rs::Robot`
//! (what rapier3d-urdf loads) and the equivalent [`ObjectSpec`] (what the rest
//! of actaim reads: DoFs, limits, damping, friction).
//!
//! Clean-ups, each one deliberate:
//! - a continuous joint becomes revolute within +-pi (the public ActAIM code
//!   clamps infinite limits the same way);
//! - a joint without `<dynamics>` gets [`DEFAULT_DAMPING`] and
//!   [`DEFAULT_FRICTION`] (rapier3d-urdf ignores `<dynamics>`: the simulator
//!   applies these itself);
//! - a `<limit>` without `velocity` or `effort` (PartNet-Mobility writes
//!   only `lower` and `upper`) gets 0 for them: actaim never reads them, and
//!   urdf-rs would otherwise refuse the file;
//! - a moving link without `<inertial>` keeps mass 0 here; the simulator
//!   gives it the mass of its collision volume at
//!   [`DEFAULT_DENSITY_KG_PER_M3`] (objects are plain data: volumes of
//!   meshes need the meshes' convex decomposition, which lives there);
//! - a collision shape without a name takes the name of the visual that uses
//!   the same mesh, less PartNet-Mobility's `-N` suffix (`handle-32` ->
//!   `handle`): tests and scripted searches look for handles by name.

use std::collections::{HashMap, HashSet};
use std::f32::consts::PI;
use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::Category;
use crate::error::{Error, Result};
use crate::placement::{Front, Placement, placement_of};
use crate::spec::{Geometry, JointKind, JointSpec, LinkSpec, ObjectSpec, Origin, ShapeSpec};

/// Damping given to joints whose URDF has no `<dynamics>`.
pub const DEFAULT_DAMPING: f32 = 2.0;
/// Friction given to joints whose URDF has no `<dynamics>`.
pub const DEFAULT_FRICTION: f32 = 0.2;
/// Density that gives a moving link without `<inertial>` its mass (from its
/// collision volume, in the simulator): wood, like the library's panels.
pub const DEFAULT_DENSITY_KG_PER_M3: f32 = crate::parts::WOOD_KG_PER_M3;

/// A URDF that passed validation.
#[derive(Clone, Debug)]
pub struct UrdfObject {
    /// The object as actaim sees it.
    pub spec: ObjectSpec,
    /// The cleaned URDF model, for rapier3d-urdf.
    pub robot: urdf_rs::Robot,
    /// Where mesh file names are resolved.
    pub mesh_dir: PathBuf,
    /// How to stand it in our convention; `None` when it is in it already
    /// (a library object's spec).
    pub placement: Option<Placement>,
}

/// Reads and validates a URDF file; meshes resolve relative to its folder.
/// Its front is chosen by the rule of [`crate::placement`].
pub fn load_urdf(path: &Path) -> Result<UrdfObject> {
    load_urdf_facing(path, None)
}

/// [`load_urdf`], with the front given (`None`: by the rule).
pub fn load_urdf_facing(path: &Path, front: Option<Front>) -> Result<UrdfObject> {
    let xml = std::fs::read_to_string(path).map_err(|cause| Error::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    let mesh_dir = path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    let mut urdf = parse_urdf(&xml, path, &mesh_dir)?;
    if let Some(front) = front {
        urdf.placement = Some(placement_of(&urdf.robot, Some(front)));
    }
    Ok(urdf)
}

/// Validates URDF text. `path` only names the source in errors.
pub fn parse_urdf(xml: &str, path: &Path, mesh_dir: &Path) -> Result<UrdfObject> {
    let err = |element: String, message: String| Error::Urdf {
        path: path.to_path_buf(),
        element,
        message,
    };
    check_joint_types(xml).map_err(|(e, m)| err(e, m))?;
    let xml = fill_limit_attributes(xml);
    let mut robot = urdf_rs::read_from_string(&xml)
        .map_err(|e| err("robot".into(), format!("malformed URDF: {e}")))?;
    if robot.links.is_empty() {
        return Err(err("robot".into(), "no <link> elements".into()));
    }
    let root = check_tree(&robot).map_err(|(e, m)| err(e, m))?;
    let placement = placement_of(&robot, None);
    // Root first: rapier3d-urdf and our spec both want the base at index 0.
    let root_index = robot.links.iter().position(|l| l.name == root).unwrap_or(0);
    let root_link = robot.links.remove(root_index);
    robot.links.insert(0, root_link);

    for joint in &mut robot.joints {
        clean_joint(joint).map_err(|m| err(format!("joint '{}'", joint.name), m))?;
    }
    for link in &mut robot.links {
        clean_link(link, mesh_dir).map_err(|m| err(format!("link '{}'", link.name), m))?;
    }
    name_collisions_after_visuals(&mut robot);
    let spec = robot_to_spec(&robot);
    Ok(UrdfObject {
        spec,
        robot,
        mesh_dir: mesh_dir.to_path_buf(),
        placement: Some(placement),
    })
}

/// `<limit lower=".." upper=".."/>` with ` velocity="0"` and ` effort="0"`
/// added where missing (urdf-rs requires `velocity`; PartNet-Mobility never
/// writes it). Only `<limit` tags change; the rest is kept byte for byte.
fn fill_limit_attributes(xml: &str) -> String {
    let mut out = String::with_capacity(xml.len() + 64);
    let mut rest = xml;
    while let Some(start) = rest.find("<limit") {
        let after = &rest[start + "<limit".len()..];
        let is_tag = after.starts_with(|c: char| c.is_whitespace() || c == '/' || c == '>');
        let Some(end) = after.find('>').filter(|_| is_tag) else {
            out.push_str(&rest[..start + "<limit".len()]);
            rest = after;
            continue;
        };
        let tag = &after[..end];
        let (body, close) = match tag.strip_suffix('/') {
            Some(body) => (body, "/"),
            None => (tag, ""),
        };
        out.push_str(&rest[..start]);
        out.push_str("<limit");
        out.push_str(body);
        for key in ["velocity", "effort"] {
            if attribute(&format!(" {tag}"), key).is_none() {
                out.push_str(&format!(" {key}=\"0\""));
            }
        }
        out.push_str(close);
        rest = &after[end..];
    }
    out.push_str(rest);
    out
}

/// Gives each unnamed collision the name of the visual with the same mesh
/// (see the module doc), so that a part's role (`handle`) survives.
fn name_collisions_after_visuals(robot: &mut urdf_rs::Robot) {
    for link in &mut robot.links {
        for c in link.collision.iter_mut().filter(|c| c.name.is_none()) {
            let urdf_rs::Geometry::Mesh { filename, .. } = &c.geometry else {
                continue;
            };
            let named = link.visual.iter().find(|v| {
                matches!(&v.geometry, urdf_rs::Geometry::Mesh { filename: f, .. } if f == filename)
            });
            if let Some(name) = named.and_then(|v| v.name.as_deref()) {
                let stem = match name.rsplit_once('-') {
                    Some((stem, n)) if !stem.is_empty() && n.parse::<u32>().is_ok() => stem,
                    _ => name,
                };
                c.name = Some(stem.to_string());
            }
        }
    }
}

/// urdf-rs rejects an unknown joint type with a serde message that does not
/// say which joint; find it first so the error can name it.
fn check_joint_types(xml: &str) -> std::result::Result<(), (String, String)> {
    const KNOWN: [&str; 7] = [
        "revolute",
        "continuous",
        "prismatic",
        "fixed",
        "floating",
        "planar",
        "spherical",
    ];
    for chunk in strip_comments(xml).split("<joint").skip(1) {
        // `<joint>` inside `<transmission>` names a joint and has no type:
        // only typed tags are joint definitions.
        let tag = chunk.split('>').next().unwrap_or("");
        let name = attribute(tag, "name").unwrap_or("?");
        if let Some(t) = attribute(tag, "type")
            && !KNOWN.contains(&t)
        {
            return Err((
                format!("joint '{name}'"),
                format!(
                    "unknown joint type '{t}' (supported: revolute, continuous, prismatic, fixed)"
                ),
            ));
        }
    }
    Ok(())
}

/// The XML without `<!-- ... -->` comments.
fn strip_comments(xml: &str) -> String {
    let mut out = String::with_capacity(xml.len());
    let mut rest = xml;
    while let Some(start) = rest.find("<!--") {
        out.push_str(&rest[..start]);
        rest = rest[start..]
            .find("-->")
            .map_or("", |end| &rest[start + end + 3..]);
    }
    out.push_str(rest);
    out
}

fn attribute<'a>(tag: &'a str, key: &str) -> Option<&'a str> {
    for quote in ['"', '\''] {
        let needle = format!(" {key}={quote}");
        if let Some(start) = tag.find(&needle) {
            let rest = &tag[start + needle.len()..];
            return rest.split(quote).next();
        }
    }
    None
}

/// Checks that links and joints form one tree and returns its root.
fn check_tree(robot: &urdf_rs::Robot) -> std::result::Result<String, (String, String)> {
    let mut links = HashSet::new();
    for link in &robot.links {
        if !links.insert(link.name.as_str()) {
            return Err((
                format!("link '{}'", link.name),
                "duplicate link name".into(),
            ));
        }
    }
    let mut joints = HashSet::new();
    let mut parent_of: HashMap<&str, &str> = HashMap::new();
    for joint in &robot.joints {
        let element = format!("joint '{}'", joint.name);
        if !joints.insert(joint.name.as_str()) {
            return Err((element, "duplicate joint name".into()));
        }
        for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !links.contains(link.as_str()) {
                return Err((element, format!("{role} link '{link}' does not exist")));
            }
        }
        if parent_of
            .insert(joint.child.link.as_str(), joint.parent.link.as_str())
            .is_some()
        {
            return Err((
                element,
                format!("link '{}' has two parents", joint.child.link),
            ));
        }
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent_of.contains_key(l))
        .collect();
    let [root] = roots.as_slice() else {
        let message = if roots.is_empty() {
            "every link has a parent: the joints form a cycle".to_string()
        } else {
            format!(
                "expected one root link, found {}: {}",
                roots.len(),
                roots.join(", ")
            )
        };
        return Err(("robot".into(), message));
    };
    // Walking up from every link must reach the root (no cycles). In file
    // order, so that the error always names the same link.
    for start in robot.links.iter().map(|l| l.name.as_str()) {
        let mut at = start;
        for _ in 0..=links.len() {
            match parent_of.get(at) {
                Some(p) => at = p,
                None => break,
            }
        }
        if at != *root {
            return Err((format!("link '{start}'"), "is part of a joint cycle".into()));
        }
    }
    Ok((*root).to_string())
}

fn finite(v: &urdf_rs::Vec3) -> bool {
    v.0.iter().all(|x| x.is_finite())
}

fn clean_joint(joint: &mut urdf_rs::Joint) -> std::result::Result<(), String> {
    use urdf_rs::JointType as T;
    match joint.joint_type {
        T::Floating | T::Planar | T::Spherical => {
            return Err(format!(
                "joint type {:?} is not supported (supported: revolute, continuous, prismatic, fixed)",
                joint.joint_type
            )
            .to_lowercase());
        }
        T::Continuous => {
            joint.joint_type = T::Revolute;
            joint.limit.lower = -f64::from(PI);
            joint.limit.upper = f64::from(PI);
        }
        T::Revolute => {
            if joint.limit.lower.is_nan() || joint.limit.upper.is_nan() {
                return Err("limits must be numbers, got NaN".into());
            }
            // URDF 1.2: an omitted limit is infinite; clamp like continuous.
            joint.limit.lower = joint.limit.lower.max(-f64::from(PI));
            joint.limit.upper = joint.limit.upper.min(f64::from(PI));
        }
        T::Prismatic | T::Fixed => {}
    }
    if !finite(&joint.origin.xyz) || !finite(&joint.origin.rpy) {
        return Err("origin is not finite".into());
    }
    if joint.joint_type != T::Fixed {
        let axis = &joint.axis.xyz.0;
        let norm = axis.iter().map(|a| a * a).sum::<f64>().sqrt();
        if !norm.is_finite() || norm < 1e-9 {
            return Err("axis must be a non-zero finite vector".into());
        }
        joint.axis.xyz.0 = axis.map(|a| a / norm);
        let (lo, hi) = (joint.limit.lower, joint.limit.upper);
        if !lo.is_finite() || !hi.is_finite() {
            return Err(format!("limits must be finite, got lower={lo} upper={hi}"));
        }
        if lo >= hi {
            return Err(format!("lower limit {lo} is not below upper limit {hi}"));
        }
        if joint.dynamics.is_none() {
            joint.dynamics = Some(urdf_rs::Dynamics {
                damping: f64::from(DEFAULT_DAMPING),
                friction: f64::from(DEFAULT_FRICTION),
            });
        }
    }
    Ok(())
}

fn clean_link(link: &mut urdf_rs::Link, mesh_dir: &Path) -> std::result::Result<(), String> {
    let collisions = link
        .collision
        .iter_mut()
        .map(|c| ("collision", &c.name, &c.origin, &mut c.geometry));
    let visuals = link
        .visual
        .iter_mut()
        .map(|v| ("visual", &v.name, &v.origin, &mut v.geometry));
    for (i, (kind, name, origin, geometry)) in collisions.chain(visuals).enumerate() {
        let what = name.clone().unwrap_or_else(|| format!("{kind} #{i}"));
        if !finite(&origin.xyz) || !finite(&origin.rpy) {
            return Err(format!("{what}: origin is not finite"));
        }
        check_geometry(geometry, mesh_dir).map_err(|m| format!("{what}: {m}"))?;
    }
    // A root's mass never matters (it is fixed); a moving link's 0 is
    // filled in by the simulator (see the module doc).
    let mass = link.inertial.mass.value;
    if !mass.is_finite() || mass < 0.0 {
        return Err(format!("mass {mass} is not a finite non-negative number"));
    }
    Ok(())
}

/// Where a mesh file name points: relative to the URDF's folder, or for
/// `package://PKG/rest` the folder's `rest` (a PartNet-Mobility or exported
/// ROS folder is its own package), else `rest` beside the folder; `file://`
/// is a plain path.
pub fn resolve_mesh(mesh_dir: &Path, filename: &str) -> PathBuf {
    if let Some(path) = filename.strip_prefix("file://") {
        return PathBuf::from(path);
    }
    if let Some(rest) = filename.strip_prefix("package://") {
        let inside = rest.split_once('/').map_or(rest, |(_, r)| r);
        let candidates = [
            mesh_dir.join(inside),
            mesh_dir.join(rest),
            mesh_dir.parent().unwrap_or(mesh_dir).join(rest),
        ];
        let found = candidates.iter().find(|p| p.is_file());
        return found.unwrap_or(&candidates[0]).clone();
    }
    mesh_dir.join(filename)
}

/// Checks a geometry; a mesh's file name is rewritten to the resolved path
/// (see [`resolve_mesh`]) so that every later reader finds the same file.
fn check_geometry(g: &mut urdf_rs::Geometry, mesh_dir: &Path) -> std::result::Result<(), String> {
    let positive = |x: f64| x.is_finite() && x > 0.0;
    match g {
        urdf_rs::Geometry::Box { size } if size.0.iter().all(|&s| positive(s)) => Ok(()),
        urdf_rs::Geometry::Box { size } => Err(format!("box size {:?} must be positive", size.0)),
        urdf_rs::Geometry::Cylinder { radius, length }
            if positive(*radius) && positive(*length) =>
        {
            Ok(())
        }
        urdf_rs::Geometry::Sphere { radius } if positive(*radius) => Ok(()),
        urdf_rs::Geometry::Capsule { .. } => Err("capsule geometry is not supported".into()),
        urdf_rs::Geometry::Mesh { filename, .. } => {
            let lower = filename.to_lowercase();
            if !lower.ends_with(".obj") {
                return Err(format!("mesh '{filename}': only OBJ meshes are supported"));
            }
            let full = resolve_mesh(mesh_dir, filename);
            if !full.is_file() {
                return Err(format!("mesh file '{}' not found", full.display()));
            }
            if filename.contains("://") {
                *filename = full.to_string_lossy().into_owned();
            }
            Ok(())
        }
        other => Err(format!("degenerate geometry {other:?}")),
    }
}

fn robot_to_spec(robot: &urdf_rs::Robot) -> ObjectSpec {
    let (category, instance) = parse_name(&robot.name);
    ObjectSpec {
        name: robot.name.clone(),
        category,
        instance,
        links: robot
            .links
            .iter()
            .map(|l| LinkSpec {
                name: l.name.clone(),
                mass_kg: l.inertial.mass.value as f32,
                shapes: l
                    .collision
                    .iter()
                    .enumerate()
                    .map(|(i, c)| ShapeSpec {
                        name: c.name.clone().unwrap_or_else(|| format!("collision_{i}")),
                        geometry: geometry_from_urdf(&c.geometry),
                        origin: origin_from_urdf(&c.origin),
                    })
                    .collect(),
            })
            .collect(),
        joints: robot
            .joints
            .iter()
            .map(|j| {
                let dynamics = j.dynamics.clone().unwrap_or_default();
                JointSpec {
                    name: j.name.clone(),
                    kind: match j.joint_type {
                        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                        urdf_rs::JointType::Fixed => JointKind::Fixed,
                        _ => JointKind::Revolute,
                    },
                    parent: j.parent.link.clone(),
                    child: j.child.link.clone(),
                    origin: origin_from_urdf(&j.origin),
                    axis: vec_from_urdf(&j.axis.xyz),
                    lower: j.limit.lower as f32,
                    upper: j.limit.upper as f32,
                    damping: dynamics.damping as f32,
                    friction: dynamics.friction as f32,
                }
            })
            .collect(),
    }
}

/// `storage_furniture_3` -> (StorageFurniture, 3); anything else -> (None, 0).
fn parse_name(name: &str) -> (Option<Category>, u32) {
    if let Some((cat, inst)) = name.rsplit_once('_')
        && let (Ok(c), Ok(i)) = (cat.parse::<Category>(), inst.parse::<u32>())
    {
        return (Some(c), i);
    }
    (None, 0)
}

fn geometry_from_urdf(g: &urdf_rs::Geometry) -> Geometry {
    match g {
        urdf_rs::Geometry::Box { size } => Geometry::Box {
            size: vec_from_urdf(size),
        },
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
            radius: *radius as f32,
            length: *length as f32,
        },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere {
            radius: *radius as f32,
        },
        urdf_rs::Geometry::Mesh { filename, scale } => Geometry::Mesh {
            filename: filename.clone(),
            scale: scale.as_ref().map_or(Vec3::ONE, vec_from_urdf),
        },
        // Rejected by validation before we get here.
        urdf_rs::Geometry::Capsule { radius, length } => Geometry::Cylinder {
            radius: *radius as f32,
            length: *length as f32,
        },
    }
}

fn origin_from_urdf(p: &urdf_rs::Pose) -> Origin {
    Origin::new(vec_from_urdf(&p.xyz), vec_from_urdf(&p.rpy))
}

fn vec_from_urdf(v: &urdf_rs::Vec3) -> Vec3 {
    Vec3::new(v.0[0] as f32, v.0[1] as f32, v.0[2] as f32)
}
