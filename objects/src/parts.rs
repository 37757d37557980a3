//! Shared part builders for the category generators: shapes, handles,
//! carcasses, the seeded per-instance random source, and [`ObjectBuilder`],
//! which accumulates links and joints with unique names and fills in mass,
//! damping and friction.
//!
//! Shapes are given in OBJECT coordinates (the rest pose, q = 0): metres, z up,
//! front facing +x. The builder moves each part's shapes into its link frame,
//! whose origin is the joint. Joint frames are never rotated, so every axis is
//! also in object coordinates.
//!
//! Shape names: `panel` (a movable board), `frame` (fixed boards), `handle`
//! (what a grasp aims at: a bar, a knob, a lever, a toggle, a lid's lip),
//! `handle_post` (the posts holding a bar), and free names for the rest.
//!
//! Grasp geometry follows a Franka-like gripper: fingers open to 0.08 m, pads
//! 0.02 m wide and thick, 0.045 m long. A bar's axis stands
//! [`HANDLE_STANDOFF_M`] in front of its surface so that a finger fits behind
//! it; moving parts keep [`CLEARANCE_M`] from everything else at rest.

use std::f32::consts::{FRAC_PI_2, PI};

use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{Category, Geometry, JointKind, JointSpec, LinkSpec, ObjectSpec, Origin, ShapeSpec};

/// Gap between a moving part and anything else at rest.
pub const CLEARANCE_M: f32 = 0.006;
/// Distance from a surface to a bar handle's axis.
pub const HANDLE_STANDOFF_M: f32 = 0.05;
/// Side of a bar handle's square cross-section.
pub const BAR_SECTION_M: f32 = 0.02;
/// Side of a bar handle post's square cross-section.
pub const POST_SECTION_M: f32 = 0.015;
/// Radius of a knob.
pub const KNOB_RADIUS_M: f32 = 0.016;
/// How far a knob sticks out of its surface.
pub const KNOB_LENGTH_M: f32 = 0.045;
/// Density of wood-like parts.
pub const WOOD_KG_PER_M3: f32 = 500.0;
/// Density of plastic parts.
pub const PLASTIC_KG_PER_M3: f32 = 1000.0;
/// Density of thin metal parts (pot lids, kettle bodies).
pub const METAL_KG_PER_M3: f32 = 2700.0;
/// Lightest and heaviest link.
pub const MASS_RANGE_KG: (f32, f32) = (0.01, 40.0);
const GRAVITY_M_PER_S2: f32 = 9.81;
/// Joint friction holds a part against gravity with this margin, so that a
/// part stays where the gripper leaves it (and initial states do not drift).
const GRAVITY_HOLD_MARGIN: f32 = 1.25;
/// The most friction (N or N m) the gravity hold may ask for: heavier parts
/// (a vertical sash) sink back towards rest rather than lock the gripper out.
pub const MAX_HOLD_FRICTION: f32 = 15.0;

/// How a movable part is meant to be grasped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum HandleStyle {
    /// A bar on two posts.
    Bar,
    /// A cylindrical knob.
    Knob,
    /// No add-on: the part is graspable by an edge, a rim or by itself.
    None,
}

/// A coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    /// The positive unit vector.
    pub fn unit(self) -> Vec3 {
        match self {
            Axis::X => Vec3::X,
            Axis::Y => Vec3::Y,
            Axis::Z => Vec3::Z,
        }
    }

    /// The rotation that turns a URDF cylinder (along local z) onto this axis.
    fn cylinder_rpy(self) -> Vec3 {
        match self {
            Axis::X => Vec3::new(0.0, FRAC_PI_2, 0.0),
            Axis::Y => Vec3::new(-FRAC_PI_2, 0.0, 0.0),
            Axis::Z => Vec3::ZERO,
        }
    }

    /// The axis a unit vector mostly points along.
    fn of(v: Vec3) -> Axis {
        let a = v.abs();
        if a.x >= a.y && a.x >= a.z {
            Axis::X
        } else if a.y >= a.z {
            Axis::Y
        } else {
            Axis::Z
        }
    }
}

