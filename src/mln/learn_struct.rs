//! Structure learning by beam search over clauses (after Kok & Domingos 2005, simplified).
//! Start: the given formulas plus a unit clause for each query predicate; the beam starts
//! from the unit clauses, the given soft clauses (over variables, one query literal) and
//! every clause accepted so far. Each round runs
//! a beam search for the single clause whose addition most improves the score (the
//! conditional log-likelihood of the query predicates after relearning all weights,
//! averaged per query grounding, minus `penalty` per literal of the learned clauses), adds it, and repeats until
//! no clause improves the score. Refinements: add a literal (either sign) that shares a
//! variable with the clause, or flip a literal's sign. Honest simplifications: every
//! candidate has exactly one query literal (with the evidence closed world, a clause
//! without one is a constant and contributes nothing to the conditional likelihood), so
//! candidates are scored on the fast factorised path with exact likelihood; the dense
//! evidence of every database and the feature column of every accepted clause are cached.

use super::compile::{CAtom, CExpr, CFormula, CLit, CTerm, compile, compile_one};
use super::compiled::{FastClause, fast_clauses, for_each_live};
use super::database::Database;
use super::dense::{Dense, Mode, Schema, Truth};
use super::error::MlnError;
use super::ground::next_combination;
use super::learn_weights::{BaseClasses, FastRows, fast_column, fast_rows};
use super::model::{Formula, Mln, Term, WeightedFormula};
use super::network::{open_mask, query_preds};
use rustc_hash::FxHashMap;
use rustc_hash::FxHashSet;
use smallvec::SmallVec;

/// Options for `learn_structure`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureOptions {
    /// Longest clause (literals).
    pub max_literals: usize,
    /// Most distinct variables in a clause.
    pub max_vars: usize,
    /// Beam width.
    pub beam: usize,
    /// Score penalty per literal of every learned clause.
    pub penalty: f64,
    /// Most clauses added.
    pub max_clauses: usize,
    /// Gaussian prior standard deviation for the weights (default 2, as discriminative).
    pub prior_sd: f64,
    /// L-BFGS iterations when scoring a candidate (warm-started).
    pub candidate_iters: usize,
}

