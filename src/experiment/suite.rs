//! The paper's experiments by name, on one protocol: every agent of a seed sees the same
//! instructed training episodes, then runs alone. A teaching (teacher, number of taught
//! episodes, start schedule) is taught and its models learned once per seed; every arm
//! that uses it starts from a copy of that taught session, which is the same as teaching
//! it separately (`Session::with_agent`), so `all` never repeats a learning.

use super::rules::{RuleOutcome, RuleScore, probe_states, score, teaching_is_informative};
use super::run::go_on_observed;
use crate::agent::{AgentKind, ConfidenceKind, DecisionStats, EpisodeRow, Session, SessionConfig};
use crate::domain::{Layout, StartMode};
use crate::instruct::{ColumnStore, LearningJob, Models, TeacherKind};
use crate::mln::MlnError;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// An experiment of the paper's section 6, or one of ours.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum Experiment {
    /// Fig 2: blocks of one start state, a colour replaced at each block's end; IF and Q.
    Exp1,
    /// Fig 3: a random start every episode; Pi+Q, Phi+Q, IF and Q.
    Exp2,
    /// Fig 4: IF's share of decisions per model in exp2, beside its episode length.
    Fig4,
    /// Table 1: the learned Goto(basket) formulas and their weights over seeds.
    Table1,
    /// Every confidence measure on exp1 and exp2.
    Confidence,
    /// Teachers who err: noisy:P and pointing:P for P in 0, 0.1, 0.2, 0.3, 0.5.
    Noise,
    /// How few demonstrations suffice: 1, 2, 3, 6 and 12 taught episodes.
    Demos,
    /// Taught in the classic room, run in the large one with no new teaching.
    Transfer,
    /// The robot asks: 0, 5 and 20 questions per run beside 3, 6 and 12 taught episodes.
    Ask,
    /// Every experiment above but ask, sharing the runs they have in common.
    All,
}

crate::named!(Experiment, "an experiment");

impl Experiment {
    /// The experiments `self` stands for (`All`: every other one).
    pub fn parts(self) -> Vec<Experiment> {
        use clap::ValueEnum;
        match self {
            // asking is measured on its own: its nine arms would add half the cost of all
            Experiment::All => Experiment::value_variants()
                .iter()
                .copied()
                .filter(|e| !matches!(e, Experiment::All | Experiment::Ask))
                .collect(),
            e => vec![e],
        }
    }
}

/// Teacher error rates of the noise experiment.
pub const NOISE_LEVELS: [f64; 5] = [0.0, 0.1, 0.2, 0.3, 0.5];
/// Taught episodes of the demos experiment.
pub const DEMOS: [u32; 5] = [1, 2, 3, 6, 12];
/// Blocks of experiment 1.
pub const BLOCKS: u32 = 5;
/// Questions per run of the ask experiment, and the taught episodes beside them.
pub const ASK_BUDGETS: [u32; 3] = [0, 5, 20];
pub const ASK_DEMOS: [u32; 3] = [3, 6, 12];

/// The teachers wrong with probability `p`, one of each kind.
pub fn erring_teachers(p: f64) -> [TeacherKind; 2] {
    [TeacherKind::Noisy(p), TeacherKind::Pointing(p)]
}

/// What the robot is shown before it runs alone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Teaching {
    pub teacher: TeacherKind,
    pub episodes: u32,
    pub start: StartMode,
}

/// One agent of an experiment: its teaching, and the room it then runs in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arm {
    pub agent: AgentKind,
    pub confidence: ConfidenceKind,
    pub teaching: Teaching,
    /// Runs in the transfer room rather than the room it was taught in.
    pub transferred: bool,
    /// Questions the robot may ask its teacher in the run (`SessionConfig::ask_budget`).
    pub ask_budget: u32,
}

/// What every experiment shares: the room, the default teaching and agents, the seeds.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Room, teacher, taught episodes, pi model form, learning from rewards, Q settings.
    pub base: SessionConfig,
    /// Episodes alone after training.
    pub episodes: u32,
    pub seeds: Vec<u64>,
    /// Where `transfer` runs.
    pub transfer_layout: Layout,
}

impl Settings {
    /// Experiment 1's start schedule: `BLOCKS` blocks over the episodes after training.
    pub fn blocks(&self) -> StartMode {
        StartMode::Blocks((self.episodes / BLOCKS).max(1))
    }

