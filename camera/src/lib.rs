//! The depth camera of actaim: a pinhole camera rendered by ray casting
//! against a flat list of parry shapes, back-projection to point clouds,
//! TSDF fusion of several views, and depth pictures on disk.
//!
//! # Layout
//! - [`scene`]: [`RenderScene`], the input: shapes placed in the world, each
//!   with a label (0 is background).
//! - [`camera`]: [`Camera`] (OpenGL-style frame: looks along -z, y up, x
//!   right) and its serde [`CameraConfig`].
//! - [`views`]: the paper's five frontal views ([`frontal_view`],
//!   [`VIEW_YAWS_DEG`]) and [`distance_to_frame`].
//! - [`depth`]: [`DepthImage`], z-depth in metres plus a label per pixel.
//! - [`mod@render`]: [`render()`] by "rect splatting": each shape is ray cast only
//!   over the pixels its projected bounding box covers, in parallel bands.
//! - [`cloud`]: [`PointCloud`] from [`back_project`], voxel downsampling, PLY.
//! - [`tsdf`]: [`Tsdf`], the truncated signed distance grid the policy sees.
//! - [`picture`]: 16-bit millimetre PNGs and a false-colour PNG for people.
//! - [`testing`]: a demo cabinet scene shared by benches and the root binary.
//!
//! This crate depends on parry3d and glam for geometry only: never on rapier
//! (the simulator turns its world into a [`RenderScene`]) and never on the
//! network.
#![warn(missing_docs)]

pub mod camera;
pub mod cloud;
pub mod depth;
pub mod error;
mod local_ray;
pub mod picture;
pub mod render;
pub mod scene;
pub mod testing;
pub mod tsdf;
pub mod views;

pub use camera::{Camera, CameraConfig};
pub use cloud::{PointCloud, back_project};
pub use depth::DepthImage;
pub use error::{Error, Result};
pub use picture::{depth_colormap, load_depth_png16, save_depth_colormap_png, save_depth_png16};
pub use render::{render, render_filtered, render_reference};
pub use scene::{LABEL_BACKGROUND, LABEL_GRIPPER, LABEL_OBJECT, RenderItem, RenderScene};
pub use tsdf::{Tsdf, TsdfConfig};
pub use views::{VIEW_COUNT, VIEW_ELEVATION_DEG, VIEW_YAWS_DEG, distance_to_frame, frontal_view};
