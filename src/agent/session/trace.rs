//! What replay needs of an episode: its start and, per step, the option, who chose it, how
//! long it took and what the decision saw (every model's distribution and confidence, the
//! Q-values and visits in play, which models were in force). The rooms between the steps
//! and the rewards are not stored: the room's rules are pure (`domain::apply`), so they
//! are recomputed exactly from the start and the options.

use super::{Controller, DecisionView};
use crate::domain::{Action, REWARD_WRONG_DROP, State, apply};
use crate::instruct::{Instruction, phi_reading};

/// One episode, as replay reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeTrace {
    /// Its number in the session's history (0 is the first taught episode).
    pub episode: u32,
    pub start: State,
    pub steps: Vec<TraceStep>,
}

/// One step as it was decided.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceStep {
    pub action: Action,
    pub chosen_by: Controller,
    /// The time the option took (the SMDP's tau: the room's only noise).
    pub tau: f64,
    /// The teacher's gesture, for a taught step.
    pub gesture: Option<Instruction>,
    /// The arbitration of a post-training decision.
    pub decision: Option<DecisionView>,
    /// Q(s, a) and its updates for every admissible option when the robot chose (before
    /// this step's update): what the Q-learner's explanation reads.
    pub q: Vec<(Action, f64, u32)>,
    /// Which of the session's learned models decided (`Session::models_at`), if any.
    pub models: Option<u32>,
}

/// A step replayed: the room before and after it, its reward, and the step as decided.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayStep<'a> {
    pub before: State,
    pub after: State,
    pub reward: f64,
    pub wrong_drop: bool,
    pub step: &'a TraceStep,
}

impl ReplayStep<'_> {
    /// The teacher's gesture read both ways: the option executed (pi) and the thing to
    /// attend to (Phi, none for a spoken word).
    pub fn readings(&self) -> Option<(Instruction, Action, Option<crate::domain::Thing>)> {
        let g = self.step.gesture?;
        Some((g, self.step.action, phi_reading(g)))
    }
}

impl EpisodeTrace {
    pub fn new(episode: u32, start: State) -> EpisodeTrace {
        EpisodeTrace {
            episode,
            start,
            steps: Vec::new(),
        }
    }

    /// Every step with the room it was taken in and what it earned, recomputed by the
    /// room's rules from the start.
    pub fn replay(&self) -> Vec<ReplayStep<'_>> {
        let mut state = self.start;
        self.steps
            .iter()
            .map(|step| {
                let before = state;
                let (after, reward) = apply(&before, step.action);
                state = after;
                ReplayStep {
                    before,
                    after,
                    reward,
                    wrong_drop: reward == REWARD_WRONG_DROP,
                    step,
                }
            })
            .collect()
    }

    /// The room after the last step (the start when nothing was done yet).
    pub fn end(&self) -> State {
        self.replay().last().map_or(self.start, |s| s.after)
    }

    /// Bytes this trace holds, counting its heap parts (what `--replays` costs in memory).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        let view = |d: &DecisionView| {
            size_of::<DecisionView>()
                + d.models
                    .iter()
                    .map(|m| {
                        size_of::<super::ModelView>()
                            + m.distribution.capacity() * size_of::<(Action, f64)>()
                    })
                    .sum::<usize>()
        };
        size_of::<EpisodeTrace>()
            + self
                .steps
                .iter()
                .map(|s| {
                    size_of::<TraceStep>()
                        + s.q.capacity() * size_of::<(Action, f64, u32)>()
                        + s.decision.as_ref().map_or(0, view)
                })
                .sum::<usize>()
    }
}
