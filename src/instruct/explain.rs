//! Why the instruction models rate one option (or thing) above another, in words.
//!
//! Per-option pi (the paper's section 5: one MLN per option kind, the option scored by its
//! target atom's marginal p): each p is a logistic of its atom's clause sum
//! (`CompiledQuery::explain`), so logit(p_chosen) - logit(p_runner_up) is exactly the sum
//! of w_i (dn_i(chosen) - dn_i(runner-up)) over the formulas. Two options of one kind share
//! an MLN and their formulas are netted; options of two kinds come from two MLNs, and the
//! runner-up's contributions enter negated. The arbitration's distribution divides each p
//! by their sum (`normalise`), so its log-ratio is log p - log p', not this logit
//! difference: the explanation is of the MLN's log-odds, which the issue asks for. The
//! gesture form and the Phi binding are functional blocks (`Point(thing!)`,
//! `Attend(thing!)`): there the contrast is the softmax's log P(x) / P(y).

use super::evidence::{action_atom, state_database};
use super::instruction::{Instruction, point_at};
use super::models::{LearnedMln, PhiBinding, PiForm, PiModel};
use crate::domain::{Action, State, Thing};
use crate::mln::{Contribution, Database, ExplainError, GroundAtom};
use std::fmt;

/// Why an instruction model's choice cannot be explained here.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContrastError {
    /// The engine refused (off the fast path, a hard formula decides, ...).
    #[error(transparent)]
    Engine(#[from] ExplainError),
    /// No learned MLN for the option's kind.
    #[error("cannot explain {0}: no model of its kind")]
    NoModel(String),
    /// A functional block with one value has nothing to compare it with.
    #[error("cannot explain {0}: no other value to compare it with")]
    Alone(String),
}

/// One formula's share of a contrast, positive when it favours the chosen value.
#[derive(Debug, Clone, PartialEq)]
pub struct Reason {
    /// The MLN it comes from: the option kind, `Point` or `Attend`.
    pub model: &'static str,
    /// Index of the formula in that MLN.
    pub formula: usize,
    pub weight: f64,
    /// w_i x (dn_i(chosen) - dn_i(runner-up)).
    pub value: f64,
    /// The facts that make one of its ground clauses count ("Carrying(O1) and
    /// colorequal(O1,B2)"; "by default" for a unit clause).
    pub because: String,
    /// The value it is about: `for Goto(B2)`, or `against Goto(B1)` for the runner-up's.
    pub about: String,
    /// Every grounding of it met compares a thing with itself (`colorequal(O1,O1)`); the
    /// words then leave that fact out (it holds of no state in particular).
    pub self_comparison: bool,
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {:+.2} {}",
            self.because,
            shown(self.value),
            self.about
        )
    }
}

/// A value as printed to two places: rounding noise (two equal sums differing in the last
/// bit) shows as +0.00, not -0.00.
fn shown(x: f64) -> f64 {
    if x.abs() < 0.005 { 0.0 } else { x }
}

/// The chosen value against the runner-up, with the reasons that add up to it.
#[derive(Debug, Clone, PartialEq)]
pub struct Contrast {
    pub chosen: String,
    /// None: the only admissible option (then its own log-odds is explained).
    pub runner_up: Option<String>,
    /// The MLN marginals compared (before any normalisation over options).
    pub p_chosen: f64,
    pub p_runner_up: Option<f64>,
    /// The sum of the reasons: logit(p_chosen) - logit(p_runner_up) per option,
    /// log P(x) / P(y) in a functional block.
    pub log_odds: f64,
    /// By decreasing |value|.
    pub reasons: Vec<Reason>,
}

impl Contrast {
    /// The `n` largest reasons that count (value not zero).
    pub fn top(&self, n: usize) -> impl Iterator<Item = &Reason> {
        self.reasons.iter().filter(|r| r.value != 0.0).take(n)
    }

    /// `Goto(B2) over Goto(B1) by +9.07`, or `Pickup at log-odds +2.10` alone.
    pub fn headline(&self) -> String {
        match &self.runner_up {
            Some(r) => format!("{} over {r} by {:+.2}", self.chosen, shown(self.log_odds)),
            None => format!("{} at log-odds {:+.2}", self.chosen, shown(self.log_odds)),
        }
    }
}

impl fmt::Display for Contrast {
    /// `Goto(B2) over Goto(B1) by +9.07: reason; reason; reason` (the top three).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.headline())?;
        let top: Vec<String> = self.top(3).map(Reason::to_string).collect();
        if !top.is_empty() {
            write!(f, ": {}", top.join("; "))?;
        }
        Ok(())
    }
}

