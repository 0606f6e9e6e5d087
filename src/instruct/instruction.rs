//! A gesture points at a thing; it reads as an option (pi) and as a binding (Phi).

use crate::domain::{Action, State, Thing};

/// Pickup and Drop can also be said; they have only a pi reading.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Spoken {
    Pickup,
    Drop,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Instruction {
    /// Pointing at a thing.
    Point(Thing),
    Say(Spoken),
}

/// The pi reading: Goto(x), or Pickup / Drop when x is where the robot stands; None when
/// that option is not admissible here (pointing at a sorted object, say).
pub fn pi_reading(state: &State, instruction: Instruction) -> Option<Action> {
    let action = match instruction {
        Instruction::Say(Spoken::Pickup) => Action::Pickup,
        Instruction::Say(Spoken::Drop) => Action::Drop,
        Instruction::Point(x) if x == state.robot_at() => {
            if state.carrying().is_some() {
                Action::Drop
            } else {
                Action::Pickup
            }
        }
        Instruction::Point(x) => Action::Goto(x),
    };
    state.admissible().contains(action).then_some(action)
}

/// The Phi reading: attend to the thing pointed at. Spoken words bind nothing.
pub fn phi_reading(instruction: Instruction) -> Option<Thing> {
    match instruction {
        Instruction::Point(x) => Some(x),
        Instruction::Say(_) => None,
    }
}

/// The gesture whose pi reading is `action`: pointing at its target, or at the robot's
/// own place for Pickup and Drop.
pub fn point_at(state: &State, action: Action) -> Instruction {
    match action {
        Action::Goto(x) => Instruction::Point(x),
        Action::Pickup | Action::Drop => Instruction::Point(state.robot_at()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Colour, apply};

    fn state() -> State {
        let c = Colour;
        State::new(
            3,
            3,
            &[c(0), c(1), c(2), c(0), c(1), c(2)],
            &[0, 1, 2, 3, 4, 5],
            Thing(0),
        )
    }

    #[test]
    fn pointing_elsewhere_reads_goto_and_binds_the_thing() {
        let s = state();
        let i = Instruction::Point(Thing(4));
        assert_eq!(pi_reading(&s, i), Some(Action::Goto(Thing(4))));
        assert_eq!(phi_reading(i), Some(Thing(4)));
    }

    #[test]
    fn pointing_at_the_robots_place_reads_pickup_then_drop() {
        let s = state();
        let here = Instruction::Point(Thing(0));
        assert_eq!(pi_reading(&s, here), Some(Action::Pickup));
        let (s, _) = apply(&s, Action::Pickup);
        // carrying O1 at O1: pointing at O1 again asks for a Drop, which is not admissible
        assert_eq!(pi_reading(&s, here), None);
        let (s, _) = apply(&s, Action::Goto(Thing(3)));
        assert_eq!(
            pi_reading(&s, Instruction::Point(Thing(3))),
            Some(Action::Drop)
        );
        assert_eq!(phi_reading(Instruction::Point(Thing(3))), Some(Thing(3)));
    }

    #[test]
    fn spoken_words_have_only_a_pi_reading() {
        let s = state();
        assert_eq!(
            pi_reading(&s, Instruction::Say(Spoken::Pickup)),
            Some(Action::Pickup)
        );
        assert_eq!(pi_reading(&s, Instruction::Say(Spoken::Drop)), None);
        assert_eq!(phi_reading(Instruction::Say(Spoken::Drop)), None);
    }

    #[test]
    fn point_at_inverts_pi_reading() {
        let s = state();
        for a in s.admissible().iter() {
            assert_eq!(pi_reading(&s, point_at(&s, a)), Some(a));
        }
    }
}
