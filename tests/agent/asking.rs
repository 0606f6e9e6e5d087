//! The robot asks: a budget of questions per run, the teacher's answers in the data and in
//! the decision log, and a budget of 0 that is the run without asking.

use sorter::agent::{AgentKind, Controller, Question, Session, SessionConfig, StepReport};
use sorter::domain::{Layout, StartMode};
use sorter::experiment::{DECISIONS_HEADER, DecisionLog, run_observed};
use sorter::instruct::{TeacherKind, oracle_action, pi_reading};

fn config(seed: u64, teacher: TeacherKind, budget: u32) -> SessionConfig {
    let mut c = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, seed);
    c.teacher = teacher;
    c.ask_budget = budget;
    c
}

/// A run of `episodes` alone, every step's report kept.
fn run(c: SessionConfig, episodes: u32) -> (Session, Vec<StepReport>) {
    let mut reports = Vec::new();
    let s = run_observed(c, episodes, &mut |_, _| {}, &mut |_, r| {
        reports.push(r.clone())
    });
    (s.unwrap(), reports)
}

#[test]
fn a_budget_of_zero_asks_nothing_and_draws_nothing_of_the_teacher() {
    // the same run with and without asking up to the first question, which only a
    // budget above 0 asks; with 0 the teacher's stream is where the teaching left it
    let (zero, a) = run(config(3, TeacherKind::Noisy(0.3), 0), 40);
    let (some, b) = run(config(3, TeacherKind::Noisy(0.3), 5), 40);
    assert!(a.iter().all(|r| r.questions.is_empty()));
    let first = b.iter().position(|r| !r.questions.is_empty()).unwrap();
    for (x, y) in a.iter().zip(&b).take(first) {
        assert_eq!((x.before, x.action), (y.before, y.action));
    }
    assert_ne!(a[first].chosen_by, Controller::Teacher);
    assert_eq!(zero.questions_asked(), 0);
    assert_eq!(some.questions_asked(), 5);
}

#[test]
fn answers_land_in_the_data_and_the_decision_log() {
    let c = config(52, TeacherKind::Oracle, 4);
    let mut log = DecisionLog::new(true, false);
    let mut reports = Vec::new();
    let s = run_observed(c.clone(), 200, &mut |_, _| {}, &mut |e, r| {
        log.record(e, r);
        reports.push(r.clone());
    })
    .unwrap();
    let asked: Vec<(&StepReport, Question)> = (reports.iter())
        .flat_map(|r| r.questions.iter().map(move |q| (r, *q)))
        .collect();
    assert!(
        !asked.is_empty() && asked.len() <= 4,
        "{} questions",
        asked.len()
    );
    assert_eq!(s.questions_asked() as usize, asked.len());
    // each answer is the oracle's option at the state asked about, kept as a taught
    // example; executed when asked in place of a decision
    let data = s.training_data();
    let taught: Vec<_> = data.pi.iter().filter(|e| e.taught).collect();
    let (alone, _) = run(config(52, TeacherKind::Oracle, 0), 0);
    let before = alone.training_data().pi.len();
    assert_eq!(taught.len(), before + asked.len());
    for ((r, q), e) in asked.iter().zip(&taught[before..]) {
        let right = oracle_action(&q.at, &c.layout);
        assert_eq!(q.answer.and_then(|a| pi_reading(&q.at, a)), Some(right));
        assert_eq!((e.state, e.action), (q.at, right));
        if !q.pictured {
            assert_eq!((r.before, r.action), (q.at, right));
        }
    }
    let steps_asking = reports.iter().filter(|r| !r.questions.is_empty()).count();
    // the log's rows of a question carry it and its answer, three models each
    let text = log.text();
    let mut lines = text.lines();
    let header = format!("{DECISIONS_HEADER},question,answer");
    assert_eq!(lines.next(), Some(header.as_str()));
    let with_question = lines
        .filter(|l| !l.ends_with(",,"))
        .inspect(|l| {
            assert!(
                l.contains("?,point at ") || l.contains(" goes,point at "),
                "{l}"
            )
        })
        .count();
    assert_eq!(with_question, 3 * steps_asking);
}

#[test]
fn a_budget_is_never_exceeded() {
    for budget in [1, 7] {
        let (s, reports) = run(config(2, TeacherKind::Noisy(0.5), budget), 100);
        let asked: usize = reports.iter().map(|r| r.questions.len()).sum();
        assert_eq!(
            asked as u32, budget,
            "a noisy teacher's robot spends its budget"
        );
        assert_eq!(s.questions_asked(), budget);
    }
}
