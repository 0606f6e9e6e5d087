//! The robot asks (Confidence-Based Autonomy's request for a demonstration, inside the
//! sorting task): where the competing models disagree about an option that matters, or
//! the winner is unsure of it, the robot puts a question to the teacher instead of acting.
//! The teacher's answer is a gesture like any taught one: both its readings join D_pi and
//! D_Phi, its pi reading is executed and labelled by its reward, and the models learn from
//! it at the next relearning. A budget per run bounds the questions; a budget of 0 never
//! asks and draws nothing, so the run is the one without asking.

use super::*;
use crate::agent::confidence::top_two;
use crate::domain::apply;
use crate::instruct::PiModel;
use rustc_hash::FxHashSet;

/// The winner's probability of an option that matters below which it is unsure of it.
pub const ASK_BELOW: f64 = 0.5;

/// Questions the review at the end of the teaching may ask (`Session::review`).
pub const REVIEW_QUESTIONS: u32 = 20;

/// The questions of this run: how many were asked, and where (one question per state:
/// its answer is in the data from then on).
#[derive(Clone, Debug, Default)]
pub(super) struct Asking {
    asked: u32,
    at: FxHashSet<u128>,
    /// The question posed at the current state and not answered yet, with the decision
    /// that was in doubt. Not saved: a loaded session poses it again.
    pending: Option<(Question, DecisionView)>,
    /// The review at the end of the teaching was done, and how many it asked.
    reviewed: bool,
    reviewed_count: u32,
}

/// A question the robot put to the teacher, and the gesture that answered it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Question {
    /// The option in doubt: a Drop, or a Goto to a basket.
    pub about: Action,
    /// The teacher's gesture; none while the question waits for it, or when the teacher
    /// let the robot decide (Esc in the app).
    pub answer: Option<Instruction>,
    /// The state the question is about: the robot's own, or, for a question of the look
    /// ahead, the state one Goto away that the robot pictured (`Session::look_ahead`).
    pub at: State,
    /// Whether `at` is a pictured state: its answer joins the data but is not executed.
    pub pictured: bool,
}

impl Question {
    /// The question as the robot words it: "Drop O1r into B2g?" about a Drop, "point where
    /// O1r goes" about a Goto to a basket; a pictured state's question says where the
    /// robot would stand ("at B2g: point where O1r goes").
    pub fn text(&self) -> String {
        let state = &self.at;
        let carried = state
            .carrying()
            .map_or_else(|| "it".to_string(), |o| state.thing_name(o));
        match self.about {
            Action::Drop => format!(
                "Drop {carried} into {}?",
                state.thing_name(state.robot_at())
            ),
            _ if self.pictured => format!(
                "at {}: point where {carried} goes",
                state.thing_name(state.robot_at())
            ),
            _ => format!("point where {carried} goes"),
        }
    }

    /// The question a person is asked after saying no to a Drop, or about a Goto to a
    /// basket: where the carried object goes, to be pointed at.
    pub fn where_text(&self) -> String {
        let carried =
            (self.at.carrying()).map_or_else(|| "it".to_string(), |o| self.at.thing_name(o));
        format!("point where {carried} goes")
    }

    /// The answer in words: the thing the teacher pointed at, the word spoken, or that
    /// the teacher left the decision to the robot.
    pub fn answer_text(&self) -> String {
        let state = &self.at;
        match self.answer {
            Some(Instruction::Point(x)) => format!("point at {}", state.thing_name(x)),
            Some(Instruction::Say(w)) => format!("say {w:?}"),
            None => "let it decide".into(),
        }
    }

