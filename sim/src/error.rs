//! Errors of the simulator.

use crate::action::ActionError;

/// What can go wrong building a scene or running an episode.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The object could not be read or is invalid.
    #[error(transparent)]
    Object(#[from] actaim_objects::Error),
    /// The camera or TSDF settings are invalid.
    #[error(transparent)]
    Camera(#[from] actaim_camera::Error),
    /// The action was rejected before anything was executed.
    #[error("invalid action: {0}")]
    InvalidAction(ActionError),
    /// The initial state index or the number of DoF positions is wrong.
    #[error("invalid state: {0}")]
    InvalidState(String),
    /// The configuration makes no sense (e.g. a zero time step).
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// The physics blew up during an episode (a joint position or the
    /// gripper's pose became NaN or infinite, or a joint ended more than its
    /// whole range beyond a limit): nothing can be measured. Callers treat
    /// it like a rejected action: nothing moved.
    #[error("{object}: the simulation diverged ({what})")]
    Diverged {
        /// The object's name.
        object: String,
        /// What went non-finite.
        what: String,
    },
    /// A file could not be written (`actaim bench peers`' exported work).
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        cause: std::io::Error,
    },
    /// rapier3d-urdf could not build what validation let through.
    #[error("{object}: physics model: {message}")]
    Physics {
        /// The object's name.
        object: String,
        /// What failed.
        message: String,
    },
}

// By hand rather than `#[from]`: the cause is in the message already, and a
// chained source would print it twice.
impl From<ActionError> for Error {
    fn from(e: ActionError) -> Self {
        Error::InvalidAction(e)
    }
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
