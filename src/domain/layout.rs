//! Room layouts in TOML: positions with coordinates, counts, palette, pinned placement,
//! timing and the step cap. Every error names the file, the line and the key.

use super::colour::Colour;
use super::state::{MAX_BASKETS, MAX_OBJECTS, MAX_POSITIONS, MAX_THINGS};

/// Bounds on speed and coordinates, so that every Goto's duration is a finite number.
const MIN_SPEED: f64 = 1e-6;
const MAX_SPEED: f64 = 1e6;
const MAX_COORDINATE: f64 = 1e6;
use crate::escape::escape_controls;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// Largest layout file read: 256 positions take about 20 KB, so a larger file is no
/// layout (and reading a device such as /dev/zero must end).
const MAX_LAYOUT_BYTES: u64 = 1 << 20;

/// The paper's room, embedded so that `sorter` runs with no files around it.
pub const CLASSIC_TOML: &str = include_str!("../../layouts/classic.toml");
pub const LARGE_TOML: &str = include_str!("../../layouts/large.toml");

#[derive(Clone, Debug, PartialEq)]
pub struct Position {
    pub name: String,
    pub x: f64,
    pub y: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Distance units per time unit.
    pub speed: f64,
    /// Standard deviation of the multiplicative noise on a Goto's duration.
    pub noise_sd: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub name: String,
    pub objects: usize,
    pub baskets: usize,
    pub palette: Vec<Colour>,
    pub positions: Vec<Position>,
    /// For each thing (objects first), the position it is pinned to, if any.
    pub pinned: Vec<Option<usize>>,
    pub timing: Timing,
    pub step_cap: u32,
}

/// A layout that could not be read: `file:line:col: message` (the file alone when the
/// place is not known, `line` 0), shown with control characters escaped: the message
/// quotes the file's values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}: {}", place(*.line, *.col), escape_controls(.message))]
pub struct LayoutError {
    pub file: String,
    pub line: usize,
    pub col: usize,
    pub message: String,
}

