//! `top`: a model is as sure as the probability of its top option (the maximum softmax
//! probability, the usual baseline of a classifier's confidence). Unlike the margin, a
//! model split between two equally good options still counts as half sure; unlike
//! `entropy`, how the rest of the probability spreads does not matter.

use super::{Evidence, Measure};
use crate::domain::Action;

pub struct Top;

impl Measure for Top {
    fn confidence(&self, distribution: &[(Action, f64)], _: &Evidence) -> f64 {
        top_probability(distribution)
    }
}

/// The largest probability of the distribution; 0 for an empty one.
pub fn top_probability(distribution: &[(Action, f64)]) -> f64 {
    distribution.iter().map(|(_, p)| *p).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::super::tests::{D, G, P, close};
    use super::super::{ConfidenceKind, arbitrate, margin};
    use super::*;

    #[test]
    fn the_top_probability_by_hand() {
        assert!(close(top_probability(&[(P, 0.7), (D, 0.2), (G, 0.1)]), 0.7));
        assert!(close(
            top_probability(&[(P, 0.1), (D, 0.45), (G, 0.45)]),
            0.45
        ));
        assert!(close(top_probability(&[(G, 1.0)]), 1.0));
        assert_eq!(top_probability(&[]), 0.0);
        // the evidence behind a distribution does not shrink it
        let q1 = Evidence { visits: Some(1) };
        assert!(close(Top.confidence(&[(P, 0.9), (D, 0.1)], &q1), 0.9));
    }

    #[test]
    fn a_model_split_between_two_good_options_beats_a_flat_one() {
        // pi hesitates between two baskets (margin 0); Q, knowing nothing, is uniform
        // over four options (margin 0 too): the margin ties them and hands the decision to
        // pi by order alone, the top probability to pi by 0.45 against 0.25
        let pi = [(P, 0.45), (D, 0.45), (G, 0.1)];
        let q = [
            (P, 0.25),
            (D, 0.25),
            (G, 0.25),
            (Action::Goto(crate::domain::Thing(1)), 0.25),
        ];
        assert_eq!(arbitrate(&[margin(&pi), margin(&q)]), (0, true));
        let top = ConfidenceKind::Top.measure();
        let none = Evidence { visits: None };
        let c = [top.confidence(&pi, &none), top.confidence(&q, &none)];
        assert!(close(c[0], 0.45) && close(c[1], 0.25));
        assert_eq!(arbitrate(&c), (0, false));
    }
}
