//! A Sorter state: where the things stand, their colours, what is sorted, the robot.

use super::colour::Colour;
use std::fmt;

pub const MAX_OBJECTS: usize = 8;
pub const MAX_BASKETS: usize = 8;
/// Objects and baskets together; bounded so that a state's features pack into 128 bits.
pub const MAX_THINGS: usize = 12;
/// Positions of a layout: a state stores each thing's position index in a byte.
pub const MAX_POSITIONS: usize = 256;

/// An object or basket: objects are `0..n_objects`, baskets follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Thing(pub u8);

/// The full state. Positions are part of it (they decide durations) but not of the
/// paper's feature vector, which [`State::key`] packs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct State {
    pub(crate) n_objects: u8,
    pub(crate) n_baskets: u8,
    pub(crate) colour: [Colour; MAX_THINGS],
    pub(crate) position: [u8; MAX_THINGS],
    /// For each object, the basket it was dropped into, if any.
    pub(crate) dropped_in: [Option<Thing>; MAX_OBJECTS],
    pub(crate) robot_at: Thing,
    pub(crate) carrying: Option<Thing>,
}

/// The paper's state features {isCarrying, Carrying, Color(.), inBasket(.), Botat} packed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StateKey(pub u128);

impl State {
    /// A state with the given colours (objects first, then baskets) and positions, nothing
    /// sorted, the robot empty-handed at `robot_at`.
    pub fn new(
        n_objects: usize,
        n_baskets: usize,
        colours: &[Colour],
        positions: &[u8],
        robot_at: Thing,
    ) -> State {
        let n = n_objects + n_baskets;
        assert!(n_objects <= MAX_OBJECTS && n_baskets <= MAX_BASKETS && n <= MAX_THINGS);
        assert!(colours.len() == n && positions.len() == n && (robot_at.0 as usize) < n);
        let mut colour = [Colour(0); MAX_THINGS];
        colour[..n].copy_from_slice(colours);
        let mut position = [0; MAX_THINGS];
        position[..n].copy_from_slice(positions);
        State {
            n_objects: n_objects as u8,
            n_baskets: n_baskets as u8,
            colour,
            position,
            dropped_in: [None; MAX_OBJECTS],
            robot_at,
            carrying: None,
        }
    }

    pub fn n_objects(&self) -> usize {
        self.n_objects as usize
    }
    pub fn n_baskets(&self) -> usize {
        self.n_baskets as usize
    }
    pub fn n_things(&self) -> usize {
        (self.n_objects + self.n_baskets) as usize
    }
    pub fn things(&self) -> impl Iterator<Item = Thing> + use<> {
        (0..self.n_objects + self.n_baskets).map(Thing)
    }
    pub fn objects(&self) -> impl Iterator<Item = Thing> + use<> {
        (0..self.n_objects).map(Thing)
    }
    pub fn baskets(&self) -> impl Iterator<Item = Thing> + use<> {
        (self.n_objects..self.n_objects + self.n_baskets).map(Thing)
    }
    pub fn is_object(&self, t: Thing) -> bool {
        t.0 < self.n_objects
    }
    pub fn is_basket(&self, t: Thing) -> bool {
        t.0 >= self.n_objects && t.0 < self.n_objects + self.n_baskets
    }
    pub fn colour(&self, t: Thing) -> Colour {
        self.colour[t.0 as usize]
    }
    pub fn colours(&self) -> &[Colour] {
        &self.colour[..self.n_things()]
    }
    /// Index of the layout position this thing stands on.
    pub fn position(&self, t: Thing) -> usize {
        self.position[t.0 as usize] as usize
    }
    pub fn robot_at(&self) -> Thing {
        self.robot_at
    }
    pub fn carrying(&self) -> Option<Thing> {
        self.carrying
    }
    pub fn in_basket(&self, object: Thing) -> bool {
        self.dropped_in(object).is_some()
    }
    pub fn dropped_in(&self, object: Thing) -> Option<Thing> {
        if self.is_object(object) {
            self.dropped_in[object.0 as usize]
        } else {
            None
        }
    }
    /// Every object is in a basket: the episode is over.
    pub fn is_done(&self) -> bool {
        self.objects().all(|o| self.in_basket(o))
    }

    /// Replaces every occurrence of colour `from` by `to` (experiment 1's colour change).
    pub fn recolour(&mut self, from: Colour, to: Colour) {
        let n = self.n_things();
        for c in &mut self.colour[..n] {
            if *c == from {
                *c = to;
            }
        }
    }

    /// Letter name of a thing as the paper writes it: O1.., B1..
    pub fn thing_name(&self, t: Thing) -> String {
        if self.is_object(t) {
            format!("O{}", t.0 + 1)
        } else {
            format!("B{}", t.0 - self.n_objects + 1)
        }
    }

    /// The thing with the paper's name (O1.., B1..), if the state has it.
    pub fn thing_named(&self, name: &str) -> Option<Thing> {
        let (kind, num) = name.split_at_checked(1)?;
        let i: u8 = num.parse().ok()?;
        if i == 0 {
            return None;
        }
        let t = match kind {
            "O" if i <= self.n_objects => Thing(i - 1),
            "B" if i <= self.n_baskets => Thing(self.n_objects + i - 1),
            _ => return None,
        };
        Some(t)
    }

    /// Packs the paper's features: 8 bits of colour per thing, 8 bits of inBasket,
    /// 4 bits for Botat and 4 for Carrying (0 = nothing).
    pub fn key(&self) -> StateKey {
        let mut k: u128 = 0;
        for c in self.colours() {
            k = (k << 8) | c.0 as u128;
        }
        let mut sorted = 0u128;
        for o in self.objects() {
            if self.in_basket(o) {
                sorted |= 1 << o.0;
            }
        }
        k = (k << 8) | sorted;
        k = (k << 4) | self.robot_at.0 as u128;
        k = (k << 4) | self.carrying.map_or(0, |t| t.0 as u128 + 1);
        StateKey(k)
    }
}

impl fmt::Display for State {
    /// One line: `O1:red@P1 ... | robot at O1 carrying -`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for t in self.things() {
            write!(f, "{}:{}", self.thing_name(t), self.colour(t))?;
            if let Some(b) = self.dropped_in(t) {
                write!(f, "(in {})", self.thing_name(b))?;
            }
            f.write_str(" ")?;
        }
        write!(f, "| robot at {}", self.thing_name(self.robot_at))?;
        match self.carrying {
            Some(o) => write!(f, " carrying {}", self.thing_name(o)),
            None => f.write_str(" carrying nothing"),
        }
    }
}
