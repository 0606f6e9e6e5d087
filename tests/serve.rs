//! `sorter serve` on loopback: the real binary on a free port in a folder of its own,
//! visited by russh's client (screens read through a small terminal, `common/screen.rs`)
//! and, end to end, by the system's `ssh` inside tmux. Two visitors at once have rooms of
//! their own; an unknown key is refused; the caps on sessions and on sessions per address
//! hold; an idle session is closed; a window change redraws at the new size; a visitor
//! that stops reading holds up nobody else; commands, subsystems, a shell without a
//! terminal and forwarding are refused; SIGTERM says goodbye, autosaves and exits 0. As a
//! public host: few descriptors, the login grace, MaxStartups, the log's cut, sessions cut
//! off mid-frame autosaved, window changes coalesced, keys rate-limited, unattended
//! sessions slowed.
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

#[path = "common/bin.rs"]
mod common;
#[path = "common/rlimit.rs"]
mod rlimit;
#[path = "common/screen.rs"]
mod screen;
#[path = "common/ssh.rs"]
mod ssh;
#[path = "common/tmux.rs"]
mod tmux;

use russh::keys::PrivateKey;
use russh::{Channel, ChannelMsg, client};
use screen::Screen;
use ssh::{Trust, key, login};
use std::io::BufRead;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::time::{Duration, Instant};

/// A hang guard, not a speed test.
const LIMIT: Duration = Duration::from_secs(30);

/// The server, run from a fresh folder, killed on drop.
struct Server {
    child: Child,
    dir: PathBuf,
    addr: SocketAddr,
}

impl Server {
    /// `sorter serve --listen 127.0.0.1:0` allowing `keys`, with `extra` flags.
    fn start(name: &str, keys: &[&PrivateKey], extra: &[&str]) -> Server {
        let text: String = keys
            .iter()
            .map(|k| k.public_key().to_openssh().unwrap() + "\n")
            .collect();
        Server::start_in(common::dir(&format!("serve-{name}")), &text, extra)
    }

    /// The same with `--max-sessions` and `--max-per-address`, allowing `key`.
    fn capped(name: &str, key: &PrivateKey, sessions: u32, per_address: u32) -> Server {
        let (sessions, per_address) = (sessions.to_string(), per_address.to_string());
        let caps = [
            "--max-sessions",
            &sessions,
            "--max-per-address",
            &per_address,
        ];
        Server::start(name, &[key], &caps)
    }

    /// The same in `dir`, allowing the keys of the authorized-keys text `authorized`.
    fn start_in(dir: PathBuf, authorized: &str, extra: &[&str]) -> Server {
        Server::launch(dir, authorized, extra, None)
    }

    /// The same, with the limit on open files (soft and hard) set to `files` when given,
    /// as `ulimit -n` would.
    fn launch(dir: PathBuf, authorized: &str, extra: &[&str], files: Option<u64>) -> Server {
        std::fs::write(dir.join("authorized_keys"), authorized).unwrap();
        let mut command = common::command(&["serve", "--listen", "127.0.0.1:0"]);
        command
            .current_dir(&dir)
            .args(["--authorized-keys", "authorized_keys"])
            .args(extra);
        if let Some(n) = files {
            rlimit::limit_open_files(&mut command, n);
        }
        let mut child = command.spawn().expect("the binary runs");
        let mut line = String::new();
        std::io::BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let Some(addr) = line
            .split_whitespace()
            .find_map(|w| w.parse::<SocketAddr>().ok())
        else {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "no address in {line:?}; stderr: {}",
                common::text(&out.stderr)
            )
        };
        Server { child, dir, addr }
    }

    fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join("saves/serve/serve.log")).unwrap_or_default()
    }

    /// Waits until the log holds `line` (written when a connection closes, say); fails
    /// with the log after [`LIMIT`].
    fn logs(&self, line: &str) {
        let start = Instant::now();
        while !self.log().contains(line) {
            assert!(start.elapsed() < LIMIT, "no {line:?} in {}", self.log());
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The server is still running.
    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    /// Fails, showing the log, unless it holds each of `lines`.
    fn logged(&self, lines: &[&str]) {
        let log = self.log();
        for line in lines {
            assert!(log.contains(line), "no {line:?} in {log}");
        }
    }

    /// Logs in as `demo` with `key` from `from`, an address of the loopback range.
    async fn login_from(
        &self,
        from: &str,
        key: &PrivateKey,
    ) -> Result<client::Handle<Trust>, String> {
        login(
            self.addr,
            Some(from),
            "demo",
            key,
            client::Config::default(),
        )
        .await
    }

    /// Logs in as `user` with `key` from 127.0.0.1 with russh's default settings.
    async fn login(&self, user: &str, key: &PrivateKey) -> Result<client::Handle<Trust>, String> {
        login(self.addr, None, user, key, client::Config::default()).await
    }

    /// Sends SIGTERM and waits for the exit.
    fn terminate(&mut self) -> ExitStatus {
        let status = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            assert!(start.elapsed() < LIMIT, "still running after SIGTERM");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// What the server wrote on its stderr, once it has exited.
    fn stderr(&mut self) -> String {
        use std::io::Read;
        let mut text = String::new();
        if let Some(mut err) = self.child.stderr.take() {
            err.read_to_string(&mut text).unwrap();
        }
        text
    }

    /// Logs in as `demo` with `key` from `from` through a pipe the test can cut (the
    /// task it returns, aborted): the server then sees the client vanish mid-stream,
    /// as when a laptop lid closes.
    async fn login_cuttable(
        &self,
        from: &str,
        key: &PrivateKey,
    ) -> (client::Handle<Trust>, tokio::task::JoinHandle<()>) {
        let socket = tokio::net::TcpSocket::new_v4().unwrap();
        socket.bind(format!("{from}:0").parse().unwrap()).unwrap();
        let mut tcp = socket.connect(self.addr).await.unwrap();
        let (near, mut far) = tokio::io::duplex(1 << 16);
        let pipe = tokio::spawn(async move {
            let _ = tokio::io::copy_bidirectional(&mut far, &mut tcp).await;
        });
        let config = std::sync::Arc::new(client::Config::default());
        let mut handle = client::connect_stream(config, near, Trust).await.unwrap();
        let key = russh::keys::PrivateKeyWithHashAlg::new(std::sync::Arc::new(key.clone()), None);
        assert!(
            handle
                .authenticate_publickey("demo", key)
                .await
                .unwrap()
                .success()
        );
        (handle, pipe)
    }

    /// The visitors' folders of saves.
    fn folders(&self) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(self.dir.join("saves"))
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| n != "serve")
                    .collect()
            })
            .unwrap_or_default();
        names.sort();
        names
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A visitor with a terminal: the channel, the screen it shows, how it ended.
struct Visitor {
    _handle: client::Handle<Trust>,
    channel: Channel<client::Msg>,
    screen: Screen,
    /// Every byte received.
    raw: Vec<u8>,
    closed: bool,
    exit: Option<u32>,
    failures: usize,
}

