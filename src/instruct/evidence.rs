//! A state as ground predicates (the paper's Table 1 vocabulary), for the Markov logic models.

use crate::domain::{Action, State, Thing};
use crate::mln::{Database, MlnError};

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

/// True ground atoms of a state, as (predicate, arguments); every other atom is false.
pub fn state_atoms(state: &State) -> Vec<(&'static str, Vec<String>)> {
    // each name built once (formatting them per atom was a good part of a decision)
    let names: Vec<String> = state.things().map(|t| state.thing_name(t)).collect();
    let name = |t: Thing| names[t.0 as usize].clone();
    let mut atoms = Vec::with_capacity(4 * state.n_things());
    if let Some(o) = state.carrying() {
        atoms.push(("isCarrying", vec![]));
        atoms.push(("Carrying", vec![name(o)]));
    }
    for t in state.things() {
        atoms.push(("Color", vec![name(t), state.colour(t).constant()]));
        atoms.push((
            if state.is_object(t) {
                "isObject"
            } else {
                "isBasket"
            },
            vec![name(t)],
        ));
        if state.in_basket(t) {
            atoms.push(("inBasket", vec![name(t)]));
        }
        for u in state.things() {
            if u != t && state.colour(u) == state.colour(t) {
                atoms.push(("colorequal", vec![name(t), name(u)]));
            }
        }
    }
    atoms.push(("Botat", vec![name(state.robot_at())]));
    atoms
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
