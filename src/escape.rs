//! Text from input shown in a message: control characters escaped, so that an ESC read
//! from a file cannot clear the terminal the error is printed to, and a message stays on
//! one line.

use std::borrow::Cow;

/// `s` with every control character written as Rust writes it in a string (`\u{1b}`,
/// `\0`, `\n`); unchanged (and not copied) when it has none.
pub fn escape_controls(s: &str) -> Cow<'_, str> {
    if !s.chars().any(char::is_control) {
        return Cow::Borrowed(s);
    }
    Cow::Owned(
        s.chars()
            .map(|c| {
                if c.is_control() {
                    c.escape_debug().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controls_are_escaped_and_the_rest_kept() {
        assert_eq!(escape_controls("P\u{1b}[2J"), "P\\u{1b}[2J");
        assert_eq!(escape_controls("a\0b\nc\td"), "a\\0b\\nc\\td");
        assert_eq!(escape_controls("Ölige 'x' \\"), "Ölige 'x' \\");
        assert!(matches!(escape_controls("plain"), Cow::Borrowed(_)));
    }
}
