//! The simulation core of actaim: articulated objects on multibody joints in
//! rapier3d, a floating parallel-jaw gripper, and the paper's action
//! primitive a = (p, R, F) with its outcome.
//!
//! Objects come from `actaim-objects` (procedural library or a user's URDF)
//! and always load through rapier3d-urdf; what a camera sees is handed to
//! `actaim-camera` as a [`actaim_camera::RenderScene`]. This crate knows
//! nothing of the network or of learning. Joint positions and modes in an
//! [`Outcome`] are ground truth, for evaluation and tests only.
//!
//! # Layout
//! - [`config`]: rates, distances, speeds, forces.
//! - [`model`]: an object loaded once ([`ObjectModel`]); its meshes'
//!   shapes (`meshes`) and their [`convex_cache`].
//! - [`scene`]: a world with the object in one state ([`Scene`]).
//! - [`gripper`]: the floating Franka-like hand.
//! - [`action`], [`episode`]: the primitive and [`execute`].
//! - [`observe`]: cameras around an object, depth, point cloud, TSDF.
//! - [`random_policy`]: uniform random actions (round 0, the random baseline).
//! - [`bench`]: the measured workloads behind `actaim bench sim`.
//! - [`peers`]: the work `actaim bench peers` gives other simulators, done
//!   here too.

pub mod action;
pub mod bench;
mod branches;
pub mod config;
pub mod convex_cache;
pub mod episode;
pub mod error;
pub mod gripper;
mod meshes;
pub mod model;
pub mod observe;
pub mod peers;
pub mod random_policy;
pub mod scene;

pub use action::{Action, ActionError};
pub use config::SimConfig;
pub use convex_cache::ConvexCache;
pub use episode::{Outcome, execute};
pub use error::{Error, Result};
pub use model::ObjectModel;
pub use observe::{Framing, Observation, ObserveConfig, observe, render_view};
pub use scene::Scene;
