//! Did the structure search find the colour rule? `sorter experiment table1` scores the
//! learned pi model against the Sorter Domain's rule on a fixed set of reachable states
//! where the robot carries an object: Drop exactly at a basket of the carried object's
//! colour, and otherwise Goto such a basket. Scored after the teaching (the first models),
//! after the first `PROBE_EPISODE` episodes alone (what a demonstration's audience sees)
//! and at the end of the run (after relearning from the rewards and the answers).

use super::series::with_interval;
use super::stats::mean_ci;
use crate::agent::{Session, VETO_BELOW, top_two};
use crate::domain::{Action, Layout, StartSampler, State, apply};
use crate::instruct::{Models, oracle_action};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write;

/// States scored per model set.
pub const PROBE_STATES: usize = 2000;
/// The probe states do not depend on the run's seed: every seed is scored on the same.
const PROBE_SEED: u64 = 99;
/// The episodes alone after which the models are scored a second time (the end of the
/// run when it is shorter).
pub const PROBE_EPISODE: u32 = 50;

/// Reachable states where the robot carries an object, each from a fresh random start:
/// a random number of the oracle's options, then (half the time) one random Goto, so that
/// the robot stands at right baskets, wrong baskets and objects' places alike.
pub fn probe_states(layout: &Layout, n: usize) -> Vec<State> {
    let mut rng = ChaCha8Rng::seed_from_u64(PROBE_SEED);
    let sampler = StartSampler::new(layout);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let mut s = sampler.draw(&mut rng);
        for _ in 0..rng.random_range(0..3 * layout.n_things()) {
            if s.is_done() {
                break;
            }
            s = apply(&s, oracle_action(&s, layout)).0;
        }
        if rng.random_bool(0.5) && !s.is_done() {
            let gotos: Vec<Action> = s
                .admissible()
                .iter()
                .filter(|a| matches!(a, Action::Goto(_)))
                .collect();
            if !gotos.is_empty() {
                s = apply(&s, gotos[rng.random_range(0..gotos.len())]).0;
            }
        }
        if s.carrying().is_some() {
            out.push(s);
        }
    }
    out
}

/// `b` is a basket of the carried object's colour.
fn right_basket(s: &State, b: crate::domain::Thing) -> bool {
    s.is_basket(b) && s.carrying().is_some_and(|o| s.colour(o) == s.colour(b))
}

/// How one model set decides at the probe states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RuleScore {
    /// At a basket of the carried object's colour: the pi model's top option is Drop.
    pub drops_at_right: f64,
    /// At a basket of another colour: the pi model's top option is not Drop.
    pub holds_at_wrong: f64,
    /// The same once the options the critics veto (P(right) below `VETO_BELOW`) are
    /// struck out, as the robot does under `critic`.
    pub holds_at_wrong_with_critics: f64,
    /// Where the robot picked the object up (the only place a clean teacher goes to a
    /// basket from): the top option is Goto a basket of the carried object's colour.
    pub goto_right_from_pickup: f64,
    /// The same at any other object's place (after a detour no teacher shows).
    pub goto_right_after_detour: f64,
}

/// The model's top option, ties to the first as under the paper's measures.
fn top(d: &[(Action, f64)]) -> Option<Action> {
    top_two(d).0
}

/// The share of `hits` that are true (1 if there is none).
fn share(hits: &[bool]) -> f64 {
    if hits.is_empty() {
        return 1.0;
    }
    hits.iter().filter(|&&h| h).count() as f64 / hits.len() as f64
}