fn place(line: usize, col: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}:{col}")
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLayout {
    name: Spanned<String>,
    objects: Spanned<i64>,
    baskets: Spanned<i64>,
    palette: Spanned<Vec<Spanned<String>>>,
    step_cap: Spanned<i64>,
    timing: RawTiming,
    positions: Spanned<Vec<Spanned<RawPosition>>>,
    placement: Option<Spanned<BTreeMap<String, Spanned<String>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTiming {
    speed: Spanned<f64>,
    noise_sd: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPosition {
    name: Spanned<String>,
    x: Spanned<f64>,
    y: Spanned<f64>,
}

impl Layout {
    /// The embedded classic room.
    pub fn classic() -> Layout {
        Layout::from_toml(CLASSIC_TOML, "layouts/classic.toml").expect("embedded layout is valid")
    }

    /// The embedded large room (4 objects, 4 baskets, 8 positions): where experiments
    /// test whether what was taught in the classic room transfers.
    pub fn large() -> Layout {
        Layout::from_toml(LARGE_TOML, "layouts/large.toml").expect("embedded layout is valid")
    }

    pub fn load(path: &Path) -> Result<Layout, LayoutError> {
        let file = path.display().to_string();
        let fail = |line: usize, col: usize, message: String| LayoutError {
            file: file.clone(),
            line,
            col,
            message,
        };
        let bytes = crate::files::read_bounded(path, MAX_LAYOUT_BYTES)
            .map_err(|e| fail(0, 0, format!("cannot read layout: {e}")))?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let valid = e.utf8_error().valid_up_to();
            let before = std::str::from_utf8(&e.as_bytes()[..valid]).unwrap_or_default();
            let (line, col) = line_col(before, valid);
            fail(
                line,
                col,
                "cannot read layout: expected UTF-8 text, found a byte that is not".into(),
            )
        })?;
        Layout::from_toml(&text, &file)
    }

    pub fn from_toml(text: &str, file: &str) -> Result<Layout, LayoutError> {
        let c = Checker { text, file };
        let raw = parse_raw(text).map_err(|(span, message)| c.err(span, message))?;
        let name = c.name(&raw.name, "name")?;
        let objects = c.count(&raw.objects, "objects", MAX_OBJECTS)?;
        let baskets = c.count(&raw.baskets, "baskets", MAX_BASKETS)?;
        if objects + baskets > MAX_THINGS {
            return Err(c.err(
                raw.baskets.span(),
                format!(
                    "keys `objects` + `baskets`: at most {MAX_THINGS} things, found {}",
                    objects + baskets
                ),
            ));
        }
        let palette = c.palette(&raw.palette)?;
        let timing = c.timing(&raw.timing)?;
        let positions = c.positions(&raw.positions, objects + baskets)?;
        let pinned = c.placement(raw.placement.as_ref(), &positions, objects, baskets)?;
        let step_cap = c.step_cap(&raw.step_cap, objects)?;
        Ok(Layout {
            name,
            objects,
            baskets,
            palette,
            positions,
            pinned,
            timing,
            step_cap,
        })
    }

    /// The layout as the text of a layout file (`layouts/*.toml`'s keys), which `from_toml`
    /// reads back as the same layout: how a saved session holds its room.
    pub fn to_toml(&self) -> String {
        let mut s = String::new();
        let quoted = |x: &str| toml::Value::String(x.to_string()).to_string();
        let _ = writeln!(s, "name = {}", quoted(&self.name));
        let _ = writeln!(s, "objects = {}", self.objects);
        let _ = writeln!(s, "baskets = {}", self.baskets);
        let palette: Vec<String> = self.palette.iter().map(|c| quoted(&c.name())).collect();
        let _ = writeln!(s, "palette = [{}]", palette.join(", "));
        let _ = writeln!(s, "step_cap = {}", self.step_cap);
        let float = |x: f64| toml::Value::Float(x).to_string();
        let _ = writeln!(
            s,
            "\n[timing]\nspeed = {}\nnoise_sd = {}",
            float(self.timing.speed),
            float(self.timing.noise_sd)
        );
        for p in &self.positions {
            let _ = writeln!(
                s,
                "\n[[positions]]\nname = {}\nx = {}\ny = {}",
                quoted(&p.name),
                float(p.x),
                float(p.y)
            );
        }
        if self.pinned.iter().any(Option::is_some) {
            s.push_str("\n[placement]\n");
            for (i, pin) in self.pinned.iter().enumerate() {
                if let Some(p) = pin {
                    let thing = if i < self.objects {
                        format!("O{}", i + 1)
                    } else {
                        format!("B{}", i + 1 - self.objects)
                    };
                    let _ = writeln!(s, "{thing} = {}", quoted(&self.positions[*p].name));
                }
            }
        }
        s
    }

    pub fn n_things(&self) -> usize {
        self.objects + self.baskets
    }

    pub fn distance(&self, a: usize, b: usize) -> f64 {
        let (p, q) = (&self.positions[a], &self.positions[b]);
        ((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt()
    }
}

/// Reads the TOML into the raw layout. Every error says which key it is about (or, for a
/// syntax error on a line without one, which table), in the words of the layout table.
fn parse_raw(text: &str) -> Result<RawLayout, (Range<usize>, String)> {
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

/// `O1` -> 0, `B1` -> objects, ... Only these exact spellings (not `O01` or `O+1`).
fn thing_index(name: &str, objects: usize, baskets: usize) -> Option<usize> {
    let (kind, num) = name.split_at_checked(1)?;
    if !num.starts_with(|c: char| c.is_ascii_digit() && c != '0') {
        return None;
    }
    let i: usize = num.parse().ok()?;
    match kind {
        "O" if (1..=objects).contains(&i) => Some(i - 1),
        "B" if (1..=baskets).contains(&i) => Some(objects + i - 1),
        _ => None,
    }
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
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..floor_boundary(text, offset)];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |nl| nl + 1);
    let col = before[line_start..].chars().count() + 1;
    (line, col)
}

/// The checks of a layout file's values, each error at the value's line and column and
/// naming its key.
struct Checker<'t> {
    text: &'t str,
    file: &'t str,
}

