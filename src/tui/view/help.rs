//! The help overlay (`?`): every key, by phase.

use crate::tui::app::App;
use crate::tui::view::framed;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget, Wrap};

pub struct Help<'a> {
    pub app: &'a App,
}

pub const KEYS: &[(&str, &[(&str, &str)])] = &[
    (
        "Teaching (training episodes)",
        &[
            (
                "arrows",
                "move the pointer to the nearest position that way",
            ),
            (
                "Enter",
                "point: Goto the thing, or Pickup/Drop where the robot is",
            ),
            ("p  d", "say Pickup / say Drop"),
            ("a", "let the robot act on its own (the Q-learner)"),
            ("o", "let the oracle teach the rest of the training"),
        ],
    ),
    (
        "After training",
        &[
            ("space", "one decision (the most confident model acts)"),
            ("Enter", "finish the episode"),
            ("r  + -", "run / pause, faster, slower"),
            ("f", "fast-forward 100 episodes (f again stops)"),
            ("t", "teach one more episode, then the models are relearned"),
            (
                "m",
                "the learned formulas and their weights (arrows scroll)",
            ),
            ("g", "the episode plot: its length, or its return"),
            ("Tab", "switch panels on small terminals"),
        ],
    ),
    (
        "Always",
        &[
            ("?", "this help"),
            (
                "s",
                "save to saves/NAME.toml (autosave: saves/autosave.toml)",
            ),
            ("Esc", "close a window, or quit"),
            ("q  Ctrl-C", "quit (asks first if the work is not saved)"),
        ],
    ),
];

impl Widget for Help<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = &self.app.theme;
        let inner = framed(area, buf, "Help (? or Esc closes)", t);
        let mut lines = Vec::new();
        for (section, keys) in KEYS {
            lines.push(Line::styled(*section, t.title()));
            for (k, what) in *keys {
                lines.push(Line::from(vec![
                    Span::styled(format!("  {k:<10}"), t.key()),
                    Span::raw(*what),
                ]));
            }
        }
        lines.push(Line::raw(""));
        lines.push(Line::raw(
            "Objects (O1 r), baskets [B1 g], robot @; the letter is the colour. The pointer's box has a double border (ASCII: #).",
        ));
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .render(inner, buf);
    }
}