    fn teaching(&self, start: StartMode) -> Teaching {
        Teaching {
            teacher: self.base.teacher,
            episodes: self.base.train_episodes,
            start,
        }
    }

    fn arm(&self, agent: AgentKind, teaching: Teaching) -> Arm {
        Arm {
            agent,
            confidence: self.base.confidence,
            teaching,
            transferred: false,
            ask_budget: self.base.ask_budget,
        }
    }

    /// The arms of `experiment`, in the order its tables show them.
    pub fn arms(&self, experiment: Experiment) -> Vec<Arm> {
        let one_start = self.teaching(self.blocks());
        let random = self.teaching(StartMode::Random);
        let q = self.arm(AgentKind::Q, random);
        let with = |agent, teaching| self.arm(agent, teaching);
        match experiment {
            Experiment::Exp1 => vec![
                with(AgentKind::If, one_start),
                with(AgentKind::Q, one_start),
            ],
            Experiment::Exp2 => [AgentKind::Pi, AgentKind::Phi, AgentKind::If, AgentKind::Q]
                .map(|a| with(a, random))
                .to_vec(),
            Experiment::Fig4 | Experiment::Table1 => vec![with(AgentKind::If, random)],
            Experiment::Confidence => [one_start, random]
                .iter()
                .flat_map(|&t| {
                    ConfidenceKind::ALL.iter().map(move |&confidence| Arm {
                        confidence,
                        ..self.arm(AgentKind::If, t)
                    })
                })
                .collect(),
            Experiment::Noise => {
                let mut arms = vec![with(AgentKind::If, random)];
                for p in NOISE_LEVELS.into_iter().filter(|&p| p > 0.0) {
                    for teacher in erring_teachers(p) {
                        arms.push(with(AgentKind::If, Teaching { teacher, ..random }));
                    }
                }
                arms.push(q);
                arms
            }
            Experiment::Demos => DEMOS
                .iter()
                .map(|&episodes| with(AgentKind::If, Teaching { episodes, ..random }))
                .chain([q])
                .collect(),
            Experiment::Ask => ASK_DEMOS
                .iter()
                .flat_map(|&episodes| {
                    ASK_BUDGETS.iter().map(move |&ask_budget| Arm {
                        ask_budget,
                        ..with(AgentKind::If, Teaching { episodes, ..random })
                    })
                })
                .collect(),
            Experiment::Transfer => [AgentKind::If, AgentKind::Q]
                .map(|a| Arm {
                    transferred: true,
                    ..with(a, random)
                })
                .to_vec(),
            Experiment::All => {
                let mut arms: Vec<Arm> = vec![];
                for part in experiment.parts() {
                    for arm in self.arms(part) {
                        if !arms.contains(&arm) {
                            arms.push(arm);
                        }
                    }
                }
                arms
            }
        }
    }

    /// The session of one seed taught by `teaching` (agent If, which learns every model).
    fn config(&self, teaching: Teaching, seed: u64) -> SessionConfig {
        let mut config = self.base.clone();
        config.agent = AgentKind::If;
        config.teacher = teaching.teacher;
        config.train_episodes = teaching.episodes;
        config.start = teaching.start;
        config.seed = seed;
        // an experiment never replays an episode
        config.replays = false;
        config
    }
}

/// A seed's session at the end of its teaching, its models learned from it (unless the
/// agent is Q alone; experiments teach as IF, whose copies serve every agent) with the
/// structure searches' counts in `columns`.
pub fn taught(config: SessionConfig, columns: &ColumnStore) -> Result<Session, MlnError> {
    let mut session = Session::new(config);
    while session.phase() == crate::agent::Phase::Train {
        session.run_episode();
    }
    if session.config().agent != AgentKind::Q && session.dataset_sizes().0 > 0 {
        let mut learn = |session: &mut Session| {
            let job = LearningJob {
                columns: columns.clone(),
                ..session.learning_job()
            };
            session.set_models(job.run(&mut |_, _| {})?);
            Ok(())
        };
        learn(&mut session)?;
        // the teaching ends with the robot's questions, shared by every arm as the rest
        session.review(&mut learn)?;
    }
    Ok(session)
}

/// Every MLN's title with its formulas (weight, text), as `Models::formulas` lists them.
pub type Formulas = Vec<(String, Vec<(f64, String)>)>;

