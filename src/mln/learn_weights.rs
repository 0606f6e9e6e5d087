//! Weight learning. Every objective here has the same shape: a sum over *groups* (a query
//! variable, or a connected component of them) of the log-probability of the observed row
//! (value or world) among the group's possible rows, each row a vector of formula counts,
//! minus a Gaussian prior. Discriminative learning uses exact conditional likelihood:
//! with one query literal per clause the query variables are independent given the
//! evidence, so the groups are single variables (fast path); otherwise connected components
//! are enumerated exactly, and when a component is too large to enumerate the expected
//! counts come from MC-SAT (diagonal Newton steps, as Lowd & Domingos 2007).
//! Generative learning maximises weighted pseudo-log-likelihood over all predicates (each
//! predicate's terms weighted by 1/its number of groundings, as Alchemy's WPLL).

use super::compile::{CFormula, compile};
use super::compiled::{fast_clauses, for_each_live};
use super::database::Database;
use super::dense::{Dense, Mode, Schema};
use super::error::MlnError;
use super::exact::{components, enumerate, world_count};
use super::lbfgs::minimize;
use super::model::Mln;
use super::network::{Network, open_mask, query_preds};

/// Discriminative (conditional likelihood of the query predicates) or generative
/// (pseudo-likelihood of all predicates).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightMethod {
    Discriminative,
    Generative,
}

/// Options for `learn_weights`.
#[derive(Debug, Clone)]
pub struct WeightOptions {
    pub method: WeightMethod,
    /// Standard deviation of the Gaussian prior (mean 0); None = Alchemy's default
    /// (2 discriminative, 100 generative).
    pub prior_sd: Option<f64>,
    pub max_iters: usize,
    /// Largest component enumerated exactly in discriminative learning; larger ones use
    /// MC-SAT expectations.
    pub max_worlds: u64,
    /// MC-SAT samples per database and iteration when expectations are sampled.
    pub mcsat_samples: usize,
    /// Seed of the MC-SAT runs.
    pub seed: u64,
}

impl Default for WeightOptions {
    fn default() -> Self {
        WeightOptions {
            method: WeightMethod::Discriminative,
            prior_sd: None,
            max_iters: 200,
            max_worlds: 1 << 12,
            mcsat_samples: 500,
            seed: 1,
        }
    }
}

impl WeightOptions {
    pub fn sd(&self) -> f64 {
        self.prior_sd.unwrap_or(match self.method {
            WeightMethod::Discriminative => 2.0,
            WeightMethod::Generative => 100.0,
        })
    }
}

/// Rows of all groups, column-major by feature so that candidate features can be appended.
#[derive(Debug, Clone, Default)]
pub(crate) struct Dataset {
    /// (first row, number of rows, observed row (absolute), scale)
    pub groups: Vec<(usize, usize, usize, f64)>,
    pub nrows: usize,
    pub cols: Vec<Vec<f64>>,
}

