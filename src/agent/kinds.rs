//! The kinds a session is made of: which agent (which models compete), who chose an
//! option, and the phase of an episode.

use std::fmt;

/// Which agent of the paper's section 6 this is: which models compete for control.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AgentKind {
    /// Plain SMDP Q-learning.
    Q,
    /// Pi+Q (the paper's A).
    Pi,
    /// Phi+Q (the paper's B).
    Phi,
    /// Pi+Phi+Q: the Instruction Framework.
    If,
}

impl AgentKind {
    /// The competing models, in the order that breaks ties.
    pub fn controllers(self) -> &'static [Controller] {
        match self {
            AgentKind::Q => &[Controller::Q],
            AgentKind::Pi => &[Controller::Pi, Controller::Q],
            AgentKind::Phi => &[Controller::Phi, Controller::Q],
            AgentKind::If => &[Controller::Pi, Controller::Phi, Controller::Q],
        }
    }
}

crate::named!(AgentKind, "an agent");

/// Who chose an option.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Controller {
    Teacher,
    Pi,
    Phi,
    Q,
}

impl fmt::Display for Controller {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Controller::Teacher => "teacher",
            Controller::Pi => "pi",
            Controller::Phi => "Phi",
            Controller::Q => "Q",
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    Train,
    Test,
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Phase::Train => "train",
            Phase::Test => "test",
        })
    }
}