    /// Why the robot is in doubt about the option asked, in the decision `view` at the
    /// state asked about: the models that propose otherwise, or the winner's probability
    /// of it below `ASK_BELOW`.
    pub fn doubt(&self, view: &DecisionView) -> String {
        let state = &self.at;
        let about = self.about.describe(state);
        let p = |m: &ModelView| {
            (m.distribution.iter())
                .find(|(a, _)| *a == self.about)
                .map_or(0.0, |(_, p)| *p)
        };
        let others: Vec<String> = (view.models.iter())
            .filter(|m| m.confidence > 0.0 && m.proposal != self.about)
            .map(|m| format!("{} proposes {}", m.controller, m.proposal.describe(state)))
            .collect();
        let Some(winner) = view.models.iter().find(|m| m.controller == view.winner) else {
            return format!("no model decides {about} here");
        };
        if others.is_empty() {
            format!(
                "{} proposes {about} at only {:.3} (below {ASK_BELOW})",
                winner.controller,
                p(winner)
            )
        } else {
            let backers: Vec<String> = (view.models.iter())
                .filter(|m| m.proposal == self.about)
                .map(|m| format!("{} at {:.3}", m.controller, p(m)))
                .collect();
            format!(
                "{about} is proposed by {}, but {}",
                backers.join(" and "),
                others.join(" and ")
            )
        }
    }

    /// The gesture that says yes: the one whose pi reading is the option asked about
    /// (pointing at the basket of a Goto, at the robot's own place for a Drop).
    pub fn yes(&self) -> Instruction {
        crate::instruct::point_at(&self.at, self.about)
    }
}

/// The options a wrong choice of which costs a drop: a Drop, and a Goto to a basket
/// with an object in hand (which leads to one).
fn matters(state: &State, a: Action) -> bool {
    match a {
        Action::Drop => true,
        Action::Goto(b) => state.is_basket(b) && state.carrying().is_some(),
        Action::Pickup => false,
    }
}

/// The basket an option that matters puts the carried object into: the basket a Drop is
/// made at, or the basket of a Goto with an object in hand.
fn basket_of(state: &State, a: Action) -> Option<Thing> {
    let b = match a {
        Action::Drop => state.robot_at(),
        Action::Goto(b) => b,
        Action::Pickup => return None,
    };
    (matters(state, a) && state.is_basket(b)).then_some(b)
}

/// Up to `left` states one Goto from `state`, not asked about yet, at which `pi` would put
/// the carried object into another basket than the one it sends it to from `state`, each
/// with the option it would take there (see `Session::pictured_questions`).
fn contradictions(
    pi: &PiModel,
    state: &State,
    asked: &FxHashSet<u128>,
    left: usize,
) -> Vec<(State, Action)> {
    let mut out = Vec::new();
    if state.carrying().is_none() {
        return out;
    }
    let here = top_two(&pi.distribution(state)).0;
    let Some(basket) = here.and_then(|a| basket_of(state, a)) else {
        return out;
    };
    for x in state.admissible().iter() {
        if out.len() >= left {
            break;
        }
        let Action::Goto(to) = x else { continue };
        let pictured = apply(state, Action::Goto(to)).0;
        if asked.contains(&pictured.key().0) {
            continue;
        }
        let Some(there) = top_two(&pi.distribution(&pictured)).0 else {
            continue;
        };
        if basket_of(&pictured, there).is_some_and(|b| b != basket) {
            out.push((pictured, there));
        }
    }
    out
}

/// The option that matters which the decision `view` is in doubt about: one that a
/// competing model proposes while another proposes otherwise, or the winner's own
/// proposal when it gives it less than `ASK_BELOW`. A model with no confidence (one that
/// knows nothing of the state, as a Q-learner that never met it) holds no opinion to
/// disagree with.
pub(super) fn in_doubt(state: &State, view: &DecisionView) -> Option<Action> {
    let winner = view.models.iter().find(|m| m.controller == view.winner)?;
    let opinions = || view.models.iter().filter(|m| m.confidence > 0.0);
    let disagree = opinions().any(|m| m.proposal != winner.proposal);
    let unsure = (winner.distribution.iter())
        .find(|(a, _)| *a == winner.proposal)
        .is_some_and(|(_, p)| *p < ASK_BELOW);
    if matters(state, winner.proposal) && (disagree || unsure) {
        return Some(winner.proposal);
    }
    (disagree.then(|| opinions().map(|m| m.proposal)))
        .into_iter()
        .flatten()
        .find(|a| matters(state, *a))
}

