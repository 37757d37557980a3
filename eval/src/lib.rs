//! The evaluation of actaim: the paper's Table I (sample success rate,
//! weighted modes ratio, weighted normalized entropy) and Table II
//! (goal-conditional success) measured in simulation on the three test
//! splits, for ActAIM and its baselines, and the run's report.
//!
//! Ground truth (joint positions, modes) is used here and only here: to
//! decide whether a proposal succeeded and which mode it reached.
//!
//! # Layout
//! - [`testset`]: the test splits' observations.
//! - [`harness`]: proposals of every method, executed in simulation.
//! - [`goal_image`]: where a goal image shows the object changed.
//! - [`outcome`]: what the harness records per observation and method.
//! - [`metrics`]: ssr, eta, H and the tables, from outcomes alone.
//! - [`summary`]: every average with its bootstrap interval, under both
//!   definitions, and the headline ratios.
//! - [`collection`]: the campaign's statistics and mode shares (Fig. 2).
//! - [`report`]: report.md, metrics.json and the PNG figures; [`paper`]:
//!   the paper's own numbers.

pub mod collection;
pub mod error;
pub mod goal_image;
pub mod harness;
pub mod metrics;
pub mod outcome;
pub mod paper;
pub mod report;
pub mod summary;
pub mod testset;

pub use error::{Error, Result};
