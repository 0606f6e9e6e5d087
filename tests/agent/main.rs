//! The instructed agent through the library, one test binary (`cargo test --test agent`):
//! Algorithm 1 end to end through `Session` (agent_session), the instruction models on
//! held-out states (instruct_models), the outcome tests of unlearning bad teaching
//! (unlearning), the robot that asks its teacher (asking), and models that state the
//! task's rules off the teacher's path (rules).
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

mod agent_session;
mod asking;
mod instruct_models;
mod rules;
mod unlearning;
