//! A trained app for tests and benchmarks, driven by the keys' own paths. Included by
//! `#[path]` from the app's unit tests, the integration tests and the benchmark; each
//! includer has the app's module at its crate root as `tui` (the library's own, or
//! `use sorter::tui;`), which is all this file names.
#![allow(dead_code)] // each includer uses some of these

use crate::tui::app::{App, Mode};
use crate::tui::update::{Effect, Msg, update};
use ratatui::crossterm::event::{KeyCode, KeyEvent};

/// `update`, with the model learning it asks for done here and now rather than on a
/// worker thread; returns the other effects (saves, loads) for the caller.
pub fn update_learning(app: &mut App, msg: Msg) -> Vec<Effect> {
    let mut effects = update(app, msg);
    while let Some(i) = effects.iter().position(|e| matches!(e, Effect::Learn(..))) {
        let Effect::Learn(job) = effects.remove(i) else {
            unreachable!("found at i")
        };
        let result = job.run(&mut |_, _| {});
        effects.extend(update(app, Msg::Learned(Box::new(result))));
    }
    effects
}

/// Drives an app through its training (space, with the oracle teaching the rest), learns
/// the models here and now, and takes `episodes` episodes after training (Enter each).
pub fn train_and_run(app: &mut App, episodes: u32) -> Result<(), String> {
    let key = |c| Msg::Key(KeyEvent::from(c));
    if app.mode() == Mode::Teach && !app.automatic_teacher() {
        update(app, key(KeyCode::Char('o')));
    }
    let mut guard = 0u32;
    while app.mode() != Mode::Watch {
        guard += 1;
        if guard > 100_000 {
            return Err("the training did not end".into());
        }
        app.held = None;
        update_learning(app, key(KeyCode::Char(' ')));
    }
    for _ in 0..episodes {
        app.held = None;
        update_learning(app, key(KeyCode::Enter));
    }
    app.held = None;
    Ok(())
}
