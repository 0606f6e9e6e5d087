//! Events to state changes. `command` maps a key to what it means in the current mode;
//! `update` applies a message to the app. Neither touches the terminal; the only effect
//! that leaves the app is a request to learn the models on a worker thread.

use crate::agent::{Controller, Phase, Session, StepReport};
use crate::instruct::{Instruction, LearningJob, Models, Spoken};
use crate::mln::MlnError;
use crate::tui::app::{
    App, FAST_FORWARD, FastForward, Learning, Mode, Overlay, SPEEDS, TEACH_MORE, Tab, count,
    per_second,
};
use crate::tui::geometry::{Dir, neighbour};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Everything the event loop feeds the app.
pub enum Msg {
    Key(KeyEvent),
    /// An animation tick.
    Tick,
    /// The worker reports progress of the model learning.
    Progress(String, f64),
    /// The worker is done.
    Learned(Box<Result<Models, MlnError>>),
    /// A save asked for by `Effect::Save` was written, or failed.
    Saved {
        save: SaveKind,
        path: PathBuf,
        result: Result<(), crate::files::FileError>,
    },
    /// A save picked from the list was read, or could not be.
    Loaded(PathBuf, Box<Result<Session, crate::save::SaveError>>),
}

/// The longest a running session goes without an autosave at an episode end.
pub const AUTOSAVE_EVERY: Duration = Duration::from_secs(5);

/// Who asked for a save.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SaveKind {
    /// The autosave at an episode end or on quit.
    Auto,
    /// `s`; the app quits once it is written when `then_quit`.
    User { then_quit: bool },
}

/// Work the event loop must do for the app.
pub enum Effect {
    /// Learn the models from this data on a worker thread.
    Learn(Box<LearningJob>),
    /// Write this session file (atomically) and answer with `Msg::Saved`.
    Save {
        save: SaveKind,
        path: PathBuf,
        text: String,
    },
    /// Read this session file and answer with `Msg::Loaded`.
    Load(PathBuf),
}

/// What a key means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    Quit,
    /// Esc: closes an overlay, else quits.
    Back,
    Help,
    Formulas,
    NextTab,
    /// `g`: the episode plot shows the other series.
    SwitchPlot,
    Move(Dir),
    ScrollUp,
    ScrollDown,
    Point,
    Say(Spoken),
    /// The robot acts without an instruction.
    Act,
    /// The oracle teaches the rest of the training.
    OracleRest,
    Step,
    FinishEpisode,
    RunPause,
    Faster,
    Slower,
    FastForward,
    TeachMore,
    /// `s`: asks for a name to save under.
    Save,
    /// A character typed into the save name.
    Input(char),
    /// Backspace in the save name.
    Erase,
    /// Enter in a prompt or list.
    Confirm,
    /// Quit without asking (`y` to the question, Ctrl-C anywhere); the autosave is still
    /// written.
    QuitAnyway,
    /// `h`: the history of episodes, or back from it.
    History,
    /// `x` in the history: only the episodes with a wrong drop, or all.
    WrongOnly,
    /// Through the replayed episode.
    Replay(ReplayMove),
    /// `w`: why the decision goes as it does (in replay: the step's).
    Why,
}

/// Where a replay goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplayMove {
    Back,
    On,
    First,
    Last,
}

/// The meaning of a key in this mode, with this overlay open.
pub fn command(
    key: KeyEvent,
    mode: Mode,
    automatic: bool,
    overlay: Option<&Overlay>,
) -> Option<Command> {
    use Command as C;
    if key.kind == KeyEventKind::Release {
        return None;
    }
    // Ctrl-C quits at once, whatever is open (the autosave is still written)
    if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
        return Some(C::QuitAnyway);
    }
    if let Some(meaning) = overlay.and_then(|o| modal_command(o, key.code)) {
        return meaning;
    }
    match key.code {
        KeyCode::Char('q') => return Some(C::Quit),
        KeyCode::Esc => return Some(C::Back),
        KeyCode::Char('?') | KeyCode::F(1) => return Some(C::Help),
        KeyCode::Char('m') => return Some(C::Formulas),
        KeyCode::Char('h') => return Some(C::History),
        KeyCode::Char('w') => return Some(C::Why),
        KeyCode::Char('s') => return Some(C::Save),
        KeyCode::Tab => return Some(C::NextTab),
        _ => {}
    }
    if matches!(overlay, Some(Overlay::Formulas | Overlay::Help)) {
        match key.code {
            KeyCode::Up | KeyCode::Char('k') => return Some(C::ScrollUp),
            KeyCode::Down | KeyCode::Char('j') => return Some(C::ScrollDown),
            _ => {}
        }
    }
    let arrows = |code| match code {
        KeyCode::Up => Some(C::Move(Dir::Up)),
        KeyCode::Down => Some(C::Move(Dir::Down)),
        KeyCode::Left => Some(C::Move(Dir::Left)),
        KeyCode::Right => Some(C::Move(Dir::Right)),
        _ => None,
    };
    let speed = |code| match code {
        KeyCode::Char('+') | KeyCode::Char('=') => Some(C::Faster),
        KeyCode::Char('-') | KeyCode::Char('_') => Some(C::Slower),
        KeyCode::Char('r') => Some(C::RunPause),
        KeyCode::Char(' ') => Some(C::Step),
        _ => None,
    };
    match mode {
        Mode::Teach if automatic => speed(key.code).or_else(|| arrows(key.code)),
        Mode::Teach => match key.code {
            KeyCode::Enter => Some(C::Point),
            KeyCode::Char('p') => Some(C::Say(Spoken::Pickup)),
            KeyCode::Char('d') => Some(C::Say(Spoken::Drop)),
            KeyCode::Char('a') => Some(C::Act),
            KeyCode::Char('o') => Some(C::OracleRest),
            code => arrows(code),
        },
        Mode::Learn => None,
        Mode::Watch => match key.code {
            KeyCode::Enter => Some(C::FinishEpisode),
            KeyCode::Char('f') => Some(C::FastForward),
            KeyCode::Char('t') => Some(C::TeachMore),
            KeyCode::Char('g') => Some(C::SwitchPlot),
            code => speed(code),
        },
    }
}

