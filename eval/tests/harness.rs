//! The harness without trained models: the random baseline alone over a
//! small test selection, which is deterministic and covers every split.

#![allow(clippy::unwrap_used)]

use actaim_eval::harness::{EvalConfig, Models, evaluate};
use actaim_eval::metrics::table1;
use actaim_eval::outcome::TEST_SPLITS;
use actaim_eval::testset::TestSelection;

fn config(seed: u64) -> EvalConfig {
    EvalConfig {
        proposals: 6,
        goal_proposals: 2,
        seed,
        selection: TestSelection {
            per_category: Some(1),
            seed,
            ..TestSelection::default()
        },
        ..EvalConfig::default()
    }
}

#[test]
fn random_proposals_are_executed_deterministically_on_every_split() {
    let a = evaluate(&Models::default(), &config(3)).unwrap();
    // 9 + 9 + 3 observations, one method, 6 proposals each.
    assert_eq!(a.table1.len(), 21);
    assert!(
        a.table1
            .iter()
            .all(|o| o.method == "random" && o.outcomes.len() == 6)
    );
    // No goal model and no Where2Act: no Table II, no heatmap.
    assert!(a.table2.is_empty() && a.point_scores.is_empty());
    for o in &a.table1 {
        assert!(!o.gt_modes.is_empty(), "{:?}", o.key);
        for m in o.outcomes.iter().flatten() {
            assert!(m.dof < 8);
        }
    }
    let t = table1(&a.table1);
    for split in TEST_SPLITS {
        assert!(t["random"].contains_key(split.name()));
    }
    let successes: usize = a
        .table1
        .iter()
        .map(|o| o.outcomes.iter().filter(|m| m.is_some()).count())
        .sum();
    assert!(successes > 0, "random interaction never succeeded");
    // Same seed, same outcomes.
    assert_eq!(a, evaluate(&Models::default(), &config(3)).unwrap());
}

#[test]
fn zero_proposals_is_refused() {
    let c = EvalConfig {
        proposals: 0,
        ..config(0)
    };
    let e = evaluate(&Models::default(), &c).err().unwrap();
    assert!(e.to_string().contains("proposals"), "{e}");
}

/// Every model's proposal settings are checked before any work, and the
/// message names the model whose settings are bad.
#[test]
fn bad_proposal_settings_are_refused_by_name() {
    use actaim_trainer::propose::ProposalSettings;
    let bad = ProposalSettings {
        top_fraction: 0.0,
        ..ProposalSettings::goal()
    };
    let goal = EvalConfig {
        goal_proposal: bad,
        ..config(0)
    };
    let e = evaluate(&Models::default(), &goal).err().unwrap();
    assert!(e.to_string().contains("goal: top fraction"), "{e}");
    let where2act = EvalConfig {
        where2act_proposal: bad,
        ..config(0)
    };
    let e = evaluate(&Models::default(), &where2act).err().unwrap();
    assert!(e.to_string().contains("where2act: top fraction"), "{e}");
    for region in [-0.01, f32::NAN] {
        let c = EvalConfig {
            goal_region_m: region,
            ..config(0)
        };
        let e = evaluate(&Models::default(), &c).err().unwrap();
        assert!(e.to_string().contains("goal region"), "{e}");
    }
}

/// A folder of PartNet-Mobility-style objects: the test set is the folder's
/// (its state 3 and its held-out object), the objects are loaded from their
/// URDFs, and random interaction succeeds on them, deterministically.
#[test]
fn a_folder_of_urdf_objects_is_evaluated_on_its_own_splits() {
    use actaim_objects::Split;
    let dir = tempfile::tempdir().unwrap();
    let folder =
        actaim_objects::testing::write_partnet_like_folder(dir.path(), &["100", "200"], &["200"])
            .unwrap();
    let c = EvalConfig {
        proposals: 24,
        selection: TestSelection {
            objects: Some(folder),
            ..config(1).selection
        },
        ..config(1)
    };
    let a = evaluate(&Models::default(), &c).unwrap();
    let seen: Vec<(Split, &str, u32)> = a
        .table1
        .iter()
        .map(|o| (o.key.split, o.key.object.as_str(), o.key.state))
        .collect();
    // Per category one observation of each split with any: 100's state 3,
    // one state of 200; no unseen category.
    assert_eq!(seen.len(), 2, "{seen:?}");
    assert_eq!(seen[0], (Split::UnseenStates, "100", 3));
    assert_eq!((seen[1].0, seen[1].1), (Split::UnseenInstances, "200"));
    for o in &a.table1 {
        assert_eq!(o.key.category.as_str(), "storage_furniture");
        // Drawer and door, both directions.
        assert_eq!(o.object_modes.len(), 4);
        assert!(!o.gt_modes.is_empty());
    }
    let successes: usize = a
        .table1
        .iter()
        .map(|o| o.outcomes.iter().filter(|m| m.is_some()).count())
        .sum();
    assert!(successes > 0, "random interaction never moved the cabinet");
    assert_eq!(a, evaluate(&Models::default(), &c).unwrap());
}
