//! How many `sorter serve` sessions this machine holds: the server in a child process
//! (`--open`, the oracle teaching, a fresh folder), visited by russh clients on loopback.
//!
//! - connect to first frame: a visitor connects, logs in, asks for a terminal and waits
//!   for the first frame (median and worst of 10, on an idle server);
//! - sessions at once: visitors are added, each with the oracle at full speed (512 steps
//!   a second, `+` pressed 9 times), and the frame time each visitor sees (the time
//!   between frames, 33 ms at the app's 30 frames a second) is measured over a few
//!   seconds; the ramp stops once it passes 50 ms;
//! - memory per session: the server's resident memory (VmRSS) over the sessions held.
//!
//! `cargo run --release --example serve_load [MAX_SESSIONS [PLUS]]`: PLUS is how many
//! times each visitor presses `+` (9, the default, is the top speed; 0 leaves the app's
//! default of 4 steps a second).
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

#[path = "../tests/common/ssh.rs"]
mod ssh;

use russh::{ChannelMsg, client};
use ssh::Trust;
use std::net::SocketAddr;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

const WARM_UP: Duration = Duration::from_secs(2);
const WINDOW: Duration = Duration::from_secs(4);
const LIMIT_MS: f64 = 50.0;
/// The app's frames a second at most while animating.
const MAX_FPS: f64 = 30.0;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--server") {
        return server(&args[2]);
    }
    let max: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(40);
    // `+` presses: 9 is the top speed (512 steps a second), 0 the default (4)
    let faster: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(9);
    let dir = std::env::temp_dir().join(format!("sorter-serve-load-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args(["--server", dir.to_str().unwrap()])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(child.stdout.take().unwrap()),
        &mut line,
    )
    .unwrap();
    let addr: SocketAddr = line.trim().parse().expect("the server's address");
    let pid = child.id();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    runtime.block_on(load(addr, pid, max, faster));
    let _ = child.kill();
    let _ = child.wait();
    let _ = std::fs::remove_dir_all(&dir);
}

/// The server: `sorter serve --open --teacher oracle` in `dir`, its address on stdout.
fn server(dir: &str) {
    std::env::set_current_dir(dir).unwrap();
    let mut config = sorter::serve::ServeConfig::defaults();
    config.listen = "127.0.0.1:0".parse().unwrap();
    config.open = true;
    config.max_sessions = 1000;
    config.max_per_address = 1000;
    config.app.teacher = sorter::instruct::TeacherKind::Oracle;
    config.app.train_episodes = 100_000;
    let bound = sorter::serve::bind(config).unwrap();
    println!("{}", bound.local_addr());
    bound.run().unwrap();
}

/// A visitor whose frames are counted while `counting` is on.
struct Visitor {
    frames: Arc<AtomicU64>,
    _handle: client::Handle<Trust>,
}

/// Connects and logs in, asks for a 100x30 terminal; returns the channel and the time to
/// the first frame.
async fn visit(
    addr: SocketAddr,
    n: u64,
) -> (client::Handle<Trust>, russh::Channel<client::Msg>, Duration) {
    let start = Instant::now();
    let key = ssh::key((n % 251) as u8 + 1);
    // as OpenSSH does for a terminal: no Nagle delay on the keys
    let config = client::Config {
        nodelay: true,
        ..Default::default()
    };
    let handle = ssh::login(addr, None, &format!("load{n}"), &key, config)
        .await
        .unwrap();
    let channel = ssh::app(&handle).await.unwrap();
    (handle, channel, start.elapsed())
}

/// The CPU time the process used so far, in seconds (utime + stime from /proc).
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // fields after the name: state is 0, utime 11, stime 12; 100 ticks a second
    (ticks(11) + ticks(12)) / 100.0
}

fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