impl Checker<'_> {
    fn err(&self, span: Range<usize>, message: String) -> LayoutError {
        let (line, col) = line_col(self.text, span.start);
        LayoutError {
            file: self.file.to_string(),
            line,
            col,
            message,
        }
    }

    /// A room's or a position's name: trimmed, not empty, no control characters.
    fn name(&self, raw: &Spanned<String>, key: &str) -> Result<String, LayoutError> {
        let name = raw.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(self.err(
                raw.span(),
                format!("key `{key}`: expected a non-empty name"),
            ));
        }
        if name.chars().any(char::is_control) {
            return Err(self.err(
                raw.span(),
                format!("key `{key}`: expected a name without control characters"),
            ));
        }
        Ok(name)
    }

    fn count(&self, v: &Spanned<i64>, key: &str, max: usize) -> Result<usize, LayoutError> {
        let n = *v.get_ref();
        if n < 1 || n as usize > max {
            Err(self.err(
                v.span(),
                format!("key `{key}`: expected a count from 1 to {max}, found {n}"),
            ))
        } else {
            Ok(n as usize)
        }
    }

    /// At least two listed colour names, none twice (`c<N>` is how the experiments name
    /// colours they invent, not a layout's).
    fn palette(&self, raw: &Spanned<Vec<Spanned<String>>>) -> Result<Vec<Colour>, LayoutError> {
        let mut palette = Vec::new();
        for c in raw.get_ref() {
            let colour = super::COLOUR_NAMES
                .iter()
                .position(|n| n == c.get_ref())
                .map(|i| Colour(i as u8))
                .ok_or_else(|| {
                    self.err(
                        c.span(),
                        format!(
                            "key `palette`: unknown colour `{}` (expected one of {})",
                            c.get_ref(),
                            super::COLOUR_NAMES.join(", ")
                        ),
                    )
                })?;
            if palette.contains(&colour) {
                return Err(self.err(
                    c.span(),
                    format!("key `palette`: colour `{}` listed twice", c.get_ref()),
                ));
            }
            palette.push(colour);
        }
        if palette.len() < 2 {
            return Err(self.err(
                raw.span(),
                format!(
                    "key `palette`: expected at least 2 colours (with one, every drop is right), found {}",
                    palette.len()
                ),
            ));
        }
        Ok(palette)
    }

    fn timing(&self, raw: &RawTiming) -> Result<Timing, LayoutError> {
        let speed = *raw.speed.get_ref();
        if !(MIN_SPEED..=MAX_SPEED).contains(&speed) {
            return Err(self.err(
                raw.speed.span(),
                format!(
                    "key `timing.speed`: expected a positive number from {MIN_SPEED} to {MAX_SPEED}, found {speed:?}"
                ),
            ));
        }
        let noise_sd = *raw.noise_sd.get_ref();
        if !(noise_sd.is_finite() && noise_sd >= 0.0) {
            return Err(self.err(
                raw.noise_sd.span(),
                format!("key `timing.noise_sd`: expected a number >= 0, found {noise_sd}"),
            ));
        }
        Ok(Timing { speed, noise_sd })
    }

    /// Named positions, no name or place twice, enough for the `things`.
    fn positions(
        &self,
        raw: &Spanned<Vec<Spanned<RawPosition>>>,
        things: usize,
    ) -> Result<Vec<Position>, LayoutError> {
        if raw.get_ref().len() > MAX_POSITIONS {
            return Err(self.err(
                raw.span(),
                format!(
                    "key `positions`: expected at most {MAX_POSITIONS} positions, found {}",
                    raw.get_ref().len()
                ),
            ));
        }
        let mut positions: Vec<Position> = Vec::new();
        for p in raw.get_ref() {
            let p = p.get_ref();
            let pname = self.name(&p.name, "positions.name")?;
            if positions.iter().any(|q| q.name == pname) {
                return Err(self.err(
                    p.name.span(),
                    format!("key `positions.name`: duplicate position `{pname}`"),
                ));
            }
            for v in [&p.x, &p.y] {
                if !(-MAX_COORDINATE..=MAX_COORDINATE).contains(v.get_ref()) {
                    return Err(self.err(
                        v.span(),
                        format!(
                            "key `positions.x`/`positions.y`: expected a coordinate from -{MAX_COORDINATE} to {MAX_COORDINATE}, found {:?}",
                            v.get_ref()
                        ),
                    ));
                }
            }
            let (x, y) = (*p.x.get_ref(), *p.y.get_ref());
            if let Some(q) = positions.iter().find(|q| q.x == x && q.y == y) {
                return Err(self.err(
                    p.x.span(),
                    format!(
                        "key `positions`: `{pname}` stands at ({x}, {y}) like `{}`",
                        q.name
                    ),
                ));
            }
            positions.push(Position { name: pname, x, y });
        }
        if positions.len() < things {
            return Err(self.err(
                raw.span(),
                format!(
                    "key `positions`: {things} things need at least {things} positions, found {}",
                    positions.len()
                ),
            ));
        }
        Ok(positions)
    }

    /// For each thing, the position `[placement]` pins it to, if any; no position twice.
    fn placement(
        &self,
        raw: Option<&Spanned<BTreeMap<String, Spanned<String>>>>,
        positions: &[Position],
        objects: usize,
        baskets: usize,
    ) -> Result<Vec<Option<usize>>, LayoutError> {
        let mut pinned = vec![None; objects + baskets];
        let Some(placement) = raw else {
            return Ok(pinned);
        };
        for (thing, pos) in placement.get_ref() {
            let index = thing_index(thing, objects, baskets).ok_or_else(|| {
                self.err(
                    pos.span(),
                    format!(
                        "key `placement.{thing}`: expected a thing O1..O{objects} or B1..B{baskets}"
                    ),
                )
            })?;
            let p = positions
                .iter()
                .position(|q| q.name == *pos.get_ref())
                .ok_or_else(|| {
                    self.err(
                        pos.span(),
                        format!(
                            "key `placement.{thing}`: no position named `{}`",
                            pos.get_ref()
                        ),
                    )
                })?;
            if pinned.contains(&Some(p)) {
                return Err(self.err(
                    pos.span(),
                    format!(
                        "key `placement.{thing}`: position `{}` is taken twice",
                        pos.get_ref()
                    ),
                ));
            }
            pinned[index] = Some(p);
        }
        Ok(pinned)
    }

    /// At least the optimal steps of the room (4 per object), and a u32.
    fn step_cap(&self, raw: &Spanned<i64>, objects: usize) -> Result<u32, LayoutError> {
        let step_cap = *raw.get_ref();
        let least = 4 * objects as i64;
        if step_cap < least || step_cap > u32::MAX as i64 {
            return Err(self.err(
                raw.span(),
                format!(
                    "key `step_cap`: expected at least {least} (the optimal steps of this room), found {step_cap}"
                ),
            ));
        }
        Ok(step_cap as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classic_is_the_papers_room() {
        let l = Layout::classic();
        assert_eq!((l.objects, l.baskets, l.positions.len()), (3, 3, 6));
        assert!(l.pinned.iter().all(Option::is_some));
    }

    #[test]
    fn a_layout_written_as_toml_reads_back_as_itself() {
        for layout in [Layout::classic(), Layout::large()] {
            let again = Layout::from_toml(&layout.to_toml(), &layout.name).unwrap();
            assert_eq!(again, layout, "{}", layout.name);
        }
    }

    #[test]
    fn large_loads() {
        let l = Layout::load(Path::new("layouts/large.toml")).unwrap();
        assert_eq!((l.objects, l.baskets, l.positions.len()), (4, 4, 8));
        assert!(l.pinned.iter().all(Option::is_none));
    }

    fn bad(edit: impl Fn(&str) -> String) -> LayoutError {
        Layout::from_toml(&edit(CLASSIC_TOML), "room.toml").unwrap_err()
    }

    fn line_of(needle: &str, text: &str) -> usize {
        text.lines().position(|l| l.contains(needle)).unwrap() + 1
    }

    /// Each case (replace this, by that, the message, the line holding `at`, its n-th
    /// occurrence) is refused with the message at that line of room.toml.
    fn assert_named(cases: &[(&str, &str, &str, &str, usize)]) {
        for &(from, to, message, at, nth) in cases {
            let text = CLASSIC_TOML.replace(from, to);
            let e = bad(|t| t.replace(from, to));
            assert!(e.to_string().contains(message), "{e} should say {message}");
            assert_eq!(e.file, "room.toml");
            let line = text
                .lines()
                .enumerate()
                .filter(|(_, l)| l.contains(at))
                .nth(nth)
                .unwrap()
                .0
                + 1;
            assert_eq!(e.line, line, "{e}: line for {message}");
        }
    }

    #[test]
    fn an_unknown_key_a_twice_named_position_and_a_crowded_room_are_named() {
        assert_named(&[
            (
                "step_cap = 200",
                "step_cap = 200\ncolour = 3",
                "key `colour`: unknown key `colour`",
                "colour = 3",
                0,
            ),
            (
                "name = \"P2\"",
                "name = \"P1\"",
                "duplicate position `P1`",
                "name = \"P1\"",
                1,
            ),
            (
                "objects = 3",
                "objects = 7",
                "10 things need at least 10 positions",
                "[[positions]]",
                0,
            ),
        ]);
    }

    #[test]
    fn bad_colours_are_named() {
        assert_named(&[
            (
                "[\"red\", \"green\", \"blue\"]",
                "[\"red\"]",
                "at least 2 colours",
                "palette =",
                0,
            ),
            (
                "\"blue\"]",
                "\"mauve\"]",
                "unknown colour `mauve`",
                "palette =",
                0,
            ),
        ]);
    }

    #[test]
    fn numbers_out_of_range_are_named() {
        assert_named(&[
            (
                "noise_sd = 0.1",
                "noise_sd = -0.5",
                "expected a number >= 0",
                "noise_sd",
                0,
            ),
            (
                "speed = 2.0",
                "speed = -2.0",
                "expected a positive number",
                "speed =",
                0,
            ),
            (
                "step_cap = 200",
                "step_cap = 5",
                "expected at least 12",
                "step_cap",
                0,
            ),
            (
                "speed = 2.0",
                "speed = 1e-300",
                "expected a positive number from 0.000001 to 1000000",
                "speed =",
                0,
            ),
        ]);
    }

    #[test]
    fn bad_placements_are_named() {
        assert_named(&[
            (
                "B3 = \"P6\"",
                "B3 = \"P9\"",
                "no position named `P9`",
                "B3 =",
                0,
            ),
            (
                "B3 = \"P6\"",
                "B3 = \"P5\"",
                "position `P5` is taken twice",
                "B3 =",
                0,
            ),
            (
                "B3 = \"P6\"",
                "B4 = \"P6\"",
                "expected a thing O1..O3 or B1..B3",
                "B4 =",
                0,
            ),
        ]);
    }

    #[test]
    fn bad_coordinates_are_named() {
        assert_named(&[
            (
                "x = 4.0\ny = 0.0",
                "x = 0.0\ny = 0.0",
                "stands at (0, 0) like `P1`",
                "x = 0.0",
                1,
            ),
            (
                "x = 4.0\ny = 0.0",
                "x = 1e300\ny = 0.0",
                "expected a coordinate from -1000000 to 1000000, found 1e300",
                "x = 1e300",
                0,
            ),
        ]);
    }

    #[test]
    fn odd_names_and_spellings_are_refused_where_they_stand() {
        assert_named(&[
            (
                "O1 = \"P1\"",
                "O01 = \"P1\"",
                "expected a thing O1..O3",
                "O01 =",
                0,
            ),
            (
                "O1 = \"P1\"",
                "\"O+1\" = \"P1\"",
                "expected a thing O1..O3",
                "\"O+1\"",
                0,
            ),
            (
                "O1 = \"P1\"",
                "O0 = \"P1\"",
                "expected a thing O1..O3",
                "O0 =",
                0,
            ),
            // `c<N>` names colours the experiments invent; a layout uses the listed names
            (
                "\"blue\"]",
                "\"c255\"]",
                "unknown colour `c255`",
                "palette =",
                0,
            ),
            (
                "\"blue\"]",
                "\"c0\"]",
                "unknown colour `c0`",
                "palette =",
                0,
            ),
            (
                "name = \"classic\"",
                "name = \"a\\u001b[31mred\"",
                "key `name`: expected a name without control characters",
                "name = \"a",
                0,
            ),
            (
                "name = \"P2\"",
                "name = \"P\\t2\"",
                "key `positions.name`: expected a name without control characters",
                "name = \"P\\t2\"",
                0,
            ),
        ]);
    }

    #[test]
    fn at_most_256_positions() {
        // a state keeps position indices in a byte: P300 was stored as P44
        let with = |n: usize| {
            let mut t = CLASSIC_TOML[..CLASSIC_TOML.find("[[positions]]").unwrap()].to_string();
            for k in 1..=n {
                t.push_str(&format!(
                    "[[positions]]\nname = \"P{k}\"\nx = {k}.0\ny = 0.0\n"
                ));
            }
            t
        };
        assert_eq!(
            Layout::from_toml(&with(256), "room.toml")
                .unwrap()
                .positions
                .len(),
            256
        );
        let e = Layout::from_toml(&with(257), "room.toml").unwrap_err();
        assert!(
            e.to_string()
                .contains("key `positions`: expected at most 256 positions, found 257"),
            "{e}"
        );
        assert_eq!(e.line, line_of("[[positions]]", &with(1)));
    }

    #[test]
    fn columns_count_characters_not_bytes() {
        // `Ö` is two bytes: the value after `"Ö1" = ` starts in column 8
        let e = bad(|t| t.replace("O1 = \"P1\"", "\"Ö1\" = \"P1\""));
        assert!(e.to_string().contains("key `placement.Ö1`"), "{e}");
        assert_eq!(e.col, 8, "{e}");
        assert_eq!(line_col("ab\nÄÖx", 7), (2, 3));
        // an offset inside a character counts as that character
        assert_eq!(line_col("ÄÖ", 3), (1, 2));
    }

    #[test]
    fn toml_errors_name_their_key() {
        // (replace this, by that, the whole message after `room.toml:`)
        let cases = [
            (
                "objects = 3",
                "name = \"again\"",
                "3:1: key `name`: given twice",
            ),
            (
                "speed = 2.0",
                "speed = \"x\"",
                "12:9: key `timing.speed`: expected a number, found a string \"x\"",
            ),
            (
                "speed = 2.0",
                "speed = 2.0\nspeed = 3.0",
                "13:1: key `timing.speed`: given twice",
            ),
            (
                "objects = 3",
                "objects = [3]",
                "3:11: key `objects`: expected a whole number, found an array",
            ),
            (
                "speed = 2.0",
                "sped = 2.0",
                "12:1: key `timing.sped`: unknown key `sped` (expected `speed` or `noise_sd`)",
            ),
            ("speed = 2.0", "", "10:1: key `timing.speed`: missing"),
            (
                "[timing]",
                "[timing",
                "10:8: table `timing`: unclosed table, expected `]`",
            ),
            (
                "objects = 3",
                "objects = 3\n@",
                "4:2: top-level table: key with no value, expected `=`",
            ),
            (
                "O1 = \"P1\"",
                "O1 = \"P\\u001b[2J\"",
                "48:6: key `placement.O1`: no position named `P\\u{1b}[2J`",
            ),
        ];
        for (from, to, message) in cases {
            let e = bad(|t| t.replacen(from, to, 1));
            assert_eq!(e.to_string(), format!("room.toml:{message}"));
        }
    }

    #[test]
    fn missing_key_and_malformed_toml() {
        let e = bad(|t| t.replace("baskets = 3\n", ""));
        assert!(e.to_string().contains("key `baskets`: missing"), "{e}");
        let e = bad(|t| t.replace("objects = 3", "objects = = 3"));
        assert_eq!(e.line, line_of("objects = ", CLASSIC_TOML));
        let e = Layout::load(Path::new("/dev/zero")).unwrap_err();
        assert!(
            e.to_string()
                .contains("cannot read layout: expected a regular file, found a character device"),
            "{e}"
        );
        let dir = std::env::temp_dir().join(format!("sorter-layout-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("latin1.toml");
        std::fs::write(&p, b"name = \"ok\"\nobjects = 3 # \xe9t\xe9\n").unwrap();
        let e = Layout::load(&p).unwrap_err();
        assert_eq!((e.line, e.col), (2, 15), "{e}");
        assert!(e.to_string().contains("expected UTF-8 text"), "{e}");
        let e = Layout::load(&dir).unwrap_err();
        assert!(e.to_string().contains("cannot read layout"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
        let e = Layout::load(Path::new("no/such/room.toml")).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("no/such/room.toml: cannot read layout"),
            "{e}"
        );
    }
}
