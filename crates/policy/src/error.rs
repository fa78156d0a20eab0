//! The crate's error type.

/// What can go wrong in the policy crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A setting or argument is out of range.
    #[error("config: {0}")]
    Config(String),
    /// A tensor or mask has the wrong shape.
    #[error("{what}: expected shape {expected}, got {got}")]
    Shape {
        /// What was passed.
        what: String,
        /// The shape wanted.
        expected: String,
        /// The shape given.
        got: String,
    },
    /// A mask schedule is not valid (named step and reason).
    #[error("schedule: {0}")]
    Schedule(String),
    /// A checkpoint cannot be read, or does not fit the model (names the file and tensor).
    #[error("checkpoint {file}: {detail}")]
    Checkpoint {
        /// The file.
        file: String,
        /// What is wrong.
        detail: String,
    },
    /// A scenario could not be read or simulated (the simulator's error names the file and record).
    #[error(transparent)]
    Env(#[from] mdgsim_env::Error),
    /// A file could not be written or read.
    #[error("{path}: {detail}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        detail: String,
    },
    /// An error from candle.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}

/// Result with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::Io`] for `path`.
    pub fn io(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        Self::Io {
            path: path.display().to_string(),
            detail: e.to_string(),
        }
    }
}