impl Session {
    /// Questions asked in this run so far.
    pub fn questions_asked(&self) -> u32 {
        self.asking.asked
    }

    /// Sets the number of questions this run may ask from now on (`SessionConfig::
    /// ask_budget`), e.g. for a loaded save; the questions already asked count against it.
    pub fn set_ask_budget(&mut self, budget: u32) {
        self.config.ask_budget = budget;
    }

    /// The question to ask at `state` instead of acting on `view`: none when the budget
    /// is spent, the state was asked about already, or nothing that matters is in doubt.
    pub(super) fn question(&self, state: &State, view: &DecisionView) -> Option<Action> {
        if self.asking.asked >= self.config.ask_budget || self.asking.at.contains(&state.key().0) {
            return None;
        }
        in_doubt(state, view)
    }

    /// Poses the question the robot has at the current state instead of acting, if it
    /// has one (see `question`): it counts against the budget at once, and the state is
    /// not asked about again, whether the teacher answers or lets the robot decide. Only
    /// where `step` would arbitrate (after the training, an agent with models to weigh);
    /// the question posed and not answered yet is given again.
    pub fn pose_question(&mut self) -> Option<Question> {
        let state = *self.env.state();
        if let Some(q) = self.pending_question() {
            return Some(q);
        }
        let arbitrates = self.phase() == Phase::Test
            && self.episode_phase == Phase::Test
            && self.config.agent != AgentKind::Q
            && !state.is_done();
        if !arbitrates {
            return None;
        }
        let view = self.decide(&state);
        let about = self.question(&state, &view)?;
        Some(self.pose(about, view))
    }

    /// Poses the question about `about` at the current state, `view` being the decision
    /// in doubt.
    fn pose(&mut self, about: Action, view: DecisionView) -> Question {
        let state = *self.env.state();
        self.asking.asked += 1;
        self.asking.at.insert(state.key().0);
        let q = Question {
            about,
            answer: None,
            at: state,
            pictured: false,
        };
        self.asking.pending = Some((q, view));
        q
    }

    /// The question posed at the current state and not answered yet.
    pub fn pending_question(&self) -> Option<Question> {
        let (q, _) = self.asking.pending.as_ref()?;
        (q.at == *self.env.state() && self.phase() == Phase::Test).then_some(*q)
    }

    /// The question posed at the current state, taken to be answered; a question left
    /// from another state (the session moved on without answering) is dropped.
    fn take_pending(&mut self) -> Option<(Question, DecisionView)> {
        self.pending_question()?;
        self.asking.pending.take()
    }

    /// Answers the question posed with a gesture, executed as a taught gesture (both
    /// readings stored in D_pi and D_Phi, the option labelled by its reward); the report
    /// carries the decision that was in doubt and the question with its answer. Refused,
    /// changing nothing and leaving the question posed, when the gesture reads as no
    /// admissible option, or when no question is posed.
    pub fn answer_question(&mut self, answer: Instruction) -> Result<StepReport, Refused> {
        let (q, view) = self.take_pending().ok_or(Refused::NoQuestion)?;
        let asked = Question {
            answer: Some(answer),
            ..q
        };
        match self.taught(answer, vec![asked]) {
            Ok(mut report) => {
                report.decision = Some(view);
                Ok(report)
            }
            Err(e) => {
                self.asking.pending = Some((q, view));
                Err(e)
            }
        }
    }

    /// Leaves the question posed to the robot: it acts on its own decision (`step`), and
    /// the report carries the question with no answer. With no question posed, it is a
    /// step like any other.
    pub fn decline_question(&mut self) -> StepReport {
        self.step()
    }

