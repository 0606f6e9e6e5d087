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
    /// The terminal app: teach the robot by pointing, then watch its three models.
    Tui(TuiArgs),
    /// Run episodes headless and write the per-episode CSV.
    Run(RunArgs),
}

#[derive(Args, Debug)]
pub struct TuiArgs {
    /// Room layout (TOML); the classic room when absent.
    #[arg(long)]
    pub layout: Option<PathBuf>,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Instructed episodes before the models are learned.
    #[arg(long, default_value_t = 6)]
    pub train_episodes: u32,
    /// Who teaches the training episodes: human (you, with the keys), oracle or noisy:P.
    #[arg(long, default_value = "human")]
    pub teacher: sorter::instruct::TeacherKind,
    /// Confidence measure for arbitration: margin, entropy, visits, returns.
    #[arg(long)]
    pub confidence: Option<sorter::agent::ConfidenceKind>,
    /// Only ASCII: no box drawing or other special glyphs (for plain terminals).
    #[arg(long)]
    pub ascii: bool,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Which agent: q (SMDP Q-learning), pi (Pi+Q), phi (Phi+Q), if (Pi+Phi+Q).
    #[arg(long, default_value = "if")]
    pub agent: sorter::agent::AgentKind,
    /// Confidence measure for arbitration: margin, entropy, visits, returns.
    #[arg(long, default_value = "margin")]
    pub confidence: sorter::agent::ConfidenceKind,
    /// Who teaches the training episodes: oracle or noisy:P.
    #[arg(long, default_value = "oracle", value_parser = parse_automatic_teacher)]
    pub teacher: sorter::instruct::TeacherKind,
    /// Instructed episodes before the models are learned.
    #[arg(long, default_value_t = 6)]
    pub train_episodes: u32,
    /// Episodes to run alone after training.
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
    /// Print the learned models' formulas with weights (Alchemy syntax).
    #[arg(long)]
    pub print_models: bool,
}

/// Headless runs have nobody at the keyboard.
fn parse_automatic_teacher(s: &str) -> Result<sorter::instruct::TeacherKind, String> {
    match s.parse()? {
        sorter::instruct::TeacherKind::Human => {
            Err("a headless run needs an automatic teacher: oracle or noisy:P".into())
        }
        t => Ok(t),
    }
}
