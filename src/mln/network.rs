//! The ground Markov network of one database: its unknown variables (single atoms and
//! functional blocks, with the evidence that contradicts a block as an error at its
//! line), its residual ground formulas, the size check before grounding, and marginals by
//! atom.

use super::compile::{CExpr, CFormula, compile};
use super::database::Database;
use super::dense::{Dense, Mode, Truth};
use super::error::MlnError;
use super::ground::{GExpr, ground_formula};
use super::model::{GroundAtom, Mln};

/// An unknown variable of the ground network: a functional block (exactly one of `atoms`
/// true, value = which) or a single atom (value 0 = false, 1 = true).
#[derive(Debug, Clone)]
pub(crate) struct Var {
    pub atoms: Vec<u32>,
    pub block: bool,
}

impl Var {
    /// The variable's number of values: a block's atoms, or 2 for a single atom.
    pub fn size(&self) -> usize {
        if self.block { self.atoms.len() } else { 2 }
    }
    /// Writes value `value` into the world: a block's `value`-th atom true and the rest
    /// false, or a single atom true when `value` is 1.
    pub fn set(&self, value: usize, truth: &mut [bool]) {
        if self.block {
            for (k, &a) in self.atoms.iter().enumerate() {
                truth[a as usize] = k == value;
            }
        } else {
            truth[self.atoms[0] as usize] = value == 1;
        }
    }
    /// The variable's value in the world (inverse of `set`).
    pub fn get(&self, truth: &[bool]) -> usize {
        if self.block {
            self.atoms
                .iter()
                .position(|&a| truth[a as usize])
                .unwrap_or(0)
        } else {
            truth[self.atoms[0] as usize] as usize
        }
    }
}

#[derive(Debug, Clone)]
pub(crate) struct GroundFormula {
    pub f: usize,
    pub weight: Option<f64>,
    pub expr: GExpr,
}

/// Ground formulas `sorter mln` grounds per database unless `--max-ground-clauses` raises
/// it: some 100 MB for clauses of a few literals (and seconds to minutes of sampling), far
/// above the app's models (hundreds).
pub const DEFAULT_MAX_GROUND_CLAUSES: u64 = 500_000;

/// Refuses, before grounding, an MLN whose formulas would have more than `limit` ground
/// clauses over `db`'s domains. A formula counts the product of its variables' domains,
/// or, when more, its groundings (the product of its free variables' domains) times the
/// clauses MC-SAT converts each into (`clauses_per_grounding`); both are upper bounds
/// (the evidence drops some), found from the domains and no more.
pub(crate) fn check_grounding(mln: &Mln, db: &Database, limit: u64) -> Result<(), MlnError> {
    let dense = Dense::build(mln, db, &vec![false; mln.preds.len()], Mode::Infer)?;
    let (mut clauses, mut bytes) = (0f64, 0f64);
    for f in compile(mln)? {
        let sizes: Vec<f64> = (f.var_types.iter())
            .map(|&t| dense.consts[t].len() as f64)
            .collect();
        // every binding of every variable, free or bound, is at least one ground clause
        let all: f64 = sizes.iter().product();
        let free: f64 = f.free.iter().map(|&v| sizes[v]).product();
        let n = all.max(free * clauses_per_grounding(&f, &sizes));
        let each = std::mem::size_of::<GroundFormula>() + atoms_in(&f.expr) * GROUND_ATOM_BYTES;
        clauses += n;
        bytes += n * each as f64;
    }
    if clauses > limit as f64 {
        // a count past f64's range is shown as its largest value
        return Err(MlnError::TooManyGroundClauses {
            clauses: clauses.min(f64::MAX),
            bytes: bytes.min(f64::MAX),
            limit,
        });
    }
    // a limit raised past what the process can hold is refused too: the allocation would
    // fail midway and end the process
    let cap = super::memory::memory_cap();
    if bytes > cap {
        return Err(MlnError::GroundingPastMemory {
            clauses,
            bytes,
            cap,
        });
    }
    Ok(())
}

/// The clauses one grounding of `f` becomes: one when it is grounded as one clause, else
/// those of F, and of !F when it is weighted, that MC-SAT's clausal form (`GExpr::cnf`)
/// gives, counted on the formula without building them (`sizes`: each variable's domain).
fn clauses_per_grounding(f: &CFormula, sizes: &[f64]) -> f64 {
    if f.single_clause().is_some() {
        return 1.0;
    }
    let (pos, neg) = clause_counts(&f.expr, sizes);
    (pos + if f.weight.is_some() { neg } else { 0.0 }).max(1.0)
}

