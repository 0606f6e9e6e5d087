//! One visitor's session: the app on a thread of its own, driven by the same loop as the
//! local app ([`crate::tui::drive`]), its keys parsed from the bytes of the SSH channel,
//! its frames written through crossterm's backend into a bounded queue towards the
//! channel. A frame the queue has no room for is dropped, never queued: the next frame
//! that fits is drawn in full, so a slow client sees a later screen whole and never holds
//! up the server or another visitor.
//!
//! Over 700 lines: the front end, its frame sink and the way the session ends (the
//! autosave however it ends, the rate of keys and redraws, the unattended slow-down)
//! share one state and are read together; the frame sink and backend are the part to
//! move out first.

use crate::serve::keys::KeyParser;
use crate::serve::log::Log;
use crate::tui::sgr::Ansi16Writer;
use crate::tui::theme::{Theme, colour_depth, utf8_locale};
use crate::tui::{App, AppError, Ended, Frontend, Input, Options, SaveRoot, drive, view};
use ratatui::Terminal;
use ratatui::backend::{Backend, ClearType, CrosstermBackend, WindowSize};
use ratatui::buffer::Cell;
use ratatui::crossterm::event::KeyEvent;
use ratatui::layout::{Position, Size};
use std::collections::VecDeque;
use std::io::{self, Write};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// Frames waiting for the channel at most: one being sent, one ready.
pub const FRAME_QUEUE: usize = 2;
/// How long a lone ESC waits for the rest of a sequence before it is the Esc key.
const ESC_WAIT: Duration = Duration::from_millis(40);
/// How often a session whose frame was dropped looks whether the client caught up.
const CATCH_UP: Duration = Duration::from_millis(25);
/// The frame interval: window changes redraw at most once in it (a client sending
/// thousands of them costs one redraw per interval, not one each).
pub const FRAME_INTERVAL: Duration = Duration::from_millis(33);
/// Keys a session takes per second, and in one burst: a person types far fewer, holding
/// an arrow key repeats some 30 a second; past them keys are dropped, so that a flood of
/// keys costs no more than a visitor typing fast.
pub const KEY_RATE: f64 = 60.0;
pub const KEY_BURST: f64 = 60.0;

/// What the connection tells the session.
#[derive(Debug)]
pub enum ToSession {
    /// Bytes the visitor typed.
    Bytes(Vec<u8>),
    /// The visitor's window is now this many columns and rows.
    Resize(u16, u16),
    /// The session must end.
    Hangup(EndReason),
}

/// Why a session ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EndReason {
    Quit,
    Idle,
    Disconnected,
    Stopping,
}

impl EndReason {
    pub fn as_str(self) -> &'static str {
        match self {
            EndReason::Quit => "quit",
            EndReason::Idle => "idle",
            EndReason::Disconnected => "disconnected",
            EndReason::Stopping => "server stopping",
        }
    }
}

/// Who is connected.
#[derive(Clone, Debug)]
pub struct Visitor {
    pub user: String,
    /// The key's fingerprint; `None` for a keyless visitor of an `--open` server.
    pub key: Option<String>,
    pub addr: SocketAddr,
    /// The visitor's folder under the saves folder.
    pub folder: String,
}

impl Visitor {
    pub fn describe(&self) -> String {
        format!(
            "{} ({}) from {}",
            self.user,
            self.key.as_deref().unwrap_or("no key"),
            self.addr
        )
    }
}

/// The terminal the client asked for.
#[derive(Clone, Debug)]
pub struct Pty {
    pub term: String,
    pub columns: u16,
    pub rows: u16,
    /// COLORTERM, LANG, LC_ALL and LC_CTYPE as the client sent them.
    pub env: Vec<(String, String)>,
}

