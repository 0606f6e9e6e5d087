//! What the instruction models remember, so that no state is asked about twice: the
//! structure searches' clause counts (`ColumnStore`), each MLN's marginals by state
//! (`Memo`), and a state's evidence built once for every model that reads it
//! (`StateEvidence`). None of it changes an answer, only how often one is computed.

use super::LearnedMln;
use crate::domain::{State, Thing};
use crate::instruct::evidence::{indexed_evidence, state_database};
use crate::mln::{ColumnCache, Database, IndexedEvidence};
use rustc_hash::FxHashMap;
use std::sync::{Arc, Mutex};

/// The clause counts of structure searches, one cache per MLN (by title), shared by every
/// learning given the same store: a session's relearnings and its copies (an experiment's
/// arms), and in an experiment every teaching of one seed, which meet many of the same
/// states. It changes no result, only how often a clause is walked over a state.
#[derive(Clone, Default)]
pub struct ColumnStore(Arc<Mutex<FxHashMap<String, Arc<Mutex<ColumnCache>>>>>);

impl std::fmt::Debug for ColumnStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.0.lock().map_or(0, |m| m.len());
        write!(f, "ColumnStore({n} MLNs)")
    }
}

impl ColumnStore {
    /// Drops every cache (a learning after it starts afresh).
    pub fn clear(&self) {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).clear();
    }

    /// Runs `search` with the cache of the MLN `title`, or with an empty one while
    /// another thread searches with it (only speed is lost).
    pub(super) fn with_cache<T>(
        &self,
        title: &str,
        search: impl FnOnce(&mut ColumnCache) -> T,
    ) -> T {
        let cache = {
            let mut caches = self.0.lock().unwrap_or_else(|e| e.into_inner());
            Arc::clone(caches.entry(title.to_string()).or_default())
        };
        match cache.try_lock() {
            Ok(mut c) => search(&mut c),
            // a search that panicked left the counts empty (the search takes them out
            // while it runs), which is a cache like any other
            Err(std::sync::TryLockError::Poisoned(e)) => search(&mut e.into_inner()),
            Err(std::sync::TryLockError::WouldBlock) => search(&mut ColumnCache::default()),
        }
    }
}

/// A target atom's marginal: the thing its argument names (None for `Pickup`, `Drop`), and
/// its probability.
pub(super) type Marginal = (Option<Thing>, f64);

/// An MLN's marginals by the state's evidence (`evidence_key`), shared by every copy of
/// the MLN: the copies of one taught session (an experiment's arms) and the MLNs a
/// relearning kept (their examples did not change) meet the same states again, and a
/// marginal is a pure function of the MLN and the evidence, so a copy never asks twice.
#[derive(Clone, Default)]
pub(super) struct Memo(Arc<Mutex<FxHashMap<EvidenceKey, Arc<[Marginal]>>>>);

impl std::fmt::Debug for Memo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.0.lock().map_or(0, |m| m.len());
        write!(f, "Memo({n} states)")
    }
}

/// States an MLN's memo holds at most: some 300 bytes each (the key and a marginal per
/// grounding), so some 10 MB an MLN. A session in the eight-and-four room meets hundreds
/// of thousands of states, and a memo of every one took most of its memory (10,000
/// episodes of IF: 713 MB at its peak). A marginal is a pure function of the MLN and the
/// evidence, so emptying a full memo changes no answer, only the time to ask again.
const MEMO_STATES: usize = 1 << 15;

impl Memo {
    /// Empties the memo if no other MLN shares it.
    pub(super) fn forget_unless_shared(&self) {
        if Arc::strong_count(&self.0) == 1
            && let Ok(mut memo) = self.0.lock()
        {
            *memo = FxHashMap::default();
        }
    }
}

/// What a state's evidence depends on (`state_atoms`): how many objects and baskets, and
/// the packed colours, inBasket, Botat and Carrying.
type EvidenceKey = (usize, usize, u128);

fn evidence_key(state: &State) -> EvidenceKey {
    (state.n_objects(), state.n_baskets(), state.key().0)
}

/// A state's evidence, indexed or as a database, each built the first time a model needs
/// it.
pub struct StateEvidence<'s> {
    pub(super) state: &'s State,
    db: Option<Option<Database>>,
    /// With each `thing` constant's thing.
    indexed: Option<(IndexedEvidence, Vec<Thing>)>,
    /// Whether the models answer from (and into) their memos.
    remembered: bool,
}