/// The seeded random source of one instance: ChaCha8 seeded from a stable
/// hash of (category name, instance), identical on every platform and run.
pub struct InstanceRng(ChaCha8Rng);

impl InstanceRng {
    /// The generator of `category`'s `instance`.
    pub fn new(category: Category, instance: u32) -> Self {
        // FNV-1a over the name, then a splitmix64 finaliser with the instance.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for byte in category.name().bytes() {
            h ^= u64::from(byte);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        let mut z = h ^ u64::from(instance).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        Self(ChaCha8Rng::seed_from_u64(z))
    }

    /// Uniform in `[lo, hi]` (never panics, also for `lo >= hi`).
    pub fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.0.random::<f32>()
    }

    /// `base` scaled by a factor uniform in `[1 - rel, 1 + rel]`.
    pub fn jitter(&mut self, base: f32, rel: f32) -> f32 {
        base * self.uniform(1.0 - rel, 1.0 + rel)
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f32) -> bool {
        self.0.random::<f32>() < p
    }
}

/// A box centred at `center` with full side lengths `size`.
pub fn box_shape(name: &str, center: Vec3, size: Vec3) -> ShapeSpec {
    ShapeSpec {
        name: name.to_owned(),
        geometry: Geometry::Box { size },
        origin: Origin::at(center),
    }
}

/// An axis-aligned box between two opposite corners (in any order).
pub fn box_between(name: &str, a: Vec3, b: Vec3) -> ShapeSpec {
    box_shape(name, (a + b) * 0.5, (b - a).abs())
}

/// A box rotated by `yaw` about z.
pub fn yawed_box(name: &str, center: Vec3, size: Vec3, yaw: f32) -> ShapeSpec {
    ShapeSpec {
        name: name.to_owned(),
        geometry: Geometry::Box { size },
        origin: Origin::new(center, Vec3::new(0.0, 0.0, yaw)),
    }
}

/// A cylinder centred at `center` along `axis`.
pub fn cylinder(name: &str, center: Vec3, radius: f32, length: f32, axis: Axis) -> ShapeSpec {
    ShapeSpec {
        name: name.to_owned(),
        geometry: Geometry::Cylinder { radius, length },
        origin: Origin::new(center, axis.cylinder_rpy()),
    }
}

/// A bar handle: a bar of `length` along `along`, its axis
/// [`HANDLE_STANDOFF_M`] out of the surface point `mount` along `normal`,
/// held by two posts at its ends. Both directions must be coordinate axes
/// (either sign for `normal`). The bar is named `handle`, the posts
/// `handle_post`.
pub fn bar_handle(mount: Vec3, normal: Vec3, along: Axis, length: f32) -> Vec<ShapeSpec> {
    let length = length.clamp(0.08, 0.35);
    let n_abs = normal.abs();
    let a = along.unit();
    let bar_size = Vec3::splat(BAR_SECTION_M) + a * (length - BAR_SECTION_M);
    let post_len = HANDLE_STANDOFF_M - 0.5 * BAR_SECTION_M;
    let post_size = Vec3::splat(POST_SECTION_M) + n_abs * (post_len - POST_SECTION_M);
    let post_offset = 0.5 * length - 0.5 * POST_SECTION_M - 0.002;
    let post_center = mount + normal * (0.5 * post_len);
    vec![
        box_shape("handle", mount + normal * HANDLE_STANDOFF_M, bar_size),
        box_shape("handle_post", post_center - a * post_offset, post_size),
        box_shape("handle_post", post_center + a * post_offset, post_size),
    ]
}

/// A knob: a cylinder of [`KNOB_RADIUS_M`] sticking [`KNOB_LENGTH_M`] out of
/// the surface point `mount` along `normal` (a coordinate axis, either sign).
pub fn knob(mount: Vec3, normal: Vec3) -> ShapeSpec {
    cylinder(
        "handle",
        mount + normal * (0.5 * KNOB_LENGTH_M),
        KNOB_RADIUS_M,
        KNOB_LENGTH_M,
        Axis::of(normal),
    )
}

