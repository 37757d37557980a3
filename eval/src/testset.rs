//! The test observations: every (object, state, view) of a test split, or
//! a seeded subset of each category's.

use std::collections::BTreeMap;

use actaim_objects::folder::FolderSelection;
use actaim_objects::library::all_objects;
use actaim_objects::state::STATES_PER_INSTANCE;
use actaim_objects::{CategoryName, Split};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::Result;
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
    /// The objects: a campaign's folder of URDF objects and its splits
    /// (`None`: the library's 96 objects and the paper's splits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objects: Option<FolderSelection>,
}

impl Default for TestSelection {
    fn default() -> Self {
        Self {
            views: vec![2],
            per_category: None,
            seed: 0,
            objects: None,
        }
    }
}

/// The observations of `split` under `selection`, by category (library
/// categories first, in their order), then object, state and view.
pub fn test_observations(split: Split, selection: &TestSelection) -> Result<Vec<ObservationKey>> {
    let by_category = match &selection.objects {
        None => library_observations(split, &selection.views),
        Some(folder) => folder_observations(split, &selection.views, folder)?,
    };
    let mut out = Vec::new();
    for (category, mut keys) in by_category {
        if let Some(k) = selection.per_category
            && k > 0
            && keys.len() > k
        {
            // The library's salt is its category's index, as it always was.
            let salt = match category.library() {
                Some(c) => (c as u64) << 8 | split as u64,
                None => actaim_objects::stable_hash(category.as_str()) << 8 | split as u64,
            };
            let mut order: Vec<usize> = (0..keys.len()).collect();
            order.shuffle(&mut ChaCha8Rng::seed_from_u64(selection.seed ^ salt));
            let mut kept: Vec<usize> = order.into_iter().take(k).collect();
            kept.sort_unstable();
            keys = kept.into_iter().map(|i| keys[i].clone()).collect();
        }
        out.extend(keys);
    }
    Ok(out)
}

type ByCategory = BTreeMap<CategoryName, Vec<ObservationKey>>;

fn library_observations(split: Split, views: &[u32]) -> ByCategory {
    let mut out = ByCategory::new();
    for spec in all_objects() {
        let Some(category) = spec.category else {
            continue;
        };
        for state in 0..STATES_PER_INSTANCE {
            if Split::of(category, spec.instance, state) != split {
                continue;
            }
            for &view in views {
                out.entry(category.into())
                    .or_default()
                    .push(ObservationKey {
                        split,
                        category: category.into(),
                        object: spec.name.clone(),
                        instance: spec.instance,
                        state,
                        view,
                    });
            }
        }
    }
    out
}

fn folder_observations(
    split: Split,
    views: &[u32],
    folder: &FolderSelection,
) -> Result<ByCategory> {
    let mut out = ByCategory::new();
    for object in folder.select()? {
        let category = CategoryName::new(object.category.clone());
        for state in 0..STATES_PER_INSTANCE {
            if folder.split_of(&object, state) != split {
                continue;
            }
            for &view in views {
                out.entry(category.clone())
                    .or_default()
                    .push(ObservationKey {
                        split,
                        category: category.clone(),
                        object: object.id.clone(),
                        instance: object.instance,
                        state,
                        view,
                    });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_splits_have_the_papers_shape() {
        let all = TestSelection::default();
        let states = test_observations(Split::UnseenStates, &all).unwrap();
        let instances = test_observations(Split::UnseenInstances, &all).unwrap();
        let categories = test_observations(Split::UnseenCategories, &all).unwrap();
        // 9 training categories x 6 instances x state 3; 9 x 2 x 4; 3 x 8 x 4.
        assert_eq!(
            (states.len(), instances.len(), categories.len()),
            (54, 72, 96)
        );
        assert!(states.iter().all(|k| k.state == 3 && k.instance < 6));
        assert!(
            categories
                .iter()
                .all(|k| k.category.library().unwrap().is_unseen())
        );
    }

    #[test]
    fn a_subset_is_seeded_and_per_category() {
        let some = TestSelection {
            per_category: Some(2),
            ..TestSelection::default()
        };
        let a = test_observations(Split::UnseenInstances, &some).unwrap();
        assert_eq!(a.len(), 18);
        assert_eq!(a, test_observations(Split::UnseenInstances, &some).unwrap());
        let other = TestSelection { seed: 7, ..some };
        assert_ne!(
            a,
            test_observations(Split::UnseenInstances, &other).unwrap()
        );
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
            let all = test_observations(split, &TestSelection::default()).unwrap();
            assert!(!all.is_empty());
            assert_eq!(test_observations(split, &zero).unwrap(), all);
        }
    }

    #[test]
    fn a_folder_gives_its_own_test_splits() {
        use actaim_objects::folder::{FolderSource, FolderSplit};
        let dir = tempfile::tempdir().unwrap();
        let folder = actaim_objects::testing::write_partnet_like_folder(
            dir.path(),
            &["100", "200", "300"],
            &["300"],
        )
        .unwrap();
        let selection = TestSelection {
            views: vec![2, 3],
            objects: Some(folder.clone()),
            ..TestSelection::default()
        };
        let states = test_observations(Split::UnseenStates, &selection).unwrap();
        let ids: Vec<(&str, u32, u32, u32)> = states
            .iter()
            .map(|k| (k.object.as_str(), k.instance, k.state, k.view))
            .collect();
        assert_eq!(
            ids,
            [
                ("100", 0, 3, 2),
                ("100", 0, 3, 3),
                ("200", 1, 3, 2),
                ("200", 1, 3, 3)
            ]
        );
        assert!(
            states
                .iter()
                .all(|k| k.category.as_str() == "storage_furniture")
        );
        let instances = test_observations(Split::UnseenInstances, &selection).unwrap();
        assert_eq!(instances.len(), 8, "object 300's four states, two views");
        assert!(
            instances
                .iter()
                .all(|k| k.object == "300" && k.instance == 2)
        );
        // Its category held out instead: everything is unseen categories.
        let held = TestSelection {
            objects: Some(FolderSelection {
                split: FolderSplit {
                    test_objects: Vec::new(),
                    test_categories: vec!["storage_furniture".into()],
                },
                ..folder
            }),
            ..selection
        };
        assert_eq!(
            test_observations(Split::UnseenCategories, &held)
                .unwrap()
                .len(),
            24
        );
        assert!(
            test_observations(Split::UnseenStates, &held)
                .unwrap()
                .is_empty()
        );
        // A missing folder is named.
        let gone = TestSelection {
            objects: Some(FolderSelection {
                source: FolderSource {
                    dir: dir.path().join("nowhere"),
                    front: None,
                },
                objects: Vec::new(),
                category: None,
                split: FolderSplit::default(),
            }),
            ..TestSelection::default()
        };
        let e = test_observations(Split::UnseenStates, &gone)
            .unwrap_err()
            .to_string();
        assert!(e.contains("nowhere"), "{e}");
    }
}
