//! The command line: `sorter [tui|run|experiment|mln|serve] ...`.

use clap::{Args, Parser, Subcommand};
use sorter::instruct::TeacherKind;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "sorter",
    version,
    about = "Teach a sorting robot by pointing; it generalises with Markov logic and keeps learning with SMDP Q-learning.",
    args_conflicts_with_subcommands = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// `sorter` alone is `sorter tui`, and takes its flags.
    #[command(flatten)]
    pub tui: TuiArgs,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// The terminal app: teach the robot by pointing, then watch its three models.
    Tui(TuiArgs),
    /// Run episodes headless and write the per-episode CSV.
    Run(RunArgs),
    /// Run an experiment over many seeds and write its tables.
    Experiment(ExperimentArgs),
    /// Print one saved episode's decisions with why each went as it did.
    Explain(ExplainArgs),
    /// The Markov logic engine with Alchemy's flags: infer, learnwts, learnstruct
    /// (`sorter mln help` lists them).
    #[command(disable_help_flag = true)]
    Mln(MlnArgs),
    /// The app over SSH: every visitor (`ssh -p 2222 NAME@HOST`) gets a private session.
    Serve(ServeArgs),
}

// Each command lists its own flags, so that `--layout` or `--seed` stands in several of
// these structs, each time with that command's help.
#[derive(Args, Debug)]
pub struct ServeArgs {
    /// Address and port to listen on (loopback only unless told otherwise; port 0 picks a
    /// free one).
    #[arg(long, default_value = "127.0.0.1:2222")]
    pub listen: std::net::SocketAddr,
    /// The server's key, made on the first start and kept (mode 0600) so that clients see
    /// the same fingerprint every time.
    #[arg(long, default_value = "saves/serve/host_key")]
    pub host_key: PathBuf,
    /// The public keys that may connect (OpenSSH's authorized_keys format).
    #[arg(long)]
    pub authorized_keys: Option<PathBuf>,
    /// Let anyone in, with any key or none (a public demo); said as a warning at start.
    #[arg(long)]
    pub open: bool,
    /// Sessions at once at most.
    #[arg(long, default_value_t = 16, allow_hyphen_values = true, value_parser = whole::<usize>)]
    pub max_sessions: usize,
    /// Sessions at once from one address at most.
    #[arg(long, default_value_t = 4, allow_hyphen_values = true, value_parser = whole::<usize>)]
    pub max_per_address: usize,
    /// Seconds without a key after which a session is closed (autosaved).
    #[arg(long, default_value_t = 600, allow_hyphen_values = true, value_parser = whole::<u64>)]
    pub idle_timeout: u64,
    /// The connection log [default: serve.log beside the host key].
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Room layout of a new session: a TOML file, or `classic` / `large`; classic when absent.
    #[arg(long)]
    pub layout: Option<PathBuf>,
    /// Who teaches a new session: human (the visitor) or oracle.
    #[arg(long, default_value = "human", value_parser = parse_serve_teacher)]
    pub teacher: sorter::instruct::TeacherKind,
    /// Instructed episodes before the models are learned.
    #[arg(long, default_value_t = 6, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub train_episodes: u32,
    /// No mouse: visitors' clicks and wheel go to their terminal (to select text).
    #[arg(long)]
    pub no_mouse: bool,
    /// Questions each visitor's robot may ask them after the teaching, as `sorter tui
    /// --ask-budget` (0 never asks; a resumed autosave takes it too, its count afresh).
    #[arg(long, default_value_t = 0, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub ask_budget: u32,
    #[command(flatten)]
    pub limits: sorter::serve::Limits,
    #[command(flatten)]
    pub audience: sorter::serve::config::Audience,
}

/// A served session is taught by the visitor or shows the oracle.
fn parse_serve_teacher(s: &str) -> Result<sorter::instruct::TeacherKind, String> {
    match s
        .parse()
        .map_err(|e: sorter::named::NameError| e.to_string())?
    {
        t @ (sorter::instruct::TeacherKind::Human | sorter::instruct::TeacherKind::Oracle) => Ok(t),
        _ => Err("expected human or oracle".into()),
    }
}

#[derive(Args, Debug)]
pub struct MlnArgs {
    /// infer|learnwts|learnstruct followed by Alchemy-style flags (-i, -e, -r, -q, -t, -o, -ne, ...).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 0..)]
    pub args: Vec<String>,
}

