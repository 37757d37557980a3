//! The convex decomposition of a mesh, cached on disk and keyed by the
//! mesh's content. V-HACD takes seconds per mesh (13 s for the 97 meshes of
//! PartNet-Mobility's 41083), and every worker, every evaluation and every
//! `actaim objects` command loads the same objects again: the second load
//! reads the hulls back instead.
//!
//! The key is the SHA-256 of a format tag (this file's format, parry's
//! version and V-HACD's parameters: a change to any makes a new key), the
//! scale and the OBJ file's bytes. An entry holds, per sub-mesh of the file,
//! the exact hulls the decomposition produced (vertices and triangles; see
//! [`FLAT_HALF_THICKNESS_M`] for flat meshes), so a cached
//! load builds the very same shapes as a fresh one: both go through
//! [`SharedShape::convex_mesh`] on the same numbers. Entries are written to
//! a temporary file and renamed into place, so a crash or a concurrent
//! writer never leaves half an entry; an entry that does not parse is
//! ignored (and rewritten).

use std::path::{Path, PathBuf};

use parry3d::math::Vector;
use parry3d::shape::SharedShape;
use parry3d::transformation::vhacd::{VHACD, VHACDParameters};
use sha2::{Digest, Sha256};

/// Changes whenever the entry format or the decomposition would change.
const FORMAT_TAG: &str = "actaim-convex-v2 parry3d-0.31.1 vhacd-res32-max16 slab-2.5mm";
/// First bytes of every entry.
const MAGIC: &[u8; 8] = b"ACTHULL1";

/// One convex hull: vertices and triangles.
pub type Hull = (Vec<Vector>, Vec<[u32; 3]>);

/// Where decompositions are kept (or nowhere).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConvexCache {
    dir: Option<PathBuf>,
}

impl Default for ConvexCache {
    /// `$ACTAIM_CONVEX_CACHE`, else `$XDG_CACHE_HOME/actaim/convex`, else
    /// `~/.cache/actaim/convex`; no cache when none of them is set.
    fn default() -> Self {
        let env = |k: &str| {
            std::env::var_os(k)
                .filter(|v| !v.is_empty())
                .map(PathBuf::from)
        };
        let dir = env("ACTAIM_CONVEX_CACHE")
            .or_else(|| env("XDG_CACHE_HOME").map(|d| d.join("actaim/convex")))
            .or_else(|| env("HOME").map(|d| d.join(".cache/actaim/convex")));
        Self { dir }
    }
}

impl ConvexCache {
    /// A cache in `dir` (created on first write).
    pub fn in_dir(dir: impl Into<PathBuf>) -> Self {
        Self {
            dir: Some(dir.into()),
        }
    }

    /// No cache: every load decomposes.
    pub fn disabled() -> Self {
        Self { dir: None }
    }

    /// The folder, if any.
    pub fn dir(&self) -> Option<&Path> {
        self.dir.as_deref()
    }

    /// The hulls of every sub-mesh of an OBJ file whose bytes are
    /// `file_bytes`, scaled by `scale`: read back when cached, else computed
    /// and stored. A cache that cannot be written only costs time (logged).
    pub fn hulls(
        &self,
        file_bytes: &[u8],
        scale: [f32; 3],
        meshes: &[(Vec<Vector>, Vec<[u32; 3]>)],
    ) -> Vec<Vec<Hull>> {
        let entry = self
            .dir
            .as_ref()
            .map(|d| d.join(entry_name(file_bytes, scale)));
        if let Some(path) = &entry
            && let Ok(bytes) = std::fs::read(path)
        {
            match decode(&bytes) {
                Some(hulls) if hulls.len() == meshes.len() => return hulls,
                _ => tracing::warn!(path = %path.display(), "ignoring a broken convex cache entry"),
            }
        }
        let hulls: Vec<Vec<Hull>> = meshes.iter().map(|(v, i)| decompose(v, i)).collect();
        if let Some(path) = &entry
            && let Err(e) = write_atomically(path, &encode(&hulls))
        {
            tracing::warn!(path = %path.display(), "could not cache a convex decomposition: {e}");
        }
        hulls
    }
}

