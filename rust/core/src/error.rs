//! The one error type of the core. Each variant names what is wrong, so that the bindings can
//! turn it into a Python exception with a message a user can act on.

use thiserror::Error;

/// Everything the core can refuse.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// An input value is out of its domain (NaN pose, wrong shape, bad parameter...).
    #[error("invalid input: {0}")]
    Invalid(String),
    /// A mesh cannot be turned into an object.
    #[error("invalid mesh: {0}")]
    Mesh(String),
    /// The hand description (URDF or parameter file) is malformed or inconsistent.
    #[error("invalid hand description: {0}")]
    Hand(String),
}

impl Error {
    /// The same error, of the same kind, with `what` before its message ("pose 3: ...").
    pub fn within(self, what: impl std::fmt::Display) -> Error {
        match self {
            Error::Invalid(m) => Error::Invalid(format!("{what}: {m}")),
            Error::Mesh(m) => Error::Mesh(format!("{what}: {m}")),
            Error::Hand(m) => Error::Hand(format!("{what}: {m}")),
        }
    }
}

/// Result with the core's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// Shorthand for `Err(Error::Invalid(..))` with `format!` arguments.
#[macro_export]
macro_rules! invalid {
    ($($arg:tt)*) => { $crate::error::Error::Invalid(format!($($arg)*)) };
}
