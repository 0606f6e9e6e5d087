//! What a session records and hands out: an episode's CSV row, a step, a decision with
//! every model's view, the counts over decisions, and a gesture refused.

use super::{Controller, Phase};
use crate::domain::{Action, ActionSet, Outcome, State};

/// A teacher's gesture the session refuses (it changes nothing).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    /// Pointing at this thing reads as no admissible option here.
    #[error("pointing at {0} asks for nothing the robot can do here")]
    NothingToDo(String),
    /// The spoken word's option is not admissible here.
    #[error("{0} is not possible here")]
    NotPossible(String),
    /// An answer with no question of the robot's waiting for it.
    #[error("the robot asked nothing here")]
    NoQuestion,
}

/// One CSV row: DESIGN.md's per-episode record (saved without the seed, the session's).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeRow {
    #[serde(skip)]
    pub seed: u64,
    pub episode: u32,
    pub phase: Phase,
    pub steps: u32,
    pub optimal_steps: u32,
    pub ret: f64,
    /// The best return from the episode's start (`domain::optimal_return`).
    pub optimal_return: f64,
    pub wrong_drops: u32,
    pub duration: f64,
    pub truncated: bool,
    pub frac_pi: f64,
    pub frac_phi: f64,
    pub frac_q: f64,
}

impl EpisodeRow {
    /// The share of an episode's `steps` that `n` of them are (0 for an empty episode),
    /// as `frac_pi`, `frac_phi` and `frac_q` hold it.
    pub fn share(n: u32, steps: u32) -> f64 {
        if steps == 0 {
            0.0
        } else {
            f64::from(n) / f64::from(steps)
        }
    }

    /// The count of steps behind a share of [`EpisodeRow::share`]: exact, since the
    /// share is a count divided by the steps.
    pub fn count(share: f64, steps: u32) -> u32 {
        (share * f64::from(steps)).round() as u32
    }
}

/// One model's view of a state: its distribution over the admissible options, its
/// confidence and the option it proposes.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelView {
    pub controller: Controller,
    pub distribution: Vec<(Action, f64)>,
    pub confidence: f64,
    pub proposal: Action,
}

/// Every competing model's view and who won.
#[derive(Clone, Debug, PartialEq)]
pub struct DecisionView {
    pub models: Vec<ModelView>,
    pub winner: Controller,
    /// Another model was exactly as confident as the winner (the tie rule decided).
    pub tie: bool,
    /// Under `Critic`: the options a learner found wrong at this state, struck out of
    /// every distribution.
    pub vetoed: ActionSet,
}

/// What one step did.
#[derive(Clone, Debug)]
pub struct StepReport {
    pub before: State,
    pub action: Action,
    pub chosen_by: Controller,
    /// The arbitration behind a post-training decision (none for Q alone).
    pub decision: Option<DecisionView>,
    pub outcome: Outcome,
    /// Set when this step ended the episode.
    pub finished: Option<EpisodeRow>,
    /// Why the decision went so, when the session explains (`SessionConfig::explain`).
    pub why: Option<super::super::Why>,
    /// The questions the robot asked at this step, with the teacher's answers: the one it
    /// asked instead of acting (the step executed the answer; `decision` is the decision
    /// that was in doubt), or those of its look ahead (answers kept, not executed).
    pub questions: Vec<super::Question>,
}

/// Counts over the post-training decisions: who won, how often a tie decided.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DecisionStats {
    pub decisions: u64,
    pub ties: u64,
    /// Wins of Pi, Phi, Q.
    pub wins: [u64; 3],
    /// Of those, wins by the tie order.
    pub tie_wins: [u64; 3],
}