/// What a key means in a window that takes every key (a prompt, a question, a list, a
/// replay): `Some(meaning)`, or None for a window that lets the others through.
fn modal_command(overlay: &Overlay, code: KeyCode) -> Option<Option<Command>> {
    use Command as C;
    Some(match (overlay, code) {
        (Overlay::SaveAs { .. }, code) => match code {
            KeyCode::Esc => Some(C::Back),
            KeyCode::Enter => Some(C::Confirm),
            KeyCode::Backspace => Some(C::Erase),
            KeyCode::Char(c) => Some(C::Input(c)),
            _ => None,
        },
        (Overlay::ConfirmQuit, code) => match code {
            KeyCode::Esc | KeyCode::Char('n') => Some(C::Back),
            KeyCode::Char('s') => Some(C::Save),
            KeyCode::Char('y') | KeyCode::Char('q') => Some(C::QuitAnyway),
            _ => None,
        },
        (Overlay::History { .. }, code) => match code {
            KeyCode::Esc | KeyCode::Char('h') => Some(C::Back),
            KeyCode::Enter => Some(C::Confirm),
            KeyCode::Up | KeyCode::Char('k') => Some(C::ScrollUp),
            KeyCode::Down | KeyCode::Char('j') => Some(C::ScrollDown),
            KeyCode::Char('x') => Some(C::WrongOnly),
            KeyCode::Char('q') => Some(C::Quit),
            KeyCode::Char('?') => Some(C::Help),
            _ => None,
        },
        (Overlay::Replay { .. }, code) => match code {
            KeyCode::Esc | KeyCode::Char('h') => Some(C::Back),
            KeyCode::Left | KeyCode::Char('[') => Some(C::Replay(ReplayMove::Back)),
            KeyCode::Right | KeyCode::Char(']') => Some(C::Replay(ReplayMove::On)),
            KeyCode::Home => Some(C::Replay(ReplayMove::First)),
            KeyCode::End => Some(C::Replay(ReplayMove::Last)),
            KeyCode::Char('w') => Some(C::Why),
            KeyCode::Char('q') => Some(C::Quit),
            _ => None,
        },
        (Overlay::Pick { .. }, code) => match code {
            KeyCode::Esc => Some(C::Back),
            KeyCode::Enter => Some(C::Confirm),
            KeyCode::Up | KeyCode::Char('k') => Some(C::ScrollUp),
            KeyCode::Down | KeyCode::Char('j') => Some(C::ScrollDown),
            KeyCode::Char('q') => Some(C::Quit),
            _ => None,
        },
        (Overlay::Help | Overlay::Formulas | Overlay::Why, _) => return None,
    })
}

/// Applies a message; returns the work the event loop must do.
pub fn update(app: &mut App, msg: Msg) -> Vec<Effect> {
    let mut effects = Vec::new();
    match msg {
        Msg::Key(key) => {
            // every key clears the last message: what it does says something new
            app.message.clear();
            let automatic = app.automatic_teacher();
            match command(key, app.mode(), automatic, app.overlay.as_ref()) {
                Some(c) => effects.extend(apply(app, c)),
                None if app.mode() == Mode::Learn => {
                    app.message = "the models are being learned: a moment (q quits)".into();
                }
                None => {
                    let name = key.code.to_string();
                    app.message = format!(
                        "{} does nothing here (? lists the keys)",
                        name.escape_debug()
                    );
                }
            }
        }
        Msg::Saved { save, path, result } => saved(app, save, path, result),
        Msg::Loaded(path, result) => match *result {
            Ok(session) => app.load(session, path),
            Err(e) => app.message = e.to_string(),
        },
        Msg::Tick => tick(app),
        Msg::Progress(stage, fraction) => {
            if let Some(l) = &mut app.learning {
                l.stage = stage;
                l.fraction = fraction.clamp(0.0, 1.0);
            }
        }
        Msg::Learned(result) => {
            let relearning = app.learning.take().is_some_and(|l| l.relearning);
            match *result {
                Ok(models) => {
                    app.session.set_models(models);
                    app.rounds += 1;
                    if relearning {
                        app.message = "models relearned from the robot's own rewards".into();
                    } else {
                        // the training's last room was shown while learning: let go of it
                        app.running = false;
                        app.held = None;
                        app.message =
                            "models learned: space takes a decision, r runs, f fast-forwards"
                                .into();
                    }
                }
                Err(e) => {
                    app.message = format!("learning the models failed: {e}");
                }
            }
            app.unsaved = true;
            app.changed = true;
            app.refresh_decision();
        }
    }
    effects.extend(start_learning(app));
    if app.stale {
        app.refresh_decision();
    }
    effects.extend(autosave(app));
    effects
}

/// The autosave, at every episode end (after a fast-forward, at its end) and on quit, when
/// the session changed: a dropped connection or a crash loses at most the episode in
/// progress, and quitting a session that did nothing leaves the last autosave alone.
///
/// While a run goes on by itself, at most once per `AUTOSAVE_EVERY` (a crash then loses up
/// to that much more): a session of 1000 episodes with their replays takes some 160 ms to
/// write out, longer than an episode at speed.
fn autosave(app: &mut App) -> Option<Effect> {
    let recent = app.running
        && app
            .autosaved_at
            .is_some_and(|at| at.elapsed() < AUTOSAVE_EVERY);
    let due = app.quit || (app.session.episode() != app.autosaved_episode && !recent);
    if !(app.changed && due && app.fast_forward.is_none()) {
        return None;
    }
    app.changed = false;
    app.autosaved_episode = app.session.episode();
    app.autosaved_at = Some(Instant::now());
    Some(Effect::Save {
        save: SaveKind::Auto,
        path: PathBuf::from(crate::save::AUTOSAVE),
        text: crate::save::to_toml(&app.session),
    })
}

