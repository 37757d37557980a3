//! The measured workloads behind `actaim bench sim` and `cargo bench -p
//! actaim-sim`: one place, so that the CLI's table and criterion time the
//! same thing. Everything runs on one thread (a one-thread rayon pool), so
//! the figures are per core.

use std::time::{Duration, Instant};

use actaim_camera::{Camera, CameraConfig, DepthImage, render, render_reference};
use actaim_objects::Category;
use actaim_objects::library::object;
use glam::Vec3;
use serde::Serialize;

use crate::action::{Action, rotation_from_approach};
use crate::config::SimConfig;
use crate::episode::execute;
use crate::error::{Error, Result};
use crate::model::ObjectModel;
use crate::observe::{Framing, ObserveConfig, is_object_label, render_view};
use crate::scene::Scene;

/// The benchmark cabinet: storage_furniture instance 0 (a column of three
/// drawers with bar handles), and an action that grasps the top drawer's
/// handle and pulls it.
pub struct CabinetWorkload {
    /// The cabinet.
    pub model: ObjectModel,
    /// Default simulation settings.
    pub config: SimConfig,
    /// Grasp the first handle from the front, pull along +x.
    pub action: Action,
    /// The cameras' framing.
    pub framing: Framing,
}

impl CabinetWorkload {
    /// Builds the workload.
    pub fn new() -> Result<Self> {
        let config = SimConfig::default();
        let spec = object(Category::StorageFurniture, 0)?;
        let model = ObjectModel::from_spec(&spec, &config)?;
        let scene = Scene::new(&model, 0, &config)?;
        let handle = scene
            .object_shapes()
            .into_iter()
            .find(|s| {
                s.shape_index
                    .is_some_and(|i| spec.links[s.link].shapes[i].name == "handle")
            })
            .ok_or_else(|| Error::InvalidState("benchmark cabinet has no handle".into()))?;
        let aabb = handle.shape.compute_aabb(&handle.world_from_shape);
        let point = Vec3::new(
            aabb.maxs.x,
            0.5 * (aabb.mins.y + aabb.maxs.y),
            0.5 * (aabb.mins.z + aabb.maxs.z),
        );
        let action = Action::new(point, rotation_from_approach(-Vec3::X, Vec3::Z), Vec3::X);
        let framing = Framing::of(&model, &config, &ObserveConfig::default())?;
        Ok(Self {
            model,
            config,
            action,
            framing,
        })
    }

    /// One episode: reset (a fresh scene), approach, close, move, settle.
    pub fn episode(&self) -> Result<bool> {
        let mut scene = Scene::new(&self.model, 0, &self.config)?;
        Ok(execute(&mut scene, &self.action)?.success())
    }

    /// The scene and camera of the front view at `side` x `side` pixels.
    pub fn view(&self, side: u32) -> Result<(actaim_camera::RenderScene, Camera)> {
        let scene = Scene::new(&self.model, 0, &self.config)?;
        let camera_config = CameraConfig {
            width: side,
            height: side,
            ..CameraConfig::default()
        };
        let camera = self.framing.camera(2, &camera_config)?;
        Ok((scene.render_scene(false), camera))
    }

    /// The front view at 128x128, for TSDF fusion.
    pub fn depth128(&self) -> Result<(Camera, DepthImage)> {
        let scene = Scene::new(&self.model, 0, &self.config)?;
        render_view(&scene, &self.framing, 2, &ObserveConfig::default(), false)
    }
}

/// The figures of `actaim bench sim`.
#[derive(Clone, Debug, Serialize)]
pub struct SimBenchReport {
    /// Cabinet episodes (reset, approach, close, move, settle) per second.
    pub episodes_per_s: f64,
    /// Whether the benchmark episode really opened the drawer.
    pub episode_succeeds: bool,
    /// Depth images per second at 128x128.
    pub depth128_images_per_s: f64,
    /// Depth images per second at 320x320.
    pub depth320_images_per_s: f64,
    /// The baseline: one ray per pixel against every shape, 128x128.
    pub depth128_bruteforce_images_per_s: f64,
    /// Milliseconds to fuse one 128x128 view into the 40^3 TSDF.
    pub tsdf_view_ms: f64,
    /// Shapes in the rendered scene.
    pub scene_shapes: usize,
}

/// Calls `f` until `budget` is spent (at least 3 times); returns calls/s.
fn rate(budget: Duration, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    f()?; // warm-up
    let start = Instant::now();
    let mut n = 0u64;
    while n < 3 || start.elapsed() < budget {
        f()?;
        n += 1;
    }
    Ok(n as f64 / start.elapsed().as_secs_f64())
}

/// Runs every workload on one thread for about `budget` each.
pub fn run_sim_bench(budget: Duration) -> Result<SimBenchReport> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| Error::InvalidConfig(format!("thread pool: {e}")))?;
    pool.install(|| {
        let w = CabinetWorkload::new()?;
        let episode_succeeds = w.episode()?;
        let episodes_per_s = rate(budget, || w.episode().map(|_| ()))?;
        let (scene128, cam128) = w.view(128)?;
        let (scene320, cam320) = w.view(320)?;
        let depth128_images_per_s = rate(budget, || {
            std::hint::black_box(render(&scene128, &cam128));
            Ok(())
        })?;
        let depth320_images_per_s = rate(budget, || {
            std::hint::black_box(render(&scene320, &cam320));
            Ok(())
        })?;
        let depth128_bruteforce_images_per_s = rate(budget, || {
            std::hint::black_box(render_reference(&scene128, &cam128));
            Ok(())
        })?;
        let (camera, depth) = w.depth128()?;
        let mut tsdf = w.framing.empty_tsdf(&ObserveConfig::default().tsdf)?;
        let tsdf_per_s = rate(budget, || {
            tsdf.integrate(&depth, &camera, is_object_label)?;
            Ok(())
        })?;
        Ok(SimBenchReport {
            episodes_per_s,
            episode_succeeds,
            depth128_images_per_s,
            depth320_images_per_s,
            depth128_bruteforce_images_per_s,
            tsdf_view_ms: 1000.0 / tsdf_per_s,
            scene_shapes: scene128.items.len(),
        })
    })
}
