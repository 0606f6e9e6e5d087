//! MC-SAT (Poon & Domingos 2006): a slice sampler whose every step draws a random subset
//! of the currently satisfied weighted ground formulas (each with probability 1 - e^-|w|;
//! a negative weight selects the negated formula when it is currently false), then draws a
//! near-uniform state satisfying the selection (and the hard formulas) with SampleSAT.
//! Selected formulas are hard constraints, so turning each into clauses is exact, whatever
//! its shape.
//!
//! SampleSAT here is a Markov chain on the solution set S of the selection whose every
//! kernel is symmetric on S, so the uniform distribution on S is invariant and the slice
//! step stays exact (WalkSAT repairs would bias it towards the boundary of S):
//! * lazy single-variable moves: a random variable takes a uniformly random value (possibly
//!   its current one); a move that leaves S is undone;
//! * lazy pair moves: a random variable and a random neighbour (sharing a ground clause; the
//!   neighbour graph is fixed) both take random values; undone if the result leaves S;
//! * one tempered excursion per sample: a Metropolis walk over all states with weight
//!   e^(-false selected clauses / T), kept only if it ends in S. It crosses between parts
//!   of S that single and pair moves cannot connect (x <=> y <=> z selected).
//!
//! Laziness matters: a chain that always changes the variable it picks is periodic (one
//! free variable returns to its start after an even number of moves). Functional blocks
//! are variables with one value per atom: moves keep exactly one atom true, which is why
//! the marginals on `!` blocks are unbiased (Alchemy's are not).

use super::budget::{Budget, Progress};
use super::database::Database;
use super::error::MlnError;
use super::model::{GroundAtom, Mln};
use super::network::{Network, find_root, marginals_by};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Options for `mcsat`.
///
/// The defaults are ten times Alchemy's (`-maxSteps 1000`, `-burnMaxSteps 100`): successive
/// MC-SAT samples are correlated (a satisfied formula is re-selected with probability
/// 1 - e^-w), so 1000 samples leave an error of about 0.02 on a single atom of weight 1.5
/// (standard deviation 0.018; the exact MC-SAT chain there has lag-one correlation 0.39),
/// and 10000 bring it under 0.006 at a cost of about 25 ms for a small network.
#[derive(Debug, Clone)]
pub struct McSatOptions {
    /// Samples counted (after burn-in).
    pub samples: usize,
    /// Samples discarded first.
    pub burn_in: usize,
    pub seed: u64,
    /// SampleSAT moves inside the solution set per sample; 0 = automatic
    /// (max(100, 10 x variables)).
    pub sample_steps: usize,
    /// Temperature of SampleSAT's tempered excursion (weight e^(-false clauses / T)).
    pub temperature: f64,
    /// Start from a MaxWalkSAT state (else from a random state); either way WalkSAT then
    /// repairs the hard formulas.
    pub map_init: bool,
}

