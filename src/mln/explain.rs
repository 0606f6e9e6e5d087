//! Why a compiled query gives an atom the probability it does.
//!
//! On the fast path of `CompiledQuery` every formula that mentions a query predicate is a
//! clause with one query literal, so a query atom's Markov blanket is all evidence
//! (Richardson & Domingos 2006, section 4: P(X | MB(X)) is a logistic of the weighted
//! counts of the ground formulas X appears in). Its log-odds is then exactly
//! sum_i w_i (n_i(X true) - n_i(X false)), and each live ground clause adds +w (query
//! literal positive) or -w (negated) to it. Within a functional block the softmax makes
//! log P(x) / P(y) the difference of the two atoms' sums. Anything else (the evidence
//! fixes a query atom, a formula couples query atoms, a hard formula decides the atom) is
//! refused with an `ExplainError`, never approximated.

use super::compiled::{CompiledQuery, FastClause, fast_clauses, for_each_live_bound};
use super::database::Database;
use super::dense::{Dense, Mode};
use super::error::MlnError;
use super::ground::atom_index;
use super::model::GroundAtom;

/// Why an explanation cannot be exact. Every variant renders as one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExplainError {
    /// A formula is not a clause with one query literal: the query atoms are not
    /// independent given the evidence, so no sum of clause weights is their log-odds.
    #[error(
        "cannot explain: formula {formula} (`{text}`) does not factorise (expected clauses with one query literal)"
    )]
    NotFactorised { formula: usize, text: String },
    /// The evidence lists atoms of a query predicate; the query then enumerates.
    #[error("cannot explain: the evidence lists atoms of the query predicates")]
    QueryInEvidence,
    /// The atom is not of a query predicate, or names a constant the world does not have.
    #[error("cannot explain {0}: expected an atom of a query predicate over known constants")]
    UnknownAtom(String),
    /// A hard formula fixes the atom (probability 0 or 1): its log-odds is infinite.
    #[error("cannot explain {0}: a hard formula decides it")]
    Decided(String),
    /// A functional block's atom has no log-odds of its own in this sense: compare it
    /// with another value of its block (`explain_ratio`).
    #[error("cannot explain {0} alone: it is in a functional block; compare two of its values")]
    Functional(String),
    /// Two atoms that are not values of one functional block.
    #[error("cannot compare {0} with {1}: expected two values of one functional block")]
    NotOneBlock(String, String),
    /// The evidence itself is wrong for the model.
    #[error(transparent)]
    Mln(#[from] MlnError),
}

/// One ground clause's share of a log-odds (or log-ratio).
#[derive(Debug, Clone, PartialEq)]
pub struct Contribution {
    /// Index of the formula in `Mln::formulas`.
    pub formula: usize,
    /// The ground clause in Alchemy syntax with the constants substituted.
    pub clause: String,
    /// Its literals, (atom, positive), in the clause's order.
    pub literals: Vec<(GroundAtom, bool)>,
    /// Which literal is the query literal.
    pub query_literal: usize,
    pub weight: f64,
    /// What it adds: +weight or -weight (negated for the second atom of a ratio).
    pub value: f64,
}

/// The contributions and their sum, the quantity explained.
#[derive(Debug, Clone, PartialEq)]
pub struct Explanation {
    /// Log-odds of the atom, or log P(x)/P(y) for a ratio: the sum of the values.
    pub total: f64,
    pub contributions: Vec<Contribution>,
}

impl Explanation {
    fn of(contributions: Vec<Contribution>) -> Explanation {
        Explanation {
            total: contributions.iter().map(|c| c.value).sum(),
            contributions,
        }
    }
}

impl CompiledQuery {
    /// Log-odds of the non-functional query atom `atom` given `evidence`, as the sum of
    /// its live ground clauses' contributions (exact on the fast path; refused elsewhere).
    pub fn explain(
        &self,
        evidence: &Database,
        atom: &GroundAtom,
    ) -> Result<Explanation, ExplainError> {
        let (fast, d) = self.fast_dense(evidence)?;
        let (pred, ix) = self.dense_index(&d, atom)?;
        if self.mln.preds[pred].functional.is_some() {
            return Err(ExplainError::Functional(atom.to_string()));
        }
        Ok(Explanation::of(self.contributions(fast, &d, &[ix], ix)?))
    }

