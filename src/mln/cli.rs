//! The command line with Alchemy's flag names: `infer`, `learnwts`, `learnstruct`.
//! Flags are parsed by hand because Alchemy's are multi-letter with one dash (`-ne`,
//! `-ms`). Outputs are written to a temporary file and renamed, so a reader never sees a
//! half-written file. What a command returns is a short summary for stdout and, when its
//! time budget (`--max-seconds`) stopped it, the line for stderr that says where.

use super::budget::{Budget, Progress};
use super::database::{Database, MAX_DATABASE_BYTES};
use super::error::MlnError;
use super::exact::infer_exact;
use super::learn_struct::{StructureOptions, learn_structure_within};
use super::learn_weights::{WeightMethod, WeightOptions, learn_weights_within};
use super::maxwalksat::{MaxWalkSatOptions, map_maxwalksat};
use super::mcsat::{McSatOptions, mcsat_within};
use super::model::{Mln, format_results};
use super::network::DEFAULT_MAX_GROUND_CLAUSES;
use std::path::Path;

const USAGE: &str = "sorter mln infer -i F.mln -e F.db -r OUT -q P1,P2 [--exact | -ms | -m] [--seed S] [--samples N] [--burn-in N] [--max-seconds SECS] [--max-worlds N] [--max-ground-clauses N]\n\
sorter mln learnwts -i F.mln -t A.db,B.db -o OUT.mln -ne P1,P2 [-d | -g] [--prior-sd X] [--max-iters N] [--max-seconds SECS] [--max-ground-clauses N]\n\
sorter mln learnstruct -i F.mln -t A.db,B.db -o OUT.mln -ne P1,P2 [--penalty X] [--max-literals N] [--max-vars N] [--beam N] [--max-clauses N] [--max-seconds SECS] [--max-ground-clauses N]";

/// What a command that ran says: its summary (stdout) and, when its time budget stopped
/// it, where (stderr).
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub summary: String,
    pub stopped: Option<String>,
}

impl Outcome {
    fn done(summary: String) -> Outcome {
        Outcome {
            summary,
            stopped: None,
        }
    }

    /// `summary`, with the line saying where `what` stopped when the budget stopped it
    /// (`kept`: what the written output holds then).
    fn after(summary: String, what: &str, p: &Progress, budget: &Budget, kept: &str) -> Outcome {
        let stopped = (p.stopped).then(|| {
            format!(
                "{what} stopped at its time budget of {} s after {}; {kept}",
                budget.given().unwrap_or(0.0),
                p.describe()
            )
        });
        Outcome { summary, stopped }
    }
}

/// Usage text.
pub fn usage() -> &'static str {
    USAGE
}

struct Flags {
    pairs: Vec<(String, Option<String>)>,
}

/// Flags that take no value.
const SWITCHES: [&str; 6] = ["--exact", "-ms", "-m", "-d", "-g", "-exact"];