impl Visitor {
    /// Logs in to `server` and opens a terminal of 100 x 30.
    async fn open(server: &Server, user: &str, key: &PrivateKey) -> Visitor {
        let handle = server.login(user, key).await.unwrap();
        Visitor::terminal(handle, 100, 30).await
    }

    /// The same, once the app shows the teaching screen.
    async fn teaching(server: &Server, user: &str, key: &PrivateKey) -> Visitor {
        let mut v = Visitor::open(server, user, key).await;
        v.until("the teaching screen", teaching).await;
        v
    }

    /// A session channel without a terminal, for the requests the server refuses.
    fn bare(handle: client::Handle<Trust>, channel: Channel<client::Msg>) -> Visitor {
        Visitor {
            _handle: handle,
            channel,
            screen: Screen::new(80, 24),
            raw: Vec::new(),
            closed: false,
            exit: None,
            failures: 0,
        }
    }

    /// A terminal of `columns` x `rows` on a new session channel, then the shell request
    /// (which starts the app).
    async fn terminal(handle: client::Handle<Trust>, columns: u32, rows: u32) -> Visitor {
        Visitor::terminal_of(handle, "xterm-256color", &[], columns, rows).await
    }

    /// The same with this TERM and these environment variables sent first.
    async fn terminal_of(
        handle: client::Handle<Trust>,
        term: &str,
        env: &[(&str, &str)],
        columns: u32,
        rows: u32,
    ) -> Visitor {
        let channel = handle.channel_open_session().await.unwrap();
        for (name, value) in env {
            channel.set_env(false, *name, *value).await.unwrap();
        }
        ssh::terminal(&channel, term, columns, rows).await.unwrap();
        Visitor {
            _handle: handle,
            channel,
            screen: Screen::new(columns as usize, rows as usize),
            raw: Vec::new(),
            closed: false,
            exit: None,
            failures: 0,
        }
    }

    /// Reads one message, waiting up to `wait`; false when none came.
    async fn pump(&mut self, wait: Duration) -> bool {
        match tokio::time::timeout(wait, self.channel.wait()).await {
            Err(_) => false,
            Ok(None) | Ok(Some(ChannelMsg::Close)) => {
                self.closed = true;
                true
            }
            Ok(Some(ChannelMsg::Data { data })) => {
                self.screen.feed(&data);
                self.raw.extend_from_slice(&data);
                true
            }
            Ok(Some(ChannelMsg::ExitStatus { exit_status })) => {
                self.exit = Some(exit_status);
                true
            }
            Ok(Some(ChannelMsg::Failure)) => {
                self.failures += 1;
                true
            }
            Ok(Some(_)) => true,
        }
    }

    /// Reads until `ok` holds; fails with the screen after [`LIMIT`].
    async fn until(&mut self, what: &str, ok: impl Fn(&Visitor) -> bool) {
        let start = Instant::now();
        while !ok(self) {
            assert!(
                !self.closed,
                "closed while waiting for {what}; the screen:\n{}",
                self.text()
            );
            let left = LIMIT.saturating_sub(start.elapsed());
            assert!(
                !left.is_zero(),
                "timed out waiting for {what}; the screen:\n{}",
                self.text()
            );
            self.pump(left).await;
        }
    }

    /// Reads until the server closes the channel, saying `why`.
    async fn refused(&mut self, why: &str) {
        self.until("the refusal", |v| v.closed).await;
        assert!(self.shows(why), "{}", self.text());
    }

    /// Reads until nothing came for `quiet`.
    async fn settle(&mut self, quiet: Duration) {
        while !self.closed && self.pump(quiet).await {}
    }

    async fn keys(&self, bytes: &[u8]) {
        self.channel.data(bytes).await.unwrap();
    }

    fn text(&self) -> String {
        self.screen.text()
    }

    fn shows(&self, needle: &str) -> bool {
        self.text().contains(needle)
    }

    /// The step count of the teaching panel (`Step 3, optimal 12`).
    fn step(&self) -> Option<u32> {
        let text = self.text();
        let at = text.find("Step ")? + 5;
        text[at..]
            .chars()
            .take_while(char::is_ascii_digit)
            .collect::<String>()
            .parse()
            .ok()
    }
}

/// The teaching screen, whole: the panel and the room's bottom row.
fn teaching(v: &Visitor) -> bool {
    v.shows("Training episode 1 of") && v.shows("Pointer: ") && v.shows("B3")
}

#[tokio::test]
async fn serve_two_visitors_have_rooms_of_their_own() {
    let (ka, kb) = (key(1), key(2));
    let mut server = Server::start("two", &[&ka, &kb], &[]);
    // the same user name, two keys: two folders, never one
    let mut a = Visitor::open(&server, "demo", &ka).await;
    let mut b = Visitor::open(&server, "demo", &kb).await;
    a.until("a's teaching screen", teaching).await;
    b.until("b's teaching screen", teaching).await;
    b.settle(Duration::from_millis(300)).await;
    let b_before = b.text();
    let b_bytes = b.screen.bytes;
    // a moves the pointer and points: a's room changes
    a.keys(b"\x1b[C").await;
    a.until("a's pointer on P2", |v| v.shows("Pointer: P2"))
        .await;
    a.keys(b"\r").await;
    a.until("a's first step", |v| v.step() == Some(1)).await;
    // b's screen never changed, and b was sent nothing at all
    b.settle(Duration::from_millis(500)).await;
    assert_eq!(b.text(), b_before, "a's keys changed b's screen");
    assert_eq!(b.screen.bytes, b_bytes, "b was sent a frame for a's keys");
    assert_eq!(b.step(), Some(0));
    assert!(b.shows("Pointer: P1"));
    // b's own keys change b's own room only
    b.keys(b"\x1b[B").await;
    b.until("b's pointer moved", |v| !v.shows("Pointer: P1"))
        .await;
    b.keys(b"\r").await;
    b.until("b's first step", |v| v.step() == Some(1)).await;
    a.settle(Duration::from_millis(300)).await;
    assert!(
        a.shows("Pointer: P2") && a.step() == Some(1),
        "{}",
        a.text()
    );
    // Ctrl-C quits at once and autosaves: two folders, one autosave each
    a.keys(b"\x03").await;
    a.until("a's goodbye", |v| v.closed).await;
    assert!(
        a.shows("goodbye; your session is autosaved in saves/demo-"),
        "{}",
        a.text()
    );
    assert_eq!(a.exit, Some(0));
    b.keys(b"\x03").await;
    b.until("b's goodbye", |v| v.closed).await;
    let folders = server.folders();
    assert_eq!(folders.len(), 2, "{folders:?}");
    for f in &folders {
        assert!(f.starts_with("demo-"), "{f}");
        assert!(
            server
                .dir
                .join("saves")
                .join(f)
                .join("autosave.toml")
                .is_file()
        );
    }
    // what the log says: who, from where, how long, why it ended
    let log = server.log();
    assert_eq!(log.matches("session start demo").count(), 2, "{log}");
    assert_eq!(log.matches(": quit").count(), 2, "{log}");
    assert!(log.contains("from 127.0.0.1:"), "{log}");
    assert!(server.terminate().success());
}

