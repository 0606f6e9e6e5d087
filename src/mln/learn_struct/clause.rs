//! The clauses a structure search builds: literals over numbered, typed variables, the
//! canonical key that identifies a clause up to renaming, and the clause as the grounder
//! and the MLN take it.

use crate::mln::compile::{CAtom, CExpr, CFormula, CLit, CTerm};
use crate::mln::model::{Formula, Mln, Term};
use smallvec::SmallVec;

/// A literal of a candidate clause: a predicate over the clause's variables, and its sign.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(super) struct Lit {
    pub(super) pred: usize,
    /// Its variables, inline up to two (a search clones and compares hundreds of
    /// thousands of literals, and a vector each was most of its allocations).
    pub(super) args: SmallVec<[usize; 2]>,
    pub(super) pos: bool,
}

/// A clause of the search: the Or of its literals, with the type of each variable.
#[derive(Debug, Clone)]
pub(super) struct Clause {
    pub(super) lits: Vec<Lit>,
    pub(super) var_types: Vec<usize>,
}

impl Clause {
    /// A canonical key: literals sorted, variables renamed by first occurrence (repeated
    /// until stable, which identifies the usual renamings).
    pub(super) fn key(&self, open: &[bool]) -> Vec<Lit> {
        let mut lits = self.lits.clone();
        // flipping the query literal only negates the feature (same model): ignore its sign
        for l in &mut lits {
            if open[l.pred] {
                l.pos = true;
            }
        }
        for _ in 0..3 {
            lits.sort();
            let mut map: Vec<Option<usize>> = vec![None; self.var_types.len()];
            let mut next = 0;
            for l in &mut lits {
                for a in &mut l.args {
                    let m = *map[*a].get_or_insert_with(|| {
                        next += 1;
                        next - 1
                    });
                    *a = m;
                }
            }
        }
        lits.sort();
        lits
    }

    /// The clause compiled as the grounder takes it (one Or of literals, typed variables).
    pub(super) fn to_cformula(&self) -> CFormula {
        let lits: Vec<CExpr> = self
            .lits
            .iter()
            .map(|l| {
                let a = CExpr::Atom(CAtom {
                    pred: l.pred,
                    args: l.args.iter().map(|&v| CTerm::Var(v)).collect(),
                });
                if l.pos { a } else { CExpr::Not(Box::new(a)) }
            })
            .collect();
        let expr = CExpr::Or(lits);
        let cnf = Some(vec![
            self.lits
                .iter()
                .map(|l| CLit {
                    atom: CAtom {
                        pred: l.pred,
                        args: l.args.iter().map(|&v| CTerm::Var(v)).collect(),
                    },
                    pos: l.pos,
                })
                .collect(),
        ]);
        let mut free: Vec<usize> = Vec::new();
        for l in &self.lits {
            for &a in &l.args {
                if !free.contains(&a) {
                    free.push(a);
                }
            }
        }
        CFormula {
            weight: Some(0.0),
            var_types: self.var_types.clone(),
            free,
            expr,
            cnf,
        }
    }

    /// The clause as a formula of the MLN, its variables named a, b, c, ... in order.
    pub(super) fn to_formula(&self, mln: &Mln) -> Formula {
        const NAMES: [&str; 12] = ["a", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k", "l"];
        let name = |v: usize| {
            if v < NAMES.len() {
                NAMES[v].to_string()
            } else {
                format!("x{v}")
            }
        };
        let parts: Vec<Formula> = self
            .lits
            .iter()
            .map(|l| {
                let a = Formula::Atom {
                    pred: mln.preds[l.pred].name.clone(),
                    args: l.args.iter().map(|&v| Term::Var(name(v))).collect(),
                };
                if l.pos { a } else { Formula::Not(Box::new(a)) }
            })
            .collect();
        if parts.len() == 1 {
            parts.into_iter().next().expect("one")
        } else {
            Formula::Or(parts)
        }
    }
}

/// A given soft formula as a starting clause of the search: a clause over variables only
/// (no constants) with exactly one query literal, its variables renumbered in order.
pub(super) fn given_seed(f: &CFormula, open: &[bool]) -> Option<Clause> {
    let cl = f.single_clause()?;
    if cl.iter().filter(|l| open[l.atom.pred]).count() != 1 {
        return None;
    }
    let mut map: Vec<Option<usize>> = vec![None; f.var_types.len()];
    let mut var_types = Vec::new();
    let mut lits = Vec::new();
    for l in cl {
        let mut args = SmallVec::new();
        for t in &l.atom.args {
            match t {
                CTerm::Var(v) => {
                    let m = *map[*v].get_or_insert_with(|| {
                        var_types.push(f.var_types[*v]);
                        var_types.len() - 1
                    });
                    args.push(m);
                }
                CTerm::Const(_) => return None,
            }
        }
        lits.push(Lit {
            pred: l.atom.pred,
            args,
            pos: l.pos,
        });
    }
    Some(Clause { lits, var_types })
}
