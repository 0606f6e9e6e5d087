//! Joining the runs of several machines: every experiment folder holds, beside its
//! report, `runs.toml` (the command's arguments and what each run learned that
//! `runs.csv` does not show) so that `sorter experiment merge` can rebuild every run of
//! several folders exactly and write one report, byte-identical to a single run over
//! all their seeds. The episodes themselves are read back from `runs.csv`.

use super::report::{label, runs_of};
use super::rules::{RuleOutcome, RuleScore};
use super::seeds::SeedList;
use super::suite::{Arm, Experiment, Formulas, Run, Settings};
use crate::agent::{DecisionStats, EpisodeRow, Phase};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `runs.toml` format this sorter writes and reads.
pub const PARTS_VERSION: u32 = 2;
/// The largest `runs.toml` or `runs.csv` a merge reads (a 30-seed `exp2` writes about
/// 10 MB of `runs.csv`).
const MAX_PART_BYTES: u64 = 1 << 30;
/// The file beside each report that a merge reads.
pub const PARTS_FILE: &str = "runs.toml";

/// Why a folder cannot be merged: the file, and what was expected.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", file.display())]
pub struct MergeError {
    pub file: PathBuf,
    pub message: String,
}

impl MergeError {
    fn new(file: &Path, message: impl Into<String>) -> MergeError {
        MergeError {
            file: file.to_path_buf(),
            message: message.into(),
        }
    }
}

