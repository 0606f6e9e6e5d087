//! The deciding part of a session: each competing model's view of the state (its
//! distribution, proposal and confidence under the measure in use) and the arbitration
//! between them (Algorithm 1's post-training step).

use super::*;

/// What every model's view of one decision shares: the state's key, the options not
/// vetoed, the best Q-value there and the Q-learner's visits.
struct AtState {
    key: u128,
    allowed: ActionSet,
    best_q: f64,
    visits: u32,
}

impl Session {
    /// The arbitration at the current state, for display.
    pub fn decision_view(&mut self) -> Option<DecisionView> {
        let state = *self.env.state();
        (!state.is_done()).then(|| self.decide(&state))
    }

    pub(super) fn decide(&mut self, state: &State) -> DecisionView {
        let key = state.key().0;
        let kind = self.config.confidence;
        let critic = kind == ConfidenceKind::Critic;
        // the same decision draws the same ties, whether it is shown first or not; only
        // `Critic` draws, so the other measures do not seed a stream per decision
        let mut draws = critic.then(|| {
            let mut r = stream(self.config.seed, STREAM_TIES);
            r.set_word_pos(u128::from(self.stats.decisions) * 64);
            r
        });
        let critic_visits = self.q.state_visits(key);
        let best_q = state
            .admissible()
            .iter()
            .map(|a| self.q.value(key, a))
            .fold(f64::NEG_INFINITY, f64::max);
        let vetoed = if critic {
            self.vetoed(state, best_q)
        } else {
            ActionSet::default()
        };
        let at = AtState {
            key,
            allowed: allowed(state.admissible(), vetoed),
            best_q,
            visits: critic_visits,
        };
        let mut models = Vec::with_capacity(3);
        for &c in self.config.agent.controllers() {
            models.extend(self.model_view(c, state, &at, draws.as_mut()));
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

    /// Controller `c`'s view of the decision at `state`: its distribution (under `Returns`
    /// tempered by the Q-values, under `Critic` over the allowed options), its proposal
    /// (a tie drawn from `draws` under `Critic`) and confidence; None when it has none.
    fn model_view(
        &mut self,
        c: Controller,
        state: &State,
        at: &AtState,
        draws: Option<&mut ChaCha8Rng>,
    ) -> Option<ModelView> {
        let kind = self.config.confidence;
        let (distribution, visits) = match c {
            Controller::Pi if self.models.is_some() => (self.pi_distribution(state), None),
            Controller::Phi if self.models.is_some() => self.phi_distribution(state),
            Controller::Q => (
                (self.q).boltzmann(at.key, at.allowed, self.config.q_temperature),
                Some(at.visits),
            ),
            _ => return None,
        };
        let distribution = if kind == ConfidenceKind::Returns && c != Controller::Q {
            temper(
                &distribution,
                |a| self.q.value(at.key, a) - at.best_q,
                at.visits,
            )
        } else if kind == ConfidenceKind::Critic {
            crate::instruct::normalise(
                (distribution.into_iter())
                    .filter(|(a, _)| at.allowed.contains(*a))
                    .collect(),
            )
        } else {
            distribution
        };
        let proposal = match draws {
            Some(draws) => {
                let tops = top_ties(&distribution).0;
                match tops.len() {
                    0 => None,
                    1 => Some(tops[0]),
                    n => Some(tops[draws.random_range(0..n)]),
                }
            }
            None => top_two(&distribution).0,
        }?;
        let confidence = confidence(kind, &distribution, &Evidence { visits });
        Some(ModelView {
            controller: c,
            distribution,
            confidence,
            proposal,
        })
    }

    /// Under `Critic`, the options a learner has found wrong at `state`: those the
    /// Q-learner tried here and values `VETO_GAP` below the best option, and, where the
    /// agent has a pi model, those its critic MLNs (learned from the options rewards
    /// judged) give less than `VETO_BELOW` of being right, and those already taken from
    /// `state` in this episode (coming back proves they led round in a cycle).
    fn vetoed(&mut self, state: &State, best_q: f64) -> ActionSet {
        let key = state.key().0;
        let mut out = ActionSet::default();
        for a in state.admissible().iter() {
            if self.q.visits(key, a) > 0 && self.q.value(key, a) < best_q - VETO_GAP {
                out.insert(a);
            }
        }
        if let Some(taken) = self.tally.taken.get(&key) {
            out = ActionSet(out.0 | taken.0);
        }
        if self.models.is_some() && self.config.agent.controllers().contains(&Controller::Pi) {
            for &(a, p) in &self.model_outputs(state).critic {
                if p < VETO_BELOW {
                    out.insert(a);
                }
            }
        }
        out
    }

    pub(super) fn model_outputs(&mut self, state: &State) -> &ModelOutputs {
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

    /// Sum over bindings x of P(Attend(x)) times the projected learner's softmax at
    /// (s projected onto x); its evidence is the visits of the most probable projection.
    fn phi_distribution(&mut self, state: &State) -> (Vec<(Action, f64)>, Option<u32>) {
        let binding = self.binding_distribution(state);
        let admissible = state.admissible();
        let mut mix: Vec<(Action, f64)> = admissible.iter().map(|a| (a, 0.0)).collect();
        for &(x, p) in &binding {
            let d = self
                .phi_q
                .boltzmann(phi_key(state, x), admissible, self.config.q_temperature);
            for (slot, (_, q)) in mix.iter_mut().zip(d) {
                slot.1 += p * q;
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
