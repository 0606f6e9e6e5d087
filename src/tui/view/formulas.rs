//! The learned formulas with their weights (the paper's Table 1), on `m`.

use crate::tui::app::App;
use crate::tui::view::framed;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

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
                            Span::raw(format!("  {f}")),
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
