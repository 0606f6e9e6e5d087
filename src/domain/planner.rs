//! The exact optimal step count, by formula and by exhaustive search (which checks it).

use super::action::Action;
use super::dynamics::apply;
use super::state::State;
use std::collections::{HashSet, VecDeque};

/// Fewest options that sort every remaining object into a basket of its colour: each
/// unsorted object costs Goto, Pickup, Goto, Drop, less what the robot already did.
pub fn optimal_steps(state: &State) -> u32 {
    let mut steps = 0;
    for o in state.objects() {
        if state.in_basket(o) {
            continue;
        }
        if state.carrying() == Some(o) {
            let at_match = state.is_basket(state.robot_at())
                && state.colour(state.robot_at()) == state.colour(o);
            steps += if at_match { 1 } else { 2 };
        } else {
            steps += 4;
        }
    }
    let at_unsorted_object = state.carrying().is_none()
        && state.is_object(state.robot_at())
        && !state.in_basket(state.robot_at());
    steps - u32::from(at_unsorted_object)
}

/// The best return from `state`: +50 for each drop still to make, -1 for each other option
/// of an optimal plan (classic room: 142 from an object, 141 from a basket).
pub fn optimal_return(state: &State) -> f64 {
    let drops = state.objects().filter(|o| !state.in_basket(*o)).count() as f64;
    let steps = optimal_steps(state) as f64;
    super::REWARD_RIGHT_DROP * drops + super::REWARD_STEP * (steps - drops)
}

/// Breadth-first search over the options that never drop into a wrong basket; the ground
/// truth that [`optimal_steps`] is tested against. `None` if no correct sorting exists.
pub fn optimal_steps_by_search(start: &State) -> Option<u32> {
    let mut seen = HashSet::from([*start]);
    let mut queue = VecDeque::from([(*start, 0u32)]);
    while let Some((s, d)) = queue.pop_front() {
        if s.is_done() {
            return Some(d);
        }
        for a in s.admissible().iter() {
            if a == Action::Drop {
                let object = s.carrying().expect("Drop is admissible only when carrying");
                if s.colour(object) != s.colour(s.robot_at()) {
                    continue;
                }
            }
            let (next, _) = apply(&s, a);
            if seen.insert(next) {
                queue.push_back((next, d + 1));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Colour, Layout, StartSampler, Thing};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn classic(at: u8) -> State {
        let c = Colour;
        State::new(
            3,
            3,
            &[c(0), c(1), c(2), c(2), c(1), c(0)],
            &[0, 1, 2, 3, 4, 5],
            Thing(at),
        )
    }

    #[test]
    fn eleven_from_an_object_twelve_from_a_basket() {
        for at in 0..3 {
            assert_eq!(optimal_steps(&classic(at)), 11);
            assert_eq!(optimal_steps_by_search(&classic(at)), Some(11));
        }
        for at in 3..6 {
            assert_eq!(optimal_steps(&classic(at)), 12);
            assert_eq!(optimal_steps_by_search(&classic(at)), Some(12));
        }
    }

    #[test]
    fn optimal_return_by_hand() {
        // from an object: 3 drops at +50, 8 other options at -1; from a basket, 9
        assert_eq!(optimal_return(&classic(0)), 142.0);
        assert_eq!(optimal_return(&classic(4)), 141.0);
        // carrying O1 (colour 0) at B3 (colour 0): the drop here, then Goto, Pickup, Goto,
        // Drop for each of the two others: 3 drops, 6 other options
        let (s, _) = crate::domain::apply(&classic(0), crate::domain::Action::Pickup);
        let (s, _) = crate::domain::apply(&s, crate::domain::Action::Goto(Thing(5)));
        assert_eq!(optimal_steps(&s), 1 + 8);
        assert_eq!(optimal_return(&s), 150.0 - 6.0);
    }

    #[test]
    fn formula_matches_search_on_reachable_states() {
        let large = Layout::load(std::path::Path::new("layouts/large.toml")).unwrap();
        for (seed, layout) in (0..200u64).zip([Layout::classic(), large].iter().cycle()) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut s = StartSampler::new(layout).draw(&mut rng);
            // walk at random through correct moves, checking every state on the way
            while !s.is_done() {
                assert_eq!(Some(optimal_steps(&s)), optimal_steps_by_search(&s), "{s}");
                let moves: Vec<Action> = s
                    .admissible()
                    .iter()
                    .filter(|a| {
                        *a != Action::Drop
                            || s.colour(s.carrying().unwrap()) == s.colour(s.robot_at())
                    })
                    .collect();
                let (next, _) = apply(&s, moves[rng.random_range(0..moves.len())]);
                s = next;
            }
            assert_eq!(optimal_steps(&s), 0);
        }
    }
}
