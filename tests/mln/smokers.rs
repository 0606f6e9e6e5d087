//! The textbook smokers MLN (Richardson & Domingos 2006), exact and MC-SAT.

use sorter::mln::{CompiledQuery, Database, GroundAtom, McSatOptions, Mln, infer_exact, mcsat};

const MLN: &str = "// friends and smokers
person = {Anna, Bob, Chris, Daniel}
Smokes(person)
Cancer(person)
Friends(person, person)
1.5 Smokes(x) => Cancer(x)
1.1 Friends(x, y) => (Smokes(x) <=> Smokes(y))
";

const DB: &str = "Friends(Anna, Bob)
Friends(Bob, Anna)
Friends(Bob, Chris)
Friends(Chris, Bob)
Smokes(Anna)
";

fn p(r: &[(GroundAtom, f64)], a: &str) -> f64 {
    r.iter().find(|(x, _)| x.to_string() == a).unwrap().1
}

#[test]
fn smokers_exact_and_mcsat() {
    let m = Mln::parse(MLN, "smokers.mln").unwrap();
    let db = Database::parse(DB, "smokers.db", &m).unwrap();
    let r = infer_exact(&m, &db, &["Smokes", "Cancer"], 1 << 16).unwrap();
    // Smokes(Anna) is evidence; Cancer(Anna) sits alone with it: sigmoid(1.5)
    assert_eq!(p(&r, "Smokes(Anna)"), 1.0);
    assert!((p(&r, "Cancer(Anna)") - 1.0 / (1.0 + (-1.5f64).exp())).abs() < 1e-12);
    // Daniel has no friends: worlds (S,C) weigh e^1.5, e^1.5, 1, e^1.5, so
    // P(S) = (1 + e^1.5)/(3e^1.5 + 1) and P(C) = 2e^1.5/(3e^1.5 + 1)
    let e = 1.5f64.exp();
    assert!((p(&r, "Smokes(Daniel)") - (1.0 + e) / (3.0 * e + 1.0)).abs() < 1e-12);
    assert!((p(&r, "Cancer(Daniel)") - 2.0 * e / (3.0 * e + 1.0)).abs() < 1e-12);
    // qualitative: a friend of a smoker smokes more likely than a loner, and the effect
    // weakens along the chain Anna - Bob - Chris
    let (sb, sc, sd) = (
        p(&r, "Smokes(Bob)"),
        p(&r, "Smokes(Chris)"),
        p(&r, "Smokes(Daniel)"),
    );
    assert!(sb > sc && sc > sd, "{sb} {sc} {sd}");
    assert!(p(&r, "Cancer(Bob)") > p(&r, "Cancer(Daniel)"));
    // MC-SAT within 0.02 of exact on every atom
    let opts = McSatOptions {
        samples: 20000,
        burn_in: 500,
        seed: 42,
        ..McSatOptions::default()
    };
    let s = mcsat(&m, &db, &["Smokes", "Cancer"], &opts).unwrap();
    let mut worst: f64 = 0.0;
    for ((a, x), (b, y)) in r.iter().zip(&s) {
        assert_eq!(a, b);
        worst = worst.max((x - y).abs());
        assert!((x - y).abs() < 0.02, "{a}: exact {x} mcsat {y}");
    }
    eprintln!("smokers: MC-SAT (20000 samples) max abs error vs exact = {worst:.4}");
    // same seed, same answer
    assert_eq!(s, mcsat(&m, &db, &["Smokes", "Cancer"], &opts).unwrap());
    // the compiled query falls back to exact enumeration here (two query literals per clause)
    let cq = CompiledQuery::new(&m, &["Smokes", "Cancer"]).unwrap();
    assert!(!cq.is_fast());
    assert_eq!(cq.marginals(&db).unwrap(), r);
}

#[test]
fn smokers_map() {
    // MAP: Anna smokes (evidence); the friendship formula pulls Bob and Chris to smoke,
    // everyone who smokes gets cancer; Daniel (no friends) is best off not smoking
    // (cost 0 either way for Smokes(Daniel) = false and Cancer(Daniel) free: both
    // assignments with !Smokes(Daniel) cost 0, so only the others are asserted).
    use sorter::mln::{MaxWalkSatOptions, map_maxwalksat};
    let m = Mln::parse(MLN, "smokers.mln").unwrap();
    let db = Database::parse(DB, "smokers.db", &m).unwrap();
    let (state, cost) = map_maxwalksat(
        &m,
        &db,
        &["Smokes", "Cancer"],
        &MaxWalkSatOptions::default(),
    )
    .unwrap();
    let t = |a: &str| state.iter().find(|(x, _)| x.to_string() == a).unwrap().1;
    assert_eq!(cost, 0.0);
    for a in [
        "Smokes(Anna)",
        "Smokes(Bob)",
        "Smokes(Chris)",
        "Cancer(Anna)",
        "Cancer(Bob)",
        "Cancer(Chris)",
    ] {
        assert!(t(a), "{a}");
    }
    assert!(!t("Smokes(Daniel)") || t("Cancer(Daniel)"));
}
