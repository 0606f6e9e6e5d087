//! MAP inference by MaxWalkSAT (Kautz, Selman & Jiang 1997) over ground formulas rather
//! than clauses, so a formula's weight is never split: pick a violated formula (a positive
//! weight formula that is false, a negative one that is true, a hard one that is false),
//! then move one of its variables, at random with probability `noise`, else greedily to
//! the value that lowers the total cost most. Hard formulas cost more than all soft
//! weights together. Blocks move as one variable (exactly one atom stays true).

use super::compile::compile;
use super::database::Database;
use super::dense::Mode;
use super::error::MlnError;
use super::model::{GroundAtom, Mln};
use super::network::{Network, query_preds};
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

/// MaxWalkSAT on a ground network (see the module comment): `opts.max_tries` walks of at
/// most `opts.max_flips` moves, each a random violated formula's variable moved at random
/// or greedily; the best state met (fewest false hard formulas, then lowest cost) and its
/// cost, infinite when a hard formula stays false.
pub(crate) fn network_map(net: &Network<'_>, opts: &MaxWalkSatOptions) -> (Vec<bool>, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let walk = Walk::new(net);
    let mut best_truth = net.truth.clone();
    let mut best_cost = f64::INFINITY;
    let mut best_hard = usize::MAX;
    for _ in 0..opts.max_tries.max(1) {
        let mut t = walk.start(&mut rng);
        for flip in 0..=opts.max_flips {
            if t.hard_viol < best_hard || (t.hard_viol == best_hard && t.cost < best_cost - 1e-12) {
                best_hard = t.hard_viol;
                best_cost = t.cost;
                best_truth.clone_from(&t.truth);
            }
            if flip == opts.max_flips || t.violated.list.is_empty() {
                break;
            }
            let g = t.violated.list[rng.random_range(0..t.violated.list.len())];
            if let Some((v, k)) = walk.choose(&mut t, g, opts.noise, &mut rng) {
                walk.flip(&mut t, v, k);
            }
        }
    }
    // recompute from scratch (the running sum drifts by rounding)
    let exact: f64 = (0..net.formulas.len())
        .map(|g| walk.cost_of(g, net.formulas[g].expr.eval(&best_truth)))
        .sum();
    let cost = if best_hard > 0 { f64::INFINITY } else { exact };
    (best_truth, cost)
}

/// The ground network as MaxWalkSAT walks it: each formula's variables and each
/// variable's formulas, and the cost of a false hard formula (more than all soft weights
/// together, so that no soft gain pays for breaking one).
struct Walk<'n, 'a> {
    net: &'n Network<'a>,
    vf: Vec<Vec<usize>>,
    fvars: Vec<Vec<usize>>,
    hard_cost: f64,
}

/// One try's state, kept up to date at every flip (a flip touches only the formulas of
/// its variable): the truth, each variable's value, each formula's truth, the total cost,
/// the violated formulas that some variable can change, and the false hard formulas.
struct Try {
    truth: Vec<bool>,
    value: Vec<usize>,
    sat: Vec<bool>,
    cost: f64,
    violated: Violated,
    hard_viol: usize,
}

impl<'n, 'a> Walk<'n, 'a> {
    fn new(net: &'n Network<'a>) -> Walk<'n, 'a> {
        let soft_total: f64 = net
            .formulas
            .iter()
            .filter_map(|g| g.weight)
            .map(f64::abs)
            .sum();
        let vf = net.var_formulas();
        let mut fvars: Vec<Vec<usize>> = vec![Vec::new(); net.formulas.len()];
        for (v, fs) in vf.iter().enumerate() {
            for &g in fs {
                fvars[g].push(v);
            }
        }
        Walk {
            net,
            vf,
            fvars,
            hard_cost: 1.0 + 2.0 * soft_total,
        }
    }

