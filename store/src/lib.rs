//! Where shards live: a folder or an S3-compatible bucket, behind one API
//! (the `object_store` crate), with the commit layout that keeps readers
//! to exactly the shards a coordinator acknowledged.
//!
//! - [`ShardStore`] (async): the worker's side: check, upload to
//!   `pending/`, promote after the commit, list, fetch, delete; see
//!   [`store`] for the layout.
//! - [`ShardSet`] (blocking): the reader's side: the committed shards of a
//!   store, or a coordinator's list, opened and checked one by one.
//! - [`Location`] and [`S3Options`]: store URLs (`DIR`, `file:///abs/dir`,
//!   `s3://bucket/prefix`) and how to reach S3 (flags, else `AWS_*`).
//! - [`seaweed::SeaweedFs`]: a real S3 store on loopback for the tests and
//!   `actaim bench collect`.
#![warn(missing_docs)]

pub mod error;
pub mod location;
pub mod seaweed;
pub mod set;
pub mod store;

pub use error::{Error, Result};
pub use location::{Location, S3Options, split_object_url};
pub use set::{ShardEntry, ShardSet};
pub use store::{Listing, PENDING, ShardStore, StoredObject, Uploaded, is_shard_name, sha256_hex};
