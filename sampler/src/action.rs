//! The action as the sampler sees it: a plain 10-vector in the world frame,
//! `(quaternion x, y, z, w, point x, y, z, direction F x, y, z)` -- the same
//! layout as the simulator's `Action::to_vector`, so the coordinator can hand
//! it on without knowing the simulator. The gripper's approach axis is the
//! quaternion's rotated +z; its fingers close along the rotated +y.

use glam::{Quat, Vec3};

/// One action primitive's parameters, `(q, p, F)` as described above.
pub type Action = [f32; 10];

/// The length of [`Action`].
pub const ACTION_DIM: usize = 10;

/// The quaternion's slots in an [`Action`].
pub const QUAT: std::ops::Range<usize> = 0..4;
/// The point's slots in an [`Action`].
pub const POINT: std::ops::Range<usize> = 4..7;
/// The direction F's slots in an [`Action`].
pub const DIRECTION: std::ops::Range<usize> = 7..10;

/// Packs the three parts into an [`Action`].
pub fn from_parts(rotation: Quat, point: Vec3, direction: Vec3) -> Action {
    let (q, p, f) = (rotation, point, direction);
    [q.x, q.y, q.z, q.w, p.x, p.y, p.z, f.x, f.y, f.z]
}

/// The rotation (not renormalized).
pub fn rotation(a: &Action) -> Quat {
    Quat::from_xyzw(a[0], a[1], a[2], a[3])
}

/// The contact point p.
pub fn point(a: &Action) -> Vec3 {
    Vec3::new(a[4], a[5], a[6])
}

/// The pulling direction F.
pub fn direction(a: &Action) -> Vec3 {
    Vec3::new(a[7], a[8], a[9])
}

/// The gripper's approach axis: the rotated +z.
pub fn approach_axis(a: &Action) -> Vec3 {
    rotation(a).normalize() * Vec3::Z
}

/// `a` with its quaternion moved to the `w >= 0` hemisphere: `q` and `-q` are
/// the same rotation, and a mixture must not see them as two far-apart modes.
pub fn canonical(a: &Action) -> Action {
    let mut c = *a;
    if c[3] < 0.0 {
        for v in &mut c[QUAT] {
            *v = -*v;
        }
    }
    c
}
