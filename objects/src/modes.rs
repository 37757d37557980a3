//! Ground-truth interaction modes: for evaluation and tests only.
//!
//! Each DoF has two modes, increase and decrease. In a given state only some
//! are feasible (a joint at its limit moves one way only). An interaction
//! succeeds when any DoF moves by at least 10 % of its range (the paper's
//! rule); its mode is the DoF that moved most (relative to its range) and the
//! direction it moved.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Fraction of a DoF's range that counts as "it moved" (the paper: 10 %).
pub const SUCCESS_FRACTION: f32 = 0.1;

/// Direction of a mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// The DoF's value grows (usually: opens).
    Increase,
    /// The DoF's value shrinks (usually: closes).
    Decrease,
}

/// One interaction mode: which DoF moves which way.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Mode {
    /// Index of the DoF (the order of `ObjectSpec::dofs`).
    pub dof: usize,
    /// Which way it moves.
    pub direction: Direction,
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sign = match self.direction {
            Direction::Increase => '+',
            Direction::Decrease => '-',
        };
        write!(f, "dof{}{}", self.dof, sign)
    }
}

/// All modes of an object with `dof_count` DoFs: two per DoF.
pub fn all_modes(dof_count: usize) -> Vec<Mode> {
    (0..dof_count)
        .flat_map(|dof| {
            [Direction::Increase, Direction::Decrease].map(|direction| Mode { dof, direction })
        })
        .collect()
}

/// The modes feasible from normalized DoF positions `fractions` (0 = lower
/// limit, 1 = upper): a direction is feasible when a move of at least
/// [`SUCCESS_FRACTION`] of the range is left that way.
pub fn feasible_modes(fractions: &[f32]) -> Vec<Mode> {
    let eps = 1e-3;
    let mut modes = Vec::new();
    for (dof, &f) in fractions.iter().enumerate() {
        if 1.0 - f >= SUCCESS_FRACTION + eps {
            modes.push(Mode {
                dof,
                direction: Direction::Increase,
            });
        }
        if f >= SUCCESS_FRACTION + eps {
            modes.push(Mode {
                dof,
                direction: Direction::Decrease,
            });
        }
    }
    modes
}

/// The mode an interaction achieved, from normalized DoF positions before and
/// after; `None` when no DoF moved by [`SUCCESS_FRACTION`] of its range.
pub fn achieved_mode(before: &[f32], after: &[f32]) -> Option<Mode> {
    let mut best: Option<(f32, Mode)> = None;
    for (dof, (&b, &a)) in before.iter().zip(after).enumerate() {
        let delta = a - b;
        if delta.abs() < SUCCESS_FRACTION {
            continue;
        }
        let direction = if delta > 0.0 {
            Direction::Increase
        } else {
            Direction::Decrease
        };
        if best.is_none_or(|(d, _)| delta.abs() > d) {
            best = Some((delta.abs(), Mode { dof, direction }));
        }
    }
    best.map(|(_, m)| m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_joint_can_only_open() {
        let m = feasible_modes(&[0.0]);
        assert_eq!(
            m,
            vec![Mode {
                dof: 0,
                direction: Direction::Increase
            }]
        );
        assert_eq!(feasible_modes(&[0.5]).len(), 2);
        assert_eq!(feasible_modes(&[1.0])[0].direction, Direction::Decrease);
        assert_eq!(all_modes(3).len(), 6);
    }

    #[test]
    fn success_needs_ten_percent_and_picks_the_largest_move() {
        assert_eq!(achieved_mode(&[0.0, 0.5], &[0.09, 0.45]), None);
        let m = achieved_mode(&[0.0, 0.5], &[0.15, 0.2]).expect("moved");
        assert_eq!(
            m,
            Mode {
                dof: 1,
                direction: Direction::Decrease
            }
        );
    }
}