impl Flags {
    fn parse(args: &[String], allowed: &[&str]) -> Result<Flags, MlnError> {
        let mut pairs = Vec::new();
        let mut i = 0;
        while i < args.len() {
            let a = args[i].as_str();
            if !allowed.contains(&a) {
                return Err(MlnError::usage(format!(
                    "expected one of {}, found '{a}'",
                    allowed.join(" ")
                )));
            }
            if SWITCHES.contains(&a) {
                pairs.push((a.to_string(), None));
                i += 1;
            } else {
                let v = args.get(i + 1).ok_or_else(|| {
                    MlnError::usage(format!(
                        "expected a value after {a}, found end of arguments"
                    ))
                })?;
                pairs.push((a.to_string(), Some(v.clone())));
                i += 2;
            }
        }
        Ok(Flags { pairs })
    }
    fn get(&self, names: &[&str]) -> Option<&str> {
        self.pairs
            .iter()
            .rev()
            .find(|(n, _)| names.contains(&n.as_str()))
            .and_then(|(_, v)| v.as_deref())
    }
    fn has(&self, name: &str) -> bool {
        self.pairs.iter().any(|(n, _)| n == name)
    }
    fn need(&self, names: &[&str]) -> Result<&str, MlnError> {
        match self.get(names) {
            None => Err(MlnError::usage(format!(
                "expected {} <value>, found nothing",
                names[0]
            ))),
            Some(v) if v.trim().is_empty() => Err(MlnError::usage(format!(
                "expected a value after {}, found '{v}'",
                names[0]
            ))),
            Some(v) => Ok(v),
        }
    }
    /// A count that must be at least 1.
    fn positive(&self, names: &[&str], default: usize) -> Result<usize, MlnError> {
        match self.num(names, default)? {
            0 => Err(MlnError::usage(format!(
                "expected a number of at least 1 after {}, found '0'",
                names[0]
            ))),
            n => Ok(n),
        }
    }
    /// `--max-seconds`: a positive number of seconds from now, or no limit when absent.
    fn budget(&self) -> Result<Budget, MlnError> {
        match self.get(&[MAX_SECONDS]) {
            None => Ok(Budget::unlimited()),
            Some(v) => match v.trim().parse::<f64>() {
                Ok(x) if x > 0.0 && x.is_finite() => Ok(Budget::seconds(x)),
                _ => Err(MlnError::usage(format!(
                    "expected a positive number of seconds after {MAX_SECONDS}, found '{v}'"
                ))),
            },
        }
    }
    fn num<T: std::str::FromStr>(&self, names: &[&str], default: T) -> Result<T, MlnError> {
        match self.get(names) {
            None => Ok(default),
            Some(v) => v.parse().map_err(|_| {
                MlnError::usage(format!("expected a number after {}, found '{v}'", names[0]))
            }),
        }
    }
}

/// An error about the file at `path`.
fn io_error(path: &str, message: impl ToString) -> MlnError {
    MlnError::Io {
        path: path.to_string(),
        message: message.to_string(),
    }
}

/// Checks before the work that `path` can be written at its end (see `crate::files`) and
/// is none of the `inputs` it would overwrite.
fn check_output(path: &str, inputs: &[&str]) -> Result<(), MlnError> {
    crate::files::check_writable(Path::new(path)).map_err(|e| io_error(path, e))?;
    match inputs
        .iter()
        .find(|i| crate::files::same_file(Path::new(path), Path::new(i)))
    {
        Some(input) => Err(MlnError::OutputIsInput {
            output: path.to_string(),
            input: input.to_string(),
        }),
        None => Ok(()),
    }
}

/// Model and evidence files larger than this are refused (a .db of millions of atoms
/// fits; /dev/zero does not).
const MAX_INPUT_BYTES: u64 = 1 << 28;

fn read(path: &str) -> Result<String, MlnError> {
    let bytes = crate::files::read_bounded(Path::new(path), MAX_INPUT_BYTES)
        .map_err(|e| io_error(path, e))?;
    crate::files::utf8_text(bytes).map_err(|e| MlnError::Parse {
        file: path.to_string(),
        line: e.line,
        col: e.col,
        expected: "UTF-8 text".into(),
        found: format!(
            "the byte 0x{:02X} (at byte {} of the file)",
            e.byte, e.offset
        ),
    })
}

/// Writes `text` to `path` through a temporary file and a rename (see `crate::files`).
fn write_atomic(path: &str, text: &str) -> Result<(), MlnError> {
    crate::files::write_atomic(Path::new(path), text.as_bytes()).map_err(|e| io_error(path, e))
}

/// The flag that raises (or lowers) the limit on ground formulas per database.
const MAX_GROUND: &str = "--max-ground-clauses";

/// The flag of the time budget of MC-SAT and the learners. There is no default budget:
/// without it a run is a function of its inputs and seed alone.
const MAX_SECONDS: &str = "--max-seconds";

