//! The room: a box per layout position where the layout puts it; objects `(O1 r)` and
//! baskets `[B1 g]` with their colour and a colour letter, so that the room reads without
//! colour; the robot `@` and what it carries; sorted objects inside their baskets; the
//! pointer as a double (ASCII: `#`) border with `>P1<` in the title.

use crate::domain::{Layout, State, Thing};
use crate::tui::geometry::{distinct, place};
use crate::tui::theme::{Theme, colour_tag};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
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

/// `(O1 r)` for an object, `[B1 g]` for a basket.
pub fn token(state: &State, t: Thing) -> String {
    let tag = colour_tag(state.colour(t));
    if state.is_object(t) {
        format!("({} {tag})", state.thing_name(t))
    } else {
        format!("[{} {tag}]", state.thing_name(t))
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

impl Widget for RoomView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let points: Vec<(f64, f64)> = self.layout.positions.iter().map(|p| (p.x, p.y)).collect();
        if points.is_empty() || area.width < 3 || area.height < 3 {
            return;
        }
        let cols = distinct(points.iter().map(|p| p.0)) as u16;
        let rows = distinct(points.iter().map(|p| p.1)) as u16;
        let w = (area.width / cols).saturating_sub(1).clamp(8, 18);
        let h = (area.height / rows).saturating_sub(0).clamp(3, 5);
        let boxes = place(&points, area, w, h);
        let robot_pos = self.state.position(self.state.robot_at());
        // the pointer's box last, so that it stays whole where boxes overlap
        let mut order: Vec<usize> = (0..points.len())
            .filter(|&i| Some(i) != self.pointer)
            .collect();
        order.extend(self.pointer.filter(|&p| p < points.len()));
        for p in order {
            let rect = boxes[p].intersection(area);
            let pointed = Some(p) == self.pointer;
            let name = &self.layout.positions[p].name;
            let block = if pointed {
                Block::bordered()
                    .border_set(self.theme.pointer_border())
                    .border_style(self.theme.pointer())
                    .title(Span::styled(format!(">{name}<"), self.theme.pointer()))
            } else {
                Block::bordered()
                    .border_set(self.theme.border())
                    .border_style(self.theme.dim())
                    .title(Span::styled(name.clone(), self.theme.dim()))
            };
            let inner = block.inner(rect);
            block.render(rect, buf);
            let lines = self.lines(p, p == robot_pos, inner.height as usize);
            Paragraph::new(lines).render(inner, buf);
        }
    }
}

impl RoomView<'_> {
    /// The box's lines: the thing, the basket's contents, the robot; folded onto the last
    /// line when the box is short.
    fn lines(&self, position: usize, robot_here: bool, height: usize) -> Vec<Line<'static>> {
        let s = self.state;
        let mut lines: Vec<Vec<Span<'static>>> = Vec::new();
        match thing_at(s, position) {
            Some(t) => {
                lines.push(vec![token_span(s, t, self.theme)]);
                if s.is_basket(t) {
                    let inside: Vec<Span> = s
                        .objects()
                        .filter(|&o| s.dropped_in(o) == Some(t))
                        .map(|o| token_span(s, o, self.theme))
                        .collect();
                    if !inside.is_empty() {
                        lines.push(inside);
                    }
                }
            }
            None => lines.push(vec![Span::styled(".", self.theme.dim())]),
        }
        if robot_here {
            let mut robot = vec![Span::styled("@", self.theme.robot())];
            if let Some(o) = s.carrying() {
                robot.push(Span::raw(" has "));
                robot.push(token_span(s, o, self.theme));
            }
            lines.push(robot);
        }
        let height = height.max(1);
        while lines.len() > height {
            let last = lines.pop().unwrap_or_default();
            if let Some(prev) = lines.last_mut() {
                prev.push(Span::raw(" "));
                prev.extend(last);
            }
        }
        lines.into_iter().map(Line::from).collect()
    }
}

/// A one-line legend of the glyphs and of the colour letters in use.
pub fn legend(state: &State, theme: &Theme) -> Line<'static> {
    let mut colours: Vec<_> = state.colours().to_vec();
    colours.sort();
    colours.dedup();
    let mut spans = vec![Span::raw("( ) object  [ ] basket  @ robot  ")];
    for c in colours {
        spans.push(Span::styled(
            format!("{}={} ", colour_tag(c), c.name()),
            theme.thing(c),
        ));
    }
    Line::from(spans)
}
