//! What the robot sees of a scene: depth from the paper's five frontal
//! views, the object's point cloud, and the TSDF fused from one or more views.
//!
//! Framing (where the cameras stand, where the TSDF grid lies) is fixed per
//! object instance: placed once from the closed object (state 0), with room
//! to spare for opened parts, so that every state and view of an instance is
//! seen from the same place at the same scale, as with a fixed camera rig.
//! (Bounds over every state would tell the learner how far parts open.)

use actaim_camera::{
    Camera, CameraConfig, DepthImage, LABEL_OBJECT, PointCloud, Tsdf, TsdfConfig, back_project,
    distance_to_frame, frontal_view, render,
};
use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::config::SimConfig;
use crate::error::Result;
use crate::model::ObjectModel;
use crate::scene::{LABEL_FIRST_LINK, Scene};

/// Camera, TSDF and point-cloud settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ObserveConfig {
    /// Intrinsics (default 128x128, 60 degrees).
    pub camera: CameraConfig,
    /// TSDF grid (default 40^3, truncation 5 voxels: the public ActAIM code).
    pub tsdf: TsdfConfig,
    /// Voxel size of the downsampled point cloud (public code: 0.02 m).
    pub cloud_voxel_m: f32,
}

impl Default for ObserveConfig {
    fn default() -> Self {
        Self {
            camera: CameraConfig::default(),
            tsdf: TsdfConfig::default(),
            cloud_voxel_m: 0.02,
        }
    }
}

/// Where the cameras look and where the TSDF grid lies, for one instance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Framing {
    /// The point all views look at (centre of the bounds).
    pub target_world: Vec3,
    /// Camera distance from the target.
    pub distance_m: f32,
    /// Side of the cubic TSDF grid, centred on the target.
    pub tsdf_side_m: f32,
}

impl Framing {
    /// The framing of `model`, from its closed state.
    pub fn of(model: &ObjectModel, sim: &SimConfig, observe: &ObserveConfig) -> Result<Self> {
        let (min, max) = Scene::new(model, 0, sim)?.object_bounds();
        let extent = max - min;
        let radius = 0.5 * extent.length();
        Ok(Self {
            target_world: 0.5 * (min + max),
            // A fifth more than the closed object needs: opened parts stay
            // mostly in view.
            distance_m: distance_to_frame(1.2 * radius.max(0.05), observe.camera.fov_y_rad()),
            // Half again the largest extent, so opened parts stay in the grid.
            tsdf_side_m: 1.5 * extent.max_element().max(0.05),
        })
    }

    /// The camera of frontal view `view` (0..5: -45, -22.5, 0, 22.5, 45 deg).
    pub fn camera(&self, view: usize, config: &CameraConfig) -> Result<Camera> {
        Ok(frontal_view(
            view,
            self.target_world,
            self.distance_m,
            config.width,
            config.height,
            config.fov_y_rad(),
        )?)
    }

    /// An empty TSDF grid over the object.
    pub fn empty_tsdf(&self, config: &TsdfConfig) -> Result<Tsdf> {
        Ok(Tsdf::new_cube(
            self.target_world,
            self.tsdf_side_m,
            *config,
        )?)
    }
}

/// Whether a pixel label belongs to the object.
pub fn is_object_label(label: u16) -> bool {
    label >= LABEL_FIRST_LINK
}

/// Renders view `view` of the scene as the robot sees it: depth, and per
/// pixel background, gripper or object ([`LABEL_OBJECT`], parts not told
/// apart). The gripper is in the picture only when `with_gripper` (the view
/// after an interaction is taken without it).
pub fn render_view(
    scene: &Scene,
    framing: &Framing,
    view: usize,
    config: &ObserveConfig,
    with_gripper: bool,
) -> Result<(Camera, DepthImage)> {
    let (camera, mut image) = render_view_with_links(scene, framing, view, config, with_gripper)?;
    for l in &mut image.label {
        if is_object_label(*l) {
            *l = LABEL_OBJECT;
        }
    }
    Ok((camera, image))
}

/// As [`render_view`], but object pixels keep their link's label
/// (`LABEL_FIRST_LINK + link`): part segmentation, ground truth for tests and
/// evaluation only.
pub fn render_view_with_links(
    scene: &Scene,
    framing: &Framing,
    view: usize,
    config: &ObserveConfig,
    with_gripper: bool,
) -> Result<(Camera, DepthImage)> {
    let camera = framing.camera(view, &config.camera)?;
    let image = render(&scene.render_scene(with_gripper), &camera);
    Ok((camera, image))
}

/// One observation o = (D, P, V): depth of one view, the object's point
/// cloud from it, and the TSDF.
#[derive(Clone, Debug)]
pub struct Observation {
    /// The view index.
    pub view: usize,
    /// Its camera.
    pub camera: Camera,
    /// Depth (and labels) of that view, gripper out of the picture.
    pub depth: DepthImage,
    /// Object points seen in that view, world frame, voxel-downsampled.
    pub cloud: PointCloud,
    /// TSDF fused from `tsdf_views`.
    pub tsdf: Tsdf,
}

/// Observes the scene from `view`, fusing the TSDF from `tsdf_views`
/// (`&[view]` for the single-view test setting; all five for collection).
pub fn observe(
    scene: &Scene,
    framing: &Framing,
    view: usize,
    tsdf_views: &[usize],
    config: &ObserveConfig,
) -> Result<Observation> {
    let (camera, depth) = render_view(scene, framing, view, config, false)?;
    let cloud =
        back_project(&depth, &camera, is_object_label)?.voxel_downsample(config.cloud_voxel_m);
    let mut tsdf = framing.empty_tsdf(&config.tsdf)?;
    for &v in tsdf_views {
        if v == view {
            tsdf.integrate(&depth, &camera, is_object_label)?;
        } else {
            let (c, d) = render_view(scene, framing, v, config, false)?;
            tsdf.integrate(&d, &c, is_object_label)?;
        }
    }
    Ok(Observation {
        view,
        camera,
        depth,
        cloud,
        tsdf,
    })
}
