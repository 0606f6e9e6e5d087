//! Explanations of the learned models' decisions add up: on the real models of
//! `sorter run --agent if --seed 1`, every pi decision's reasons sum to the logit
//! difference of the two options' MLN marginals, and every Phi binding's to the softmax's
//! log-ratio; explaining changes no decision.
// Test code: an unwrap that fails is a failed test, with its message.
#![allow(clippy::unwrap_used)]

use sorter::agent::{AgentKind, Controller, ModelWhy, SessionConfig, StepReport};
use sorter::domain::{Layout, StartMode};
use sorter::experiment::run_observed;
use sorter::instruct::{Contrast, PiForm};

fn logit(p: f64) -> f64 {
    (p / (1.0 - p)).ln()
}

/// Runs `episodes` after the six taught ones and hands every explained decision over.
fn explained(form: PiForm, episodes: u32, explain: bool) -> Vec<StepReport> {
    let mut config = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 1);
    config.pi_form = form;
    config.explain = explain;
    let mut reports = Vec::new();
    run_observed(config, episodes, &mut |_, _| {}, &mut |_, r| {
        if r.decision.is_some() {
            reports.push(r.clone());
        }
    })
    .unwrap();
    reports
}

/// The contrast of `controller` at this decision (every one must be explained).
fn contrast(r: &StepReport, controller: Controller) -> &Contrast {
    let why = r.why.as_ref().expect("explained");
    match why.models.iter().find(|(c, _)| *c == controller) {
        Some((_, ModelWhy::Mln(Ok(c)))) => c,
        other => panic!("{controller} not explained: {other:?}"),
    }
}

/// The reasons add up to the total they explain.
fn sums(c: &Contrast) {
    let total: f64 = c.reasons.iter().map(|r| r.value).sum();
    assert!((total - c.log_odds).abs() < 1e-9, "{c:?}");
}

/// The arbitration's probability of an option, as logged.
fn shown(r: &StepReport, controller: Controller, option: &str) -> f64 {
    let view = r.decision.as_ref().unwrap();
    let m = view
        .models
        .iter()
        .find(|m| m.controller == controller)
        .unwrap();
    m.distribution
        .iter()
        .find(|(a, _)| a.describe(&r.before) == option)
        .map(|(_, p)| *p)
        .unwrap()
}

#[test]
fn pi_reasons_sum_to_the_logit_difference_on_the_learned_models() {
    let reports = explained(PiForm::PerOption, 5, true);
    let mut checked = 0;
    for r in &reports {
        let c = contrast(r, Controller::Pi);
        sums(c);
        let Some(p_r) = c.p_runner_up else { continue };
        let exact = logit(c.p_chosen) - logit(p_r);
        // 1 - p loses digits as p nears 1: allow the rounding of the logit itself
        let tol = 1e-9 * (1.0 + 1.0 / (1.0 - c.p_chosen.max(p_r)));
        assert!((c.log_odds - exact).abs() < tol, "{c:?}");
        // the arbitration's normalised distribution keeps the ratio of the marginals
        let ratio = shown(r, Controller::Pi, &c.chosen)
            / shown(r, Controller::Pi, c.runner_up.as_ref().unwrap());
        assert!((ratio.ln() - (c.p_chosen / p_r).ln()).abs() < 1e-9, "{c:?}");
        checked += 1;
    }
    assert!(checked > 30, "{checked} pi decisions");
}

#[test]
fn phi_reasons_sum_to_the_softmax_log_ratio_on_the_learned_models() {
    let reports = explained(PiForm::PerOption, 3, true);
    assert!(!reports.is_empty());
    for r in &reports {
        let c = contrast(r, Controller::Phi);
        sums(c);
        let exact = (c.p_chosen / c.p_runner_up.unwrap()).ln();
        assert!((c.log_odds - exact).abs() < 1e-9, "{c:?}");
        assert!(c.p_chosen >= c.p_runner_up.unwrap());
    }
}

#[test]
fn the_gesture_form_s_reasons_sum_to_its_block_s_log_ratio() {
    for r in &explained(PiForm::Gesture, 3, true) {
        let c = contrast(r, Controller::Pi);
        sums(c);
        let exact = (c.p_chosen / c.p_runner_up.unwrap()).ln();
        assert!((c.log_odds - exact).abs() < 1e-9, "{c:?}");
    }
}

#[test]
fn explaining_changes_no_decision() {
    let key = |rs: Vec<StepReport>| -> Vec<String> {
        rs.iter()
            .map(|r| format!("{:?} {:?} {:?}", r.before, r.action, r.decision))
            .collect()
    };
    assert_eq!(
        key(explained(PiForm::PerOption, 5, true)),
        key(explained(PiForm::PerOption, 5, false))
    );
}

/// A session taught by a teacher who errs, run on alone with every decision explained live:
/// (episode, report) per step, and the session.
fn lived(episodes: u32) -> (sorter::agent::Session, Vec<(u32, StepReport)>) {
    lived_asking(episodes, 0)
}

/// As `lived`, the robot asking its teacher up to `ask_budget` questions.
fn lived_asking(
    episodes: u32,
    ask_budget: u32,
) -> (sorter::agent::Session, Vec<(u32, StepReport)>) {
    let mut config = SessionConfig::new(Layout::classic(), AgentKind::If, StartMode::Random, 3);
    config.teacher = sorter::instruct::TeacherKind::Noisy(0.3);
    config.explain = true;
    config.ask_budget = ask_budget;
    let mut s = sorter::agent::Session::new(config);
    let mut reports = Vec::new();
    while s.episode() < 6 + episodes {
        if s.needs_model_learning() {
            s.learn_models(&mut |_, _| {}).unwrap();
        }
        let episode = s.episode();
        reports.push((episode, s.step()));
    }
    (s, reports)
}

