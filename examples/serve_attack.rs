//! `sorter serve` attacked as a public demo host is: the server in a child process (a
//! fresh folder, one authorized key), hostile clients and one visitor on loopback (each
//! bound to an address of 127.0.0.0/8, so that "from another address" is real). One
//! command per measurement of the guide's table (docs/src/serve.md):
//!
//! - `descriptors`: the server under a limit of 1024 open files, 1100 silent connections
//!   from one address; a visitor from another gets a first frame during and after;
//! - `grace`: 32 silent connections and 18 that finish the key exchange and send a
//!   keepalive every second without logging in, from 4 addresses; a visitor from a fifth
//!   gets in, and all 50 are gone by the login grace (30 s) + 5 s;
//! - `log SECS`: 8 loops of refused logins (wrong keys, no key, 30,000-character names)
//!   for SECS seconds; the log's size and the refusals it counts;
//! - `resize`: 20,000 window changes from one visitor, and 10 s of a key flood: the
//!   server's CPU time for each, beside a visitor who does nothing;
//! - `cut`: 9 visitors taught one step, each cut off while redraws flow: how many of the
//!   autosaves hold their step, and whether the server's stderr speaks of the cursor;
//! - `share SECS [CORES]`: 4 visitors from one address and 1 from another, each taught by
//!   the oracle and then starting a fast-forward every 100 ms, for SECS seconds; the CPU
//!   each address used, from the server's log, with the cores shared as the server sees
//!   them (or CORES of them: a number far above the machine's turns the sharing off);
//! - `memory SECS N [ROUNDS]`: N visitors (1 by default) hand the teaching to the oracle,
//!   run at the top speed and fast-forward again every 2 s (so that the session is never
//!   unattended, the worst case) for SECS seconds, then leave, ROUNDS times (1 by
//!   default): the server's RSS (anonymous and the program's files) and the bytes it
//!   holds by its allocator's count before, at the peak, at the end, 5 s and a minute
//!   after they left; the autosaves' sizes; the server's memory maps at those moments,
//!   kept in its folder.
//!
//! - `audience N`: a presenter's robot running alone at the default speed, then at 64
//!   steps/s, each time first alone and then with N watchers (from N addresses): the
//!   presenter's and the watchers' frame gaps (median, p95), a watcher's first frame, the
//!   server's CPU and RSS.
//!
//! The server allocates with mimalloc, as the `sorter` binary does, and counts what it
//! holds.
//!
//! `cargo run --release --example serve_attack -- WHAT`, WHAT one of
//! `descriptors|grace|log SECS|resize|cut|share SECS [CORES]|memory SECS N [ROUNDS]|audience N`.
// Test code: an unwrap that fails is a failed measurement, with its message.
#![allow(clippy::unwrap_used)]

#[path = "../tests/common/rlimit.rs"]
mod rlimit;
#[path = "../tests/common/ssh.rs"]
mod ssh;

use russh::{ChannelMsg, client};
use ssh::Trust;
use std::net::SocketAddr;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The server allocates as the `sorter` binary does (mimalloc, ending the process with one
/// line when it is refused memory), and counts the bytes it holds for `memory`.
#[global_allocator]
static ALLOCATOR: sorter::out_of_memory::Exiting<
    sorter::out_of_memory::Counting<mimalloc::MiMalloc>,
> = sorter::out_of_memory::Exiting(sorter::out_of_memory::Counting::new(mimalloc::MiMalloc));

const USAGE: &str =
    "descriptors|grace|log SECS|resize|cut|share SECS [CORES]|memory SECS N [ROUNDS]|audience N";

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--server") {
        return server(&args[2], &args[3], args.get(4).and_then(|c| c.parse().ok()));
    }
    let what = args.get(1).map(String::as_str).unwrap_or("");
    let secs: u64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(600);
    let files = (what == "descriptors").then_some(1024);
    let cores = args.get(3).cloned().filter(|_| what == "share");
    let mut server = Server::start(files, what, cores.as_deref());
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(async {
        match what {
            "descriptors" => descriptors(&server).await,
            "grace" => grace(&server).await,
            "log" => log(&server, Duration::from_secs(secs)).await,
            "resize" => resize(&server).await,
            "cut" => cut(&server).await,
            "share" => share(&server, Duration::from_secs(secs)).await,
            "audience" => audience(&server, secs as usize).await,
            "memory" => {
                let n = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(1);
                let rounds = args.get(4).and_then(|a| a.parse().ok()).unwrap_or(1);
                memory(&server, Duration::from_secs(secs), n, rounds).await
            }
            _ => eprintln!("usage: serve_attack {USAGE}"),
        }
    });
    println!("server still running: {}", server.alive());
    server.stop();
    if what == "cut" {
        let stderr = server.stderr();
        println!(
            "server stderr: {} bytes, {} lines about the cursor",
            stderr.len(),
            stderr.matches("cursor").count()
        );
    }
}

