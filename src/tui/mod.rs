//! The terminal app (ratatui + crossterm): app state ([`app`]), what a key means
//! ([`keys`]), the update from events to state ([`update`](mod@update), with the save-name
//! prompt in [`save_prompt`]), view functions that only draw ([`view`]), terminal handling
//! ([`terminal`], with [`sgr`] writing the 16 named colours as the classic codes) and the
//! event loop ([`run`]).

pub mod app;
pub mod geometry;
pub mod keys;
pub mod mouse;
pub mod save_prompt;
pub mod sgr;
pub mod terminal;
pub mod theme;
pub mod update;
pub mod view;

/// A trained app for the app's unit tests (shared with the integration tests and the
/// benchmark, which include the same file).
#[cfg(test)]
#[path = "../../tests/common/train.rs"]
mod train;

pub use app::{App, Options};

use crate::save::autosaves;

use ratatui::crossterm::event::{
    self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers, MouseEvent,
};
use ratatui::layout::Rect;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use update::{Effect, Msg, update};

/// Why the app could not run or had to stop.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error("the app needs a terminal, and stdout is not one (headless runs: sorter run)")]
    NotATerminal,
    #[error("cannot set up the terminal: {0}")]
    Setup(std::io::Error),
    #[error("cannot draw: {0}")]
    Draw(std::io::Error),
    #[error("cannot read the terminal: {0}")]
    Read(std::io::Error),
    #[error(transparent)]
    Load(#[from] crate::save::SaveError),
    #[error(transparent)]
    NotASession(#[from] crate::save::autosaves::NotASession),
    #[error("{}: cannot list the saves: {error}", folder.display())]
    ListSaves {
        folder: std::path::PathBuf,
        error: std::io::Error,
    },
}

/// How long the loop blocks waiting for a key when nothing animates. Waking up this
/// rarely costs nothing measurable.
const IDLE_WAIT: Duration = Duration::from_secs(5);
/// How long at most a worker's answer waits to be shown: one frame at 30 frames a second.
const FRAME: Duration = Duration::from_millis(33);

/// What a front end hands the loop: a key, a reason to draw again (the terminal was
/// resized, or a dropped frame must be made good), or the end of the session from outside
/// (the connection went, the server stops, the visitor was idle too long).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Input {
    Key(KeyEvent),
    /// A click or a turn of the wheel, on a screen of this area.
    Mouse(MouseEvent, Rect),
    Redraw,
    Hangup,
}

/// Where the app is shown and its keys come from: the local terminal ([`run`]) or an SSH
/// channel (`sorter serve`). The loop ([`drive`]) is the same for both.
pub trait Frontend {
    /// Draws the app's frame.
    fn draw(&mut self, app: &App) -> Result<(), AppError>;
    /// Waits up to `wait` for an input; `None` when there was none.
    fn next(&mut self, wait: Duration) -> Result<Option<Input>, AppError>;
}

/// How a session ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// The user quit.
    Quit,
    /// The front end hung up; the app was told Ctrl-C first, so that it autosaved.
    Hangup,
}

/// Where a session's files go: `saves/` for the local app; a folder of its own for each
/// visitor of `sorter serve`, so that a save the app names `saves/NAME.toml` lands in that
/// folder instead.
#[derive(Clone, Debug, Default)]
pub struct SaveRoot(Option<std::path::PathBuf>);

impl SaveRoot {
    /// The saves in `saves/`, as the app names them.
    pub fn local() -> SaveRoot {
        SaveRoot(None)
    }

    /// The saves in `folder` in place of `saves/`.
    pub fn folder(folder: std::path::PathBuf) -> SaveRoot {
        SaveRoot(Some(folder))
    }

    /// The path `path` (as the app names it) stands for; a path outside `saves/` maps
    /// into the folder by its file name, so that nothing lands outside it.
    pub fn map(&self, path: &std::path::Path) -> std::path::PathBuf {
        let Some(root) = &self.0 else {
            return path.to_path_buf();
        };
        if path.starts_with(root) {
            return path.to_path_buf();
        }
        let name = path.file_name().unwrap_or_else(|| "session.toml".as_ref());
        root.join(name)
    }
}

/// Watchers of the local app's screen (`sorter tui --share`): told of every frame drawn,
/// so that they see what the person at the keyboard sees.
pub trait Audience {
    /// Draws the app for the watchers; when their pictures had to wait, when they are due
    /// (the app draws again then).
    fn publish(&mut self, app: &App, now: Instant) -> Option<Instant>;
    /// Watchers now, for the title line.
    fn watchers(&self) -> usize;
    /// Whether a watcher came since the last look and waits for a first picture.
    fn wants_picture(&mut self) -> bool;
    /// The line the app starts with: where to watch from.
    fn describe(&self) -> String;
}

