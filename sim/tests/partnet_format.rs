//! A URDF written as PartNet-Mobility writes them (see `common/partnet.rs`)
//! loads, stands upright with its front at +x, weighs what its volume
//! weighs, is seen through its visual meshes (hollow where it is hollow),
//! and loads from the convex cache the second time with the same shapes.

#![allow(clippy::unwrap_used)]

use actaim_camera::{Camera, render};
use actaim_objects::Front;
use actaim_objects::testing as partnet;
use actaim_objects::urdf_import::{DEFAULT_DENSITY_KG_PER_M3, load_urdf};
use actaim_sim::{ConvexCache, Framing, ObjectModel, ObserveConfig, Scene, SimConfig, render_view};
use glam::{Quat, Vec3, Vec4};
use parry3d::math::Pose;

/// One cache for the tests that do not test it: the cabinet is decomposed
/// once per run of this file (the debug build decomposes slowly).
fn shared() -> ConvexCache {
    static DIR: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    ConvexCache::in_dir(DIR.get_or_init(|| tempfile::tempdir().unwrap()).path())
}

fn load(cache: &ConvexCache) -> (tempfile::TempDir, ObjectModel) {
    let dir = tempfile::tempdir().unwrap();
    let path = partnet::write_partnet_like_cabinet(dir.path(), "7001").unwrap();
    let urdf = load_urdf(&path).unwrap();
    let model = ObjectModel::from_urdf_with_cache(&urdf, &SimConfig::default(), cache).unwrap();
    (dir, model)
}

fn dof_of(model: &ObjectModel, joint: &str) -> usize {
    model.spec.dofs().position(|j| j.name == joint).unwrap()
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol
}

#[test]
fn it_stands_upright_on_the_ground_with_its_front_at_plus_x() {
    let (_dir, model) = load(&shared());
    let placement = model.placement.clone().unwrap();
    assert_eq!(placement.front, Front::MinusX);
    assert_eq!(placement.rule, "partnet-mobility");
    let config = SimConfig::default();
    let scene = Scene::new(&model, 0, &config).unwrap();
    let (min, max) = scene.seen_bounds();
    // 0.8 m tall (mesh y is up), 0.6 m wide (mesh x is across), resting on
    // z = 0 and centred.
    assert!((min.z).abs() < 1e-5, "{min}");
    assert!(((max.z - min.z) - 0.8).abs() < 1e-4, "{min} {max}");
    assert!(((max.y - min.y) - 0.6).abs() < 1e-4, "{min} {max}");
    assert!((min.x + max.x).abs() < 1e-5 && (min.y + max.y).abs() < 1e-5);
    // The drawer slides out towards the cameras (+x); the door's hinge is
    // vertical.
    let (_, drawer_axis) = scene.dof_axis_world(dof_of(&model, "joint_1")).unwrap();
    assert!(close(drawer_axis, Vec3::X, 1e-5), "{drawer_axis}");
    let (_, hinge_axis) = scene.dof_axis_world(dof_of(&model, "joint_0")).unwrap();
    assert!(hinge_axis.z.abs() > 1.0 - 1e-5, "{hinge_axis}");
}