    /// The question posed at `state` that the teacher left to the robot, as the step
    /// that acts on its own decision reports it.
    pub(super) fn declined(&mut self) -> Option<Question> {
        self.take_pending().map(|(q, _)| q)
    }

    /// The look ahead: with an object in hand and the pi model sending it to basket b, the
    /// robot pictures each state one Goto away and asks about every one at which the pi
    /// model would put the object somewhere else (a Drop at another basket, or a Goto to
    /// one), while its budget lasts (`pictured_questions`).
    pub(super) fn look_ahead(&mut self, state: &State) -> Vec<Question> {
        let left = self.config.ask_budget.saturating_sub(self.asking.asked);
        let asked = self.pictured_questions(state, left);
        self.asking.asked += asked.len() as u32;
        asked
    }

    /// The review, at the end of the teaching while the teacher is still there: from every
    /// taught state with an object in hand, the questions of the look ahead, up to
    /// `REVIEW_QUESTIONS` in all; the models are relearned (`learn`) after each round
    /// that asked something, until a round finds no contradiction. Only right after the
    /// teaching, with models learned from it, an automatic teacher no reward has
    /// contradicted, and relearning on (the paper's set-up, `--teacher-only`, learns once
    /// from the teacher alone). The questions asked, in order.
    pub fn review(
        &mut self,
        learn: &mut dyn FnMut(&mut Session) -> Result<(), crate::mln::MlnError>,
    ) -> Result<Vec<Question>, crate::mln::MlnError> {
        let mut asked = Vec::new();
        loop {
            let round = self.review_round();
            if round.is_empty() {
                return Ok(asked);
            }
            asked.extend(round);
            learn(self)?;
        }
    }

    /// One round of the review (`review`), for a front end that learns the models on a
    /// worker (the app): the questions asked with the models as they are, after which the
    /// models need learning again; none once a round found no contradiction, when the
    /// review is not due, or while the models lag the data.
    pub fn review_round(&mut self) -> Vec<Question> {
        let due = self.models.is_some()
            && self.models_version == self.data_version
            && self.episode == self.train_until
            && self.tally.steps == 0
            && !self.asking.reviewed
            && self.config.learn_from_rewards
            && self.teacher.kind() != TeacherKind::Human
            && self.config.agent.controllers().contains(&Controller::Pi)
            && !self.teacher_seen_to_err();
        if !due {
            return Vec::new();
        }
        let mut taught: Vec<State> = (self.data.pi.iter())
            .filter(|e| e.taught && e.state.carrying().is_some())
            .map(|e| e.state)
            .collect();
        let mut seen = FxHashSet::default();
        taught.retain(|s| seen.insert(s.key().0));
        let mut asked = Vec::new();
        for state in &taught {
            let left = REVIEW_QUESTIONS - self.asking.reviewed_count - asked.len() as u32;
            asked.extend(self.pictured_questions(state, left));
        }
        self.asking.reviewed_count += asked.len() as u32;
        self.asking.reviewed = asked.is_empty();
        asked
    }

    /// A reward contradicted one of the teacher's gestures. The review's answers are never
    /// executed, so no reward can judge them: they are worth asking only of a teacher
    /// the robot has not seen err (a teacher who errs is asked in the episodes, where the
    /// answer is executed and judged, `--ask-budget`).
    fn teacher_seen_to_err(&self) -> bool {
        (self.data.pi.iter()).any(|e| e.taught && e.verdict == Verdict::Penalised)
    }

    /// Questions the review asked (`review`).
    pub fn questions_reviewed(&self) -> u32 {
        self.asking.reviewed_count
    }