/// How often the app looks for a watcher who came, while it shares its screen.
const AUDIENCE_LOOK: Duration = Duration::from_millis(100);

/// Runs the app until the user quits; the terminal is restored on every way out. Returns
/// the line to print once the terminal is back: where the session is saved and the command
/// that resumes it. With an `audience`, its watchers see every frame.
pub fn run(options: Options, audience: Option<Box<dyn Audience>>) -> Result<String, AppError> {
    use std::io::IsTerminal;
    // a file that is not a session is named as such, with or without a terminal
    if let Some(path) = options.load.as_deref().filter(|p| !p.is_dir()) {
        autosaves::summary(path)?;
    }
    if !std::io::stdout().is_terminal() {
        return Err(AppError::NotATerminal);
    }
    let autosaves = std::path::Path::new(autosaves::DIR);
    let mouse = options.mouse;
    let mut app = start(options, autosaves, std::time::SystemTime::now())?;
    let reserved = app.autosave.clone();
    if let Some(a) = &audience {
        app.message = a.describe();
    }
    let ended = (|| {
        let (tty, _guard) = terminal::setup(mouse).map_err(AppError::Setup)?;
        let mut local = Local {
            tty,
            audience,
            publish_due: None,
        };
        drive(&mut app, &mut local, &SaveRoot::local())
    })();
    autosaves::release(&reserved);
    ended?;
    // the newest KEEP sessions stay; a pruning that fails leaves files, nothing worse
    let _ = autosaves::prune(autosaves, autosaves::KEEP);
    Ok(farewell(&app))
}

/// The line after quitting: where the session is saved and the exact command that resumes
/// it, or why it could not be saved, or that nothing needed saving.
pub fn farewell(app: &App) -> String {
    let resume = |path: &std::path::Path| {
        let shown = shell_word(&path.display().to_string());
        format!(
            "sorter: the session is saved in {shown}; resume it with: sorter tui --load {shown}"
        )
    };
    match (&app.autosaved, &app.save_path) {
        (Some(Ok(())), _) => resume(&app.autosave),
        (Some(Err(e)), _) => format!(
            "sorter: the session could not be autosaved to {}: {e}",
            app.autosave.display()
        ),
        (None, Some(path)) => resume(path),
        (None, None) => "sorter: nothing was done, so nothing was saved".into(),
    }
}

