//! Depth pictures on disk.

use actaim_camera::testing::{demo_cabinet_camera, demo_cabinet_scene};
use actaim_camera::{
    DepthImage, Error, load_depth_png16, render, save_depth_colormap_png, save_depth_png16,
};

#[test]
fn png16_round_trip_within_a_millimetre() {
    let image = render(
        &demo_cabinet_scene(),
        &demo_cabinet_camera(3, 128, 128).expect("camera"),
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("depth.png");
    save_depth_png16(&path, &image).expect("save");
    let loaded = load_depth_png16(&path).expect("load");
    assert_eq!((loaded.width, loaded.height), (128, 128));
    assert!(image.hit_count() > 1000);
    for k in 0..image.pixel_count() {
        let (a, b) = (image.depth_m[k], loaded.depth_m[k]);
        assert_eq!(a > 0.0, b > 0.0);
        assert!((a - b).abs() <= 0.0005 + 1e-6, "{a} vs {b}");
        assert_eq!(
            loaded.label[k],
            if a > 0.0 {
                actaim_camera::picture::LABEL_LOADED_HIT
            } else {
                0
            }
        );
    }
}

#[test]
fn colormap_is_rgb_with_black_background() {
    let image = render(
        &demo_cabinet_scene(),
        &demo_cabinet_camera(2, 64, 48).expect("camera"),
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("depth_turbo.png");
    save_depth_colormap_png(&path, &image).expect("save");
    let rgb = image::open(&path).expect("open").into_rgb8();
    assert_eq!(rgb.dimensions(), (64, 48));
    for (k, pixel) in rgb.pixels().enumerate() {
        let black = pixel.0 == [0, 0, 0];
        assert_eq!(black, image.depth_m[k] == 0.0, "pixel {k}");
    }
    // A png16 loader refuses the colour picture.
    assert!(matches!(
        load_depth_png16(&path),
        Err(Error::NotDepthPng16 { .. })
    ));
}

#[test]
fn bad_inputs_are_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let empty = DepthImage::empty(0, 5);
    assert!(matches!(
        save_depth_png16(dir.path().join("e.png"), &empty),
        Err(Error::EmptyImage { .. })
    ));
    assert!(save_depth_colormap_png(dir.path().join("e.png"), &empty).is_err());
    let missing = dir.path().join("nope.png");
    let err = load_depth_png16(&missing).expect_err("missing file");
    assert!(format!("{err}").contains("nope.png"));
    let mut far = DepthImage::empty(2, 1);
    far.depth_m = vec![100.0, 0.0001];
    far.label = vec![1, 1];
    let path = dir.path().join("far.png");
    save_depth_png16(&path, &far).expect("save");
    let loaded = load_depth_png16(&path).expect("load");
    assert_eq!(loaded.depth_m, vec![65.535, 0.001]);
}
