//! The `.mln` parser: type and predicate declarations, weighted and hard formulas with
//! their connectives and quantifiers, and the expansion of `+` variables.

use super::lex::{
    Line, Tok, blank_block_comments, is_const, is_keyword, is_var, lex, quantifier, strip_bom,
};
use super::{check_arity, check_constant_type, parse_args};
use crate::mln::error::MlnError;
use crate::mln::ground::next_combination;
use crate::mln::model::{Formula, Mln, PredDecl, Term, TypeDecl, WeightedFormula};

/// Deepest nesting of `!`, `(` and quantifiers accepted (deeper input is an error, not a
/// stack overflow).
const MAX_DEPTH: usize = 256;

/// Parser state for one `.mln` file.
struct MlnParser {
    mln: Mln,
    depth: usize,
    /// What the formula being parsed has met so far.
    formula: FormulaContext,
}

/// The `+` variables of a formula (with their columns, for errors) and the type each of
/// its variables took from its first argument position.
#[derive(Default)]
struct FormulaContext {
    plus: Vec<(String, usize)>,
    vtypes: Vec<(String, String)>,
}

impl MlnParser {
    fn parse_line(&mut self, l: &mut Line<'_>) -> Result<(), MlnError> {
        // type declaration: name = { C1, C2 }
        if let (Tok::Ident(name), Tok::Sym("=")) = (l.peek().clone(), l.peek_at(1).clone()) {
            return self.parse_type_decl(l, name);
        }
        // predicate declaration: an undeclared predicate with type names, no weight, no '.'
        if let Tok::Ident(name) = l.peek().clone()
            && !is_keyword(&name)
            && self.mln.pred_index(&name).is_none()
        {
            return self.parse_pred_decl(l, name);
        }
        self.parse_formula_line(l)
    }

    /// `name = { C1, C2 }`: a type and its constants (listed once each).
    fn parse_type_decl(&mut self, l: &mut Line<'_>, name: String) -> Result<(), MlnError> {
        let col = l.col();
        if !is_var(&name) || is_keyword(&name) {
            return Err(l.err("a lower-case type name"));
        }
        l.pos += 2;
        l.expect_sym("{")?;
        let mut consts = Vec::new();
        loop {
            match l.next() {
                Tok::Ident(c) if is_const(&c) => consts.push(c),
                Tok::Num(_, c) if c.chars().all(|d| d.is_ascii_digit()) => consts.push(c),
                _ => {
                    l.pos -= 1;
                    return Err(l.err("a capitalised constant"));
                }
            }
            if l.is_sym(",") {
                l.pos += 1;
            } else {
                break;
            }
        }
        l.expect_sym("}")?;
        if !l.at_end() {
            return Err(l.err("end of line after the type declaration"));
        }
        // `{A, A}` lists A once; deduplicated here, on the type declared (which is not
        // the last one when a predicate declaration created it)
        dedup(&mut consts);
        if let Some(t) = self.mln.types.iter_mut().find(|t| t.name == name) {
            if !t.constants.is_empty() {
                return Err(l.err_at(
                    col,
                    "a new type name",
                    format!("type '{name}' declared twice"),
                ));
            }
            t.constants = consts;
        } else {
            self.mln.types.push(TypeDecl {
                name,
                constants: consts,
            });
        }
        Ok(())
    }

    /// A weighted (`1.5 F`), unweighted (`F`, weight 0) or hard (`F.`) formula.
    fn parse_formula_line(&mut self, l: &mut Line<'_>) -> Result<(), MlnError> {
        let weight = if let Tok::Num(w, _) = l.peek().clone() {
            l.pos += 1;
            Some(w)
        } else {
            None
        };
        self.formula = FormulaContext::default();
        let f = self.parse_formula(l)?;
        let hard = if l.is_sym(".") {
            l.pos += 1;
            true
        } else {
            false
        };
        if !l.at_end() {
            return Err(l.err(if hard {
                "end of line after '.'"
            } else {
                "a connective, '.' or end of line"
            }));
        }
        if hard && weight.is_some() {
            return Err(l.err_at(1, "either a weight or a trailing '.'", "both"));
        }
        let weight = if hard {
            None
        } else {
            Some(weight.unwrap_or(0.0))
        };
        if self.formula.plus.is_empty() {
            self.mln
                .formulas
                .push(WeightedFormula { formula: f, weight });
            return Ok(());
        }
        self.expand_plus(l, &f, weight)
    }

