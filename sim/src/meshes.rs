//! The shapes of an imported object's URDF elements: what it collides with
//! and what the camera sees, built once per object.
//!
//! - **Collision**: a `<collision>` mesh becomes one compound of the convex
//!   hulls of its V-HACD decomposition (one collider per element, as rapier
//!   builds primitives), read from the [`ConvexCache`] when it was seen
//!   before. Primitives stay with rapier3d-urdf.
//! - **Visual**: every `<visual>` becomes what the camera renders: a mesh is
//!   its own triangles in a [`TriMesh`](parry3d::shape::TriMesh) (with its
//!   BVH), so cavities stay open (an open drawer is hollow in the depth
//!   image, where its convex hulls would be solid); primitives are built as
//!   rapier3d-urdf builds their colliders.
//!
//! Each OBJ file is read once however many elements name it (PartNet-Mobility
//! names every mesh twice, as visual and as collision). A mesh that cannot be
//! read, has no triangles or encloses no volume is an error naming the file
//! and the link.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use actaim_objects::urdf_import::resolve_mesh;
use parry3d::math::{Pose, Vector};
use parry3d::shape::SharedShape;

use rayon::prelude::*;

use crate::convex_cache::{ConvexCache, Hull};
use crate::error::{Error, Result};

/// A shape placed in its link's frame.
pub type Placed = (Pose, SharedShape);

/// Sub-meshes (OBJ groups and objects) of one file, scaled.
type SubMeshes = Vec<(Vec<Vector>, Vec<[u32; 3]>)>;

/// An OBJ file read once: its sub-meshes and its bytes (the cache key).
struct ObjFile {
    bytes: Vec<u8>,
    meshes: SubMeshes,
}

/// A mesh file and the scale it is used at.
type FileKey = (PathBuf, [u32; 3]);

/// A file read and decomposed: its hulls per sub-mesh.
type Decomposed = (FileKey, ObjFile, Vec<Vec<Hull>>);

/// Reads each mesh file once and builds the shapes of URDF elements.
pub(crate) struct MeshShapes<'a> {
    mesh_dir: &'a Path,
    cache: &'a ConvexCache,
    files: HashMap<FileKey, ObjFile>,
    hulls: HashMap<FileKey, Vec<Vec<Hull>>>,
}

impl<'a> MeshShapes<'a> {
    pub(crate) fn new(mesh_dir: &'a Path, cache: &'a ConvexCache) -> Self {
        Self {
            mesh_dir,
            cache,
            files: HashMap::new(),
            hulls: HashMap::new(),
        }
    }

    /// Reads and decomposes every collision mesh of `robot` at once, one
    /// file per core (decomposing is what a first load spends its time on).
    pub(crate) fn prefetch_collisions(&mut self, robot: &urdf_rs::Robot) -> Result<()> {
        let mut wanted: Vec<(String, FileKey, [f32; 3])> = Vec::new();
        for link in &robot.links {
            for c in &link.collision {
                if let urdf_rs::Geometry::Mesh { filename, scale } = &c.geometry {
                    let scale = mesh_scale(scale.as_ref());
                    let key = (
                        resolve_mesh(self.mesh_dir, filename),
                        scale.map(f32::to_bits),
                    );
                    if !wanted.iter().any(|(_, k, _)| *k == key) {
                        wanted.push((link.name.clone(), key, scale));
                    }
                }
            }
        }
        let cache = self.cache;
        let done: Vec<Result<Decomposed>> = wanted
            .into_par_iter()
            .map(|(link, key, scale)| {
                let file = read_obj(&key.0, scale).map_err(|m| mesh_error(&key.0, &link, &m))?;
                let hulls = cache.hulls(&file.bytes, scale, &file.meshes);
                Ok((key, file, hulls))
            })
            .collect();
        for d in done {
            let (key, file, hulls) = d?;
            self.hulls.insert(key.clone(), hulls);
            self.files.insert(key, file);
        }
        Ok(())
    }

    /// The collision shape of a `<collision>` mesh, in the link frame.
    pub(crate) fn collision(
        &mut self,
        link: &str,
        filename: &str,
        scale: [f32; 3],
        origin: &urdf_rs::Pose,
    ) -> Result<Placed> {
        let cache = self.cache;
        let key = (
            resolve_mesh(self.mesh_dir, filename),
            scale.map(f32::to_bits),
        );
        let known = self.hulls.get(&key).cloned();
        let (path, file) = self.file(link, filename, scale)?;
        let hulls = known.unwrap_or_else(|| cache.hulls(&file.bytes, scale, &file.meshes));
        let parts: Vec<Placed> = hulls
            .into_iter()
            .flatten()
            .filter_map(|(v, t)| SharedShape::convex_mesh(v, &t))
            .map(|s| (Pose::IDENTITY, s))
            .collect();
        let volume: f32 = parts
            .iter()
            .map(|(_, s)| s.mass_properties(1.0).mass())
            .sum();
        if parts.is_empty() || volume.is_nan() || volume <= 0.0 {
            return Err(mesh_error(
                &path,
                link,
                "degenerate mesh: no triangle has an area (nothing to collide with)",
            ));
        }
        Ok((urdf_pose(origin), SharedShape::compound(parts)))
    }

