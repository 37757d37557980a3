//! The evaluation's errors.

/// What can go wrong while evaluating or reporting.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] actaim_sim::Error),
    /// A model could not be loaded or run.
    #[error(transparent)]
    Trainer(#[from] actaim_trainer::Error),
    /// An object could not be built.
    #[error(transparent)]
    Objects(#[from] actaim_objects::Error),
    /// A shard could not be read.
    #[error(transparent)]
    Shards(#[from] actaim_shards::Error),
    /// A figure could not be drawn.
    #[error("figure {path}: {message}")]
    Plot {
        /// The figure's file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Bad settings or inputs.
    #[error("{0}")]
    Config(String),
}

/// The evaluation's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Wraps an I/O error with its path.
pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.display().to_string(),
        source,
    }
}