    /// `+` expansion: one formula (with its own weight) per combination of the constants
    /// of the `+` variables' types.
    fn expand_plus(
        &mut self,
        l: &Line<'_>,
        f: &Formula,
        weight: Option<f64>,
    ) -> Result<(), MlnError> {
        let plus = std::mem::take(&mut self.formula.plus);
        let vtypes = &self.formula.vtypes;
        let mut domains = Vec::new();
        for (v, col) in &plus {
            let ty = vtypes
                .iter()
                .find(|(n, _)| n == v)
                .map(|(_, t)| t.clone())
                .unwrap_or_default();
            let consts = self
                .mln
                .types
                .iter()
                .find(|t| t.name == ty)
                .map(|t| t.constants.clone())
                .unwrap_or_default();
            if consts.is_empty() {
                return Err(l.err_at(
                    *col,
                    format!("a '+' variable whose type declares its constants (type '{ty}')"),
                    format!("'+{v}'"),
                ));
            }
            domains.push(consts);
        }
        let mut idx = vec![0usize; plus.len()];
        loop {
            let subst: Vec<(String, String)> = plus
                .iter()
                .zip(&idx)
                .enumerate()
                .map(|(k, ((v, _), &i))| (v.clone(), domains[k][i].clone()))
                .collect();
            self.mln.formulas.push(WeightedFormula {
                formula: substitute(f, &subst),
                weight,
            });
            if !next_combination(&mut idx, |k| domains[k].len(), |_, _| {}) {
                return Ok(());
            }
        }
    }

    /// `P(t1, t2!)`: a predicate and its argument types (`!`: the functional one). Its
    /// comma loop has the shape of `parse_type_decl`'s; each item and error is its own.
    fn parse_pred_decl(&mut self, l: &mut Line<'_>, name: String) -> Result<(), MlnError> {
        l.pos += 1;
        let mut args = Vec::new();
        let mut functional = None;
        if l.is_sym("(") {
            l.pos += 1;
            if !l.is_sym(")") {
                loop {
                    match l.next() {
                        Tok::Ident(t) if is_var(&t) && !is_keyword(&t) => args.push(t),
                        _ => {
                            l.pos -= 1;
                            return Err(l.err(format!(
                                "a lower-case type name in the declaration of '{name}'"
                            )));
                        }
                    }
                    if l.is_sym("!") {
                        if functional.is_some() {
                            return Err(l.err("at most one '!' per predicate"));
                        }
                        functional = Some(args.len() - 1);
                        l.pos += 1;
                    }
                    if l.is_sym(",") {
                        l.pos += 1;
                    } else {
                        break;
                    }
                }
            }
            l.expect_sym(")")?;
        }
        if !l.at_end() {
            return Err(l.err(format!(
                "end of line after the declaration of '{name}' (undeclared predicate)"
            )));
        }
        for a in &args {
            if self.mln.type_index(a).is_none() {
                self.mln.types.push(TypeDecl {
                    name: a.clone(),
                    constants: vec![],
                });
            }
        }
        self.mln.preds.push(PredDecl {
            name,
            args,
            functional,
        });
        Ok(())
    }

    fn parse_formula(&mut self, l: &mut Line<'_>) -> Result<Formula, MlnError> {
        if let Tok::Ident(q) = l.peek().clone()
            && let Some(exists) = quantifier(&q)
        {
            let q = if exists { "EXIST" } else { "FORALL" };
            if self.depth >= MAX_DEPTH {
                return Err(l.err(format!(
                    "at most {MAX_DEPTH} nested '!', '(' or quantifiers"
                )));
            }
            l.pos += 1;
            let mut vars = Vec::new();
            let mut cols = Vec::new();
            loop {
                let col = l.col();
                match l.next() {
                    Tok::Ident(v) if vars.contains(&v) => {
                        return Err(l.err_at(
                            col,
                            format!("each variable once after {q}"),
                            format!("'{v}' twice"),
                        ));
                    }
                    Tok::Ident(v) if is_var(&v) && !is_keyword(&v) => {
                        vars.push(v);
                        cols.push(col);
                    }
                    _ => {
                        l.pos -= 1;
                        return Err(l.err(format!("a lower-case variable after {q}")));
                    }
                }
                if l.is_sym(",") {
                    l.pos += 1;
                } else {
                    break;
                }
            }
            self.depth += 1;
            let body = self.parse_formula(l);
            self.depth -= 1;
            let body = body?;
            // a quantified variable must occur in its formula (else it has no type)
            for (v, &c) in vars.iter().zip(&cols) {
                if !occurs_free(&body, v) {
                    return Err(l.err_at(
                        c,
                        format!("a use of '{v}' in the formula it quantifies"),
                        "none",
                    ));
                }
            }
            let b = Box::new(body);
            return Ok(if exists {
                Formula::Exists(vars, b)
            } else {
                Formula::Forall(vars, b)
            });
        }
        let lhs = self.parse_implies(l)?;
        if l.is_sym("<=>") {
            l.pos += 1;
            let rhs = self.parse_implies(l)?;
            return Ok(Formula::Equiv(Box::new(lhs), Box::new(rhs)));
        }
        Ok(lhs)
    }

