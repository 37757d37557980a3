//! Cabinet fronts shared by several categories (storage furniture, tables,
//! refrigerators, safes, trash cans): the front face of an open-front
//! [`Carcass`] is cut into rows of cells, and each cell becomes a drawer, a
//! side-hung door or a bottom-hung flap. Fronts overlay the
//! carcass: they sit [`CLEARANCE_M`] in front of it and leave the same gap
//! between each other.

use glam::Vec3;

use crate::parts::{
    Axis, BASE, CLEARANCE_M, Carcass, HandleStyle, InstanceRng, ObjectBuilder, Part, box_between,
    handle,
};

/// Which vertical edge a door hangs on, as seen from the front (+x).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hinge {
    /// The low-y edge (the viewer's left).
    Left,
    /// The high-y edge (the viewer's right).
    Right,
}

impl Hinge {
    /// The axis that swings a door on this side open (outwards) for q > 0.
    pub fn door_axis(self) -> Vec3 {
        match self {
            Hinge::Left => Vec3::NEG_Z,
            Hinge::Right => Vec3::Z,
        }
    }
}

/// What fills one cell of a front.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Front {
    /// A drawer that slides out along +x.
    Drawer(HandleStyle),
    /// A door hung on a vertical edge.
    Door(Hinge, HandleStyle),
    /// A flap hung on its bottom edge, falling forwards.
    Flap(HandleStyle),
}

/// A row of equal-width cells, `weight` its share of the front's height.
pub struct Row {
    /// Relative height.
    pub weight: f32,
    /// Cells from low y to high y.
    pub cells: Vec<Front>,
}

impl Row {
    /// A row.
    pub fn new(weight: f32, cells: &[Front]) -> Self {
        Self {
            weight,
            cells: cells.to_vec(),
        }
    }
}

/// Thickness and ranges of the fronts.
#[derive(Clone, Copy, Debug)]
pub struct FrontStyle {
    /// Panel thickness.
    pub panel_m: f32,
    /// Door opening range upper limit (rad).
    pub door_open_rad: f32,
    /// Longest drawer travel (m).
    pub drawer_travel_m: f32,
}

impl FrontStyle {
    /// Usual values with seeded jitter.
    pub fn sample(rng: &mut InstanceRng, panel_m: f32) -> Self {
        Self {
            panel_m,
            door_open_rad: rng.uniform(1.4, 1.7),
            drawer_travel_m: rng.uniform(0.25, 0.4),
        }
    }
}

/// Adds the fronts of `rows` (bottom row first) over the front face of
/// `carcass` spanning `z_range` (the whole carcass height when `None`),
/// parented to the base. Returns the number of cells that move.
pub fn add_fronts(
    b: &mut ObjectBuilder,
    carcass: &Carcass,
    z_range: Option<(f32, f32)>,
    rows: &[Row],
    style: FrontStyle,
) -> usize {
    let (z_lo, z_hi) = z_range.unwrap_or((carcass.min.z, carcass.max.z));
    let total: f32 = rows.iter().map(|r| r.weight).sum::<f32>().max(1e-6);
    let half_gap = 0.5 * CLEARANCE_M;
    let mut z = z_lo;
    let mut moving = 0;
    for row in rows {
        let h = (z_hi - z_lo) * row.weight / total;
        let n = row.cells.len().max(1) as f32;
        let w = (carcass.max.y - carcass.min.y) / n;
        for (i, front) in row.cells.iter().enumerate() {
            let y0 = carcass.min.y + w * i as f32;
            let cell = Cell {
                lo: Vec3::new(0.0, y0 + half_gap, z + half_gap),
                hi: Vec3::new(0.0, y0 + w - half_gap, z + h - half_gap),
            };
            if add_cell(b, carcass, cell, *front, style) {
                moving += 1;
            }
        }
        z += h;
    }
    moving
}

/// The y-z extent of one front panel (x unused).
#[derive(Clone, Copy)]
struct Cell {
    lo: Vec3,
    hi: Vec3,
}

