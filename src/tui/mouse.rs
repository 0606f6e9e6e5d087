//! What a click or the wheel means: [`commands`] maps a mouse report to the same
//! [`Command`]s the keys give, so that pointing with the mouse is pointing with the arrows
//! and Enter in one gesture. A left click on a thing's box (or its entry in the list) moves
//! the pointer there; a click on the pointed thing points at it, so a double click on any
//! thing points at it. The wheel scrolls the help, the formulas, the history and the list
//! of saves, and steps through a replay.

use crate::tui::app::{App, Mode, Overlay};
use crate::tui::keys::{Command, ReplayMove};
use ratatui::crossterm::event::{MouseButton, MouseEvent, MouseEventKind};
use ratatui::layout::Rect;

/// Lines the help and the formulas move by per turn of the wheel.
const WHEEL_LINES: usize = 3;

/// The mouse reports the app asks the terminal for: presses and releases (xterm's 1000),
/// in the SGR encoding (1006), which has no limit on the column. Motion is not asked for:
/// it would wake the app at every move of the hand.
pub const ENABLE: &str = "\x1b[?1000h\x1b[?1006h";
pub const DISABLE: &str = "\x1b[?1006l\x1b[?1000l";

/// Whether the app reads this report at all: presses and the wheel (releases and motion
/// mean nothing here, and are not worth a redraw).
pub fn wanted(event: &MouseEvent) -> bool {
    matches!(
        event.kind,
        MouseEventKind::Down(_) | MouseEventKind::ScrollUp | MouseEventKind::ScrollDown
    )
}

/// A left press: like a key, it clears the last message.
pub fn is_click(event: &MouseEvent) -> bool {
    event.kind == MouseEventKind::Down(MouseButton::Left)
}

/// The commands a mouse report on a screen of `screen` gives, in order.
pub fn commands(app: &App, event: MouseEvent, screen: Rect) -> Vec<Command> {
    use Command as C;
    let down = match event.kind {
        MouseEventKind::ScrollUp => false,
        MouseEventKind::ScrollDown => true,
        MouseEventKind::Down(MouseButton::Left) => return click(app, event, screen),
        _ => return Vec::new(),
    };
    let scroll = if down { C::ScrollDown } else { C::ScrollUp };
    match &app.overlay {
        Some(Overlay::Help | Overlay::Formulas) => vec![scroll; WHEEL_LINES],
        Some(Overlay::History { .. } | Overlay::Pick { .. }) => vec![scroll],
        Some(Overlay::Replay { .. }) => {
            vec![C::Replay(if down {
                ReplayMove::On
            } else {
                ReplayMove::Back
            })]
        }
        _ => Vec::new(),
    }
}

/// A left click: over the room while a person teaches or is asked, at a thing to aim at
/// or point at; over a window that only shows (the help, the formulas, `w`), it closes it.
fn click(app: &App, event: MouseEvent, screen: Rect) -> Vec<Command> {
    match &app.overlay {
        Some(Overlay::Help | Overlay::Formulas | Overlay::Why) => return vec![Command::Back],
        Some(_) => return Vec::new(),
        None => {}
    }
    let teaching = app.mode() == Mode::Teach && !app.automatic_teacher();
    if !teaching && !app.pointing() {
        return Vec::new();
    }
    match crate::tui::view::position_at(app, screen, event.column, event.row) {
        Some(p) if p == app.pointer && app.held.is_none() => vec![Command::Point],
        Some(p) => vec![Command::Aim(p)],
        None => Vec::new(),
    }
}

#[cfg(test)]
mod tests;
