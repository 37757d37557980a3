//! URDF out and in: every library object survives the round trip, and bad
//! URDFs give errors that name the file and the element.

#![allow(clippy::unwrap_used)]

use std::path::Path;

use actaim_objects::library::all_objects;
use actaim_objects::urdf_export::{export_urdf, to_urdf_string};
use actaim_objects::urdf_import::{load_urdf, parse_urdf};
use actaim_objects::{Error, JointKind};

#[test]
fn every_library_object_round_trips_through_urdf() {
    let dir = tempfile::tempdir().unwrap();
    let objects = all_objects();
    assert_eq!(objects.len(), 96);
    for spec in objects {
        let path = export_urdf(&spec, dir.path()).unwrap();
        assert!(path.ends_with(format!("{}/mobility.urdf", spec.name)));
        let loaded = load_urdf(&path).unwrap();
        let back = loaded.spec;
        assert_eq!(back.name, spec.name);
        assert_eq!(back.category, spec.category);
        assert_eq!(back.instance, spec.instance);
        assert_eq!(back.links.len(), spec.links.len());
        for (a, b) in back.links.iter().zip(&spec.links) {
            assert_eq!(a.name, b.name);
            assert!((a.mass_kg - b.mass_kg).abs() < 1e-5, "{}: mass", a.name);
            assert_eq!(a.shapes.len(), b.shapes.len());
            for (sa, sb) in a.shapes.iter().zip(&b.shapes) {
                assert_eq!(sa.name, sb.name);
                assert!((sa.origin.xyz - sb.origin.xyz).length() < 1e-5);
            }
        }
        assert_eq!(back.joints.len(), spec.joints.len());
        for (a, b) in back.joints.iter().zip(&spec.joints) {
            assert_eq!(
                (&a.name, a.kind, &a.parent, &a.child),
                (&b.name, b.kind, &b.parent, &b.child)
            );
            for (x, y) in [
                (a.lower, b.lower),
                (a.upper, b.upper),
                (a.damping, b.damping),
                (a.friction, b.friction),
            ] {
                assert!((x - y).abs() < 1e-5, "{}: {x} vs {y}", a.name);
            }
            assert!((a.axis - b.axis.normalize()).length() < 1e-5);
        }
    }
}

fn err_of(xml: &str) -> String {
    let e = parse_urdf(xml, Path::new("bad.urdf"), Path::new("/nonexistent")).unwrap_err();
    assert!(matches!(e, Error::Urdf { .. }), "{e:?}");
    e.to_string()
}

const LINKS: &str = r#"<link name="base"><collision><geometry><box size="1 1 1"/></geometry></collision></link>
<link name="door"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
<collision name="panel"><geometry><box size="0.1 1 1"/></geometry></collision></link>"#;

