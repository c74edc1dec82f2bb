//! Library errors as Python exceptions, with the library's message.

use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::PyErr;
use softarm::DescriptionError;

/// A robot description error: `FileNotFoundError`/`OSError` for a file that cannot be read,
/// `ValueError` for everything else (malformed, unknown keys, not physical).
pub fn description(e: DescriptionError) -> PyErr {
    match &e {
        DescriptionError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        DescriptionError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// `ValueError` with a message.
pub fn value(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// `ValueError` for the first failing pose of a batch: `"pose 17: <library message>"` (poses
/// counted from 0, as NumPy indexes them; modules in the library's message count from 1).
pub fn pose(index: usize, single: bool, e: impl std::fmt::Display) -> PyErr {
    if single {
        PyValueError::new_err(e.to_string())
    } else {
        PyValueError::new_err(format!("pose {index}: {e}"))
    }
}