/// Refuses, before the work, databases over which the MLN would ground more formulas than
/// `--max-ground-clauses` allows.
fn check_grounding(f: &Flags, mln: &Mln, dbs: &[&Database]) -> Result<(), MlnError> {
    let limit = f.num(&[MAX_GROUND], DEFAULT_MAX_GROUND_CLAUSES)?;
    dbs.iter()
        .try_for_each(|db| super::network::check_grounding(mln, db, limit))
}

fn list(s: &str) -> Vec<&str> {
    s.split(',')
        .map(|x| x.trim())
        .filter(|x| !x.is_empty())
        .collect()
}

/// The databases `files` names, refused at the line past which they would take more
/// memory together than `MAX_DATABASE_BYTES`.
fn load_dbs(files: &str, mln: &Mln) -> Result<Vec<Database>, MlnError> {
    let fs = list(files);
    if fs.is_empty() {
        return Err(MlnError::usage("expected at least one .db file"));
    }
    let mut used = 0.0;
    fs.iter()
        .map(|f| {
            let db = Database::parse_within(&read(f)?, f, mln, MAX_DATABASE_BYTES - used)?;
            used += db.memory_estimate();
            Ok(db)
        })
        .collect()
}

/// Runs one subcommand; `args[0]` is `infer`, `learnwts` or `learnstruct`.
pub fn run(args: &[String]) -> Result<Outcome, MlnError> {
    let Some(cmd) = args.first() else {
        return Err(MlnError::usage(
            format!("expected infer, learnwts or learnstruct, found nothing\n{USAGE}")
                .replace('\n', "; "),
        ));
    };
    let rest = &args[1..];
    // `sorter mln infer --help`: that verb's line of the usage
    if rest.iter().any(|a| a == "--help" || a == "-h")
        && let Some(line) = USAGE
            .lines()
            .find(|l| l.starts_with(&format!("sorter mln {cmd} ")))
    {
        return Ok(Outcome::done(line.to_string()));
    }
    match cmd.as_str() {
        "infer" => infer(rest),
        "learnwts" => learnwts(rest),
        "learnstruct" => learnstruct(rest),
        "help" | "--help" | "-h" => Ok(Outcome::done(USAGE.to_string())),
        other => Err(MlnError::usage(format!(
            "expected infer, learnwts or learnstruct, found '{other}'"
        ))),
    }
}

fn infer(args: &[String]) -> Result<Outcome, MlnError> {
    // the flags infer takes, one a line, Alchemy's spelling beside ours
    let f = Flags::parse(
        args,
        &[
            "-i",
            "-e",
            "-r",
            "-q",
            "--exact",
            "-exact",
            "-ms",
            "-m",
            "--seed",
            "-seed",
            "--samples",
            "-maxSteps",
            "--burn-in",
            "-burnMaxSteps",
            "--max-worlds",
            MAX_SECONDS,
            MAX_GROUND,
        ],
    )?;
    let budget = f.budget()?;
    let mln_path = f.need(&["-i"])?;
    let mln = Mln::parse(&read(mln_path)?, mln_path)?;
    let mut evidence = Database::new();
    if let Some(e) = f.get(&["-e"]) {
        for db in load_dbs(e, &mln)? {
            evidence.absorb(db);
        }
    }
    let out = f.need(&["-r"])?;
    let mut inputs = vec![mln_path];
    inputs.extend(f.get(&["-e"]).map(list).unwrap_or_default());
    check_output(out, &inputs)?;
    let q = list(f.need(&["-q"])?);
    check_grounding(&f, &mln, &[&evidence])?;
    let seed = f.num(&["--seed", "-seed"], 1u64)?;
    let how = Inference::named(&f)?;
    if budget.given().is_some() && !matches!(how, Inference::McSat) {
        return Err(MlnError::usage(format!(
            "expected {MAX_SECONDS} only with MC-SAT (-ms), found it with --exact or -m"
        )));
    }
    let (res, progress) = match how {
        Inference::Map => return write_map(&mln, &evidence, &q, seed, out).map(Outcome::done),
        Inference::Exact => {
            let res = infer_exact(&mln, &evidence, &q, f.num(&["--max-worlds"], 1u64 << 20)?)?;
            write_atomic(out, &format_results(&res))?;
            let summary = format!("{} marginals (exact) written to {out}", res.len());
            return Ok(Outcome::done(summary));
        }
        Inference::McSat => {
            let d = McSatOptions::default();
            let opts = McSatOptions {
                samples: f.num(&["--samples", "-maxSteps"], d.samples)?,
                burn_in: f.num(&["--burn-in", "-burnMaxSteps"], d.burn_in)?,
                seed,
                ..d
            };
            mcsat_within(&mln, &evidence, &q, &opts, &budget)?
        }
    };
    write_atomic(out, &format_results(&res))?;
    let summary = format!("{} marginals (MC-SAT) written to {out}", res.len());
    let kept = "the marginals written are those of the samples drawn";
    Ok(Outcome::after(summary, "MC-SAT", &progress, &budget, kept))
}

