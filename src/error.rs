//! The crate's error type: bad input and internal failures. A claim that does not verify is a
//! [`crate::results::Verdict`], never an error.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum Error {
    /// Bad input from the user (a model file, an option, a point): exit status 2.
    #[error("{0}")]
    Input(String),
    /// A failure of the toolkit itself: exit status 1.
    #[error("internal error: {0}")]
    Internal(String),
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

impl Error {
    /// The exit status `verify` uses for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input(_) => 2,
            _ => 1,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
