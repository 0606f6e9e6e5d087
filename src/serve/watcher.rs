//! A watcher's thread: the presenter's robot at the watcher's size ([`super::audience`]),
//! read-only. `?` shows what a watcher can do, `q` (or Ctrl-C) leaves; any other key says
//! the screen is read-only. While no one presents, a waiting screen; when the presenter
//! comes back, the picture follows again.

use crate::serve::audience::{Scene, Seat, fit};
use crate::serve::frames::{SinkState, SshBackend};
use crate::serve::keys::InputParser;
use crate::serve::log::Log;
use crate::serve::session::{EndReason, Pty, ToSession, Visitor};
use crate::tui::theme::Theme;
use ratatui::crossterm::event::{KeyCode, KeyModifiers};
use ratatui::layout::{Constraint, Flex, Layout, Rect, Size};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Clear, Paragraph, Widget, Wrap};
use ratatui::{Frame, Terminal};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// How often a watcher looks for a new picture.
const LOOK: Duration = Duration::from_millis(40);
/// How long the read-only note stays after a key.
const NOTE: Duration = Duration::from_secs(2);
/// Window changes are taken at most this often (each may ask the presenter for a picture
/// at a new size).
const RESIZE_INTERVAL: Duration = crate::serve::audience::RENDER_INTERVAL;

/// Everything a watcher's thread needs.
pub struct Start {
    pub visitor: Visitor,
    pub pty: Pty,
    pub input: Receiver<ToSession>,
    pub frames: tokio::sync::mpsc::Sender<Vec<u8>>,
    pub end: tokio::sync::oneshot::Sender<Vec<u8>>,
    pub log: Arc<Log>,
    pub typed: Arc<AtomicUsize>,
    pub seat: Seat,
}

/// What a watcher's screen shows besides the picture.
struct Watching {
    scene: Scene,
    theme: Theme,
    help: bool,
    note_until: Option<Instant>,
}

/// Runs the watcher to its end on the calling thread, logs it and sends the goodbye.
pub fn run(start: Start) {
    let Start {
        visitor,
        pty,
        input,
        frames,
        end,
        log,
        typed,
        mut seat,
    } = start;
    let began = Instant::now();
    log.line(&format!(
        "watcher start {} at {}x{}",
        visitor.describe(),
        pty.columns,
        pty.rows
    ));
    let state = Arc::new(SinkState::default());
    let backend = SshBackend::new(frames.clone(), state.clone(), pty.columns, pty.rows);
    let why = match Terminal::new(backend) {
        Ok(mut terminal) => {
            let mut w = Watching {
                scene: Scene {
                    presenter: None,
                    picture: None,
                },
                theme: pty.theme(false),
                help: false,
                note_until: None,
            };
            watch(
                &mut terminal,
                &mut w,
                &mut seat,
                &input,
                &state,
                &typed,
                &frames,
            )
        }
        Err(e) => Err(e.to_string()),
    };
    let why = match why {
        Ok(reason) => reason.as_str().to_string(),
        Err(e) => format!("error: {e}"),
    };
    log.line(&format!(
        "watcher end {} after {:.1} s: {why} ({} frames sent, {} dropped)",
        visitor.describe(),
        began.elapsed().as_secs_f64(),
        state.sent.load(Ordering::SeqCst),
        state.dropped_count.load(Ordering::SeqCst),
    ));
    let mut bytes = b"\x1b[0m\x1b[?25h\x1b[?1049l".to_vec();
    bytes.extend_from_slice(b"goodbye\r\n");
    let _ = end.send(bytes);
}

