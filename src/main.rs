mod cli;

use clap::Parser;
use cli::{Cli, Command, ExperimentArgs, RunArgs, TuiArgs};
use sorter::agent::SessionConfig;
use sorter::domain::Layout;
use sorter::experiment::{DecisionLog, csv_text, go_on_observed, run_observed, summarise};
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // clap's first line says what was wrong; the usage block below it is noise here,
            // but for a value not among a flag's, the values are what the user needs
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("bad arguments");
            let values = match e.get(clap::error::ContextKind::ValidValue) {
                Some(clap::error::ContextValue::Strings(v)) => {
                    format!(": expected one of {}", v.join(", "))
                }
                _ => String::new(),
            };
            say_err(&format!(
                "sorter: {}{values} (see sorter --help)",
                first.trim_start_matches("error: ")
            ));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Some(Command::Run(args)) => run_command(args),
        Some(Command::Experiment(args)) => experiment_command(args),
        Some(Command::Tui(args)) => tui_command(args),
        Some(Command::Mln(args)) => sorter::mln::cli::run(&args.args)
            .map_err(|e| Failure::Message(e.to_string()))
            .and_then(|summary| out(&format!("{summary}\n"))),
        None => tui_command(cli.tui),
    };
    match result {
        Ok(()) | Err(Failure::StdoutGone) => ExitCode::SUCCESS,
        Err(Failure::Message(message)) => {
            say_err(&format!("sorter: {message}"));
            ExitCode::FAILURE
        }
    }
}

/// Why a command stopped early.
enum Failure {
    /// One line for stderr, exit status 1.
    Message(String),
    /// The reader of stdout went away (`sorter ... | head`): nothing left to say.
    StdoutGone,
}

impl From<String> for Failure {
    fn from(message: String) -> Failure {
        Failure::Message(message)
    }
}

impl From<&str> for Failure {
    fn from(message: &str) -> Failure {
        Failure::Message(message.to_string())
    }
}

/// Writes to stdout; a failed write (a full disk, a closed pipe) is an error, not a panic.
fn out(text: &str) -> Result<(), Failure> {
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Failure::StdoutGone),
        Err(e) => Err(format!("cannot write to stdout: {e}").into()),
    }
}

