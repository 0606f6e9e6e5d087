//! Sorter-shaped end-to-end check: structure + weight learning on 70 synthetic decision
//! states, then the compiled query picks the right basket on fresh states.
//! (The generator, shared with benches/mln.rs, is in tests/common/sorter_data.rs.)

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sorter::mln::{
    CompiledQuery, Database, Mln, StructureOptions, WeightOptions, learn_structure, learn_weights,
};

use crate::sorter_data::{COLORS, decls, sorter_db};

#[test]
fn learns_the_sorting_rule() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let train: Vec<Database> = (0..70).map(|_| sorter_db(&mut rng, 4, true)).collect();
    let start = Mln::parse(&decls(), "start.mln").unwrap();
    let t0 = std::time::Instant::now();
    let learned = learn_structure(&start, &train, &["Goto"], &StructureOptions::default()).unwrap();
    let t_struct = t0.elapsed();
    let t0 = std::time::Instant::now();
    let learned = learn_weights(&learned, &train, &["Goto"], &WeightOptions::default()).unwrap();
    let t_wts = t0.elapsed();
    eprintln!(
        "structure {t_struct:?}, weights {t_wts:?}\n{}",
        learned.to_alchemy()
    );
    let cq = CompiledQuery::new(&learned, &["Goto"]).unwrap();
    assert!(cq.is_fast());
    let mut right = 0;
    let n = 100;
    for _ in 0..n {
        // rooms of 6 or 8 things
        let k = if rng.random_bool(0.5) { 3 } else { 4 };
        let db = sorter_db(&mut rng, k, true);
        let mut ev = Database::new();
        for (a, t) in db.atoms().filter(|(a, _)| a.pred != "Goto") {
            let args: Vec<&str> = a.args.iter().map(|s| s.as_str()).collect();
            ev.add(&a.pred, &args, t).unwrap();
        }
        let m = cq.marginals(&ev).unwrap();
        let carried_color = db
            .atoms()
            .find(|(a, _)| a.pred == "Carrying")
            .map(|(a, _)| a.args[0].clone())
            .unwrap();
        let col = |t: &str| {
            db.atoms()
                .find(|(a, _)| a.pred == "Color" && a.args[0] == t)
                .map(|(a, _)| a.args[1].clone())
                .unwrap()
        };
        let best = m.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        if best.0.args[0].starts_with('B') && col(&best.0.args[0]) == col(&carried_color) {
            right += 1;
        }
    }
    assert!(right >= 95, "{right}/{n} right");
}

/// A state for the zero-arity decision Pickup: true when not carrying and the robot stands
/// at an object that is not in a basket.
fn pickup_db(rng: &mut ChaCha8Rng, n: usize) -> (Database, bool) {
    let mut db = Database::new();
    let objs: Vec<String> = (1..=n).map(|i| format!("O{i}")).collect();
    let baskets: Vec<String> = (1..=n).map(|i| format!("B{i}")).collect();
    let carrying = rng.random_bool(0.3);
    let mut in_basket = Vec::new();
    for o in &objs {
        db.add("isObject", &[o], true).unwrap();
        db.add("Color", &[o, COLORS[rng.random_range(0..4)]], true)
            .unwrap();
        if rng.random_bool(0.4) {
            db.add("inBasket", &[o], true).unwrap();
            in_basket.push(o.clone());
        }
    }
    for b in &baskets {
        db.add("isBasket", &[b], true).unwrap();
        db.add("Color", &[b, COLORS[rng.random_range(0..4)]], true)
            .unwrap();
    }
    if carrying {
        db.add("isCarrying", &[], true).unwrap();
        let free: Vec<&String> = objs.iter().filter(|o| !in_basket.contains(o)).collect();
        if let Some(o) = free.first() {
            db.add("Carrying", &[o], true).unwrap();
        }
    }
    let things: Vec<&String> = objs.iter().chain(&baskets).collect();
    let at = things[rng.random_range(0..things.len())];
    db.add("Botat", &[at], true).unwrap();
    let pickup = !carrying && at.starts_with('O') && !in_basket.contains(at);
    (db, pickup)
}

#[test]
fn learns_a_zero_arity_decision() {
    let decls = "Pickup\nisCarrying\nCarrying(thing)\nColor(thing, color)\ninBasket(thing)\nBotat(thing)\n\
                 isObject(thing)\nisBasket(thing)\nisBasket(a) => !isObject(a).\nisCarrying => !Pickup.\n";
    let start = Mln::parse(decls, "pickup.mln").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut train = Vec::new();
    for _ in 0..70 {
        let (mut db, y) = pickup_db(&mut rng, 4);
        db.add("Pickup", &[], y).unwrap();
        train.push(db);
    }
    let opts = StructureOptions {
        max_literals: 4,
        ..StructureOptions::default()
    };
    let t0 = std::time::Instant::now();
    let learned = learn_structure(&start, &train, &["Pickup"], &opts).unwrap();
    eprintln!(
        "pickup structure in {:?}:\n{}",
        t0.elapsed(),
        learned.to_alchemy()
    );
    let cq = CompiledQuery::new(&learned, &["Pickup"]).unwrap();
    assert!(cq.is_fast());
    let mut right = 0;
    for _ in 0..200 {
        let n = if rng.random_bool(0.5) { 3 } else { 4 };
        let (db, y) = pickup_db(&mut rng, n);
        let p = cq.marginals(&db).unwrap()[0].1;
        if (p > 0.5) == y {
            right += 1;
        }
    }
    assert!(right >= 190, "{right}/200");
}
