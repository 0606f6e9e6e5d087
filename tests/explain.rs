//! Explanations of the learned models' decisions add up: on the real models of
//! `sorter run --agent if --seed 1`, every pi decision's reasons sum to the logit
//! difference of the two options' MLN marginals, and every Phi binding's to the softmax's
//! log-ratio; explaining changes no decision.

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
