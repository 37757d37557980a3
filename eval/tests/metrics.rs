//! The paper's metrics and tables against hand-computed cases, and the
//! paper's transcribed numbers.

use actaim_eval::metrics::{
    self, AVG, Metrics, goal_success_rate, observation_metrics, ssr, weighted_modes_ratio,
    weighted_normalized_entropy,
};
use actaim_eval::outcome::{GoalOutcomes, GoalTask, ObservationKey, ObservationOutcomes};
use actaim_eval::paper;
use actaim_objects::modes::{Direction, Mode};
use actaim_objects::{Category, Split};

const EPS: f64 = 1e-12;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < EPS
}

fn m(dof: usize, up: bool) -> Mode {
    Mode {
        dof,
        direction: if up {
            Direction::Increase
        } else {
            Direction::Decrease
        },
    }
}

fn key(split: Split, category: Category, state: u32) -> ObservationKey {
    ObservationKey {
        split,
        category: category.into(),
        object: format!("{}_0", category.name()),
        instance: 0,
        state,
        view: 0,
    }
}

fn obs(
    method: &str,
    split: Split,
    category: Category,
    gt: Vec<Mode>,
    outcomes: Vec<Option<Mode>>,
) -> ObservationOutcomes {
    ObservationOutcomes {
        method: method.to_string(),
        key: key(split, category, 0),
        gt_modes: gt,
        object_modes: Vec::new(),
        outcomes,
    }
}

#[test]
fn ssr_is_successes_over_proposals() {
    assert!(close(
        ssr(&[Some(m(0, true)), None, Some(m(1, false)), None]),
        0.5
    ));
    assert!(close(ssr(&[None, None, None]), 0.0));
    assert!(close(ssr(&[Some(m(3, true))]), 1.0));
    // A success outside the ground-truth modes is still a success.
    assert!(close(ssr(&[Some(m(7, true)), None]), 0.5));
}

#[test]
fn empty_proposals_give_zero_everywhere() {
    let gt = [m(0, true), m(0, false)];
    assert_eq!(ssr(&[]), 0.0);
    assert_eq!(weighted_modes_ratio(&[], &gt), 0.0);
    assert_eq!(weighted_normalized_entropy(&[], &gt), 0.0);
    let o = obs(
        "actaim",
        Split::UnseenStates,
        Category::Door,
        gt.to_vec(),
        vec![],
    );
    assert_eq!(observation_metrics(&o), Metrics::default());
    assert_eq!(goal_success_rate(&[]), 0.0);
}

#[test]
fn no_success_gives_zero() {
    let gt = [m(0, true), m(0, false)];
    let outcomes = [None, None, None, None];
    assert_eq!(ssr(&outcomes), 0.0);
    assert_eq!(weighted_modes_ratio(&outcomes, &gt), 0.0);
    assert_eq!(weighted_normalized_entropy(&outcomes, &gt), 0.0);
}

#[test]
fn weighted_modes_ratio_counts_distinct_gt_modes() {
    let gt = [m(0, true), m(0, false)];
    // ssr 1/2, one of two GT modes reached (twice): 0.5 x 1/2.
    let one = [Some(m(0, true)), Some(m(0, true)), None, None];
    assert!(close(weighted_modes_ratio(&one, &gt), 0.25));
    // Both reached: 0.5 x 2/2.
    let both = [Some(m(0, true)), Some(m(0, false)), None, None];
    assert!(close(weighted_modes_ratio(&both, &gt), 0.5));
    // A mode outside the GT modes is not discovered: ssr 1/2 x 0/2.
    let outside = [Some(m(1, true)), None];
    assert!(close(weighted_modes_ratio(&outside, &gt), 0.0));
    // ... and does not add to the count: ssr 1 x 1/2.
    let mixed = [Some(m(0, true)), Some(m(1, true))];
    assert!(close(weighted_modes_ratio(&mixed, &gt), 0.5));
    // No GT modes: 0.
    assert_eq!(weighted_modes_ratio(&one, &[]), 0.0);
}

#[test]
fn entropy_with_one_gt_mode_is_the_ssr() {
    let gt = [m(0, true)];
    // Spreading over one mode is maximal: normalized entropy 1, H = ssr = 1/4.
    let outcomes = [Some(m(0, true)), None, None, None];
    assert!(close(weighted_normalized_entropy(&outcomes, &gt), 0.25));
    assert!(close(weighted_modes_ratio(&outcomes, &gt), 0.25));
    // Successes only outside the single GT mode: 0.
    let outside = [Some(m(2, false)), None];
    assert_eq!(weighted_normalized_entropy(&outside, &gt), 0.0);
    // No GT mode at all: 0.
    assert_eq!(weighted_normalized_entropy(&outcomes, &[]), 0.0);
}

