//! wirecal's errors as Python exceptions: one class per [`ErrorKind`]
//! (defined in `wirecal/errors.py`), each carrying the sentence wirecal
//! prints, the kind, the command line's exit code, the file and the place.

use pyo3::prelude::*;
use wirecal::{Error, ErrorKind};

/// What a binding returns on failure: a wirecal error, or a Python one
/// (a wrong argument type, an array of the wrong shape).
pub enum Failure {
    /// An error of the library.
    Wirecal(Error),
    /// An error raised on the Python side of the crossing.
    Py(PyErr),
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Failure::Wirecal(e)
    }
}

impl From<PyErr> for Failure {
    fn from(e: PyErr) -> Self {
        Failure::Py(e)
    }
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> PyErr {
        match f {
            Failure::Py(e) => e,
            Failure::Wirecal(e) => Python::attach(|py| exception(py, &e)),
        }
    }
}

/// A binding's result.
pub type Res<T> = Result<T, Failure>;

/// The class of `wirecal.errors` for an error kind.
fn class(kind: ErrorKind) -> &'static str {
    match kind {
        ErrorKind::Io => "FileError",
        ErrorKind::Input => "InputError",
        ErrorKind::Unidentifiable => "UnidentifiableError",
        ErrorKind::Log => "LogError",
        ErrorKind::Infeasible => "InfeasibleError",
        ErrorKind::Output => "OutputError",
        ErrorKind::Check => "CheckError",
        ErrorKind::NotConverged => "NotConvergedError",
        // Usage, and any kind wirecal adds later: wirecal's own fault.
        _ => "InternalError",
    }
}

/// The kind as `WirecalError.kind` spells it.
fn kind_name(kind: ErrorKind) -> String {
    format!("{kind:?}")
}

/// The Python exception of `e`; if `wirecal.errors` cannot be imported (a
/// broken install), a RuntimeError with the same sentence.
fn exception(py: Python<'_>, e: &Error) -> PyErr {
    let made = (|| -> PyResult<PyErr> {
        let cls = py.import("wirecal.errors")?.getattr(class(e.kind()))?;
        let file = e.file().map(|p| p.display().to_string());
        let value = cls.call1((
            e.to_string(),
            kind_name(e.kind()),
            e.kind().exit_code(),
            file,
            e.place(),
            e.message(),
        ))?;
        Ok(PyErr::from_value(value))
    })();
    made.unwrap_or_else(|_| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
}

/// An input error of an argument, as the library words them: the place is
/// the argument's name.
pub fn argument(name: &str, message: impl Into<String>) -> Failure {
    Error::input(message).with_place(name).into()
}
