//! A session runs Algorithm 1 one option at a time: the training phase (the teacher
//! instructs, both readings are stored, the pi reading is executed, the Q-learners update),
//! model learning, and the post-training phase (the most confident model acts, the
//! Q-learners keep updating). The TUI and the experiment runner drive the same `Session`.

use super::confidence::{
    ConfidenceKind, Evidence, VETO_BELOW, allowed, arbitrate, arbitrate_drawn,
};
use crate::domain::{
    Action, ActionSet, Env, Layout, Outcome, StartMode, StartSchedule, State, Thing,
    optimal_return, optimal_steps,
};
use crate::instruct::{
    Instruction, ModelOutputs, Models, PhiExample, PiExample, PiForm, Teacher, TeacherKind,
    TrainingData, Verdict, phi_key, phi_reading, pi_reading,
};
use crate::mln::StructureOptions;
use crate::rl::{QConfig, QLearner};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rustc_hash::FxHashMap;
use std::collections::VecDeque;
use std::fmt;
use std::sync::Arc;

mod ask;
mod checks;
mod compact;
mod decide;
mod file;
mod learn;
mod memory;
mod resume;
mod trace;
mod trace_file;

use super::kinds::{AgentKind, Controller, Phase};
pub use ask::{ASK_BELOW, Question};
pub use file::{Bulk, BulkList, FORMAT_VERSION, Invalid, Lines, SessionFile};
pub use memory::{DEFAULT_MAX_MEMORY, DEFAULT_MAX_Q_MEMORY, HISTORY_ROW_BYTES, NotKept};
pub use records::{DecisionStats, DecisionView, EpisodeRow, ModelView, Refused, StepReport};
pub use trace::{EpisodeTrace, ReplayStep, TraceStep, room_text};

mod records;

#[derive(Clone, Debug)]
pub struct SessionConfig {
    pub layout: Layout,
    pub agent: AgentKind,
    pub start: StartMode,
    pub seed: u64,
    pub q: QConfig,
    /// Instructed episodes before the models are learned (the paper: 6).
    pub train_episodes: u32,
    pub teacher: TeacherKind,
    pub confidence: ConfidenceKind,
    /// Temperature of the softmax that turns Q-values into a distribution.
    pub q_temperature: f64,
    pub structure: StructureOptions,
    pub pi_form: PiForm,
    /// Rewards label options and the models are relearned from them (see `Session::label`);
    /// false learns from the teacher alone, once, as the paper.
    pub learn_from_rewards: bool,
    /// Explain every post-training decision in its `StepReport` (`Why`): read-only, so it
    /// changes no decision; a display choice, not saved with the session.
    pub explain: bool,
    /// Keep every episode's trace for replay (`Session::trace`). Read-only too; the
    /// experiments, which never replay, leave it off to save the memory.
    pub replays: bool,
    /// Questions the robot may put to the teacher in this run (`ask.rs`); 0 never asks.
    /// A setting of the run, like `explain`, not saved with the session.
    pub ask_budget: u32,
    /// Most bytes the history and the replays take together (`memory.rs`): the oldest
    /// replays are dropped beyond it. Not saved: a loaded session takes the bound of the
    /// program that loads it.
    pub max_memory: usize,
    /// Most bytes each Q-table's rows take (`rl::table`): the least updated states are
    /// forgotten beyond it. Not saved, as `max_memory`.
    pub max_q_memory: usize,
}

impl SessionConfig {
    /// The paper's set-up (6 oracle-taught episodes) with the default confidence measure
    /// and the instruction models' structure search.
    pub fn new(layout: Layout, agent: AgentKind, start: StartMode, seed: u64) -> SessionConfig {
        SessionConfig {
            layout,
            agent,
            start,
            seed,
            q: QConfig::default(),
            train_episodes: 6,
            teacher: TeacherKind::Oracle,
            confidence: ConfidenceKind::DEFAULT,
            q_temperature: 2.0,
            structure: crate::instruct::structure_options(),
            pi_form: PiForm::PerOption,
            learn_from_rewards: true,
            explain: false,
            replays: true,
            ask_budget: 0,
            max_memory: DEFAULT_MAX_MEMORY,
            max_q_memory: DEFAULT_MAX_Q_MEMORY,
        }
    }
}

