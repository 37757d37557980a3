//! The crate's one error type.

/// What can go wrong when configuring, fitting or sampling.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Error {
    /// A [`crate::SamplerConfig`] field is out of range.
    #[error("invalid sampler config: `{field}` {reason}")]
    InvalidConfig {
        /// The offending field, as spelled in the config file.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The task has no visible object point, so no action can be placed.
    #[error("the task has no visible object points to act on")]
    NoVisiblePoints,
    /// An input value (point, eye or action) contains NaN or infinity.
    #[error("{what} #{index} is not finite")]
    NotFinite {
        /// Which kind of input.
        what: &'static str,
        /// Its position in the input slice (0 for a single value).
        index: usize,
    },
    /// A mixture was asked for with no sample to fit it on.
    #[error("cannot fit a Gaussian mixture on zero samples")]
    NoSamples,
    /// A stored mixture does not describe a valid distribution.
    #[error("invalid Gaussian mixture: {0}")]
    InvalidGmm(String),
}

/// Short for `Result<T, Error>`.
pub type Result<T, E = Error> = std::result::Result<T, E>;
