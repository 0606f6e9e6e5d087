//! Curves over seeds: a measure's mean and 95% interval at every episode after training,
//! raw and smoothed, and the window figures the summaries quote.

use super::stats::mean_ci;

/// Episodes of the moving average the figures are smoothed over.
pub const SMOOTHING: usize = 20;
/// Episodes each summary window holds.
pub const WINDOW: usize = 50;

/// Per episode: the mean over seeds and the bounds of its 95% interval (equal to the mean
/// for one seed).
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    pub mean: Vec<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
}

/// The curve of `runs[seed][episode]` over the episodes every run has.
pub fn curve(runs: &[Vec<f64>]) -> Curve {
    let len = runs.iter().map(Vec::len).min().unwrap_or(0);
    let (mut mean, mut lo, mut hi) = (vec![], vec![], vec![]);
    for e in 0..len {
        let (m, h) = mean_ci(&runs.iter().map(|r| r[e]).collect::<Vec<_>>());
        mean.push(m);
        lo.push(m - h);
        hi.push(m + h);
    }
    Curve { mean, lo, hi }
}

/// The trailing moving average over `w` episodes (fewer at the start).
pub fn smooth(values: &[f64], w: usize) -> Vec<f64> {
    let w = w.max(1);
    let mut sum = 0.0;
    values
        .iter()
        .enumerate()
        .map(|(i, v)| {
            sum += v;
            if i >= w {
                sum -= values[i - w];
            }
            sum / (i + 1).min(w) as f64
        })
        .collect()
}

/// The curve of every run smoothed first: its interval is that of the smoothed measure.
pub fn smoothed_curve(runs: &[Vec<f64>], w: usize) -> Curve {
    curve(&runs.iter().map(|r| smooth(r, w)).collect::<Vec<_>>())
}

/// The summary windows of a run of `episodes` episodes after training, 1-based and
/// inclusive: the first `WINDOW`, those ending halfway and the last (1-50, 451-500 and
/// 951-1000 of 1000), each once (a short run has fewer).
pub fn windows(episodes: usize) -> Vec<(usize, usize)> {
    let w = WINDOW.min(episodes).max(1);
    let half = (episodes / 2).max(w);
    let last = episodes.max(w);
    let mut out = vec![(1, w), (half - w + 1, half), (last - w + 1, last)];
    out.dedup();
    out
}

/// The mean over seeds of every run's mean over episodes `from..=to` (1-based), with the
/// half-width of its 95% interval.
pub fn window_mean(runs: &[Vec<f64>], (from, to): (usize, usize)) -> (f64, f64) {
    let per_run: Vec<f64> = runs
        .iter()
        .map(|r| {
            let part = &r[(from - 1).min(r.len())..to.min(r.len())];
            part.iter().sum::<f64>() / part.len().max(1) as f64
        })
        .collect();
    mean_ci(&per_run)
}

/// The first episode (1-based) from which `got` stays within `tolerance` (a fraction) of
/// `best` to the end; `None` if the last episode is not.
pub fn stays_within(got: &[f64], best: &[f64], tolerance: f64) -> Option<usize> {
    let near = |i: usize| got[i] >= best[i] - tolerance * best[i].abs();
    let n = got.len().min(best.len());
    if n == 0 || !near(n - 1) {
        return None;
    }
    let last_far = (0..n).rev().find(|&i| !near(i));
    Some(last_far.map_or(1, |i| i + 2))
}

/// `mean ± half` with `decimals`, or the mean alone for fewer than two seeds (no interval
/// exists).
pub fn with_interval(m: f64, h: f64, seeds: usize, decimals: usize) -> String {
    if seeds < 2 {
        format!("{m:.decimals$}")
    } else {
        format!("{m:.decimals$} ± {h:.decimals$}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_by_hand() {
        // episode 0: 1, 3 -> mean 2, sd sqrt(2), t(1) = 12.706 -> 12.706 * sqrt(2) / sqrt(2)
        let c = curve(&[vec![1.0, 5.0, 9.0], vec![3.0, 5.0]]);
        assert_eq!(c.mean, [2.0, 5.0]);
        assert!((c.hi[0] - (2.0 + 12.706)).abs() < 1e-12);
        assert_eq!((c.lo[1], c.hi[1]), (5.0, 5.0));
        let one = curve(&[vec![4.0, 6.0]]);
        assert_eq!(one.lo, one.mean);
    }

    #[test]
    fn smoothing_by_hand() {
        assert_eq!(smooth(&[2.0, 4.0, 6.0, 8.0], 2), [2.0, 3.0, 5.0, 7.0]);
        assert_eq!(smooth(&[1.0, 2.0], 20), [1.0, 1.5]);
    }

    #[test]
    fn windows_of_the_paper_s_runs() {
        assert_eq!(windows(1000), [(1, 50), (451, 500), (951, 1000)]);
        assert_eq!(windows(30), [(1, 30)]);
        assert_eq!(windows(100), [(1, 50), (51, 100)]);
        assert_eq!(windows(120), [(1, 50), (11, 60), (71, 120)]);
        // 1 2 | 3 4: run means over episodes 3-4 are 3.5 and 7.5
        let runs = [vec![1.0, 2.0, 3.0, 4.0], vec![0.0, 0.0, 7.0, 8.0]];
        let (m, h) = window_mean(&runs, (3, 4));
        assert_eq!(m, 5.5);
        // sd of (3.5, 7.5) = 2 sqrt(2); t(1) = 12.706
        assert!((h - 12.706 * 2.0 * 2f64.sqrt() / 2f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn staying_near_the_optimum() {
        let best = [100.0; 6];
        assert_eq!(
            stays_within(&[0.0, 96.0, 90.0, 96.0, 99.0, 100.0], &best, 0.05),
            Some(4)
        );
        assert_eq!(stays_within(&[96.0; 6], &best, 0.05), Some(1));
        assert_eq!(stays_within(&[96.0, 96.0, 10.0], &best, 0.05), None);
    }

    #[test]
    fn one_seed_prints_no_interval() {
        assert_eq!(with_interval(1.23456, 0.5, 1, 2), "1.23");
        assert_eq!(with_interval(1.23456, 0.5, 3, 2), "1.23 ± 0.50");
    }
}
