//! Headless runs and the paper's experiments: runners, seeds, statistics, CSV, tables.

mod csv;
mod curve;
mod decisions;
mod explain;
mod figures;
mod merge;
mod report;
mod rules;
mod run;
mod seeds;
mod series;
mod stats;
mod suite;
mod svg;
mod svg_points;

pub use csv::{CSV_HEADER, csv_text};
pub use curve::settled_at;
pub use decisions::{DECISIONS_HEADER, DecisionLog};
pub use explain::{ReplayError, explain_episode};
pub use merge::{
    MergeError, PARTS_FILE, Part, merge_runs, merged_args, merged_seeds, without_seeds_and_out,
};
pub use report::{FILES, ReportFile, file_names, label, paper_name, report, summary};
pub use rules::{
    PROBE_EPISODE, PROBE_STATES, RuleOutcome, RuleScore, is_colour_clause, is_colour_rule,
    probe_states, rules_markdown, score,
};
pub use run::{RunSummary, go_on_observed, run, run_observed, summarise};
pub use seeds::{MAX_SEEDS, SeedList};
pub use series::{
    Curve, SMOOTHING, WINDOW, curve, smooth, smoothed_curve, stays_within, window_mean, windows,
    with_interval,
};
pub use stats::mean_ci;
pub use suite::{
    Arm, BLOCKS, DEMOS, Experiment, NOISE_LEVELS, Run, Settings, Teaching, erring_teachers,
    in_parallel, run_arms, taught,
};
pub use svg::{Band, Chart, PALETTE, SvgError, svg};
