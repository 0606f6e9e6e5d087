//! Instructions: gestures and their two readings, teachers, the datasets D_pi and D_Phi,
//! the translation of states into ground predicates, the instruction models, and why they
//! choose as they do.

mod dataset;
mod evidence;
mod explain;
mod instruction;
mod models;
mod projection;
mod teacher;

pub use dataset::{PhiExample, PiExample, TrainingData, Verdict};
pub use evidence::{
    STATE_DECLARATIONS, action_atom, indexed_evidence, state_atoms, state_database,
    state_vocabulary,
};
pub use explain::{Contrast, ContrastError, Reason};
pub use instruction::{Instruction, Spoken, phi_reading, pi_reading, point_at};
pub use models::{
    ColumnStore, LearnedMln, LearningJob, ModelOutputs, Models, PhiBinding, PiForm, PiModel,
    StateEvidence, learn_models, learn_models_from, normalise, structure_options,
};
pub use projection::phi_key;
pub use teacher::{Teacher, TeacherKind};
pub use teacher::{near_misses, oracle_action};