/// A contribution placed on one side of a contrast, its value already signed that way.
struct Placed<'a> {
    model: &'static str,
    about: String,
    value: f64,
    contribution: &'a Contribution,
}

/// The facts that hold in a live ground clause: every literal but the query literal is
/// false, so its negation is what the world says; a thing compared with itself left out.
fn because(c: &Contribution) -> String {
    let facts: Vec<String> = c
        .literals
        .iter()
        .enumerate()
        .filter(|(k, (a, _))| *k != c.query_literal && !with_itself(a))
        .map(|(_, (a, pos))| {
            if *pos {
                format!("not {a}")
            } else {
                a.to_string()
            }
        })
        .collect();
    if facts.is_empty() {
        "by default".into()
    } else {
        facts.join(" and ")
    }
}

/// An atom of two or more arguments, all the same (`colorequal(O1,O1)`): a thing compared
/// with itself, true or false of every state alike.
fn with_itself(a: &crate::mln::GroundAtom) -> bool {
    a.args.len() > 1 && a.args.iter().all(|x| *x == a.args[0])
}

/// Whether a ground clause's facts (its literals but the query's) compare a thing with
/// itself.
fn compares_with_itself(c: &Contribution) -> bool {
    c.literals
        .iter()
        .enumerate()
        .any(|(k, (a, _))| k != c.query_literal && with_itself(a))
}

/// Nets the placed contributions per formula of each MLN (the paper's w_i dn_i), words
/// taken from the first grounding met that does not compare a thing with itself (else from
/// the first, that fact left out), sorted by decreasing |value|.
fn reasons(placed: &[Placed]) -> Vec<Reason> {
    let mut out: Vec<Reason> = Vec::new();
    for p in placed {
        let formula = p.contribution.formula;
        match out
            .iter_mut()
            .find(|r| r.model == p.model && r.formula == formula)
        {
            Some(r) => {
                r.value += p.value;
                if r.self_comparison && !compares_with_itself(p.contribution) {
                    r.self_comparison = false;
                    r.because = because(p.contribution);
                    r.about = p.about.clone();
                }
            }
            None => out.push(Reason {
                model: p.model,
                formula,
                weight: p.contribution.weight,
                value: p.value,
                because: because(p.contribution),
                about: p.about.clone(),
                self_comparison: compares_with_itself(p.contribution),
            }),
        }
    }
    out.sort_by(|a, b| b.value.abs().total_cmp(&a.value.abs()));
    out
}

fn contrast(
    chosen: String,
    runner_up: Option<String>,
    p: (f64, Option<f64>),
    placed: &[Placed],
) -> Contrast {
    let reasons = reasons(placed);
    Contrast {
        chosen,
        runner_up,
        p_chosen: p.0,
        p_runner_up: p.1,
        log_odds: placed.iter().map(|p| p.value).sum(),
        reasons,
    }
}

fn atom(pred: &str, args: Vec<String>) -> GroundAtom {
    GroundAtom {
        pred: pred.into(),
        args,
    }
}

impl LearnedMln {
    /// The marginal of one target atom (0 when the model has no such atom).
    fn marginal_of(&self, evidence: &Database, target: &GroundAtom) -> f64 {
        self.query()
            .marginals(evidence)
            .ok()
            .and_then(|m| m.into_iter().find(|(a, _)| a == target).map(|(_, p)| p))
            .unwrap_or(0.0)
    }
}

/// One option of a per-option contrast: its kind's MLN, its target atom, its name.
struct Side<'a> {
    mln: &'a LearnedMln,
    atom: GroundAtom,
    label: String,
}

impl PiModel {
    /// Why pi rates `chosen` above `runner_up` at `state` (see the module's doc); with no
    /// runner-up, the chosen option's own log-odds (per-option form).
    pub fn explain(
        &self,
        state: &State,
        chosen: Action,
        runner_up: Option<Action>,
    ) -> Result<Contrast, ContrastError> {
        let evidence = state_database(state).map_err(ExplainError::from)?;
        match self.form {
            PiForm::PerOption => self.explain_per_option(state, &evidence, chosen, runner_up),
            PiForm::Gesture => {
                let r = runner_up.ok_or_else(|| ContrastError::Alone(chosen.describe(state)))?;
                self.explain_gesture(state, &evidence, [chosen, r])
            }
        }
    }

