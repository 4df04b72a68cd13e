//! Errors. `Input` errors are the user's fault (bad file, bad value) and map to exit code 2.

use std::path::PathBuf;

/// Everything that can go wrong in the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input: a file, line and field are named in the message. The CLI exits with 2.
    #[error("{0}")]
    Input(String),
    /// An I/O failure on a named file. The cause is part of the message and not chained
    /// as a source, so that printing the whole chain does not repeat it.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        cause: IoCause,
    },
    /// The solve was cancelled (its cancel flag was set) before it finished.
    #[error("cancelled")]
    Cancelled,
    /// Anything else (a bug or an environment problem).
    #[error("{0}")]
    Other(String),
}

impl Error {
    /// A bad-input error, its message made [one line](crate::base::check::one_line).
    pub fn input(msg: impl Into<String>) -> Self {
        Error::Input(crate::base::check::one_line(&msg.into()))
    }

    /// Whether the error is the user's input (exit code 2).
    pub fn is_input(&self) -> bool {
        matches!(self, Error::Input(_))
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            cause: IoCause(source),
        }
    }
}

/// The `std::io::Error` behind [`Error::Io`], shown but not chained.
#[derive(Debug)]
pub struct IoCause(pub std::io::Error);

impl std::fmt::Display for IoCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// The result of every fallible call of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;
