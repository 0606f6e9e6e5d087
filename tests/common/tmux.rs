//! A program in a tmux session of its own (a private server socket, killed on drop), with
//! keys sent and the screen read as text, for end-to-end tests.
#![allow(dead_code)] // each test file uses some of these

use std::process::Command;
use std::time::{Duration, Instant};

/// How long a screen is waited for, unless a test says otherwise.
pub const TIMEOUT: Duration = Duration::from_secs(30);

pub struct Tmux {
    socket: String,
}

/// Whether `program version_flag` runs here (it exits 0, or at least answers on stderr, as
/// `ssh -V` does); without it a test says so and passes, but under CI (CI=true, where
/// `.ci/run` installs what the tests need) a missing one is a failure.
pub fn available(program: &str, version_flag: &str, test: &str) -> bool {
    let found = Command::new(program)
        .arg(version_flag)
        .output()
        .is_ok_and(|o| o.status.success() || !o.stderr.is_empty());
    if !found {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but {program} is missing: `.ci/run` installs it"
        );
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "{test} skipped: it needs {program}, which is not installed (`.ci/run` installs it)"
        );
    }
    found
}

impl Tmux {
    /// Runs `command` (through the shell) in a `width`x`height` window.
    pub fn start(command: &str, width: u16, height: u16) -> Tmux {
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let t = Tmux {
            socket: format!("sorter-tmux-{}-{n}", std::process::id()),
        };
        let status = Command::new("tmux")
            .args([
                "-u",
                "-L",
                &t.socket,
                "-f",
                "/dev/null",
                "new-session",
                "-d",
            ])
            .args([
                "-s",
                "main",
                "-x",
                &width.to_string(),
                "-y",
                &height.to_string(),
            ])
            .arg(command)
            .env("LANG", "C.UTF-8")
            .env_remove("NO_COLOR")
            .env_remove("TMUX")
            .status()
            .unwrap_or_else(|e| {
                panic!("the end-to-end tests need tmux (`.ci/run` installs it): cannot run it: {e}")
            });
        assert!(status.success(), "tmux new-session failed: {status}");
        t
    }

    pub fn tmux(&self, args: &[&str]) -> String {
        let out = Command::new("tmux")
            .args(["-u", "-L", &self.socket])
            .args(args)
            .output()
            .expect("tmux runs");
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    pub fn keys(&self, keys: &[&str]) {
        let mut args = vec!["send-keys", "-t", "main"];
        args.extend_from_slice(keys);
        self.tmux(&args);
    }

    pub fn screen(&self) -> String {
        self.tmux(&["capture-pane", "-p", "-t", "main"])
    }

    /// The session's name, for `tmux -t`.
    pub fn name(&self) -> &'static str {
        "main"
    }

    /// Polls the screen until `ok` holds, doing `between` with each screen that does not;
    /// fails with the last screen after `limit`.
    pub fn poll(
        &self,
        what: &str,
        limit: Duration,
        ok: impl Fn(&str) -> bool,
        mut between: impl FnMut(&str),
    ) -> String {
        let start = Instant::now();
        loop {
            let s = self.screen();
            if ok(&s) {
                return s;
            }
            if start.elapsed() > limit {
                panic!("timed out waiting for {what}; the screen:\n{s}");
            }
            between(&s);
        }
    }

    /// Polls the screen until `ok` holds; fails with the last screen after `limit`.
    pub fn wait_within(&self, what: &str, limit: Duration, ok: impl Fn(&str) -> bool) -> String {
        self.poll(what, limit, ok, |_| {
            std::thread::sleep(Duration::from_millis(40))
        })
    }

    /// `wait_within` the usual `TIMEOUT`.
    pub fn wait_for(&self, what: &str, ok: impl Fn(&str) -> bool) -> String {
        self.wait_within(what, TIMEOUT, ok)
    }

    /// Presses `key` until `ok` holds, waiting up to a second for each press to show. For
    /// a state a few decisions away (an episode's end is held until a key, so the step
    /// count alone cannot be waited on).
    pub fn press_until(&self, key: &str, what: &str, ok: impl Fn(&str) -> bool) -> String {
        self.poll(what, TIMEOUT, ok, |before| {
            self.keys(&[key]);
            let pressed = Instant::now();
            while self.screen() == before && pressed.elapsed() < Duration::from_secs(1) {
                std::thread::sleep(Duration::from_millis(40));
            }
        })
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        self.tmux(&["kill-server"]);
    }
}
