mod cli;
mod experiment_cmd;

use clap::Parser;
use cli::{Cli, Command, ExplainArgs, RunArgs, ServeArgs, TuiArgs};
use sorter::agent::SessionConfig;
use sorter::domain::Layout;
use sorter::experiment::{DecisionLog, csv_text, go_on_observed, run_observed, summarise};
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::process::ExitCode;

/// mimalloc: the experiments' structure searches allocate millions of small vectors, and
/// the system allocator spent a quarter of their time (`perf`); results do not depend on it.
/// An allocation it cannot make ends the process with one line and exit status 1 (see
/// `sorter::out_of_memory`), not an abort.
#[global_allocator]
static ALLOCATOR: sorter::out_of_memory::Exiting<mimalloc::MiMalloc> =
    sorter::out_of_memory::Exiting(mimalloc::MiMalloc);

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            say_err(&usage_error(&e));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Some(Command::Run(args)) => run_command(args),
        Some(Command::Experiment(args)) => experiment_cmd::experiment_command(args),
        Some(Command::Tui(args)) => tui_command(args),
        Some(Command::Explain(args)) => explain_command(args),
        Some(Command::Mln(args)) => sorter::mln::cli::run(&args.args)
            .map_err(|e| Failure::Message(e.to_string()))
            .and_then(|done| {
                if let Some(stopped) = &done.stopped {
                    say_err(&format!("sorter: {stopped}"));
                }
                out(&format!("{}\n", done.summary))
            }),
        Some(Command::Serve(args)) => serve_command(args),
        None => tui_command(cli.tui),
    };
    match result {
        Ok(()) | Err(Failure::StdoutGone) => ExitCode::SUCCESS,
        Err(Failure::Message(message)) => {
            // one readable line whatever the input: long echoed values are cut
            say_err(&sorter::escape::shorten(&format!("sorter: {message}")));
            ExitCode::FAILURE
        }
    }
}

/// A command line clap refused, in three lines: what was wrong (with the values a flag
/// takes, and clap's tip: "a similar argument exists"), clap's usage line of the command
/// in use, and the pointer to that command's own help.
fn usage_error(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let first = text.lines().next().unwrap_or("bad arguments");
    // a message that ends in a colon lists what it means on the indented lines under it
    // ("the following required arguments were not provided:")
    let listed: Vec<&str> = text
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("  ") && !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let first = if first.ends_with(':') && !listed.is_empty() {
        format!("{first} {}", listed.join(", "))
    } else {
        first.to_string()
    };
    let values = match e.get(clap::error::ContextKind::ValidValue) {
        Some(clap::error::ContextValue::Strings(v)) => {
            format!(": expected one of {}", v.join(", "))
        }
        _ => String::new(),
    };
    let tips: Vec<&str> = text
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix("tip: "))
        .collect();
    let tips = if tips.is_empty() {
        String::new()
    } else {
        format!("; tip: {}", tips.join("; "))
    };
    use clap::CommandFactory;
    let command = std::env::args_os()
        .nth(1)
        .and_then(|a| a.into_string().ok())
        .filter(|a| Cli::command().find_subcommand(a).is_some())
        .map_or("sorter".to_string(), |sub| format!("sorter {sub}"));
    let usage = text
        .lines()
        .find(|l| l.starts_with("Usage: "))
        .map_or_else(|| format!("Usage: {command} [OPTIONS]"), str::to_string);
    format!(
        "sorter: {}{values}{tips}\n{usage}\nFor more information, try '{command} --help'.",
        first.trim_start_matches("error: ")
    )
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
        mouse: !args.no_mouse,
        load: args.load,
        ask_budget: args.ask_budget,
    };
    let Some(listen) = args.share else {
        let farewell =
            sorter::tui::run(options, None).map_err(|e| Failure::Message(e.to_string()))?;
        return out(&format!("{farewell}\n"));
    };
    // the screen shared: a server of watchers only, on a thread of its own, stopped when
    // the app quits; without a terminal nothing is bound nor written
    if !std::io::IsTerminal::is_terminal(&std::io::stdout()) {
        return Err(Failure::Message(
            sorter::tui::AppError::NotATerminal.to_string(),
        ));
    }
    let mut config = sorter::serve::ServeConfig::defaults();
    config.listen = listen;
    config.open = args.share_open;
    config.audience.present = true;
    config.audience.audience_keys = args.share_keys;
    config.screen_only = true;
    config.log = Some(std::path::PathBuf::from("saves/serve/share.log"));
    let server = sorter::serve::bind(config).map_err(|e| e.to_string())?;
    let address = server.local_addr();
    let (wake, woken) = std::sync::mpsc::channel();
    let name = std::env::var("USER").unwrap_or_else(|_| "the presenter".into());
    let on = server
        .stage()
        .present(0, &name, wake)
        .ok_or("the stage is taken")?;
    let audience = sorter::serve::audience::LocalStage {
        on,
        wake: woken,
        address,
    };
    let (stop, stopped) = tokio::sync::oneshot::channel();
    let serving = std::thread::spawn(move || server.run_until(stopped));
    let ended = sorter::tui::run(options, Some(Box::new(audience)));
    let _ = stop.send(());
    let served = serving
        .join()
        .map_err(|_| Failure::Message("the screen's server panicked".into()))?;
    let farewell = ended.map_err(|e| Failure::Message(e.to_string()))?;
    served.map_err(|e| Failure::Message(e.to_string()))?;
    out(&format!("{farewell}\n"))
}

