//! Colours are small indices so that states stay `Copy` and pack into a Q-table key.

use std::fmt;

/// Names of the first colours; beyond the list a colour is called `c<N>` (the experiments
/// invent never-seen colours, and there is no natural end to them).
pub const COLOUR_NAMES: [&str; 16] = [
    "red", "green", "blue", "yellow", "magenta", "cyan", "white", "orange", "purple", "pink",
    "brown", "grey", "black", "lime", "teal", "navy",
];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Colour(pub u8);

impl Colour {
    /// The colour with this name, if it is one of [`COLOUR_NAMES`] or `c<N>`.
    pub fn from_name(name: &str) -> Option<Colour> {
        if let Some(i) = COLOUR_NAMES.iter().position(|n| *n == name) {
            return Some(Colour(i as u8));
        }
        let n: u8 = name.strip_prefix('c')?.parse().ok()?;
        Some(Colour(n))
    }

    pub fn name(self) -> String {
        match COLOUR_NAMES.get(self.0 as usize) {
            Some(n) => (*n).to_string(),
            None => format!("c{}", self.0),
        }
    }

    /// Capitalised, as a Markov logic constant must be.
    pub fn constant(self) -> String {
        let mut n = self.name();
        if let Some(first) = n.get_mut(0..1) {
            first.make_ascii_uppercase();
        }
        n
    }
}

impl fmt::Display for Colour {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for i in 0..40u8 {
            let c = Colour(i);
            assert_eq!(Colour::from_name(&c.name()), Some(c));
        }
        assert_eq!(Colour::from_name("mauve"), None);
        assert_eq!(Colour(0).constant(), "Red");
        assert_eq!(Colour(20).constant(), "C20");
    }
}
