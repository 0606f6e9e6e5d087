//! `sorter explain`: one saved episode's decisions read back, each with the room it was
//! taken in, every model's top options and confidence, and why the winner won.

use crate::agent::{Session, room_text};
use std::fmt::Write;

/// An episode or step `sorter explain` asks for that the save does not hold.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReplayError {
    #[error("expected an episode from 1 to {finished} (the finished episodes), found {found}")]
    NoSuchEpisode { found: u32, finished: u32 },
    /// Dropped to keep the session's memory bound, or never recorded.
    #[error("{0}")]
    NotKept(#[from] crate::agent::NotKept),
    #[error("expected a step from 1 to {steps} of episode {episode}, found {found}")]
    NoSuchStep {
        episode: u32,
        steps: usize,
        found: usize,
    },
}

/// Episode `episode` (1-based, as the app's history counts; the CSV's `episode` + 1),
/// every step or only `step` (1-based).
pub fn explain_episode(
    session: &Session,
    episode: u32,
    step: Option<usize>,
) -> Result<String, ReplayError> {
    let finished = session.history().len() as u32;
    if episode == 0 || episode > finished {
        return Err(ReplayError::NoSuchEpisode {
            found: episode,
            finished,
        });
    }
    let trace = session
        .trace(episode - 1)
        .ok_or_else(|| session.not_kept(episode - 1))?;
    let steps = trace.replay();
    let row = &session.history()[episode as usize - 1];
    let mut out = format!(
        "episode {episode} ({}): return {} of {} optimal, {} wrong drops, {} steps (optimal {}){}\n",
        row.phase,
        row.ret,
        row.optimal_return,
        row.wrong_drops,
        row.steps,
        row.optimal_steps,
        if row.truncated { ", TRUNCATED" } else { "" }
    );
    let only = match step {
        Some(k) if k == 0 || k > steps.len() => {
            return Err(ReplayError::NoSuchStep {
                episode,
                steps: steps.len(),
                found: k,
            });
        }
        Some(k) => Some(k - 1),
        None => None,
    };
    for (k, r) in steps.iter().enumerate() {
        if only.is_some_and(|o| o != k) {
            continue;
        }
        let _ = writeln!(out, "\nroom: {}", room_text(&r.before));
        for line in r.describe(k, steps.len()) {
            let _ = writeln!(out, "{line}");
        }
        if let Some(d) = &r.step.decision {
            for m in &d.models {
                let mut top = m.distribution.clone();
                top.sort_by(|a, b| b.1.total_cmp(&a.1));
                let top: Vec<String> = top
                    .iter()
                    .take(3)
                    .map(|(a, p)| format!("{} {p:.3}", a.describe(&r.before)))
                    .collect();
                let _ = writeln!(
                    out,
                    "  {:<3} confidence {:.3}, proposes {}: {}",
                    m.controller.to_string(),
                    m.confidence,
                    m.proposal.describe(&r.before),
                    top.join(", ")
                );
            }
        }
        if let Some(why) = session.explain_replayed(r) {
            let _ = writeln!(out, "why:");
            for line in why.lines() {
                let _ = writeln!(out, "  {line}");
            }
        }
    }
    Ok(out)
}
