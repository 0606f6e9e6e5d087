//! Structure learning by beam search over clauses (after Kok & Domingos 2005, simplified).
//! Start: the given formulas plus a unit clause for each query predicate; the beam starts
//! from the unit clauses, the given soft clauses (over variables, one query literal) and
//! every clause accepted so far. Each round runs a beam search for the single clause whose
//! addition most improves the score (the conditional log-likelihood of the query
//! predicates after relearning all weights, averaged per query grounding, minus `penalty`
//! per literal of the learned clauses), adds it, and repeats until no clause improves the
//! score. Refinements: add a literal (either sign) that shares a variable with the clause,
//! or flip a literal's sign. Honest simplifications: every candidate has exactly one query
//! literal (with the evidence closed world, a clause without one is a constant and
//! contributes nothing to the conditional likelihood), so candidates are scored on the
//! fast factorised path with exact likelihood; the dense evidence of every database and
//! the feature column of every accepted clause are cached.
//!
//! `clause` holds the candidates and their keys, `cache` the counts kept across searches,
//! `basis` the span that tells a redundant candidate; the search is here.

mod basis;
mod cache;
mod clause;

pub use cache::ColumnCache;

use super::budget::{Budget, Progress};
use super::compile::{CFormula, compile, compile_one};
use super::compiled::{FastClause, fast_clauses, for_each_live};
use super::database::Database;
use super::dense::{Dense, Mode, Schema};
use super::error::MlnError;
use super::ground::next_combination;
use super::learn_weights::{BaseClasses, FastRows, fast_column, fast_rows};
use super::model::{Mln, WeightedFormula};
use super::network::{open_mask, query_preds};
use basis::{Basis, REDUNDANT};
use clause::{Clause, Lit, given_seed};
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
    /// Stops when `budget` runs out (checked before each candidate), with the error the
    /// number of candidates scored.
    fn best_clause(
        &mut self,
        r: &Round,
        budget: &Budget,
    ) -> Result<Option<(f64, Clause, Vec<f64>)>, usize> {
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
                    if budget.expired() {
                        return Err(tried.len() - 1);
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
        Ok(best)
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

/// Learns clauses (and weights) for the query predicates from the training databases.
/// Returns the input MLN's formulas (soft ones reweighted) followed by the learned clauses.
/// It takes `learn_weights`'s inputs, as Alchemy's learnstruct takes learnwts's.
pub fn learn_structure(
    mln: &Mln,
    train: &[Database],
    query: &[&str],
    opts: &StructureOptions,
) -> Result<Mln, MlnError> {
    learn_structure_cached(mln, train, query, opts, &mut ColumnCache::default())
}

/// As `learn_structure`, stopping when `budget` runs out: the clauses accepted in the
/// rounds done are kept (with the weights fitted when the last was accepted), the round
/// in progress is left out, and the progress says how many rounds were done.
pub fn learn_structure_within(
    mln: &Mln,
    train: &[Database],
    query: &[&str],
    opts: &StructureOptions,
    budget: &Budget,
) -> Result<(Mln, Progress), MlnError> {
    search(mln, train, query, opts, &mut ColumnCache::default(), budget)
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
    search(mln, train, query, opts, cache, &Budget::unlimited()).map(|(m, _)| m)
}

/// The search of `learn_structure_cached` until `budget` runs out.
fn search(
    mln: &Mln,
    train: &[Database],
    query: &[&str],
    opts: &StructureOptions,
    cache: &mut ColumnCache,
    budget: &Budget,
) -> Result<(Mln, Progress), MlnError> {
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
    let mut progress = Progress::finished(0, opts.max_clauses, "rounds");
    for round in 0..opts.max_clauses {
        progress.done = round;
        let best = match s.best_clause(&found.round(), budget) {
            Ok(best) => best,
            Err(scored) => {
                progress.stopped = true;
                progress.detail = format!(
                    "{round} clauses added; round {} stopped after {scored} candidates",
                    round + 1
                );
                break;
            }
        };
        let Some((sc, c, col)) = best else {
            break;
        };
        if sc <= found.score + 1e-9 {
            break;
        }
        s.accept(&mut found, c, col);
        progress.done = round + 1;
    }
    *cache = s.cache;
    Ok((assemble(mln, &found.w, &found.learned)?, progress))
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
