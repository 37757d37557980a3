//! Rendering: analytic depths, labels, background, filtering, determinism
//! and agreement with the brute-force reference.

mod common;

use glam::{Quat, Vec3};
use parry3d::math::Pose;
use parry3d::shape::SharedShape;

use actaim_camera::testing::{demo_cabinet_camera, demo_cabinet_scene};
use actaim_camera::{
    Camera, RenderItem, RenderScene, frontal_view, render, render_filtered, render_reference,
};

const WALL: u16 = 7;
const CUBE: u16 = 9;

/// A tilted wall (huge thin box) 4 m away and an axis-aligned cube at 2 m.
fn wall_and_cube() -> (RenderScene, Vec3, Vec3, Vec3, f32) {
    let tilt = Quat::from_rotation_x(20_f32.to_radians());
    let wall_center = Vec3::new(0.0, 0.0, -4.0);
    let wall_half_thickness = 0.05;
    let cube_center = Vec3::new(0.1, -0.05, -2.0);
    let cube_half = 0.15;
    let scene = RenderScene {
        items: vec![
            RenderItem {
                shape: SharedShape::cuboid(20.0, 20.0, wall_half_thickness),
                world_from_shape: Pose::from_parts(wall_center, tilt),
                label: WALL,
            },
            RenderItem {
                shape: SharedShape::cuboid(cube_half, cube_half, cube_half),
                world_from_shape: Pose::from_translation(cube_center),
                label: CUBE,
            },
        ],
    };
    let wall_normal = tilt * Vec3::Z;
    let wall_point = wall_center + wall_half_thickness * wall_normal;
    (scene, wall_normal, wall_point, cube_center, cube_half)
}

