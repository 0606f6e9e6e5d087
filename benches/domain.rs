//! Environment option-steps, Q-updates and a whole 1000-episode Q run.
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sorter::agent::{AgentKind, SessionConfig};
use sorter::domain::{Env, Layout, StartMode};
use sorter::rl::{QConfig, QLearner};
use std::hint::black_box;

/// The classic room and the random stream the benches draw from.
fn classic_room() -> (Env, ChaCha8Rng) {
    (Env::new(Layout::classic(), 1), ChaCha8Rng::seed_from_u64(2))
}

// The benchmarks open alike (a criterion group, its throughput): each measures its own loop.
fn env_steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("env");
    const STEPS: u64 = 10_000;
    g.throughput(Throughput::Elements(STEPS));
    g.bench_function("random_option_steps", |b| {
        let (mut env, mut rng) = classic_room();
        env.reset(3);
        b.iter(|| {
            for _ in 0..STEPS {
                let adm = env.admissible();
                let a = adm.nth(rng.random_range(0..adm.len())).unwrap();
                let out = env.step(a).unwrap();
                if out.done || out.truncated {
                    env.reset(rng.random());
                }
                black_box(out.reward);
            }
        })
    });
    g.finish();
}

fn q_updates(c: &mut Criterion) {
    let mut g = c.benchmark_group("q");
    const UPDATES: u64 = 10_000;
    g.throughput(Throughput::Elements(UPDATES));
    g.bench_function("updates", |b| {
        let (mut env, mut rng) = classic_room();
        // a fixed trajectory of transitions, replayed into the learner
        let mut transitions = Vec::new();
        env.reset(3);
        while transitions.len() < UPDATES as usize {
            let s = *env.state();
            let adm = s.admissible();
            let a = adm.nth(rng.random_range(0..adm.len())).unwrap();
            let out = env.step(a).unwrap();
            let next = (!out.done).then(|| (out.state.key().0, out.state.admissible()));
            transitions.push((s.key().0, a, out.reward, out.tau, next));
            if out.done || out.truncated {
                env.reset(rng.random());
            }
        }
        let mut q = QLearner::new(QConfig::default());
        b.iter(|| {
            for (k, a, r, tau, next) in &transitions {
                q.update(*k, *a, *r, *tau, *next);
            }
        })
    });
    g.finish();
    c.bench_function("q_run_1000_episodes_random_start", |b| {
        b.iter(|| {
            let config = SessionConfig::new(Layout::classic(), AgentKind::Q, StartMode::Random, 1);
            black_box(sorter::experiment::run(config, 1000, &mut |_, _| {}))
        })
    });
}

criterion_group!(benches, env_steps, q_updates);
criterion_main!(benches);