#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct ExperimentArgs {
    #[command(subcommand)]
    pub merge: Option<ExperimentCommand>,
    /// Which experiment (all: every one, sharing the runs they have in common).
    #[arg(required = true)]
    pub name: Option<sorter::experiment::Experiment>,
    /// Seeds: N (1 to N), A..B (A to B) or a list of them (1..10,15).
    #[arg(long, default_value = "30", allow_hyphen_values = true)]
    pub seeds: sorter::experiment::SeedList,
    /// Where DIR/<experiment>/ (summary.md, runs.csv, curves.csv, figures) goes.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Runs at once (the results do not depend on it); all cores when absent.
    #[arg(long, allow_hyphen_values = true, value_parser = whole::<usize>)]
    pub jobs: Option<usize>,
    /// How the pi model is built.
    #[arg(long, default_value = "per-option")]
    pub pi_model: sorter::instruct::PiForm,
    /// Episodes alone after training (exp1: five blocks of a fifth each).
    #[arg(long, default_value_t = 1000, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub episodes: u32,
    /// Instructed episodes before the models are learned (demos varies it).
    #[arg(long, default_value_t = 6, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub train_episodes: u32,
    #[arg(long, default_value = "oracle", value_parser = parse_automatic_teacher,
          help = format!("Who teaches: {} (noise varies it)", TeacherKind::listed(true, false)))]
    pub teacher: sorter::instruct::TeacherKind,
    /// Confidence measure of the instructed agents (confidence varies it).
    #[arg(long, default_value = "critic")]
    pub confidence: sorter::agent::ConfidenceKind,
    /// Room layout: a TOML file, or `classic` / `large` (the embedded rooms); classic when absent.
    #[arg(long)]
    pub layout: Option<PathBuf>,
    /// Where transfer runs: a TOML file, or `classic` / `large`; large when absent.
    #[arg(long)]
    pub transfer_layout: Option<PathBuf>,
    /// Learn the instruction models from the teacher's examples alone, once, as the paper
    /// does (no examples earned from rewards, no relearning).
    #[arg(long)]
    pub teacher_only: bool,
    /// Questions each robot may ask its teacher in a run (`ask` varies it; 0 never asks).
    #[arg(long, default_value_t = 0, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub ask_budget: u32,
}

#[derive(Subcommand, Debug)]
pub enum ExperimentCommand {
    /// Join the runs of several `--out` folders (other seeds of one command) into one
    /// report, the same bytes as a single run over all their seeds.
    Merge(MergeArgs),
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The `--out` folders of the runs to join.
    #[arg(required = true, num_args = 1..)]
    pub dirs: Vec<PathBuf>,
    /// Where DIR/<experiment>/ goes (`out` when absent).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct ExplainArgs {
    /// The session file (a save or saves/autosave.toml).
    #[arg(long)]
    pub load: PathBuf,
    /// The episode, counted from 1 as the app's history counts (the CSV's episode + 1).
    #[arg(long, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub episode: u32,
    /// Only this step of it (from 1).
    #[arg(long, allow_hyphen_values = true, value_parser = whole::<usize>)]
    pub step: Option<usize>,
}

