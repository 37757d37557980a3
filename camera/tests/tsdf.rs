//! TSDF fusion: the zero crossing lies on the surface.

use glam::Vec3;
use parry3d::math::Pose;
use parry3d::shape::SharedShape;

use actaim_camera::{
    Camera, DepthImage, RenderItem, RenderScene, Tsdf, TsdfConfig, frontal_view, render,
};

/// A wall whose front face is the plane x = `front_x`, facing +x.
fn wall(front_x: f32) -> RenderScene {
    RenderScene {
        items: vec![RenderItem {
            shape: SharedShape::cuboid(0.5, 3.0, 3.0),
            world_from_shape: Pose::translation(front_x - 0.5, 0.0, 0.0),
            label: 1,
        }],
    }
}

/// Linear-interpolated zero crossings of observed values along x columns.
fn x_zero_crossings(tsdf: &Tsdf) -> Vec<f32> {
    let r = tsdf.resolution;
    let mut out = Vec::new();
    for k in 0..r {
        for j in 0..r {
            for i in 0..r - 1 {
                let (Some(a), Some(b)) = (tsdf.value_at(i, j, k), tsdf.value_at(i + 1, j, k))
                else {
                    continue;
                };
                let observed =
                    tsdf.weight_at(i, j, k) > Some(0.0) && tsdf.weight_at(i + 1, j, k) > Some(0.0);
                if observed && a < 0.0 && b >= 0.0 {
                    let xa = tsdf.voxel_center_world(i, j, k).x;
                    out.push(xa + tsdf.voxel_m * a / (a - b));
                }
            }
        }
    }
    out
}

fn views(scene: &RenderScene, which: &[usize]) -> Vec<(DepthImage, Camera)> {
    which
        .iter()
        .map(|&view| {
            let camera = frontal_view(view, Vec3::ZERO, 1.5, 128, 128, 1.0).expect("camera");
            (render(scene, &camera), camera)
        })
        .collect()
}

#[test]
fn zero_crossing_is_within_one_voxel_of_the_surface() {
    let front_x = 0.033;
    let scene = wall(front_x);
    for which in [&[2][..], &[0, 1, 2, 3, 4][..]] {
        let rendered = views(&scene, which);
        let pairs: Vec<(&DepthImage, &Camera)> = rendered.iter().map(|(i, c)| (i, c)).collect();
        let mut tsdf = Tsdf::new_cube(Vec3::ZERO, 0.4, TsdfConfig::default()).expect("tsdf");
        tsdf.fuse(&pairs, |_| true).expect("fuse");
        let crossings = x_zero_crossings(&tsdf);
        // Every (j, k) column crosses once.
        assert_eq!(crossings.len(), 40 * 40, "views {which:?}");
        for x in crossings {
            assert!((x - front_x).abs() < tsdf.voxel_m, "crossing at {x}");
        }
        // Far in front: free (1). Far behind: never observed.
        let trunc_m = tsdf.trunc_m();
        for k in 0..40 {
            for j in 0..40 {
                for i in 0..40 {
                    let x = tsdf.voxel_center_world(i, j, k).x;
                    let value = tsdf.value_at(i, j, k).expect("inside");
                    assert!((-1.0..=1.0).contains(&value));
                    if x > front_x + trunc_m * 1.5 {
                        assert_eq!(value, 1.0);
                    }
                    if x < front_x - trunc_m * 1.01 {
                        assert_eq!(tsdf.weight_at(i, j, k), Some(0.0));
                    }
                }
            }
        }
    }
}

#[test]
fn rejected_labels_and_bad_inputs_change_nothing() {
    let scene = wall(0.0);
    let rendered = views(&scene, &[2]);
    let (image, camera) = &rendered[0];
    let empty = Tsdf::new_cube(Vec3::ZERO, 0.4, TsdfConfig::default()).expect("tsdf");
    let mut tsdf = empty.clone();
    tsdf.integrate(image, camera, |label| label != 1)
        .expect("integrate");
    assert_eq!(tsdf, empty);
    assert!(
        tsdf.integrate(&DepthImage::empty(8, 8), camera, |_| true)
            .is_err()
    );
    assert_eq!(tsdf, empty);
    assert_eq!(tsdf.as_slice().len(), 40 * 40 * 40);
    assert_eq!(tsdf.index(1, 2, 3), Some(1 + 40 * (2 + 40 * 3)));
    assert_eq!(tsdf.index(40, 0, 0), None);
    let bad = TsdfConfig {
        resolution: 0,
        ..TsdfConfig::default()
    };
    assert!(Tsdf::new_cube(Vec3::ZERO, 0.4, bad).is_err());
    assert!(Tsdf::new_cube(Vec3::ZERO, -1.0, TsdfConfig::default()).is_err());
}