/// A handle of `style` at `mount`; `along` and `length` matter for bars only.
/// [`HandleStyle::None`] gives nothing.
pub fn handle(
    style: HandleStyle,
    mount: Vec3,
    normal: Vec3,
    along: Axis,
    length: f32,
) -> Vec<ShapeSpec> {
    match style {
        HandleStyle::Bar => bar_handle(mount, normal, along, length),
        HandleStyle::Knob => vec![knob(mount, normal)],
        HandleStyle::None => Vec::new(),
    }
}

/// A side of a box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// +x, the front.
    Front,
    /// +z, the top.
    Top,
}

/// A hollow body made of five boards, open on one side: a cabinet carcass
/// (open front) or a box or bin (open top). Boards are named `frame`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Carcass {
    /// Outer lower corner.
    pub min: Vec3,
    /// Outer upper corner.
    pub max: Vec3,
    /// Board thickness.
    pub board_m: f32,
    /// The open side.
    pub open: Side,
}

impl Carcass {
    /// A carcass open at the front.
    pub fn open_front(min: Vec3, max: Vec3, board_m: f32) -> Self {
        Self {
            min,
            max,
            board_m,
            open: Side::Front,
        }
    }

    /// A box open at the top.
    pub fn open_top(min: Vec3, max: Vec3, board_m: f32) -> Self {
        Self {
            min,
            max,
            board_m,
            open: Side::Top,
        }
    }

    /// Inner lower corner of the cavity.
    pub fn inner_min(&self) -> Vec3 {
        self.min + Vec3::splat(self.board_m)
    }

    /// Inner upper corner of the cavity (on the open side, the outer face).
    pub fn inner_max(&self) -> Vec3 {
        let t = self.board_m;
        match self.open {
            Side::Front => self.max - Vec3::new(0.0, t, t),
            Side::Top => self.max - Vec3::new(t, t, 0.0),
        }
    }

    /// The boards without the front one: for an open-top box, the back, the
    /// sides and the bottom (a box whose front is a movable flap).
    pub fn shapes_without_front(&self) -> Vec<ShapeSpec> {
        let mut boards = self.shapes();
        if self.open == Side::Top {
            boards.pop();
        }
        boards
    }

    /// The five boards.
    pub fn shapes(&self) -> Vec<ShapeSpec> {
        let (lo, hi, t) = (self.min, self.max, self.board_m);
        let (ilo, ihi) = (self.inner_min(), self.inner_max());
        let mut boards = vec![
            // back (x min) and the two sides (y min, y max)
            box_between("frame", lo, Vec3::new(lo.x + t, hi.y, hi.z)),
            box_between(
                "frame",
                Vec3::new(ilo.x, lo.y, lo.z),
                Vec3::new(hi.x, lo.y + t, hi.z),
            ),
            box_between(
                "frame",
                Vec3::new(ilo.x, hi.y - t, lo.z),
                Vec3::new(hi.x, hi.y, hi.z),
            ),
        ];
        match self.open {
            Side::Front => {
                boards.push(box_between(
                    "frame",
                    Vec3::new(ilo.x, ilo.y, lo.z),
                    Vec3::new(hi.x, ihi.y, lo.z + t),
                ));
                boards.push(box_between(
                    "frame",
                    Vec3::new(ilo.x, ilo.y, hi.z - t),
                    Vec3::new(hi.x, ihi.y, hi.z),
                ));
            }
            Side::Top => {
                boards.push(box_between(
                    "frame",
                    Vec3::new(ilo.x, ilo.y, lo.z),
                    Vec3::new(ihi.x, ihi.y, lo.z + t),
                ));
                boards.push(box_between(
                    "frame",
                    Vec3::new(hi.x - t, ilo.y, lo.z),
                    Vec3::new(hi.x, ihi.y, hi.z),
                ));
            }
        }
        boards
    }
}

