//! Saving and loading a session of 6 taught and 1000 further episodes (IF, a teacher wrong
//! 3 times in 10, so that the robot earned examples of its own): the text, the atomic write
//! (with its fsync) and the load, checked all the way.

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
        text.matches("[[q.rows]]").count() + text.matches("[[phi_q.rows]]").count()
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

criterion_group!(benches, save);
criterion_main!(benches);