#[derive(Args, Debug)]
#[command(group = clap::ArgGroup::new("watchers").args(["share_keys", "share_open"]))]
pub struct TuiArgs {
    /// Room layout: a TOML file, or `classic` / `large` (the embedded rooms); classic when absent.
    #[arg(long)]
    pub layout: Option<PathBuf>,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true, value_parser = whole::<u64>)]
    pub seed: u64,
    /// Instructed episodes before the models are learned.
    #[arg(long, default_value_t = 6, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub train_episodes: u32,
    #[arg(long, default_value = "human",
          help = format!("Who teaches the training episodes: {}", TeacherKind::listed(false, true)))]
    pub teacher: sorter::instruct::TeacherKind,
    /// Confidence measure for arbitration (margin is the paper's) [default: critic].
    #[arg(long)]
    pub confidence: Option<sorter::agent::ConfidenceKind>,
    /// Only ASCII: no box drawing or other special glyphs (for plain terminals).
    #[arg(long)]
    pub ascii: bool,
    /// No mouse: clicks and the wheel go to the terminal (to select text), not the app.
    #[arg(long)]
    pub no_mouse: bool,
    /// Share this screen, read-only, over SSH: watchers log in as `watch` at this address
    /// (port 0 picks a free one; the app's first message says which).
    #[arg(long, value_name = "ADDR:PORT", requires = "watchers")]
    pub share: Option<std::net::SocketAddr>,
    /// Keys that may watch the shared screen (OpenSSH's authorized_keys format).
    #[arg(
        long,
        value_name = "FILE",
        requires = "share",
        conflicts_with = "share_open"
    )]
    pub share_keys: Option<PathBuf>,
    /// Let anyone who can reach the address watch, with any key or none.
    #[arg(long, requires = "share")]
    pub share_open: bool,
    /// Questions the robot may ask you after the teaching, where its models disagree or
    /// are unsure about a Drop or a Goto to a basket (0 never asks; a loaded session
    /// takes it too, its count starting afresh).
    #[arg(long, default_value_t = 0, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub ask_budget: u32,
    /// Resume a saved session (a file), or pick one from a folder of saves (`saves`).
    #[arg(long, conflicts_with_all = ["layout", "seed", "train_episodes", "teacher", "confidence"])]
    pub load: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Which agent of the paper's section 6.
    #[arg(long, default_value = "if")]
    pub agent: sorter::agent::AgentKind,
    /// Confidence measure for arbitration (margin is the paper's).
    #[arg(long, default_value = "critic")]
    pub confidence: sorter::agent::ConfidenceKind,
    #[arg(long, default_value = "oracle", value_parser = parse_automatic_teacher,
          help = format!("Who teaches the training episodes: {}", TeacherKind::listed(true, false)))]
    pub teacher: sorter::instruct::TeacherKind,
    /// Instructed episodes before the models are learned.
    #[arg(long, default_value_t = 6, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub train_episodes: u32,
    /// How the pi model is built.
    #[arg(long, default_value = "per-option")]
    pub pi_model: sorter::instruct::PiForm,
    /// Episodes to run alone after training.
    #[arg(long, default_value_t = 1000, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub episodes: u32,
    /// Start states: fixed, random, or blocks:N (a colour changes every N episodes).
    #[arg(long, default_value = "random")]
    pub start: sorter::domain::StartMode,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true, value_parser = whole::<u64>)]
    pub seed: u64,
    /// Room layout: a TOML file, or `classic` / `large` (the embedded rooms); classic when absent.
    #[arg(long)]
    pub layout: Option<PathBuf>,
    /// Teach in this room (a TOML file, or `classic` / `large`), then run in --layout with no new teaching:
    /// the models and their examples go along, the Q-tables start afresh.
    #[arg(long)]
    pub train_layout: Option<PathBuf>,
    /// Write the per-episode CSV here.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write every post-training decision here (CSV: each model's confidence, proposal and
    /// distribution, the winner, whether a tie decided).
    #[arg(long)]
    pub decisions: Option<PathBuf>,
    /// Add a column `why` to --decisions: each model's top three reasons (the MLN clauses'
    /// contributions to its log-odds, the Q-values) and who won the arbitration by how much.
    #[arg(long)]
    pub explain: bool,
    /// Questions the robot may ask the teacher where its models disagree or are unsure
    /// about a Drop or a Goto to a basket (the teacher answers; 0 never asks).
    #[arg(long, default_value_t = 0, allow_hyphen_values = true, value_parser = whole::<u32>)]
    pub ask_budget: u32,
    /// Print the learned models' formulas with weights (Alchemy syntax).
    #[arg(long)]
    pub print_models: bool,
    /// Learn the instruction models from the teacher's examples alone, once, as the paper
    /// does (no examples earned from rewards, no relearning).
    #[arg(long)]
    pub teacher_only: bool,
    /// Save the session at the end (a session file, see "Saving and resuming"); not with
    /// --train-layout, whose examples are states of another room than the session's.
    #[arg(long, conflicts_with = "train_layout")]
    pub save: Option<PathBuf>,
    /// Go on with a saved session for --episodes more episodes (its own room, agent,
    /// teacher and seed; the flags that would set them are refused).
    #[arg(long, conflicts_with_all = ["agent", "confidence", "teacher", "train_episodes", "pi_model", "start", "seed", "layout", "train_layout", "teacher_only"])]
    pub load: Option<PathBuf>,
}

/// Headless runs have nobody at the keyboard.
fn parse_automatic_teacher(s: &str) -> Result<sorter::instruct::TeacherKind, String> {
    // a bad name lists only the teachers this command takes
    let automatic = || {
        let names = TeacherKind::listed(true, false);
        sorter::named::NameError::new(format!("{names} with 0 <= P <= 1"), s).to_string()
    };
    match s
        .parse()
        .map_err(|_: sorter::named::NameError| automatic())?
    {
        sorter::instruct::TeacherKind::Human => {
            let names = TeacherKind::listed(true, false);
            Err(format!(
                "a headless run needs an automatic teacher: {names}"
            ))
        }
        t => Ok(t),
    }
}

/// A whole number for a count or seed flag: `-1`, `2.5` or `many` are explained, not
/// taken for flags or left as a parser's `invalid digit`.
fn whole<T: std::str::FromStr>(s: &str) -> Result<T, String> {
    s.parse::<T>().map_err(|_| {
        let shown = sorter::escape::escape_controls(s);
        if !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()) {
            format!("expected a whole number, found `{shown}`, which is too large")
        } else {
            format!("expected a whole number (0, 1, 2, ...), found `{shown}`")
        }
    })
}
