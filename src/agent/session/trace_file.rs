//! An episode's trace to and from its form in a session file: the start state as a table,
//! then one line per step, `chooser option tau` followed by `key=value` fields:
//! `g=` the teacher's gesture (a thing's name, `pickup` or `drop`), `m=` the models'
//! version, `q=` the Q-values in play (`option:value:visits,...`), `d=` the arbitration
//! (`tie:vetoed|model:confidence:proposal:option/p;...|...`), `k=` the robot's questions
//! (`where:option:answer,...`: `here` or the thing a pictured Goto goes to, the option in
//! doubt, the answer's word as `g=` writes it or `-` when the robot was let decide).
//! Options are indices (`Action::index`); numbers are written so that they read back
//! exactly.

use super::file::{Bulk, Invalid, Lines, ReplayFile, SessionFile, number};
use super::resume::{each_of, state_file, state_of};
use super::{Controller, DecisionView, EpisodeTrace, ModelView, Question, TraceStep};
use crate::domain::{Action, ActionSet, Layout, State, apply};
use crate::instruct::{Instruction, Spoken, pi_reading};
use std::fmt::Write;

pub(super) fn trace_file(t: &EpisodeTrace) -> ReplayFile {
    ReplayFile {
        episode: t.episode,
        start: state_file(&t.start),
        steps: replay_lines(t),
    }
}

/// Each step's line, in order.
pub(super) fn replay_lines(t: &EpisodeTrace) -> Vec<String> {
    t.replay()
        .iter()
        .map(|r| step_line(r.step, &r.before))
        .collect()
}

fn step_line(s: &TraceStep, before: &State) -> String {
    let mut line = format!("{} {} {}", s.chosen_by, s.action.index(), s.tau);
    if let Some(g) = s.gesture {
        let _ = write!(line, " g={}", gesture_word(before, g));
    }
    if let Some(m) = s.models {
        let _ = write!(line, " m={m}");
    }
    if !s.q.is_empty() {
        let q: Vec<String> =
            s.q.iter()
                .map(|(a, v, n)| format!("{}:{v}:{n}", a.index()))
                .collect();
        let _ = write!(line, " q={}", q.join(","));
    }
    if let Some(d) = &s.decision {
        let _ = write!(line, " d={}:{}", u8::from(d.tie), d.vetoed.0);
        for m in &d.models {
            let dist: Vec<String> = m
                .distribution
                .iter()
                .map(|(a, p)| format!("{}/{p}", a.index()))
                .collect();
            let _ = write!(
                line,
                "|{}:{}:{}:{}",
                m.controller,
                m.confidence,
                m.proposal.index(),
                dist.join(";")
            );
        }
    }
    if !s.questions.is_empty() {
        let asked: Vec<String> = (s.questions.iter())
            .map(|q| question_field(q, before))
            .collect();
        let _ = write!(line, " k={}", asked.join(","));
    }
    line
}

/// A gesture as a step's line writes it: the thing pointed at's name, or the word.
fn gesture_word(at: &State, g: Instruction) -> String {
    match g {
        Instruction::Point(x) => at.thing_name(x),
        Instruction::Say(Spoken::Pickup) => "pickup".into(),
        Instruction::Say(Spoken::Drop) => "drop".into(),
    }
}

/// One question of a step, `where:option:answer`: where is `here` for the robot's own
/// state, else the thing whose Goto from `before` leads to the pictured state.
fn question_field(q: &Question, before: &State) -> String {
    let place = if q.pictured {
        (before.admissible().iter())
            .find_map(|a| match a {
                Action::Goto(x) if apply(before, a).0 == q.at => Some(before.thing_name(x)),
                _ => None,
            })
            .expect("a pictured state is one Goto away")
    } else {
        "here".to_string()
    };
    let answer = q
        .answer
        .map_or_else(|| "-".to_string(), |g| gesture_word(&q.at, g));
    format!("{place}:{}:{answer}", q.about.index())
}

