//! Test fixtures written to disk. [`write_partnet_like_cabinet`]: a small
//! cabinet written the way PartNet-Mobility writes its objects, so that tests
//! (here, in the simulator and end to end) cover every trait of the real
//! format without its files:
//! `<limit>` with only lower and upper, no `<inertial>`, OBJ meshes with
//! `.mtl` materials and textures in `../images/`, several meshes per link and
//! several objects per OBJ, y-up meshes stood upright by a rotated fixed joint
//! from an empty root `base`, the front facing -x after that rotation, link
//! frames at the joints with visual origins undoing them, unnamed collisions
//! beside named visuals, `package://` and relative mesh paths.
//!
//! In the mesh frame (y up, front +z): a 0.6 (x) x 0.8 (y) x 0.5 (z) m carcass
//! open at the front, a drawer on top sliding along +z (0-0.35 m) and a door
//! below hinged at its left edge, opening outwards about -y (0-1.57 rad).

use std::f32::consts::FRAC_PI_2;
use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use crate::folder::{FolderSelection, FolderSource, FolderSplit};

/// An axis-aligned box in the mesh frame: min and max corners.
type Aabb = ([f32; 3], [f32; 3]);

/// The drawer's travel, metres.
pub const DRAWER_TRAVEL_M: f32 = 0.35;
/// The drawer's inner bottom (top face of its bottom board), mesh y.
pub const DRAWER_FLOOR_Y: f32 = 0.05;
/// The drawer's rim (top of its sides), mesh y.
pub const DRAWER_RIM_Y: f32 = 0.25;
/// The root joint's rotation.
pub const ROOT_RPY: [f32; 3] = [FRAC_PI_2, 0.0, -FRAC_PI_2];
/// Door hinge in the carcass frame (mesh frame).
pub const HINGE: [f32; 3] = [-0.28, 0.0, 0.26];

const CARCASS: [Aabb; 6] = [
    ([-0.30, -0.40, -0.25], [-0.28, 0.40, 0.25]),
    ([0.28, -0.40, -0.25], [0.30, 0.40, 0.25]),
    ([-0.28, 0.38, -0.25], [0.28, 0.40, 0.25]),
    ([-0.28, -0.40, -0.25], [0.28, -0.38, 0.25]),
    ([-0.28, -0.38, -0.25], [0.28, 0.38, -0.23]),
    ([-0.28, -0.01, -0.23], [0.28, 0.01, 0.25]),
];
const DRAWER_FRONT: Aabb = ([-0.28, 0.02, 0.25], [0.28, 0.37, 0.27]);
const DRAWER_BOX: [Aabb; 4] = [
    ([-0.26, 0.03, -0.20], [0.26, DRAWER_FLOOR_Y, 0.25]),
    ([-0.27, 0.03, -0.20], [-0.25, DRAWER_RIM_Y, 0.25]),
    ([0.25, 0.03, -0.20], [0.27, DRAWER_RIM_Y, 0.25]),
    ([-0.26, 0.03, -0.22], [0.26, DRAWER_RIM_Y, -0.20]),
];
const DRAWER_HANDLE: [Aabb; 3] = [
    ([-0.08, 0.18, 0.29], [0.08, 0.21, 0.31]),
    ([-0.08, 0.18, 0.27], [-0.06, 0.21, 0.29]),
    ([0.06, 0.18, 0.27], [0.08, 0.21, 0.29]),
];
const DOOR_PANEL: Aabb = ([-0.28, -0.37, 0.25], [0.28, -0.02, 0.27]);
const DOOR_HANDLE: [Aabb; 3] = [
    ([0.20, -0.30, 0.29], [0.23, -0.10, 0.31]),
    ([0.20, -0.30, 0.27], [0.23, -0.28, 0.29]),
    ([0.20, -0.12, 0.27], [0.23, -0.10, 0.29]),
];

/// The boards' total volume of the drawer (front, box, handle), m^3.
pub fn drawer_volume_m3() -> f32 {
    let v = |b: &Aabb| (0..3).map(|k| b.1[k] - b.0[k]).product::<f32>();
    v(&DRAWER_FRONT)
        + DRAWER_BOX.iter().map(v).sum::<f32>()
        + DRAWER_HANDLE.iter().map(v).sum::<f32>()
}

fn write_box(obj: &mut String, first_vertex: &mut u32, b: &Aabb) -> std::fmt::Result {
    let (lo, hi) = b;
    for i in 0..8u32 {
        let c = |k: usize| if i >> k & 1 == 0 { lo[k] } else { hi[k] };
        writeln!(obj, "v {} {} {}", c(0), c(1), c(2))?;
    }
    for (u, v) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
        writeln!(obj, "vt {u} {v}")?;
    }
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let o = *first_vertex;
    for q in quads {
        let f = |k: usize| format!("{}/{}", o + q[k], k + 1);
        writeln!(obj, "f {} {} {} {}", f(0), f(1), f(2), f(3))?;
    }
    *first_vertex += 8;
    Ok(())
}

