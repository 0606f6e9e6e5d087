//! D_pi and D_Phi: what the teacher showed, both readings kept; and the examples the robot
//! earned itself, labelled by the rewards its own options brought.

use crate::domain::{Action, REWARD_STEP, State, Thing};

/// What the environment said of an example's option at its state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Verdict {
    /// Shown by the teacher, and no reward contradicted it.
    Shown,
    /// The option earned a bonus (a reward above the step cost).
    Rewarded,
    /// The option earned a penalty (a reward below the step cost): wrong here, whoever
    /// chose it.
    Penalised,
}

impl Verdict {
    /// The verdict a reward carries: None for the plain step cost, which says nothing.
    pub fn of_reward(reward: f64) -> Option<Verdict> {
        if reward > REWARD_STEP {
            Some(Verdict::Rewarded)
        } else if reward < REWARD_STEP {
            Some(Verdict::Penalised)
        } else {
            None
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PiExample {
    pub state: State,
    pub action: Action,
    pub verdict: Verdict,
    /// Shown by the teacher (true) or earned by the robot's own option.
    pub taught: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhiExample {
    pub state: State,
    pub binding: Thing,
}

/// Both datasets and the earned examples; cheap to clone and `Send`, so models can be
/// learned on a worker thread.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainingData {
    /// D_pi: the teacher's pi readings (a gesture the environment penalised is kept,
    /// marked `Penalised`).
    pub pi: Vec<PiExample>,
    /// D_Phi: the teacher's Phi readings.
    pub phi: Vec<PhiExample>,
    /// The robot's own options whose rewards surprised its pi model.
    pub earned: Vec<PiExample>,
}

impl TrainingData {
    /// Whether an earned example of this option at this state is already known.
    pub fn has_earned(&self, state: &State, action: Action) -> bool {
        let key = state.key();
        self.earned
            .iter()
            .any(|e| e.action == action && e.state.key() == key)
    }
}
