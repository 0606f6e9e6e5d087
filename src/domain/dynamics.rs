//! Admissible options, transitions, rewards and durations; the Gymnasium-shaped [`Env`].

use super::action::{Action, ActionSet};
use super::layout::Layout;
use super::start::StartSampler;
use super::state::State;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

pub const REWARD_RIGHT_DROP: f64 = 50.0;
pub const REWARD_WRONG_DROP: f64 = -50.0;
pub const REWARD_STEP: f64 = -1.0;

impl State {
    /// Pickup when empty-handed at an unsorted object; Drop when carrying at a basket;
    /// Goto to every thing but the robot's place, sorted objects and the carried object.
    pub fn admissible(&self) -> ActionSet {
        let mut set = ActionSet::default();
        let here = self.robot_at;
        match self.carrying {
            None if self.is_object(here) && !self.in_basket(here) => set.insert(Action::Pickup),
            Some(_) if self.is_basket(here) => set.insert(Action::Drop),
            _ => {}
        }
        for t in self.things() {
            let sorted = self.in_basket(t);
            if t != here && !sorted && Some(t) != self.carrying {
                set.insert(Action::Goto(t));
            }
        }
        set
    }
}

/// The deterministic part of a step: next state and reward. `action` must be admissible.
pub fn apply(state: &State, action: Action) -> (State, f64) {
    debug_assert!(state.admissible().contains(action), "{action:?} in {state}");
    let mut next = *state;
    let reward = match action {
        Action::Pickup => {
            next.carrying = Some(state.robot_at);
            REWARD_STEP
        }
        Action::Drop => {
            let object = state.carrying.expect("Drop needs a carried object");
            let basket = state.robot_at;
            next.carrying = None;
            next.dropped_in[object.0 as usize] = Some(basket);
            if state.colour(object) == state.colour(basket) {
                REWARD_RIGHT_DROP
            } else {
                REWARD_WRONG_DROP
            }
        }
        Action::Goto(t) => {
            next.robot_at = t;
            REWARD_STEP
        }
    };
    (next, reward)
}

/// What one option did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    pub state: State,
    pub reward: f64,
    /// Time the option took (SMDP's tau), at least 1.
    pub tau: f64,
    /// Every object is in a basket.
    pub done: bool,
    /// The step cap cut the episode short.
    pub truncated: bool,
}

/// One room: the layout, the current state and the noise of durations.
#[derive(Clone, Debug)]
pub struct Env {
    layout: Layout,
    state: State,
    steps: u32,
    rng: ChaCha8Rng,
}

/// An option the room refuses.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StepError {
    #[error("the episode is over")]
    EpisodeOver,
    /// The option, as the paper names it (`Goto(B2)`).
    #[error("{0} is not admissible here")]
    NotAdmissible(String),
}

impl Env {
    pub fn new(layout: Layout, seed: u64) -> Env {
        Env::with_rng(layout, ChaCha8Rng::seed_from_u64(seed))
    }

    /// A room whose noise comes from `rng` (a stream of the caller's seed).
    pub fn with_rng(layout: Layout, mut rng: ChaCha8Rng) -> Env {
        let state = StartSampler::new(&layout).draw(&mut rng);
        Env {
            layout,
            state,
            steps: 0,
            rng,
        }
    }

    /// A room resumed from a saved session: its state, steps so far and noise stream.
    pub(crate) fn resume(layout: Layout, state: State, steps: u32, rng: ChaCha8Rng) -> Env {
        Env {
            layout,
            state,
            steps,
            rng,
        }
    }

    pub(crate) fn rng(&self) -> &ChaCha8Rng {
        &self.rng
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }
    pub fn state(&self) -> &State {
        &self.state
    }
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// Reseeds the room and starts an episode from a freshly drawn start state.
    pub fn reset(&mut self, seed: u64) -> State {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        let start = StartSampler::new(&self.layout).draw(&mut self.rng);
        self.start(start)
    }

    /// Starts an episode from `start`, keeping the noise stream going.
    pub fn start(&mut self, start: State) -> State {
        self.state = start;
        self.steps = 0;
        start
    }

    pub fn admissible(&self) -> ActionSet {
        self.state.admissible()
    }

    /// Executes an option; an inadmissible one is refused and changes nothing.
    pub fn step(&mut self, action: Action) -> Result<Outcome, StepError> {
        if self.state.is_done() {
            return Err(StepError::EpisodeOver);
        }
        if !self.state.admissible().contains(action) {
            return Err(StepError::NotAdmissible(action.describe(&self.state)));
        }
        let tau = self.duration(action);
        let (next, reward) = apply(&self.state, action);
        self.state = next;
        self.steps += 1;
        let done = next.is_done();
        Ok(Outcome {
            state: next,
            reward,
            tau,
            done,
            truncated: !done && self.steps >= self.layout.step_cap,
        })
    }