impl Dataset {
    /// The column of feature `f`: one of `cols`, then the extra ones.
    fn col<'c>(&'c self, extra: &[&'c [f64]], f: usize) -> &'c [f64] {
        let nf = self.cols.len();
        if f < nf { &self.cols[f] } else { extra[f - nf] }
    }

    /// The groups that are alike under `cols` and `extra`: same length, observed row,
    /// scale and feature values row by row (the sorter's hundreds of query groups have a
    /// few dozen distinct ones).
    fn classes(&self, extra: &[&[f64]]) -> Classes {
        let nf = self.cols.len() + extra.len();
        let mut keys: Vec<u64> = Vec::with_capacity(3 * self.groups.len() + nf * self.nrows);
        let mut bounds = Vec::with_capacity(self.groups.len() + 1);
        bounds.push(0);
        for &(start, len, obs, scale) in &self.groups {
            keys.extend([len as u64, (obs - start) as u64, scale.to_bits()]);
            for r in start..start + len {
                keys.extend((0..nf).map(|f| self.col(extra, f)[r].to_bits()));
            }
            bounds.push(keys.len());
        }
        Classes::of_keys(self, extra, &keys, &bounds)
    }

    /// The classes of this dataset's own columns, from which `fit_one_more` finds those
    /// with one more column.
    pub(crate) fn base_classes(&self) -> BaseClasses {
        BaseClasses(self.classes(&[]))
    }

    /// As `fit(&[extra], ..)`, its classes found by splitting `base` (this dataset's) by
    /// `extra`: a structure search fits hundreds of candidate columns against the same
    /// accepted ones, and finding the classes of every column again was a good part of it.
    pub(crate) fn fit_one_more(
        &self,
        base: &BaseClasses,
        extra: &[f64],
        w0: Vec<f64>,
        sd: f64,
        max_iters: usize,
    ) -> (Vec<f64>, f64, f64) {
        Classes::split(self, &base.0, extra).fit(w0, sd, max_iters)
    }

    /// Fits weights (warm start `w0`) with L-BFGS; returns the weights, the objective and
    /// the log-likelihood (`Classes::fit`).
    pub fn fit(
        &self,
        extra: &[&[f64]],
        w0: Vec<f64>,
        sd: f64,
        max_iters: usize,
    ) -> (Vec<f64>, f64, f64) {
        self.classes(extra).fit(w0, sd, max_iters)
    }
}

/// Groups with identical rows: the first group of each class, every group's class and how
/// many groups each class has. The objective reads only the first groups' rows, so they
/// are laid out again one after another: each class's span there (first row, rows,
/// observed row, scale), every feature's values on them, and its nonzero ones (place,
/// value times its class's count), which are all the gradient reads.
#[derive(Default)]
struct Classes {
    reps: Vec<usize>,
    class: Vec<u32>,
    count: Vec<f64>,
    spans: Vec<(usize, usize, usize, f64)>,
    values: Vec<Vec<f64>>,
    nonzero: Vec<Vec<(u32, f64)>>,
}

/// A dataset's classes of its own columns (`Dataset::base_classes`).
pub(crate) struct BaseClasses(Classes);

impl Classes {
    /// The classes of `data`'s groups whose keys (`keys[bounds[g]..bounds[g + 1]]` for
    /// group g) are equal, numbered by first appearance; the nonzero entries of its columns
    /// and `extra`.
    fn of_keys(data: &Dataset, extra: &[&[f64]], keys: &[u64], bounds: &[usize]) -> Classes {
        let mut seen: rustc_hash::FxHashMap<&[u64], u32> = Default::default();
        let mut classes = Classes::default();
        for (g, b) in bounds.windows(2).enumerate() {
            let next = classes.reps.len() as u32;
            let k = *seen.entry(&keys[b[0]..b[1]]).or_insert(next);
            classes.join(g, k);
        }
        classes.lay_out(data, extra);
        classes
    }

    /// The classes of `base` (those of `data`'s own columns) split by the column `extra`,
    /// numbered by first appearance as `of_keys` numbers them: a group joins the class of
    /// its base class whose first group has the same `extra` values, found by comparing
    /// with the few such classes (a structure search splits for every candidate it fits,
    /// and hashing every group's key was most of it).
    fn split(data: &Dataset, base: &Classes, extra: &[f64]) -> Classes {
        let mut classes = Classes::default();
        let mut within: Vec<smallvec::SmallVec<[u32; 2]>> =
            vec![Default::default(); base.reps.len()];
        let rows = |g: usize| {
            let (start, len, _, _) = data.groups[g];
            &extra[start..start + len]
        };
        for g in 0..data.groups.len() {
            let of_base = &mut within[base.class[g] as usize];
            let alike = |k: &u32| {
                let (a, b) = (rows(classes.reps[*k as usize]), rows(g));
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
            };
            let k = match of_base.iter().find(|k| alike(k)) {
                Some(&k) => k,
                None => {
                    of_base.push(classes.reps.len() as u32);
                    classes.reps.len() as u32
                }
            };
            classes.join(g, k);
        }
        classes.lay_out(data, &[extra]);
        classes
    }

    /// Group `g` joins class `k`, a new one when `k` is the next number.
    fn join(&mut self, g: usize, k: u32) {
        if k as usize == self.reps.len() {
            self.reps.push(g);
            self.count.push(0.0);
        }
        self.count[k as usize] += 1.0;
        self.class.push(k);
    }

    /// The first groups' rows one after another: the spans, every feature's values there
    /// and their nonzero entries.
    fn lay_out(&mut self, data: &Dataset, extra: &[&[f64]]) {
        let mut width = 0;
        for &g in &self.reps {
            let (start, len, obs, scale) = data.groups[g];
            self.spans.push((width, len, width + obs - start, scale));
            width += len;
        }
        let nf = data.cols.len() + extra.len();
        self.values = (0..nf)
            .map(|f| {
                let col = data.col(extra, f);
                (self.reps.iter())
                    .flat_map(|&g| {
                        let (start, len, _, _) = data.groups[g];
                        col[start..start + len].iter().copied()
                    })
                    .collect()
            })
            .collect();
        self.nonzero = (self.values.iter())
            .map(|x| {
                let mut nz = Vec::new();
                for (&(start, len, _, _), &count) in self.spans.iter().zip(&self.count) {
                    for j in start..start + len {
                        if x[j] != 0.0 {
                            nz.push((j as u32, x[j] * count));
                        }
                    }
                }
                nz
            })
            .collect();
    }

