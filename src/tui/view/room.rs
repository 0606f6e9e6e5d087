//! The room: a box per layout position where the layout puts it; objects `O1r` and
//! baskets `B1g` in their colour and with a colour letter, so that the room reads without
//! colour; the robot `@` and what it carries; sorted objects inside their baskets; the
//! pointer as a double (ASCII: `#`) border with `>P1<` in the title. The boxes take the
//! largest size at which none overlaps another and each holds its lines whole; where none
//! fits, the room is a list, a line per row of the room. [`RoomView::position_at`] finds
//! the position drawn under a mouse click by the same arrangement.

use crate::domain::{Layout, State, Thing};
use crate::tui::geometry::{distinct, place};
use crate::tui::theme::{Theme, colour_tag};
use ratatui::buffer::Buffer;
use ratatui::layout::{Position, Rect};
use ratatui::style::Modifier;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

pub struct RoomView<'a> {
    pub state: &'a State,
    pub layout: &'a Layout,
    /// The position under the pointer, when teaching.
    pub pointer: Option<usize>,
    pub theme: &'a Theme,
}

/// The thing's name and its colour's tag, `O1r` or `B1g` (the name says object or
/// basket): short, so that the large room's boxes hold a carrying robot's `@ has O1r` at
/// 80x24. A colour without a letter is set off by a colon (`O1:20`), so that its number
/// never reads as part of the name.
pub fn token(state: &State, t: Thing) -> String {
    let tag = colour_tag(state.colour(t));
    let name = state.thing_name(t);
    if tag.starts_with(|c: char| c.is_ascii_digit()) {
        format!("{name}:{tag}")
    } else {
        format!("{name}{tag}")
    }
}

pub fn token_span<'s>(state: &State, t: Thing, theme: &Theme) -> Span<'s> {
    Span::styled(
        token(state, t),
        theme.thing(state.colour(t)).add_modifier(Modifier::BOLD),
    )
}

/// The thing drawn on a position: not a sorted object (inside its basket) nor the carried
/// one (with the robot).
pub fn thing_at(state: &State, position: usize) -> Option<Thing> {
    state.things().find(|&t| {
        state.position(t) == position && !state.in_basket(t) && state.carrying() != Some(t)
    })
}

/// How the room fits its area: a box per position where the boxes fit without
/// overlapping and hold their lines whole, else a list of the positions, row by row.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Arrangement {
    Boxes(Vec<Rect>),
    List,
}

/// Display width of a group of spans.
fn width(items: &[Span]) -> usize {
    items.iter().map(|s| s.content.chars().count()).sum()
}

