//! A depth image: z-depth in metres and a label per pixel, row-major with
//! row 0 at the top of the picture.

use crate::scene::LABEL_BACKGROUND;

/// A rendered (or loaded) depth image.
///
/// `depth_m[v * width + u]` is the z-depth (distance along the camera's -z
/// axis) of pixel `(u, v)` in metres, `0.0` where the ray hit nothing;
/// `label[..]` is the label of the shape seen there, [`LABEL_BACKGROUND`]
/// where nothing was hit.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Z-depth per pixel in metres; 0 = no hit.
    pub depth_m: Vec<f32>,
    /// Label per pixel; 0 = no hit.
    pub label: Vec<u16>,
}

impl DepthImage {
    /// An image of `width x height` pixels that sees nothing.
    #[must_use]
    pub fn empty(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            depth_m: vec![0.0; n],
            label: vec![LABEL_BACKGROUND; n],
        }
    }

    /// The number of pixels, `width * height`.
    #[must_use]
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Whether both buffers hold exactly `width * height` entries.
    #[must_use]
    pub fn is_consistent(&self) -> bool {
        self.depth_m.len() == self.pixel_count() && self.label.len() == self.pixel_count()
    }

    /// The row-major index of pixel `(u, v)`, if inside the image.
    #[must_use]
    pub fn index(&self, u: u32, v: u32) -> Option<usize> {
        (u < self.width && v < self.height).then(|| v as usize * self.width as usize + u as usize)
    }

    /// The z-depth of pixel `(u, v)` in metres, `None` outside the image or
    /// where nothing was hit.
    #[must_use]
    pub fn depth_at(&self, u: u32, v: u32) -> Option<f32> {
        let d = *self.depth_m.get(self.index(u, v)?)?;
        (d > 0.0).then_some(d)
    }

    /// The label of pixel `(u, v)`, `None` outside the image.
    #[must_use]
    pub fn label_at(&self, u: u32, v: u32) -> Option<u16> {
        self.label.get(self.index(u, v)?).copied()
    }

    /// The number of pixels that hit something.
    #[must_use]
    pub fn hit_count(&self) -> usize {
        self.depth_m.iter().filter(|d| **d > 0.0).count()
    }

    /// The smallest and largest hit depth in metres, `None` if nothing was
    /// hit.
    #[must_use]
    pub fn depth_range_m(&self) -> Option<(f32, f32)> {
        self.depth_m
            .iter()
            .filter(|d| **d > 0.0)
            .fold(None, |acc, &d| match acc {
                None => Some((d, d)),
                Some((lo, hi)) => Some((lo.min(d), hi.max(d))),
            })
    }
}
