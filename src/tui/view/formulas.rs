//! The learned formulas with their weights (the paper's Table 1), on `m`.

use crate::tui::app::App;
use crate::tui::view::framed;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

/// `text` from column `shift`, in `room` columns: its first column `marks.0` when text is
/// hidden to the left, its last `marks.1` when text goes on to the right.
fn sideways(text: &str, shift: usize, room: usize, marks: (char, char)) -> String {
    let chars: Vec<char> = text.chars().collect();
    if room < 2 {
        return String::new();
    }
    let mut shown: Vec<char> = chars.iter().skip(shift).take(room).copied().collect();
    if shift > 0 && !shown.is_empty() {
        shown[0] = marks.0;
    }
    if chars.len() > shift + room {
        shown[room - 1] = marks.1;
    }
    shown.into_iter().collect()
}

pub struct Formulas<'a> {
    pub app: &'a App,
}

impl Widget for Formulas<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = &self.app.theme;
        let inner = framed(
            area,
            buf,
            "Learned formulas (m or Esc closes, arrows scroll)",
            t,
        );
        // the weight column stays; the formula moves sideways by `hscroll`, marked `<` and
        // `>` where it goes on beyond the window
        let room = usize::from(inner.width).saturating_sub(12);
        let longest = self.app.session.models().map_or(0, |m| {
            m.formulas()
                .iter()
                .flat_map(|(_, fs)| fs.iter().map(|(_, f)| f.to_string().chars().count()))
                .max()
                .unwrap_or(0)
        });
        let shift = usize::from(self.app.hscroll).min(longest.saturating_sub(room));
        let (before, after) = if t.ascii { ('<', '>') } else { ('‹', '›') };
        let mut lines = Vec::new();
        match self.app.session.models() {
            None => lines.push(Line::raw(
                "No models yet: they are learned after the training.",
            )),
            Some(models) => {
                for (name, formulas) in models.formulas() {
                    lines.push(Line::styled(
                        format!("{name} ({} formulas)", formulas.len()),
                        t.title(),
                    ));
                    lines.push(Line::styled(format!("{:>10}  formula", "weight"), t.dim()));
                    for (w, f) in formulas {
                        let style = if w < 0.0 { t.bad() } else { t.good() };
                        let weight = if w.is_finite() {
                            format!("{w:>10.4}")
                        } else {
                            format!("{:>10}", "hard")
                        };
                        lines.push(Line::from(vec![
                            Span::styled(weight, style),
                            Span::raw(format!(
                                "  {}",
                                sideways(&f.to_string(), shift, room, (before, after))
                            )),
                        ]));
                    }
                    lines.push(Line::raw(""));
                }
            }
        }
        let max = (lines.len() as u16).saturating_sub(inner.height);
        Paragraph::new(lines)
            .scroll((self.app.scroll.min(max), 0))
            .render(inner, buf);
    }
}