    /// Fits weights (warm start `w0`) with L-BFGS; returns the weights, the objective and
    /// the log-likelihood.
    fn fit(&self, w0: Vec<f64>, sd: f64, max_iters: usize) -> (Vec<f64>, f64, f64) {
        let mut s = Vec::new();
        let (w, _) = minimize(w0, max_iters, &mut |w, g| self.objective(w, sd, g, &mut s));
        let mut g = vec![0.0; w.len()];
        let obj = self.objective(&w, sd, &mut g, &mut s);
        let prior: f64 = w.iter().map(|x| 0.5 * x * x / (sd * sd)).sum();
        (w, obj, prior - obj)
    }

    /// Negative penalised log-likelihood and its gradient at weights `w` (`s`: a buffer).
    /// Groups alike have the same terms, so each class is evaluated once, at its first
    /// group, and counted as many times as it has groups: the sums of every group's terms,
    /// in another order.
    fn objective(&self, w: &[f64], sd: f64, grad: &mut [f64], s: &mut Vec<f64>) -> f64 {
        let width = self
            .spans
            .last()
            .map_or(0, |&(start, len, _, _)| start + len);
        s.clear();
        s.resize(width, 0.0);
        for (x, &wf) in self.values.iter().zip(w) {
            if wf != 0.0 {
                for (si, c) in s.iter_mut().zip(x) {
                    *si += wf * c;
                }
            }
        }
        // turn s into coefficients c_r = scale * (1[r = obs] - p_r)
        let mut ll = 0.0;
        for (&(start, len, obs, scale), &count) in self.spans.iter().zip(&self.count) {
            let row = &mut s[start..start + len];
            let observed = row[obs - start];
            let m = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let mut z = 0.0;
            for v in row.iter_mut() {
                // exp(0) is 1 exactly: the top row (one of two, often) needs no exp
                *v = if *v == m { 1.0 } else { (*v - m).exp() };
                z += *v;
            }
            ll += count * scale * (observed - m - z.ln());
            let k = -scale / z;
            for v in row.iter_mut() {
                *v *= k;
            }
            row[obs - start] += scale;
        }
        let inv = 1.0 / (sd * sd);
        let mut obj = -ll;
        for (f, &wf) in w.iter().enumerate() {
            let g: f64 = self.nonzero[f]
                .iter()
                .map(|&(j, x)| s[j as usize] * x)
                .sum();
            grad[f] = -g + wf * inv;
            obj += 0.5 * wf * wf * inv;
        }
        obj
    }
}

/// Rows of the fast (factorised) discriminative path: row -> (database, query atom index)
/// or a zero row (the "false" value of a free atom).
pub(crate) struct FastRows {
    pub rows: Vec<Option<(u32, u32)>>,
    pub data: Dataset,
    /// Query-atom base offset of each query predicate (per database).
    pub bases: Vec<Vec<usize>>,
}

/// Builds the per-variable rows of the fast path for each database. Hard clauses remove
/// rows; `soft` lists the fast clauses that are features (feature index = position).
pub(crate) fn fast_rows(
    mln: &Mln,
    dense: &[Dense<'_>],
    qpreds: &[usize],
    hard: &[super::compiled::FastClause],
    train: &[Database],
    names: &[String],
) -> Result<FastRows, MlnError> {
    let mut rows = Vec::new();
    let mut groups = Vec::new();
    let mut bases = Vec::new();
    for (di, d) in dense.iter().enumerate() {
        let (base, nq) = d.query_bases(mln.preds.len(), qpreds);
        let flag = hard_flags(hard, d, &base, nq);
        let bad = |qi: usize, what: &str| {
            let name = names.get(di).map_or("?", |s| s.as_str());
            training_error(&train[di], name, d, mln, qi, qpreds, &base, what)
        };
        let mut out = RowSink {
            di: di as u32,
            rows: &mut rows,
            groups: &mut groups,
        };
        for &q in qpreds {
            match mln.preds[q].functional {
                None => plain_rows(d, q, base[q], &flag, &mut out).map_err(|qi| bad(qi, VIOLATES)),
                Some(fa) => block_rows(mln, d, (q, fa), base[q], &flag, &mut out)
                    .map_err(|(qi, what)| bad(qi, &what)),
            }?;
        }
        bases.push(base);
    }
    let nrows = rows.len();
    Ok(FastRows {
        rows,
        data: Dataset {
            groups,
            nrows,
            cols: Vec::new(),
        },
        bases,
    })
}

/// The error at a query atom whose observed value a hard formula forbids.
const VIOLATES: &str = "the observed value violates a hard formula at";

/// Where `fast_rows` puts one database's rows (each a query atom of database `di`, or None
/// for the false row of a plain atom) and groups (one a variable: its first row, its
/// number of rows, the observed row, a weight).
struct RowSink<'r> {
    di: u32,
    rows: &'r mut Vec<Option<(u32, u32)>>,
    groups: &'r mut Vec<(usize, usize, usize, f64)>,
}

/// What the hard clauses force on each query atom: 1 when a live grounding needs it true,
/// 2 when one needs it false (3 both).
fn hard_flags(
    hard: &[super::compiled::FastClause],
    d: &Dense<'_>,
    base: &[usize],
    nq: usize,
) -> Vec<u8> {
    let mut flag = vec![0u8; nq];
    for c in hard {
        for_each_live(c, d, &mut |a| {
            let qi = base[c.q.pred] + a - d.offset[c.q.pred];
            flag[qi] |= if c.qpos { 1 } else { 2 };
        });
    }
    flag
}

/// The rows of plain query predicate `q`: a variable per atom (its false and true rows)
/// unless the hard clauses decide it; Err(atom) when they forbid its observed value.
fn plain_rows(
    d: &Dense<'_>,
    q: usize,
    base: usize,
    flag: &[u8],
    out: &mut RowSink<'_>,
) -> Result<(), usize> {
    let o = d.offset[q];
    for r in 0..d.pred_size(q) {
        let qi = base + r;
        let obs = d.obs[o + r];
        if (obs && flag[qi] & 2 != 0) || (!obs && flag[qi] & 1 != 0) {
            return Err(qi);
        }
        if flag[qi] != 0 {
            continue;
        }
        let start = out.rows.len();
        out.rows.push(None);
        out.rows.push(Some((out.di, qi as u32)));
        out.groups.push((start, 2, start + obs as usize, 1.0));
    }
    Ok(())
}

/// The rows of functional query predicate `q` (functional in argument `fa`): a variable
/// per block, a row per atom the hard clauses allow, none when they decide the block;
/// Err(atom, what) when the block has not exactly one true atom or a hard clause forbids it.
fn block_rows(
    mln: &Mln,
    d: &Dense<'_>,
    (q, fa): (usize, usize),
    base: usize,
    flag: &[u8],
    out: &mut RowSink<'_>,
) -> Result<(), (usize, String)> {
    let o = d.offset[q];
    let stride = d.strides[q][fa];
    let dom = d.consts[mln.type_index(&mln.preds[q].args[fa]).expect("typed")].len();
    for r in 0..d.pred_size(q) {
        if !(r / stride).is_multiple_of(dom) {
            continue;
        }
        let members: Vec<usize> = (0..dom).map(|k| r + k * stride).collect();
        let trues: Vec<usize> = members.iter().copied().filter(|&m| d.obs[o + m]).collect();
        if trues.len() != 1 {
            let what = format!(
                "expected exactly one true atom in the functional block, found {}, at",
                trues.len()
            );
            return Err((base + r, what));
        }
        let t = base + trues[0];
        if flag[t] & 2 != 0 {
            return Err((t, VIOLATES.to_string()));
        }
        let allowed: Vec<usize> = members
            .iter()
            .map(|m| base + m)
            .filter(|&qi| flag[qi] & 2 == 0)
            .collect();
        if allowed.len() < 2 || members.iter().any(|m| flag[base + m] & 1 != 0) {
            continue; // determined by hard formulas: no information
        }
        let start = out.rows.len();
        let obs = start + allowed.iter().position(|&x| x == t).expect("allowed");
        for qi in &allowed {
            out.rows.push(Some((out.di, *qi as u32)));
        }
        out.groups.push((start, allowed.len(), obs, 1.0));
    }
    Ok(())
}

/// A training database that contradicts a hard formula or a functional block at query
/// atom `qi`: at that atom's line when the database was read from a file and lists it.
#[allow(clippy::too_many_arguments)]
fn training_error(
    db: &Database,
    name: &str,
    d: &Dense<'_>,
    mln: &Mln,
    qi: usize,
    qpreds: &[usize],
    base: &[usize],
    what: &str,
) -> MlnError {
    let q = qpreds
        .iter()
        .copied()
        .filter(|&q| base[q] <= qi)
        .max_by_key(|&q| base[q])
        .unwrap_or(qpreds[0]);
    let atom = d.ground_atom(mln, d.offset[q] + qi - base[q]);
    let message = format!("training database {name}: {what} {atom}");
    match db.place_of(&atom.pred, &atom.args) {
        Some(place) => MlnError::InconsistentAt { place, message },
        None => MlnError::Inconsistent(message),
    }
}

/// The feature column of one soft fast clause over the fast rows.
pub(crate) fn fast_column(
    c: &super::compiled::FastClause,
    dense: &[Dense<'_>],
    fr: &FastRows,
    buf: &mut Vec<Vec<f64>>,
) -> Vec<f64> {
    if buf.len() < dense.len() {
        buf.resize(dense.len(), Vec::new());
    }
    for (di, d) in dense.iter().enumerate() {
        let base = &fr.bases[di];
        let nq: usize = d.total; // upper bound of query-atom index
        let delta = &mut buf[di];
        delta.clear();
        delta.resize(nq, 0.0);
        let sign = if c.qpos { 1.0 } else { -1.0 };
        for_each_live(c, d, &mut |a| {
            delta[base[c.q.pred] + a - d.offset[c.q.pred]] += sign;
        });
    }
    fr.rows
        .iter()
        .map(|r| {
            r.map(|(di, qi)| buf[di as usize][qi as usize])
                .unwrap_or(0.0)
        })
        .collect()
}

/// Learns the weights of every soft formula from the training databases (each grounded
/// over its own constants plus the MLN's). Hard formulas stay hard.
pub fn learn_weights(
    mln: &Mln,
    train: &[Database],
    query: &[&str],
    opts: &WeightOptions,
) -> Result<Mln, MlnError> {
    let names = Database::names(train);
    let (w, _) = learn_weights_obj(mln, train, query, opts, &names)?;
    Ok(mln.reweighted(&w))
}

/// Weights of the soft formulas (in order) and the final objective.
pub(crate) fn learn_weights_obj(
    mln: &Mln,
    train: &[Database],
    query: &[&str],
    opts: &WeightOptions,
    names: &[String],
) -> Result<(Vec<f64>, f64), MlnError> {
    if train.is_empty() {
        return Err(MlnError::usage("expected at least one training database"));
    }
    let cf = compile(mln)?;
    let soft: Vec<usize> = (0..cf.len()).filter(|&i| cf[i].weight.is_some()).collect();
    let qpreds = match opts.method {
        WeightMethod::Discriminative => query_preds(mln, query)?,
        WeightMethod::Generative => (0..mln.preds.len()).collect(),
    };
    let open = open_mask(mln, &qpreds);
    let w0 = vec![0.0; soft.len()];
    let sd = opts.sd();
    if opts.method == WeightMethod::Discriminative
        && let Some(fast) = fast_clauses(&cf, &open)
    {
        let schema = Schema::new(mln);
        let dense = train
            .iter()
            // the schema is computed once for all databases
            .map(|db| Dense::build_with(&schema, mln, db, &open, Mode::Train))
            .collect::<Result<Vec<_>, _>>()?;
        let hard: Vec<_> = fast
            .iter()
            .filter(|c| c.weight.is_none())
            .cloned()
            .collect();
        let mut fr = fast_rows(mln, &dense, &qpreds, &hard, train, names)?;
        let mut buf = Vec::new();
        for &fi in &soft {
            let mut col = vec![0.0; fr.rows.len()];
            for c in fast.iter().filter(|c| c.formula == fi) {
                for (x, y) in col.iter_mut().zip(fast_column(c, &dense, &fr, &mut buf)) {
                    *x += y;
                }
            }
            fr.data.cols.push(col);
        }
        let (w, o, _) = fr.data.fit(&[], w0, sd, opts.max_iters);
        return Ok((w, o));
    }
    let problem = Problem {
        mln,
        cf: &cf,
        soft: &soft,
        train,
        qpreds: &qpreds,
        opts,
    };
    match generic_dataset(problem, names)? {
        Some(data) => {
            let (w, o, _) = data.fit(&[], w0, sd, opts.max_iters);
            Ok((w, o))
        }
        None => learn_disc_mcsat(problem),
    }
}

/// What the learners off the fast path share: the MLN and its compiled formulas, the soft
/// ones (in feature order), the databases, the query predicates and the options.
#[derive(Clone, Copy)]
struct Problem<'a> {
    mln: &'a Mln,
    cf: &'a [CFormula],
    soft: &'a [usize],
    train: &'a [Database],
    qpreds: &'a [usize],
    opts: &'a WeightOptions,
}

impl Problem<'_> {
    /// Each compiled formula's feature (its place among the soft ones), `usize::MAX` for
    /// a hard one.
    fn feature_of(&self) -> Vec<usize> {
        let mut feat_of = vec![usize::MAX; self.cf.len()];
        for (k, &f) in self.soft.iter().enumerate() {
            feat_of[f] = k;
        }
        feat_of
    }
}

