//! The per-decision record of a run (`sorter run --decisions F`): for every post-training
//! decision, the episode's return and wrong drops so far first, then the option chosen,
//! the winner, the options struck out, and each competing model's confidence, proposal
//! and distribution. With `--explain` a last column `why` holds each model's reasons
//! (`agent::Why::text`), always quoted (its atoms have commas), items separated by `; `.

use super::csv::{field, quoted};
use crate::agent::StepReport;
use std::fmt::Write;

pub const DECISIONS_HEADER: &str = "episode,step,return,wrong_drops,reward,chosen,winner,tie,vetoed,model,confidence,proposal,distribution";

/// Rows of the decision CSV, appended step by step.
#[derive(Debug, Default)]
pub struct DecisionLog {
    text: String,
    step: u32,
    /// The episode's return and wrong drops up to the step being recorded.
    ret: f64,
    wrong_drops: u32,
    /// Whether the rows carry the `question` and `answer` columns.
    questions: bool,
    /// Whether the rows carry the `why` column.
    why: bool,
}

impl DecisionLog {
    /// The log's header: the `question` and `answer` columns when the run may ask, the
    /// `why` column when it explains (the reports must then carry `StepReport::why`).
    pub fn new(questions: bool, why: bool) -> DecisionLog {
        let mut text = DECISIONS_HEADER.to_string();
        if questions {
            text.push_str(",question,answer");
        }
        if why {
            text.push_str(",why");
        }
        text.push('\n');
        DecisionLog {
            text,
            questions,
            why,
            ..DecisionLog::default()
        }
    }

    /// Records one step of episode `episode`; a step without arbitration (training, or Q
    /// alone) adds no row but counts as a step.
    pub fn record(&mut self, episode: u32, report: &StepReport) {
        let reward = report.outcome.reward;
        self.ret += reward;
        self.wrong_drops += u32::from(reward == crate::domain::REWARD_WRONG_DROP);
        if let Some(view) = &report.decision {
            let vetoed: Vec<String> = view
                .vetoed
                .iter()
                .map(|a| a.describe(&report.before))
                .collect();
            for m in &view.models {
                let distribution: Vec<String> = m
                    .distribution
                    .iter()
                    .map(|(a, p)| format!("{}={p:.4}", a.describe(&report.before)))
                    .collect();
                let _ = write!(
                    self.text,
                    "{episode},{},{},{},{},{},{},{},{},{},{:.6},{},{}",
                    self.step,
                    self.ret,
                    self.wrong_drops,
                    reward,
                    report.action.describe(&report.before),
                    view.winner,
                    view.tie,
                    vetoed.join(" "),
                    m.controller,
                    m.confidence,
                    m.proposal.describe(&report.before),
                    distribution.join(" "),
                );
                if self.questions {
                    let q: Vec<String> = report.questions.iter().map(|q| q.text()).collect();
                    let a: Vec<String> =
                        (report.questions.iter()).map(|q| q.answer_text()).collect();
                    let (q, a) = (q.join("; "), a.join("; "));
                    let _ = write!(self.text, ",{},{}", field(&q), field(&a));
                }
                if self.why {
                    let why = report.why.as_ref().map(|w| w.text(m.controller));
                    let _ = write!(self.text, ",{}", quoted(&why.unwrap_or_default()));
                }
                self.text.push('\n');
            }
        }
        if report.finished.is_some() {
            (self.step, self.ret, self.wrong_drops) = (0, 0.0, 0);
        } else {
            self.step += 1;
        }
    }

    pub fn text(&self) -> &str {
        &self.text
    }
}
