//! The store's errors: each names the store (URL, and the endpoint for S3)
//! or the shard it is about.

use std::path::PathBuf;

/// What can go wrong with a shard store.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The URL is not a folder, `file:///abs/dir` or `s3://bucket/prefix`.
    #[error(
        "{url:?} is not a shard store (a folder, file:///abs/dir or s3://bucket/prefix): {reason}"
    )]
    BadUrl {
        /// What was given.
        url: String,
        /// Why it is refused.
        reason: String,
    },
    /// The store cannot be used at all (checked before any work): missing
    /// bucket, refused credentials, unreachable endpoint.
    #[error("shard store {store}: {reason}")]
    Unusable {
        /// The store, with its endpoint.
        store: String,
        /// What is wrong, and the store's own message.
        reason: String,
    },
    /// One operation on the store failed.
    #[error("shard store {store}: {what}: {source}")]
    Store {
        /// The store, with its endpoint.
        store: String,
        /// The operation and object.
        what: String,
        /// The object store's error.
        #[source]
        source: object_store::Error,
    },
    /// An object is not what the coordinator committed.
    #[error("shard {shard}: {reason}")]
    Mismatch {
        /// The shard's URL.
        shard: String,
        /// Size or checksum, expected and found.
        reason: String,
    },
    /// A local file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// The shard itself does not read.
    #[error(transparent)]
    Shard(#[from] actaim_shards::Error),
    /// The async runtime behind the blocking reader could not start.
    #[error("starting the store's I/O threads: {0}")]
    Runtime(std::io::Error),
}

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// Whether the object (or its bucket) was not found.
    #[must_use]
    pub fn is_not_found(&self) -> bool {
        matches!(
            self,
            Self::Store {
                source: object_store::Error::NotFound { .. },
                ..
            }
        )
    }
}

/// The store's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
