//! Lexer and parsers for Alchemy `.mln` and `.db` files. Alchemy files are line oriented:
//! every declaration, formula or ground atom sits on one line, so we lex and parse a line
//! at a time and every error points at `file:line:col`. Comments are `// to end of line`
//! and `/* ... */` (which may span lines; it is blanked out first, so columns stay right).
//! `lex` reads tokens, `mln_file` and `db_file` parse the two kinds of file, and the
//! argument lists and checks of an atom, which both read, are here.

mod db_file;
mod lex;
mod mln_file;

pub(crate) use db_file::parse_db;

use super::error::MlnError;
use super::model::TypeDecl;
use lex::Line;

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

#[cfg(test)]
mod tests {
    use crate::mln::{Database, Mln, infer_exact};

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
