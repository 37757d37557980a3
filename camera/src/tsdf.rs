//! A truncated signed distance field on a cubic voxel grid, fused from depth
//! images with the classic projective (KinectFusion / 3DMatch) update.
//!
//! Voxel `(i, j, k)` lies along world x, y, z; the flat index is
//! `i + res * (j + res * k)` (x fastest), i.e. a C-order array of shape
//! `[z][y][x]`. Values are normalised to `[-1, 1]` by the truncation
//! distance: positive in front of the surface (free), negative behind it,
//! and 1 where nothing was seen (weight 0).

use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::cloud::check_image_fits;
use crate::depth::DepthImage;
use crate::error::{Error, Result};

/// The largest grid side accepted, in voxels.
pub const MAX_RESOLUTION: usize = 512;

/// TSDF grid settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TsdfConfig {
    /// Voxels per side of the cube.
    pub resolution: usize,
    /// The truncation distance in voxels.
    pub trunc_voxels: f32,
}

impl Default for TsdfConfig {
    /// 40^3 voxels truncated at 5 voxels, as the public ActAIM code.
    fn default() -> Self {
        Self {
            resolution: 40,
            trunc_voxels: 5.0,
        }
    }
}

/// A cubic TSDF grid in the world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Tsdf {
    /// The grid's minimum corner, world frame, metres.
    pub origin_world: Vec3,
    /// The side of one voxel, metres.
    pub voxel_m: f32,
    /// Voxels per side.
    pub resolution: usize,
    /// The truncation distance in voxels.
    pub trunc_voxels: f32,
    /// Normalised signed distance per voxel, in `[-1, 1]`; 1 = free/unknown.
    pub values: Vec<f32>,
    /// The number of observations averaged into each voxel.
    pub weights: Vec<f32>,
}

impl Tsdf {
    /// An empty grid (all values 1, weights 0): a cube of side `side_m`
    /// centred on `center_world`, `config.resolution` voxels per side.
    ///
    /// # Errors
    /// [`Error::InvalidTsdf`] for a resolution outside `1..=MAX_RESOLUTION`,
    /// a non-positive side or truncation, or a non-finite centre.
    pub fn new_cube(center_world: Vec3, side_m: f32, config: TsdfConfig) -> Result<Self> {
        let res = config.resolution;
        if res == 0 || res > MAX_RESOLUTION {
            return Err(Error::InvalidTsdf(format!(
                "resolution {res} outside 1..={MAX_RESOLUTION}"
            )));
        }
        if !(side_m.is_finite() && side_m > 0.0 && center_world.is_finite()) {
            return Err(Error::InvalidTsdf(format!(
                "cube of side {side_m} m at {center_world}"
            )));
        }
        if !(config.trunc_voxels.is_finite() && config.trunc_voxels > 0.0) {
            return Err(Error::InvalidTsdf(format!(
                "truncation {} voxels is not positive",
                config.trunc_voxels
            )));
        }
        let n = res * res * res;
        Ok(Self {
            origin_world: center_world - Vec3::splat(0.5 * side_m),
            voxel_m: side_m / res as f32,
            resolution: res,
            trunc_voxels: config.trunc_voxels,
            values: vec![1.0; n],
            weights: vec![0.0; n],
        })
    }

    /// The truncation distance in metres.
    #[must_use]
    pub fn trunc_m(&self) -> f32 {
        self.trunc_voxels * self.voxel_m
    }

    /// The flat index of voxel `(i, j, k)`, `None` outside the grid.
    #[must_use]
    pub fn index(&self, i: usize, j: usize, k: usize) -> Option<usize> {
        let r = self.resolution;
        (i < r && j < r && k < r).then(|| i + r * (j + r * k))
    }

    /// The normalised value of voxel `(i, j, k)`, `None` outside the grid.
    #[must_use]
    pub fn value_at(&self, i: usize, j: usize, k: usize) -> Option<f32> {
        self.values.get(self.index(i, j, k)?).copied()
    }

    /// The weight of voxel `(i, j, k)`, `None` outside the grid.
    #[must_use]
    pub fn weight_at(&self, i: usize, j: usize, k: usize) -> Option<f32> {
        self.weights.get(self.index(i, j, k)?).copied()
    }

