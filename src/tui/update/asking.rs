//! The robot's question to the person at the keyboard (`--ask-budget`): posed before the
//! robot acts alone, answered by a gesture (`y` is the one whose reading is the option
//! asked about) or left to the robot (Esc), through the session's own calls
//! (`Session::pose_question`, `answer_question`, `decline_question`).

use super::after_step;
use crate::agent::StepReport;
use crate::instruct::{Instruction, TeacherKind};
use crate::tui::app::{App, Asked, Mode};

/// What the robot waits for while its question is on screen.
pub(super) const WAITING: &str = "the robot waits for your answer: y, n, point at a thing, or Esc";

/// The robot's question in the message line, with the keys that answer it.
pub(super) fn prompt(asked: &Asked) -> String {
    if asked.said_no {
        format!(
            "the robot asks: {} (arrows and Enter, or a click; Esc: let it decide)",
            asked.text()
        )
    } else {
        let q = &asked.question;
        let yes = match q.about {
            crate::domain::Action::Drop => "yes".to_string(),
            a => a.describe(&q.at),
        };
        format!(
            "the robot asks: {} (y {yes}, n no, or point; Esc: let it decide)",
            asked.text()
        )
    }
}

/// The person's gesture answers the robot's question (`y` is the gesture whose reading is
/// the option asked about). After a no, that option is refused: the person said it is
/// wrong.
pub(super) fn answer(app: &mut App, i: Instruction) {
    let Some(asked) = &app.asked else { return };
    let q = asked.question;
    if asked.said_no && crate::instruct::pi_reading(&q.at, i) == Some(q.about) {
        app.message = format!(
            "you said no to {}: point elsewhere, or y after all",
            q.about.describe(&q.at)
        );
        return;
    }
    match app.session.answer_question(i) {
        Ok(r) => answered(app, &r),
        Err(e) => app.message = e.to_string(),
    }
}

/// The robot's question answered (or left to it) by step `r`: the run or fast-forward it
/// stopped goes on, and the message says what was answered.
pub(super) fn answered(app: &mut App, r: &StepReport) {
    let asked = app.asked.take();
    if let Some(a) = &asked {
        app.running = a.was_running;
        app.fast_forward = a.fast_forward;
    }
    after_step(app, r);
    if let (Some(a), Some(q), None) = (&asked, r.questions.first(), &r.finished) {
        app.message = format!(
            "answered \"{}\": {}; the robot did {}",
            a.text(),
            q.answer_text(),
            r.action.describe(&r.before)
        );
    }
}

/// Before the robot acts alone, a person may be asked (`--ask-budget`): the robot's
/// question at the current state goes on screen, the run or fast-forward pausing until it
/// is answered, the pointer on the thing asked about (Enter there says yes). True while a
/// question waits, when the robot must not act.
pub(super) fn pose(app: &mut App) -> bool {
    if app.asked.is_some() {
        return true;
    }
    if app.session.teacher() != TeacherKind::Human || app.mode() != Mode::Watch {
        return false;
    }
    let Some(question) = app.session.pose_question() else {
        return false;
    };
    app.asked = Some(Asked {
        question,
        said_no: false,
        was_running: app.running,
        fast_forward: app.fast_forward.take(),
    });
    app.running = false;
    app.let_go();
    if let Instruction::Point(t) = question.yes() {
        app.pointer = question.at.position(t);
    }
    app.message.clear();
    app.stale = true;
    true
}
