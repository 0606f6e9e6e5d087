//! The paper's options: Pickup, Drop, Goto(thing). Called `Action` because Rust has `Option`.

use super::state::{MAX_THINGS, State, Thing};

/// Pickup and Drop, then one Goto per thing.
pub const MAX_ACTIONS: usize = 2 + MAX_THINGS;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Action {
    Pickup,
    Drop,
    Goto(Thing),
}

impl Action {
    /// Dense index for Q-tables: Pickup 0, Drop 1, Goto(t) 2 + t.
    pub fn index(self) -> usize {
        match self {
            Action::Pickup => 0,
            Action::Drop => 1,
            Action::Goto(t) => 2 + t.0 as usize,
        }
    }
    pub fn from_index(i: usize) -> Action {
        match i {
            0 => Action::Pickup,
            1 => Action::Drop,
            _ => Action::Goto(Thing((i - 2) as u8)),
        }
    }
    /// Readable in the paper's names, e.g. `Goto(B2)`.
    pub fn describe(self, state: &State) -> String {
        match self {
            Action::Pickup => "Pickup".into(),
            Action::Drop => "Drop".into(),
            Action::Goto(t) => format!("Goto({})", state.thing_name(t)),
        }
    }
}

/// A set of actions as a bitmask over [`Action::index`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ActionSet(pub u16);

impl ActionSet {
    pub fn insert(&mut self, a: Action) {
        self.0 |= 1 << a.index();
    }
    pub fn contains(self, a: Action) -> bool {
        self.0 & (1 << a.index()) != 0
    }
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
    pub fn iter(self) -> impl Iterator<Item = Action> {
        let bits = self.0;
        (0..MAX_ACTIONS)
            .filter(move |i| bits & (1 << i) != 0)
            .map(Action::from_index)
    }
    /// The `k`-th action in index order.
    pub fn nth(self, k: usize) -> Option<Action> {
        let mut bits = self.0;
        for _ in 0..k {
            bits &= bits.wrapping_sub(1);
        }
        (bits != 0).then(|| Action::from_index(bits.trailing_zeros() as usize))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nth_walks_the_set_in_index_order() {
        for bits in [0u16, 1, 0b1010_0110, 0x3fff, 0x2001] {
            let set = ActionSet(bits);
            let listed: Vec<Action> = (0..MAX_ACTIONS)
                .filter(|i| bits & (1 << i) != 0)
                .map(Action::from_index)
                .collect();
            assert_eq!(set.iter().collect::<Vec<_>>(), listed);
            assert_eq!(set.len(), listed.len());
            for (k, a) in listed.iter().enumerate() {
                assert_eq!(set.nth(k), Some(*a));
            }
            assert_eq!(set.nth(listed.len()), None);
        }
    }
}
