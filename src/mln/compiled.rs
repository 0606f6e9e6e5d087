//! The per-decision hot path. When every formula that mentions a query predicate is a
//! single clause with exactly one query literal (hard formulas: every clause), the query
//! atoms are independent given the evidence: each ground clause whose evidence literals are
//! all false adds its weight to one query atom's score. A functional block is then a
//! softmax over its atoms' scores and a free atom a logistic. The clauses are compiled once;
//! per call we index the evidence densely, walk each clause's groundings with nested loops
//! that stop at the first true evidence literal, and never allocate a string until the
//! results are named. Anything else falls back to exact enumeration (same semantics).

use super::compile::{CAtom, CFormula, CLit, CTerm, compile};
use super::database::Database;
use super::dense::{Dense, IndexedEvidence, Mode, Schema, Truth, Vocabulary, VocabularyMap};
use super::error::MlnError;
use super::exact::network_marginals;
use super::model::{GroundAtom, Mln};
use super::network::{Network, open_mask, query_preds};

#[derive(Debug, Clone)]
pub(crate) struct FastClause {
    /// Index of the formula this clause comes from.
    pub formula: usize,
    /// None: hard.
    pub weight: Option<f64>,
    var_types: Vec<usize>,
    /// Free variables in loop order.
    order: Vec<usize>,
    /// Evidence literals grouped by the loop depth after which they are fully bound.
    ev: Vec<Vec<(CAtom, bool)>>,
    pub q: CAtom,
    pub qpos: bool,
}

/// Calls `sink(dense atom)` for every grounding of `c` whose evidence literals are all false
/// (the groundings whose truth the query atom decides).
pub(crate) fn for_each_live(c: &FastClause, d: &Dense<'_>, mut sink: impl FnMut(usize)) {
    // a binding on the stack: a search walks millions of clauses of a few variables
    let mut bind: smallvec::SmallVec<[u32; 4]> = smallvec::smallvec![0; c.var_types.len()];
    walk(c, d, &mut bind, &mut |a, _: &[u32]| sink(a));
}

/// As `for_each_live`, with the binding of the clause's variables (constant indices) that
/// makes the grounding, so that an explanation can name it.
pub(crate) fn for_each_live_bound(
    c: &FastClause,
    d: &Dense<'_>,
    sink: &mut dyn FnMut(usize, &[u32]),
) {
    let mut bind: smallvec::SmallVec<[u32; 4]> = smallvec::smallvec![0; c.var_types.len()];
    walk(c, d, &mut bind, sink);
}

/// An MLN compiled for repeated exact queries of the same query predicates under changing
/// evidence (each evidence database may have its own constants).
#[derive(Debug, Clone)]
pub struct CompiledQuery {
    pub(super) mln: Mln,
    pub(super) qpreds: Vec<usize>,
    pub(super) open: Vec<bool>,
    pub(super) cf: Vec<CFormula>,
    pub(super) fast: Option<Vec<FastClause>>,
    pub(super) schema: Schema,
    /// Its own number (its copies share it), which its vocabulary maps carry.
    id: u64,
}

/// The number of the next compiled query (from 1: a map made by none carries 0).
static NEXT_QUERY: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// Exact fallback limit for non-factorising models.
const FALLBACK_MAX_WORLDS: u64 = 1 << 22;

impl CompiledQuery {
    /// Compiles `mln` for queries of the predicates named in `query`.
    pub fn new(mln: &Mln, query: &[&str]) -> Result<CompiledQuery, MlnError> {
        let qpreds = query_preds(mln, query)?;
        let open = open_mask(mln, &qpreds);
        let cf = compile(mln)?;
        let fast = fast_clauses(&cf, &open);
        Ok(CompiledQuery {
            schema: Schema::new(mln),
            mln: mln.clone(),
            qpreds,
            open,
            cf,
            fast,
            id: NEXT_QUERY.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        })
    }

    /// Whether the fast factorised path applies (otherwise exact enumeration is used).
    pub fn is_fast(&self) -> bool {
        self.fast.is_some()
    }

    /// Exact marginals of every atom of the query predicates, in declaration order of the
    /// query list and argument order.
    pub fn marginals(&self, evidence: &Database) -> Result<Vec<(GroundAtom, f64)>, MlnError> {
        let mut out = Vec::new();
        self.for_each_marginal(evidence, &mut |pred, args, p| {
            let args = args.iter().map(|a| a.to_string()).collect();
            let pred = pred.to_string();
            out.push((GroundAtom { pred, args }, p));
        })?;
        Ok(out)
    }

