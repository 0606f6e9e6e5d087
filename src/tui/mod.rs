//! The terminal app (ratatui + crossterm): app state ([`app`]), the update from events to
//! state ([`update`]), view functions that only draw ([`view`]), terminal handling
//! ([`terminal`], with [`sgr`] writing the 16 named colours as the classic codes) and the
//! event loop ([`run`]).

pub mod app;
pub mod geometry;
pub mod sgr;
pub mod terminal;
pub mod theme;
pub mod update;
pub mod view;

pub use app::{App, Options};

use ratatui::crossterm::event::{self, Event, KeyEventKind};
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
    #[error("{}: cannot list the saves: {error}", folder.display())]
    ListSaves {
        folder: std::path::PathBuf,
        error: std::io::Error,
    },
}

/// How long the loop blocks waiting for a key when nothing animates. Waking up this
/// rarely costs nothing measurable.
const IDLE_WAIT: Duration = Duration::from_secs(5);

/// Runs the app until the user quits; the terminal is restored on every way out.
pub fn run(options: Options) -> Result<(), AppError> {
    use std::io::IsTerminal;
    if !std::io::stdout().is_terminal() {
        return Err(AppError::NotATerminal);
    }
    let mut app = start(options)?;
    let (mut tty, _guard) = terminal::setup().map_err(AppError::Setup)?;
    let (tx, rx) = mpsc::channel::<Msg>();
    let mut dirty = true;
    let mut next_tick: Option<Instant> = None;
    loop {
        if dirty {
            tty.draw(|f| view::draw(f, &app)).map_err(AppError::Draw)?;
            dirty = false;
        }
        if app.quit {
            break;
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
        let mut msgs = Vec::new();
        if event::poll(wait).map_err(AppError::Read)? {
            match event::read().map_err(AppError::Read)? {
                Event::Key(k) if k.kind != KeyEventKind::Release => msgs.push(Msg::Key(k)),
                Event::Resize(..) => dirty = true,
                _ => {}
            }
        }
        if let Some(at) = next_tick
            && Instant::now() >= at
        {
            msgs.push(Msg::Tick);
            next_tick = app
                .tick_interval()
                .map(|every| at.max(Instant::now() - every) + every);
        }
        msgs.extend(rx.try_iter());
        for msg in msgs {
            dirty = true;
            for effect in update(&mut app, msg) {
                spawn(effect, &tx);
            }
        }
    }
    drop(tty);
    Ok(())
}

/// The app `options` ask for: a new session, a loaded one, or a new one with the list of
/// the saves in a folder open. Read before the terminal is taken, so that a bad file is
/// reported as plain text.
fn start(options: Options) -> Result<App, AppError> {
    let Some(path) = options.load.clone() else {
        return Ok(App::new(options));
    };
    if !path.is_dir() {
        let session = crate::save::load(&path)?;
        return Ok(App::resume(session, options.ascii, Some(path)));
    }
    let mut saves: Vec<std::path::PathBuf> = std::fs::read_dir(&path)
        .map_err(|error| AppError::ListSaves {
            folder: path.clone(),
            error,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml") && p.is_file())
        .collect();
    saves.sort();
    let mut app = App::new(options);
    app.overlay = Some(app::Overlay::Pick { saves, selected: 0 });
    Ok(app)
}

/// Starts the work an update asked for.
fn spawn(effect: Effect, tx: &mpsc::Sender<Msg>) {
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
            let result = crate::save::write(&path, &text).map_err(|e| e.to_string());
            let _ = tx.send(Msg::Saved { save, path, result });
        }
        Effect::Load(path) => {
            let result = crate::save::load(&path).map_err(|e| e.to_string());
            let _ = tx.send(Msg::Loaded(path, Box::new(result)));
        }
    }
}
