//! spec -> URDF file -> rapier3d-urdf: the simulated joints, limits and masses
//! are the spec's.

#![allow(clippy::unwrap_used)]

mod common;

use actaim_objects::urdf_export::export_urdf;
use actaim_sim::{Error, ObjectModel, Scene, SimConfig};

#[test]
fn exported_urdf_simulates_the_same_joints_limits_and_masses() {
    let spec = common::cabinet();
    let dir = tempfile::tempdir().unwrap();
    let path = export_urdf(&spec, dir.path()).unwrap();
    let config = SimConfig::default();
    let model = ObjectModel::from_urdf_file(&path, &config).unwrap();
    assert_eq!(model.spec.joints, spec.joints);
    let scene = Scene::new(&model, 0, &config).unwrap();
    assert_eq!(scene.dof_count(), 2);
    let limits = scene.simulated_limits();
    for (dof, lim) in spec.dofs().zip(&limits) {
        let lim = lim.expect("limited joint");
        assert!(
            (lim[0] - dof.lower).abs() < 1e-6 && (lim[1] - dof.upper).abs() < 1e-6,
            "{}: {lim:?}",
            dof.name
        );
    }
    let masses = scene.simulated_masses();
    for (dof, m) in spec.dofs().zip(&masses) {
        let link = spec.link(&dof.child).unwrap();
        assert!(
            (m - link.mass_kg).abs() < 1e-4,
            "{}: {m} vs {}",
            link.name,
            link.mass_kg
        );
    }
}

#[test]
fn a_bad_urdf_file_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mobility.urdf");
    std::fs::write(&path, "<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/><child link='b'/></joint></robot>").unwrap();
    let err = ObjectModel::from_urdf_file(&path, &SimConfig::default()).unwrap_err();
    assert!(matches!(err, Error::Object(_)));
    let msg = err.to_string();
    assert!(
        msg.contains("mobility.urdf") && msg.contains("joint 'j'"),
        "{msg}"
    );
}

fn mesh_object(obj: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("door.obj"), obj).unwrap();
    let path = dir.path().join("mobility.urdf");
    std::fs::write(
        &path,
        r#"<robot name="mine">
<link name="base"><collision><geometry><box size="0.5 0.5 0.5"/></geometry></collision></link>
<link name="door"><collision><geometry><mesh filename="door.obj"/></geometry></collision></link>
<joint name="hinge" type="revolute"><parent link="base"/><child link="door"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
</robot>"#,
    )
    .unwrap();
    (dir, path)
}

#[test]
fn an_obj_mesh_part_is_simulated_and_rendered() {
    let cube = "v 0 0 0\nv 0.1 0 0\nv 0.1 0.4 0\nv 0 0.4 0\nv 0 0 0.6\nv 0.1 0 0.6\nv 0.1 0.4 0.6\nv 0 0.4 0.6\n\
f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
    let (_dir, path) = mesh_object(cube);
    let config = SimConfig::default();
    let model = ObjectModel::from_urdf_file(&path, &config).unwrap();
    let scene = Scene::new(&model, 2, &config).unwrap();
    assert!((scene.fractions()[0] - 0.55).abs() < 1e-4);
    let door_shapes = scene
        .object_shapes()
        .into_iter()
        .filter(|s| s.link == 1)
        .count();
    assert!(door_shapes >= 1, "the mesh part has colliders");
}

#[test]
fn a_broken_mesh_is_an_error_naming_it() {
    let (_dir, path) = mesh_object("v 0 0 0\nv 1 0 0\nf 1 2 9\n");
    let err = ObjectModel::from_urdf_file(&path, &SimConfig::default()).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("door.obj") && msg.contains("link 'door'"),
        "{msg}"
    );
    let (_dir, path) = mesh_object("");
    let msg = ObjectModel::from_urdf_file(&path, &SimConfig::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("door.obj") && msg.contains("link 'door'"),
        "{msg}"
    );
}

#[test]
fn a_mesh_without_area_is_an_error_naming_it() {
    // Three collinear points: a triangle with no area, nothing to collide with.
    let (_dir, path) = mesh_object("v 0 0 0\nv 0.1 0 0\nv 0.2 0 0\nf 1 2 3\n");
    let msg = ObjectModel::from_urdf_file(&path, &SimConfig::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("door.obj") && msg.contains("link 'door'") && msg.contains("degenerate"),
        "{msg}"
    );
}
