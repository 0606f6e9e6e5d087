//! The robot asks the person at the keyboard (`--ask-budget`): the question stops the
//! robot, `y`, `n` and pointing answer it as a taught gesture, Esc leaves it to the robot,
//! and a spent budget or a budget of 0 asks nothing.

use super::*;
use crate::agent::Question;
use crate::domain::{Action, Thing};
use crate::instruct::oracle_action;
use crate::tui::app::Options;
use crate::tui::train::{train_and_run, update_learning};
use ratatui::crossterm::event::KeyCode;

fn key(app: &mut App, c: KeyCode) {
    update_learning(app, Msg::Key(KeyEvent::from(c)));
}

/// A person's app that may ask `budget` questions, taught by the oracle (`o`).
pub(crate) fn taught(budget: u32) -> App {
    let mut o = Options::defaults();
    o.ask_budget = budget;
    let mut app = App::new(o);
    train_and_run(&mut app, 0).unwrap();
    assert!(app.asked.is_none(), "never while teaching");
    app
}

/// Space until the robot asks, within `steps` decisions; its question.
fn step_until_asked(app: &mut App, steps: u32) -> Option<Question> {
    for _ in 0..steps {
        if let Some(a) = &app.asked {
            return Some(a.question);
        }
        key(app, KeyCode::Char(' '));
    }
    app.asked.as_ref().map(|a| a.question)
}

/// A person's app with one question on screen.
pub(crate) fn asked() -> App {
    let mut app = taught(1);
    step_until_asked(&mut app, 2000).expect("a question within 2000 decisions");
    app
}

/// Points at `t` with the pointer and Enter.
fn point(app: &mut App, t: Thing) {
    app.pointer = app.session.state().position(t);
    key(app, KeyCode::Enter);
}

/// The last step's record in the trace: the questions asked at it.
fn last_questions(app: &App) -> Vec<Question> {
    let s = &app.session;
    let trace = (s.current_trace().filter(|t| !t.steps.is_empty()))
        .or_else(|| s.traces().back())
        .expect("a step was taken");
    trace.steps.last().unwrap().questions.clone()
}

#[test]
fn tui_a_question_stops_the_robot_and_no_then_pointing_answers_it() {
    let mut app = asked();
    let q = app.asked.as_ref().unwrap().question;
    assert_eq!(
        (q.at, app.session.questions_asked()),
        (*app.session.state(), 1)
    );
    assert!(app.message.contains(&q.text()), "{}", app.message);
    // space does not step past the question
    let steps = app.session.steps_in_episode();
    key(&mut app, KeyCode::Char(' '));
    assert_eq!(app.session.steps_in_episode(), steps);
    assert!(
        app.message.contains("waits for your answer"),
        "{}",
        app.message
    );
    key(&mut app, KeyCode::Char('n'));
    assert!(app.asked.as_ref().unwrap().said_no);
    assert!(app.message.contains(&q.where_text()), "{}", app.message);
    // the option said no to is refused; the oracle's own is taken
    let right = oracle_action(&q.at, app.session.layout());
    let answer = match right {
        Action::Goto(t) if right != q.about => t,
        _ => (q.at.baskets())
            .find(|&b| Action::Goto(b) != q.about && b != q.at.robot_at())
            .expect("another basket"),
    };
    if let crate::instruct::Instruction::Point(t) = q.yes() {
        point(&mut app, t);
        assert!(app.asked.is_some(), "the option said no to is refused");
        assert!(app.message.contains("you said no"), "{}", app.message);
    }
    let taught = app.session.dataset_sizes().0;
    point(&mut app, answer);
    assert_eq!(app.asked, None);
    assert_eq!(app.last.as_ref().unwrap().by, Controller::Teacher);
    let data = app.session.training_data();
    assert_eq!(data.pi.len(), taught + 1);
    let e = &data.pi[taught];
    assert_eq!(
        (e.state, e.action, e.taught),
        (q.at, Action::Goto(answer), true)
    );
    let recorded = last_questions(&app);
    assert_eq!(recorded.len(), 1);
    assert_eq!(
        recorded[0].answer,
        Some(crate::instruct::Instruction::Point(answer))
    );
    // the budget is spent: the robot acts alone from now on
    assert_eq!(step_until_asked(&mut app, 400), None);
    assert_eq!(app.session.questions_asked(), 1);
}

