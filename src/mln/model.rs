//! The MLN as data: type and predicate declarations and weighted formulas, with a printer
//! in Alchemy syntax. The printer parenthesises every compound sub-formula so that
//! `parse(print(m)) == m` holds structurally, not just logically.

use std::fmt;

/// A type (`thing = {O1, O2}`). Types used only in predicate declarations have no
/// declared constants; their domain then comes from each database.
#[derive(Debug, Clone, PartialEq)]
pub struct TypeDecl {
    pub name: String,
    pub constants: Vec<String>,
}

/// A predicate declaration: argument types and which argument (if any) is functional (`!`).
#[derive(Debug, Clone, PartialEq)]
pub struct PredDecl {
    pub name: String,
    pub args: Vec<String>,
    /// Index of the `!` argument: for each grounding of the other arguments exactly one
    /// atom is true.
    pub functional: Option<usize>,
}

/// An argument of an atom in a formula.
#[derive(Debug, Clone, PartialEq)]
pub enum Term {
    Var(String),
    Const(String),
}

/// A first-order formula, kept as written (no normal form) so it prints back unchanged.
#[derive(Debug, Clone, PartialEq)]
pub enum Formula {
    Atom { pred: String, args: Vec<Term> },
    Not(Box<Formula>),
    And(Vec<Formula>),
    Or(Vec<Formula>),
    Implies(Box<Formula>, Box<Formula>),
    Equiv(Box<Formula>, Box<Formula>),
    Exists(Vec<String>, Box<Formula>),
    Forall(Vec<String>, Box<Formula>),
}

/// A formula with its weight; `None` is a hard formula (printed with a trailing `.`).
#[derive(Debug, Clone, PartialEq)]
pub struct WeightedFormula {
    pub formula: Formula,
    pub weight: Option<f64>,
}

impl WeightedFormula {
    /// The weight, `None` for a hard formula.
    pub fn weight(&self) -> Option<f64> {
        self.weight
    }
    /// Whether the formula is hard (infinite weight).
    pub fn is_hard(&self) -> bool {
        self.weight.is_none()
    }
}

/// A Markov logic network: declarations plus weighted formulas.
#[derive(Debug, Clone, Default)]
pub struct Mln {
    pub(crate) types: Vec<TypeDecl>,
    pub(crate) preds: Vec<PredDecl>,
    pub(crate) formulas: Vec<WeightedFormula>,
    /// The file it was read from and each formula's line there (0 for a formula added
    /// since), so that an error about a formula can point at it.
    pub(crate) file: Option<String>,
    pub(crate) lines: Vec<usize>,
}

/// Two MLNs are equal when they declare and say the same, wherever they were read.
impl PartialEq for Mln {
    fn eq(&self, other: &Mln) -> bool {
        self.types == other.types && self.preds == other.preds && self.formulas == other.formulas
    }
}

