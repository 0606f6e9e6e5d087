//! Compiling formulas for grounding: each formula of the MLN against the declarations,
//! with variables numbered and typed, constants resolved to indices, and its clausal form
//! when it is quantifier-free and small, so that grounding compares numbers, not names.

use super::error::MlnError;
use super::model::{Formula, Mln, Term};
use rustc_hash::{FxHashMap, FxHashSet};

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) enum CTerm {
    Var(usize),
    Const(u32),
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct CAtom {
    pub pred: usize,
    pub args: Vec<CTerm>,
}

/// A formula compiled against the declarations: `model::Formula`'s variants again, with
/// predicates, constants and variables as indices, so that grounding compares numbers,
/// not names.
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

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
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
/// clauses; tautologies and repeated literals and clauses left out (each literal and
/// clause looked up by hash, so that a disjunction of many copies takes linear time).
fn to_cnf(e: &CExpr) -> Option<Vec<Vec<CLit>>> {
    let mut out: Vec<Vec<CLit>> = Vec::new();
    let mut clauses: FxHashSet<Vec<CLit>> = FxHashSet::default();
    for c in cnf(e, false)? {
        if let Some(d) = merged_clause(c)
            && clauses.insert(d.clone())
        {
            out.push(d);
        }
    }
    Some(out)
}

/// Clause `c` with each repeated literal kept once (the first), or None when it holds an
/// atom in both signs (a tautology).
fn merged_clause(c: Vec<CLit>) -> Option<Vec<CLit>> {
    let mut sign: FxHashMap<&CAtom, bool> = FxHashMap::default();
    let mut first = Vec::with_capacity(c.len());
    for l in &c {
        match sign.insert(&l.atom, l.pos) {
            Some(pos) if pos != l.pos => return None,
            seen => first.push(seen.is_none()),
        }
    }
    Some(
        (c.into_iter().zip(first))
            .filter_map(|(l, f)| f.then_some(l))
            .collect(),
    )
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
/// 256 clauses. A part of one clause extends every clause in place, so that a long
/// disjunction of literals is built in linear time (a part of several clauses at least
/// doubles the count, which can happen at most 8 times).
fn distribute(xs: Vec<Vec<Vec<CLit>>>) -> Option<Vec<Vec<CLit>>> {
    let mut acc: Vec<Vec<CLit>> = vec![vec![]];
    for mut x in xs {
        if x.len() == 1 {
            let c = x.pop().expect("one clause");
            if let Some((last, rest)) = acc.split_last_mut() {
                for a in rest {
                    a.extend(c.iter().cloned());
                }
                last.extend(c);
            }
            continue;
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn clauses(mln: &str, formula: &str) -> Option<Vec<Vec<(usize, bool)>>> {
        let m = Mln::parse(&format!("{mln}\n1 {formula}\n"), "m.mln").unwrap();
        let cnf = compile(&m).unwrap().pop().unwrap().cnf?;
        Some(
            cnf.iter()
                .map(|c| c.iter().map(|l| (l.atom.pred, l.pos)).collect())
                .collect(),
        )
    }

    /// Repeated literals are kept once, in the order first met; an atom in both signs
    /// makes the clause a tautology, which is left out.
    #[test]
    fn repeated_literals_are_merged_and_tautologies_dropped() {
        let decls = "t = {A}\nP(t)\nQ(t)";
        let c = clauses(decls, "P(x) v Q(x) v P(x) v !Q(y) v Q(x)");
        assert_eq!(c, Some(vec![vec![(0, true), (1, true), (1, false)]]));
        assert_eq!(clauses(decls, "P(x) v Q(x) v !P(x)"), Some(vec![]));
        let c = clauses(decls, "(P(x) ^ Q(x)) v P(x) v P(x)");
        assert_eq!(c, Some(vec![vec![(0, true)], vec![(1, true), (0, true)]]));
    }

    /// A disjunction of 200,000 copies of one atom is one clause of one literal, found in
    /// linear time (comparing each literal with those before took minutes).
    #[test]
    fn a_long_disjunction_of_copies_compiles_in_linear_time() {
        let body = vec!["P(x)"; 200_000].join(" v ");
        let start = std::time::Instant::now();
        let c = clauses("t = {A}\nP(t)", &body);
        assert_eq!(c, Some(vec![vec![(0, true)]]));
        assert!(
            start.elapsed().as_secs_f64() < 10.0,
            "{:?}",
            start.elapsed()
        );
    }
}