/// The server: `sorter serve` in `dir`, allowing the key of seed 1; its address on stdout.
fn server(dir: &str, what: &str, cores: Option<f64>) {
    std::env::set_current_dir(dir).unwrap();
    let key = ssh::key(1).public_key().to_openssh().unwrap();
    std::fs::write("authorized_keys", key + "\n").unwrap();
    let mut config = sorter::serve::ServeConfig::defaults();
    config.listen = "127.0.0.1:0".parse().unwrap();
    config.authorized_keys = Some("authorized_keys".into());
    config.limits.cpu_cores = cores;
    config.audience.present = what == "audience";
    let bound = sorter::serve::bind(config).unwrap();
    // what the allocator's callers hold, for `memory`: rewritten every 100 ms
    std::thread::spawn(|| {
        loop {
            let _ = std::fs::write(
                "live.tmp",
                format!("{} {}", ALLOCATOR.0.live(), committed()),
            );
            let _ = std::fs::rename("live.tmp", "live");
            std::thread::sleep(Duration::from_millis(100));
        }
    });
    println!("{}", bound.local_addr());
    bound.run().unwrap();
}

/// The bytes mimalloc has taken from the system and not given back (its commit).
fn committed() -> usize {
    unsafe extern "C" {
        fn mi_process_info(
            elapsed: *mut usize,
            user: *mut usize,
            system: *mut usize,
            rss: *mut usize,
            peak_rss: *mut usize,
            commit: *mut usize,
            peak_commit: *mut usize,
            faults: *mut usize,
        );
    }
    let mut v = [0usize; 8];
    let [a, b, c, d, e, f, g, h] = v.each_mut();
    // SAFETY: mi_process_info writes one number into each pointer given, all live here.
    unsafe { mi_process_info(a, b, c, d, e, f, g, h) };
    v[5]
}

/// The server's child process, its folder and address.
struct Server {
    child: Child,
    dir: std::path::PathBuf,
    addr: SocketAddr,
}

impl Server {
    /// Starts the server, with the limit on open files (soft and hard) at `files` when
    /// given (`ulimit -n`).
    /// The server for the measurement `what`; the cores the sessions share are the
    /// machine's, or `cores`.
    fn start(files: Option<u64>, what: &str, cores: Option<&str>) -> Server {
        let dir = std::env::temp_dir().join(format!("sorter-serve-attack-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut command = Command::new(std::env::current_exe().unwrap());
        command
            .args(["--server", dir.to_str().unwrap(), what])
            .args(cores)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        if let Some(n) = files {
            rlimit::limit_open_files(&mut command, n);
        }
        let mut child = command.spawn().unwrap();
        let mut line = String::new();
        std::io::BufRead::read_line(
            &mut std::io::BufReader::new(child.stdout.take().unwrap()),
            &mut line,
        )
        .unwrap();
        let addr = line.trim().parse().expect("the server's address");
        Server { child, dir, addr }
    }

    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join("saves/serve/serve.log")).unwrap_or_default()
    }

    /// The log and its rotated file's sizes in bytes.
    fn log_bytes(&self) -> (u64, u64) {
        let size = |name: &str| {
            std::fs::metadata(self.dir.join("saves/serve").join(name)).map_or(0, |m| m.len())
        };
        (size("serve.log"), size("serve.log.1"))
    }

    /// The server's CPU time so far (user and system, from /proc).
    fn cpu(&self) -> Duration {
        let stat = std::fs::read_to_string(format!("/proc/{}/stat", self.child.id())).unwrap();
        let fields: Vec<&str> = stat[stat.rfind(')').unwrap() + 2..].split(' ').collect();
        let ticks: u64 = fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap();
        Duration::from_millis(ticks * 10)
    }