/// A round open-top wall approximated by `segments` staves (outer radius
/// `radius_m`), from `bottom_z` up by `height_m`, around `center_xy`.
pub fn ring_wall(
    name: &str,
    center: Vec3,
    radius_m: f32,
    height_m: f32,
    wall_m: f32,
    segments: u32,
) -> Vec<ShapeSpec> {
    let n = segments.max(3);
    let chord = 2.0 * radius_m * (PI / n as f32).tan();
    (0..n)
        .map(|i| {
            let yaw = 2.0 * PI * i as f32 / n as f32;
            let r = radius_m - 0.5 * wall_m;
            let c = center + Vec3::new(r * yaw.cos(), r * yaw.sin(), 0.5 * height_m);
            yawed_box(name, c, Vec3::new(wall_m, chord, height_m), yaw)
        })
        .collect()
}

/// Volume of a shape (meshes count as zero).
pub fn shape_volume_m3(shape: &ShapeSpec) -> f32 {
    match shape.geometry {
        Geometry::Box { size } => size.x * size.y * size.z,
        Geometry::Cylinder { radius, length } => PI * radius * radius * length,
        Geometry::Sphere { radius } => 4.0 / 3.0 * PI * radius.powi(3),
        Geometry::Mesh { .. } => 0.0,
    }
}

/// Mass of shapes of uniform density, clamped to [`MASS_RANGE_KG`].
pub fn mass_from_volume(shapes: &[ShapeSpec], density_kg_per_m3: f32) -> f32 {
    let volume: f32 = shapes.iter().map(shape_volume_m3).sum();
    (volume * density_kg_per_m3).clamp(MASS_RANGE_KG.0, MASS_RANGE_KG.1)
}

/// Axis-aligned bounds `(min, max)` of a shape in its link frame (see
/// [`ShapeSpec::bounds`]).
pub fn shape_bounds(shape: &ShapeSpec) -> (Vec3, Vec3) {
    shape.bounds()
}

/// The lid of a round or square container (pot, kettle) resting at height
/// `z0`: a panel `thickness_m` thick overhanging the opening by
/// `overhang_m`, and a lip reaching to `x = lip_x_m` at the front, about
/// `2 * lip_half_width_m` wide, that a gripper can pinch when there is no knob.
#[allow(clippy::too_many_arguments)]
pub fn container_lid(
    center: Vec3,
    radius: f32,
    square: bool,
    z0: f32,
    thickness_m: f32,
    overhang_m: f32,
    lip_x_m: f32,
    lip_half_width_m: f32,
) -> Vec<ShapeSpec> {
    let r = radius + overhang_m;
    let panel = if square {
        box_between(
            "panel",
            center + Vec3::new(-r, -r, z0),
            center + Vec3::new(r, r, z0 + thickness_m),
        )
    } else {
        cylinder(
            "panel",
            center + Vec3::new(0.0, 0.0, z0 + 0.5 * thickness_m),
            r,
            thickness_m,
            Axis::Z,
        )
    };
    vec![
        panel,
        box_between(
            "handle",
            Vec3::new(-0.01, -lip_half_width_m, z0),
            Vec3::new(lip_x_m, lip_half_width_m, z0 + thickness_m),
        ),
    ]
}

/// Bounds of several shapes (`None` when there are none).
pub fn shapes_bounds<'a>(shapes: impl IntoIterator<Item = &'a ShapeSpec>) -> Option<(Vec3, Vec3)> {
    shapes
        .into_iter()
        .map(shape_bounds)
        .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
}

/// A movable part: its shapes (object coordinates, rest pose) and material.
pub struct Part {
    /// Name stem of the link (`door`, `drawer`...); the builder appends an index.
    pub stem: &'static str,
    /// Shapes in object coordinates.
    pub shapes: Vec<ShapeSpec>,
    /// Density for the mass.
    pub density_kg_per_m3: f32,
}

impl Part {
    /// A wood-like part.
    pub fn wood(stem: &'static str, shapes: Vec<ShapeSpec>) -> Self {
        Self::new(stem, shapes, WOOD_KG_PER_M3)
    }

