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
//!
//! `dataset` holds the objective and its fit, `fast_rows` the rows of the fast path; the
//! learners and the rows off the fast path are here.

mod dataset;
mod fast_rows;

pub(crate) use dataset::{BaseClasses, Dataset};
pub(crate) use fast_rows::{FastRows, fast_column, fast_rows};

use super::budget::{Budget, Progress};
use super::compile::{CFormula, compile};
use super::compiled::fast_clauses;
use super::database::Database;
use super::dense::{Dense, Mode, Schema};
use super::error::MlnError;
use super::exact::{components, enumerate, world_count};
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

/// Learns the weights of every soft formula from the training databases (each grounded
/// over its own constants plus the MLN's). Hard formulas stay hard.
pub fn learn_weights(
    mln: &Mln,
    train: &[Database],
    query: &[&str],
    opts: &WeightOptions,
) -> Result<Mln, MlnError> {
    learn_weights_within(mln, train, query, opts, &Budget::unlimited()).map(|(m, _)| m)
}

/// As `learn_weights`, stopping when `budget` runs out with the weights of the last
/// iteration done, and saying how many were done. A run stopped before its first
/// iteration has learned nothing and is an error saying so.
pub fn learn_weights_within(
    mln: &Mln,
    train: &[Database],
    query: &[&str],
    opts: &WeightOptions,
    budget: &Budget,
) -> Result<(Mln, Progress), MlnError> {
    let names = Database::names(train);
    let (w, _, progress) = learn_weights_run(mln, train, query, opts, &names, budget)?;
    if progress.stopped && progress.done == 0 {
        return Err(MlnError::Stopped {
            what: "weight learning".into(),
            seconds: budget.given().unwrap_or(0.0),
            progress: progress.describe(),
        });
    }
    Ok((mln.reweighted(&w), progress))
}

/// Weights of the soft formulas (in order), the final objective and how far the
/// iterations got before they ended or `budget` ran out.
fn learn_weights_run(
    mln: &Mln,
    train: &[Database],
    query: &[&str],
    opts: &WeightOptions,
    names: &[String],
    budget: &Budget,
) -> Result<(Vec<f64>, f64, Progress), MlnError> {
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
        return Ok(fr.data.fit_within(w0, sd, opts.max_iters, budget));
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
        Some(data) => Ok(data.fit_within(w0, sd, opts.max_iters, budget)),
        None => learn_disc_mcsat(problem, budget),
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
fn learn_disc_mcsat(
    p: Problem<'_>,
    budget: &Budget,
) -> Result<(Vec<f64>, f64, Progress), MlnError> {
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
    let mut progress = Progress::finished(iters, iters, "iterations");
    for it in 0..iters {
        let mut mean = vec![0.0; nf];
        let mut var = vec![0.0; nf];
        let mut complete = !budget.expired();
        for (di, net) in nets.iter_mut().enumerate() {
            if !complete {
                break;
            }
            for g in net.formulas.iter_mut() {
                if feat_of[g.f] != usize::MAX {
                    g.weight = Some(w[feat_of[g.f]]);
                }
            }
            let seed = p.opts.seed ^ ((it as u64) << 32) ^ di as u64;
            complete = sampled_counts(net, p.opts, seed, &feat_of, &mut mean, &mut var, budget)?;
        }
        // an iteration the budget cut short has expectations from too few samples: it is
        // left out, and the weights are those of the iterations done
        if !complete {
            progress.done = it;
            progress.stopped = true;
            break;
        }
        let mut biggest: f64 = 0.0;
        for k in 0..nf {
            let grad = observed[k] - mean[k] - w[k] * inv;
            let step = (grad / (var[k] + inv)).clamp(-1.0, 1.0);
            w[k] += step;
            biggest = biggest.max(step.abs());
        }
        if biggest < 1e-3 {
            return Ok((w, f64::NAN, Progress::finished(it + 1, iters, "iterations")));
        }
        if it >= iters / 2 {
            avg.iter_mut().zip(&w).for_each(|(a, x)| *a += x);
            navg += 1;
        }
    }
    if navg > 0 {
        avg.iter_mut().for_each(|a| *a /= navg as f64);
        return Ok((avg, f64::NAN, progress));
    }
    Ok((w, f64::NAN, progress))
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
/// network's current weights, estimated by an MC-SAT run from `seed`; false (and nothing
/// added) when `budget` ran out before the run's samples were drawn.
fn sampled_counts(
    net: &Network<'_>,
    opts: &WeightOptions,
    seed: u64,
    feat_of: &[usize],
    mean: &mut [f64],
    var: &mut [f64],
    budget: &Budget,
) -> Result<bool, MlnError> {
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
    let progress = super::mcsat::mcsat_run(net, &mc, budget, &mut |t| {
        feature_counts(net, t, feat_of, &mut buf);
        for k in 0..nf {
            s1[k] += buf[k];
            s2[k] += buf[k] * buf[k];
        }
    })?;
    if progress.stopped {
        return Ok(false);
    }
    let n = mc.samples as f64;
    for k in 0..nf {
        let m = s1[k] / n;
        mean[k] += m;
        var[k] += (s2[k] / n - m * m).max(0.0);
    }
    Ok(true)
}
