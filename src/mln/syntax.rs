//! Lexer and parsers for Alchemy `.mln` and `.db` files. Alchemy files are line oriented:
//! every declaration, formula or ground atom sits on one line, so we lex and parse a line
//! at a time and every error points at `file:line:col`. Comments are `// to end of line`
//! and `/* ... */` (which may span lines; it is blanked out first, so columns stay right).

use super::error::MlnError;
use super::ground::next_combination;
use super::model::{Formula, Mln, PredDecl, Term, TypeDecl, WeightedFormula};

#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Tok {
    Ident(String),
    Num(f64, String),
    Sym(&'static str),
    End,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::Ident(s) => format!("'{s}'"),
            Tok::Num(_, s) => format!("number {s}"),
            Tok::Sym(s) => format!("'{s}'"),
            Tok::End => "end of line".into(),
        }
    }
}

pub(crate) struct Line<'a> {
    file: &'a str,
    line: usize,
    toks: Vec<(Tok, usize)>,
    pos: usize,
    end_col: usize,
}

/// What a token may be, for the error at a character that starts none.
const A_TOKEN: &str = "a name, a number or one of = { } ( ) , ! ^ v => <=> . +";

/// Splits one line into tokens, each with its column (1-based, in characters); `//` ends
/// the line.
fn lex<'a>(file: &'a str, line: usize, text: &str) -> Result<Line<'a>, MlnError> {
    let chars: Vec<char> = text.chars().collect();
    let mut toks = Vec::new();
    let mut i = 0;
    let err = |col: usize, expected: &str, found: String| MlnError::Parse {
        file: file.to_string(),
        line,
        col,
        expected: expected.into(),
        found,
    };
    while i < chars.len() {
        let c = chars[i];
        let col = i + 1;
        if c.is_whitespace() {
            i += 1;
        } else if c == '/' && chars.get(i + 1) == Some(&'/') {
            break;
        } else if c.is_ascii_alphabetic() || c == '_' {
            let end = name_end(&chars, i);
            toks.push((Tok::Ident(chars[i..end].iter().collect()), col));
            i = end;
        } else if starts_number(&chars, i) && (c != '+' || toks.is_empty()) {
            let end = number_end(&chars, i);
            let text: String = chars[i..end].iter().collect();
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => toks.push((Tok::Num(v, text), col)),
                Ok(_) => {
                    let expected = "a number of at most 1.8e308 in magnitude";
                    return Err(err(col, expected, format!("'{text}'")));
                }
                Err(_) => return Err(err(col, A_TOKEN, format!("'{text}'"))),
            }
            i = end;
        } else {
            let sym = symbol_at(&chars, i).ok_or_else(|| err(col, A_TOKEN, format!("'{c}'")))?;
            toks.push((Tok::Sym(sym), col));
            i += sym.len();
        }
    }
    Ok(Line {
        file,
        line,
        toks,
        pos: 0,
        end_col: chars.len() + 1,
    })
}

/// Where the name starting at `i` ends: letters, digits, `_`, and a `-` followed by a
/// letter or digit (Alchemy allows it in constants).
fn name_end(chars: &[char], mut i: usize) -> usize {
    while i < chars.len()
        && (chars[i].is_ascii_alphanumeric() || chars[i] == '_' || chars[i] == '-')
    {
        if chars[i] == '-' && !chars.get(i + 1).is_some_and(|c| c.is_ascii_alphanumeric()) {
            break;
        }
        i += 1;
    }
    i
}

/// Whether a number starts at `i`: a digit, a sign before a digit or `.`, or a `.` before
/// a digit.
fn starts_number(chars: &[char], i: usize) -> bool {
    let c = chars[i];
    let next = chars.get(i + 1);
    c.is_ascii_digit()
        || ((c == '-' || c == '+') && next.is_some_and(|d| d.is_ascii_digit() || *d == '.'))
        || (c == '.' && next.is_some_and(|d| d.is_ascii_digit()))
}

