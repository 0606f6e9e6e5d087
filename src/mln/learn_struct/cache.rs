//! The clause counts structure searches keep for the next ones, by database content.

use super::clause::Lit;
use crate::mln::dense::{Dense, Truth};
use rustc_hash::FxHashMap;

/// What structure searches leave for the next ones over much the same databases (a model
/// relearned with a few more examples, another teaching of the same starts): every
/// clause's live groundings in every database met, by the database's content, so that a
/// clause is walked once per distinct database. The results are the same without it.
#[derive(Default)]
pub struct ColumnCache {
    /// The MLN (in Alchemy syntax) and query predicates the counts are for.
    signature: (String, Vec<usize>),
    /// Every database met, as the walk reads it, by its slot.
    slots: FxHashMap<Walked, u32>,
    /// Per clause key, per slot: where its counts start in `counts` (`NOT_COUNTED` if not).
    segments: FxHashMap<Vec<Lit>, Vec<u32>>,
    /// The counts (small integers, exact in f32), one database's run after another.
    counts: Vec<f32>,
}

/// A slot whose counts of a clause are not kept.
const NOT_COUNTED: u32 = u32::MAX;
/// Counts and their places kept at most (4 bytes each: 32 MB); past it the next search
/// starts the cache afresh.
const MAX_CACHED_COUNTS: usize = 1 << 23;

impl std::fmt::Debug for ColumnCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "ColumnCache({} databases, {} clauses, {} counts)",
            self.slots.len(),
            self.segments.len(),
            self.counts.len()
        )
    }
}

impl ColumnCache {
    /// Ready for a search of `signature`: emptied when it was for another MLN or is full.
    pub(super) fn prepare(&mut self, signature: (String, Vec<usize>)) {
        let places: usize = self.segments.values().map(Vec::len).sum();
        if self.signature != signature || self.counts.len() + places > MAX_CACHED_COUNTS {
            *self = ColumnCache {
                signature,
                ..ColumnCache::default()
            };
        }
    }

    /// The slot of a database, a new one when its content was not met.
    pub(super) fn slot(&mut self, d: &Dense<'_>) -> u32 {
        let next = self.slots.len() as u32;
        *self.slots.entry(walked(d)).or_insert(next)
    }

    /// The counts of clause `key` in every database of `slots`, in `out` at `offsets`:
    /// copied where they were kept, else walked by `walk(database, its run of out)` and
    /// kept (unless one is not exact in f32; it is then walked again when met again).
    pub(super) fn counts(
        &mut self,
        key: &[Lit],
        slots: &[u32],
        offsets: &[usize],
        out: &mut [f64],
        walk: &mut dyn FnMut(usize, &mut [f64]),
    ) {
        if !self.segments.contains_key(key) {
            self.segments.insert(key.to_vec(), Vec::new());
        }
        let starts = self.segments.get_mut(key).expect("inserted");
        for (di, &slot) in slots.iter().enumerate() {
            let seg = &mut out[offsets[di]..offsets[di + 1]];
            let slot = slot as usize;
            if let Some(&start) = starts.get(slot).filter(|&&s| s != NOT_COUNTED) {
                let kept = &self.counts[start as usize..start as usize + seg.len()];
                for (x, &y) in seg.iter_mut().zip(kept) {
                    *x = f64::from(y);
                }
                continue;
            }
            walk(di, seg);
            let Ok(start) = u32::try_from(self.counts.len()) else {
                continue;
            };
            if seg.iter().all(|&x| f64::from(x as f32) == x) {
                self.counts.extend(seg.iter().map(|&x| x as f32));
                if starts.len() <= slot {
                    starts.resize(slot + 1, NOT_COUNTED);
                }
                starts[slot] = start;
            }
        }
    }
}

/// A database as the walk of a clause reads it (equal ones have equal counts): its
/// constants by type and its truth values.
type Walked = (Vec<Vec<String>>, Vec<Truth>);

fn walked(d: &Dense<'_>) -> Walked {
    let consts = d
        .consts
        .iter()
        .map(|c| c.iter().map(|s| s.to_string()).collect())
        .collect();
    (consts, d.val.clone())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mln::learn_struct::{StructureOptions, learn_structure, learn_structure_cached};
    use crate::mln::{Database, Mln};
    use rand::{Rng, SeedableRng};

    /// `count` databases of 4 things with random P and R; Goto is mostly the thing with
    /// both (few distinct databases, so that the searches meet the same ones again).
    fn databases(seed: u64, count: usize) -> Vec<Database> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..count)
            .map(|_| {
                let mut db = Database::new();
                let star = rng.random_range(0..4);
                for i in 0..4 {
                    let c = format!("T{i}");
                    db.add("P", &[&c], i == star || rng.random_bool(0.3))
                        .unwrap();
                    db.add("R", &[&c], i == star).unwrap();
                }
                let target = if rng.random_bool(0.8) {
                    star
                } else {
                    (star + 1) % 4
                };
                db.add("Goto", &[&format!("T{target}")], true).unwrap();
                db
            })
            .collect()
    }

    /// Searches with one cache carried through growing, shrinking, repeated and other
    /// MLNs' data learn what searches without it learn, to the bit, and the cache does
    /// walk each distinct database once per clause.
    #[test]
    fn a_cache_carried_across_searches_changes_no_result() {
        let mln = Mln::parse("P(thing)\nR(thing)\nGoto(thing!)\n", "g.mln").unwrap();
        let other = Mln::parse("P(thing)\nR(thing)\nGoto(thing)\n", "o.mln").unwrap();
        let all = databases(7, 60);
        let mut cache = ColumnCache::default();
        let opts = StructureOptions::default();
        for (m, train) in [
            (&mln, &all[..20]),
            (&mln, &all[..40]),
            (&mln, &all[10..25]),
            (&other, &all[..30]),
            (&mln, &all[..]),
        ] {
            let cached = learn_structure_cached(m, train, &["Goto"], &opts, &mut cache).unwrap();
            let fresh = learn_structure(m, train, &["Goto"], &opts).unwrap();
            assert_eq!(cached.to_alchemy(), fresh.to_alchemy());
            let weights = |x: &Mln| {
                x.formulas()
                    .iter()
                    .map(|f| f.weight().map(f64::to_bits))
                    .collect::<Vec<_>>()
            };
            assert_eq!(weights(&cached), weights(&fresh));
        }
        // the 60 databases have few distinct contents, each kept once
        assert!(cache.slots.len() < 60, "{cache:?}");
        assert!(!cache.segments.is_empty() && !cache.counts.is_empty());
    }
}
