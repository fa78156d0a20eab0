//! The one error type of `mdgsim-env`.

use std::path::PathBuf;

/// Which of the two CRC-32C checks of a TFRecord record failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CrcKind {
    /// The masked CRC of the 8 length bytes.
    Length,
    /// The masked CRC of the payload.
    Payload,
}

impl std::fmt::Display for CrcKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            CrcKind::Length => "length CRC",
            CrcKind::Payload => "payload CRC",
        })
    }
}

/// Everything that can go wrong in `mdgsim-env`.
///
/// Every variant names the file (or in-memory source) it concerns and, where
/// it applies, the record index and the field, so that a message alone tells
/// the user what to look at.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file does not exist.
    #[error("{}: no such file", path.display())]
    FileNotFound {
        /// The path that was asked for.
        path: PathBuf,
    },
    /// An operating-system error while reading or writing a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not in the format it was read as (not a TFRecord file,
    /// a broken gzip stream, JSON syntax, an unknown file extension).
    #[error("{file}: {detail}")]
    Format {
        /// The file or source name.
        file: String,
        /// What is wrong.
        detail: String,
    },
    /// A TFRecord record whose CRC-32C check failed.
    #[error(
        "{file}: record {record}: {which} mismatch (stored {stored:#010x}, computed {computed:#010x})"
    )]
    CorruptRecord {
        /// The file or source name.
        file: String,
        /// Index of the record in the file (0-based).
        record: usize,
        /// Which check failed.
        which: CrcKind,
        /// The masked CRC stored in the file.
        stored: u32,
        /// The masked CRC computed from the bytes read.
        computed: u32,
    },
    /// The file ends inside a record.
    #[error("{file}: truncated at record {record}: {detail}")]
    Truncated {
        /// The file or source name.
        file: String,
        /// Index of the record that is cut short (0-based).
        record: usize,
        /// What was being read and how many bytes were missing.
        detail: String,
    },
    /// A record whose payload is not a decodable `Scenario` protobuf.
    #[error("{file}: record {record}: not a Scenario protobuf: {detail}")]
    Decode {
        /// The file or source name.
        file: String,
        /// Index of the record (0-based).
        record: usize,
        /// The protobuf decoder's message.
        detail: String,
    },
    /// Well-formed input whose content does not describe a valid scenario:
    /// a missing key, a wrong type, an index out of range, an unknown enum
    /// value. `field` is a path such as `objects[3].heading`.
    #[error("{file}: record {record}: {field}: {detail}")]
    Schema {
        /// The file or source name.
        file: String,
        /// Index of the record (0 for one-scenario files).
        record: usize,
        /// Path to the offending field.
        field: String,
        /// What is wrong with it.
        detail: String,
    },
    /// The file holds fewer records than the index asked for.
    #[error("{file}: index {index} out of range: the file holds {available} scenario(s)")]
    IndexOutOfRange {
        /// The file or source name.
        file: String,
        /// The index asked for.
        index: usize,
        /// How many records the file holds.
        available: usize,
    },
    /// An agent selector that matched nothing or named an unknown track.
    #[error("selector {selector}: {detail}")]
    Selection {
        /// The selector, as written.
        selector: String,
        /// What went wrong.
        detail: String,
    },
    /// An action that cannot be applied; the simulator state is unchanged.
    #[error("action for agent {agent}: {detail}")]
    InvalidAction {
        /// The agent's track id (or the offending index when it names no track).
        agent: i64,
        /// What is wrong with it.
        detail: String,
    },
    /// IDM (or a goal) needs a lane graph the scenario does not provide.
    #[error("scenario {scenario}: cannot route: {detail}")]
    CannotRoute {
        /// The scenario id.
        scenario: String,
        /// Why.
        detail: String,
    },
    /// A configuration value that is out of range or inconsistent.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// A call made in the wrong state (e.g. stepping a finished episode).
    #[error("{0}")]
    State(String),
    /// A policy failed to plan.
    #[error("policy: {0}")]
    Policy(String),
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Wraps an I/O error on `path`, turning "not found" into
    /// [`Error::FileNotFound`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        let path = path.into();
        if source.kind() == std::io::ErrorKind::NotFound {
            Error::FileNotFound { path }
        } else {
            Error::Io { path, source }
        }
    }

    /// A [`Error::Schema`] error.
    pub fn schema(
        file: impl Into<String>,
        record: usize,
        field: impl Into<String>,
        detail: impl Into<String>,
    ) -> Self {
        Error::Schema {
            file: file.into(),
            record,
            field: field.into(),
            detail: detail.into(),
        }
    }
}
