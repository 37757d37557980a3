//! Rendering a [`RenderScene`] into a [`DepthImage`] by "rect splatting".
//!
//! For each item, the 8 corners of its local bounding box are projected to
//! find the pixel rectangle it can cover (the whole image if a corner is
//! behind the camera); only those pixels' rays are cast, and only against
//! that item, in the item's local frame. The camera origin and the pixel
//! direction basis are moved into the item's frame once, so a pixel's local
//! ray is `origin_local + t * (base + v * dv + u * du)`. The nearest hit per
//! pixel wins (ties: the earlier item). Rows are split into bands rendered in
//! parallel with rayon; the result does not depend on the band split or the
//! thread count. Work is proportional to the projected area of the items;
//! background costs nothing.
//!
//! Depth is z-depth in metres (the pixel directions have z = -1 in the camera
//! frame, so the time of impact is the depth). A camera inside a shape sees
//! that shape's inner surface.

use glam::Vec3;
use rayon::prelude::*;

use crate::camera::{Camera, MAX_IMAGE_SIDE_PX};
use crate::depth::DepthImage;
use crate::local_ray::{LocalCaster, cast_ball, cast_cuboid, cast_cylinder, cast_other};
use crate::scene::{LABEL_BACKGROUND, RenderItem, RenderScene};

/// Rows per parallel band.
const BAND_ROWS: usize = 4;

/// Renders every item of the scene.
///
/// A camera that fails [`Camera::validate`] renders an image that sees
/// nothing: of the camera's size when that size is within limits, else 0x0.
/// Items with a non-finite pose are left out.
#[must_use]
pub fn render(scene: &RenderScene, camera: &Camera) -> DepthImage {
    render_filtered(scene, camera, |_| true)
}

/// Renders the items whose label `keep` accepts; the others are invisible
/// (what lies behind them shows), e.g. leave the gripper out with
/// `|label| label != GRIPPER`. Otherwise as [`render`].
#[must_use]
pub fn render_filtered(
    scene: &RenderScene,
    camera: &Camera,
    keep: impl Fn(u16) -> bool,
) -> DepthImage {
    let Some(mut image) = blank_image(camera) else {
        return DepthImage::empty(0, 0);
    };
    if !camera.is_valid() {
        return image;
    }
    let splats: Vec<Splat<'_>> = scene
        .items
        .iter()
        .filter(|item| keep(item.label))
        .filter_map(|item| Splat::new(item, camera))
        .collect();
    let width = camera.width as usize;
    image.depth_m.fill(f32::INFINITY);
    image
        .depth_m
        .par_chunks_mut(BAND_ROWS * width)
        .zip(image.label.par_chunks_mut(BAND_ROWS * width))
        .enumerate()
        .for_each(|(band, (depth_m, label))| {
            let v_start = (band * BAND_ROWS) as u32;
            let v_end = v_start + (depth_m.len() / width) as u32;
            let mut band = Band {
                width,
                v_start,
                v_end,
                depth_m,
                label,
            };
            for splat in &splats {
                band.draw(splat);
            }
            for d in band.depth_m.iter_mut() {
                if !d.is_finite() {
                    *d = 0.0;
                }
            }
        });
    image
}

/// A brute-force reference renderer for tests: every pixel is cast against
/// every item (no rectangles, no bands), nearest hit wins, ties to the
/// earlier item. Each pixel's ray in an item's frame is computed exactly as
/// [`render`] computes it, so the two agree bit for bit wherever the
/// rectangles cover what they must. Slow.
#[must_use]
pub fn render_reference(scene: &RenderScene, camera: &Camera) -> DepthImage {
    let Some(mut image) = blank_image(camera) else {
        return DepthImage::empty(0, 0);
    };
    if !camera.is_valid() {
        return image;
    }
    let prepared: Vec<(LocalCaster<'_>, LocalRays, u16)> = scene
        .items
        .iter()
        .filter(|item| item.world_from_shape.is_finite())
        .map(|item| {
            (
                LocalCaster::new(&*item.shape),
                LocalRays::new(item, camera),
                item.label,
            )
        })
        .collect();
    for v in 0..camera.height {
        for u in 0..camera.width {
            let mut best = (f32::INFINITY, LABEL_BACKGROUND);
            for (caster, rays, label) in &prepared {
                if let Some(t) = caster.cast(rays.origin_local, rays.dir(u, v))
                    && t < best.0
                {
                    best = (t, *label);
                }
            }
            let k = v as usize * camera.width as usize + u as usize;
            if best.0.is_finite() {
                image.depth_m[k] = best.0;
                image.label[k] = best.1;
            }
        }
    }
    image
}

/// An all-background image of the camera's size, `None` if that size is
/// outside the limits of [`Camera::validate`].
fn blank_image(camera: &Camera) -> Option<DepthImage> {
    (camera.width <= MAX_IMAGE_SIDE_PX && camera.height <= MAX_IMAGE_SIDE_PX)
        .then(|| DepthImage::empty(camera.width, camera.height))
}

/// The pixel rays of a camera expressed in one item's local frame:
/// `origin_local + t * dir(u, v)` with `dir` linear in the pixel indices.
struct LocalRays {
    /// The camera origin in the shape frame.
    origin_local: Vec3,
    /// The shape-frame direction through the centre of pixel (0, 0).
    base_dir_local: Vec3,
    /// The change of the shape-frame direction per pixel column.
    du_local: Vec3,
    /// The change of the shape-frame direction per pixel row.
    dv_local: Vec3,
}

impl LocalRays {
    fn new(item: &RenderItem, camera: &Camera) -> Self {
        let shape_from_camera = item.world_from_shape.inverse() * camera.world_from_camera;
        let f = camera.focal_px();
        let (cx, cy) = camera.principal_point_px();
        let r = shape_from_camera.rotation;
        Self {
            origin_local: shape_from_camera.translation,
            base_dir_local: r * Vec3::new((0.5 - cx) / f, -(0.5 - cy) / f, -1.0),
            du_local: r * Vec3::new(1.0 / f, 0.0, 0.0),
            dv_local: r * Vec3::new(0.0, -1.0 / f, 0.0),
        }
    }

    /// The shape-frame direction through the centre of pixel `(u, v)`; its
    /// time of impact is the z-depth.
    #[inline]
    fn dir(&self, u: u32, v: u32) -> Vec3 {
        self.base_dir_local + v as f32 * self.dv_local + u as f32 * self.du_local
    }
}

/// One item prepared for splatting: its caster, its local rays and the
/// inclusive pixel rectangle it may cover.
struct Splat<'a> {
    caster: LocalCaster<'a>,
    label: u16,
    rays: LocalRays,
    u_min: u32,
    u_max: u32,
    v_min: u32,
    v_max: u32,
}

