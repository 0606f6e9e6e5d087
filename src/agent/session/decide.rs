//! The deciding part of a session: each competing model's view of the state (its
//! distribution, proposal and confidence under the measure in use) and the arbitration
//! between them (Algorithm 1's post-training step).

use super::*;
use crate::agent::confidence::{Situation, proposal};

/// A model's distribution over the options and the updates behind it (`Evidence`).
type Given = (Vec<(Action, f64)>, Option<u32>);

impl Session {
    /// The arbitration at the current state, for display.
    pub fn decision_view(&mut self) -> Option<DecisionView> {
        let state = *self.env.state();
        (!state.is_done()).then(|| self.decide(&state))
    }

    /// Algorithm 1's post-training decision at `state`: every model's distribution, judged
    /// by the measure in force (which may first strike options out), its proposal and
    /// confidence, and the most confident model.
    pub(super) fn decide(&mut self, state: &State) -> DecisionView {
        let measure = self.config.confidence.measure();
        let key = state.key().0;
        // the same decision draws the same ties, whether it is shown first or not; only a
        // measure whose ties are drawn seeds a stream per decision
        let mut draws = measure.ties().draws().then(|| {
            let mut r = stream(self.config.seed, STREAM_TIES);
            r.set_word_pos(u128::from(self.stats.decisions) * 64);
            r
        });
        let given = self.instruction_distributions(state);
        let critic =
            self.models.is_some() && self.config.agent.controllers().contains(&Controller::Pi);
        let admissible = state.admissible();
        let mut at = Situation {
            key,
            admissible,
            q: &self.q,
            best_q: (admissible.iter())
                .map(|a| self.q.value(key, a))
                .fold(f64::NEG_INFINITY, f64::max),
            visits: self.q.state_visits(key),
            taken: self.tally.taken.get(&key).copied().unwrap_or_default(),
            critic: (self.outputs.get(&key))
                .filter(|_| critic)
                .map(|o| o.critic.as_slice()),
            allowed: admissible,
        };
        let vetoed = measure.vetoes(&at);
        at.allowed = allowed(admissible, vetoed);
        let mut models = Vec::with_capacity(3);
        for (c, given) in given {
            let (distribution, visits) = given.unwrap_or_else(|| {
                let d = (self.q).boltzmann(key, at.allowed, self.config.q_temperature);
                (d, Some(at.visits))
            });
            let distribution = measure.judged(c, distribution, &at);
            let Some(proposal) = proposal(&distribution, draws.as_mut()) else {
                continue;
            };
            models.push(ModelView {
                controller: c,
                confidence: measure.confidence(&distribution, &Evidence { visits }),
                distribution,
                proposal,
            });
        }
        let confidences: Vec<f64> = models.iter().map(|m| m.confidence).collect();
        let (i, tie) = match draws.as_mut() {
            Some(draws) => arbitrate_drawn(&confidences, draws),
            None => arbitrate(&confidences),
        };
        DecisionView {
            winner: models[i].controller,
            tie,
            models,
            vetoed,
        }
    }

    /// The competing models in the order that breaks ties, each with the distribution and
    /// evidence of an instruction model (None for the Q-learner, whose distribution is
    /// taken over the options the measure allows). An instruction model not learned yet
    /// does not compete. The models' outputs at `state` are cached on the way.
    fn instruction_distributions(&mut self, state: &State) -> Vec<(Controller, Option<Given>)> {
        let mut out = Vec::with_capacity(3);
        for &c in self.config.agent.controllers() {
            match c {
                Controller::Pi if self.models.is_some() => {
                    out.push((c, Some((self.pi_distribution(state), None))));
                }
                Controller::Phi if self.models.is_some() => {
                    out.push((c, Some(self.phi_distribution(state))));
                }
                Controller::Q => out.push((c, None)),
                _ => {}
            }
        }
        out
    }

    pub(super) fn model_outputs(&mut self, state: &State) -> &ModelOutputs {
        self.outputs_within_bound(state.key().0);
        let models = self.models.as_ref().expect("checked by caller");
        self.outputs
            .entry(state.key().0)
            .or_insert_with(|| models.outputs(state))
    }

    fn pi_distribution(&mut self, state: &State) -> Vec<(Action, f64)> {
        self.model_outputs(state).pi.clone()
    }

    fn binding_distribution(&mut self, state: &State) -> Vec<(Thing, f64)> {
        self.model_outputs(state).binding.clone()
    }

    pub(super) fn argmax_binding(&mut self, state: &State) -> Option<Thing> {
        self.models.as_ref()?;
        self.binding_distribution(state)
            .into_iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(t, _)| t)
    }

    /// Phi's distribution: each option judged where it is the attended thing's. At the
    /// projection onto x (`phi_key`: x, its colour, the carried object, the robot's
    /// place) the projected learner's softmax is a sound verdict only on the options that
    /// concern x (Goto(x), and Pickup or Drop when the robot stands at x): the outcome of
    /// any other option depends on things the projection leaves out, such as another
    /// basket's colour, so its value there mixes rooms that differ where it matters. An
    /// option's mass is therefore the sum over bindings x it concerns of P(Attend(x)) times
    /// the softmax's share of it at (s projected onto x), normalised over the options; the
    /// mass the softmaxes gave to options not concerning their x follows these verdicts.
    /// (Judged everywhere, Goto(B2) was valued at the projection onto the attended B3 by
    /// rooms in which B2 had B3's colour, and led a clean oracle's robot to wrong drops.)
    /// Its evidence is the visits of the most probable projection.
    fn phi_distribution(&mut self, state: &State) -> (Vec<(Action, f64)>, Option<u32>) {
        let binding = self.binding_distribution(state);
        let admissible = state.admissible();
        let concerned = |a: Action| match a {
            Action::Goto(y) => y,
            Action::Pickup | Action::Drop => state.robot_at(),
        };
        let mut mix: Vec<(Action, f64)> = admissible.iter().map(|a| (a, 0.0)).collect();
        for &(x, p) in &binding {
            let d = self
                .phi_q
                .boltzmann(phi_key(state, x), admissible, self.config.q_temperature);
            for (slot, (a, q)) in mix.iter_mut().zip(d) {
                if concerned(a) == x {
                    slot.1 += p * q;
                }
            }
        }
        let best = binding
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(t, _)| *t);
        let visits = best.map_or(0, |x| self.phi_q.state_visits(phi_key(state, x)));
        (crate::instruct::normalise(mix), Some(visits))
    }
}
