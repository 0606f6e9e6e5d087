//! Headless runs and the paper's experiments: runners, seeds, statistics, CSV, tables.

mod compare;
mod csv;
mod decisions;
mod run;
mod stats;

pub use compare::{Arm, Outcome, all_arms, compare, markdown};
pub use csv::{CSV_HEADER, csv_text, write_csv};
pub use decisions::{DECISIONS_HEADER, DecisionLog};
pub use run::{RunSummary, run, run_observed, summarise};
pub use stats::mean_ci;