#[test]
fn link_poses_compose_every_joint_origin_the_root_included() {
    let (_dir, model) = load(&shared());
    let config = SimConfig::default();
    let scene = Scene::new(&model, 3, &config).unwrap();
    let q = scene.positions();
    let (door_q, drawer_q) = (q[dof_of(&model, "joint_0")], q[dof_of(&model, "joint_1")]);
    assert!(door_q > 0.1 && drawer_q > 0.05, "state 3 opens both: {q:?}");
    // By hand: world <- placement <- root joint (rpy) <- joint origin <- motion.
    let [r, p, y] = partnet::ROOT_RPY;
    let root = Pose::from_parts(Vec3::ZERO, rpy(r, p, y));
    let carcass = model.world_from_urdf * root;
    let drawer = carcass * Pose::translation(0.0, 0.0, drawer_q);
    let hinge = Vec3::from(partnet::HINGE);
    let door = carcass
        * Pose::from_parts(hinge, Quat::IDENTITY)
        * Pose::from_parts(Vec3::ZERO, Quat::from_axis_angle(-Vec3::Y, door_q));
    // The placement itself: half a turn about z, then a shift.
    let turn = model.world_from_urdf.rotation;
    assert!(same_rotation(
        turn,
        Quat::from_rotation_z(std::f32::consts::PI)
    ));
    let expected = [("link_2", carcass), ("link_1", drawer), ("link_0", door)];
    let poses = scene.link_poses();
    for (name, want) in expected {
        let link = model
            .spec
            .links
            .iter()
            .position(|l| l.name == name)
            .unwrap();
        let (_, got) = poses.iter().find(|(l, _)| *l == link).unwrap();
        assert!(
            close(got.translation, want.translation, 1e-5)
                && same_rotation(got.rotation, want.rotation),
            "{name}: {got:?} vs {want:?}"
        );
    }
}

/// Whether two unit quaternions are one rotation (q and -q are), to 1e-5.
fn same_rotation(a: Quat, b: Quat) -> bool {
    let d = |q: Quat| (Vec4::from(a) - Vec4::from(q)).abs().max_element();
    d(b).min(d(-b)) < 1e-5
}

/// Fixed-axis roll-pitch-yaw, as URDF defines it: Rz(yaw) Ry(pitch) Rx(roll).
fn rpy(roll: f32, pitch: f32, yaw: f32) -> Quat {
    Quat::from_rotation_z(yaw) * Quat::from_rotation_y(pitch) * Quat::from_rotation_x(roll)
}

#[test]
fn a_link_without_inertial_weighs_its_collision_volume() {
    let (_dir, model) = load(&shared());
    let drawer = model.spec.link("link_1").unwrap().mass_kg;
    let expected = partnet::drawer_volume_m3() * DEFAULT_DENSITY_KG_PER_M3;
    // The decomposition's hulls are a little off the boards' exact volume.
    assert!(
        (drawer / expected - 1.0).abs() < 0.25,
        "{drawer} kg vs {expected} kg"
    );
    let scene = Scene::new(&model, 0, &SimConfig::default()).unwrap();
    let simulated = scene.simulated_masses()[dof_of(&model, "joint_1")];
    assert!(
        (simulated - drawer).abs() < 1e-3 * drawer,
        "{simulated} vs {drawer}"
    );
}

#[test]
fn the_camera_sees_the_front_and_an_open_drawer_is_hollow() {
    let (_dir, model) = load(&shared());
    let config = SimConfig::default();
    let observe = ObserveConfig::default();
    let framing = Framing::of(&model, &config, &observe).unwrap();
    let median = |fractions: &[f32]| {
        let scene = Scene::with_fractions(&model, fractions, &config).unwrap();
        let (_, image) = render_view(&scene, &framing, 2, &observe, false).unwrap();
        let mut d: Vec<f32> = image.depth_m.iter().copied().filter(|&d| d > 0.0).collect();
        d.sort_by(f32::total_cmp);
        d[d.len() / 2]
    };
    let drawer = dof_of(&model, "joint_1");
    let mut open = vec![0.0; model.dof_count()];
    open[drawer] = 1.0;
    let (closed_m, open_m) = (median(&[0.0, 0.0]), median(&open));
    assert!(
        open_m < closed_m - 0.01,
        "closed {closed_m} m, open {open_m} m"
    );

    // Straight down into the open drawer: its floor, not a lid of hulls.
    let scene = Scene::with_fractions(&model, &open, &config).unwrap();
    let (min, max) = scene.seen_bounds();
    // In the world the drawer's middle is 0.35 m out of the carcass's front
    // (0.25 m from its middle) at half its depth.
    let front_x = max.x;
    let inside = Vec3::new(front_x - 0.20, 0.5 * (min.y + max.y), 0.0);
    let floor_z = 0.4 + partnet::DRAWER_FLOOR_Y; // mesh y + half the height
    let eye = Vec3::new(inside.x, inside.y, 2.0);
    let camera = Camera::look_at(eye, inside, Vec3::X, 9, 9, 0.05).unwrap();
    let image = render(&scene.render_scene(false), &camera);
    let depth = image.depth_at(4, 4).unwrap();
    assert!(
        (eye.z - depth - floor_z).abs() < 0.01,
        "seen at z = {} m, the drawer floor is at {floor_z} m",
        eye.z - depth
    );
}