fn saved(
    app: &mut App,
    save: SaveKind,
    path: PathBuf,
    result: Result<(), crate::files::FileError>,
) {
    match (save, result) {
        (SaveKind::User { then_quit }, Ok(())) => {
            app.unsaved = false;
            app.message = format!("saved to {}", path.display());
            app.save_path = Some(path);
            app.quit |= then_quit;
        }
        (SaveKind::User { .. }, Err(e)) => {
            app.message = format!("{}: cannot save: {e}", path.display());
        }
        (SaveKind::Auto, Ok(())) => {}
        (SaveKind::Auto, Err(e)) => {
            app.message = format!("{}: cannot autosave: {e}", path.display());
        }
    }
}

/// The name `s` offers: the file last saved to or loaded, else `session`.
fn default_save_name(app: &App) -> String {
    app.save_path
        .as_ref()
        .and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| s != "autosave")
        .unwrap_or_else(|| "session".into())
}

/// A save name: letters, digits, `-`, `_` and `.`, not starting with `.`, so that it names
/// a file in `saves/` and nothing else.
/// A name typed for a save that cannot be one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SaveNameError {
    #[error("a save name is 1-64 letters, digits, - _ or . (not first), found `{0}`")]
    Malformed(String),
    #[error("`autosave` is the autosave's own name: choose another")]
    Autosave,
}

fn save_path_for(name: &str) -> Result<PathBuf, SaveNameError> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !ok {
        return Err(SaveNameError::Malformed(name.escape_debug().to_string()));
    }
    if name == "autosave" {
        return Err(SaveNameError::Autosave);
    }
    Ok(PathBuf::from(crate::save::SAVES_DIR).join(format!("{name}.toml")))
}

/// When the training is over and the models are not learned yet, asks for learning.
fn start_learning(app: &mut App) -> Option<Effect> {
    if app.learning.is_none() && app.session.needs_model_learning() {
        // after a teaching round the models are learned anew and the user takes over; a
        // relearning from the robot's own rewards happens between two episodes of a run
        let relearning = app.session.has_models()
            && app
                .session
                .history()
                .last()
                .is_some_and(|r| r.phase == Phase::Test);
        app.learning = Some(Learning {
            stage: "starting".into(),
            fraction: 0.0,
            relearning,
        });
        app.decision = None;
        if relearning {
            let (earned, penalised) = app.session.earned_sizes();
            app.message = format!(
                "relearning: {earned} examples the robot earned, {penalised} taught options penalised"
            );
        } else {
            app.running = false;
            app.fast_forward = None;
            app.oracle_rest = false;
            app.message = format!(
                "training over: learning the models from |D_pi| {} and |D_Phi| {}",
                app.session.dataset_sizes().0,
                app.session.dataset_sizes().1
            );
        }
        return Some(Effect::Learn(Box::new(app.session.learning_job())));
    }
    None
}

fn apply(app: &mut App, c: Command) -> Option<Effect> {
    use Command as C;
    match c {
        C::Back => back(app),
        C::History => open_history(app),
        C::WrongOnly => toggle_wrong_only(app),
        C::Replay(to) => replay_move(app, to),
        C::Why => why(app),
        C::Quit => {
            if app.unsaved {
                app.overlay = Some(Overlay::ConfirmQuit);
            } else {
                app.quit = true;
            }
        }
        C::QuitAnyway => app.quit = true,
        C::Save => open_save_as(app),
        C::Input(ch) => type_save_name(app, ch),
        C::Erase => erase_save_name(app),
        C::Confirm => return confirm(app),
        C::Help => {
            app.scroll = 0;
            toggle(app, Overlay::Help);
        }
        C::Formulas => {
            if app.session.models().is_none() && app.overlay != Some(Overlay::Formulas) {
                app.message = "no formulas yet: the models are learned after the training".into();
            } else {
                app.scroll = 0;
                toggle(app, Overlay::Formulas);
            }
        }
        C::NextTab => {
            app.tab = match app.tab {
                Tab::Room => Tab::Plots,
                Tab::Plots => Tab::Room,
            }
        }
        C::SwitchPlot => app.plot = app.plot.other(),
        C::ScrollUp | C::ScrollDown => scroll(app, c == C::ScrollDown),
        C::Move(_) | C::Point | C::Say(_) | C::Act | C::Step | C::FinishEpisode
            if app.held.is_some() =>
        {
            // a key that acts on the room first lets go of the last episode's end
            app.overlay = None;
            app.held = None;
            app.message = format!("episode {} starts", app.session.episode() + 1);
        }
        other => {
            // any other key closes an overlay and does its work
            app.overlay = None;
            act(app, other);
        }
    }
    None
}

/// `x` in the history: its episodes with a wrong drop only, or all again.
fn toggle_wrong_only(app: &mut App) {
    if let Some(Overlay::History {
        wrong_only,
        selected,
    }) = &mut app.overlay
    {
        *wrong_only = !*wrong_only;
        *selected = 0;
    }
}

/// `s` opens the window that names the save (to quit after it when the quit question was
/// open).
fn open_save_as(app: &mut App) {
    let then_quit = app.overlay == Some(Overlay::ConfirmQuit);
    app.overlay = Some(Overlay::SaveAs {
        name: default_save_name(app),
        then_quit,
    });
}

/// A typed character goes onto the save's name, 64 bytes at most.
fn type_save_name(app: &mut App, ch: char) {
    if let Some(Overlay::SaveAs { name, .. }) = &mut app.overlay
        && name.len() < 64
    {
        name.push(ch);
    }
}

/// Backspace takes the name's last character off.
fn erase_save_name(app: &mut App) {
    if let Some(Overlay::SaveAs { name, .. }) = &mut app.overlay {
        name.pop();
    }
}

/// Esc: out of a replay to its list, out of any other window, else quit (asking first
/// when the work is not saved).
fn back(app: &mut App) {
    if let Some(Overlay::Replay { list, .. }) = app.overlay {
        app.overlay = Some(Overlay::History {
            wrong_only: list.0,
            selected: list.1,
        });
    } else if app.overlay.is_some() {
        app.overlay = None;
    } else if app.unsaved {
        app.overlay = Some(Overlay::ConfirmQuit);
    } else {
        app.quit = true;
    }
    app.refresh_why();
}

