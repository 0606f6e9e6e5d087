//! Why a post-training decision went the way it did (Algorithm 1's arbitration step, read
//! back): for each competing model its reasons (the instruction MLNs' clause
//! contributions, the Q-learner's values and visits), and which model's confidence won
//! and by how much, or the tie rule that decided.

use super::kinds::Controller;
use super::session::DecisionView;
use crate::domain::{Action, State, Thing};
use crate::instruct::{Contrast, ContrastError, Models};
use crate::rl::QLearner;
use std::fmt;

/// Q(s, a) and the updates behind it, for one option in play.
#[derive(Clone, Debug, PartialEq)]
pub struct QValue {
    pub option: String,
    pub value: f64,
    pub visits: u32,
}

/// One model's reasons.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelWhy {
    /// pi (its proposal against its runner-up) or Phi (the binding's thing against the
    /// next), or why that could not be explained.
    Mln(Result<Contrast, ContrastError>),
    /// The Q-learner's values of the options in play, best first.
    Q(Vec<QValue>),
}

impl fmt::Display for ModelWhy {
    /// The top three reasons, separated by `; ` (no commas beyond the atoms').
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelWhy::Mln(Ok(c)) => write!(f, "{c}"),
            ModelWhy::Mln(Err(e)) => write!(f, "{e}"),
            ModelWhy::Q(values) => {
                let top: Vec<String> = values
                    .iter()
                    .take(3)
                    .map(|v| format!("{} Q={:.2} n={}", v.option, v.value, v.visits))
                    .collect();
                write!(f, "{}", top.join("; "))
            }
        }
    }
}

/// Who won the arbitration, at what confidence, against whom.
#[derive(Clone, Debug, PartialEq)]
pub struct Arbitration {
    pub winner: Controller,
    pub confidence: f64,
    /// The most confident of the other models.
    pub second: Option<(Controller, f64)>,
    pub tie: bool,
    /// How ties are broken under the measure (`ConfidenceKind::tie_rule`).
    pub rule: &'static str,
}

impl fmt::Display for Arbitration {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (w, c) = (self.winner, self.confidence);
        match self.second {
            Some((s, _)) if self.tie => {
                write!(f, "{w} won a tie with {s} at {c:.3} (broken {})", self.rule)
            }
            Some((s, cs)) => write!(f, "{w} won at {c:.3}: {:.3} ahead of {s}", c - cs),
            None => write!(f, "{w} alone at {c:.3}"),
        }
    }
}

/// Every competing model's reasons and the arbitration.
#[derive(Clone, Debug, PartialEq)]
pub struct Why {
    pub arbitration: Arbitration,
    pub models: Vec<(Controller, ModelWhy)>,
}

impl Why {
    /// The explanation as lines a person reads: who won the arbitration, then each
    /// model's contrast and its top three reasons, indented (the Q-learner: its values).
    pub fn lines(&self) -> Vec<String> {
        let mut out = vec![self.arbitration.to_string()];
        for (c, m) in &self.models {
            match m {
                ModelWhy::Mln(Ok(contrast)) => {
                    out.push(format!("{c}: {}", contrast.headline()));
                    let before = out.len();
                    out.extend(contrast.top(3).map(|r| format!("- {r}")));
                    if out.len() == before {
                        out.push("- no formula tells the two apart".into());
                    }
                }
                ModelWhy::Mln(Err(e)) => out.push(format!("{c}: {e}")),
                ModelWhy::Q(values) => {
                    out.push(format!("{c}: its values of the options in play"));
                    out.extend(values.iter().take(3).map(|v| {
                        format!("- {} Q={:.2} after {} updates", v.option, v.value, v.visits)
                    }));
                }
            }
        }
        out
    }

    /// One model's reasons as text; the winner's begin with the arbitration.
    pub fn text(&self, controller: Controller) -> String {
        let own = self
            .models
            .iter()
            .find(|(c, _)| *c == controller)
            .map(|(_, m)| m.to_string())
            .unwrap_or_default();
        if controller == self.arbitration.winner {
            format!("{}; {own}", self.arbitration)
        } else {
            own
        }
    }
}

