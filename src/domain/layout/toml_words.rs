//! A layout file's TOML read into the raw layout, with every error of toml and serde said
//! in the layout's words (`key `timing.speed`: expected a number, found a string "x"`) and
//! placed at a line and a column as an editor counts them.

use super::RawLayout;
use serde::Deserialize;
use std::ops::Range;
use toml::de::{DeTable, DeValue};

/// Reads the TOML into the raw layout. Every error says which key it is about (or, for a
/// syntax error on a line without one, which table), in the words of the layout table.
pub(super) fn parse_raw(text: &str) -> Result<RawLayout, (Range<usize>, String)> {
    let doc = DeTable::parse(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        let message = syntax_message(text, &span, e.message().trim());
        (span, message)
    })?;
    RawLayout::deserialize(toml::de::Deserializer::from(doc)).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        // the document parsed a moment ago, so it parses again: walk it for the key
        let path = match DeTable::parse(text) {
            Ok(doc) if !span.is_empty() => key_at(doc.get_ref(), span.start).unwrap_or_default(),
            _ => Vec::new(),
        };
        (span, value_message(path, e.message().trim()))
    })
}

/// The dotted path (from the top) of the deepest key whose name or value holds byte `at`.
fn key_at(table: &DeTable<'_>, at: usize) -> Option<Vec<String>> {
    table.iter().find_map(|(k, v)| {
        let below = match v.get_ref() {
            DeValue::Table(t) => key_at(t, at),
            DeValue::Array(a) => a.iter().find_map(|e| key_at(e.get_ref().as_table()?, at)),
            _ => None,
        };
        let holds = |r: Range<usize>| r.contains(&at);
        let mut path = below.or_else(|| (holds(k.span()) || holds(v.span())).then(Vec::new))?;
        path.insert(0, k.get_ref().to_string());
        Some(path)
    })
}

/// A deserialisation error of toml and serde, in the layout's words: `key `timing.speed`:
/// expected a number, found a string "x"`.
fn value_message(mut path: Vec<String>, message: &str) -> String {
    if let Some(field) = quoted_after(message, "missing field ") {
        path.push(field.to_string());
        return format!("{}: missing", key_phrase(&path));
    }
    let message = if let Some(rest) = message.strip_prefix("invalid type: ")
        && let Some((found, expected)) = rest.rsplit_once(", expected ")
    {
        format!(
            "expected {}, found {}",
            type_words(expected),
            type_words(found)
        )
    } else if let Some(field) = quoted_after(message, "unknown field ") {
        let known = message.split_once(", expected ").map_or("", |(_, k)| k);
        format!("unknown key `{field}` (expected {known})")
    } else {
        message.to_string()
    };
    format!("{}: {message}", key_phrase(&path))
}

/// serde's names of types as a layout's author knows them: `f64` -> `a number`,
/// `string "x"` -> `a string "x"`.
fn type_words(what: &str) -> String {
    if what.starts_with("struct ") || what == "map" || what == "a map" {
        return "a table".to_string();
    }
    const WORDS: [(&str, &str); 9] = [
        ("f64", "a number"),
        ("i64", "a whole number"),
        ("a string", "a string"),
        ("string", "a string"),
        ("integer", "a whole number"),
        ("floating point", "a float"),
        ("boolean", "a boolean"),
        ("a sequence", "an array"),
        ("sequence", "an array"),
    ];
    WORDS
        .iter()
        .find_map(|(serde, words)| {
            let rest = what.strip_prefix(serde)?;
            (rest.is_empty() || rest.starts_with(' ')).then(|| format!("{words}{rest}"))
        })
        .unwrap_or_else(|| what.to_string())
}

/// The text between backquotes after `prefix`: `missing field `name`` -> `name`.
fn quoted_after<'m>(message: &'m str, prefix: &str) -> Option<&'m str> {
    message
        .strip_prefix(prefix)?
        .strip_prefix('`')?
        .split('`')
        .next()
}

/// `key `a.b``, or the top-level table when the path is empty.
fn key_phrase(path: &[String]) -> String {
    if path.is_empty() {
        "top-level table".to_string()
    } else {
        format!("key `{}`", path.join("."))
    }
}

/// A TOML syntax error, with the key of its line (or the table it is in) named from the
/// text: the document did not parse, so there is no tree to walk. Only what looks like a
/// key or a table header counts; a line of junk is named by the table it stands in.
fn syntax_message(text: &str, span: &Range<usize>, message: &str) -> String {
    let at = floor_boundary(text, span.start);
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let end = text[at..].find('\n').map_or(text.len(), |i| at + i);
    let line = &text[start..end];
    let message = if message == "duplicate key" {
        "given twice"
    } else {
        message
    };
    if let Some(table) = header(line) {
        return format!("table `{table}`: {message}");
    }
    let mut path: Vec<String> = text[..start]
        .lines()
        .rev()
        .find_map(header)
        .map(|t| vec![t.to_string()])
        .unwrap_or_default();
    let key = if message == "given twice" {
        text.get(span.clone()).and_then(key_like)
    } else {
        line.split_once('=').and_then(|(k, _)| key_like(k))
    };
    match key {
        Some(k) => {
            path.push(k.to_string());
            format!("{}: {message}", key_phrase(&path))
        }
        None if path.is_empty() => format!("top-level table: {message}"),
        None => format!("table `{}`: {message}", path[0]),
    }
}

/// The name in a table header line `[a.b]` or `[[a]]`, if it is one.
fn header(line: &str) -> Option<&str> {
    let inner = line.trim().strip_prefix('[')?;
    let inner = inner.strip_prefix('[').unwrap_or(inner);
    key_like(inner.split(']').next()?)
}

/// `s` trimmed, if it reads as a (dotted, perhaps quoted) TOML key of a sensible length.
fn key_like(s: &str) -> Option<&str> {
    let s = s.trim();
    let ok = |c: char| c.is_alphanumeric() || "_-. \"'".contains(c);
    (!s.is_empty() && s.chars().count() <= 64 && s.chars().all(ok)).then_some(s)
}

/// `offset` (at most the length) moved back to the start of the character it falls in.
fn floor_boundary(text: &str, offset: usize) -> usize {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    offset
}

/// 1-based line and column (in characters, as an editor counts them) of a byte offset.
pub(super) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..floor_boundary(text, offset)];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |nl| nl + 1);
    let col = before[line_start..].chars().count() + 1;
    (line, col)
}