#[tokio::test]
async fn serve_refuses_an_unknown_key_after_a_delay() {
    let known = key(3);
    // a short grace, so that the connections left open by the client are closed soon
    let server = Server::start("unknown", &[&known], &["--login-grace", "3"]);
    let stranger = key(4);
    let start = Instant::now();
    let refused = server.login("demo", &stranger).await;
    assert!(refused.is_err(), "an unknown key got in");
    assert!(
        start.elapsed() >= Duration::from_millis(900),
        "refused at once: {:?}",
        start.elapsed()
    );
    server.logged(&["refused key SHA256:"]);
    // without --open a visitor without a key is refused too
    let mut handle = ssh::connect(server.addr, None, client::Config::default())
        .await
        .unwrap();
    let none = handle.authenticate_none("demo").await.unwrap();
    assert!(!none.success());
    // the known key still gets in
    assert!(server.login("demo", &known).await.is_ok());
    // an attempt without a key is logged as a refused key is, when it goes
    handle
        .disconnect(russh::Disconnect::ByApplication, "", "")
        .await
        .unwrap();
    server.logs("refused user demo without a key");
    // a name the client chose is cut to 64 characters and escaped
    let long = format!("{}\x1b[2J", "m".repeat(30_000));
    assert!(server.login(&long, &stranger).await.is_err());
    let cut = format!("for user {}... (29940 more characters)", "m".repeat(64));
    server.logs(&cut);
    assert!(!server.log().contains('\x1b'));
}

#[tokio::test]
async fn serve_caps_sessions_and_sessions_per_address() {
    let k = key(5);
    let server = Server::capped("caps", &k, 2, 1);
    let open = |from: &'static str| {
        let k = k.clone();
        async move {
            let h = login(
                server.addr,
                Some(from),
                "demo",
                &k,
                client::Config::default(),
            )
            .await
            .unwrap();
            Visitor::terminal(h, 80, 24).await
        }
    };
    let mut first = open("127.0.0.1").await;
    first.until("the first session", teaching).await;
    // a second session from the same address: one line, then closed
    let mut second = open("127.0.0.1").await;
    second.refused("1 session from your address already").await;
    assert_eq!(second.text().trim().lines().count(), 1, "{}", second.text());
    assert_eq!(second.exit, Some(1));
    // another address is let in, up to the cap on sessions
    let mut third = open("127.0.0.2").await;
    third
        .until("a session from another address", teaching)
        .await;
    let mut fourth = open("127.0.0.3").await;
    fourth.refused("all 2 sessions are taken").await;
    // a place freed is a place again
    first.keys(b"\x03").await;
    first.until("the first goodbye", |v| v.closed).await;
    let mut fifth = open("127.0.0.4").await;
    fifth.until("a session in the freed place", teaching).await;
    let log = server.log();
    assert_eq!(log.matches("refused: sorter serve:").count(), 2, "{log}");
}

#[tokio::test]
async fn serve_closes_an_idle_session() {
    let k = key(6);
    let server = Server::start("idle", &[&k], &["--idle-timeout", "2"]);
    let mut v = Visitor::teaching(&server, "idler", &k).await;
    let start = Instant::now();
    v.until("the idle goodbye", |v| v.closed).await;
    assert!(start.elapsed() >= Duration::from_millis(1500));
    assert!(v.shows("no key for 2 s"), "{}", v.text());
    server.logged(&[": idle"]);
}

#[tokio::test]
async fn serve_redraws_at_the_new_size_on_a_window_change() {
    let k = key(7);
    let server = Server::start("resize", &[&k], &[]);
    let mut v = Visitor::teaching(&server, "demo", &k).await;
    v.settle(Duration::from_millis(200)).await;
    let clears = v.screen.clears;
    v.screen.resize(60, 20);
    v.channel.window_change(60, 20, 0, 0).await.unwrap();
    v.until("the screen at 60x20", |v| {
        v.screen.clears > clears && v.text().lines().nth(19).is_some_and(|l| !l.is_empty())
    })
    .await;
    v.settle(Duration::from_millis(200)).await;
    assert_eq!(v.screen.outside, 0, "drawn outside 60x20:\n{}", v.text());
    assert!(v.shows(" 0/12 "), "{}", v.text());
    // and back up: the whole frame again
    v.screen.resize(120, 40);
    v.channel.window_change(120, 40, 0, 0).await.unwrap();
    v.until("the screen at 120x40", |v| {
        teaching(v) && v.text().lines().nth(39).is_some_and(|l| !l.is_empty())
    })
    .await;
    // an absurd size is drawn at the largest side taken (500), and the session and the
    // server live on
    v.channel.window_change(65535, 65535, 0, 0).await.unwrap();
    v.settle(Duration::from_millis(500)).await;
    let mut other = Visitor::open(&server, "demo2", &k).await;
    other.until("another visitor's screen", teaching).await;
    assert!(!v.closed, "{}", v.text());
    drop(server);
}

#[tokio::test]
async fn serve_a_visitor_who_stops_reading_holds_up_no_one() {
    let (ka, kb) = (key(8), key(9));
    let server = Server::start(
        "slow",
        &[&ka, &kb],
        &["--teacher", "oracle", "--train-episodes", "50"],
    );
    // a small window and a small buffer: a client that stops reading stops the server's
    // writes to it after a few frames
    let slow_config = client::Config {
        window_size: 4096,
        channel_buffer_size: 2,
        ..Default::default()
    };
    let h = login(server.addr, None, "slow", &ka, slow_config)
        .await
        .unwrap();
    let mut slow = Visitor::terminal(h, 100, 30).await;
    slow.until("the slow visitor's screen", |v| v.step().is_some())
        .await;
    slow.keys(b"++").await; // 16 steps a second: many frames
    // the slow visitor stops reading: nothing is read from its channel from here
    tokio::time::sleep(Duration::from_secs(2)).await;
    let mut quick = Visitor::open(&server, "quick", &kb).await;
    quick
        .until("the quick visitor's screen", |v| v.step().is_some())
        .await;
    let first = quick.step().unwrap();
    quick
        .until("the quick visitor's oracle going on", |v| {
            v.step().is_some_and(|s| s >= first + 3)
        })
        .await;
    // and its keys are answered at once
    quick.keys(b"?").await;
    quick
        .until("the help on the quick screen", |v| {
            v.shows("Help (? or Esc closes)")
        })
        .await;
    // the slow visitor reads again: a whole screen, drawn afresh after the dropped frames
    let clears = slow.screen.clears;
    slow.until("the slow visitor's full redraw", |v| {
        v.screen.clears > clears && v.shows(" sorter ") && v.shows("Room: classic")
    })
    .await;
    // frames were dropped for it, none for the other
    slow.keys(b"\x03").await;
    slow.until("the slow goodbye", |v| v.closed).await;
    quick.keys(b"\x03").await;
    quick.until("the quick goodbye", |v| v.closed).await;
    let log = server.log();
    let dropped = |user: &str| -> u64 {
        let line = log
            .lines()
            .find(|l| l.contains(&format!("session end {user} ")))
            .unwrap_or_else(|| panic!("no end of {user} in {log}"));
        let at = line.find("frames sent, ").unwrap() + "frames sent, ".len();
        line[at..].split(' ').next().unwrap().parse().unwrap()
    };
    assert!(dropped("slow") > 0, "{log}");
    assert_eq!(dropped("quick"), 0, "{log}");
}

