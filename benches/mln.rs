//! Benchmarks of the Markov logic engine on sorter-sized problems (the data is generated
//! here: the engine itself knows nothing of sorting).
//! Run: `cargo bench --bench mln`.
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sorter::mln::{
    CompiledQuery, Database, McSatOptions, Mln, StructureOptions, WeightMethod, WeightOptions,
    learn_structure, learn_weights, mcsat,
};
use std::hint::black_box;

#[path = "../tests/common/sorter_data.rs"]
mod sorter_data;
use sorter_data::{decls, sorter_db};

/// Ten learned-looking clauses of up to 3 literals and 2-3 variables.
const CLAUSES: &str = "2.1 Goto(a) v !Carrying(b) v !colorequal(a, b)
-0.4 Goto(a) v !Botat(a)
0.3 Goto(a) v !isBasket(a)
-0.2 Goto(a) v !Color(a, c)
0.5 Goto(a) v !Color(a, c) v !Color(b, c)
-0.3 Goto(a) v !colorequal(a, b) v !inBasket(b)
0.2 Goto(a) v !isCarrying
0.1 Goto(a) v !Botat(b) v !colorequal(a, b)
-0.1 !Goto(a) v isObject(b) v !colorequal(a, b)
0.4 Goto(a) v !Carrying(b) v !Color(a, c)
";

/// The sorter's model, the evidence of one state and 70 training databases, drawn in
/// that order from one seed.
fn sorter_data() -> (Mln, Database, Vec<Database>) {
    let model = Mln::parse(&format!("{}{CLAUSES}", decls()), "bench.mln").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let evidence = sorter_db(&mut rng, 4, false);
    let train: Vec<Database> = (0..70).map(|_| sorter_db(&mut rng, 4, true)).collect();
    (model, evidence, train)
}

fn compiled_query(c: &mut Criterion) {
    let (model, evidence, _) = sorter_data();
    let cq = CompiledQuery::new(&model, &["Goto"]).unwrap();
    assert!(cq.is_fast());
    c.bench_function("compiled_query_marginals_8_things", |b| {
        b.iter(|| cq.marginals(black_box(&evidence)).unwrap())
    });
    c.bench_function("compiled_query_probabilities_8_things", |b| {
        b.iter(|| cq.probabilities(black_box(&evidence)).unwrap())
    });
}

fn learning(c: &mut Criterion) {
    let (model, _, train) = sorter_data();
    let mut slow = c.benchmark_group("learning_70_databases");
    slow.sample_size(10);
    slow.bench_function("learn_weights_discriminative", |b| {
        b.iter(|| {
            learn_weights(
                &model,
                black_box(&train),
                &["Goto"],
                &WeightOptions::default(),
            )
            .unwrap()
        })
    });
    slow.bench_function("learn_weights_generative", |b| {
        let opts = WeightOptions {
            method: WeightMethod::Generative,
            ..WeightOptions::default()
        };
        b.iter(|| learn_weights(&model, black_box(&train), &["Goto"], &opts).unwrap())
    });
    let start = Mln::parse(&decls(), "start.mln").unwrap();
    slow.bench_function("learn_structure", |b| {
        b.iter(|| {
            learn_structure(
                &start,
                black_box(&train),
                &["Goto"],
                &StructureOptions::default(),
            )
            .unwrap()
        })
    });
    slow.finish();
}

fn mcsat_smokers(c: &mut Criterion) {
    let smokers = Mln::parse(
        "person = {P1, P2, P3, P4, P5, P6, P7, P8}\nSmokes(person)\nCancer(person)\nFriends(person, person)\n\
         1.5 Smokes(x) => Cancer(x)\n1.1 Friends(x, y) => (Smokes(x) <=> Smokes(y))\n",
        "smokers.mln",
    )
    .unwrap();
    let mut ev = Database::new();
    for (a, b) in [
        ("P1", "P2"),
        ("P2", "P3"),
        ("P3", "P4"),
        ("P5", "P6"),
        ("P6", "P7"),
        ("P7", "P8"),
        ("P8", "P1"),
    ] {
        ev.add("Friends", &[a, b], true).unwrap();
        ev.add("Friends", &[b, a], true).unwrap();
    }
    ev.add("Smokes", &["P1"], true).unwrap();
    let mut g = c.benchmark_group("mcsat");
    g.sample_size(10);
    g.bench_function("smokers_8_people_1000_samples", |b| {
        let opts = McSatOptions {
            samples: 1000,
            burn_in: 0,
            seed: 3,
            ..McSatOptions::default()
        };
        b.iter(|| mcsat(&smokers, black_box(&ev), &["Smokes", "Cancer"], &opts).unwrap())
    });
    g.finish();
}

criterion_group!(benches, compiled_query, learning, mcsat_smokers);
criterion_main!(benches);