impl Mln {
    /// The weighted formulas in file order.
    pub fn formulas(&self) -> &[WeightedFormula] {
        &self.formulas
    }
    /// The declared types.
    pub fn types(&self) -> &[TypeDecl] {
        &self.types
    }
    /// The declared predicates.
    pub fn predicates(&self) -> &[PredDecl] {
        &self.preds
    }
    /// Replaces the formulas (types and predicates stay); formulas must only use declared
    /// predicates (checked when the MLN is used).
    pub fn set_formulas(&mut self, formulas: Vec<WeightedFormula>) {
        self.formulas = formulas;
        self.lines.clear();
    }
    /// This MLN with the weights of its soft formulas, in order, from `w` (one each at
    /// least); hard formulas stay hard.
    pub(crate) fn reweighted(&self, w: &[f64]) -> Mln {
        let mut out = self.clone();
        let soft = out.formulas.iter_mut().filter(|f| f.weight.is_some());
        for (f, &x) in soft.zip(w) {
            f.weight = Some(x);
        }
        out
    }
    /// Where formula `i` was read, `file:line`, if it was.
    pub(crate) fn place_of_formula(&self, i: usize) -> Option<String> {
        let line = *self.lines.get(i).filter(|&&l| l > 0)?;
        Some(format!("{}:{line}", self.file.as_deref()?))
    }
    pub(crate) fn pred_index(&self, name: &str) -> Option<usize> {
        self.preds.iter().position(|p| p.name == name)
    }
    pub(crate) fn type_index(&self, name: &str) -> Option<usize> {
        self.types.iter().position(|t| t.name == name)
    }
    /// Prints the MLN in Alchemy syntax; `Mln::parse` reads it back to an equal value.
    ///
    /// Declarations come first, in an order that recreates the same type order on parsing:
    /// a type with constants is declared `t = {A, B}` at its turn; a type without is
    /// created by the first predicate declaration that uses it, so predicate declarations
    /// (in their own order) are printed up to that one. A type that a predicate created and
    /// that has constants (added later by a declaration or by a formula) gets its constant
    /// list after the predicates. Zero-arity predicates are declared bare (`Pickup`), as
    /// Alchemy's grammar wants.
    pub fn to_alchemy(&self) -> String {
        let mut s = String::new();
        let mut created = vec![false; self.types.len()];
        let mut listed = vec![false; self.types.len()];
        let mut next_pred = 0;
        let type_decl = |t: &TypeDecl| format!("{} = {{{}}}\n", t.name, t.constants.join(", "));
        let pred_decl = |s: &mut String, created: &mut [bool], p: &PredDecl| {
            let args: Vec<String> = p
                .args
                .iter()
                .enumerate()
                .map(|(i, a)| {
                    if p.functional == Some(i) {
                        format!("{a}!")
                    } else {
                        a.clone()
                    }
                })
                .collect();
            if args.is_empty() {
                s.push_str(&format!("{}\n", p.name));
            } else {
                s.push_str(&format!("{}({})\n", p.name, args.join(", ")));
            }
            for a in &p.args {
                if let Some(ti) = self.type_index(a) {
                    created[ti] = true;
                }
            }
        };
        for ti in 0..self.types.len() {
            if created[ti] {
                continue;
            }
            if !self.types[ti].constants.is_empty() {
                s.push_str(&type_decl(&self.types[ti]));
                created[ti] = true;
                listed[ti] = true;
                continue;
            }
            while !created[ti] && next_pred < self.preds.len() {
                pred_decl(&mut s, &mut created, &self.preds[next_pred]);
                next_pred += 1;
            }
        }
        for p in &self.preds[next_pred..] {
            pred_decl(&mut s, &mut created, p);
        }
        for (ti, t) in self.types.iter().enumerate() {
            if !listed[ti] && !t.constants.is_empty() {
                s.push_str(&type_decl(t));
            }
        }
        s.push('\n');
        for f in &self.formulas {
            s.push_str(&f.to_string());
            s.push('\n');
        }
        s
    }
}

impl fmt::Display for Term {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Term::Var(v) | Term::Const(v) => f.write_str(v),
        }
    }
}

impl Formula {
    fn is_simple(&self) -> bool {
        match self {
            Formula::Atom { .. } => true,
            Formula::Not(inner) => inner.is_simple(),
            _ => false,
        }
    }
    fn fmt_child(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_simple() {
            write!(f, "{self}")
        } else {
            write!(f, "({self})")
        }
    }
}

impl fmt::Display for Formula {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Formula::Atom { pred, args } => {
                if args.is_empty() {
                    write!(f, "{pred}")
                } else {
                    let a: Vec<String> = args.iter().map(|t| t.to_string()).collect();
                    write!(f, "{pred}({})", a.join(","))
                }
            }
            Formula::Not(inner) => {
                f.write_str("!")?;
                inner.fmt_child(f)
            }
            Formula::And(xs) | Formula::Or(xs) => {
                let op = if matches!(self, Formula::And(_)) {
                    " ^ "
                } else {
                    " v "
                };
                for (i, x) in xs.iter().enumerate() {
                    if i > 0 {
                        f.write_str(op)?;
                    }
                    x.fmt_child(f)?;
                }
                Ok(())
            }
            Formula::Implies(a, b) | Formula::Equiv(a, b) => {
                let op = if matches!(self, Formula::Implies(..)) {
                    " => "
                } else {
                    " <=> "
                };
                a.fmt_child(f)?;
                f.write_str(op)?;
                b.fmt_child(f)
            }
            Formula::Exists(vs, body) | Formula::Forall(vs, body) => {
                let q = if matches!(self, Formula::Exists(..)) {
                    "EXIST"
                } else {
                    "FORALL"
                };
                write!(f, "{q} {} ", vs.join(","))?;
                body.fmt_child(f)
            }
        }
    }
}

impl fmt::Display for WeightedFormula {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.weight {
            Some(w) => write!(f, "{w} {}", self.formula),
            None => write!(f, "{}.", self.formula),
        }
    }
}

/// A ground atom: predicate name and constant arguments; prints as `Pred(A,B)`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GroundAtom {
    pub pred: String,
    pub args: Vec<String>,
}

impl fmt::Display for GroundAtom {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.args.is_empty() {
            write!(f, "{}", self.pred)
        } else {
            write!(f, "{}({})", self.pred, self.args.join(","))
        }
    }
}

/// Formats marginals as Alchemy `.result` lines: `Pred(A,B) 0.8731`.
pub fn format_results(results: &[(GroundAtom, f64)]) -> String {
    let mut s = String::new();
    for (a, p) in results {
        s.push_str(&format!("{a} {p:.4}\n"));
    }
    s
}
