//! Camera geometry: projection, look-at, the five frontal views.

use glam::Vec3;

use actaim_camera::{Camera, CameraConfig, VIEW_YAWS_DEG, distance_to_frame, frontal_view};

#[test]
fn pixel_rays_project_back_to_their_pixels() {
    let camera = Camera::look_at(
        Vec3::new(1.0, 2.0, 3.0),
        Vec3::new(0.0, 0.5, 0.2),
        Vec3::Z,
        40,
        30,
        0.9,
    )
    .expect("camera");
    for (u, v) in [(0, 0), (39, 29), (17, 4), (20, 15)] {
        let ray = camera.pixel_ray_camera(u, v);
        assert_eq!(ray.z, -1.0);
        let point = camera.world_from_camera.transform_point(2.5 * ray);
        let (pu, pv, depth) = camera.project(point).expect("in front");
        assert!((pu - (u as f32 + 0.5)).abs() < 1e-3);
        assert!((pv - (v as f32 + 0.5)).abs() < 1e-3);
        assert!((depth - 2.5).abs() < 1e-5);
        assert_eq!(camera.pixel_of(pu, pv), Some((u, v)));
    }
    // The target is at the image centre; behind the camera does not project.
    let (u, v, _) = camera.project(Vec3::new(0.0, 0.5, 0.2)).expect("target");
    assert!((u - 20.0).abs() < 1e-3 && (v - 15.0).abs() < 1e-3);
    assert!(camera.project(Vec3::new(2.0, 3.5, 5.8)).is_none());
    // World up points up in the image (row 0 at the top).
    let (_, v_high, _) = camera.project(Vec3::new(0.0, 0.5, 0.4)).expect("above");
    assert!(v_high < v);
}

#[test]
fn frontal_views_follow_the_paper() {
    let target = Vec3::new(0.0, 0.0, 1.0);
    let distance_m = 1.8;
    for (view, yaw_deg) in VIEW_YAWS_DEG.iter().enumerate() {
        let camera = frontal_view(view, target, distance_m, 128, 128, 1.0).expect("view");
        let eye = camera.eye_world();
        let (yaw, elev) = (yaw_deg.to_radians(), 25_f32.to_radians());
        let want = target
            + distance_m * Vec3::new(elev.cos() * yaw.cos(), elev.cos() * yaw.sin(), elev.sin());
        assert!((eye - want).length() < 1e-5, "view {view}: {eye} vs {want}");
        let (u, v, depth) = camera.project(target).expect("target visible");
        assert!((u - 64.0).abs() < 1e-3 && (v - 64.0).abs() < 1e-3);
        assert!((depth - distance_m).abs() < 1e-5);
    }
    assert!(
        frontal_view(0, target, 1.8, 128, 128, 1.0)
            .expect("v")
            .eye_world()
            .y
            < 0.0
    );
    assert!(frontal_view(5, target, 1.8, 128, 128, 1.0).is_err());
    assert!(frontal_view(2, target, 0.0, 128, 128, 1.0).is_err());
    assert!(frontal_view(2, target, 1.8, 128, 128, 0.0).is_err());
}

#[test]
fn distance_to_frame_fits_the_sphere() {
    let fov = 60_f32.to_radians();
    let radius = 0.5;
    let d = distance_to_frame(radius, fov);
    let camera = frontal_view(2, Vec3::ZERO, d, 100, 100, fov).expect("view");
    // The sphere's silhouette (a tangent cone) stays inside with margin.
    let half_angle = (radius / d).asin();
    assert!(half_angle < 0.5 * fov * 0.95 && half_angle > 0.5 * fov * 0.8);
    for k in 0..16 {
        let a = k as f32 / 16.0 * std::f32::consts::TAU;
        let p = Vec3::new(0.0, radius * a.cos(), radius * a.sin());
        let (u, v, _) = camera.project(p).expect("visible");
        assert!((0.0..100.0).contains(&u) && (0.0..100.0).contains(&v));
    }
    assert_eq!(distance_to_frame(1.0, 0.0), 0.0);
}

#[test]
fn config_defaults_and_validation() {
    let config = CameraConfig::default();
    assert_eq!(
        (config.width, config.height, config.fov_y_deg),
        (128, 128, 60.0)
    );
    assert!(config.validate().is_ok());
    assert!(
        CameraConfig {
            fov_y_deg: 180.0,
            ..config
        }
        .validate()
        .is_err()
    );
    assert!(CameraConfig { width: 0, ..config }.validate().is_err());
}