/// Explains the decision `view` at `state` from the models and the Q-values and visits
/// (`q`: per admissible option) it was taken with; read-only: nothing here draws or
/// updates.
pub fn explain_decision(
    models: Option<&Models>,
    q: &[(Action, f64, u32)],
    state: &State,
    view: &DecisionView,
    rule: &'static str,
) -> Why {
    let models_why = view
        .models
        .iter()
        .map(|m| {
            let why = match (m.controller, models) {
                (Controller::Pi, Some(ms)) => {
                    let r = runner_up(&m.distribution, m.proposal);
                    ModelWhy::Mln(ms.pi.explain(state, m.proposal, r))
                }
                (Controller::Phi, Some(ms)) => ModelWhy::Mln(explain_binding(ms, state)),
                _ => ModelWhy::Q(q_values(q, state, &m.distribution)),
            };
            (m.controller, why)
        })
        .collect();
    Why {
        arbitration: arbitration(view, rule),
        models: models_why,
    }
}

/// The item of the largest value, the first on ties (as `top_two` and `arbitrate` rank).
fn first_max<T>(items: impl Iterator<Item = (T, f64)>) -> Option<(T, f64)> {
    let mut best: Option<(T, f64)> = None;
    for (t, v) in items {
        if best.as_ref().is_none_or(|(_, b)| v > *b) {
            best = Some((t, v));
        }
    }
    best
}

/// The most probable option other than `chosen` (the first on ties).
fn runner_up(distribution: &[(Action, f64)], chosen: Action) -> Option<Action> {
    first_max(distribution.iter().copied().filter(|(a, _)| *a != chosen)).map(|(a, _)| a)
}

/// The binding the session follows (the most probable thing, as `max_by` picks it) against
/// the most probable other thing.
fn explain_binding(models: &Models, state: &State) -> Result<Contrast, ContrastError> {
    let binding = models.phi.binding(state);
    let top = |skip: Option<Thing>| {
        binding
            .iter()
            .filter(|(t, _)| Some(*t) != skip)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(t, _)| *t)
    };
    let none = || ContrastError::Alone("the binding".into());
    let chosen = top(None).ok_or_else(none)?;
    let next = top(Some(chosen)).ok_or_else(none)?;
    models.phi.explain(state, chosen, next)
}

/// Q(s, a) and its updates for every option admissible at `state`: what
/// [`explain_decision`] reads of the Q-learner, taken before the step's update.
pub fn q_in_play(q: &QLearner, state: &State) -> Vec<(Action, f64, u32)> {
    let key = state.key().0;
    state
        .admissible()
        .iter()
        .map(|a| (a, q.value(key, a), q.visits(key, a)))
        .collect()
}

/// Q(s, a) and visits of the options in the model's distribution, best first.
fn q_values(q: &[(Action, f64, u32)], state: &State, options: &[(Action, f64)]) -> Vec<QValue> {
    let mut values: Vec<QValue> = options
        .iter()
        .filter_map(|&(a, _)| q.iter().find(|(b, ..)| *b == a))
        .map(|&(a, value, visits)| QValue {
            option: a.describe(state),
            value,
            visits,
        })
        .collect();
    values.sort_by(|a, b| b.value.total_cmp(&a.value));
    values
}

fn arbitration(view: &DecisionView, rule: &'static str) -> Arbitration {
    let confidence_of = |c: Controller| {
        view.models
            .iter()
            .find(|m| m.controller == c)
            .map_or(0.0, |m| m.confidence)
    };
    let others = view.models.iter().filter(|m| m.controller != view.winner);
    let second = first_max(others.map(|m| (m.controller, m.confidence)));
    Arbitration {
        winner: view.winner,
        confidence: confidence_of(view.winner),
        second,
        tie: view.tie,
        rule,
    }
}
