//! The test observations: every (object, state, view) of a test split, or
//! a seeded subset of each category's.

use actaim_objects::library::all_objects;
use actaim_objects::state::STATES_PER_INSTANCE;
use actaim_objects::{Category, Split};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::outcome::ObservationKey;

/// Which observations of each test split are evaluated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestSelection {
    /// Camera views (default: the front view, 2, as the default campaign
    /// collects).
    pub views: Vec<u32>,
    /// At most this many observations per (split, category), drawn with
    /// `seed`; `None` or `Some(0)`: all of them (0 is how every command
    /// says "all").
    pub per_category: Option<usize>,
    /// Seeds the draw.
    pub seed: u64,
}

impl Default for TestSelection {
    fn default() -> Self {
        Self {
            views: vec![2],
            per_category: None,
            seed: 0,
        }
    }
}

/// The observations of `split` under `selection`, in library order.
pub fn test_observations(split: Split, selection: &TestSelection) -> Vec<ObservationKey> {
    let mut out = Vec::new();
    for category in Category::ALL {
        let mut keys = Vec::new();
        for spec in all_objects()
            .into_iter()
            .filter(|s| s.category == Some(category))
        {
            for state in 0..STATES_PER_INSTANCE {
                if Split::of(category, spec.instance, state) != split {
                    continue;
                }
                for &view in &selection.views {
                    keys.push(ObservationKey {
                        split,
                        category,
                        object: spec.name.clone(),
                        instance: spec.instance,
                        state,
                        view,
                    });
                }
            }
        }
        if let Some(k) = selection.per_category
            && k > 0
            && keys.len() > k
        {
            let salt = (category as u64) << 8 | split as u64;
            let mut order: Vec<usize> = (0..keys.len()).collect();
            order.shuffle(&mut ChaCha8Rng::seed_from_u64(selection.seed ^ salt));
            let mut kept: Vec<usize> = order.into_iter().take(k).collect();
            kept.sort_unstable();
            keys = kept.into_iter().map(|i| keys[i].clone()).collect();
        }
        out.extend(keys);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_splits_have_the_papers_shape() {
        let all = TestSelection::default();
        let states = test_observations(Split::UnseenStates, &all);
        let instances = test_observations(Split::UnseenInstances, &all);
        let categories = test_observations(Split::UnseenCategories, &all);
        // 9 training categories x 6 instances x state 3; 9 x 2 x 4; 3 x 8 x 4.
        assert_eq!(
            (states.len(), instances.len(), categories.len()),
            (54, 72, 96)
        );
        assert!(states.iter().all(|k| k.state == 3 && k.instance < 6));
        assert!(categories.iter().all(|k| k.category.is_unseen()));
    }

    #[test]
    fn a_subset_is_seeded_and_per_category() {
        let some = TestSelection {
            per_category: Some(2),
            ..TestSelection::default()
        };
        let a = test_observations(Split::UnseenInstances, &some);
        assert_eq!(a.len(), 18);
        assert_eq!(a, test_observations(Split::UnseenInstances, &some));
        let other = TestSelection { seed: 7, ..some };
        assert_ne!(a, test_observations(Split::UnseenInstances, &other));
    }

    #[test]
    fn per_category_zero_means_all() {
        let zero = TestSelection {
            per_category: Some(0),
            ..TestSelection::default()
        };
        for split in [
            Split::UnseenStates,
            Split::UnseenInstances,
            Split::UnseenCategories,
        ] {
            let all = test_observations(split, &TestSelection::default());
            assert!(!all.is_empty());
            assert_eq!(test_observations(split, &zero), all);
        }
    }
}
