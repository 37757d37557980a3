//! The tests' S3 store: the store crate's real SeaweedFS.

#[allow(unused_imports)]
pub use actaim_store::seaweed::SeaweedFs;
