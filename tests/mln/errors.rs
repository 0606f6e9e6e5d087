//! Every syntax or type error is one line `file:line:col: expected ..., found ...`.

use sorter::mln::{Database, Mln, MlnError};

fn err(text: &str) -> String {
    let e = Mln::parse(text, "bad.mln").unwrap_err();
    let s = e.to_string();
    assert!(!s.contains('\n'), "multi-line: {s}");
    s
}

#[test]
fn unknown_character() {
    assert_eq!(
        err("P(t)\n1 P(x) & P(y)\n"),
        "bad.mln:2:8: expected a name, a number or one of = { } ( ) , ! ^ v => <=> . +, found '&'"
    );
}

#[test]
fn undeclared_predicate_in_formula() {
    assert_eq!(
        err("P(t)\n1 P(x) => Q(x)\n"),
        "bad.mln:2:11: expected a declared predicate, found 'Q'"
    );
}

#[test]
fn wrong_arity() {
    assert_eq!(
        err("P(t, t)\n1 P(x)\n"),
        "bad.mln:2:3: expected 2 argument(s) for 'P', found 1"
    );
}

#[test]
fn type_mismatch_of_variable() {
    assert_eq!(
        err("P(t)\nC(t, color)\n1 C(x, x)\n"),
        "bad.mln:3:8: expected an argument of type 'color' for 'C', found variable 'x' of type 't'"
    );
}

#[test]
fn constant_of_wrong_type() {
    assert_eq!(
        err("t = {O1}\ncolor = {Red}\nC(t, color)\n1 C(Red, c)\n"),
        "bad.mln:4:5: expected a constant of type 't' for 'C', found 'Red' of type 'color'"
    );
}

#[test]
fn unbalanced_parenthesis() {
    assert_eq!(
        err("P(t)\n1 (P(x) ^ P(y)\n"),
        "bad.mln:2:15: expected ')', found end of line"
    );
}

#[test]
fn missing_operand() {
    assert_eq!(
        err("P(t)\n1 P(x) ^\n"),
        "bad.mln:2:9: expected an atom, '!' or '(', found end of line"
    );
}

#[test]
fn weight_and_dot() {
    assert_eq!(
        err("P(t)\n1 P(x).\n"),
        "bad.mln:2:1: expected either a weight or a trailing '.', found both"
    );
}

#[test]
fn bad_type_declaration() {
    assert_eq!(
        err("t = {O1, o2}\n"),
        "bad.mln:1:10: expected a capitalised constant, found 'o2'"
    );
    assert_eq!(err("t = O1\n"), "bad.mln:1:5: expected '{', found 'O1'");
}

#[test]
fn two_functional_args() {
    assert_eq!(
        err("P(t!, t!)\n"),
        "bad.mln:1:8: expected at most one '!' per predicate, found '!'"
    );
}

#[test]
fn plus_needs_declared_constants() {
    assert_eq!(
        err("P(t)\n1 P(+x)\n"),
        "bad.mln:2:5: expected a '+' variable whose type declares its constants (type 't'), found '+x'"
    );
}

#[test]
fn plus_expands_one_formula_per_constant() {
    let m = Mln::parse(
        "color = {Red, Blue}\nt = {O1}\nC(t, color)\nG(t)\n0.5 C(x, +c) => G(x)\n",
        "p.mln",
    )
    .unwrap();
    let fs: Vec<String> = m.formulas().iter().map(|f| f.to_string()).collect();
    assert_eq!(fs, vec!["0.5 C(x,Red) => G(x)", "0.5 C(x,Blue) => G(x)"]);
}

#[test]
fn db_errors() {
    let m = Mln::parse("t = {O1}\ncolor = {Red}\nC(t, color)\nG(t)\n", "ok.mln").unwrap();
    let e = |s: &str| Database::parse(s, "bad.db", &m).unwrap_err().to_string();
    assert_eq!(
        e("G(O1)\nH(O1)\n"),
        "bad.db:2:1: expected a declared predicate, found 'H'"
    );
    assert_eq!(
        e("C(O1)\n"),
        "bad.db:1:1: expected 2 argument(s) for 'C', found 1"
    );
    assert_eq!(
        e("G(x)\n"),
        "bad.db:1:3: expected a capitalised constant, found 'x'"
    );
    assert_eq!(
        e("C(Red, Red)\n"),
        "bad.db:1:3: expected a constant of type 't' for 'C', found 'Red' of type 'color'"
    );
    assert_eq!(
        e("G(O1) G(O1)\n"),
        "bad.db:1:7: expected end of line after the ground atom, found 'G'"
    );
    assert!(matches!(
        Database::parse("G(O1", "bad.db", &m),
        Err(MlnError::Parse {
            line: 1,
            col: 5,
            ..
        })
    ));
}

