//! The windows of saving and resuming: the name to save under (`s`), the question before
//! quitting unsaved work, and the list of saves (`sorter tui --load FOLDER`).

use crate::tui::app::App;
use crate::tui::view::framed;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget, Wrap};
use std::path::PathBuf;

/// A key and what it does, as the windows list them.
fn key_line<'a>(app: &App, keys: &[(&'a str, &'a str)]) -> Line<'a> {
    let t = &app.theme;
    let mut spans = Vec::new();
    for (k, what) in keys {
        spans.push(Span::styled(*k, t.key()));
        spans.push(Span::raw(format!(" {what}  ")));
    }
    Line::from(spans)
}

pub struct SaveAs<'a> {
    pub app: &'a App,
    pub name: &'a str,
}

impl Widget for SaveAs<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = &self.app.theme;
        let inner = framed(area, buf, "Save the session", t);
        let lines = vec![
            Line::raw("Name (letters, digits, - _ .):"),
            Line::from(vec![
                Span::styled(format!("saves/{}", self.name), t.pointer()),
                Span::styled(".toml", t.dim()),
            ]),
            Line::raw(""),
            key_line(self.app, &[("Enter", "save"), ("Esc", "cancel")]),
        ];
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .render(inner, buf);
    }
}

// The popups (SaveAs, ConfirmQuit, here and replay's WhyPanel) share their shape: a frame
// and its lines; each is its own widget with its own words.
pub struct ConfirmQuit<'a> {
    pub app: &'a App,
}

impl Widget for ConfirmQuit<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = &self.app.theme;
        let inner = framed(area, buf, "Quit?", t);
        let lines = vec![
            Line::raw("This session has work that is not saved."),
            Line::styled(
                // over SSH the autosave is in the visitor's own folder: no path here
                "(the autosave keeps it either way)",
                t.dim(),
            ),
            Line::raw(""),
            key_line(
                self.app,
                &[("s", "save, then quit"), ("y", "quit"), ("Esc", "go back")],
            ),
        ];
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .render(inner, buf);
    }
}

pub struct Pick<'a> {
    pub app: &'a App,
    pub saves: &'a [PathBuf],
    pub selected: usize,
}

impl Widget for Pick<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = &self.app.theme;
        let inner = framed(area, buf, "Resume a saved session", t);
        let mut lines = Vec::new();
        if self.saves.is_empty() {
            lines.push(Line::raw("No saves (*.toml) in that folder."));
        }
        // keep the selected line in view
        let room = usize::from(inner.height.saturating_sub(2)).max(1);
        let first = self.selected.saturating_sub(room - 1);
        for (i, path) in self.saves.iter().enumerate().skip(first).take(room) {
            let name = path.display().to_string();
            lines.push(if i == self.selected {
                Line::styled(format!("> {name}"), t.pointer())
            } else {
                Line::raw(format!("  {name}"))
            });
        }
        lines.push(Line::raw(""));
        lines.push(key_line(
            self.app,
            &[
                ("arrows", "choose"),
                ("Enter", "resume"),
                ("Esc", "a new session"),
            ],
        ));
        Paragraph::new(lines).render(inner, buf);
    }
}