/// Through the replayed episode, never past its ends.
fn replay_move(app: &mut App, to: ReplayMove) {
    let len = app.replayed().map_or(0, |(t, _)| t.steps.len());
    if let Some(Overlay::Replay { step, .. }) = &mut app.overlay {
        let last = len.saturating_sub(1);
        *step = match to {
            ReplayMove::Back => step.saturating_sub(1),
            ReplayMove::On => (*step + 1).min(last),
            ReplayMove::First => 0,
            ReplayMove::Last => last,
        };
    }
    app.refresh_why();
}

/// `w`: the replayed step's explanation on or off, or the window explaining the current
/// decision.
fn why(app: &mut App) {
    if matches!(app.overlay, Some(Overlay::Replay { .. })) {
        app.replay_why = !app.replay_why;
    } else if app.decision.is_none() {
        app.message = "no decision to explain: the models decide after the training".into();
    } else {
        toggle(app, Overlay::Why);
    }
    app.refresh_why();
}

/// Up or down a list (the saves, the history), or a scrolled window.
fn scroll(app: &mut App, down: bool) {
    let listed = match app.overlay {
        Some(Overlay::History { wrong_only, .. }) => app.history_rows(wrong_only).len(),
        _ => 0,
    };
    let moved = |selected: usize, len: usize| {
        if down {
            (selected + 1).min(len.saturating_sub(1))
        } else {
            selected.saturating_sub(1)
        }
    };
    match &mut app.overlay {
        Some(Overlay::Pick { saves, selected }) => *selected = moved(*selected, saves.len()),
        Some(Overlay::History { selected, .. }) => *selected = moved(*selected, listed),
        _ if down => app.scroll = app.scroll.saturating_add(1),
        _ => app.scroll = app.scroll.saturating_sub(1),
    }
}

/// Enter in the save prompt (save under the name) or in the list of saves (load it).
fn confirm(app: &mut App) -> Option<Effect> {
    match app.overlay.take() {
        Some(Overlay::SaveAs { name, then_quit }) => match save_path_for(&name) {
            Ok(path) => Some(Effect::Save {
                save: SaveKind::User { then_quit },
                path,
                text: crate::save::to_toml(&app.session),
            }),
            Err(e) => {
                app.message = e.to_string();
                app.overlay = Some(Overlay::SaveAs { name, then_quit });
                None
            }
        },
        Some(Overlay::Pick { saves, selected }) => saves.get(selected).cloned().map(Effect::Load),
        Some(Overlay::History {
            wrong_only,
            selected,
        }) => {
            open_replay(app, wrong_only, selected);
            None
        }
        other => {
            app.overlay = other;
            None
        }
    }
}

/// `h`: the history view, the session paused (replay never changes the session, and a
/// run going on behind it would move the list).
fn open_history(app: &mut App) {
    if matches!(app.overlay, Some(Overlay::History { .. })) {
        app.overlay = None;
    } else if app.fast_forward.is_some() || app.learning.is_some() {
        app.message = "the history opens once the fast-forward or the learning is over".into();
    } else if app.session.history().is_empty() {
        app.message = "no episode has finished yet: the history lists finished episodes".into();
    } else {
        if app.running {
            app.running = false;
            app.message = "paused: r runs on once you leave the history".into();
        }
        app.overlay = Some(Overlay::History {
            wrong_only: false,
            selected: 0,
        });
    }
}

/// Enter in the history: the selected episode replayed from its first step.
fn open_replay(app: &mut App, wrong_only: bool, selected: usize) {
    let episode = app
        .history_rows(wrong_only)
        .get(selected)
        .map(|r| r.episode);
    let list = Overlay::History {
        wrong_only,
        selected,
    };
    match episode {
        Some(e) if app.session.trace(e).is_some_and(|t| !t.steps.is_empty()) => {
            app.overlay = Some(Overlay::Replay {
                episode: e,
                step: 0,
                list: (wrong_only, selected),
            });
            app.refresh_why();
        }
        Some(e) => {
            app.message = format!(
                "episode {} was not recorded for replay (a save from before replays)",
                e + 1
            );
            app.overlay = Some(list);
        }
        None => app.overlay = Some(list),
    }
}

fn toggle(app: &mut App, o: Overlay) {
    app.overlay = if app.overlay.as_ref() == Some(&o) {
        None
    } else {
        Some(o)
    };
}

fn act(app: &mut App, c: Command) {
    use Command as C;
    match c {
        C::Move(dir) => move_pointer(app, dir),
        C::Point => match app.pointed_thing() {
            Some(t) => instruct(app, Instruction::Point(t)),
            None => {
                app.message = format!(
                    "nothing to point at on {}",
                    app.session.layout().positions[app.pointer].name
                )
            }
        },
        C::Say(word) => instruct(app, Instruction::Say(word)),
        C::Act => {
            let r = app.session.step();
            after_step(app, &r);
        }
        C::OracleRest => {
            app.oracle_rest = true;
            app.running = true;
            app.message = "the oracle teaches the rest of the training; r pauses".into();
        }
        C::Step => {
            app.running = false;
            one_step(app);
        }
        C::FinishEpisode => finish_episode(app),
        C::RunPause => {
            app.running = !app.running;
            app.message = if app.running {
                format!("running at {}", per_second(app.steps_per_second()))
            } else {
                "paused".into()
            };
        }
        C::Faster | C::Slower => {
            app.speed = if c == C::Faster {
                (app.speed + 1).min(SPEEDS.len() - 1)
            } else {
                app.speed.saturating_sub(1)
            };
            app.message = format!("speed {}", per_second(app.steps_per_second()));
        }
        C::FastForward => fast_forward(app),
        C::TeachMore => teach_more(app),
        _ => {}
    }
}

/// The pointer to the next position in `dir`, if there is one.
fn move_pointer(app: &mut App, dir: Dir) {
    let points = app.points();
    match neighbour(&points, app.pointer, dir) {
        Some(p) => app.pointer = p,
        None => app.message = format!("no position further {dir:?}").to_lowercase(),
    }
}

