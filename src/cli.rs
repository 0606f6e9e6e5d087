//! The command line: `sorter [tui|run|experiment|mln] ...`.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "sorter",
    version,
    about = "Teach a sorting robot by pointing; it generalises with Markov logic and keeps learning with SMDP Q-learning."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run episodes headless and write the per-episode CSV.
    Run(RunArgs),
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Which agent: q (SMDP Q-learning).
    #[arg(long, default_value = "q")]
    pub agent: sorter::agent::AgentKind,
    /// Episodes to run.
    #[arg(long, default_value_t = 1000)]
    pub episodes: u32,
    /// Start states: fixed, random, or blocks:N (a colour changes every N episodes).
    #[arg(long, default_value = "random")]
    pub start: sorter::domain::StartMode,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Room layout (TOML); the classic room when absent.
    #[arg(long)]
    pub layout: Option<PathBuf>,
    /// Write the per-episode CSV here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}
