//! The compact lines of session format 2, one per episode of the history and one per
//! state of a Q-table, each a string of a TOML array written one to a line: still text a
//! person reads, at a third of the bytes of format 1's tables, and parsed with no table
//! per row. Numbers are written so that they read back exactly (Rust's shortest
//! round-trip form of an `f64`).
//!
//! - A history line: `episode phase steps optimal_steps return optimal_return wrong_drops
//!   duration truncated by_pi by_phi by_q`, the last three the counts of the options each
//!   model chose (the CSV's shares are these over `steps`).
//! - A Q-table line: `key option:q:visits ...`, the state's packed key, then every option
//!   whose value or count is not the initial one (the others are).

use super::file::BulkList;
use super::file::{Invalid, Lines, QFile, QRowFile, number};
use super::trace_file::replay_lines;
use super::{EpisodeRow, Phase, Session};
use crate::domain::{Layout, MAX_ACTIONS};
use crate::rl::{QConfig, QLearner, Row};
use std::fmt::Write;

/// An episode's history row as a line.
pub(super) fn history_line(r: &EpisodeRow) -> String {
    let n = |share: f64| EpisodeRow::count(share, r.steps);
    format!(
        "{} {} {} {} {} {} {} {} {} {} {} {}",
        r.episode,
        r.phase,
        r.steps,
        r.optimal_steps,
        r.ret,
        r.optimal_return,
        r.wrong_drops,
        r.duration,
        r.truncated,
        n(r.frac_pi),
        n(r.frac_phi),
        n(r.frac_q)
    )
}

/// The row a history line `line` at `key` holds, read but not yet checked against the
/// room (`checks::rows_of` does that).
pub(super) fn history_row(line: &str, seed: u64, key: &str) -> Result<EpisodeRow, Invalid> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let [
        episode,
        phase,
        steps,
        optimal_steps,
        ret,
        optimal_return,
        wrong_drops,
        duration,
        truncated,
        by_pi,
        by_phi,
        by_q,
    ] = words[..]
    else {
        return Err(Invalid::new(
            key,
            format!(
                "expected 12 fields (episode phase steps optimal_steps return optimal_return wrong_drops duration truncated by_pi by_phi by_q), found {}",
                words.len()
            ),
        ));
    };
    let field = |name: &str, s: &str| -> Result<u32, Invalid> {
        number(s, key, &format!("{name}, a count"))
    };
    let real = |name: &str, s: &str| -> Result<f64, Invalid> {
        let x: f64 = number(s, key, &format!("{name}, a number"))?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(Invalid::new(
                key,
                format!("{name}: expected a finite number, found {s}"),
            ))
        }
    };
    let steps = field("steps", steps)?;
    let share = |name: &str, s: &str| field(name, s).map(|n| EpisodeRow::share(n, steps));
    Ok(EpisodeRow {
        seed,
        episode: field("episode", episode)?,
        phase: match phase {
            "train" => Phase::Train,
            "test" => Phase::Test,
            _ => {
                return Err(Invalid::new(
                    key,
                    format!("phase: expected train or test, found `{phase}`"),
                ));
            }
        },
        steps,
        optimal_steps: field("optimal_steps", optimal_steps)?,
        ret: real("return", ret)?,
        optimal_return: real("optimal_return", optimal_return)?,
        wrong_drops: field("wrong_drops", wrong_drops)?,
        duration: real("duration", duration)?,
        truncated: match truncated {
            "true" => true,
            "false" => false,
            _ => {
                return Err(Invalid::new(
                    key,
                    format!("truncated: expected true or false, found `{truncated}`"),
                ));
            }
        },
        frac_pi: share("by_pi", by_pi)?,
        frac_phi: share("by_phi", by_phi)?,
        frac_q: share("by_q", by_q)?,
    })
}

/// A Q-learner as format 2 writes it: its epsilon and one line per state met, by key.
pub(super) fn q_file(q: &QLearner) -> QFile {
    let mut table = Vec::with_capacity(q.states());
    let _ = q_lines(q, &mut |line| {
        table.push(line.to_string());
        Ok(())
    });
    QFile {
        epsilon: q.epsilon(),
        rows: Vec::new(),
        table,
    }
}

/// Each line of a Q-learner's `table`, by key, given to `out` one at a time (a save
/// writes a million of them with no list of them all).
pub(super) fn q_lines(
    q: &QLearner,
    out: &mut dyn FnMut(&str) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let initial = q.config().initial.to_bits();
    let mut line = String::new();
    for (key, row) in q.rows() {
        line.clear();
        let _ = write!(line, "{key}");
        for (a, v, n) in row.options() {
            if v.to_bits() != initial || n != 0 {
                let _ = write!(line, " {a}:{v}:{n}");
            }
        }
        out(&line)?;
    }
    Ok(())
}

