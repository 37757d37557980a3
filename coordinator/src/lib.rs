//! The collection coordinator of actaim: it runs a campaign over many tasks
//! (object instance x initial state x view), plans each task's adaptive
//! rounds (random, then eps-random plus GMM samples), hands out batches of
//! actions under leases, counts each action's result exactly once when the
//! shard holding it is committed, and keeps what counts in redb so that a
//! restart loses nothing that was acknowledged (leases stay in memory: a
//! lease lost in a restart just means its actions are handed out again).
//!
//! It knows nothing of simulation or rendering: tasks are ids, actions are
//! 10 floats, observations are the point lists workers report.
//!
//! # Layout
//! - [`config`]: the campaign file.
//! - [`records`]: what is stored; [`store`]: the redb tables and their
//!   group-committing writer thread.
//! - [`campaign`]: the state machine ([`Campaign`]): rounds, leases, results.
//! - [`service`]: the gRPC service over it, with the token check.
//! - [`metrics`]: the Prometheus text endpoint.
//! - [`error`]: [`Error`] and its one mapping to gRPC status codes.

pub mod campaign;
pub mod config;
pub mod error;
pub mod metrics;
pub mod records;
pub mod service;
pub mod store;

pub use campaign::{Campaign, LeaseOutcome, Registered, ReportedResult, Status};
pub use config::{CampaignConfig, TaskKey};
pub use error::{Error, Result};
pub use service::{Shared, serve, serve_tls};
