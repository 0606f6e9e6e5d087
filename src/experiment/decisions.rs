//! The per-decision record of a run (`sorter run --decisions F`): for every post-training
//! decision, each competing model's distribution, confidence and proposal, and the winner.

use crate::agent::StepReport;
use std::fmt::Write;

pub const DECISIONS_HEADER: &str =
    "episode,step,model,confidence,proposal,distribution,winner,tie,chosen";

/// Rows of the decision CSV, appended step by step.
#[derive(Debug, Default)]
pub struct DecisionLog {
    text: String,
    step: u32,
}

impl DecisionLog {
    pub fn new() -> DecisionLog {
        DecisionLog {
            text: format!("{DECISIONS_HEADER}\n"),
            step: 0,
        }
    }

    /// Records one step of episode `episode`; a step without arbitration (training, or Q
    /// alone) adds no row but counts as a step.
    pub fn record(&mut self, episode: u32, report: &StepReport) {
        if let Some(view) = &report.decision {
            for m in &view.models {
                let distribution: Vec<String> = m
                    .distribution
                    .iter()
                    .map(|(a, p)| format!("{}={p:.4}", a.describe(&report.before)))
                    .collect();
                let _ = writeln!(
                    self.text,
                    "{episode},{},{},{:.6},{},{},{},{},{}",
                    self.step,
                    m.controller,
                    m.confidence,
                    m.proposal.describe(&report.before),
                    distribution.join(" "),
                    view.winner,
                    view.tie,
                    report.action.describe(&report.before),
                );
            }
        }
        self.step = if report.finished.is_some() {
            0
        } else {
            self.step + 1
        };
    }

    pub fn text(&self) -> &str {
        &self.text
    }
}
