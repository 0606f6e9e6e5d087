//! One visitor's session: the app on a thread of its own, driven by the same loop as the
//! local app ([`crate::tui::drive`]), its keys parsed from the bytes of the SSH channel,
//! its frames written through crossterm's backend into a bounded queue towards the
//! channel. A frame the queue has no room for is dropped, never queued: the next frame
//! that fits is drawn in full, so a slow client sees a later screen whole and never holds
//! up the server or another visitor (`serve::frames`).

use crate::serve::audience::{OnStage, Stage};
use crate::serve::frames::{SinkState, SshBackend};
use crate::serve::keys::InputParser;
use crate::serve::log::Log;
use crate::serve::share::{Share, thread_cpu_time};
use crate::tui::theme::{Theme, colour_depth, utf8_locale};
use crate::tui::{App, AppError, Ended, Frontend, Input, Options, SaveRoot, drive, view};
use ratatui::Terminal;
use ratatui::crossterm::event::{Event, KeyEvent};
use ratatui::layout::Size;
use std::collections::VecDeque;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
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
/// The longest a session is held back at once for its address's CPU share (more debt is
/// held at the next look), so that a held session still answers within a second.
const MAX_HOLD: Duration = Duration::from_secs(1);
/// How often a held session looks whether its client is gone.
const HOLD_SLICE: Duration = Duration::from_millis(50);

/// What the connection tells the session.
#[derive(Debug)]
pub enum ToSession {
    /// Bytes the visitor typed.
    Bytes(Vec<u8>),
    /// The visitor's window is now this many columns and rows.
    Resize(u16, u16),
    /// The session must end.
    Hangup(EndReason),
    /// Draw again (a watcher needs a picture of the presenter's screen).
    Redraw,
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
    /// The session's part of its address's CPU share.
    pub share: Share,
    /// With `--present`: the stage this session presents on when no one else does.
    pub present: Option<Presenting>,
}