/// `runs.toml`: the command that made the runs and, per run in `runs.csv`'s order, what
/// the report needs besides its episodes.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PartsFile {
    format_version: u32,
    experiment: String,
    /// The command's arguments after `sorter`, without `--jobs`, one word each.
    args: Vec<String>,
    run: Vec<RunRecord>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RunRecord {
    /// The arm's place in the experiment's list of arms.
    arm: usize,
    /// As text: TOML's integers are signed.
    seed: String,
    episodes: usize,
    learnings: u32,
    questions: u32,
    decisions: u64,
    ties: u64,
    wins: [u64; 3],
    tie_wins: [u64; 3],
    taught_formulas: Option<Vec<MlnRecord>>,
    end_formulas: Option<Vec<MlnRecord>>,
    rule: Option<RuleRecord>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MlnRecord {
    title: String,
    weights: Vec<f64>,
    formulas: Vec<String>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleRecord {
    taught: [f64; 5],
    early: [f64; 5],
    end: [f64; 5],
    learnings: u32,
    informative: bool,
}

fn formulas_record(f: &Formulas) -> Vec<MlnRecord> {
    (f.iter())
        .map(|(title, formulas)| MlnRecord {
            title: title.clone(),
            weights: formulas.iter().map(|(w, _)| *w).collect(),
            formulas: formulas.iter().map(|(_, t)| t.clone()).collect(),
        })
        .collect()
}

fn formulas_of(records: Vec<MlnRecord>) -> Option<Formulas> {
    (records.into_iter())
        .map(|m| {
            (m.weights.len() == m.formulas.len())
                .then(|| (m.title, m.weights.into_iter().zip(m.formulas).collect()))
        })
        .collect()
}

fn score_record(s: &RuleScore) -> [f64; 5] {
    [
        s.drops_at_right,
        s.holds_at_wrong,
        s.holds_at_wrong_with_critics,
        s.goto_right_from_pickup,
        s.goto_right_after_detour,
    ]
}

fn score_of(s: [f64; 5]) -> RuleScore {
    RuleScore {
        drops_at_right: s[0],
        holds_at_wrong: s[1],
        holds_at_wrong_with_critics: s[2],
        goto_right_from_pickup: s[3],
        goto_right_after_detour: s[4],
    }
}

/// `runs.toml` of `experiment`'s report, for the command `args`.
pub fn parts_toml(
    experiment: Experiment,
    settings: &Settings,
    runs: &[Run],
    args: &[String],
) -> String {
    let arms = settings.arms(experiment);
    let mut records = vec![];
    for (a, arm) in arms.iter().enumerate() {
        for run in runs_of(runs, arm) {
            records.push(RunRecord {
                arm: a,
                seed: run.seed.to_string(),
                episodes: run.history.len(),
                learnings: run.learnings,
                questions: run.questions,
                decisions: run.stats.decisions,
                ties: run.stats.ties,
                wins: run.stats.wins,
                tie_wins: run.stats.tie_wins,
                taught_formulas: run.taught_formulas.as_ref().map(formulas_record),
                end_formulas: run.end_formulas.as_ref().map(formulas_record),
                rule: run.rule.map(|r| RuleRecord {
                    taught: score_record(&r.taught),
                    early: score_record(&r.early),
                    end: score_record(&r.end),
                    learnings: r.learnings,
                    informative: r.informative,
                }),
            });
        }
    }
    let file = PartsFile {
        format_version: PARTS_VERSION,
        experiment: experiment.to_string(),
        args: args.to_vec(),
        run: records,
    };
    toml::to_string(&file).expect("the runs' records are plain TOML")
}

/// One folder's runs of one experiment, as read from its `runs.toml`, before the
/// episodes are read from `runs.csv`.
pub struct Part {
    /// The experiment's folder.
    pub dir: PathBuf,
    /// The command's arguments after `sorter`, without `--jobs`.
    pub args: Vec<String>,
    records: Vec<RunRecord>,
}

/// The text of one of a part's files, at most [`MAX_PART_BYTES`] of UTF-8.
fn read_text(file: &Path) -> Result<String, MergeError> {
    let bytes = crate::files::read_bounded(file, MAX_PART_BYTES)
        .map_err(|e| MergeError::new(file, format!("cannot read: {e}")))?;
    String::from_utf8(bytes)
        .map_err(|_| MergeError::new(file, "expected UTF-8 text, found a byte that is not"))
}

impl Part {
    /// Reads `dir/runs.toml`, a folder of `experiment`.
    pub fn read(dir: &Path, experiment: Experiment) -> Result<Part, MergeError> {
        let file = dir.join(PARTS_FILE);
        let text = read_text(&file)?;
        let parts: PartsFile = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            let at = line.map_or(String::new(), |l| format!("line {l}: "));
            MergeError::new(&file, format!("{at}{}", e.message()))
        })?;
        if parts.format_version != PARTS_VERSION {
            return Err(MergeError::new(
                &file,
                format!(
                    "expected format_version {PARTS_VERSION}, found {}",
                    parts.format_version
                ),
            ));
        }
        if parts.experiment != experiment.to_string() {
            return Err(MergeError::new(
                &file,
                format!(
                    "expected the runs of {experiment}, found {}",
                    parts.experiment
                ),
            ));
        }
        Ok(Part {
            dir: dir.to_path_buf(),
            args: parts.args,
            records: parts.run,
        })
    }

    /// The seeds of the part's runs.
    pub fn seeds(&self) -> Vec<u64> {
        let mut seeds: Vec<u64> = self
            .records
            .iter()
            .filter_map(|r| r.seed.parse().ok())
            .collect();
        seeds.sort_unstable();
        seeds.dedup();
        seeds
    }

    /// The part's runs, their episodes read from `runs.csv`, for `settings` (the part's
    /// command, over the merged seeds: the arms do not depend on the seeds).
    pub fn runs(self, experiment: Experiment, settings: &Settings) -> Result<Vec<Run>, MergeError> {
        let arms = settings.arms(experiment);
        let parts_file = self.dir.join(PARTS_FILE);
        let file = self.dir.join(super::report::FILES[1]);
        let text = read_text(&file)?;
        let mut rows = text.lines().enumerate();
        if rows.next().map(|(_, header)| header) != Some(super::report::LONG_CSV_HEADER.trim_end())
        {
            return Err(MergeError::new(
                &file,
                "line 1: expected the header of an experiment's runs.csv",
            ));
        }
        let mut runs = vec![];
        for record in self.records {
            let arm = *(arms.get(record.arm)).ok_or_else(|| {
                MergeError::new(
                    &parts_file,
                    format!("arm {} is not an arm of {experiment}", record.arm),
                )
            })?;
            let seed: u64 = record.seed.parse().map_err(|_| {
                MergeError::new(
                    &parts_file,
                    format!("expected a seed, found `{}`", record.seed),
                )
            })?;
            let mut history = Vec::with_capacity(record.episodes.min(1 << 20));
            for i in 0..record.episodes {
                let (n, line) = rows.next().ok_or_else(|| {
                    MergeError::new(
                        &file,
                        format!(
                            "ends before the episodes of {} seed {seed}",
                            label(experiment, &arm)
                        ),
                    )
                })?;
                let row = episode_row(line, i, seed, &label(experiment, &arm))
                    .map_err(|m| MergeError::new(&file, format!("line {}: {m}", n + 1)))?;
                history.push(row);
            }
            let rule = record.rule.map(|r| RuleOutcome {
                seed,
                taught: score_of(r.taught),
                early: score_of(r.early),
                end: score_of(r.end),
                learnings: r.learnings,
                informative: r.informative,
            });
            let formulas = |f: Option<Vec<MlnRecord>>| match f {
                None => Ok(None),
                Some(f) => formulas_of(f).map(Some).ok_or_else(|| {
                    MergeError::new(&parts_file, "expected as many weights as formulas")
                }),
            };
            runs.push(Run {
                arm,
                seed,
                history,
                stats: DecisionStats {
                    decisions: record.decisions,
                    ties: record.ties,
                    wins: record.wins,
                    tie_wins: record.tie_wins,
                },
                learnings: record.learnings,
                questions: record.questions,
                taught_formulas: formulas(record.taught_formulas)?,
                end_formulas: formulas(record.end_formulas)?,
                rule,
            });
        }
        if let Some((n, _)) = rows.next() {
            return Err(MergeError::new(
                &file,
                format!(
                    "line {}: expected no more episodes than runs.toml lists",
                    n + 1
                ),
            ));
        }
        Ok(runs)
    }
}

