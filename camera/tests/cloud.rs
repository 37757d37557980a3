//! Point clouds: back-projected points lie on the surfaces, downsampling
//! reduces and stays near them, PLY output.

mod common;

use actaim_camera::testing::{demo_cabinet_camera, demo_cabinet_scene, labels};
use actaim_camera::{DepthImage, PointCloud, back_project, render};

#[test]
fn back_projected_points_lie_on_the_surface() {
    let scene = demo_cabinet_scene();
    for view in [0, 2, 4] {
        let camera = demo_cabinet_camera(view, 96, 96).expect("camera");
        let image = render(&scene, &camera);
        let cloud = back_project(&image, &camera, |_| true).expect("cloud");
        assert_eq!(cloud.len(), image.hit_count());
        assert!(cloud.len() > 1000);
        for (p, label) in cloud.points_world.iter().zip(&cloud.labels) {
            let d = common::distance_to_scene(&scene, *p, |l| l == *label);
            assert!(
                d < 1e-3,
                "view {view}: point {p} is {d} m from label {label}"
            );
        }
    }
}

#[test]
fn keep_filters_labels() {
    let scene = demo_cabinet_scene();
    let camera = demo_cabinet_camera(2, 64, 64).expect("camera");
    let image = render(&scene, &camera);
    let all = back_project(&image, &camera, |_| true).expect("cloud");
    let doors = back_project(&image, &camera, |l| {
        l == labels::LEFT_DOOR || l == labels::RIGHT_DOOR
    })
    .expect("cloud");
    assert!(!doors.is_empty() && doors.len() < all.len());
    assert!(
        doors
            .labels
            .iter()
            .all(|l| *l == labels::LEFT_DOOR || *l == labels::RIGHT_DOOR)
    );
}

#[test]
fn mismatched_image_is_an_error() {
    let camera = demo_cabinet_camera(2, 64, 64).expect("camera");
    assert!(back_project(&DepthImage::empty(32, 64), &camera, |_| true).is_err());
    let mut broken = DepthImage::empty(64, 64);
    broken.label.pop();
    assert!(back_project(&broken, &camera, |_| true).is_err());
}

#[test]
fn voxel_downsample_reduces_and_stays_near_the_surface() {
    let scene = demo_cabinet_scene();
    let camera = demo_cabinet_camera(1, 128, 128).expect("camera");
    let image = render(&scene, &camera);
    let cloud = back_project(&image, &camera, |_| true).expect("cloud");
    let voxel_m = 0.05;
    let small = cloud.voxel_downsample(voxel_m);
    assert!(
        small.len() * 3 < cloud.len(),
        "{} of {}",
        small.len(),
        cloud.len()
    );
    assert!(small.len() > 100);
    assert_eq!(small.len(), small.labels.len());
    for p in &small.points_world {
        let d = common::distance_to_scene(&scene, *p, |_| true);
        assert!(d < 0.5 * voxel_m * 3f32.sqrt(), "{p} is {d} m off");
    }
    // No two output points share a voxel; the same input gives the same output.
    let again = cloud.voxel_downsample(voxel_m);
    assert_eq!(small, again);
    let mut keys: Vec<[i64; 3]> = small
        .points_world
        .iter()
        .map(|p| {
            let q = (*p / voxel_m).floor();
            [q.x as i64, q.y as i64, q.z as i64]
        })
        .collect();
    let n = keys.len();
    keys.dedup();
    assert_eq!(keys.len(), n);
    // Non-positive voxel sizes leave the cloud alone.
    assert_eq!(cloud.voxel_downsample(0.0), cloud);
}

#[test]
fn writes_ascii_ply() {
    let cloud = PointCloud {
        points_world: vec![
            glam::Vec3::new(1.0, 2.0, 3.5),
            glam::Vec3::new(-1.0, 0.0, 0.25),
        ],
        labels: vec![4, 0],
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("cloud.ply");
    cloud.write_ply(&path).expect("write");
    let text = std::fs::read_to_string(&path).expect("read");
    assert!(text.starts_with("ply\nformat ascii 1.0\nelement vertex 2\n"));
    assert!(text.contains("property ushort label\nend_header\n"));
    assert!(text.ends_with("1 2 3.5 4\n-1 0 0.25 0\n"), "{text}");
    assert!(
        cloud
            .write_ply(dir.path().join("missing/dir/x.ply"))
            .is_err()
    );
}