/// Episode `episode` counted from the end of the training (`None` during it): the start
/// schedule's blocks hold episodes of the robot alone.
pub(crate) fn after_training(episode: u32, train_until: u32) -> Option<u32> {
    episode.checked_sub(train_until)
}

fn slot(c: Controller) -> usize {
    match c {
        Controller::Pi => 0,
        Controller::Phi => 1,
        Controller::Q | Controller::Teacher => 2,
    }
}

/// Running counts of the episode in progress.
#[derive(Clone, Debug, Default)]
struct Tally {
    steps: u32,
    ret: f64,
    wrong_drops: u32,
    duration: f64,
    by: [u32; 3],
    /// The options taken from each state so far: the world is deterministic, so taking
    /// one again on coming back repeats the cycle that led back.
    taken: FxHashMap<u128, ActionSet>,
}

/// Most examples the robot earns itself, so that relearning stays bounded.
pub const MAX_EARNED: usize = 1000;
/// Surprising bonuses earned before the models are learned again for them.
pub const BONUS_BATCH: u32 = 10;

/// Independent random streams, so that changing one use never shifts another's draws.
const STREAM_ENV: u64 = 1;
const STREAM_START: u64 = 2;
const STREAM_AGENT: u64 = 3;
const STREAM_TEACHER: u64 = 4;
/// Tie-breaking draws of the post-training decisions, one block of words per decision.
const STREAM_TIES: u64 = 5;

fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// How an option came to be chosen, as the trace records it.
enum Decided {
    Taught(Instruction),
    /// The Q-learner alone (training with a human teacher, or the Q agent), with the
    /// values it chose from.
    Alone(Vec<(Action, f64, u32)>),
    Arbitrated(DecisionView, Vec<(Action, f64, u32)>),
}

/// The projected learner's last step, waiting for the next binding to bootstrap from.
#[derive(Clone, Copy, Debug)]
struct PendingPhi {
    key: u128,
    action: Action,
    reward: f64,
    tau: f64,
}

#[derive(Clone)]
pub struct Session {
    config: SessionConfig,
    env: Env,
    schedule: StartSchedule,
    start_rng: ChaCha8Rng,
    agent_rng: ChaCha8Rng,
    teacher: Teacher,
    q: QLearner,
    phi_q: QLearner,
    data: TrainingData,
    models: Option<Models>,
    /// The models learned before the current ones, oldest first, kept for replay's
    /// explanations (`models_at`); shared between copies of the session.
    earlier_models: Vec<Arc<Models>>,
    /// Bumped at every change of the training data; the models are current when they were
    /// learned at the same version.
    data_version: u64,
    models_version: u64,
    /// Earned examples not yet counted as a change of the data (see `BONUS_BATCH`).
    unlearned_bonuses: u32,
    learnings: u32,
    /// The pi model's distribution and the binding per state (both fixed once learned).
    /// The models' outputs at every state met since they were learned.
    outputs: FxHashMap<u128, ModelOutputs>,
    /// The teacher's Phi reading in force (spoken words keep the last one).
    binding: Option<Thing>,
    pending_phi: Option<PendingPhi>,
    train_until: u32,
    episode: u32,
    episode_phase: Phase,
    optimal: u32,
    optimal_return: f64,
    tally: Tally,
    history: Vec<EpisodeRow>,
    /// The finished episodes' traces, by episode (those recorded: see `replays`), the
    /// oldest dropped first beyond `max_memory`.
    traces: VecDeque<EpisodeTrace>,
    /// Bytes the traces take (`EpisodeTrace::heap_bytes`).
    trace_bytes: usize,
    /// The episodes below this one had their traces dropped to keep the bound.
    replays_dropped: u32,
    /// The first rows of the history were in the room this session was taught in.
    earlier_rows: u32,
    /// The episode in progress, when it is recorded from its start.
    trace: Option<EpisodeTrace>,
    stats: DecisionStats,
    asking: ask::Asking,
}

