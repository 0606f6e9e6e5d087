//! The Markov logic engine's tests, one binary (`cargo test --test mln`; one part:
//! `cargo test --test mln exact::`): known answers of exact inference, MC-SAT and the
//! smokers MLN, weight and structure learning, the sorter-shaped end-to-end rule, every
//! parse error's one line, property tests against a brute force, and `sorter mln` through
//! the library and the real binary.
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

#[path = "../common/bin.rs"]
mod common;
#[path = "../common/sorter_data.rs"]
mod sorter_data;

mod cli;
mod errors;
mod exact;
mod learn;
mod mcsat;
mod prop;
mod smokers;
mod sorter_rule;
mod structure;
