//! How sure each model is, and who acts. The paper's margin (eq. 4) and four measures of
//! ours aimed at what its section 6.3 finds missing: evidence and earned returns.

use crate::domain::Action;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ConfidenceKind {
    /// Eq. 4: top probability minus the second.
    Margin,
    /// One minus the normalised entropy of the distribution.
    Entropy,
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
    pub const ALL: [ConfidenceKind; 5] = [
        ConfidenceKind::Margin,
        ConfidenceKind::Entropy,
        ConfidenceKind::Visits,
        ConfidenceKind::Returns,
        ConfidenceKind::Critic,
    ];
    /// The measure a session uses unless told otherwise.
    pub const DEFAULT: ConfidenceKind = ConfidenceKind::Critic;

    /// How a tie between equally confident models is broken under this measure, as the
    /// app and the run summary say it: `ties are broken {tie_rule}`.
    pub fn tie_rule(self) -> &'static str {
        match self {
            ConfidenceKind::Critic => "by a seeded draw",
            _ => "in the order pi > Phi > Q",
        }
    }
}

crate::named!(ConfidenceKind, "a confidence measure");

/// Pseudo-count of the `Visits` shrinkage.
pub const VISITS_K: f64 = 3.0;
/// Log-probability lost per unit of return the critic expects an option to forgo.
pub const RETURNS_BETA: f64 = 2.0;
/// `Critic`: the full-state Q-learner vetoes an option it has tried at a state when its
/// value there lies this far (in return) below the best admissible option's. A wrong drop
/// (-50) is worth -10 after one update at alpha 0.2; a plain step costs 1.
pub const VETO_GAP: f64 = 5.0;
/// `Critic`: a critic MLN vetoes an option it gives less than this probability of being
/// right (at least 3:1 that it is wrong; a critic learned from a handful of judged options
/// can be mildly wrong about a right one, and a veto costs steps).
pub const VETO_BELOW: f64 = 0.25;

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

pub fn margin(distribution: &[(Action, f64)]) -> f64 {
    top_two(distribution).1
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

fn shrink(n: u32) -> f64 {
    n as f64 / (n as f64 + VISITS_K)
}

pub fn confidence(
    kind: ConfidenceKind,
    distribution: &[(Action, f64)],
    evidence: &Evidence,
) -> f64 {
    let shrunk_margin = || margin(distribution) * evidence.visits.map_or(1.0, shrink);
    match kind {
        ConfidenceKind::Margin => margin(distribution),
        ConfidenceKind::Entropy => entropy_confidence(distribution),
        // `Returns` distributions arrive tempered (see `temper`)
        ConfidenceKind::Visits | ConfidenceKind::Returns => shrunk_margin(),
        ConfidenceKind::Critic => top_ties(distribution).1 * evidence.visits.map_or(1.0, shrink),
    }
}

/// The `Returns` reweighting of an instruction model's distribution by the critic.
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

    const P: Action = Action::Pickup;
    const D: Action = Action::Drop;
    const G: Action = Action::Goto(Thing(0));

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn margin_is_equation_four() {
        assert!(close(margin(&[(P, 0.7), (D, 0.2), (G, 0.1)]), 0.5));
        assert!(close(margin(&[(P, 0.1), (D, 0.45), (G, 0.45)]), 0.0));
        assert_eq!(top_two(&[(P, 0.1), (D, 0.45), (G, 0.45)]).0, Some(D));
        assert!(close(margin(&[(G, 1.0)]), 1.0));
        assert_eq!(margin(&[]), 0.0);
    }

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

    #[test]
    fn visits_shrink_only_learners() {
        let d = [(P, 0.9), (D, 0.1)];
        let mln = Evidence { visits: None };
        let q1 = Evidence { visits: Some(1) };
        assert!(close(confidence(ConfidenceKind::Visits, &d, &mln), 0.8));
        // one update: 0.8 * 1 / (1 + 3)
        assert!(close(confidence(ConfidenceKind::Visits, &d, &q1), 0.2));
        assert!(close(confidence(ConfidenceKind::Margin, &d, &q1), 0.8));
    }

    #[test]
    fn returns_temper_what_the_critic_knows_is_worse() {
        let d = [(P, 0.6), (D, 0.4)];
        // the critic saw the state 9 times and rates P 1 unit below the best (D):
        // p'(P) ~ 0.6 exp(2 * -1 * 9/12) = 0.6 e^-1.5, p'(D) ~ 0.4
        let t = temper(&d, |a| if a == P { -1.0 } else { 0.0 }, 9);
        let (wp, wd) = (0.6 * (-1.5f64).exp(), 0.4);
        assert!(close(t[0].1, wp / (wp + wd)) && close(t[1].1, wd / (wp + wd)));
        assert_eq!(top_two(&t).0, Some(D));
        // an unvisited state leaves the distribution alone
        assert_eq!(temper(&d, |_| -10.0, 0), d.to_vec());
    }

    #[test]
    fn arbitration_picks_the_most_confident_and_breaks_ties_in_order() {
        assert_eq!(arbitrate(&[0.2, 0.9, 0.5]), (1, false));
        assert_eq!(arbitrate(&[1.0, 1.0, 0.5]), (0, true));
        assert_eq!(arbitrate(&[0.3, 0.7, 0.7]), (1, true));
        assert_eq!(arbitrate(&[0.0]), (0, false));
    }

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
        assert!(close(confidence(ConfidenceKind::Critic, &d, &mln), 0.44));
        // uniform: no gap; a single option: its probability
        assert!(close(top_ties(&[(P, 0.5), (D, 0.5)]).1, 0.0));
        assert!(close(top_ties(&[(P, 1.0)]).1, 1.0));
        // a learner with one update is shrunk as under `visits`
        let q1 = Evidence { visits: Some(1) };
        assert!(close(
            confidence(ConfidenceKind::Critic, &[(P, 0.9), (D, 0.1)], &q1),
            0.2
        ));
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

    // the same shape as start_modes_parse and teacher_kinds_parse: each type's own names
    #[test]
    fn names_parse() {
        let all = ConfidenceKind::ALL.map(|k| k.to_string());
        assert_eq!(all, ["margin", "entropy", "visits", "returns", "critic"]);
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
