//! Grounding: formulas compiled once against the declarations (`compile`) are grounded
//! against a `Dense` database with evidence simplification. A ground formula that
//! evidence makes true or false is a constant factor and is dropped; what remains mentions
//! only unknown (query) atoms. This holds for hard formulas too (as in Alchemy, whose hard
//! formulas are large finite weights): evidence that falsifies a hard grounding outright
//! is not an error, while hard formulas that leave the unknown atoms no possible world are
//! (`MlnError::Inconsistent`). Quantifier-free formulas whose clausal form is one clause
//! are grounded by nested loops that prune as soon as an evidence literal is true, which
//! is what makes sorter-sized learning fast. The network these residuals form is
//! `network`'s.

use super::compile::{CAtom, CExpr, CFormula, CLit, CTerm};
use super::dense::{Dense, Truth};
use rustc_hash::FxHashSet;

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
                    for mut p in parts {
                        if p.len() == 1 {
                            let c = p.pop().expect("one clause");
                            acc.iter_mut().for_each(|a| a.extend_from_slice(&c));
                            continue;
                        }
                        let mut next = Vec::new();
                        for a in &acc {
                            for c in &p {
                                next.push([&a[..], &c[..]].concat());
                            }
                        }
                        acc = next;
                    }
                    acc.into_iter().filter_map(merged_clause).collect()
                }
            }
        }
    }
}

/// Ground clause `c` with each repeated literal kept once (the first), or None when it
/// holds an atom in both signs (a tautology); linear in its length.
fn merged_clause(c: Vec<(u32, bool)>) -> Option<Vec<(u32, bool)>> {
    let mut seen: FxHashSet<(u32, bool)> = FxHashSet::default();
    let mut out = Vec::with_capacity(c.len());
    for l in c {
        if seen.insert(l) {
            out.push(l);
        }
    }
    if out.iter().any(|&(a, p)| seen.contains(&(a, !p))) {
        return None;
    }
    Some(out)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The clausal form of a ground disjunction keeps each literal once, in the order
    /// first met, drops tautologies, and takes linear time over 200,000 copies.
    #[test]
    fn ground_clauses_merge_repeated_literals() {
        let a = |i| GExpr::Atom(i);
        let or = GExpr::Or(vec![a(1), GExpr::Not(Box::new(a(2))), a(1), a(3)]);
        assert_eq!(or.cnf(false), vec![vec![(1, true), (2, false), (3, true)]]);
        let and = GExpr::And(vec![a(1), a(2)]);
        let mixed = GExpr::Or(vec![and, a(1), a(1)]);
        assert_eq!(
            mixed.cnf(false),
            vec![vec![(1, true)], vec![(2, true), (1, true)]]
        );
        let taut = GExpr::Or(vec![a(1), GExpr::Not(Box::new(a(1)))]);
        assert!(taut.cnf(false).is_empty());
        let start = std::time::Instant::now();
        let copies = GExpr::Or(vec![a(0); 200_000]);
        assert_eq!(copies.cnf(false), vec![vec![(0, true)]]);
        assert!(
            start.elapsed().as_secs_f64() < 10.0,
            "{:?}",
            start.elapsed()
        );
    }
}
