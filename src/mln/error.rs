//! One error type for the whole engine. Every variant renders as a single line so that a
//! command-line caller can print it verbatim; file errors follow `file:line:col: expected X, found Y`.

use crate::escape::escape_controls;
use thiserror::Error;

/// Everything that can go wrong in the engine. Never a panic.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MlnError {
    /// A syntax or type error in a `.mln` or `.db` file; what was found is shown with its
    /// control characters escaped.
    #[error("{file}:{line}:{col}: expected {expected}, found {}", escape_controls(.found))]
    Parse {
        file: String,
        line: usize,
        col: usize,
        expected: String,
        found: String,
    },
    /// Evidence that does not fit the declarations (only for atoms added through the API,
    /// which carry no position).
    #[error("evidence: expected {expected}, found {}", escape_controls(.found))]
    Evidence { expected: String, found: String },
    /// Exact inference refused because the query has too many worlds.
    #[error(
        "exact inference refused: {worlds} worlds in one component exceed the limit of {limit}; use MC-SAT (-ms) instead"
    )]
    TooManyWorlds { worlds: String, limit: u64 },
    /// The evidence (or a training database) contradicts a hard formula or a functional block.
    #[error("inconsistent: {0}")]
    Inconsistent(String),
    /// A bad argument to an API function or the command line.
    #[error("usage: {0}")]
    Usage(String),
    /// An output file that is one of the inputs (it would be overwritten).
    #[error("{output}: expected an output other than the input {input}, found the same file")]
    OutputIsInput { output: String, input: String },
    /// Reading or writing a file failed.
    #[error("{path}: {message}")]
    Io { path: String, message: String },
}

impl MlnError {
    pub(crate) fn usage(s: impl Into<String>) -> Self {
        MlnError::Usage(s.into())
    }
}
