//! `sorter run`: a session's episodes, headless, with a progress callback.

use crate::agent::{EpisodeRow, Session, SessionConfig};

/// Runs `episodes` episodes; `progress(done, total)` is called after each.
pub fn run(
    config: SessionConfig,
    episodes: u32,
    progress: &mut dyn FnMut(u32, u32),
) -> Vec<EpisodeRow> {
    let mut session = Session::new(config);
    (0..episodes)
        .map(|i| {
            let row = session.run_episode();
            progress(i + 1, episodes);
            row
        })
        .collect()
}

/// The last-100 figures the runner prints.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub episodes: usize,
    pub window: usize,
    pub mean_steps: f64,
    pub mean_optimal: f64,
    pub mean_return: f64,
    pub wrong_drops_per_episode: f64,
    pub truncated: usize,
}

pub fn summarise(rows: &[EpisodeRow], window: usize) -> RunSummary {
    let tail = &rows[rows.len().saturating_sub(window)..];
    let n = tail.len().max(1) as f64;
    let mean = |f: &dyn Fn(&EpisodeRow) -> f64| tail.iter().map(f).sum::<f64>() / n;
    RunSummary {
        episodes: rows.len(),
        window: tail.len(),
        mean_steps: mean(&|r| r.steps as f64),
        mean_optimal: mean(&|r| r.optimal_steps as f64),
        mean_return: mean(&|r| r.ret),
        wrong_drops_per_episode: mean(&|r| r.wrong_drops as f64),
        truncated: rows.iter().filter(|r| r.truncated).count(),
    }
}

impl std::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let over = 100.0 * (self.mean_steps / self.mean_optimal - 1.0);
        write!(
            f,
            "{} episodes; last {}: mean steps {:.2} (optimal {:.2}, {:+.1}%), mean return {:.2}, wrong drops/episode {:.3}; truncated episodes {}",
            self.episodes,
            self.window,
            self.mean_steps,
            self.mean_optimal,
            over,
            self.mean_return,
            self.wrong_drops_per_episode,
            self.truncated
        )
    }
}