impl Default for StructureOptions {
    fn default() -> Self {
        StructureOptions {
            max_literals: 3,
            max_vars: 3,
            beam: 5,
            penalty: 0.01,
            max_clauses: 10,
            prior_sd: 2.0,
            candidate_iters: 25,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct Lit {
    pred: usize,
    /// Its variables, inline up to two (a search clones and compares hundreds of
    /// thousands of literals, and a vector each was most of its allocations).
    args: SmallVec<[usize; 2]>,
    pos: bool,
}

#[derive(Debug, Clone)]
struct Clause {
    lits: Vec<Lit>,
    var_types: Vec<usize>,
}

impl Clause {
    /// A canonical key: literals sorted, variables renamed by first occurrence (repeated
    /// until stable, which identifies the usual renamings).
    fn key(&self, open: &[bool]) -> Vec<Lit> {
        let mut lits = self.lits.clone();
        // flipping the query literal only negates the feature (same model): ignore its sign
        for l in &mut lits {
            if open[l.pred] {
                l.pos = true;
            }
        }
        for _ in 0..3 {
            lits.sort();
            let mut map: Vec<Option<usize>> = vec![None; self.var_types.len()];
            let mut next = 0;
            for l in &mut lits {
                for a in &mut l.args {
                    let m = *map[*a].get_or_insert_with(|| {
                        next += 1;
                        next - 1
                    });
                    *a = m;
                }
            }
        }
        lits.sort();
        lits
    }

    /// The clause compiled as the grounder takes it (one Or of literals, typed variables).
    fn to_cformula(&self) -> CFormula {
        let lits: Vec<CExpr> = self
            .lits
            .iter()
            .map(|l| {
                let a = CExpr::Atom(CAtom {
                    pred: l.pred,
                    args: l.args.iter().map(|&v| CTerm::Var(v)).collect(),
                });
                if l.pos { a } else { CExpr::Not(Box::new(a)) }
            })
            .collect();
        let expr = CExpr::Or(lits);
        let cnf = Some(vec![
            self.lits
                .iter()
                .map(|l| CLit {
                    atom: CAtom {
                        pred: l.pred,
                        args: l.args.iter().map(|&v| CTerm::Var(v)).collect(),
                    },
                    pos: l.pos,
                })
                .collect(),
        ]);
        let mut free: Vec<usize> = Vec::new();
        for l in &self.lits {
            for &a in &l.args {
                if !free.contains(&a) {
                    free.push(a);
                }
            }
        }
        CFormula {
            weight: Some(0.0),
            var_types: self.var_types.clone(),
            free,
            expr,
            cnf,
        }
    }

    /// The clause as a formula of the MLN, its variables named a, b, c, ... in order.
    fn to_formula(&self, mln: &Mln) -> Formula {
        const NAMES: [&str; 12] = ["a", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k", "l"];
        let name = |v: usize| {
            if v < NAMES.len() {
                NAMES[v].to_string()
            } else {
                format!("x{v}")
            }
        };
        let parts: Vec<Formula> = self
            .lits
            .iter()
            .map(|l| {
                let a = Formula::Atom {
                    pred: mln.preds[l.pred].name.clone(),
                    args: l.args.iter().map(|&v| Term::Var(name(v))).collect(),
                };
                if l.pos { a } else { Formula::Not(Box::new(a)) }
            })
            .collect();
        if parts.len() == 1 {
            parts.into_iter().next().expect("one")
        } else {
            Formula::Or(parts)
        }
    }
}

struct Search<'a> {
    mln: &'a Mln,
    dense: Vec<Dense<'a>>,
    fr: FastRows,
    open: Vec<bool>,
    type_of: Vec<Vec<usize>>,
    opts: StructureOptions,
    buf: Vec<Vec<f64>>,
    /// The feature column of every clause met (its query literal positive), by key: each
    /// round meets most of the previous round's refinements again.
    columns: FxHashMap<Vec<Lit>, Vec<f64>>,
    /// Where each database's query atoms start in a clause's counts, and their total last.
    offsets: Vec<usize>,
    /// The counts of earlier searches, and each database's slot there.
    cache: ColumnCache,
    slot: Vec<u32>,
}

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
    fn prepare(&mut self, signature: (String, Vec<usize>)) {
        let places: usize = self.segments.values().map(Vec::len).sum();
        if self.signature != signature || self.counts.len() + places > MAX_CACHED_COUNTS {
            *self = ColumnCache {
                signature,
                ..ColumnCache::default()
            };
        }
    }

    /// The slot of a database, a new one when its content was not met.
    fn slot(&mut self, d: &Dense<'_>) -> u32 {
        let next = self.slots.len() as u32;
        *self.slots.entry(walked(d)).or_insert(next)
    }

    /// The counts of clause `key` in every database of `slots`, in `out` at `offsets`:
    /// copied where they were kept, else walked by `walk(database, its run of out)` and
    /// kept (unless one is not exact in f32; it is then walked again when met again).
    fn counts(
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

impl<'a> Search<'a> {
    /// The search over `train`: its evidence made dense once, and the rows of the
    /// factorised likelihood (which the hard given clauses prune).
    fn new(
        mln: &'a Mln,
        train: &'a [Database],
        qpreds: &[usize],
        open: Vec<bool>,
        given: &[FastClause],
        opts: &StructureOptions,
    ) -> Result<Search<'a>, MlnError> {
        let type_of: Vec<Vec<usize>> = mln
            .preds
            .iter()
            .map(|p| {
                p.args
                    .iter()
                    .map(|a| mln.type_index(a).expect("declared"))
                    .collect()
            })
            .collect();
        let schema = Schema::new(mln);
        let dense = train
            .iter()
            // the schema is computed once for all databases
            .map(|db| Dense::build_with(&schema, mln, db, &open, Mode::Train))
            .collect::<Result<Vec<_>, _>>()?;
        let names = Database::names(train);
        let hard: Vec<FastClause> = given
            .iter()
            .filter(|c| c.weight.is_none())
            .cloned()
            .collect();
        let fr = fast_rows(mln, &dense, qpreds, &hard, train, &names)?;
        let mut offsets = vec![0];
        for d in &dense {
            let nq: usize = qpreds.iter().map(|&q| d.pred_size(q)).sum();
            offsets.push(offsets.last().expect("first") + nq);
        }
        Ok(Search {
            mln,
            dense,
            fr,
            open,
            type_of,
            opts: opts.clone(),
            buf: Vec::new(),
            columns: Default::default(),
            offsets,
            cache: ColumnCache::default(),
            slot: Vec::new(),
        })
    }

    /// Counts with `cache`, which earlier searches (of the MLN `signature`) left.
    fn resume(&mut self, mut cache: ColumnCache, signature: (String, Vec<usize>)) {
        cache.prepare(signature);
        self.slot = self.dense.iter().map(|d| cache.slot(d)).collect();
        self.cache = cache;
    }

    /// The feature column of given formula `fi`: the sum of its fast clauses' columns.
    fn given_column(&mut self, given: &[FastClause], fi: usize) -> Vec<f64> {
        let mut col = vec![0.0; self.fr.rows.len()];
        for c in given.iter().filter(|c| c.formula == fi) {
            for (x, y) in col
                .iter_mut()
                .zip(fast_column(c, &self.dense, &self.fr, &mut self.buf))
            {
                *x += y;
            }
        }
        col
    }

    /// The unit clause of query predicate `q`, over fresh variables: `Q(a,b)`.
    fn unit_clause(&self, q: usize) -> Clause {
        Clause {
            lits: vec![Lit {
                pred: q,
                args: (0..self.type_of[q].len()).collect(),
                pos: true,
            }],
            var_types: self.type_of[q].clone(),
        }
    }

    /// One round of the beam search (Kok & Domingos 2005, section 4): refine the beam
    /// a literal at a time, up to `max_literals` steps; score every new non-redundant
    /// candidate by the likelihood with its weight fitted warm (`candidate_iters`) minus
    /// the literal penalty; keep the `beam` best and up to 3 x `beam` redundant stepping
    /// stones; return the best candidate met, with its score and feature column.
    fn best_clause(&mut self, r: &Round) -> Option<(f64, Clause, Vec<f64>)> {
        let opts = self.opts.clone();
        let mut beam = r.seeds.to_vec();
        let mut best: Option<(f64, Clause, Vec<f64>)> = None;
        let mut tried: FxHashSet<Vec<Lit>> = FxHashSet::default();
        // the accepted columns do not change within a round: their classes are found once
        let mut fitted = (self.fr.data.base_classes(), Default::default());
        for _step in 0..opts.max_literals {
            let mut scored: Vec<(f64, Clause, Vec<f64>)> = Vec::new();
            // redundant refinements cannot be added but may lead somewhere: `Pickup v
            // !Botat(a)` is constant, `Pickup v !Botat(a) v inBasket(a)` is not. Keep a few
            // of them in the beam as stepping stones.
            let mut stones: Vec<Clause> = Vec::new();
            for c in &beam {
                for d in self.refinements(c) {
                    if d.lits.iter().filter(|l| self.open[l.pred]).count() != 1 {
                        continue;
                    }
                    let key = d.key(&self.open);
                    if r.seen.contains(&key) || !tried.insert(key.clone()) {
                        continue;
                    }
                    let col = self.column(&d, key);
                    let Some(ll) = self.candidate_ll(r, &col, &mut fitted) else {
                        if stones.len() < 3 * opts.beam.max(1) {
                            stones.push(d);
                        }
                        continue;
                    };
                    let sc = ll * r.norm - opts.penalty * (r.base_lits + d.lits.len() as f64);
                    scored.push((sc, d, col));
                }
            }
            if scored.is_empty() && stones.is_empty() {
                break;
            }
            scored.sort_by(|a, b| b.0.total_cmp(&a.0));
            scored.truncate(opts.beam.max(1));
            if let Some(top) = scored.first()
                && best.as_ref().is_none_or(|b| top.0 > b.0)
            {
                best = Some(top.clone());
            }
            beam = scored.into_iter().map(|x| x.1).chain(stones).collect();
        }
        best
    }

    /// The likelihood with `col` added to the accepted features and the weights fitted
    /// warm (`candidate_iters`), or None when `col` is in their span. Different clauses
    /// often have the same column (every thing is an object or a basket, say) and within a
    /// round a column's answer is always the same, so `fitted` keeps it by the column's bits
    /// (beside the classes of the accepted columns, which every fit of the round splits).
    fn candidate_ll(
        &self,
        r: &Round,
        col: &[f64],
        (base, fitted): &mut (BaseClasses, rustc_hash::FxHashMap<Vec<u64>, Option<f64>>),
    ) -> Option<f64> {
        let bits = col.iter().map(|x| x.to_bits()).collect();
        *fitted.entry(bits).or_insert_with(|| {
            if r.basis.residual(col) <= REDUNDANT {
                return None;
            }
            let mut w0 = r.w.to_vec();
            w0.push(0.0);
            let (opts, data) = (&self.opts, &self.fr.data);
            let (_, _, ll) = data.fit_one_more(base, col, w0, opts.prior_sd, opts.candidate_iters);
            Some(ll)
        })
    }

    /// The feature column of a candidate clause over every training database, whose key
    /// is `key`. Renaming the variables leaves a column as it is and flipping the query
    /// literal negates it (exactly: its entries are small integers), so it is counted once
    /// per key.
    fn column(&mut self, c: &Clause, key: Vec<Lit>) -> Vec<f64> {
        let positive = c.lits.iter().any(|l| self.open[l.pred] && l.pos);
        if let Some(col) = self.columns.get(&key) {
            return signed(col.clone(), positive);
        }
        let counts = self.clause_counts(c, &key);
        let col: Vec<f64> = (self.fr.rows.iter())
            .map(|r| {
                r.map_or(0.0, |(di, qi)| {
                    counts[self.offsets[di as usize] + qi as usize]
                })
            })
            .collect();
        self.columns.insert(key, col.clone());
        signed(col, positive)
    }

    /// The live groundings of a clause (one query literal, taken as positive) per query
    /// atom of every database: walked, or copied from an earlier walk of an equal database.
    /// The clause is compiled for walking only when a database needs it.
    fn clause_counts(&mut self, c: &Clause, key: &[Lit]) -> Vec<f64> {
        let mut fast: Option<Vec<FastClause>> = None;
        let open = &self.open;
        let mut out = vec![0.0; *self.offsets.last().expect("first")];
        let (dense, bases) = (&self.dense, &self.fr.bases);
        let mut walk = |di: usize, seg: &mut [f64]| {
            let d = &dense[di];
            let fast = fast.get_or_insert_with(|| {
                let cf = c.to_cformula();
                fast_clauses(std::slice::from_ref(&cf), open).unwrap_or_default()
            });
            for f in fast.iter() {
                for_each_live(f, d, &mut |a| {
                    seg[bases[di][f.q.pred] + a - d.offset[f.q.pred]] += 1.0;
                });
            }
        };
        (self.cache).counts(key, &self.slot, &self.offsets, &mut out, &mut walk);
        out
    }

    /// Kok & Domingos's clause refinements: every sign flip of a non-query literal, and
    /// (below `max_literals`) every literal of either sign that shares a variable with the
    /// clause (each argument an existing variable of its type or a fresh one, within
    /// `max_vars`), not already in it; a second query literal is never added.
    fn refinements(&self, c: &Clause) -> Vec<Clause> {
        let mut out = Vec::new();
        // flip a sign
        for i in 0..c.lits.len() {
            if self.open[c.lits[i].pred] {
                continue; // only negates the feature
            }
            let mut d = c.clone();
            d.lits[i].pos = !d.lits[i].pos;
            out.push(d);
        }
        if c.lits.len() >= self.opts.max_literals {
            return out;
        }
        let has_query = c.lits.iter().any(|l| self.open[l.pred]);
        for p in 0..self.mln.preds.len() {
            if !(self.open[p] && has_query) {
                self.add_literals(c, p, &mut out);
            }
        }
        out
    }

    /// `c` with one more literal of predicate `p`, of either sign, into `out`: each
    /// argument an existing variable of its type or a fresh one (within `max_vars`), at
    /// least one shared with `c`, and not a literal `c` has.
    fn add_literals(&self, c: &Clause, p: usize, out: &mut Vec<Clause>) {
        let tys = &self.type_of[p];
        let mut choices: Vec<Vec<Option<usize>>> = Vec::new();
        for &t in tys {
            let mut ch: Vec<Option<usize>> = (0..c.var_types.len())
                .filter(|&v| c.var_types[v] == t)
                .map(Some)
                .collect();
            ch.push(None);
            choices.push(ch);
        }
        let mut idx = vec![0usize; tys.len()];
        loop {
            let pick: Vec<Option<usize>> = idx.iter().zip(&choices).map(|(&i, ch)| ch[i]).collect();
            let shares =
                pick.iter().any(|x| x.is_some()) || tys.is_empty() || c.var_types.is_empty();
            let fresh = pick.iter().filter(|x| x.is_none()).count();
            if shares && c.var_types.len() + fresh <= self.opts.max_vars {
                let mut vt = c.var_types.clone();
                let args: SmallVec<[usize; 2]> = (pick.iter().zip(tys))
                    .map(|(x, &t)| {
                        x.unwrap_or_else(|| {
                            vt.push(t);
                            vt.len() - 1
                        })
                    })
                    .collect();
                if !c.lits.iter().any(|l| l.pred == p && l.args == args) {
                    for pos in [true, false] {
                        let mut d = Clause {
                            lits: c.lits.clone(),
                            var_types: vt.clone(),
                        };
                        d.lits.push(Lit {
                            pred: p,
                            args: args.clone(),
                            pos,
                        });
                        out.push(d);
                    }
                }
            }
            if !next_combination(&mut idx, |k| choices[k].len(), |_, _| {}) {
                return;
            }
        }
    }
}

/// `col`, negated unless `positive` (as 0 - x, which leaves no negative zeros).
fn signed(col: Vec<f64>, positive: bool) -> Vec<f64> {
    if positive {
        col
    } else {
        col.into_iter().map(|x| 0.0 - x).collect()
    }
}

/// Relative squared residual below which a candidate feature counts as redundant.
const REDUNDANT: f64 = 1e-6;

/// An orthonormal basis of the accepted feature columns, each centred within every group
/// (a per-group constant does not change a conditional distribution). A candidate whose
/// centred column lies in the span adds nothing but a way to split weights under the prior,
/// so it is rejected (sign flips, symmetric copies, complements).
struct Basis {
    groups: Vec<(usize, usize)>,
    q: Vec<Vec<f64>>,
}

impl Basis {
    /// `col` less its mean within each group.
    fn center(&self, col: &[f64]) -> Vec<f64> {
        let mut x = col.to_vec();
        for &(start, len) in &self.groups {
            let m = x[start..start + len].iter().sum::<f64>() / len as f64;
            x[start..start + len].iter_mut().for_each(|v| *v -= m);
        }
        x
    }
    /// `x` less its projection on every basis vector (Gram-Schmidt).
    fn project_out(&self, x: &mut [f64]) {
        for q in &self.q {
            let d: f64 = q.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
            x.iter_mut().zip(q).for_each(|(v, a)| *v -= d * a);
        }
    }
    /// Squared norm of the part of the centred column outside the span, relative to the
    /// centred column's norm (0 for a constant column).
    fn residual(&self, col: &[f64]) -> f64 {
        let mut x = self.center(col);
        let n0: f64 = x.iter().map(|v| v * v).sum();
        if n0 < 1e-12 {
            return 0.0;
        }
        self.project_out(&mut x);
        x.iter().map(|v| v * v).sum::<f64>() / n0
    }
    /// Adds `col`'s centred direction to the basis, projected out twice (for numerical
    /// orthogonality) and normalised, unless nothing of it is new.
    fn add(&mut self, col: &[f64]) {
        let mut x = self.center(col);
        self.project_out(&mut x);
        self.project_out(&mut x);
        let n: f64 = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n > 1e-9 {
            x.iter_mut().for_each(|v| *v /= n);
            self.q.push(x);
        }
    }
}

/// Learns clauses (and weights) for the query predicates from the training databases.
/// Returns the input MLN's formulas (soft ones reweighted) followed by the learned clauses.
/// (Its arguments are `learn_weights`'s on purpose, as Alchemy's learnstruct takes
/// learnwts's inputs: the two signatures look alike and stay two.)
pub fn learn_structure(
    mln: &Mln,
    train: &[Database],
    query: &[&str],
    opts: &StructureOptions,
) -> Result<Mln, MlnError> {
    learn_structure_cached(mln, train, query, opts, &mut ColumnCache::default())
}

/// As `learn_structure`, resuming from (and leaving for the next search) the clause
/// counts of `cache`: a relearning over mostly the same databases walks only the new ones.
pub fn learn_structure_cached(
    mln: &Mln,
    train: &[Database],
    query: &[&str],
    opts: &StructureOptions,
    cache: &mut ColumnCache,
) -> Result<Mln, MlnError> {
    if train.is_empty() {
        return Err(MlnError::usage("expected at least one training database"));
    }
    let qpreds = query_preds(mln, query)?;
    let open = open_mask(mln, &qpreds);
    let cf = compile(mln)?;
    let given = given_clauses(mln, &cf, &open)?;
    let mut s = Search::new(mln, train, &qpreds, open, &given, opts)?;
    s.resume(std::mem::take(cache), (mln.to_alchemy(), qpreds.clone()));
    let mut found = s.starting_points(&cf, &given, &qpreds);
    for _round in 0..opts.max_clauses {
        let Some((sc, c, col)) = s.best_clause(&found.round()) else {
            break;
        };
        if sc <= found.score + 1e-9 {
            break;
        }
        s.accept(&mut found, c, col);
    }
    *cache = s.cache;
    assemble(mln, &found.w, &found.learned)
}

/// What a search has found so far: the learned clauses, the keys it must not find again,
/// the clauses its rounds refine, the accepted features' span, their weights and score.
struct Found {
    learned: Vec<Clause>,
    seen: FxHashSet<Vec<Lit>>,
    seeds: Vec<Clause>,
    basis: Basis,
    w: Vec<f64>,
    /// The likelihood (not the prior, which would reward splitting one weight over
    /// collinear copies of a feature) times `norm`, minus the literal penalty.
    score: f64,
    /// The likelihood is averaged over the query groundings (as Alchemy's WPLL weights
    /// each predicate by 1/its groundings), so the penalty is in nats per decision per
    /// literal.
    norm: f64,
}

impl Found {
    fn lits(&self) -> f64 {
        self.learned.iter().map(|c| c.lits.len()).sum::<usize>() as f64
    }

    fn round(&self) -> Round<'_> {
        Round {
            seeds: &self.seeds,
            seen: &self.seen,
            basis: &self.basis,
            w: &self.w,
            base_lits: self.lits(),
            norm: self.norm,
        }
    }
}

impl Search<'_> {
    /// Where the search starts: the given soft formulas as features (those that are
    /// clauses of one query literal also as clauses to refine), then the unit clause of
    /// each query predicate, accepted unless redundant; the weights fitted to them.
    fn starting_points(
        &mut self,
        cf: &[CFormula],
        given: &[FastClause],
        qpreds: &[usize],
    ) -> Found {
        let soft: Vec<usize> = (0..cf.len()).filter(|&i| cf[i].weight.is_some()).collect();
        for &fi in &soft {
            let col = self.given_column(given, fi);
            self.fr.data.cols.push(col);
        }
        let mut basis = Basis {
            groups: self.fr.data.groups.iter().map(|g| (g.0, g.1)).collect(),
            q: Vec::new(),
        };
        for col in &self.fr.data.cols {
            basis.add(col);
        }
        let mut learned: Vec<Clause> = Vec::new();
        let mut seen: FxHashSet<Vec<Lit>> = FxHashSet::default();
        // the given clauses stay as given, their refinements are new clauses
        let mut seeds: Vec<Clause> = (soft.iter())
            .filter_map(|&fi| given_seed(&cf[fi], &self.open))
            .collect();
        for c in &seeds {
            seen.insert(c.key(&self.open));
        }
        for &q in qpreds {
            let c = self.unit_clause(q);
            let key = c.key(&self.open);
            seen.insert(key.clone());
            let col = self.column(&c, key);
            seeds.push(c.clone());
            if basis.residual(&col) > REDUNDANT {
                basis.add(&col);
                self.fr.data.cols.push(col);
                learned.push(c);
            }
        }
        let w0 = vec![0.0; self.fr.data.cols.len()];
        let (w, _, ll) = self.fr.data.fit(&[], w0, self.opts.prior_sd, 200);
        let mut found = Found {
            learned,
            seen,
            seeds,
            basis,
            w,
            score: 0.0,
            norm: 1.0 / self.fr.data.groups.len().max(1) as f64,
        };
        found.score = ll * found.norm - self.opts.penalty * found.lits();
        found
    }

    /// Adds clause `c` (feature column `col`) to what the search found, refitting every
    /// weight from the last ones (the new one from 0).
    fn accept(&mut self, found: &mut Found, c: Clause, col: Vec<f64>) {
        found.seen.insert(c.key(&self.open));
        found.basis.add(&col);
        self.fr.data.cols.push(col);
        let mut w0 = found.w.clone();
        w0.push(0.0);
        let (w, _, ll) = self.fr.data.fit(&[], w0, self.opts.prior_sd, 200);
        found.w = w;
        found.learned.push(c.clone());
        found.score = ll * found.norm - self.opts.penalty * found.lits();
        found.seeds.push(c);
    }
}

/// The given formulas as fast clauses (each with one query literal), or the error naming
/// the first formula that is not one.
fn given_clauses(mln: &Mln, cf: &[CFormula], open: &[bool]) -> Result<Vec<FastClause>, MlnError> {
    if let Some(given) = fast_clauses(cf, open) {
        return Ok(given);
    }
    let bad = (0..cf.len())
        .find(|&i| fast_clauses(&cf[i..=i], open).is_none())
        .unwrap_or(0);
    let message = format!(
        "structure learning needs every given formula that mentions a query predicate to be a clause with one query literal, found `{}`",
        mln.formulas[bad].formula
    );
    Err(match mln.place_of_formula(bad) {
        Some(place) => MlnError::InFile { place, message },
        None => MlnError::usage(message),
    })
}

/// A given soft formula as a starting clause of the search: a clause over variables only
/// (no constants) with exactly one query literal, its variables renumbered in order.
fn given_seed(f: &CFormula, open: &[bool]) -> Option<Clause> {
    let cl = f.single_clause()?;
    if cl.iter().filter(|l| open[l.atom.pred]).count() != 1 {
        return None;
    }
    let mut map: Vec<Option<usize>> = vec![None; f.var_types.len()];
    let mut var_types = Vec::new();
    let mut lits = Vec::new();
    for l in cl {
        let mut args = SmallVec::new();
        for t in &l.atom.args {
            match t {
                CTerm::Var(v) => {
                    let m = *map[*v].get_or_insert_with(|| {
                        var_types.push(f.var_types[*v]);
                        var_types.len() - 1
                    });
                    args.push(m);
                }
                CTerm::Const(_) => return None,
            }
        }
        lits.push(Lit {
            pred: l.atom.pred,
            args,
            pos: l.pos,
        });
    }
    Some(Clause { lits, var_types })
}

/// What one round of the search starts from: the clauses it refines, the keys it must not
/// find again, the accepted features' span and weights, and how the score is counted.
struct Round<'r> {
    seeds: &'r [Clause],
    seen: &'r FxHashSet<Vec<Lit>>,
    basis: &'r Basis,
    w: &'r [f64],
    base_lits: f64,
    norm: f64,
}

/// The input MLN's formulas (soft ones reweighted with the first weights of `w`), then
/// the learned clauses with the rest.
fn assemble(mln: &Mln, w: &[f64], learned: &[Clause]) -> Result<Mln, MlnError> {
    let given = mln.formulas.iter().filter(|f| f.weight.is_some()).count();
    let mut out = mln.reweighted(w);
    for (c, &weight) in learned.iter().zip(&w[given..]) {
        let formula = c.to_formula(mln);
        compile_one(mln, &formula, Some(0.0))?;
        out.formulas.push(WeightedFormula {
            formula,
            weight: Some(weight),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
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
