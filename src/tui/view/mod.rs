//! Widgets that only draw, and the screen's layout. [`draw`] is the whole frame.

pub mod bars;
pub mod formulas;
pub mod help;
pub mod plots;
pub mod replay;
pub mod room;
pub mod saving;
pub mod status;

use crate::tui::app::{App, Mode, Overlay, Tab};
use ratatui::Frame;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Clear, Paragraph, Widget, Wrap};

/// Below this size the app shows only a request to enlarge the terminal.
pub const MIN_WIDTH: u16 = 60;
pub const MIN_HEIGHT: u16 = 18;

/// Where the panels go on the screen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Panels {
    pub title: Rect,
    pub room: Rect,
    pub side: Option<Rect>,
    pub bars: Option<Rect>,
    pub length: Option<Rect>,
    pub share: Option<Rect>,
    pub status: Rect,
    pub message: Rect,
    pub hint: Rect,
}

/// All panels at once from 96x28 up; below, the panels after training become two tabs.
pub fn is_wide(area: Rect) -> bool {
    area.width >= 96 && area.height >= 28
}

pub fn too_small(area: Rect) -> bool {
    area.width < MIN_WIDTH || area.height < MIN_HEIGHT
}

pub fn panels(area: Rect, mode: Mode, tab: Tab) -> Panels {
    let [title, body, status, message, hint] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(1),
        Constraint::Length(1),
        Constraint::Length(1),
        Constraint::Length(1),
    ])
    .areas(area);
    let mut p = Panels {
        title,
        status,
        message,
        hint,
        ..Panels::default()
    };
    let side_by_side = |r: Rect, side: u16| -> (Rect, Rect) {
        let [a, b] = Layout::horizontal([Constraint::Min(1), Constraint::Length(side)]).areas(r);
        (a, b)
    };
    let side_width = (area.width * 2 / 5).clamp(30, 44);
    match mode {
        Mode::Teach | Mode::Learn => {
            if area.width >= 76 {
                let (room, side) = side_by_side(body, side_width);
                p.room = room;
                p.side = Some(side);
            } else {
                p.room = body;
            }
        }
        Mode::Watch if is_wide(area) => {
            let [top, bottom] =
                Layout::vertical([Constraint::Percentage(55), Constraint::Percentage(45)])
                    .areas(body);
            let (room, bars) = side_by_side(top, side_width);
            let [length, share] =
                Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)])
                    .areas(bottom);
            p.room = room;
            p.bars = Some(bars);
            p.length = Some(length);
            p.share = Some(share);
        }
        Mode::Watch => match tab {
            Tab::Room if area.width >= 76 => {
                let (room, bars) = side_by_side(body, side_width.min(36));
                p.room = room;
                p.bars = Some(bars);
            }
            Tab::Room => {
                let [room, bars] =
                    Layout::vertical([Constraint::Min(6), Constraint::Length(8)]).areas(body);
                p.room = room;
                p.bars = Some(bars);
            }
            Tab::Plots => {
                let [length, share] =
                    Layout::vertical([Constraint::Percentage(55), Constraint::Percentage(45)])
                        .areas(body);
                p.length = Some(length);
                p.share = Some(share);
            }
        },
    }
    p
}

/// The whole frame.
pub fn draw(frame: &mut Frame, app: &App) {
    let area = frame.area();
    render(app, area, frame.buffer_mut());
}

