//! Agents and confidence measures compared over seeds: `sorter experiment confidence`.

use super::run::{RunSummary, run, summarise};
use super::stats::mean_ci;
use crate::agent::{AgentKind, ConfidenceKind, DecisionStats, SessionConfig};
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
    pub csv: String,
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
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| MlnError::usage(format!("cannot start {jobs} worker threads: {e}")))?;
    pool.install(|| {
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
                    csv: super::csv_text(session.history()),
                })
            })
            .collect()
    })
}

/// The Markdown table of means with 95% intervals over seeds.
pub fn markdown(outcomes: &[Outcome], arms: &[Arm]) -> String {
    let mut out = String::from(
        "| agent | confidence | seeds | steps (last 100) | over optimal | wrong drops / episode | truncated / run | pi share | Phi share | Q share | ties / decision | ties went to pi / Phi / Q (all seeds) |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for arm in arms {
        let runs: Vec<&Outcome> = outcomes.iter().filter(|o| o.arm == *arm).collect();
        let col = |f: &dyn Fn(&Outcome) -> f64| {
            let (m, h) = mean_ci(&runs.iter().map(|o| f(o)).collect::<Vec<_>>());
            format!("{m:.3} ± {h:.3}")
        };
        let over = col(&|o| 100.0 * (o.summary.mean_steps / o.summary.mean_optimal - 1.0));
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
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {}% | {} | {} | {} | {} | {} | {} | {} / {} / {} |",
            arm.agent,
            measure,
            runs.len(),
            col(&|o| o.summary.mean_steps),
            over,
            col(&|o| o.summary.wrong_drops_per_episode),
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
