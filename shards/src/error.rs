//! The crate's error type: every variant that concerns a file names it.

use std::path::PathBuf;

/// What went wrong writing, reading, recovering or inspecting a shard.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An operating-system call on a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not an MCAP file at all (empty, too short, wrong magic).
    #[error("{path}: not an MCAP shard: {reason}")]
    NotAShard {
        /// The file concerned.
        path: PathBuf,
        /// Why, in words.
        reason: String,
    },
    /// The file starts like an MCAP file but has no valid summary or footer:
    /// a writer that crashed or a copy cut short.
    #[error(
        "{path}: truncated or unfinished shard ({reason}); `actaim shards recover` copies its complete interactions"
    )]
    Truncated {
        /// The file concerned.
        path: PathBuf,
        /// What the MCAP layer said.
        reason: String,
    },
    /// The MCAP layer failed while reading or writing.
    #[error("{path}: MCAP error: {source}")]
    Mcap {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        source: mcap::McapError,
    },
    /// A message decoded as MCAP but its content is not what the shard format
    /// says (bad JSON, bad protobuf, wrong sizes).
    #[error("{path}: bad {topic} message: {reason}")]
    BadMessage {
        /// The file concerned.
        path: PathBuf,
        /// The topic of the message.
        topic: String,
        /// What was wrong.
        reason: String,
    },
    /// A record handed to the writer cannot be stored (inconsistent buffers,
    /// non-finite values where the format needs finite ones).
    #[error("invalid record: {0}")]
    InvalidRecord(String),
    /// An interaction named a task that this writer has not been given with
    /// [`crate::ShardWriter::write_task`].
    #[error("interaction for unknown task {0:?}: call write_task first")]
    UnknownTask(String),
    /// A shard file that the writer would create or commit already exists.
    #[error("{0}: shard file already exists; use a unique prefix per writer")]
    AlreadyExists(PathBuf),
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::Io`] naming `path`.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// An [`Error::Mcap`] naming `path`.
    pub(crate) fn mcap(path: impl Into<PathBuf>, source: mcap::McapError) -> Self {
        Self::Mcap {
            path: path.into(),
            source,
        }
    }
}
