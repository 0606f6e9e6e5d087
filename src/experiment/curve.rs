//! Figures over a run's learning curve rather than its last window: how an arm compares
//! with Q alone window by window, when it stops dropping into wrong baskets, and how it
//! does at the end of every block of an experiment-1 run.

use crate::agent::{EpisodeRow, Phase};

/// The episodes after training, in order.
fn test_rows(rows: &[EpisodeRow]) -> impl Iterator<Item = &EpisodeRow> {
    rows.iter().filter(|r| r.phase == Phase::Test)
}

fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len().max(1) as f64
}

/// Means of consecutive windows of `w` values; a shorter last window counts too.
pub fn window_means(values: &[f64], w: usize) -> Vec<f64> {
    values.chunks(w.max(1)).map(mean).collect()
}

/// The smallest difference, window by window, between the mean returns of `rows` and
/// those of `baseline` over the same episodes (negative: the baseline did better in some
/// window); `None` if the two runs have different numbers of episodes after training.
pub fn worst_window_gap(rows: &[EpisodeRow], baseline: &[EpisodeRow], w: usize) -> Option<f64> {
    let ret = |rs: &[EpisodeRow]| test_rows(rs).map(|r| r.ret).collect::<Vec<f64>>();
    let (a, b) = (ret(rows), ret(baseline));
    if a.len() != b.len() || a.is_empty() {
        return None;
    }
    window_means(&a, w)
        .into_iter()
        .zip(window_means(&b, w))
        .map(|(x, y)| x - y)
        .reduce(f64::min)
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

/// Under `blocks:n` starts: the largest mean of wrong drops over the last `tail` episodes
/// after training of any block of `n` episodes (blocks count every episode, training
/// included, as the start schedule does).
pub fn worst_block_tail(rows: &[EpisodeRow], n: u32, tail: u32) -> f64 {
    let n = n.max(1);
    let mut by_block: std::collections::BTreeMap<u32, Vec<f64>> = Default::default();
    for r in test_rows(rows) {
        if r.episode % n >= n.saturating_sub(tail) {
            by_block
                .entry(r.episode / n)
                .or_default()
                .push(f64::from(r.wrong_drops));
        }
    }
    by_block.values().map(|v| mean(v)).fold(0.0, f64::max)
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
    fn windows_and_the_worst_gap_by_hand() {
        assert_eq!(
            window_means(&[1.0, 3.0, 5.0, 7.0, 10.0], 2),
            [2.0, 6.0, 10.0]
        );
        let a = rows(&[0; 4], &[10.0, 10.0, 0.0, 20.0], 6);
        let b = rows(&[0; 4], &[5.0, 5.0, 12.0, 12.0], 0);
        // windows of 2: 10 - 5 = 5, then 10 - 12 = -2
        assert_eq!(worst_window_gap(&a, &b, 2), Some(-2.0));
        assert_eq!(worst_window_gap(&a, &b[..3], 2), None);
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

    #[test]
    fn block_tails_by_hand() {
        // blocks of 4 episodes (2 of training first), tails of 2: episodes 2-3, 6-7, 10-11
        let wrong = [1, 0, 0, 0, 1, 1, 0, 0, 1, 0];
        let r = rows(&wrong, &[0.0; 10], 2);
        // episode: 2:1 3:0 | 6:1 7:1 | 10:1 11:0
        assert_eq!(worst_block_tail(&r, 4, 2), 1.0);
        let calm = rows(&[1, 0, 0, 0, 1, 0, 0, 0, 0, 0], &[0.0; 10], 2);
        // 2:1 3:0 | 6:1 7:0 | 10:0 11:0
        assert_eq!(worst_block_tail(&calm, 4, 2), 0.5);
    }
}