    /// Pickup and Drop take 1; Goto takes distance / speed scaled by sensor noise, at least 1.
    fn duration(&mut self, action: Action) -> f64 {
        match action {
            Action::Pickup | Action::Drop => 1.0,
            Action::Goto(t) => {
                let d = self.layout.distance(
                    self.state.position(self.state.robot_at),
                    self.state.position(t),
                );
                let noise = if self.layout.timing.noise_sd == 0.0 {
                    1.0
                } else {
                    let z: f64 = self.rng.sample(StandardNormal);
                    1.0 + self.layout.timing.noise_sd * z
                };
                (d / self.layout.timing.speed * noise).max(1.0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Colour, Thing};

    /// O1 red, O2 green, O3 blue; B1 red, B2 green, B3 blue; robot at `at`.
    fn classic_state(at: u8) -> State {
        let c = |i| Colour(i);
        State::new(
            3,
            3,
            &[c(0), c(1), c(2), c(0), c(1), c(2)],
            &[0, 1, 2, 3, 4, 5],
            Thing(at),
        )
    }

    fn set(actions: &[Action]) -> ActionSet {
        let mut s = ActionSet::default();
        actions.iter().for_each(|a| s.insert(*a));
        s
    }

    #[test]
    fn admissible_at_an_object_empty_handed() {
        let s = classic_state(0);
        let g = |i| Action::Goto(Thing(i));
        assert_eq!(
            s.admissible(),
            set(&[Action::Pickup, g(1), g(2), g(3), g(4), g(5)])
        );
    }

    #[test]
    fn admissible_at_a_basket_empty_handed() {
        let s = classic_state(4);
        let g = |i| Action::Goto(Thing(i));
        assert_eq!(s.admissible(), set(&[g(0), g(1), g(2), g(3), g(5)]));
    }

    #[test]
    fn admissible_while_carrying() {
        let (s, r) = apply(&classic_state(0), Action::Pickup);
        assert_eq!(r, REWARD_STEP);
        let g = |i| Action::Goto(Thing(i));
        // at O1 still, carrying it: no Pickup, no Drop, no Goto(O1)
        assert_eq!(s.admissible(), set(&[g(1), g(2), g(3), g(4), g(5)]));
        let (s, _) = apply(&s, g(3));
        assert_eq!(s.admissible(), set(&[Action::Drop, g(1), g(2), g(4), g(5)]));
        // after the drop, O1 is sorted and no longer a Goto target
        let (s, r) = apply(&s, Action::Drop);
        assert_eq!(r, REWARD_RIGHT_DROP);
        assert_eq!(s.admissible(), set(&[g(1), g(2), g(4), g(5)]));
        assert!(s.in_basket(Thing(0)));
        assert_eq!(s.dropped_in(Thing(0)), Some(Thing(3)));
    }

    #[test]
    fn wrong_drop_is_punished_and_final() {
        let s = classic_state(0);
        let (s, _) = apply(&s, Action::Pickup);
        let (s, _) = apply(&s, Action::Goto(Thing(4)));
        let (s, r) = apply(&s, Action::Drop);
        assert_eq!(r, REWARD_WRONG_DROP);
        assert!(s.in_basket(Thing(0)));
        assert!(!s.admissible().contains(Action::Goto(Thing(0))));
        // a sorted object can never be picked up again, even standing at it
        let mut at_sorted = s;
        at_sorted.robot_at = Thing(0);
        assert!(!at_sorted.admissible().contains(Action::Pickup));
    }

    #[test]
    fn episode_ends_when_all_sorted() {
        let mut env = Env::new(crate::domain::Layout::classic(), 1);
        env.start(classic_state(0));
        let plan = [0u8, 3, 1, 4, 2, 5];
        let mut last = None;
        for (i, o) in [0, 1, 2].iter().enumerate() {
            if i > 0 {
                env.step(Action::Goto(Thing(plan[2 * i]))).unwrap();
            }
            env.step(Action::Pickup).unwrap();
            env.step(Action::Goto(Thing(plan[2 * i + 1]))).unwrap();
            let out = env.step(Action::Drop).unwrap();
            assert_eq!(out.done, *o == 2);
            assert_eq!(out.reward, REWARD_RIGHT_DROP);
            last = Some(out);
        }
        assert!(last.unwrap().done);
        assert_eq!(env.steps(), 11);
        assert!(env.step(Action::Goto(Thing(0))).is_err());
    }

    #[test]
    fn step_refuses_inadmissible_and_changes_nothing() {
        let mut env = Env::new(crate::domain::Layout::classic(), 1);
        let s = env.start(classic_state(0));
        assert_eq!(
            env.step(Action::Drop).unwrap_err().to_string(),
            "Drop is not admissible here"
        );
        assert_eq!(*env.state(), s);
        assert_eq!(env.steps(), 0);
    }

    #[test]
    fn step_cap_truncates() {
        let mut layout = crate::domain::Layout::classic();
        layout.step_cap = 12;
        let mut env = Env::new(layout, 1);
        env.start(classic_state(0));
        for i in 0..12 {
            let out = env.step(Action::Goto(Thing(3 + (i % 2)))).unwrap();
            assert_eq!(out.truncated, i == 11);
            assert!(!out.done);
        }
    }

    #[test]
    fn durations_follow_distance() {
        let mut layout = crate::domain::Layout::classic();
        layout.timing.noise_sd = 0.0;
        let mut env = Env::new(layout, 1);
        env.start(classic_state(0));
        assert_eq!(env.step(Action::Pickup).unwrap().tau, 1.0);
        // P1 (0,0) to P6 (8,4) at speed 2: sqrt(80)/2
        let tau = env.step(Action::Goto(Thing(5))).unwrap().tau;
        assert!((tau - 80f64.sqrt() / 2.0).abs() < 1e-12);
        assert_eq!(env.step(Action::Drop).unwrap().tau, 1.0);
    }

    #[test]
    fn noisy_durations_are_at_least_one_and_seeded() {
        let run = |seed| {
            let mut env = Env::new(crate::domain::Layout::classic(), seed);
            env.start(classic_state(0));
            (0..50)
                .map(|i| env.step(Action::Goto(Thing(1 + (i % 2)))).unwrap().tau)
                .collect::<Vec<_>>()
        };
        let a = run(7);
        assert_eq!(a, run(7));
        assert_ne!(a, run(8));
        assert!(a.iter().all(|t| *t >= 1.0));
        assert!(a.iter().any(|t| (*t - 2.0).abs() > 1e-9));
    }
}