/// One line to stderr; if even stderr is gone there is no one left to tell.
fn say_err(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// Checks before a long run that an output file can be written at its end.
fn check_output(path: &Path, what: &str) -> Result<(), String> {
    sorter::files::check_writable(path).map_err(|e| cannot_write(path, what, e))
}

/// Writes an output file through a temporary file and a rename.
fn write_output(path: &Path, bytes: &[u8], what: &str) -> Result<(), String> {
    sorter::files::write_atomic(path, bytes).map_err(|e| cannot_write(path, what, e))
}

fn cannot_write(path: &Path, what: &str, e: sorter::files::FileError) -> String {
    format!("{}: cannot write {what}: {e}", path.display())
}

/// Training plus post-training episodes, which must fit the episode counter.
fn total_episodes(train: u32, episodes: u32) -> Result<u32, String> {
    train.checked_add(episodes).ok_or_else(|| {
        format!(
            "--train-episodes {train} + --episodes {episodes}: expected at most {} episodes in all",
            u32::MAX
        )
    })
}

/// Seeds one experiment runs at most (every run's CSV is kept in memory until the end).
const MAX_SEEDS: u64 = 10_000;

fn tui_command(args: TuiArgs) -> Result<(), Failure> {
    if args.train_episodes == 0 {
        return Err(
            "--train-episodes must be at least 1: the models learn from the teaching".into(),
        );
    }
    let options = sorter::tui::Options {
        layout: load_layout(&args.layout)?,
        seed: args.seed,
        train_episodes: args.train_episodes,
        teacher: args.teacher,
        confidence: args.confidence,
        ascii: args.ascii,
        load: args.load,
    };
    sorter::tui::run(options).map_err(|e| Failure::Message(e.to_string()))
}

fn load_layout(path: &Option<std::path::PathBuf>) -> Result<Layout, String> {
    match path {
        Some(p) => Layout::load(p).map_err(|e| e.to_string()),
        None => Ok(Layout::classic()),
    }
}

fn run_command(args: RunArgs) -> Result<(), Failure> {
    let loaded = match &args.load {
        Some(path) => Some(sorter::save::load(path).map_err(|e| e.to_string())?),
        None => None,
    };
    if loaded.is_none() && args.train_episodes == 0 && args.agent != sorter::agent::AgentKind::Q {
        return Err(format!(
            "--train-episodes 0 with --agent {}: expected at least 1, its models learn from the teaching (only --agent q needs none)",
            args.agent
        )
        .into());
    }
    let total = match &loaded {
        Some(_) => args.episodes,
        None => total_episodes(args.train_episodes, args.episodes)?,
    };
    if let Some(path) = &args.csv {
        check_output(path, "CSV")?;
    }
    if let Some(path) = &args.decisions {
        check_output(path, "the decisions")?;
    }
    if let Some(path) = &args.save {
        check_output(path, "the session")?;
    }
    if let (Some(a), Some(b)) = (&args.csv, &args.decisions)
        && sorter::files::same_file(a, b)
    {
        return Err(format!(
            "--csv and --decisions both name {}: expected two different files",
            a.display()
        )
        .into());
    }
    let mut progress = Progress::new(total);
    let mut log = args.decisions.as_ref().map(|_| DecisionLog::new());
    let mut show = |done, total| progress.update(done, total);
    let mut observe = |episode, report: &_| {
        if let Some(log) = &mut log {
            log.record(episode, report);
        }
    };
    let session = match loaded {
        Some(session) => go_on_observed(session, args.episodes, &mut show, &mut observe),
        None => {
            let layout = load_layout(&args.layout)?;
            let mut config = SessionConfig::new(layout, args.agent, args.start, args.seed);
            config.confidence = args.confidence;
            config.teacher = args.teacher;
            config.train_episodes = args.train_episodes;
            config.pi_form = args.pi_model;
            config.learn_from_rewards = !args.teacher_only;
            run_observed(config, args.episodes, &mut show, &mut observe)
        }
    };
    progress.finish();
    let session = session.map_err(|e| format!("model learning failed: {e}"))?;
    let rows = session.history();
    if let Some(path) = &args.csv {
        write_output(path, csv_text(rows).as_bytes(), "CSV")?;
    }
    if let Some(path) = &args.save {
        sorter::save::save(path, &session)
            .map_err(|e| format!("{}: cannot save the session: {e}", path.display()))?;
    }
    if let (Some(path), Some(log)) = (&args.decisions, &log) {
        write_output(path, log.text().as_bytes(), "the decisions")?;
    }
    let mut text = String::new();
    if args.print_models {
        match session.models() {
            Some(m) => text.push_str(&m.to_alchemy()),
            None => text.push_str(&format!(
                "// agent {} learns no instruction models\n",
                args.agent
            )),
        }
    }
    text.push_str(&format!("{}\n", summarise(rows, 100)));
    let s = session.stats();
    if s.decisions > 0 {
        let pct = |n: u64| 100.0 * n as f64 / s.decisions as f64;
        let rule = session.config().confidence.tie_rule();
        text.push_str(&format!(
            "decisions after training {}: won by pi {:.1}% Phi {:.1}% Q {:.1}%; ties {:.1}% (broken {rule}: to pi {}, to Phi {}, to Q {})\n",
            s.decisions,
            pct(s.wins[0]),
            pct(s.wins[1]),
            pct(s.wins[2]),
            pct(s.ties),
            s.tie_wins[0],
            s.tie_wins[1],
            s.tie_wins[2]
        ));
    }
    if session.has_models() {
        let (earned, penalised) = session.earned_sizes();
        text.push_str(&format!(
            "models learned {} times; examples the robot earned {earned}; taught options the rewards penalised {penalised}\n",
            session.learnings()
        ));
    }
    out(&text)
}

fn experiment_command(args: ExperimentArgs) -> Result<(), Failure> {
    let layout = load_layout(&args.layout)?;
    let mut base = SessionConfig::new(layout, sorter::agent::AgentKind::If, args.start, 1);
    base.teacher = args.teacher;
    base.train_episodes = args.train_episodes;
    base.pi_form = args.pi_model;
    base.learn_from_rewards = !args.teacher_only;
    if !(1..=MAX_SEEDS).contains(&args.seeds) {
        return Err(format!(
            "--seeds must be from 1 to {MAX_SEEDS}, found {}",
            args.seeds
        )
        .into());
    }
    if args.episodes == 0 {
        return Err(
            "--episodes must be at least 1: the tables summarise the episodes after training"
                .into(),
        );
    }
    total_episodes(args.train_episodes, args.episodes)?;
    let seeds: Vec<u64> = (1..=args.seeds).collect();
    if args.name == "rules" {
        return rules_command(&args, &base, &seeds);
    }
    let arms: Vec<_> = sorter::experiment::all_arms()
        .into_iter()
        .filter(|a| args.agents.is_empty() || args.agents.contains(&a.agent))
        // Q alone has no measure: it stays whatever measures are asked for
        .filter(|a| {
            a.agent == sorter::agent::AgentKind::Q
                || args.measures.is_empty()
                || args.measures.contains(&a.confidence)
        })
        .collect();
    if arms.is_empty() {
        return Err("--agents and --measures leave no arm to run".into());
    }
    // before the runs, so that a bad --out fails now rather than after them
    let runs = args.out.join("runs");
    std::fs::create_dir_all(&runs)
        .map_err(|e| format!("{}: cannot create folder: {e}", runs.display()))?;
    let table_path = args.out.join(format!("{}.md", args.name));
    check_output(&table_path, "the table")?;
    let run_path = |arm: &sorter::experiment::Arm, seed: u64| {
        runs.join(format!("{}-{}-seed{seed}.csv", arm.agent, arm.confidence))
    };
    for arm in &arms {
        for &seed in &seeds {
            let path = run_path(arm, seed);
            sorter::files::check_replaceable(&path)
                .map_err(|e| cannot_write(&path, "a run's CSV", e))?;
        }
    }
    // no more workers than runs
    let jobs = args.jobs.clamp(1, arms.len() * seeds.len());
    say_err(&format!(
        "experiment {}: {} runs on {jobs} threads",
        args.name,
        arms.len() * seeds.len(),
    ));
    let outcomes = sorter::experiment::compare(&base, &arms, &seeds, args.episodes, jobs)
        .map_err(|e| format!("model learning failed: {e}"))?;
    for o in &outcomes {
        let path = run_path(&o.arm, o.seed);
        write_output(&path, csv_text(&o.history).as_bytes(), "a run's CSV")?;
    }
    let blocks = match args.start {
        sorter::domain::StartMode::Blocks(n) => Some(n),
        _ => None,
    };
    let table = sorter::experiment::markdown(&outcomes, &arms, blocks);
    write_output(&table_path, table.as_bytes(), "the table")?;
    out(&table)
}

/// `sorter experiment rules`: IF (with the default confidence) for every seed, its pi
/// model scored against the colour rule after the teaching and at the end.
fn rules_command(
    args: &ExperimentArgs,
    base: &SessionConfig,
    seeds: &[u64],
) -> Result<(), Failure> {
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("{}: cannot create folder: {e}", args.out.display()))?;
    let table_path = args.out.join("rules.md");
    check_output(&table_path, "the table")?;
    let jobs = args.jobs.clamp(1, seeds.len());
    say_err(&format!(
        "experiment rules: {} runs on {jobs} threads, {} probe states",
        seeds.len(),
        sorter::experiment::PROBE_STATES
    ));
    let outcomes = sorter::experiment::rules(base, seeds, args.episodes, jobs)
        .map_err(|e| format!("model learning failed: {e}"))?;
    let table = sorter::experiment::rules_markdown(&outcomes);
    write_output(&table_path, table.as_bytes(), "the table")?;
    out(&table)
}

