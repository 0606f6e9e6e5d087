//! How sure each model is, and who acts. The paper's margin (eq. 4) and measures of ours
//! aimed at what its section 6.3 finds missing: evidence and earned returns. Each measure
//! is one file here, a [`Measure`]: its scoring, and any vetoes, reshaping of the models'
//! distributions and tie rule. The session asks the measure in force
//! ([`ConfidenceKind::measure`]) and names none; a new measure is its file, its variant and
//! its line in `ConfidenceKind::measure` below.

use crate::agent::Controller;
use crate::domain::{Action, ActionSet};
use crate::rl::QLearner;

mod critic;
mod entropy;
mod margin;
mod returns;
mod top;
mod visits;

pub use critic::{VETO_BELOW, VETO_GAP};
pub use entropy::entropy_confidence;
pub use margin::margin;
pub use returns::{RETURNS_BETA, temper};
pub use visits::VISITS_K;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ConfidenceKind {
    /// Eq. 4: top probability minus the second.
    Margin,
    /// One minus the normalised entropy of the distribution.
    Entropy,
    /// The top probability (the maximum softmax probability, a classifier's usual
    /// confidence): a model split between two equally good options is half sure, not unsure.
    Top,
    /// The margin, with a Q-learner's margin shrunk by n / (n + k) for n updates of the
    /// state, so that one lucky update does not hand control to an ignorant learner.
    Visits,
    /// `Visits` on an instruction model's distribution tempered by the returns actually
    /// earned: p'(a) ~ p(a) exp(beta * A(a) * n / (n + k)), A(a) = Q(s,a) - max_b Q(s,b) from
    /// the full-state Q-learner with n updates of s. A proposal the critic has learned to be
    /// worse loses probability (and the model may propose something else).
    Returns,
    /// `Visits` with critics: options the learners have found wrong at this state are
    /// struck out of every model's distribution; equally good options do not count
    /// against each other; ties are broken by a seeded draw. The default (see README, "Teaching
    /// mistakes and unlearning").
    Critic,
}

impl ConfidenceKind {
    /// Every measure, in the order the experiments and help texts list them.
    pub const ALL: [ConfidenceKind; 6] = [
        ConfidenceKind::Margin,
        ConfidenceKind::Entropy,
        ConfidenceKind::Top,
        ConfidenceKind::Visits,
        ConfidenceKind::Returns,
        ConfidenceKind::Critic,
    ];
    /// The measure a session uses unless told otherwise.
    pub const DEFAULT: ConfidenceKind = ConfidenceKind::Critic;

    /// The measure's own code: the one place that maps a name to what it does.
    pub fn measure(self) -> &'static dyn Measure {
        match self {
            ConfidenceKind::Margin => &margin::Margin,
            ConfidenceKind::Entropy => &entropy::Entropy,
            ConfidenceKind::Top => &top::Top,
            ConfidenceKind::Visits => &visits::Visits,
            ConfidenceKind::Returns => &returns::Returns,
            ConfidenceKind::Critic => &critic::Critic,
        }
    }

    /// How a tie between equally confident models is broken under this measure, as the
    /// app and the run summary say it: `ties are broken {tie_rule}`.
    pub fn tie_rule(self) -> &'static str {
        self.measure().ties().words()
    }
}

crate::named!(ConfidenceKind, "a confidence measure");

/// A confidence measure: how sure a model is, and what the measure does around that
/// score. Only `confidence` is required; a measure that vetoes nothing, leaves the models'
/// distributions as they are and breaks ties in order keeps the other defaults.
pub trait Measure {
    /// How sure a model is of its top option, from its distribution (as `judged` left it)
    /// and the evidence behind it.
    fn confidence(&self, distribution: &[(Action, f64)], evidence: &Evidence) -> f64;

    /// The options struck out at this state before the models compete (if every option is
    /// struck out, none is: see `allowed`).
    fn vetoes(&self, _at: &Situation<'_>) -> ActionSet {
        ActionSet::default()
    }

