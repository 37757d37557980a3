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
