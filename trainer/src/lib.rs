//! The learner of actaim, on tch (libtorch): the depth autoencoder, the
//! ActAIM model (mode selector, tri-plane geometry encoder or PointNet++,
//! action critics and policy) and its goal-conditional fine-tuning, trained
//! from the collection's MCAP shards.
//!
//! Only this crate (and the `actaim` binary above it) links libtorch; the
//! simulator, shards, coordinator and worker build without it.
//!
//! # Layout
//! - [`data`]: the dataset over shards (streaming, shuffle buffer, split).
//! - [`autoencoder`]: E_D / D_D and the encoder bundle the workers read;
//!   [`calibrate`]: the unit of the label threshold, measured on it.
//! - [`geometry`]: the tri-plane encoder (TSDF -> v_p); [`pointnet`]: the
//!   PointNet++ alternative.
//! - [`model`]: the ActAIM model and its losses.
//! - [`goal`]: the goal-conditional mode net and its negatives;
//!   [`goal_cue`]: the goal-conditional heads that read the goal image at
//!   the point.
//! - [`optim`]: Adam with checkpointable state; [`schedule`]: its rate
//!   over a run; [`checkpoint`]: files.
//! - [`where2act`]: the Where2Act-style baseline's primitives.
//! - [`propose`]: inference: proposals from the prior, a goal or a
//!   primitive, and Q_p over a point cloud.
//! - [`train`]: the runs, with resume, curves and summaries.
//! - [`device`]: `--device cpu|cuda|auto`.
//! - [`bench`]: `actaim bench train`.

pub mod autoencoder;
pub mod bench;
pub mod calibrate;
pub mod checkpoint;
pub mod data;
pub mod device;
pub mod error;
pub mod geometry;
pub mod goal;
pub mod goal_cue;
pub mod model;
pub mod optim;
pub mod pointnet;
pub mod propose;
pub mod schedule;
pub mod train;
pub mod where2act;

pub use error::{Error, Result};
