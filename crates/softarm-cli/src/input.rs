//! Malformed input: the error kind that makes the binary exit with status 2.

/// A problem with what the user gave (a file, a row, a cell, an argument), as opposed to a
/// computation that failed. Its message names the file, line and column where there is one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Malformed(pub String);

impl std::fmt::Display for Malformed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Malformed {}

/// `Err(Malformed)` from a format string.
macro_rules! malformed {
    ($($arg:tt)*) => {
        $crate::input::Malformed(format!($($arg)*))
    };
}
pub(crate) use malformed;
