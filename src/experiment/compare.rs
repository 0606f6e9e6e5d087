//! Agents and confidence measures compared over seeds: `sorter experiment confidence`.

use super::curve::{settled_at, worst_block_tail, worst_window_gap};
use super::run::{RunSummary, run, summarise};
use super::stats::mean_ci;
use crate::agent::{AgentKind, ConfidenceKind, DecisionStats, EpisodeRow, SessionConfig};
use crate::mln::MlnError;
use rayon::prelude::*;
use std::fmt::Write;

/// One agent with one confidence measure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arm {
    pub agent: AgentKind,
    pub confidence: ConfidenceKind,
}

/// The arms of the comparison: Q alone once (it never arbitrates), then every instructed
/// agent with every measure.
pub fn all_arms() -> Vec<Arm> {
    let measures = ConfidenceKind::ALL;
    let mut arms = vec![Arm {
        agent: AgentKind::Q,
        confidence: ConfidenceKind::Margin,
    }];
    for agent in [AgentKind::Pi, AgentKind::Phi, AgentKind::If] {
        arms.extend(measures.iter().map(|&confidence| Arm { agent, confidence }));
    }
    arms
}

/// One run's figures.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub arm: Arm,
    pub seed: u64,
    pub summary: RunSummary,
    pub stats: DecisionStats,
    /// Every episode of the run, training included.
    pub history: Vec<EpisodeRow>,
}

/// Runs every arm for every seed, `jobs` at a time; the result order (and every byte of
/// it) does not depend on `jobs`.
pub fn compare(
    base: &SessionConfig,
    arms: &[Arm],
    seeds: &[u64],
    episodes: u32,
    jobs: usize,
) -> Result<Vec<Outcome>, MlnError> {
    let cells: Vec<(Arm, u64)> = arms
        .iter()
        .flat_map(|a| seeds.iter().map(move |s| (*a, *s)))
        .collect();
    in_parallel(jobs, || {
        cells
            .par_iter()
            .map(|&(arm, seed)| {
                let mut config = base.clone();
                config.agent = arm.agent;
                config.confidence = arm.confidence;
                config.seed = seed;
                let session = run(config, episodes, &mut |_, _| {})?;
                Ok(Outcome {
                    arm,
                    seed,
                    summary: summarise(session.history(), 100),
                    stats: session.stats().clone(),
                    history: session.history().to_vec(),
                })
            })
            .collect()
    })
}

/// Runs `work` on `jobs` worker threads: rayon keeps the order of `collect`, so the
/// result does not depend on `jobs`.
pub(super) fn in_parallel<T: Send>(
    jobs: usize,
    work: impl FnOnce() -> Result<T, MlnError> + Send,
) -> Result<T, MlnError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| MlnError::usage(format!("cannot start {jobs} worker threads: {e}")))?
        .install(work)
}

/// The window of the curve figures: Q alone is compared, and wrong drops must settle,
/// over this many episodes.
pub const CURVE_WINDOW: usize = 100;
/// Wrong drops per episode a run must stay under to count as having unlearned them.
pub const SETTLED_BELOW: f64 = 0.05;
/// Episodes at the end of each block that experiment 1 judges.
pub const BLOCK_TAIL: u32 = 50;

/// The Markdown table of means with 95% intervals over seeds, return and wrong drops first
/// (steps cannot see a drop into the wrong basket). `blocks` adds the worst end of a block.
pub fn markdown(outcomes: &[Outcome], arms: &[Arm], blocks: Option<u32>) -> String {
    let mut out = String::from(
        "| agent | confidence | seeds | return (last 100) | of optimal return | wrong drops / episode | steps | over optimal | worst 100-episode window: return − Q's (worst seed) | wrong drops settle under 0.05 at episode (seeds never) |",
    );
    let mut rule = String::from("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    if blocks.is_some() {
        out.push_str(" worst seed: wrong drops in the last 50 of a block |");
        rule.push_str(" --- |");
    }
    out.push_str(" truncated / run | pi share | Phi share | Q share | ties / decision | ties went to pi / Phi / Q (all seeds) |\n");
    rule.push_str(" --- | --- | --- | --- | --- | --- |\n");
    out.push_str(&rule);
    let q_runs: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| o.arm.agent == AgentKind::Q)
        .collect();
    for arm in arms {
        let runs: Vec<&Outcome> = outcomes.iter().filter(|o| o.arm == *arm).collect();
        let col = |f: &dyn Fn(&Outcome) -> f64| {
            let (m, h) = mean_ci(&runs.iter().map(|o| f(o)).collect::<Vec<_>>());
            format!("{m:.3} ± {h:.3}")
        };
        let pct = |f: &dyn Fn(&Outcome) -> f64| {
            let (m, h) = mean_ci(&runs.iter().map(|o| f(o)).collect::<Vec<_>>());
            format!("{m:.1} ± {h:.1}%")
        };
        let gap = if arm.agent == AgentKind::Q {
            "-".to_string()
        } else {
            runs.iter()
                .filter_map(|o| {
                    let q = q_runs.iter().find(|q| q.seed == o.seed)?;
                    worst_window_gap(&o.history, &q.history, CURVE_WINDOW)
                })
                .reduce(f64::min)
                .map_or("-".to_string(), |g| format!("{g:.2}"))
        };
        let settled: Vec<Option<usize>> = runs
            .iter()
            .map(|o| settled_at(&o.history, CURVE_WINDOW, SETTLED_BELOW))
            .collect();
        let (m, h) = mean_ci(
            &settled
                .iter()
                .flatten()
                .map(|&e| e as f64)
                .collect::<Vec<_>>(),
        );
        let never = settled.iter().filter(|e| e.is_none()).count();
        let settle = if never == runs.len() {
            format!("- ({never})")
        } else {
            format!("{m:.0} ± {h:.0} ({never})")
        };
        let ties = |o: &Outcome| {
            if o.stats.decisions == 0 {
                0.0
            } else {
                o.stats.ties as f64 / o.stats.decisions as f64
            }
        };
        let tie_wins: [u64; 3] =
            std::array::from_fn(|k| runs.iter().map(|o| o.stats.tie_wins[k]).sum());
        let measure = if arm.agent == AgentKind::Q {
            "-".to_string()
        } else {
            arm.confidence.to_string()
        };
        let _ = write!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            arm.agent,
            measure,
            runs.len(),
            col(&|o| o.summary.mean_return),
            pct(&|o| 100.0 * o.summary.mean_return / o.summary.mean_optimal_return),
            col(&|o| o.summary.wrong_drops_per_episode),
            col(&|o| o.summary.mean_steps),
            pct(&|o| 100.0 * (o.summary.mean_steps / o.summary.mean_optimal - 1.0)),
            gap,
            settle,
        );
        if let Some(n) = blocks {
            let worst = runs
                .iter()
                .map(|o| worst_block_tail(&o.history, n, BLOCK_TAIL))
                .fold(0.0, f64::max);
            let _ = write!(out, " {worst:.3} |");
        }
        let _ = writeln!(
            out,
            " {} | {} | {} | {} | {} | {} / {} / {} |",
            col(&|o| o.summary.truncated as f64),
            col(&|o| o.summary.frac_pi),
            col(&|o| o.summary.frac_phi),
            col(&|o| o.summary.frac_q),
            col(&ties),
            tie_wins[0],
            tie_wins[1],
            tie_wins[2],
        );
    }
    out
}
