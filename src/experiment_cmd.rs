//! `sorter experiment`: an experiment over seeds, and `merge`, which joins the runs of
//! several folders into the report a single run over all their seeds writes.

use crate::cli::{Cli, Command, ExperimentArgs, ExperimentCommand, MergeArgs};
use crate::{
    Failure, Progress, check_output, load_layout, out, room, say_err, total_episodes, write_output,
};
use clap::Parser;
use sorter::agent::SessionConfig;
use sorter::experiment::{Experiment, Part, Run, Settings};
use std::path::{Path, PathBuf};

pub fn experiment_command(args: ExperimentArgs) -> Result<(), Failure> {
    let name = match (&args.merge, args.name) {
        (Some(ExperimentCommand::Merge(merge)), _) => return merge_command(merge),
        (None, Some(name)) => name,
        (None, None) => return Err("expected an experiment's name or merge".into()),
    };
    let settings = experiment_settings(&args)?;
    let outputs = experiment_folders(name, &args.out, &settings)?;
    let arms = settings.arms(name);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args
        .jobs
        .unwrap_or(cores)
        .clamp(1, arms.len() * settings.seeds.len());
    say_err(&format!(
        "experiment {name}: {} arms x {} seeds on {jobs} threads",
        arms.len(),
        settings.seeds.len()
    ));
    let started = std::time::Instant::now();
    let progress = std::sync::Mutex::new(Progress::new("runs", true));
    let runs = sorter::experiment::run_arms(&settings, &arms, jobs, &|done, total| {
        if let Ok(mut p) = progress.lock() {
            p.update(done as u32, total as u32);
        }
    });
    if let Ok(p) = progress.lock() {
        p.finish();
    }
    let runs = runs.map_err(|e| format!("model learning failed: {e}"))?;
    let words = recorded_args();
    write_reports(&outputs, &settings, &runs, &words, jobs)?;
    say_err(&format!(
        "experiment {name} done in {:.1} s",
        started.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// Writes every part's report and prints where each summary went. The reports are
/// written side by side (their CSVs of every episode are seconds of formatting at 30
/// seeds); each is the same whoever writes it.
fn write_reports(
    outputs: &[(Experiment, PathBuf)],
    settings: &Settings,
    runs: &[Run],
    words: &[String],
    jobs: usize,
) -> Result<(), Failure> {
    let command = format!("sorter {}", words.join(" "));
    let write_report = |(part, dir): &(Experiment, PathBuf)| {
        let files = sorter::experiment::report(*part, settings, runs, &command, words)
            .map_err(|e| format!("{}: cannot draw a figure: {e}", dir.display()))?;
        for (name, body) in files {
            write_output(&dir.join(&name), body.as_bytes(), "a report file")?;
        }
        Ok(format!("{}: {}\n", part, dir.join("summary.md").display()))
    };
    let lines: Vec<Result<String, String>> = sorter::experiment::in_parallel(jobs, || {
        use rayon::prelude::*;
        Ok(outputs.par_iter().map(write_report).collect())
    })
    .map_err(|e| e.to_string())?;
    let text = lines.into_iter().collect::<Result<String, String>>()?;
    out(&text)
}

/// The experiment's settings from its flags, each checked.
fn experiment_settings(args: &ExperimentArgs) -> Result<Settings, Failure> {
    if args.episodes == 0 {
        return Err(
            "--episodes must be at least 1: the tables summarise the episodes after training"
                .into(),
        );
    }
    if args.train_episodes == 0 {
        return Err(
            "--train-episodes must be at least 1: the models learn from the teaching".into(),
        );
    }
    total_episodes(args.train_episodes, args.episodes)?;
    // demos teaches up to its largest count
    let most = sorter::experiment::DEMOS.iter().max().copied().unwrap_or(0);
    total_episodes(most, args.episodes)?;
    let mut base = SessionConfig::new(
        load_layout(&args.layout)?,
        sorter::agent::AgentKind::If,
        sorter::domain::StartMode::Random,
        1,
    );
    base.teacher = args.teacher;
    base.train_episodes = args.train_episodes;
    base.pi_form = args.pi_model;
    base.confidence = args.confidence;
    base.learn_from_rewards = !args.teacher_only;
    base.ask_budget = args.ask_budget;
    let transfer_layout = room(
        args.transfer_layout
            .as_deref()
            .unwrap_or(Path::new("large")),
    )?;
    Ok(Settings {
        base,
        episodes: args.episodes,
        seeds: args.seeds.seeds().to_vec(),
        transfer_layout,
    })
}

/// Each part's folder made and its files checked, before the runs, so that a bad --out
/// fails now rather than after them.
fn experiment_folders(
    name: Experiment,
    out: &Path,
    settings: &Settings,
) -> Result<Vec<(Experiment, PathBuf)>, Failure> {
    let mut outputs = vec![];
    for part in name.parts() {
        let dir = out.join(part.to_string());
        std::fs::create_dir_all(&dir)
            .map_err(|e| format!("{}: cannot create folder: {e}", dir.display()))?;
        for name in sorter::experiment::file_names(part, settings) {
            check_output(&dir.join(name), "a report file")?;
        }
        outputs.push((part, dir));
    }
    Ok(outputs)
}

/// The command's words after `sorter` as the summaries record them: `--jobs` changes
/// nothing in the results, so it is left out and the output is the same whatever the
/// job count.
fn recorded_args() -> Vec<String> {
    let mut words = vec![];
    // args_os: a word that is not UTF-8 (a folder's name) is recorded lossily, not a panic
    let mut args = std::env::args_os()
        .skip(1)
        .map(|a| a.to_string_lossy().into_owned());
    while let Some(a) = args.next() {
        if a == "--jobs" {
            args.next();
        } else if !a.starts_with("--jobs=") {
            words.push(a);
        }
    }
    words
}

/// `sorter experiment merge DIR... [--out OUT]`: every experiment folder the first DIR
/// holds is joined with the same folder of every other DIR. The parts must come from
/// one command with other seeds; the merged report records that command over the union
/// of the seeds, writing into OUT.
fn merge_command(args: &MergeArgs) -> Result<(), Failure> {
    let first = &args.dirs[0];
    let names = experiments_in(first)?;
    let out_dir = args.out.clone().unwrap_or_else(|| PathBuf::from("out"));
    for &name in &names {
        let mut parts = vec![];
        for dir in &args.dirs {
            parts.push(Part::read(&dir.join(name.to_string()), name).map_err(|e| e.to_string())?);
        }
        let common = sorter::experiment::without_seeds_and_out(&parts[0].args);
        for part in &parts[1..] {
            if sorter::experiment::without_seeds_and_out(&part.args) != common {
                return Err(format!(
                    "{}: expected the command of {} with other seeds, found `sorter {}`",
                    part.dir.display(),
                    parts[0].dir.display(),
                    part.args.join(" ")
                )
                .into());
            }
        }
        let seeds = sorter::experiment::merged_seeds(&parts).map_err(|e| e.to_string())?;
        let words = sorter::experiment::merged_args(&parts[0].args, &seeds, args.out.as_deref());
        let settings = settings_of(&words, &parts[0].dir)?;
        let arms = settings.arms(name);
        let mut runs = vec![];
        for part in parts {
            runs.push(part.runs(name, &settings).map_err(|e| e.to_string())?);
        }
        let runs = sorter::experiment::merge_runs(&arms, runs);
        let outputs = experiment_folders(name, &out_dir, &settings)?;
        write_reports(&outputs, &settings, &runs, &words, 1)?;
    }
    Ok(())
}

/// The experiments whose runs a folder holds, in their order.
fn experiments_in(dir: &Path) -> Result<Vec<Experiment>, Failure> {
    use clap::ValueEnum;
    let names: Vec<Experiment> = (Experiment::value_variants().iter().copied())
        .filter(|e| {
            dir.join(e.to_string())
                .join(sorter::experiment::PARTS_FILE)
                .is_file()
        })
        .collect();
    if names.is_empty() {
        return Err(format!(
            "{}: expected the --out folder of an experiment, found no <experiment>/{}",
            dir.display(),
            sorter::experiment::PARTS_FILE
        )
        .into());
    }
    Ok(names)
}

/// The settings of a recorded command, read as the command line reads them.
fn settings_of(words: &[String], from: &Path) -> Result<Settings, Failure> {
    let bad = |why: String| format!("{}: the recorded command {why}", from.display());
    let line = std::iter::once("sorter".to_string()).chain(words.iter().cloned());
    match Cli::try_parse_from(line) {
        Ok(Cli {
            command: Some(Command::Experiment(args)),
            ..
        }) => experiment_settings(&args).map_err(|e| match e {
            Failure::Message(m) => Failure::Message(bad(m)),
            other => other,
        }),
        Ok(_) => Err(bad("is not an experiment".to_string()).into()),
        Err(e) => Err(bad(e.kind().to_string()).into()),
    }
}