/// One arm's run for one seed.
#[derive(Clone, Debug)]
pub struct Run {
    pub arm: Arm,
    pub seed: u64,
    /// Every episode, the taught ones first.
    pub history: Vec<EpisodeRow>,
    pub stats: DecisionStats,
    pub learnings: u32,
    /// The questions the teacher answered: the review's at the end of the teaching, and
    /// those asked in the episodes alone (`--ask-budget`).
    pub questions: u32,
    /// The models' formulas (by MLN: weight and text) right after the teaching, and at
    /// the end (agents with models); the models themselves are not kept, they hold
    /// the structure search's caches.
    pub taught_formulas: Option<Formulas>,
    pub end_formulas: Option<Formulas>,
    /// The models' decisions by colour at the probe states, after the teaching and at
    /// the end (agents with models, in the room they were taught in).
    pub rule: Option<RuleOutcome>,
}

/// Runs `arms` for every seed: each teaching once per seed, then every arm from a copy
/// of its taught session, in one task per teaching and seed (so that only `jobs` taught
/// sessions are held at once). `progress(done, total)` counts the runs; the result (arm
/// by arm, seeds in order, every byte) does not depend on `jobs`.
pub fn run_arms(
    settings: &Settings,
    arms: &[Arm],
    jobs: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Run>, MlnError> {
    let mut teachings: Vec<Teaching> = vec![];
    for arm in arms {
        if !teachings.contains(&arm.teaching) {
            teachings.push(arm.teaching);
        }
    }
    let seeds = &settings.seeds;
    let total = arms.len() * seeds.len();
    let done = AtomicUsize::new(0);
    let tick = || progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
    let probes = probe_states(&settings.base.layout, super::rules::PROBE_STATES);
    // the teachings of one seed meet many of the same states: their structure searches
    // share the counts of one store, emptied when the seed's last teaching is done; a
    // seed's teachings come one after another, so that few stores are full at once
    let columns: Vec<ColumnStore> = seeds.iter().map(|_| ColumnStore::default()).collect();
    let teachings_left: Vec<AtomicUsize> = seeds
        .iter()
        .map(|_| AtomicUsize::new(teachings.len()))
        .collect();
    let cells: Vec<(usize, Teaching)> = (0..seeds.len())
        .flat_map(|s| teachings.iter().map(move |&t| (s, t)))
        .collect();
    let by_cell: Vec<Vec<Run>> = in_parallel(jobs, || {
        cells
            .par_iter()
            .map(|&(s, teaching)| {
                let seed = seeds[s];
                let session = taught(settings.config(teaching, seed), &columns[s])?;
                // the arms' rule scores after the teaching are this one (where one is kept)
                let scored = |a: &Arm| a.teaching == teaching && scores_rules(a);
                let taught_score = (session.models())
                    .filter(|_| arms.iter().any(scored))
                    .map(|t| score(t, &probes));
                let runs = arms
                    .iter()
                    .filter(|a| a.teaching == teaching)
                    .map(|&arm| {
                        let taught = Taught {
                            session: &session,
                            score: taught_score,
                        };
                        let r = run_arm(settings, arm, seed, taught, &probes);
                        tick();
                        r
                    })
                    .collect();
                if teachings_left[s].fetch_sub(1, Ordering::Relaxed) == 1 {
                    columns[s].clear();
                }
                runs
            })
            .collect()
    })?;
    // arm by arm, seeds in order
    let mut runs: Vec<Run> = by_cell.into_iter().flatten().collect();
    let rank = |r: &Run| {
        let arm = arms.iter().position(|a| *a == r.arm).expect("listed");
        let seed = seeds.iter().position(|s| *s == r.seed).expect("listed");
        (arm, seed)
    };
    runs.sort_by_key(rank);
    Ok(runs)
}

/// Runs `work` on `jobs` worker threads: rayon keeps the order of `collect`, so the
/// result does not depend on `jobs`.
pub fn in_parallel<T: Send>(
    jobs: usize,
    work: impl FnOnce() -> Result<T, MlnError> + Send,
) -> Result<T, MlnError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| MlnError::usage(format!("cannot start {jobs} worker threads: {e}")))?
        .install(work)
}

