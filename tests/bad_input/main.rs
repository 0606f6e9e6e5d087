//! Bad input, one test binary (`cargo test --test bad_input`): paths that are not regular
//! files (bad_files), flag values, outputs and files at the edges through the real binary
//! (robustness), the engine's cases under a 4 GB address space (memory), and the four
//! file parsers fuzzed (parsers_fuzz).
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

#[path = "../common/bin.rs"]
mod common;

mod bad_files;
mod memory;
mod parsers_fuzz;
mod robustness;
