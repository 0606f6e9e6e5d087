//! The `.db` parser: one ground atom per line, checked against the MLN's declarations.

use super::lex::{Tok, blank_block_comments, is_const, lex, strip_bom};
use super::{check_arity, check_constant_type, parse_args};
use crate::mln::error::MlnError;
use crate::mln::model::Mln;

/// A ground atom of a `.db` file: predicate, arguments, truth, and its line.
pub(crate) type DbAtom = (String, Vec<String>, bool, usize);

/// Parses a `.db` file against the MLN's declarations, handing each atom to `take` as it
/// is read (so that a large file is never held twice, and `take` may refuse it).
pub(crate) fn parse_db(
    text: &str,
    file: &str,
    mln: &Mln,
    take: &mut dyn FnMut(DbAtom) -> Result<(), MlnError>,
) -> Result<(), MlnError> {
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
        take((pred, args, truth, i + 1))?;
    }
    Ok(())
}
