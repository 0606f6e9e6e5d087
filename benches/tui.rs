//! The terminal app: time to render one frame at 120x40, 80x24 and 60x18 (target under 1 ms), a
//! presenter's frame that also draws the watchers' pictures at 1 and 10 window sizes, and the
//! idle CPU of the running binary (in tmux, 10 s untouched while teaching and after training).
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

use criterion::Criterion;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use sorter::instruct::TeacherKind;
use sorter::tui::{self, App, Options, view};
use std::hint::black_box;
use std::process::Command;
use std::time::Duration;
#[path = "../tests/common/train.rs"]
mod train;
use train::train_and_run;

fn frames(c: &mut Criterion) {
    let teaching = App::new(Options::defaults());
    let mut o = Options::defaults();
    o.teacher = TeacherKind::Oracle;
    let mut trained = App::new(o);
    train_and_run(&mut trained, 120).expect("training ends");
    for (w, h) in [(120, 40), (80, 24), (60, 18)] {
        for (name, app) in [("teaching", &teaching), ("after_training", &trained)] {
            let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
            c.bench_function(&format!("tui/frame_{w}x{h}_{name}"), |b| {
                b.iter(|| {
                    // a fresh buffer each time, so that every cell is drawn and diffed
                    t.clear().unwrap();
                    t.draw(|f| view::draw(f, black_box(app))).unwrap();
                })
            });
        }
    }
}

/// A presenter's frame at 80x24 after training, and the watchers' pictures it draws at the
/// same time: every frame here is one at which the pictures are due (at most one per
/// 100 ms in the server), so this is the costliest frame a presenter draws.
fn presenter_frames(c: &mut Criterion) {
    use sorter::serve::audience::{RENDER_INTERVAL, Stage};
    let mut o = Options::defaults();
    o.teacher = TeacherKind::Oracle;
    let mut app = App::new(o);
    train_and_run(&mut app, 120).expect("training ends");
    for sizes in [0u16, 1, 10] {
        let stage = Stage::new();
        let (wake, _woken) = std::sync::mpsc::channel();
        let on = stage.present(1, "ada", wake).unwrap();
        let _seats: Vec<_> = (0..sizes)
            .map(|i| stage.watch((80 + 4 * i, 24 + i), 100).unwrap())
            .collect();
        let mut t = Terminal::new(TestBackend::new(80, 24)).unwrap();
        let mut now = std::time::Instant::now();
        c.bench_function(&format!("tui/presenter_frame_80x24_{sizes}_sizes"), |b| {
            b.iter(|| {
                now += RENDER_INTERVAL;
                black_box(on.publish(&app, now));
                t.clear().unwrap();
                t.draw(|f| view::draw(f, black_box(&app))).unwrap();
            })
        });
    }
}

/// utime + stime of a process, in seconds.
fn cpu_seconds(pid: &str) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // fields after the parenthesised name; utime and stime are fields 14 and 15
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>().ok()? + f[12].parse::<f64>().ok()?;
    let hz: f64 = Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .ok()
        .and_then(|o| String::from_utf8_lossy(&o.stdout).trim().parse().ok())
        .unwrap_or(100.0);
    Some(ticks / hz)
}

/// Runs the app in tmux, optionally presses keys, then leaves it idle for `secs` seconds.
fn idle_cpu(label: &str, args: &[&str], keys: &[&str], marker: &str, secs: u64) {
    let bin = env!("CARGO_BIN_EXE_sorter");
    // a server of its own per measurement, so that one's shutdown cannot race the next
    let tag: String = label.chars().filter(char::is_ascii_alphanumeric).collect();
    let socket = format!("sorter-bench-{}-{tag}", std::process::id());
    let tmux = |a: &[&str]| {
        Command::new("tmux")
            .args(["-L", &socket, "-f", "/dev/null"])
            .args(a)
            .output()
    };
    let mut cmd = vec![bin.to_string()];
    cmd.extend(args.iter().map(|s| s.to_string()));
    let started = tmux(&[
        "new-session",
        "-d",
        "-s",
        "bench",
        "-x",
        "100",
        "-y",
        "30",
        &cmd.join(" "),
    ]);
    if !started.as_ref().is_ok_and(|o| o.status.success()) {
        eprintln!("idle CPU ({label}): could not start tmux ({started:?}), skipped");
        return;
    }
    std::thread::sleep(Duration::from_secs(2));
    for k in keys {
        let _ = tmux(&["send-keys", "-t", "bench", k]);
        std::thread::sleep(Duration::from_millis(200));
    }
    // let a learning thread finish before measuring
    std::thread::sleep(Duration::from_secs(3));
    let pid = tmux(&["list-panes", "-t", "bench", "-F", "#{pane_pid}"])
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    let before = cpu_seconds(&pid);
    std::thread::sleep(Duration::from_secs(secs));
    let after = cpu_seconds(&pid);
    let screen = tmux(&["capture-pane", "-p", "-t", "bench"])
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    if !screen.contains(marker) {
        eprintln!("idle CPU ({label}): the screen does not show `{marker}`:\n{screen}");
    }
    let _ = tmux(&["kill-server"]);
    match (before, after) {
        (Some(a), Some(b)) => println!(
            "idle CPU ({label}): {:.0} ms of CPU in {secs} s = {:.3}% of one core (clock ticks are 10 ms)",
            (b - a) * 1000.0,
            (b - a) / secs as f64 * 100.0
        ),
        _ => eprintln!("idle CPU ({label}): could not read /proc/{pid}/stat"),
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    frames(&mut c);
    presenter_frames(&mut c);
    c.final_summary();
    idle_cpu(
        "teaching, waiting for a key",
        &["tui"],
        &[],
        "Training episode 1",
        10,
    );
    idle_cpu(
        "after training, paused",
        &["tui", "--teacher", "oracle", "--train-episodes", "2"],
        &["+", "+", "+", "+", "+", "+", "+"],
        "Confidence at this state",
        10,
    );
}