#[tokio::test]
async fn serve_refuses_commands_subsystems_forwarding_and_a_shell_without_a_terminal() {
    let k = key(10);
    let server = Server::start("refuse", &[&k], &[]);
    let h = server.login("demo", &k).await.unwrap();
    // a command
    let exec = h.channel_open_session().await.unwrap();
    exec.exec(true, "cat /etc/passwd").await.unwrap();
    let mut v = Visitor::bare(h, exec);
    v.until("the command refused", |v| v.failures == 1).await;
    // a subsystem (sftp) on the same channel
    v.channel.request_subsystem(true, "sftp").await.unwrap();
    v.until("the subsystem refused", |v| v.failures == 2).await;
    assert!(!v.shows("root:"), "{}", v.text());
    // a shell without a terminal: one line, then closed
    v.channel.request_shell(true).await.unwrap();
    v.until("the shell refused", |v| v.closed).await;
    assert!(v.shows("connect with ssh -t"), "{}", v.text());
    // forwarding, both ways
    let h = server.login("demo", &k).await.unwrap();
    assert!(h.tcpip_forward("127.0.0.1", 0).await.is_err());
    assert!(
        h.channel_open_direct_tcpip("127.0.0.1", server.addr.port() as u32, "127.0.0.1", 5000)
            .await
            .is_err()
    );
    server.logged(&[
        "refused a command (cat /etc/passwd)",
        "refused the subsystem sftp",
    ]);
}

#[tokio::test]
async fn serve_sigterm_says_goodbye_autosaves_and_exits_0() {
    let k = key(11);
    let mut server = Server::start("sigterm", &[&k], &[]);
    let mut v = Visitor::teaching(&server, "demo", &k).await;
    v.keys(b"\r").await;
    v.until("a step", |v| v.step() == Some(1)).await;
    let status = tokio::task::spawn_blocking(move || {
        let status = server.terminate();
        (status, server)
    });
    v.until("the goodbye", |v| v.closed).await;
    let (status, server) = status.await.unwrap();
    assert!(status.success(), "{status}");
    assert!(v.shows("the server is stopping"), "{}", v.text());
    let folders = server.folders();
    assert_eq!(folders.len(), 1);
    let save = server
        .dir
        .join("saves")
        .join(&folders[0])
        .join("autosave.toml");
    let session = sorter::save::load(&save).unwrap();
    assert_eq!(session.steps_in_episode(), 1);
    server.logged(&["SIGTERM: ending every session", ": server stopping"]);
    // the log, a visitor's folder and their saves are the server owner's only
    use std::os::unix::fs::PermissionsExt;
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&server.dir.join("saves/serve/serve.log")), 0o600);
    assert_eq!(mode(save.parent().unwrap()), 0o700);
    assert_eq!(mode(&save), 0o600);
}

#[test]
fn serve_bad_flags_and_files_are_one_line_errors() {
    let dir = common::dir("serve-flags");
    let d = dir.to_str().unwrap();
    let key = format!("{d}/k");
    std::fs::write(dir.join("bad_keys"), "ssh-ed25519 not-base64 x\n").unwrap();
    let (missing, bad) = (format!("{d}/missing"), format!("{d}/bad_keys"));
    let cases: [(&[&str], &str); 10] = [
        (&["--host-key", &key], "--authorized-keys FILE"),
        (
            &["--host-key", &key, "--authorized-keys", &missing],
            "cannot read the authorized keys",
        ),
        (
            &["--host-key", &key, "--authorized-keys", &bad],
            "authorized keys",
        ),
        (&["--open", "--teacher", "noisy:0.1"], "human or oracle"),
        (
            &["--open", "--idle-timeout", "18446744073709551615"],
            "--idle-timeout must be at most 604800 seconds",
        ),
        (&["--open", "--login-grace", "0"], "at least 1 second"),
        (
            &["--open", "--max-startups", "20:30:10"],
            "1 <= START <= FULL",
        ),
        (&["--open", "--max-startups", "10:30"], "START:RATE:FULL"),
        (&["--open", "--log-max-bytes", "100"], "at least 4096 bytes"),
        (&["--open", "--unattended", "x"], "expected a whole number"),
    ];
    for (flags, error) in cases {
        let out = common::sorter_within(common::FAST, &[&["serve"], flags].concat());
        common::one_line_error(&out, error);
    }
    // the local app's shared screen names who may watch, like the server
    let tui: [(&[&str], &str); 2] = [
        (
            &["tui", "--share", "127.0.0.1:0"],
            "<--share-keys <FILE>|--share-open>",
        ),
        (&["tui", "--share-open"], "--share <ADDR:PORT>"),
    ];
    for (flags, error) in tui {
        let out = common::sorter_within(common::FAST, flags);
        assert!(!out.status.success());
        assert!(
            common::text(&out.stderr).contains(error),
            "{flags:?}: {out:?}"
        );
    }
    // without a terminal to share, nothing is bound and no host key is made
    let out = common::command(&["tui", "--share", "127.0.0.1:0", "--share-open"])
        .current_dir(&dir)
        .output()
        .unwrap();
    common::one_line_error(&out, "the app needs a terminal");
    assert!(!dir.join("saves").exists(), "nothing written");
}

/// A key pair of OpenSSH's `kind` without a passphrase: `file` and `file.pub`.
fn keygen(file: &Path, kind: &str, bits: &str) {
    let status = Command::new("ssh-keygen")
        .args(["-q", "-t", kind, "-b", bits, "-N", "", "-f"])
        .arg(file)
        .status()
        .expect("ssh-keygen runs");
    assert!(status.success(), "ssh-keygen -t {kind}");
}

/// End to end with the system's ssh in tmux: connect, teach one step, quit, connect
/// again and go on from the autosave, the server up all along.
#[test]
fn serve_e2e_ssh_teach_quit_and_resume() {
    if !tmux::available("tmux", "-V", "serve_e2e") || !tmux::available("ssh", "-V", "serve_e2e") {
        return;
    }
    let dir = common::dir("serve-e2e");
    keygen(&dir.join("id"), "ed25519", "256");
    let id = std::fs::read_to_string(dir.join("id.pub")).unwrap();
    let mut server = Server::start_in(dir.clone(), &id, &[]);
    let ssh = format!(
        "ssh -F /dev/null -p {} -i {} -o IdentitiesOnly=yes -o StrictHostKeyChecking=no -o UserKnownHostsFile=/dev/null -o LogLevel=ERROR demo@127.0.0.1; echo EXIT=$?; sleep 60",
        server.addr.port(),
        dir.join("id").display()
    );
    let limit = Duration::from_secs(30);
    {
        let t = tmux::Tmux::start(&ssh, 100, 30);
        t.wait_within("the teaching screen", limit, |s| {
            s.contains("Step 0, optimal") && s.contains("B3")
        });
        t.keys(&["Enter"]);
        t.wait_within("the first step", limit, |s| s.contains("Step 1, optimal"));
        t.keys(&["q"]);
        t.wait_within("the question", limit, |s| s.contains("y quit"));
        t.keys(&["y"]);
        let s = t.wait_within("the goodbye", limit, |s| s.contains("EXIT="));
        assert!(
            s.contains("goodbye; your session is autosaved in saves/demo-") && s.contains("EXIT=0"),
            "{s}"
        );
    }
    let t = tmux::Tmux::start(&ssh, 100, 30);
    let s = t.wait_within("the resumed session", limit, |s| {
        s.contains("Step 1, optimal") && s.contains("resumed")
    });
    assert!(s.contains("autosave.toml at episode 1, step 1"), "{s}");
    t.keys(&["C-c"]);
    t.wait_within("the second goodbye", limit, |s| s.contains("EXIT=0"));
    assert!(
        server.child.try_wait().unwrap().is_none(),
        "the server stopped with its visitors"
    );
}