    /// log P(x) / P(y) for two values `x`, `y` of one functional block: the softmax's
    /// log-ratio is the difference of the two atoms' clause sums; y's contributions come
    /// negated. Refused when a hard clause touches any value of the block (conservative:
    /// one that only forbids a third value would leave the ratio finite).
    pub fn explain_ratio(
        &self,
        evidence: &Database,
        x: &GroundAtom,
        y: &GroundAtom,
    ) -> Result<Explanation, ExplainError> {
        let (fast, d) = self.fast_dense(evidence)?;
        let (px, ix) = self.dense_index(&d, x)?;
        let (py, iy) = self.dense_index(&d, y)?;
        let fa = self.mln.preds[px].functional;
        let one_block = px == py && fa.is_some_and(|f| same_but(&x.args, &y.args, f));
        let (Some(fa), true) = (fa, one_block) else {
            return Err(ExplainError::NotOneBlock(x.to_string(), y.to_string()));
        };
        let ty = self.mln.type_index(&self.mln.preds[px].args[fa]);
        let dom = ty.map_or(0, |t| d.consts[t].len());
        let block = block_of(&d, px, fa, dom, ix);
        let mut out = self.contributions(fast, &d, &block, ix)?;
        let negated = self.contributions(fast, &d, &block, iy)?;
        out.extend(negated.into_iter().map(|c| Contribution {
            value: -c.value,
            ..c
        }));
        Ok(Explanation::of(out))
    }

    /// The fast clauses and the evidence indexed densely, or why there are none.
    fn fast_dense<'a>(
        &'a self,
        evidence: &'a Database,
    ) -> Result<(&'a [FastClause], Dense<'a>), ExplainError> {
        let Some(fast) = &self.fast else {
            return Err(self.not_factorised());
        };
        if self.lists_query(evidence) {
            return Err(ExplainError::QueryInEvidence);
        }
        let d = Dense::build_with(&self.schema, &self.mln, evidence, &self.open, Mode::Infer)?;
        Ok((fast, d))
    }

    /// The first formula that keeps the fast path from applying.
    fn not_factorised(&self) -> ExplainError {
        let formula = (0..self.cf.len())
            .find(|&i| fast_clauses(&self.cf[i..=i], &self.open).is_none())
            .unwrap_or(0);
        let text = self
            .mln
            .formulas()
            .get(formula)
            .map_or_else(String::new, |f| f.formula.to_string());
        ExplainError::NotFactorised { formula, text }
    }

    /// The predicate and dense index of a query atom named by its constants.
    fn dense_index(
        &self,
        d: &Dense<'_>,
        atom: &GroundAtom,
    ) -> Result<(usize, usize), ExplainError> {
        let unknown = || ExplainError::UnknownAtom(atom.to_string());
        let pred = self.mln.pred_index(&atom.pred).ok_or_else(unknown)?;
        let decl = &self.mln.preds[pred];
        if !self.open[pred] || decl.args.len() != atom.args.len() {
            return Err(unknown());
        }
        let mut ix = d.offset[pred];
        for (k, (name, ty)) in atom.args.iter().zip(&decl.args).enumerate() {
            let t = self.mln.type_index(ty).ok_or_else(unknown)?;
            let i = d.consts[t]
                .iter()
                .position(|c| c == name)
                .ok_or_else(unknown)?;
            ix += i * d.strides[pred][k];
        }
        Ok((pred, ix))
    }

    /// Every live weighted ground clause of `target`; refused when a live hard clause
    /// touches any atom of `guarded` (the atom itself, or its whole functional block).
    fn contributions(
        &self,
        fast: &[FastClause],
        d: &Dense<'_>,
        guarded: &[usize],
        target: usize,
    ) -> Result<Vec<Contribution>, ExplainError> {
        let mut out = Vec::new();
        let mut decided = None;
        for c in fast {
            for_each_live_bound(c, d, &mut |a, bind| match c.weight {
                None if guarded.contains(&a) => decided = Some(a),
                Some(w) if a == target => out.push(self.contribution(c, d, bind, w)),
                _ => {}
            });
        }
        match decided {
            Some(a) => Err(ExplainError::Decided(
                d.ground_atom(&self.mln, a).to_string(),
            )),
            None => Ok(out),
        }
    }

    /// One live grounding of `c` named: its literals with the constants of `bind`.
    fn contribution(&self, c: &FastClause, d: &Dense<'_>, bind: &[u32], w: f64) -> Contribution {
        let clause = self.cf[c.formula].single_clause().unwrap_or(&[]);
        let literals: Vec<(GroundAtom, bool)> = clause
            .iter()
            .map(|l| {
                (
                    d.ground_atom(&self.mln, atom_index(d, &l.atom, bind)),
                    l.pos,
                )
            })
            .collect();
        let query_literal = clause
            .iter()
            .position(|l| self.open[l.atom.pred])
            .unwrap_or(0);
        let text: Vec<String> = literals
            .iter()
            .map(|(a, pos)| if *pos { a.to_string() } else { format!("!{a}") })
            .collect();
        Contribution {
            formula: c.formula,
            clause: text.join(" v "),
            literals,
            query_literal,
            weight: w,
            value: if c.qpos { w } else { -w },
        }
    }
}

