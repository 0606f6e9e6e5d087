//! Start states: placement, colours drawn uniformly among solvable assignments, the robot.

use super::colour::Colour;
use super::layout::Layout;
use super::state::{State, Thing};
use rand::Rng;
use rand::seq::{IndexedRandom, SliceRandom};

/// How the runner picks each episode's start state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StartMode {
    /// One start state drawn once, used for every episode.
    Fixed,
    /// A fresh start state every episode.
    Random,
    /// Experiment 1: a start state held for `n` episodes; at each block end one colour is
    /// replaced by a colour never seen before.
    Blocks(u32),
}

impl std::str::FromStr for StartMode {
    type Err = crate::named::NameError;
    fn from_str(s: &str) -> Result<StartMode, crate::named::NameError> {
        match s {
            "fixed" => Ok(StartMode::Fixed),
            "random" => Ok(StartMode::Random),
            _ => match s.strip_prefix("blocks:").map(str::parse::<u32>) {
                Some(Ok(n)) if n > 0 => Ok(StartMode::Blocks(n)),
                _ => Err(crate::named::NameError::new(
                    "fixed, random or blocks:N with N > 0",
                    s,
                )),
            },
        }
    }
}

/// The name `FromStr` reads back: `fixed`, `random`, `blocks:200`.
impl std::fmt::Display for StartMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StartMode::Fixed => f.write_str("fixed"),
            StartMode::Random => f.write_str("random"),
            StartMode::Blocks(n) => write!(f, "blocks:{n}"),
        }
    }
}

/// Draws start states of one layout.
pub struct StartSampler<'a> {
    layout: &'a Layout,
}