    /// Up to `left` questions about the states one Goto from `state` at which the pi
    /// model contradicts its own choice at `state`. With an object in hand and the pi
    /// model sending it to basket b, a pictured state where it would put the object
    /// somewhere else (a Drop at another basket, or a Goto to one) cannot be right beside
    /// b unless two baskets share the object's colour; yet the robot never stands there
    /// when it follows its model, and a clean teacher never does either: the data holds
    /// no example that could tell which of the two is wrong. The teacher's answer at the
    /// pictured state (the gesture it would make there) joins D_pi as a taught example,
    /// unexecuted, with no reward to judge it: "Drop O1r into B2g?" answered by pointing
    /// at the right basket is the negative example of a Drop at a wrong basket that no
    /// demonstration gives. Once the model agrees with itself, nothing is asked. Only the
    /// pi model is asked at a pictured state (through its MLNs' own memory, not the
    /// session's cache of full outputs).
    fn pictured_questions(&mut self, state: &State, left: u32) -> Vec<Question> {
        let automatic = self.teacher.kind() != TeacherKind::Human;
        let contradictions = match self.models.as_ref() {
            Some(models) if automatic && left > 0 => {
                contradictions(&models.pi, state, &self.asking.at, left as usize)
            }
            _ => Vec::new(),
        };
        let mut asked = Vec::with_capacity(contradictions.len());
        for (pictured, there) in contradictions {
            let answer = (self.teacher)
                .instruct(&pictured, &self.config.layout)
                .expect("only an automatic teacher is asked");
            self.asking.at.insert(pictured.key().0);
            self.learn_from_answer(&pictured, answer);
            asked.push(Question {
                about: there,
                answer: Some(answer),
                at: pictured,
                pictured: true,
            });
        }
        asked
    }

    /// The teacher's answer at a pictured state joins D_pi as a taught gesture would,
    /// without being executed. It answers the pi model's contradiction, so D_Phi is left
    /// as it was: the binding is relearned only from gestures the robot acted on, and a
    /// relearning after the answers redoes the pi model's MLNs alone (the Attend search is
    /// the longest of them: 0.50 s of a run's 1.13 s of learning when it joined).
    fn learn_from_answer(&mut self, at: &State, answer: Instruction) {
        let action = pi_reading(at, answer).expect("automatic teachers gesture admissibly");
        self.data.pi.push(PiExample {
            state: *at,
            action,
            verdict: Verdict::Shown,
            taught: true,
        });
        self.data_version += 1;
    }

    /// An automatic teacher is asked about `about` at the current state: the question is
    /// posed and answered at once, as a person answers it in the app.
    pub(super) fn ask(&mut self, about: Action, view: DecisionView) -> StepReport {
        self.pose(about, view);
        let answer = (self.teacher)
            .instruct(self.env.state(), &self.config.layout)
            .expect("only an automatic teacher is asked");
        self.answer_question(answer)
            .expect("automatic teachers gesture admissibly")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::confidence::ConfidenceKind;

    fn session(teacher: TeacherKind, budget: u32, seed: u64) -> Session {
        let mut c = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, seed);
        c.teacher = teacher;
        c.train_episodes = 2;
        c.ask_budget = budget;
        c.confidence = ConfidenceKind::DEFAULT;
        c.replays = false;
        Session::new(c)
    }

    /// Runs `episodes` after the training, learning whenever due; returns every report.
    fn run(s: &mut Session, episodes: u32) -> Vec<StepReport> {
        let mut reports = Vec::new();
        for _ in 0..s.config().train_episodes + episodes {
            if s.needs_model_learning() {
                s.learn_models(&mut |_, _| {}).unwrap();
            }
            s.run_episode_observed(&mut |r| reports.push(r.clone()));
        }
        reports
    }