fn watch(
    terminal: &mut Terminal<SshBackend>,
    w: &mut Watching,
    seat: &mut Seat,
    input: &Receiver<ToSession>,
    state: &SinkState,
    typed: &AtomicUsize,
    frames: &tokio::sync::mpsc::Sender<Vec<u8>>,
) -> Result<EndReason, String> {
    let mut keys = InputParser::new();
    let mut dirty = true;
    let mut resize_due: Option<(Instant, u16, u16)> = None;
    let mut resized_at: Option<Instant> = None;
    loop {
        if state.gone.load(Ordering::SeqCst) {
            return Ok(EndReason::Disconnected);
        }
        let now = Instant::now();
        if let Some(scene) = seat.look() {
            w.scene = scene;
            dirty = true;
        }
        if w.note_until.is_some_and(|t| now >= t) {
            w.note_until = None;
            dirty = true;
        }
        if let Some((at, columns, rows)) = resize_due
            && now >= at
        {
            resize_due = None;
            resized_at = Some(now);
            terminal.backend_mut().size = Size::new(columns, rows);
            seat.resize((columns, rows));
            dirty = true;
        }
        if dirty && (!state.dropped.load(Ordering::SeqCst) || frames.capacity() > 0) {
            if state.dropped.swap(false, Ordering::SeqCst) {
                state.hold.store(true, Ordering::SeqCst);
                let cleared = terminal.clear();
                state.hold.store(false, Ordering::SeqCst);
                cleared.map_err(|e| e.to_string())?;
            }
            terminal.draw(|f| draw(f, w)).map_err(|e| e.to_string())?;
            dirty = false;
        }
        match input.recv_timeout(LOOK) {
            Ok(ToSession::Bytes(bytes)) => {
                typed.fetch_sub(bytes.len(), Ordering::SeqCst);
                // a watcher's terminal is never asked for mouse reports: only keys count
                let read = keys.feed(&bytes).into_iter().filter_map(|e| match e {
                    ratatui::crossterm::event::Event::Key(k) => Some(k),
                    _ => None,
                });
                for k in read {
                    let ctrl_c =
                        k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL);
                    match k.code {
                        KeyCode::Char('q') => return Ok(EndReason::Quit),
                        _ if ctrl_c => return Ok(EndReason::Quit),
                        KeyCode::Char('?') => w.help = !w.help,
                        KeyCode::Esc if w.help => w.help = false,
                        _ => w.note_until = Some(Instant::now() + NOTE),
                    }
                    dirty = true;
                }
            }
            Ok(ToSession::Resize(columns, rows)) => {
                let now = Instant::now();
                let at = match resized_at {
                    Some(t) if now < t + RESIZE_INTERVAL => t + RESIZE_INTERVAL,
                    _ => now,
                };
                resize_due = Some((at, columns.max(1), rows.max(1)));
            }
            Ok(ToSession::Hangup(reason)) => return Ok(reason),
            Ok(ToSession::Redraw) => dirty = true,
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return Ok(EndReason::Disconnected),
        }
    }
}

/// The watcher's frame: the presenter's picture fitted to this terminal (or the waiting
/// screen), the watcher's own key line at the bottom, and the help over it when asked.
fn draw(f: &mut Frame, w: &Watching) {
    let area = f.area();
    let name = w.scene.presenter.as_deref();
    match (&w.scene.picture, name) {
        (Some(picture), Some(_)) if picture.area == area => fit(picture, f.buffer_mut(), w.theme),
        _ => waiting(f, name),
    }
    let bottom = Rect::new(area.x, area.bottom().saturating_sub(1), area.width, 1);
    let line = match (name, w.note_until.is_some()) {
        (Some(n), true) => format!(" watching {n}'s robot: read-only ({})", keys_line()),
        (Some(n), false) => format!(" watching {n}'s robot | {}", keys_line()),
        (None, _) => format!(" waiting for the presenter | {}", keys_line()),
    };
    let style = if w.note_until.is_some() {
        Style::default().add_modifier(Modifier::REVERSED)
    } else {
        Style::default()
    };
    Clear.render(bottom, f.buffer_mut());
    Paragraph::new(Line::styled(line, style)).render(bottom, f.buffer_mut());
    if w.help {
        help(f, name);
    }
}

fn keys_line() -> &'static str {
    "? help  q quit"
}

fn waiting(f: &mut Frame, name: Option<&str>) {
    let area = f.area();
    Clear.render(area, f.buffer_mut());
    let text = match name {
        Some(n) => format!("{n} presents: their robot appears in a moment."),
        None => "Waiting for the presenter: their robot appears here when they connect, \
                 and again each time they come back."
            .to_string(),
    };
    let [row] = Layout::vertical([Constraint::Length(3)])
        .flex(Flex::Center)
        .areas(area);
    Paragraph::new(text)
        .centered()
        .wrap(Wrap { trim: true })
        .render(row, f.buffer_mut());
}

fn help(f: &mut Frame, name: Option<&str>) {
    let area = f.area();
    let who = name.map_or("the presenter's".to_string(), |n| format!("{n}'s"));
    let text = vec![
        Line::from(format!("You watch {who} robot, read-only:")),
        Line::from("the screen follows the presenter, drawn at your"),
        Line::from("window's size. Your keys: ? this help, Esc close"),
        Line::from("it, q quit."),
    ];
    let width = 54.min(area.width);
    let [row] = Layout::vertical([Constraint::Length(6)])
        .flex(Flex::Center)
        .areas(area);
    let [cell] = Layout::horizontal([Constraint::Length(width)])
        .flex(Flex::Center)
        .areas(row);
    Clear.render(cell, f.buffer_mut());
    Paragraph::new(text)
        .block(Block::bordered().title(" Watching "))
        .render(cell, f.buffer_mut());
}
