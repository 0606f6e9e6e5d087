//! Running the real binary in tests: with a hang guard, in a fresh folder, checking that a
//! failure is one clear line. Included with `#[path]` by the tests that run the binary.
#![allow(dead_code)] // each test file uses some of these

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

pub fn sorter(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sorter"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("binary runs")
}

/// Runs the binary, killing it (and failing) if it has not finished within `limit`: for
/// input that must be refused at once although the run it asks for would take hours.
pub fn sorter_within(limit: Duration, args: &[&str]) -> Output {
    let mut child = command(args).spawn().expect("binary runs");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?} still running after {limit:?}: the bad input was not refused first");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The binary with `args`, reading nothing and with its output piped, to be spawned.
pub fn command(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_sorter"));
    command
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    command
}

/// A fresh folder for one test.
pub fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sorter-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `bytes` to the file `name` in the folder `d`; its path.
pub fn file_in(d: &Path, name: &str, bytes: impl AsRef<[u8]>) -> String {
    let p = d.join(name);
    std::fs::write(&p, bytes).unwrap();
    p.to_str().unwrap().to_string()
}

/// A path named `name` in a folder this test binary shares (created, never cleared: each
/// test names its own files).
pub fn file(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sorter-{}-files", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A failure: non-zero exit, one line `sorter: ...` on stderr containing `needle`, no panic.
pub fn one_line_error(out: &Output, needle: &str) {
    let err = text(&out.stderr);
    assert!(!out.status.success(), "succeeded: {}", text(&out.stdout));
    assert!(!err.contains("panicked"), "panicked: {err}");
    assert_eq!(err.lines().count(), 1, "not one line: {err}");
    assert!(
        err.starts_with("sorter: ") && err.contains(needle),
        "expected `{needle}` in: {err}"
    );
}

/// A hang guard, not a speed test: a refusal takes milliseconds, the refused runs hours.
pub const FAST: Duration = Duration::from_secs(20);
