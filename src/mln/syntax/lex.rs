//! The lexer of both file kinds: a line at a time into tokens with their columns, after
//! block comments are blanked out and a byte-order mark is dropped, and the classes of
//! names (variables, constants, keywords).

use crate::mln::error::MlnError;

#[derive(Debug, Clone, PartialEq)]
pub(super) enum Tok {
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

pub(super) struct Line<'a> {
    file: &'a str,
    line: usize,
    toks: Vec<(Tok, usize)>,
    pub(super) pos: usize,
    end_col: usize,
}

/// What a token may be, for the error at a character that starts none.
const A_TOKEN: &str = "a name, a number or one of = { } ( ) , ! ^ v => <=> . +";

/// Splits one line into tokens, each with its column (1-based, in characters); `//` ends
/// the line.
pub(super) fn lex<'a>(file: &'a str, line: usize, text: &str) -> Result<Line<'a>, MlnError> {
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
    pub(super) fn peek(&self) -> &Tok {
        self.toks.get(self.pos).map(|t| &t.0).unwrap_or(&Tok::End)
    }
    pub(super) fn peek_at(&self, k: usize) -> &Tok {
        self.toks
            .get(self.pos + k)
            .map(|t| &t.0)
            .unwrap_or(&Tok::End)
    }
    pub(super) fn col(&self) -> usize {
        self.toks.get(self.pos).map(|t| t.1).unwrap_or(self.end_col)
    }
    pub(super) fn next(&mut self) -> Tok {
        let t = self.peek().clone();
        if self.pos < self.toks.len() {
            self.pos += 1;
        }
        t
    }
    pub(super) fn err(&self, expected: impl Into<String>) -> MlnError {
        MlnError::Parse {
            file: self.file.to_string(),
            line: self.line,
            col: self.col(),
            expected: expected.into(),
            found: self.peek().describe(),
        }
    }
    pub(super) fn err_at(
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
    pub(super) fn is_sym(&self, s: &str) -> bool {
        matches!(self.peek(), Tok::Sym(x) if *x == s)
    }
    pub(super) fn is_or(&self) -> bool {
        matches!(self.peek(), Tok::Ident(x) if x == "v")
    }
    pub(super) fn expect_sym(&mut self, s: &str) -> Result<(), MlnError> {
        if self.is_sym(s) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.err(format!("'{s}'")))
        }
    }
    pub(super) fn at_end(&self) -> bool {
        self.pos >= self.toks.len()
    }
}

/// Replaces every `/* ... */` comment by spaces (keeping its newlines), so that line and
/// column numbers of the rest are unchanged. `/*` inside a `//` comment starts nothing.
pub(super) fn blank_block_comments<'t>(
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
pub(super) fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

pub(super) fn is_var(s: &str) -> bool {
    s.chars().next().is_some_and(|c| c.is_ascii_lowercase())
}
pub(super) fn is_const(s: &str) -> bool {
    s.chars()
        .next()
        .is_some_and(|c| c.is_ascii_uppercase() || c.is_ascii_digit())
}
/// `Some(true)` for EXIST, `Some(false)` for FORALL, in any letter case (as Alchemy's lexer).
pub(super) fn quantifier(s: &str) -> Option<bool> {
    if s.eq_ignore_ascii_case("EXIST") {
        Some(true)
    } else if s.eq_ignore_ascii_case("FORALL") {
        Some(false)
    } else {
        None
    }
}

/// Words that cannot name a type, predicate or variable.
pub(super) fn is_keyword(s: &str) -> bool {
    s == "v" || quantifier(s).is_some()
}