/// How many clauses the clausal forms of `e` and of `!e` have at most, for one binding of
/// its free variables: a conjunction adds its parts' clauses, a disjunction multiplies
/// them (it takes one clause of each part), and a quantifier is the conjunction or
/// disjunction of its body over its variables' domains. Past f64's range it is infinite.
fn clause_counts(e: &CExpr, sizes: &[f64]) -> (f64, f64) {
    let both = |a: &CExpr, b: &CExpr| (clause_counts(a, sizes), clause_counts(b, sizes));
    match e {
        CExpr::Atom(_) => (1.0, 1.0),
        CExpr::Not(a) => {
            let (p, n) = clause_counts(a, sizes);
            (n, p)
        }
        CExpr::And(xs) | CExpr::Or(xs) => {
            let parts = xs.iter().map(|x| clause_counts(x, sizes));
            let (sum, product) = parts.fold(((0.0, 0.0), (1.0, 1.0)), |(s, m), (p, n)| {
                ((s.0 + p, s.1 + n), (m.0 * p, m.1 * n))
            });
            if matches!(e, CExpr::And(_)) {
                (sum.0, product.1)
            } else {
                (product.0, sum.1)
            }
        }
        // a => b is !a v b
        CExpr::Implies(a, b) => {
            let ((ap, an), (bp, bn)) = both(a, b);
            (an * bp, ap + bn)
        }
        // a <=> b is grounded as (a ^ b) v (!a ^ !b)
        CExpr::Equiv(a, b) => {
            let ((ap, an), (bp, bn)) = both(a, b);
            ((ap + bp) * (an + bn), an * bn + ap * bp)
        }
        CExpr::Exists(vs, body) | CExpr::Forall(vs, body) => {
            let copies: f64 = vs.iter().map(|&v| sizes[v]).product();
            let (p, n) = clause_counts(body, sizes);
            if matches!(e, CExpr::Forall(..)) {
                (copies * p, n.powf(copies))
            } else {
                (p.powf(copies), copies * n)
            }
        }
    }
}

/// Bytes a ground atom takes in a ground formula: its literal in the clause and its entry
/// in the index of the formulas touching each variable.
const GROUND_ATOM_BYTES: usize = std::mem::size_of::<(u32, bool)>() + std::mem::size_of::<usize>();

/// Atoms a compiled formula mentions (quantified bodies once), for the size estimate.
fn atoms_in(e: &CExpr) -> usize {
    match e {
        CExpr::Atom(_) => 1,
        CExpr::Not(a) | CExpr::Exists(_, a) | CExpr::Forall(_, a) => atoms_in(a),
        CExpr::And(v) | CExpr::Or(v) => v.iter().map(atoms_in).sum(),
        CExpr::Implies(a, b) | CExpr::Equiv(a, b) => atoms_in(a) + atoms_in(b),
    }
}

/// The ground Markov network of one database: the query atoms, the unknown variables over
/// them, and the residual ground formulas.
pub(crate) struct Network<'a> {
    pub dense: Dense<'a>,
    /// Dense atom index of every query atom, in output order.
    pub qatoms: Vec<usize>,
    pub vars: Vec<Var>,
    /// Variable (and value index within it) of every query atom; `None` when fixed.
    pub atom_var: Vec<Option<(usize, usize)>>,
    /// Truth of every query atom: fixed ones by evidence, variable ones a current state.
    pub truth: Vec<bool>,
    /// Observed truth (closed world) of every query atom, for training.
    pub observed: Vec<bool>,
    pub formulas: Vec<GroundFormula>,
    /// Weight of every compiled formula (None = hard).
    pub fweights: Vec<Option<f64>>,
}

