//! Side-by-side confidence bars of the pi, Phi and Q models at the current state, each
//! with the option it proposes; the one whose proposal is executed is marked.

use crate::agent::{ConfidenceKind, Controller, DecisionView, ModelView};
use crate::domain::{Action, State};
use crate::tui::theme::Theme;
use crate::tui::view::put;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Modifier;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

pub struct ConfidenceBars<'a> {
    pub decision: Option<&'a DecisionView>,
    pub state: &'a State,
    pub theme: &'a Theme,
    /// The measure in use: it decides how a tie is broken.
    pub confidence: ConfidenceKind,
    /// What the panel says without a decision: why there is none (an episode's end, a
    /// taught step).
    pub none: String,
}

pub fn model_name(c: Controller) -> &'static str {
    match c {
        Controller::Pi => "pi",
        Controller::Phi => "Phi",
        Controller::Q => "Q",
        Controller::Teacher => "teacher",
    }
}

/// The `n` most probable options of a distribution, most probable first; among equals the
/// model's own proposal first (it breaks its ties), then as listed.
fn top_options(
    d: &[(Action, f64)],
    proposal: Action,
    n: u16,
) -> impl Iterator<Item = (Action, f64)> + '_ {
    let mut order: Vec<usize> = (0..d.len()).collect();
    order.sort_by(|&a, &b| {
        d[b].1
            .total_cmp(&d[a].1)
            .then_with(|| (d[b].0 == proposal).cmp(&(d[a].0 == proposal)))
    });
    order.into_iter().take(usize::from(n)).map(|i| d[i])
}

/// An option in at most four characters, for the narrow rows under the bars: `B2` for
/// Goto(B2), `Pick`, `Drop`.
fn short_name(a: Action, state: &State) -> String {
    match a {
        Action::Goto(t) => state.thing_name(t),
        Action::Pickup => "Pick".into(),
        Action::Drop => "Drop".into(),
    }
}

/// A probability in three characters: `.62`, `1.0`.
fn probability(p: f64) -> String {
    if p >= 0.995 {
        "1.0".into()
    } else {
        format!("{p:.2}").trim_start_matches('0').to_string()
    }
}

impl Widget for ConfidenceBars<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = self.theme;
        let title = crate::tui::view::fitting(
            usize::from(area.width.saturating_sub(2)),
            &[
                format!(" Confidence at this state ({}) ", self.confidence),
                format!(" Confidence ({}) ", self.confidence),
                " Confidence ".to_string(),
            ],
        );
        let block = t.panel(title);
        let inner = block.inner(area);
        block.render(area, buf);
        let Some(d) = self.decision else {
            Paragraph::new(self.none)
                .wrap(ratatui::widgets::Wrap { trim: true })
                .render(inner, buf);
            return;
        };
        let n = d.models.len().max(1) as u16;
        if inner.width < n * 4 || inner.height < 4 {
            self.one_line_each(d, inner, buf);
            return;
        }
        // rows: value, bars..., name, proposal, mark, then (when there is room) the model's
        // top options with their probabilities: what it holds, not only how sure it is
        let shown_options = if inner.height >= 11 { 2 } else { 0 };
        let bar_rows = inner.height.saturating_sub(4 + shown_options).max(1);
        let col_w = inner.width / n;
        for (i, m) in d.models.iter().enumerate() {
            let col = Rect::new(inner.x + i as u16 * col_w, inner.y, col_w, inner.height);
            let column = Column {
                col,
                bar_rows,
                shown_options,
                chosen: m.controller == d.winner,
                tie: d.tie,
            };
            self.column(m, &column, buf);
        }
        // all bars empty: say why, in the room they leave (it puzzles a first-time user)
        if d.tie && d.models.iter().all(|m| m.confidence < 0.005) && bar_rows >= 3 {
            let h = bar_rows.saturating_sub(1).min(3);
            let why = format!(
                "no model prefers one option here: the tie is broken {}",
                self.confidence.tie_rule()
            );
            Paragraph::new(why)
                .style(t.dim())
                .wrap(ratatui::widgets::Wrap { trim: true })
                .alignment(ratatui::layout::Alignment::Center)
                .render(
                    Rect::new(inner.x + 1, inner.y + 1, inner.width.saturating_sub(2), h),
                    buf,
                );
        }
    }
}

/// Where one model's column goes and what it marks.
struct Column {
    col: Rect,
    bar_rows: u16,
    shown_options: u16,
    chosen: bool,
    tie: bool,
}