    /// The world-frame centre of voxel `(i, j, k)` (not bounds-checked).
    #[must_use]
    pub fn voxel_center_world(&self, i: usize, j: usize, k: usize) -> Vec3 {
        self.origin_world
            + self.voxel_m * (Vec3::new(i as f32, j as f32, k as f32) + Vec3::splat(0.5))
    }

    /// The values as a flat slice (see the module docs for the order).
    #[must_use]
    pub fn as_slice(&self) -> &[f32] {
        &self.values
    }

    /// Integrates one view. For every voxel in front of the camera that
    /// projects into the image, the nearest pixel is read; pixels with no
    /// hit or a label `keep` rejects are skipped; so are voxels more than the
    /// truncation distance behind the surface. Otherwise
    /// `sdf = pixel_depth - voxel_depth` (z-depths) is clamped to the
    /// truncation distance, normalised and averaged in with weight 1.
    /// Parallel over z-slices.
    ///
    /// # Errors
    /// [`Error::InvalidCamera`] or [`Error::ImageMismatch`] if the camera is
    /// invalid or the image does not fit it; the grid is then unchanged.
    pub fn integrate(
        &mut self,
        image: &DepthImage,
        camera: &Camera,
        keep: impl Fn(u16) -> bool + Sync,
    ) -> Result<()> {
        camera.validate()?;
        check_image_fits(image, camera)?;
        let res = self.resolution;
        let slice_len = res * res;
        if self.values.len() != slice_len * res || self.weights.len() != slice_len * res {
            return Err(Error::InvalidTsdf(format!(
                "buffers of {} values and {} weights for resolution {res}",
                self.values.len(),
                self.weights.len()
            )));
        }
        let camera_from_world = camera.world_from_camera.inverse();
        let rot = camera_from_world.rotation;
        // Camera-frame position of voxel (0, 0, 0) and the steps along i, j, k.
        let p000 = camera_from_world.transform_point(self.voxel_center_world(0, 0, 0));
        let step_i = rot * Vec3::new(self.voxel_m, 0.0, 0.0);
        let step_j = rot * Vec3::new(0.0, self.voxel_m, 0.0);
        let step_k = rot * Vec3::new(0.0, 0.0, self.voxel_m);
        let f = camera.focal_px();
        let (cx, cy) = camera.principal_point_px();
        let (w_px, h_px) = (camera.width as f32, camera.height as f32);
        let width = camera.width as usize;
        let trunc_m = self.trunc_m();
        let inv_trunc = 1.0 / trunc_m;

        self.values
            .par_chunks_mut(slice_len)
            .zip(self.weights.par_chunks_mut(slice_len))
            .enumerate()
            .for_each(|(k, (values, weights))| {
                let p_k = p000 + k as f32 * step_k;
                for j in 0..res {
                    let p_j = p_k + j as f32 * step_j;
                    let row = j * res;
                    for i in 0..res {
                        let p = p_j + i as f32 * step_i;
                        let voxel_depth_m = -p.z;
                        if voxel_depth_m <= 0.0 {
                            continue;
                        }
                        let inv_z = 1.0 / voxel_depth_m;
                        let u = cx + f * p.x * inv_z;
                        let v = cy - f * p.y * inv_z;
                        if !(u >= 0.0 && v >= 0.0 && u < w_px && v < h_px) {
                            continue;
                        }
                        let pixel = v as usize * width + u as usize;
                        let depth_m = image.depth_m[pixel];
                        if depth_m <= 0.0 || !keep(image.label[pixel]) {
                            continue;
                        }
                        let sdf_m = depth_m - voxel_depth_m;
                        if sdf_m < -trunc_m {
                            continue;
                        }
                        let tsdf = (sdf_m * inv_trunc).min(1.0);
                        let idx = row + i;
                        let w_old = weights[idx];
                        let w_new = w_old + 1.0;
                        values[idx] = (values[idx] * w_old + tsdf) / w_new;
                        weights[idx] = w_new;
                    }
                }
            });
        Ok(())
    }

    /// Integrates several views in order (see [`Tsdf::integrate`]).
    ///
    /// # Errors
    /// The first view's error; views before it stay integrated.
    pub fn fuse(
        &mut self,
        views: &[(&DepthImage, &Camera)],
        keep: impl Fn(u16) -> bool + Sync,
    ) -> Result<()> {
        for (image, camera) in views {
            self.integrate(image, camera, &keep)?;
        }
        Ok(())
    }
}