impl Session {
    pub fn new(config: SessionConfig) -> Session {
        let env = Env::with_rng(config.layout.clone(), stream(config.seed, STREAM_ENV));
        let mut s = Session {
            env,
            schedule: StartSchedule::new(config.start, &config.layout),
            start_rng: stream(config.seed, STREAM_START),
            agent_rng: stream(config.seed, STREAM_AGENT),
            teacher: Teacher::new(config.teacher, stream(config.seed, STREAM_TEACHER)),
            q: QLearner::new(config.q).bounded(config.max_q_memory),
            phi_q: QLearner::new(config.q).bounded(config.max_q_memory),
            data: TrainingData::default(),
            models: None,
            earlier_models: Vec::new(),
            data_version: 0,
            models_version: 0,
            unlearned_bonuses: 0,
            learnings: 0,
            outputs: FxHashMap::default(),
            binding: None,
            pending_phi: None,
            train_until: config.train_episodes,
            episode: 0,
            episode_phase: Phase::Train,
            optimal: 0,
            optimal_return: 0.0,
            tally: Tally::default(),
            history: Vec::new(),
            traces: VecDeque::new(),
            trace_bytes: 0,
            replays_dropped: 0,
            earlier_rows: 0,
            trace: None,
            stats: DecisionStats::default(),
            asking: ask::Asking::default(),
            config,
        };
        s.begin_episode();
        s
    }

    /// This session as `agent` deciding by `confidence` from now on. Every agent of a seed
    /// sees the same training (the teacher gestures whatever the agent, and the models
    /// learn from that data alone), so an experiment teaches once and hands copies of the
    /// taught session to its agents: the same as teaching each of them separately.
    pub fn with_agent(mut self, agent: AgentKind, confidence: ConfidenceKind) -> Session {
        self.config.agent = agent;
        self.config.confidence = confidence;
        self
    }

    /// A new session in `layout` (with its own start schedule `start`) that keeps what
    /// this one was taught and learned relationally: the training data and the models.
    /// The Q-tables do not come along: they are keyed by this room's states.
    pub fn transfer(&self, layout: Layout, start: StartMode) -> Session {
        let mut config = self.config.clone();
        config.layout = layout;
        config.start = start;
        config.train_episodes = 0;
        let mut s = Session::new(config);
        s.data = self.data.clone();
        s.models = self.models.clone();
        s.earlier_models = self.earlier_models.clone();
        s.data_version = self.data_version;
        s.models_version = self.models_version;
        s.learnings = self.learnings;
        s
    }

    /// Puts the episodes of the session this one was transferred from before its own
    /// (numbered after them), so that its history reads from the first taught episode;
    /// the session's own count of episodes moves on with it, so that its save agrees.
    pub fn prepend_history(&mut self, earlier: &[EpisodeRow]) {
        let mut rows = earlier.to_vec();
        let offset = rows.len() as u32;
        self.episode += offset;
        self.train_until += offset;
        self.earlier_rows += offset;
        rows.extend(self.history.drain(..).map(|r| EpisodeRow {
            episode: r.episode + offset,
            ..r
        }));
        self.history = rows;
        // the earlier episodes were in another room: only this session's can be replayed
        for t in self.traces.iter_mut().chain(self.trace.as_mut()) {
            t.episode += offset;
        }
        if self.replays_dropped > 0 {
            self.replays_dropped += offset;
        }
        self.keep_within_bound();
    }

    fn begin_episode(&mut self) {
        let start = self.schedule.start(
            after_training(self.episode, self.train_until),
            &self.config.layout,
            &mut self.start_rng,
        );
        self.env.start(start);
        self.trace = self
            .config
            .replays
            .then(|| EpisodeTrace::new(self.episode, start));
        self.optimal = optimal_steps(&start);
        self.optimal_return = optimal_return(&start);
        self.tally = Tally::default();
        self.binding = None;
        self.episode_phase = self.phase();
    }