/// The kinds of key OpenSSH makes: RSA and ECDSA keys listed get in through the
/// system's `ssh` (ed25519 ones are the other tests'), a key not listed does not.
#[test]
fn serve_rsa_and_ecdsa_keys_log_in_with_the_system_ssh() {
    if !tmux::available("ssh", "-V", "serve_key_kinds") {
        return;
    }
    let dir = common::dir("serve-key-kinds");
    for (kind, bits) in [("rsa", "2048"), ("ecdsa", "256"), ("ed25519", "256")] {
        keygen(&dir.join(kind), kind, bits);
    }
    let listed: String = ["rsa", "ecdsa"]
        .iter()
        .map(|k| std::fs::read_to_string(dir.join(format!("{k}.pub"))).unwrap())
        .collect();
    let server = Server::start_in(dir.clone(), &listed, &[]);
    let login = |kind: &str| {
        Command::new("ssh")
            .args([
                "-F",
                "/dev/null",
                "-p",
                &server.addr.port().to_string(),
                "-i",
            ])
            .arg(dir.join(kind))
            .args(["-o", "IdentitiesOnly=yes", "-o", "BatchMode=yes"])
            .args([
                "-o",
                "StrictHostKeyChecking=no",
                "-o",
                "UserKnownHostsFile=/dev/null",
            ])
            .args(["-o", "LogLevel=ERROR", "demo@127.0.0.1", "true"])
            .output()
            .expect("ssh runs")
    };
    for kind in ["rsa", "ecdsa"] {
        // logged in; the command itself is refused, as every command is
        let out = login(kind);
        assert!(
            common::text(&out.stderr).contains("exec request failed"),
            "{kind}: {}",
            common::text(&out.stderr)
        );
    }
    let out = login("ed25519");
    assert!(
        common::text(&out.stderr).contains("Permission denied"),
        "{}",
        common::text(&out.stderr)
    );
    let log = server.log();
    assert_eq!(log.matches("demo logged in with key").count(), 2, "{log}");
    assert_eq!(log.matches("refused a command (true)").count(), 2, "{log}");
    assert_eq!(log.matches("refused key").count(), 1, "{log}");
}

#[tokio::test]
async fn serve_open_lets_anyone_in_and_says_so() {
    let server = Server::start("open", &[&key(12)], &["--open"]);
    // any key
    let stranger = key(13);
    let h = server
        .login("guest", &stranger)
        .await
        .expect("--open lets any key in");
    let mut v = Visitor::terminal(h, 80, 24).await;
    v.until("the stranger's session", teaching).await;
    // no key at all: keyboard-interactive with no questions
    let mut h = ssh::connect(server.addr, None, client::Config::default())
        .await
        .unwrap();
    let answer = h
        .authenticate_keyboard_interactive_start("guest", None)
        .await
        .unwrap();
    assert!(
        matches!(answer, client::KeyboardInteractiveAuthResponse::Success),
        "{answer:?}"
    );
    let mut keyless = Visitor::terminal(h, 80, 24).await;
    keyless.until("the keyless session", teaching).await;
    keyless.keys(b"\r\x03").await;
    keyless.until("the keyless goodbye", |v| v.closed).await;
    // two folders of guests, never shared: the stranger's by key, the keyless one anew
    v.keys(b"\r\x03").await;
    v.until("the stranger's goodbye", |v| v.closed).await;
    let folders = server.folders();
    assert_eq!(folders.len(), 2, "{folders:?}");
    assert!(
        folders.iter().any(|f| f.starts_with("guest-anon")),
        "{folders:?}"
    );
    server.logged(&["warning: --open", "logged in without a key (--open)"]);
}

#[tokio::test]
async fn serve_colours_and_glyphs_follow_the_clients_terminal() {
    let k = key(14);
    let server = Server::start("colours", &[&k], &[]);
    let open = async |term: &str, env: &[(&str, &str)]| {
        let h = server.login("demo", &k).await.unwrap();
        let mut v = Visitor::terminal_of(h, term, env, 100, 30).await;
        v.until(term, |v| v.shows("Training episode 1 of") && v.shows("B3"))
            .await;
        v.settle(Duration::from_millis(200)).await;
        String::from_utf8_lossy(&v.raw).into_owned()
    };
    let dumb = open("dumb", &[]).await;
    assert!(
        !dumb.contains('┌') && dumb.contains("+-"),
        "box drawing on a dumb terminal"
    );
    assert_eq!(
        colours(&dumb),
        Vec::<String>::new(),
        "colours on a dumb terminal"
    );
    let ansi = open("xterm-16color", &[]).await;
    assert!(ansi.contains('┌'));
    let codes = colours(&ansi);
    assert!(!codes.is_empty(), "no colour on xterm-16color");
    assert!(
        codes
            .iter()
            .all(|c| !c.contains("38;") && !c.contains("48;")),
        "beyond 16 colours: {codes:?}"
    );
    let palette = colours(&open("xterm-256color", &[]).await);
    assert!(palette.iter().any(|c| c.contains("38;5;")), "{palette:?}");
    assert!(!palette.iter().any(|c| c.contains("38;2;")), "{palette:?}");
    let truecolour = colours(&open("xterm-256color", &[("COLORTERM", "truecolor")]).await);
    assert!(
        truecolour.iter().any(|c| c.contains("38;2;")),
        "{truecolour:?}"
    );
    let c_locale = open("xterm-256color", &[("LANG", "C")]).await;
    assert!(!c_locale.contains('┌'), "box drawing under LANG=C");
}

/// The parameters of the SGR sequences that set a colour (30-37, 90-97, 40-47, 100-107, 38;..
/// and 48;..; the resets 39 and 49 set none).
fn colours(text: &str) -> Vec<String> {
    let mut found = Vec::new();
    for part in text.split("\x1b[").skip(1) {
        let Some(end) = part.find(|c: char| ('@'..='~').contains(&c)) else {
            continue;
        };
        if !part[end..].starts_with('m') {
            continue;
        }
        let params = &part[..end];
        let colour = params
            .split(';')
            .next()
            .and_then(|p| p.parse::<u32>().ok())
            .is_some_and(|n| matches!(n, 30..=38 | 40..=48 | 90..=97 | 100..=107));
        if colour {
            found.push(params.to_string());
        }
    }
    found
}

