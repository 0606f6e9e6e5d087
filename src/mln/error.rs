//! One error type for the whole engine. Every variant renders as a single line so that a
//! command-line caller can print it verbatim; file errors follow `file:line:col: expected X, found Y`.

use crate::escape::echo;
use thiserror::Error;

/// Everything that can go wrong in the engine. Never a panic.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MlnError {
    /// A syntax or type error in a `.mln` or `.db` file; what was found is shown with its
    /// control characters escaped and a long one cut to 120 characters.
    #[error("{file}:{line}:{col}: expected {expected}, found {}", echo(.found))]
    Parse {
        file: String,
        line: usize,
        col: usize,
        expected: String,
        found: String,
    },
    /// Evidence that does not fit the declarations (only for atoms added through the API,
    /// which carry no position).
    #[error("evidence: expected {expected}, found {}", echo(.found))]
    Evidence { expected: String, found: String },
    /// Exact inference refused because the query has too many worlds.
    #[error(
        "exact inference refused: {worlds} worlds in one component exceed the limit of {limit}; use MC-SAT (-ms) instead"
    )]
    TooManyWorlds { worlds: String, limit: u64 },
    /// Exact inference refused because one component's worlds would not fit in the memory
    /// it may take, whatever `--max-worlds` allows.
    #[error(
        "exact inference refused: {worlds} worlds in one component would take about {} (more than {}); use MC-SAT (-ms) instead",
        show_bytes(*.bytes),
        show_bytes(*.cap)
    )]
    WorldsPastMemory {
        worlds: String,
        bytes: f64,
        cap: f64,
    },
    /// A database refused at the line whose atom would take its memory past the cap.
    #[error(
        "{place}: evidence refused: {atoms} atoms with the text read would take about {} (more than {}); list fewer atoms",
        show_bytes(*.bytes),
        show_bytes(*.cap)
    )]
    DatabasePastMemory {
        place: String,
        atoms: usize,
        bytes: f64,
        cap: f64,
    },
    /// Grounding refused before it starts: the ground clauses would not fit in memory.
    #[error(
        "grounding refused: {} ground clauses (about {}) exceed the limit of {limit}; raise it with --max-ground-clauses N",
        show_count(*.clauses),
        show_bytes(*.bytes)
    )]
    TooManyGroundClauses {
        clauses: f64,
        bytes: f64,
        limit: u64,
    },
    /// A run that its time budget stopped before it had anything to give.
    #[error(
        "{what} stopped at its time budget of {seconds} s after {progress}, with nothing to write; raise --max-seconds"
    )]
    Stopped {
        what: String,
        seconds: f64,
        progress: String,
    },
    /// Grounding refused before it starts: within `--max-ground-clauses`, but past the
    /// memory the process may take.
    #[error(
        "grounding refused: {} ground clauses would take about {}, more than the {} this process may take; lower --max-ground-clauses or the domains",
        show_count(*.clauses),
        show_bytes(*.bytes),
        show_bytes(*.cap)
    )]
    GroundingPastMemory { clauses: f64, bytes: f64, cap: f64 },
    /// The evidence (or a training database) contradicts a hard formula or a functional block.
    #[error("inconsistent: {0}")]
    Inconsistent(String),
    /// As `Inconsistent`, at the evidence line (`file:line`) or file that says so.
    #[error("{place}: inconsistent: {message}")]
    InconsistentAt { place: String, message: String },
    /// A formula of a file that an algorithm cannot take, at its `file:line`.
    #[error("{place}: {message}")]
    InFile { place: String, message: String },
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

/// A count that may be past any integer: exact up to 10^15, then as `1.2e20`.
fn show_count(n: f64) -> String {
    if n < 1e15 {
        format!("{n:.0}")
    } else {
        format!("{n:.1e}")
    }
}

/// Bytes in the unit a person reads: `3.8 GB`.
fn show_bytes(b: f64) -> String {
    const UNITS: [&str; 4] = ["KB", "MB", "GB", "TB"];
    if b < 1e3 {
        return format!("{b:.0} bytes");
    }
    if b >= 1e15 {
        return format!("{b:.1e} bytes");
    }
    let i = ((b.log10() / 3.0).floor() as usize).clamp(1, 4);
    format!("{:.1} {}", b / 1000f64.powi(i as i32), UNITS[i - 1])
}

impl MlnError {
    pub(crate) fn usage(s: impl Into<String>) -> Self {
        MlnError::Usage(s.into())
    }
}
