//! Errors that read as sentences: which file, which place in it, what was expected.

use std::fmt;
use std::path::{Path, PathBuf};

/// An error on user data or on the environment.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    /// The file (or other source) the error is about, if any.
    pub file: Option<PathBuf>,
    /// Where in it: a key path, a line and column, a message index.
    pub place: Option<String>,
    /// What was wrong and what was expected.
    pub message: String,
}

/// Result alias for wirecal.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An error with only a message.
    pub fn msg(message: impl Into<String>) -> Self {
        Error {
            file: None,
            place: None,
            message: message.into(),
        }
    }

    /// An error about a place in a file.
    pub fn at(file: &Path, place: impl Into<String>, message: impl Into<String>) -> Self {
        Error {
            file: Some(file.to_path_buf()),
            place: Some(place.into()),
            message: message.into(),
        }
    }

    /// Sets the file if none is set yet.
    pub fn in_file(mut self, file: &Path) -> Self {
        if self.file.is_none() {
            self.file = Some(file.to_path_buf());
        }
        self
    }

    /// An I/O error on a file.
    pub fn io(file: &Path, err: std::io::Error) -> Self {
        Error {
            file: Some(file.to_path_buf()),
            place: None,
            message: err.to_string(),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(file) = &self.file {
            write!(f, "{}: ", file.display())?;
        }
        if let Some(place) = &self.place {
            write!(f, "{place}: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for Error {}