#[test]
fn entropy_of_equal_shares_is_the_ssr() {
    let gt = [m(0, true), m(0, false), m(1, true)];
    // ssr 3/4; p = 1/3 each, H = ln 3 = H_max: 3/4 x 1.
    let outcomes = [Some(m(0, true)), Some(m(0, false)), Some(m(1, true)), None];
    assert!(close(weighted_normalized_entropy(&outcomes, &gt), 0.75));
    // Same with two proposals per mode.
    let doubled = [
        Some(m(0, true)),
        Some(m(0, false)),
        Some(m(1, true)),
        Some(m(1, true)),
        Some(m(0, false)),
        Some(m(0, true)),
    ];
    assert!(close(weighted_normalized_entropy(&doubled, &gt), 1.0));
}

#[test]
fn entropy_of_unequal_shares_by_hand() {
    let gt = [m(0, true), m(0, false)];
    // 8 proposals, 4 successes: 3 on dof0+, 1 on dof0-. ssr = 0.5.
    // p = (3/4, 1/4): H = -(0.75 ln 0.75 + 0.25 ln 0.25)
    //   = 0.75 x 0.2876821 + 0.25 x 1.3862944 = 0.2157616 + 0.3465736 = 0.5623351
    // H_max = ln 2 = 0.6931472; H / H_max = 0.8112781; x ssr = 0.4056391.
    let outcomes = [
        Some(m(0, true)),
        Some(m(0, true)),
        Some(m(0, true)),
        Some(m(0, false)),
        None,
        None,
        None,
        None,
    ];
    let h = weighted_normalized_entropy(&outcomes, &gt);
    assert!((h - 0.405_639_1).abs() < 1e-7, "{h}");
    let exact = 0.5 * -(0.75f64 * 0.75f64.ln() + 0.25 * 0.25f64.ln()) / 2f64.ln();
    assert!(close(h, exact));
    // eta: both modes reached: 0.5 x 2/2.
    assert!(close(weighted_modes_ratio(&outcomes, &gt), 0.5));
}

#[test]
fn entropy_with_modes_outside_gt() {
    // Successes outside the GT modes count in p ...
    let gt4 = [m(0, true), m(0, false), m(1, true), m(1, false)];
    // ssr 1; p = (1/2, 1/2) over dof0+ and dof5+: H = ln 2, H_max = ln 4: 0.5.
    let outcomes = [Some(m(0, true)), Some(m(5, true))];
    assert!(close(weighted_normalized_entropy(&outcomes, &gt4), 0.5));
    // ... and eta counts only the GT one: 1 x 1/4.
    assert!(close(weighted_modes_ratio(&outcomes, &gt4), 0.25));

    // ... but H / H_max is clamped to 1: p = 1/4 over four modes, H = ln 4 >
    // H_max = ln 2.
    let gt2 = [m(0, true), m(0, false)];
    let spread = [
        Some(m(0, true)),
        Some(m(0, false)),
        Some(m(3, true)),
        Some(m(3, false)),
    ];
    assert!(close(weighted_normalized_entropy(&spread, &gt2), 1.0));
}

#[test]
fn observation_metrics_combines_the_three() {
    let o = obs(
        "actaim",
        Split::UnseenStates,
        Category::Door,
        vec![m(0, true), m(0, false)],
        vec![Some(m(0, true)), Some(m(0, true)), None, None],
    );
    let got = observation_metrics(&o);
    // ssr 1/2; eta 1/2 x 1/2; one mode only: p = (1), H = 0.
    assert!(close(got.ssr, 0.5));
    assert!(close(got.eta, 0.25));
    assert!(close(got.entropy, 0.0));
    assert!(got.entropy.is_sign_positive(), "no -0.0");
    assert_eq!(got.get("ssr"), Some(got.ssr));
    assert_eq!(got.get("eta"), Some(got.eta));
    assert_eq!(got.get("entropy"), Some(got.entropy));
    assert_eq!(got.get("nope"), None);
}

#[test]
fn table1_averages_categories_not_observations() {
    let gt = vec![m(0, true), m(0, false)];
    let hit = Some(m(0, true));
    let results = vec![
        // door: ssr 1 and 0 -> mean 0.5.
        obs(
            "actaim",
            Split::UnseenStates,
            Category::Door,
            gt.clone(),
            vec![hit, hit],
        ),
        obs(
            "actaim",
            Split::UnseenStates,
            Category::Door,
            gt.clone(),
            vec![None, None],
        ),
        // faucet: ssr 1/5 = 0.2.
        obs(
            "actaim",
            Split::UnseenStates,
            Category::Faucet,
            gt.clone(),
            vec![hit, None, None, None, None],
        ),
        // Another split and another method, kept apart.
        obs(
            "actaim",
            Split::UnseenCategories,
            Category::Kettle,
            gt.clone(),
            vec![hit],
        ),
        obs(
            "random",
            Split::UnseenStates,
            Category::Door,
            gt.clone(),
            vec![None],
        ),
    ];
    let t = metrics::table1(&results);
    let states = &t["actaim"]["unseen_states"];
    assert!(close(states["door"].ssr, 0.5));
    // eta on door: (1 x 1/2 + 0) / 2.
    assert!(close(states["door"].eta, 0.25));
    assert!(close(states["faucet"].ssr, 0.2));
    // avg over categories: (0.5 + 0.2) / 2 = 0.35, not over observations
    // ((1 + 0 + 0.2) / 3 = 0.4).
    assert!(close(states[AVG].ssr, 0.35));
    assert!(!close(states[AVG].ssr, 0.4));
    assert!(close(states[AVG].eta, (0.25 + 0.1) / 2.0));
    assert_eq!(states.len(), 3, "door, faucet, avg: {states:?}");
    let cats = &t["actaim"]["unseen_categories"];
    assert!(close(cats["kettle"].ssr, 1.0));
    assert!(close(cats[AVG].ssr, 1.0));
    assert!(close(t["random"]["unseen_states"][AVG].ssr, 0.0));
    assert_eq!(t.len(), 2);
    assert!(metrics::table1(&[]).is_empty());
}