/// What `infer` computes: exact marginals, MC-SAT's (the default) or the MAP state.
enum Inference {
    Exact,
    McSat,
    Map,
}

impl Inference {
    /// The one the flags name; naming two is an error.
    fn named(f: &Flags) -> Result<Inference, MlnError> {
        let named = [
            (f.has("--exact") || f.has("-exact"), Inference::Exact),
            (f.has("-ms"), Inference::McSat),
            (f.has("-m"), Inference::Map),
        ];
        let mut chosen = named.into_iter().filter(|(on, _)| *on).map(|(_, i)| i);
        match (chosen.next(), chosen.next()) {
            (None, _) => Ok(Inference::McSat),
            (Some(one), None) => Ok(one),
            (Some(_), Some(_)) => Err(MlnError::usage(
                "expected at most one of --exact, -ms, -m, found several",
            )),
        }
    }
}

/// MaxWalkSAT's most probable state of the query atoms, written to `out` as 0 and 1.
fn write_map(
    mln: &Mln,
    evidence: &Database,
    q: &[&str],
    seed: u64,
    out: &str,
) -> Result<String, MlnError> {
    let opts = MaxWalkSatOptions {
        seed,
        ..MaxWalkSatOptions::default()
    };
    let (state, cost) = map_maxwalksat(mln, evidence, q, &opts)?;
    if cost.is_infinite() {
        return Err(MlnError::Inconsistent(
            "MaxWalkSAT found no state satisfying the hard formulas".into(),
        ));
    }
    let text: String = state
        .iter()
        .map(|(a, t)| format!("{a} {}\n", *t as u8))
        .collect();
    write_atomic(out, &text)?;
    Ok(format!(
        "MAP state of {} atoms (cost {cost:.4}) written to {out}",
        state.len()
    ))
}

/// What both learners read: `-i` the MLN, `-t` the databases, `-o` the output, `-ne` the
/// query predicates.
struct Training<'f> {
    mln: Mln,
    train: Vec<Database>,
    out: &'f str,
    q: Vec<&'f str>,
}

impl<'f> Training<'f> {
    /// The flags of a learner: these four, then its own `more`.
    fn flags(args: &[String], more: &[&str]) -> Result<Flags, MlnError> {
        let allowed: Vec<&str> = ["-i", "-t", "-o", "-ne"]
            .iter()
            .chain(more)
            .copied()
            .collect();
        Flags::parse(args, &allowed)
    }

