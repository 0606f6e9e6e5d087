//! `returns`: `visits` on an instruction model's distribution tempered by the returns
//! actually earned, p'(a) ~ p(a) exp(beta * A(a) * n / (n + k)), A(a) = Q(s,a) - max_b Q(s,b)
//! from the full-state Q-learner with n updates of s. A proposal the Q-learner has learned
//! to be worse loses probability, and the model may propose something else.

use super::visits::{Visits, shrink};
use super::{Evidence, Measure, Situation};
use crate::agent::Controller;
use crate::domain::Action;

/// Log-probability lost per unit of return the Q-learner expects an option to forgo.
pub const RETURNS_BETA: f64 = 2.0;

pub struct Returns;

impl Measure for Returns {
    fn confidence(&self, distribution: &[(Action, f64)], evidence: &Evidence) -> f64 {
        Visits.confidence(distribution, evidence)
    }

    /// The instruction models' distributions are tempered; the Q-learner's is its own.
    fn judged(
        &self,
        model: Controller,
        distribution: Vec<(Action, f64)>,
        at: &Situation<'_>,
    ) -> Vec<(Action, f64)> {
        if model == Controller::Q {
            return distribution;
        }
        temper(&distribution, |a| at.advantage(a), at.visits)
    }
}

/// The reweighting of an instruction model's distribution by the Q-learner's advantages,
/// trusted as far as `critic_visits` updates of the state allow.
pub fn temper(
    distribution: &[(Action, f64)],
    advantage: impl Fn(Action) -> f64,
    critic_visits: u32,
) -> Vec<(Action, f64)> {
    let trust = shrink(critic_visits);
    let weighted: Vec<(Action, f64)> = distribution
        .iter()
        .map(|&(a, p)| (a, p * (RETURNS_BETA * advantage(a).min(0.0) * trust).exp()))
        .collect();
    let z: f64 = weighted.iter().map(|(_, p)| p).sum();
    if z > 0.0 {
        weighted.into_iter().map(|(a, p)| (a, p / z)).collect()
    } else {
        distribution.to_vec()
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{D, P, close};
    use super::super::top_two;
    use super::*;

    #[test]
    fn returns_temper_what_the_critic_knows_is_worse() {
        let d = [(P, 0.6), (D, 0.4)];
        // the Q-learner saw the state 9 times and rates P 1 unit below the best (D):
        // p'(P) ~ 0.6 exp(2 * -1 * 9/12) = 0.6 e^-1.5, p'(D) ~ 0.4
        let t = temper(&d, |a| if a == P { -1.0 } else { 0.0 }, 9);
        let (wp, wd) = (0.6 * (-1.5f64).exp(), 0.4);
        assert!(close(t[0].1, wp / (wp + wd)) && close(t[1].1, wd / (wp + wd)));
        assert_eq!(top_two(&t).0, Some(D));
        // an unvisited state leaves the distribution alone
        assert_eq!(temper(&d, |_| -10.0, 0), d.to_vec());
    }
}