    #[test]
    fn a_budget_is_never_exceeded_and_each_answer_joins_the_data() {
        let mut s = session(TeacherKind::Noisy(0.3), 3, 4);
        let taught = {
            run(&mut s, 0);
            s.dataset_sizes().0
        };
        let reports = run(&mut s, 60);
        let asked: Vec<(&StepReport, Question)> = (reports.iter())
            .flat_map(|r| r.questions.iter().map(move |q| (r, *q)))
            .collect();
        assert_eq!(asked.len(), 3, "the budget of 3 is spent in 60 episodes");
        assert_eq!(s.questions_asked(), 3);
        assert_eq!(s.dataset_sizes().0, taught + 3);
        let data = s.training_data();
        for ((r, q), e) in asked.iter().zip(&data.pi[taught..]) {
            assert!(matters(&q.at, q.about));
            // D_pi holds the answer's pi reading at the state asked about
            let answered = q.answer.and_then(|a| pi_reading(&q.at, a));
            assert_eq!((Some(e.state), answered), (Some(q.at), Some(e.action)));
            assert!(e.taught && r.decision.is_some());
            if q.pictured {
                // one Goto away, and the robot's own decision was executed
                let one_goto_away = (r.before.admissible().iter())
                    .any(|a| matches!(a, Action::Goto(_)) && apply(&r.before, a).0 == q.at);
                assert!(one_goto_away);
                assert_ne!(r.chosen_by, Controller::Teacher);
            } else {
                // the answer is what was executed
                assert_eq!((q.at, answered), (r.before, Some(r.action)));
                assert_eq!(r.chosen_by, Controller::Teacher);
            }
        }
    }

    #[test]
    fn a_clean_oracle_is_asked_about_the_wrong_baskets_it_never_shows() {
        let mut s = session(TeacherKind::Oracle, 10, 1);
        let reports = run(&mut s, 40);
        let pictured: Vec<Question> = (reports.iter())
            .flat_map(|r| r.questions.iter().copied())
            .filter(|q| q.pictured)
            .collect();
        assert!(
            !pictured.is_empty(),
            "a colour-blind Drop model contradicts itself"
        );
        let layout = Layout::classic();
        for q in &pictured {
            let answered = q.answer.and_then(|a| pi_reading(&q.at, a));
            assert_eq!(
                answered,
                Some(crate::instruct::oracle_action(&q.at, &layout))
            );
        }
        // the evidence no demonstration holds: "no" to a Drop at a wrong basket
        let wrong_basket = |q: &&Question| {
            let o = q.at.carrying().expect("asked with an object in hand");
            q.about == Action::Drop && q.at.colour(o) != q.at.colour(q.at.robot_at())
        };
        let refused = pictured.iter().filter(wrong_basket);
        assert!(refused.clone().count() > 0);
        assert!(refused.into_iter().all(|q| matches!(
            q.answer.and_then(|a| pi_reading(&q.at, a)),
            Some(Action::Goto(b)) if q.at.is_basket(b)
        )));
    }

    /// A person's session taught by hand with the oracle's gestures, its models learned.
    fn taught_by_hand(budget: u32, seed: u64) -> Session {
        let mut c = session(TeacherKind::Human, budget, seed).config().clone();
        c.replays = true;
        let mut s = Session::new(c);
        let layout = Layout::classic();
        while s.phase() == Phase::Train {
            assert_eq!(s.pose_question(), None, "never while teaching");
            let state = *s.state();
            let gesture =
                crate::instruct::point_at(&state, crate::instruct::oracle_action(&state, &layout));
            s.instruct(gesture).unwrap();
        }
        s.learn_models(&mut |_, _| {}).unwrap();
        s
    }

    /// Steps on (learning whenever due) until the robot poses a question, within `steps`.
    fn until_asked(s: &mut Session, steps: u32) -> Option<Question> {
        for _ in 0..steps {
            if let Some(q) = s.pose_question() {
                return Some(q);
            }
            if s.needs_model_learning() {
                s.learn_models(&mut |_, _| {}).unwrap();
            }
            let r = s.step();
            assert!(
                r.questions.is_empty(),
                "a person is asked only by pose_question"
            );
        }
        None
    }

