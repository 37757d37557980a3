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
//! - [`category`]: the twelve categories; [`categories`]: one generator per
//!   category, built from shared [`parts`]; [`library`]: all of them.
//! - [`state`]: the four initial states; [`split`]: the train/test split.
//! - [`modes`]: ground-truth modes and the success rule (evaluation only).
//! - [`urdf_export`], [`urdf_import`]: URDF out and in, with validation;
//!   [`placement`]: how an imported object is stood in our convention;
//!   [`folder`]: a folder of a user's objects (PartNet-Mobility's layout).

pub mod categories;
pub mod category;
pub mod error;
pub mod folder;
pub mod library;
pub mod modes;
pub mod parts;
pub mod placement;
pub mod spec;
pub mod split;
pub mod state;
pub mod testing;
pub mod urdf_export;
pub mod urdf_import;

pub use category::{Category, CategoryName};
pub use error::{Error, Result};
pub use modes::{Direction, Mode};
pub use placement::{Front, Placement};
pub use spec::{Geometry, JointKind, JointSpec, LinkSpec, ObjectSpec, Origin, ShapeSpec};
pub use split::Split;
pub use urdf_import::UrdfObject;

/// FNV-1a of `text`: stable across runs, machines and Rust versions (unlike
/// std's hasher), so seeds derived from names (tasks, observations,
/// bootstrap strata) stay the same.
pub fn stable_hash(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}
