//! Every ground-truth mode of every library object is physically reachable:
//! a scripted search that uses ground truth (joint axes, handle shapes; in
//! this test only) finds, for each mode, an action that achieves it.

#![allow(clippy::unwrap_used)]

use actaim_objects::categories::INSTANCES_PER_CATEGORY;
use actaim_objects::library::object;
use actaim_objects::modes::{Direction, Mode, all_modes};
use actaim_objects::state::{STATES_PER_INSTANCE, dof_fraction};
use actaim_objects::{Category, JointKind, ObjectSpec};
use actaim_sim::action::rotation_from_approach;
use actaim_sim::scene::ObjectShape;
use actaim_sim::{Action, ObjectModel, Scene, SimConfig, execute};
use glam::Vec3;
use parry3d::query::Ray;

/// Spec links moved by DoF `dof` (its child and every descendant).
fn moving_links(spec: &ObjectSpec, dof: usize) -> Vec<usize> {
    let joint = spec.dofs().nth(dof).unwrap();
    let mut names = vec![joint.child.clone()];
    let mut i = 0;
    while i < names.len() {
        for j in &spec.joints {
            if j.parent == names[i] {
                names.push(j.child.clone());
            }
        }
        i += 1;
    }
    spec.links
        .iter()
        .enumerate()
        .filter(|(_, l)| names.contains(&l.name))
        .map(|(k, _)| k)
        .collect()
}

/// The state with the most room for `mode`.
fn best_state(mode: Mode) -> u32 {
    let room = |s: u32| {
        let f = dof_fraction(s, mode.dof);
        match mode.direction {
            Direction::Increase => 1.0 - f,
            Direction::Decrease => f,
        }
    };
    (0..STATES_PER_INSTANCE)
        .max_by(|a, b| room(*a).total_cmp(&room(*b)))
        .unwrap()
}

/// Where the surface of `shape` is first met coming along `dir` towards `target`.
fn surface_point(shape: &ObjectShape, target: Vec3, dir: Vec3) -> Option<Vec3> {
    let ray = Ray::new(target - dir * 2.0, dir);
    let toi = shape
        .shape
        .cast_ray(&shape.world_from_shape, &ray, 4.0, true)?;
    Some(ray.point_at(toi))
}

/// Candidate actions for `mode`: grasp-and-move on handles, then pushes on
/// every moving shape, each moving along the point's motion direction.
fn candidates(scene: &Scene, spec: &ObjectSpec, mode: Mode) -> Vec<Action> {
    let joint = spec.dofs().nth(mode.dof).unwrap();
    let (anchor, axis) = scene.dof_axis_world(mode.dof).unwrap();
    let sign = if mode.direction == Direction::Increase {
        1.0
    } else {
        -1.0
    };
    let motion = |x: Vec3| -> Vec3 {
        let m = match joint.kind {
            JointKind::Prismatic => axis,
            _ => axis.cross(x - anchor),
        };
        (m * sign).normalize_or_zero()
    };
    let links = moving_links(spec, mode.dof);
    let shapes: Vec<ObjectShape> = scene
        .object_shapes()
        .into_iter()
        .filter(|s| links.contains(&s.link))
        .collect();
    let name = |s: &ObjectShape| {
        s.shape_index
            .map(|i| spec.links[s.link].shapes[i].name.as_str())
            .unwrap_or("")
    };
    let mut out = Vec::new();
    let mut ordered: Vec<&ObjectShape> = shapes.iter().filter(|s| name(s) == "handle").collect();
    ordered.extend(shapes.iter().filter(|s| name(s) != "handle"));
    for s in ordered {
        let rot = s.world_from_shape.rotation;
        let aabb = s.shape.compute_local_aabb();
        let half = aabb.half_extents();
        let local_center = aabb.center();
        let axes = [rot * Vec3::X, rot * Vec3::Y, rot * Vec3::Z];
        let longest = (0..3).max_by(|a, b| half[*a].total_cmp(&half[*b])).unwrap();
        let offsets = [0.0f32, 0.5, -0.5];
        for &off in &offsets {
            let c = s.world_from_shape * (local_center + Vec3::AXES[longest] * half[longest] * off);
            let m = motion(c);
            if m == Vec3::ZERO {
                continue;
            }
            // Grasp across the thinnest side, approaching along each axis.
            if name(s) == "handle" {
                for (k, a) in axes.iter().enumerate() {
                    for a in [*a, -*a] {
                        let others: Vec<usize> = (0..3).filter(|&i| i != k).collect();
                        let thin = *others
                            .iter()
                            .min_by(|x, y| half[**x].total_cmp(&half[**y]))
                            .unwrap();
                        if let Some(p) = surface_point(s, c, a) {
                            out.push(Action::new(p, rotation_from_approach(a, axes[thin]), m));
                        }
                    }
                }
            }
            // Push: approach along the motion, fingertips on the surface.
            for hint in [Vec3::Z, Vec3::Y] {
                if let Some(p) = surface_point(s, c, m) {
                    out.push(Action::new(p, rotation_from_approach(m, hint), m));
                }
            }
        }
    }
    out
}

