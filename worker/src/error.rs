//! Errors of the worker.

/// What can stop a worker.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The coordinator refused a request or could not be reached.
    #[error("coordinator: {0}")]
    Rpc(#[from] tonic::Status),
    /// The TLS handshake with the coordinator failed (not retried).
    #[error("TLS with the coordinator: {0}")]
    Tls(String),
    /// The coordinator's address is wrong.
    #[error("coordinator address: {0}")]
    Address(String),
    /// Simulating or rendering failed.
    #[error(transparent)]
    Sim(#[from] actaim_sim::Error),
    /// Writing a shard failed.
    #[error(transparent)]
    Shards(#[from] actaim_shards::Error),
    /// The encoder could not be loaded or run.
    #[error(transparent)]
    Encoder(#[from] actaim_encoder::Error),
    /// The task names an unknown object.
    #[error(transparent)]
    Object(#[from] actaim_objects::Error),
    /// The shard store failed (after retries) or cannot be used.
    #[error(transparent)]
    Store(#[from] actaim_store::Error),
    /// The coordinator sent something malformed.
    #[error("protocol: {0}")]
    Protocol(String),
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
