//! Weight learning against known answers.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sorter::mln::{Database, Mln, WeightMethod, WeightOptions, infer_exact, learn_weights};

fn weak(method: WeightMethod) -> WeightOptions {
    WeightOptions {
        method,
        prior_sd: Some(1000.0),
        ..WeightOptions::default()
    }
}

/// The single formula `A(x)` over 10 constants, 7 of them true in the one database.
fn seven_of_ten() -> (Mln, Database) {
    let m = Mln::parse(
        "t = {C0,C1,C2,C3,C4,C5,C6,C7,C8,C9}\nA(t)\n0 A(x)\n",
        "a.mln",
    )
    .unwrap();
    let mut db = Database::new();
    for i in 0..7 {
        db.add("A", &[&format!("C{i}")], true).unwrap();
    }
    (m, db)
}

#[test]
fn single_formula_matches_log_odds() {
    // one formula A(x) over n = 10 constants with k = 7 true: the likelihood is
    // prod sigmoid(w)^k (1 - sigmoid(w))^(n-k), maximised at w = ln(k/(n-k)) = ln(7/3).
    let (m, db) = seven_of_ten();
    let want = (7.0f64 / 3.0).ln();
    for method in [WeightMethod::Discriminative, WeightMethod::Generative] {
        let out = learn_weights(&m, std::slice::from_ref(&db), &["A"], &weak(method)).unwrap();
        let w = out.formulas()[0].weight().unwrap();
        assert!((w - want).abs() < 1e-3, "{method:?}: {w} vs {want}");
    }
}

fn sample_joint(rng: &mut ChaCha8Rng, n: usize, w1: f64, w2: f64) -> Database {
    // exact sample of the MLN {w1 Q(x); w2 E(x) => Q(x)}: each constant's pair (E,Q) is
    // independent with weights (0,0): e^w2, (0,1): e^(w1+w2), (1,0): 1, (1,1): e^(w1+w2)
    let ws = [w2.exp(), (w1 + w2).exp(), 1.0, (w1 + w2).exp()];
    let z: f64 = ws.iter().sum();
    let mut db = Database::new();
    for i in 0..n {
        let c = format!("C{i}");
        let u = rng.random::<f64>() * z;
        let k = if u < ws[0] {
            0
        } else if u < ws[0] + ws[1] {
            1
        } else if u < ws[0] + ws[1] + ws[2] {
            2
        } else {
            3
        };
        db.add("E", &[&c], k >= 2).unwrap();
        db.add("Q", &[&c], k % 2 == 1).unwrap();
    }
    db
}

/// `n` databases of 10 constants drawn by `sample_joint` from the true model
/// {-0.5 Q(x); 1.5 E(x) => Q(x)}, from the seed `seed`.
fn joint_databases(seed: u64, n: usize) -> Vec<Database> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| sample_joint(&mut rng, 10, -0.5, 1.5))
        .collect()
}

/// The weights of a learned MLN's formulas, in order (all soft).
fn weights(m: &Mln) -> Vec<f64> {
    m.formulas().iter().map(|f| f.weight().unwrap()).collect()
}

/// The learned weights `w` of the formulas are each within 0.1 of the true `truth`.
fn recovered(what: &str, w: &[f64], truth: [f64; 2]) {
    eprintln!("recovery {what}: true {truth:?}, learned {w:?}");
    assert!(
        (w[0] - truth[0]).abs() < 0.1 && (w[1] - truth[1]).abs() < 0.1,
        "{what}: {w:?}"
    );
}

#[test]
fn recovers_known_weights() {
    // true model: -0.5 Q(x); 1.5 E(x) => Q(x). 1000 databases of 10 constants sampled
    // exactly from the joint distribution. Tolerance 0.1 (about 2 standard errors here;
    // the seed is fixed, so the test is deterministic).
    let m = Mln::parse("t = {C0}\nE(t)\nQ(t)\n0 Q(x)\n0 E(x) => Q(x)\n", "k.mln").unwrap();
    let train = joint_databases(7, 1000);
    for method in [WeightMethod::Discriminative, WeightMethod::Generative] {
        let out = learn_weights(
            &m,
            &train,
            &["Q"],
            &WeightOptions {
                method,
                ..WeightOptions::default()
            },
        )
        .unwrap();
        recovered(&format!("{method:?}"), &weights(&out), [-0.5, 1.5]);
    }
    // the same conditional distribution as {a Q(x); b Q(x) <=> E(x)}: log-odds of Q is a - b
    // without E and a + b with E, so a = 0.25, b = 0.75. The equivalence has two clauses
    // with a query literal, which exercises the component-enumeration path.
    let m2 = Mln::parse("t = {C0}\nE(t)\nQ(t)\n0 Q(x)\n0 Q(x) <=> E(x)\n", "k2.mln").unwrap();
    let out = learn_weights(&m2, &train, &["Q"], &WeightOptions::default()).unwrap();
    recovered("equiv", &weights(&out), [0.25, 0.75]);
}

