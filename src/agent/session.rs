//! A session: one room, one learner, episodes one option at a time. The TUI and the
//! experiment runner drive the same `Session`.

use crate::domain::{Action, Env, Layout, Outcome, StartMode, StartSchedule, State, optimal_steps};
use crate::rl::{QConfig, QLearner};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt;

/// Which agent of the paper's section 6 this is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AgentKind {
    /// Plain SMDP Q-learning.
    Q,
}

impl std::str::FromStr for AgentKind {
    type Err = String;
    fn from_str(s: &str) -> Result<AgentKind, String> {
        match s {
            "q" => Ok(AgentKind::Q),
            _ => Err(format!("expected an agent q, found `{s}`")),
        }
    }
}

/// Who chose an option.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Controller {
    Teacher,
    Pi,
    Phi,
    Q,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Train,
    Test,
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Phase::Train => "train",
            Phase::Test => "test",
        })
    }
}

#[derive(Clone, Debug)]
pub struct SessionConfig {
    pub layout: Layout,
    pub agent: AgentKind,
    pub start: StartMode,
    pub seed: u64,
    pub q: QConfig,
}

impl SessionConfig {
    pub fn new(layout: Layout, agent: AgentKind, start: StartMode, seed: u64) -> SessionConfig {
        SessionConfig {
            layout,
            agent,
            start,
            seed,
            q: QConfig::default(),
        }
    }
}

/// One CSV row: DESIGN.md's per-episode record.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeRow {
    pub seed: u64,
    pub episode: u32,
    pub phase: Phase,
    pub steps: u32,
    pub optimal_steps: u32,
    pub ret: f64,
    pub wrong_drops: u32,
    pub duration: f64,
    pub truncated: bool,
    pub frac_pi: f64,
    pub frac_phi: f64,
    pub frac_q: f64,
}

/// What one step did.
#[derive(Clone, Debug)]
pub struct StepReport {
    pub before: State,
    pub action: Action,
    pub chosen_by: Controller,
    pub outcome: Outcome,
    /// Set when this step ended the episode.
    pub finished: Option<EpisodeRow>,
}

/// Running counts of the episode in progress.
#[derive(Clone, Debug, Default)]
struct Tally {
    steps: u32,
    ret: f64,
    wrong_drops: u32,
    duration: f64,
    by_pi: u32,
    by_phi: u32,
    by_q: u32,
}

/// Independent random streams, so that changing one use never shifts another's draws.
const STREAM_ENV: u64 = 1;
const STREAM_START: u64 = 2;
const STREAM_AGENT: u64 = 3;

fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

pub struct Session {
    config: SessionConfig,
    env: Env,
    schedule: StartSchedule,
    start_rng: ChaCha8Rng,
    agent_rng: ChaCha8Rng,
    q: QLearner,
    episode: u32,
    optimal: u32,
    tally: Tally,
}

impl Session {
    pub fn new(config: SessionConfig) -> Session {
        let env = Env::with_rng(config.layout.clone(), stream(config.seed, STREAM_ENV));
        let mut s = Session {
            env,
            schedule: StartSchedule::new(config.start, &config.layout),
            start_rng: stream(config.seed, STREAM_START),
            agent_rng: stream(config.seed, STREAM_AGENT),
            q: QLearner::new(config.q),
            episode: 0,
            optimal: 0,
            tally: Tally::default(),
            config,
        };
        s.begin_episode();
        s
    }

    fn begin_episode(&mut self) {
        let start = self
            .schedule
            .start(self.episode, &self.config.layout, &mut self.start_rng);
        self.env.start(start);
        self.optimal = optimal_steps(&start);
        self.tally = Tally::default();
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
    pub fn optimal_steps(&self) -> u32 {
        self.optimal
    }
    pub fn q(&self) -> &QLearner {
        &self.q
    }

    /// Takes one decision and executes it.
    pub fn step(&mut self) -> StepReport {
        let before = *self.env.state();
        let key = before.key().0;
        let action = self.q.act(key, before.admissible(), &mut self.agent_rng);
        let outcome = self
            .env
            .step(action)
            .expect("the learner only proposes admissible options");
        let next = (!outcome.done).then(|| (outcome.state.key().0, outcome.state.admissible()));
        self.q
            .update(key, action, outcome.reward, outcome.tau, next);
        self.record(Controller::Q, &outcome);
        let finished =
            (outcome.done || outcome.truncated).then(|| self.finish_episode(outcome.truncated));
        StepReport {
            before,
            action,
            chosen_by: Controller::Q,
            outcome,
            finished,
        }
    }

    fn record(&mut self, by: Controller, outcome: &Outcome) {
        let t = &mut self.tally;
        t.steps += 1;
        t.ret += outcome.reward;
        t.duration += outcome.tau;
        t.wrong_drops += u32::from(outcome.reward == crate::domain::REWARD_WRONG_DROP);
        match by {
            Controller::Pi => t.by_pi += 1,
            Controller::Phi => t.by_phi += 1,
            Controller::Q => t.by_q += 1,
            Controller::Teacher => {}
        }
    }

    fn finish_episode(&mut self, truncated: bool) -> EpisodeRow {
        let t = &self.tally;
        let frac = |n: u32| {
            if t.steps == 0 {
                0.0
            } else {
                n as f64 / t.steps as f64
            }
        };
        let row = EpisodeRow {
            seed: self.config.seed,
            episode: self.episode,
            phase: Phase::Test,
            steps: t.steps,
            optimal_steps: self.optimal,
            ret: t.ret,
            wrong_drops: t.wrong_drops,
            duration: t.duration,
            truncated,
            frac_pi: frac(t.by_pi),
            frac_phi: frac(t.by_phi),
            frac_q: frac(t.by_q),
        };
        self.q.end_episode();
        self.episode += 1;
        self.begin_episode();
        row
    }

    /// Runs the current episode to its end.
    pub fn run_episode(&mut self) -> EpisodeRow {
        loop {
            if let Some(row) = self.step().finished {
                return row;
            }
        }
    }
}