    /// Explain the decisions from now on (`SessionConfig::explain`), e.g. of a loaded save.
    pub fn set_explain(&mut self, on: bool) {
        self.config.explain = on;
    }

    pub fn config(&self) -> &SessionConfig {
        &self.config
    }
    pub fn state(&self) -> &State {
        self.env.state()
    }
    pub fn layout(&self) -> &Layout {
        &self.config.layout
    }
    /// Episodes finished so far.
    pub fn episode(&self) -> u32 {
        self.episode
    }
    pub fn steps_in_episode(&self) -> u32 {
        self.tally.steps
    }
    /// The return of the episode in progress so far.
    pub fn episode_return(&self) -> f64 {
        self.tally.ret
    }
    pub fn episode_wrong_drops(&self) -> u32 {
        self.tally.wrong_drops
    }
    /// The best return from the episode's start (`domain::optimal_return`).
    pub fn optimal_return(&self) -> f64 {
        self.optimal_return
    }
    pub fn optimal_steps(&self) -> u32 {
        self.optimal
    }
    pub fn q(&self) -> &QLearner {
        &self.q
    }
    pub fn history(&self) -> &[EpisodeRow] {
        &self.history
    }
    /// The finished episode `episode`'s trace, when it was recorded.
    pub fn trace(&self, episode: u32) -> Option<&EpisodeTrace> {
        let i = self
            .traces
            .binary_search_by_key(&episode, |t| t.episode)
            .ok()?;
        Some(&self.traces[i])
    }
    /// Every kept trace of a finished episode, in order.
    pub fn traces(&self) -> &VecDeque<EpisodeTrace> {
        &self.traces
    }
    /// The episode in progress so far, when it is recorded.
    pub fn current_trace(&self) -> Option<&EpisodeTrace> {
        self.trace.as_ref()
    }
    /// The models numbered `version` in the order they were learned (a trace's
    /// `TraceStep::models`): the current ones are the last.
    pub fn models_at(&self, version: u32) -> Option<&Models> {
        let v = version as usize;
        match v.cmp(&self.earlier_models.len()) {
            std::cmp::Ordering::Less => Some(&self.earlier_models[v]),
            std::cmp::Ordering::Equal => self.models.as_ref(),
            std::cmp::Ordering::Greater => None,
        }
    }
    /// Why the replayed decision `r` (of one of this session's traces) went as it did,
    /// explained with the models and Q-values it was taken with; none for a taught step.
    pub fn explain_replayed(&self, r: &ReplayStep<'_>) -> Option<super::Why> {
        let view = r.step.decision.as_ref()?;
        let models = r.step.models.and_then(|v| self.models_at(v));
        let rule = self.config.confidence.tie_rule();
        Some(super::explain_decision(
            models, &r.step.q, &r.before, view, rule,
        ))
    }
    pub fn stats(&self) -> &DecisionStats {
        &self.stats
    }
    pub fn models(&self) -> Option<&Models> {
        self.models.as_ref()
    }
    pub fn teacher(&self) -> TeacherKind {
        self.teacher.kind()
    }
    /// |D_pi|, |D_Phi|.
    pub fn dataset_sizes(&self) -> (usize, usize) {
        (self.data.pi.len(), self.data.phi.len())
    }
    /// Examples the robot earned itself (options its rewards labelled), and how many of
    /// the teacher's options were penalised.
    pub fn earned_sizes(&self) -> (usize, usize) {
        let penalised = self
            .data
            .pi
            .iter()
            .filter(|e| e.verdict == Verdict::Penalised)
            .count();
        (self.data.earned.len(), penalised)
    }

    pub fn phase(&self) -> Phase {
        if self.episode < self.train_until {
            Phase::Train
        } else {
            Phase::Test
        }
    }