/// One episode of `runs.csv` (the `index`th of its run), checked against the run it
/// belongs to.
fn episode_row(line: &str, index: usize, seed: u64, agent: &str) -> Result<EpisodeRow, String> {
    let cells = super::csv::fields(line)?;
    let cells: Vec<&str> = cells.iter().map(String::as_str).collect();
    let [
        s,
        _,
        who,
        _,
        _,
        _,
        _,
        phase,
        steps,
        optimal_steps,
        ret,
        optimal_return,
        wrong,
        truncated,
        _,
        _,
        _,
        duration,
        by_pi,
        by_phi,
        by_q,
    ] = cells[..]
    else {
        return Err(format!("expected 21 columns, found {}", cells.len()));
    };
    if s != seed.to_string() || who != agent {
        return Err(format!(
            "expected an episode of {agent} seed {seed}, found {who} seed {s}"
        ));
    }
    let number = |name: &str, t: &str| {
        t.parse::<u32>()
            .map_err(|_| format!("{name}: expected a whole number, found `{t}`"))
    };
    let real = |name: &str, t: &str| {
        t.parse::<f64>()
            .map_err(|_| format!("{name}: expected a number, found `{t}`"))
    };
    let steps = number("steps", steps)?;
    let share = |name: &str, t: &str| number(name, t).map(|n| EpisodeRow::share(n, steps));
    Ok(EpisodeRow {
        seed,
        episode: u32::try_from(index + 1).map_err(|_| "too many episodes".to_string())?,
        phase: match phase {
            "train" => Phase::Train,
            "test" => Phase::Test,
            _ => return Err(format!("phase: expected train or test, found `{phase}`")),
        },
        steps,
        optimal_steps: number("optimal_steps", optimal_steps)?,
        ret: real("return", ret)?,
        optimal_return: real("optimal_return", optimal_return)?,
        wrong_drops: number("wrong_drops", wrong)?,
        duration: real("duration", duration)?,
        truncated: match truncated {
            "true" => true,
            "false" => false,
            _ => {
                return Err(format!(
                    "truncated: expected true or false, found `{truncated}`"
                ));
            }
        },
        frac_pi: share("by_pi", by_pi)?,
        frac_phi: share("by_phi", by_phi)?,
        frac_q: share("by_q", by_q)?,
    })
}