    fn parse_implies(&mut self, l: &mut Line<'_>) -> Result<Formula, MlnError> {
        let lhs = self.parse_nary(l, true)?;
        if l.is_sym("=>") {
            l.pos += 1;
            let rhs = self.parse_nary(l, true)?;
            return Ok(Formula::Implies(Box::new(lhs), Box::new(rhs)));
        }
        Ok(lhs)
    }

    /// `or == true`: disjunction of conjunctions; `false`: conjunction of unaries.
    fn parse_nary(&mut self, l: &mut Line<'_>, or: bool) -> Result<Formula, MlnError> {
        let mut xs = vec![if or {
            self.parse_nary(l, false)?
        } else {
            self.parse_unary(l)?
        }];
        while if or { l.is_or() } else { l.is_sym("^") } {
            l.pos += 1;
            xs.push(if or {
                self.parse_nary(l, false)?
            } else {
                self.parse_unary(l)?
            });
        }
        Ok(if xs.len() == 1 {
            xs.pop().expect("one")
        } else if or {
            Formula::Or(xs)
        } else {
            Formula::And(xs)
        })
    }

    fn parse_unary(&mut self, l: &mut Line<'_>) -> Result<Formula, MlnError> {
        if self.depth >= MAX_DEPTH {
            return Err(l.err(format!(
                "at most {MAX_DEPTH} nested '!', '(' or quantifiers"
            )));
        }
        self.depth += 1;
        let r = self.parse_unary_inner(l);
        self.depth -= 1;
        r
    }

    fn parse_unary_inner(&mut self, l: &mut Line<'_>) -> Result<Formula, MlnError> {
        if l.is_sym("!") {
            l.pos += 1;
            return Ok(Formula::Not(Box::new(self.parse_unary(l)?)));
        }
        if l.is_sym("(") {
            l.pos += 1;
            let f = self.parse_formula(l)?;
            l.expect_sym(")")?;
            return Ok(f);
        }
        if let Tok::Ident(q) = l.peek()
            && quantifier(q).is_some()
        {
            return self.parse_formula(l);
        }
        self.parse_atom(l)
    }

    /// A declared predicate and its arguments, each checked against the declaration.
    fn parse_atom(&mut self, l: &mut Line<'_>) -> Result<Formula, MlnError> {
        let col = l.col();
        let pred = match l.peek().clone() {
            Tok::Ident(p) if !is_keyword(&p) => p,
            _ => return Err(l.err("an atom, '!' or '('")),
        };
        let Some(pi) = self.mln.pred_index(&pred) else {
            return Err(l.err("a declared predicate"));
        };
        l.pos += 1;
        let decl = self.mln.preds[pi].clone();
        let args = parse_args(l, |l, k| {
            let acol = l.col();
            let term = self.parse_term(l, acol)?;
            self.type_argument(&term, &decl, k, l, acol)?;
            Ok(term)
        })?;
        check_arity(l, col, &decl.name, decl.args.len(), args.len())?;
        Ok(Formula::Atom { pred, args })
    }

    /// A variable, `+` and a variable (one weight per constant), or a constant; the `+`
    /// variables are noted with their column `acol`.
    fn parse_term(&mut self, l: &mut Line<'_>, acol: usize) -> Result<Term, MlnError> {
        let is_plus = l.is_sym("+");
        if is_plus {
            l.pos += 1;
        }
        Ok(match l.next() {
            Tok::Ident(v) if is_var(&v) && !is_keyword(&v) => {
                if is_plus && !self.formula.plus.iter().any(|(p, _)| p == &v) {
                    self.formula.plus.push((v.clone(), acol));
                }
                Term::Var(v)
            }
            Tok::Ident(c) if is_const(&c) && !is_plus => Term::Const(c),
            Tok::Num(_, c) if c.chars().all(|d| d.is_ascii_digit()) && !is_plus => Term::Const(c),
            _ => {
                l.pos -= 1;
                return Err(l.err(if is_plus {
                    "a variable after '+'"
                } else {
                    "a variable or a constant"
                }));
            }
        })
    }