/// Scores `models` at `states` (states not carrying anything are skipped).
pub fn score(models: &Models, states: &[State]) -> RuleScore {
    let (mut at_right, mut at_wrong, mut at_wrong_c) = (vec![], vec![], vec![]);
    let (mut from_pickup, mut after_detour) = (vec![], vec![]);
    for s in states.iter().filter(|s| s.carrying().is_some()) {
        let out = models.outputs(s);
        let drops = top(&out.pi) == Some(Action::Drop);
        if right_basket(s, s.robot_at()) {
            at_right.push(drops);
            continue;
        }
        if s.is_basket(s.robot_at()) {
            at_wrong.push(!drops);
            let kept: Vec<(Action, f64)> = out
                .pi
                .iter()
                .copied()
                .filter(|(a, _)| !out.critic.iter().any(|(c, p)| c == a && *p < VETO_BELOW))
                .collect();
            at_wrong_c.push(kept.is_empty() || top(&kept) != Some(Action::Drop));
            continue;
        }
        let right = matches!(top(&out.pi), Some(Action::Goto(b)) if right_basket(s, b));
        if s.carrying() == Some(s.robot_at()) {
            from_pickup.push(right);
        } else {
            after_detour.push(right);
        }
    }
    RuleScore {
        drops_at_right: share(&at_right),
        holds_at_wrong: share(&at_wrong),
        holds_at_wrong_with_critics: share(&at_wrong_c),
        goto_right_from_pickup: share(&from_pickup),
        goto_right_after_detour: share(&after_detour),
    }
}

/// One seed's scores after the teaching, after `PROBE_EPISODE` episodes alone and at the
/// end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RuleOutcome {
    pub seed: u64,
    pub taught: RuleScore,
    pub early: RuleScore,
    pub end: RuleScore,
    pub learnings: u32,
    /// Whether the teaching could tell the colour rule from its look-alikes: some taught
    /// state has objects of two colours. When every object shares one colour, "a basket
    /// of the carried object's colour" and "a basket of some object's colour" label every
    /// taught example alike, and no search can choose between them from the data.
    pub informative: bool,
}

/// Whether any taught state holds objects of two colours (see `RuleOutcome::informative`).
pub(super) fn teaching_is_informative(session: &Session) -> bool {
    session.training_data().pi.iter().any(|e| {
        let mut colours = e.state.objects().map(|o| e.state.colour(o));
        colours
            .next()
            .is_some_and(|first| colours.any(|c| c != first))
    })
}