impl Pty {
    fn var(&self, name: &str) -> Option<&str> {
        self.env
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    /// The colours and glyphs for this terminal: TERM and COLORTERM decide the colours
    /// (as the local app's [`colour_depth`]); a dumb terminal, or a locale the client sent
    /// that is not UTF-8, gets ASCII. A client that sends no locale gets UTF-8.
    pub fn theme(&self, ascii: bool) -> Theme {
        let term = self.term.as_str();
        let locale = [
            self.var("LC_ALL").map(String::from),
            self.var("LC_CTYPE").map(String::from),
            self.var("LANG").map(String::from),
        ];
        let sent_locale = locale
            .iter()
            .any(|v| v.as_deref().is_some_and(|v| !v.is_empty()));
        Theme {
            depth: colour_depth(Some(term), self.var("COLORTERM"), None),
            ascii: ascii || term == "dumb" || (sent_locale && !utf8_locale(locale)),
        }
    }
}

/// Everything a session thread needs.
pub struct Start {
    pub visitor: Visitor,
    pub pty: Pty,
    pub options: Options,
    /// The saves folder (`saves`); the session's files go in `saves/<folder>/`.
    pub saves: PathBuf,
    pub idle: Duration,
    /// No key for this long and the session is unattended: it slows to the default speed
    /// and stops fast-forwarding.
    pub unattended: Duration,
    /// Bytes of history and replays the session keeps at most (`--max-session-memory`).
    pub max_memory: usize,
    pub input: Receiver<ToSession>,
    pub frames: tokio::sync::mpsc::Sender<Vec<u8>>,
    /// The last words to the client (the goodbye line), sent once the session is over.
    pub end: tokio::sync::oneshot::Sender<Vec<u8>>,
    pub log: Arc<Log>,
    /// Bytes typed and not yet read by the session (the connection drops typing past
    /// [`MAX_TYPED`] rather than queue it).
    pub typed: Arc<AtomicUsize>,
}

/// Bytes of typing a session holds unread at most.
pub const MAX_TYPED: usize = 1 << 16;

/// Runs the session to its end on the calling thread, logs how it ended and sends the
/// goodbye line. A panic in the app ends this session only: it is caught here and logged.
pub fn run(start: Start) {
    let Start {
        visitor,
        pty,
        options,
        saves,
        idle,
        unattended,
        max_memory,
        input,
        frames,
        end,
        log,
        typed,
    } = start;
    let began = Instant::now();
    log.line(&format!(
        "session start {} at {}x{} TERM={} saves {}",
        visitor.describe(),
        pty.columns,
        pty.rows,
        pty.term,
        saves.join(&visitor.folder).display()
    ));
    let folder = saves.join(&visitor.folder);
    let state = Arc::new(SinkState::default());
    let link = Link {
        input,
        frames,
        typed,
        unattended,
        max_memory,
    };
    let (outcome, saved) = guarded(|| session(&pty, options, &folder, idle, link, state.clone()))
        .unwrap_or_else(|panic| (Err(format!("panic: {panic}")), Saved::Nothing));
    let sorry = "sorry: this session failed and was closed; the server goes on".to_string();
    let (why, goodbye) = match outcome {
        Ok(reason) => (
            reason.as_str().to_string(),
            goodbye(reason, idle, &folder, visitor.key.is_some()),
        ),
        Err(e) => (e, sorry),
    };
    log.line(&format!(
        "session end {} after {:.1} s: {why}; {} ({} frames sent, {} dropped; {} keys dropped)",
        visitor.describe(),
        began.elapsed().as_secs_f64(),
        saved.describe(&autosave_in(&folder)),
        state.sent.load(Ordering::SeqCst),
        state.dropped_count.load(Ordering::SeqCst),
        state.keys_dropped.load(Ordering::SeqCst),
    ));
    // leave the alternate screen, show the cursor, then the goodbye on the normal screen
    let mut bytes = b"\x1b[0m\x1b[?25h\x1b[?1049l".to_vec();
    bytes.extend_from_slice(goodbye.as_bytes());
    bytes.extend_from_slice(b"\r\n");
    let _ = end.send(bytes);
    // the app and its session are dropped: what they held goes back to the system
    super::limits::give_back_memory();
}

/// Runs `f`, catching a panic as its message: a panic in one session ends that session
/// only (the server's threads and the other sessions go on).
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|panic| {
        panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into())
    })
}

fn goodbye(reason: EndReason, idle: Duration, folder: &std::path::Path, key: bool) -> String {
    let why = match reason {
        EndReason::Quit | EndReason::Disconnected => "goodbye".to_string(),
        EndReason::Idle => format!(
            "goodbye: no key for {} s, so the session was closed",
            idle.as_secs()
        ),
        EndReason::Stopping => "goodbye: the server is stopping".to_string(),
    };
    if !autosave_in(folder).is_file() {
        return why;
    }
    let again = if key {
        "ssh in again with the same key to go on where you stopped"
    } else {
        "without a key a new visit starts afresh"
    };
    format!(
        "{why}; your session is autosaved in {}/ ({again})",
        folder.display()
    )
}

