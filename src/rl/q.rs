//! The SMDP Q-learner: Q(s,o) <- (1-a) Q(s,o) + a [R + gamma^tau max_o' Q(s',o')].

use super::table::{Row, Table};
use crate::domain::{Action, ActionSet, MAX_ACTIONS};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Hyperparameters. The defaults reach the optimum of the classic room from a fixed start
/// in a few hundred episodes (see README).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QConfig {
    /// Learning rate.
    pub alpha: f64,
    /// Discount per unit of time; an option of duration tau discounts by gamma^tau.
    pub gamma: f64,
    /// Exploration at the first episode.
    pub epsilon: f64,
    /// Exploration never falls below this.
    pub epsilon_min: f64,
    /// Multiplied into epsilon at the end of every episode.
    pub epsilon_decay: f64,
    /// Q of a state-action pair never updated.
    pub initial: f64,
}

impl Default for QConfig {
    fn default() -> QConfig {
        QConfig {
            alpha: 0.2,
            gamma: 0.95,
            epsilon: 0.1,
            epsilon_min: 0.01,
            epsilon_decay: 0.995,
            initial: 0.0,
        }
    }
}

/// The bound on a Q-table's memory unless the session states another
/// (`SessionConfig::max_q_memory`): 64 MiB, some 800,000 states met of the eight-and-four
/// room at the two or three options a state is left by (`table.rs`).
pub const DEFAULT_MAX_Q_BYTES: usize = 64 << 20;

/// Q-values keyed by a packed state (the full state's or a projection's), in compact rows
/// within a bound on their memory (`table.rs`): beyond it the least updated states are
/// forgotten, and met again as new.
#[derive(Clone, Debug)]
pub struct QLearner {
    config: QConfig,
    epsilon: f64,
    table: Table,
}

impl QLearner {
    /// A learner that knows nothing yet, bounded by [`DEFAULT_MAX_Q_BYTES`].
    pub fn new(config: QConfig) -> QLearner {
        QLearner {
            config,
            epsilon: config.epsilon,
            table: Table::new(DEFAULT_MAX_Q_BYTES),
        }
    }

    /// The same learner bounded by `max_bytes` (rows dropped at once if over it).
    pub fn bounded(mut self, max_bytes: usize) -> QLearner {
        self.set_max_bytes(max_bytes);
        self
    }

    /// Bounds the table by `max_bytes` from now on, forgetting the least updated states at
    /// once if it is over.
    pub fn set_max_bytes(&mut self, max_bytes: usize) {
        self.table.set_max_bytes(max_bytes);
    }

    /// A learner resumed from a saved session: its rows by key, each given once (some
    /// `capacity` of them: the map is made that large at once), bounded by `max_bytes` once
    /// they are all in. The rows come one at a time, as they are read, so that a load never
    /// holds a million of them in a list beside the table.
    pub(crate) fn resume(
        config: QConfig,
        epsilon: f64,
        rows: impl IntoIterator<Item = (u128, Row)>,
        capacity: usize,
        max_bytes: usize,
    ) -> QLearner {
        let mut table = Table::with_capacity(usize::MAX, capacity);
        for (key, row) in rows {
            table.insert(key, row);
        }
        table.set_max_bytes(max_bytes);
        QLearner {
            config,
            epsilon,
            table,
        }
    }

    /// The rows of the states met, sorted by key.
    pub(crate) fn rows(&self) -> Vec<(u128, &Row)> {
        self.table.sorted()
    }

