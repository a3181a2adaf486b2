//! The library's one error type. Every error that comes from a file or a user names the file
//! and the field, so a person can fix the input without reading code.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input is wrong: a field is missing, malformed or out of range.
    #[error("{}: {field}: {message}", file.display())]
    Input { file: PathBuf, field: String, message: String },
    /// An input file could not be read. (The I/O error is part of the message, not a
    /// separate source, so it is printed once.)
    #[error("{}: cannot read: {error}", path.display())]
    Read { path: PathBuf, error: std::io::Error },
    /// An output file could not be written.
    #[error("{}: cannot write: {error}", path.display())]
    Write { path: PathBuf, error: std::io::Error },
    /// A scorer failed while scoring (a GPU lost or timed out): the search stops rather than
    /// take empty shadows for scores.
    #[error("the {scorer} scorer failed: {message}")]
    Scorer { scorer: &'static str, message: String },
    /// The user cancelled long work (Ctrl-C in the CLI, Cancel in the app).
    #[error("cancelled")]
    Cancelled,
}

impl Error {
    /// An input error about `field` of `file`.
    pub fn input(file: impl AsRef<Path>, field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Input { file: file.as_ref().to_path_buf(), field: field.into(), message: message.into() }
    }

    /// True for errors caused by the input (the CLI exits with status 2 for these).
    pub fn is_input_error(&self) -> bool {
        matches!(self, Error::Input { .. } | Error::Read { .. })
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
