//! Grounding: formulas are compiled once against the declarations (variables numbered and
//! typed, constants resolved to indices), then grounded against a `Dense` database with
//! evidence simplification. A ground formula that evidence makes true or false is a
//! constant factor and is dropped; what remains mentions only unknown (query) atoms. This
//! holds for hard formulas too (as in Alchemy, whose hard formulas are large finite
//! weights): evidence that falsifies a hard grounding outright is not an error, while hard
//! formulas that leave the unknown atoms no possible world are (`MlnError::Inconsistent`).
//! A listed true atom of a functional block makes the rest of its block false evidence.
//! Quantifier-free formulas whose clausal form is one clause are grounded by nested loops
//! that prune as soon as an evidence literal is true, which is what makes sorter-sized
//! learning fast.

use super::database::Database;
use super::dense::{Dense, Mode, Truth};
use super::error::MlnError;
use super::model::{Formula, GroundAtom, Mln, Term};

#[derive(Debug, Clone, PartialEq)]
pub(crate) enum CTerm {
    Var(usize),
    Const(u32),
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CAtom {
    pub pred: usize,
    pub args: Vec<CTerm>,
}

/// A formula compiled against the declarations: `model::Formula`'s variants again, on
/// purpose (the duplicates tool pairs the two), with predicates, constants and variables
/// as indices, so that grounding compares numbers, not names.
#[derive(Debug, Clone)]
pub(crate) enum CExpr {
    Atom(CAtom),
    Not(Box<CExpr>),
    And(Vec<CExpr>),
    Or(Vec<CExpr>),
    Implies(Box<CExpr>, Box<CExpr>),
    Equiv(Box<CExpr>, Box<CExpr>),
    Exists(Vec<usize>, Box<CExpr>),
    Forall(Vec<usize>, Box<CExpr>),
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CLit {
    pub atom: CAtom,
    pub pos: bool,
}

/// A formula compiled against the declarations.
#[derive(Debug, Clone)]
pub(crate) struct CFormula {
    pub weight: Option<f64>,
    /// Type index of every variable (free and bound).
    pub var_types: Vec<usize>,
    /// The free (implicitly universal) variables.
    pub free: Vec<usize>,
    pub expr: CExpr,
    /// Clausal form when the formula is quantifier-free (empty = tautology).
    pub cnf: Option<Vec<Vec<CLit>>>,
}

impl CFormula {
    /// The single clause of the formula, when its clausal form is exactly one clause.
    pub fn single_clause(&self) -> Option<&[CLit]> {
        match &self.cnf {
            Some(c) if c.len() == 1 => Some(&c[0]),
            _ => None,
        }
    }
}

/// Every formula of the MLN compiled (`compile_one`), in file order.
pub(crate) fn compile(mln: &Mln) -> Result<Vec<CFormula>, MlnError> {
    mln.formulas
        .iter()
        .map(|wf| compile_one(mln, &wf.formula, wf.weight))
        .collect()
}

/// One formula compiled for grounding: variables numbered and typed (each from its first
/// argument position), free variables listed, and its CNF when it is quantifier-free and
/// at most 256 clauses (so that the grounder can take the clause path).
pub(crate) fn compile_one(
    mln: &Mln,
    f: &Formula,
    weight: Option<f64>,
) -> Result<CFormula, MlnError> {
    let mut c = Compiler {
        mln,
        vars: Vec::new(),
        scope: Vec::new(),
        free: Vec::new(),
    };
    let expr = c.expr(f)?;
    let Compiler { vars, free, .. } = c;
    let var_types = vars
        .iter()
        .map(|(n, t)| {
            t.ok_or_else(|| MlnError::usage(format!("variable '{n}' is quantified but never used")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let cnf = to_cnf(&expr);
    Ok(CFormula {
        weight,
        var_types,
        free,
        expr,
        cnf,
    })
}

/// What compiling one formula has met so far: every variable (named, typed from the
/// first argument position it fills), the quantified ones in scope, the free ones.
struct Compiler<'m> {
    mln: &'m Mln,
    /// Each variable's name and type, by its number.
    vars: Vec<(String, Option<usize>)>,
    /// The quantified variables in scope, innermost last.
    scope: Vec<(String, usize)>,
    /// The free (implicitly universal) variables, in order of first use.
    free: Vec<usize>,
}

impl Compiler<'_> {
    /// Compiles a formula's body, numbering each variable at its first use (quantified
    /// ones per `scope`) and typing it from the predicate's declaration.
    fn expr(&mut self, f: &Formula) -> Result<CExpr, MlnError> {
        let mut each = |xs: &[Formula]| -> Result<Vec<CExpr>, MlnError> {
            xs.iter().map(|x| self.expr(x)).collect()
        };
        Ok(match f {
            Formula::Atom { pred, args } => CExpr::Atom(self.atom(pred, args)?),
            Formula::Not(a) => CExpr::Not(Box::new(self.expr(a)?)),
            Formula::And(xs) => CExpr::And(each(xs)?),
            Formula::Or(xs) => CExpr::Or(each(xs)?),
            Formula::Implies(a, b) => {
                CExpr::Implies(Box::new(self.expr(a)?), Box::new(self.expr(b)?))
            }
            Formula::Equiv(a, b) => CExpr::Equiv(Box::new(self.expr(a)?), Box::new(self.expr(b)?)),
            Formula::Exists(vs, b) | Formula::Forall(vs, b) => {
                let n = self.scope.len();
                let mut ids = Vec::new();
                for v in vs {
                    let id = self.vars.len();
                    self.vars.push((v.clone(), None));
                    self.scope.push((v.clone(), id));
                    ids.push(id);
                }
                let body = self.expr(b)?;
                self.scope.truncate(n);
                if matches!(f, Formula::Exists(..)) {
                    CExpr::Exists(ids, Box::new(body))
                } else {
                    CExpr::Forall(ids, Box::new(body))
                }
            }
        })
    }

    /// An atom against its predicate's declaration: arity, each argument's type.
    fn atom(&mut self, pred: &str, args: &[Term]) -> Result<CAtom, MlnError> {
        let mln = self.mln;
        let pi = mln
            .pred_index(pred)
            .ok_or_else(|| MlnError::usage(format!("undeclared predicate '{pred}'")))?;
        let decl = &mln.preds[pi];
        if decl.args.len() != args.len() {
            return Err(MlnError::usage(format!(
                "'{pred}' takes {} argument(s), found {}",
                decl.args.len(),
                args.len()
            )));
        }
        let mut cargs = Vec::new();
        for (t, tyname) in args.iter().zip(&decl.args) {
            let ty = mln
                .type_index(tyname)
                .ok_or_else(|| MlnError::usage(format!("undeclared type '{tyname}'")))?;
            cargs.push(match t {
                Term::Var(v) => CTerm::Var(self.var(v, ty)?),
                Term::Const(c) => {
                    let ix = (mln.types[ty].constants.iter())
                        .position(|x| x == c)
                        .ok_or_else(|| {
                            MlnError::usage(format!(
                                "constant '{c}' is not declared in type '{tyname}'"
                            ))
                        })?;
                    CTerm::Const(ix as u32)
                }
            });
        }
        Ok(CAtom {
            pred: pi,
            args: cargs,
        })
    }

    /// The number of variable `v` in an argument of type `ty`: the innermost quantified
    /// one of that name, else the free one, else a new free variable; an error when it
    /// already has another type.
    fn var(&mut self, v: &str, ty: usize) -> Result<usize, MlnError> {
        let bound = self.scope.iter().rev().find(|(n, _)| n == v).map(|x| x.1);
        let id = match bound.or_else(|| self.free.iter().copied().find(|&id| self.vars[id].0 == v))
        {
            Some(id) => id,
            None => {
                let id = self.vars.len();
                self.vars.push((v.to_string(), Some(ty)));
                self.free.push(id);
                id
            }
        };
        match self.vars[id].1 {
            Some(t0) if t0 != ty => Err(MlnError::usage(format!(
                "variable '{v}' used with types '{}' and '{}'",
                self.mln.types[t0].name, self.mln.types[ty].name
            ))),
            _ => {
                self.vars[id].1 = Some(ty);
                Ok(id)
            }
        }
    }
}

/// Negation normal form literals: Some(clauses) for quantifier-free formulas, at most 256
/// clauses; tautologies and repeated literals and clauses left out.
fn to_cnf(e: &CExpr) -> Option<Vec<Vec<CLit>>> {
    let mut out: Vec<Vec<CLit>> = Vec::new();
    for c in cnf(e, false)? {
        let mut d: Vec<CLit> = Vec::new();
        let mut taut = false;
        for l in c {
            if d.iter().any(|x| x.atom == l.atom && x.pos != l.pos) {
                taut = true;
                break;
            }
            if !d.contains(&l) {
                d.push(l);
            }
        }
        if !taut && !out.contains(&d) {
            out.push(d);
        }
    }
    Some(out)
}

/// The clauses of `e` (of `!e` when `neg`) by pushing negations in and distributing Or
/// over And; None under a quantifier or past 256 clauses.
fn cnf(e: &CExpr, neg: bool) -> Option<Vec<Vec<CLit>>> {
    let and = |xs: Vec<Vec<Vec<CLit>>>| Some(xs.into_iter().flatten().collect());
    match e {
        CExpr::Atom(a) => Some(vec![vec![CLit {
            atom: a.clone(),
            pos: !neg,
        }]]),
        CExpr::Not(a) => cnf(a, !neg),
        CExpr::And(xs) | CExpr::Or(xs) => {
            let parts = xs.iter().map(|x| cnf(x, neg)).collect::<Option<Vec<_>>>()?;
            if matches!(e, CExpr::And(_)) != neg {
                and(parts)
            } else {
                distribute(parts)
            }
        }
        CExpr::Implies(a, b) => {
            let na = cnf(a, !neg)?;
            let pb = cnf(b, neg)?;
            if neg {
                // !(a => b) = a ^ !b
                and(vec![na, pb])
            } else {
                distribute(vec![na, pb])
            }
        }
        CExpr::Equiv(a, b) => {
            // a <=> b = (!a v b) ^ (a v !b);  !(a <=> b) = (a v b) ^ (!a v !b)
            let (pa, na, pb, nb) = (cnf(a, false)?, cnf(a, true)?, cnf(b, false)?, cnf(b, true)?);
            if neg {
                and(vec![distribute(vec![pa, pb])?, distribute(vec![na, nb])?])
            } else {
                and(vec![distribute(vec![na, pb])?, distribute(vec![pa, nb])?])
            }
        }
        CExpr::Exists(..) | CExpr::Forall(..) => None,
    }
}

/// The Or of CNFs `xs` as one CNF: a clause per choice of one clause from each; None past
/// 256 clauses.
fn distribute(xs: Vec<Vec<Vec<CLit>>>) -> Option<Vec<Vec<CLit>>> {
    let mut acc: Vec<Vec<CLit>> = vec![vec![]];
    for x in xs {
        let mut next = Vec::new();
        for a in &acc {
            for c in &x {
                let mut m = a.clone();
                m.extend(c.iter().cloned());
                next.push(m);
            }
        }
        if next.len() > 256 {
            return None;
        }
        acc = next;
    }
    Some(acc)
}

/// A ground formula over unknown atoms (indices into the query-atom list).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum GExpr {
    True,
    False,
    Atom(u32),
    Not(Box<GExpr>),
    And(Vec<GExpr>),
    Or(Vec<GExpr>),
    /// A disjunction of literals (atom, positive).
    Clause(Vec<(u32, bool)>),
}

impl GExpr {
    /// The ground formula's truth in the world `truth` (indexed by query atom).
    pub fn eval(&self, truth: &[bool]) -> bool {
        match self {
            GExpr::True => true,
            GExpr::False => false,
            GExpr::Atom(a) => truth[*a as usize],
            GExpr::Not(x) => !x.eval(truth),
            GExpr::And(xs) => xs.iter().all(|x| x.eval(truth)),
            GExpr::Or(xs) => xs.iter().any(|x| x.eval(truth)),
            GExpr::Clause(ls) => ls.iter().any(|&(a, p)| truth[a as usize] == p),
        }
    }
    /// Appends the query atoms the formula mentions (with repeats).
    pub fn atoms(&self, out: &mut Vec<u32>) {
        match self {
            GExpr::True | GExpr::False => {}
            GExpr::Atom(a) => out.push(*a),
            GExpr::Not(x) => x.atoms(out),
            GExpr::And(xs) | GExpr::Or(xs) => xs.iter().for_each(|x| x.atoms(out)),
            GExpr::Clause(ls) => out.extend(ls.iter().map(|l| l.0)),
        }
    }
    /// Negation, folding constants and double negations.
    fn not(self) -> GExpr {
        match self {
            GExpr::True => GExpr::False,
            GExpr::False => GExpr::True,
            GExpr::Not(x) => *x,
            x => GExpr::Not(Box::new(x)),
        }
    }
    /// A conjunction (`and`) or disjunction of `xs`, simplified: an absorbing constant
    /// decides it, unit constants drop out, one part stands alone.
    fn nary(and: bool, xs: Vec<GExpr>) -> GExpr {
        let (absorb, unit) = if and {
            (GExpr::False, GExpr::True)
        } else {
            (GExpr::True, GExpr::False)
        };
        let mut out = Vec::new();
        for x in xs {
            if x == absorb {
                return absorb;
            }
            if x != unit {
                out.push(x);
            }
        }
        match out.len() {
            0 => unit,
            1 => out.pop().expect("one"),
            _ if and => GExpr::And(out),
            _ => GExpr::Or(out),
        }
    }
    /// Clausal form of a ground formula (used by MC-SAT for hard constraints).
    pub fn cnf(&self, neg: bool) -> Vec<Vec<(u32, bool)>> {
        match self {
            GExpr::True => {
                if neg {
                    vec![vec![]]
                } else {
                    vec![]
                }
            }
            GExpr::False => {
                if neg {
                    vec![]
                } else {
                    vec![vec![]]
                }
            }
            GExpr::Atom(a) => vec![vec![(*a, !neg)]],
            GExpr::Not(x) => x.cnf(!neg),
            GExpr::Clause(ls) => {
                if neg {
                    ls.iter().map(|&(a, p)| vec![(a, !p)]).collect()
                } else {
                    vec![ls.clone()]
                }
            }
            GExpr::And(xs) | GExpr::Or(xs) => {
                let parts: Vec<_> = xs.iter().map(|x| x.cnf(neg)).collect();
                if matches!(self, GExpr::And(_)) != neg {
                    parts.into_iter().flatten().collect()
                } else {
                    let mut acc: Vec<Vec<(u32, bool)>> = vec![vec![]];
                    for p in parts {
                        let mut next = Vec::new();
                        for a in &acc {
                            for c in &p {
                                let mut m = a.clone();
                                for l in c {
                                    if !m.contains(l) {
                                        m.push(*l);
                                    }
                                }
                                next.push(m);
                            }
                        }
                        acc = next;
                    }
                    acc.retain(|c| !c.iter().any(|&(a, p)| c.contains(&(a, !p))));
                    acc
                }
            }
        }
    }
}

/// Steps `idx` to the next combination in odometer order (the last position fastest,
/// position k counting 0..size(k)), telling `moved(k, value)` each position it changes;
/// false after the last combination, with every position back at 0. Every grounding loop
/// walks its domains this way.
pub(crate) fn next_combination(
    idx: &mut [usize],
    size: impl Fn(usize) -> usize,
    mut moved: impl FnMut(usize, usize),
) -> bool {
    for k in (0..idx.len()).rev() {
        idx[k] += 1;
        if idx[k] < size(k) {
            moved(k, idx[k]);
            return true;
        }
        idx[k] = 0;
        moved(k, 0);
    }
    false
}

/// The dense index of atom `a` with its variables bound by `bind` (constants as their
/// indices): the predicate's offset plus each argument times its stride.
#[inline]
pub(crate) fn atom_index(d: &Dense<'_>, a: &CAtom, bind: &[u32]) -> usize {
    let st = &d.strides[a.pred];
    let mut ix = d.offset[a.pred];
    for (k, t) in a.args.iter().enumerate() {
        let i = match t {
            CTerm::Var(v) => bind[*v],
            CTerm::Const(c) => *c,
        };
        ix += i as usize * st[k];
    }
    ix
}

/// Grounds one compiled formula, calling `out` with every residual that is not constant.
/// `qmap` maps dense atoms to query-atom indices (u32::MAX for non-query atoms, which must
/// then be known).
pub(crate) fn ground_formula(
    f: &CFormula,
    d: &Dense<'_>,
    qmap: &[u32],
    out: &mut dyn FnMut(GExpr),
) {
    let mut bind = vec![0u32; f.var_types.len()];
    let sizes: Vec<usize> = f.var_types.iter().map(|&t| d.consts[t].len()).collect();
    if f.free.iter().any(|&v| sizes[v] == 0) {
        return;
    }
    if let Some(clause) = f.single_clause() {
        // order literals by the position of their last free variable
        let pos_of = |v: usize| f.free.iter().position(|&x| x == v).unwrap_or(0);
        let level: Vec<usize> = clause
            .iter()
            .map(|l| {
                l.atom
                    .args
                    .iter()
                    .filter_map(|t| {
                        if let CTerm::Var(v) = t {
                            Some(pos_of(*v) + 1)
                        } else {
                            None
                        }
                    })
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        // a literal of a constant-only atom true by evidence satisfies every grounding
        for (l, &lv) in clause.iter().zip(&level) {
            if lv == 0 && d.val[atom_index(d, &l.atom, &bind)].satisfies(l.pos) {
                return;
            }
        }
        let mut lits = Vec::new();
        clause_rec(
            clause, &level, f, &sizes, d, qmap, 0, &mut bind, &mut lits, out,
        );
        return;
    }
    let n = f.free.len();
    let mut idx = vec![0usize; n];
    loop {
        for (k, &v) in f.free.iter().enumerate() {
            bind[v] = idx[k] as u32;
        }
        let g = ground_expr(&f.expr, d, qmap, &mut bind, &sizes);
        if g != GExpr::True && g != GExpr::False {
            out(g);
        }
        if !next_combination(&mut idx, |k| sizes[f.free[k]], |_, _| {}) {
            return;
        }
    }
}

/// Grounds a clause by binding its free variables depth-first (`level[i]`: the depth at
/// which literal i is fully bound), pruning a binding as soon as a bound literal is true
/// in the evidence; each surviving grounding is the clause over its unknown atoms (none
/// when the evidence falsifies it, skipped when a tautology).
#[allow(clippy::too_many_arguments)]
fn clause_rec(
    clause: &[CLit],
    level: &[usize],
    f: &CFormula,
    sizes: &[usize],
    d: &Dense<'_>,
    qmap: &[u32],
    depth: usize,
    bind: &mut [u32],
    lits: &mut Vec<(u32, bool)>,
    out: &mut dyn FnMut(GExpr),
) {
    if depth == f.free.len() {
        lits.clear();
        for l in clause {
            let a = atom_index(d, &l.atom, bind);
            match d.val[a] {
                Truth::Unknown => {
                    let q = (qmap[a], l.pos);
                    if lits.iter().any(|x| x.0 == q.0 && x.1 != q.1) {
                        return; // tautology
                    }
                    if !lits.contains(&q) {
                        lits.push(q);
                    }
                }
                v => {
                    if v.satisfies(l.pos) {
                        return;
                    }
                }
            }
        }
        if !lits.is_empty() {
            out(GExpr::Clause(lits.clone()));
        }
        return;
    }
    let v = f.free[depth];
    'outer: for i in 0..sizes[v] as u32 {
        bind[v] = i;
        for (l, &lv) in clause.iter().zip(level) {
            if lv == depth + 1 && d.val[atom_index(d, &l.atom, bind)].satisfies(l.pos) {
                continue 'outer;
            }
        }
        clause_rec(clause, level, f, sizes, d, qmap, depth + 1, bind, lits, out);
    }
}

/// The ground residual of `e` under the binding: evidence atoms become constants, unknown
/// ones query atoms, quantifiers expand over their domains (short-circuiting).
fn ground_expr(e: &CExpr, d: &Dense<'_>, qmap: &[u32], bind: &mut [u32], sizes: &[usize]) -> GExpr {
    match e {
        CExpr::Atom(a) => {
            let ix = atom_index(d, a, bind);
            match d.val[ix] {
                Truth::False => GExpr::False,
                Truth::True => GExpr::True,
                Truth::Unknown => GExpr::Atom(qmap[ix]),
            }
        }
        CExpr::Not(x) => ground_expr(x, d, qmap, bind, sizes).not(),
        CExpr::And(xs) | CExpr::Or(xs) => {
            let and = matches!(e, CExpr::And(_));
            let mut parts = Vec::with_capacity(xs.len());
            for x in xs {
                let g = ground_expr(x, d, qmap, bind, sizes);
                if (and && g == GExpr::False) || (!and && g == GExpr::True) {
                    return g;
                }
                parts.push(g);
            }
            GExpr::nary(and, parts)
        }
        CExpr::Implies(a, b) => {
            let ga = ground_expr(a, d, qmap, bind, sizes).not();
            if ga == GExpr::True {
                return GExpr::True;
            }
            GExpr::nary(false, vec![ga, ground_expr(b, d, qmap, bind, sizes)])
        }
        CExpr::Equiv(a, b) => {
            let ga = ground_expr(a, d, qmap, bind, sizes);
            let gb = ground_expr(b, d, qmap, bind, sizes);
            match (&ga, &gb) {
                (GExpr::True, _) => gb,
                (GExpr::False, _) => gb.not(),
                (_, GExpr::True) => ga,
                (_, GExpr::False) => ga.not(),
                _ => GExpr::nary(
                    false,
                    vec![
                        GExpr::nary(true, vec![ga.clone(), gb.clone()]),
                        GExpr::nary(true, vec![ga.not(), gb.not()]),
                    ],
                ),
            }
        }
        CExpr::Exists(vs, body) | CExpr::Forall(vs, body) => {
            let and = matches!(e, CExpr::Forall(..));
            let n = vs.len();
            if vs.iter().any(|&v| sizes[v] == 0) {
                return if and { GExpr::True } else { GExpr::False };
            }
            let mut idx = vec![0usize; n];
            let mut parts = Vec::new();
            loop {
                for (k, &v) in vs.iter().enumerate() {
                    bind[v] = idx[k] as u32;
                }
                let g = ground_expr(body, d, qmap, bind, sizes);
                if (and && g == GExpr::False) || (!and && g == GExpr::True) {
                    return g;
                }
                parts.push(g);
                if !next_combination(&mut idx, |k| sizes[vs[k]], |_, _| {}) {
                    return GExpr::nary(and, parts);
                }
            }
        }
    }
}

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
/// formulas over `db`'s domains. The count is the product of each formula's variable
/// domains (an upper bound: the evidence drops some); it takes the domains and no more.
pub(crate) fn check_grounding(mln: &Mln, db: &Database, limit: u64) -> Result<(), MlnError> {
    let dense = Dense::build(mln, db, &vec![false; mln.preds.len()], Mode::Infer)?;
    let (mut clauses, mut bytes) = (0f64, 0f64);
    for f in compile(mln)? {
        let n: f64 = f
            .var_types
            .iter()
            .map(|&t| dense.consts[t].len() as f64)
            .product();
        let each = std::mem::size_of::<GroundFormula>() + atoms_in(&f.expr) * GROUND_ATOM_BYTES;
        clauses += n;
        bytes += n * each as f64;
    }
    if clauses > limit as f64 {
        return Err(MlnError::TooManyGroundClauses {
            clauses,
            bytes,
            limit,
        });
    }
    Ok(())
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