/// Where the number starting at `i` ends: a sign, digits, a fraction, an exponent.
fn number_end(chars: &[char], mut i: usize) -> usize {
    let digits = |mut i: usize| {
        while i < chars.len() && chars[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    if chars[i] == '-' || chars[i] == '+' {
        i += 1;
    }
    i = digits(i);
    if i < chars.len() && chars[i] == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit()) {
        i = digits(i + 1);
    }
    if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
        let mut j = i + 1;
        if j < chars.len() && (chars[j] == '-' || chars[j] == '+') {
            j += 1;
        }
        if j < chars.len() && chars[j].is_ascii_digit() {
            i = digits(j);
        }
    }
    i
}

/// The symbol at `i` (`<=>` and `=>` before `=`), or None for a character that starts no
/// token.
fn symbol_at(chars: &[char], i: usize) -> Option<&'static str> {
    let rest: String = chars[i..chars.len().min(i + 3)].iter().collect();
    if rest.starts_with("<=>") {
        return Some("<=>");
    }
    if rest.starts_with("=>") {
        return Some("=>");
    }
    Some(match chars[i] {
        '=' => "=",
        '{' => "{",
        '}' => "}",
        '(' => "(",
        ')' => ")",
        ',' => ",",
        '!' => "!",
        '^' => "^",
        '.' => ".",
        '+' => "+",
        _ => return None,
    })
}

impl Line<'_> {
    fn peek(&self) -> &Tok {
        self.toks.get(self.pos).map(|t| &t.0).unwrap_or(&Tok::End)
    }
    fn peek_at(&self, k: usize) -> &Tok {
        self.toks
            .get(self.pos + k)
            .map(|t| &t.0)
            .unwrap_or(&Tok::End)
    }
    fn col(&self) -> usize {
        self.toks.get(self.pos).map(|t| t.1).unwrap_or(self.end_col)
    }
    fn next(&mut self) -> Tok {
        let t = self.peek().clone();
        if self.pos < self.toks.len() {
            self.pos += 1;
        }
        t
    }
    fn err(&self, expected: impl Into<String>) -> MlnError {
        MlnError::Parse {
            file: self.file.to_string(),
            line: self.line,
            col: self.col(),
            expected: expected.into(),
            found: self.peek().describe(),
        }
    }
    fn err_at(
        &self,
        col: usize,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> MlnError {
        MlnError::Parse {
            file: self.file.to_string(),
            line: self.line,
            col,
            expected: expected.into(),
            found: found.into(),
        }
    }
    fn is_sym(&self, s: &str) -> bool {
        matches!(self.peek(), Tok::Sym(x) if *x == s)
    }
    fn is_or(&self) -> bool {
        matches!(self.peek(), Tok::Ident(x) if x == "v")
    }
    fn expect_sym(&mut self, s: &str) -> Result<(), MlnError> {
        if self.is_sym(s) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.err(format!("'{s}'")))
        }
    }
    fn at_end(&self) -> bool {
        self.pos >= self.toks.len()
    }
}

/// Replaces every `/* ... */` comment by spaces (keeping its newlines), so that line and
/// column numbers of the rest are unchanged. `/*` inside a `//` comment starts nothing.
fn blank_block_comments<'t>(
    text: &'t str,
    file: &str,
) -> Result<std::borrow::Cow<'t, str>, MlnError> {
    if !text.contains("/*") {
        return Ok(std::borrow::Cow::Borrowed(text));
    }
    let mut out = String::with_capacity(text.len());
    let mut it = text.chars().peekable();
    let (mut line, mut col) = (1usize, 1usize);
    let mut line_comment = false;
    while let Some(c) = it.next() {
        if c == '\n' {
            line_comment = false;
            out.push(c);
            line += 1;
            col = 1;
            continue;
        }
        if !line_comment && c == '/' {
            match it.peek() {
                Some('/') => line_comment = true,
                Some('*') => {
                    let start = (line, col);
                    it.next();
                    out.push_str("  ");
                    col += 2;
                    let mut closed = false;
                    while let Some(d) = it.next() {
                        if d == '\n' {
                            out.push('\n');
                            line += 1;
                            col = 1;
                        } else if d == '*' && it.peek() == Some(&'/') {
                            it.next();
                            out.push_str("  ");
                            col += 2;
                            closed = true;
                            break;
                        } else {
                            out.push(' ');
                            col += 1;
                        }
                    }
                    if !closed {
                        return Err(MlnError::Parse {
                            file: file.to_string(),
                            line: start.0,
                            col: start.1,
                            expected: "'*/' closing this comment".into(),
                            found: "end of file".into(),
                        });
                    }
                    continue;
                }
                _ => {}
            }
        }
        out.push(c);
        col += 1;
    }
    Ok(std::borrow::Cow::Owned(out))
}

