//! The instructed agent through the library, one test binary (`cargo test --test agent`):
//! Algorithm 1 end to end through `Session` (agent_session), the instruction models on
//! held-out states (instruct_models), and the outcome tests of unlearning bad teaching
//! (unlearning).

mod agent_session;
mod instruct_models;
mod unlearning;
