//! MC-SAT (Poon & Domingos 2006): a slice sampler whose every step draws a random subset
//! of the currently satisfied weighted ground formulas (each with probability 1 - e^-|w|;
//! a negative weight selects the negated formula when it is currently false), then draws a
//! near-uniform state satisfying the selection (and the hard formulas) with SampleSAT
//! (here a Metropolis walk that keeps the uniform distribution on the solutions
//! invariant; WalkSAT only finds the first state). Selected formulas are hard
//! constraints, so turning each into clauses is exact, whatever its shape. Functional
//! blocks are variables with one value per atom: moves keep exactly one atom true, which
//! is why the marginals on `!` blocks are unbiased (Alchemy's are not).

use super::database::Database;
use super::dense::Mode;
use super::error::MlnError;
use super::ground::{Network, compile, query_preds};
use super::model::{GroundAtom, Mln};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Options for `mcsat`.
#[derive(Debug, Clone)]
pub struct McSatOptions {
    /// Samples counted (after burn-in).
    pub samples: usize,
    /// Samples discarded first.
    pub burn_in: usize,
    pub seed: u64,
    /// SampleSAT moves per sample; 0 = automatic (max(100, 10 x variables)).
    pub sample_steps: usize,
    /// Simulated-annealing temperature of SampleSAT.
    pub temperature: f64,
}

impl Default for McSatOptions {
    fn default() -> Self {
        McSatOptions {
            samples: 1000,
            burn_in: 100,
            seed: 1,
            sample_steps: 0,
            temperature: 0.5,
        }
    }
}

/// Clause store with satisfied-literal counts, shared by MC-SAT's SampleSAT.
pub(crate) struct SatState<'n> {
    net: &'n Network<'n>,
    pub clauses: Vec<Vec<(u32, bool)>>,
    /// For every query atom: (clause, literal sign) occurrences.
    occ: Vec<Vec<(u32, bool)>>,
    satcount: Vec<u32>,
    active: Vec<bool>,
    unsat: Vec<u32>,
    unsat_pos: Vec<u32>,
    pub truth: Vec<bool>,
    pub value: Vec<usize>,
}

const NONE: u32 = u32::MAX;

impl<'n> SatState<'n> {
    pub fn new(net: &'n Network<'n>, clauses: Vec<Vec<(u32, bool)>>) -> SatState<'n> {
        let mut occ = vec![Vec::new(); net.qatoms.len()];
        for (ci, c) in clauses.iter().enumerate() {
            for &(a, p) in c {
                occ[a as usize].push((ci as u32, p));
            }
        }
        let n = clauses.len();
        let truth = net.truth.clone();
        let value = net.vars.iter().map(|v| v.get(&truth)).collect();
        let mut s = SatState {
            net,
            clauses,
            occ,
            satcount: vec![0; n],
            active: vec![false; n],
            unsat: Vec::new(),
            unsat_pos: vec![NONE; n],
            truth,
            value,
        };
        s.recount();
        s
    }

    fn recount(&mut self) {
        for (ci, c) in self.clauses.iter().enumerate() {
            self.satcount[ci] = c
                .iter()
                .filter(|&&(a, p)| self.truth[a as usize] == p)
                .count() as u32;
        }
    }

    fn mark(&mut self, ci: usize) {
        let bad = self.active[ci] && self.satcount[ci] == 0;
        let listed = self.unsat_pos[ci] != NONE;
        if bad && !listed {
            self.unsat_pos[ci] = self.unsat.len() as u32;
            self.unsat.push(ci as u32);
        } else if !bad && listed {
            let p = self.unsat_pos[ci] as usize;
            let last = *self.unsat.last().expect("listed");
            self.unsat.swap_remove(p);
            if last as usize != ci {
                self.unsat_pos[last as usize] = p as u32;
            }
            self.unsat_pos[ci] = NONE;
        }
    }

    /// Replaces the active clause set.
    pub fn set_active(&mut self, active: &[u32]) {
        for &c in &self.unsat {
            self.unsat_pos[c as usize] = NONE;
        }
        self.unsat.clear();
        self.active.fill(false);
        for &c in active {
            self.active[c as usize] = true;
        }
        for &c in active {
            self.mark(c as usize);
        }
    }

    fn set_atom(&mut self, a: u32, t: bool) {
        if self.truth[a as usize] == t {
            return;
        }
        self.truth[a as usize] = t;
        for i in 0..self.occ[a as usize].len() {
            let (c, p) = self.occ[a as usize][i];
            if p == t {
                self.satcount[c as usize] += 1;
            } else {
                self.satcount[c as usize] -= 1;
            }
            self.mark(c as usize);
        }
    }

    /// Sets variable `v` to value `k`.
    pub fn assign(&mut self, v: usize, k: usize) {
        let var = &self.net.vars[v];
        if var.block {
            let old = self.value[v];
            if old != k {
                self.set_atom(var.atoms[old], false);
                self.set_atom(var.atoms[k], true);
            }
        } else {
            self.set_atom(var.atoms[0], k == 1);
        }
        self.value[v] = k;
    }

    pub fn n_unsat(&self) -> usize {
        self.unsat.len()
    }

    /// One WalkSAT move: a random false selected clause, a random literal made true.
    pub fn walksat_move(&mut self, rng: &mut ChaCha8Rng) {
        if self.unsat.is_empty() {
            return;
        }
        let c = self.unsat[rng.random_range(0..self.unsat.len())] as usize;
        let len = self.clauses[c].len();
        if len == 0 {
            return;
        }
        let (a, p) = self.clauses[c][rng.random_range(0..len)];
        let Some((v, k)) = self.net.atom_var[a as usize] else {
            return;
        };
        let var = &self.net.vars[v];
        if !var.block {
            self.assign(v, p as usize);
        } else if p {
            self.assign(v, k);
        } else if var.atoms.len() > 1 {
            let mut j = rng.random_range(0..var.atoms.len() - 1);
            if j >= k {
                j += 1;
            }
            self.assign(v, j);
        }
    }

    /// One simulated-annealing move: a random variable to a random other value.
    pub fn anneal_move(&mut self, rng: &mut ChaCha8Rng, temperature: f64) {
        let nv = self.net.vars.len();
        if nv == 0 {
            return;
        }
        let v = rng.random_range(0..nv);
        let size = self.net.vars[v].size();
        if size < 2 {
            return;
        }
        let old = self.value[v];
        let mut k = rng.random_range(0..size - 1);
        if k >= old {
            k += 1;
        }
        let before = self.unsat.len() as f64;
        self.assign(v, k);
        let delta = self.unsat.len() as f64 - before;
        if delta > 0.0 && rng.random::<f64>() >= (-delta / temperature).exp() {
            self.assign(v, old);
        }
    }

    pub fn randomize(&mut self, rng: &mut ChaCha8Rng) {
        for v in 0..self.net.vars.len() {
            let k = rng.random_range(0..self.net.vars[v].size());
            self.assign(v, k);
        }
    }
}