/// The finished episodes' traces a file holds, and the episode in progress's, checked
/// against the progress (finished episodes in order; the one in progress as far as it
/// went). A save from before replays has none: its episode in progress is recorded from
/// its start, `room`, if it has not begun.
pub(super) fn replays_of(
    f: &SessionFile,
    bulk: &Bulk<'_>,
    layout: &Layout,
    versions: u32,
    room: State,
) -> Result<(Vec<EpisodeTrace>, Option<EpisodeTrace>), Invalid> {
    let p = &f.progress;
    let traces = each_of(&f.replays, "replays", |k, r, at| {
        trace_of(r, bulk.steps(Some(k), r), layout, versions, at)
    })?;
    if p.replays_dropped > p.episode {
        return Err(Invalid::new(
            "progress.replays_dropped",
            format!(
                "expected at most the episodes finished ({}), found {}",
                p.episode, p.replays_dropped
            ),
        ));
    }
    let out_of_order = |i: usize| {
        traces[i].episode >= p.episode
            || traces[i].episode < p.replays_dropped
            || (i > 0 && traces[i].episode <= traces[i - 1].episode)
    };
    if let Some(i) = (0..traces.len()).find(|&i| out_of_order(i)) {
        return Err(Invalid::new(
            &format!("replays[{i}].episode"),
            format!(
                "expected finished episodes in order (from {}, the first whose replay is kept, to below {}), found {}",
                p.replays_dropped, p.episode, traces[i].episode
            ),
        ));
    }
    let trace = f
        .replay_so_far
        .as_ref()
        .map(|r| trace_of(r, bulk.steps(None, r), layout, versions, "replay_so_far"))
        .transpose()?
        .or_else(|| (p.steps_in_episode == 0).then(|| EpisodeTrace::new(p.episode, room)));
    if let Some(t) = &trace
        && (t.episode != p.episode || t.steps.len() != p.steps_in_episode as usize)
    {
        return Err(Invalid::new(
            "replay_so_far",
            format!(
                "expected the episode in progress ({}, {} steps so far), found episode {} with {} steps",
                p.episode,
                p.steps_in_episode,
                t.episode,
                t.steps.len()
            ),
        ));
    }
    Ok((traces, trace))
}

/// The trace a file holds (its steps `steps`, from the file or read straight from its
/// text), every step checked against the room's rules: each option admissible where it
/// was taken, each gesture reading as its option, each model version one of the `models`
/// the session kept.
fn trace_of(
    f: &ReplayFile,
    steps: Lines<'_>,
    layout: &Layout,
    models: u32,
    key: &str,
) -> Result<EpisodeTrace, Invalid> {
    let start = state_of(&f.start, layout, &format!("{key}.start"))?;
    let mut trace = EpisodeTrace::new(f.episode, start);
    let mut state = start;
    trace.steps.reserve_exact(steps.len());
    for (i, line) in steps.iter().enumerate() {
        let at = format!("{key}.steps[{i}]");
        let step = Line {
            text: line,
            at: &at,
            state: &state,
            layout,
        }
        .step(models)?;
        state = apply(&state, step.action).0;
        trace.steps.push(step);
    }
    Ok(trace)
}

/// One step's line being read, with the room it was taken in.
struct Line<'a> {
    text: &'a str,
    at: &'a str,
    state: &'a State,
    layout: &'a Layout,
}