/// Whether an arm's run keeps the rule scores of its models (agents with models, in the
/// room they were taught in).
fn scores_rules(arm: &Arm) -> bool {
    arm.agent != AgentKind::Q && !arm.transferred
}

/// A seed's taught session, and its models' rule score at the probe states.
#[derive(Clone, Copy)]
struct Taught<'t> {
    session: &'t Session,
    score: Option<RuleScore>,
}

/// One arm from its seed's taught session to the end of its episodes alone.
fn run_arm(
    settings: &Settings,
    arm: Arm,
    seed: u64,
    Taught {
        session: taught,
        score: taught_score,
    }: Taught,
    probes: &[crate::domain::State],
) -> Result<Run, MlnError> {
    let alone = if arm.transferred {
        taught.transfer(settings.transfer_layout.clone(), StartMode::Random)
    } else {
        taught.clone()
    };
    // as `sorter run` goes on, relearning after the last episode too
    let mut alone = alone.with_agent(arm.agent, arm.confidence);
    alone.set_ask_budget(arm.ask_budget);
    // scored after the first episodes alone too: two calls run as one would, since the
    // models due after episode 50 are learned before episode 51 either way
    let early = settings.episodes.min(super::rules::PROBE_EPISODE);
    let session = go_on_observed(alone, early, &mut |_, _| {}, &mut |_, _| {})?;
    let early_score = (session.models())
        .filter(|_| taught_score.is_some() && scores_rules(&arm))
        .map(|m| score(m, probes));
    let rest = settings.episodes - early;
    let mut session = go_on_observed(session, rest, &mut |_, _| {}, &mut |_, _| {})?;
    if arm.transferred {
        session.prepend_history(taught.history());
    }
    let uses_models = arm.agent != AgentKind::Q;
    let models = |s: &Session| s.models().filter(|_| uses_models).map(Models::formulas);
    let rule = match (taught_score, early_score, session.models()) {
        (Some(t), Some(early), Some(e)) if scores_rules(&arm) => Some(RuleOutcome {
            seed,
            taught: t,
            early,
            end: score(e, probes),
            learnings: session.learnings(),
            informative: teaching_is_informative(taught),
        }),
        _ => None,
    };
    Ok(Run {
        arm,
        seed,
        history: session.history().to_vec(),
        stats: session.stats().clone(),
        learnings: session.learnings(),
        questions: session.questions_reviewed() + session.questions_asked(),
        taught_formulas: models(taught),
        end_formulas: models(&session),
        rule,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(episodes: u32, seeds: &[u64]) -> Settings {
        Settings {
            base: SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 1),
            episodes,
            seeds: seeds.to_vec(),
            transfer_layout: Layout::large(),
        }
    }

    #[test]
    fn all_holds_every_arm_once() {
        let s = settings(1000, &[1]);
        let all = s.arms(Experiment::All);
        for e in Experiment::All.parts() {
            assert!(s.arms(e).iter().all(|a| all.contains(a)), "{e}");
        }
        for (i, a) in all.iter().enumerate() {
            assert!(!all[i + 1..].contains(a), "{a:?} twice");
        }
        // exp2's IF is fig4's, table1's, noise's at P = 0 and demos' at 6 episodes
        let exp2 = s.arms(Experiment::Exp2);
        assert!(s.arms(Experiment::Fig4).iter().all(|a| exp2.contains(a)));
        assert_eq!(s.blocks(), StartMode::Blocks(200));
    }

    #[test]
    fn shared_teaching_equals_teaching_each_agent_separately() {
        // a teacher who errs: its penalised options are labelled whatever the agent
        let mut s = settings(30, &[2]);
        s.base.teacher = TeacherKind::Noisy(0.3);
        for arm in s.arms(Experiment::Exp2) {
            let shared = &run_arms(&s, &[arm], 1, &|_, _| {}).unwrap()[0];
            let mut alone = s.config(arm.teaching, 2);
            alone.agent = arm.agent;
            let separate = super::super::run::run(alone, 30, &mut |_, _| {}).unwrap();
            assert_eq!(shared.history, separate.history(), "{}", arm.agent);
            assert_eq!(&shared.stats, separate.stats(), "{}", arm.agent);
            if arm.agent != AgentKind::Q {
                let separate_formulas = separate.models().map(Models::formulas);
                assert_eq!(shared.end_formulas, separate_formulas);
            }
        }
    }
}