    /// The server's resident memory now, in MiB (VmRSS, from /proc).
    fn rss(&self) -> f64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        let kb: f64 = status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
            .unwrap();
        kb / 1024.0
    }

    /// The bytes the server's code holds (allocated, not freed) in MiB, by its allocator's
    /// count.
    fn live(&self) -> (f64, f64) {
        std::thread::sleep(Duration::from_millis(150));
        let text = std::fs::read_to_string(self.dir.join("live")).unwrap_or_default();
        let mut n = text.split_whitespace().map(|t| {
            t.parse::<f64>()
                .map_or(f64::NAN, |b| b / f64::from(1 << 20))
        });
        (n.next().unwrap_or(f64::NAN), n.next().unwrap_or(f64::NAN))
    }

    /// The server's resident memory now in MiB, anonymous and file-backed (the code).
    fn rss_kinds(&self) -> (f64, f64) {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        let field = |name: &str| {
            status
                .lines()
                .find_map(|l| l.strip_prefix(name))
                .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
                .map_or(f64::NAN, |kb| kb / 1024.0)
        };
        (field("RssAnon:"), field("RssFile:"))
    }

    /// The server's memory map now (`/proc/PID/smaps`: each mapping's resident, anonymous
    /// and file-backed kilobytes) kept as `name` in its folder, for a diff between two
    /// moments.
    fn keep_smaps(&self, name: &str) {
        let smaps = std::fs::read(format!("/proc/{}/smaps", self.child.id())).unwrap();
        std::fs::write(self.dir.join(name), smaps).unwrap();
    }

    /// SIGTERM, and the wait for the exit.
    fn stop(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let _ = self.child.wait();
    }

    fn stderr(&mut self) -> String {
        use std::io::Read;
        let mut text = String::new();
        if let Some(mut err) = self.child.stderr.take() {
            let _ = err.read_to_string(&mut text);
        }
        text
    }
}

/// A TCP socket bound to `from` (an address of 127.0.0.0/8), connected to `addr`.
async fn tcp(addr: SocketAddr, from: &str) -> std::io::Result<tokio::net::TcpStream> {
    let socket = tokio::net::TcpSocket::new_v4()?;
    socket.bind(format!("{from}:0").parse().unwrap())?;
    socket.connect(addr).await
}

/// The visitor: logs in from `from` with the authorized key, asks for a terminal and
/// waits for the first frame; the channel and the time it took.
async fn visit(
    addr: SocketAddr,
    from: &str,
) -> Result<(client::Handle<Trust>, russh::Channel<client::Msg>, Duration), String> {
    let start = Instant::now();
    let handle = ssh::login(addr, Some(from), "demo", &ssh::key(1), Default::default()).await?;
    let channel = ssh::app(&handle).await?;
    Ok((handle, channel, start.elapsed()))
}

/// Reads a channel until `quiet` passes without a message, or it closes.
async fn drain(channel: &mut russh::Channel<client::Msg>, quiet: Duration) {
    while let Ok(Some(_)) = tokio::time::timeout(quiet, channel.wait()).await {}
}