fn check_category(category: Category) {
    let config = SimConfig::default();
    let mut failures = Vec::new();
    for instance in 0..INSTANCES_PER_CATEGORY {
        let spec = object(category, instance).unwrap();
        let model = ObjectModel::from_spec(&spec, &config).unwrap();
        failures.extend(unreachable_modes(&model, &config));
    }
    assert!(
        failures.is_empty(),
        "unreachable modes:\n{}",
        failures.join("\n")
    );
}

/// The modes of `model` the scripted search cannot achieve.
fn unreachable_modes(model: &ObjectModel, config: &SimConfig) -> Vec<String> {
    let spec = &model.spec;
    let mut failures = Vec::new();
    {
        for mode in all_modes(model.dof_count()) {
            let state = best_state(mode);
            let probe = Scene::new(model, state, config).unwrap();
            let cands = candidates(&probe, spec, mode);
            let tried = cands.iter().take(150).position(|a| {
                let mut scene = Scene::new(model, state, config).unwrap();
                execute(&mut scene, a).is_ok_and(|o| o.mode == Some(mode))
            });
            if std::env::var("MODES_DEBUG").is_ok() {
                eprintln!(
                    "{} {mode} state {state}: {} candidates, success at {tried:?}",
                    spec.name,
                    cands.len()
                );
            }
            let found = tried.is_some();
            if !found {
                failures.push(format!("{} state {state} mode {mode}", spec.name));
            }
        }
    }
    failures
}

#[test]
fn a_partnet_mobility_style_cabinet_has_every_mode_reachable() {
    let dir = tempfile::tempdir().unwrap();
    let path = actaim_objects::testing::write_partnet_like_cabinet(dir.path(), "7001").unwrap();
    let config = SimConfig::default();
    let model = ObjectModel::from_urdf_file(&path, &config).unwrap();
    let failures = unreachable_modes(&model, &config);
    assert!(
        failures.is_empty(),
        "unreachable modes:\n{}",
        failures.join("\n")
    );
}

/// By hand, on real files: `ACTAIM_URDF_DIR=DIR cargo test --release -p
/// actaim-sim --test modes_reachable -- --ignored` searches every object of
/// a PartNet-Mobility folder (e.g. ../shared/fixtures/partnet-mobility).
#[test]
#[ignore = "needs ACTAIM_URDF_DIR, a folder of real objects"]
fn every_mode_of_a_folder_of_real_objects_is_reachable() {
    let dir = std::env::var_os("ACTAIM_URDF_DIR").expect("set ACTAIM_URDF_DIR");
    let config = SimConfig::default();
    let mut failures = Vec::new();
    for o in actaim_objects::folder::scan_folder(std::path::Path::new(&dir)).unwrap() {
        let model = ObjectModel::from_urdf_file(&o.urdf, &config).unwrap();
        let missed = unreachable_modes(&model, &config);
        eprintln!(
            "{}: {} of {} modes reachable",
            o.id,
            2 * model.dof_count() - missed.len(),
            2 * model.dof_count()
        );
        failures.extend(missed.into_iter().map(|m| format!("{}: {m}", o.id)));
    }
    assert!(
        failures.is_empty(),
        "unreachable modes:\n{}",
        failures.join("\n")
    );
}

macro_rules! category_tests {
    ($($name:ident => $cat:expr),* $(,)?) => {
        $(#[test] fn $name() { check_category($cat); })*
    };
}

category_tests! {
    faucet_modes_are_reachable => Category::Faucet,
    table_modes_are_reachable => Category::Table,
    storage_furniture_modes_are_reachable => Category::StorageFurniture,
    door_modes_are_reachable => Category::Door,
    window_modes_are_reachable => Category::Window,
    refrigerator_modes_are_reachable => Category::Refrigerator,
    box_modes_are_reachable => Category::Box,
    trash_can_modes_are_reachable => Category::TrashCan,
    safe_modes_are_reachable => Category::Safe,
    kitchen_pot_modes_are_reachable => Category::KitchenPot,
    kettle_modes_are_reachable => Category::Kettle,
    switch_modes_are_reachable => Category::Switch,
}
