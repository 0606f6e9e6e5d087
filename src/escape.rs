//! Text from input shown in a message: control characters escaped, so that an ESC read
//! from a file cannot clear the terminal the error is printed to, and a message stays on
//! one line; a long value cut, with its length said, so that the line stays readable.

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

/// The most characters of one value a message echoes.
pub const ECHO_MAX: usize = 120;

/// The most characters of a message line.
pub const LINE_MAX: usize = 300;

/// `s` escaped, and past `ECHO_MAX` characters cut there with its length said:
/// `AAAA... (100000 characters)`.
pub fn echo(s: &str) -> String {
    let escaped = escape_controls(s);
    match cut(&escaped, ECHO_MAX) {
        Some(head) => format!("{head}... ({} characters)", s.chars().count()),
        None => escaped.into_owned(),
    }
}

/// `message` with every quoted value (between a pair of `` ` ``, `'` or `"`) longer than
/// `ECHO_MAX` characters cut to that length with `...`, its length said after the closing
/// quote,
/// and the whole cut to `LINE_MAX` characters the same way: for messages composed
/// elsewhere (a TOML reader's, a session's checks) that echo what a file holds.
pub fn shorten(message: &str) -> String {
    let mut out = String::with_capacity(message.len().min(4 * LINE_MAX));
    let mut rest = message;
    while let Some(open) = rest.find(['`', '\'', '"']) {
        let quote = rest[open..].chars().next().unwrap_or('"');
        out.push_str(&rest[..=open]);
        let inside = &rest[open + 1..];
        let (value, after) = match inside.find(quote) {
            Some(close) => (&inside[..close], &inside[close..]),
            None => (inside, ""),
        };
        // a value `echo` has cut already is left as it is
        let echoed = value.ends_with(" characters)") && value.contains("... (");
        // cut, the value with its "..." is `ECHO_MAX` long, so that shortening again
        // leaves it as it is
        let long = cut(value, ECHO_MAX).is_some() && !echoed;
        match cut(value, ECHO_MAX - 3).filter(|_| long) {
            Some(head) => {
                out.push_str(head);
                out.push_str("...");
                let closing = if after.is_empty() { "" } else { &after[..1] };
                out.push_str(closing);
                out.push_str(&format!(" ({} characters)", value.chars().count()));
                rest = after.get(1..).unwrap_or("");
            }
            None => {
                out.push_str(value);
                out.push_str(after.get(..1).unwrap_or(""));
                rest = after.get(1..).unwrap_or("");
            }
        }
    }
    out.push_str(rest);
    let said = format!("... ({} characters)", out.chars().count());
    match cut(&out, LINE_MAX - said.len()) {
        Some(head) => format!("{head}{said}"),
        None => out,
    }
}

/// The first `max` characters of `s`, None when it has no more than that.
fn cut(s: &str, max: usize) -> Option<&str> {
    s.char_indices().nth(max).map(|(i, _)| &s[..i])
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

    #[test]
    fn long_values_are_cut_with_their_length() {
        let long = "é".repeat(100_000);
        assert_eq!(
            echo(&long),
            format!("{}... (100000 characters)", "é".repeat(120))
        );
        assert_eq!(echo("short\u{1b}"), "short\\u{1b}");
        assert_eq!(echo(&"x".repeat(120)), "x".repeat(120));
        // a quoted value in a message composed elsewhere, then the whole line
        let m = shorten(&format!("key `name`: found `{long}` here"));
        assert_eq!(
            m,
            format!(
                "key `name`: found `{}...` (100000 characters) here",
                "é".repeat(117)
            )
        );
        assert_eq!(shorten(&m), m);
        let m = shorten(&format!(
            "invalid type: string \"{}\", expected u64",
            "a".repeat(500)
        ));
        assert!(m.ends_with("...\" (500 characters), expected u64"), "{m}");
        let unclosed = shorten(&format!("found 'abc{}", "z".repeat(200)));
        assert!(unclosed.ends_with("... (203 characters)"), "{unclosed}");
        let many = shorten(&format!("{} end", "`ab` ".repeat(200)));
        assert_eq!(many.chars().count(), LINE_MAX, "{many}");
        assert!(many.ends_with("... (1004 characters)"), "{many}");
        assert_eq!(shorten("plain `x` 'y' \"z\""), "plain `x` 'y' \"z\"");
        let twice = format!("found `{}`", echo(&long));
        assert_eq!(shorten(&twice), twice);
    }
}
