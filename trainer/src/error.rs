//! Errors of the trainer.

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The shards cannot be read or hold nothing to train on.
    #[error("data: {0}")]
    Data(String),
    /// libtorch refused an operation.
    #[error("torch: {0}")]
    Torch(#[from] tch::TchError),
    /// A checkpoint is missing, from another model, or damaged.
    #[error("checkpoint {path}: {message}")]
    Checkpoint {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The encoder bundle could not be made or read.
    #[error("encoder: {0}")]
    Encoder(#[from] actaim_encoder::Error),
    /// A file could not be read or written.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        cause: std::io::Error,
    },
    /// A setting is out of range.
    #[error("{0}")]
    Config(String),
    /// JSON (checkpoint metadata, summaries).
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// Wraps an I/O error with its path.
pub fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |cause| Error::Io {
        path: path.display().to_string(),
        cause,
    }
}
