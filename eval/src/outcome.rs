//! What the harness records: per observation and method, what each proposal
//! did. Ground truth (modes) lives here, on the evaluation side only.

use actaim_objects::modes::Mode;
use actaim_objects::{CategoryName, Split};
use serde::{Deserialize, Serialize};

/// The methods of Table I, by their metrics.json names.
pub const TABLE1_METHODS: [&str; 4] = ["actaim", "random", "where2act", "actaim_triplane"];
/// The methods of Table II.
pub const TABLE2_METHODS: [&str; 2] = ["actaim", "where2act"];
/// The three test splits, in the paper's order.
pub const TEST_SPLITS: [Split; 3] = [
    Split::UnseenStates,
    Split::UnseenInstances,
    Split::UnseenCategories,
];

/// A goal of Table II.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalTask {
    /// Decrease a DoF (the common mode: mostly pushing closed).
    DecDof,
    /// Increase a DoF (the rare mode: mostly pulling open).
    IncDof,
}

impl GoalTask {
    /// Both, in the paper's order.
    pub const ALL: [GoalTask; 2] = [GoalTask::DecDof, GoalTask::IncDof];

    /// The metrics.json name.
    pub fn name(self) -> &'static str {
        match self {
            GoalTask::DecDof => "dec_dof",
            GoalTask::IncDof => "inc_dof",
        }
    }
}

/// Which observation: one (object, state, view) of a test split.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObservationKey {
    /// Its split.
    pub split: Split,
    /// Its category.
    pub category: CategoryName,
    /// The object's name, e.g. `door_6`.
    pub object: String,
    /// Instance within the category.
    pub instance: u32,
    /// Initial state.
    pub state: u32,
    /// Camera view.
    pub view: u32,
}

/// One method's proposals on one observation (Table I).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObservationOutcomes {
    /// The method (one of [`TABLE1_METHODS`]).
    pub method: String,
    /// The observation.
    pub key: ObservationKey,
    /// The ground-truth modes feasible from the state.
    pub gt_modes: Vec<Mode>,
    /// Every mode of the object (both directions of each DoF), reachable
    /// from this state or not: the paper's "total GT modes".
    #[serde(default)]
    pub object_modes: Vec<Mode>,
    /// Per proposal, the mode it achieved; `None` when nothing moved by 10 %
    /// of its range (or the gripper could not start there).
    pub outcomes: Vec<Option<Mode>>,
}

/// One method's proposals towards one goal (Table II).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalOutcomes {
    /// The method (one of [`TABLE2_METHODS`]).
    pub method: String,
    /// The task.
    pub task: GoalTask,
    /// The observation the goal starts from.
    pub key: ObservationKey,
    /// The goal: this DoF moved this way (by at least 10 % of its range).
    pub goal: Mode,
    /// How far the goal moves its DoF, as a share of its range (positive;
    /// the goal step clamped to the range).
    #[serde(default)]
    pub goal_change: f32,
    /// Per proposal, whether it reached the goal's mode (the goal DoF moved
    /// most, the goal's way, by at least 10 % of its range).
    pub reached: Vec<bool>,
    /// Per proposal, how the DoFs moved (empty for a proposal the gripper
    /// could not start, or that was never proposed).
    #[serde(default)]
    pub motions: Vec<Option<GoalMotion>>,
}

/// How one proposal moved the DoFs, seen from its goal (fractions of each
/// DoF's range).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalMotion {
    /// The goal DoF's change in the goal's direction (negative: the other
    /// way).
    pub toward: f32,
    /// The largest absolute change of any other DoF.
    pub other: f32,
}

impl GoalOutcomes {
    /// Per proposal, whether it reached the goal by the stricter definition:
    /// the goal DoF moved the goal's way by at least half of the goal's
    /// change, and no other DoF moved by 10 % of its range or more.
    pub fn reached_strict(&self) -> Vec<bool> {
        (0..self.reached.len())
            .map(|i| {
                self.motions.get(i).copied().flatten().is_some_and(|m| {
                    m.toward >= 0.5 * self.goal_change
                        && m.other < actaim_objects::modes::SUCCESS_FRACTION
                })
            })
            .collect()
    }
}

/// The campaign's collection, for the report (Fig. 2 and the statistics).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CollectionStats {
    /// The campaign's name.
    pub campaign: String,
    /// Tasks (object x state x view) collected on.
    pub tasks: u64,
    /// Committed shards.
    pub shards: u64,
    /// Unlabeled bootstrap interactions (they train the autoencoder).
    pub bootstrap: u64,
    /// Round-0 (eps-random) interactions and their successes (ground truth).
    pub random_tried: u64,
    /// Successes among them.
    pub random_successes: u64,
    /// Adaptive-round (GMM) interactions.
    pub adaptive_tried: u64,
    /// Successes among them.
    pub adaptive_successes: u64,
    /// Successful interactions per mode name (e.g. `dof0+`), random rounds.
    pub random_modes: std::collections::BTreeMap<String, u64>,
    /// The same for the adaptive rounds.
    pub adaptive_modes: std::collections::BTreeMap<String, u64>,
    /// Interactions the self-supervised label called a success.
    pub labeled_positive: u64,
    /// Interactions that carry a label (collected with an encoder).
    pub labeled: u64,
    /// Labeled interactions whose label agrees with the ground truth (a DoF
    /// moved >= 10 % of its range) and whose label does not: how good the
    /// self-supervised labels are.
    #[serde(default)]
    pub label_agreement: LabelAgreement,
    /// Per task and labeled round, what its interactions found (Fig. 2 per
    /// task: rounds hold equal numbers of interactions).
    #[serde(default)]
    pub task_rounds: std::collections::BTreeMap<String, std::collections::BTreeMap<u32, TaskRound>>,
}

/// Self-supervised labels against the ground truth, over labeled
/// interactions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LabelAgreement {
    /// Labeled a success; a DoF moved.
    pub true_positive: u64,
    /// Labeled a success; nothing moved enough.
    pub false_positive: u64,
    /// Labeled a failure; a DoF moved.
    pub false_negative: u64,
    /// Labeled a failure; nothing moved enough.
    pub true_negative: u64,
}

impl LabelAgreement {
    /// Counts one interaction.
    pub fn add(&mut self, label: bool, moved: bool) {
        *match (label, moved) {
            (true, true) => &mut self.true_positive,
            (true, false) => &mut self.false_positive,
            (false, true) => &mut self.false_negative,
            (false, false) => &mut self.true_negative,
        } += 1;
    }
}

/// One round of one task in the collection (ground truth).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TaskRound {
    /// Interactions.
    pub tried: u64,
    /// Successful ones per mode name (e.g. `dof0+`).
    pub modes: std::collections::BTreeMap<String, u64>,
    /// The modes feasible from the task's state, by name.
    pub feasible: Vec<String>,
}

/// The point score Q_p over one observation's point cloud (Fig. 4).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointScores {
    /// The observation, e.g. `door_6 s1 v2`.
    pub name: String,
    /// Image coordinates (pixels, y down) of each visible point.
    pub points_2d: Vec<(f64, f64)>,
    /// Q_p in [0, 1] of each point, under one z drawn from the prior.
    pub scores: Vec<f64>,
}