#[test]
fn tui_y_takes_the_option_asked_about_and_esc_lets_the_robot_decide() {
    let mut app = taught(2);
    let q = step_until_asked(&mut app, 2000).expect("a first question");
    key(&mut app, KeyCode::Char('y'));
    assert_eq!(app.asked, None);
    let data = app.session.training_data();
    let e = data.pi.last().unwrap();
    assert_eq!((e.state, e.action), (q.at, q.about));
    assert_eq!(last_questions(&app)[0].answer, Some(q.yes()));
    let q = step_until_asked(&mut app, 4000).expect("a second question");
    let taught = app.session.dataset_sizes().0;
    key(&mut app, KeyCode::Esc);
    assert_eq!(app.asked, None);
    assert!(
        !app.quit && app.overlay.is_none(),
        "Esc at a question does not quit"
    );
    assert_eq!(app.session.dataset_sizes().0, taught, "nothing taught");
    assert_ne!(app.last.as_ref().unwrap().by, Controller::Teacher);
    let recorded = last_questions(&app);
    assert_eq!((recorded[0].at, recorded[0].answer), (q.at, None));
    assert_eq!(app.session.questions_asked(), 2);
}

#[test]
fn tui_a_run_and_a_fast_forward_pause_at_a_question_and_go_on_after_it() {
    let mut app = taught(1);
    key(&mut app, KeyCode::Char('f'));
    for _ in 0..10_000 {
        if app.asked.is_some() || app.fast_forward.is_none() && app.learning.is_none() {
            break;
        }
        update_learning(&mut app, Msg::Tick);
    }
    let asked = app.asked.clone().expect("asked during the fast-forward");
    assert_eq!(app.fast_forward, None, "paused");
    assert!(asked.fast_forward.is_some());
    update_learning(&mut app, Msg::Tick);
    assert!(app.asked.is_some(), "a tick does not answer");
    key(&mut app, KeyCode::Esc);
    assert_eq!(
        app.fast_forward, asked.fast_forward,
        "the fast-forward goes on"
    );
}

#[test]
fn tui_with_no_budget_the_robot_never_asks() {
    let mut app = taught(0);
    assert_eq!(step_until_asked(&mut app, 1500), None);
    assert_eq!(app.session.questions_asked(), 0);
}

#[test]
fn tui_the_replay_shows_the_question_and_its_answer() {
    let mut app = asked();
    let q = app.asked.as_ref().unwrap().question;
    let episode = app.session.episode();
    let k = app.session.steps_in_episode();
    key(&mut app, KeyCode::Char('y'));
    // the episode to its end (Enter), then its replay at the step asked
    while app.session.episode() == episode {
        app.held = None;
        key(&mut app, KeyCode::Enter);
    }
    key(&mut app, KeyCode::Char('h'));
    key(&mut app, KeyCode::Enter);
    for _ in 0..k {
        key(&mut app, KeyCode::Right);
    }
    let area = Rect::new(0, 0, 120, 40);
    let mut buf = ratatui::buffer::Buffer::empty(area);
    crate::tui::view::render(&app, area, &mut buf);
    let screen = crate::tui::view::buffer_text(&buf);
    let line = format!(
        "the robot asked \"{}\"; answer: {}",
        q.text(),
        Question {
            answer: Some(q.yes()),
            ..q
        }
        .answer_text()
    );
    assert!(screen.contains(&line), "`{line}` not on screen:\n{screen}");
}
