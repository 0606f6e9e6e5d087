//! The bound on a session's memory. Of what a session keeps, two parts grow with every
//! episode however long it runs: the history (one `EpisodeRow` per finished episode) and
//! the replays (one `EpisodeTrace` per episode, with every step's decision). Together they
//! are held under `SessionConfig::max_memory`: when a finished episode's trace takes them
//! over it, the oldest replays are dropped, first to last, and the episode numbers they
//! covered are remembered so that replay and `explain` can say the episode is no longer
//! kept. The history is never dropped (the CSV and the plots read it): it costs
//! [`HISTORY_ROW_BYTES`] an episode, so that a bound of [`DEFAULT_MAX_MEMORY`] holds the
//! history of some 400,000 episodes. What the robot has learned (the Q-tables, the
//! examples, the models) is not counted: it is the session itself, and the examples are
//! bounded by `MAX_EARNED`.

use super::{EpisodeRow, EpisodeTrace, Session};

/// The default bound on the history and the replays of a session together: 32 MiB, the
/// replays of some 5,600 episodes of IF in the paper's room (about 450 bytes a step),
/// 8,600 of Q, or 700 of Q in the eight-and-four room while it still wanders.
pub const DEFAULT_MAX_MEMORY: usize = 32 << 20;

/// The default bound on each Q-table of a session (`SessionConfig::max_q_memory`): what
/// the robot has learned by trial is bounded apart from the history and the replays, and
/// beyond it the least updated states are forgotten (`rl::table`).
pub const DEFAULT_MAX_Q_MEMORY: usize = crate::rl::DEFAULT_MAX_Q_BYTES;

/// States whose models' outputs are cached at most (`Session::outputs`): some 600 bytes
/// each in the eight-and-four room (the pi model's distribution, the critics' and the Phi
/// model's), so some 20 MB. The cache is a function of the models (a loaded session
/// starts with it empty and decides the same), so emptying it when full changes no
/// decision, only the time to compute the outputs of the states met again.
pub const MAX_CACHED_OUTPUTS: usize = 1 << 15;

/// Bytes one episode's row of the history takes.
pub const HISTORY_ROW_BYTES: usize = std::mem::size_of::<EpisodeRow>();

/// Why an episode cannot be replayed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NotKept {
    /// Its replay was dropped to keep the session under its memory bound.
    #[error(
        "episode {0} is no longer kept for replay: the session keeps the replays of its latest episodes within its memory bound ({mib:.1} MiB with the history; the latest {2} episodes are kept)",
        mib = *.1 as f64 / f64::from(1 << 20)
    )]
    Dropped(u32, usize, usize),
    /// It was never recorded (a save from before replays, or the episodes of the room a
    /// session was transferred from).
    #[error("episode {0} was not recorded for replay (a save from before replays were kept)")]
    NotRecorded(u32),
}

impl Session {
    /// Keeps the history and the replays within the session's memory bound, dropping the
    /// oldest replays first (the one in progress is never dropped: it is at most one
    /// episode's `step_cap` steps).
    pub(super) fn keep_within_bound(&mut self) {
        let history = self.history.len() * HISTORY_ROW_BYTES;
        while self.trace_bytes + history > self.config.max_memory {
            let Some(t) = self.traces.pop_front() else {
                break;
            };
            self.trace_bytes -= t.heap_bytes();
            self.replays_dropped = self.replays_dropped.max(t.episode + 1);
        }
    }

    /// A finished episode's trace, kept for replay within the bound.
    pub(super) fn keep_trace(&mut self, mut trace: EpisodeTrace) {
        trace.steps.shrink_to_fit();
        for step in &mut trace.steps {
            step.q.shrink_to_fit();
        }
        self.trace_bytes += trace.heap_bytes();
        self.traces.push_back(trace);
        self.keep_within_bound();
    }

    /// Empties the models' output cache when it is full and `key` is not in it.
    pub(super) fn outputs_within_bound(&mut self, key: u128) {
        if self.outputs.len() >= MAX_CACHED_OUTPUTS && !self.outputs.contains_key(&key) {
            self.outputs.clear();
        }
    }