    /// As `marginals`, handing `sink` each atom's predicate, arguments and probability
    /// borrowed: a decision reads a handful of marginals and names none of them, so the
    /// fast path builds no strings.
    pub fn for_each_marginal(
        &self,
        evidence: &Database,
        sink: &mut dyn FnMut(&str, &[&str], f64),
    ) -> Result<(), MlnError> {
        let Some(fast) = self.fast.as_ref().filter(|_| !self.lists_query(evidence)) else {
            let net = Network::build(&self.mln, &self.cf, evidence, &self.qpreds, Mode::Infer)?;
            let probs = network_marginals(&net, FALLBACK_MAX_WORLDS)?;
            for (atom, p) in net.results(&self.mln, &probs) {
                let args: Vec<&str> = atom.args.iter().map(String::as_str).collect();
                sink(&atom.pred, &args, p);
            }
            return Ok(());
        };
        let d = Dense::build_with(&self.schema, &self.mln, evidence, &self.open, Mode::Infer)?;
        let probs = self.fast_probs(fast, &d)?;
        let mut args = Vec::new();
        self.for_each_query_atom(&d, &probs, &mut |q, a, p| {
            d.names_into(&self.schema, q, a, &mut args);
            sink(&self.mln.preds[q].name, &args, p);
        });
        Ok(())
    }

    /// How this query reads `vocabulary`'s indexed evidence; None when it cannot (see
    /// `VocabularyMap::new`, and a model that does not factorise), and then
    /// `for_each_marginal` answers.
    pub fn vocabulary_map(&self, vocabulary: &Vocabulary) -> Option<VocabularyMap> {
        self.fast.as_ref()?;
        let mut map = VocabularyMap::new(&self.mln, vocabulary, &self.open)?;
        map.query = self.id;
        Some(map)
    }

    /// As `for_each_marginal` at the evidence `ev` (`map` from `vocabulary_map`), each
    /// atom's arguments as constant indices: the same probabilities in the same order as
    /// for the database that names `ev`'s atoms, and not a string built or compared.
    pub fn for_each_marginal_indexed(
        &self,
        map: &VocabularyMap,
        ev: &IndexedEvidence,
        sink: &mut dyn FnMut(&[u32], f64),
    ) -> Result<(), MlnError> {
        let (Some(fast), true) = (&self.fast, map.query == self.id) else {
            return Err(MlnError::usage(
                "a vocabulary map is read only by the fast query it was made for",
            ));
        };
        let d = Dense::from_indexed(map, ev, &self.open)?;
        let probs = self.fast_probs(fast, &d)?;
        let mut args = Vec::new();
        self.for_each_query_atom(&d, &probs, &mut |q, a, p| {
            args.clear();
            let mut r = a - d.offset[q];
            for s in &d.strides[q] {
                args.push((r / s) as u32);
                r %= s;
            }
            sink(&args, p);
        });
        Ok(())
    }

    /// Calls `f(predicate, atom, probability)` for every query atom of `d` in order,
    /// `probs` being `fast_probs`'s answer.
    fn for_each_query_atom(
        &self,
        d: &Dense<'_>,
        probs: &[f64],
        f: &mut dyn FnMut(usize, usize, f64),
    ) {
        let mut k = 0;
        for &q in &self.qpreds {
            let o = d.offset[q];
            for a in o..o + d.pred_size(q) {
                f(q, a, probs[k]);
                k += 1;
            }
        }
    }

    /// Marginals as a plain vector aligned with `marginals` (no atom names; cheapest call).
    pub fn probabilities(&self, evidence: &Database) -> Result<Vec<f64>, MlnError> {
        match &self.fast {
            Some(fast) if !self.lists_query(evidence) => {
                let d =
                    Dense::build_with(&self.schema, &self.mln, evidence, &self.open, Mode::Infer)?;
                self.fast_probs(fast, &d)
            }
            _ => Ok(self.marginals(evidence)?.into_iter().map(|x| x.1).collect()),
        }
    }

    /// Whether the evidence lists an atom of a query predicate: such an atom is fixed, the
    /// clauses are then not simplified the fast path's way, and exact enumeration answers.
    pub(super) fn lists_query(&self, evidence: &Database) -> bool {
        evidence
            .atoms
            .iter()
            .any(|(p, _, _)| self.qpreds.iter().any(|&q| self.mln.preds[q].name == *p))
    }