/// Marginals of every query atom by MC-SAT.
pub fn mcsat(
    mln: &Mln,
    evidence: &Database,
    query: &[&str],
    opts: &McSatOptions,
) -> Result<Vec<(GroundAtom, f64)>, MlnError> {
    let qp = query_preds(mln, query)?;
    let cf = compile(mln)?;
    let net = Network::build(mln, &cf, evidence, &qp, Mode::Infer)?;
    let probs = network_mcsat(&net, opts)?;
    Ok(net.results(mln, &probs))
}

pub(crate) fn network_mcsat(net: &Network<'_>, opts: &McSatOptions) -> Result<Vec<f64>, MlnError> {
    let mut counts = vec![0u64; net.qatoms.len()];
    mcsat_run(net, opts, &mut |truth| {
        for (c, &t) in counts.iter_mut().zip(truth) {
            *c += t as u64;
        }
    })?;
    let n = opts.samples as f64;
    Ok(counts.iter().map(|&c| c as f64 / n).collect())
}

/// Runs MC-SAT and calls `visit` with the state of every sample after burn-in, using the
/// weights currently stored in the network's ground formulas.
pub(crate) fn mcsat_run(
    net: &Network<'_>,
    opts: &McSatOptions,
    visit: &mut dyn FnMut(&[bool]),
) -> Result<(), MlnError> {
    if opts.samples == 0 {
        return Err(MlnError::usage("MC-SAT needs at least one sample"));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    // clause pool: for each ground formula, the clauses of F and of !F
    let mut pool: Vec<Vec<(u32, bool)>> = Vec::new();
    let mut ranges: Vec<((usize, usize), (usize, usize))> = Vec::new();
    for g in &net.formulas {
        let s = pool.len();
        pool.extend(g.expr.cnf(false));
        let m = pool.len();
        if g.weight.is_some() {
            pool.extend(g.expr.cnf(true));
        }
        ranges.push(((s, m), (m, pool.len())));
    }
    let hard: Vec<u32> = net
        .formulas
        .iter()
        .zip(&ranges)
        .filter(|(g, _)| g.weight.is_none())
        .flat_map(|(_, r)| (r.0.0 as u32)..(r.0.1 as u32))
        .collect();
    let mut st = SatState::new(net, pool);
    let steps = if opts.sample_steps > 0 {
        opts.sample_steps
    } else {
        (10 * net.vars.len()).max(100)
    };
    // initial state: satisfy the hard formulas
    st.randomize(&mut rng);
    st.set_active(&hard);
    let mut tries = 0usize;
    while st.n_unsat() > 0 {
        if rng.random::<f64>() < 0.9 {
            st.walksat_move(&mut rng);
        } else {
            st.anneal_move(&mut rng, opts.temperature);
        }
        tries += 1;
        if tries > 100_000 + 100 * steps {
            return Err(MlnError::Inconsistent(
                "MC-SAT found no state satisfying the hard formulas".into(),
            ));
        }
    }
    let mut active: Vec<u32> = Vec::new();
    for it in 0..opts.burn_in + opts.samples {
        active.clear();
        active.extend_from_slice(&hard);
        for (g, r) in net.formulas.iter().zip(&ranges) {
            let Some(w) = g.weight else { continue };
            let sat = g.expr.eval(&st.truth);
            if w > 0.0 && sat && rng.random::<f64>() < 1.0 - (-w).exp() {
                active.extend((r.0.0 as u32)..(r.0.1 as u32));
            } else if w < 0.0 && !sat && rng.random::<f64>() < 1.0 - w.exp() {
                active.extend((r.1.0 as u32)..(r.1.1 as u32));
            }
        }
        st.set_active(&active);
        // SampleSAT step: a Metropolis chain over all states with stationary weight
        // e^(-false selected clauses / T), started in the selection's solution set S; its end
        // state is taken if it lies in S, else the chain stays put. The chain is reversible and
        // its weight is constant on S, so this kernel is symmetric on S and leaves the uniform
        // distribution on S invariant: the slice-sampling step stays exact (WalkSAT repairs
        // would bias it towards the boundary of S).
        let saved = st.value.clone();
        for _ in 0..steps {
            st.anneal_move(&mut rng, opts.temperature);
        }
        if st.n_unsat() > 0 {
            for (v, &k) in saved.iter().enumerate() {
                st.assign(v, k);
            }
        }
        if it >= opts.burn_in {
            visit(&st.truth);
        }
    }
    Ok(())
}