    /// What formula `g` costs with truth `sat`: a false hard one `hard_cost`, a false
    /// positive-weight one its weight, a true negative-weight one minus its weight.
    fn cost_of(&self, g: usize, sat: bool) -> f64 {
        match self.net.formulas[g].weight {
            None if !sat => self.hard_cost,
            Some(w) if w >= 0.0 && !sat => w,
            Some(w) if w < 0.0 && sat => -w,
            _ => 0.0,
        }
    }

    /// A try from a uniformly random value of every variable.
    fn start(&self, rng: &mut ChaCha8Rng) -> Try {
        let net = self.net;
        let mut truth = net.truth.clone();
        let mut value: Vec<usize> = Vec::with_capacity(net.vars.len());
        for v in &net.vars {
            let k = rng.random_range(0..v.size());
            v.set(k, &mut truth);
            value.push(k);
        }
        let sat: Vec<bool> = net.formulas.iter().map(|g| g.expr.eval(&truth)).collect();
        let cost: f64 = (0..sat.len()).map(|g| self.cost_of(g, sat[g])).sum();
        let mut violated = Violated::new(sat.len());
        let mut hard_viol = 0usize;
        for g in 0..sat.len() {
            if net.formulas[g].weight.is_none() && !sat[g] {
                hard_viol += 1;
            }
            if self.cost_of(g, sat[g]) > 0.0 && !self.fvars[g].is_empty() {
                violated.insert(g);
            }
        }
        Try {
            truth,
            value,
            sat,
            cost,
            violated,
            hard_viol,
        }
    }

    /// The flip that fixes violated formula `g` (Kautz, Selman & Jiang 1997): with
    /// probability `noise` a random other value of one of its variables, else the value of
    /// one of its variables that lowers the total cost most. None when no variable of `g`
    /// has another value.
    fn choose(
        &self,
        t: &mut Try,
        g: usize,
        noise: f64,
        rng: &mut ChaCha8Rng,
    ) -> Option<(usize, usize)> {
        let net = self.net;
        if rng.random::<f64>() < noise {
            let v = self.fvars[g][rng.random_range(0..self.fvars[g].len())];
            let size = net.vars[v].size();
            if size < 2 {
                return None; // a block with one possible atom: nothing to move
            }
            let mut k = rng.random_range(0..size - 1);
            if k >= t.value[v] {
                k += 1;
            }
            return Some((v, k));
        }
        let mut best = (f64::INFINITY, 0, 0);
        for &v in &self.fvars[g] {
            let old = t.value[v];
            for k in 0..net.vars[v].size() {
                if k == old {
                    continue;
                }
                net.vars[v].set(k, &mut t.truth);
                let d: f64 = self.vf[v]
                    .iter()
                    .map(|&h| {
                        self.cost_of(h, net.formulas[h].expr.eval(&t.truth))
                            - self.cost_of(h, t.sat[h])
                    })
                    .sum();
                if d < best.0 {
                    best = (d, v, k);
                }
            }
            net.vars[v].set(old, &mut t.truth);
        }
        // infinite when every variable of the formula is a one-atom block
        (best.0 != f64::INFINITY).then_some((best.1, best.2))
    }

    /// Sets variable `v` to value `k`, updating the formulas it touches.
    fn flip(&self, t: &mut Try, v: usize, k: usize) {
        let net = self.net;
        net.vars[v].set(k, &mut t.truth);
        t.value[v] = k;
        for &h in &self.vf[v] {
            let s = net.formulas[h].expr.eval(&t.truth);
            if s == t.sat[h] {
                continue;
            }
            t.cost += self.cost_of(h, s) - self.cost_of(h, t.sat[h]);
            t.sat[h] = s;
            if net.formulas[h].weight.is_none() {
                if s {
                    t.hard_viol -= 1;
                } else {
                    t.hard_viol += 1;
                }
            }
            if self.cost_of(h, s) > 0.0 {
                t.violated.insert(h);
            } else {
                t.violated.remove(h);
            }
        }
    }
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