#[test]
fn zero_arity_and_comments() {
    let m = Mln::parse(
        "// a comment\nisCarrying\nPickup()\n1.5 isCarrying => !Pickup // trailing\n",
        "z.mln",
    )
    .unwrap();
    assert_eq!(m.formulas()[0].to_string(), "1.5 isCarrying => !Pickup");
    assert!(m.predicates().iter().all(|p| p.args.is_empty()));
    let db = Database::parse("isCarrying\n!Pickup()\n", "z.db", &m).unwrap();
    assert_eq!(db.len(), 2);
}

#[test]
fn quantifiers_parse_and_print() {
    let m = Mln::parse(
        "t = {A, B}\nP(t)\nR(t, t)\n1 EXIST y R(x, y)\nFORALL x, y (R(x, y) => P(x)).\n",
        "q.mln",
    )
    .unwrap();
    assert_eq!(m.formulas()[0].to_string(), "1 EXIST y R(x,y)");
    assert_eq!(m.formulas()[1].to_string(), "FORALL x,y (R(x,y) => P(x)).");
    assert_eq!(Mln::parse(&m.to_alchemy(), "q2.mln").unwrap(), m);
}

#[test]
fn block_comments_keep_positions() {
    // a block comment may span lines; what follows it keeps its line and column
    let m = Mln::parse(
        "/* header\n   comment */ P(t)\nQ(t) /* inline */\n1 P(x) /* mid */ => Q(x) // tail /* not a block\n",
        "c.mln",
    )
    .unwrap();
    assert_eq!(m.formulas()[0].to_string(), "1 P(x) => Q(x)");
    assert_eq!(
        err("/* x\n */ P(t)\n1 P(x) /* y */ & P(y)\n"),
        "bad.mln:3:16: expected a name, a number or one of = { } ( ) , ! ^ v => <=> . +, found '&'"
    );
    assert_eq!(
        err("P(t)\n1 P(x) /* never closed\n"),
        "bad.mln:2:8: expected '*/' closing this comment, found end of file"
    );
    let db = Database::parse("/* evidence */ P(A)\n/* !P(B) */\n", "c.db", &m).unwrap();
    assert_eq!(db.len(), 1);
}

#[test]
fn quantifiers_in_any_case() {
    // Alchemy's lexer reads EXIST / FORALL in any letter case; we print them upper case
    let m = Mln::parse(
        "t = {A}\nR(t, t)\n1 exist y R(x, y)\nForAll x R(x, x).\n",
        "q.mln",
    )
    .unwrap();
    assert_eq!(m.formulas()[0].to_string(), "1 EXIST y R(x,y)");
    assert_eq!(m.formulas()[1].to_string(), "FORALL x R(x,x).");
}

#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    let deep = format!("P(t)\n1 {}P(x)\n", "!".repeat(100_000));
    let e = err(&deep);
    assert!(e.starts_with("bad.mln:2:"), "{e}");
    assert!(e.contains("at most 256 nested"), "{e}");
    let parens = format!("P(t)\n1 {}P(x){}\n", "(".repeat(5000), ")".repeat(5000));
    assert!(err(&parens).contains("at most 256 nested"));
    // 200 levels are fine
    let ok = format!("P(t)\n1 {}P(x){}\n", "(".repeat(200), ")".repeat(200));
    assert!(Mln::parse(&ok, "ok.mln").is_ok());
}

#[test]
fn zero_arity_declarations_print_bare() {
    // Alchemy's grammar declares a propositional predicate without parentheses
    let m = Mln::parse("Pickup()\nisCarrying\n1 isCarrying => !Pickup\n", "z.mln").unwrap();
    let text = m.to_alchemy();
    assert!(text.starts_with("Pickup\nisCarrying\n"), "{text}");
    assert_eq!(Mln::parse(&text, "z2.mln").unwrap(), m);
}

#[test]
fn declaration_order_survives_printing() {
    // the type created by P's declaration comes first; printing must not move `b` ahead
    let m = Mln::parse("P(a)\nb = {X, Y}\nQ(b, a)\n1 Q(X, y) => P(y)\n", "o.mln").unwrap();
    let text = m.to_alchemy();
    assert_eq!(
        text, "P(a)\nb = {X, Y}\nQ(b, a)\n\n1 Q(X,y) => P(y)\n",
        "{text}"
    );
    assert_eq!(Mln::parse(&text, "o2.mln").unwrap(), m);
}

#[test]
fn unused_quantified_variable() {
    // a quantified variable that its formula never uses has no type: an error at its column
    assert_eq!(
        err("t = {A}\nP(t)\n1 EXIST y P(x)\n"),
        "bad.mln:3:9: expected a use of 'y' in the formula it quantifies, found none"
    );
    // rebound inside: the outer y is unused
    assert_eq!(
        err("t = {A}\nR(t, t)\nP(t)\nFORALL x, y (EXIST y R(x, y)) => P(x).\n"),
        "bad.mln:4:11: expected a use of 'y' in the formula it quantifies, found none"
    );
}