/// The Markdown table: a row after the teaching, one after `PROBE_EPISODE` episodes alone
/// and one at the end.
pub fn rules_markdown(outcomes: &[RuleOutcome]) -> String {
    let mut out = String::from(
        "| models | seeds | Drop at a right basket (pi) | no Drop at a wrong basket (pi) | no Drop at a wrong basket (pi and critics) | seeds never dropping wrong (pi and critics) | from the pickup, Goto a right basket (pi) | seeds always going right from the pickup (pi) | of the seeds taught objects of two colours | after a detour, Goto a right basket (pi) | model learnings per run |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    let early_label = format!("after {PROBE_EPISODE} episodes alone");
    for (label, pick) in [
        (
            "after the teaching",
            (|o: &RuleOutcome| o.taught) as fn(&RuleOutcome) -> RuleScore,
        ),
        (&early_label, |o: &RuleOutcome| o.early),
        ("at the end of the run", |o: &RuleOutcome| o.end),
    ] {
        let scores: Vec<RuleScore> = outcomes.iter().map(pick).collect();
        let col = |f: &dyn Fn(&RuleScore) -> f64| {
            let (m, h) = mean_ci(&scores.iter().map(f).collect::<Vec<_>>());
            format!("{}%", with_interval(100.0 * m, 100.0 * h, scores.len(), 1))
        };
        let all = |f: &dyn Fn(&RuleScore) -> f64| scores.iter().filter(|s| f(s) == 1.0).count();
        let informative: Vec<_> = outcomes.iter().filter(|o| o.informative).collect();
        let informative_right = informative
            .iter()
            .filter(|o| pick(o).goto_right_from_pickup == 1.0)
            .count();
        let per_run: Vec<f64> = outcomes.iter().map(|o| f64::from(o.learnings)).collect();
        let learnings = super::report::learnings_cell(&per_run);
        let _ = writeln!(
            out,
            "| {label} | {} | {} | {} | {} | {} | {} | {} | {informative_right} of {} | {} | {learnings} |",
            scores.len(),
            col(&|s| s.drops_at_right),
            col(&|s| s.holds_at_wrong),
            col(&|s| s.holds_at_wrong_with_critics),
            all(&|s| s.holds_at_wrong_with_critics),
            col(&|s| s.goto_right_from_pickup),
            all(&|s| s.goto_right_from_pickup),
            informative.len(),
            col(&|s| s.goto_right_after_detour),
        );
    }
    out
}

/// A clause of weight `weight` that makes Goto(b) likelier when b's colour equals the
/// carried object's (see `is_colour_clause`).
pub fn is_colour_rule(weight: f64, clause: &str) -> bool {
    is_colour_clause("GotoBasket", weight, clause)
}

/// A clause of the MLN of `target` (`GotoBasket` or `Drop`) that links its option to the
/// basket's colour being the carried object's: the target atom positive, `!Carrying(y)`,
/// and over the basket x and y either `!colorequal` in a clause of positive weight (the
/// option likelier where the colours agree) or `colorequal` in one of negative weight
/// (the option unlikelier where they differ). The basket is the target's argument for
/// `GotoBasket(x)`, and for the argument-less `Drop` the thing the robot is at
/// (`!Botat(x)`).
pub fn is_colour_clause(target: &str, weight: f64, clause: &str) -> bool {
    let colour_literal = if weight < 0.0 {
        "colorequal"
    } else {
        "!colorequal"
    };
    let literals: Vec<&str> = clause.split(" v ").map(str::trim).collect();
    let args = |lit: &str, name: &str| -> Option<Vec<String>> {
        let inner = lit
            .strip_prefix(name)?
            .strip_prefix('(')?
            .strip_suffix(')')?;
        Some(inner.split(',').map(|a| a.trim().to_string()).collect())
    };
    let baskets: Vec<String> = if target == "Drop" {
        if !literals.contains(&"Drop") {
            return false;
        }
        (literals.iter())
            .filter_map(|l| Some(args(l, "!Botat")?.remove(0)))
            .collect()
    } else {
        (literals.iter())
            .filter_map(|l| Some(args(l, target)?.remove(0)))
            .collect()
    };
    baskets.iter().any(|x| {
        (literals.iter())
            .filter_map(|l| args(l, "!Carrying"))
            .any(|carried| {
                let y = &carried[0];
                (literals.iter())
                    .filter_map(|l| args(l, colour_literal))
                    .any(|pair| {
                        (pair[0] == *x && pair[1] == *y) || (pair[0] == *y && pair[1] == *x)
                    })
            })
    })
}

/// Per seed, the colour clauses of its Drop and GotoBasket MLNs at the end of the run
/// with their weights (a dash where none was learned): the rules as the models state them.
pub fn colour_clauses_markdown(ends: &[(u64, &super::suite::Formulas)]) -> String {
    let mut out = String::from(
        "| seed | Drop: colour clauses at the end (weight) | GotoBasket: colour clauses at the end (weight) |\n| --- | --- | --- |\n",
    );
    for (seed, formulas) in ends {
        let cell = |target: &str| {
            let found: Vec<String> = (formulas.iter())
                .filter(|(title, _)| title == target)
                .flat_map(|(_, fs)| fs.iter())
                .filter(|(w, text)| is_colour_clause(target, *w, text))
                .map(|(w, text)| format!("`{text}` ({w:.2})"))
                .collect();
            if found.is_empty() {
                "-".to_string()
            } else {
                found.join(", ")
            }
        };
        let _ = writeln!(
            out,
            "| {seed} | {} | {} |",
            cell("Drop"),
            cell("GotoBasket")
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Colour, Thing};

    fn taught_from_one_start(seed: u64) -> Session {
        use crate::agent::AgentKind;
        use crate::domain::StartMode;
        let config = crate::agent::SessionConfig::new(
            Layout::classic(),
            AgentKind::If,
            StartMode::Blocks(200),
            seed,
        );
        let mut session = Session::new(config);
        while !session.needs_model_learning() {
            session.run_episode();
        }
        session
    }

    #[test]
    fn teaching_from_objects_of_one_colour_cannot_show_the_colour_rule() {
        // seed 3's one start: O1, O2, O3 all red (and baskets red, red, blue)
        let one = taught_from_one_start(3);
        let first = one.training_data().pi[0].state;
        assert!(
            first
                .objects()
                .all(|o| first.colour(o) == first.colour(Thing(0)))
        );
        assert!(!teaching_is_informative(&one));
        // seed 4's: green, blue, green
        assert!(teaching_is_informative(&taught_from_one_start(4)));
    }

    #[test]
    fn probe_states_carry_at_right_baskets_wrong_baskets_and_elsewhere() {
        let layout = Layout::classic();
        let states = probe_states(&layout, 300);
        assert_eq!(states.len(), 300);
        assert!(states.iter().all(|s| s.carrying().is_some()));
        // both kinds of place: at a basket (right or wrong) and at an object's position
        assert!(states.iter().any(|s| right_basket(s, s.robot_at())));
        assert!(
            states
                .iter()
                .any(|s| s.is_basket(s.robot_at()) && !right_basket(s, s.robot_at()))
        );
        assert!(states.iter().any(|s| s.carrying() == Some(s.robot_at())));
        assert!(
            states
                .iter()
                .any(|s| !s.is_basket(s.robot_at()) && s.carrying() != Some(s.robot_at()))
        );
        assert_eq!(states, probe_states(&layout, 300));
    }

    #[test]
    fn the_right_basket_is_the_carried_object_s_colour() {
        let c = Colour;
        let pos = [0, 1, 2, 3, 4, 5];
        let s = State::new(3, 3, &[c(0), c(1), c(2), c(1), c(0), c(2)], &pos, Thing(0));
        let s = apply(&s, Action::Pickup).0;
        // O1 is colour 0; B2 (thing 4) is colour 0
        assert!(right_basket(&s, Thing(4)));
        assert!(!right_basket(&s, Thing(3)));
        assert!(!right_basket(&s, Thing(1)));
    }

    #[test]
    fn the_colour_rule_by_its_literals() {
        assert!(is_colour_rule(
            4.0,
            "GotoBasket(a) v isObject(a) v !colorequal(a,b) v !Carrying(b)"
        ));
        assert!(is_colour_rule(
            4.0,
            "!Carrying(b) v !colorequal(b,a) v GotoBasket(a)"
        ));
        // some object's colour, not the carried one's
        assert!(!is_colour_rule(
            4.0,
            "GotoBasket(a) v !colorequal(a,b) v !isObject(b)"
        ));
        assert!(!is_colour_rule(
            4.0,
            "!GotoBasket(a) v !colorequal(a,b) v !Carrying(b)"
        ));
        assert!(!is_colour_rule(
            4.0,
            "GotoBasket(a) v !colorequal(c,b) v !Carrying(b)"
        ));
        // the same rule from the other side: a Goto to a basket of another colour unlikely
        assert!(is_colour_rule(
            -4.0,
            "GotoBasket(a) v colorequal(a,b) v !Carrying(b)"
        ));
        assert!(!is_colour_rule(
            4.0,
            "GotoBasket(a) v colorequal(a,b) v !Carrying(b)"
        ));
        // the Drop rule: at the basket x the robot is at, of the carried y's colour
        assert!(is_colour_clause(
            "Drop",
            4.0,
            "Drop v !colorequal(a,b) v !Carrying(a) v !Botat(b)"
        ));
        assert!(!is_colour_clause(
            "Drop",
            4.0,
            "Drop v !Carrying(a) v Botat(a) v !colorequal(a,b)"
        ));
        assert!(!is_colour_clause(
            "Drop",
            4.0,
            "!Drop v !colorequal(a,b) v !Carrying(a) v !Botat(b)"
        ));
    }
}