/// The counts of every database's worlds when each component can be enumerated (exact
/// expectations), or None when one is too large (then `learn_disc_mcsat`).
fn generic_dataset(p: Problem<'_>, names: &[String]) -> Result<Option<Dataset>, MlnError> {
    let feat_of = p.feature_of();
    let nf = p.soft.len();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut groups = Vec::new();
    for (di, db) in p.train.iter().enumerate() {
        let net = Network::build(p.mln, p.cf, db, p.qpreds, Mode::Train)?;
        let name = names.get(di).cloned().unwrap_or_default();
        let Some(sets) = enumerated_sets(p, &net) else {
            return Ok(None); // too large to enumerate: MC-SAT expectations instead
        };
        let mut truth = net.observed.clone();
        for (vars, fs, scale) in sets {
            let start = rows.len();
            let Some(obs) = world_rows(&net, &mut truth, &vars, &fs, &feat_of, nf, &mut rows)
            else {
                return Err(MlnError::Inconsistent(format!(
                    "training database {name}: the observed world violates a hard formula or a functional block"
                )));
            };
            if rows.len() - start > 1 {
                groups.push((start, rows.len() - start, obs, scale));
            } else {
                rows.truncate(start);
            }
        }
    }
    let nrows = rows.len();
    let cols = (0..nf)
        .map(|f| rows.iter().map(|r| r[f]).collect())
        .collect();
    Ok(Some(Dataset {
        groups,
        nrows,
        cols,
    }))
}