    #[test]
    fn a_person_is_asked_once_per_budget_and_may_let_the_robot_decide() {
        let mut s = taught_by_hand(1, 4);
        let q = until_asked(&mut s, 3000).expect("a question within 3000 steps");
        assert!(matters(&q.at, q.about) && q.answer.is_none() && !q.pictured);
        assert_eq!((q.at, s.questions_asked()), (*s.state(), 1));
        // posed until answered: the same question again, not a second one
        assert_eq!(s.pose_question(), Some(q));
        assert_eq!(s.questions_asked(), 1);
        let taught = s.dataset_sizes().0;
        let r = s.decline_question();
        assert_ne!(r.chosen_by, Controller::Teacher);
        assert_eq!(r.questions, vec![q]);
        assert_eq!(
            s.dataset_sizes().0,
            taught,
            "a declined question teaches nothing"
        );
        let trace = s.current_trace().or_else(|| s.traces().back()).unwrap();
        assert_eq!(trace.steps.last().unwrap().questions, vec![q]);
        assert_eq!(s.pending_question(), None);
        // the budget is spent
        assert_eq!(until_asked(&mut s, 2000), None);
    }

    #[test]
    fn a_persons_answer_is_a_taught_gesture_and_a_refused_one_changes_nothing() {
        let mut s = taught_by_hand(2, 4);
        let q = until_asked(&mut s, 3000).expect("a question within 3000 steps");
        // every question is asked with an object in hand: no Pickup then
        let pickup = Instruction::Say(crate::instruct::Spoken::Pickup);
        assert!(s.answer_question(pickup).is_err());
        assert_eq!(s.pending_question(), Some(q), "still asked");
        let taught = s.dataset_sizes().0;
        let r = s.answer_question(q.yes()).unwrap();
        assert_eq!(
            (r.before, r.action, r.chosen_by),
            (q.at, q.about, Controller::Teacher)
        );
        assert!(r.decision.is_some());
        assert_eq!(r.questions[0].answer, Some(q.yes()));
        let data = s.training_data();
        assert_eq!(data.pi.len(), taught + 1);
        let e = &data.pi[taught];
        assert_eq!((e.state, e.action, e.taught), (q.at, q.about, true));
        // no question is waiting now
        assert_eq!(s.answer_question(q.yes()).err(), Some(Refused::NoQuestion));
    }

    #[test]
    fn doubt_is_about_what_matters() {
        // a state where the robot carries an object: the oracle's first episode until
        // its first Pickup
        let mut s = session(TeacherKind::Oracle, 0, 1);
        while s.state().carrying().is_none() {
            s.step();
        }
        let state = *s.state();
        let view = |props: [(Controller, Action, f64); 2]| DecisionView {
            models: props
                .iter()
                .map(|&(controller, proposal, p)| ModelView {
                    controller,
                    distribution: vec![(proposal, p)],
                    confidence: 0.5,
                    proposal,
                })
                .collect(),
            winner: Controller::Pi,
            tie: false,
            vetoed: ActionSet::default(),
        };
        let basket = state.baskets().next().unwrap();
        let object = state.objects().next().unwrap();
        let (gb, go) = (Action::Goto(basket), Action::Goto(object));
        // agreement on a sure Goto to a basket: no doubt
        let sure = view([(Controller::Pi, gb, 0.9), (Controller::Phi, gb, 0.9)]);
        assert_eq!(in_doubt(&state, &sure), None);
        // the winner unsure of it
        let unsure = view([(Controller::Pi, gb, 0.4), (Controller::Phi, gb, 0.9)]);
        assert_eq!(in_doubt(&state, &unsure), Some(gb));
        // disagreement about Gotos to objects does not matter
        let other = Action::Goto(state.objects().nth(1).unwrap());
        let objects = view([(Controller::Pi, go, 0.9), (Controller::Phi, other, 0.9)]);
        assert_eq!(in_doubt(&state, &objects), None);
        // a disagreement where another model would go to a basket
        let mixed = view([(Controller::Pi, go, 0.9), (Controller::Phi, gb, 0.9)]);
        assert_eq!(in_doubt(&state, &mixed), Some(gb));
    }
}
