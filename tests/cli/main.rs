//! The command line through the real binary, one test binary (`cargo test --test cli`):
//! `sorter run` (cli_run), `sorter experiment` (experiment_cli), saving and resuming
//! (saves).
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

#[path = "../common/bin.rs"]
mod common;

use sorter::tui;
#[path = "../common/train.rs"]
mod train;

mod cli_run;
mod experiment_cli;
mod saves;
