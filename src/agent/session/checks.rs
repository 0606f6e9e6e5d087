//! A saved history checked against what its numbers mean, so that a save whose rows
//! cannot be true is refused at the row rather than shown as a mean return of 10^17. An
//! episode starts with every object loose (`domain::start`), so its optimal figures are
//! the planner's for a room of its objects: four options an object, one fewer when the
//! robot starts at one, +50 a drop and -1 every other option. Its return is what its
//! options can earn: +50 for each right drop, -50 for each wrong one, -1 for the rest,
//! with every object dropped unless the step cap cut it short. Where the episode's replay
//! is kept, its figures are the replay's own. Episodes at or after the end of the
//! training are post-training (test) episodes.

use super::file::{Bulk, FORMAT_VERSION, Invalid, SessionFile};
use super::{EpisodeRow, EpisodeTrace, Phase};
use crate::domain::{
    Layout, MAX_OBJECTS, REWARD_RIGHT_DROP, REWARD_STEP, REWARD_WRONG_DROP, optimal_return,
    optimal_steps,
};
use std::collections::VecDeque;

/// Where a row stands in the file: format 1's `history[i]` table (a field's key is
/// `history[i].ret`) or format 2's `episodes.lines[i]` line (the field named in the message).
struct At {
    key: String,
    line: bool,
}

impl At {
    fn bad(&self, field: &str, message: String) -> Invalid {
        if self.line {
            Invalid::new(&self.key, format!("{field}: {message}"))
        } else {
            Invalid::new(&format!("{}.{field}", self.key), message)
        }
    }
}

/// The file's format is this sorter's and its history has a row per finished episode.
pub(super) fn counts_agree(f: &SessionFile, bulk: &Bulk<'_>) -> Result<(), Invalid> {
    if !(1..=FORMAT_VERSION).contains(&f.format_version) {
        return Err(Invalid::new(
            "format_version",
            format!(
                "expected 1 to {FORMAT_VERSION} (the session formats this sorter reads), found {}",
                f.format_version
            ),
        ));
    }
    let episodes = f.progress.episode;
    let (key, rows) = match f.format_version {
        1 => ("history", f.history.len()),
        _ => ("episodes.lines", f.episode_lines(bulk).len()),
    };
    if rows != episodes as usize {
        return Err(Invalid::new(
            key,
            format!("expected one row per finished episode ({episodes}), found {rows}"),
        ));
    }
    Ok(())
}

/// The history a file holds, every row read and checked against the room, the training's
/// end and the kept replays.
pub(super) fn rows_of(
    f: &SessionFile,
    bulk: &Bulk<'_>,
    layout: &Layout,
    seed: u64,
    traces: &VecDeque<EpisodeTrace>,
) -> Result<Vec<EpisodeRow>, Invalid> {
    let line = f.format_version >= 2;
    let lines = f.episode_lines(bulk);
    let (old, new) = (!f.history.is_empty(), !lines.is_empty());
    if (line && old) || (!line && new) {
        let (field, wanted) = if new {
            ("episodes.lines", "history")
        } else {
            ("history", "episodes.lines")
        };
        return Err(Invalid::new(
            field,
            format!(
                "expected `{wanted}` in a session file of format {}",
                f.format_version
            ),
        ));
    }
    let rows: Vec<EpisodeRow> = if line {
        let mut rows = Vec::with_capacity(lines.len());
        for (i, l) in lines.iter().enumerate() {
            rows.push(super::compact::history_row(
                l,
                seed,
                &format!("episodes.lines[{i}]"),
            )?);
        }
        rows
    } else {
        f.history
            .iter()
            .map(|r| EpisodeRow { seed, ..r.clone() })
            .collect()
    };
    let p = &f.progress;
    if p.earlier_rows as usize > rows.len() {
        return Err(Invalid::new(
            "progress.earlier_rows",
            format!(
                "expected at most the rows of the history ({}), found {}",
                rows.len(),
                p.earlier_rows
            ),
        ));
    }
    let mut kept = traces.iter().peekable();
    for (i, row) in rows.iter().enumerate() {
        let at = At {
            key: format!("{}[{i}]", if line { "episodes.lines" } else { "history" }),
            line,
        };
        let here = i >= p.earlier_rows as usize;
        row_agrees(row, i, &at, layout, here)?;
        if row.phase == Phase::Train && i as u32 >= p.train_until {
            return Err(at.bad(
                "phase",
                format!(
                    "expected test: the training ended at episode {} and episode {} came after it",
                    p.train_until, i
                ),
            ));
        }
        while kept.next_if(|t| (t.episode as usize) < i).is_some() {}
        if let Some(t) = kept.next_if(|t| t.episode as usize == i) {
            replay_agrees(row, t, &at)?;
        }
    }
    Ok(rows)
}

