//! The articulated object library of actaim.
//!
//! Owns the data model of an object ([`ObjectSpec`]), the procedural, seeded
//! generators of the paper's twelve categories ([`categories`]), URDF export
//! and import, the fixed train/test split, the initial states, and the
//! ground-truth interaction modes used by evaluation and tests.
//!
//! This crate knows nothing of physics, rendering or the network: it is plain
//! data. Ground truth (modes, DoF states) lives here for evaluation and tests
//! only; nothing on the training path may read it.
//!
//! # Layout
//! - [`spec`]: links, shapes, joints.
//! - [`category`]: the twelve categories.
//! - [`categories`]: one generator per category, built from shared [`parts`].

pub mod categories;
pub mod category;
pub mod parts;
pub mod spec;

pub use category::Category;
pub use spec::{Geometry, JointKind, JointSpec, LinkSpec, ObjectSpec, Origin, ShapeSpec};