/// Whether two argument lists agree everywhere but at position `skip`.
fn same_but(a: &[String], b: &[String], skip: usize) -> bool {
    a.len() == b.len() && (0..a.len()).all(|k| k == skip || a[k] == b[k])
}

/// The dense atoms of the functional block holding `ix`: argument `fa` runs over its
/// domain of `dom` constants, the other arguments stay.
fn block_of(d: &Dense<'_>, pred: usize, fa: usize, dom: usize, ix: usize) -> Vec<usize> {
    let stride = d.strides[pred][fa];
    let first = ix - d.args_of(pred, ix)[fa] * stride;
    (0..dom).map(|k| first + k * stride).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mln::Mln;

    /// Two clauses and a prior, weights picked by hand (every clause has one query literal,
    /// so the fast path holds):
    ///   1.5  Smokes(x) => Cancer(x)      (Cancer(x) v !Smokes(x))
    ///  -0.4  Cancer(x) v !Friends(x,y)   (each friend lowers it)
    ///  -1.0  Cancer(x)                   (the prior)
    const MLN: &str = "Smokes(person)\nCancer(person)\nFriends(person,person)\n\
        1.5 Smokes(x) => Cancer(x)\n-0.4 Cancer(x) v !Friends(x,y)\n-1 Cancer(x)\n";

    fn query() -> (Mln, CompiledQuery, Database) {
        let mln = Mln::parse(MLN, "hand.mln").unwrap();
        let q = CompiledQuery::new(&mln, &["Cancer"]).unwrap();
        let db = Database::parse(
            "Smokes(Anna)\nFriends(Anna,Bob)\nFriends(Anna,Chris)\nFriends(Bob,Anna)\n",
            "hand.db",
            &mln,
        )
        .unwrap();
        (mln, q, db)
    }

    fn atom(pred: &str, args: &[&str]) -> GroundAtom {
        GroundAtom {
            pred: pred.into(),
            args: args.iter().map(|s| s.to_string()).collect(),
        }
    }

    #[test]
    fn hand_computed_log_odds_of_a_free_atom() {
        let (_, q, db) = query();
        // Cancer(Anna): smokes (+1.5), two friends (-0.4 each), prior -1: 1.5 - 0.8 - 1 = -0.3
        let e = q.explain(&db, &atom("Cancer", &["Anna"])).unwrap();
        assert!((e.total - -0.3).abs() < 1e-9, "{e:?}");
        let mut values: Vec<(usize, f64)> = e
            .contributions
            .iter()
            .map(|c| (c.formula, c.value))
            .collect();
        values.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        assert_eq!(values, vec![(0, 1.5), (1, -0.4), (1, -0.4), (2, -1.0)]);
        let clauses: Vec<&str> = e.contributions.iter().map(|c| c.clause.as_str()).collect();
        assert_eq!(
            clauses,
            [
                "!Smokes(Anna) v Cancer(Anna)",
                "Cancer(Anna) v !Friends(Anna,Bob)",
                "Cancer(Anna) v !Friends(Anna,Chris)",
                "Cancer(Anna)"
            ]
        );
        assert_eq!(e.contributions[0].query_literal, 1);
        // the sum is the marginal's logit
        let p = marginal(&q, &db, "Anna");
        assert!((e.total - (p / (1.0 - p)).ln()).abs() < 1e-9);
        // Cancer(Bob): one friend and the prior: -1.4; Chris: the prior alone
        let bob = q.explain(&db, &atom("Cancer", &["Bob"])).unwrap();
        assert!((bob.total - -1.4).abs() < 1e-9);
        let chris = q.explain(&db, &atom("Cancer", &["Chris"])).unwrap();
        assert_eq!(chris.contributions.len(), 1);
        assert!((chris.total - -1.0).abs() < 1e-9);
    }

    fn marginal(q: &CompiledQuery, db: &Database, who: &str) -> f64 {
        q.marginals(db)
            .unwrap()
            .into_iter()
            .find(|(a, _)| a.args == [who])
            .unwrap()
            .1
    }

    #[test]
    fn the_log_ratio_of_a_functional_block_is_the_softmax_s() {
        let text = "Near(thing)\nRed(thing)\nGo(thing!)\n\
            2 Go(x) v !Near(x)\n0.5 Go(x) v !Red(x)\n-0.25 Go(x)\n";
        let mln = Mln::parse(text, "go.mln").unwrap();
        let q = CompiledQuery::new(&mln, &["Go"]).unwrap();
        let db = Database::parse("Near(A)\nRed(A)\nRed(B)\n!Near(C)\n", "go.db", &mln).unwrap();
        // scores: A 2 + 0.5 - 0.25 = 2.25, B 0.5 - 0.25 = 0.25, C -0.25
        let e = q
            .explain_ratio(&db, &atom("Go", &["A"]), &atom("Go", &["B"]))
            .unwrap();
        assert!((e.total - 2.0).abs() < 1e-9);
        let m = q.marginals(&db).unwrap();
        let p = |t: &str| m.iter().find(|(a, _)| a.args == [t]).unwrap().1;
        let z: f64 = [2.25f64, 0.25, -0.25].iter().map(|s| s.exp()).sum();
        assert!((p("A") - 2.25f64.exp() / z).abs() < 1e-12);
        for (x, y) in [("A", "B"), ("B", "C"), ("C", "A"), ("A", "A")] {
            let e = q
                .explain_ratio(&db, &atom("Go", &[x]), &atom("Go", &[y]))
                .unwrap();
            assert!((e.total - (p(x) / p(y)).ln()).abs() < 1e-9, "{x} {y}");
        }
        assert!(matches!(
            q.explain(&db, &atom("Go", &["A"])),
            Err(ExplainError::Functional(_))
        ));
    }

    #[test]
    fn refusals_are_typed() {
        let (_, q, db) = query();
        let err = |a: &GroundAtom| q.explain(&db, a).unwrap_err();
        assert!(matches!(
            err(&atom("Cancer", &["Zed"])),
            ExplainError::UnknownAtom(_)
        ));
        assert!(matches!(
            err(&atom("Smokes", &["Anna"])),
            ExplainError::UnknownAtom(_)
        ));
        assert!(matches!(
            err(&atom("Cancer", &[])),
            ExplainError::UnknownAtom(_)
        ));
        let both = q.explain_ratio(&db, &atom("Cancer", &["Anna"]), &atom("Cancer", &["Bob"]));
        assert!(matches!(both, Err(ExplainError::NotOneBlock(..))));
        let mut listed = db.clone();
        listed.add("Cancer", &["Bob"], true).unwrap();
        let e = q.explain(&listed, &atom("Cancer", &["Anna"])).unwrap_err();
        assert_eq!(e, ExplainError::QueryInEvidence);
        // two query literals in one clause: the atoms are coupled
        let coupled = format!("{MLN}0.7 !Friends(x,y) v !Cancer(x) v Cancer(y)\n");
        let cq = CompiledQuery::new(&Mln::parse(&coupled, "c.mln").unwrap(), &["Cancer"]).unwrap();
        let e = cq.explain(&db, &atom("Cancer", &["Anna"])).unwrap_err();
        assert!(
            matches!(e, ExplainError::NotFactorised { formula: 3, .. }),
            "{e}"
        );
        // a hard formula that decides the atom
        let hard = format!("{MLN}Smokes(x) => Cancer(x).\n");
        let hq = CompiledQuery::new(&Mln::parse(&hard, "h.mln").unwrap(), &["Cancer"]).unwrap();
        let e = hq.explain(&db, &atom("Cancer", &["Anna"])).unwrap_err();
        assert_eq!(e, ExplainError::Decided("Cancer(Anna)".into()));
        assert!(hq.explain(&db, &atom("Cancer", &["Bob"])).is_ok());
    }
}