    fn side(&self, state: &State, action: Action) -> Result<Side<'_>, ContrastError> {
        let (kind, args) = action_atom(state, action);
        let label = action.describe(state);
        let mln = self
            .kinds
            .iter()
            .find(|k| k.name == kind)
            .ok_or_else(|| ContrastError::NoModel(label.clone()))?;
        Ok(Side {
            mln,
            atom: atom(kind, args),
            label,
        })
    }

    /// logit(p_chosen) - logit(p_runner_up), each logit its own MLN's clause sum.
    fn explain_per_option(
        &self,
        state: &State,
        evidence: &Database,
        chosen: Action,
        runner_up: Option<Action>,
    ) -> Result<Contrast, ContrastError> {
        let c = self.side(state, chosen)?;
        let ce = c.mln.query().explain(evidence, &c.atom)?;
        let about = format!("for {}", c.label);
        let mut placed: Vec<Placed> =
            placed_from(c.mln.name, &about, 1.0, &ce.contributions).collect();
        let p_c = c.mln.marginal_of(evidence, &c.atom);
        let Some(r) = runner_up else {
            return Ok(contrast(c.label, None, (p_c, None), &placed));
        };
        let r = self.side(state, r)?;
        let re = r.mln.query().explain(evidence, &r.atom)?;
        let about = format!("against {}", r.label);
        placed.extend(placed_from(r.mln.name, &about, -1.0, &re.contributions));
        let p_r = r.mln.marginal_of(evidence, &r.atom);
        Ok(contrast(c.label, Some(r.label), (p_c, Some(p_r)), &placed))
    }

    /// log P(Point(x)) / P(Point(y)) of the gesture form's block, x and y the things the
    /// two options point at.
    fn explain_gesture(
        &self,
        state: &State,
        evidence: &Database,
        [chosen, r]: [Action; 2],
    ) -> Result<Contrast, ContrastError> {
        let label = chosen.describe(state);
        let mln = self
            .kinds
            .first()
            .ok_or_else(|| ContrastError::NoModel(label.clone()))?;
        let thing = |a: Action| match point_at(state, a) {
            Instruction::Point(x) => x,
            Instruction::Say(_) => state.robot_at(),
        };
        let labels = (label, r.describe(state));
        block_contrast(mln, state, evidence, (thing(chosen), thing(r)), labels)
    }
}

/// Contributions placed on one side, their values times `sign`.
fn placed_from<'a>(
    model: &'static str,
    about: &str,
    sign: f64,
    contributions: &'a [Contribution],
) -> impl Iterator<Item = Placed<'a>> {
    let about = about.to_string();
    contributions.iter().map(move |c| Placed {
        model,
        about: about.clone(),
        value: sign * c.value,
        contribution: c,
    })
}

/// log P(x) / P(y) in the functional block of `mln`'s target: the engine's ratio, each
/// contribution placed for x or against y by its query atom.
fn block_contrast(
    mln: &LearnedMln,
    state: &State,
    evidence: &Database,
    things: (Thing, Thing),
    labels: (String, String),
) -> Result<Contrast, ContrastError> {
    let x = atom(mln.name, vec![state.thing_name(things.0)]);
    let y = atom(mln.name, vec![state.thing_name(things.1)]);
    let e = mln.query().explain_ratio(evidence, &x, &y)?;
    let (for_x, against_y) = (format!("for {}", labels.0), format!("against {}", labels.1));
    let placed: Vec<Placed> = e
        .contributions
        .iter()
        .map(|c| {
            let on_x = c
                .literals
                .get(c.query_literal)
                .is_some_and(|(a, _)| *a == x);
            let about = if on_x { &for_x } else { &against_y };
            Placed {
                model: mln.name,
                about: about.clone(),
                value: c.value,
                contribution: c,
            }
        })
        .collect();
    let p = (
        mln.marginal_of(evidence, &x),
        Some(mln.marginal_of(evidence, &y)),
    );
    Ok(contrast(labels.0, Some(labels.1), p, &placed))
}

impl PhiBinding {
    /// Why the binding rates `chosen` above `runner_up`: log P(Attend(x)) / P(Attend(y)).
    pub fn explain(
        &self,
        state: &State,
        chosen: Thing,
        runner_up: Thing,
    ) -> Result<Contrast, ContrastError> {
        let evidence = state_database(state).map_err(ExplainError::from)?;
        let labels = (
            format!("Attend({})", state.thing_name(chosen)),
            format!("Attend({})", state.thing_name(runner_up)),
        );
        block_contrast(&self.model, state, &evidence, (chosen, runner_up), labels)
    }
}
