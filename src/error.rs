//! Errors that read as sentences: which file, which place in it, what was
//! expected. Each has a [`ErrorKind`] a caller can match on, and the error
//! underneath (an [`std::io::Error`], a TOML, JSON, MCAP or Rerun error, or a
//! wirecal error given context) as its [`source`](std::error::Error::source).
//!
//! The sentence ([`Display`](fmt::Display)) is complete on its own, the
//! source's text included: print it, and use `source()` to act on the
//! underlying error (e.g. `io::ErrorKind::NotFound`), not to print it again.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What went wrong, for a caller to act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// A file could not be read or written (missing, unreadable, no space);
    /// the [`std::io::Error`] is the source.
    Io,
    /// Bad input: a value, a name or a file's content is not what was
    /// expected (scenario, asset, CSV, pose grid, compensation table, or a
    /// function's argument). The file and the place in it when it came from one.
    Input,
    /// The data cannot identify the model (or fit what is asked of it): no
    /// pose, too few readings or distinct points for the parameters, no
    /// parameter to estimate, singular information, no pose measured.
    Unidentifiable,
    /// A log that cannot be replayed: no readable run metadata, an unsupported
    /// format version, a missing channel, a wrong schema, an asset in it that
    /// does not parse. (A log cut short is read up to the cut, with warnings.)
    Log,
    /// What was asked cannot be done physically or geometrically: a target
    /// out of reach, a pose that does not settle, a layout or test cube that
    /// does not fit.
    Infeasible,
    /// An output could not be encoded or written by the library that writes
    /// it (JSON, TOML, MCAP, Rerun); that library's error is the source.
    Output,
    /// A call out of order, or an invariant of wirecal's own broken: readings
    /// before zeroing, truth on a log opened without truth channels, a
    /// recording's bench before it was logged.
    Usage,
    /// The results missed expectations the scenario sets.
    Check,
}

impl ErrorKind {
    /// The code the `wirecal` command exits with on an error of this kind:
    /// 2 for bad input or a request that cannot be met (as clap's own refusal
    /// of a flag), so a batch scheduler need not retry what would fail the
    /// same; 1 for missed expectations (`--check`: the outputs are written and
    /// say which) and every other error. (The `cli` branch's table, whose 1
    /// and 2 these are, gives the others codes of their own.)
    pub fn exit_code(self) -> u8 {
        match self {
            ErrorKind::Input | ErrorKind::Infeasible => 2,
            _ => 1,
        }
    }
}

/// An error on user data, on the environment or on a call.
#[derive(Debug, Clone)]
pub struct Error {
    kind: ErrorKind,
    file: Option<PathBuf>,
    place: Option<String>,
    message: String,
    source: Option<Arc<dyn std::error::Error + Send + Sync>>,
}

/// Result alias for wirecal.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An error of `kind` that says `message`.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Error {
            kind,
            file: None,
            place: None,
            message: message.into(),
            source: None,
        }
    }

    /// Bad input ([`ErrorKind::Input`]) not tied to a file.
    pub fn input(message: impl Into<String>) -> Self {
        Error::new(ErrorKind::Input, message)
    }

    /// Data that cannot identify the model ([`ErrorKind::Unidentifiable`]).
    pub fn unidentifiable(message: impl Into<String>) -> Self {
        Error::new(ErrorKind::Unidentifiable, message)
    }

    /// Something that cannot be done physically ([`ErrorKind::Infeasible`]).
    pub(crate) fn infeasible(message: impl Into<String>) -> Self {
        Error::new(ErrorKind::Infeasible, message)
    }

    /// A call out of order ([`ErrorKind::Usage`]).
    pub(crate) fn usage(message: impl Into<String>) -> Self {
        Error::new(ErrorKind::Usage, message)
    }

    /// Bad input at a place in a file ([`ErrorKind::Input`]).
    pub fn at(file: &Path, place: impl Into<String>, message: impl Into<String>) -> Self {
        Error::input(message).in_file(file).with_place(place)
    }

    /// A log that cannot be replayed, at a place in it ([`ErrorKind::Log`]).
    pub(crate) fn log(file: &Path, place: impl Into<String>, message: impl Into<String>) -> Self {
        Error::new(ErrorKind::Log, message)
            .in_file(file)
            .with_place(place)
    }

    /// An I/O error on a file ([`ErrorKind::Io`]); the sentence is the I/O error's.
    pub fn io(file: &Path, err: std::io::Error) -> Self {
        Error::new(ErrorKind::Io, err.to_string())
            .in_file(file)
            .with_source(err)
    }

    /// An output `what` could not be encoded or written ([`ErrorKind::Output`]):
    /// "`what`: `err`".
    pub fn output(what: &str, err: impl std::error::Error + Send + Sync + 'static) -> Self {
        Error::new(ErrorKind::Output, format!("{what}: {err}")).with_source(err)
    }

    /// This error behind `what`: "`what`: this error", of the same kind, with
    /// this error as the source.
    pub(crate) fn context(self, what: impl fmt::Display) -> Self {
        Error {
            kind: self.kind,
            file: None,
            place: None,
            message: format!("{what}: {self}"),
            source: Some(Arc::new(self)),
        }
    }

    /// This error reported at `place` of `file` (e.g. the scenario field that
    /// named the file it is about), of the same kind, with this error as the source.
    pub(crate) fn context_at(self, file: &Path, place: impl Into<String>) -> Self {
        Error {
            kind: self.kind,
            file: Some(file.to_path_buf()),
            place: Some(place.into()),
            message: self.to_string(),
            source: Some(Arc::new(self)),
        }
    }

    /// Sets the file if none is set yet.
    pub(crate) fn in_file(mut self, file: &Path) -> Self {
        if self.file.is_none() {
            self.file = Some(file.to_path_buf());
        }
        self
    }

    /// Sets the place in the file.
    pub(crate) fn with_place(mut self, place: impl Into<String>) -> Self {
        self.place = Some(place.into());
        self
    }

    /// Replaces a leading `from` in the place with `to`: how the command
    /// line names a value by its flag (`shard` → `--shard`) where the
    /// library names it by what it is.
    pub fn relabel(mut self, from: &str, to: &str) -> Self {
        if let Some(rest) = self.place.as_deref().and_then(|p| p.strip_prefix(from)) {
            self.place = Some(format!("{to}{rest}"));
        }
        self
    }

    /// Sets the kind.
    pub(crate) fn with_kind(mut self, kind: ErrorKind) -> Self {
        self.kind = kind;
        self
    }

    /// Sets the underlying error.
    pub fn with_source(mut self, err: impl std::error::Error + Send + Sync + 'static) -> Self {
        self.source = Some(Arc::new(err));
        self
    }

    /// Appends what was expected to the message.
    pub(crate) fn with_hint(mut self, hint: &str) -> Self {
        self.message = format!("{} ({hint})", self.message);
        self
    }

    /// What went wrong.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The file (or other source) the error is about, if any.
    pub fn file(&self) -> Option<&Path> {
        self.file.as_deref()
    }

    /// Where in it: a key path, a line and column, a message index.
    pub fn place(&self) -> Option<&str> {
        self.place.as_deref()
    }

    /// What was wrong and what was expected, without the file and place.
    pub fn message(&self) -> &str {
        &self.message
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

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source
            .as_deref()
            .map(|e| e as &(dyn std::error::Error + 'static))
    }
}