/// V-HACD's settings: parry's defaults, but a 32^3 voxel grid (not 64^3)
/// and at most 16 hulls per mesh (not 1024). With the defaults a bar handle
/// became 75 hulls and 41083's 97 meshes took 41 s to decompose; the
/// gripper's fingers cannot tell the difference at a centimetre (measured:
/// 8.7 s for those meshes on one core, 38 hulls for the handle).
fn parameters() -> VHACDParameters {
    VHACDParameters {
        resolution: 32,
        max_convex_hulls: 16,
        ..VHACDParameters::default()
    }
}

/// Half the thickness a flat mesh collides with, metres.
pub const FLAT_HALF_THICKNESS_M: f32 = 0.0025;

/// V-HACD with [`parameters`], then parry's exact hulls of each part (as
/// `SharedShape::convex_decomposition`).
///
/// PartNet-Mobility models many panels as single faces, one OBJ each (the
/// six sides of a door in six files): such a mesh has no volume, V-HACD's
/// hulls of it are flat, and a flat hull is no convex shape. A flat hull,
/// or a flat mesh V-HACD found nothing in, becomes a slab
/// 2 x [`FLAT_HALF_THICKNESS_M`] thick about its plane. A mesh without area
/// (every triangle degenerate) gives no hull at all.
fn decompose(vertices: &[Vector], indices: &[[u32; 3]]) -> Vec<Hull> {
    let Some(normal) = widest_normal(vertices, indices) else {
        return Vec::new();
    };
    let mut hulls: Vec<Hull> = VHACD::decompose(&parameters(), vertices, indices, true)
        .compute_exact_convex_hulls(vertices, indices)
        .into_iter()
        .filter_map(|(v, t)| {
            let solid = SharedShape::convex_mesh(v.clone(), &t)
                .is_some_and(|s| s.mass_properties(1.0).mass() > 1e-12);
            if solid {
                Some((v, t))
            } else {
                slab(&v, normal)
            }
        })
        .collect();
    if hulls.is_empty() {
        hulls.extend(slab(vertices, normal));
    }
    hulls
}

/// The unit normal of the mesh's largest triangle, `None` if it has no
/// triangle with area.
fn widest_normal(vertices: &[Vector], indices: &[[u32; 3]]) -> Option<Vector> {
    let mut best = (0.0f32, Vector::ZERO);
    for t in indices {
        let [a, b, c] = t.map(|i| vertices.get(i as usize).copied());
        let (Some(a), Some(b), Some(c)) = (a, b, c) else {
            continue;
        };
        let n = (b - a).cross(c - a);
        if n.length() > best.0 {
            best = (n.length(), n);
        }
    }
    (best.0 > 1e-12).then(|| best.1 / best.0)
}

/// The convex hull of `points` pushed both ways along `normal`.
fn slab(points: &[Vector], normal: Vector) -> Option<Hull> {
    let d = normal * FLAT_HALF_THICKNESS_M;
    let both: Vec<Vector> = points.iter().flat_map(|&p| [p - d, p + d]).collect();
    let (v, t) = parry3d::transformation::try_convex_hull(&both).ok()?;
    SharedShape::convex_mesh(v.clone(), &t)
        .is_some_and(|s| s.mass_properties(1.0).mass() > 1e-12)
        .then_some((v, t))
}

fn entry_name(file_bytes: &[u8], scale: [f32; 3]) -> String {
    let mut h = Sha256::new();
    h.update(FORMAT_TAG.as_bytes());
    for s in scale {
        h.update(s.to_le_bytes());
    }
    h.update(file_bytes);
    let digest = h.finalize();
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    format!("{hex}.hulls")
}

fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let tmp = tempfile::NamedTempFile::new_in(dir)?;
    std::fs::write(tmp.path(), bytes)?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