fn with_joint(joint: &str) -> String {
    format!(r#"<robot name="r">{LINKS}{joint}</robot>"#)
}

#[test]
fn malformed_xml_names_the_file() {
    let msg = err_of("<robot name='r'><link name='a'>");
    assert!(msg.starts_with("bad.urdf: robot: malformed URDF"), "{msg}");
}

#[test]
fn unknown_joint_type_names_the_joint() {
    let msg = err_of(&with_joint(
        r#"<joint name="hinge" type="hinge"><parent link="base"/><child link="door"/></joint>"#,
    ));
    assert!(
        msg.contains("joint 'hinge'") && msg.contains("unknown joint type 'hinge'"),
        "{msg}"
    );
}

#[test]
fn unsupported_joint_type_is_refused() {
    let msg = err_of(&with_joint(
        r#"<joint name="j" type="planar"><parent link="base"/><child link="door"/></joint>"#,
    ));
    assert!(
        msg.contains("joint 'j'") && msg.contains("not supported"),
        "{msg}"
    );
}

#[test]
fn a_missing_link_is_named() {
    let msg = err_of(&with_joint(
        r#"<joint name="j" type="revolute"><parent link="base"/><child link="lid"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>"#,
    ));
    assert!(
        msg.contains("joint 'j'") && msg.contains("child link 'lid' does not exist"),
        "{msg}"
    );
}

#[test]
fn a_missing_mesh_is_named() {
    let xml = r#"<robot name="r"><link name="base"><collision><geometry><mesh filename="textured_objs/a.obj"/></geometry></collision></link></robot>"#;
    let msg = err_of(xml);
    assert!(
        msg.contains("link 'base'")
            && msg.contains("textured_objs/a.obj")
            && msg.contains("not found"),
        "{msg}"
    );
}

#[test]
fn inverted_limits_are_refused() {
    let msg = err_of(&with_joint(
        r#"<joint name="j" type="prismatic"><parent link="base"/><child link="door"/><limit lower="1" upper="0" effort="1" velocity="1"/></joint>"#,
    ));
    assert!(
        msg.contains("lower limit 1 is not below upper limit 0"),
        "{msg}"
    );
}

#[test]
fn a_continuous_joint_is_clamped_to_pi() {
    let urdf = parse_urdf(
        &with_joint(r#"<joint name="knob" type="continuous"><parent link="base"/><child link="door"/><axis xyz="0 0 2"/></joint>"#),
        Path::new("ok.urdf"),
        Path::new("."),
    )
    .unwrap();
    let j = &urdf.spec.joints[0];
    assert_eq!(j.kind, JointKind::Revolute);
    assert!(
        (j.lower + std::f32::consts::PI).abs() < 1e-6
            && (j.upper - std::f32::consts::PI).abs() < 1e-6
    );
    assert!((j.axis.length() - 1.0).abs() < 1e-6, "axis normalized");
    assert!(
        j.damping > 0.0 && j.friction > 0.0,
        "defaults for missing <dynamics>"
    );
}

#[test]
fn an_obj_mesh_folder_loads() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("textured_objs")).unwrap();
    std::fs::write(
        dir.path().join("textured_objs/a.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    let xml = r#"<robot name="mine"><link name="base"><collision><geometry><mesh filename="textured_objs/a.obj"/></geometry></collision></link></robot>"#;
    std::fs::write(dir.path().join("mobility.urdf"), xml).unwrap();
    let urdf = load_urdf(&dir.path().join("mobility.urdf")).unwrap();
    assert_eq!(urdf.spec.category, None);
    assert_eq!(urdf.spec.links.len(), 1);
    let text = to_urdf_string(&urdf.spec).unwrap();
    assert!(text.contains("textured_objs/a.obj"));
}

#[test]
fn a_missing_file_is_an_io_error_naming_it() {
    let e = load_urdf(Path::new("/nonexistent/mobility.urdf")).unwrap_err();
    assert!(
        e.to_string().starts_with("/nonexistent/mobility.urdf"),
        "{e}"
    );
}

#[test]
fn transmissions_and_comments_are_not_joints() {
    let xml = with_joint(
        r#"<!-- <joint name="old" type="ball"/> -->
<joint name="j" type="prismatic"><parent link="base"/><child link="door"/><limit lower="0" upper="0.3" effort="1" velocity="1"/></joint>
<transmission name="t"><joint name="j"><hardwareInterface>x</hardwareInterface></joint></transmission>"#,
    );
    let urdf = parse_urdf(&xml, Path::new("ok.urdf"), Path::new(".")).unwrap();
    assert_eq!(urdf.spec.dof_count(), 1);
}

#[test]
fn nan_limits_and_cycles_are_refused() {
    let msg = err_of(&with_joint(
        r#"<joint name="j" type="revolute"><parent link="base"/><child link="door"/><limit lower="nan" upper="1" effort="1" velocity="1"/></joint>"#,
    ));
    assert!(msg.contains("joint 'j'") && msg.contains("NaN"), "{msg}");
    let msg = err_of(&with_joint(
        r#"<joint name="a" type="fixed"><parent link="base"/><child link="door"/></joint>
<joint name="b" type="fixed"><parent link="door"/><child link="base"/></joint>"#,
    ));
    assert!(msg.contains("cycle"), "{msg}");
}

/// A two-link object as PartNet-Mobility writes it: an empty `base`, the
/// dataset's root rotation, `<limit>` without velocity or effort, no
/// `<inertial>`, an unnamed collision beside a named visual.
fn partnet_like(dir: &Path, mesh: &str) -> std::path::PathBuf {
    std::fs::create_dir_all(dir.join("textured_objs")).unwrap();
    std::fs::write(
        dir.join("textured_objs/original-1.obj"),
        "mtllib original-1.mtl\no a\nusemtl m\nv 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("textured_objs/original-1.mtl"),
        "newmtl m\nmap_Kd ../images/texture_0.png\n",
    )
    .unwrap();
    let xml = format!(
        r#"<?xml version="1.0" ?>
<robot name="partnet_abc">
	<link name="base"/>
	<link name="link_0">
		<visual name="handle-32"><origin xyz="0 0 0"/><geometry><mesh filename="{mesh}"/></geometry></visual>
		<collision><origin xyz="0 0 0"/><geometry><mesh filename="{mesh}"/></geometry></collision>
	</link>
	<joint name="joint_0" type="prismatic">
		<origin xyz="0 0 0"/>
		<axis xyz="0 0 1"/>
		<child link="link_0"/>
		<parent link="link_1"/>
		<limit lower="0" upper="0.6"/>
	</joint>
	<link name="link_1">
		<visual name="shelf-4"><origin xyz="0 0 0"/><geometry><mesh filename="{mesh}"/></geometry></visual>
		<collision><origin xyz="0 0 0"/><geometry><mesh filename="{mesh}"/></geometry></collision>
	</link>
	<joint name="joint_1" type="fixed">
		<origin rpy="1.570796326794897 0 -1.570796326794897" xyz="0 0 0"/>
		<child link="link_1"/>
		<parent link="base"/>
	</joint>
</robot>
"#
    );
    let path = dir.join("mobility.urdf");
    std::fs::write(&path, xml).unwrap();
    path
}

#[test]
fn a_partnet_mobility_urdf_loads_as_the_dataset_writes_it() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = load_urdf(&partnet_like(dir.path(), "textured_objs/original-1.obj")).unwrap();
    let spec = &urdf.spec;
    assert_eq!(spec.links[0].name, "base", "the root comes first");
    assert_eq!(spec.dof_count(), 1);
    let j = spec.dofs().next().unwrap();
    assert_eq!((j.kind, j.lower, j.upper), (JointKind::Prismatic, 0.0, 0.6));
    // No <inertial>: mass 0 here, filled in by the simulator from volume.
    assert_eq!(spec.link("link_0").unwrap().mass_kg, 0.0);
    // The collision takes its visual's name, less the `-N` suffix.
    assert_eq!(spec.link("link_0").unwrap().shapes[0].name, "handle");
    assert_eq!(spec.link("link_1").unwrap().shapes[0].name, "shelf");
    let placement = urdf.placement.unwrap();
    assert_eq!(placement.front, actaim_objects::Front::MinusX);
    assert_eq!(placement.rule, "partnet-mobility");
    // The root joint's rotation is kept as written.
    let root = spec.joints.iter().find(|j| j.parent == "base").unwrap();
    assert!((root.origin.rpy.x - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    assert!((root.origin.rpy.z + std::f32::consts::FRAC_PI_2).abs() < 1e-6);
}

#[test]
fn package_paths_resolve_inside_the_object_folder() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("obj_1");
    let path = partnet_like(&folder, "package://obj_1/textured_objs/original-1.obj");
    let urdf = load_urdf(&path).unwrap();
    let urdf_rs::Geometry::Mesh { filename, .. } = &urdf.robot.links[1].collision[0].geometry
    else {
        panic!("a mesh");
    };
    assert!(Path::new(filename).is_file(), "{filename}");
    let missing = partnet_like(&folder, "package://obj_1/textured_objs/nope.obj");
    let msg = load_urdf(&missing).unwrap_err().to_string();
    assert!(
        msg.contains("nope.obj") && msg.contains("not found"),
        "{msg}"
    );
}

#[test]
fn our_own_urdfs_keep_their_front() {
    let dir = tempfile::tempdir().unwrap();
    let spec = all_objects().remove(0);
    let urdf = load_urdf(&export_urdf(&spec, dir.path()).unwrap()).unwrap();
    let placement = urdf.placement.unwrap();
    assert_eq!(placement.front, actaim_objects::Front::PlusX);
    assert_eq!(placement.rule, "default");
}

#[test]
fn a_missing_visual_mesh_is_named() {
    let xml = r#"<robot name="r"><link name="base"><visual name="panel"><geometry><mesh filename="textured_objs/v.obj"/></geometry></visual></link></robot>"#;
    let msg = err_of(xml);
    assert!(
        msg.contains("link 'base'") && msg.contains("panel") && msg.contains("v.obj"),
        "{msg}"
    );
}

#[test]
fn a_folder_of_objects_lists_with_categories_from_meta_json() {
    use actaim_objects::folder::{scan_folder, summarize_folder};
    let dir = tempfile::tempdir().unwrap();
    partnet_like(&dir.path().join("200"), "textured_objs/original-1.obj");
    partnet_like(&dir.path().join("100"), "textured_objs/original-1.obj");
    std::fs::write(
        dir.path().join("100/meta.json"),
        r#"{"anno_id": "100", "model_cat": "StorageFurniture"}"#,
    )
    .unwrap();
    std::fs::create_dir_all(dir.path().join("notes")).unwrap();
    let objects = scan_folder(dir.path()).unwrap();
    let ids: Vec<&str> = objects.iter().map(|o| o.id.as_str()).collect();
    assert_eq!(ids, ["100", "200"], "by id; a folder without URDF skipped");
    assert_eq!(
        objects[0].category(),
        Some(actaim_objects::Category::StorageFurniture)
    );
    assert_eq!(objects[1].model_cat, None);
    let rows = summarize_folder(dir.path()).unwrap();
    assert_eq!((rows[0].dofs, rows[0].modes, rows[0].meshes), (1, 2, 4));
    let empty = tempfile::tempdir().unwrap();
    let msg = scan_folder(empty.path()).unwrap_err().to_string();
    assert!(msg.contains("no object folders"), "{msg}");
}
