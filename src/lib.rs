//! sorter: teach a sorting robot by pointing; it generalises the gestures into Markov logic
//! networks and keeps learning by itself with SMDP Q-learning (see README.md).

pub mod agent;
pub mod domain;
pub mod escape;
pub mod experiment;
pub mod files;
pub mod instruct;
pub mod mln;
pub mod named;
pub mod out_of_memory;
pub mod rl;
pub mod save;
pub mod serve;
pub mod tui;
