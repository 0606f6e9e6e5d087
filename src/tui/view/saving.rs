//! The windows of saving and resuming: the name to save under (`s`), the question before
//! quitting unsaved work, the list of saves (`sorter tui --load FOLDER`) and the offer to
//! resume an earlier session.

use crate::save::autosaves::{self, Summary};
use crate::tui::app::App;
use crate::tui::view::framed;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget, Wrap};
use std::time::SystemTime;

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
    pub saves: &'a [Summary],
    pub selected: usize,
    /// When the list was read: the ages are counted to it.
    pub at: SystemTime,
}

/// A save as a list shows it, in `width` columns: its path, then `episode 110, 2 h ago`,
/// or `ep 110, 2 h` when that does not fit (never a word cut).
fn save_line(save: &Summary, at: SystemTime, width: usize) -> String {
    let path = save.path.display().to_string();
    let age = autosaves::age(save.modified, at);
    let episode = save.episode + 1;
    let long = format!("{path}  episode {episode}, {age}");
    if long.chars().count() <= width {
        return long;
    }
    let short_age = age
        .replace(" ago", "")
        .replace(" min", "m")
        .replace(" h", "h");
    let short = format!("{path} ep {episode}, {short_age}");
    if short.chars().count() <= width {
        short
    } else {
        format!("{path} ep {episode}")
    }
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
        let width = usize::from(inner.width).saturating_sub(2);
        for (i, save) in self.saves.iter().enumerate().skip(first).take(room) {
            let text = save_line(save, self.at, width);
            lines.push(if i == self.selected {
                Line::styled(format!("> {text}"), t.pointer())
            } else {
                Line::raw(format!("  {text}"))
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

/// The first screen's offer to resume an earlier session's autosave.
pub struct Offer<'a> {
    pub app: &'a App,
    pub save: &'a Summary,
    pub at: SystemTime,
}

impl Widget for Offer<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let t = &self.app.theme;
        let inner = framed(area, buf, "Resume the last session?", t);
        let age = autosaves::age(self.save.modified, self.at);
        let lines = vec![
            Line::raw(format!(
                "An earlier session was autosaved {age} at episode {}:",
                self.save.episode + 1
            )),
            Line::styled(self.save.path.display().to_string(), t.pointer()),
            Line::raw(""),
            key_line(
                self.app,
                &[
                    ("Enter", "resume it"),
                    ("Esc", "start afresh"),
                    ("q", "quit"),
                ],
            ),
        ];
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .render(inner, buf);
    }
}
