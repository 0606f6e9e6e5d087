//! Markov logic engine in Alchemy's file syntax. Knows nothing of sorting.
//!
//! Layers, top to bottom: `syntax` (parse `.mln` and `.db`), `model` (the MLN as
//! data), `dense` (a database indexed against an MLN), `compile` (formulas against the
//! declarations), `ground` (grounding with evidence simplification), `network` (the
//! ground network of one database and its marginals), then the algorithms: `exact`, `compiled`
//! (the fast per-decision query), `explain` (its log-odds as
//! clause contributions), `mcsat`, `maxwalksat`, `learn_weights`, `learn_struct`,
//! and `cli`. Nothing here prints.
#![allow(clippy::needless_range_loop)] // dense index arithmetic reads clearer with indices

mod budget;
pub mod cli;
mod compile;
mod compiled;
mod database;
mod dense;
mod error;
mod exact;
mod explain;
mod ground;
mod lbfgs;
mod learn_struct;
mod learn_weights;
mod maxwalksat;
mod mcsat;
mod memory;
mod model;
mod network;
mod syntax;

pub use budget::{Budget, Progress};
pub use compiled::CompiledQuery;
pub use database::{Database, MAX_DATABASE_BYTES};
pub use dense::{IndexedEvidence, Vocabulary, VocabularyMap};
pub use error::MlnError;
pub use exact::infer_exact;
pub use explain::{Contribution, ExplainError, Explanation};
pub use learn_struct::{
    ColumnCache, StructureOptions, learn_structure, learn_structure_cached, learn_structure_within,
};
pub use learn_weights::{WeightMethod, WeightOptions, learn_weights, learn_weights_within};
pub use maxwalksat::{MaxWalkSatOptions, map_maxwalksat};
pub use mcsat::{McSatOptions, mcsat, mcsat_within};
pub use model::{
    Formula, GroundAtom, Mln, PredDecl, Term, TypeDecl, WeightedFormula, format_results,
};
