//! Room layouts in TOML: positions with coordinates, counts, palette, pinned placement,
//! timing and the step cap. Every error names the file, the line and the key.

use super::colour::Colour;
use super::state::{MAX_BASKETS, MAX_OBJECTS, MAX_POSITIONS, MAX_THINGS};
use crate::escape::{escape_controls, shorten};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;
use toml_words::{line_col, parse_raw};

mod toml_words;

/// Bounds on speed and coordinates, so that every Goto's duration is a finite number.
const MIN_SPEED: f64 = 1e-6;
const MAX_SPEED: f64 = 1e6;
const MAX_COORDINATE: f64 = 1e6;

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
/// place is not known, `line` 0), shown with control characters escaped and long quoted
/// values cut (`escape::shorten`): the message quotes the file's values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}: {}", place(*.line, *.col), shorten(&escape_controls(.message)))]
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
        let text = crate::files::utf8_text(bytes)
            .map_err(|e| fail(e.line, e.col, format!("cannot read layout: {e}")))?;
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
mod tests;