#[test]
fn replaying_an_episode_reproduces_the_live_run_and_its_explanations() {
    let (s, reports) = lived(40);
    assert!(
        s.learnings() > 1,
        "the test wants relearnings between episodes"
    );
    let mut explained = 0;
    for episode in 0..s.episode() {
        let trace = s.trace(episode).expect("every episode is recorded");
        let live: Vec<&StepReport> = reports
            .iter()
            .filter(|(e, _)| *e == episode)
            .map(|(_, r)| r)
            .collect();
        let replayed = trace.replay();
        assert_eq!(replayed.len(), live.len(), "episode {episode}");
        for (k, (r, l)) in replayed.iter().zip(&live).enumerate() {
            let at = format!("episode {episode} step {k}");
            assert_eq!(r.before, l.before, "{at}");
            assert_eq!(r.after, l.outcome.state, "{at}");
            assert_eq!(r.step.action, l.action, "{at}");
            assert_eq!(r.step.chosen_by, l.chosen_by, "{at}");
            assert_eq!(r.reward, l.outcome.reward, "{at}");
            assert_eq!(r.step.tau, l.outcome.tau, "{at}");
            assert_eq!(r.step.decision, l.decision, "{at}");
            // the explanation, recomputed with the models and Q-values of that moment
            // (the models were relearned since), is the one given live
            assert_eq!(s.explain_replayed(r), l.why, "{at}");
            explained += usize::from(l.why.is_some());
        }
        let row = &s.history()[episode as usize];
        let ret: f64 = replayed.iter().map(|r| r.reward).sum();
        assert_eq!(ret, row.ret, "episode {episode}'s return");
        let wrong = replayed.iter().filter(|r| r.wrong_drop).count() as u32;
        assert_eq!(wrong, row.wrong_drops, "episode {episode}'s wrong drops");
    }
    assert!(explained > 300, "{explained} decisions explained");
    // the taught episodes hold the teacher's gestures, wrong drops among them
    let taught = s.trace(0).unwrap();
    assert!(taught.steps.iter().all(|t| t.gesture.is_some()));
    assert!(
        (0..6).any(|e| s.trace(e).unwrap().replay().iter().any(|r| r.wrong_drop)),
        "the erring teacher's wrong drops are replayable"
    );
}

#[test]
fn replays_survive_a_save_exactly() {
    let (s, _) = lived(12);
    let text = sorter::save::to_toml(&s);
    let dir = std::env::temp_dir().join(format!("sorter-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.toml");
    sorter::save::write(&path, &text).unwrap();
    let loaded = sorter::save::load(&path).unwrap();
    assert_eq!(
        sorter::save::to_toml(&loaded),
        text,
        "save, load, save: same bytes"
    );
    assert_eq!(loaded.traces(), s.traces());
    assert_eq!(loaded.current_trace(), s.current_trace());
    let last = s.traces().back().unwrap();
    for r in &last.replay() {
        assert_eq!(loaded.explain_replayed(r), s.explain_replayed(r));
    }
    // a replay line that breaks the room's rules is refused with its place
    let first = "steps = [\n    \"teacher ";
    let at = text.find(first).unwrap() + first.len();
    let bad = format!("{}9{}", &text[..at], &text[at + 1..]);
    sorter::save::write(&path, &bad).unwrap();
    let Err(e) = sorter::save::load(&path) else {
        panic!("a bad replay line was read")
    };
    let e = e.to_string();
    assert!(
        e.contains(&format!(
            ":{}: replays[0].steps[0]",
            text[..at].lines().count()
        )) && e.contains("expected an option"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_robots_questions_survive_a_save_in_its_replays() {
    let (s, reports) = lived_asking(30, 12);
    let asked: Vec<_> = reports.iter().flat_map(|(_, r)| &r.questions).collect();
    assert!(
        asked.iter().any(|q| q.pictured) && asked.iter().any(|q| !q.pictured),
        "the test wants questions of both kinds: {asked:?}"
    );
    let in_traces: usize = (s.traces().iter())
        .flat_map(|t| &t.steps)
        .map(|t| t.questions.len())
        .sum();
    assert_eq!(
        in_traces,
        asked.len(),
        "every question is in its episode's trace"
    );
    let text = sorter::save::to_toml(&s);
    assert!(
        text.contains(" k=here:"),
        "a question about the robot's own state"
    );
    let dir = std::env::temp_dir().join(format!("sorter-asked-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.toml");
    sorter::save::write(&path, &text).unwrap();
    let loaded = sorter::save::load(&path).unwrap();
    assert_eq!(loaded.traces(), s.traces());
    assert_eq!(sorter::save::to_toml(&loaded), text);
    // a question about an option the room does not allow there is refused at its line
    let at = text.find(" k=here:").unwrap() + " k=here:".len();
    let bad = format!("{}99{}", &text[..at], &text[at..]);
    sorter::save::write(&path, &bad).unwrap();
    let Err(e) = sorter::save::load(&path) else {
        panic!("a bad question was read")
    };
    let e = e.to_string();
    assert!(
        e.contains(&format!(":{}: replays[", text[..at].lines().count()))
            && e.contains("expected an option index below"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