/// Variables whose worlds are enumerated together, their ground formulas and the set's
/// weight in the objective.
type WorldSet = (Vec<usize>, Vec<usize>, f64);

/// The sets of variables whose worlds are enumerated together, with their ground formulas
/// and the weight of the set in the objective: single variables, each weighed by one over
/// its predicate's variables (pseudo-likelihood, generative), or whole components
/// (discriminative); None when a component has more than `max_worlds` worlds.
fn enumerated_sets(p: Problem<'_>, net: &Network<'_>) -> Option<Vec<WorldSet>> {
    let vf = net.var_formulas();
    let mut sets = Vec::new();
    if p.opts.method == WeightMethod::Generative {
        let mut per_pred = vec![0usize; p.mln.preds.len()];
        for v in &net.vars {
            per_pred[net.dense.pred_of(net.qatoms[v.atoms[0] as usize])] += 1;
        }
        for (vi, v) in net.vars.iter().enumerate() {
            let p = net.dense.pred_of(net.qatoms[v.atoms[0] as usize]);
            sets.push((vec![vi], vf[vi].clone(), 1.0 / per_pred[p] as f64));
        }
    } else {
        for (vars, fs) in components(net) {
            if world_count(net, &vars) > p.opts.max_worlds as u128 {
                return None;
            }
            sets.push((vars, fs, 1.0));
        }
    }
    Some(sets)
}

