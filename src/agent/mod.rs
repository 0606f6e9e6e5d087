//! The agent: confidence measures, arbitration, and the session that runs Algorithm 1 for
//! both the terminal app and the headless runner, with its saved form, its episodes'
//! traces and the explanations of its decisions.

mod confidence;
mod explain;
mod kinds;
mod session;

pub use confidence::{
    ConfidenceKind, Evidence, Measure, RETURNS_BETA, Situation, TieRule, VETO_BELOW, VETO_GAP,
    VISITS_K, arbitrate, arbitrate_drawn, entropy_confidence, margin, temper, top_ties, top_two,
};
pub use explain::{Arbitration, ModelWhy, QValue, Why, explain_decision, q_in_play};
pub use kinds::{AgentKind, Controller, Phase};
pub use session::{
    ASK_BELOW, DecisionStats, DecisionView, EpisodeRow, EpisodeTrace, ModelView, Question, Refused,
    ReplayStep, Session, SessionConfig, StepReport, TraceStep, room_text,
};
pub use session::{
    Bulk, BulkList, DEFAULT_MAX_MEMORY, DEFAULT_MAX_Q_MEMORY, FORMAT_VERSION, HISTORY_ROW_BYTES,
    Invalid, Lines, NotKept, SessionFile,
};
