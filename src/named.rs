//! Kinds a user names (agents, confidence measures, pi model forms): one list, the enum's
//! variants as clap's `ValueEnum` derives it, gives the names, the parser, the error that
//! lists them and the command line's `[possible values: ...]`, so that adding a variant
//! touches its enum only.

/// The user's name of `kind` (`margin`, `per-option`).
pub fn name<T: clap::ValueEnum>(kind: &T) -> String {
    kind.to_possible_value()
        .map(|v| v.get_name().to_string())
        .unwrap_or_default()
}

/// Every name of `T`, in its variants' order: `margin, entropy, visits`.
pub fn names<T: clap::ValueEnum>() -> String {
    T::value_variants()
        .iter()
        .map(name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// A name that is none of a kind's: what was expected, and what was found (its control
/// characters escaped).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected {expected}, found `{found}`")]
pub struct NameError {
    pub expected: String,
    pub found: String,
}

impl NameError {
    pub fn new(expected: impl Into<String>, found: &str) -> NameError {
        NameError {
            expected: expected.into(),
            found: crate::escape::escape_controls(found).into_owned(),
        }
    }
}

/// The `T` named `s`, or `expected {what} ({names}), found `s``.
pub fn parse<T: clap::ValueEnum>(s: &str, what: &str) -> Result<T, NameError> {
    T::from_str(s, false).map_err(|_| NameError::new(format!("{what} ({})", names::<T>()), s))
}

/// `FromStr` and `Display` for a `ValueEnum` through this module: `named!(AgentKind, "an
/// agent")`.
#[macro_export]
macro_rules! named {
    ($kind:ty, $what:expr) => {
        impl std::str::FromStr for $kind {
            type Err = $crate::named::NameError;
            fn from_str(s: &str) -> Result<$kind, $crate::named::NameError> {
                $crate::named::parse(s, $what)
            }
        }
        impl std::fmt::Display for $kind {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(&$crate::named::name(self))
            }
        }
    };
}
