//! The Phi reading's reduced space: the state projected onto the bound thing's features
//! {isCarrying, Carrying, Color(x), inBasket(x), Botat} as the paper lists them; for a
//! basket also the carried object's colour, without which the reduced space cannot tell a
//! right drop from a wrong one (our reading where the paper is silent). Options are lifted
//! unchanged, so the projected learner keeps the full option set.

use crate::domain::{State, Thing};

/// Packed projected state for the Phi Q-learner.
pub fn phi_key(state: &State, x: Thing) -> u128 {
    let carried = state.carrying();
    let mut k: u128 = x.0 as u128;
    k = (k << 8) | state.colour(x).0 as u128;
    k = (k << 1) | u128::from(state.in_basket(x));
    k = (k << 4) | carried.map_or(0, |o| 1 + o.0 as u128);
    k = (k << 4) | state.robot_at().0 as u128;
    if state.is_basket(x) {
        k = (k << 9) | carried.map_or(0, |o| 1 + state.colour(o).0 as u128);
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Action, Colour, apply};

    #[test]
    fn projection_keeps_only_the_bound_things_features() {
        let c = Colour;
        let pos = [0, 1, 2, 3, 4, 5];
        let a = State::new(3, 3, &[c(0), c(1), c(2), c(0), c(1), c(2)], &pos, Thing(0));
        let b = State::new(3, 3, &[c(0), c(2), c(1), c(0), c(2), c(1)], &pos, Thing(0));
        // O1 and B1 have the same features in both; O2 does not
        assert_eq!(phi_key(&a, Thing(0)), phi_key(&b, Thing(0)));
        assert_eq!(phi_key(&a, Thing(3)), phi_key(&b, Thing(3)));
        assert_ne!(phi_key(&a, Thing(1)), phi_key(&b, Thing(1)));
        assert_ne!(phi_key(&a, Thing(0)), phi_key(&a, Thing(3)));
        // at a basket, carrying a red object differs from carrying a green one
        let go = |s: &State| apply(&apply(s, Action::Pickup).0, Action::Goto(Thing(3))).0;
        let g = State::new(3, 3, &[c(1), c(1), c(2), c(0), c(1), c(2)], &pos, Thing(0));
        assert_ne!(phi_key(&go(&a), Thing(3)), phi_key(&go(&g), Thing(3)));
    }
}
