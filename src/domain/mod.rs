//! The Sorter Domain of the paper (sections 2-3): things on positions, options, rewards,
//! durations and the exact optimal step count. Pure and allocation-free on the hot path.

mod action;
mod colour;
mod dynamics;
mod layout;
mod planner;
mod start;
mod state;

pub use action::{Action, ActionSet, MAX_ACTIONS};
pub use colour::{COLOUR_NAMES, Colour};
pub use dynamics::{
    Env, Outcome, REWARD_RIGHT_DROP, REWARD_STEP, REWARD_WRONG_DROP, StepError, apply,
};
pub use layout::{Layout, LayoutError, Position, Timing};
pub use planner::{optimal_return, optimal_steps, optimal_steps_by_search};
pub use start::{StartMode, StartSampler, StartSchedule, draw_colours};
pub use state::{MAX_BASKETS, MAX_OBJECTS, MAX_POSITIONS, MAX_THINGS, State, StateKey, Thing};
