//! Terminal setup and restore: raw mode, the alternate screen and (unless turned off) the
//! mouse reports on the way in; on the way out restored on a normal quit, on an error (the guard's drop), on a panic (a panic
//! hook) and on SIGTERM, SIGINT and SIGHUP (a signal thread). In raw mode Ctrl-C arrives
//! as a key, and the app quits on it.

use crate::tui::mouse;
use crate::tui::sgr::Ansi16Writer;
use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use ratatui::crossterm::style::Print;
use ratatui::crossterm::{cursor, execute, terminal};
use std::io::{self, BufWriter, Stdout};
use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether the terminal is in the app's mode, so that restoring happens once.
static ACTIVE: AtomicBool = AtomicBool::new(false);
static HOOKS: Once = Once::new();

/// The terminal: crossterm's backend writing through [`Ansi16Writer`], so that the named
/// colours reach a 16-colour terminal as codes it reads, into a buffer that holds a whole
/// frame: ratatui flushes once per frame, so a frame reaches the terminal (and an SSH
/// link) in one piece rather than in pieces a viewer can catch half drawn.
pub type Tty = Terminal<CrosstermBackend<Ansi16Writer<BufWriter<Stdout>>>>;

/// Bytes of a frame held before they are written: a full 200x60 frame in colour.
const FRAME_BUFFER: usize = 1 << 18;

/// Restores the terminal on drop.
pub struct Guard;

impl Drop for Guard {
    fn drop(&mut self) {
        restore();
    }
}

/// Leaves raw mode and the alternate screen, stops the mouse reports (asking a terminal to
/// stop what it never started is harmless) and shows the cursor; does nothing when the
/// terminal is not in the app's mode. Safe to call from any thread, more than once.
pub fn restore() {
    if ACTIVE.swap(false, Ordering::SeqCst) {
        let _ = terminal::disable_raw_mode();
        let _ = execute!(
            io::stdout(),
            Print(mouse::DISABLE),
            terminal::LeaveAlternateScreen,
            cursor::Show
        );
    }
}

/// Enters raw mode and the alternate screen (with the mouse reports when `mouse`), with
/// the panic hook and the signal thread.
pub fn setup(mouse: bool) -> io::Result<(Tty, Guard)> {
    install_hooks()?;
    terminal::enable_raw_mode()?;
    ACTIVE.store(true, Ordering::SeqCst);
    let guard = Guard;
    execute!(io::stdout(), terminal::EnterAlternateScreen, cursor::Hide)?;
    if mouse {
        execute!(io::stdout(), Print(self::mouse::ENABLE))?;
    }
    let out = BufWriter::with_capacity(FRAME_BUFFER, io::stdout());
    let terminal = Terminal::new(CrosstermBackend::new(Ansi16Writer::new(out)))?;
    Ok((terminal, guard))
}

fn install_hooks() -> io::Result<()> {
    let mut result = Ok(());
    HOOKS.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            restore();
            previous(info);
        }));
        result = install_signal_thread();
    });
    result
}

#[cfg(unix)]
fn install_signal_thread() -> io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    use signal_hook::iterator::Signals;
    let mut signals = Signals::new([SIGTERM, SIGINT, SIGHUP])?;
    std::thread::Builder::new()
        .name("sorter-signals".into())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                restore();
                std::process::exit(128 + signal);
            }
        })?;
    Ok(())
}

#[cfg(not(unix))]
fn install_signal_thread() -> io::Result<()> {
    Ok(())
}