#[test]
fn control_characters_found_are_escaped() {
    assert_eq!(
        err("P(t)\n1 P(x) \u{1b}[2J\n"),
        "bad.mln:2:8: expected a name, a number or one of = { } ( ) , ! ^ v => <=> . +, found '\\u{1b}'"
    );
    assert_eq!(
        err("P(t)\n1 P(x)\0\n"),
        "bad.mln:2:7: expected a name, a number or one of = { } ( ) , ! ^ v => <=> . +, found '\\0'"
    );
    let m = Mln::parse("P(t)\n", "m.mln").unwrap();
    let e = Database::parse("P(A)\n\u{1b}P(B)\n", "e.db", &m).unwrap_err();
    assert!(e.to_string().starts_with("e.db:2:1: "), "{e}");
    assert!(e.to_string().ends_with("found '\\u{1b}'"), "{e}");
}

/// An MLN with a functional block `G(x, y!)`, and a database read from `file`.
fn block(db: &str, file: &str) -> (Mln, Database) {
    let mln = Mln::parse("P(t)\nG(t, t!)\n1 P(x) => G(x, x)\n", "g.mln").unwrap();
    let db = Database::parse(db, file, &mln).unwrap();
    (mln, db)
}

/// Why exact inference of G refuses `db`.
fn exact_error(mln: &Mln, db: &Database) -> String {
    sorter::mln::infer_exact(mln, db, &["G"], 1 << 20)
        .unwrap_err()
        .to_string()
}

#[test]
fn a_contradicted_functional_block_is_shown_at_its_evidence_lines() {
    let (mln, db) = block("P(A)\nG(A,A)\nG(A,B)\n", "two.db");
    assert_eq!(
        exact_error(&mln, &db),
        "two.db:3: inconsistent: two true atoms in the functional block of G(A,·): G(A,A) at two.db:2, G(A,B) at two.db:3"
    );
    let (mln, db) = block("P(A)\n!G(A,A)\n", "none.db");
    assert_eq!(
        exact_error(&mln, &db),
        "none.db:2: inconsistent: every atom false in the functional block of G(A,·): G(A,A) at none.db:2"
    );
    // several evidence files in one keep where each atom came from
    let (_, first) = block("P(A)\nG(A,A)\n", "first.db");
    let (_, second) = block("// the second\nG(A,B)\n", "second.db");
    let mut both = Database::new();
    both.merge(&first);
    both.merge(&second);
    assert_eq!(
        exact_error(&mln, &both),
        "second.db:2: inconsistent: two true atoms in the functional block of G(A,·): G(A,A) at first.db:2, G(A,B) at second.db:2"
    );
}

#[test]
fn a_training_database_that_breaks_a_functional_block_is_shown_at_its_line() {
    use sorter::mln::{WeightOptions, learn_weights};
    let (mln, db) = block("P(A)\n!G(A,A)\n", "t.db");
    let e = learn_weights(&mln, &[db], &["G"], &WeightOptions::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "t.db:2: inconsistent: training database t.db: expected exactly one true atom in the functional block, found 0, at G(A,A)"
    );
}

#[test]
fn a_formula_structure_learning_cannot_take_is_named_at_its_line() {
    use sorter::mln::{StructureOptions, learn_structure};
    let mln = Mln::parse("P(t)\nQ(t)\n\n1 P(x) ^ Q(x)\n", "s.mln").unwrap();
    let db = Database::parse("P(A)\nQ(A)\n", "s.db", &mln).unwrap();
    let e = learn_structure(&mln, &[db], &["Q"], &StructureOptions::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "s.mln:4: structure learning needs every given formula that mentions a query predicate to be a clause with one query literal, found `P(x) ^ Q(x)`"
    );
}

/// A database is refused at the line whose atom takes its estimated memory (the text
/// read, then each atom as it is read) past the cap, before the atom is kept; under the
/// cap it is read whole, and the default cap is 1 GB.
#[test]
fn a_database_past_its_memory_cap_is_refused_at_its_line() {
    let m = Mln::parse("t = {O1}\nG(t)\nR(t,t)\n", "m.mln").unwrap();
    let text: String = (0..1000).map(|i| format!("R(A{i:03},B{i:03})\n")).collect();
    let whole = Database::parse_within(&text, "big.db", &m, 1e9).unwrap();
    assert_eq!(whole.len(), 1000);
    // every atom has names of the same lengths, so the same estimate: the cap that the
    // first 400 fit in leaves no room for the 401st
    let first: String = text.lines().take(400).map(|l| format!("{l}\n")).collect();
    let part = Database::parse(&first, "part.db", &m).unwrap();
    let cap = text.len() as f64 + part.memory_estimate() + 1.0;
    let e = Database::parse_within(&text, "big.db", &m, cap)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(
            "big.db:401: evidence refused: 401 atoms with the text read would take about "
        ),
        "{e}"
    );
    assert!(e.ends_with("; list fewer atoms"), "{e}");
    assert!(
        part.memory_estimate() > 400.0 * 100.0,
        "{}",
        part.memory_estimate()
    );
    assert_eq!(sorter::mln::MAX_DATABASE_BYTES, 1e9);
}