/// The root of `x`'s set in the union-find forest `parent`, halving the path on the way
/// (Tarjan's path halving); components of ground networks and SampleSAT's clusters.
pub(crate) fn find_root(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

/// Which predicates are open (queried): `qpreds` as a mask over the MLN's predicates.
pub(crate) fn open_mask(mln: &Mln, qpreds: &[usize]) -> Vec<bool> {
    let mut open = vec![false; mln.preds.len()];
    for &q in qpreds {
        open[q] = true;
    }
    open
}

/// The marginals of the `query` predicates' atoms given `evidence`, as `infer` computes
/// them on the ground network (exact enumeration or MC-SAT), by atom.
pub(crate) fn marginals_by(
    mln: &Mln,
    evidence: &Database,
    query: &[&str],
    infer: impl FnOnce(&Network<'_>) -> Result<Vec<f64>, MlnError>,
) -> Result<Vec<(GroundAtom, f64)>, MlnError> {
    let qp = query_preds(mln, query)?;
    let cf = compile(mln)?;
    let net = Network::build(mln, &cf, evidence, &qp, Mode::Infer)?;
    let probs = infer(&net)?;
    Ok(net.results(mln, &probs))
}

/// The declared predicates named by `query` (each once), or a usage error naming the
/// first that is not declared.
pub(crate) fn query_preds(mln: &Mln, query: &[&str]) -> Result<Vec<usize>, MlnError> {
    let mut out = Vec::new();
    for q in query {
        let q = q.trim();
        let pi = mln.pred_index(q).ok_or_else(|| {
            MlnError::usage(format!(
                "expected a declared query predicate name, found '{q}'"
            ))
        })?;
        if !out.contains(&pi) {
            out.push(pi);
        }
    }
    if out.is_empty() {
        return Err(MlnError::usage("expected at least one query predicate"));
    }
    Ok(out)
}

/// The network's variables: each unknown atom of a query predicate, or each functional
/// block (`block_vars`).
fn query_vars(
    mln: &Mln,
    db: &super::database::Database,
    dense: &mut Dense<'_>,
    qmap: &[u32],
    qpreds: &[usize],
) -> Result<Vec<Var>, MlnError> {
    let mut vars = Vec::new();
    for &q in qpreds {
        match mln.preds[q].functional {
            None => {
                let o = dense.offset[q];
                vars.extend(
                    (o..o + dense.pred_size(q))
                        .filter(|&a| dense.val[a] == Truth::Unknown)
                        .map(|a| Var {
                            atoms: vec![qmap[a]],
                            block: false,
                        }),
                );
            }
            Some(fa) => vars.extend(block_vars(mln, db, dense, qmap, q, fa)?),
        }
    }
    Ok(vars)
}

impl<'a> Network<'a> {
    /// The ground network of `cf` over the evidence `db` with `qpreds` unknown: the
    /// evidence made dense, each query atom (or functional block) one variable, every
    /// formula grounded to the residuals that are not constant.
    pub fn build(
        mln: &'a Mln,
        cf: &[CFormula],
        db: &'a super::database::Database,
        qpreds: &[usize],
        mode: Mode,
    ) -> Result<Network<'a>, MlnError> {
        let open = open_mask(mln, qpreds);
        let mut dense = Dense::build(mln, db, &open, mode)?;
        let mut qatoms = Vec::new();
        for &q in qpreds {
            let o = dense.offset[q];
            qatoms.extend(o..o + dense.pred_size(q));
        }
        let mut qmap = vec![u32::MAX; dense.total];
        for (i, &a) in qatoms.iter().enumerate() {
            qmap[a] = i as u32;
        }
        let vars = query_vars(mln, db, &mut dense, &qmap, qpreds)?;
        let mut atom_var = vec![None; qatoms.len()];
        for (vi, v) in vars.iter().enumerate() {
            for (k, &a) in v.atoms.iter().enumerate() {
                atom_var[a as usize] = Some((vi, k));
            }
        }
        let mut truth: Vec<bool> = qatoms
            .iter()
            .map(|&a| dense.val[a] == Truth::True)
            .collect();
        let observed: Vec<bool> = qatoms.iter().map(|&a| dense.obs[a]).collect();
        if mode == Mode::Train {
            truth.clone_from(&observed);
        } else {
            for v in &vars {
                v.set(0, &mut truth);
            }
        }
        let mut formulas = Vec::new();
        for (fi, f) in cf.iter().enumerate() {
            ground_formula(f, &dense, &qmap, &mut |g| {
                formulas.push(GroundFormula {
                    f: fi,
                    weight: f.weight,
                    expr: g,
                })
            });
        }
        let fweights = cf.iter().map(|f| f.weight).collect();
        Ok(Network {
            dense,
            qatoms,
            vars,
            atom_var,
            truth,
            observed,
            formulas,
            fweights,
        })
    }

    /// Ground formulas touching each variable.
    pub fn var_formulas(&self) -> Vec<Vec<usize>> {
        let mut out = vec![Vec::new(); self.vars.len()];
        let mut buf = Vec::new();
        for (gi, g) in self.formulas.iter().enumerate() {
            buf.clear();
            g.expr.atoms(&mut buf);
            let mut vs: Vec<usize> = buf
                .iter()
                .filter_map(|&a| self.atom_var[a as usize].map(|x| x.0))
                .collect();
            vs.sort_unstable();
            vs.dedup();
            for v in vs {
                out[v].push(gi);
            }
        }
        out
    }

    /// Pairs each query atom with its probability in `probs`, named.
    pub fn results(&self, mln: &Mln, probs: &[f64]) -> Vec<(super::model::GroundAtom, f64)> {
        self.qatoms
            .iter()
            .zip(probs)
            .map(|(&a, &p)| (self.dense.ground_atom(mln, a), p))
            .collect()
    }
}

/// The variables of functional predicate `q` (its `!` argument `fa`): one per block whose
/// value the evidence leaves open. A listed true atom makes the rest of its block false
/// evidence (and the block no variable); two true atoms, or every atom false, contradict
/// the block.
fn block_vars(
    mln: &Mln,
    db: &super::database::Database,
    dense: &mut Dense<'_>,
    qmap: &[u32],
    q: usize,
    fa: usize,
) -> Result<Vec<Var>, MlnError> {
    let o = dense.offset[q];
    let n = dense.pred_size(q);
    let stride = dense.strides[q][fa];
    let dom = dense.consts[mln.type_index(&mln.preds[q].args[fa]).expect("typed")].len();
    let mut vars = Vec::new();
    for a in o..o + n {
        if !((a - o) / stride).is_multiple_of(dom) {
            continue; // not the first atom of its block
        }
        let members: Vec<usize> = (0..dom).map(|k| a + k * stride).collect();
        let trues: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&m| dense.val[m] == Truth::True)
            .collect();
        if trues.len() > 1 {
            let what = "two true atoms in the functional block of";
            return Err(block_error(mln, db, dense, &trues, fa, what));
        }
        if trues.len() == 1 {
            for &m in &members {
                if dense.val[m] == Truth::Unknown {
                    dense.val[m] = Truth::False;
                }
            }
            continue;
        }
        let cand: Vec<u32> = members
            .iter()
            .filter(|&&m| dense.val[m] == Truth::Unknown)
            .map(|&m| qmap[m])
            .collect();
        if cand.is_empty() {
            let what = "every atom false in the functional block of";
            return Err(block_error(mln, db, dense, &members, fa, what));
        }
        vars.push(Var {
            atoms: cand,
            block: true,
        });
    }
    Ok(vars)
}