/// The seeds of several parts together; a seed in two parts is refused, naming both.
pub fn merged_seeds(parts: &[Part]) -> Result<SeedList, MergeError> {
    let mut owner: std::collections::BTreeMap<u64, &Path> = Default::default();
    for part in parts {
        for seed in part.seeds() {
            if let Some(first) = owner.insert(seed, &part.dir) {
                return Err(MergeError::new(
                    &part.dir,
                    format!("seed {seed} is also in {}", first.display()),
                ));
            }
        }
    }
    SeedList::new(owner.into_keys().collect())
        .map_err(|e| MergeError::new(&parts[0].dir, format!("the merged seeds: {e}")))
}

/// The runs of several parts as one experiment's: arm by arm, seeds in order, as a
/// single run over their seeds lists them.
pub fn merge_runs(arms: &[Arm], parts: Vec<Vec<Run>>) -> Vec<Run> {
    let mut runs: Vec<Run> = parts.into_iter().flatten().collect();
    runs.sort_by_key(|r| (arms.iter().position(|a| *a == r.arm), r.seed));
    runs
}

/// The arguments a single run over `seeds` writing into `out` would have had: the
/// part's, with `--seeds` and `--out` replaced (or added), and without `--out` when no
/// folder is named (the default one).
pub fn merged_args(args: &[String], seeds: &SeedList, out: Option<&Path>) -> Vec<String> {
    let mut merged = vec![];
    let (mut has_seeds, mut has_out) = (false, false);
    let mut words = args.iter();
    while let Some(w) = words.next() {
        let flag = w.split_once('=').map_or(w.as_str(), |(f, _)| f);
        if (flag == "--seeds" || flag == "--out") && !w.contains('=') {
            words.next();
        }
        match flag {
            "--seeds" => {
                merged.extend(["--seeds".to_string(), seeds.to_string()]);
                has_seeds = true;
            }
            "--out" => {
                if let Some(out) = out {
                    merged.extend(["--out".to_string(), out.display().to_string()]);
                }
                has_out = true;
            }
            _ => merged.push(w.clone()),
        }
    }
    if !has_seeds {
        merged.extend(["--seeds".to_string(), seeds.to_string()]);
    }
    if let (false, Some(out)) = (has_out, out) {
        merged.extend(["--out".to_string(), out.display().to_string()]);
    }
    merged
}

/// The arguments of a part without those that differ between the parts of one merge.
pub fn without_seeds_and_out(args: &[String]) -> Vec<String> {
    let mut kept = vec![];
    let mut words = args.iter();
    while let Some(w) = words.next() {
        if w == "--seeds" || w == "--out" {
            words.next();
        } else if !w.starts_with("--seeds=") && !w.starts_with("--out=") {
            kept.push(w.clone());
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn merged_arguments_name_the_union_of_seeds_and_the_new_folder() {
        let seeds: SeedList = "1..4".parse().unwrap();
        let part = words("experiment exp2 --seeds 1..2 --episodes 10 --out a");
        assert_eq!(
            merged_args(&part, &seeds, Some(Path::new("m"))),
            words("experiment exp2 --seeds 4 --episodes 10 --out m")
        );
        assert_eq!(
            merged_args(&words("experiment exp2 --seeds=3..4 --out=b"), &seeds, None),
            words("experiment exp2 --seeds 4")
        );
        assert_eq!(
            merged_args(&words("experiment exp2"), &seeds, Some(Path::new("m"))),
            words("experiment exp2 --seeds 4 --out m")
        );
        assert_eq!(
            without_seeds_and_out(&part),
            words("experiment exp2 --episodes 10")
        );
    }
}