#[tokio::test]
async fn serve_a_flood_of_typing_is_dropped_not_piled_up() {
    let k = key(15);
    let server = Server::start("flood", &[&k], &[]);
    let mut v = Visitor::teaching(&server, "flood", &k).await;
    // 4 MB of a key that means nothing, as fast as the link takes it
    let junk = vec![b'z'; 1 << 20];
    for _ in 0..4 {
        v.keys(&junk).await;
    }
    // the session still answers a key at once
    v.settle(Duration::from_millis(300)).await;
    v.keys(b"\x1b[C").await;
    v.until("the pointer moved", |v| v.shows("Pointer: P2"))
        .await;
    v.keys(b"\x03").await;
    v.until("the goodbye", |v| v.closed).await;
    assert!(v.shows("goodbye"), "{}", v.text());
    // keys past the rate were dropped, and the log counts them
    server.logs("session end");
    let dropped = counted(&server.log(), "keys dropped");
    assert!(dropped > 1000, "{dropped} keys dropped: {}", server.log());
}

/// The number before `what` in the log's last session end line (`... 12 keys dropped`).
fn counted(log: &str, what: &str) -> u64 {
    let line = log
        .lines()
        .rev()
        .find(|l| l.contains("session end"))
        .unwrap();
    let before = &line[..line.find(what).unwrap()];
    let number = before.split_whitespace().last().unwrap();
    number.trim_start_matches('(').parse().unwrap()
}

#[tokio::test]
async fn serve_coalesces_a_flood_of_window_changes() {
    let k = key(30);
    let server = Server::start("resizes", &[&k], &[]);
    let mut v = Visitor::teaching(&server, "demo", &k).await;
    let began = Instant::now();
    for n in 0..2000u32 {
        v.channel
            .window_change(60 + n % 40, 20 + n % 10, 0, 0)
            .await
            .unwrap();
    }
    let took = began.elapsed();
    v.settle(Duration::from_millis(300)).await;
    v.keys(b"\x03").await;
    v.until("the goodbye", |v| v.closed).await;
    server.logs("session end");
    let log = server.log();
    let frames = counted(&log, "frames sent") + counted(&log, "dropped;");
    // at most one redraw per frame interval while they come (they are sent in well under
    // a second and read by the server about as fast), not one each
    assert!(
        frames <= 100,
        "{frames} frames for 2000 changes sent in {took:?}: {log}"
    );
}

#[tokio::test]
async fn serve_an_address_uses_no_more_than_its_cpu_share() {
    let k = key(32);
    let cores = 0.1;
    let flags = ["--cpu-cores", "0.1", "--teacher", "oracle"];
    let server = Server::start("cpu-share", &[&k], &flags);
    let mut v = Visitor::open(&server, "demo", &k).await;
    v.until("the oracle's session", |v| v.shows("Room: classic"))
        .await;
    v.keys(b"+++++++++").await;
    v.until("the models", |v| v.shows("after training")).await;
    // a fast-forward started every 100 ms for 8 s: unthrottled, seconds of CPU
    let began = Instant::now();
    while began.elapsed() < Duration::from_secs(8) {
        v.keys(b"f").await;
        let pressed = Instant::now();
        while pressed.elapsed() < Duration::from_millis(100) {
            v.pump(Duration::from_millis(20)).await;
        }
    }
    v.keys(b"\x03").await;
    v.until("the goodbye", |v| v.closed).await;
    server.logs("session end");
    let log = server.log();
    let line = log
        .lines()
        .rev()
        .find(|l| l.contains("session end"))
        .unwrap();
    let seconds = |after: &str, before: &str| -> f64 {
        let from = line.find(after).unwrap() + after.len();
        let to = from + line[from..].find(before).unwrap();
        line[from..to].parse().unwrap()
    };
    let (length, cpu, held) = (
        seconds(" after ", " s:"),
        seconds("cpu ", " s,"),
        seconds("held back ", " s)"),
    );
    assert!(held > 0.0, "never held back: {line}");
    // the share, the burst, and the work of the session's start and of its last look
    let bound = cores * length + 0.25 + 0.5;
    assert!(
        cpu <= bound,
        "{cpu} s of CPU over {length} s at {cores} cores: {line}"
    );
}

