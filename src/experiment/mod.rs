//! Headless runs and the paper's experiments: runners, seeds, statistics, CSV, tables.

mod compare;
mod csv;
mod curve;
mod decisions;
mod rules;
mod run;
mod stats;
mod svg;

pub use compare::{
    Arm, BLOCK_TAIL, CURVE_WINDOW, Outcome, SETTLED_BELOW, all_arms, compare, markdown,
};
pub use csv::{CSV_HEADER, csv_text};
pub use curve::{settled_at, window_means, worst_block_tail, worst_window_gap};
pub use decisions::{DECISIONS_HEADER, DecisionLog};
pub use rules::{PROBE_STATES, RuleOutcome, RuleScore, probe_states, rules, rules_markdown, score};
pub use run::{RunSummary, go_on_observed, run, run_learning, run_observed, summarise};
pub use stats::mean_ci;
pub use svg::{Band, Chart, SvgError, svg};
