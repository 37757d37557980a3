//! Errors of the object library.

use std::path::PathBuf;

/// What can go wrong reading or writing objects.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause (in the message, not chained, so it is said once).
        cause: std::io::Error,
    },
    /// A URDF is malformed or uses something the simulator does not support.
    /// `element` names the offending element, e.g. `joint 'door_hinge'`.
    #[error("{path}: {element}: {message}")]
    Urdf {
        /// The URDF file (or `<memory>`).
        path: PathBuf,
        /// The element at fault (`robot` when the XML itself is broken).
        element: String,
        /// What is wrong.
        message: String,
    },
    /// No such object in the library.
    #[error("unknown object: {0}")]
    UnknownObject(String),
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
