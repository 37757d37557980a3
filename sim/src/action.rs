//! The action primitive of the paper, a = (p, R, F): reach point p with
//! gripper orientation R, close, then move along the unit direction F.

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

/// Tolerance on |q| = 1 and |F| = 1.
pub const UNIT_TOLERANCE: f32 = 1e-3;

/// One action.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Action {
    /// The interaction point p, world frame (metres).
    pub point: Vec3,
    /// Gripper orientation R, world frame: its +z is the approach axis, its
    /// y the fingers' closing axis.
    pub rotation: Quat,
    /// Unit direction F of the move once grasped, world frame.
    pub direction: Vec3,
}

/// Why an action was rejected (nothing was executed).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ActionError {
    /// A component is NaN or infinite.
    #[error("{0} is not finite")]
    NotFinite(&'static str),
    /// The quaternion's norm is not 1.
    #[error("rotation quaternion has norm {0}, expected 1")]
    NonUnitQuaternion(f32),
    /// The direction's norm is not 1.
    #[error("direction F has norm {0}, expected 1")]
    NonUnitDirection(f32),
    /// The gripper's start pose overlaps the object.
    #[error("start pose of the gripper (TCP at {0:?}) is inside the object")]
    StartInsideObject(Vec3),
}

impl Action {
    /// An action from its parts (not yet checked: see [`Action::validate`]).
    pub fn new(point: Vec3, rotation: Quat, direction: Vec3) -> Self {
        Self {
            point,
            rotation,
            direction,
        }
    }

    /// The approach axis: R's +z.
    pub fn approach_axis(&self) -> Vec3 {
        self.rotation * Vec3::Z
    }

    /// Checks the parts that need no scene: finite, unit quaternion, unit F.
    pub fn validate(&self) -> Result<(), ActionError> {
        if !self.point.is_finite() {
            return Err(ActionError::NotFinite("point p"));
        }
        if !self.rotation.is_finite() {
            return Err(ActionError::NotFinite("rotation R"));
        }
        if !self.direction.is_finite() {
            return Err(ActionError::NotFinite("direction F"));
        }
        let qn = self.rotation.length();
        if (qn - 1.0).abs() > UNIT_TOLERANCE {
            return Err(ActionError::NonUnitQuaternion(qn));
        }
        let fnorm = self.direction.length();
        if (fnorm - 1.0).abs() > UNIT_TOLERANCE {
            return Err(ActionError::NonUnitDirection(fnorm));
        }
        Ok(())
    }

    /// The 10-d vector (quaternion xyzw, point, F) that the paper's GMM fits.
    pub fn to_vector(&self) -> [f32; 10] {
        let q = self.rotation;
        let p = self.point;
        let f = self.direction;
        [q.x, q.y, q.z, q.w, p.x, p.y, p.z, f.x, f.y, f.z]
    }

    /// The inverse of [`Action::to_vector`] (not normalized: validate it).
    pub fn from_vector(v: &[f32; 10]) -> Self {
        Self {
            rotation: Quat::from_xyzw(v[0], v[1], v[2], v[3]),
            point: Vec3::new(v[4], v[5], v[6]),
            direction: Vec3::new(v[7], v[8], v[9]),
        }
    }
}

/// A rotation whose +z is `approach` (unit) and whose y is as close to
/// `closing_hint` as possible: handy for scripted and random actions.
pub fn rotation_from_approach(approach: Vec3, closing_hint: Vec3) -> Quat {
    let z = approach.normalize_or_zero();
    let mut y = closing_hint - z * closing_hint.dot(z);
    if y.length_squared() < 1e-8 {
        y = z.any_orthonormal_vector();
    }
    let y = y.normalize();
    let x = y.cross(z);
    Quat::from_mat3(&glam::Mat3::from_cols(x, y, z)).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parts() {
        let ok = Action::new(Vec3::ZERO, Quat::IDENTITY, Vec3::X);
        assert_eq!(ok.validate(), Ok(()));
        let nan = Action::new(Vec3::new(f32::NAN, 0.0, 0.0), Quat::IDENTITY, Vec3::X);
        assert_eq!(nan.validate(), Err(ActionError::NotFinite("point p")));
        let q = Action::new(Vec3::ZERO, Quat::from_xyzw(0.0, 0.0, 0.0, 2.0), Vec3::X);
        assert_eq!(q.validate(), Err(ActionError::NonUnitQuaternion(2.0)));
        let f = Action::new(Vec3::ZERO, Quat::IDENTITY, Vec3::ZERO);
        assert_eq!(f.validate(), Err(ActionError::NonUnitDirection(0.0)));
        let v = ok.to_vector();
        assert_eq!(Action::from_vector(&v), ok);
    }

    #[test]
    fn approach_rotation_points_z_along_approach() {
        let r = rotation_from_approach(-Vec3::X, Vec3::Z);
        assert!((r * Vec3::Z - -Vec3::X).length() < 1e-5);
        assert!((r * Vec3::Y - Vec3::Z).length() < 1e-5);
    }
}