#[test]
fn recovers_functional_weights() {
    // Goto(t!) over 5 constants with 0.8 Goto(C0) and 1.2 E(x) => Goto(x): the action is
    // drawn from the exact block distribution (softmax), 5000 databases; tolerance 0.1.
    let m = Mln::parse(
        "t = {C0}\nE(t)\nGoto(t!)\n0.8 Goto(C0)\n1.2 E(x) => Goto(x)\n",
        "f.mln",
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let train: Vec<Database> = (0..5000)
        .map(|_| {
            let mut db = Database::new();
            for i in 0..5 {
                if rng.random_bool(0.5) {
                    db.add("E", &[&format!("C{i}")], true).unwrap();
                }
            }
            // every database declares its five constants through a false evidence atom
            for i in 0..5 {
                if db.get("E", &[&format!("C{i}")]).is_none() {
                    db.add("E", &[&format!("C{i}")], false).unwrap();
                }
            }
            let marg = infer_exact(&m, &db, &["Goto"], 100).unwrap();
            let u: f64 = rng.random();
            let mut acc = 0.0;
            let mut pick = marg.last().unwrap().0.clone();
            for (a, p) in &marg {
                acc += p;
                if u < acc {
                    pick = a.clone();
                    break;
                }
            }
            db.add("Goto", &[&pick.args[0]], true).unwrap();
            db
        })
        .collect();
    let out = learn_weights(&m, &train, &["Goto"], &WeightOptions::default()).unwrap();
    recovered("functional", &weights(&out), [0.8, 1.2]);
}

#[test]
fn mcsat_expectations_match_exact_learning() {
    // forcing the sampled path (max_worlds = 1) must give nearly the weights of the exact
    // path on the same data: {a Q(x); b Q(x) <=> E(x)} on 20 sampled databases;
    // tolerance 0.15 (MC-SAT noise, 100 samples per database and iteration)
    let m2 = Mln::parse("t = {C0}\nE(t)\nQ(t)\n0 Q(x)\n0 Q(x) <=> E(x)\n", "k2.mln").unwrap();
    let train = joint_databases(8, 20);
    let exact = learn_weights(&m2, &train, &["Q"], &WeightOptions::default()).unwrap();
    let t0 = std::time::Instant::now();
    let opts = WeightOptions {
        max_worlds: 1,
        mcsat_samples: 100,
        ..WeightOptions::default()
    };
    let sampled = learn_weights(&m2, &train, &["Q"], &opts).unwrap();
    let (we, ws) = (weights(&exact), weights(&sampled));
    eprintln!("exact {we:?} sampled {ws:?} in {:?}", t0.elapsed());
    for (a, b) in we.iter().zip(&ws) {
        assert!((a - b).abs() < 0.15, "exact {we:?} sampled {ws:?}");
    }
}

/// The root of a decreasing function on [-20, 20] by bisection.
fn root(f: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (-20.0f64, 20.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn gaussian_prior_defaults_and_override() {
    // the single formula A(x), 10 constants, 7 true. Discriminative maximises
    // 7w - 10 ln(1 + e^w) - w^2 / (2 sd^2) with sd = 2 by default: 7 - 10 s(w) - w/4 = 0.
    // Generative (pseudo-likelihood, each predicate scaled by 1/its 10 groundings) with
    // sd = 100: 0.7 - s(w) - w/100^2 = 0. A given sd replaces either default.
    let s = |w: f64| 1.0 / (1.0 + (-w).exp());
    let (m, db) = seven_of_ten();
    let learn = |method, prior_sd| {
        let opts = WeightOptions {
            method,
            prior_sd,
            ..WeightOptions::default()
        };
        learn_weights(&m, std::slice::from_ref(&db), &["A"], &opts)
            .unwrap()
            .formulas()[0]
            .weight()
            .unwrap()
    };
    let disc = root(|w| 7.0 - 10.0 * s(w) - w / 4.0);
    let gen_ = root(|w| 0.7 - s(w) - w / 1e4);
    let disc_half = root(|w| 7.0 - 10.0 * s(w) - w / 0.25);
    let gen_half = root(|w| 0.7 - s(w) - w / 0.25);
    let got = [
        learn(WeightMethod::Discriminative, None),
        learn(WeightMethod::Generative, None),
        learn(WeightMethod::Discriminative, Some(0.5)),
        learn(WeightMethod::Generative, Some(0.5)),
    ];
    let want = [disc, gen_, disc_half, gen_half];
    eprintln!("prior: learned {got:?}, hand-computed {want:?}");
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-4, "learned {g} vs hand-computed {w}");
    }
    // and the defaults really differ: sd 2 pulls ln(7/3) = 0.847 down to 0.759
    assert!(disc < 0.8 && gen_ > 0.84);
}
