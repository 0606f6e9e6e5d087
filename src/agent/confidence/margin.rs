//! `margin`, the paper's eq. 4: a model is as sure as its top option is more probable than
//! the next.

use super::{Evidence, Measure};
use crate::domain::Action;

pub struct Margin;

impl Measure for Margin {
    fn confidence(&self, distribution: &[(Action, f64)], _: &Evidence) -> f64 {
        margin(distribution)
    }
}

/// Eq. 4: the top probability minus the second (a single option: its probability).
pub fn margin(distribution: &[(Action, f64)]) -> f64 {
    super::top_two(distribution).1
}

#[cfg(test)]
mod tests {
    use super::super::tests::{D, G, P, close};
    use super::*;

    #[test]
    fn margin_is_equation_four() {
        assert!(close(margin(&[(P, 0.7), (D, 0.2), (G, 0.1)]), 0.5));
        assert!(close(margin(&[(P, 0.1), (D, 0.45), (G, 0.45)]), 0.0));
        assert_eq!(
            super::super::top_two(&[(P, 0.1), (D, 0.45), (G, 0.45)]).0,
            Some(D)
        );
        assert!(close(margin(&[(G, 1.0)]), 1.0));
        assert_eq!(margin(&[]), 0.0);
    }
}