/// The session's ends of the connection: what the visitor sends, where the frames go, how
/// much typing waits unread, how long without a key makes the session unattended.
struct Link {
    input: Receiver<ToSession>,
    frames: tokio::sync::mpsc::Sender<Vec<u8>>,
    typed: Arc<AtomicUsize>,
    unattended: Duration,
    max_memory: usize,
}

/// Where a session's work is once it ended.
#[derive(Debug, PartialEq, Eq)]
enum Saved {
    /// Everything the visitor did is in the autosave (written at the end, or before it
    /// with nothing new since).
    All,
    /// The visitor did nothing that needed saving.
    Nothing,
    /// Work was not saved: why (the app's message).
    Lost(String),
}

impl Saved {
    /// What a session's work became, from the app at its end: an app with nothing
    /// unsaved has all of it in its autosave (or never did anything).
    fn of(app: &App, autosave: &std::path::Path) -> Saved {
        match (app.changed, autosave.is_file()) {
            (false, true) => Saved::All,
            (false, false) => Saved::Nothing,
            (true, _) => Saved::Lost(app.message.clone()),
        }
    }

    fn describe(&self, autosave: &std::path::Path) -> String {
        match self {
            Saved::All => format!("autosaved in {}", autosave.display()),
            Saved::Nothing => "nothing to autosave".into(),
            Saved::Lost(why) => format!("NOT autosaved: {why}"),
        }
    }
}

/// The app of a session: resumed from the visitor's autosave when there is one. However
/// its loop ends (a quit, a hang-up, an error drawing, a panic), the visitor's work is
/// autosaved before this returns: the loop does it at a quit or hang-up, and after an
/// error or a panic the app is hung up here.
fn session(
    pty: &Pty,
    options: Options,
    folder: &std::path::Path,
    idle: Duration,
    link: Link,
    state: Arc<SinkState>,
) -> (Result<EndReason, String>, Saved) {
    let Link {
        input,
        frames,
        typed,
        unattended,
        max_memory,
    } = link;
    let ascii = options.ascii;
    let autosave = autosave_in(folder);
    let mut app = if autosave.is_file() {
        match crate::save::load(&autosave) {
            Ok(s) => App::resume(s, ascii, Some(autosave.clone())),
            Err(e) => {
                let mut app = App::new(options);
                app.message = format!("cannot resume your autosave: {e}");
                app
            }
        }
    } else {
        App::new(options)
    };
    app.session.set_max_memory(max_memory);
    app.theme = pty.theme(ascii);
    let mut sink = FrameSink {
        buf: Vec::with_capacity(1 << 16),
        frames: frames.clone(),
        state: state.clone(),
    };
    // the alternate screen, no cursor: sent with the first frame
    sink.buf.extend_from_slice(b"\x1b[?1049h\x1b[?25l\x1b[2J");
    let backend = SshBackend {
        inner: CrosstermBackend::new(Ansi16Writer::new(sink)),
        size: Size::new(pty.columns.max(1), pty.rows.max(1)),
    };
    let terminal = match Terminal::new(backend) {
        Ok(terminal) => terminal,
        Err(e) => {
            return (
                Err(format!("error: {}", AppError::Setup(e))),
                Saved::Nothing,
            );
        }
    };
    let mut front = SshFront {
        terminal,
        input,
        keys: KeyParser::new(),
        waiting_since: None,
        queued: VecDeque::new(),
        idle,
        unattended,
        last_key: Instant::now(),
        state,
        frames,
        ended: None,
        typed,
        resized_at: None,
        resize_due: None,
        keys_left: KEY_BURST,
        keys_at: Instant::now(),
    };
    let saves = SaveRoot::folder(folder.to_path_buf());
    let ended = match guarded(|| drive(&mut app, &mut front, &saves)) {
        Ok(Ok(Ended::Quit)) => Ok(EndReason::Quit),
        Ok(Ok(Ended::Hangup)) => Ok(front.ended.unwrap_or(EndReason::Disconnected)),
        Ok(Err(e)) => Err(format!("error: {e}")),
        Err(panic) => Err(format!("panic: {panic}")),
    };
    if ended.is_err() && guarded(|| crate::tui::hang_up(&mut app, &saves)).is_err() {
        return (ended, Saved::Lost("the autosave panicked too".into()));
    }
    (ended, Saved::of(&app, &autosave))
}