/// The printable text of `bytes`, its escape sequences (`ESC [ ... letter`) left out.
fn strip_escapes(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(bytes);
    let mut out = String::new();
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        if c == '\x1b' {
            for d in chars.by_ref() {
                if d.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// Where the pointer's box starts on a screen (its double-lined top-left corner).
fn pointer_at(v: &Visitor) -> Option<(usize, usize)> {
    v.text()
        .lines()
        .enumerate()
        .find_map(|(row, line)| line.chars().position(|c| c == '╔').map(|col| (row, col)))
}

/// Where the room (left of the side panel) shows `name`.
fn room_cell(v: &Visitor, name: &str) -> Option<(usize, usize)> {
    screen::word_at(&v.text(), name, 46)
}

#[tokio::test]
async fn serve_watchers_follow_the_presenter_read_only_at_their_own_size() {
    let k = key(33);
    let server = Server::start("present", &[&k], &["--present"]);
    let handle = server.login("watch", &k).await.unwrap();
    let mut small = Visitor::terminal(handle, 60, 18).await;
    small
        .until("the waiting screen", |v| {
            v.shows("Waiting for the presenter")
        })
        .await;
    let mut ada = Visitor::teaching(&server, "ada", &k).await;
    small.until("the room", |v| v.shows("Room: classic")).await;
    let handle = server.login("watch", &k).await.unwrap();
    let mut wide = Visitor::terminal(handle, 120, 40).await;
    wide.until("the room", |v| v.shows("Room: classic")).await;
    ada.until("the count", |v| v.shows("2 watching")).await;
    // the presenter moves the pointer: both watchers see it move, each at their size
    let (was_small, was_wide) = (pointer_at(&small), pointer_at(&wide));
    assert!(
        was_small.is_some() && was_wide.is_some(),
        "{}",
        small.text()
    );
    // the presenter's terminal reports clicks (the watchers' does not), and a click on
    // P3's box moves the pointer there
    let asks_mouse = |v: &Visitor| v.raw.windows(8).any(|w| w == b"\x1b[?1000h");
    assert!(asks_mouse(&ada) && !asks_mouse(&small) && !asks_mouse(&wide));
    let p3 = room_cell(&ada, "P3").expect("P3 in the presenter's room");
    ada.keys(&screen::sgr_click(p3)).await;
    small
        .until("the pointer moved", |v| pointer_at(v) != was_small)
        .await;
    wide.until("the pointer moved", |v| pointer_at(v) != was_wide)
        .await;
    ada.until("the pointer on P3", |v| v.shows(">P3<")).await;
    // a second click on the pointed thing points at it: the robot goes to O3
    let step = ada.step();
    ada.keys(&screen::sgr_click(p3)).await;
    ada.until("the taught step", |v| {
        v.step() != step && v.shows("Goto(O3)")
    })
    .await;
    // a watcher's keys change nothing in the presenter's session
    ada.settle(Duration::from_millis(300)).await;
    let (before, step) = (pointer_at(&ada), ada.step());
    small.keys(b"\r\x1b[D a").await;
    small.until("the note", |v| v.shows("read-only")).await;
    ada.settle(Duration::from_millis(300)).await;
    assert_eq!((pointer_at(&ada), ada.step()), (before, step));
    // a watcher's window change redraws only theirs
    let seen = ada.raw.len();
    wide.channel.window_change(100, 30, 0, 0).await.unwrap();
    wide.screen.resize(100, 30);
    wide.until("the new size", |v| {
        v.text().lines().count() == 30 && v.shows("Room: classic")
    })
    .await;
    ada.settle(Duration::from_millis(300)).await;
    // at most the style reset and hidden cursor of a draw with no cell changed
    let text = strip_escapes(&ada.raw[seen..]);
    assert!(
        text.is_empty(),
        "the presenter's screen was sent again: {text:?}"
    );
    // the presenter leaves: the watchers wait; back, they follow again
    ada.keys(b"\x03").await;
    ada.until("the goodbye", |v| v.closed).await;
    small
        .until("the waiting screen", |v| {
            v.shows("Waiting for the presenter")
        })
        .await;
    let _ada = Visitor::teaching(&server, "ada", &k).await;
    small
        .until("the room again", |v| v.shows("Room: classic"))
        .await;
    small.keys(b"q").await;
    small.until("the goodbye", |v| v.closed).await;
    server.logs("watcher end watch");
}

#[tokio::test]
async fn serve_an_unattended_session_slows_to_the_default_speed() {
    let k = key(31);
    let flags = ["--unattended", "1", "--teacher", "oracle"];
    let server = Server::start("unattended", &[&k], &flags);
    let mut v = Visitor::open(&server, "demo", &k).await;
    v.until("the oracle's session", |v| v.shows("Room: classic"))
        .await;
    v.keys(b"+++").await;
    v.until("faster", |v| v.shows("speed 32 steps/s")).await;
    // no key for a second: back to the default, as if `-` was pressed three times
    v.until("the default speed", |v| v.shows("speed 4 steps/s"))
        .await;
}

#[tokio::test]
async fn serve_caps_connections_before_they_log_in() {
    let k = key(16);
    let server = Server::capped("connections", &k, 1, 1);
    let addr = server.addr;
    // a handle is itself a future (the connection's end): kept, not awaited
    #[allow(clippy::async_yields_async)]
    let idle = async move || ssh::connect(addr, Some("127.0.0.5"), client::Config::default()).await;
    // two connections logging in from one address (the default of
    // --max-startups-per-address) that never log in
    let mut held = vec![idle().await.unwrap(), idle().await.unwrap()];
    // the third from that address is closed at once, even with a good key
    let refused = server.login_from("127.0.0.5", &k).await;
    assert!(refused.is_err(), "a third connection logging in got in");
    // another address gets in
    assert!(server.login_from("127.0.0.6", &k).await.is_ok());
    // one of the two goes: the next login from that address gets in
    let gone = held.pop().unwrap();
    gone.disconnect(russh::Disconnect::ByApplication, "", "")
        .await
        .unwrap();
    drop(gone);
    let start = Instant::now();
    loop {
        match server.login_from("127.0.0.5", &k).await {
            Ok(_) => break,
            Err(e) => assert!(start.elapsed() < LIMIT, "still refused: {e}"),
        }
    }
    server.logged(&["refused at once: 2 connections logging in from this address"]);
}

/// Plain TCP connections from `from` that never say a word (not even the SSH version).
async fn silent(addr: SocketAddr, from: &str, n: usize) -> Vec<tokio::net::TcpStream> {
    let mut held = Vec::new();
    for _ in 0..n {
        let socket = tokio::net::TcpSocket::new_v4().unwrap();
        socket.bind(format!("{from}:0").parse().unwrap()).unwrap();
        if let Ok(stream) = socket.connect(addr).await {
            held.push(stream);
        }
    }
    held
}

#[tokio::test]
async fn serve_stays_up_when_connections_outnumber_its_descriptors() {
    let k = key(17);
    let text = k.public_key().to_openssh().unwrap() + "\n";
    let mut server = Server::launch(common::dir("serve-descriptors"), &text, &[], Some(64));
    server.logs("descriptors: 64 (hard limit 64); at most 32 connections at once");
    // 200 from one address: all but 2 are closed at once, holding nothing
    let flood = silent(server.addr, "127.0.0.7", 200).await;
    let mut v = Visitor::teaching(&server, "demo", &k).await;
    // 2 from each of 40 addresses: more than the descriptors allow, each over the budget
    // closed at once
    let mut crowd = Vec::new();
    for i in 0..40 {
        crowd.extend(silent(server.addr, &format!("127.0.1.{}", i + 1), 2).await);
    }
    assert!(server.alive(), "the server stopped: {}", server.log());
    v.keys(b"\x1b[C").await;
    v.until("the pointer moved", |v| v.shows("Pointer: P2"))
        .await;
    drop((flood, crowd));
    // and after them, a visitor gets in
    let start = Instant::now();
    let handle = loop {
        match server.login_from("127.0.0.8", &k).await {
            Ok(h) => break h,
            Err(e) => assert!(start.elapsed() < LIMIT, "still refused: {e}"),
        }
    };
    Visitor::terminal(handle, 80, 24)
        .await
        .until("a session after the flood", teaching)
        .await;
    assert!(server.alive());
    server.logged(&["connections open, the most allowed"]);
}

#[tokio::test]
async fn serve_drops_every_connection_without_a_terminal_at_the_login_grace() {
    let k = key(18);
    let server = Server::start("grace", &[&k], &["--login-grace", "2"]);
    let began = Instant::now();
    let mut quiet = silent(server.addr, "127.0.0.11", 1).await;
    // the key exchange done, never a login, a keepalive every 200 ms
    let talking = ssh::connect(server.addr, Some("127.0.0.12"), client::Config::default())
        .await
        .unwrap();
    // logged in with no terminal asked for (ssh -N), keepalives too
    let no_terminal = server.login_from("127.0.0.13", &k).await.unwrap();
    // a visitor in a session: the grace is not theirs
    let mut v = Visitor::teaching(&server, "demo", &k).await;
    let ended = async {
        let keep = async {
            loop {
                let _ = talking.send_keepalive(false).await;
                let _ = no_terminal.send_keepalive(false).await;
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
        };
        tokio::select! {
            _ = keep => {}
            _ = async {
                while !(talking.is_closed() && no_terminal.is_closed()) {
                    tokio::time::sleep(Duration::from_millis(20)).await;
                }
            } => {}
        }
    };
    tokio::time::timeout(Duration::from_secs(6), ended)
        .await
        .expect("a connection without a terminal outlived the grace");
    use tokio::io::AsyncReadExt;
    let mut buf = [0u8; 256];
    let quiet_end = tokio::time::timeout(Duration::from_secs(2), async {
        while matches!(quiet[0].read(&mut buf).await, Ok(n) if n > 0) {}
    });
    quiet_end
        .await
        .expect("a silent connection outlived the grace");
    let took = began.elapsed();
    assert!(
        took >= Duration::from_secs(2),
        "dropped before the grace: {took:?}"
    );
    // the visitor goes on
    v.keys(b"\x1b[C").await;
    v.until("the pointer moved", |v| v.shows("Pointer: P2"))
        .await;
    server.logs("127.0.0.13");
    let log = server.log();
    assert_eq!(
        log.matches("dropped at the login grace time").count(),
        3,
        "{log}"
    );
}

#[tokio::test]
async fn serve_drops_new_connections_at_random_past_max_startups() {
    let k = key(19);
    // from 1 connection logging in, every new one is dropped
    let server = Server::start("startups", &[&k], &["--max-startups", "1:100:1"]);
    let held = silent(server.addr, "127.0.0.14", 1).await;
    // the server has counted it once it answers a second (from another address)
    let start = Instant::now();
    loop {
        assert!(server.login_from("127.0.0.15", &k).await.is_err());
        if server.log().contains("random early drop at 100%") {
            break;
        }
        assert!(start.elapsed() < LIMIT, "{}", server.log());
    }
    drop(held);
    let start = Instant::now();
    while let Err(e) = server.login_from("127.0.0.15", &k).await {
        assert!(start.elapsed() < LIMIT, "still dropped: {e}");
    }
}

#[tokio::test]
async fn serve_sessions_cut_while_frames_flow_are_all_autosaved() {
    // nine visitors, each with a key (and so a folder) of their own
    let keys: Vec<PrivateKey> = (21..30).map(key).collect();
    let mut server = Server::start("cut", &keys.iter().collect::<Vec<_>>(), &[]);
    let mut visitors = Vec::new();
    for (i, k) in keys.iter().enumerate() {
        let (handle, pipe) = server
            .login_cuttable(&format!("127.0.2.{}", i + 1), k)
            .await;
        let mut v = Visitor::terminal(handle, 100, 30).await;
        v.until("the teaching screen", teaching).await;
        v.keys(b"\r").await;
        v.until("a step", |v| v.step() == Some(1)).await;
        visitors.push((v, pipe));
    }
    // every visitor floods redraws and is cut off in the middle of them
    for (v, pipe) in &visitors {
        for n in 0..100u32 {
            v.channel
                .window_change(60 + n % 40, 20, 0, 0)
                .await
                .unwrap();
        }
        pipe.abort();
    }
    let start = Instant::now();
    while server.log().matches("session end").count() < 9 {
        assert!(start.elapsed() < LIMIT, "{}", server.log());
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let log = server.log();
    assert_eq!(
        log.matches(": disconnected; autosaved in").count(),
        9,
        "{log}"
    );
    let folders = server.folders();
    assert_eq!(folders.len(), 9, "{folders:?}");
    for folder in folders {
        let save = server.dir.join("saves").join(folder).join("autosave.toml");
        assert_eq!(sorter::save::load(&save).unwrap().steps_in_episode(), 1);
    }
    drop(visitors);
    assert!(server.terminate().success());
    let stderr = server.stderr();
    assert!(!stderr.contains("cursor"), "{stderr}");
}

#[tokio::test]
async fn serve_no_mouse_leaves_the_visitors_terminal_selecting_text() {
    let k = key(34);
    let server = Server::start("no-mouse", &[&k], &["--no-mouse"]);
    let mut ada = Visitor::teaching(&server, "ada", &k).await;
    assert!(!ada.raw.windows(8).any(|w| w == b"\x1b[?1000h"));
    // a click sent anyway changes nothing: the app reads it as no key at all
    let p3 = room_cell(&ada, "P3").expect("P3 in the room");
    ada.keys(&screen::sgr_click(p3)).await;
    ada.keys(b"\x1b[C").await;
    ada.until("the arrow moved the pointer", |v| v.shows(">P2<"))
        .await;
}

#[tokio::test]
async fn serve_tui_share_shows_the_local_screen_to_watchers_read_only() {
    if !tmux::available("tmux", "-V", "serve_tui_share") {
        return;
    }
    let dir = common::dir("serve-share");
    let bin = env!("CARGO_BIN_EXE_sorter");
    let app = format!(
        "sh -c 'cd \"{}\" && exec \"{bin}\" tui --seed 3 --share 127.0.0.1:0 --share-open'",
        dir.display()
    );
    let t = tmux::Tmux::start(&app, 100, 30);
    let s = t.wait_for("the sharing message", |s| {
        s.contains("sharing this screen on")
    });
    let at = s.find("127.0.0.1:").unwrap() + "127.0.0.1:".len();
    let port: u16 = s[at..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect::<String>()
        .parse()
        .unwrap();
    let addr: std::net::SocketAddr = ([127, 0, 0, 1], port).into();
    let k = key(35);
    let handle = login(addr, None, "watch", &k, client::Config::default())
        .await
        .unwrap();
    let mut small = Visitor::terminal(handle, 60, 18).await;
    small.until("the room", |v| v.shows("Room: classic")).await;
    t.wait_for("the count", |s| s.contains("1 watching"));
    // the person at the keyboard moves the pointer: the watcher sees it move
    let was = pointer_at(&small);
    assert!(was.is_some(), "{}", small.text());
    t.keys(&["Right"]);
    t.wait_for("the pointer on P2", |s| s.contains(">P2<"));
    small
        .until("the pointer moved", |v| pointer_at(v) != was)
        .await;
    // the watcher's keys change nothing on the shared screen
    small.keys(b"\r\x1b[Da").await;
    small.until("the note", |v| v.shows("read-only")).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    let s = t.screen();
    assert!(s.contains(">P2<") && s.contains("Step 0,"), "{s}");
    // any other name is refused: the server shows one screen and opens no session
    let handle = login(addr, None, "ada", &k, client::Config::default())
        .await
        .unwrap();
    let mut ada = Visitor::terminal(handle, 80, 24).await;
    ada.refused("log in as watch").await;
    // the app quits: the watcher is told goodbye, the server is gone
    t.keys(&["C-c"]);
    small.until("the goodbye", |v| v.closed).await;
    let began = Instant::now();
    while tokio::net::TcpStream::connect(addr).await.is_ok() {
        assert!(began.elapsed() < LIMIT, "the server still listens");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn serve_the_robot_asks_its_visitor_with_the_servers_budget() {
    let k = key(36);
    let server = Server::start("ask", &[&k], &["--ask-budget", "1"]);
    let mut v = Visitor::teaching(&server, "ada", &k).await;
    // the oracle teaches the rest; faster, so that the episodes alone pass quickly
    v.keys(b"o+++++++").await;
    v.until("the screen after training", |v| v.shows("after training"))
        .await;
    // Enter finishes an episode at a time, until the robot stops at its question
    let mut asked = false;
    for _ in 0..60 {
        v.keys(b"\r").await;
        v.settle(Duration::from_millis(300)).await;
        if v.shows("asks:") {
            asked = true;
            break;
        }
    }
    assert!(asked, "no question in 60 episodes:\n{}", v.text());
    v.keys(b"y").await;
    v.until("the answer taken", |v| !v.shows("asks:")).await;
}