    /// Model `model`'s distribution as this measure judges it, from the one the model
    /// gives (the Q-learner's already over `at.allowed`).
    fn judged(
        &self,
        _model: Controller,
        distribution: Vec<(Action, f64)>,
        _at: &Situation<'_>,
    ) -> Vec<(Action, f64)> {
        distribution
    }

    /// How ties, between models and among a model's own top options, are broken.
    fn ties(&self) -> TieRule {
        TieRule::InOrder
    }
}

/// What a measure may know of the state a decision is taken at, beside each model's
/// distribution: what the full-state Q-learner and the episode have found there.
pub struct Situation<'a> {
    /// The state's key in the Q-learner.
    pub key: u128,
    pub admissible: ActionSet,
    /// The full-state Q-learner, its best value over the admissible options and its
    /// updates of the state.
    pub q: &'a QLearner,
    pub best_q: f64,
    pub visits: u32,
    /// The options already taken from this state in this episode.
    pub taken: ActionSet,
    /// The critic MLNs' P(right) of the options whose kind has one, when the agent has a
    /// learned pi model (the critics are learned beside it).
    pub critic: Option<&'a [(Action, f64)]>,
    /// The admissible options less the measure's vetoes (`allowed`).
    pub allowed: ActionSet,
}

impl Situation<'_> {
    /// A(a) = Q(s, a) - max_b Q(s, b): the return the Q-learner expects option `a` to forgo.
    pub fn advantage(&self, a: Action) -> f64 {
        self.q.value(self.key, a) - self.best_q
    }
}

/// How equally confident models, and a model's equally probable top options, are told apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TieRule {
    /// The first in the fixed order pi > Phi > Q (the teacher's knowledge first), and a
    /// model's first top option.
    InOrder,
    /// A draw from a seeded stream, one block of it per decision, so that showing a
    /// decision in the app does not change it.
    Drawn,
}

impl TieRule {
    /// The rule as the app and the run summary say it: `ties are broken {words}`.
    pub fn words(self) -> &'static str {
        match self {
            TieRule::Drawn => "by a seeded draw",
            TieRule::InOrder => "in the order pi > Phi > Q",
        }
    }

    /// Whether the rule draws, so that a decision needs its stream of draws.
    pub fn draws(self) -> bool {
        self == TieRule::Drawn
    }
}

/// The admissible options less the vetoed ones; all of them if every one was vetoed.
pub fn allowed(admissible: ActionSet, vetoed: ActionSet) -> ActionSet {
    let rest = ActionSet(admissible.0 & !vetoed.0);
    if rest.is_empty() { admissible } else { rest }
}

/// The option a model proposes: its top one, the first of tied ones, or with `draws` (under
/// `TieRule::Drawn`) one drawn among them; None for an empty distribution.
pub fn proposal(
    distribution: &[(Action, f64)],
    draws: Option<&mut impl rand::Rng>,
) -> Option<Action> {
    match draws {
        Some(draws) => {
            let tops = top_ties(distribution).0;
            match tops.len() {
                0 => None,
                1 => Some(tops[0]),
                n => Some(tops[draws.random_range(0..n)]),
            }
        }
        None => top_two(distribution).0,
    }
}

/// What the confidence measures need to know about one model at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evidence {
    /// Updates behind a Q-learner's distribution; None for an instruction MLN, whose
    /// evidence is the teacher's and is not shrunk.
    pub visits: Option<u32>,
}

/// The most probable action (first in the list on ties) and eq. 4's margin.
pub fn top_two(distribution: &[(Action, f64)]) -> (Option<Action>, f64) {
    let mut best: Option<(Action, f64)> = None;
    let mut second = 0.0f64;
    for &(a, p) in distribution {
        match best {
            Some((_, bp)) if p <= bp => second = second.max(p),
            Some((_, bp)) => {
                second = bp;
                best = Some((a, p));
            }
            None => best = Some((a, p)),
        }
    }
    match best {
        Some((a, p)) if distribution.len() == 1 => (Some(a), p),
        Some((a, p)) => (Some(a), p - second),
        None => (None, 0.0),
    }
}