    /// The fast path's marginals (each query clause has one query literal, so query atoms
    /// are independent given the evidence, or softmax blocks when functional): each atom's
    /// summed weight of its live groundings, through a sigmoid or a block's softmax; hard
    /// clauses force atoms; an error when they leave an atom no value.
    fn fast_probs(&self, fast: &[FastClause], d: &Dense<'_>) -> Result<Vec<f64>, MlnError> {
        let (base, nq) = d.query_bases(self.mln.preds.len(), &self.qpreds);
        let (score, flag) = scores(fast, d, &base, nq);
        let mut probs = vec![0.0; nq];
        for &q in &self.qpreds {
            let o = base[q];
            let n = d.pred_size(q);
            let decl = &self.mln.preds[q];
            let Some(fa) = decl.functional else {
                for i in o..o + n {
                    probs[i] = match flag[i] {
                        3 => return Err(self.inconsistent(d, q, i - o)),
                        1 => 1.0,
                        2 => 0.0,
                        _ => 1.0 / (1.0 + (-score[i]).exp()),
                    };
                }
                continue;
            };
            let stride = d.strides[q][fa];
            let dom = d.consts[self.mln.type_index(&decl.args[fa]).expect("typed")].len();
            for r in (0..n).filter(|r| (r / stride).is_multiple_of(dom)) {
                let members: Vec<usize> = (0..dom).map(|k| o + r + k * stride).collect();
                if !block_probs(&members, &score, &flag, &mut probs) {
                    return Err(self.inconsistent(d, q, r));
                }
            }
        }
        Ok(probs)
    }

    /// The error when hard clauses leave atom `r` of predicate `q` no possible value.
    fn inconsistent(&self, d: &Dense<'_>, q: usize, r: usize) -> MlnError {
        MlnError::Inconsistent(format!(
            "hard formulas leave no possible value for {}",
            d.ground_atom(&self.mln, d.offset[q] + r)
        ))
    }
}

/// Each query atom's summed weight of its live groundings (by `base`, of `nq` atoms), and
/// its hard flags: bit 1 must be true, bit 2 must be false.
fn scores(fast: &[FastClause], d: &Dense<'_>, base: &[usize], nq: usize) -> (Vec<f64>, Vec<u8>) {
    let mut score = vec![0.0f64; nq];
    let mut flag = vec![0u8; nq];
    for c in fast {
        for_each_live(c, d, |a| {
            let qi = base[c.q.pred] + a - d.offset[c.q.pred];
            match c.weight {
                Some(w) => score[qi] += if c.qpos { w } else { -w },
                None => flag[qi] |= if c.qpos { 1 } else { 2 },
            }
        });
    }
    (score, flag)
}

/// The probabilities of one functional block (`members`: exactly one is true): a softmax
/// of the scores of those hard clauses allow, or the one they force; false when they
/// force none or several.
fn block_probs(members: &[usize], score: &[f64], flag: &[u8], probs: &mut [f64]) -> bool {
    let musts = members.iter().filter(|&&i| flag[i] & 1 != 0).count();
    if musts > 1
        || members.iter().all(|&i| flag[i] & 2 != 0)
        || members.iter().any(|&i| flag[i] == 3)
    {
        return false;
    }
    if musts == 1 {
        for &i in members {
            probs[i] = if flag[i] & 1 != 0 { 1.0 } else { 0.0 };
        }
        return true;
    }
    let m = (members.iter())
        .filter(|&&i| flag[i] == 0)
        .map(|&i| score[i])
        .fold(f64::NEG_INFINITY, f64::max);
    let mut z = 0.0;
    for &i in members {
        let e = if flag[i] == 0 {
            (score[i] - m).exp()
        } else {
            0.0
        };
        probs[i] = e;
        z += e;
    }
    for &i in members {
        probs[i] /= z;
    }
    true
}

