//! The app's state: the session and everything the screen shows beside it. Changed only
//! by [`crate::tui::update()`]; read by [`crate::tui::view`].

use crate::agent::{
    AgentKind, Controller, DecisionView, EpisodeRow, EpisodeTrace, Phase, Question, Session,
    SessionConfig, StepReport, Why,
};
use crate::domain::{Action, Layout, REWARD_WRONG_DROP, StartMode, State, Thing};
use crate::instruct::{Instruction, TeacherKind, pi_reading};
use crate::save::autosaves::Summary;
use crate::tui::theme::Theme;
use crate::tui::view::room::thing_at;
use std::path::PathBuf;
use std::time::{Duration, SystemTime};

/// What `sorter tui` was asked for.
#[derive(Clone, Debug)]
pub struct Options {
    pub layout: Layout,
    pub seed: u64,
    pub train_episodes: u32,
    pub teacher: TeacherKind,
    pub confidence: Option<crate::agent::ConfidenceKind>,
    pub ascii: bool,
    /// Clicks point and the wheel scrolls (off: the terminal selects text as usual).
    pub mouse: bool,
    /// A session file to resume, or a folder of them to pick from.
    pub load: Option<PathBuf>,
    /// Questions the robot may ask the person after the teaching (`--ask-budget`; 0
    /// never asks), for a new session and a loaded one alike.
    pub ask_budget: u32,
}

impl Options {
    /// `sorter` with no arguments: the classic room, a human teaches 6 episodes.
    pub fn defaults() -> Options {
        Options {
            layout: Layout::classic(),
            seed: 1,
            train_episodes: 6,
            teacher: TeacherKind::Human,
            confidence: None,
            ascii: false,
            mouse: true,
            load: None,
            ask_budget: 0,
        }
    }
}

/// Steps per second of the animation (running, automatic teaching).
pub const SPEEDS: [u32; 10] = [1, 2, 4, 8, 16, 32, 64, 128, 256, 512];
pub const DEFAULT_SPEED: usize = 2;
/// Episodes of one fast-forward.
pub const FAST_FORWARD: u32 = 100;
/// Episodes the teacher takes back with `t`.
pub const TEACH_MORE: u32 = 1;
/// Frames per second at most while animating.
const MAX_FPS: u64 = 30;

/// Which part of the session the screen is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Training: the teacher instructs (by keys, or automatically).
    Teach,
    /// Between the phases: the models are being learned.
    Learn,
    /// After training: the robot decides by arbitration.
    Watch,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Overlay {
    Help,
    Formulas,
    /// `s`: the name to save under (in `saves/`), being typed; the app quits once saved
    /// when `then_quit` (asked from the quit question).
    SaveAs {
        name: String,
        then_quit: bool,
    },
    /// q or Esc with work not saved: save, quit anyway, or go back.
    ConfirmQuit,
    /// `--load FOLDER`: the saves found there (newest first), the one selected, and when
    /// the list was read (the ages shown are counted to it).
    Pick {
        saves: Vec<Summary>,
        selected: usize,
        at: SystemTime,
    },
    /// A new session's first screen, when an earlier session's autosave is there: resume
    /// it (Enter) or start afresh (Esc).
    Offer {
        save: Summary,
        at: SystemTime,
    },
    /// `h`: the finished episodes, newest first, `selected` counted in the list shown
    /// (`x`: only those with a wrong drop).
    History {
        wrong_only: bool,
        selected: usize,
    },
    /// An episode of the history opened at a step (Enter in the list); `list` is the
    /// history view to go back to.
    Replay {
        episode: u32,
        step: usize,
        list: (bool, usize),
    },
    /// `w`: why the decision shown at the current state would go as it does.
    Why,
}

/// On small terminals the panels after training become tabs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tab {
    Room,
    Plots,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Learning {
    pub stage: String,
    pub fraction: f64,
    /// Relearning from what the robot earned: a run or fast-forward goes on afterwards.
    pub relearning: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FastForward {
    pub done: u32,
    pub total: u32,
}

/// What the episode plot shows (`g` switches).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotKind {
    /// Steps per episode over the optimum from its start, truncated episodes marked.
    Length,
    /// Return per episode minus the optimal return from its start, wrong drops marked.
    Return,
}

/// The robot's question on screen, waiting for the person's answer: the run or
/// fast-forward it stopped goes on once it is answered.
#[derive(Clone, Debug, PartialEq)]
pub struct Asked {
    pub question: Question,
    /// The person said no (`n`): the robot asks where the carried object goes instead.
    pub said_no: bool,
    pub was_running: bool,
    pub fast_forward: Option<FastForward>,
}

impl Asked {
    /// The question as the robot words it now: its own, or after a no, where to point.
    pub fn text(&self) -> String {
        if self.said_no {
            self.question.where_text()
        } else {
            self.question.text()
        }
    }
}

