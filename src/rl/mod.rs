//! Tabular SMDP Q-learning (paper eq. 2) over any packed state key, in compact rows within
//! a bound on their memory.

mod q;
mod table;

pub use q::{DEFAULT_MAX_Q_BYTES, QConfig, QLearner};
pub use table::{CELL_BYTES, ROW_BYTES, Row};
