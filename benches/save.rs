//! Saving and loading a session of 6 taught and 1000 further episodes (IF, a teacher wrong
//! 3 times in 10, so that the robot earned examples of its own): the text, the atomic write
//! (with its fsync) and the load, checked all the way.
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use sorter::agent::{AgentKind, Session, SessionConfig};
use sorter::domain::{Layout, StartMode};
use std::hint::black_box;

fn long_session() -> Session {
    let mut config = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 2);
    config.teacher = sorter::instruct::TeacherKind::Noisy(0.3);
    sorter::experiment::run(config, 1000, &mut |_, _| {}).unwrap()
}

fn save(c: &mut Criterion) {
    let session = long_session();
    let text = sorter::save::to_toml(&session);
    let dir = std::env::temp_dir().join(format!("sorter-bench-save-{}", std::process::id()));
    let path = dir.join("s.toml");
    sorter::save::save(&path, &session).unwrap();
    eprintln!(
        "session of {} episodes: {} bytes, {} Q-table rows",
        session.history().len(),
        text.len(),
        session.q().states()
    );
    let mut g = c.benchmark_group("save_1006_episodes");
    g.bench_function("to_toml", |b| {
        b.iter(|| black_box(sorter::save::to_toml(&session).len()))
    });
    g.bench_function("save_atomic_fsync", |b| {
        b.iter(|| sorter::save::save(&path, &session).unwrap())
    });
    g.bench_function("from_toml", |b| {
        b.iter(|| black_box(sorter::save::from_toml(&text, "s.toml").unwrap().episode()))
    });
    g.bench_function("load", |b| {
        b.iter(|| black_box(sorter::save::load(&path).unwrap().episode()))
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

/// Replay: the memory its traces take, opening an episode (recomputing its rooms and
/// rewards) and explaining one of its decisions with the models of that moment.
fn replay(c: &mut Criterion) {
    let session = long_session();
    let traces = session.traces();
    let bytes: usize = traces.iter().map(|t| t.heap_bytes()).sum();
    let text = sorter::save::to_toml(&session);
    let saved = text.find("[[replays]]").map_or(0, |at| text.len() - at);
    eprintln!(
        "replay: {} traces, {} steps, {:.2} MB in memory ({:.0} bytes per step), {:.2} MB of the {:.2} MB save",
        traces.len(),
        traces.iter().map(|t| t.steps.len()).sum::<usize>(),
        bytes as f64 / 1e6,
        bytes as f64 / traces.iter().map(|t| t.steps.len()).sum::<usize>() as f64,
        saved as f64 / 1e6,
        text.len() as f64 / 1e6
    );
    let trace = session.trace(500).unwrap();
    let replayed = trace.replay();
    let decided = replayed.iter().find(|r| r.step.decision.is_some()).unwrap();
    let mut g = c.benchmark_group("replay");
    g.bench_function("open_episode", |b| {
        b.iter(|| black_box(session.trace(500).unwrap().replay().len()))
    });
    g.bench_function("explain_step", |b| {
        b.iter(|| black_box(session.explain_replayed(decided)))
    });
    g.finish();
}

criterion_group!(benches, save, replay);
criterion_main!(benches);
