//! One arbitration decision (three models), its explanation (`run --explain`), and whole 6 + 1000 episode IF runs (an oracle
//! teacher, and a noisy one whose robot relearns).
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use sorter::agent::{AgentKind, Session, SessionConfig};
use sorter::domain::{Layout, StartMode};
use std::hint::black_box;

/// The binary's allocator, so that a whole run here and as a process do the same work.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn trained_session() -> Session {
    let mut s = Session::new(SessionConfig::new(
        Layout::classic(),
        AgentKind::If,
        StartMode::Random,
        1,
    ));
    for _ in 0..6 {
        s.run_episode();
    }
    s.learn_models(&mut |_, _| {}).unwrap();
    s
}

fn decision(c: &mut Criterion) {
    let mut s = trained_session();
    // a state seen before: the MLN outputs come from the session's cache
    c.bench_function("decision/three_models_cached", |b| {
        b.iter(|| black_box(s.decision_view()))
    });
    // a state never seen: the MLN queries themselves (pi: four MLNs, Phi: the binding),
    // their memos left aside
    let models = s.models().unwrap().clone();
    let state = *s.state();
    use sorter::instruct::StateEvidence;
    c.bench_function("decision/mln_queries_uncached", |b| {
        b.iter(|| black_box(models.outputs_given(&mut StateEvidence::fresh(&state))))
    });
    // a state another copy of the models met: every MLN answers from its memo
    c.bench_function("decision/mln_queries_remembered", |b| {
        b.iter(|| black_box(models.outputs(&state)))
    });
    // where the uncached time goes
    c.bench_function("decision/parts/indexed_evidence", |b| {
        b.iter(|| black_box(sorter::instruct::indexed_evidence(&state)))
    });
    c.bench_function("decision/parts/pi_distribution", |b| {
        b.iter(|| {
            black_box(
                models
                    .pi
                    .distribution_given(&mut StateEvidence::fresh(&state)),
            )
        })
    });
    c.bench_function("decision/parts/phi_binding", |b| {
        b.iter(|| black_box(models.phi.binding_given(&mut StateEvidence::fresh(&state))))
    });
    // `run --explain`: the reasons of all three models and the arbitration, one decision
    let view = s.decision_view().unwrap();
    let rule = s.config().confidence.tie_rule();
    c.bench_function("decision/explain", |b| {
        b.iter(|| {
            black_box(sorter::agent::explain_decision(
                Some(&models),
                &sorter::agent::q_in_play(s.q(), &state),
                &state,
                &view,
                rule,
            ))
        })
    });
}

fn whole_run(c: &mut Criterion) {
    let mut g = c.benchmark_group("if_run");
    g.sample_size(10);
    g.bench_function("6_train_plus_1000_episodes", |b| {
        b.iter(|| {
            let config = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 1);
            black_box(
                sorter::experiment::run(config, 1000, &mut |_, _| {})
                    .unwrap()
                    .history()
                    .len(),
            )
        })
    });
    // a teacher wrong 3 times in 10: the robot earns examples and relearns its models
    g.bench_function("noisy_0.3_seed_2_6_train_plus_1000_episodes", |b| {
        b.iter(|| {
            let mut config =
                SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 2);
            config.teacher = sorter::instruct::TeacherKind::Noisy(0.3);
            black_box(
                sorter::experiment::run(config, 1000, &mut |_, _| {})
                    .unwrap()
                    .history()
                    .len(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, decision, whole_run);
criterion_main!(benches);