/// Draws the app into a buffer (the frame's, or a test's).
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    if too_small(area) {
        tiny(area, buf);
        return;
    }
    let mode = app.mode();
    let p = panels(area, mode, app.tab);
    let theme = &app.theme;
    status::title(app, is_wide(area)).render(p.title, buf);
    if p.room.width > 0 && p.room.height > 0 {
        room_panel(app, p.room, buf);
    }
    if let Some(side) = p.side {
        status::side_panel(app, side, buf);
    }
    if let Some(r) = p.bars {
        // an episode's end held on screen has no decision to take: the bars wait for the
        // key that starts the next episode rather than show its first state's
        let (decision, none) = match &app.held {
            Some(h) => (
                None,
                format!(
                    "Episode {} is over: no decision at its end. A key starts episode {}.",
                    h.row.episode + 1,
                    app.session.episode() + 1
                ),
            ),
            None => (
                app.decision.as_ref(),
                "No decision to take here.".to_string(),
            ),
        };
        bars::ConfidenceBars {
            decision,
            state: app.room(),
            theme,
            confidence: app.session.config().confidence,
            none,
        }
        .render(r, buf);
    }
    if let Some(r) = p.length {
        plots::EpisodePlot {
            history: app.session.history(),
            kind: app.plot,
            theme,
        }
        .render(r, buf);
    }
    if let Some(r) = p.share {
        plots::SharePlot {
            history: app.session.history(),
            theme,
        }
        .render(r, buf);
    }
    status::status_line(app, area.width).render(p.status, buf);
    // without the teaching panel (60x18), what Enter will do leads the message line
    let teaching_hint = p.side.is_none() && mode == Mode::Teach && !app.automatic_teacher();
    status::message_line(app, p.message.width, teaching_hint).render(p.message, buf);
    status::hint_line(app, area.width).render(p.hint, buf);
    if mode == Mode::Learn {
        status::learning_popup(app, popup(area, 56, 7), buf);
    }
    overlay(app, area, buf);
}

/// The room's panel: its border (the episode's end held, the goal while teaching) and the
/// room, with the pointer while a person teaches.
fn room_panel(app: &App, area: Rect, buf: &mut Buffer) {
    let block = room_block(app, area);
    let inner = block.inner(area);
    block.render(area, buf);
    room_view(app).render(inner, buf);
}

fn room_block(app: &App, area: Rect) -> Block<'static> {
    let theme = &app.theme;
    let name = format!(" Room: {} ", app.session.layout().name);
    // the question beside the room's name, in the words that fit the border
    let room_for_question = usize::from(area.width).saturating_sub(name.chars().count() + 3);
    let block = theme.panel(name);
    let block = match (&app.held, &app.asked) {
        (Some(_), _) => block.title(Line::styled(" episode over: a key goes on ", theme.key())),
        (None, Some(asked)) => {
            let text = asked.text();
            let forms = [
                format!(" The robot asks: {text} "),
                format!(" asks: {text} "),
            ];
            block.title(Line::styled(
                fitting(room_for_question, &forms),
                theme.key().add_modifier(Modifier::REVERSED),
            ))
        }
        (None, None) => block,
    };
    if app.mode() == Mode::Watch {
        block
    } else {
        let border = area.width.saturating_sub(2);
        block.title_bottom(Line::styled(help::goal(border), theme.key()))
    }
}

pub(crate) fn room_view(app: &App) -> room::RoomView<'_> {
    let teaching = app.mode() == Mode::Teach && !app.automatic_teacher() && app.held.is_none();
    room::RoomView {
        state: app.room(),
        layout: app.session.layout(),
        pointer: (teaching || app.pointing()).then_some(app.pointer),
        theme: &app.theme,
    }
}

/// The position drawn at (`column`, `row`) of a screen of `area`: where a click points,
/// found by the very layout [`render`] draws.
pub fn position_at(app: &App, area: Rect, column: u16, row: u16) -> Option<usize> {
    if too_small(area) {
        return None;
    }
    let room = panels(area, app.mode(), app.tab).room;
    let inner = room_block(app, room).inner(room);
    room_view(app).position_at(inner, column, row)
}

