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

/// A failure: non-zero exit, one line `sorter: ...` on stderr containing `needle` (a refusal
/// of the parser, exit status 2: that line, then clap's usage line and the pointer to the
/// command's own help), no panic.
pub fn one_line_error(out: &Output, needle: &str) {
    let err = text(&out.stderr);
    assert!(!out.status.success(), "succeeded: {}", text(&out.stdout));
    assert!(!err.contains("panicked"), "panicked: {err}");
    if out.status.code() == Some(2) {
        // refused by the parser: clap's usage and the pointer to the help follow
        let lines: Vec<&str> = err.lines().collect();
        let usage = lines.get(1).and_then(|l| l.strip_prefix("Usage: "));
        let command: Vec<&str> = usage
            .unwrap_or_default()
            .split(' ')
            .take_while(|w| !w.starts_with(['-', '[', '<']))
            .collect();
        let pointer = format!("For more information, try '{} --help'.", command.join(" "));
        assert!(
            lines.len() == 3 && usage.is_some() && lines[2] == pointer,
            "not the error, the usage and the pointer: {err}"
        );
    } else {
        assert_eq!(err.lines().count(), 1, "not one line: {err}");
    }
    assert!(
        err.starts_with("sorter: ") && err.lines().next().unwrap_or_default().contains(needle),
        "expected `{needle}` in: {err}"
    );
}

/// A command line the parser refused (exit status 2): the error on the first line (with
/// `needle`), then the usage line of `command` (`sorter run`) and the pointer to its own
/// help, nothing else.
pub fn usage_error(out: &Output, needle: &str, command: &str) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "panicked: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 3, "not three lines: {err}");
    assert!(
        lines[0].starts_with("sorter: ") && lines[0].contains(needle),
        "expected `{needle}` in: {err}"
    );
    assert!(
        lines[1].starts_with(&format!("Usage: {command} ")),
        "the usage of {command}: {err}"
    );
    assert_eq!(
        lines[2],
        format!("For more information, try '{command} --help'."),
        "{err}"
    );
}

/// A hang guard, not a speed test: a refusal takes milliseconds, the refused runs hours.
pub const FAST: Duration = Duration::from_secs(20);
