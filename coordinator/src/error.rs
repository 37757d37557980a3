//! Errors of the coordinator, and their one mapping to gRPC status codes.

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The campaign file is wrong.
    #[error("campaign: {0}")]
    Config(String),
    /// A request's arguments are wrong (NaN, oversize batch, ...).
    #[error("{0}")]
    InvalidArgument(String),
    /// Unknown worker, task, lease, shard or encoder.
    #[error("{0}")]
    NotFound(String),
    /// The request is valid but the state does not allow it (stale lease,
    /// a shard that holds results of expired leases, ...).
    #[error("{0}")]
    FailedPrecondition(String),
    /// A bound was reached (registered workers, say); retry later.
    #[error("{0}")]
    ResourceExhausted(String),
    /// The durable store failed.
    #[error("store: {0}")]
    Store(String),
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl From<Error> for tonic::Status {
    fn from(e: Error) -> Self {
        match e {
            Error::InvalidArgument(m) => tonic::Status::invalid_argument(m),
            Error::NotFound(m) => tonic::Status::not_found(m),
            Error::FailedPrecondition(m) => tonic::Status::failed_precondition(m),
            Error::Config(m) => tonic::Status::failed_precondition(m),
            Error::ResourceExhausted(m) => tonic::Status::resource_exhausted(m),
            // A full disk, say: clients retry, and the coordinator reopens
            // its store by itself once it can write again.
            Error::Store(m) => tonic::Status::unavailable(format!("store: {m}")),
        }
    }
}

macro_rules! store_err {
    ($($t:ty),*) => {
        $(impl From<$t> for Error {
            fn from(e: $t) -> Self {
                Error::Store(e.to_string())
            }
        })*
    };
}

store_err!(
    redb::Error,
    redb::DatabaseError,
    redb::TransactionError,
    redb::TableError,
    redb::StorageError,
    redb::CommitError,
    redb::SetDurabilityError,
    serde_json::Error
);