/// The options tied (within 1e-9) at the top, and the gap from them to the best option
/// below them: a model indifferent between two options it rates equally is not unsure
/// about the rest. All options tied: gap 0; a single option: its probability.
pub fn top_ties(distribution: &[(Action, f64)]) -> (Vec<Action>, f64) {
    let ps: Vec<f64> = distribution.iter().map(|(_, p)| *p).collect();
    let tied = at_top(&ps);
    let tops: Vec<Action> = tied.iter().map(|&i| distribution[i].0).collect();
    let below = (0..ps.len())
        .filter(|i| !tied.contains(i))
        .map(|i| ps[i])
        .fold(f64::NEG_INFINITY, f64::max);
    let gap = match (ps.len(), tied.first()) {
        (1, Some(&i)) => ps[i],
        (_, Some(&i)) if below.is_finite() => ps[i] - below,
        _ => 0.0,
    };
    (tops, gap)
}

/// Indices of the values tied (within 1e-9) at the maximum.
fn at_top(values: &[f64]) -> Vec<usize> {
    let best = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (0..values.len())
        .filter(|&i| values[i] >= best - 1e-9)
        .collect()
}

/// Index of the most confident model; ties (within 1e-9) go to the earliest in `order`,
/// which the session passes as Pi, Phi, Q. Also says whether there was a tie at the top.
pub fn arbitrate(confidences: &[f64]) -> (usize, bool) {
    let tied = at_top(confidences);
    (tied[0], tied.len() > 1)
}

/// As `arbitrate`, but a tie at the top goes to a model drawn uniformly among the tied ones.
pub fn arbitrate_drawn(confidences: &[f64], rng: &mut impl rand::Rng) -> (usize, bool) {
    let tied = at_top(confidences);
    match tied.len() {
        1 => (tied[0], false),
        n => (tied[rng.random_range(0..n)], true),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::Thing;

    pub(super) const P: Action = Action::Pickup;
    pub(super) const D: Action = Action::Drop;
    pub(super) const G: Action = Action::Goto(Thing(0));

    pub(super) fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn arbitration_picks_the_most_confident_and_breaks_ties_in_order() {
        assert_eq!(arbitrate(&[0.2, 0.9, 0.5]), (1, false));
        assert_eq!(arbitrate(&[1.0, 1.0, 0.5]), (0, true));
        assert_eq!(arbitrate(&[0.3, 0.7, 0.7]), (1, true));
        assert_eq!(arbitrate(&[0.0]), (0, false));
    }

    #[test]
    fn drawn_arbitration_breaks_ties_among_the_tied_only() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut seen = [0; 3];
        for _ in 0..200 {
            let (i, tie) = arbitrate_drawn(&[0.7, 0.2, 0.7], &mut rng);
            assert!(tie);
            seen[i] += 1;
        }
        assert_eq!(seen[1], 0);
        assert!(seen[0] > 60 && seen[2] > 60, "{seen:?}");
        assert_eq!(arbitrate_drawn(&[0.1, 0.9, 0.2], &mut rng), (1, false));
    }

    #[test]
    fn names_parse() {
        let all = ConfidenceKind::ALL.map(|k| k.to_string());
        assert_eq!(
            all,
            ["margin", "entropy", "top", "visits", "returns", "critic"]
        );
        assert_eq!(crate::named::names::<ConfidenceKind>(), all.join(", "));
        for k in all {
            assert_eq!(k.parse::<ConfidenceKind>().unwrap().to_string(), k);
        }
        assert!(
            "gut"
                .parse::<ConfidenceKind>()
                .unwrap_err()
                .to_string()
                .contains("margin, entropy")
        );
    }
}