/// What the sink and the front end share about the frames.
#[derive(Default)]
struct SinkState {
    /// A frame was dropped since the last full redraw.
    dropped: AtomicBool,
    /// Flushes are held (the clear before a full redraw goes out with the frame).
    hold: AtomicBool,
    /// The client is gone (the frames' channel closed): the session hangs up, its frames
    /// go nowhere.
    gone: AtomicBool,
    /// Frames queued for the client, and frames dropped.
    sent: AtomicU64,
    dropped_count: AtomicU64,
    /// Keys dropped past [`KEY_RATE`].
    keys_dropped: AtomicU64,
}

/// Collects a frame's bytes and hands the whole frame to the queue on flush, or drops it
/// when the queue is full. A client gone is no error here: the frame is let go and the
/// front end hangs up at its next look, so that the loop ends through its hang-up (and
/// autosaves) rather than through an error drawing.
struct FrameSink {
    buf: Vec<u8>,
    frames: tokio::sync::mpsc::Sender<Vec<u8>>,
    state: Arc<SinkState>,
}

impl Write for FrameSink {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.buf.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        if self.buf.is_empty() || self.state.hold.load(Ordering::SeqCst) {
            return Ok(());
        }
        let room = self.buf.len();
        let frame = std::mem::replace(&mut self.buf, Vec::with_capacity(room));
        match self.frames.try_send(frame) {
            Ok(()) => {
                self.state.sent.fetch_add(1, Ordering::SeqCst);
                Ok(())
            }
            Err(tokio::sync::mpsc::error::TrySendError::Full(mut frame)) => {
                // the dropped frame's room holds the next one
                frame.clear();
                self.buf = frame;
                self.state.dropped.store(true, Ordering::SeqCst);
                self.state.dropped_count.fetch_add(1, Ordering::SeqCst);
                Ok(())
            }
            Err(tokio::sync::mpsc::error::TrySendError::Closed(mut frame)) => {
                frame.clear();
                self.buf = frame;
                self.state.gone.store(true, Ordering::SeqCst);
                Ok(())
            }
        }
    }
}

/// crossterm's backend with the client's size: the server's own terminal (if it has one)
/// is never asked.
struct SshBackend {
    inner: CrosstermBackend<Ansi16Writer<FrameSink>>,
    size: Size,
}

impl Backend for SshBackend {
    type Error = io::Error;

    fn draw<'a, I>(&mut self, content: I) -> io::Result<()>
    where
        I: Iterator<Item = (u16, u16, &'a Cell)>,
    {
        self.inner.draw(content)
    }

    fn hide_cursor(&mut self) -> io::Result<()> {
        self.inner.hide_cursor()
    }

    fn show_cursor(&mut self) -> io::Result<()> {
        self.inner.show_cursor()
    }

    fn get_cursor_position(&mut self) -> io::Result<Position> {
        Ok(Position::ORIGIN)
    }

    fn set_cursor_position<P: Into<Position>>(&mut self, position: P) -> io::Result<()> {
        self.inner.set_cursor_position(position)
    }

    fn clear(&mut self) -> io::Result<()> {
        self.inner.clear()
    }

    fn clear_region(&mut self, clear_type: ClearType) -> io::Result<()> {
        self.inner.clear_region(clear_type)
    }

    fn size(&self) -> io::Result<Size> {
        Ok(self.size)
    }

    fn window_size(&mut self) -> io::Result<WindowSize> {
        Ok(WindowSize {
            columns_rows: self.size,
            pixels: Size::default(),
        })
    }

    fn flush(&mut self) -> io::Result<()> {
        Backend::flush(&mut self.inner)
    }
}

/// The SSH channel as the loop's front end.
struct SshFront {
    terminal: Terminal<SshBackend>,
    input: Receiver<ToSession>,
    keys: KeyParser,
    /// Since when an unfinished sequence waits.
    waiting_since: Option<Instant>,
    queued: VecDeque<KeyEvent>,
    idle: Duration,
    unattended: Duration,
    last_key: Instant,
    state: Arc<SinkState>,
    frames: tokio::sync::mpsc::Sender<Vec<u8>>,
    ended: Option<EndReason>,
    typed: Arc<AtomicUsize>,
    /// When a window change last redrew, and when the next one is due (changes that came
    /// within the frame interval wait for it, one redraw for all).
    resized_at: Option<Instant>,
    resize_due: Option<Instant>,
    /// Keys the bucket holds (refilled at [`KEY_RATE`] up to [`KEY_BURST`]), and when it
    /// was last refilled.
    keys_left: f64,
    keys_at: Instant,
}

impl SshFront {
    fn take_keys(&mut self, keys: Vec<KeyEvent>) -> Option<Input> {
        let now = Instant::now();
        let refill = now.duration_since(self.keys_at).as_secs_f64() * KEY_RATE;
        self.keys_left = (self.keys_left + refill).min(KEY_BURST);
        self.keys_at = now;
        let taken = (self.keys_left as usize).min(keys.len());
        self.keys_left -= taken as f64;
        let dropped = keys.len() - taken;
        if dropped > 0 {
            self.state
                .keys_dropped
                .fetch_add(dropped as u64, Ordering::SeqCst);
        }
        self.queued.extend(keys.into_iter().take(taken));
        self.waiting_since = match (self.keys.waiting(), self.waiting_since) {
            (false, _) => None,
            (true, None) => Some(Instant::now()),
            (true, since) => since,
        };
        self.queued.pop_front().map(Input::Key)
    }