/// The last step, as the status line tells it.
#[derive(Clone, Debug, PartialEq)]
pub struct LastStep {
    pub action: String,
    pub by: Controller,
    pub reward: f64,
    /// A Drop into a basket of another colour.
    pub wrong_drop: bool,
}

/// The end of an episode, held on screen until the next key: its last room and its row.
#[derive(Clone, Debug, PartialEq)]
pub struct Held {
    pub state: State,
    pub row: EpisodeRow,
}

/// The episode the screen shows: the one that just ended while its end is held, else the
/// one under way. The status line and the side panel both read it, so that they never
/// show two episodes at once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeShown {
    pub episode: u32,
    pub phase: Phase,
    pub ret: f64,
    pub optimal_return: f64,
    pub wrong_drops: u32,
    pub steps: u32,
    pub optimal_steps: u32,
    pub truncated: bool,
    /// It is over (its end is held on screen).
    pub over: bool,
}

/// `1 step`, `2 steps`.
pub fn count(n: u64, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// `1 step/s`, `4 steps/s`.
pub fn per_second(n: u32) -> String {
    format!("{}/s", count(n.into(), "step"))
}

/// The app: the session, and what the screen shows beside it (the pointer, the window
/// open, the last message, the episode end held on screen).
pub struct App {
    pub session: Session,
    pub theme: Theme,
    /// The position under the pointer.
    pub pointer: usize,
    pub overlay: Option<Overlay>,
    pub tab: Tab,
    pub plot: PlotKind,
    /// Steps are taken on animation ticks.
    pub running: bool,
    /// The oracle teaches the rest of the training (`o`).
    pub oracle_rest: bool,
    pub speed: usize,
    pub fast_forward: Option<FastForward>,
    /// The robot's question waiting for the person's answer (`--ask-budget`).
    pub asked: Option<Asked>,
    pub learning: Option<Learning>,
    pub last: Option<LastStep>,
    /// The arbitration at the current state (cached: computing it runs inference).
    pub decision: Option<DecisionView>,
    /// Why: the current decision's explanation (`w`), or the replayed step's; computed
    /// when it is asked for, never by the view.
    pub why: Option<Why>,
    /// The replay shows the explanation below the step (`w` in replay).
    pub replay_why: bool,
    /// One line of feedback: what just happened, or why a key did nothing. Cleared on
    /// every key.
    pub message: String,
    /// A message that is bad news (a truncated episode, a wrong drop): drawn in red while
    /// it is the message shown.
    pub alert: Option<String>,
    /// The last episode's end, shown until the next key (or the next step of a run).
    pub held: Option<Held>,
    pub quit: bool,
    /// Animation ticks so far (the spinner).
    pub ticks: u64,
    /// Scroll offset of the formulas overlay.
    pub scroll: u16,
    /// Sideways scroll of the formulas overlay, in columns (long formulas at 60x18).
    pub hscroll: u16,
    /// Times the models were learned.
    pub rounds: u32,
    /// The state changed since `decision` was computed.
    pub stale: bool,
    /// Where `s` saves: the file loaded or last saved to.
    pub save_path: Option<PathBuf>,
    /// The session changed since it was last saved by `s` (q and Esc ask before quitting).
    pub unsaved: bool,
    /// The session changed since the last autosave.
    pub changed: bool,
    /// Where this session autosaves: a file of its own (`saves/autosave/<start>.toml` in
    /// the local app), so that no session overwrites another's.
    pub autosave: PathBuf,
    /// How the last autosave went (None: none was written since the session started or
    /// was loaded).
    pub autosaved: Option<Result<(), String>>,
    /// The episode the last autosave was taken at (autosaves happen at episode ends).
    pub autosaved_episode: u32,
    /// When the last autosave was asked for (a run autosaves at most every few seconds).
    pub autosaved_at: Option<std::time::Instant>,
}

impl App {
    pub fn new(options: Options) -> App {
        let mut config = SessionConfig::new(
            options.layout,
            AgentKind::If,
            StartMode::Random,
            options.seed,
        );
        config.train_episodes = options.train_episodes;
        config.teacher = options.teacher;
        config.ask_budget = options.ask_budget;
        if let Some(c) = options.confidence {
            config.confidence = c;
        }
        App::resume(Session::new(config), options.ascii, None)
    }

    /// The app around a session (a fresh one, or one loaded from `save_path`).
    pub fn resume(session: Session, ascii: bool, save_path: Option<PathBuf>) -> App {
        // an automatic teacher starts teaching at once; a resumed run waits for a key
        let running = session.teacher() != TeacherKind::Human && session.phase() == Phase::Train;
        let autosaved_episode = session.episode();
        let rounds = session.learnings();
        let mut app = App {
            session,
            theme: Theme::from_env(ascii),
            pointer: 0,
            overlay: None,
            tab: Tab::Room,
            plot: PlotKind::Length,
            running,
            oracle_rest: false,
            speed: DEFAULT_SPEED,
            fast_forward: None,
            asked: None,
            learning: None,
            last: None,
            decision: None,
            why: None,
            replay_why: false,
            message: String::new(),
            alert: None,
            held: None,
            quit: false,
            ticks: 0,
            scroll: 0,
            hscroll: 0,
            rounds,
            stale: false,
            save_path,
            unsaved: false,
            changed: false,
            autosave: PathBuf::from(crate::save::AUTOSAVE),
            autosaved: None,
            autosaved_episode,
            autosaved_at: None,
        };
        app.refresh_decision();
        app.message = match &app.save_path {
            Some(p) => format!(
                "resumed {} at episode {}, step {}",
                p.display(),
                app.session.episode() + 1,
                app.session.steps_in_episode()
            ),
            None => app.welcome(),
        };
        app
    }

    /// Swaps in a loaded session, keeping the screen's settings (the questions the robot
    /// may ask among them) and where it autosaves.
    pub fn load(&mut self, mut session: Session, path: PathBuf) {
        session.set_ask_budget(self.session.config().ask_budget);
        let ascii = self.theme.ascii;
        let autosave = std::mem::take(&mut self.autosave);
        *self = App::resume(session, ascii, Some(path));
        self.autosave = autosave;
        self.autosave_in_loaded();
    }

    /// A loaded autosave goes on autosaving in its own file: it is the same session going
    /// on. A session loaded from any other save autosaves in this app's own file.
    pub fn autosave_in_loaded(&mut self) {
        if let Some(path) = &self.save_path
            && crate::save::autosaves::in_autosave_folder(path)
        {
            self.autosave = path.clone();
        }
    }

    fn welcome(&self) -> String {
        match self.mode() {
            Mode::Teach if self.automatic_teacher() => {
                format!(
                    "the {} teacher is teaching; r pauses",
                    self.session.teacher()
                )
            }
            Mode::Teach => "teach: the arrows move the pointer, Enter points at a thing".into(),
            _ => String::new(),
        }
    }

    pub fn mode(&self) -> Mode {
        if self.learning.is_some() || self.session.needs_model_learning() {
            Mode::Learn
        } else if self.session.phase() == Phase::Train {
            Mode::Teach
        } else {
            Mode::Watch
        }
    }

    /// The training plays itself: an automatic teacher, or the oracle after `o`.
    pub fn automatic_teacher(&self) -> bool {
        self.session.teacher() != TeacherKind::Human || self.oracle_rest
    }

    pub fn steps_per_second(&self) -> u32 {
        SPEEDS[self.speed.min(SPEEDS.len() - 1)]
    }

    /// Time to the next animation tick; `None` when nothing animates and the app only
    /// waits for keys.
    pub fn tick_interval(&self) -> Option<Duration> {
        if self.quit || matches!(self.overlay, Some(Overlay::Offer { .. })) {
            None
        } else if self.fast_forward.is_some() {
            Some(Duration::from_millis(1))
        } else if self.learning.is_some() {
            Some(Duration::from_millis(100))
        } else if self.running && self.mode() != Mode::Learn {
            let ms = (1000 / u64::from(self.steps_per_second())).max(1000 / MAX_FPS);
            Some(Duration::from_millis(ms))
        } else {
            None
        }
    }

    /// Steps one animation tick takes at the current speed.
    pub fn steps_per_tick(&self) -> u32 {
        let sps = u64::from(self.steps_per_second());
        let ms = (1000 / sps).max(1000 / MAX_FPS);
        ((sps * ms).div_ceil(1000)).max(1) as u32
    }

    /// Layout coordinates of the positions.
    pub fn points(&self) -> Vec<(f64, f64)> {
        self.session
            .layout()
            .positions
            .iter()
            .map(|p| (p.x, p.y))
            .collect()
    }

    /// The thing under the pointer.
    pub fn pointed_thing(&self) -> Option<Thing> {
        thing_at(self.session.state(), self.pointer)
    }

    /// A person is asked, and may point to answer.
    pub fn pointing(&self) -> bool {
        self.asked.is_some() && self.held.is_none()
    }

    /// What Enter would do now: the pi reading of pointing at the thing under the pointer.
    pub fn enter_preview(&self) -> Option<String> {
        let t = self.pointed_thing()?;
        let state = self.session.state();
        pi_reading(state, Instruction::Point(t)).map(|a| a.describe(state))
    }

    /// Records a step for the status line and refreshes the cached decision.
    pub fn record(&mut self, report: &StepReport) {
        self.stale = true;
        self.unsaved = true;
        self.changed = true;
        self.last = Some(LastStep {
            action: report.action.describe(&report.before),
            by: report.chosen_by,
            reward: report.outcome.reward,
            wrong_drop: report.action == Action::Drop && report.outcome.reward == REWARD_WRONG_DROP,
        });
        self.held = report.finished.clone().map(|row| Held {
            state: report.outcome.state,
            row,
        });
        if let Some(Held { row, .. }) = &self.held {
            self.message = episode_end(row);
            if row.truncated || row.wrong_drops > 0 {
                self.alert = Some(self.message.clone());
            }
        }
    }

    /// Whether `message` is bad news, to be drawn in red.
    pub fn alerting(&self) -> bool {
        self.alert.as_deref() == Some(self.message.as_str())
    }

    /// The room on screen: the last episode's end while it is held, else the session's.
    pub fn room(&self) -> &State {
        self.held
            .as_ref()
            .map_or(self.session.state(), |h| &h.state)
    }

    /// The episode on screen (see [`EpisodeShown`]).
    pub fn episode_shown(&self) -> EpisodeShown {
        let s = &self.session;
        match &self.held {
            Some(Held { row, .. }) => EpisodeShown {
                episode: row.episode,
                phase: row.phase,
                ret: row.ret,
                optimal_return: row.optimal_return,
                wrong_drops: row.wrong_drops,
                steps: row.steps,
                optimal_steps: row.optimal_steps,
                truncated: row.truncated,
                over: true,
            },
            None => EpisodeShown {
                episode: s.episode(),
                phase: s.phase(),
                ret: s.episode_return(),
                optimal_return: s.optimal_return(),
                wrong_drops: s.episode_wrong_drops(),
                steps: s.steps_in_episode(),
                optimal_steps: s.optimal_steps(),
                truncated: false,
                over: false,
            },
        }
    }

    /// Lets go of the episode end held on screen: the room, the panels and `Last:` all go
    /// on to the episode under way, of which no step is taken yet.
    pub fn let_go(&mut self) {
        if self.held.take().is_some() {
            self.last = None;
        }
    }

    /// Recomputes the arbitration shown in the confidence bars (after training only), and
    /// its explanation when it is shown.
    pub fn refresh_decision(&mut self) {
        self.stale = false;
        self.decision = if self.mode() == Mode::Watch {
            self.session.decision_view()
        } else {
            None
        };
        self.refresh_why();
    }

    /// The explanation the open window shows: the current decision's (`w`) or the
    /// replayed step's (`w` in replay); none otherwise.
    pub fn refresh_why(&mut self) {
        self.why = match &self.overlay {
            Some(Overlay::Why) => self.decision.as_ref().map(|view| {
                let state = self.session.state();
                let q = crate::agent::q_in_play(self.session.q(), state);
                let rule = self.session.config().confidence.tie_rule();
                crate::agent::explain_decision(self.session.models(), &q, state, view, rule)
            }),
            Some(Overlay::Replay { episode, step, .. }) if self.replay_why => self
                .session
                .trace(*episode)
                .and_then(|t| t.replay().get(*step).cloned())
                .and_then(|r| self.session.explain_replayed(&r)),
            _ => None,
        };
    }

    /// The finished episodes the history view lists, newest first.
    pub fn history_rows(&self, wrong_only: bool) -> Vec<&EpisodeRow> {
        self.session
            .history()
            .iter()
            .rev()
            .filter(|r| !wrong_only || r.wrong_drops > 0)
            .collect()
    }

    /// The episode being replayed, with the step shown.
    pub fn replayed(&self) -> Option<(&EpisodeTrace, usize)> {
        match &self.overlay {
            Some(Overlay::Replay { episode, step, .. }) => {
                self.session.trace(*episode).map(|t| (t, *step))
            }
            _ => None,
        }
    }
}

/// The line at an episode's end: return and wrong drops first (steps cannot see a drop
/// into the wrong basket), a truncation and wrong drops in capitals.
pub fn episode_end(row: &EpisodeRow) -> String {
    let head = format!("episode {} ({}) over: ", row.episode + 1, row.phase);
    let ret = format!(
        "return {} of {} ({:.0}%)",
        row.ret,
        row.optimal_return,
        100.0 * row.ret / row.optimal_return
    );
    let wrong = count(row.wrong_drops.into(), "wrong drop");
    let wrong = if row.wrong_drops > 0 {
        wrong.to_uppercase()
    } else {
        wrong
    };
    if row.truncated {
        format!(
            "{head}TRUNCATED at {} steps, room unsorted, {ret}, {wrong} (optimal {} steps)",
            row.steps, row.optimal_steps
        )
    } else {
        format!(
            "{head}{ret}, {wrong}, {} (optimal {})",
            count(row.steps.into(), "step"),
            row.optimal_steps
        )
    }
}