impl<'a> StartSampler<'a> {
    pub fn new(layout: &'a Layout) -> StartSampler<'a> {
        StartSampler { layout }
    }

    pub fn draw(&self, rng: &mut impl Rng) -> State {
        let l = self.layout;
        let colours = draw_colours(l.objects, l.baskets, &l.palette, rng);
        let positions = self.draw_positions(rng);
        let robot = Thing(rng.random_range(0..l.n_things()) as u8);
        State::new(l.objects, l.baskets, &colours, &positions, robot)
    }

    /// Pinned things stay; the others take distinct free positions at random.
    fn draw_positions(&self, rng: &mut impl Rng) -> Vec<u8> {
        let l = self.layout;
        let mut free: Vec<usize> = (0..l.positions.len())
            .filter(|p| !l.pinned.contains(&Some(*p)))
            .collect();
        free.shuffle(rng);
        let mut free = free.into_iter();
        l.pinned
            .iter()
            .map(|p| p.unwrap_or_else(|| free.next().expect("validated: enough positions")) as u8)
            .collect()
    }
}

/// Colours of objects then baskets, uniform over the assignments in which every object has
/// a basket of its colour. Baskets using exactly k distinct colours admit k^objects object
/// colourings, so k is drawn with weight C(P,k) * surjections(baskets,k) * k^objects, then
/// a uniform k-subset of the palette, a uniform surjection onto it, and the objects.
pub fn draw_colours(
    objects: usize,
    baskets: usize,
    palette: &[Colour],
    rng: &mut impl Rng,
) -> Vec<Colour> {
    let p = palette.len();
    let weights: Vec<f64> = (1..=p.min(baskets))
        .map(|k| binomial(p, k) * surjections(baskets, k) * (k as f64).powi(objects as i32))
        .collect();
    let mut u = rng.random::<f64>() * weights.iter().sum::<f64>();
    let mut k = weights.len();
    for (i, w) in weights.iter().enumerate() {
        if u < *w {
            k = i + 1;
            break;
        }
        u -= w;
    }
    let chosen: Vec<Colour> = palette.choose_multiple(rng, k).copied().collect();
    let basket_colours = loop {
        let map: Vec<usize> = (0..baskets).map(|_| rng.random_range(0..k)).collect();
        if (0..k).all(|c| map.contains(&c)) {
            break map;
        }
    };
    let mut colours: Vec<Colour> = (0..objects)
        .map(|_| chosen[rng.random_range(0..k)])
        .collect();
    colours.extend(basket_colours.into_iter().map(|i| chosen[i]));
    colours
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Maps from an m-set onto a k-set, by inclusion-exclusion.
fn surjections(m: usize, k: usize) -> f64 {
    (0..=k)
        .map(|j| {
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            sign * binomial(k, j) * ((k - j) as f64).powi(m as i32)
        })
        .sum()
}

/// The sequence of start states an experiment walks through.
#[derive(Clone, Debug)]
pub struct StartSchedule {
    mode: StartMode,
    current: Option<State>,
    /// The block `current` belongs to (under `Blocks`).
    block: u32,
    /// Colours handed out so far, so that a replacement is never one seen before.
    next_fresh: u8,
}

impl StartSchedule {
    pub fn new(mode: StartMode, layout: &Layout) -> StartSchedule {
        let next_fresh = layout.palette.iter().map(|c| c.0).max().unwrap_or(0) + 1;
        StartSchedule {
            mode,
            current: None,
            block: 0,
            next_fresh,
        }
    }

    /// A schedule resumed from a saved session whose episode in progress is `episode`
    /// (as `start` counts them).
    pub(crate) fn resume(
        mode: StartMode,
        current: Option<State>,
        next_fresh: u8,
        episode: Option<u32>,
    ) -> StartSchedule {
        StartSchedule {
            mode,
            current,
            block: block_of(mode, episode),
            next_fresh,
        }
    }

    /// The block's start state (under `Blocks`, or the one start under `Fixed`) and the
    /// next never-seen colour.
    pub(crate) fn position(&self) -> (Option<State>, u8) {
        (self.current, self.next_fresh)
    }

    /// The start state of episode `episode` after training (0-based), or of a training
    /// episode (`None`): the training shows the first block's start, so that every block
    /// holds `n` episodes of the robot alone.
    pub fn start(&mut self, episode: Option<u32>, layout: &Layout, rng: &mut impl Rng) -> State {
        let sampler = StartSampler::new(layout);
        let block = block_of(self.mode, episode);
        let state = match (self.mode, self.current) {
            (StartMode::Fixed, Some(s)) => s,
            (StartMode::Blocks(_), Some(mut s)) if block > self.block => {
                let mut present: Vec<Colour> = s.colours().to_vec();
                present.sort();
                present.dedup();
                let old = present[rng.random_range(0..present.len())];
                s.recolour(old, Colour(self.next_fresh));
                self.next_fresh = self.next_fresh.wrapping_add(1).max(1);
                s
            }
            (StartMode::Blocks(_), Some(s)) => s,
            _ => sampler.draw(rng),
        };
        self.current = Some(state);
        self.block = block;
        state
    }
}

/// The block of an episode after training (training episodes are in the first).
fn block_of(mode: StartMode, episode: Option<u32>) -> u32 {
    match (mode, episode) {
        (StartMode::Blocks(n), Some(e)) => e / n,
        _ => 0,
    }
}

impl Layout {
    /// Whether every object of a colouring has a basket of its colour.
    pub fn solvable(state: &State) -> bool {
        state
            .objects()
            .all(|o| state.baskets().any(|b| state.colour(b) == state.colour(o)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::collections::HashMap;

    #[test]
    fn counting_matches_enumeration() {
        // classic: 3 objects, 3 baskets, 3 colours -> 309 solvable of 729
        let w: f64 = (1..=3)
            .map(|k| binomial(3, k) * surjections(3, k) * (k as f64).powi(3))
            .sum();
        assert_eq!(w, 309.0);
        let mut count = 0;
        for code in 0..729 {
            let c: Vec<usize> = (0..6).map(|i| code / 3usize.pow(i) % 3).collect();
            if (0..3).all(|o| (3..6).any(|b| c[b] == c[o])) {
                count += 1;
            }
        }
        assert_eq!(count, 309);
    }

    #[test]
    fn colours_are_uniform_over_solvable_assignments() {
        let palette = [Colour(0), Colour(1), Colour(2)];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let draws = 309 * 300;
        let mut freq: HashMap<Vec<Colour>, u32> = HashMap::new();
        for _ in 0..draws {
            *freq
                .entry(draw_colours(3, 3, &palette, &mut rng))
                .or_default() += 1;
        }
        assert_eq!(freq.len(), 309);
        // chi-square with 308 degrees of freedom: mean 308, sd ~ 24.8; 5 sd is far out
        let expected = 300.0;
        let chi2: f64 = freq
            .values()
            .map(|&n| (n as f64 - expected).powi(2) / expected)
            .sum();
        assert!(chi2 < 308.0 + 5.0 * 24.8, "chi2 {chi2}");
    }

    proptest! {
        // a fixed seed: every run tries the same room seeds
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(20261214),
            ..ProptestConfig::default()
        })]
        #[test]
        fn every_draw_is_solvable(seed in any::<u64>(), large in any::<bool>()) {
            let layout = if large {
                Layout::load(std::path::Path::new("layouts/large.toml")).unwrap()
            } else {
                Layout::classic()
            };
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let s = StartSampler::new(&layout).draw(&mut rng);
            prop_assert!(Layout::solvable(&s));
            prop_assert!(s.colours().iter().all(|c| layout.palette.contains(c)));
            let mut pos: Vec<usize> = s.things().map(|t| s.position(t)).collect();
            pos.sort();
            pos.dedup();
            prop_assert_eq!(pos.len(), s.n_things());
            prop_assert!(s.carrying().is_none() && s.objects().all(|o| !s.in_basket(o)));
        }
    }

    #[test]
    fn blocks_replace_one_colour_by_a_new_one() {
        let layout = Layout::classic();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut sched = StartSchedule::new(StartMode::Blocks(3), &layout);
        // two training episodes show the first block's start, then blocks of 3 after them
        let taught: Vec<State> = (0..2)
            .map(|_| sched.start(None, &layout, &mut rng))
            .collect();
        let starts: Vec<State> = (0..9)
            .map(|e| sched.start(Some(e), &layout, &mut rng))
            .collect();
        assert_eq!(taught, [starts[0], starts[0]]);
        assert_eq!(starts[0], starts[2]);
        assert_eq!(starts[3], starts[5]);
        assert_ne!(starts[2], starts[3]);
        let mut seen: Vec<Colour> = layout.palette.clone();
        for b in [3, 6] {
            let (before, after) = (starts[b - 1], starts[b]);
            let changed: Vec<usize> = (0..6)
                .filter(|&i| before.colours()[i] != after.colours()[i])
                .collect();
            assert!(!changed.is_empty());
            let new = after.colours()[changed[0]];
            assert!(!seen.contains(&new), "colour {new} was seen before");
            assert!(changed.iter().all(|&i| after.colours()[i] == new));
            assert!(Layout::solvable(&after));
            seen.push(new);
        }
    }

    #[test]
    fn start_modes_parse() {
        assert_eq!(
            "blocks:200".parse::<StartMode>(),
            Ok(StartMode::Blocks(200))
        );
        assert!("blocks:0".parse::<StartMode>().is_err());
        assert!(
            "sometimes"
                .parse::<StartMode>()
                .unwrap_err()
                .to_string()
                .contains("fixed, random or blocks:N")
        );
    }
}