/// One row's numbers agree with each other and with its room (`here`; a row of the room
/// the session was taught in is checked against any room's bounds).
fn row_agrees(
    row: &EpisodeRow,
    index: usize,
    at: &At,
    layout: &Layout,
    here: bool,
) -> Result<(), Invalid> {
    if row.episode as usize != index {
        return Err(at.bad(
            "episode",
            format!(
                "expected {index} (the rows in episode order), found {}",
                row.episode
            ),
        ));
    }
    // the objects of the start: four options each, one fewer when the robot starts at one
    let objects = (row.optimal_steps as usize + 1) / 4;
    let room = if here { layout.objects } else { objects };
    let planned = (4 * objects).saturating_sub(1)..=4 * objects;
    if objects != room
        || objects == 0
        || objects > MAX_OBJECTS
        || !planned.contains(&(row.optimal_steps as usize))
    {
        let want = if here {
            format!(
                "{} or {} (the planner's for {} objects)",
                4 * room - 1,
                4 * room,
                room
            )
        } else {
            format!(
                "at most {} (the planner's for {MAX_OBJECTS} objects)",
                4 * MAX_OBJECTS
            )
        };
        return Err(at.bad(
            "optimal_steps",
            format!("expected {want}, found {}", row.optimal_steps),
        ));
    }
    let d = objects as f64;
    let best = REWARD_RIGHT_DROP * d + REWARD_STEP * (f64::from(row.optimal_steps) - d);
    if row.optimal_return != best {
        return Err(at.bad(
            "optimal_return",
            format!(
                "expected {best} (the planner's for {} optimal steps), found {}",
                row.optimal_steps, row.optimal_return
            ),
        ));
    }
    let cap = if here { layout.step_cap } else { u32::MAX };
    if row.steps > cap || (row.truncated && here && row.steps != cap) {
        return Err(at.bad(
            "steps",
            format!(
                "expected {} (the room's step cap {cap}), found {}",
                if row.truncated {
                    "the cap"
                } else {
                    "at most the cap"
                },
                row.steps
            ),
        ));
    }
    if !row.truncated && row.steps < row.optimal_steps {
        return Err(at.bad(
            "steps",
            format!(
                "expected at least the optimal {} for a finished episode, found {}",
                row.optimal_steps, row.steps
            ),
        ));
    }
    return_agrees(row, objects, at)?;
    if row.duration.is_nan() || row.duration < f64::from(row.steps) {
        return Err(at.bad(
            "duration",
            format!(
                "expected at least {} (every option takes at least 1), found {}",
                row.steps, row.duration
            ),
        ));
    }
    shares_agree(row, at)
}

/// The return is what `steps` options with `wrong_drops` wrong drops earn: the right drops
/// r solve ret = 50 r - 50 w - (steps - r - w), with r + w the objects unless truncated.
fn return_agrees(row: &EpisodeRow, objects: usize, at: &At) -> Result<(), Invalid> {
    let (w, steps) = (f64::from(row.wrong_drops), f64::from(row.steps));
    let right = (row.ret - REWARD_WRONG_DROP * w - REWARD_STEP * (steps - w))
        / (REWARD_RIGHT_DROP - REWARD_STEP);
    let d = objects as f64;
    if row.wrong_drops as usize > objects || w > steps {
        return Err(at.bad(
            "wrong_drops",
            format!(
                "expected at most {objects} (one per object), found {}",
                row.wrong_drops
            ),
        ));
    }
    let dropped = right + w;
    let whole = right.fract() == 0.0 && right >= 0.0 && dropped <= d.min(steps);
    if !whole || (!row.truncated && dropped != d) {
        let lo = REWARD_WRONG_DROP * w + REWARD_STEP * (steps - w);
        return Err(at.bad(
            "ret",
            format!(
                "expected what {} options with {} wrong drops earn ({lo} plus 51 for each right drop{}), found {}",
                row.steps,
                row.wrong_drops,
                if row.truncated {
                    ""
                } else {
                    ", every object dropped"
                },
                row.ret
            ),
        ));
    }
    Ok(())
}

/// Each model's share of the options is a count of them over the steps, and together they
/// are at most all of them.
fn shares_agree(row: &EpisodeRow, at: &At) -> Result<(), Invalid> {
    let mut total = 0;
    let names = if at.line {
        ["by_pi", "by_phi", "by_q"]
    } else {
        ["frac_pi", "frac_phi", "frac_q"]
    };
    for (name, share) in names
        .into_iter()
        .zip([row.frac_pi, row.frac_phi, row.frac_q])
    {
        let n = EpisodeRow::count(share, row.steps);
        if at.line && share > 1.0 {
            return Err(at.bad(
                name,
                format!("expected at most the {} steps, found {n}", row.steps),
            ));
        }
        if !(0.0..=1.0).contains(&share) || EpisodeRow::share(n, row.steps) != share {
            return Err(at.bad(
                name,
                format!(
                    "expected a probability between 0 and 1 that is a count of the {} steps over them, found {share}",
                    row.steps
                ),
            ));
        }
        total += n;
    }
    if total > row.steps {
        return Err(at.bad(
            names[2],
            format!(
                "expected the models' options to be at most the {} steps, found {total}",
                row.steps
            ),
        ));
    }
    Ok(())
}

/// A row whose replay is kept has the replay's figures.
fn replay_agrees(row: &EpisodeRow, t: &EpisodeTrace, at: &At) -> Result<(), Invalid> {
    let replayed = t.replay();
    let ret: f64 = replayed.iter().map(|r| r.reward).sum();
    let wrong = replayed.iter().filter(|r| r.wrong_drop).count() as u32;
    let duration: f64 = t.steps.iter().map(|s| s.tau).sum();
    for (field, found, want) in [
        ("duration", row.duration, duration),
        ("steps", f64::from(row.steps), replayed.len() as f64),
        ("ret", row.ret, ret),
        ("wrong_drops", f64::from(row.wrong_drops), f64::from(wrong)),
        (
            "optimal_steps",
            f64::from(row.optimal_steps),
            f64::from(optimal_steps(&t.start)),
        ),
        (
            "optimal_return",
            row.optimal_return,
            optimal_return(&t.start),
        ),
    ] {
        if found != want {
            return Err(at.bad(
                field,
                format!("expected {want} (the episode's replay, kept in the file), found {found}"),
            ));
        }
    }
    Ok(())
}
