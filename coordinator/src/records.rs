//! What the coordinator remembers, one record type per table.

use serde::{Deserialize, Serialize};

use crate::config::TaskKey;

/// Where an action stands. Only `Pending` and `Done` are ever stored:
/// leases live in memory, so after a restart an action that was leased or
/// reported but not counted is pending again.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ActionState {
    /// Waiting for a lease.
    Pending,
    /// Handed out under a lease.
    Leased {
        /// The lease.
        lease: u64,
    },
    /// Its result came in; it counts once its shard is committed.
    Reported {
        /// The lease it was reported under.
        lease: u64,
        /// The result.
        result: ActionOutcome,
    },
    /// Counted, exactly once.
    Done {
        /// The result.
        result: ActionOutcome,
    },
}

/// A worker's result for one action.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionOutcome {
    /// y = ||E(D1) - E(D0)|| >= lambda.
    pub label: bool,
    /// ||E(D1) - E(D0)||.
    pub embedding_change: f32,
    /// False for bootstrap actions (no encoder yet).
    pub labeled: bool,
    /// The shard file (unique per worker) and the worker.
    pub shard: String,
    /// Its index in the shard.
    pub index_in_shard: u64,
    /// The worker that wrote it.
    pub worker: String,
}

/// One action.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionRecord {
    /// Global id.
    pub id: u64,
    /// Its task.
    pub task: usize,
    /// Round (`u32::MAX` for bootstrap).
    pub round: u32,
    /// The 10 floats (quaternion, point, F).
    pub values: [f32; 10],
    /// Drawn from the GMM (else random).
    pub from_gmm: bool,
    /// Where it stands.
    pub state: ActionState,
}

/// The round number of bootstrap actions.
pub const BOOTSTRAP_ROUND: u32 = u32::MAX;

/// Most adaptive rounds a campaign may have (action ids keep 12 bits for
/// the round, one code of which is the bootstrap).
pub const MAX_ROUNDS: u32 = (1 << 12) - 2;
/// Most actions of one task in one round (20 bits of the id).
pub const MAX_ACTIONS_PER_TASK_ROUND: u32 = 1 << 20;
/// Most tasks (ids stay below 2^53, exact in JSON doubles).
pub const MAX_TASKS: usize = (1 << 21) - 1;

/// An action's id, from what the action is rather than from when it was
/// drawn: task, round and place in its round. Rounds of different tasks are
/// planned in an order that follows commit timing; ids drawn from a counter
/// would follow it too, and the same seed would give different ids (and a
/// different shard order in the trainer). The task is stored plus one, so
/// that every id is >= 2^32 and never meets an id of a campaign made before
/// ids were structured (a counter from 0).
pub fn action_id(task: usize, round: u32, index: u32) -> u64 {
    let code = if round == BOOTSTRAP_ROUND {
        0
    } else {
        u64::from(round) + 1
    };
    ((task as u64 + 1) << 32) | (code << 20) | u64::from(index)
}

/// Visible object points and the camera eye.
pub type Observation = (Vec<[f32; 3]>, [f32; 3]);

/// One task's progress.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskRecord {
    /// Which task.
    pub key: TaskKey,
    /// Visible object points and the camera eye, once a worker reported
    /// them (stored in a table of their own: they are large and written once).
    #[serde(skip)]
    pub observation: Option<Observation>,
    /// Bootstrap actions generated.
    pub bootstrap_generated: bool,
    /// The adaptive round whose actions exist (None: none generated yet).
    pub round: Option<u32>,
    /// Every action id of this task, in generation order.
    pub actions: Vec<u64>,
    /// Successful (label 1) actions of the adaptive rounds, for the GMM.
    pub successes: Vec<[f32; 10]>,
    /// The GMM fitted after the last completed round (serialized).
    pub gmm: Option<serde_json::Value>,
    /// Counted actions, and the positive ones.
    pub completed: u64,
    /// Label-1 actions counted.
    pub positives: u64,
}

/// A committed shard.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardRecord {
    /// File name.
    pub shard: String,
    /// Writer.
    pub worker: String,
    /// Where the trainer finds it.
    pub location: String,
    /// Size.
    pub bytes: u64,
    /// Interactions in it.
    pub interactions: u64,
    /// When, Unix ms.
    pub committed_unix_ms: i64,
    /// SHA-256 of its bytes (hex), as the worker uploaded it; empty in
    /// campaigns committed before checksums.
    #[serde(default)]
    pub sha256: String,
}

/// A registered worker.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorkerRecord {
    /// Id.
    pub id: String,
    /// Its own name for itself.
    pub name: String,
    /// Simulation threads.
    pub threads: u32,
    /// Last request, Unix ms.
    pub last_seen_unix_ms: i64,
    /// A later worker registered under the same name: this one is gone, and
    /// nothing it sends counts any more.
    #[serde(default)]
    pub retired: bool,
}

/// Campaign-wide counters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    /// Actions made so far (ids come from [`action_id`]).
    pub next_action: u64,
    /// Next lease id (memory only between starts; see `epoch`).
    pub next_lease: u64,
    /// Starts of the coordinator on this store. Lease ids carry it in their
    /// high bits, so that a lease of an earlier start is never mistaken for
    /// one of this start.
    #[serde(default)]
    pub epoch: u64,
    /// Next worker number.
    pub next_worker: u64,
    /// Actions handed out again after their lease expired.
    pub lease_reissues: u64,
    /// Latest encoder version (0: none).
    pub encoder_version: u32,
    /// Actions issued (lease hand-outs, re-issues included).
    pub actions_issued: u64,
}