/// A row of the `nf` feature counts (over the ground formulas `fs`) per world of the
/// variables `vars`, pushed onto `rows`; the row of the observed world, None when no world
/// is the observed one. `truth` is left as observed.
fn world_rows(
    net: &Network<'_>,
    truth: &mut [bool],
    vars: &[usize],
    fs: &[usize],
    feat_of: &[usize],
    nf: usize,
    rows: &mut Vec<Vec<f64>>,
) -> Option<usize> {
    let atoms: Vec<u32> = vars
        .iter()
        .flat_map(|&v| net.vars[v].atoms.iter().copied())
        .collect();
    let obs_bits: Vec<bool> = atoms.iter().map(|&a| net.observed[a as usize]).collect();
    let mut obs = None;
    enumerate(net, truth, vars, fs, &|f| net.fweights[f], &mut |t, _| {
        let mut row = vec![0.0; nf];
        for &gi in fs {
            let g = &net.formulas[gi];
            if feat_of[g.f] != usize::MAX && g.expr.eval(t) {
                row[feat_of[g.f]] += 1.0;
            }
        }
        if atoms
            .iter()
            .zip(&obs_bits)
            .all(|(&a, &b)| t[a as usize] == b)
        {
            obs = Some(rows.len());
        }
        rows.push(row);
    });
    for &a in &atoms {
        truth[a as usize] = net.observed[a as usize];
    }
    obs
}

