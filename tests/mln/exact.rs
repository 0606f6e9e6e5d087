//! Exact inference against hand-computed answers.

use sorter::mln::{CompiledQuery, Database, Mln, infer_exact};

fn p(res: &[(sorter::mln::GroundAtom, f64)], atom: &str) -> f64 {
    res.iter()
        .find(|(a, _)| a.to_string() == atom)
        .unwrap_or_else(|| panic!("no {atom}"))
        .1
}

const SMOKE1: &str = "person = {A}\nSmokes(person)\nCancer(person)\n1.5 Smokes(x) => Cancer(x)\n";

#[test]
fn implication_with_evidence() {
    // Smokes(A) given: Cancer(A) true satisfies the formula (weight e^1.5), false does not (1):
    // P = e^1.5 / (e^1.5 + 1) = 0.817574
    let m = Mln::parse(SMOKE1, "s.mln").unwrap();
    let db = Database::parse("Smokes(A)\n", "s.db", &m).unwrap();
    let r = infer_exact(&m, &db, &["Cancer"], 1000).unwrap();
    assert!((p(&r, "Cancer(A)") - 0.817574).abs() < 1e-6);
    // closed world: with no evidence Smokes(A) is false, the formula always holds: 0.5
    let r = infer_exact(&m, &Database::new(), &["Cancer"], 1000).unwrap();
    assert!((p(&r, "Cancer(A)") - 0.5).abs() < 1e-12);
    let cq = CompiledQuery::new(&m, &["Cancer"]).unwrap();
    assert!(cq.is_fast());
    assert!((p(&cq.marginals(&db).unwrap(), "Cancer(A)") - 0.817574).abs() < 1e-6);
}

#[test]
fn two_query_predicates() {
    // worlds (S,C): 00 -> e^1.5, 01 -> e^1.5, 10 -> 1, 11 -> e^1.5; Z = 3e^1.5 + 1
    // P(S) = (1 + e^1.5)/Z = 0.410502..., P(C) = 2e^1.5/Z = 0.6436...
    let m = Mln::parse(SMOKE1, "s.mln").unwrap();
    let r = infer_exact(&m, &Database::new(), &["Smokes", "Cancer"], 1000).unwrap();
    let e = 1.5f64.exp();
    let z = 3.0 * e + 1.0;
    assert!((p(&r, "Smokes(A)") - (1.0 + e) / z).abs() < 1e-12);
    assert!((p(&r, "Cancer(A)") - 2.0 * e / z).abs() < 1e-12);
}

#[test]
fn functional_block_softmax() {
    // Goto(thing!) over {A,B,C}: one atom true. Scores: A gets 1 (unit clause Goto(A))
    // plus 2 (Red(A) => Goto(A)); B gets 2 (Red(B)); C gets 0. P(A) = e^3/(e^3+e^2+1).
    let text = "thing = {A, B, C}\nGoto(thing!)\nRed(thing)\n1 Goto(A)\n2 Red(x) => Goto(x)\n";
    let m = Mln::parse(text, "g.mln").unwrap();
    let db = Database::parse("Red(A)\nRed(B)\n", "g.db", &m).unwrap();
    let z = 3f64.exp() + 2f64.exp() + 1.0;
    let r = infer_exact(&m, &db, &["Goto"], 1000).unwrap();
    assert!((p(&r, "Goto(A)") - 3f64.exp() / z).abs() < 1e-12);
    assert!((p(&r, "Goto(C)") - 1.0 / z).abs() < 1e-12);
    let cq = CompiledQuery::new(&m, &["Goto"]).unwrap();
    let r2 = cq.marginals(&db).unwrap();
    for ((a, x), (b, y)) in r.iter().zip(&r2) {
        assert_eq!(a, b);
        assert!((x - y).abs() < 1e-12);
    }
    // a database with its own constants: D joins the domain
    let db = Database::parse("Red(D)\n", "g.db", &m).unwrap();
    let r = cq.marginals(&db).unwrap();
    assert_eq!(r.len(), 4);
    let z = 1f64.exp() + 2.0 + 2f64.exp();
    assert!((p(&r, "Goto(D)") - 2f64.exp() / z).abs() < 1e-12);
}

#[test]
fn refuses_naming_mcsat() {
    let m = Mln::parse(
        "t = {A,B,C,D,E,F,G,H,I,J,K}\nP(t)\nQ(t)\n1 P(x) ^ P(y) => Q(x)\n",
        "x.mln",
    )
    .unwrap();
    let e = infer_exact(&m, &Database::new(), &["P", "Q"], 1000).unwrap_err();
    assert!(e.to_string().contains("MC-SAT"), "{e}");
    assert!(e.to_string().contains(": 4194304 worlds"), "{e}");
    // 200 atoms in one component: 2^200 worlds, not a saturated u128
    let consts: Vec<String> = (1..=200).map(|i| format!("C{i}")).collect();
    let text = format!("t = {{{}}}\nP(t)\n1 P(x) => P(y)\n", consts.join(","));
    let m = Mln::parse(&text, "big.mln").unwrap();
    let e = infer_exact(&m, &Database::new(), &["P"], 1 << 20).unwrap_err();
    assert_eq!(
        e.to_string(),
        "exact inference refused: 2^200 worlds in one component exceed the limit of 1048576; use MC-SAT (-ms) instead"
    );
    // a functional block is one variable with a value per atom
    let m = Mln::parse(&format!("{text}F(t!)\n1 F(x) => P(x)\n"), "f.mln").unwrap();
    let e = infer_exact(&m, &Database::new(), &["P", "F"], 1 << 20).unwrap_err();
    assert!(
        e.to_string().contains("refused: 2^200 x 200^1 worlds"),
        "{e}"
    );
}

#[test]
fn hard_formula_forbids() {
    // isCarrying => !Pickup. with isCarrying true: Pickup impossible.
    let m = Mln::parse(
        "isCarrying\nPickup\n2 Pickup\nisCarrying => !Pickup.\n",
        "h.mln",
    )
    .unwrap();
    let db = Database::parse("isCarrying\n", "h.db", &m).unwrap();
    let r = infer_exact(&m, &db, &["Pickup"], 10).unwrap();
    assert_eq!(p(&r, "Pickup"), 0.0);
    let r = infer_exact(&m, &Database::new(), &["Pickup"], 10).unwrap();
    assert!((p(&r, "Pickup") - 1.0 / (1.0 + (-2f64).exp())).abs() < 1e-12);
    let cq = CompiledQuery::new(&m, &["Pickup"]).unwrap();
    assert_eq!(p(&cq.marginals(&db).unwrap(), "Pickup"), 0.0);
}

#[test]
fn weights_that_sum_past_the_largest_float_give_no_nan() {
    // two formulas of weight 1e308 true together when P(A): the world's log-weight is +inf,
    // the other's 0; all the mass goes to P(A) (it was NaN)
    let m = Mln::parse("t = {A}\nP(t)\n1e308 P(x)\n1e308 P(x) v P(x)\n", "big.mln").unwrap();
    let r = infer_exact(&m, &Database::new(), &["P"], 1000).unwrap();
    assert_eq!(p(&r, "P(A)"), 1.0);
}
