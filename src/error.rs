//! The crate's error type: bad input and internal failures. A claim that does not verify is a
//! [`crate::results::Verdict`], never an error.

use std::path::{Path, PathBuf};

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
    /// A file-system operation on a named path failed (writing the report, reading a part file).
    /// Exit status 2 when the cause is the user's (see [`Error::is_user_io`]), else 1.
    #[error("cannot {op} {}: {source}", path.display())]
    Path {
        /// What was being done, as a verb phrase ("create the folder", "write").
        op: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// The exit status `verify` uses for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input(_) => 2,
            Error::Path { source, .. } if Error::is_user_io(source) => 2,
            _ => 1,
        }
    }

    /// An [`Error::Path`] for `op` on `path`.
    pub fn path(op: &'static str, path: &Path, source: std::io::Error) -> Error {
        Error::Path {
            op,
            path: path.to_path_buf(),
            source,
        }
    }

    /// I/O failures caused by where the user asked us to read or write, not by the toolkit: a
    /// missing parent, a file where a folder is needed (or the reverse), no permission, a
    /// read-only file system, a full disk, a file-size limit or quota.
    pub fn is_user_io(e: &std::io::Error) -> bool {
        use std::io::ErrorKind as K;
        matches!(
            e.kind(),
            K::NotFound
                | K::NotADirectory
                | K::IsADirectory
                | K::PermissionDenied
                | K::ReadOnlyFilesystem
                | K::StorageFull
                | K::FileTooLarge
                | K::QuotaExceeded
                | K::AlreadyExists
                | K::DirectoryNotEmpty
                | K::InvalidFilename
                | K::CrossesDevices
        )
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