impl Default for McSatOptions {
    fn default() -> Self {
        McSatOptions {
            samples: 10_000,
            burn_in: 1_000,
            seed: 1,
            sample_steps: 0,
            temperature: 0.5,
            map_init: true,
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
    /// For every variable, the variables sharing a clause of the pool with it (fixed).
    nbrs: Vec<Vec<u32>>,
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
        // the neighbour graph is fixed (it does not depend on the state or the selection),
        // so choosing a pair is a symmetric proposal; long clauses (from quantifiers) are
        // left out to keep it small, which changes nothing but the pair moves on offer
        let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); net.vars.len()];
        let mut vs: Vec<u32> = Vec::new();
        for c in &clauses {
            vs.clear();
            vs.extend(
                c.iter()
                    .filter_map(|&(a, _)| net.atom_var[a as usize].map(|x| x.0 as u32)),
            );
            vs.sort_unstable();
            vs.dedup();
            if vs.len() > 8 {
                continue;
            }
            for &a in &vs {
                for &b in &vs {
                    if a != b {
                        nbrs[a as usize].push(b);
                    }
                }
            }
        }
        for l in &mut nbrs {
            l.sort_unstable();
            l.dedup();
        }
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
            nbrs,
        };
        s.recount();
        s
    }

    /// Counts each clause's true literals afresh from `truth`.
    fn recount(&mut self) {
        for (ci, c) in self.clauses.iter().enumerate() {
            self.satcount[ci] = c
                .iter()
                .filter(|&&(a, p)| self.truth[a as usize] == p)
                .count() as u32;
        }
    }

    /// Puts clause `ci` in the list of false selected clauses, or takes it out, as its count says.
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

    /// Flips clusters: the variables connected through active clauses form components
    /// (fixed for a given selection, whatever the state); each component with two or more
    /// binary variables has all its binary variables flipped with probability 1/2, undone
    /// if an active clause becomes false. Each such move is an involution chosen
    /// independently of the state, so it is symmetric on S. It moves a run of atoms tied by
    /// selected equivalences (`Smokes(x) <=> Smokes(y)`) in one step.
    pub fn cluster_flips(
        &mut self,
        rng: &mut ChaCha8Rng,
        active: &[u32],
        scratch: &mut Vec<usize>,
    ) {
        let nv = self.net.vars.len();
        scratch.clear();
        scratch.extend(0..nv);
        for &c in active {
            let mut first = None;
            for &(a, _) in &self.clauses[c as usize] {
                if let Some((v, _)) = self.net.atom_var[a as usize] {
                    match first {
                        None => first = Some(find_root(scratch, v)),
                        Some(r) => {
                            let o = find_root(scratch, v);
                            if o != r {
                                let (lo, hi) = (r.min(o), r.max(o));
                                scratch[hi] = lo;
                                first = Some(lo);
                            }
                        }
                    }
                }
            }
        }
        // members of each component, binary variables only, grouped by root
        let mut members: Vec<(usize, usize)> = (0..nv)
            .filter(|&v| !self.net.vars[v].block)
            .map(|v| (find_root(scratch, v), v))
            .collect();
        members.sort_unstable();
        let mut i = 0;
        while i < members.len() {
            let mut j = i + 1;
            while j < members.len() && members[j].0 == members[i].0 {
                j += 1;
            }
            if j - i >= 2 && rng.random::<bool>() {
                for &(_, v) in &members[i..j] {
                    let k = 1 - self.value[v];
                    self.assign(v, k);
                }
                if !self.unsat.is_empty() {
                    for &(_, v) in &members[i..j] {
                        let k = 1 - self.value[v];
                        self.assign(v, k);
                    }
                }
            }
            i = j;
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

    /// Sets query atom `a` to `t`, updating the true-literal counts of the clauses it is in.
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

    /// How many selected clauses the state falsifies.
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

    /// One lazy Metropolis move at `temperature` on the number of false active clauses: a
    /// random variable to a uniformly random value (possibly its current one).
    pub fn anneal_move(&mut self, rng: &mut ChaCha8Rng, temperature: f64) {
        let nv = self.net.vars.len();
        if nv == 0 {
            return;
        }
        let v = rng.random_range(0..nv);
        let old = self.value[v];
        let k = rng.random_range(0..self.net.vars[v].size());
        if k == old {
            return;
        }
        let before = self.unsat.len() as f64;
        self.assign(v, k);
        let delta = self.unsat.len() as f64 - before;
        if delta > 0.0 && rng.random::<f64>() >= (-delta / temperature).exp() {
            self.assign(v, old);
        }
    }

    /// One lazy move inside the solution set (call only when no active clause is false): a
    /// random variable, or with probability 1/2 that variable and a random neighbour, take
    /// uniformly random values; undone if an active clause becomes false.
    pub fn solution_move(&mut self, rng: &mut ChaCha8Rng) {
        let nv = self.net.vars.len();
        if nv == 0 {
            return;
        }
        let v = rng.random_range(0..nv);
        let old_v = self.value[v];
        let pair = !self.nbrs[v].is_empty() && rng.random::<bool>();
        let kv = rng.random_range(0..self.net.vars[v].size());
        if !pair {
            if kv != old_v {
                self.assign(v, kv);
                if !self.unsat.is_empty() {
                    self.assign(v, old_v);
                }
            }
            return;
        }
        let u = self.nbrs[v][rng.random_range(0..self.nbrs[v].len())] as usize;
        let old_u = self.value[u];
        let ku = rng.random_range(0..self.net.vars[u].size());
        if kv == old_v && ku == old_u {
            return;
        }
        self.assign(v, kv);
        self.assign(u, ku);
        if !self.unsat.is_empty() {
            self.assign(u, old_u);
            self.assign(v, old_v);
        }
    }

    /// A uniformly random value for every variable (a functional block: one true atom).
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
    mcsat_within(mln, evidence, query, opts, &Budget::unlimited()).map(|(m, _)| m)
}

/// As `mcsat`, stopping when `budget` runs out: the marginals are then the shares of the
/// samples drawn after burn-in, and the progress says how many. A run stopped before its
/// first counted sample has no marginals to give and is an error saying where it stopped.
pub fn mcsat_within(
    mln: &Mln,
    evidence: &Database,
    query: &[&str],
    opts: &McSatOptions,
    budget: &Budget,
) -> Result<(Vec<(GroundAtom, f64)>, Progress), MlnError> {
    let mut progress = None;
    let marginals = marginals_by(mln, evidence, query, |net| {
        let (m, p) = network_mcsat(net, opts, budget)?;
        progress = Some(p);
        Ok(m)
    })?;
    let progress =
        progress.unwrap_or_else(|| Progress::finished(opts.samples, opts.samples, "samples"));
    Ok((marginals, progress))
}

/// Each query atom's marginal: its share of true in the MC-SAT samples after burn-in.
pub(crate) fn network_mcsat(
    net: &Network<'_>,
    opts: &McSatOptions,
    budget: &Budget,
) -> Result<(Vec<f64>, Progress), MlnError> {
    let mut counts = vec![0u64; net.qatoms.len()];
    let progress = mcsat_run(net, opts, budget, &mut |truth| {
        for (c, &t) in counts.iter_mut().zip(truth) {
            *c += t as u64;
        }
    })?;
    if progress.done == 0 {
        return Err(MlnError::Stopped {
            what: "MC-SAT".into(),
            seconds: budget.given().unwrap_or(0.0),
            progress: progress.describe(),
        });
    }
    let n = progress.done as f64;
    Ok((counts.iter().map(|&c| c as f64 / n).collect(), progress))
}

/// Each ground formula's clauses in MC-SAT's pool: those of F, then (when soft) those of
/// !F, as ranges of the pool.
type Ranges = ((usize, usize), (usize, usize));

/// A ground clause: its literals as (query atom, sign).
type Clause = Vec<(u32, bool)>;

/// Runs MC-SAT and calls `visit` with the state of every sample after burn-in, using the
/// weights currently stored in the network's ground formulas, until the samples are drawn
/// or `budget` runs out (checked before every sample); says how many were counted.
pub(crate) fn mcsat_run(
    net: &Network<'_>,
    opts: &McSatOptions,
    budget: &Budget,
    visit: &mut dyn FnMut(&[bool]),
) -> Result<Progress, MlnError> {
    if opts.samples == 0 {
        return Err(MlnError::usage("MC-SAT needs at least one sample"));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let (pool, ranges, hard) = clause_pool(net);
    let mut st = SatState::new(net, pool);
    let steps = if opts.sample_steps > 0 {
        opts.sample_steps
    } else {
        (10 * net.vars.len()).max(100)
    };
    start(net, opts, &mut st, &mut rng, &hard, steps)?;
    // the excursion is short: its chance of ending in S falls with every selected clause
    // it may break, so long ones are almost always thrown away
    let excursion = (2 * net.vars.len()).clamp(4, steps.max(4));
    let mut saved: Vec<usize> = Vec::new();
    let mut scratch: Vec<usize> = Vec::new();
    let mut active: Vec<u32> = Vec::new();
    for it in 0..opts.burn_in + opts.samples {
        if budget.expired() {
            return Ok(stopped_at(it, opts));
        }
        select(net, &ranges, &hard, &st.truth, &mut rng, &mut active);
        st.set_active(&active);
        // SampleSAT (see the module comment). The current state satisfies every formula
        // just selected (only satisfied ones are selected) and the hard ones, so it lies in S.
        debug_assert_eq!(st.n_unsat(), 0);
        st.cluster_flips(&mut rng, &active, &mut scratch);
        for _ in 0..steps {
            st.solution_move(&mut rng);
        }
        saved.clone_from(&st.value);
        for _ in 0..excursion {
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
    Ok(Progress::finished(opts.samples, opts.samples, "samples"))
}

/// Where a run stopped before its sample `it` (burn-in counted): the samples counted, and
/// how much of the burn-in was done.
fn stopped_at(it: usize, opts: &McSatOptions) -> Progress {
    let done = it.saturating_sub(opts.burn_in);
    Progress {
        done,
        planned: opts.samples,
        unit: "samples",
        stopped: true,
        detail: if it < opts.burn_in {
            format!("in the burn-in, after {it} of its {}", opts.burn_in)
        } else {
            "after the burn-in".into()
        },
    }
}

/// MC-SAT's clause pool: for each ground formula the clauses of F and of !F (`Ranges`),
/// and the clauses of the hard formulas, which every step selects.
fn clause_pool(net: &Network<'_>) -> (Vec<Clause>, Vec<Ranges>, Vec<u32>) {
    let mut pool: Vec<Clause> = Vec::new();
    let mut ranges: Vec<Ranges> = Vec::new();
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
    (pool, ranges, hard)
}

/// The chain's first state (Poon & Domingos 2006, Alg. 1: one satisfying the hard
/// formulas): a MaxWalkSAT (MAP) state, or a random one, then WalkSAT repairs until the
/// hard formulas hold. The start does not change what the chain converges to, but a
/// strongly coupled model (friends and smokers with many friendships) has modes MC-SAT
/// does not leave in any practical time, and the MAP state lies in the most probable one.
fn start(
    net: &Network<'_>,
    opts: &McSatOptions,
    st: &mut SatState<'_>,
    rng: &mut ChaCha8Rng,
    hard: &[u32],
    steps: usize,
) -> Result<(), MlnError> {
    if opts.map_init {
        let map = super::maxwalksat::MaxWalkSatOptions {
            max_flips: (1000 + 20 * net.formulas.len()).min(100_000),
            seed: opts.seed ^ 0x9e37_79b9_7f4a_7c15,
            ..super::maxwalksat::MaxWalkSatOptions::default()
        };
        let (truth, _) = super::maxwalksat::network_map(net, &map);
        for (v, var) in net.vars.iter().enumerate() {
            st.assign(v, var.get(&truth));
        }
    } else {
        st.randomize(rng);
    }
    st.set_active(hard);
    let mut tries = 0usize;
    while st.n_unsat() > 0 {
        if rng.random::<f64>() < 0.9 {
            st.walksat_move(rng);
        } else {
            st.anneal_move(rng, opts.temperature);
        }
        tries += 1;
        if tries > 100_000 + 100 * steps {
            return Err(MlnError::Inconsistent(
                "MC-SAT found no state satisfying the hard formulas".into(),
            ));
        }
    }
    Ok(())
}

/// One step's selection M (Poon & Domingos 2006, Alg. 1) into `active`: every hard
/// clause, and each soft formula the state `truth` satisfies with probability 1 - e^-w
/// (for a negative weight, its negation when the state falsifies it, with 1 - e^w).
fn select(
    net: &Network<'_>,
    ranges: &[Ranges],
    hard: &[u32],
    truth: &[bool],
    rng: &mut ChaCha8Rng,
    active: &mut Vec<u32>,
) {
    active.clear();
    active.extend_from_slice(hard);
    for (g, r) in net.formulas.iter().zip(ranges) {
        let Some(w) = g.weight else { continue };
        let sat = g.expr.eval(truth);
        if w > 0.0 && sat && rng.random::<f64>() < 1.0 - (-w).exp() {
            active.extend((r.0.0 as u32)..(r.0.1 as u32));
        } else if w < 0.0 && !sat && rng.random::<f64>() < 1.0 - w.exp() {
            active.extend((r.1.0 as u32)..(r.1.1 as u32));
        }
    }
}
