//! Point clouds back-projected from depth images, in the world frame.

use std::io::{BufWriter, Write};
use std::path::Path;

use glam::Vec3;

use crate::camera::Camera;
use crate::depth::DepthImage;
use crate::error::{Error, Result};

/// Points in the world frame with the label of the pixel each came from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    /// The points, world frame, metres.
    pub points_world: Vec<Vec3>,
    /// One label per point.
    pub labels: Vec<u16>,
}

/// Back-projects every hit pixel whose label `keep` accepts to its world
/// point (`depth * pixel_ray`, moved by `world_from_camera`), in pixel order.
///
/// # Errors
/// [`Error::ImageMismatch`] if the image is not the camera's size or its
/// buffers are inconsistent; [`Error::InvalidCamera`] for an invalid camera.
pub fn back_project(
    image: &DepthImage,
    camera: &Camera,
    keep: impl Fn(u16) -> bool,
) -> Result<PointCloud> {
    camera.validate()?;
    check_image_fits(image, camera)?;
    let mut cloud = PointCloud::default();
    for v in 0..image.height {
        for u in 0..image.width {
            let k = v as usize * image.width as usize + u as usize;
            let (depth_m, label) = (image.depth_m[k], image.label[k]);
            if depth_m > 0.0 && keep(label) {
                let point_camera = depth_m * camera.pixel_ray_camera(u, v);
                cloud
                    .points_world
                    .push(camera.world_from_camera.transform_point(point_camera));
                cloud.labels.push(label);
            }
        }
    }
    Ok(cloud)
}

/// Checks that an image has the camera's size and consistent buffers.
pub(crate) fn check_image_fits(image: &DepthImage, camera: &Camera) -> Result<()> {
    if image.width == camera.width && image.height == camera.height && image.is_consistent() {
        Ok(())
    } else {
        Err(Error::ImageMismatch {
            image_width: image.width,
            image_height: image.height,
            camera_width: camera.width,
            camera_height: camera.height,
        })
    }
}

impl PointCloud {
    /// The number of points.
    #[must_use]
    pub fn len(&self) -> usize {
        self.points_world.len()
    }

    /// Whether there are no points.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.points_world.is_empty()
    }

    /// Appends another cloud (e.g. another view).
    pub fn extend(&mut self, other: &PointCloud) {
        self.points_world.extend_from_slice(&other.points_world);
        self.labels.extend_from_slice(&other.labels);
    }

    /// One point per occupied voxel of side `voxel_m` (grid aligned to the
    /// world origin): the mean of the points in it, with the label of the
    /// first of them. Output is sorted by voxel key `(x, y, z)`, so it never
    /// depends on hashing. A non-positive or non-finite `voxel_m` returns a
    /// copy; non-finite points are dropped. Labels missing from an
    /// inconsistent cloud read as 0.
    #[must_use]
    pub fn voxel_downsample(&self, voxel_m: f32) -> PointCloud {
        if !(voxel_m.is_finite() && voxel_m > 0.0) {
            return self.clone();
        }
        let inv = 1.0 / voxel_m;
        let mut keyed: Vec<([i64; 3], usize)> = self
            .points_world
            .iter()
            .enumerate()
            .filter(|(_, p)| p.is_finite())
            .map(|(i, p)| {
                let q = *p * inv;
                (
                    [q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64],
                    i,
                )
            })
            .collect();
        // Stable on equal keys, so the first point of a voxel stays first.
        keyed.sort_by_key(|(key, _)| *key);
        let mut out = PointCloud::default();
        for group in keyed.chunk_by(|a, b| a.0 == b.0) {
            let sum: Vec3 = group.iter().map(|(_, i)| self.points_world[*i]).sum();
            out.points_world.push(sum / group.len() as f32);
            let first = group.first().map_or(0, |(_, i)| *i);
            out.labels
                .push(self.labels.get(first).copied().unwrap_or(0));
        }
        out
    }

    /// Writes an ASCII PLY file with `x y z` (float, metres, world frame) and
    /// `label` (ushort) per vertex.
    ///
    /// # Errors
    /// [`Error::Io`] naming the path.
    pub fn write_ply(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let io = |source| Error::Io {
            path: path.to_owned(),
            source,
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let mut out = BufWriter::new(file);
        write!(
            out,
            "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
             property float z\nproperty ushort label\nend_header\n",
            self.points_world.len()
        )
        .map_err(io)?;
        for (i, p) in self.points_world.iter().enumerate() {
            let label = self.labels.get(i).copied().unwrap_or(0);
            writeln!(out, "{} {} {} {label}", p.x, p.y, p.z).map_err(io)?;
        }
        out.flush().map_err(io)
    }
}
