//! Ray casts in a shape's local frame, with closed forms for the shapes a
//! cabinet is made of (cuboid, ball, cylinder) and parry for the rest.
//!
//! Every cast uses "non-solid" semantics: a ray starting inside a shape
//! reports where it leaves it, so a camera inside a shape sees its inner
//! surface, never a depth of 0 (which means "no hit").

use glam::Vec3;
use parry3d::query::Ray;
use parry3d::shape::Shape;

/// Hits farther than this (metres along a z = -1 ray, i.e. z-depth) are
/// ignored.
pub(crate) const FAR_M: f32 = 1.0e3;

/// A shape reduced to what its ray cast needs.
#[derive(Clone, Copy)]
pub(crate) enum LocalCaster<'a> {
    /// An axis-aligned box centred on the origin.
    Cuboid { half_extents: Vec3 },
    /// A ball centred on the origin.
    Ball { radius: f32 },
    /// A cylinder along local y, centred on the origin.
    Cylinder { half_height: f32, radius: f32 },
    /// Any other shape: parry's own ray cast.
    Other(&'a dyn Shape),
}

impl<'a> LocalCaster<'a> {
    /// The caster for a parry shape.
    pub(crate) fn new(shape: &'a dyn Shape) -> Self {
        if let Some(c) = shape.as_cuboid() {
            Self::Cuboid {
                half_extents: c.half_extents,
            }
        } else if let Some(b) = shape.as_ball() {
            Self::Ball { radius: b.radius }
        } else if let Some(c) = shape.as_cylinder() {
            Self::Cylinder {
                half_height: c.half_height,
                radius: c.radius,
            }
        } else {
            Self::Other(shape)
        }
    }

    /// The time of impact of `origin + t * dir` (`t` in `(0, FAR_M]`) with
    /// the shape's surface, in units of `dir`.
    #[inline]
    pub(crate) fn cast(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        match *self {
            Self::Cuboid { half_extents } => cast_cuboid(origin, dir, half_extents),
            Self::Ball { radius } => cast_ball(origin, dir, radius),
            Self::Cylinder {
                half_height,
                radius,
            } => cast_cylinder(origin, dir, half_height, radius),
            Self::Other(shape) => cast_other(origin, dir, shape),
        }
    }
}

/// [`LocalCaster::cast`] for a box `[-half_extents, half_extents]`.
#[inline]
pub(crate) fn cast_cuboid(origin: Vec3, dir: Vec3, half_extents: Vec3) -> Option<f32> {
    let (t_enter, t_exit) = slab_box(origin, dir, half_extents)?;
    choose_hit(t_enter, t_exit)
}

/// [`LocalCaster::cast`] for a ball at the origin.
#[inline]
pub(crate) fn cast_ball(origin: Vec3, dir: Vec3, radius: f32) -> Option<f32> {
    let a = dir.length_squared();
    let b = origin.dot(dir);
    let c = origin.length_squared() - radius * radius;
    let (t_enter, t_exit) = quadratic_interval(a, b, c)?;
    choose_hit(t_enter, t_exit)
}

/// [`LocalCaster::cast`] for a cylinder along y centred on the origin.
#[inline]
pub(crate) fn cast_cylinder(origin: Vec3, dir: Vec3, half_height: f32, radius: f32) -> Option<f32> {
    let (y_enter, y_exit) = slab(origin.y, dir.y, half_height)?;
    let a = dir.x * dir.x + dir.z * dir.z;
    let b = origin.x * dir.x + origin.z * dir.z;
    let c = origin.x * origin.x + origin.z * origin.z - radius * radius;
    let (r_enter, r_exit) = if a > 0.0 {
        quadratic_interval(a, b, c)?
    } else if c <= 0.0 {
        (f32::NEG_INFINITY, f32::INFINITY)
    } else {
        return None;
    };
    choose_hit(y_enter.max(r_enter), y_exit.min(r_exit))
}

/// [`LocalCaster::cast`] through parry for any other shape.
#[inline]
pub(crate) fn cast_other(origin: Vec3, dir: Vec3, shape: &dyn Shape) -> Option<f32> {
    let t = shape.cast_local_ray(&Ray::new(origin, dir), FAR_M, false)?;
    (t > 0.0 && t <= FAR_M).then_some(t)
}

/// The first surface crossing of a ray whose inside interval is
/// `[t_enter, t_exit]`: the entry if ahead, else the exit (ray starts inside).
#[inline]
fn choose_hit(t_enter: f32, t_exit: f32) -> Option<f32> {
    if t_enter.is_nan() || t_exit.is_nan() || t_enter > t_exit || t_exit <= 0.0 {
        return None;
    }
    let t = if t_enter > 0.0 { t_enter } else { t_exit };
    (t <= FAR_M).then_some(t)
}