#[test]
fn table2_averages_goal_success_over_categories() {
    let goal = |category, reached: Vec<bool>, task| GoalOutcomes {
        method: "actaim".to_string(),
        task,
        key: key(Split::UnseenInstances, category, 0),
        goal: m(0, true),
        goal_change: 0.3,
        reached,
        motions: Vec::new(),
    };
    let results = vec![
        goal(
            Category::Door,
            vec![true, false, false, false],
            GoalTask::DecDof,
        ),
        goal(Category::Door, vec![true, true], GoalTask::DecDof),
        goal(Category::Faucet, vec![false], GoalTask::DecDof),
        goal(Category::Faucet, vec![true], GoalTask::IncDof),
    ];
    let t = metrics::table2(&results);
    let dec = &t["actaim"]["dec_dof"]["unseen_instances"];
    // door: (1/4 + 1) / 2 = 0.625; faucet 0; avg (0.625 + 0) / 2.
    assert!(close(dec["door"], 0.625));
    assert!(close(dec["faucet"], 0.0));
    assert!(close(dec[AVG], 0.3125));
    let inc = &t["actaim"]["inc_dof"]["unseen_instances"];
    assert!(close(inc["faucet"], 1.0));
    assert!(close(inc[AVG], 1.0));
    assert_eq!(inc.len(), 2);
}

#[test]
fn paper_numbers_are_transcribed() {
    let p = paper::table1_paper("actaim", Split::UnseenStates, AVG).expect("actaim avg");
    assert!(close(p.ssr, 0.3891));
    assert!(close(p.eta, 0.3245));
    assert!(close(p.entropy, 0.3058));
    let r = paper::table1_paper("random", Split::UnseenCategories, "kitchen_pot").expect("pot");
    assert!(close(r.ssr, 0.1332));
    let c = paper::table1_paper("actaim", Split::UnseenInstances, "storage_furniture")
        .expect("cabinet");
    assert!(close(c.eta, 0.3255));
    let f =
        paper::table1_paper("actaim_pn2", Split::UnseenInstances, "refrigerator").expect("fridge");
    assert!(close(f.entropy, 0.06));
    assert!(paper::table1_paper("actaim", Split::UnseenStates, "box").is_none());
    assert!(paper::table1_paper("actaim", Split::Train, AVG).is_none());
    assert!(paper::table1_paper("nope", Split::UnseenStates, AVG).is_none());

    let w = paper::table2_paper(
        "where2act",
        GoalTask::IncDof,
        Split::UnseenCategories,
        "safe",
    );
    assert_eq!(w.map(|v| close(v, 0.3752)), Some(true));
    let a = paper::table2_paper("actaim", GoalTask::DecDof, Split::UnseenStates, AVG);
    assert_eq!(a.map(|v| close(v, 0.4559)), Some(true));
    assert!(
        paper::table2_paper(
            "actaim",
            GoalTask::DecDof,
            Split::UnseenCategories,
            "kettle"
        )
        .is_none()
    );

    // The ratios quoted in the text follow from the tables' avg columns.
    for (split, quoted) in actaim_eval::outcome::TEST_SPLITS
        .into_iter()
        .zip(paper::SSR_RATIO_ACTAIM_RANDOM)
    {
        let a = paper::table1_paper("actaim", split, AVG)
            .expect("actaim")
            .ssr;
        let r = paper::table1_paper("random", split, AVG)
            .expect("random")
            .ssr;
        assert!((a / r - quoted).abs() < 0.005, "{split}: {}", a / r);
    }

    // The whole tables: 4 methods x (7 + 7 + 4) columns; 2 x 2 rows x 18.
    let t1 = paper::paper_table1();
    assert_eq!(t1.len(), 4);
    let cells: usize = t1.values().flat_map(|s| s.values()).map(|c| c.len()).sum();
    assert_eq!(cells, 4 * 18);
    let t2 = paper::paper_table2();
    let cells: usize = t2
        .values()
        .flat_map(|t| t.values())
        .flat_map(|s| s.values())
        .map(|c| c.len())
        .sum();
    assert_eq!(cells, 4 * 18);
}