/// Discriminative learning when some component is too large to enumerate: the gradient
/// of the conditional log-likelihood is observed minus expected counts, with expectations
/// (and their variances, for a diagonal Newton step as in Lowd & Domingos 2007) estimated
/// by MC-SAT under the current weights. Deterministic: the seed of every run derives from
/// `opts.seed`, the iteration and the database.
fn learn_disc_mcsat(p: Problem<'_>) -> Result<(Vec<f64>, f64), MlnError> {
    let feat_of = p.feature_of();
    let nf = p.soft.len();
    let mut nets = p
        .train
        .iter()
        .map(|db| Network::build(p.mln, p.cf, db, p.qpreds, Mode::Train))
        .collect::<Result<Vec<_>, _>>()?;
    let mut observed = vec![0.0; nf];
    let mut buf = vec![0.0; nf];
    for net in &nets {
        feature_counts(net, &net.observed, &feat_of, &mut buf);
        observed.iter_mut().zip(&buf).for_each(|(o, b)| *o += b);
    }
    let sd = p.opts.sd();
    let inv = 1.0 / (sd * sd);
    let mut w = vec![0.0; nf];
    let iters = p.opts.max_iters.clamp(1, 50);
    // Polyak averaging over the second half of the iterations smooths the sampling noise
    let mut avg = vec![0.0; nf];
    let mut navg = 0usize;
    for it in 0..iters {
        let mut mean = vec![0.0; nf];
        let mut var = vec![0.0; nf];
        for (di, net) in nets.iter_mut().enumerate() {
            for g in net.formulas.iter_mut() {
                if feat_of[g.f] != usize::MAX {
                    g.weight = Some(w[feat_of[g.f]]);
                }
            }
            let seed = p.opts.seed ^ ((it as u64) << 32) ^ di as u64;
            sampled_counts(net, p.opts, seed, &feat_of, &mut mean, &mut var)?;
        }
        let mut biggest: f64 = 0.0;
        for k in 0..nf {
            let grad = observed[k] - mean[k] - w[k] * inv;
            let step = (grad / (var[k] + inv)).clamp(-1.0, 1.0);
            w[k] += step;
            biggest = biggest.max(step.abs());
        }
        if biggest < 1e-3 {
            return Ok((w, f64::NAN));
        }
        if it >= iters / 2 {
            avg.iter_mut().zip(&w).for_each(|(a, x)| *a += x);
            navg += 1;
        }
    }
    if navg > 0 {
        avg.iter_mut().for_each(|a| *a /= navg as f64);
        return Ok((avg, f64::NAN));
    }
    Ok((w, f64::NAN))
}

/// How many groundings of each soft formula (feature `feat_of[f]`) `truth` satisfies.
fn feature_counts(net: &Network<'_>, truth: &[bool], feat_of: &[usize], out: &mut [f64]) {
    out.fill(0.0);
    for g in &net.formulas {
        if feat_of[g.f] != usize::MAX && g.expr.eval(truth) {
            out[feat_of[g.f]] += 1.0;
        }
    }
}

