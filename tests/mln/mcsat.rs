//! MC-SAT against known answers with its default options: no bias, and a chain that moves.
//!
//! The single-atom model has a closed form: `1.5 Smokes(x) => Cancer(x)` with Smokes(Anna)
//! given leaves the clause Cancer(Anna) of weight 1.5, so P(Cancer(Anna)) = sigmoid(1.5) =
//! 0.817574. MC-SAT's chain on it is also known exactly: from Cancer true the clause is
//! re-selected with probability 1 - e^-1.5 = 0.777 (then the state stays), otherwise the
//! next state is uniform; from Cancer false the next state is uniform. Its lag-one
//! correlation is 0.388, so n samples have a standard deviation of about
//! sqrt(0.149 / n * 2.27): 0.0058 at the default n = 10000.

use sorter::mln::{Database, McSatOptions, Mln, infer_exact, mcsat};

const SIGMOID_1_5: f64 = 0.817_574_476_193_643_6;

fn single() -> (Mln, Database) {
    let m = Mln::parse(
        "Smokes(person)\nCancer(person)\n1.5 Smokes(x) => Cancer(x)\n",
        "s.mln",
    )
    .unwrap();
    let db = Database::parse("Smokes(Anna)\n", "s.db", &m).unwrap();
    (m, db)
}

#[test]
fn single_atom_default_options_are_unbiased() {
    let (m, db) = single();
    let exact = infer_exact(&m, &db, &["Cancer"], 10).unwrap()[0].1;
    assert!((exact - SIGMOID_1_5).abs() < 1e-12);
    let mut sum = 0.0;
    let mut worst: f64 = 0.0;
    for seed in 1..=20 {
        let opts = McSatOptions {
            seed,
            ..McSatOptions::default()
        };
        let p = mcsat(&m, &db, &["Cancer"], &opts).unwrap()[0].1;
        worst = worst.max((p - exact).abs());
        sum += p;
    }
    let mean = sum / 20.0;
    eprintln!("single atom, 20 seeds x default options: worst error {worst:.4}, mean {mean:.4}");
    // each run: 0.02 is 3.4 standard deviations; the mean of 20: 0.005 is 3.9
    assert!(worst < 0.02, "worst {worst}");
    assert!((mean - exact).abs() < 0.005, "mean {mean} vs {exact}");
}

#[test]
fn even_sample_steps_do_not_freeze_the_chain() {
    // a non-lazy SampleSAT flips the one free atom at every move, so an even number of
    // moves brings it back where it started: the chain never moved (marginal 0 or 1)
    let (m, db) = single();
    for steps in [1, 2, 100] {
        let opts = McSatOptions {
            sample_steps: steps,
            seed: 3,
            ..McSatOptions::default()
        };
        let p = mcsat(&m, &db, &["Cancer"], &opts).unwrap()[0].1;
        assert!((p - SIGMOID_1_5).abs() < 0.025, "{steps} steps: {p}");
    }
}

#[test]
fn many_independent_atoms_all_mix() {
    // 100 people who all smoke: 100 independent copies of the single-atom model. A
    // SampleSAT that must satisfy every selected clause at the end of one long walk almost
    // never succeeds here (about 78 clauses are selected at once), and then every atom keeps
    // its first value.
    let mut text = "Smokes(person)\nCancer(person)\n1.5 Smokes(x) => Cancer(x)\n".to_string();
    let mut ev = String::new();
    for i in 0..100 {
        ev.push_str(&format!("Smokes(P{i})\n"));
    }
    text.push('\n');
    let m = Mln::parse(&text, "many.mln").unwrap();
    let db = Database::parse(&ev, "many.db", &m).unwrap();
    let r = mcsat(&m, &db, &["Cancer"], &McSatOptions::default()).unwrap();
    let mean = r.iter().map(|x| x.1).sum::<f64>() / r.len() as f64;
    let worst = r
        .iter()
        .map(|x| (x.1 - SIGMOID_1_5).abs())
        .fold(0.0f64, f64::max);
    eprintln!("100 independent atoms: worst error {worst:.4}, mean {mean:.4}");
    // per atom 0.03 is 5 standard deviations; the mean of 100 atoms is within 0.005
    assert!(worst < 0.03, "worst {worst}");
    assert!((mean - SIGMOID_1_5).abs() < 0.005, "mean {mean}");
}

/// Friends and smokers on 50 people with 150 friendships (a fixed pseudo-random graph) and
/// 10 smokers in the evidence: too large for exact inference, and strongly coupled. The
/// "nobody else smokes" mode is about e^46 less probable than "everybody smokes", but a
/// chain started there never leaves it (a selected friendship ties a whole cluster).
fn coupled() -> (Mln, Database) {
    let m = Mln::parse(
        "Smokes(person)\nCancer(person)\nFriends(person, person)\n\
         1.5 Smokes(x) => Cancer(x)\n1.1 Friends(x, y) => (Smokes(x) <=> Smokes(y))\n",
        "sm50.mln",
    )
    .unwrap();
    let mut db = Database::new();
    let mut x: u64 = 12345;
    let mut next = |n: u64| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 33) % n
    };
    let mut pairs = std::collections::BTreeSet::new();
    while pairs.len() < 150 {
        let (a, b) = (next(50), next(50));
        if a != b {
            pairs.insert((a, b));
        }
    }
    for (a, b) in pairs {
        db.add("Friends", &[&format!("P{a}"), &format!("P{b}")], true)
            .unwrap();
    }
    for i in 0..50 {
        db.add("Friends", &[&format!("P{i}"), &format!("P{i}")], false)
            .unwrap();
        if i % 5 == 0 {
            db.add("Smokes", &[&format!("P{i}")], true).unwrap();
        }
    }
    (m, db)
}

#[test]
fn coupled_model_seeds_agree() {
    // MC-SAT starts from a MaxWalkSAT state, which lies in the dominant mode: every seed
    // then finds it (started at random, seeds 7 and 8 stay in the other mode, where the
    // mean of Smokes is 0.28)
    let (m, db) = coupled();
    let run = |seed| {
        let opts = McSatOptions {
            samples: 2000,
            burn_in: 200,
            seed,
            ..McSatOptions::default()
        };
        mcsat(&m, &db, &["Smokes", "Cancer"], &opts).unwrap()
    };
    let first = run(1);
    for seed in 1..=8 {
        let r = run(seed);
        let smokes = r
            .iter()
            .filter(|(g, _)| g.pred == "Smokes")
            .map(|x| x.1)
            .sum::<f64>()
            / 50.0;
        let worst = r
            .iter()
            .zip(&first)
            .map(|(x, y)| (x.1 - y.1).abs())
            .fold(0.0f64, f64::max);
        eprintln!(
            "coupled, seed {seed}: mean of Smokes {smokes:.3}, largest difference to seed 1 {worst:.4}"
        );
        assert!(smokes > 0.9, "seed {seed}: mean of Smokes {smokes}");
        assert!(worst < 0.1, "seed {seed}: differs from seed 1 by {worst}");
    }
}