    fn hang_up(&mut self, reason: EndReason) -> Option<Input> {
        self.ended = Some(reason);
        Some(Input::Hangup)
    }

    /// A window change: the new size, and a redraw now unless one was made in the frame
    /// interval (then at its end, for every change until then).
    fn resized(&mut self, columns: u16, rows: u16) -> Option<Input> {
        self.terminal.backend_mut().size = Size::new(columns.max(1), rows.max(1));
        let now = Instant::now();
        match self.resized_at {
            Some(at) if now < at + FRAME_INTERVAL => {
                self.resize_due.get_or_insert(at + FRAME_INTERVAL);
                None
            }
            _ => {
                self.resized_at = Some(now);
                Some(Input::Redraw)
            }
        }
    }

    /// An unattended session (no key for [`Link::unattended`]) is brought back to what a
    /// visitor who walked away should cost: its fast-forward stopped and its speed down to
    /// the default, one key of the app's own at a time (`f`, then `-`), as the visitor
    /// would press them.
    fn calm(&mut self, app: &App) {
        use crate::tui::app::{DEFAULT_SPEED, Mode};
        if self.last_key.elapsed() < self.unattended
            || !self.queued.is_empty()
            || app.overlay.is_some()
        {
            return;
        }
        let automatic = app.mode() == Mode::Teach && app.automatic_teacher();
        let key = match app.mode() {
            Mode::Watch if app.fast_forward.is_some() => 'f',
            Mode::Watch if app.speed > DEFAULT_SPEED => '-',
            Mode::Teach if automatic && app.speed > DEFAULT_SPEED => '-',
            _ => return,
        };
        self.queued
            .push_back(KeyEvent::from(ratatui::crossterm::event::KeyCode::Char(
                key,
            )));
    }
}

impl Frontend for SshFront {
    fn draw(&mut self, app: &App) -> Result<(), AppError> {
        if self.state.gone.load(Ordering::SeqCst) {
            return Ok(());
        }
        self.calm(app);
        if self.state.dropped.load(Ordering::SeqCst) {
            if self.frames.capacity() == 0 {
                // still no room: this frame would be dropped too
                return Ok(());
            }
            // the client caught up: the whole screen again, in one piece
            self.state.dropped.store(false, Ordering::SeqCst);
            self.state.hold.store(true, Ordering::SeqCst);
            let cleared = self.terminal.clear();
            self.state.hold.store(false, Ordering::SeqCst);
            cleared.map_err(AppError::Draw)?;
        }
        self.terminal
            .draw(|f| view::draw(f, app))
            .map(|_| ())
            .map_err(AppError::Draw)
    }

