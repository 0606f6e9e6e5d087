//! What replay needs of an episode: its start and, per step, the option, who chose it, how
//! long it took and what the decision saw (every model's distribution and confidence, the
//! Q-values and visits in play, which models were in force). The rooms between the steps
//! and the rewards are not stored: the room's rules are pure (`domain::apply`), so they
//! are recomputed exactly from the start and the options.

use super::{Controller, DecisionView, Question};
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

/// One step as it was decided. (Its fields and `Layout`'s share a shape only as lists of
/// fields do.)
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
    /// The robot's questions at this step, with their answers (`StepReport::questions`).
    pub questions: Vec<Question>,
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

impl ReplayStep<'_> {
    /// What the step did, in a line or two: the option, who chose it, its reward and
    /// time; for a taught step the gesture and both its readings; a tie when the tie rule
    /// chose. `k` of `n` steps.
    pub fn describe(&self, k: usize, n: usize) -> Vec<String> {
        let s = self.step;
        let by = match s.chosen_by {
            Controller::Teacher => "the teacher".to_string(),
            c => c.to_string(),
        };
        let mut out = vec![format!(
            "step {}/{n}: {} by {by}, reward {:+.0}{}, time {:.2}",
            k + 1,
            s.action.describe(&self.before),
            self.reward,
            if self.wrong_drop { " (WRONG DROP)" } else { "" },
            s.tau
        )];
        if let Some((g, pi, phi)) = self.readings() {
            let gesture = match g {
                Instruction::Point(x) => format!("pointed at {}", self.before.thing_name(x)),
                Instruction::Say(w) => format!("said {w:?}"),
            };
            let attend = phi.map_or("nothing (a spoken word)".to_string(), |x| {
                format!("Attend({})", self.before.thing_name(x))
            });
            out.push(format!(
                "gesture: {gesture}; pi reading {}, Phi reading {attend}",
                pi.describe(&self.before)
            ));
        }
        if s.decision.as_ref().is_some_and(|d| d.tie) {
            out.push("a tie: the tie rule chose".into());
        }
        for q in &s.questions {
            let whose = match (q.pictured, q.answer) {
                (true, _) => "kept as a taught example, not executed",
                (false, Some(_)) => "executed as a taught gesture",
                (false, None) => "the robot acted on its own decision",
            };
            out.push(format!(
                "the robot asked \"{}\"; answer: {} ({whose})",
                q.text(),
                q.answer_text()
            ));
        }
        out
    }
}

/// The room in a sentence: where the robot is and what it holds, what is sorted where.
pub fn room_text(state: &State) -> String {
    let name = |t| state.thing_name(t);
    let colour = |t| state.colour(t).name();
    let mut out = format!("robot at {}", name(state.robot_at()));
    if let Some(o) = state.carrying() {
        out += &format!(" holding {} ({})", name(o), colour(o));
    }
    let sorted: Vec<String> = state
        .objects()
        .filter_map(|o| {
            state
                .dropped_in(o)
                .map(|b| format!("{} ({}) in {} ({})", name(o), colour(o), name(b), colour(b)))
        })
        .collect();
    let loose: Vec<String> = state
        .objects()
        .filter(|&o| state.dropped_in(o).is_none() && state.carrying() != Some(o))
        .map(|o| format!("{} ({})", name(o), colour(o)))
        .collect();
    if !loose.is_empty() {
        out += &format!("; to sort: {}", loose.join(", "));
    }
    if !sorted.is_empty() {
        out += &format!("; dropped: {}", sorted.join(", "));
    }
    out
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

    /// Bytes this trace holds, counting its heap parts (what `--replays` costs in memory):
    /// by the lengths, so that a trace read from a file counts as the one written.
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        let view = |d: &DecisionView| {
            size_of::<DecisionView>()
                + d.models
                    .iter()
                    .map(|m| {
                        size_of::<super::ModelView>()
                            + m.distribution.len() * size_of::<(Action, f64)>()
                    })
                    .sum::<usize>()
        };
        size_of::<EpisodeTrace>()
            + self
                .steps
                .iter()
                .map(|s| {
                    size_of::<TraceStep>()
                        + s.q.len() * size_of::<(Action, f64, u32)>()
                        + s.questions.len() * size_of::<Question>()
                        + s.decision.as_ref().map_or(0, view)
                })
                .sum::<usize>()
    }
}
