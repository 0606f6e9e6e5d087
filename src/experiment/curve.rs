//! A figure over a run's learning curve rather than its last window: when it stops
//! dropping into wrong baskets.

use crate::agent::{EpisodeRow, Phase};

/// The episodes after training, in order.
fn test_rows(rows: &[EpisodeRow]) -> impl Iterator<Item = &EpisodeRow> {
    rows.iter().filter(|r| r.phase == Phase::Test)
}

fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len().max(1) as f64
}

/// The first episode after training (counted from 0) from which every `w` consecutive
/// episodes average fewer than `bar` wrong drops; `None` if the run's last `w` episodes
/// do not (it has not unlearned yet). A run shorter than `w` is one window.
pub fn settled_at(rows: &[EpisodeRow], w: usize, bar: f64) -> Option<usize> {
    let wrong: Vec<f64> = test_rows(rows).map(|r| f64::from(r.wrong_drops)).collect();
    let w = w.clamp(1, wrong.len().max(1));
    let starts = wrong.len().saturating_sub(w) + 1;
    // the last window that reaches the bar; the run settles just after its start
    let last_bad = (0..starts)
        .rev()
        .find(|&j| mean(&wrong[j..(j + w).min(wrong.len())]) >= bar);
    match last_bad {
        None => Some(0),
        Some(j) if j + 1 >= starts => None,
        Some(j) => Some(j + 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(wrong: &[u32], ret: &[f64], train: u32) -> Vec<EpisodeRow> {
        let mut out: Vec<EpisodeRow> = (0..train).map(|e| row(e, Phase::Train, 0, 0.0)).collect();
        for (i, (&w, &r)) in wrong.iter().zip(ret).enumerate() {
            out.push(row(train + i as u32, Phase::Test, w, r));
        }
        out
    }

    fn row(episode: u32, phase: Phase, wrong_drops: u32, ret: f64) -> EpisodeRow {
        EpisodeRow {
            seed: 1,
            episode,
            phase,
            steps: 11,
            optimal_steps: 11,
            ret,
            optimal_return: 142.0,
            wrong_drops,
            duration: 11.0,
            truncated: false,
            frac_pi: 0.0,
            frac_phi: 0.0,
            frac_q: 0.0,
        }
    }

    #[test]
    fn settling_by_hand() {
        let r = |w: &[u32]| rows(w, &vec![0.0; w.len()], 6);
        // windows of 2 at a bar of 0.5: the window starting at 3 ([1, 0]) is the last bad
        assert_eq!(settled_at(&r(&[1, 1, 0, 1, 0, 0, 0]), 2, 0.5), Some(4));
        assert_eq!(settled_at(&r(&[0, 0, 0, 0]), 2, 0.5), Some(0));
        // still dropping wrong at the end
        assert_eq!(settled_at(&r(&[0, 0, 0, 1]), 2, 0.5), None);
        // shorter than a window: the whole run is the window
        assert_eq!(settled_at(&r(&[0, 1, 0]), 10, 0.5), Some(0));
        assert_eq!(settled_at(&r(&[1, 1, 0]), 10, 0.5), None);
    }
}