    fn read(f: &'f Flags) -> Result<Training<'f>, MlnError> {
        let mln_path = f.need(&["-i"])?;
        let mln = Mln::parse(&read(mln_path)?, mln_path)?;
        let train_paths = f.need(&["-t"])?;
        let train = load_dbs(train_paths, &mln)?;
        let out = f.need(&["-o"])?;
        let mut inputs = vec![mln_path];
        inputs.extend(list(train_paths));
        check_output(out, &inputs)?;
        check_grounding(f, &mln, &train.iter().collect::<Vec<_>>())?;
        Ok(Training {
            mln,
            train,
            out,
            q: list(f.need(&["-ne"])?),
        })
    }
}

fn learnwts(args: &[String]) -> Result<Outcome, MlnError> {
    let f = Training::flags(
        args,
        &[
            "-d",
            "-g",
            "--prior-sd",
            "-priorStdDev",
            "--max-iters",
            MAX_SECONDS,
            MAX_GROUND,
        ],
    )?;
    let budget = f.budget()?;
    let Training { mln, train, out, q } = Training::read(&f)?;
    if f.has("-d") && f.has("-g") {
        return Err(MlnError::usage("expected one of -d or -g, found both"));
    }
    let method = if f.has("-g") {
        WeightMethod::Generative
    } else {
        WeightMethod::Discriminative
    };
    let prior_sd = match f.get(&["--prior-sd", "-priorStdDev"]) {
        None => None,
        Some(v) => Some(v.parse::<f64>().ok().filter(|x| *x > 0.0).ok_or_else(|| {
            MlnError::usage(format!(
                "expected a positive number after --prior-sd, found '{v}'"
            ))
        })?),
    };
    let opts = WeightOptions {
        method,
        prior_sd,
        max_iters: f.num(&["--max-iters"], 200usize)?,
        ..WeightOptions::default()
    };
    let (learned, progress) = learn_weights_within(&mln, &train, &q, &opts, &budget)?;
    write_atomic(out, &learned.to_alchemy())?;
    let summary = format!(
        "learned {} weights from {} databases ({method:?}), written to {out}",
        learned.formulas().iter().filter(|x| !x.is_hard()).count(),
        train.len()
    );
    let kept = "the weights written are those of the last iteration done";
    Ok(Outcome::after(
        summary,
        "weight learning",
        &progress,
        &budget,
        kept,
    ))
}

fn learnstruct(args: &[String]) -> Result<Outcome, MlnError> {
    let f = Training::flags(
        args,
        &[
            "--penalty",
            "-penalty",
            "--max-literals",
            "-maxNumPredicates",
            "--max-vars",
            "-maxVars",
            "--beam",
            "-beamSize",
            "--max-clauses",
            MAX_SECONDS,
            MAX_GROUND,
        ],
    )?;
    let budget = f.budget()?;
    let Training { mln, train, out, q } = Training::read(&f)?;
    let d = StructureOptions::default();
    let penalty = f.num(&["--penalty", "-penalty"], d.penalty)?;
    if !penalty.is_finite() {
        return Err(MlnError::usage(format!(
            "expected a finite number after --penalty, found '{}'",
            f.get(&["--penalty", "-penalty"]).unwrap_or_default()
        )));
    }
    let opts = StructureOptions {
        penalty,
        max_literals: f.positive(&["--max-literals", "-maxNumPredicates"], d.max_literals)?,
        max_vars: f.num(&["--max-vars", "-maxVars"], d.max_vars)?,
        beam: f.positive(&["--beam", "-beamSize"], d.beam)?,
        max_clauses: f.num(&["--max-clauses"], d.max_clauses)?,
        ..d
    };
    let (learned, progress) = learn_structure_within(&mln, &train, &q, &opts, &budget)?;
    write_atomic(out, &learned.to_alchemy())?;
    let added = learned.formulas().len() - mln.formulas().len();
    let summary = format!(
        "learned {added} clauses from {} databases, written to {out}",
        train.len()
    );
    let kept = "the clauses written are those of the rounds done";
    Ok(Outcome::after(
        summary,
        "structure learning",
        &progress,
        &budget,
        kept,
    ))
}