/// A saved session, or an error naming a file that is not one.
fn load_session(path: &Path) -> Result<sorter::agent::Session, String> {
    sorter::save::autosaves::summary(path).map_err(|e| e.to_string())?;
    sorter::save::load(path).map_err(|e| e.to_string())
}

fn explain_command(args: ExplainArgs) -> Result<(), Failure> {
    let session = load_session(&args.load)?;
    let text = sorter::experiment::explain_episode(&session, args.episode, args.step)
        .map_err(|e| format!("{}: {e}", args.load.display()))?;
    out(&text)
}

/// The longest idle timeout `serve` takes (a week): longer ones would overflow the clock.
const MAX_IDLE_TIMEOUT: u64 = 7 * 24 * 3600;

fn serve_command(args: ServeArgs) -> Result<(), Failure> {
    if args.train_episodes == 0 {
        return Err(
            "--train-episodes must be at least 1: the models learn from the teaching".into(),
        );
    }
    if args.max_sessions == 0 || args.max_per_address == 0 || args.idle_timeout == 0 {
        return Err(
            "--max-sessions, --max-per-address and --idle-timeout must be at least 1".into(),
        );
    }
    if args.idle_timeout > MAX_IDLE_TIMEOUT {
        return Err(format!(
            "--idle-timeout must be at most {MAX_IDLE_TIMEOUT} seconds (a week), found {}",
            args.idle_timeout
        )
        .into());
    }
    let mut config = sorter::serve::ServeConfig::defaults();
    config.listen = args.listen;
    config.host_key = args.host_key;
    config.authorized_keys = args.authorized_keys;
    config.open = args.open;
    config.max_sessions = args.max_sessions;
    config.max_per_address = args.max_per_address;
    config.idle_timeout = std::time::Duration::from_secs(args.idle_timeout);
    config.log = args.log;
    config.app.layout = load_layout(&args.layout)?;
    config.app.teacher = args.teacher;
    config.app.train_episodes = args.train_episodes;
    config.app.mouse = !args.no_mouse;
    config.app.ask_budget = args.ask_budget;
    config.limits = args.limits;
    config.audience = args.audience;
    let open = config.open;
    let server = sorter::serve::bind(config).map_err(|e| e.to_string())?;
    let addr = server.local_addr();
    // the server goes on when nobody reads what it says at start
    let _ = out(&format!(
        "sorter serve: listening on {addr} (host key {}); log in {}\n",
        server.fingerprint(),
        server.log_path().display()
    ));
    if open {
        let _ = out(&format!(
            "warning: --open: anyone who can reach {addr} gets a session, with any key or none\n"
        ));
    }
    server.run().map_err(|e| Failure::Message(e.to_string()))
}

fn load_layout(path: &Option<std::path::PathBuf>) -> Result<Layout, String> {
    path.as_deref().map_or(Ok(Layout::classic()), room)
}

/// A room named on the command line: `classic` and `large` are the embedded rooms, any
/// other name a layout file.
fn room(path: &Path) -> Result<Layout, String> {
    match path.to_str() {
        Some("classic") => Ok(Layout::classic()),
        Some("large") => Ok(Layout::large()),
        _ => Layout::load(path).map_err(|e| e.to_string()),
    }
}