/// After training: steps to the end of this episode (at most the step cap and one more).
fn finish_episode(app: &mut App) {
    app.running = false;
    let episode = app.session.episode();
    let cap = app.session.layout().step_cap.saturating_add(1);
    for _ in 0..cap {
        if app.session.episode() != episode || app.mode() != Mode::Watch {
            break;
        }
        one_step(app);
    }
}

/// Starts the fast-forward of [`FAST_FORWARD`] episodes, or stops the one running.
fn fast_forward(app: &mut App) {
    if app.fast_forward.take().is_some() {
        app.message = "fast-forward stopped".into();
    } else {
        app.running = false;
        app.fast_forward = Some(FastForward {
            done: 0,
            total: FAST_FORWARD,
        });
    }
}

/// Back to teaching for [`TEACH_MORE`] episodes; the models are learned again after them.
fn teach_more(app: &mut App) {
    app.running = false;
    app.fast_forward = None;
    app.session.teach_more(TEACH_MORE);
    app.stale = true;
    app.running = app.automatic_teacher();
    app.message = format!(
        "teach {TEACH_MORE} more episode: arrows, Enter, p, d (the models are learned again after)"
    );
}

/// A teacher's gesture; a refused one changes nothing and says why.
fn instruct(app: &mut App, i: Instruction) {
    match app.session.instruct(i) {
        Ok(r) => after_step(app, &r),
        Err(e) => app.message = e.to_string(),
    }
}

/// One decision of whoever decides now: the oracle (after `o`), the session's automatic
/// teacher or Q during training, the arbitration after.
fn one_step(app: &mut App) {
    match app.mode() {
        Mode::Learn => {}
        Mode::Teach
            if app.oracle_rest && app.session.teacher() == crate::instruct::TeacherKind::Human =>
        {
            let state = *app.session.state();
            let action = crate::instruct::oracle_action(&state, app.session.layout());
            instruct(app, crate::instruct::point_at(&state, action));
        }
        _ => {
            let r = app.session.step();
            after_step(app, &r);
        }
    }
}

fn after_step(app: &mut App, r: &StepReport) {
    app.record(r);
    if r.finished.is_none() && r.chosen_by == Controller::Teacher {
        app.message.clear();
    }
    if r.finished.is_some() && app.session.phase() == Phase::Train {
        app.pointer = 0;
    }
}

/// An animation tick: a chunk of the fast-forward, or the steps of one frame.
fn tick(app: &mut App) {
    app.ticks = app.ticks.wrapping_add(1);
    if app.learning.is_some() {
        return;
    }
    if let Some(mut ff) = app.fast_forward {
        // whole episodes for about a frame's time, so that the gauge moves
        let start = Instant::now();
        while ff.done < ff.total && app.mode() == Mode::Watch {
            let episode = app.session.episode();
            while app.session.episode() == episode && app.mode() == Mode::Watch {
                let r = app.session.step();
                app.record(&r);
            }
            ff.done += 1;
            if start.elapsed() > Duration::from_millis(30) {
                break;
            }
        }
        // a relearning between episodes pauses the fast-forward, a teaching round ends it
        if ff.done >= ff.total || app.mode() == Mode::Teach {
            app.fast_forward = None;
            app.message = format!("fast-forwarded {}", count(ff.done.into(), "episode"));
        } else {
            app.fast_forward = Some(ff);
        }
        return;
    }
    if app.running {
        let mode = app.mode();
        if mode == Mode::Teach && !app.automatic_teacher() {
            // a human teaches: nothing plays by itself
            app.running = false;
            return;
        }
        for _ in 0..app.steps_per_tick() {
            if app.mode() != mode {
                break;
            }
            one_step(app);
        }
    }
}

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