    /// A teacher's gesture (training phase): both readings are stored, the pi reading is
    /// executed. Refused, changing nothing, when the pi reading is not admissible.
    pub fn instruct(&mut self, instruction: Instruction) -> Result<StepReport, Refused> {
        self.taught(instruction, Vec::new())
    }

    /// `instruct`, the step recording `questions`: the robot's question that the gesture
    /// answers (`answer_question`).
    fn taught(
        &mut self,
        instruction: Instruction,
        questions: Vec<Question>,
    ) -> Result<StepReport, Refused> {
        let before = *self.env.state();
        let action = pi_reading(&before, instruction).ok_or_else(|| match instruction {
            Instruction::Point(x) => Refused::NothingToDo(before.thing_name(x)),
            Instruction::Say(w) => Refused::NotPossible(format!("{w:?}")),
        })?;
        self.data.pi.push(PiExample {
            state: before,
            action,
            verdict: Verdict::Shown,
            taught: true,
        });
        self.data_version += 1;
        if let Some(x) = phi_reading(instruction) {
            self.data.phi.push(PhiExample {
                state: before,
                binding: x,
            });
            self.binding = Some(x);
        }
        let decided = Decided::Taught(instruction);
        Ok(self.execute(action, Controller::Teacher, decided, questions))
    }

    /// Takes one decision and executes it. Training: the automatic teacher instructs, or,
    /// with a human teacher, the Q-learner acts. After training: arbitration.
    pub fn step(&mut self) -> StepReport {
        let state = *self.env.state();
        if self.phase() == Phase::Train || self.episode_phase == Phase::Train {
            if let Some(i) = self.teacher.instruct(&state, &self.config.layout) {
                return self
                    .instruct(i)
                    .expect("automatic teachers gesture admissibly");
            }
            let seen = self.q_seen(&state);
            let action = self
                .q
                .act(state.key().0, state.admissible(), &mut self.agent_rng);
            return self.execute(action, Controller::Q, Decided::Alone(seen), Vec::new());
        }
        if self.config.agent == AgentKind::Q {
            // one model, nothing to arbitrate: the Q-learner acts epsilon-greedily
            let seen = self.q_seen(&state);
            let action = self
                .q
                .act(state.key().0, state.admissible(), &mut self.agent_rng);
            self.stats.decisions += 1;
            self.stats.wins[slot(Controller::Q)] += 1;
            return self.execute(action, Controller::Q, Decided::Alone(seen), Vec::new());
        }
        let view = self.decide(&state);
        // a question posed here and not answered: the teacher left it to the robot
        let declined = self.declined();
        let automatic = self.teacher.kind() != TeacherKind::Human;
        if declined.is_none()
            && automatic
            && let Some(about) = self.question(&state, &view)
        {
            return self.ask(about, view);
        }
        let mut questions: Vec<Question> = declined.into_iter().collect();
        questions.extend(self.look_ahead(&state));
        let seen = self.q_seen(&state);
        let why = self.config.explain.then(|| {
            let rule = self.config.confidence.tie_rule();
            super::explain_decision(self.models.as_ref(), &seen, &state, &view, rule)
        });
        let action = match view.winner {
            // the Q model acts epsilon-greedily when it wins, among the options not vetoed
            Controller::Q => self.q.act_among(
                state.key().0,
                state.admissible(),
                allowed(state.admissible(), view.vetoed),
                &mut self.agent_rng,
            ),
            w => {
                view.models
                    .iter()
                    .find(|m| m.controller == w)
                    .expect("winner is a model")
                    .proposal
            }
        };
        let s = &mut self.stats;
        s.decisions += 1;
        s.wins[slot(view.winner)] += 1;
        if view.tie {
            s.ties += 1;
            s.tie_wins[slot(view.winner)] += 1;
        }
        if self.config.agent.controllers().contains(&Controller::Phi) {
            self.binding = self.argmax_binding(&state);
        }
        let winner = view.winner;
        let decided = Decided::Arbitrated(view, seen);
        let mut report = self.execute(action, winner, decided, questions);
        report.why = why;
        report
    }