    /// A part of any density.
    pub fn new(stem: &'static str, shapes: Vec<ShapeSpec>, density_kg_per_m3: f32) -> Self {
        Self {
            stem,
            shapes,
            density_kg_per_m3,
        }
    }
}

/// Accumulates links and joints with unique names; see the module docs.
pub struct ObjectBuilder {
    links: Vec<LinkSpec>,
    /// Object-coordinate position of each link frame at rest, as `links`.
    link_origins: Vec<Vec3>,
    joints: Vec<JointSpec>,
}

/// Name of the base link.
pub const BASE: &str = "base";

impl ObjectBuilder {
    /// A builder whose fixed base is made of `base_shapes` (wood density).
    pub fn new(base_shapes: Vec<ShapeSpec>) -> Self {
        Self {
            links: vec![LinkSpec {
                name: BASE.to_owned(),
                mass_kg: mass_from_volume(&base_shapes, WOOD_KG_PER_M3),
                shapes: base_shapes,
            }],
            link_origins: vec![Vec3::ZERO],
            joints: Vec::new(),
        }
    }

    /// Adds shapes to the base.
    pub fn add_to_base(&mut self, shapes: Vec<ShapeSpec>) {
        if let Some(base) = self.links.first_mut() {
            base.shapes.extend(shapes);
            base.mass_kg = mass_from_volume(&base.shapes, WOOD_KG_PER_M3);
        }
    }

    /// Number of shapes so far, all links together.
    pub fn shape_count(&self) -> usize {
        self.links.iter().map(|l| l.shapes.len()).sum()
    }

    /// Adds `part` on a revolute joint about `axis` through `hinge` (object
    /// coordinates), within `range` (rad; lower = closed). Returns the link name.
    pub fn revolute(
        &mut self,
        parent: &str,
        part: Part,
        hinge: Vec3,
        axis: Vec3,
        range: (f32, f32),
    ) -> String {
        self.attach(parent, part, hinge, JointKind::Revolute, axis, range)
    }

    /// Adds `part` on a prismatic joint along `axis`, within `range` (m;
    /// lower = closed); the link frame sits at the part's centre. Returns the
    /// link name.
    pub fn prismatic(&mut self, parent: &str, part: Part, axis: Vec3, range: (f32, f32)) -> String {
        let at = shapes_bounds(&part.shapes).map_or(Vec3::ZERO, |(lo, hi)| (lo + hi) * 0.5);
        self.attach(parent, part, at, JointKind::Prismatic, axis, range)
    }

    fn unique_link_name(&self, stem: &str) -> String {
        (0..)
            .map(|i| format!("{stem}_{i}"))
            .find(|n| self.links.iter().all(|l| &l.name != n))
            .unwrap_or_else(|| stem.to_owned())
    }

    fn attach(
        &mut self,
        parent: &str,
        part: Part,
        at: Vec3,
        kind: JointKind,
        axis: Vec3,
        range: (f32, f32),
    ) -> String {
        let name = self.unique_link_name(part.stem);
        let parent_origin = self
            .links
            .iter()
            .position(|l| l.name == parent)
            .map_or(Vec3::ZERO, |i| self.link_origins[i]);
        let mut shapes = part.shapes;
        for s in &mut shapes {
            s.origin.xyz -= at;
        }
        self.links.push(LinkSpec {
            name: name.clone(),
            mass_kg: mass_from_volume(&shapes, part.density_kg_per_m3),
            shapes,
        });
        self.link_origins.push(at);
        self.joints.push(JointSpec {
            name: format!("{name}_joint"),
            kind,
            parent: parent.to_owned(),
            child: name.clone(),
            origin: Origin::at(at - parent_origin),
            axis: axis.normalize_or(Vec3::Z),
            lower: range.0.min(range.1),
            upper: range.0.max(range.1),
            damping: 0.0,
            friction: 0.0,
        });
        name
    }

