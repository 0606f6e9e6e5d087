//! What a session learns from, beside the Q-learners' own update: the pi and Phi models
//! learned between episodes from D_pi and D_Phi (and relearned from the examples rewards
//! earn), the labels rewards put on options, and the projected learner's delayed update.

use super::*;

impl Session {
    /// The training episodes are over and the models have not seen all the examples (the
    /// teacher's, or those the robot earned since): true only between episodes, so that a
    /// relearning never changes the models mid-episode.
    pub fn needs_model_learning(&self) -> bool {
        self.phase() == Phase::Test
            && self.tally.steps == 0
            && self.config.agent != AgentKind::Q
            && !self.data.pi.is_empty()
            && (self.models.is_none() || self.models_version != self.data_version)
    }

    /// How many times the models were learned (the first time, and every relearning).
    pub fn learnings(&self) -> u32 {
        self.learnings
    }

    /// Whether the models were learned at least once (a later learning is a relearning
    /// from the examples the robot earned or from more teaching).
    pub fn has_models(&self) -> bool {
        self.models.is_some()
    }

    pub fn training_data(&self) -> TrainingData {
        self.data.clone()
    }

    /// The model learning this session needs now, to run here or on another thread.
    pub fn learning_job(&self) -> crate::instruct::LearningJob {
        crate::instruct::LearningJob {
            form: self.config.pi_form,
            data: self.training_data(),
            structure: self.config.structure.clone(),
            previous: self.models.clone(),
            columns: self
                .models
                .as_ref()
                .map(Models::columns)
                .unwrap_or_default(),
        }
    }

    pub fn set_models(&mut self, models: Models) {
        if let Some(old) = self.models.replace(models) {
            old.forget_unshared_memos();
            self.earlier_models.push(Arc::new(old));
        }
        self.learnings += 1;
        self.models_version = self.data_version;
        self.outputs.clear();
    }

    /// Learns the models here and now (the runner's way; the TUI learns on a thread).
    pub fn learn_models(
        &mut self,
        progress: &mut dyn FnMut(&str, f64),
    ) -> Result<(), crate::mln::MlnError> {
        let models = self.learning_job().run(progress)?;
        self.set_models(models);
        Ok(())
    }

    /// Hands control back to the teacher for `episodes` more episodes, starting now.
    pub fn teach_more(&mut self, episodes: u32) {
        self.train_until = self.episode + episodes;
        self.episode_phase = Phase::Train;
    }

    /// Rewards label options. A taught option the environment penalised is marked so in
    /// D_pi; the robot's own option joins the earned examples when its reward surprised
    /// the pi model: any penalty, or a bonus for an option it gave less than even odds.
    pub(super) fn label(&mut self, before: &State, action: Action, by: Controller, reward: f64) {
        if !self.config.learn_from_rewards {
            return;
        }
        let Some(verdict) = Verdict::of_reward(reward) else {
            return;
        };
        // the teacher's examples are labelled whatever the agent, so that every agent of
        // a seed holds the same training data (experiments share it)
        if by == Controller::Teacher {
            if let Some(e) = self.data.pi.last_mut() {
                e.verdict = verdict;
                self.data_version += 1;
            }
            return;
        }
        if !self.config.agent.controllers().contains(&Controller::Pi) {
            return;
        }
        let surprised = match verdict {
            Verdict::Penalised => true,
            _ => self.models.is_some() && self.doubted(before, action),
        };
        if surprised && self.data.earned.len() < MAX_EARNED && !self.data.has_earned(before, action)
        {
            self.data.earned.push(PiExample {
                state: *before,
                action,
                verdict,
                taught: false,
            });
            // a penalty is a mistake to learn from at once; bonuses only refine, so they
            // wait for a batch
            self.unlearned_bonuses += 1;
            if verdict == Verdict::Penalised || self.unlearned_bonuses >= BONUS_BATCH {
                self.data_version += 1;
                self.unlearned_bonuses = 0;
            }
        }
    }

    /// The pi model gave the option less than even odds, or its critic thought it wrong.
    fn doubted(&mut self, state: &State, action: Action) -> bool {
        let out = self.model_outputs(state);
        let p = |d: &[(Action, f64)]| d.iter().find(|(a, _)| *a == action).map(|(_, p)| *p);
        p(&out.pi).is_none_or(|p| p < 0.5) || p(&out.critic).is_some_and(|p| p < VETO_BELOW)
    }

    /// The projected learner updates under the binding in force; it bootstraps from the
    /// next binding, so each update waits one step (or the episode's end).
    pub(super) fn update_phi(&mut self, before: &State, action: Action, outcome: &Outcome) {
        let Some(x) = self.binding else { return };
        let key = phi_key(before, x);
        if let Some(p) = self.pending_phi.take() {
            let next = Some((key, before.admissible()));
            self.phi_q.update(p.key, p.action, p.reward, p.tau, next);
        }
        let pending = PendingPhi {
            key,
            action,
            reward: outcome.reward,
            tau: outcome.tau,
        };
        if outcome.done || outcome.truncated {
            self.phi_q
                .update(key, action, outcome.reward, outcome.tau, None);
        } else {
            self.pending_phi = Some(pending);
        }
    }
}