/// A Q-learner from its file: format 1's `rows` tables or format 2's `table` lines (the
/// other left empty; the lines `table`, from the file or read straight from its text),
/// every value on an option the layout has, bounded by `max_bytes`.
pub(super) fn q_of(
    f: &QFile,
    table: Lines<'_>,
    version: u32,
    config: QConfig,
    layout: &Layout,
    key: &str,
    max_bytes: usize,
) -> Result<QLearner, Invalid> {
    let epsilon = f.epsilon;
    if !(0.0..=1.0).contains(&epsilon) {
        return Err(Invalid::new(
            &format!("{key}.epsilon"),
            format!("expected a probability between 0 and 1, found {epsilon}"),
        ));
    }
    let options = 2 + layout.objects + layout.baskets;
    let (old, new) = (!f.rows.is_empty(), !table.is_empty());
    if (version == 1 && new) || (version >= 2 && old) {
        let (field, wanted) = if new {
            ("table", "rows")
        } else {
            ("rows", "table")
        };
        return Err(Invalid::new(
            &format!("{key}.{field}"),
            format!("expected `{wanted}` in a session file of format {version}"),
        ));
    }
    let field = if version == 1 { "rows" } else { "table" };
    // each row goes into the table as it is read; the first refusal stops the reading
    let mut refused = None;
    let mut last = None;
    let mut checked = |i: usize, row: Result<(u128, Row), Invalid>| {
        let at = || format!("{key}.{field}[{i}]");
        let row = row.and_then(|row| {
            if last.is_some_and(|last| row.0 <= last) {
                return Err(Invalid::new(
                    &at(),
                    "expected the states in increasing order of their keys, each once",
                ));
            }
            last = Some(row.0);
            Ok(row)
        });
        row.map_err(|e| refused = Some(e)).ok()
    };
    let q = if version == 1 {
        let rows = (f.rows.iter().enumerate()).map_while(|(i, r)| {
            checked(i, q_row_v1(r, config, options, &format!("{key}.rows[{i}]")))
        });
        QLearner::resume(config, epsilon, rows, f.rows.len(), max_bytes)
    } else {
        // the line's place is only written out for an error: a table has a million
        let rows = table.iter().enumerate().map_while(|(i, line)| {
            let row = q_line(line, config, options)
                .map_err(|e| Invalid::new(&format!("{key}.table[{i}]"), e.message));
            checked(i, row)
        });
        QLearner::resume(config, epsilon, rows, table.len(), max_bytes)
    };
    match refused {
        Some(e) => Err(e),
        None => Ok(q),
    }
}

/// A row of the options whose value or count is not the initial one (the others are).
fn row_of(q: &[f64], visits: &[u32], initial: f64) -> Row {
    Row::of(
        q.iter()
            .zip(visits)
            .enumerate()
            .filter(|(_, (v, n))| v.to_bits() != initial.to_bits() || **n != 0)
            .map(|(a, (&v, &n))| (a, v, n)),
    )
}

fn q_row_v1(
    r: &QRowFile,
    config: QConfig,
    options: usize,
    at: &str,
) -> Result<(u128, Row), Invalid> {
    let k: u128 = number(&r.key, &format!("{at}.key"), "a packed state key")?;
    if r.q.len() != MAX_ACTIONS || r.visits.len() != MAX_ACTIONS {
        return Err(Invalid::new(
            at,
            format!("expected {MAX_ACTIONS} values in q and in visits"),
        ));
    }
    if let Some(a) = (options..MAX_ACTIONS).find(|&a| r.visits[a] != 0 || r.q[a] != config.initial)
    {
        return Err(beyond(at, a, options));
    }
    Ok((k, row_of(&r.q, &r.visits, config.initial)))
}

fn beyond(at: &str, a: usize, options: usize) -> Invalid {
    Invalid::new(
        at,
        format!(
            "has a value for option {a}, but the layout has only {options} options (Goto to {} things)",
            options - 2
        ),
    )
}

/// A Q-table line's row; the error's key is left for the caller to give.
fn q_line(line: &str, config: QConfig, options: usize) -> Result<(u128, Row), Invalid> {
    let at = "";
    let mut words = line.split_whitespace();
    let k: u128 = number(words.next().unwrap_or_default(), at, "a packed state key")?;
    let (mut q, mut visits) = ([config.initial; MAX_ACTIONS], [0; MAX_ACTIONS]);
    let mut last = None;
    for entry in words {
        let mut parts = entry.split(':');
        let (Some(a), Some(v), Some(n), None) =
            (parts.next(), parts.next(), parts.next(), parts.next())
        else {
            return Err(Invalid::new(
                at,
                format!("expected option:q:visits, found `{entry}`"),
            ));
        };
        let a: usize = number(a, at, "an option index")?;
        if a >= options {
            return Err(beyond(at, a, options));
        }
        if last.is_some_and(|l| a <= l) {
            return Err(Invalid::new(
                at,
                format!(
                    "expected the options in increasing order, each once, found {a} again or after a later one"
                ),
            ));
        }
        last = Some(a);
        let v: f64 = number(v, at, "a Q-value")?;
        if !v.is_finite() {
            return Err(Invalid::new(
                at,
                format!("expected a finite Q-value, found {v}"),
            ));
        }
        q[a] = v;
        visits[a] = number(n, at, "a count of updates")?;
    }
    Ok((k, row_of(&q, &visits, config.initial)))
}

impl Session {
    /// The entries of the bulky list `list`, given to `out` one at a time, in the order
    /// `to_file` holds them.
    pub fn bulk_lines(
        &self,
        list: BulkList,
        out: &mut dyn FnMut(&str) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        let trace = match list {
            BulkList::QTable => return q_lines(&self.q, out),
            BulkList::PhiQTable => return q_lines(&self.phi_q, out),
            BulkList::EpisodeLines => {
                return self.history.iter().try_for_each(|r| out(&history_line(r)));
            }
            BulkList::ReplaySteps(k) => self.traces.get(k),
            BulkList::ReplaySoFarSteps => self.trace.as_ref(),
        };
        trace.map_or(Ok(()), |t| replay_lines(t).iter().try_for_each(|l| out(l)))
    }

    /// The entries of the bulky list `list`.
    pub fn bulk_len(&self, list: BulkList) -> usize {
        match list {
            BulkList::QTable => self.q.states(),
            BulkList::PhiQTable => self.phi_q.states(),
            BulkList::EpisodeLines => self.history.len(),
            BulkList::ReplaySteps(k) => self.traces.get(k).map_or(0, |t| t.steps.len()),
            BulkList::ReplaySoFarSteps => self.trace.as_ref().map_or(0, |t| t.steps.len()),
        }
    }
}