    /// Mass and centre of mass (object coordinates) of `link` and everything
    /// hanging from it.
    fn subtree_mass(&self, link: &str) -> (f32, Vec3) {
        let mut mass = 0.0;
        let mut moment = Vec3::ZERO;
        let mut stack = vec![link.to_owned()];
        while let Some(name) = stack.pop() {
            if let Some(i) = self.links.iter().position(|l| l.name == name) {
                let l = &self.links[i];
                let volume: f32 = l.shapes.iter().map(shape_volume_m3).sum();
                let centroid = if volume > 0.0 {
                    l.shapes
                        .iter()
                        .map(|s| s.origin.xyz * shape_volume_m3(s))
                        .sum::<Vec3>()
                        / volume
                } else {
                    Vec3::ZERO
                };
                mass += l.mass_kg;
                moment += (self.link_origins[i] + centroid) * l.mass_kg;
            }
            stack.extend(
                self.joints
                    .iter()
                    .filter(|j| j.parent == name)
                    .map(|j| j.child.clone()),
            );
        }
        (
            mass,
            if mass > 0.0 {
                moment / mass
            } else {
                Vec3::ZERO
            },
        )
    }

    /// Sets damping and friction of every joint from the part it moves:
    /// linear-equivalent damping `clamp(4 m, 1, 10)` N s/m and friction
    /// `clamp(0.3 m, 0.1, 1)` N at the part's far end (times the lever arm
    /// for revolute joints, squared for damping), and at least enough friction
    /// to hold the part against gravity (up to [`MAX_HOLD_FRICTION`]).
    fn fill_joint_feel(&mut self) {
        let feels: Vec<(f32, f32)> = self
            .joints
            .iter()
            .map(|j| {
                let (mass, com) = self.subtree_mass(&j.child);
                let at = self
                    .links
                    .iter()
                    .position(|l| l.name == j.child)
                    .map_or(Vec3::ZERO, |i| self.link_origins[i]);
                let lin_damping = (4.0 * mass).clamp(1.0, 10.0);
                let lin_friction = (0.3 * mass).clamp(0.1, 1.0);
                let vertical = j.axis.z.abs().min(1.0);
                match j.kind {
                    JointKind::Revolute => {
                        let reach = self.reach(&j.child, at, j.axis).max(0.02);
                        let d = com - at;
                        let d_perp = (d - j.axis * d.dot(j.axis)).length();
                        let hold = mass
                            * GRAVITY_M_PER_S2
                            * d_perp
                            * (1.0 - vertical * vertical).max(0.0).sqrt();
                        (
                            lin_damping * reach * reach,
                            (lin_friction * reach)
                                .max((GRAVITY_HOLD_MARGIN * hold).min(MAX_HOLD_FRICTION)),
                        )
                    }
                    JointKind::Prismatic => {
                        let hold = mass * GRAVITY_M_PER_S2 * vertical;
                        (
                            lin_damping,
                            lin_friction.max((GRAVITY_HOLD_MARGIN * hold).min(MAX_HOLD_FRICTION)),
                        )
                    }
                    JointKind::Fixed => (lin_damping, lin_friction),
                }
            })
            .collect();
        for (j, (damping, friction)) in self.joints.iter_mut().zip(feels) {
            j.damping = damping;
            j.friction = friction;
        }
    }

    /// Largest distance of `link`'s subtree shapes (bounds corners) from the
    /// axis line through `at`.
    fn reach(&self, link: &str, at: Vec3, axis: Vec3) -> f32 {
        let Some(i) = self.links.iter().position(|l| l.name == link) else {
            return 0.0;
        };
        let origin = self.link_origins[i];
        let mut reach: f32 = 0.0;
        for s in &self.links[i].shapes {
            let (lo, hi) = shape_bounds(s);
            for k in 0..8 {
                let p = Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                ) + origin
                    - at;
                reach = reach.max((p - axis * p.dot(axis)).length());
            }
        }
        reach
    }

    /// The finished object, named `<category>_<instance>`.
    pub fn build(mut self, category: Category, instance: u32) -> ObjectSpec {
        self.fill_joint_feel();
        ObjectSpec {
            name: format!("{}_{}", category.name(), instance),
            category: Some(category),
            instance,
            links: self.links,
            joints: self.joints,
        }
    }
}