/// A session that may present: the stage, its connection's number, and its own input
/// (woken to draw when a watcher needs a picture).
pub struct Presenting {
    pub stage: Arc<Stage>,
    pub id: u64,
    pub wake: std::sync::mpsc::Sender<ToSession>,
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
        share,
        present,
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
        share,
        max_memory,
    };
    let on_stage = present.and_then(|p| p.stage.present(p.id, &visitor.user, p.wake));
    if on_stage.is_some() {
        log.line(&format!("{} presents", visitor.describe()));
    }
    let (outcome, saved) =
        guarded(|| session(&pty, options, &folder, idle, link, state.clone(), on_stage))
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
        "session end {} after {:.1} s: {why}; {} ({} frames sent, {} dropped; {} keys dropped; \
         cpu {:.2} s, held back {:.2} s)",
        visitor.describe(),
        began.elapsed().as_secs_f64(),
        saved.describe(&autosave_in(&folder)),
        state.sent.load(Ordering::SeqCst),
        state.dropped_count.load(Ordering::SeqCst),
        state.keys_dropped.load(Ordering::SeqCst),
        thread_cpu_time().as_secs_f64(),
        state.held_us.load(Ordering::SeqCst) as f64 / 1e6,
    ));
    // stop the mouse reports, leave the alternate screen, show the cursor, then the goodbye
    // on the normal screen
    let mut bytes = crate::tui::mouse::DISABLE.as_bytes().to_vec();
    bytes.extend_from_slice(b"\x1b[0m\x1b[?25h\x1b[?1049l");
    bytes.extend_from_slice(goodbye.as_bytes());
    bytes.extend_from_slice(b"\r\n");
    let _ = end.send(bytes);
    // the app and its session are dropped: what they held goes back to the system
    super::memory::give_back();
    super::memory::ended();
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
    share: Share,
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
    on_stage: Option<OnStage>,
) -> (Result<EndReason, String>, Saved) {
    let Link {
        input,
        frames,
        typed,
        unattended,
        share,
        max_memory,
    } = link;
    let ascii = options.ascii;
    let mouse = options.mouse;
    let ask_budget = options.ask_budget;
    let autosave = autosave_in(folder);
    let mut app = if autosave.is_file() {
        match crate::save::load(&autosave) {
            Ok(mut s) => {
                // the budget is the server's setting, as `tui --load` takes its flag
                s.set_ask_budget(ask_budget);
                App::resume(s, ascii, Some(autosave.clone()))
            }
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
    app.session.set_max_q_memory(max_memory);
    app.theme = pty.theme(ascii);
    let mut backend = SshBackend::new(frames.clone(), state.clone(), pty.columns, pty.rows);
    let greeted = if mouse {
        backend.greet(crate::tui::mouse::ENABLE)
    } else {
        Ok(())
    };
    let terminal = match greeted.and_then(|()| Terminal::new(backend)) {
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
        keys: InputParser::new(),
        waiting_since: None,
        queued: VecDeque::new(),
        mouse,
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
        share,
        cpu_seen: thread_cpu_time(),
        on_stage,
        publish_due: None,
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

/// The SSH channel as the loop's front end.
struct SshFront {
    terminal: Terminal<SshBackend>,
    input: Receiver<ToSession>,
    keys: InputParser,
    /// Since when an unfinished sequence waits.
    waiting_since: Option<Instant>,
    /// Keys and clicks read, waiting for the loop.
    queued: VecDeque<Input>,
    /// Whether the visitor's terminal was asked for mouse reports (without, a report that
    /// comes anyway is read as nothing).
    mouse: bool,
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
    share: Share,
    /// The thread's CPU time when the session last rested: what it used since is paid
    /// from its address's share at the next look for input.
    cpu_seen: Duration,
    /// The stage, while this session presents; and when the watchers' pictures that had
    /// to wait are due.
    on_stage: Option<OnStage>,
    publish_due: Option<Instant>,
}

impl SshFront {
    /// Takes what the parser read, up to what the key bucket holds (a click costs a key):
    /// the keys, and the clicks and turns of the wheel the app reads.
    fn take_keys(&mut self, events: Vec<Event>) -> Option<Input> {
        let size = self.terminal.backend().size;
        let screen = ratatui::layout::Rect::new(0, 0, size.width, size.height);
        let keys: Vec<Input> = events
            .into_iter()
            .filter_map(|e| match e {
                Event::Key(k) => Some(Input::Key(k)),
                Event::Mouse(m) if self.mouse && crate::tui::mouse::wanted(&m) => {
                    Some(Input::Mouse(m, screen))
                }
                _ => None,
            })
            .collect();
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
        self.queued.pop_front()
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
        self.queued.push_back(Input::Key(KeyEvent::from(
            ratatui::crossterm::event::KeyCode::Char(key),
        )));
    }
}

impl Frontend for SshFront {
    fn draw(&mut self, app: &App) -> Result<(), AppError> {
        if self.state.gone.load(Ordering::SeqCst) {
            return Ok(());
        }
        // the watchers' pictures first: a presenter whose own client reads slowly holds
        // up no watcher
        if let Some(on) = &self.on_stage {
            self.publish_due = on.publish(app, Instant::now());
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
        let watchers = self.on_stage.as_ref().map(OnStage::watchers);
        self.terminal
            .draw(|f| {
                view::draw(f, app);
                if let Some(n) = watchers {
                    view::tag_watchers(f, n);
                }
            })
            .map(|_| ())
            .map_err(AppError::Draw)
    }

    /// Pays the work done since the last look from the address's CPU share, holds back
    /// while the share is in debt, then looks for input.
    fn next(&mut self, wait: Duration) -> Result<Option<Input>, AppError> {
        let cpu = thread_cpu_time();
        let hold = self
            .share
            .pay(cpu.saturating_sub(self.cpu_seen), Instant::now())
            .min(MAX_HOLD);
        if !hold.is_zero() {
            self.hold_back(hold);
        }
        let input = self.look(wait);
        self.share.rest(Instant::now());
        self.cpu_seen = thread_cpu_time();
        input
    }
}

impl SshFront {
    /// Waits `hold` (in slices, so that a client gone is seen), reading nothing: keys wait
    /// in the channel, and the ticks that fall due meanwhile make one tick, not many.
    fn hold_back(&mut self, hold: Duration) {
        let start = Instant::now();
        let until = start + hold;
        while !self.state.gone.load(Ordering::SeqCst) {
            let now = Instant::now();
            if now >= until {
                break;
            }
            std::thread::sleep((until - now).min(HOLD_SLICE));
        }
        self.state
            .held_us
            .fetch_add(start.elapsed().as_micros() as u64, Ordering::SeqCst);
    }

    fn look(&mut self, wait: Duration) -> Result<Option<Input>, AppError> {
        if self.state.gone.load(Ordering::SeqCst) {
            return Ok(self.hang_up(EndReason::Disconnected));
        }
        if let Some(input) = self.queued.pop_front() {
            return Ok(Some(input));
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
        if let Some(due) = self.publish_due {
            if now >= due {
                self.publish_due = None;
                return Ok(Some(Input::Redraw));
            }
            wait = wait.min(due - now);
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
            Ok(ToSession::Redraw) => Ok(Some(Input::Redraw)),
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
}