/// A fast clause laid against one Dense: each literal's atom as `base` plus the sum of
/// stride x bound constant over its variables (its constants folded into `base`), so that
/// finding a grounding's atom is a few multiply-adds (it was a third of a structure search).
#[derive(Default)]
struct Plan {
    /// The evidence literals, those fully bound at depth k (after binding k variables)
    /// in `lits[ends[k - 1]..ends[k]]` (from 0 at depth 0).
    lits: Vec<(Placed, bool)>,
    ends: Vec<usize>,
    q: Placed,
    /// (variable, stride) of every placed atom, each atom's run one range.
    terms: Vec<(usize, usize)>,
    /// The domain size of the variable bound at each depth.
    sizes: Vec<u32>,
    /// How far each literal's atom moves when the variable that completes it goes up by
    /// one (0 for those without variables), and the query atom's for the last variable.
    steps: Vec<usize>,
    q_step: usize,
    /// Where each literal's atom is with its completing variable at 0: each depth of a
    /// walk writes its own range.
    starts: Vec<usize>,
}

/// An atom's base index and its range of `Plan::terms`.
#[derive(Clone, Copy, Default)]
struct Placed {
    base: usize,
    terms: (usize, usize),
}

impl Plan {
    /// Lays `c` against `d`, reusing this plan's buffers (a structure search walks
    /// millions of clause and database pairs, and allocating four vectors for each was a
    /// good part of its time).
    fn fill(&mut self, c: &FastClause, d: &Dense<'_>) {
        let terms = &mut self.terms;
        terms.clear();
        // the atom placed, and how far it moves when `completing` goes up by one
        let mut place = |a: &CAtom, completing: Option<usize>| {
            let strides = &d.strides[a.pred];
            let mut base = d.offset[a.pred];
            let mut step = 0;
            let start = terms.len();
            for (t, &stride) in a.args.iter().zip(strides) {
                match t {
                    CTerm::Var(v) => {
                        terms.push((*v, stride));
                        if completing == Some(*v) {
                            step += stride;
                        }
                    }
                    CTerm::Const(k) => base += *k as usize * stride,
                }
            }
            let placed = Placed {
                base,
                terms: (start, terms.len()),
            };
            (placed, step)
        };
        self.lits.clear();
        self.ends.clear();
        self.steps.clear();
        for (depth, at_depth) in c.ev.iter().enumerate() {
            // the literals of depth k are completed by the k-th variable bound
            let completing = depth.checked_sub(1).map(|k| c.order[k]);
            for (a, pos) in at_depth {
                let (placed, step) = place(a, completing);
                self.lits.push((placed, *pos));
                self.steps.push(step);
            }
            self.ends.push(self.lits.len());
        }
        (self.q, self.q_step) = place(&c.q, c.order.last().copied());
        self.starts.resize(self.lits.len(), 0);
        self.sizes.clear();
        (self.sizes).extend(
            c.order
                .iter()
                .map(|&v| d.consts[c.var_types[v]].len() as u32),
        );
    }

    fn index(&self, a: Placed, bind: &[u32]) -> usize {
        let terms = &self.terms[a.terms.0..a.terms.1];
        a.base
            + terms
                .iter()
                .map(|&(v, s)| bind[v] as usize * s)
                .sum::<usize>()
    }
}

/// Binds a fast clause's variables depth-first in `c.order`, pruning a binding under which
/// an evidence literal is true (it satisfies every grounding below), and calls `sink` with
/// the query atom and binding of every live grounding.
/// Generic in `sink`, which a structure search calls at millions of groundings.
fn walk<F: FnMut(usize, &[u32]) + ?Sized>(
    c: &FastClause,
    d: &Dense<'_>,
    bind: &mut [u32],
    sink: &mut F,
) {
    thread_local! {
        static PLAN: std::cell::RefCell<Plan> = std::cell::RefCell::default();
    }
    PLAN.with(|plan| match plan.try_borrow_mut() {
        Ok(mut plan) => {
            plan.fill(c, d);
            walk_from_top(c, &mut plan, d, bind, sink);
        }
        // a sink that walks again gets a plan of its own
        Err(_) => {
            let mut own = Plan::default();
            own.fill(c, d);
            walk_from_top(c, &mut own, d, bind, sink);
        }
    });
}

/// Whether an evidence literal is true (an unknown atom reads as false here: evidence
/// literals name closed atoms), which satisfies every grounding below it.
fn satisfied(d: &Dense<'_>, atom: usize, pos: bool) -> bool {
    (d.val[atom] == Truth::True) == pos
}