/// Writes `textured_objs/<name>.obj` (one object per box) and its `.mtl`.
fn write_obj(dir: &Path, name: &str, boxes: &[Aabb]) -> io::Result<()> {
    let fmt = |_| io::Error::other("formatting failed");
    let mut obj = format!("mtllib {name}.mtl\n");
    let mut first = 1;
    for (i, b) in boxes.iter().enumerate() {
        writeln!(obj, "o part_{i}\nusemtl material_{i}").map_err(fmt)?;
        write_box(&mut obj, &mut first, b).map_err(fmt)?;
    }
    std::fs::write(dir.join(format!("textured_objs/{name}.obj")), obj)?;
    let mut mtl = String::new();
    for i in 0..boxes.len() {
        writeln!(
            mtl,
            "newmtl material_{i}\nKd 0.8 0.7 0.6\nmap_Kd ../images/texture_0.png"
        )
        .map_err(fmt)?;
    }
    std::fs::write(dir.join(format!("textured_objs/{name}.mtl")), mtl)
}

fn offset(o: [f32; 3]) -> String {
    format!("{} {} {}", -o[0], -o[1], -o[2])
}

/// A `<visual>` and an unnamed `<collision>` of the same mesh, with the
/// origin that undoes the link frame's offset `at`.
fn element(name: &str, file: &str, at: [f32; 3]) -> String {
    let o = offset(at);
    format!(
        "<visual name=\"{name}\"><origin xyz=\"{o}\"/><geometry><mesh filename=\"{file}\"/></geometry></visual>\n\
         <collision><origin xyz=\"{o}\"/><geometry><mesh filename=\"{file}\"/></geometry></collision>\n"
    )
}

/// Writes the cabinet into `dir/<id>/` (with a `meta.json` naming it
/// `StorageFurniture`) and returns its `mobility.urdf`.
pub fn write_partnet_like_cabinet(dir: &Path, id: &str) -> io::Result<PathBuf> {
    let root = dir.join(id);
    std::fs::create_dir_all(root.join("textured_objs"))?;
    std::fs::create_dir_all(root.join("images"))?;
    // A texture the materials point at (its pixels never matter here).
    std::fs::write(root.join("images/texture_0.png"), b"\x89PNG\r\n\x1a\n")?;
    let mut carcass = String::new();
    for (i, b) in CARCASS.iter().enumerate() {
        let name = format!("original-{}", i + 1);
        write_obj(&root, &name, std::slice::from_ref(b))?;
        carcass += &element(
            &format!("shelf-{}", i + 1),
            &format!("textured_objs/{name}.obj"),
            [0.0; 3],
        );
    }
    write_obj(&root, "original-10", &[DRAWER_FRONT])?;
    write_obj(&root, "original-11", &DRAWER_BOX)?;
    write_obj(&root, "original-12", &DRAWER_HANDLE)?;
    let drawer = element("drawer_front-7", "textured_objs/original-10.obj", [0.0; 3])
        + &element("drawer_box-8", "textured_objs/original-11.obj", [0.0; 3])
        + &element("handle-9", "textured_objs/original-12.obj", [0.0; 3]);
    write_obj(&root, "original-20", &[DOOR_PANEL])?;
    write_obj(&root, "original-21", &DOOR_HANDLE)?;
    let door = element(
        "cabinet_door_surface-4",
        &format!("package://{id}/textured_objs/original-20.obj"),
        HINGE,
    ) + &element("handle-5", "textured_objs/original-21.obj", HINGE);
    let [hx, hy, hz] = HINGE;
    let [r, p, y] = ROOT_RPY;
    let urdf = format!(
        r#"<?xml version="1.0" ?>
<robot name="partnet_{id}">
	<link name="base"/>
	<link name="link_0">
{door}	</link>
	<joint name="joint_0" type="revolute">
		<origin xyz="{hx} {hy} {hz}"/>
		<axis xyz="0 -1 0"/>
		<child link="link_0"/>
		<parent link="link_2"/>
		<limit lower="-0.0" upper="1.5707963267948966"/>
	</joint>
	<link name="link_1">
{drawer}	</link>
	<joint name="joint_1" type="prismatic">
		<origin xyz="0 0 0"/>
		<axis xyz="0 0 1"/>
		<child link="link_1"/>
		<parent link="link_2"/>
		<limit lower="0" upper="{DRAWER_TRAVEL_M}"/>
	</joint>
	<link name="link_2">
{carcass}	</link>
	<joint name="joint_2" type="fixed">
		<origin rpy="{r} {p} {y}" xyz="0 0 0"/>
		<child link="link_2"/>
		<parent link="base"/>
	</joint>
</robot>
"#
    );
    let path = root.join("mobility.urdf");
    std::fs::write(&path, urdf)?;
    std::fs::write(
        root.join("meta.json"),
        format!(r#"{{"anno_id": "{id}", "model_cat": "StorageFurniture"}}"#),
    )?;
    Ok(path)
}

/// Writes one cabinet per id into `dir` and returns the selection of all of
/// them, the objects in `test_objects` held out as unseen instances.
pub fn write_partnet_like_folder(
    dir: &Path,
    ids: &[&str],
    test_objects: &[&str],
) -> io::Result<FolderSelection> {
    for id in ids {
        write_partnet_like_cabinet(dir, id)?;
    }
    Ok(FolderSelection {
        source: FolderSource {
            dir: dir.to_path_buf(),
            front: None,
        },
        objects: Vec::new(),
        category: None,
        split: FolderSplit {
            test_objects: test_objects.iter().map(|s| s.to_string()).collect(),
            test_categories: Vec::new(),
        },
    })
}
