//! The action primitive in real physics: grasps by friction, pushes, misses,
//! limits, determinism and rejected actions.

#![allow(clippy::unwrap_used)]

mod common;

use actaim_objects::modes::{Direction, Mode};
use actaim_sim::action::rotation_from_approach;
use actaim_sim::{Action, ActionError, Error, ObjectModel, Scene, SimConfig, execute};
use glam::{Quat, Vec3};

fn model(config: &SimConfig) -> ObjectModel {
    ObjectModel::from_spec(&common::cabinet(), config).expect("test cabinet loads")
}

fn pull_drawer() -> Action {
    let p = Vec3::new(common::DRAWER_HANDLE_FRONT_X, 0.0, common::DRAWER_HANDLE.z);
    // Approach from the front (-x), fingers closing vertically on the bar.
    Action::new(p, rotation_from_approach(-Vec3::X, Vec3::Z), Vec3::X)
}

/// A point on the door's outer face at `along` metres from the hinge, and
/// the face's outward normal, for a door open by `angle` rad.
fn door_face(angle: f32, along: f32) -> (Vec3, Vec3) {
    let dir = Vec3::new(angle.sin(), angle.cos(), 0.0);
    let normal = Vec3::new(angle.cos(), -angle.sin(), 0.0);
    (
        common::HINGE + dir * along + normal * (common::DOOR_THICKNESS / 2.0),
        normal,
    )
}

#[test]
fn pulling_the_drawer_handle_opens_it_by_most_of_the_move() {
    let config = SimConfig::default();
    let mut scene = Scene::new(&model(&config), 0, &config).unwrap();
    let out = execute(&mut scene, &pull_drawer()).unwrap();
    let opened = out.positions_after[0] - out.positions_before[0];
    assert!(
        opened > 0.6 * config.move_distance_m,
        "drawer opened by {opened} m of a {} m pull (grasp width {})",
        config.move_distance_m,
        out.grasp_width_m
    );
    assert!(out.grasp_width_m > 0.01, "fingers closed on the bar");
    assert_eq!(
        out.mode,
        Some(Mode {
            dof: 0,
            direction: Direction::Increase
        })
    );
    assert!(
        (out.positions_after[1] - out.positions_before[1]).abs() < 0.05,
        "door untouched"
    );
}

#[test]
fn pushing_a_half_open_door_shuts_it() {
    let config = SimConfig::default();
    let mut scene = Scene::with_fractions(&model(&config), &[0.0, 0.5], &config).unwrap();
    let angle = scene.positions()[1];
    let (p, normal) = door_face(angle, 0.3);
    let action = Action::new(p, rotation_from_approach(-normal, Vec3::Z), -normal);
    let out = execute(&mut scene, &action).unwrap();
    let closed = out.fractions_before[1] - out.fractions_after[1];
    assert!(closed > 0.2, "door closed by only {closed} of its range");
    assert_eq!(
        out.mode,
        Some(Mode {
            dof: 1,
            direction: Direction::Decrease
        })
    );
}

#[test]
fn a_miss_in_free_space_changes_nothing() {
    let config = SimConfig::default();
    let mut scene = Scene::new(&model(&config), 2, &config).unwrap();
    let action = Action::new(
        Vec3::new(1.5, 1.0, 1.2),
        rotation_from_approach(-Vec3::X, Vec3::Z),
        Vec3::Y,
    );
    let out = execute(&mut scene, &action).unwrap();
    assert!(!out.contact_on_approach);
    for (a, b) in out.positions_before.iter().zip(&out.positions_after) {
        assert!((a - b).abs() < 1e-5, "a joint moved: {a} -> {b}");
    }
    assert_eq!(out.mode, None);
    assert!(out.grasp_width_m < 0.005, "closed on nothing");
}

#[test]
fn limits_hold_under_a_long_pull() {
    let config = SimConfig {
        move_distance_m: 0.6,
        ..SimConfig::default()
    };
    let mut scene = Scene::new(&model(&config), 0, &config).unwrap();
    let out = execute(&mut scene, &pull_drawer()).unwrap();
    assert!(
        out.positions_after[0] <= 0.3 + 0.01,
        "drawer beyond its limit: {}",
        out.positions_after[0]
    );
    assert!(
        out.positions_after[0] > 0.2,
        "drawer barely moved: {}",
        out.positions_after[0]
    );
}

