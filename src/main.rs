mod cli;

use clap::Parser;
use cli::{Cli, Command, ExperimentArgs, RunArgs, TuiArgs};
use sorter::agent::SessionConfig;
use sorter::domain::Layout;
use sorter::experiment::{DecisionLog, run_observed, summarise, write_csv};
use std::io::{IsTerminal, Write};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // clap's first line says what was wrong; the usage block below it is noise here
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("bad arguments");
            eprintln!(
                "sorter: {} (see sorter --help)",
                first.trim_start_matches("error: ")
            );
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Some(Command::Run(args)) => run_command(args),
        Some(Command::Experiment(args)) => experiment_command(args),
        Some(Command::Tui(args)) => tui_command(args),
        Some(Command::Mln(args)) => sorter::mln::cli::run(&args.args)
            .map(|summary| println!("{summary}"))
            .map_err(|e| e.to_string()),
        None => sorter::tui::run(sorter::tui::Options::defaults()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("sorter: {message}");
            ExitCode::FAILURE
        }
    }
}

fn tui_command(args: TuiArgs) -> Result<(), String> {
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
    };
    sorter::tui::run(options)
}

fn load_layout(path: &Option<std::path::PathBuf>) -> Result<Layout, String> {
    match path {
        Some(p) => Layout::load(p).map_err(|e| e.to_string()),
        None => Ok(Layout::classic()),
    }
}

fn run_command(args: RunArgs) -> Result<(), String> {
    let layout = load_layout(&args.layout)?;
    let mut config = SessionConfig::new(layout, args.agent, args.start, args.seed);
    config.confidence = args.confidence;
    config.teacher = args.teacher;
    config.train_episodes = args.train_episodes;
    config.pi_form = args.pi_model;
    let mut progress = Progress::new(args.train_episodes + args.episodes);
    let mut log = args.decisions.as_ref().map(|_| DecisionLog::new());
    let session = run_observed(
        config,
        args.episodes,
        &mut |done, total| progress.update(done, total),
        &mut |episode, report| {
            if let Some(log) = &mut log {
                log.record(episode, report);
            }
        },
    );
    progress.finish();
    let session = session.map_err(|e| format!("model learning failed: {e}"))?;
    let rows = session.history();
    if let Some(path) = &args.csv {
        write_csv(path, rows).map_err(|e| format!("{}: cannot write CSV: {e}", path.display()))?;
    }
    if let (Some(path), Some(log)) = (&args.decisions, &log) {
        sorter::save::write_atomic(path, log.text().as_bytes())
            .map_err(|e| format!("{}: cannot write the decisions: {e}", path.display()))?;
    }
    if args.print_models {
        match session.models() {
            Some(m) => print!("{}", m.to_alchemy()),
            None => println!("// agent {} learns no instruction models", args.agent),
        }
    }
    println!("{}", summarise(rows, 100));
    let s = session.stats();
    if s.decisions > 0 {
        let pct = |n: u64| 100.0 * n as f64 / s.decisions as f64;
        println!(
            "decisions after training {}: won by pi {:.1}% Phi {:.1}% Q {:.1}%; ties {:.1}% (broken pi > Phi > Q: to pi {}, to Phi {}, to Q {})",
            s.decisions,
            pct(s.wins[0]),
            pct(s.wins[1]),
            pct(s.wins[2]),
            pct(s.ties),
            s.tie_wins[0],
            s.tie_wins[1],
            s.tie_wins[2]
        );
    }
    Ok(())
}

fn experiment_command(args: ExperimentArgs) -> Result<(), String> {
    let layout = load_layout(&args.layout)?;
    let mut base = SessionConfig::new(layout, sorter::agent::AgentKind::If, args.start, 1);
    base.teacher = args.teacher;
    base.train_episodes = args.train_episodes;
    base.pi_form = args.pi_model;
    if args.seeds == 0 {
        return Err("--seeds must be at least 1".into());
    }
    let seeds: Vec<u64> = (1..=args.seeds).collect();
    let arms = sorter::experiment::all_arms();
    eprintln!(
        "experiment {}: {} runs on {} threads",
        args.name,
        arms.len() * seeds.len(),
        args.jobs
    );
    let outcomes = sorter::experiment::compare(&base, &arms, &seeds, args.episodes, args.jobs)
        .map_err(|e| format!("model learning failed: {e}"))?;
    let runs = args.out.join("runs");
    std::fs::create_dir_all(&runs)
        .map_err(|e| format!("{}: cannot create folder: {e}", runs.display()))?;
    for o in &outcomes {
        let path = runs.join(format!(
            "{}-{}-seed{}.csv",
            o.arm.agent, o.arm.confidence, o.seed
        ));
        sorter::save::write_atomic(&path, o.csv.as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    }
    let table = sorter::experiment::markdown(&outcomes, &arms);
    let path = args.out.join(format!("{}.md", args.name));
    sorter::save::write_atomic(&path, table.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    print!("{table}");
    Ok(())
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
        let tenth = done * 10 / total.max(1);
        if self.tty {
            let pct = done * 100 / total.max(1);
            if pct != self.shown || done == total {
                self.shown = pct;
                let filled = (pct / 4) as usize;
                eprint!(
                    "\r[{}{}] {done}/{total} episodes",
                    "#".repeat(filled),
                    ".".repeat(25 - filled)
                );
                let _ = std::io::stderr().flush();
            }
        } else if self.long && tenth != self.shown {
            self.shown = tenth;
            eprintln!("{done}/{total} episodes");
        }
    }

    fn finish(&self) {
        if self.tty {
            eprintln!();
        }
    }
}
