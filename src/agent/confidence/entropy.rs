//! `entropy`: a model is as sure as its distribution is far from uniform, 1 - H(p) / ln n
//! over its n admissible options, so that every option's probability counts, not only the
//! top two.

use super::{Evidence, Measure};
use crate::domain::Action;

pub struct Entropy;

impl Measure for Entropy {
    fn confidence(&self, distribution: &[(Action, f64)], _: &Evidence) -> f64 {
        entropy_confidence(distribution)
    }
}

/// 1 - H(p) / ln(n); a single admissible action is certain.
pub fn entropy_confidence(distribution: &[(Action, f64)]) -> f64 {
    let n = distribution.len();
    if n <= 1 {
        return if n == 1 { 1.0 } else { 0.0 };
    }
    let h: f64 = distribution
        .iter()
        .filter(|(_, p)| *p > 0.0)
        .map(|(_, p)| -p * p.ln())
        .sum();
    (1.0 - h / (n as f64).ln()).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::super::tests::{D, P, close};
    use super::*;

    #[test]
    fn entropy_by_hand() {
        assert!(close(entropy_confidence(&[(P, 0.5), (D, 0.5)]), 0.0));
        assert!(close(entropy_confidence(&[(P, 1.0), (D, 0.0)]), 1.0));
        // p = (0.75, 0.25): H = -(0.75 ln 0.75 + 0.25 ln 0.25) = 0.5623351446; / ln 2
        let c = entropy_confidence(&[(P, 0.75), (D, 0.25)]);
        assert!(
            (c - (1.0 - 0.562_335_144_6 / 2f64.ln())).abs() < 1e-9,
            "{c}"
        );
    }
}
