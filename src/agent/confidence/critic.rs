//! `critic`, the default: `visits` with critics. The options the learners have found wrong
//! at a state are struck out of every model's distribution before the models compete; a
//! model's confidence is the gap from its top options to the next, so that two equally
//! good options (two baskets of the right colour) do not count against each other; ties,
//! between models and among a model's own top options, go to a seeded draw.

use super::visits::trust;
use super::{Evidence, Measure, Situation, TieRule, top_ties};
use crate::agent::Controller;
use crate::domain::{Action, ActionSet};

/// The full-state Q-learner vetoes an option it has tried at a state when its value there
/// lies this far (in return) below the best admissible option's. A wrong drop (-50) is
/// worth -10 after one update at alpha 0.2; a plain step costs 1.
pub const VETO_GAP: f64 = 5.0;
/// A critic MLN vetoes an option it gives less than this probability of being right (at
/// least 3:1 that it is wrong; a critic learned from a handful of judged options can be
/// mildly wrong about a right one, and a veto costs steps).
pub const VETO_BELOW: f64 = 0.25;

pub struct Critic;

impl Measure for Critic {
    fn confidence(&self, distribution: &[(Action, f64)], evidence: &Evidence) -> f64 {
        top_ties(distribution).1 * trust(evidence)
    }

    /// The options a learner has found wrong at the state: those the Q-learner tried there
    /// and values `VETO_GAP` below the best option, those the critic MLNs (learned from
    /// the options rewards judged) give less than `VETO_BELOW` of being right, and those
    /// already taken from the state in this episode (coming back proves they led round in
    /// a cycle).
    fn vetoes(&self, at: &Situation<'_>) -> ActionSet {
        let mut out = ActionSet::default();
        for a in at.admissible.iter() {
            if at.q.visits(at.key, a) > 0 && at.q.value(at.key, a) < at.best_q - VETO_GAP {
                out.insert(a);
            }
        }
        out = ActionSet(out.0 | at.taken.0);
        for &(a, p) in at.critic.unwrap_or_default() {
            if p < VETO_BELOW {
                out.insert(a);
            }
        }
        out
    }

    /// Every model's distribution over the options not vetoed.
    fn judged(
        &self,
        _: Controller,
        distribution: Vec<(Action, f64)>,
        at: &Situation<'_>,
    ) -> Vec<(Action, f64)> {
        crate::instruct::normalise(
            (distribution.into_iter())
                .filter(|(a, _)| at.allowed.contains(*a))
                .collect(),
        )
    }

    fn ties(&self) -> TieRule {
        TieRule::Drawn
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{D, G, P, close};
    use super::super::{margin, top_ties};
    use super::*;

    #[test]
    fn critic_counts_the_gap_below_equally_good_options() {
        // two baskets of the right colour at 0.48, the drop at 0.04: the margin is 0, the
        // gap below the tie 0.44
        let d = [(P, 0.04), (D, 0.48), (G, 0.48)];
        assert!(close(margin(&d), 0.0));
        let (tops, gap) = top_ties(&d);
        assert_eq!(tops, vec![D, G]);
        assert!(close(gap, 0.44));
        let mln = Evidence { visits: None };
        assert!(close(Critic.confidence(&d, &mln), 0.44));
        // uniform: no gap; a single option: its probability
        assert!(close(top_ties(&[(P, 0.5), (D, 0.5)]).1, 0.0));
        assert!(close(top_ties(&[(P, 1.0)]).1, 1.0));
        // a learner with one update is shrunk as under `visits`
        let q1 = Evidence { visits: Some(1) };
        assert!(close(Critic.confidence(&[(P, 0.9), (D, 0.1)], &q1), 0.2));
    }
}