/// Progress on stderr: a bar on a terminal, a line per tenth for long runs elsewhere.
struct Progress {
    tty: bool,
    shown: u32,
    long: bool,
}

impl Progress {
    fn new(total: u32) -> Progress {
        Progress {
            tty: std::io::stderr().is_terminal(),
            shown: 0,
            long: total >= 1000,
        }
    }

    fn update(&mut self, done: u32, total: u32) {
        // in u64: `done * 100` overflows u32 from 43 million episodes on
        let (done64, total64) = (u64::from(done), u64::from(total.max(1)));
        let tenth = (done64 * 10 / total64).min(10) as u32;
        if self.tty {
            let pct = (done64 * 100 / total64).min(100) as u32;
            if pct != self.shown || done == total {
                self.shown = pct;
                let filled = (pct / 4) as usize;
                let mut err = std::io::stderr();
                let _ = write!(
                    err,
                    "\r[{}{}] {done}/{total} episodes",
                    "#".repeat(filled),
                    ".".repeat(25 - filled)
                );
                let _ = err.flush();
            }
        } else if self.long && tenth != self.shown {
            self.shown = tenth;
            say_err(&format!("{done}/{total} episodes"));
        }
    }

    fn finish(&self) {
        if self.tty {
            say_err("");
        }
    }
}