    /// What the camera sees of a `<visual>`, in the link frame: one item per
    /// sub-mesh, or one primitive.
    pub(crate) fn visual(&mut self, link: &str, visual: &urdf_rs::Visual) -> Result<Vec<Placed>> {
        let origin = urdf_pose(&visual.origin);
        let g = |x: f64| x as f32;
        Ok(match &visual.geometry {
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let (path, file) = self.file(link, filename, mesh_scale(scale.as_ref()))?;
                let mut out = Vec::new();
                for (v, t) in &file.meshes {
                    let mesh = SharedShape::trimesh(v.clone(), t.clone())
                        .map_err(|e| mesh_error(&path, link, &format!("mesh is broken: {e}")))?;
                    out.push((origin, mesh));
                }
                out
            }
            urdf_rs::Geometry::Box { size } => vec![(
                origin,
                SharedShape::cuboid(g(size[0]) / 2.0, g(size[1]) / 2.0, g(size[2]) / 2.0),
            )],
            // rapier's cylinders are y-up; URDF's are z-up (as rapier3d-urdf).
            urdf_rs::Geometry::Cylinder { radius, length } => vec![(
                origin * Pose::rotation(Vector::X * std::f32::consts::FRAC_PI_2),
                SharedShape::cylinder(g(*length) / 2.0, g(*radius)),
            )],
            urdf_rs::Geometry::Capsule { radius, length } => {
                vec![(origin, SharedShape::capsule_z(g(*length) / 2.0, g(*radius)))]
            }
            urdf_rs::Geometry::Sphere { radius } => vec![(origin, SharedShape::ball(g(*radius)))],
        })
    }

    /// The file behind a mesh element, read on first use.
    fn file(&mut self, link: &str, filename: &str, scale: [f32; 3]) -> Result<(PathBuf, &ObjFile)> {
        let path = resolve_mesh(self.mesh_dir, filename);
        let key = (path.clone(), scale.map(f32::to_bits));
        if !self.files.contains_key(&key) {
            let file = read_obj(&path, scale).map_err(|m| mesh_error(&path, link, &m))?;
            self.files.insert(key.clone(), file);
        }
        Ok((path, &self.files[&key]))
    }
}

/// A URDF mesh scale (1 where absent).
pub(crate) fn mesh_scale(scale: Option<&urdf_rs::Vec3>) -> [f32; 3] {
    scale.map_or([1.0; 3], |s| [s[0] as f32, s[1] as f32, s[2] as f32])
}

fn read_obj(path: &Path, scale: [f32; 3]) -> std::result::Result<ObjFile, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("mesh cannot be read: {e}"))?;
    let scene = rapier3d_meshloader::mesh_loader::Loader::default()
        .load_obj_from_slice(&bytes, path)
        .map_err(|e| format!("mesh cannot be parsed: {e}"))?;
    let mut meshes = Vec::new();
    for m in scene.meshes {
        if m.faces.is_empty() {
            continue;
        }
        let n = m.vertices.len();
        if let Some(bad) = m.faces.iter().flatten().find(|&&i| i as usize >= n) {
            return Err(format!(
                "mesh is broken: face index {bad} past its {n} vertices"
            ));
        }
        let vertices: Vec<Vector> = m
            .vertices
            .iter()
            .map(|p| Vector::new(p[0] * scale[0], p[1] * scale[1], p[2] * scale[2]))
            .collect();
        if vertices.iter().any(|v| !v.is_finite()) {
            return Err("mesh is broken: a vertex is not finite".into());
        }
        meshes.push((vertices, m.faces));
    }
    if meshes.is_empty() {
        return Err("mesh has no triangles".into());
    }
    Ok(ObjFile { bytes, meshes })
}

fn mesh_error(path: &Path, link: &str, message: &str) -> Error {
    Error::Object(actaim_objects::Error::Urdf {
        path: path.to_path_buf(),
        element: format!("link '{link}'"),
        message: message.to_string(),
    })
}

/// A URDF `<origin>` as rapier3d-urdf reads it (fixed-axis rpy).
pub(crate) fn urdf_pose(p: &urdf_rs::Pose) -> Pose {
    let o = actaim_objects::Origin::new(
        glam::Vec3::new(p.xyz[0] as f32, p.xyz[1] as f32, p.xyz[2] as f32),
        glam::Vec3::new(p.rpy[0] as f32, p.rpy[1] as f32, p.rpy[2] as f32),
    );
    Pose::from_parts(o.xyz, o.rotation())
}
