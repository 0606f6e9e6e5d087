//! Tabular SMDP Q-learning (paper eq. 2) over any packed state key.

mod q;

pub use q::{QConfig, QLearner};