impl Line<'_> {
    fn bad(&self, what: &str, found: &str) -> Invalid {
        Invalid::new(self.at, format!("expected {what}, found `{found}`"))
    }

    fn step(&self, models: u32) -> Result<TraceStep, Invalid> {
        if self.state.is_done() {
            return Err(Invalid::new(
                self.at,
                "expected no more steps: every object was sorted before this one",
            ));
        }
        let mut words = self.text.split_whitespace();
        let mut next = |what: &str| words.next().ok_or_else(|| self.bad(what, self.text));
        let chosen_by = self.controller(next("who chose, the option and its time")?)?;
        let action = self.admissible(next("the option's index")?)?;
        let tau = self.number(next("the option's time")?, "the option's time")?;
        let mut step = TraceStep {
            action,
            chosen_by,
            tau,
            gesture: None,
            decision: None,
            q: Vec::new(),
            models: None,
            questions: Vec::new(),
        };
        for field in words {
            let (name, value) = field
                .split_once('=')
                .ok_or_else(|| self.bad("a field `name=value`", field))?;
            match name {
                "g" => step.gesture = Some(self.gesture(value, action)?),
                "m" => {
                    let v: u32 = self.number(value, "a models version")?;
                    if v >= models {
                        return Err(Invalid::new(
                            self.at,
                            format!(
                                "expected a models version below {models} (the models the save keeps), found {v}"
                            ),
                        ));
                    }
                    step.models = Some(v);
                }
                "q" => step.q = self.q_values(value)?,
                "d" => step.decision = Some(self.decision(value, chosen_by)?),
                "k" => step.questions = self.questions(value)?,
                _ => return Err(self.bad("a field g, m, q, d or k", field)),
            }
        }
        if (chosen_by == Controller::Teacher) != step.gesture.is_some() {
            return Err(Invalid::new(
                self.at,
                "expected a gesture (g=) exactly on the teacher's steps",
            ));
        }
        Ok(step)
    }

    fn number<T: std::str::FromStr>(&self, s: &str, what: &str) -> Result<T, Invalid> {
        number(s, self.at, what)
    }

    fn controller(&self, s: &str) -> Result<Controller, Invalid> {
        [
            Controller::Teacher,
            Controller::Pi,
            Controller::Phi,
            Controller::Q,
        ]
        .into_iter()
        .find(|c| c.to_string() == s)
        .ok_or_else(|| self.bad("teacher, pi, Phi or Q", s))
    }

    fn option(&self, s: &str) -> Result<Action, Invalid> {
        let n = 2 + self.layout.n_things();
        s.parse::<usize>()
            .ok()
            .filter(|&i| i < n)
            .map(Action::from_index)
            .ok_or_else(|| self.bad(&format!("an option index below {n}"), s))
    }

    fn admissible(&self, s: &str) -> Result<Action, Invalid> {
        let a = self.option(s)?;
        if self.state.admissible().contains(a) {
            Ok(a)
        } else {
            Err(self.bad(
                "an option admissible in the room at this step",
                &a.describe(self.state),
            ))
        }
    }

    fn gesture(&self, s: &str, action: Action) -> Result<Instruction, Invalid> {
        let g = self.word(self.state, s)?;
        if pi_reading(self.state, g) != Some(action) {
            return Err(self.bad(
                &format!("a gesture that reads as {}", action.describe(self.state)),
                s,
            ));
        }
        Ok(g)
    }

    /// A gesture's word at `at`: a thing's name, `pickup` or `drop`.
    fn word(&self, at: &State, s: &str) -> Result<Instruction, Invalid> {
        Ok(match s {
            "pickup" => Instruction::Say(Spoken::Pickup),
            "drop" => Instruction::Say(Spoken::Drop),
            name => Instruction::Point(
                (at.thing_named(name))
                    .ok_or_else(|| self.bad("a thing's name, pickup or drop", name))?,
            ),
        })
    }

    /// A step's questions (`k=`), each about an option admissible where it was asked,
    /// answered by a gesture with a reading there, or not answered (`-`).
    fn questions(&self, s: &str) -> Result<Vec<Question>, Invalid> {
        s.split(',')
            .map(|entry| {
                let mut parts = entry.split(':');
                let (Some(place), Some(about), Some(answer), None) =
                    (parts.next(), parts.next(), parts.next(), parts.next())
                else {
                    return Err(self.bad("where:option:answer", entry));
                };
                let (at, pictured) = match place {
                    "here" => (*self.state, false),
                    name => {
                        let to = (self.state.thing_named(name))
                            .filter(|&x| self.state.admissible().contains(Action::Goto(x)))
                            .ok_or_else(|| {
                                self.bad("here or a thing the robot could go to", name)
                            })?;
                        (apply(self.state, Action::Goto(to)).0, true)
                    }
                };
                let about = self.option(about)?;
                if !at.admissible().contains(about) {
                    return Err(self.bad("an option admissible where it was asked", entry));
                }
                let answer = match answer {
                    "-" => None,
                    word => {
                        let g = self.word(&at, word)?;
                        if pi_reading(&at, g).is_none() {
                            return Err(self.bad("a gesture that reads as an option", entry));
                        }
                        Some(g)
                    }
                };
                Ok(Question {
                    about,
                    answer,
                    at,
                    pictured,
                })
            })
            .collect()
    }

    fn q_values(&self, s: &str) -> Result<Vec<(Action, f64, u32)>, Invalid> {
        s.split(',')
            .map(|entry| {
                let mut parts = entry.split(':');
                match (parts.next(), parts.next(), parts.next(), parts.next()) {
                    (Some(a), Some(v), Some(n), None) => Ok((
                        self.option(a)?,
                        self.number(v, "a Q-value")?,
                        self.number(n, "a count of updates")?,
                    )),
                    _ => Err(self.bad("option:value:visits", entry)),
                }
            })
            .collect()
    }

    fn decision(&self, s: &str, chosen_by: Controller) -> Result<DecisionView, Invalid> {
        let mut parts = s.split('|');
        let head = parts.next().unwrap_or_default();
        let (tie, vetoed) = head
            .split_once(':')
            .ok_or_else(|| self.bad("tie:vetoed", head))?;
        let tie = match tie {
            "0" => false,
            "1" => true,
            _ => return Err(self.bad("0 or 1 for a tie", tie)),
        };
        let vetoed = ActionSet(self.number(vetoed, "the vetoed options' bits")?);
        let models = parts
            .map(|m| self.model(m))
            .collect::<Result<Vec<_>, _>>()?;
        // the winner is the step's chooser: every decided option is the winner's
        let winner = models
            .iter()
            .map(|m| m.controller)
            .find(|&c| c == chosen_by)
            .ok_or_else(|| self.bad(&format!("{chosen_by}'s view among the models"), s))?;
        Ok(DecisionView {
            winner,
            tie,
            models,
            vetoed,
        })
    }

    fn model(&self, s: &str) -> Result<ModelView, Invalid> {
        let parts: Vec<&str> = s.split(':').collect();
        let [c, confidence, proposal, dist] = parts[..] else {
            return Err(self.bad("model:confidence:proposal:distribution", s));
        };
        let distribution = dist
            .split(';')
            .filter(|e| !e.is_empty())
            .map(|e| {
                let (a, p) = e
                    .split_once('/')
                    .ok_or_else(|| self.bad("option/probability", e))?;
                Ok((self.option(a)?, self.number(p, "a probability")?))
            })
            .collect::<Result<Vec<_>, Invalid>>()?;
        Ok(ModelView {
            controller: self.controller(c)?,
            distribution,
            confidence: self.number(confidence, "a confidence")?,
            proposal: self.option(proposal)?,
        })
    }
}