fn add_cell(
    b: &mut ObjectBuilder,
    carcass: &Carcass,
    cell: Cell,
    front: Front,
    s: FrontStyle,
) -> bool {
    let x0 = carcass.max.x + CLEARANCE_M;
    let x1 = x0 + s.panel_m;
    let panel = box_between(
        "panel",
        Vec3::new(x0, cell.lo.y, cell.lo.z),
        Vec3::new(x1, cell.hi.y, cell.hi.z),
    );
    let (w, h) = (cell.hi.y - cell.lo.y, cell.hi.z - cell.lo.z);
    let yc = 0.5 * (cell.lo.y + cell.hi.y);
    let zc = 0.5 * (cell.lo.z + cell.hi.z);
    match front {
        Front::Drawer(style) => {
            let mut shapes = vec![panel];
            shapes.extend(handle(
                style,
                Vec3::new(x1, yc, zc),
                Vec3::X,
                Axis::Y,
                0.5 * w,
            ));
            let (body, depth) = drawer_body(carcass, cell, x0);
            shapes.extend(body);
            let travel = s.drawer_travel_m.min(0.8 * depth);
            b.prismatic(BASE, Part::wood("drawer", shapes), Vec3::X, (0.0, travel));
            true
        }
        Front::Door(hinge, style) => {
            let (hinge_y, free_y, inward) = match hinge {
                Hinge::Left => (cell.lo.y, cell.hi.y, -1.0),
                Hinge::Right => (cell.hi.y, cell.lo.y, 1.0),
            };
            let inset = if style == HandleStyle::Bar {
                0.045
            } else {
                0.04
            };
            let mount = Vec3::new(x1, free_y + inward * inset, zc);
            let mut shapes = vec![panel];
            shapes.extend(handle(style, mount, Vec3::X, Axis::Z, 0.5 * h));
            b.revolute(
                BASE,
                Part::wood("door", shapes),
                Vec3::new(x0, hinge_y, zc),
                hinge.door_axis(),
                (0.0, s.door_open_rad),
            );
            true
        }
        Front::Flap(style) => {
            let mount = Vec3::new(x1, yc, cell.hi.z - 0.045);
            let mut shapes = vec![panel];
            shapes.extend(handle(style, mount, Vec3::X, Axis::Y, 0.5 * w));
            b.revolute(
                BASE,
                Part::wood("flap", shapes),
                Vec3::new(x1, yc, cell.lo.z),
                Vec3::Y,
                (0.0, s.door_open_rad.min(1.5)),
            );
            true
        }
    }
}

/// The tray behind a drawer front (bottom and two sides), inside the
/// carcass cavity with clearance; returns the boards and the tray depth.
fn drawer_body(carcass: &Carcass, cell: Cell, front_back_x: f32) -> (Vec<crate::ShapeSpec>, f32) {
    let (ilo, ihi) = (carcass.inner_min(), carcass.inner_max());
    let c = CLEARANCE_M + 0.002;
    let y0 = cell.lo.y.max(ilo.y) + c;
    let y1 = cell.hi.y.min(ihi.y) - c;
    let z0 = cell.lo.z.max(ilo.z) + c;
    let z1 = (cell.hi.z.min(ihi.z) - c).max(z0 + 0.03);
    let z1 = z0 + (0.8 * (z1 - z0)).max(0.03);
    let x0 = ilo.x + c;
    let t = 0.012;
    let boards = vec![
        box_between(
            "drawer_board",
            Vec3::new(x0, y0, z0),
            Vec3::new(front_back_x, y1, z0 + t),
        ),
        box_between(
            "drawer_board",
            Vec3::new(x0, y0, z0 + t),
            Vec3::new(front_back_x, y0 + t, z1),
        ),
        box_between(
            "drawer_board",
            Vec3::new(x0, y1 - t, z0 + t),
            Vec3::new(front_back_x, y1, z1),
        ),
    ];
    (boards, front_back_x - x0)
}