    /// Q(s, a) and its visits for every option admissible at `state`, when a trace or an
    /// explanation will read them.
    fn q_seen(&self, state: &State) -> Vec<(Action, f64, u32)> {
        if !(self.config.replays || self.config.explain) {
            return Vec::new();
        }
        super::explain::q_in_play(&self.q, state)
    }

    /// The version number of the models in force (`models_at`).
    fn models_version_number(&self) -> Option<u32> {
        self.models
            .as_ref()
            .map(|_| self.earlier_models.len() as u32)
    }

    /// Runs the current episode to its end.
    pub fn run_episode(&mut self) -> EpisodeRow {
        self.run_episode_observed(&mut |_| {})
    }

    /// As `run_episode`, showing `observe` every step.
    pub fn run_episode_observed(&mut self, observe: &mut dyn FnMut(&StepReport)) -> EpisodeRow {
        loop {
            let report = self.step();
            observe(&report);
            if let Some(row) = report.finished {
                return row;
            }
        }
    }

    /// Executes `action`, chosen by `by` as `decided`; the step records `questions`, the
    /// robot's questions at it with their answers.
    fn execute(
        &mut self,
        action: Action,
        by: Controller,
        decided: Decided,
        questions: Vec<Question>,
    ) -> StepReport {
        let before = *self.env.state();
        let outcome = self
            .env
            .step(action)
            .expect("only admissible options are executed");
        let (gesture, decision, q) = match decided {
            Decided::Taught(g) => (Some(g), None, Vec::new()),
            Decided::Alone(q) => (None, None, q),
            Decided::Arbitrated(view, q) => (None, Some(view), q),
        };
        let models = decision.as_ref().and(self.models_version_number());
        if let Some(trace) = self.trace.as_mut() {
            trace.steps.push(TraceStep {
                action,
                chosen_by: by,
                tau: outcome.tau,
                gesture,
                decision: decision.clone(),
                q,
                models,
                questions: questions.clone(),
            });
        }
        let next = (!outcome.done).then(|| (outcome.state.key().0, outcome.state.admissible()));
        self.q
            .update(before.key().0, action, outcome.reward, outcome.tau, next);
        self.update_phi(&before, action, &outcome);
        self.label(&before, action, by, outcome.reward);
        let t = &mut self.tally;
        t.taken.entry(before.key().0).or_default().insert(action);
        t.steps += 1;
        t.ret += outcome.reward;
        t.duration += outcome.tau;
        t.wrong_drops += u32::from(outcome.reward == crate::domain::REWARD_WRONG_DROP);
        if by != Controller::Teacher {
            t.by[slot(by)] += 1;
        }
        let finished =
            (outcome.done || outcome.truncated).then(|| self.finish_episode(outcome.truncated));
        StepReport {
            before,
            action,
            chosen_by: by,
            decision,
            outcome,
            finished,
            why: None,
            questions,
        }
    }

    fn finish_episode(&mut self, truncated: bool) -> EpisodeRow {
        let t = &self.tally;
        let frac = |n: u32| EpisodeRow::share(n, t.steps);
        let row = EpisodeRow {
            seed: self.config.seed,
            episode: self.episode,
            phase: self.episode_phase,
            steps: t.steps,
            optimal_steps: self.optimal,
            optimal_return: self.optimal_return,
            ret: t.ret,
            wrong_drops: t.wrong_drops,
            duration: t.duration,
            truncated,
            frac_pi: frac(t.by[0]),
            frac_phi: frac(t.by[1]),
            frac_q: frac(t.by[2]),
        };
        self.pending_phi = None;
        self.q.end_episode();
        self.phi_q.end_episode();
        self.history.push(row.clone());
        match self.trace.take() {
            Some(trace) => self.keep_trace(trace),
            None => self.keep_within_bound(),
        }
        self.episode += 1;
        self.begin_episode();
        row
    }
}
