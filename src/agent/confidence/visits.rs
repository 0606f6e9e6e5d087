//! `visits`: the margin, with a Q-learner's margin shrunk by n / (n + k) for n updates of
//! its state, so that one lucky update does not hand control to an ignorant learner. The
//! instruction MLNs' evidence is the teacher's and is not shrunk.

use super::{Evidence, Measure, margin};
use crate::domain::Action;

/// Pseudo-count of the shrinkage.
pub const VISITS_K: f64 = 3.0;

pub struct Visits;

impl Measure for Visits {
    fn confidence(&self, distribution: &[(Action, f64)], evidence: &Evidence) -> f64 {
        margin(distribution) * trust(evidence)
    }
}

/// n / (n + k): how far n updates of a state make a learner's values worth trusting.
pub(super) fn shrink(n: u32) -> f64 {
    n as f64 / (n as f64 + VISITS_K)
}

/// The shrinkage of a model's confidence for the evidence behind it (none for an MLN).
pub(super) fn trust(evidence: &Evidence) -> f64 {
    evidence.visits.map_or(1.0, shrink)
}

#[cfg(test)]
mod tests {
    use super::super::ConfidenceKind;
    use super::super::tests::{D, P, close};
    use super::*;

    #[test]
    fn visits_shrink_only_learners() {
        let d = [(P, 0.9), (D, 0.1)];
        let mln = Evidence { visits: None };
        let q1 = Evidence { visits: Some(1) };
        assert!(close(Visits.confidence(&d, &mln), 0.8));
        // one update: 0.8 * 1 / (1 + 3)
        assert!(close(Visits.confidence(&d, &q1), 0.2));
        let margin = ConfidenceKind::Margin.measure();
        assert!(close(margin.confidence(&d, &q1), 0.8));
    }
}