impl ConfidenceBars<'_> {
    /// Too small for bars: one line per model.
    fn one_line_each(&self, d: &DecisionView, inner: Rect, buf: &mut Buffer) {
        let t = self.theme;
        let lines: Vec<Line> = d
            .models
            .iter()
            .map(|m| {
                Line::from(vec![
                    Span::styled(
                        format!("{:<4}", model_name(m.controller)),
                        t.model(m.controller),
                    ),
                    Span::raw(format!(
                        "{:.2} {}",
                        m.confidence,
                        m.proposal.describe(self.state)
                    )),
                    Span::raw(if m.controller == d.winner {
                        " <- chosen"
                    } else {
                        ""
                    }),
                ])
            })
            .collect();
        Paragraph::new(lines).render(inner, buf);
    }

    /// One model: its confidence as a number and a bar, its name (starred when chosen),
    /// its proposal, the mark, its top options.
    fn column(&self, m: &ModelView, c: &Column, buf: &mut Buffer) {
        let t = self.theme;
        let (col, bar_rows) = (c.col, c.bar_rows);
        let col_w = col.width;
        let bar_w = col_w.saturating_sub(4).clamp(1, 6);
        let style = t.model(m.controller);
        // the first of `forms` (longest first) that leaves a column to the next model's
        // (unless the row is this model's `alone`), else the last one whole if it fits the
        // column: never a word cut, nor two models' words run together
        let fitted = |buf: &mut Buffer, y: u16, forms: &[String], st, alone: bool| {
            let room = if alone {
                col_w
            } else {
                col_w.saturating_sub(1)
            };
            let s = crate::tui::view::fitting(usize::from(room), forms);
            let w = s.chars().count() as u16;
            if w <= col_w {
                put(buf, col, col.x + col_w.saturating_sub(w) / 2, y, &s, st);
            }
        };
        let text =
            |buf: &mut Buffer, y: u16, forms: &[String], st| fitted(buf, y, forms, st, false);
        text(buf, col.y, &[format!("{:.2}", m.confidence)], style);
        let filled = (m.confidence.clamp(0.0, 1.0) * f64::from(bar_rows)).round() as u16;
        let bx = col.x + col_w.saturating_sub(bar_w) / 2;
        let glyph = t.glyphs().bar.to_string();
        for r in 0..filled.min(bar_rows) {
            let y = col.y + bar_rows - r;
            put(buf, col, bx, y, &glyph.repeat(bar_w as usize), style);
        }
        // a baseline so that an empty bar is visible
        if filled == 0 {
            let base = if t.ascii { "_" } else { "▁" };
            let line = base.repeat(bar_w as usize);
            put(buf, col, bx, col.y + bar_rows, &line, t.dim());
        }
        let (name, name_style) = if c.chosen {
            (
                format!("*{}*", model_name(m.controller)),
                style.add_modifier(Modifier::BOLD | Modifier::UNDERLINED),
            )
        } else {
            (model_name(m.controller).to_string(), style)
        };
        text(buf, col.y + bar_rows + 1, &[name], name_style);
        let proposal = [
            m.proposal.describe(self.state),
            short_name(m.proposal, self.state),
        ];
        text(buf, col.y + bar_rows + 2, &proposal, style);
        if c.chosen {
            let marks = if c.tie {
                ["chosen (tie)", "tie"]
            } else {
                ["chosen", "won"]
            };
            let marks = marks.map(String::from);
            fitted(buf, col.y + bar_rows + 3, &marks, t.key(), true);
        }
        for (k, (a, p)) in top_options(&m.distribution, m.proposal, c.shown_options).enumerate() {
            let name = short_name(a, self.state);
            let line = [format!("{name} {}", probability(p)), name];
            text(buf, col.y + bar_rows + 4 + k as u16, &line, t.dim());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::ModelView;
    use crate::domain::{Action, Colour, Thing};
    use crate::tui::theme::Depth;

    fn screen(confidence: f64, tie: bool) -> String {
        let state = State::new(1, 1, &[Colour(0), Colour(0)], &[0, 1], Thing(1));
        let models = [Controller::Pi, Controller::Phi, Controller::Q]
            .into_iter()
            .map(|c| ModelView {
                controller: c,
                distribution: vec![(Action::Goto(Thing(0)), 1.0)],
                confidence,
                proposal: Action::Goto(Thing(0)),
            })
            .collect();
        let d = DecisionView {
            models,
            winner: Controller::Pi,
            tie,
            vetoed: Default::default(),
        };
        let theme = Theme {
            depth: Depth::Mono,
            ascii: true,
        };
        let area = Rect::new(0, 0, 40, 14);
        let mut buf = Buffer::empty(area);
        ConfidenceBars {
            decision: Some(&d),
            state: &state,
            theme: &theme,
            confidence: ConfidenceKind::DEFAULT,
            none: String::new(),
        }
        .render(area, &mut buf);
        (0..area.height)
            .map(|y| {
                (0..area.width)
                    .map(|x| buf[(x, y)].symbol())
                    .collect::<String>()
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn tui_the_top_options_put_the_proposal_first_among_equals() {
        let (a, b, c) = (
            Action::Pickup,
            Action::Drop,
            Action::Goto(crate::domain::Thing(4)),
        );
        let d = [(a, 0.25), (b, 0.5), (c, 0.25)];
        let top: Vec<_> = top_options(&d, c, 2).collect();
        assert_eq!(top, [(b, 0.5), (c, 0.25)]);
        let top: Vec<_> = top_options(&d, b, 3).collect();
        assert_eq!(top, [(b, 0.5), (a, 0.25), (c, 0.25)]);
        assert_eq!(probability(0.62), ".62");
        assert_eq!(probability(0.999), "1.0");
        assert_eq!(probability(0.0), ".00");
    }

    #[test]
    fn tui_empty_bars_say_why() {
        let s = screen(0.0, true);
        assert!(
            s.contains("no model prefers") && s.contains("chosen (tie)"),
            "{s}"
        );
        let s = screen(0.8, true);
        assert!(!s.contains("no model prefers"), "{s}");
    }
}