/// Items flowed into lines of at most `w` columns, an item never cut; the robot's item
/// (the last, when `robot_line`) starts a line of its own.
fn flow(items: Vec<Vec<Span<'static>>>, w: usize, robot_line: bool) -> Vec<Vec<Span<'static>>> {
    let widths: Vec<usize> = items.iter().map(|i| width(i)).collect();
    let mut items = items.into_iter();
    lines_of(&widths, w, robot_line)
        .into_iter()
        .map(|line| {
            let mut spans = Vec::new();
            for i in 0..line.len() {
                if i > 0 {
                    spans.push(Span::raw(" "));
                }
                spans.extend(items.next().unwrap_or_default());
            }
            spans
        })
        .collect()
}

/// How items of these widths flow into lines of at most `w` columns, a space between two
/// items: the items' indices, line by line.
fn lines_of(widths: &[usize], w: usize, robot_line: bool) -> Vec<Vec<usize>> {
    let n = widths.len();
    let mut lines: Vec<(Vec<usize>, usize)> = Vec::new();
    for (i, &iw) in widths.iter().enumerate() {
        let fresh = robot_line && i + 1 == n;
        match lines.last_mut() {
            Some((line, used)) if !fresh && *used + 1 + iw <= w => {
                line.push(i);
                *used += 1 + iw;
            }
            _ => lines.push((vec![i], iw)),
        }
    }
    lines.into_iter().map(|(line, _)| line).collect()
}

impl RoomView<'_> {
    fn points(&self) -> Vec<(f64, f64)> {
        self.layout.positions.iter().map(|p| (p.x, p.y)).collect()
    }

    /// The first box size, from the largest down, whose boxes do not overlap and hold
    /// their lines whole; else the list. Boxes keep a column between them where they can;
    /// the last try before the list is boxes that take their column's whole share and may
    /// touch, since touching boxes still read better than a list (the large room at
    /// 80x24 needs that column for `@ has O1r`).
    pub fn arrange(&self, area: Rect) -> Arrangement {
        let points = self.points();
        let cols = distinct(points.iter().map(|p| p.0)) as u16;
        let rows = distinct(points.iter().map(|p| p.1)) as u16;
        let share = area.width / cols;
        let spaced = share.saturating_sub(1).clamp(8, 18);
        let touching = (share > spaced && share <= 18).then_some(share);
        let max_h = (area.height / rows).clamp(3, 5);
        let robot = self.state.position(self.state.robot_at());
        for w in (8..=spaced).rev().chain(touching) {
            for h in (3..=max_h).rev() {
                if w > area.width || h > area.height {
                    continue;
                }
                let boxes = place(&points, area, w, h);
                let apart = boxes
                    .iter()
                    .enumerate()
                    .all(|(i, a)| boxes[i + 1..].iter().all(|b| !a.intersects(*b)));
                let whole = (0..points.len()).all(|p| {
                    let items = self.items(p, p == robot);
                    let inner = usize::from(w - 2);
                    items.iter().all(|i| width(i) <= inner)
                        && flow(items, inner, p == robot).len() <= usize::from(h - 2)
                });
                if apart && whole {
                    return Arrangement::Boxes(boxes);
                }
            }
        }
        Arrangement::List
    }

    /// What a position shows, item by item: the thing (or `.`), the objects sorted into
    /// it, the robot and what it carries.
    fn items(&self, position: usize, robot_here: bool) -> Vec<Vec<Span<'static>>> {
        let s = self.state;
        let mut items = Vec::new();
        match thing_at(s, position) {
            Some(t) => {
                items.push(vec![token_span(s, t, self.theme)]);
                if s.is_basket(t) {
                    items.extend(
                        s.objects()
                            .filter(|&o| s.dropped_in(o) == Some(t))
                            .map(|o| vec![token_span(s, o, self.theme)]),
                    );
                }
            }
            None => items.push(vec![Span::styled(".", self.theme.dim())]),
        }
        if robot_here {
            let mut robot = vec![Span::styled("@", self.theme.robot())];
            if let Some(o) = s.carrying() {
                robot.push(Span::raw(" has "));
                robot.push(token_span(s, o, self.theme));
            }
            items.push(robot);
        }
        items
    }

    /// The position's name, as the pointer marks it.
    fn name(&self, p: usize) -> Span<'static> {
        let name = &self.layout.positions[p].name;
        if Some(p) == self.pointer {
            Span::styled(format!(">{name}<"), self.theme.pointer())
        } else {
            Span::styled(name.clone(), self.theme.dim())
        }
    }

    fn boxes(&self, boxes: &[Rect], buf: &mut Buffer) {
        let robot = self.state.position(self.state.robot_at());
        // the pointer's box last, so that its double border shows whole
        let mut order: Vec<usize> = (0..boxes.len())
            .filter(|&i| Some(i) != self.pointer)
            .collect();
        order.extend(self.pointer.filter(|&p| p < boxes.len()));
        for p in order {
            let (set, style) = if Some(p) == self.pointer {
                (self.theme.pointer_border(), self.theme.pointer())
            } else {
                (self.theme.border(), self.theme.dim())
            };
            let block = Block::bordered()
                .border_set(set)
                .border_style(style)
                .title(self.name(p));
            let inner = block.inner(boxes[p]);
            block.render(boxes[p], buf);
            let lines = flow(
                self.items(p, p == robot),
                usize::from(inner.width),
                p == robot,
            );
            Paragraph::new(lines.into_iter().map(Line::from).collect::<Vec<_>>())
                .render(inner, buf);
        }
    }

    /// The positions row by row (by the layout's y, then x), `P1 O1r` each, flowed
    /// into the area's lines: each line's entries, as (position, spans).
    fn list_lines(&self, area: Rect) -> Vec<Vec<(usize, Vec<Span<'static>>)>> {
        let points = self.points();
        let robot = self.state.position(self.state.robot_at());
        let mut order: Vec<usize> = (0..points.len()).collect();
        order.sort_by(|&a, &b| {
            points[a]
                .1
                .total_cmp(&points[b].1)
                .then(points[a].0.total_cmp(&points[b].0))
        });
        let entry = |p: usize| {
            let mut entry = vec![self.name(p), Span::raw(" ")];
            for (i, item) in self.items(p, p == robot).into_iter().enumerate() {
                if i > 0 {
                    entry.push(Span::raw(" "));
                }
                entry.extend(item);
            }
            entry.push(Span::raw(" "));
            entry
        };
        // a line (or more) per row of the room
        let mut lines = Vec::new();
        for row in order.chunk_by(|&a, &b| (points[a].1 - points[b].1).abs() < 1e-3) {
            let entries: Vec<(usize, Vec<Span<'static>>)> =
                row.iter().map(|&p| (p, entry(p))).collect();
            let widths: Vec<usize> = entries.iter().map(|(_, e)| width(e)).collect();
            let mut entries = entries.into_iter();
            for line in lines_of(&widths, usize::from(area.width), false) {
                lines.push(entries.by_ref().take(line.len()).collect());
            }
        }
        lines
    }

    fn list(&self, area: Rect, buf: &mut Buffer) {
        let lines = self.list_lines(area).into_iter().map(|entries| {
            let mut spans = Vec::new();
            for (i, (_, entry)) in entries.into_iter().enumerate() {
                if i > 0 {
                    spans.push(Span::raw(" "));
                }
                spans.extend(entry);
            }
            Line::from(spans)
        });
        Paragraph::new(lines.collect::<Vec<_>>()).render(area, buf);
    }

    /// The position drawn at (`column`, `row`) when the room fills `area`: its box, or its
    /// entry in the list (a click between two entries is on neither).
    pub fn position_at(&self, area: Rect, column: u16, row: u16) -> Option<usize> {
        let at = Position::new(column, row);
        if !drawable(self.layout, area) || !area.contains(at) {
            return None;
        }
        match self.arrange(area) {
            Arrangement::Boxes(boxes) => boxes.iter().position(|b| b.contains(at)),
            Arrangement::List => {
                let line = self
                    .list_lines(area)
                    .into_iter()
                    .nth(usize::from(row - area.y))?;
                let mut x = usize::from(area.x);
                for (p, entry) in line {
                    let end = x + width(&entry);
                    if (x..end).contains(&usize::from(column)) {
                        return Some(p);
                    }
                    x = end + 1;
                }
                None
            }
        }
    }
}

/// Whether the room is drawn at all in `area`.
fn drawable(layout: &Layout, area: Rect) -> bool {
    !layout.positions.is_empty() && area.width >= 3 && area.height >= 1
}

impl Widget for RoomView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if !drawable(self.layout, area) {
            return;
        }
        match self.arrange(area) {
            Arrangement::Boxes(boxes) => self.boxes(&boxes, buf),
            Arrangement::List => self.list(area, buf),
        }
    }
}

/// The legend of the glyphs and of the colour letters in use, in two lines: the things,
/// then the empty position and the colours (so that no entry is split by the wrapping).
pub fn legend(state: &State, theme: &Theme) -> [Line<'static>; 2] {
    let mut colours: Vec<_> = state.colours().to_vec();
    colours.sort();
    colours.dedup();
    let mut spans = vec![Span::raw(". empty  ")];
    for c in colours {
        spans.push(Span::styled(
            format!("{}={} ", colour_tag(c), c.name()),
            theme.thing(c),
        ));
    }
    [Line::raw("O object  B basket  @ robot"), Line::from(spans)]
}
