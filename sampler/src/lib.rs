//! Action samplers of the adaptive collection: uniform random actions and per-task Gaussian mixtures.
//!
//! The coordinator plans every task's rounds with this crate (the paper's
//! "Adaptive data collection"): round 0 is the random policy, later rounds
//! mix `eps * M` random actions with `(1 - eps) * M` draws from a Gaussian
//! mixture fitted by EM on the task's successful actions. Actions are plain
//! `[f32; 10]` vectors `(q, p, F)` in the world frame ([`Action`]); the crate
//! knows nothing of the simulator or of rendering.
//!
//! # Layout
//! - [`action`]: the 10-vector layout, accessors, quaternion canonicalization.
//! - [`random`]: the random policy ([`random_action`], [`uniform_unit`]).
//! - [`gmm`]: the mixture ([`Gmm`]): EM with k-means++ start, K by BIC,
//!   sampling, serde; `gmm/em.rs` is EM for one K, `gmm/select.rs` the K sweep.
//! - [`kdtree`]: nearest visible point, for snapping mixture draws.
//! - [`schedule`]: a task's round batch ([`round_batch`]) and refit ([`refit`]).
//! - [`config`]: [`SamplerConfig`] (the campaign file's sampler section).
//! - [`error`]: the one error type, [`Error`].

pub mod action;
pub mod config;
pub mod error;
pub mod gmm;
pub mod kdtree;
pub mod random;
pub mod schedule;

pub use action::{ACTION_DIM, Action};
pub use config::{KSelection, SamplerConfig};
pub use error::{Error, Result};
pub use gmm::{FitOptions, FitSummary, Gmm};
pub use random::{random_action, uniform_unit};
pub use schedule::{Origin, PlannedAction, VisibleSurface, refit, round_batch};