    fn next(&mut self, wait: Duration) -> Result<Option<Input>, AppError> {
        if self.state.gone.load(Ordering::SeqCst) {
            return Ok(self.hang_up(EndReason::Disconnected));
        }
        if let Some(k) = self.queued.pop_front() {
            return Ok(Some(Input::Key(k)));
        }
        let now = Instant::now();
        let idle_at = self.last_key + self.idle;
        if now >= idle_at {
            return Ok(self.hang_up(EndReason::Idle));
        }
        let mut wait = wait.min(idle_at - now);
        if let Some(since) = self.waiting_since {
            let flush_at = since + ESC_WAIT;
            if now >= flush_at {
                let keys = self.keys.flush();
                return Ok(self.take_keys(keys));
            }
            wait = wait.min(flush_at - now);
        }
        if self.state.dropped.load(Ordering::SeqCst) {
            if self.frames.capacity() > 0 {
                return Ok(Some(Input::Redraw));
            }
            wait = wait.min(CATCH_UP);
        }
        if let Some(due) = self.resize_due {
            if now >= due {
                self.resize_due = None;
                self.resized_at = Some(now);
                return Ok(Some(Input::Redraw));
            }
            wait = wait.min(due - now);
        }
        match self.input.recv_timeout(wait) {
            Ok(ToSession::Bytes(bytes)) => {
                self.typed.fetch_sub(bytes.len(), Ordering::SeqCst);
                self.last_key = Instant::now();
                let keys = self.keys.feed(&bytes);
                Ok(self.take_keys(keys))
            }
            // the next draw sees the new size, clears and draws the whole screen
            Ok(ToSession::Resize(columns, rows)) => Ok(self.resized(columns, rows)),
            Ok(ToSession::Hangup(reason)) => Ok(self.hang_up(reason)),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => Ok(self.hang_up(EndReason::Disconnected)),
        }
    }
}

/// The visitor's autosave: the app's own (`save::AUTOSAVE`) in their folder.
fn autosave_in(folder: &std::path::Path) -> std::path::PathBuf {
    crate::tui::SaveRoot::folder(folder.to_path_buf())
        .map(std::path::Path::new(crate::save::AUTOSAVE))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pty(term: &str, env: &[(&str, &str)]) -> Pty {
        Pty {
            term: term.into(),
            columns: 80,
            rows: 24,
            env: env
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        }
    }

    #[test]
    fn serve_theme_follows_the_clients_terminal() {
        use crate::tui::theme::Depth;
        let t = pty("xterm-256color", &[]).theme(false);
        assert_eq!((t.depth, t.ascii), (Depth::Indexed256, false));
        let t = pty("xterm", &[("COLORTERM", "truecolor")]).theme(false);
        assert_eq!(t.depth, Depth::TrueColour);
        assert_eq!(pty("xterm-16color", &[]).theme(false).depth, Depth::Ansi16);
        let t = pty("dumb", &[]).theme(false);
        assert_eq!((t.depth, t.ascii), (Depth::Mono, true));
        assert!(pty("xterm", &[("LANG", "C")]).theme(false).ascii);
        assert!(!pty("xterm", &[("LANG", "en_GB.UTF-8")]).theme(false).ascii);
    }

    #[test]
    fn serve_a_panic_is_caught_as_its_message() {
        assert_eq!(guarded(|| 7), Ok(7));
        let n = 3;
        assert_eq!(
            guarded(|| -> u32 { panic!("session {n} broke") }),
            Err("session 3 broke".to_string())
        );
        assert_eq!(
            guarded(|| -> u32 { panic!("static") }),
            Err("static".into())
        );
    }

    #[test]
    fn serve_frames_are_dropped_when_the_queue_is_full() {
        let (tx, mut rx) = tokio::sync::mpsc::channel(FRAME_QUEUE);
        let state = Arc::new(SinkState::default());
        let mut sink = FrameSink {
            buf: Vec::new(),
            frames: tx,
            state: state.clone(),
        };
        for i in 0..5 {
            write!(sink, "frame {i}").unwrap();
            sink.flush().unwrap();
        }
        assert!(state.dropped.load(Ordering::SeqCst));
        assert_eq!(rx.try_recv().unwrap(), b"frame 0");
        assert_eq!(rx.try_recv().unwrap(), b"frame 1");
        assert!(rx.try_recv().is_err(), "only {FRAME_QUEUE} frames are held");
        drop(rx);
        write!(sink, "late").unwrap();
        sink.flush().unwrap();
        assert!(
            state.gone.load(Ordering::SeqCst),
            "a closed channel is a client gone"
        );
        assert!(sink.buf.is_empty());
    }
}
