//! Observations of a real scene: the gripper is out of the "after" view,
//! the object's pixels and cloud are its own, and rendering is deterministic.

#![allow(clippy::unwrap_used)]

mod common;

use actaim_sim::action::rotation_from_approach;
use actaim_sim::observe::is_object_label;
use actaim_sim::scene::LABEL_GRIPPER;
use actaim_sim::{
    Action, Framing, ObjectModel, ObserveConfig, Scene, SimConfig, execute, observe, render_view,
};
use glam::Vec3;

fn setup() -> (ObjectModel, SimConfig, ObserveConfig, Framing) {
    let sim = SimConfig::default();
    let obs = ObserveConfig::default();
    let model = ObjectModel::from_spec(&common::cabinet(), &sim).unwrap();
    let framing = Framing::of(&model, &sim, &obs).unwrap();
    (model, sim, obs, framing)
}

#[test]
fn depth_images_are_bit_identical_across_runs() {
    let (model, sim, obs, framing) = setup();
    let render = || {
        let scene = Scene::new(&model, 2, &sim).unwrap();
        render_view(&scene, &framing, 1, &obs, false).unwrap().1
    };
    let (a, b) = (render(), render());
    assert!(
        a.hit_count() > 1000,
        "the cabinet fills the view: {} hits",
        a.hit_count()
    );
    assert_eq!(
        a.depth_m.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
        b.depth_m.iter().map(|d| d.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(a.label, b.label);
}

#[test]
fn every_view_sees_the_object_and_the_cloud_lies_within_its_bounds() {
    let (model, sim, obs, framing) = setup();
    let scene = Scene::new(&model, 0, &sim).unwrap();
    let (lo, hi) = scene.object_bounds();
    for view in 0..5 {
        let o = observe(&scene, &framing, view, &[view], &obs).unwrap();
        assert!(o.depth.hit_count() > 500, "view {view}");
        assert!(o.cloud.len() > 100, "view {view}: {} points", o.cloud.len());
        // Observations tell object from background, not one part from another.
        assert!(
            o.depth
                .label
                .iter()
                .all(|&l| l == 0 || l == actaim_camera::LABEL_OBJECT)
        );
        assert!(
            o.cloud
                .labels
                .iter()
                .all(|&l| l == actaim_camera::LABEL_OBJECT)
        );
        for p in &o.cloud.points_world {
            assert!(
                p.cmpge(lo - 0.02).all() && p.cmple(hi + 0.02).all(),
                "{p} outside {lo}..{hi}"
            );
        }
        let (neg, pos) = o.tsdf.as_slice().iter().fold((0, 0), |(n, p), &v| {
            if v < 0.0 {
                (n + 1, p)
            } else if v < 1.0 {
                (n, p + 1)
            } else {
                (n, p)
            }
        });
        assert!(
            neg > 50 && pos > 50,
            "TSDF has both sides of the surface: {neg} {pos}"
        );
    }
}

#[test]
fn the_after_view_leaves_the_gripper_out_and_sees_the_drawer_move() {
    let (model, sim, obs, framing) = setup();
    let mut scene = Scene::new(&model, 0, &sim).unwrap();
    let (_, before) = render_view(&scene, &framing, 2, &obs, false).unwrap();
    let p = Vec3::new(common::DRAWER_HANDLE_FRONT_X, 0.0, common::DRAWER_HANDLE.z);
    let action = Action::new(p, rotation_from_approach(-Vec3::X, Vec3::Z), Vec3::X);
    let out = execute(&mut scene, &action).unwrap();
    assert!(out.success());
    let (_, with) = render_view(&scene, &framing, 2, &obs, true).unwrap();
    let (_, after) = render_view(&scene, &framing, 2, &obs, false).unwrap();
    assert!(
        with.label.contains(&LABEL_GRIPPER),
        "the gripper is visible when asked for"
    );
    assert!(!after.label.contains(&LABEL_GRIPPER));
    assert!(after.label.iter().all(|&l| l == 0 || is_object_label(l)));
    // The drawer came towards the camera: many pixels got nearer.
    let nearer = before
        .depth_m
        .iter()
        .zip(&after.depth_m)
        .filter(|(b, a)| **b > 0.0 && **a > 0.0 && **a < **b - 0.05)
        .count();
    assert!(nearer > 200, "only {nearer} pixels came nearer");
}
