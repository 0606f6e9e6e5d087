//! Headless runs and the paper's experiments: runners, CSV, summaries.

mod csv;
mod run;

pub use csv::{CSV_HEADER, csv_text, write_csv};
pub use run::{RunSummary, run, summarise};
