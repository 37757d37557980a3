//! Integration tests of the shard format, one topic per module.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
mod errors;
mod inspect;
mod recovery;
mod rotation;
mod roundtrip;
mod schema;