/// `word` as one word of a shell command: as it is when it holds only characters the shell
/// leaves alone, else in single quotes.
fn shell_word(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "/._-+:=@".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// The local terminal as a front end.
struct Local {
    tty: terminal::Tty,
    audience: Option<Box<dyn Audience>>,
    /// When the watchers' pictures that had to wait are due.
    publish_due: Option<Instant>,
}

impl Frontend for Local {
    fn draw(&mut self, app: &App) -> Result<(), AppError> {
        let watchers = self.audience.as_mut().map(|a| {
            self.publish_due = a.publish(app, Instant::now());
            a.watchers()
        });
        self.tty
            .draw(|f| {
                view::draw(f, app);
                if let Some(n) = watchers {
                    view::tag_watchers(f, n);
                }
            })
            .map(|_| ())
            .map_err(AppError::Draw)
    }

    fn next(&mut self, wait: Duration) -> Result<Option<Input>, AppError> {
        let wait = match &mut self.audience {
            Some(a) => {
                let now = Instant::now();
                if a.wants_picture() || self.publish_due.is_some_and(|due| now >= due) {
                    self.publish_due = None;
                    return Ok(Some(Input::Redraw));
                }
                let due = self.publish_due.map_or(wait, |d| d - now);
                wait.min(due).min(AUDIENCE_LOOK)
            }
            None => wait,
        };
        if !event::poll(wait).map_err(AppError::Read)? {
            return Ok(None);
        }
        Ok(match event::read().map_err(AppError::Read)? {
            Event::Key(k) if k.kind != KeyEventKind::Release => Some(Input::Key(k)),
            Event::Mouse(m) if mouse::wanted(&m) => {
                let size = self.tty.size().map_err(AppError::Read)?;
                Some(Input::Mouse(m, Rect::new(0, 0, size.width, size.height)))
            }
            Event::Resize(..) => Some(Input::Redraw),
            _ => None,
        })
    }
}

/// The event loop, shared by the local app and every `sorter serve` session: draws when
/// something changed, schedules the animation's ticks, feeds keys, ticks and the workers'
/// answers to [`update()`], and does the effects it asks for (saves under `saves`).
pub fn drive(
    app: &mut App,
    front: &mut impl Frontend,
    saves: &SaveRoot,
) -> Result<Ended, AppError> {
    let (tx, rx) = mpsc::channel::<Msg>();
    let mut dirty = true;
    let mut next_tick: Option<Instant> = None;
    loop {
        if dirty {
            front.draw(app)?;
            dirty = false;
        }
        if app.quit {
            return Ok(Ended::Quit);
        }
        let now = Instant::now();
        let wait = match (app.tick_interval(), next_tick) {
            (None, _) => {
                next_tick = None;
                IDLE_WAIT
            }
            (Some(every), None) => {
                next_tick = Some(now + every);
                every
            }
            (Some(_), Some(at)) => at.saturating_duration_since(now),
        };
        // a worker's answer can come at any moment: look for it every frame
        let wait = if app.learning.is_some() {
            wait.min(FRAME)
        } else {
            wait
        };
        let mut msgs = Vec::new();
        match front.next(wait)? {
            Some(Input::Key(k)) => msgs.push(Msg::Key(k)),
            Some(Input::Mouse(m, screen)) => msgs.push(Msg::Mouse(m, screen)),
            Some(Input::Redraw) => dirty = true,
            Some(Input::Hangup) => {
                hang_up(app, saves);
                return Ok(Ended::Hangup);
            }
            None => {}
        }
        if let Some(at) = next_tick
            && Instant::now() >= at
        {
            msgs.push(Msg::Tick);
            next_tick = app
                .tick_interval()
                .map(|every| at.max(Instant::now() - every) + every);
        }
        // a save or load answers at once: its answer is applied before the next draw, not
        // after the next key
        msgs.extend(rx.try_iter());
        while !msgs.is_empty() {
            for msg in std::mem::take(&mut msgs) {
                dirty = true;
                for effect in update(app, msg) {
                    spawn(effect, &tx, saves);
                }
            }
            msgs.extend(rx.try_iter());
        }
    }
}

/// Ends the app from outside: Ctrl-C, which quits whatever is open, and the autosave it
/// asks for, written before this returns. The loop calls it at a hang-up; `sorter serve`
/// also calls it when a session's loop failed or panicked, so that the visitor's work is
/// saved however the session ends.
pub fn hang_up(app: &mut App, saves: &SaveRoot) {
    let (tx, _answers) = mpsc::channel();
    let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
    for effect in update(app, Msg::Key(ctrl_c)) {
        spawn(effect, &tx, saves);
    }
}

/// The app `options` ask for: a new session (offering the most recent earlier autosave in
/// `autosaves` on its first screen), a loaded one, or a new one with the list of the saves
/// in a folder open. A new session autosaves to a file of its own there, named by `now`.
/// Read before the terminal is taken, so that a bad file is reported as plain text.
pub fn start(
    options: Options,
    autosaves: &std::path::Path,
    now: std::time::SystemTime,
) -> Result<App, AppError> {
    let Some(path) = options.load.clone() else {
        let earlier = autosaves::latest(autosaves);
        let mut app = App::new(options);
        app.autosave = autosaves::reserve(autosaves, now);
        if let Some(save) = earlier {
            app.overlay = Some(app::Overlay::Offer { save, at: now });
        }
        return Ok(app);
    };
    if !path.is_dir() {
        autosaves::summary(&path)?;
        let mut session = crate::save::load(&path)?;
        session.set_ask_budget(options.ask_budget);
        let mut app = App::resume(session, options.ascii, Some(path));
        app.autosave = autosaves::reserve(autosaves, now);
        app.autosave_in_loaded();
        return Ok(app);
    }
    let saves = autosaves::listing(&path).map_err(|error| AppError::ListSaves {
        folder: path.clone(),
        error,
    })?;
    let mut app = App::new(options);
    app.autosave = autosaves::reserve(autosaves, now);
    app.overlay = Some(app::Overlay::Pick {
        saves,
        selected: 0,
        at: now,
    });
    Ok(app)
}

/// Starts the work an update asked for.
fn spawn(effect: Effect, tx: &mpsc::Sender<Msg>, saves: &SaveRoot) {
    match effect {
        Effect::Learn(job) => {
            let tx = tx.clone();
            std::thread::spawn(move || {
                let progress_tx = tx.clone();
                let mut progress = |stage: &str, fraction: f64| {
                    let _ = progress_tx.send(Msg::Progress(stage.to_string(), fraction));
                };
                let result = job.run(&mut progress);
                let _ = tx.send(Msg::Learned(Box::new(result)));
            });
        }
        // a save or load is quick (milliseconds for a long session): done here, in order
        Effect::Save { save, path, text } => {
            let path = saves.map(&path);
            let result = crate::save::write(&path, &text);
            let _ = tx.send(Msg::Saved { save, path, result });
        }
        Effect::Load(path) => {
            let path = saves.map(&path);
            let result = crate::save::load(&path);
            let _ = tx.send(Msg::Loaded(path, Box::new(result)));
        }
    }
}