/// Drives an app through its training with the keys' own paths (space, with the oracle
/// teaching the rest), learns the models here and now, and takes `episodes` episodes after
/// training: a trained app for tests, benchmarks and demos.
pub fn train_and_run(app: &mut App, episodes: u32) -> Result<(), String> {
    use ratatui::crossterm::event::KeyEvent;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::Action;
    use crate::instruct::{TeacherKind, oracle_action};
    use crate::tui::app::Options;

    fn key(c: KeyCode) -> Msg {
        Msg::Key(KeyEvent::from(c))
    }

    fn human(train: u32) -> App {
        let mut o = Options::defaults();
        o.train_episodes = train;
        App::new(o)
    }

    /// An app whose oracle teaches `train` episodes.
    fn oracle(train: u32) -> App {
        let mut o = Options::defaults();
        o.train_episodes = train;
        o.teacher = TeacherKind::Oracle;
        App::new(o)
    }

    #[test]
    fn tui_keys_mean_what_the_mode_says() {
        let k = |c| KeyEvent::from(c);
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        for mode in [Mode::Teach, Mode::Learn, Mode::Watch] {
            assert_eq!(
                command(k(KeyCode::Char('q')), mode, false, None),
                Some(Command::Quit)
            );
            assert_eq!(command(ctrl_c, mode, true, None), Some(Command::QuitAnyway));
            assert_eq!(
                command(ctrl_c, mode, false, Some(&Overlay::ConfirmQuit)),
                Some(Command::QuitAnyway)
            );
            assert_eq!(
                command(k(KeyCode::Char('?')), mode, false, None),
                Some(Command::Help)
            );
        }
        assert_eq!(
            command(k(KeyCode::Enter), Mode::Teach, false, None),
            Some(Command::Point)
        );
        assert_eq!(
            command(k(KeyCode::Enter), Mode::Watch, false, None),
            Some(Command::FinishEpisode)
        );
        assert_eq!(
            command(k(KeyCode::Char('p')), Mode::Teach, false, None),
            Some(Command::Say(Spoken::Pickup))
        );
        assert_eq!(
            command(k(KeyCode::Char('d')), Mode::Teach, false, None),
            Some(Command::Say(Spoken::Drop))
        );
        assert_eq!(
            command(k(KeyCode::Left), Mode::Teach, false, None),
            Some(Command::Move(Dir::Left))
        );
        assert_eq!(
            command(k(KeyCode::Char(' ')), Mode::Teach, true, None),
            Some(Command::Step)
        );
        assert_eq!(
            command(k(KeyCode::Char('f')), Mode::Watch, false, None),
            Some(Command::FastForward)
        );
        assert_eq!(
            command(k(KeyCode::Char('f')), Mode::Learn, false, None),
            None
        );
        assert_eq!(
            command(
                k(KeyCode::Down),
                Mode::Watch,
                false,
                Some(&Overlay::Formulas)
            ),
            Some(Command::ScrollDown)
        );
        let mut release = k(KeyCode::Char('q'));
        release.kind = KeyEventKind::Release;
        assert_eq!(command(release, Mode::Teach, false, None), None);
    }

    #[test]
    fn tui_a_human_teaches_by_pointing_and_speaking() {
        let mut app = human(1);
        assert_eq!(app.mode(), Mode::Teach);
        assert_eq!(app.tick_interval(), None, "an idle app waits for keys only");
        update(&mut app, key(KeyCode::Right));
        assert_eq!(app.pointer, 1);
        update(&mut app, key(KeyCode::Left));
        assert_eq!(app.pointer, 0);
        // teach the whole episode: pointer onto the oracle's target, then Enter, or speak
        let mut said = 0;
        while app.mode() == Mode::Teach {
            let state = *app.session.state();
            let steps = app.session.steps_in_episode();
            match oracle_action(&state, app.session.layout()) {
                Action::Goto(t) => {
                    app.pointer = state.position(t);
                    update(&mut app, key(KeyCode::Enter));
                }
                Action::Pickup => {
                    said += 1;
                    update(&mut app, key(KeyCode::Char('p')));
                }
                Action::Drop => {
                    said += 1;
                    update(&mut app, key(KeyCode::Char('d')));
                }
            }
            if app.mode() == Mode::Teach {
                assert_eq!(app.session.steps_in_episode(), steps + 1, "{}", app.message);
            }
        }
        assert_eq!(said, 6);
        let (pi, phi) = app.session.dataset_sizes();
        let row = &app.session.history()[0];
        assert_eq!(
            row.steps, row.optimal_steps,
            "the oracle's gestures are optimal"
        );
        // every gesture is in D_pi; spoken words have no Phi reading
        assert_eq!((pi, phi), (row.steps as usize, row.steps as usize - said));
        assert_eq!(app.mode(), Mode::Learn);
        assert!(app.learning.is_some());
    }

    /// Points at `t` with the pointer and Enter.
    fn point(app: &mut App, t: crate::domain::Thing) {
        app.pointer = app.session.state().position(t);
        update(app, key(KeyCode::Enter));
    }

    #[test]
    fn tui_an_episode_end_is_held_until_a_key_that_acts_on_the_room() {
        let mut app = human(2);
        while app.held.is_none() {
            let state = *app.session.state();
            let gesture =
                crate::instruct::point_at(&state, oracle_action(&state, app.session.layout()));
            let crate::instruct::Instruction::Point(t) = gesture else {
                unreachable!("the oracle points")
            };
            point(&mut app, t);
        }
        let held = app.held.clone().unwrap();
        assert!(held.state.is_done(), "the final room, every object sorted");
        assert_eq!(app.room(), &held.state);
        assert_ne!(app.room(), app.session.state());
        assert!(
            app.message.starts_with("episode 1 (train) over: return "),
            "{}",
            app.message
        );
        assert!(!app.alerting(), "a clean episode is no bad news");
        // ? opens the help and keeps the end; the next key that acts on the room only
        // lets go of it
        update(&mut app, key(KeyCode::Char('?')));
        assert!(app.held.is_some());
        update(&mut app, key(KeyCode::Enter));
        assert_eq!(app.held, None);
        assert_eq!(app.session.steps_in_episode(), 0, "Enter did nothing else");
        assert_eq!(app.message, "episode 2 starts");
        assert_eq!(app.room(), app.session.state());
    }

    #[test]
    fn tui_truncation_and_wrong_drops_are_flagged_in_words() {
        let mut o = Options::defaults();
        o.layout.step_cap = 6;
        o.train_episodes = 2;
        let mut app = App::new(o);
        for _ in 0..6 {
            update(&mut app, key(KeyCode::Char('a')));
        }
        assert!(
            app.message
                .contains("over: TRUNCATED at 6 steps, room unsorted, return "),
            "{}",
            app.message
        );
        assert!(app.alerting());
        assert!(app.held.as_ref().is_some_and(|h| h.row.truncated));
        // a wrong drop: O1 into a basket of another colour
        update(&mut app, key(KeyCode::Char('a')));
        let state = *app.session.state();
        let o1 = state.objects().next().unwrap();
        let wrong = state
            .baskets()
            .find(|&b| state.colour(b) != state.colour(o1))
            .unwrap();
        for t in [o1, o1, wrong, wrong] {
            if app.session.state().robot_at() == t || app.session.state().carrying() == Some(t) {
                let word = if app.session.state().carrying().is_some() {
                    'd'
                } else {
                    'p'
                };
                update(&mut app, key(KeyCode::Char(word)));
            } else {
                point(&mut app, t);
            }
        }
        let last = app.last.clone().unwrap();
        assert!(last.action == "Drop" && last.wrong_drop, "{last:?}");
        // a key that means nothing replaces the message, any other clears it
        update(&mut app, key(KeyCode::Char('x')));
        assert_eq!(app.message, "x does nothing here (? lists the keys)");
        update(&mut app, key(KeyCode::Right));
        assert_eq!(app.message, "");
    }

    #[test]
    fn tui_counts_are_singular_for_one() {
        use crate::tui::app::{count, per_second};
        assert_eq!(count(1, "wrong drop"), "1 wrong drop");
        assert_eq!(count(0, "wrong drop"), "0 wrong drops");
        assert_eq!(per_second(1), "1 step/s");
        assert_eq!(per_second(4), "4 steps/s");
        let mut app = human(1);
        app.speed = 0;
        update(&mut app, key(KeyCode::Char('o')));
        update(&mut app, key(KeyCode::Char('-')));
        assert_eq!(app.message, "speed 1 step/s");
    }

    #[test]
    fn tui_a_refused_gesture_changes_nothing_and_says_why() {
        let mut app = human(1);
        let before = *app.session.state();
        // Drop with empty hands is not possible
        update(&mut app, key(KeyCode::Char('d')));
        assert_eq!(*app.session.state(), before);
        assert_eq!(app.session.dataset_sizes(), (0, 0));
        assert!(!app.message.is_empty());
    }

    #[test]
    fn tui_training_learning_and_fast_forward() {
        let mut app = oracle(2);
        assert!(
            app.running && app.tick_interval().is_some(),
            "the oracle plays on ticks"
        );
        train_and_run(&mut app, 1).unwrap();
        assert_eq!(app.mode(), Mode::Watch);
        assert!(app.decision.is_some());
        assert_eq!(app.decision.as_ref().unwrap().models.len(), 3);
        assert_eq!(app.session.history().len(), 3);
        assert_eq!(app.tick_interval(), None);
        update(&mut app, key(KeyCode::Char('f')));
        let mut ticks = 0;
        while app.fast_forward.is_some() {
            update(&mut app, Msg::Tick);
            ticks += 1;
            assert!(ticks < 10_000);
        }
        assert_eq!(app.session.history().len(), 103);
        // t hands control back to the teacher; the models are learned again after
        update(&mut app, key(KeyCode::Char('t')));
        assert_eq!(app.mode(), Mode::Teach);
        let mut learn = false;
        for _ in 0..500 {
            let effects = update(&mut app, key(KeyCode::Char(' ')));
            learn = effects.iter().any(|e| matches!(e, Effect::Learn(..)));
            if learn {
                break;
            }
        }
        assert!(learn);
        assert_eq!(app.mode(), Mode::Learn);
    }

    #[test]
    fn tui_a_relearning_between_episodes_does_not_stop_a_fast_forward() {
        let mut o = Options::defaults();
        o.train_episodes = 2;
        o.teacher = TeacherKind::Noisy(0.5);
        let mut app = App::new(o);
        train_and_run(&mut app, 0).unwrap();
        let first = app.session.learnings();
        update(&mut app, key(KeyCode::Char('f')));
        let mut relearned = 0;
        let mut ticks = 0;
        while app.fast_forward.is_some() {
            ticks += 1;
            assert!(ticks < 10_000);
            let job = update(&mut app, Msg::Tick)
                .into_iter()
                .find_map(|e| match e {
                    Effect::Learn(job) => Some(job),
                    _ => None,
                });
            if let Some(job) = job {
                assert!(app.learning.as_ref().is_some_and(|l| l.relearning));
                assert!(
                    app.fast_forward.is_some(),
                    "the relearning paused it, no more"
                );
                let result = job.run(&mut |_, _| {});
                update(&mut app, Msg::Learned(Box::new(result)));
                assert_eq!(app.mode(), Mode::Watch);
                relearned += 1;
            }
        }
        assert!(
            relearned > 0,
            "a noisy teacher's robot earns examples to relearn from"
        );
        assert_eq!(app.session.learnings(), first + relearned);
        assert_eq!(app.session.history().len(), 102);
    }

    #[test]
    fn tui_enter_finishes_the_episode_under_the_largest_step_cap() {
        // `step_cap + 1` wrapped to 0 here, and Enter did nothing
        let mut o = Options::defaults();
        o.layout.step_cap = u32::MAX;
        o.train_episodes = 1;
        o.teacher = TeacherKind::Oracle;
        let mut app = App::new(o);
        train_and_run(&mut app, 0).unwrap();
        let episode = app.session.episode();
        update(&mut app, key(KeyCode::Enter));
        assert_eq!(app.session.episode(), episode + 1, "{}", app.message);
    }

    #[test]
    fn tui_speed_and_overlays() {
        let mut app = human(1);
        let s = app.steps_per_second();
        update(&mut app, key(KeyCode::Char('?')));
        assert_eq!(app.overlay, Some(Overlay::Help));
        update(&mut app, key(KeyCode::Esc));
        assert_eq!(app.overlay, None);
        assert!(!app.quit);
        update(&mut app, key(KeyCode::Char('m')));
        assert_eq!(
            app.overlay, None,
            "no formulas before the models are learned"
        );
        update(&mut app, key(KeyCode::Char('o')));
        update(&mut app, key(KeyCode::Char('+')));
        assert!(app.steps_per_second() > s);
        update(&mut app, key(KeyCode::Esc));
        assert!(app.quit);
    }

    /// The session file a list of effects writes, if it writes one to `path`.
    fn written(effects: &[Effect], path: &str) -> Option<String> {
        effects.iter().find_map(|e| match e {
            Effect::Save { path: p, text, .. } if p == std::path::Path::new(path) => {
                Some(text.clone())
            }
            _ => None,
        })
    }

    #[test]
    fn tui_quitting_unsaved_work_asks_first_and_the_autosave_is_written_either_way() {
        let mut app = human(1);
        // nothing done: q quits at once and leaves the last autosave alone
        let effects = update(&mut app, key(KeyCode::Char('q')));
        assert!(app.quit && effects.is_empty());
        let mut app = human(1);
        update(&mut app, key(KeyCode::Char('a')));
        for quit in [KeyCode::Char('q'), KeyCode::Esc] {
            update(&mut app, key(quit));
            assert_eq!(app.overlay, Some(Overlay::ConfirmQuit));
            assert!(!app.quit);
            update(&mut app, key(KeyCode::Esc));
            assert_eq!(app.overlay, None, "Esc goes back");
        }
        update(&mut app, key(KeyCode::Char('q')));
        let effects = update(&mut app, key(KeyCode::Char('y')));
        assert!(app.quit);
        let text = written(&effects, crate::save::AUTOSAVE).expect("autosaved on quit");
        let resumed = crate::save::from_toml(&text, "autosave").unwrap();
        assert_eq!(resumed.steps_in_episode(), 1);
        // Ctrl-C asks nothing, even from the question, and autosaves too
        let ctrl_c = Msg::Key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL));
        let mut app = human(1);
        update(&mut app, key(KeyCode::Char('a')));
        update(&mut app, key(KeyCode::Char('q')));
        let effects = update(&mut app, ctrl_c);
        assert!(app.quit);
        assert!(written(&effects, crate::save::AUTOSAVE).is_some());
    }

    #[test]
    fn tui_s_saves_under_a_name_and_then_q_quits_at_once() {
        let mut app = human(1);
        update(&mut app, key(KeyCode::Char('a')));
        update(&mut app, key(KeyCode::Char('s')));
        assert_eq!(
            app.overlay,
            Some(Overlay::SaveAs {
                name: "session".into(),
                then_quit: false
            })
        );
        for _ in 0.."session".len() {
            update(&mut app, key(KeyCode::Backspace));
        }
        // keys that mean something elsewhere are letters of the name here
        for c in "q/x".chars() {
            update(&mut app, key(KeyCode::Char(c)));
        }
        assert!(!app.quit);
        assert!(update(&mut app, key(KeyCode::Enter)).is_empty());
        assert!(app.message.contains("found `q/x`"), "{}", app.message);
        update(&mut app, key(KeyCode::Backspace));
        update(&mut app, key(KeyCode::Backspace));
        update(&mut app, key(KeyCode::Char('1')));
        let effects = update(&mut app, key(KeyCode::Enter));
        let text = written(&effects, "saves/q1.toml").expect("saved under the name");
        assert_eq!(text, crate::save::to_toml(&app.session));
        let path = std::path::PathBuf::from("saves/q1.toml");
        update(
            &mut app,
            Msg::Saved {
                save: SaveKind::User { then_quit: false },
                path: path.clone(),
                result: Ok(()),
            },
        );
        assert_eq!(app.message, "saved to saves/q1.toml");
        assert_eq!(app.save_path, Some(path));
        update(&mut app, key(KeyCode::Char('q')));
        assert!(app.quit, "saved work: no question");
    }

    #[test]
    fn tui_saving_from_the_quit_question_quits_once_written() {
        let mut app = human(1);
        update(&mut app, key(KeyCode::Char('a')));
        update(&mut app, key(KeyCode::Char('q')));
        update(&mut app, key(KeyCode::Char('s')));
        let effects = update(&mut app, key(KeyCode::Enter));
        assert!(written(&effects, "saves/session.toml").is_some());
        assert!(!app.quit, "not before the file is written");
        let saved = |result| Msg::Saved {
            save: SaveKind::User { then_quit: true },
            path: "saves/session.toml".into(),
            result,
        };
        update(
            &mut app,
            saved(Err(crate::files::FileError::Io(std::io::Error::other(
                "disk full",
            )))),
        );
        assert!(!app.quit);
        assert_eq!(app.message, "saves/session.toml: cannot save: disk full");
        update(&mut app, saved(Ok(())));
        assert!(app.quit);
    }

    #[test]
    fn tui_autosaves_at_every_episode_end_and_after_a_fast_forward() {
        let mut app = oracle(1);
        let mut autosaves = Vec::new();
        for _ in 0..200 {
            if app.mode() == Mode::Watch {
                break;
            }
            let effects = update_learning(&mut app, Msg::Tick);
            autosaves.extend(written(&effects, crate::save::AUTOSAVE));
        }
        // the taught episode's end: resumed, it starts the next episode
        assert_eq!(autosaves.len(), 1);
        let resumed = crate::save::from_toml(&autosaves[0], "autosave").unwrap();
        assert_eq!((resumed.episode(), resumed.steps_in_episode()), (1, 0));
        update(&mut app, key(KeyCode::Char('f')));
        let mut during = 0;
        let mut last = None;
        let mut ticks = 0;
        while app.fast_forward.is_some() {
            ticks += 1;
            assert!(ticks < 10_000);
            let effects = update_learning(&mut app, Msg::Tick);
            if app.fast_forward.is_some() {
                during += written(&effects, crate::save::AUTOSAVE).iter().count();
            } else {
                last = written(&effects, crate::save::AUTOSAVE);
            }
        }
        assert_eq!(during, 0, "a fast-forward autosaves at its end only");
        let resumed = crate::save::from_toml(&last.expect("autosaved at the end"), "a").unwrap();
        assert_eq!(resumed.episode(), app.session.episode());
    }

    #[test]
    fn tui_a_save_picked_from_the_list_replaces_the_session() {
        let mut trained = oracle(1);
        train_and_run(&mut trained, 3).unwrap();
        let saved = crate::save::to_toml(&trained.session);
        let mut app = human(1);
        let saves: Vec<std::path::PathBuf> = vec!["saves/a.toml".into(), "saves/b.toml".into()];
        app.overlay = Some(Overlay::Pick { saves, selected: 0 });
        update(&mut app, key(KeyCode::Down));
        update(&mut app, key(KeyCode::Down));
        let effects = update(&mut app, key(KeyCode::Enter));
        assert!(
            matches!(&effects[..], [Effect::Load(p)] if p == std::path::Path::new("saves/b.toml"))
        );
        let session = crate::save::from_toml(&saved, "saves/b.toml").unwrap();
        update(
            &mut app,
            Msg::Loaded("saves/b.toml".into(), Box::new(Ok(session))),
        );
        assert_eq!(crate::save::to_toml(&app.session), saved);
        assert_eq!(app.mode(), Mode::Watch);
        assert!(
            app.message.starts_with("resumed saves/b.toml at episode 5"),
            "{}",
            app.message
        );
        // a file that does not load says why and changes nothing
        let before = crate::save::to_toml(&app.session);
        update(
            &mut app,
            Msg::Loaded(
                "x.toml".into(),
                Box::new(Err(crate::save::SaveError {
                    file: "x.toml".into(),
                    line: Some(3),
                    message: "bad".into(),
                })),
            ),
        );
        assert_eq!(app.message, "x.toml:3: bad");
        assert_eq!(crate::save::to_toml(&app.session), before);
    }
}