fn run_command(args: RunArgs) -> Result<(), Failure> {
    let loaded = match &args.load {
        Some(path) => Some(load_session(path)?),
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
    check_run_outputs(&args)?;
    let mut progress = Progress::new("episodes", total >= 1000);
    let mut log =
        (args.decisions.as_ref()).map(|_| DecisionLog::new(args.ask_budget > 0, args.explain));
    let mut show = |done, total| progress.update(done, total);
    let mut observe = |episode, report: &_| {
        if let Some(log) = &mut log {
            log.record(episode, report);
        }
    };
    let session = match loaded {
        Some(mut session) => {
            session.set_explain(args.explain);
            session.set_ask_budget(args.ask_budget);
            go_on_observed(session, args.episodes, &mut show, &mut observe)
        }
        None => {
            let layout = load_layout(&args.layout)?;
            let taught_in = args.train_layout.as_deref().map(room).transpose()?;
            let mut config = SessionConfig::new(layout, args.agent, args.start, args.seed);
            config.confidence = args.confidence;
            config.teacher = args.teacher;
            config.train_episodes = args.train_episodes;
            config.pi_form = args.pi_model;
            config.learn_from_rewards = !args.teacher_only;
            config.explain = args.explain;
            config.ask_budget = args.ask_budget;
            match taught_in {
                Some(room) => transferred_run(config, room, args.episodes, &mut show, &mut observe),
                None => run_observed(config, args.episodes, &mut show, &mut observe),
            }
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
    out(&run_report(&session, &args))
}

/// The flags that write files agree: `--explain` has its file, every output can be
/// written, and `--csv` and `--decisions` are two files.
fn check_run_outputs(args: &RunArgs) -> Result<(), Failure> {
    if args.explain && args.decisions.is_none() {
        // clap's own `requires` message names the missing flag on a line we do not show
        return Err("--explain adds a column to --decisions: expected --decisions F too".into());
    }
    for (path, what) in [
        (&args.csv, "CSV"),
        (&args.decisions, "the decisions"),
        (&args.save, "the session"),
    ] {
        if let Some(path) = path {
            check_output(path, what)?;
        }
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
    Ok(())
}

/// What `sorter run` prints at the end: the models when asked, the summary of the last
/// 100 episodes, who won the decisions, how often the models were learned.
fn run_report(session: &sorter::agent::Session, args: &RunArgs) -> String {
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
    text.push_str(&format!("{}\n", summarise(session.history(), 100)));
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
    let budget = session.config().ask_budget;
    if budget > 0 {
        text.push_str(&format!(
            "questions asked {} of a budget of {budget}\n",
            session.questions_asked()
        ));
    }
    text
}

/// Teaches `config`'s agent in `room`, then runs it `episodes` episodes in `config`'s
/// room with no new teaching; the history holds the taught episodes first.
fn transferred_run(
    config: SessionConfig,
    room: Layout,
    episodes: u32,
    show: &mut dyn FnMut(u32, u32),
    observe: &mut dyn FnMut(u32, &sorter::agent::StepReport),
) -> Result<sorter::agent::Session, sorter::mln::MlnError> {
    let (agent, confidence) = (config.agent, config.confidence);
    let mut teaching = config.clone();
    teaching.layout = room;
    let taught = sorter::experiment::taught(teaching, &Default::default())?;
    let alone = taught
        .transfer(config.layout, config.start)
        .with_agent(agent, confidence);
    let mut session = go_on_observed(alone, episodes, show, observe)?;
    session.prepend_history(taught.history());
    Ok(session)
}

/// Progress on stderr: a bar on a terminal, a line per tenth for long runs elsewhere.
struct Progress {
    tty: bool,
    shown: u32,
    /// Off a terminal, a line per tenth (short runs stay quiet).
    tenths: bool,
    unit: &'static str,
    started: std::time::Instant,
}

impl Progress {
    fn new(unit: &'static str, tenths: bool) -> Progress {
        Progress {
            tty: std::io::stderr().is_terminal(),
            shown: 0,
            tenths,
            unit,
            started: std::time::Instant::now(),
        }
    }

    fn update(&mut self, done: u32, total: u32) {
        // in u64: `done * 100` overflows u32 from 43 million episodes on
        let (done64, total64) = (u64::from(done), u64::from(total.max(1)));
        let tenth = (done64 * 10 / total64).min(10) as u32;
        let unit = self.unit;
        if self.tty {
            let pct = (done64 * 100 / total64).min(100) as u32;
            if pct != self.shown || done == total {
                self.shown = pct;
                let filled = (pct / 4) as usize;
                let elapsed = self.started.elapsed().as_secs_f64();
                let eta = elapsed * (total64 - done64.min(total64)) as f64 / done64.max(1) as f64;
                let mut err = std::io::stderr();
                let _ = write!(
                    err,
                    "\r[{}{}] {done}/{total} {unit}, ETA {eta:.0} s ",
                    "#".repeat(filled),
                    ".".repeat(25 - filled)
                );
                let _ = err.flush();
            }
        } else if self.tenths && tenth != self.shown {
            self.shown = tenth;
            say_err(&format!("{done}/{total} {unit}"));
        }
    }

    fn finish(&self) {
        if self.tty {
            say_err("");
        }
    }
}