    /// `term` as argument `k` of `decl`, of the type declared there: a variable takes the
    /// type of its first place and must keep it; a constant of another type only is an
    /// error, an unknown one joins the type.
    fn type_argument(
        &mut self,
        term: &Term,
        decl: &PredDecl,
        k: usize,
        l: &Line<'_>,
        acol: usize,
    ) -> Result<(), MlnError> {
        let pred = &decl.name;
        let Some(ty) = decl.args.get(k) else {
            return Err(l.err_at(
                acol,
                format!("{} argument(s) for '{pred}'", decl.args.len()),
                format!("{} or more", k + 1),
            ));
        };
        match term {
            Term::Var(v) => {
                if let Some((_, t)) = self.formula.vtypes.iter().find(|(n, _)| n == v) {
                    if t != ty {
                        return Err(l.err_at(
                            acol,
                            format!("an argument of type '{ty}' for '{pred}'"),
                            format!("variable '{v}' of type '{t}'"),
                        ));
                    }
                } else {
                    self.formula.vtypes.push((v.clone(), ty.to_string()));
                }
            }
            Term::Const(c) => {
                check_constant_type(&self.mln.types, ty, c, pred, l, acol)?;
                let ti = self
                    .mln
                    .type_index(ty)
                    .expect("declared with the predicate");
                if !self.mln.types[ti].constants.contains(c) {
                    self.mln.types[ti].constants.push(c.clone());
                }
            }
        }
        Ok(())
    }
}

/// Whether variable `v` occurs in `f` outside any quantifier that rebinds it.
fn occurs_free(f: &Formula, v: &str) -> bool {
    match f {
        Formula::Atom { args, .. } => args.iter().any(|t| matches!(t, Term::Var(x) if x == v)),
        Formula::Not(a) => occurs_free(a, v),
        Formula::And(xs) | Formula::Or(xs) => xs.iter().any(|x| occurs_free(x, v)),
        Formula::Implies(a, b) | Formula::Equiv(a, b) => occurs_free(a, v) || occurs_free(b, v),
        Formula::Exists(vs, b) | Formula::Forall(vs, b) => {
            !vs.iter().any(|x| x == v) && occurs_free(b, v)
        }
    }
}

fn dedup(v: &mut Vec<String>) {
    let mut seen = std::collections::HashSet::new();
    v.retain(|c| seen.insert(c.clone()));
}

fn substitute(f: &Formula, s: &[(String, String)]) -> Formula {
    let rec = |g: &Formula| substitute(g, s);
    match f {
        Formula::Atom { pred, args } => Formula::Atom {
            pred: pred.clone(),
            args: args
                .iter()
                .map(|t| match t {
                    Term::Var(v) => match s.iter().find(|(n, _)| n == v) {
                        Some((_, c)) => Term::Const(c.clone()),
                        None => t.clone(),
                    },
                    c => c.clone(),
                })
                .collect(),
        },
        Formula::Not(a) => Formula::Not(Box::new(rec(a))),
        Formula::And(xs) => Formula::And(xs.iter().map(rec).collect()),
        Formula::Or(xs) => Formula::Or(xs.iter().map(rec).collect()),
        Formula::Implies(a, b) => Formula::Implies(Box::new(rec(a)), Box::new(rec(b))),
        Formula::Equiv(a, b) => Formula::Equiv(Box::new(rec(a)), Box::new(rec(b))),
        Formula::Exists(v, b) => Formula::Exists(v.clone(), Box::new(rec(b))),
        Formula::Forall(v, b) => Formula::Forall(v.clone(), Box::new(rec(b))),
    }
}

impl Mln {
    /// Parses an Alchemy `.mln` file. `file` names it in error messages.
    pub fn parse(text: &str, file: &str) -> Result<Mln, MlnError> {
        let mut p = MlnParser {
            mln: Mln::default(),
            depth: 0,
            formula: FormulaContext::default(),
        };
        let text = blank_block_comments(strip_bom(text), file)?;
        for (i, raw) in text.lines().enumerate() {
            let mut l = lex(file, i + 1, raw)?;
            if l.at_end() {
                continue;
            }
            p.parse_line(&mut l)?;
            // a line adds one formula, or one per constant of its `+` variables
            let added = p.mln.formulas.len() - p.mln.lines.len();
            p.mln.lines.extend(std::iter::repeat_n(i + 1, added));
        }
        p.mln.file = Some(file.to_string());
        Ok(p.mln)
    }
}
