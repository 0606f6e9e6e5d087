//! Synthetic sorter-shaped databases for the Markov logic engine's tests and benchmarks
//! (the engine itself knows nothing of sorting). Included by `tests/mln/sorter_rule.rs` and
//! `benches/mln.rs`.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use sorter::mln::Database;

/// The app's state predicates, a functional Goto and the background knowledge.
pub fn decls() -> String {
    format!(
        "Goto(thing!)\n{}isBasket(a) => !isObject(a).\nGoto(a) => isBasket(a).\n",
        sorter::instruct::STATE_DECLARATIONS
    )
}

pub const COLORS: [&str; 4] = ["Red", "Green", "Blue", "Purple"];

/// A sorter state with `n` objects and `n` baskets: the robot carries a random object and
/// the action is going to a basket of its colour.
pub fn sorter_db(rng: &mut ChaCha8Rng, n: usize, with_action: bool) -> Database {
    let mut db = Database::new();
    let objs: Vec<String> = (1..=n).map(|i| format!("O{i}")).collect();
    let baskets: Vec<String> = (1..=n).map(|i| format!("B{i}")).collect();
    let mut color = std::collections::HashMap::new();
    for o in &objs {
        color.insert(o.clone(), COLORS[rng.random_range(0..COLORS.len())]);
    }
    // every object colour has a basket; the rest random
    let mut bcols: Vec<&str> = objs.iter().map(|o| color[o]).collect();
    bcols.sort();
    bcols.dedup();
    while bcols.len() < n {
        bcols.push(COLORS[rng.random_range(0..COLORS.len())]);
    }
    for (b, c) in baskets.iter().zip(&bcols) {
        color.insert(b.clone(), c);
    }
    let carried = objs[rng.random_range(0..n)].clone();
    let things: Vec<&String> = objs.iter().chain(&baskets).collect();
    db.add("isCarrying", &[], true).unwrap();
    db.add("Carrying", &[&carried], true).unwrap();
    db.add("Botat", &[things[rng.random_range(0..things.len())]], true)
        .unwrap();
    for t in &things {
        db.add("Color", &[t, color[*t]], true).unwrap();
        if t.starts_with('O') {
            db.add("isObject", &[t], true).unwrap();
            if **t != carried && rng.random_bool(0.3) {
                db.add("inBasket", &[t], true).unwrap();
            }
        } else {
            db.add("isBasket", &[t], true).unwrap();
        }
    }
    for a in &things {
        for b in &things {
            if a != b && color[*a] == color[*b] {
                db.add("colorequal", &[a, b], true).unwrap();
            }
        }
    }
    if with_action {
        let want = color[&carried];
        let targets: Vec<&String> = baskets.iter().filter(|b| color[*b] == want).collect();
        db.add("Goto", &[targets[rng.random_range(0..targets.len())]], true)
            .unwrap();
    }
    db
}
