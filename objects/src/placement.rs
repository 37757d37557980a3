//! Where an imported object stands: our convention is z up, the front facing
//! +x (the cameras look at it from +x), resting on the ground plane z = 0,
//! centred on the z axis.
//!
//! A URDF already says which way is up through its joint origins (the
//! loader applies every origin, the root's too). It does not say where the
//! front is, so the rule is per dataset:
//! - **PartNet-Mobility** (an empty root link `base` holding the object by a
//!   fixed joint with rpy = (pi/2, 0, -pi/2), the rotation that stands the
//!   dataset's y-up meshes upright): after that rotation drawers slide along
//!   -x, so the front faces -x and the object is turned half a turn about z;
//! - **anything else** (our own exported URDFs among them): the front is
//!   taken to face +x already.
//!
//! `--front` overrides the rule for other datasets. The simulator then
//! turns the object so its front faces +x, and shifts it so its bounds
//! (closed, every DoF at its lower limit) rest on z = 0, centred in x and y.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// The direction an object's front faces in its URDF frame (after the
/// URDF's own joint origins), in the horizontal plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Front {
    /// +x: our convention; nothing to turn.
    #[serde(rename = "+x")]
    PlusX,
    /// -x: PartNet-Mobility.
    #[serde(rename = "-x")]
    MinusX,
    /// +y.
    #[serde(rename = "+y")]
    PlusY,
    /// -y.
    #[serde(rename = "-y")]
    MinusY,
}

impl Front {
    /// All four, in the order of their names.
    pub const ALL: [Front; 4] = [Front::PlusX, Front::MinusX, Front::PlusY, Front::MinusY];

    /// The turn about z (radians) that brings this front to +x.
    pub fn yaw_to_plus_x(self) -> f32 {
        use std::f32::consts::{FRAC_PI_2, PI};
        match self {
            Front::PlusX => 0.0,
            Front::MinusX => PI,
            Front::PlusY => -FRAC_PI_2,
            Front::MinusY => FRAC_PI_2,
        }
    }

    /// `+x`, `-x`, `+y` or `-y`.
    pub fn name(self) -> &'static str {
        match self {
            Front::PlusX => "+x",
            Front::MinusX => "-x",
            Front::PlusY => "+y",
            Front::MinusY => "-y",
        }
    }
}

impl fmt::Display for Front {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Front {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Front::ALL
            .into_iter()
            .find(|f| f.name() == s.trim())
            .ok_or_else(|| format!("unknown front '{s}' (known: +x, -x, +y, -y)"))
    }
}

/// How an imported object is to be placed, and why.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Placement {
    /// Where its front faces in the URDF frame.
    pub front: Front,
    /// Which rule chose it: `partnet-mobility`, `default` or `override`.
    pub rule: String,
}

/// The rotation PartNet-Mobility's root joint applies, rpy in radians.
const PARTNET_ROOT_RPY: [f64; 3] = [
    std::f64::consts::FRAC_PI_2,
    0.0,
    -std::f64::consts::FRAC_PI_2,
];

/// The placement of `robot` by the rule in this module's doc; `front`
/// overrides it.
pub fn placement_of(robot: &urdf_rs::Robot, front: Option<Front>) -> Placement {
    if let Some(front) = front {
        return Placement {
            front,
            rule: "override".into(),
        };
    }
    if is_partnet_mobility(robot) {
        Placement {
            front: Front::MinusX,
            rule: "partnet-mobility".into(),
        }
    } else {
        Placement {
            front: Front::PlusX,
            rule: "default".into(),
        }
    }
}

/// Whether `robot` has PartNet-Mobility's root: an empty link holding the
/// rest by one fixed joint with the dataset's y-up to z-up rotation.
pub fn is_partnet_mobility(robot: &urdf_rs::Robot) -> bool {
    let children: std::collections::HashSet<&str> =
        robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let Some(root) = robot
        .links
        .iter()
        .find(|l| !children.contains(l.name.as_str()))
    else {
        return false;
    };
    let empty = root.visual.is_empty() && root.collision.is_empty();
    let from_root: Vec<&urdf_rs::Joint> = robot
        .joints
        .iter()
        .filter(|j| j.parent.link == root.name)
        .collect();
    let [joint] = from_root.as_slice() else {
        return false;
    };
    empty
        && joint.joint_type == urdf_rs::JointType::Fixed
        && joint
            .origin
            .rpy
            .0
            .iter()
            .zip(PARTNET_ROOT_RPY)
            .all(|(a, b)| (a - b).abs() < 1e-3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fronts_parse_and_turn_to_plus_x() {
        for f in Front::ALL {
            assert_eq!(f.name().parse::<Front>(), Ok(f));
            let yaw = f.yaw_to_plus_x();
            let dir = match f {
                Front::PlusX => (1.0f32, 0.0f32),
                Front::MinusX => (-1.0, 0.0),
                Front::PlusY => (0.0, 1.0),
                Front::MinusY => (0.0, -1.0),
            };
            // The front direction turned by yaw is +x.
            let x = yaw.cos() * dir.0 - yaw.sin() * dir.1;
            let y = yaw.sin() * dir.0 + yaw.cos() * dir.1;
            assert!((x - 1.0).abs() < 1e-6 && y.abs() < 1e-6, "{f}");
        }
        let err = "z".parse::<Front>().unwrap_err();
        assert!(err.contains("+x, -x, +y, -y"), "{err}");
    }
}
