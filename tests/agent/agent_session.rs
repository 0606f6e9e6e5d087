//! Algorithm 1 end to end through `Session`: training, model learning, arbitration.

use sorter::agent::{AgentKind, Controller, Phase, Session, SessionConfig};
use sorter::domain::{Action, Layout, StartMode};
use sorter::instruct::{Instruction, Spoken, TeacherKind};

fn config(agent: AgentKind, teacher: TeacherKind, seed: u64) -> SessionConfig {
    let mut c = SessionConfig::new(Layout::classic(), agent, StartMode::Random, seed);
    c.teacher = teacher;
    c
}

#[test]
fn oracle_training_then_models_then_arbitration() {
    let mut s = Session::new(config(AgentKind::If, TeacherKind::Oracle, 4));
    assert_eq!(s.phase(), Phase::Train);
    let mut steps = 0;
    for e in 0..6 {
        let row = s.run_episode();
        assert_eq!((row.phase, row.episode), (Phase::Train, e));
        assert_eq!(row.steps, row.optimal_steps, "the oracle teaches optimally");
        assert_eq!(
            (row.frac_pi, row.frac_phi, row.frac_q),
            (0.0, 0.0, 0.0),
            "the teacher decided"
        );
        steps += row.steps as usize;
    }
    // every step was a gesture: both readings stored
    assert_eq!(s.dataset_sizes(), (steps, steps));
    assert_eq!(s.phase(), Phase::Test);
    assert!(s.needs_model_learning());
    s.learn_models(&mut |_, _| {}).unwrap();
    assert!(!s.needs_model_learning());
    let view = s.decision_view().unwrap();
    let who: Vec<Controller> = view.models.iter().map(|m| m.controller).collect();
    assert_eq!(who, vec![Controller::Pi, Controller::Phi, Controller::Q]);
    for m in &view.models {
        let total: f64 = m.distribution.iter().map(|(_, p)| p).sum();
        assert!(
            (total - 1.0).abs() < 1e-9,
            "{:?} sums to {total}",
            m.controller
        );
        assert!(
            m.distribution
                .iter()
                .all(|(a, _)| s.state().admissible().contains(*a))
        );
        assert!((0.0..=1.0 + 1e-12).contains(&m.confidence));
    }
    let best = view
        .models
        .iter()
        .map(|m| m.confidence)
        .fold(f64::MIN, f64::max);
    let winner = view
        .models
        .iter()
        .find(|m| m.controller == view.winner)
        .unwrap();
    assert_eq!(winner.confidence, best);
    // an unseen state: the Q model is uniform, so it has no margin
    let q = view
        .models
        .iter()
        .find(|m| m.controller == Controller::Q)
        .unwrap();
    if s.q().state_visits(s.state().key().0) == 0 {
        assert_eq!(q.confidence, 0.0);
    }
    for _ in 0..50 {
        let row = s.run_episode();
        assert_eq!(row.phase, Phase::Test);
        assert!((row.frac_pi + row.frac_phi + row.frac_q - 1.0).abs() < 1e-9);
    }
    let st = s.stats();
    assert_eq!(st.wins.iter().sum::<u64>(), st.decisions);
    assert_eq!(st.tie_wins.iter().sum::<u64>(), st.ties);
    assert!(st.decisions > 0);
}

#[test]
fn same_seed_same_run() {
    let run = |seed| {
        let mut s = Session::new(config(AgentKind::If, TeacherKind::Noisy(0.2), seed));
        for _ in 0..40 {
            if s.needs_model_learning() {
                s.learn_models(&mut |_, _| {}).unwrap();
            }
            s.run_episode();
        }
        (s.history().to_vec(), s.stats().clone())
    };
    assert_eq!(run(3), run(3));
    assert_ne!(run(3).0, run(4).0);
}

#[test]
fn a_human_teacher_instructs_through_the_session() {
    let mut s = Session::new(config(AgentKind::If, TeacherKind::Human, 1));
    let start = *s.state();
    // pointing at a sorted-or-carried-nothing target that is not possible is refused
    let refused = s.instruct(Instruction::Say(Spoken::Drop)).unwrap_err();
    assert_eq!(refused.to_string(), "Drop is not possible here");
    assert_eq!(*s.state(), start);
    assert_eq!(s.dataset_sizes(), (0, 0));
    // point at a thing elsewhere: Goto, both readings stored
    let target = start.things().find(|t| *t != start.robot_at()).unwrap();
    let r = s.instruct(Instruction::Point(target)).unwrap();
    assert_eq!(
        (r.action, r.chosen_by),
        (Action::Goto(target), Controller::Teacher)
    );
    assert_eq!(s.dataset_sizes(), (1, 1));
    // spoken words have only a pi reading
    if s.state().is_object(target) {
        s.instruct(Instruction::Say(Spoken::Pickup)).unwrap();
        assert_eq!(s.dataset_sizes(), (2, 1));
    }
    // without an instruction, the Q-learner acts and nothing is added
    let before = s.dataset_sizes();
    let r = s.step();
    assert_eq!(r.chosen_by, Controller::Q);
    assert_eq!(s.dataset_sizes(), before);
}

#[test]
fn teaching_more_hands_control_back_and_retrains() {
    let mut s = Session::new(config(AgentKind::Pi, TeacherKind::Oracle, 2));
    for _ in 0..6 {
        s.run_episode();
    }
    s.learn_models(&mut |_, _| {}).unwrap();
    s.run_episode();
    let before = s.dataset_sizes().0;
    s.teach_more(1);
    assert_eq!(s.phase(), Phase::Train);
    let row = s.run_episode();
    assert_eq!(row.phase, Phase::Train);
    assert!(s.dataset_sizes().0 > before);
    assert!(
        s.needs_model_learning(),
        "new instructions: the models are stale"
    );
}

#[test]
fn q_agent_needs_no_models_and_keeps_learning() {
    let mut s = Session::new(config(AgentKind::Q, TeacherKind::Oracle, 1));
    for _ in 0..10 {
        s.run_episode();
    }
    assert!(!s.needs_model_learning());
    let r = s.step();
    assert_eq!(r.chosen_by, Controller::Q);
    assert!(r.decision.is_none(), "Q alone: nothing to arbitrate");
    assert_eq!(s.decision_view().unwrap().models.len(), 1);
    assert!(s.q().states() > 0);
}
