//! The fixed train/test split: the paper's three test sets.
//!
//! - training: instances 0-5 of the nine training categories, states 0-2;
//! - `unseen_states`: instances 0-5 of the training categories, state 3;
//! - `unseen_instances`: instances 6-7 of the training categories, all states;
//! - `unseen_categories`: every instance and state of kitchen_pot, kettle, switch.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

use crate::Category;

/// Instances `0..TRAIN_INSTANCES` of a training category are seen in training.
pub const TRAIN_INSTANCES: u32 = 6;
/// States `0..TRAIN_STATES` of a training instance are seen in training.
pub const TRAIN_STATES: u32 = 3;

/// Which part of the library a (category, instance, state) belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Seen in training.
    Train,
    /// Test: unseen states of training objects.
    UnseenStates,
    /// Test: unseen instances of training categories.
    UnseenInstances,
    /// Test: categories never seen in training.
    UnseenCategories,
}

impl Split {
    /// All splits, training first.
    pub const ALL: [Split; 4] = [
        Split::Train,
        Split::UnseenStates,
        Split::UnseenInstances,
        Split::UnseenCategories,
    ];

    /// The split of one (category, instance, state).
    pub fn of(category: Category, instance: u32, state: u32) -> Split {
        if category.is_unseen() {
            Split::UnseenCategories
        } else if instance >= TRAIN_INSTANCES {
            Split::UnseenInstances
        } else if state >= TRAIN_STATES {
            Split::UnseenStates
        } else {
            Split::Train
        }
    }

    /// The snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::UnseenStates => "unseen_states",
            Split::UnseenInstances => "unseen_instances",
            Split::UnseenCategories => "unseen_categories",
        }
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Split {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Split::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| format!("unknown split '{s}' (known: train, unseen_states, unseen_instances, unseen_categories)"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_test_sets() {
        assert_eq!(Split::of(Category::Door, 0, 0), Split::Train);
        assert_eq!(Split::of(Category::Door, 5, 2), Split::Train);
        assert_eq!(Split::of(Category::Door, 5, 3), Split::UnseenStates);
        assert_eq!(Split::of(Category::Door, 6, 0), Split::UnseenInstances);
        assert_eq!(Split::of(Category::Door, 7, 3), Split::UnseenInstances);
        assert_eq!(Split::of(Category::Switch, 0, 0), Split::UnseenCategories);
    }
}