/// Adds to `mean` and `var` each feature's expected count and its variance under the
/// network's current weights, estimated by an MC-SAT run from `seed`.
fn sampled_counts(
    net: &Network<'_>,
    opts: &WeightOptions,
    seed: u64,
    feat_of: &[usize],
    mean: &mut [f64],
    var: &mut [f64],
) -> Result<(), MlnError> {
    let nf = mean.len();
    let mc = super::mcsat::McSatOptions {
        samples: opts.mcsat_samples.max(1),
        burn_in: opts.mcsat_samples / 10,
        seed,
        sample_steps: (10 * net.vars.len()).max(20),
        ..super::mcsat::McSatOptions::default()
    };
    let mut s1 = vec![0.0; nf];
    let mut s2 = vec![0.0; nf];
    let mut buf = vec![0.0; nf];
    super::mcsat::mcsat_run(net, &mc, &mut |t| {
        feature_counts(net, t, feat_of, &mut buf);
        for k in 0..nf {
            s1[k] += buf[k];
            s2[k] += buf[k] * buf[k];
        }
    })?;
    let n = mc.samples as f64;
    for k in 0..nf {
        let m = s1[k] / n;
        mean[k] += m;
        var[k] += (s2[k] / n - m * m).max(0.0);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Groups of 2 or 3 rows, drawn from a few kinds so that many are alike, over `nf`
    /// features with small integer counts (as clause counts are).
    fn dataset(nf: usize, groups: usize, seed: u64) -> Dataset {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let kinds: Vec<(Vec<Vec<f64>>, usize, f64)> = (0..6)
            .map(|_| {
                let len = rng.random_range(2..=3);
                let rows = (0..len)
                    .map(|_| {
                        (0..nf)
                            .map(|_| f64::from(rng.random_range(0..3u8)))
                            .collect()
                    })
                    .collect();
                (
                    rows,
                    rng.random_range(0..len),
                    [1.0, 0.5][rng.random_range(0..2)],
                )
            })
            .collect();
        let mut data = Dataset {
            cols: vec![Vec::new(); nf],
            ..Dataset::default()
        };
        for _ in 0..groups {
            let (rows, obs, scale) = &kinds[rng.random_range(0..kinds.len())];
            data.groups
                .push((data.nrows, rows.len(), data.nrows + obs, *scale));
            for row in rows {
                for (col, &x) in data.cols.iter_mut().zip(row) {
                    col.push(x);
                }
            }
            data.nrows += rows.len();
        }
        data
    }

    /// The objective as its definition reads: every group on its own, a log-sum-exp each.
    fn by_definition(data: &Dataset, w: &[f64], sd: f64) -> (f64, Vec<f64>) {
        let mut ll = 0.0;
        let mut grad: Vec<f64> = w.iter().map(|wf| wf / (sd * sd)).collect();
        for &(start, len, obs, scale) in &data.groups {
            let score = |r: usize| (0..w.len()).map(|f| w[f] * data.cols[f][r]).sum::<f64>();
            let lz = (start..start + len)
                .map(|r| score(r).exp())
                .sum::<f64>()
                .ln();
            ll += scale * (score(obs) - lz);
            for (f, g) in grad.iter_mut().enumerate() {
                let expected: f64 = (start..start + len)
                    .map(|r| (score(r) - lz).exp() * data.cols[f][r])
                    .sum();
                *g -= scale * (data.cols[f][obs] - expected);
            }
        }
        let prior: f64 = w.iter().map(|x| 0.5 * x * x / (sd * sd)).sum();
        (prior - ll, grad)
    }

    #[test]
    fn the_objective_over_classes_is_the_objective_over_every_group() {
        for seed in 0..5 {
            let data = dataset(3, 40, seed);
            let classes = data.classes(&[]);
            assert!(classes.reps.len() <= 6 && classes.reps.len() > 1, "{seed}");
            let w = [0.7, -1.3, 0.2];
            let mut grad = vec![0.0; 3];
            let obj = classes.objective(&w, 2.0, &mut grad, &mut Vec::new());
            let (want, want_grad) = by_definition(&data, &w, 2.0);
            assert!((obj - want).abs() <= 1e-10 * want.abs(), "{obj} vs {want}");
            for (g, h) in grad.iter().zip(&want_grad) {
                assert!((g - h).abs() <= 1e-10 * h.abs().max(1.0), "{g} vs {h}");
            }
        }
    }

    #[test]
    fn a_column_more_splits_the_classes_as_finding_them_again_does() {
        let whole = dataset(3, 60, 7);
        let mut data = whole.clone();
        let extra = data.cols.pop().expect("three");
        let base = data.base_classes();
        let w0 = vec![0.1, -0.2, 0.3];
        let one_more = data.fit_one_more(&base, &extra, w0.clone(), 2.0, 50);
        let again = data.fit(&[&extra], w0, 2.0, 50);
        assert_eq!(one_more, again);
        let fitted = whole.fit(&[], vec![0.1, -0.2, 0.3], 2.0, 50);
        assert_eq!(one_more, fitted);
        // and it is the optimum: the gradient by definition vanishes there
        let (_, grad) = by_definition(&whole, &fitted.0, 2.0);
        assert!(grad.iter().all(|g| g.abs() < 1e-5), "{grad:?}");
    }
}