fn encode(meshes: &[Vec<Hull>]) -> Vec<u8> {
    let mut out = MAGIC.to_vec();
    let u32le = |out: &mut Vec<u8>, n: usize| out.extend((n as u32).to_le_bytes());
    u32le(&mut out, meshes.len());
    for hulls in meshes {
        u32le(&mut out, hulls.len());
        for (vertices, triangles) in hulls {
            u32le(&mut out, vertices.len());
            for v in vertices {
                for c in [v.x, v.y, v.z] {
                    out.extend(c.to_le_bytes());
                }
            }
            u32le(&mut out, triangles.len());
            for t in triangles {
                for i in t {
                    out.extend(i.to_le_bytes());
                }
            }
        }
    }
    out
}

/// Reads `encode`'s output back; `None` for anything malformed.
fn decode(bytes: &[u8]) -> Option<Vec<Vec<Hull>>> {
    let mut at = bytes.strip_prefix(MAGIC.as_slice())?;
    let mut word = || -> Option<[u8; 4]> {
        let (w, rest) = at.split_first_chunk::<4>()?;
        at = rest;
        Some(*w)
    };
    // Counts are bounded by what the remaining bytes could hold.
    let limit = bytes.len() / 4;
    let count = |word: &mut dyn FnMut() -> Option<[u8; 4]>| -> Option<usize> {
        let n = u32::from_le_bytes(word()?) as usize;
        (n <= limit).then_some(n)
    };
    let meshes = count(&mut word)?;
    let mut out = Vec::with_capacity(meshes);
    for _ in 0..meshes {
        let hulls = count(&mut word)?;
        let mut mesh = Vec::with_capacity(hulls);
        for _ in 0..hulls {
            let nv = count(&mut word)?;
            let mut vertices = Vec::with_capacity(nv);
            for _ in 0..nv {
                let mut c = [0.0f32; 3];
                for x in &mut c {
                    *x = f32::from_le_bytes(word()?);
                }
                vertices.push(Vector::new(c[0], c[1], c[2]));
            }
            let nt = count(&mut word)?;
            let mut triangles = Vec::with_capacity(nt);
            for _ in 0..nt {
                let mut t = [0u32; 3];
                for i in &mut t {
                    *i = u32::from_le_bytes(word()?);
                }
                if t.iter().any(|&i| i as usize >= nv) {
                    return None;
                }
                triangles.push(t);
            }
            mesh.push((vertices, triangles));
        }
        out.push(mesh);
    }
    at.is_empty().then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> (Vec<Vector>, Vec<[u32; 3]>) {
        let v: Vec<Vector> = (0..8)
            .map(|i| Vector::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
            .collect();
        let t = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        (v, t)
    }

    #[test]
    fn a_cached_decomposition_is_the_computed_one() {
        let dir = tempfile::tempdir().unwrap();
        let cache = ConvexCache::in_dir(dir.path());
        let meshes = vec![cube()];
        let first = cache.hulls(b"cube", [1.0; 3], &meshes);
        assert!(!first.is_empty() && !first[0].is_empty());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        let second = cache.hulls(b"cube", [1.0; 3], &meshes);
        assert_eq!(first, second);
        // Another scale is another entry.
        cache.hulls(b"cube", [2.0; 3], &meshes);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_broken_entry_is_recomputed() {
        let dir = tempfile::tempdir().unwrap();
        let cache = ConvexCache::in_dir(dir.path());
        let meshes = vec![cube()];
        let good = cache.hulls(b"cube", [1.0; 3], &meshes);
        let entry = std::fs::read_dir(dir.path())
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        let bytes = std::fs::read(&entry).unwrap();
        std::fs::write(&entry, &bytes[..bytes.len() / 2]).unwrap();
        assert_eq!(cache.hulls(b"cube", [1.0; 3], &meshes), good);
        assert_eq!(std::fs::read(&entry).unwrap(), bytes, "rewritten whole");
        assert_eq!(decode(b"ACTHULL1\xff\xff\xff\xff"), None);
    }
}
