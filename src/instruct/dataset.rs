//! D_pi and D_Phi: what the teacher showed, both readings kept.

use crate::domain::{Action, State, Thing};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PiExample {
    pub state: State,
    pub action: Action,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhiExample {
    pub state: State,
    pub binding: Thing,
}

/// Both datasets; cheap to clone and `Send`, so models can be learned on a worker thread.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainingData {
    pub pi: Vec<PiExample>,
    pub phi: Vec<PhiExample>,
}