/// A functional block the evidence contradicts, at the evidence that says so: the block
/// (`G(A,·)`, the `!` argument as `·`), then each of `atoms` with its `file:line`; the
/// place is the last listed atom's line, or the evidence files when none was read.
fn block_error(
    mln: &Mln,
    db: &super::database::Database,
    dense: &Dense,
    atoms: &[usize],
    functional: usize,
    what: &str,
) -> MlnError {
    let ground: Vec<_> = atoms.iter().map(|&m| dense.ground_atom(mln, m)).collect();
    let mut block = ground[0].clone();
    block.args[functional] = "·".into();
    let places: Vec<Option<String>> = ground
        .iter()
        .map(|g| db.place_of(&g.pred, &g.args))
        .collect();
    let listed: Vec<String> = ground
        .iter()
        .zip(&places)
        .filter_map(|(g, p)| p.as_ref().map(|p| format!("{g} at {p}")))
        .collect();
    let mut message = format!("{what} {block}");
    if !listed.is_empty() {
        message.push_str(&format!(": {}", listed.join(", ")));
    }
    let place = places
        .iter()
        .rev()
        .flatten()
        .next()
        .cloned()
        .or_else(|| (!db.files().is_empty()).then(|| db.files().join(", ")));
    match place {
        Some(place) => MlnError::InconsistentAt { place, message },
        None => MlnError::Inconsistent(message),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The clause counts of `formula` (over zero-arity atoms A..F) and the clauses
    /// MC-SAT's clausal form has for its one grounding with every atom unknown.
    fn counted_and_built(formula: &str) -> ((f64, f64), (usize, usize)) {
        let mln = Mln::parse(&format!("A\nB\nC\nD\nE\nF\n1 {formula}\n"), "c.mln").unwrap();
        let cf = compile(&mln).unwrap();
        let db = Database::new();
        let all: Vec<usize> = (0..6).collect();
        let net = Network::build(&mln, &cf, &db, &all, Mode::Infer).unwrap();
        let g = &net.formulas[0].expr;
        let built = (g.cnf(false).len(), g.cnf(true).len());
        (clause_counts(&cf[0].expr, &[]), built)
    }

    /// The count is what the conversion builds, or more where it drops tautologies.
    #[test]
    fn the_clause_count_bounds_the_clausal_form() {
        let (counted, built) = counted_and_built("(A ^ B) v (C ^ D) v (E ^ F)");
        assert_eq!((counted, built), ((8.0, 3.0), (8, 3)));
        let (counted, built) = counted_and_built("(A => B) ^ !(C v D)");
        assert_eq!((counted, built), ((3.0, 2.0), (3, 2)));
        let (counted, built) = counted_and_built("((A <=> B) <=> C) v (D ^ E)");
        assert_eq!(counted, (30.0, 7.0));
        assert!(
            built.0 as f64 <= counted.0 && built.1 as f64 <= counted.1,
            "{built:?}"
        );
    }
}
