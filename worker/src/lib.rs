//! The collection worker of actaim: it leases a batch of actions for one
//! task from the coordinator, builds the task's scene with the simulator
//! (observation before cached per task: depth, point cloud, TSDF), executes
//! each action on its cores, renders the view after with the gripper out,
//! labels it by the change in the published depth encoder's embedding
//! (pure-Rust forward pass: no libtorch), writes the tuples to MCAP shards,
//! uploads them to the shard store (a folder or S3), reports the results
//! and commits the shards; only a committed shard is ever promoted to
//! where readers look.
//!
//! # Layout
//! - [`client`]: the gRPC client, token, retries with backoff.
//! - [`settings`]: the campaign's simulation and camera settings.
//! - [`executor`]: the per-task context and the parallel batch execution.
//! - [`storage`]: spool, upload, promote, reconcile.
//! - [`run`]: the lease loop.

pub mod client;
pub mod error;
pub mod executor;
pub mod metrics;
pub mod run;
pub mod settings;
pub mod storage;

pub use error::{Error, Result};
pub use run::{WorkerOptions, WorkerSummary, run};