#[test]
fn the_second_load_reads_the_cache_and_builds_the_same_shapes() {
    let cache_dir = tempfile::tempdir().unwrap();
    let cache = ConvexCache::in_dir(cache_dir.path());
    let (_a, first) = load(&cache);
    let entries = std::fs::read_dir(cache_dir.path()).unwrap().count();
    // One entry per distinct collision mesh file.
    assert_eq!(entries, 11);
    let (_b, second) = load(&cache);
    assert_eq!(
        std::fs::read_dir(cache_dir.path()).unwrap().count(),
        entries
    );
    let (_c, uncached) = load(&ConvexCache::disabled());
    let config = SimConfig::default();
    let shapes = |m: &ObjectModel| {
        Scene::new(m, 0, &config)
            .unwrap()
            .object_shapes()
            .iter()
            .map(|s| {
                let aabb = s.shape.compute_aabb(&s.world_from_shape);
                (s.link, aabb.mins.to_array(), aabb.maxs.to_array())
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(shapes(&first), shapes(&second));
    assert_eq!(shapes(&first), shapes(&uncached));
    let masses = |m: &ObjectModel| m.spec.links.iter().map(|l| l.mass_kg).collect::<Vec<_>>();
    assert_eq!(masses(&first), masses(&second));
}

#[test]
fn a_front_override_turns_the_object_its_way() {
    let dir = tempfile::tempdir().unwrap();
    let path = partnet::write_partnet_like_cabinet(dir.path(), "7002").unwrap();
    let config = SimConfig::default();
    // Claiming the front faces +x leaves the drawer sliding towards -x.
    let model = ObjectModel::from_urdf_file_facing(&path, Some(Front::PlusX), &config).unwrap();
    assert_eq!(model.placement.as_ref().unwrap().rule, "override");
    let scene = Scene::new(&model, 0, &config).unwrap();
    let (_, axis) = scene.dof_axis_world(dof_of(&model, "joint_1")).unwrap();
    assert!(close(axis, -Vec3::X, 1e-5), "{axis}");
}

/// Pushing the closed drawer's and door's fronts inwards leaves both at
/// their lower limits. Without the hard stop (`Scene::hold_limits`) the
/// drawer push drives the drawer 0.26 of its range past its limit (seen
/// with the hold switched off, at c585a55): this test fails then.
#[test]
fn a_closed_drawer_or_door_pushed_inwards_stays_at_its_limit() {
    let (_dir, model) = load(&shared());
    let config = SimConfig::default();
    let scene = Scene::new(&model, 0, &config).unwrap();
    let (min, max) = scene.seen_bounds();
    let mid_y = 0.5 * (min.y + max.y);
    // The drawer is the upper part of the front, the door the lower.
    let drawer = Vec3::new(max.x - 0.01, mid_y + 0.05, min.z + 0.59 * (max.z - min.z));
    let door = Vec3::new(max.x - 0.01, mid_y + 0.1, 0.2);
    for point in [drawer, door] {
        let action = actaim_sim::Action::new(
            point,
            actaim_sim::action::rotation_from_approach(-Vec3::X, Vec3::Z),
            -Vec3::X,
        );
        let mut scene = Scene::new(&model, 0, &config).unwrap();
        let outcome = actaim_sim::execute(&mut scene, &action).unwrap();
        for (dof, after) in scene.fractions().into_iter().enumerate() {
            assert!(
                after > -0.02,
                "pushed at {point}: DoF {dof} went {after} of its range past its lower limit (mode {:?})",
                outcome.mode
            );
        }
    }
}
