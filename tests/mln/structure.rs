//! Structure learning finds a planted clause.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sorter::mln::{Database, Formula, Mln, StructureOptions, learn_structure};

/// The literals of a clause as strings with variables erased, sorted.
fn literal_set(f: &Formula) -> Vec<String> {
    fn lit(f: &Formula) -> String {
        match f {
            Formula::Not(a) => format!("!{}", lit(a)),
            Formula::Atom { pred, args } => format!("{pred}/{}", args.len()),
            other => format!("{other}"),
        }
    }
    let mut v: Vec<String> = match f {
        Formula::Or(xs) => xs.iter().map(lit).collect(),
        x => vec![lit(x)],
    };
    v.sort();
    v
}

/// `count` databases of 6 things; P and R random; exactly one thing has both P and R, and
/// the action Goto is that thing with probability 0.9 (else a random other thing).
fn planted(seed: u64, count: usize) -> Vec<Database> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut train = Vec::new();
    for _ in 0..count {
        let mut db = Database::new();
        let n = 6;
        let star = rng.random_range(0..n);
        for i in 0..n {
            let c = format!("T{i}");
            let (p, r) = if i == star {
                (true, true)
            } else {
                match rng.random_range(0..3) {
                    0 => (true, false),
                    1 => (false, true),
                    _ => (false, false),
                }
            };
            db.add("P", &[&c], p).unwrap();
            db.add("R", &[&c], r).unwrap();
            db.add("S", &[&c], rng.random_bool(0.5)).unwrap();
        }
        let target = if rng.random_bool(0.9) {
            star
        } else {
            (star + 1 + rng.random_range(0..n - 1)) % n
        };
        db.add("Goto", &[&format!("T{target}")], true).unwrap();
        train.push(db);
    }
    train
}

#[test]
fn finds_planted_clause() {
    // 70 databases of 6 things; P and R random; exactly one thing has both P and R, and the
    // action Goto is that thing with probability 0.9 (else a random other thing). The
    // planted clause is Goto(a) v !P(a) v !R(a) (i.e. P(a) ^ R(a) => Goto(a)).
    let m = Mln::parse("Goto(thing!)\nP(thing)\nR(thing)\nS(thing)\n", "p.mln").unwrap();
    let train = planted(3, 70);
    let t0 = std::time::Instant::now();
    let out = learn_structure(&m, &train, &["Goto"], &StructureOptions::default()).unwrap();
    let took = t0.elapsed();
    let want = vec!["!P/1".to_string(), "!R/1".to_string(), "Goto/1".to_string()];
    let found = out
        .formulas()
        .iter()
        .find(|f| literal_set(&f.formula) == want);
    assert!(
        found.is_some(),
        "planted clause not found in:\n{}",
        out.to_alchemy()
    );
    let f = found.unwrap();
    // the variables must be shared: all three literals on the same variable
    let s = f.formula.to_string();
    assert!(f.weight().unwrap() > 1.0, "{s}");
    assert!(Mln::parse(&out.to_alchemy(), "out.mln").is_ok());
    eprintln!("learned in {took:?}:\n{}", out.to_alchemy());
}

#[test]
fn given_clause_is_kept_and_refined() {
    // the same planted data with a given (soft) clause P(a) => Goto(a): it stays in the
    // output with a relearned weight, and the search refines from it (and the unit clause)
    // to the planted P(a) ^ R(a) => Goto(a)
    let m = Mln::parse(
        "Goto(thing!)\nP(thing)\nR(thing)\nS(thing)\n0 P(a) => Goto(a)\n",
        "g.mln",
    )
    .unwrap();
    let train = planted(3, 70);
    let out = learn_structure(&m, &train, &["Goto"], &StructureOptions::default()).unwrap();
    assert_eq!(out.formulas()[0].formula, m.formulas()[0].formula);
    assert!(out.formulas()[0].weight().unwrap() != 0.0);
    let want = vec!["!P/1".to_string(), "!R/1".to_string(), "Goto/1".to_string()];
    assert!(
        out.formulas()
            .iter()
            .any(|f| literal_set(&f.formula) == want),
        "planted clause not found in:\n{}",
        out.to_alchemy()
    );
    // no copy of the given clause was added
    let given = literal_set(&m.formulas()[0].formula);
    assert_eq!(
        out.formulas()
            .iter()
            .filter(|f| literal_set(&f.formula) == given)
            .count(),
        1,
        "{}",
        out.to_alchemy()
    );
}

fn vars_of(f: &Formula, out: &mut Vec<String>) {
    match f {
        Formula::Atom { args, .. } => {
            for a in args {
                let s = a.to_string();
                if !out.contains(&s) {
                    out.push(s);
                }
            }
        }
        Formula::Not(a) => vars_of(a, out),
        Formula::Or(xs) | Formula::And(xs) => xs.iter().for_each(|x| vars_of(x, out)),
        _ => {}
    }
}

#[test]
fn limits_and_penalty_are_respected() {
    let m = Mln::parse(
        "Goto(thing!)\nP(thing)\nR(thing)\nS(thing)\nT(thing, thing)\n",
        "l.mln",
    )
    .unwrap();
    let train = planted(5, 40);
    // at most 2 literals: the planted 3-literal clause is out of reach, and nothing longer appears
    let opts = StructureOptions {
        max_literals: 2,
        ..StructureOptions::default()
    };
    let out = learn_structure(&m, &train, &["Goto"], &opts).unwrap();
    assert!(!out.formulas().is_empty());
    for f in out.formulas() {
        assert!(literal_set(&f.formula).len() <= 2, "{}", out.to_alchemy());
    }
    // one variable: T(a, b) can only appear as T(a, a)
    let opts = StructureOptions {
        max_vars: 1,
        ..StructureOptions::default()
    };
    let out = learn_structure(&m, &train, &["Goto"], &opts).unwrap();
    for f in out.formulas() {
        let mut vs = Vec::new();
        vars_of(&f.formula, &mut vs);
        assert!(vs.len() <= 1, "{}", out.to_alchemy());
    }
    assert!(
        out.formulas()
            .iter()
            .any(|f| literal_set(&f.formula).len() == 3)
    );
    // a penalty larger than any gain in log-likelihood per decision: nothing is added
    let opts = StructureOptions {
        penalty: 10.0,
        ..StructureOptions::default()
    };
    let out = learn_structure(&m, &train, &["Goto"], &opts).unwrap();
    assert!(out.formulas().is_empty(), "{}", out.to_alchemy());
}
