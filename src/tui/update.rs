//! Events to state changes: [`update`] applies a message (a key's [`Command`], a tick, a
//! worker's answer) to the app and returns the work the event loop must do for it
//! ([`Effect`]: learn the models on a worker thread, write a session file, read one). It
//! never touches the terminal nor a file itself.

use crate::agent::{Controller, Phase, Session, StepReport};
use crate::instruct::{Instruction, LearningJob, Models};
use crate::mln::MlnError;
use crate::tui::app::{
    App, FAST_FORWARD, FastForward, Learning, Mode, Overlay, SPEEDS, TEACH_MORE, Tab, count,
    per_second,
};
use crate::tui::geometry::{Dir, neighbour};
use crate::tui::keys::{Command, ReplayMove, command};
use crate::tui::save_prompt;
use asking::{WAITING, answer, answered, pose, prompt};
use ratatui::crossterm::event::{KeyEvent, MouseEvent};
use ratatui::layout::Rect;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Everything the event loop feeds the app.
pub enum Msg {
    Key(KeyEvent),
    /// A click or a turn of the wheel on a screen of this area (where things are drawn
    /// depends on it).
    Mouse(MouseEvent, Rect),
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

/// Columns a long formula moves by on left or right.
const SIDEWAYS: u16 = 8;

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

/// Applies a message; returns the work the event loop must do.
pub fn update(app: &mut App, msg: Msg) -> Vec<Effect> {
    let mut effects = Vec::new();
    match msg {
        Msg::Key(key) => {
            // every key clears the last message: what it does says something new
            app.message.clear();
            let automatic = app.automatic_teacher();
            let asked = app.asked.is_some();
            match command(key, app.mode(), automatic, app.overlay.as_ref(), asked) {
                Some(c) => effects.extend(apply(app, c)),
                None if app.mode() == Mode::Learn => {
                    app.message = "the models are being learned: a moment (q quits)".into();
                }
                None if asked => {
                    let name = key.code.to_string();
                    app.message = format!("{} does nothing here: {WAITING}", name.escape_debug());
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
        Msg::Mouse(event, screen) => {
            let commands = crate::tui::mouse::commands(app, event, screen);
            if crate::tui::mouse::is_click(&event) {
                app.message.clear();
            }
            for c in commands {
                effects.extend(apply(app, c));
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
                    // right after the teaching an automatic teacher is asked the review's
                    // questions; their answers make the models due again, and the next
                    // learning goes to the worker as this one did
                    app.session.review_round();
                    app.rounds += 1;
                    if relearning {
                        app.message = "models relearned from the robot's own rewards".into();
                    } else {
                        // the training's last room was shown while learning: let go of it
                        app.running = false;
                        app.let_go();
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
    if app.message.is_empty()
        && let Some(asked) = &app.asked
    {
        app.message = prompt(asked);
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
        path: app.autosave.clone(),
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
        (SaveKind::Auto, Ok(())) => app.autosaved = Some(Ok(())),
        (SaveKind::Auto, Err(e)) => {
            app.message = format!("{}: cannot autosave: {e}", path.display());
            app.autosaved = Some(Err(e.to_string()));
        }
    }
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
        C::Save => save_prompt::open(app),
        C::Input(ch) => save_prompt::type_char(app, ch),
        C::Erase => save_prompt::erase(app),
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
                app.hscroll = 0;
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
        C::ScrollLeft => app.hscroll = app.hscroll.saturating_sub(SIDEWAYS),
        C::ScrollRight => app.hscroll = app.hscroll.saturating_add(SIDEWAYS),
        C::Move(_) | C::Aim(_) | C::Point | C::Say(_) | C::Act | C::Step | C::FinishEpisode
            if app.held.is_some() =>
        {
            // a key that acts on the room first lets go of the last episode's end
            app.overlay = None;
            app.let_go();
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
        Some(Overlay::Pick {
            saves, selected, ..
        }) => *selected = moved(*selected, saves.len()),
        Some(Overlay::History { selected, .. }) => *selected = moved(*selected, listed),
        _ if down => app.scroll = app.scroll.saturating_add(1),
        _ => app.scroll = app.scroll.saturating_sub(1),
    }
}

/// Enter in the save prompt (save under the name) or in the list of saves (load it).
fn confirm(app: &mut App) -> Option<Effect> {
    match app.overlay.take() {
        Some(Overlay::SaveAs { name, then_quit }) => save_prompt::confirm(app, name, then_quit),
        Some(Overlay::Pick {
            saves, selected, ..
        }) => saves.get(selected).map(|s| Effect::Load(s.path.clone())),
        Some(Overlay::Offer { save, .. }) => Some(Effect::Load(save.path)),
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
            app.message = app.session.not_kept(e).to_string();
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
        C::Step | C::FinishEpisode | C::RunPause | C::FastForward if app.asked.is_some() => {
            app.message = WAITING.into();
        }
        C::Yes => {
            if let Some(asked) = &app.asked {
                let yes = asked.question.yes();
                answer(app, yes);
            }
        }
        C::No => {
            if let Some(asked) = &mut app.asked {
                asked.said_no = true;
            }
        }
        C::LetItDecide => {
            let r = app.session.decline_question();
            answered(app, &r);
        }
        C::Move(dir) => move_pointer(app, dir),
        C::Aim(position) => app.pointer = position,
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
        if app.asked.is_some() {
            break;
        }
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
/// A question of the robot's waiting is dropped: the teaching answers it better.
fn teach_more(app: &mut App) {
    app.running = false;
    app.fast_forward = None;
    app.asked = None;
    app.session.teach_more(TEACH_MORE);
    app.stale = true;
    app.running = app.automatic_teacher();
    app.message = format!(
        "teach {TEACH_MORE} more episode: arrows, Enter, p, d (the models are learned again after)"
    );
}

/// A teacher's gesture, or the answer to the robot's question; a refused one changes
/// nothing and says why.
fn instruct(app: &mut App, i: Instruction) {
    if app.asked.is_some() {
        return answer(app, i);
    }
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
        Mode::Watch if pose(app) => {}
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
                app.fast_forward = Some(ff);
                if pose(app) {
                    return;
                }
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
            if app.mode() != mode || app.asked.is_some() {
                break;
            }
            one_step(app);
        }
    }
}

mod asking;
#[cfg(test)]
pub(crate) mod asking_tests;
#[cfg(test)]
mod tests;