impl<'s> StateEvidence<'s> {
    pub fn of(state: &'s State) -> StateEvidence<'s> {
        StateEvidence {
            state,
            db: None,
            indexed: None,
            remembered: true,
        }
    }

    /// As `of`, the models asked afresh, their memos neither read nor written (what a
    /// query at a new state costs, for the benchmarks).
    pub fn fresh(state: &'s State) -> StateEvidence<'s> {
        StateEvidence {
            remembered: false,
            ..StateEvidence::of(state)
        }
    }

    fn indexed(&mut self) -> &(IndexedEvidence, Vec<Thing>) {
        let state = self.state;
        self.indexed.get_or_insert_with(|| indexed_evidence(state))
    }

    /// None when the state cannot be written as evidence (models then read nothing).
    fn database(&mut self) -> Option<&Database> {
        let state = self.state;
        self.db
            .get_or_insert_with(|| state_database(state).ok())
            .as_ref()
    }
}

impl LearnedMln {
    /// P(target atom) for each grounding at `evidence`'s state, remembered. An
    /// inconsistent query reads nothing.
    pub(super) fn marginals(&self, evidence: &mut StateEvidence) -> Arc<[Marginal]> {
        if !evidence.remembered {
            return self.marginals_fresh(evidence);
        }
        let key = evidence_key(evidence.state);
        if let Some(m) = self.memo.0.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return m;
        }
        let fresh = self.marginals_fresh(evidence);
        if let Ok(mut memo) = self.memo.0.lock() {
            if memo.len() >= MEMO_STATES {
                memo.clear();
            }
            memo.insert(key, Arc::clone(&fresh));
        }
        fresh
    }

    /// As `marginals`, asking the MLN: with the indexed evidence where the MLN reads it,
    /// else with the database.
    fn marginals_fresh(&self, evidence: &mut StateEvidence) -> Arc<[Marginal]> {
        let mut out = Vec::new();
        let queried = if let Some(map) = &self.vocabulary {
            let (ev, things) = evidence.indexed();
            self.query
                .for_each_marginal_indexed(map, ev, &mut |args, p| {
                    out.push((args.first().map(|&i| things[i as usize]), p));
                })
        } else {
            let state = evidence.state;
            let Some(db) = evidence.database() else {
                return Arc::new([]);
            };
            self.query.for_each_marginal(db, &mut |_, args, p| {
                out.push((args.first().and_then(|a| state.thing_named(a)), p));
            })
        };
        if queried.is_err() {
            out.clear();
        }
        out.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::{AgentKind, SessionConfig};
    use crate::domain::{Action, Layout, StartMode, StartSampler, apply};
    use rand::SeedableRng;

    /// Every state met from `n` random starts of `layout`, walking random options.
    fn states(layout: &Layout, n: usize, seed: u64) -> Vec<State> {
        use rand::Rng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::new();
        for _ in 0..n {
            let mut s = StartSampler::new(layout).draw(&mut rng);
            while !s.is_done() && out.len() < 40 * n {
                out.push(s);
                let options: Vec<Action> = s.admissible().iter().collect();
                s = apply(&s, options[rng.random_range(0..options.len())]).0;
            }
        }
        out
    }

    /// Every MLN of models taught by a teacher who errs and relearned from rewards (so
    /// that critics are learned too) reads a state's indexed evidence as its database:
    /// the same marginals, bit for bit and in the same order, in the room it was taught
    /// in and in the large one.
    #[test]
    fn indexed_evidence_gives_the_database_marginals_bit_for_bit() {
        let mut config = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 3);
        config.teacher = crate::instruct::TeacherKind::Noisy(0.3);
        config.replays = false;
        let session = crate::experiment::run(config, 40, &mut |_, _| {}).unwrap();
        let models = session.models().expect("learned");
        assert!(!models.pi.critics.is_empty(), "a critic to check");
        let mut checked = 0;
        for layout in [Layout::classic(), Layout::large()] {
            for s in states(&layout, 30, 5) {
                let db = state_database(&s).unwrap();
                let (ev, things) = indexed_evidence(&s);
                for mln in models.all() {
                    let map = mln
                        .vocabulary
                        .as_ref()
                        .expect("every model reads states indexed");
                    let mut named = Vec::new();
                    (mln.query.for_each_marginal(&db, &mut |_, args, p| {
                        named.push((
                            s.thing_named(args.first().copied().unwrap_or("-")),
                            p.to_bits(),
                        ))
                    }))
                    .unwrap();
                    let mut indexed = Vec::new();
                    (mln.query
                        .for_each_marginal_indexed(map, &ev, &mut |args, p| {
                            indexed.push((args.first().map(|&i| things[i as usize]), p.to_bits()))
                        }))
                    .unwrap();
                    assert_eq!(named, indexed, "{} at {s}", mln.title());
                    checked += 1;
                }
            }
        }
        assert!(checked > 1000, "{checked}");
    }

    /// A model asked again, by itself or by a copy, answers from its memo what it
    /// answered the first time, and the memo is the fresh query's answer.
    #[test]
    fn the_memo_answers_what_the_model_answers() {
        let config = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 4);
        let session = crate::experiment::run(config, 5, &mut |_, _| {}).unwrap();
        let models = session.models().expect("learned");
        let copy = models.clone();
        for s in states(&Layout::classic(), 10, 6) {
            let first = models.outputs(&s);
            let again = copy.outputs(&s);
            assert_eq!(format!("{first:?}"), format!("{again:?}"));
            for mln in models.all() {
                let fresh = mln.marginals_fresh(&mut StateEvidence::of(&s));
                assert_eq!(mln.marginals(&mut StateEvidence::of(&s)), fresh);
            }
        }
        assert!(models.phi.model.memo.0.lock().unwrap().len() >= 10);
    }
}