fn first_frame(what: &str, visited: &Result<(impl Sized, impl Sized, Duration), String>) {
    match visited {
        Ok((_, _, took)) => println!("{what}: first frame after {:.1} ms", ms(*took)),
        Err(e) => println!("{what}: refused: {e}"),
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

async fn descriptors(server: &Server) {
    let began = Instant::now();
    let mut held = Vec::new();
    for _ in 0..1100 {
        if let Ok(s) = tcp(server.addr, "127.0.0.2").await {
            held.push(s);
        }
    }
    println!(
        "1100 silent connections from 127.0.0.2 made in {:.0} ms",
        ms(began.elapsed())
    );
    first_frame(
        "visitor from 127.0.0.1 during",
        &visit(server.addr, "127.0.0.1").await,
    );
    drop(held);
    tokio::time::sleep(Duration::from_millis(500)).await;
    first_frame(
        "visitor from 127.0.0.1 after",
        &visit(server.addr, "127.0.0.1").await,
    );
    let log = server.log();
    println!(
        "{}",
        log.lines()
            .find(|l| l.contains("descriptors:"))
            .unwrap_or("")
    );
}

async fn grace(server: &Server) {
    use tokio::io::AsyncReadExt;
    let began = Instant::now();
    // first the 18 that talk (the harder case: they send packets), then the 32 silent
    let mut talking = Vec::new();
    for n in 0..18 {
        let from = format!("127.0.4.{}", n % 4 + 1);
        if let Ok(h) = ssh::connect(server.addr, Some(&from), Default::default()).await {
            talking.push(h);
        }
    }
    let mut silent = Vec::new();
    for a in 1..=4 {
        for _ in 0..8 {
            let mut s = tcp(server.addr, &format!("127.0.4.{a}")).await.unwrap();
            silent.push(tokio::spawn(async move {
                let mut buf = [0u8; 512];
                while matches!(s.read(&mut buf).await, Ok(n) if n > 0) {}
                began.elapsed()
            }));
        }
    }
    println!(
        "18 that talk: {} past the key exchange (the rest closed at once); 32 silent opened",
        talking.len()
    );
    first_frame(
        "visitor from 127.0.0.5",
        &visit(server.addr, "127.0.0.5").await,
    );
    let mut talking_gone = Duration::ZERO;
    while !talking.is_empty() && began.elapsed() < Duration::from_secs(120) {
        for h in &talking {
            let _ = h.send_keepalive(false).await;
        }
        talking.retain(|h| !h.is_closed());
        talking_gone = began.elapsed();
        tokio::time::sleep(Duration::from_secs(1)).await;
    }
    let mut ends = Vec::new();
    for s in silent {
        ends.push(s.await.unwrap());
    }
    let at_once = ends.iter().filter(|d| **d < Duration::from_secs(1)).count();
    let last = ends.iter().max().copied().unwrap_or_default();
    println!(
        "silent: {at_once} closed at once, the last of the rest {:.1} s after the start; the talking ones gone by {:.1} s (keepalive every second)",
        last.as_secs_f64(),
        talking_gone.as_secs_f64()
    );
}

async fn log(server: &Server, length: Duration) {
    let began = Instant::now();
    let mut loops = Vec::new();
    for n in 0..8u8 {
        let addr = server.addr;
        loops.push(tokio::spawn(async move {
            let mut tries = 0u64;
            while began.elapsed() < length {
                let name = match tries % 3 {
                    0 => "x".repeat(30_000),
                    _ => format!("guest{tries}"),
                };
                let from = "127.0.0.9";
                if tries.is_multiple_of(2) {
                    let wrong = ssh::key(100 + n);
                    let _ = ssh::login(addr, Some(from), &name, &wrong, Default::default()).await;
                } else if let Ok(mut h) = ssh::connect(addr, Some(from), Default::default()).await {
                    let _ = h.authenticate_none(&name).await;
                }
                tries += 1;
            }
            tries
        }));
    }
    let mut tries = 0;
    for l in loops {
        tries += l.await.unwrap();
    }
    let (now, old) = server.log_bytes();
    let log = server.log();
    let counted: u64 = log
        .lines()
        .filter(|l| l.contains(" more "))
        .filter_map(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        .sum();
    println!(
        "{tries} refused logins in {:.0} s; log {now} bytes (+{old} rotated), {} lines, {counted} more counted in its collapsed lines",
        began.elapsed().as_secs_f64(),
        log.lines().count()
    );
}

async fn resize(server: &Server) {
    let (_h, mut idle, _) = visit(server.addr, "127.0.0.1").await.unwrap();
    let cpu = server.cpu();
    drain(&mut idle, Duration::from_secs(10)).await;
    let quiet = server.cpu() - cpu;
    println!(
        "a visitor doing nothing for 10 s: {:.0} ms of server CPU",
        ms(quiet)
    );
    let (_h2, mut v, _) = visit(server.addr, "127.0.0.2").await.unwrap();
    drain(&mut v, Duration::from_millis(300)).await;
    let cpu = server.cpu();
    for n in 0..20_000u32 {
        v.window_change(60 + n % 40, 20 + n % 10, 0, 0)
            .await
            .unwrap();
    }
    drain(&mut v, Duration::from_secs(2)).await;
    println!(
        "20,000 window changes: {:.0} ms of server CPU",
        ms(server.cpu() - cpu)
    );
    let cpu = server.cpu();
    let flooding = Instant::now();
    let junk = vec![b'z'; 4096];
    while flooding.elapsed() < Duration::from_secs(10) {
        v.data(&junk[..]).await.unwrap();
        while let Ok(Some(_)) = tokio::time::timeout(Duration::ZERO, v.wait()).await {}
    }
    let flood = server.cpu() - cpu;
    println!(
        "10 s of a key flood: {:.0} ms of server CPU, {:.1}% of a core beyond a visitor doing nothing",
        ms(flood),
        (flood.saturating_sub(quiet)).as_secs_f64() * 10.0
    );
}

async fn cut(server: &Server) {
    let mut cut = 0;
    for n in 1..=9 {
        let from = format!("127.0.5.{n}");
        let mut tcp = tcp(server.addr, &from).await.unwrap();
        let (near, mut far) = tokio::io::duplex(1 << 16);
        let pipe = tokio::spawn(async move {
            let _ = tokio::io::copy_bidirectional(&mut far, &mut tcp).await;
        });
        let config = Arc::new(client::Config::default());
        let mut handle = client::connect_stream(config, near, Trust).await.unwrap();
        let key = russh::keys::PrivateKeyWithHashAlg::new(Arc::new(ssh::key(1)), None);
        let user = format!("cut{n}");
        assert!(
            handle
                .authenticate_publickey(user, key)
                .await
                .unwrap()
                .success()
        );
        let mut channel = ssh::app(&handle).await.unwrap();
        drain(&mut channel, Duration::from_millis(500)).await;
        channel.data(&b"\r"[..]).await.unwrap();
        drain(&mut channel, Duration::from_millis(300)).await;
        for n in 0..100u32 {
            channel.window_change(60 + n % 40, 20, 0, 0).await.unwrap();
        }
        pipe.abort();
        cut += 1;
    }
    tokio::time::sleep(Duration::from_secs(2)).await;
    let mut stepped = 0;
    for entry in std::fs::read_dir(server.dir.join("saves")).unwrap() {
        let save = entry.unwrap().path().join("autosave.toml");
        if let Ok(s) = sorter::save::load(&save) {
            stepped += usize::from(s.steps_in_episode() == 1);
        }
    }
    let log = server.log();
    println!(
        "{cut} cut while frames flowed: {stepped} autosaves with their step, {} session ends logged as autosaved",
        log.matches("; autosaved in").count()
    );
}

async fn share(server: &Server, length: Duration) {
    let froms = [
        "127.0.0.1",
        "127.0.0.1",
        "127.0.0.1",
        "127.0.0.1",
        "127.0.0.2",
    ];
    // one at a time: an address has 2 places for connections that are logging in
    let mut visitors = Vec::new();
    for (n, from) in froms.into_iter().enumerate() {
        let user = format!("share{n}");
        let handle = ssh::login(
            server.addr,
            Some(from),
            &user,
            &ssh::key(1),
            Default::default(),
        )
        .await
        .unwrap();
        let mut channel = ssh::app(&handle).await.unwrap();
        visitors.push(tokio::spawn(async move {
            // the oracle teaches the rest at the fastest speed; then `f` goes on after each
            // taught episode, and fast-forwards once the models are learned
            channel.data(&b"o+++++++++"[..]).await.unwrap();
            let began = Instant::now();
            while began.elapsed() < length {
                channel.data(&b"f"[..]).await.unwrap();
                let quiet = drain(&mut channel, Duration::from_millis(100));
                let _ = tokio::time::timeout(Duration::from_millis(100), quiet).await;
            }
            channel.data(&b"\x03"[..]).await.unwrap();
            drain(&mut channel, Duration::from_secs(5)).await;
            drop(handle);
        }));
    }
    let cpu = server.cpu();
    let began = Instant::now();
    for v in visitors {
        v.await.unwrap();
    }
    let (spent, took) = (server.cpu() - cpu, began.elapsed());
    tokio::time::sleep(Duration::from_secs(1)).await;
    let log = server.log();
    for from in ["127.0.0.1", "127.0.0.2"] {
        let ends: Vec<&str> = log
            .lines()
            .filter(|l| l.contains("session end") && l.contains(&format!("from {from}:")))
            .collect();
        let field = |line: &str, after: &str, before: &str| -> f64 {
            let from = line.find(after).unwrap() + after.len();
            let to = from + line[from..].find(before).unwrap();
            line[from..to].parse().unwrap()
        };
        let cpu: f64 = ends.iter().map(|l| field(l, "cpu ", " s,")).sum();
        let held: f64 = ends.iter().map(|l| field(l, "held back ", " s)")).sum();
        let length = ends
            .iter()
            .map(|l| field(l, " after ", " s:"))
            .fold(0.0, f64::max);
        println!(
            "{from}: {} sessions, {cpu:.1} s of CPU in {length:.1} s ({:.2} cores), held back {held:.1} s in all",
            ends.len(),
            cpu / length.max(1e-9)
        );
    }
    println!(
        "the server: {:.1} s of CPU in {:.1} s ({:.2} cores)",
        spent.as_secs_f64(),
        took.as_secs_f64(),
        spent.as_secs_f64() / took.as_secs_f64()
    );
}

async fn memory(server: &Server, length: Duration, sessions: usize, rounds: usize) {
    let seen = |server: &Server| (server.rss(), server.rss_kinds(), server.live());
    let shown = |(rss, (anon, file), (live, commit)): (f64, (f64, f64), (f64, f64))| {
        format!(
            "{rss:.1} MiB ({anon:.1} anonymous, {file:.1} files; held {live:.1}, mimalloc's commit {commit:.1})"
        )
    };
    let before = seen(server);
    server.keep_smaps("smaps.before");
    println!("server RSS before: {}", shown(before));
    for round in 1..=rounds {
        let cpu = server.cpu();
        let peak = fast_sessions(server, length, sessions).await;
        let at_end = seen(server);
        let spent = server.cpu() - cpu;
        tokio::time::sleep(Duration::from_secs(5)).await;
        let after = seen(server);
        server.keep_smaps(&format!("smaps.round{round}"));
        tokio::time::sleep(Duration::from_secs(55)).await;
        let idle = seen(server);
        server.keep_smaps(&format!("smaps.round{round}.idle"));
        println!(
            "round {round}: {sessions} sessions fast for {:.0} s ({:.1} s of server CPU): {peak:.1} MiB at the peak, {} at the end, {} 5 s after they left ({:+.0}% of before), {} after an idle minute ({:+.0}%)",
            length.as_secs_f64(),
            spent.as_secs_f64(),
            shown(at_end),
            shown(after),
            100.0 * (after.0 - before.0) / before.0,
            shown(idle),
            100.0 * (idle.0 - before.0) / before.0,
        );
    }
    let mut sizes = Vec::new();
    let mut episodes = Vec::new();
    for entry in std::fs::read_dir(server.dir.join("saves")).unwrap() {
        let save = entry.unwrap().path().join("autosave.toml");
        if let Ok(m) = std::fs::metadata(&save) {
            sizes.push(m.len() as f64 / f64::from(1 << 20));
            if let Ok(s) = sorter::save::load(&save) {
                episodes.push(s.episode());
            }
        }
    }
    println!("autosaves {sizes:.2?} MiB at episodes {episodes:?}");
    println!(
        "memory maps (/proc/PID/smaps) before and 5 s and a minute after each round: {}/smaps.*",
        server.dir.display()
    );
}

/// `sessions` visitors who hand the teaching to the oracle, run at the top speed and
/// fast-forward again every 2 s for `length`, then leave: the server's peak RSS in MiB.
async fn fast_sessions(server: &Server, length: Duration, sessions: usize) -> f64 {
    let mut visitors = Vec::new();
    for n in 0..sessions {
        let from = format!("127.0.6.{}", n + 1);
        let (handle, channel, _) = visit(server.addr, &from).await.unwrap();
        channel.data(&b"o"[..]).await.unwrap();
        for _ in 0..9 {
            channel.data(&b"+"[..]).await.unwrap();
        }
        visitors.push((handle, channel));
    }
    let began = Instant::now();
    let mut peak = 0f64;
    let mut last = Instant::now();
    while began.elapsed() < length {
        for (_, channel) in &mut visitors {
            while let Ok(Some(_)) = tokio::time::timeout(Duration::ZERO, channel.wait()).await {}
            if last.elapsed() >= Duration::from_secs(2) {
                channel.data(&b"f"[..]).await.unwrap();
            }
        }
        if last.elapsed() >= Duration::from_secs(2) {
            last = Instant::now();
        }
        peak = peak.max(server.rss());
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    for (handle, channel) in visitors {
        let _ = channel.eof().await;
        drop(channel);
        let _ = handle
            .disconnect(russh::Disconnect::ByApplication, "", "en")
            .await;
    }
    peak
}

/// The gaps between a channel's frames over `length`.
async fn frame_gaps(channel: &mut russh::Channel<client::Msg>, length: Duration) -> Vec<Duration> {
    let began = Instant::now();
    let mut last: Option<Instant> = None;
    let mut gaps = Vec::new();
    while began.elapsed() < length {
        let left = length.saturating_sub(began.elapsed());
        match tokio::time::timeout(left, channel.wait()).await {
            Ok(Some(ChannelMsg::Data { .. })) => {
                let now = Instant::now();
                if let Some(l) = last {
                    gaps.push(now - l);
                }
                last = Some(now);
            }
            Ok(Some(_)) => {}
            Ok(None) | Err(_) => break,
        }
    }
    gaps
}

fn quantile(xs: &mut [Duration], q: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.sort();
    ms(xs[((xs.len() - 1) as f64 * q).round() as usize])
}

async fn audience(server: &Server, watchers: usize) {
    let handle = ssh::login(
        server.addr,
        Some("127.0.0.1"),
        "ada",
        &ssh::key(1),
        Default::default(),
    )
    .await
    .unwrap();
    let mut presenter = ssh::app(&handle).await.unwrap();
    // the oracle teaches at the top speed, the models are learned, then the robot runs
    // alone: at the default speed (4 steps/s), then at 64
    presenter.data(&b"o+++++++"[..]).await.unwrap();
    drain(&mut presenter, Duration::from_secs(8)).await;
    presenter.data(&b"-------r"[..]).await.unwrap();
    for (speed, keys) in [
        ("the default speed (4 steps/s)", &b""[..]),
        ("64 steps/s", &b"++++"[..]),
    ] {
        presenter.data(keys).await.unwrap();
        let alone = frame_gaps(&mut presenter, Duration::from_secs(10)).await;
        let (cpu, at) = (server.cpu(), Instant::now());
        let mut firsts = Vec::new();
        let mut seats = Vec::new();
        for n in 0..watchers {
            let from = format!("127.0.2.{}", n + 1);
            let began = Instant::now();
            let h = ssh::login(
                server.addr,
                Some(&from),
                "watch",
                &ssh::key(1),
                Default::default(),
            )
            .await
            .unwrap();
            let c = ssh::app(&h).await.unwrap();
            firsts.push(began.elapsed());
            seats.push((h, c));
        }
        let length = Duration::from_secs(20);
        let watching: Vec<_> = seats
            .into_iter()
            .map(|(h, mut c)| {
                tokio::spawn(async move {
                    let gaps = frame_gaps(&mut c, length).await;
                    drop(h);
                    gaps
                })
            })
            .collect();
        let mut with = frame_gaps(&mut presenter, length).await;
        let mut gaps = Vec::new();
        for w in watching {
            gaps.extend(w.await.unwrap());
        }
        let spent = (server.cpu() - cpu).as_secs_f64() / at.elapsed().as_secs_f64();
        let mut alone = alone;
        println!(
            "{speed}, {watchers} watchers: presenter's frame gap median {:.0} ms, p95 {:.0} ms \
             (alone {:.0} / {:.0}); watchers' frame gap median {:.0} ms, p95 {:.0} ms; \
             a watcher's first frame median {:.0} ms, worst {:.0} ms; server {:.2} cores, RSS {:.0} MiB",
            quantile(&mut with, 0.5),
            quantile(&mut with, 0.95),
            quantile(&mut alone, 0.5),
            quantile(&mut alone, 0.95),
            quantile(&mut gaps, 0.5),
            quantile(&mut gaps, 0.95),
            quantile(&mut firsts, 0.5),
            quantile(&mut firsts, 1.0),
            spent,
            server.rss(),
        );
        tokio::time::sleep(Duration::from_secs(2)).await;
    }
    drop(handle);
}
