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

/// A rayon pool of one thread: what makes every figure here per core.
pub(crate) fn one_thread_pool() -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| Error::InvalidConfig(format!("thread pool: {e}")))
}

/// Calls `f` until `budget` is spent (at least 3 times); returns calls/s.
pub(crate) fn rate(budget: Duration, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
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
    let pool = one_thread_pool()?;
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

/// What `actaim bench urdf` measures for one URDF file.
#[derive(Clone, Debug, Serialize)]
pub struct UrdfBench {
    /// The object's name.
    pub object: String,
    /// Collision mesh elements.
    pub collision_meshes: usize,
    /// Visual items the camera renders.
    pub visual_items: usize,
    /// Seconds of the first load into an empty convex cache (decomposes
    /// every mesh: the baseline).
    pub cold_load_s: f64,
    /// Median seconds of later loads from that cache.
    pub warm_load_s: f64,
    /// Median seconds of a load with the cache disabled (every mesh
    /// decomposed again, as before the cache existed).
    pub uncached_load_s: f64,
    /// Milliseconds per 128x128 depth image of view 2, closed.
    pub depth128_ms: f64,
}

/// Loads `path` cold, warm (`repeats` times) and uncached (once), on one
/// thread, and times a depth image of it.
pub fn run_urdf_bench(
    path: &std::path::Path,
    front: Option<actaim_objects::Front>,
    repeats: usize,
) -> Result<UrdfBench> {
    let pool = one_thread_pool()?;
    pool.install(|| {
        let config = SimConfig::default();
        let urdf = actaim_objects::urdf_import::load_urdf_facing(path, front)?;
        let dir =
            tempfile::tempdir().map_err(|e| Error::InvalidConfig(format!("temp dir: {e}")))?;
        let cache = crate::ConvexCache::in_dir(dir.path());
        let load = |cache: &crate::ConvexCache| -> Result<(f64, ObjectModel)> {
            let t = Instant::now();
            let m = ObjectModel::from_urdf_with_cache(&urdf, &config, cache)?;
            Ok((t.elapsed().as_secs_f64(), m))
        };
        let (cold_load_s, model) = load(&cache)?;
        let mut warm = Vec::new();
        for _ in 0..repeats.max(1) {
            warm.push(load(&cache)?.0);
        }
        let (uncached_load_s, _) = load(&crate::ConvexCache::disabled())?;
        let observe = ObserveConfig::default();
        let framing = Framing::of(&model, &config, &observe)?;
        let scene = Scene::new(&model, 0, &config)?;
        let images = 20;
        let t = Instant::now();
        for _ in 0..images {
            std::hint::black_box(render_view(&scene, &framing, 2, &observe, false)?);
        }
        let depth128_ms = 1e3 * t.elapsed().as_secs_f64() / f64::from(images);
        Ok(UrdfBench {
            object: model.spec.name.clone(),
            collision_meshes: urdf
                .robot
                .links
                .iter()
                .flat_map(|l| &l.collision)
                .filter(|c| matches!(c.geometry, urdf_rs::Geometry::Mesh { .. }))
                .count(),
            visual_items: scene.render_scene(false).items.len(),
            cold_load_s,
            warm_load_s: median(&mut warm),
            uncached_load_s,
            depth128_ms,
        })
    })
}

fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs.get(xs.len() / 2).copied().unwrap_or(f64::NAN)
}
