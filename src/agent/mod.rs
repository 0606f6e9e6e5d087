//! The Instruction Framework: who decides each step, and the session that runs episodes
//! for both the terminal app and the headless runner.

mod session;

pub use session::{AgentKind, Controller, EpisodeRow, Phase, Session, SessionConfig, StepReport};
