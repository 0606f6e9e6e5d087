//! MAP inference by MaxWalkSAT (Kautz, Selman & Jiang 1997) over ground formulas rather
//! than clauses, so a formula's weight is never split: pick a violated formula (a positive
//! weight formula that is false, a negative one that is true, a hard one that is false),
//! then move one of its variables, at random with probability `noise`, else greedily to
//! the value that lowers the total cost most. Hard formulas cost more than all soft
//! weights together. Blocks move as one variable (exactly one atom stays true).

use super::database::Database;
use super::dense::Mode;
use super::error::MlnError;
use super::ground::{Network, compile, query_preds};
use super::model::{GroundAtom, Mln};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Options for `map_maxwalksat`.
#[derive(Debug, Clone)]
pub struct MaxWalkSatOptions {
    pub max_flips: usize,
    pub max_tries: usize,
    /// Probability of a random (not greedy) move.
    pub noise: f64,
    pub seed: u64,
}

impl Default for MaxWalkSatOptions {
    fn default() -> Self {
        MaxWalkSatOptions {
            max_flips: 100_000,
            max_tries: 1,
            noise: 0.2,
            seed: 1,
        }
    }
}

/// The most probable state of the query atoms found, with its cost (sum of the absolute
/// weights of violated formulas; a violated hard formula makes it infinite).
pub fn map_maxwalksat(
    mln: &Mln,
    evidence: &Database,
    query: &[&str],
    opts: &MaxWalkSatOptions,
) -> Result<(Vec<(GroundAtom, bool)>, f64), MlnError> {
    let qp = query_preds(mln, query)?;
    let cf = compile(mln)?;
    let net = Network::build(mln, &cf, evidence, &qp, Mode::Infer)?;
    let (truth, cost) = network_map(&net, opts);
    let out = net
        .qatoms
        .iter()
        .zip(&truth)
        .map(|(&a, &t)| (net.dense.ground_atom(mln, a), t))
        .collect();
    Ok((out, cost))
}

pub(crate) fn network_map(net: &Network<'_>, opts: &MaxWalkSatOptions) -> (Vec<bool>, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let soft_total: f64 = net
        .formulas
        .iter()
        .filter_map(|g| g.weight)
        .map(f64::abs)
        .sum();
    let hard_cost = 1.0 + 2.0 * soft_total;
    let cost_of = |gi: usize, sat: bool| -> f64 {
        match net.formulas[gi].weight {
            None => {
                if sat {
                    0.0
                } else {
                    hard_cost
                }
            }
            Some(w) if w >= 0.0 => {
                if sat {
                    0.0
                } else {
                    w
                }
            }
            Some(w) => {
                if sat {
                    -w
                } else {
                    0.0
                }
            }
        }
    };
    let vf = net.var_formulas();
    let mut fvars: Vec<Vec<usize>> = vec![Vec::new(); net.formulas.len()];
    for (v, fs) in vf.iter().enumerate() {
        for &g in fs {
            fvars[g].push(v);
        }
    }
    let mut best_truth = net.truth.clone();
    let mut best_cost = f64::INFINITY;
    let mut best_hard = usize::MAX;
    for _ in 0..opts.max_tries.max(1) {
        let mut truth = net.truth.clone();
        let mut value: Vec<usize> = Vec::with_capacity(net.vars.len());
        for v in &net.vars {
            let k = rng.random_range(0..v.size());
            v.set(k, &mut truth);
            value.push(k);
        }
        let mut sat: Vec<bool> = net.formulas.iter().map(|g| g.expr.eval(&truth)).collect();
        let mut cost: f64 = (0..sat.len()).map(|g| cost_of(g, sat[g])).sum();
        // kept up to date at every flip (a flip touches only the formulas of its variable):
        // the violated formulas that some variable can change, and the false hard formulas
        let mut violated = Violated::new(sat.len());
        let mut hard_viol = 0usize;
        for g in 0..sat.len() {
            if net.formulas[g].weight.is_none() && !sat[g] {
                hard_viol += 1;
            }
            if cost_of(g, sat[g]) > 0.0 && !fvars[g].is_empty() {
                violated.insert(g);
            }
        }
        for flip in 0..=opts.max_flips {
            if hard_viol < best_hard || (hard_viol == best_hard && cost < best_cost - 1e-12) {
                best_hard = hard_viol;
                best_cost = cost;
                best_truth.clone_from(&truth);
            }
            if flip == opts.max_flips {
                break;
            }
            if violated.list.is_empty() {
                break;
            }
            let g = violated.list[rng.random_range(0..violated.list.len())];
            let (v, k) = if rng.random::<f64>() < opts.noise {
                let v = fvars[g][rng.random_range(0..fvars[g].len())];
                let size = net.vars[v].size();
                if size < 2 {
                    continue; // a block with one possible atom: nothing to move
                }
                let mut k = rng.random_range(0..size - 1);
                if k >= value[v] {
                    k += 1;
                }
                (v, k)
            } else {
                let mut best = (f64::INFINITY, 0, 0);
                for &v in &fvars[g] {
                    let old = value[v];
                    for k in 0..net.vars[v].size() {
                        if k == old {
                            continue;
                        }
                        net.vars[v].set(k, &mut truth);
                        let d: f64 = vf[v]
                            .iter()
                            .map(|&h| {
                                cost_of(h, net.formulas[h].expr.eval(&truth)) - cost_of(h, sat[h])
                            })
                            .sum();
                        if d < best.0 {
                            best = (d, v, k);
                        }
                    }
                    net.vars[v].set(old, &mut truth);
                }
                if best.0 == f64::INFINITY {
                    continue; // every variable of the formula is a one-atom block
                }
                (best.1, best.2)
            };
            net.vars[v].set(k, &mut truth);
            value[v] = k;
            for &h in &vf[v] {
                let s = net.formulas[h].expr.eval(&truth);
                if s == sat[h] {
                    continue;
                }
                cost += cost_of(h, s) - cost_of(h, sat[h]);
                sat[h] = s;
                if net.formulas[h].weight.is_none() {
                    if s {
                        hard_viol -= 1;
                    } else {
                        hard_viol += 1;
                    }
                }
                if cost_of(h, s) > 0.0 {
                    violated.insert(h);
                } else {
                    violated.remove(h);
                }
            }
        }
    }
    // recompute from scratch (the running sum drifts by rounding)
    let exact: f64 = (0..net.formulas.len())
        .map(|g| cost_of(g, net.formulas[g].expr.eval(&best_truth)))
        .sum();
    let _ = best_cost;
    let cost = if best_hard > 0 { f64::INFINITY } else { exact };
    (best_truth, cost)
}

/// A set of formula indices with O(1) insert, remove and uniform choice.
struct Violated {
    list: Vec<usize>,
    pos: Vec<usize>,
}

impl Violated {
    fn new(n: usize) -> Violated {
        Violated {
            list: Vec::new(),
            pos: vec![usize::MAX; n],
        }
    }
    fn insert(&mut self, g: usize) {
        if self.pos[g] == usize::MAX {
            self.pos[g] = self.list.len();
            self.list.push(g);
        }
    }
    fn remove(&mut self, g: usize) {
        let p = self.pos[g];
        if p == usize::MAX {
            return;
        }
        let last = *self.list.last().expect("listed");
        self.list.swap_remove(p);
        if last != g {
            self.pos[last] = p;
        }
        self.pos[g] = usize::MAX;
    }
}