/// The window open over the screen, if any.
fn overlay(app: &App, area: Rect, buf: &mut Buffer) {
    match &app.overlay {
        Some(Overlay::Help) => help::Help { app }.render(popup(area, 72, 24), buf),
        Some(Overlay::Formulas) => formulas::Formulas { app }.render(popup(area, 100, 40), buf),
        Some(Overlay::SaveAs { name, .. }) => {
            saving::SaveAs { app, name }.render(popup(area, 50, 7), buf)
        }
        Some(Overlay::ConfirmQuit) => saving::ConfirmQuit { app }.render(popup(area, 50, 7), buf),
        Some(Overlay::Pick {
            saves,
            selected,
            at,
        }) => saving::Pick {
            app,
            saves,
            selected: *selected,
            at: *at,
        }
        .render(popup(area, 76, 16), buf),
        Some(Overlay::Offer { save, at }) => {
            saving::Offer { app, save, at: *at }.render(popup(area, 64, 7), buf)
        }
        Some(Overlay::History {
            wrong_only,
            selected,
        }) => replay::History {
            app,
            wrong_only: *wrong_only,
            selected: *selected,
        }
        .render(popup(area, 84, 40), buf),
        Some(Overlay::Replay { .. }) => {
            replay::Replay { app }.render(popup(area, area.width, area.height), buf)
        }
        Some(Overlay::Why) => replay::WhyPanel { app }.render(popup(area, 100, 22), buf),
        None => {}
    }
}

/// The presenter's own screen (served, or shared with `sorter tui --share`) says how many
/// watch, at the right of its title line.
pub fn tag_watchers(f: &mut Frame, watchers: usize) {
    let area = f.area();
    let tag = format!(" {watchers} watching ");
    let width = tag.chars().count() as u16;
    if area.width < width + 40 || area.height == 0 {
        return;
    }
    let at = Rect::new(area.right() - width, area.y, width, 1);
    Paragraph::new(Line::styled(
        tag,
        Style::default().add_modifier(Modifier::REVERSED),
    ))
    .render(at, f.buffer_mut());
}

/// A centred rectangle of at most `w` x `h`, cleared.
pub fn popup(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width.saturating_sub(4)).max(1);
    let h = h.min(area.height.saturating_sub(2)).max(1);
    Rect {
        x: area.x + (area.width - w) / 2,
        y: area.y + (area.height - h) / 2,
        width: w,
        height: h,
    }
}

/// Clears `area` and draws a bordered block there; returns the inside.
pub fn framed(area: Rect, buf: &mut Buffer, title: &str, theme: &crate::tui::theme::Theme) -> Rect {
    Clear.render(area, buf);
    let block = Block::bordered()
        .border_set(theme.border())
        .title(Line::styled(format!(" {title} "), theme.title()));
    let inner = block.inner(area);
    block.render(area, buf);
    inner
}

/// The first of `forms` (longest first) that fits in `width` columns, else the last: a
/// short form chosen by width, never a word cut.
pub fn fitting(width: usize, forms: &[String]) -> String {
    forms
        .iter()
        .find(|f| f.chars().count() <= width)
        .or(forms.last())
        .cloned()
        .unwrap_or_default()
}

/// Below the minimum size: a clear request, never a panic.
fn tiny(area: Rect, buf: &mut Buffer) {
    let text = format!(
        "Enlarge the terminal: sorter needs at least {MIN_WIDTH}x{MIN_HEIGHT}, this one is {}x{}. (q quits)",
        area.width, area.height
    );
    Paragraph::new(text)
        .wrap(Wrap { trim: true })
        .render(area, buf);
}

/// Writes `s` at (x, y), clipped to `clip` and to the buffer: never out of bounds.
pub fn put(buf: &mut Buffer, clip: Rect, x: u16, y: u16, s: &str, style: ratatui::style::Style) {
    let clip = clip.intersection(buf.area);
    if y < clip.top() || y >= clip.bottom() || x < clip.left() || x >= clip.right() {
        return;
    }
    buf.set_stringn(x, y, s, usize::from(clip.right() - x), style);
}

/// The buffer as text, one line per row (trailing spaces kept): what snapshot tests compare.
pub fn buffer_text(buf: &Buffer) -> String {
    let area = buf.area;
    let mut out = String::with_capacity(usize::from(area.width + 1) * usize::from(area.height));
    for y in area.top()..area.bottom() {
        for x in area.left()..area.right() {
            out.push_str(buf[(x, y)].symbol());
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod detail_tests;
#[cfg(test)]
mod fit_tests;
#[cfg(test)]
mod tests;