async fn load(addr: SocketAddr, pid: u32, max: usize, faster: usize) {
    let speed = [1, 2, 4, 8, 16, 32, 64, 128, 256, 512][(2 + faster).min(9)];
    // a frame per tick: at most 30 a second, one a step below that
    let expected = 1e3 / (speed as f64).min(MAX_FPS);
    let limit = LIMIT_MS.max(expected * 1.2);
    println!(
        "the oracle teaching at {speed} steps a second in every session: a frame every {expected:.1} ms when nothing is late; the ramp stops past {limit:.0} ms"
    );
    first_frames(addr).await;
    let base = rss_kib(pid);
    println!(
        "server memory with no session: {:.1} MiB",
        base as f64 / 1024.0
    );
    println!(
        "sessions | frame time mean (ms) | slowest session (ms) | server CPU (%) | server RSS (MiB) | per session (MiB) | connect to first frame (ms)"
    );
    let counting = Arc::new(AtomicBool::new(false));
    let mut visitors: Vec<Visitor> = Vec::new();
    let steps = [1usize, 2, 4, 6, 8, 10, 12, 16, 20, 24, 32, 40, 48, 64];
    for &target in steps.iter().filter(|&&s| s <= max) {
        let mut connect = Duration::ZERO;
        while visitors.len() < target {
            let n = visitors.len() as u64 + 1;
            let (visitor, t) = Visitor::teaching_at_speed(addr, n, faster, &counting).await;
            connect = connect.max(t);
            visitors.push(visitor);
        }
        let (mean, worst, cpu) = frame_times(&visitors, &counting, pid).await;
        let rss = rss_kib(pid);
        println!(
            "{target:8} | {mean:20.1} | {worst:20.1} | {cpu:14.0} | {:16.1} | {:17.2} | {:.1}",
            rss as f64 / 1024.0,
            (rss.saturating_sub(base)) as f64 / 1024.0 / target as f64,
            connect.as_secs_f64() * 1e3
        );
        if mean > limit {
            println!("the frame time passed {limit:.0} ms at {target} sessions");
            return;
        }
    }
    println!("the frame time stayed under {limit:.0} ms up to {max} sessions");
}

/// Connect to first frame, on an idle server: 10 visitors one at a time.
async fn first_frames(addr: SocketAddr) {
    let mut times = Vec::new();
    for n in 0..10 {
        let (handle, _channel, t) = visit(addr, 1000 + n).await;
        times.push(t);
        let _ = handle
            .disconnect(russh::Disconnect::ByApplication, "", "")
            .await;
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    times.sort();
    println!(
        "connect to first frame (10 visitors, one at a time): median {:.1} ms, worst {:.1} ms",
        times[5].as_secs_f64() * 1e3,
        times[9].as_secs_f64() * 1e3
    );
}

impl Visitor {
    /// Visitor `n`, who presses `+` `faster` times and whose frames are counted from then
    /// on while `counting` is on; with the time to its first frame.
    async fn teaching_at_speed(
        addr: SocketAddr,
        n: u64,
        faster: usize,
        counting: &Arc<AtomicBool>,
    ) -> (Visitor, Duration) {
        let (handle, mut channel, t) = visit(addr, n).await;
        channel.data(&b"+".repeat(faster)[..]).await.unwrap();
        let frames = Arc::new(AtomicU64::new(0));
        let (f, c) = (frames.clone(), counting.clone());
        tokio::spawn(async move {
            while let Some(msg) = channel.wait().await {
                if matches!(msg, ChannelMsg::Data { .. }) && c.load(Ordering::Relaxed) {
                    f.fetch_add(1, Ordering::Relaxed);
                }
            }
        });
        let visitor = Visitor {
            frames,
            _handle: handle,
        };
        (visitor, t)
    }
}

/// After a warm-up, the frames each visitor sees over [`WINDOW`]: the mean and the
/// slowest visitor's time between frames (ms), and the server's CPU (%) meanwhile.
async fn frame_times(visitors: &[Visitor], counting: &AtomicBool, pid: u32) -> (f64, f64, f64) {
    tokio::time::sleep(WARM_UP).await;
    for v in visitors {
        v.frames.store(0, Ordering::Relaxed);
    }
    let cpu_before = cpu_seconds(pid);
    counting.store(true, Ordering::Relaxed);
    tokio::time::sleep(WINDOW).await;
    counting.store(false, Ordering::Relaxed);
    let cpu = (cpu_seconds(pid) - cpu_before) / WINDOW.as_secs_f64() * 100.0;
    let ms: Vec<f64> = visitors
        .iter()
        .map(|v| {
            let f = v.frames.load(Ordering::Relaxed).max(1) as f64;
            WINDOW.as_secs_f64() * 1e3 / f
        })
        .collect();
    let mean = ms.iter().sum::<f64>() / ms.len() as f64;
    let worst = ms.iter().cloned().fold(0.0, f64::max);
    (mean, worst, cpu)
}