/// The walk before any variable is bound: the literals without variables first.
fn walk_from_top<F: FnMut(usize, &[u32]) + ?Sized>(
    c: &FastClause,
    plan: &mut Plan,
    d: &Dense<'_>,
    bind: &mut [u32],
    sink: &mut F,
) {
    let ground = &plan.lits[..plan.ends[0]];
    if ground
        .iter()
        .any(|&(a, pos)| satisfied(d, plan.index(a, bind), pos))
    {
        return;
    }
    if c.order.is_empty() {
        sink(plan.index(plan.q, bind), bind);
    } else {
        let mut starts = std::mem::take(&mut plan.starts);
        walk_planned(c, plan, &mut starts, d, 0, bind, sink);
        plan.starts = starts;
    }
}

/// Binds the variable at `depth` to each of its constants in turn, skipping those under
/// which a literal it completes is true, and goes deeper or, at the last, reaches a live
/// grounding. The atoms it completes move by a fixed step per constant, so each is found
/// once per loop (in its place of `starts`) and stepped.
fn walk_planned<F: FnMut(usize, &[u32]) + ?Sized>(
    c: &FastClause,
    plan: &Plan,
    starts: &mut [usize],
    d: &Dense<'_>,
    depth: usize,
    bind: &mut [u32],
    sink: &mut F,
) {
    let v = c.order[depth];
    bind[v] = 0;
    let completed = plan.ends[depth]..plan.ends[depth + 1];
    for k in completed.clone() {
        starts[k] = plan.index(plan.lits[k].0, bind);
    }
    let last = depth + 1 == c.order.len();
    let q = if last { plan.index(plan.q, bind) } else { 0 };
    'constants: for i in 0..plan.sizes[depth] as usize {
        for k in completed.clone() {
            if satisfied(d, starts[k] + i * plan.steps[k], plan.lits[k].1) {
                continue 'constants;
            }
        }
        bind[v] = i as u32;
        if last {
            sink(q + i * plan.q_step, bind);
        } else {
            walk_planned(c, plan, starts, d, depth + 1, bind, sink);
        }
    }
}

/// Clause `c` of formula `fi` (`f`), which has exactly one query literal, with its loop
/// order: variables of evidence literals first (so pruning happens early), most
/// constrained first, then the query literal's remaining variables.
fn fast_clause(fi: usize, f: &CFormula, c: &[CLit], open: &[bool]) -> FastClause {
    let ql = c.iter().find(|l| open[l.atom.pred]).expect("one");
    let vars_of = |a: &CAtom| -> Vec<usize> {
        (a.args.iter())
            .filter_map(|t| {
                if let CTerm::Var(v) = t {
                    Some(*v)
                } else {
                    None
                }
            })
            .collect()
    };
    let mut order: Vec<usize> = Vec::new();
    for l in c.iter().filter(|l| !open[l.atom.pred]) {
        for v in vars_of(&l.atom) {
            if !order.contains(&v) {
                order.push(v);
            }
        }
    }
    for v in vars_of(&ql.atom) {
        if !order.contains(&v) {
            order.push(v);
        }
    }
    let mut ev = vec![Vec::new(); order.len() + 1];
    for l in c.iter().filter(|l| !open[l.atom.pred]) {
        let depth = vars_of(&l.atom)
            .iter()
            .map(|v| order.iter().position(|x| x == v).expect("ordered") + 1)
            .max()
            .unwrap_or(0);
        ev[depth].push((l.atom.clone(), l.pos));
    }
    FastClause {
        formula: fi,
        weight: f.weight,
        var_types: f.var_types.clone(),
        order,
        ev,
        q: ql.atom.clone(),
        qpos: ql.pos,
    }
}

/// The fast clauses, or None when some formula does not factorise.
pub(crate) fn fast_clauses(cf: &[CFormula], open: &[bool]) -> Option<Vec<FastClause>> {
    let mut out = Vec::new();
    for (fi, f) in cf.iter().enumerate() {
        let cnf = f.cnf.as_ref()?;
        let mentions: Vec<usize> = cnf
            .iter()
            .map(|c| c.iter().filter(|l| open[l.atom.pred]).count())
            .collect();
        if mentions.iter().all(|&m| m == 0) {
            continue; // constant given the evidence
        }
        if f.weight.is_some() && cnf.len() != 1 {
            return None;
        }
        for (c, &m) in cnf.iter().zip(&mentions) {
            if m == 0 {
                continue;
            }
            if m != 1 {
                return None;
            }
            out.push(fast_clause(fi, f, c, open));
        }
    }
    Some(out)
}