    pub fn config(&self) -> &QConfig {
        &self.config
    }
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }
    /// States with at least one update (those kept within the bound).
    pub fn states(&self) -> usize {
        self.table.len()
    }

    /// The bytes the table's rows are counted at, and its bound.
    pub fn bytes(&self) -> (usize, usize) {
        (self.table.bytes(), self.table.max_bytes())
    }

    /// States forgotten to keep the bound since this learner was made or loaded.
    pub fn states_dropped(&self) -> u64 {
        self.table.dropped()
    }

    pub fn value(&self, key: u128, a: Action) -> f64 {
        let initial = self.config.initial;
        self.table
            .get(key)
            .map_or(initial, |r| r.value(a.index(), initial))
    }

    /// Updates of (s, a) so far.
    pub fn visits(&self, key: u128, a: Action) -> u32 {
        self.table.get(key).map_or(0, |r| r.visits(a.index()))
    }

    /// Updates of any action at s so far.
    pub fn state_visits(&self, key: u128) -> u32 {
        self.table.get(key).map_or(0, Row::state_visits)
    }

    /// Q(s, .) in one look-up; untried pairs hold the initial value.
    fn row(&self, key: u128) -> [f64; MAX_ACTIONS] {
        let mut q = [self.config.initial; MAX_ACTIONS];
        if let Some(r) = self.table.get(key) {
            for (i, v, _) in r.options() {
                q[i] = v;
            }
        }
        q
    }

    fn max_value(&self, key: u128, admissible: ActionSet) -> f64 {
        let q = self.row(key);
        admissible
            .iter()
            .map(|a| q[a.index()])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// A greedy action, ties broken uniformly at random.
    pub fn greedy(&self, key: u128, admissible: ActionSet, rng: &mut impl Rng) -> Action {
        let q = self.row(key);
        let best = admissible
            .iter()
            .map(|a| q[a.index()])
            .fold(f64::NEG_INFINITY, f64::max);
        let mut ties = ActionSet::default();
        admissible
            .iter()
            .filter(|a| q[a.index()] == best)
            .for_each(|a| ties.insert(a));
        if ties.len() == 1 {
            return ties.nth(0).expect("one tie");
        }
        ties.nth(rng.random_range(0..ties.len()))
            .expect("admissible set is never empty in a live state")
    }

    /// Epsilon-greedy.
    pub fn act(&self, key: u128, admissible: ActionSet, rng: &mut impl Rng) -> Action {
        self.act_among(key, admissible, admissible, rng)
    }

    /// Epsilon-greedy with the exploration drawn from `explore` and the greedy choice made
    /// among `greedy` (a critic may strike options from the latter, never from the former:
    /// exploration is how a wrong veto is found out).
    pub fn act_among(
        &self,
        key: u128,
        explore: ActionSet,
        greedy: ActionSet,
        rng: &mut impl Rng,
    ) -> Action {
        if rng.random::<f64>() < self.epsilon {
            let k = rng.random_range(0..explore.len());
            explore.nth(k).expect("k < len")
        } else {
            self.greedy(key, greedy, rng)
        }
    }

    /// Eq. 2. `next` is None when the option ended the episode (no value beyond it).
    pub fn update(
        &mut self,
        key: u128,
        a: Action,
        reward: f64,
        tau: f64,
        next: Option<(u128, ActionSet)>,
    ) {
        let future = match next {
            Some((k, adm)) if !adm.is_empty() => {
                self.config.gamma.powf(tau) * self.max_value(k, adm)
            }
            _ => 0.0,
        };
        let (alpha, initial) = (self.config.alpha, self.config.initial);
        self.table.update(key, a.index(), initial, |q, n| {
            (
                (1.0 - alpha) * q + alpha * (reward + future),
                n.saturating_add(1),
            )
        });
    }

    /// Call at the end of every episode: decays exploration.
    pub fn end_episode(&mut self) {
        self.epsilon = (self.epsilon * self.config.epsilon_decay).max(self.config.epsilon_min);
    }

    /// Softmax of Q(s, .) over the admissible actions at `temperature`; uniform on a state
    /// never updated, so that an ignorant learner has no margin.
    pub fn boltzmann(
        &self,
        key: u128,
        admissible: ActionSet,
        temperature: f64,
    ) -> Vec<(Action, f64)> {
        let n = admissible.len();
        if n == 0 {
            return Vec::new();
        }
        if self.table.get(key).is_none() {
            return admissible.iter().map(|a| (a, 1.0 / n as f64)).collect();
        }
        let q = self.row(key);
        let max = self.max_value(key, admissible);
        let weights: Vec<(Action, f64)> = admissible
            .iter()
            .map(|a| (a, ((q[a.index()] - max) / temperature).exp()))
            .collect();
        let z: f64 = weights.iter().map(|(_, w)| w).sum();
        weights.into_iter().map(|(a, w)| (a, w / z)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::Thing;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn set(actions: &[Action]) -> ActionSet {
        let mut s = ActionSet::default();
        actions.iter().for_each(|a| s.insert(*a));
        s
    }

    #[test]
    fn update_is_equation_two() {
        let cfg = QConfig {
            alpha: 0.5,
            gamma: 0.9,
            initial: 0.0,
            ..QConfig::default()
        };
        let mut q = QLearner::new(cfg);
        let (g1, g2) = (Action::Goto(Thing(1)), Action::Goto(Thing(2)));
        let adm = set(&[g1, g2]);
        // terminal update: Q = 0.5 * 0 + 0.5 * 50
        q.update(7, g1, 50.0, 1.0, None);
        assert_eq!(q.value(7, g1), 25.0);
        // Q(3,g2) = 0.5*0 + 0.5*(-1 + 0.9^2 * max(25, 0))
        q.update(3, g2, -1.0, 2.0, Some((7, adm)));
        assert!((q.value(3, g2) - 0.5 * (-1.0 + 0.81 * 25.0)).abs() < 1e-12);
        assert_eq!(q.visits(3, g2), 1);
        assert_eq!(q.state_visits(3), 1);
    }

    #[test]
    fn boltzmann_known_values_and_uniform_when_unseen() {
        let mut q = QLearner::new(QConfig {
            alpha: 1.0,
            ..QConfig::default()
        });
        let (p, g) = (Action::Pickup, Action::Goto(Thing(0)));
        let adm = set(&[p, g]);
        assert_eq!(q.boltzmann(1, adm, 1.0), vec![(p, 0.5), (g, 0.5)]);
        q.update(1, p, 2.0, 1.0, None); // Q(p) = 2, Q(g) = 0
        let d = q.boltzmann(1, adm, 1.0);
        let e = (2f64).exp();
        assert!((d[0].1 - e / (e + 1.0)).abs() < 1e-12);
        assert!((d[1].1 - 1.0 / (e + 1.0)).abs() < 1e-12);
    }

    #[test]
    fn epsilon_greedy_and_decay() {
        let cfg = QConfig {
            alpha: 1.0,
            epsilon: 0.0,
            epsilon_min: 0.0,
            ..QConfig::default()
        };
        let mut q = QLearner::new(cfg);
        let (p, g) = (Action::Pickup, Action::Goto(Thing(0)));
        q.update(1, g, 5.0, 1.0, None);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert!((0..100).all(|_| q.act(1, set(&[p, g]), &mut rng) == g));
        let mut explore = QLearner::new(QConfig {
            epsilon: 1.0,
            epsilon_decay: 0.5,
            epsilon_min: 0.2,
            ..cfg
        });
        explore.update(1, g, 5.0, 1.0, None);
        let picks = (0..1000)
            .filter(|_| explore.act(1, set(&[p, g]), &mut rng) == p)
            .count();
        assert!((400..600).contains(&picks), "{picks}");
        explore.end_episode();
        assert_eq!(explore.epsilon(), 0.5);
        explore.end_episode();
        explore.end_episode();
        assert_eq!(explore.epsilon(), 0.2);
    }
}