/// Analytic world-frame slab intersection with an axis-aligned box.
fn ray_box(origin: Vec3, dir: Vec3, center: Vec3, half: f32) -> Option<f32> {
    let lo = center - Vec3::splat(half);
    let hi = center + Vec3::splat(half);
    let (mut t0, mut t1) = (0.0_f32, f32::INFINITY);
    for a in 0..3 {
        let (ta, tb) = ((lo[a] - origin[a]) / dir[a], (hi[a] - origin[a]) / dir[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    (t0 <= t1).then_some(t0)
}

fn off_axis_camera(width: u32, height: u32) -> Camera {
    Camera::look_at(
        Vec3::new(0.4, 0.3, 0.5),
        Vec3::new(0.0, 0.0, -2.0),
        Vec3::Y,
        width,
        height,
        50_f32.to_radians(),
    )
    .expect("valid camera")
}

#[test]
fn depth_matches_analytic_plane_and_cube() {
    let (scene, n, p0, cube_center, cube_half) = wall_and_cube();
    let camera = off_axis_camera(96, 80);
    let image = render(&scene, &camera);
    let eye = camera.eye_world();
    let (mut cube_pixels, mut wall_pixels) = (0, 0);
    for v in 0..camera.height {
        for u in 0..camera.width {
            let dir = camera.pixel_ray_world(u, v);
            let t_wall = n.dot(p0 - eye) / n.dot(dir);
            assert!(t_wall > 0.0 && n.dot(dir) < 0.0);
            let t_cube = ray_box(eye, dir, cube_center, cube_half);
            let (want_depth, want_label) = match t_cube {
                Some(t) if t < t_wall => (t, CUBE),
                _ => (t_wall, WALL),
            };
            let depth = image.depth_at(u, v).expect("every pixel sees the wall");
            // Skip the rare pixel whose ray grazes the cube's silhouette.
            let near_edge = {
                let grown = ray_box(eye, dir, cube_center, cube_half + 1e-4);
                let shrunk = ray_box(eye, dir, cube_center, cube_half - 1e-4);
                grown.is_some() != shrunk.is_some()
            };
            if near_edge {
                continue;
            }
            assert!(
                (depth - want_depth).abs() < 1e-3,
                "pixel ({u},{v}): {depth} vs {want_depth}"
            );
            assert_eq!(image.label_at(u, v), Some(want_label), "pixel ({u},{v})");
            if want_label == CUBE {
                cube_pixels += 1;
            } else {
                wall_pixels += 1;
            }
        }
    }
    assert!(cube_pixels > 100, "cube covers {cube_pixels} pixels");
    assert!(wall_pixels > 2000, "wall covers {wall_pixels} pixels");
}

#[test]
fn background_is_zero_depth_and_label() {
    let (scene, ..) = wall_and_cube();
    let cube_only = RenderScene {
        items: scene.items[1..].to_vec(),
    };
    let camera = off_axis_camera(64, 64);
    let image = render(&cube_only, &camera);
    let hits = image.hit_count();
    assert!(hits > 50 && hits < 64 * 64 / 2, "{hits} hits");
    for (d, l) in image.depth_m.iter().zip(&image.label) {
        assert_eq!(*d == 0.0, *l == 0, "depth {d} label {l}");
        if *l != 0 {
            assert_eq!(*l, CUBE);
            assert!((2.0..3.0).contains(d), "{d}");
        }
    }
}

#[test]
fn filtered_items_are_invisible() {
    let (scene, ..) = wall_and_cube();
    let camera = off_axis_camera(64, 64);
    let image = render_filtered(&scene, &camera, |label| label != CUBE);
    assert!(image.label.iter().all(|l| *l == WALL));
    assert!(image.depth_m.iter().all(|d| *d > 3.0));
}

#[test]
fn same_inputs_give_bit_identical_images() {
    let scene = demo_cabinet_scene();
    let camera = demo_cabinet_camera(1, 128, 128).expect("camera");
    let a = render(&scene, &camera);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let b = pool.install(|| render(&scene, &camera));
    let c = render(&scene, &camera);
    for other in [&b, &c] {
        assert_eq!(a.label, other.label);
        assert!(
            a.depth_m
                .iter()
                .zip(&other.depth_m)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
    }
}

#[test]
fn renders_at_320() {
    let scene = demo_cabinet_scene();
    let small = render(&scene, &demo_cabinet_camera(2, 128, 128).expect("camera"));
    let large = render(&scene, &demo_cabinet_camera(2, 320, 320).expect("camera"));
    assert_eq!((large.width, large.height), (320, 320));
    assert!(large.is_consistent());
    let small_fraction = small.hit_count() as f32 / small.pixel_count() as f32;
    let large_fraction = large.hit_count() as f32 / large.pixel_count() as f32;
    assert!(small_fraction > 0.2, "{small_fraction}");
    assert!((small_fraction - large_fraction).abs() < 0.02);
    // Every cabinet part shows in the frontal view.
    for label in 1..=5 {
        assert!(large.label.contains(&label), "label {label} missing");
    }
}

#[test]
fn rect_splatting_matches_brute_force() {
    for seed in [1_u64, 2, 3] {
        let scene = common::random_scene(seed, 30);
        let mut cameras = vec![
            Camera::look_at(Vec3::new(2.5, 0.3, 0.8), Vec3::ZERO, Vec3::Z, 80, 64, 1.0)
                .expect("camera"),
            // Inside the cloud of shapes: some straddle the camera plane.
            Camera::look_at(
                Vec3::new(0.1, 0.2, 0.0),
                Vec3::new(-1.0, 0.0, 0.2),
                Vec3::Z,
                64,
                64,
                1.4,
            )
            .expect("camera"),
        ];
        for view in 0..5 {
            cameras.push(frontal_view(view, Vec3::ZERO, 2.0, 48, 48, 1.0).expect("camera"));
        }
        for camera in &cameras {
            let fast = render(&scene, camera);
            let slow = render_reference(&scene, camera);
            assert!(fast.hit_count() > 100);
            for k in 0..fast.pixel_count() {
                assert_eq!(fast.label[k], slow.label[k], "seed {seed} pixel {k}");
                assert!(
                    fast.depth_m[k].to_bits() == slow.depth_m[k].to_bits(),
                    "seed {seed} pixel {k}: {} vs {}",
                    fast.depth_m[k],
                    slow.depth_m[k]
                );
            }
        }
    }
}

#[test]
fn invalid_cameras_render_nothing_without_panicking() {
    let scene = demo_cabinet_scene();
    let mut camera = demo_cabinet_camera(2, 32, 32).expect("camera");
    camera.fov_y_rad = 0.0;
    let image = render(&scene, &camera);
    assert_eq!((image.width, image.height, image.hit_count()), (32, 32, 0));
    camera.width = 0;
    assert_eq!(render(&scene, &camera).pixel_count(), 0);
    assert!(Camera::new(0, 10, 1.0, Pose::IDENTITY).is_err());
    assert!(Camera::new(10, 10, 3.2, Pose::IDENTITY).is_err());
    assert!(Camera::look_at(Vec3::ONE, Vec3::ONE, Vec3::Z, 8, 8, 1.0).is_err());
    assert!(Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Z, 8, 8, 1.0).is_err());
}
