//! The Instruction Framework: confidence measures, arbitration, and the session that runs
//! Algorithm 1 for both the terminal app and the headless runner.

mod confidence;
mod session;

pub use confidence::{
    ConfidenceKind, Evidence, RETURNS_BETA, VETO_BELOW, VETO_GAP, VISITS_K, arbitrate,
    arbitrate_drawn, confidence, entropy_confidence, margin, temper, top_ties, top_two,
};
pub use session::{
    AgentKind, Controller, DecisionStats, DecisionView, EpisodeRow, ModelView, Phase, Refused,
    Session, SessionConfig, StepReport,
};