/// The text without the byte-order mark some editors put first: it is no character of
/// the file as its author sees it, and columns on the first line count without it.
fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

fn is_var(s: &str) -> bool {
    s.chars().next().is_some_and(|c| c.is_ascii_lowercase())
}
fn is_const(s: &str) -> bool {
    s.chars()
        .next()
        .is_some_and(|c| c.is_ascii_uppercase() || c.is_ascii_digit())
}
/// `Some(true)` for EXIST, `Some(false)` for FORALL, in any letter case (as Alchemy's lexer).
fn quantifier(s: &str) -> Option<bool> {
    if s.eq_ignore_ascii_case("EXIST") {
        Some(true)
    } else if s.eq_ignore_ascii_case("FORALL") {
        Some(false)
    } else {
        None
    }
}

/// Words that cannot name a type, predicate or variable.
fn is_keyword(s: &str) -> bool {
    s == "v" || quantifier(s).is_some()
}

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

/// One parsed `.db` line: predicate, constants, truth.
/// A ground atom of a `.db` file: predicate, arguments, truth, and its line.
pub(crate) type DbAtom = (String, Vec<String>, bool, usize);

/// `(a, b, ...)` after a predicate's name, or nothing (zero arity); `arg(line, k)` reads
/// the k-th argument.
fn parse_args<T>(
    l: &mut Line<'_>,
    mut arg: impl FnMut(&mut Line<'_>, usize) -> Result<T, MlnError>,
) -> Result<Vec<T>, MlnError> {
    let mut args = Vec::new();
    if l.is_sym("(") {
        l.pos += 1;
        if !l.is_sym(")") {
            loop {
                args.push(arg(l, args.len())?);
                if l.is_sym(",") {
                    l.pos += 1;
                } else {
                    break;
                }
            }
        }
        l.expect_sym(")")?;
    }
    Ok(args)
}

/// A constant of other types only, where `pred` wants a `ty`, is an error (types may
/// share constants; a constant of no type yet is no error).
fn check_constant_type(
    types: &[TypeDecl],
    ty: &str,
    c: &str,
    pred: &str,
    l: &Line<'_>,
    acol: usize,
) -> Result<(), MlnError> {
    let of_ty = types
        .iter()
        .any(|t| t.name == ty && t.constants.iter().any(|k| k == c));
    match types
        .iter()
        .find(|t| t.name != ty && t.constants.iter().any(|k| k == c))
    {
        Some(other) if !of_ty => Err(l.err_at(
            acol,
            format!("a constant of type '{ty}' for '{pred}'"),
            format!("'{c}' of type '{}'", other.name),
        )),
        _ => Ok(()),
    }
}

fn check_arity(
    l: &Line<'_>,
    col: usize,
    pred: &str,
    want: usize,
    found: usize,
) -> Result<(), MlnError> {
    if want == found {
        return Ok(());
    }
    Err(l.err_at(
        col,
        format!("{want} argument(s) for '{pred}'"),
        format!("{found}"),
    ))
}

/// Parses a `.db` file against the MLN's declarations.
pub(crate) fn parse_db(text: &str, file: &str, mln: &Mln) -> Result<Vec<DbAtom>, MlnError> {
    let mut out = Vec::new();
    let text = blank_block_comments(strip_bom(text), file)?;
    for (i, raw) in text.lines().enumerate() {
        let mut l = lex(file, i + 1, raw)?;
        if l.at_end() {
            continue;
        }
        let truth = if l.is_sym("!") {
            l.pos += 1;
            false
        } else {
            true
        };
        let col = l.col();
        let pred = match l.next() {
            Tok::Ident(p) => p,
            _ => {
                l.pos -= 1;
                return Err(l.err("a ground atom"));
            }
        };
        let Some(pi) = mln.pred_index(&pred) else {
            l.pos -= 1;
            return Err(l.err("a declared predicate"));
        };
        let decl = &mln.preds[pi];
        let args = parse_args(&mut l, |l, k| {
            let acol = l.col();
            let c = match l.next() {
                Tok::Ident(c) if is_const(&c) => c,
                Tok::Num(_, c) if c.chars().all(|d| d.is_ascii_digit()) => c,
                _ => {
                    l.pos -= 1;
                    return Err(l.err("a capitalised constant"));
                }
            };
            if let Some(ty) = decl.args.get(k) {
                check_constant_type(&mln.types, ty, &c, &pred, l, acol)?;
            }
            Ok(c)
        })?;
        check_arity(&l, col, &pred, decl.args.len(), args.len())?;
        if !l.at_end() {
            return Err(l.err("end of line after the ground atom"));
        }
        out.push((pred, args, truth, i + 1));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mln::{Database, infer_exact};

    fn err(text: &str) -> String {
        Mln::parse(text, "bad.mln").unwrap_err().to_string()
    }

    #[test]
    fn repeated_constants_are_listed_once_in_the_type_declared() {
        // the type comes from the predicate declaration, so it is not the last type: the
        // duplicate A stayed, and every P(A, T) atom was grounded twice
        let m = Mln::parse(
            "P(person, thing)\nperson = {A, A}\nthing = {T}\n1 P(x, y)\n",
            "d.mln",
        )
        .unwrap();
        let person = m.types().iter().find(|t| t.name == "person").unwrap();
        assert_eq!(person.constants, ["A"]);
        let r = infer_exact(&m, &Database::new(), &["P"], 1 << 20).unwrap();
        assert_eq!(r.len(), 1, "{r:?}");
        assert!((r[0].1 - 1.0 / (1.0 + (-1.0f64).exp())).abs() < 1e-12);
    }

    #[test]
    fn a_constant_of_two_types_is_usable_as_either() {
        // A in both types used to be refused as "of the other type" wherever it was used
        let text = "person = {A}\nthing = {A}\nSmokes(person)\nHas(thing)\n1 Smokes(A)\n1 Has(A)\n";
        let m = Mln::parse(text, "two.mln").unwrap();
        let db = Database::parse("Has(A)\n!Smokes(A)\n", "two.db", &m).unwrap();
        assert_eq!(db.atoms().count(), 2);
        // a constant only of another type is still an error
        let e = Database::parse(
            "Has(B)\n",
            "two.db",
            &Mln::parse("person = {B}\nthing = {A}\nHas(thing)\n", "m").unwrap(),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "two.db:1:5: expected a constant of type 'thing' for 'Has', found 'B' of type 'person'"
        );
    }

    #[test]
    fn a_variable_quantified_twice_is_a_parse_error() {
        // it used to pass the parser and fail in grounding as "usage: variable 'x' is
        // quantified but never used", with no file or line
        assert_eq!(
            err("t = {A}\nP(t)\n1 EXIST x,x P(x)\n"),
            "bad.mln:3:11: expected each variable once after EXIST, found 'x' twice"
        );
        assert_eq!(
            err("t = {A}\nP(t)\n1 forall y, x , y P(x) v P(y)\n"),
            "bad.mln:3:17: expected each variable once after FORALL, found 'y' twice"
        );
    }

    #[test]
    fn an_overflowing_number_says_so() {
        assert_eq!(
            err("P\n1e309 P\n"),
            "bad.mln:2:1: expected a number of at most 1.8e308 in magnitude, found '1e309'"
        );
    }

    #[test]
    fn a_byte_order_mark_is_not_a_character_of_the_file() {
        let m = Mln::parse("\u{feff}t = {A}\nP(t)\n1 P(x)\n", "bom.mln").unwrap();
        let db = Database::parse("\u{feff}P(A)\n", "bom.db", &m).unwrap();
        assert_eq!(db.atoms().count(), 1);
        // columns on the first line count without it
        assert_eq!(
            err("\u{feff}t = {A} x\n"),
            "bad.mln:1:9: expected end of line after the type declaration, found 'x'"
        );
    }
}