/// The interval where `|o + t d|` lies within the slab `[-h, h]`, one axis.
#[inline]
fn slab(o: f32, d: f32, h: f32) -> Option<(f32, f32)> {
    if d == 0.0 {
        return (o.abs() <= h).then_some((f32::NEG_INFINITY, f32::INFINITY));
    }
    let inv = 1.0 / d;
    let t1 = (-h - o) * inv;
    let t2 = (h - o) * inv;
    Some((t1.min(t2), t1.max(t2)))
}

/// The interval where the ray is inside the box `[-he, he]`.
#[inline]
fn slab_box(o: Vec3, d: Vec3, he: Vec3) -> Option<(f32, f32)> {
    let (x0, x1) = slab(o.x, d.x, he.x)?;
    let (y0, y1) = slab(o.y, d.y, he.y)?;
    let (z0, z1) = slab(o.z, d.z, he.z)?;
    Some((x0.max(y0).max(z0), x1.min(y1).min(z1)))
}

/// The interval where `a t^2 + 2 b t + c <= 0` (`a > 0`).
#[inline]
fn quadratic_interval(a: f32, b: f32, c: f32) -> Option<(f32, f32)> {
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    // The numerically stable pair of roots.
    let q = if b > 0.0 { -b - sq } else { -b + sq };
    if q == 0.0 {
        return Some((0.0, 0.0));
    }
    let r1 = q / a;
    let r2 = c / q;
    Some((r1.min(r2), r1.max(r2)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d::shape::{Ball, Cuboid, Cylinder};

    /// A small deterministic generator for test rays.
    fn lcg(state: &mut u64) -> f32 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((*state >> 40) as f32) / ((1u64 << 24) as f32) * 2.0 - 1.0
    }

    #[test]
    fn closed_forms_agree_with_parry() {
        let cuboid = Cuboid::new(Vec3::new(0.3, 0.2, 0.5));
        let ball = Ball::new(0.4);
        let cylinder = Cylinder::new(0.35, 0.2);
        let shapes: [&dyn Shape; 3] = [&cuboid, &ball, &cylinder];
        let mut state = 7_u64;
        let mut hits = 0;
        for _ in 0..5000 {
            let origin = Vec3::new(lcg(&mut state), lcg(&mut state), lcg(&mut state)) * 2.0;
            let target = Vec3::new(lcg(&mut state), lcg(&mut state), lcg(&mut state)) * 0.5;
            let dir = (target - origin) * (0.5 + lcg(&mut state).abs());
            for shape in shapes {
                let ours = LocalCaster::new(shape).cast(origin, dir);
                let parry = shape.cast_local_ray(&Ray::new(origin, dir), FAR_M, false);
                match (ours, parry) {
                    (Some(a), Some(b)) => {
                        hits += 1;
                        // Ours lands on the boundary.
                        let p = origin + a * dir;
                        let boundary = shape.project_local_point(p, false);
                        let off_m = (boundary.point - p).length();
                        assert!(off_m < 1e-5, "hit {a} is {off_m} m off the surface");
                        // parry's cylinder cast is iterative (GJK), and its
                        // non-solid cast from inside a support-map shape is
                        // not the exit point: compare from outside only.
                        if !shape.contains_local_point(origin) {
                            // Where the two differ, parry's point must be the
                            // one off the surface.
                            let pb = origin + b * dir;
                            let parry_off_m =
                                (shape.project_local_point(pb, false).point - pb).length();
                            assert!(
                                (a - b).abs() * dir.length() < 1e-3 || parry_off_m > 1e-4,
                                "{a} vs {b}"
                            );
                        }
                    }
                    (None, None) => {}
                    // Grazing rays may differ: our hit must still be on
                    // the surface; parry's (GJK, for the cylinder) within
                    // a few millimetres of it.
                    (Some(a), None) => {
                        let p = origin + a * dir;
                        let off_m = (shape.project_local_point(p, false).point - p).length();
                        assert!(off_m < 1e-5, "only we hit, {off_m} m off");
                    }
                    (None, Some(b)) => {
                        let p = origin + b * dir;
                        let d = shape.distance_to_local_point(p, false);
                        assert!(d < 3e-3, "only parry hits, {d} m off");
                    }
                }
            }
        }
        assert!(hits > 3000, "only {hits} hits");
    }

    #[test]
    fn inside_sees_the_exit() {
        let c = LocalCaster::Cuboid {
            half_extents: Vec3::splat(1.0),
        };
        let t = c.cast(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0));
        assert_eq!(t, Some(1.0));
        let b = LocalCaster::Ball { radius: 2.0 };
        assert_eq!(b.cast(Vec3::ZERO, Vec3::new(0.0, 0.0, -0.5)), Some(4.0));
    }
}
