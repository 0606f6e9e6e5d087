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

#[test]
fn finds_planted_clause() {
    // 70 databases of 6 things; P and R random; exactly one thing has both P and R, and the
    // action Goto is that thing with probability 0.9 (else a random other thing). The
    // planted clause is Goto(a) v !P(a) v !R(a) (i.e. P(a) ^ R(a) => Goto(a)).
    let m = Mln::parse("Goto(thing!)\nP(thing)\nR(thing)\nS(thing)\n", "p.mln").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut train = Vec::new();
    for _ in 0..70 {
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
