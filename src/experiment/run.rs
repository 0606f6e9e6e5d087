//! `sorter run`: training episodes, model learning, then episodes alone; headless.

use crate::agent::{EpisodeRow, Phase, Session, SessionConfig, StepReport};
use crate::mln::MlnError;

/// Runs the training episodes and then `episodes` more; the models are learned as soon as
/// the training ends. `progress(done, total)` is called after every episode.
pub fn run(
    config: SessionConfig,
    episodes: u32,
    progress: &mut dyn FnMut(u32, u32),
) -> Result<Session, MlnError> {
    run_observed(config, episodes, progress, &mut |_, _| {})
}

/// As `run`, showing `observe(episode, report)` every step.
pub fn run_observed(
    config: SessionConfig,
    episodes: u32,
    progress: &mut dyn FnMut(u32, u32),
    observe: &mut dyn FnMut(u32, &StepReport),
) -> Result<Session, MlnError> {
    let total = config.train_episodes + episodes;
    drive(Session::new(config), total, progress, observe, &mut |_| {})
}

/// Goes on with a session (a loaded save) for `episodes` more finished episodes, the one in
/// progress first; the same as if it had never stopped. (Its arguments are
/// `run_observed`'s but for the session: the two ways in, new or loaded, stay apart.)
pub fn go_on_observed(
    session: Session,
    episodes: u32,
    progress: &mut dyn FnMut(u32, u32),
    observe: &mut dyn FnMut(u32, &StepReport),
) -> Result<Session, MlnError> {
    drive(session, episodes, progress, observe, &mut |_| {})
}

/// Runs `total` episodes of `session`, learning the models whenever they are due.
fn drive(
    mut session: Session,
    total: u32,
    progress: &mut dyn FnMut(u32, u32),
    observe: &mut dyn FnMut(u32, &StepReport),
    learned: &mut dyn FnMut(&Session),
) -> Result<Session, MlnError> {
    let mut learn = |session: &mut Session| -> Result<(), MlnError> {
        if session.needs_model_learning() {
            session.learn_models(&mut |_, _| {})?;
            learned(session);
            // right after the teaching, the robot's questions and their relearnings
            session.review(&mut |s| {
                s.learn_models(&mut |_, _| {})?;
                learned(s);
                Ok(())
            })?;
        }
        Ok(())
    };
    for i in 0..total {
        learn(&mut session)?;
        let episode = session.episode();
        session.run_episode_observed(&mut |report| observe(episode, report));
        progress(i + 1, total);
    }
    // with no episode after training the loop never reached the learning
    learn(&mut session)?;
    Ok(session)
}

/// The last-100 figures the runner prints.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub episodes: usize,
    pub window: usize,
    pub mean_steps: f64,
    pub mean_optimal: f64,
    pub mean_return: f64,
    pub mean_optimal_return: f64,
    pub wrong_drops_per_episode: f64,
    pub frac_pi: f64,
    pub frac_phi: f64,
    pub frac_q: f64,
    pub truncated: usize,
}

/// Means over the last `window` post-training episodes.
pub fn summarise(rows: &[EpisodeRow], window: usize) -> RunSummary {
    let test: Vec<&EpisodeRow> = rows.iter().filter(|r| r.phase == Phase::Test).collect();
    let tail = &test[test.len().saturating_sub(window)..];
    let n = tail.len().max(1) as f64;
    let mean = |f: &dyn Fn(&EpisodeRow) -> f64| tail.iter().map(|r| f(r)).sum::<f64>() / n;
    RunSummary {
        episodes: test.len(),
        window: tail.len(),
        mean_steps: mean(&|r| r.steps as f64),
        mean_optimal: mean(&|r| r.optimal_steps as f64),
        mean_return: mean(&|r| r.ret),
        mean_optimal_return: mean(&|r| r.optimal_return),
        wrong_drops_per_episode: mean(&|r| r.wrong_drops as f64),
        frac_pi: mean(&|r| r.frac_pi),
        frac_phi: mean(&|r| r.frac_phi),
        frac_q: mean(&|r| r.frac_q),
        truncated: test.iter().filter(|r| r.truncated).count(),
    }
}

impl std::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.window == 0 {
            // no episode after training: no means to show (they would read -0.00 and NaN)
            return write!(f, "{} episodes after training", self.episodes);
        }
        let over = 100.0 * (self.mean_steps / self.mean_optimal - 1.0);
        // return and wrong drops first: steps cannot see a drop into the wrong basket
        write!(
            f,
            "{} episodes after training; last {}: mean return {:.2} ({:.1}% of optimal {:.2}), \
             wrong drops/episode {:.3}, mean steps {:.2} (optimal {:.2}, {:+.1}%), \
             decisions pi {:.3} Phi {:.3} Q {:.3}; truncated episodes {}",
            self.episodes,
            self.window,
            self.mean_return,
            100.0 * self.mean_return / self.mean_optimal_return,
            self.mean_optimal_return,
            self.wrong_drops_per_episode,
            self.mean_steps,
            self.mean_optimal,
            over,
            self.frac_pi,
            self.frac_phi,
            self.frac_q,
            self.truncated
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_without_episodes_after_training_still_learns_the_models() {
        // `sorter run --episodes 0 --print-models` said "learns no instruction models"
        let mut config = SessionConfig::new(
            crate::domain::Layout::classic(),
            crate::agent::AgentKind::If,
            crate::domain::StartMode::Random,
            1,
        );
        config.train_episodes = 1;
        let session = run(config, 0, &mut |_, _| {}).unwrap();
        assert!(session.models().is_some());
        assert_eq!(session.history().len(), 1);
    }

    #[test]
    fn a_run_without_episodes_after_training_says_so_plainly() {
        let s = summarise(&[], 100).to_string();
        assert_eq!(s, "0 episodes after training");
    }
}