#[test]
fn same_inputs_give_bit_identical_outcomes() {
    let config = SimConfig::default();
    let m = model(&config);
    let run = || {
        let mut scene = Scene::new(&m, 1, &config).unwrap();
        execute(&mut scene, &pull_drawer()).unwrap()
    };
    let (a, b) = (run(), run());
    let bits = |o: &actaim_sim::Outcome| -> Vec<u32> {
        o.positions_after
            .iter()
            .chain(
                o.trajectory
                    .iter()
                    .flat_map(|s| s.palm_position.to_array().to_vec())
                    .collect::<Vec<_>>()
                    .iter(),
            )
            .map(|x| x.to_bits())
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a, b);
}

#[test]
fn bad_actions_are_rejected_before_anything_moves() {
    let config = SimConfig::default();
    let mut scene = Scene::new(&model(&config), 0, &config).unwrap();
    let before = scene.positions();
    let nan = Action::new(Vec3::new(f32::NAN, 0.0, 0.5), Quat::IDENTITY, Vec3::X);
    assert!(matches!(
        execute(&mut scene, &nan),
        Err(Error::InvalidAction(ActionError::NotFinite(_)))
    ));
    let skew = Action::new(
        Vec3::new(0.5, 0.0, 0.5),
        Quat::from_xyzw(0.1, 0.0, 0.0, 0.5),
        Vec3::X,
    );
    let err = execute(&mut scene, &skew).unwrap_err();
    assert!(err.to_string().contains("norm"), "{err}");
    // The gripper would start inside the carcass.
    let inside = Action::new(
        Vec3::new(-0.36, 0.0, 0.6),
        rotation_from_approach(-Vec3::X, Vec3::Z),
        Vec3::X,
    );
    assert!(matches!(
        execute(&mut scene, &inside),
        Err(Error::InvalidAction(ActionError::StartInsideObject(_)))
    ));
    assert_eq!(scene.positions(), before);
}

#[test]
fn initial_states_put_joints_at_their_fractions() {
    let config = SimConfig::default();
    let m = model(&config);
    let s0 = Scene::new(&m, 0, &config).unwrap();
    assert!(s0.positions().iter().all(|q| q.abs() < 1e-5));
    let s1 = Scene::new(&m, 1, &config).unwrap();
    let f = s1.fractions();
    assert!(
        (f[0] - 0.3).abs() < 1e-4 && (f[1] - 0.55).abs() < 1e-4,
        "{f:?}"
    );
    assert!(Scene::new(&m, 4, &config).is_err());
}

/// Two random actions of `actaim bench peers` (seed 2024) that blew the
/// solver up without a NaN: faucet_0's lever ended -1e6 ranges from its
/// limit, door_0's leaf five ranges round its hinge. Both are divergence,
/// an error the workers and the evaluation treat as "nothing moved".
#[test]
fn a_joint_far_beyond_its_limits_is_divergence() {
    use actaim_objects::Category;
    use actaim_objects::library::object;
    let config = SimConfig::default();
    let cases = [
        (
            Category::Faucet,
            0,
            [
                0.3477476,
                -0.5610455,
                -0.4408565,
                0.6082312,
                -0.12306416,
                0.018389622,
                0.070913374,
                -0.76048774,
                -0.07996163,
                0.64441025,
            ],
        ),
        (
            Category::Door,
            2,
            [
                -0.5035867,
                -0.42361215,
                -0.33339193,
                0.67513186,
                0.114976645,
                -0.35869515,
                1.5961633,
                -0.13264398,
                0.4827053,
                0.8656796,
            ],
        ),
    ];
    for (category, state, vector) in cases {
        let model = ObjectModel::from_spec(&object(category, 0).unwrap(), &config).unwrap();
        let mut scene = Scene::new(&model, state, &config).unwrap();
        match execute(&mut scene, &Action::from_vector(&vector)) {
            Err(Error::Diverged { what, .. }) => {
                assert!(what.contains("beyond a limit"), "{category}: {what}");
            }
            other => panic!("{category}: expected divergence, got {other:?}"),
        }
    }
}