    /// Bounds the history and the replays by `bytes` from now on (`sorter serve
    /// --max-session-memory`), dropping the oldest replays at once if they are over it.
    pub fn set_max_memory(&mut self, bytes: usize) {
        self.config.max_memory = bytes;
        self.keep_within_bound();
    }

    /// Bounds each Q-table by `bytes` from now on, forgetting the least updated states at
    /// once if one is over it.
    pub fn set_max_q_memory(&mut self, bytes: usize) {
        self.config.max_q_memory = bytes;
        self.q.set_max_bytes(bytes);
        self.phi_q.set_max_bytes(bytes);
    }

    /// Why this session's save could not be loaded, if it could not: a session taught in
    /// another room (`transfer`) holds examples of that room's states.
    pub fn unsavable(&self) -> Option<&'static str> {
        (self.earlier_rows > 0).then_some(
            "a session taught in another room cannot be saved: its examples are states of that room",
        )
    }

    /// Bytes the history and the kept replays take now (what the bound holds down).
    pub fn bounded_bytes(&self) -> usize {
        self.history.len() * HISTORY_ROW_BYTES + self.trace_bytes
    }

    /// Episodes before this one had their replays dropped to keep the bound (0: none).
    pub fn replays_dropped(&self) -> u32 {
        self.replays_dropped
    }

    /// Why the finished episode `episode` (0-based) has no trace to replay.
    pub fn not_kept(&self, episode: u32) -> NotKept {
        if episode < self.replays_dropped {
            NotKept::Dropped(episode + 1, self.config.max_memory, self.traces.len())
        } else {
            NotKept::NotRecorded(episode + 1)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::{AgentKind, SessionConfig};
    use crate::domain::{Layout, StartMode};

    fn run(max_memory: usize, episodes: u32) -> Session {
        let mut config = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 7);
        config.max_memory = max_memory;
        crate::experiment::run(config, episodes, &mut |_, _| {}).unwrap()
    }

    #[test]
    fn the_oldest_replays_are_dropped_beyond_the_bound_and_no_decision_changes() {
        let bound = 256 << 10;
        let bounded = run(bound, 200);
        let whole = run(usize::MAX, 200);
        assert_eq!(bounded.history(), whole.history());
        assert!(
            bounded.bounded_bytes() <= bound,
            "{}",
            bounded.bounded_bytes()
        );
        assert!(
            whole.bounded_bytes() > bound,
            "the test must cross the bound"
        );
        let first = bounded.traces().front().unwrap().episode;
        assert_eq!(first, bounded.replays_dropped());
        assert!(first > 0);
        // the kept ones are the latest, whole and equal to the unbounded session's
        let kept: Vec<_> = bounded.traces().iter().collect();
        assert_eq!(kept.len() as u32, bounded.episode() - first);
        for t in kept {
            assert_eq!(Some(t), whole.trace(t.episode));
        }
        assert!(bounded.trace(first - 1).is_none());
        let said = bounded.not_kept(0).to_string();
        assert!(
            said.starts_with("episode 1 is no longer kept for replay"),
            "{said}"
        );
        assert_eq!(
            whole.not_kept(0),
            NotKept::NotRecorded(1),
            "an episode never dropped is said not recorded"
        );
    }

    /// A Q session in the paper's room from random starts, run episode by episode with
    /// each Q-table bounded by `max_q`: its history, and the first episode after which a
    /// state had been forgotten.
    fn q_run(max_q: usize, episodes: u32) -> (Session, Option<u32>) {
        let mut config = SessionConfig::new(Layout::classic(), AgentKind::Q, StartMode::Random, 5);
        config.max_q_memory = max_q;
        let mut s = Session::new(config);
        let mut first_drop = None;
        for _ in 0..episodes {
            s.run_episode();
            if s.q().states_dropped() > 0 && first_drop.is_none() {
                first_drop = Some(s.episode());
            }
        }
        (s, first_drop)
    }

    #[test]
    fn no_decision_changes_until_the_q_bound_is_reached_and_the_bound_holds() {
        let (whole, never) = q_run(usize::MAX, 150);
        assert_eq!(never, None);
        let (used, _) = whole.q().bytes();
        // a bound the table reaches exactly is never crossed: every decision is the same
        let (exact, none) = q_run(used, 150);
        assert_eq!(none, None);
        assert_eq!(exact.history(), whole.history());
        assert_eq!(crate::save::to_toml(&exact), crate::save::to_toml(&whole));
        // a third of it: states are forgotten, the table stays within the bound, and the
        // episodes before the first forgetting are the same
        let bound = used / 3;
        let (bounded, first) = q_run(bound, 150);
        let first = first.expect("a third of the table must forget states") as usize;
        assert!(bounded.q().bytes().0 <= bound, "{:?}", bounded.q().bytes());
        assert!(bounded.q().states() < whole.q().states());
        assert_eq!(
            bounded.history()[..first - 1],
            whole.history()[..first - 1],
            "the episodes before the first forgetting"
        );
        assert_ne!(bounded.history(), whole.history(), "forgetting must tell");
    }

    #[test]
    fn a_bounded_q_session_resumed_forgets_as_one_never_stopped() {
        let (whole, _) = q_run(usize::MAX, 60);
        let bound = whole.q().bytes().0 / 3;
        let (straight, first) = q_run(bound, 120);
        let first = first.expect("the bound is reached");
        assert!(
            first < 60,
            "the save must come after the first forgetting: {first}"
        );
        let (half, _) = q_run(bound, 60);
        let text = crate::save::to_toml(&half);
        let mut resumed = crate::save::from_toml(&text, "s.toml").unwrap();
        resumed.set_max_q_memory(bound);
        assert_eq!(
            crate::save::to_toml(&resumed),
            text,
            "the bound drops nothing more"
        );
        for _ in 0..60 {
            resumed.run_episode();
        }
        assert_eq!(resumed.history(), straight.history());
        assert_eq!(
            crate::save::to_toml(&resumed),
            crate::save::to_toml(&straight)
        );
    }

    #[test]
    fn emptying_the_models_output_cache_changes_no_decision() {
        let config = || {
            let mut c = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 9);
            c.teacher = crate::instruct::TeacherKind::Noisy(0.3);
            c
        };
        let drive = |empty: bool| {
            let mut s = Session::new(config());
            for _ in 0..46 {
                if s.needs_model_learning() {
                    s.learn_models(&mut |_, _| {}).unwrap();
                }
                loop {
                    if empty {
                        s.outputs.clear();
                    }
                    if s.step().finished.is_some() {
                        break;
                    }
                }
            }
            s
        };
        // every step of one meets an empty cache
        let (whole, emptied) = (drive(false), drive(true));
        assert_eq!(whole.history().len(), 46);
        assert_eq!(emptied.history(), whole.history());
        assert_eq!(crate::save::to_toml(&emptied), crate::save::to_toml(&whole));
    }

    #[test]
    fn a_lower_bound_set_later_drops_at_once_and_a_save_keeps_what_was_dropped() {
        let mut s = run(usize::MAX, 60);
        s.set_max_memory(64 << 10);
        assert!(s.bounded_bytes() <= 64 << 10);
        let dropped = s.replays_dropped();
        assert!(dropped > 0);
        let text = crate::save::to_toml(&s);
        let mut loaded = crate::save::from_toml(&text, "s.toml").unwrap();
        assert_eq!(loaded.replays_dropped(), dropped);
        // a loaded session takes its loader's bound, and keeps what it can under it
        loaded.set_max_memory(64 << 10);
        assert!(crate::save::to_toml(&loaded) == text);
    }

    #[test]
    fn replays_before_the_dropped_mark_are_refused() {
        let mut s = run(usize::MAX, 30);
        s.set_max_memory(64 << 10);
        let text = crate::save::to_toml(&s);
        let n = s.replays_dropped();
        let bad = text.replacen(
            &format!("replays_dropped = {n}"),
            &format!("replays_dropped = {}", n + 1),
            1,
        );
        let e = crate::save::from_toml(&bad, "s.toml")
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("replays[0].episode: expected finished episodes in order"),
            "{e}"
        );
        let past = format!("replays_dropped = {}", s.episode() + 1);
        let bad = text.replacen(&format!("replays_dropped = {n}"), &past, 1);
        let e = crate::save::from_toml(&bad, "s.toml")
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("progress.replays_dropped: expected at most"),
            "{e}"
        );
    }
}