impl<'a> Splat<'a> {
    /// Prepares an item, `None` if it cannot be seen (behind the camera,
    /// outside the image, or a non-finite pose).
    fn new(item: &'a RenderItem, camera: &Camera) -> Option<Self> {
        if !item.world_from_shape.is_finite() {
            return None;
        }
        let camera_from_shape = camera.world_from_camera.inverse() * item.world_from_shape;
        let aabb = item.shape.compute_local_aabb();
        let (lo, hi) = (aabb.mins, aabb.maxs);

        let f = camera.focal_px();
        let (cx, cy) = camera.principal_point_px();
        let (w, h) = (camera.width as f32, camera.height as f32);
        let mut behind = 0;
        let mut any_near = false;
        let (mut u_lo, mut u_hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let (mut v_lo, mut v_hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for corner in 0..8 {
            let p_local = Vec3::new(
                if corner & 1 == 0 { lo.x } else { hi.x },
                if corner & 2 == 0 { lo.y } else { hi.y },
                if corner & 4 == 0 { lo.z } else { hi.z },
            );
            let p = camera_from_shape.transform_point(p_local);
            if p.z >= 0.0 {
                behind += 1;
            }
            if p.z > -1e-6 {
                any_near = true;
                continue;
            }
            let u = cx + f * p.x / -p.z;
            let v = cy - f * p.y / -p.z;
            u_lo = u_lo.min(u);
            u_hi = u_hi.max(u);
            v_lo = v_lo.min(v);
            v_hi = v_hi.max(v);
        }
        if behind == 8 {
            return None;
        }
        // Pixel i (centre i + 0.5) is covered when its centre lies in
        // [lo, hi]; one pixel of margin absorbs rounding.
        let (u_min, u_max, v_min, v_max) = if any_near {
            (0.0, w - 1.0, 0.0, h - 1.0)
        } else {
            (
                ((u_lo - 0.5).ceil() - 1.0).max(0.0),
                ((u_hi - 0.5).floor() + 1.0).min(w - 1.0),
                ((v_lo - 0.5).ceil() - 1.0).max(0.0),
                ((v_hi - 0.5).floor() + 1.0).min(h - 1.0),
            )
        };
        if !(u_min <= u_max && v_min <= v_max) {
            return None;
        }
        Some(Self {
            caster: LocalCaster::new(&*item.shape),
            label: item.label,
            rays: LocalRays::new(item, camera),
            u_min: u_min as u32,
            u_max: u_max as u32,
            v_min: v_min as u32,
            v_max: v_max as u32,
        })
    }
}

/// A band of image rows being rendered by one task.
struct Band<'b> {
    width: usize,
    /// First image row of the band.
    v_start: u32,
    /// One past the last image row of the band.
    v_end: u32,
    /// Nearest depth so far (infinity = nothing yet).
    depth_m: &'b mut [f32],
    /// Label of the nearest hit so far.
    label: &'b mut [u16],
}

impl Band<'_> {
    /// Casts the item's rays over its rectangle within this band, with the
    /// shape's ray cast monomorphised into the pixel loop.
    fn draw(&mut self, splat: &Splat<'_>) {
        match splat.caster {
            LocalCaster::Cuboid { half_extents } => {
                self.fill(splat, |o, d| cast_cuboid(o, d, half_extents));
            }
            LocalCaster::Ball { radius } => self.fill(splat, |o, d| cast_ball(o, d, radius)),
            LocalCaster::Cylinder {
                half_height,
                radius,
            } => self.fill(splat, |o, d| cast_cylinder(o, d, half_height, radius)),
            LocalCaster::Other(shape) => self.fill(splat, |o, d| cast_other(o, d, shape)),
        }
    }

    #[inline]
    fn fill(&mut self, splat: &Splat<'_>, cast: impl Fn(Vec3, Vec3) -> Option<f32>) {
        if self.v_start >= self.v_end {
            return;
        }
        let v_first = splat.v_min.max(self.v_start);
        let v_last = splat.v_max.min(self.v_end - 1);
        if v_first > v_last {
            return;
        }
        let rays = &splat.rays;
        for v in v_first..=v_last {
            let row = (v - self.v_start) as usize * self.width;
            for u in splat.u_min..=splat.u_max {
                if let Some(t) = cast(rays.origin_local, rays.dir(u, v)) {
                    let k = row + u as usize;
                    if t < self.depth_m[k] {
                        self.depth_m[k] = t;
                        self.label[k] = splat.label;
                    }
                }
            }
        }
    }
}
