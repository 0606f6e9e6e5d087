//! A state as ground predicates (the paper's Table 1 vocabulary), for the Markov logic models.

use crate::domain::{Action, Colour, State, Thing};
use crate::mln::{Database, IndexedEvidence, MlnError, Vocabulary};

/// The state's predicates, declared in every model (things and colours come from each
/// database; each model adds its own target predicate).
pub const STATE_DECLARATIONS: &str = "\
isCarrying
Carrying(thing)
Color(thing, color)
inBasket(thing)
Botat(thing)
isObject(thing)
isBasket(thing)
colorequal(thing, thing)
";

/// The state predicates, as declared in `STATE_DECLARATIONS`, with their argument types.
const STATE_PREDICATES: [(&str, &[usize]); 8] = [
    ("isCarrying", &[]),
    ("Carrying", &[THING]),
    ("Color", &[THING, COLOR]),
    ("inBasket", &[THING]),
    ("Botat", &[THING]),
    ("isObject", &[THING]),
    ("isBasket", &[THING]),
    ("colorequal", &[THING, THING]),
];
const THING: usize = 0;
const COLOR: usize = 1;
const IS_CARRYING: usize = 0;
const CARRYING: usize = 1;
const COLOR_OF: usize = 2;
const IN_BASKET: usize = 3;
const BOTAT: usize = 4;
const IS_OBJECT: usize = 5;
const IS_BASKET: usize = 6;
const COLOREQUAL: usize = 7;

/// The vocabulary of `indexed_evidence`: the state predicates, types `thing` and `color`.
pub fn state_vocabulary() -> Vocabulary {
    Vocabulary {
        preds: (STATE_PREDICATES.iter())
            .map(|(name, args)| (name.to_string(), args.to_vec()))
            .collect(),
        types: vec!["thing".into(), "color".into()],
    }
}

/// An argument of a state atom.
#[derive(Clone, Copy)]
enum Arg {
    Thing(Thing),
    Colour(Colour),
}

/// Calls `fact` with every true atom of the state (a `STATE_PREDICATES` index and its
/// arguments), always in the same order, which fixes the order of the constants in the
/// named and the indexed evidence alike.
fn for_each_fact(state: &State, mut fact: impl FnMut(usize, &[Arg])) {
    use Arg::Thing as T;
    if let Some(o) = state.carrying() {
        fact(IS_CARRYING, &[]);
        fact(CARRYING, &[T(o)]);
    }
    for t in state.things() {
        fact(COLOR_OF, &[T(t), Arg::Colour(state.colour(t))]);
        fact(
            if state.is_object(t) {
                IS_OBJECT
            } else {
                IS_BASKET
            },
            &[T(t)],
        );
        if state.in_basket(t) {
            fact(IN_BASKET, &[T(t)]);
        }
        for u in state.things() {
            if u != t && state.colour(u) == state.colour(t) {
                fact(COLOREQUAL, &[T(t), T(u)]);
            }
        }
    }
    fact(BOTAT, &[T(state.robot_at())]);
}

/// True ground atoms of a state, as (predicate, arguments); every other atom is false.
pub fn state_atoms(state: &State) -> Vec<(&'static str, Vec<String>)> {
    // each name built once (formatting them per atom was a good part of a decision)
    let names: Vec<String> = state.things().map(|t| state.thing_name(t)).collect();
    let mut atoms = Vec::with_capacity(4 * state.n_things());
    for_each_fact(state, |pred, args| {
        let args = (args.iter())
            .map(|a| match a {
                Arg::Thing(t) => names[t.0 as usize].clone(),
                Arg::Colour(c) => c.constant(),
            })
            .collect();
        atoms.push((STATE_PREDICATES[pred].0, args));
    });
    atoms
}

/// The state as evidence in `state_vocabulary`, its constants numbered as a database of
/// `state_atoms` would first name them; `things` maps each `thing` constant to its thing.
pub fn indexed_evidence(state: &State) -> (IndexedEvidence, Vec<Thing>) {
    let mut ev = IndexedEvidence {
        consts: vec![Vec::new(), Vec::new()],
        atoms: Vec::with_capacity(4 * state.n_things()),
        args: Vec::with_capacity(8 * state.n_things()),
    };
    let mut things: Vec<Thing> = Vec::with_capacity(state.n_things());
    let mut colours: Vec<Colour> = Vec::new();
    for_each_fact(state, |pred, args| {
        ev.atoms.push((pred, ev.args.len()));
        for a in args {
            let ix = match *a {
                Arg::Thing(t) => first_place(&mut things, t, || {
                    ev.consts[THING].push(state.thing_name(t))
                }),
                Arg::Colour(c) => {
                    first_place(&mut colours, c, || ev.consts[COLOR].push(c.constant()))
                }
            };
            ev.args.push(ix);
        }
    });
    (ev, things)
}

/// The place of `x` in `seen`, appended (and `named`) when it is new.
fn first_place<X: PartialEq>(seen: &mut Vec<X>, x: X, named: impl FnOnce()) -> u32 {
    let i = seen.iter().position(|y| *y == x).unwrap_or_else(|| {
        seen.push(x);
        named();
        seen.len() - 1
    });
    i as u32
}

/// The state as an evidence database.
pub fn state_database(state: &State) -> Result<Database, MlnError> {
    let atoms = state_atoms(state);
    let mut db = Database::new();
    db.reserve(atoms.len());
    for (pred, args) in atoms {
        db.add_owned(pred, args, true)?;
    }
    Ok(db)
}

/// The option's target atom: (predicate, arguments).
pub fn action_atom(state: &State, action: Action) -> (&'static str, Vec<String>) {
    match action {
        Action::Pickup => ("Pickup", vec![]),
        Action::Drop => ("Drop", vec![]),
        Action::Goto(t) if state.is_object(t) => ("GotoObject", vec![state.thing_name(t)]),
        Action::Goto(t) => ("GotoBasket", vec![state.thing_name(t)]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Colour, apply};

    #[test]
    fn a_carrying_state_in_predicates() {
        let c = Colour;
        let s = State::new(2, 2, &[c(0), c(1), c(1), c(0)], &[0, 1, 2, 3], Thing(0));
        let (s, _) = apply(&s, Action::Pickup);
        let atoms = state_atoms(&s);
        let has = |p: &str, a: &[&str]| {
            atoms
                .iter()
                .any(|(q, b)| *q == p && b.iter().map(String::as_str).eq(a.iter().copied()))
        };
        assert!(has("isCarrying", &[]) && has("Carrying", &["O1"]) && has("Botat", &["O1"]));
        assert!(has("Color", &["O1", "Red"]) && has("Color", &["B1", "Green"]));
        assert!(has("isObject", &["O2"]) && has("isBasket", &["B2"]) && !has("isObject", &["B2"]));
        assert!(has("colorequal", &["O1", "B2"]) && has("colorequal", &["B2", "O1"]));
        assert!(!has("colorequal", &["O1", "O1"]) && !has("colorequal", &["O1", "B1"]));
        assert!(!atoms.iter().any(|(p, _)| *p == "inBasket"));
        assert_eq!(
            action_atom(&s, Action::Goto(Thing(3))),
            ("GotoBasket", vec!["B2".to_string()])
        );
        assert_eq!(
            action_atom(&s, Action::Goto(Thing(1))),
            ("GotoObject", vec!["O2".to_string()])
        );
        assert_eq!(
            state_database(&s).unwrap().get("Carrying", &["O1"]),
            Some(true)
        );
    }
}
