//! The weight-learning objective: every group's rows of formula counts, the classes of
//! groups that are alike (the objective reads one group of each), and the fit by L-BFGS.

use crate::mln::budget::{Budget, Progress};
use crate::mln::lbfgs::minimize;

/// Rows of all groups, column-major by feature so that candidate features can be appended.
#[derive(Debug, Clone, Default)]
pub(crate) struct Dataset {
    /// (first row, number of rows, observed row (absolute), scale)
    pub groups: Vec<(usize, usize, usize, f64)>,
    pub nrows: usize,
    pub cols: Vec<Vec<f64>>,
}

impl Dataset {
    /// The column of feature `f`: one of `cols`, then the extra ones.
    fn col<'c>(&'c self, extra: &[&'c [f64]], f: usize) -> &'c [f64] {
        let nf = self.cols.len();
        if f < nf { &self.cols[f] } else { extra[f - nf] }
    }

    /// The groups that are alike under `cols` and `extra`: same length, observed row,
    /// scale and feature values row by row (the sorter's hundreds of query groups have a
    /// few dozen distinct ones).
    fn classes(&self, extra: &[&[f64]]) -> Classes {
        let nf = self.cols.len() + extra.len();
        let mut keys: Vec<u64> = Vec::with_capacity(3 * self.groups.len() + nf * self.nrows);
        let mut bounds = Vec::with_capacity(self.groups.len() + 1);
        bounds.push(0);
        for &(start, len, obs, scale) in &self.groups {
            keys.extend([len as u64, (obs - start) as u64, scale.to_bits()]);
            for r in start..start + len {
                keys.extend((0..nf).map(|f| self.col(extra, f)[r].to_bits()));
            }
            bounds.push(keys.len());
        }
        Classes::of_keys(self, extra, &keys, &bounds)
    }

    /// The classes of this dataset's own columns, from which `fit_one_more` finds those
    /// with one more column.
    pub(crate) fn base_classes(&self) -> BaseClasses {
        BaseClasses(self.classes(&[]))
    }

    /// As `fit(&[extra], ..)`, its classes found by splitting `base` (this dataset's) by
    /// `extra`: a structure search fits hundreds of candidate columns against the same
    /// accepted ones, and finding the classes of every column again was a good part of it.
    pub(crate) fn fit_one_more(
        &self,
        base: &BaseClasses,
        extra: &[f64],
        w0: Vec<f64>,
        sd: f64,
        max_iters: usize,
    ) -> (Vec<f64>, f64, f64) {
        Classes::split(self, &base.0, extra).fit(w0, sd, max_iters)
    }

    /// Fits weights (warm start `w0`) with L-BFGS; returns the weights, the objective and
    /// the log-likelihood (`Classes::fit`).
    pub fn fit(
        &self,
        extra: &[&[f64]],
        w0: Vec<f64>,
        sd: f64,
        max_iters: usize,
    ) -> (Vec<f64>, f64, f64) {
        self.classes(extra).fit(w0, sd, max_iters)
    }

    /// As `fit(&[], ..)` until `budget` runs out, with how many iterations were done and
    /// whether the budget stopped them.
    pub(crate) fn fit_within(
        &self,
        w0: Vec<f64>,
        sd: f64,
        max_iters: usize,
        budget: &Budget,
    ) -> (Vec<f64>, f64, Progress) {
        let (w, obj, _, (iters, stopped)) = self.classes(&[]).fit_within(w0, sd, max_iters, budget);
        let mut progress = Progress::finished(iters, max_iters, "iterations");
        progress.stopped = stopped;
        (w, obj, progress)
    }
}

/// Groups with identical rows: the first group of each class, every group's class and how
/// many groups each class has. The objective reads only the first groups' rows, so they
/// are laid out again one after another: each class's span there (first row, rows,
/// observed row, scale), every feature's values on them, and its nonzero ones (place,
/// value times its class's count), which are all the gradient reads.
#[derive(Default)]
struct Classes {
    reps: Vec<usize>,
    class: Vec<u32>,
    count: Vec<f64>,
    spans: Vec<(usize, usize, usize, f64)>,
    values: Vec<Vec<f64>>,
    nonzero: Vec<Vec<(u32, f64)>>,
}

/// A dataset's classes of its own columns (`Dataset::base_classes`).
pub(crate) struct BaseClasses(Classes);

impl Classes {
    /// The classes of `data`'s groups whose keys (`keys[bounds[g]..bounds[g + 1]]` for
    /// group g) are equal, numbered by first appearance; the nonzero entries of its columns
    /// and `extra`.
    fn of_keys(data: &Dataset, extra: &[&[f64]], keys: &[u64], bounds: &[usize]) -> Classes {
        let mut seen: rustc_hash::FxHashMap<&[u64], u32> = Default::default();
        let mut classes = Classes::default();
        for (g, b) in bounds.windows(2).enumerate() {
            let next = classes.reps.len() as u32;
            let k = *seen.entry(&keys[b[0]..b[1]]).or_insert(next);
            classes.join(g, k);
        }
        classes.lay_out(data, extra);
        classes
    }

    /// The classes of `base` (those of `data`'s own columns) split by the column `extra`,
    /// numbered by first appearance as `of_keys` numbers them: a group joins the class of
    /// its base class whose first group has the same `extra` values, found by comparing
    /// with the few such classes (a structure search splits for every candidate it fits,
    /// and hashing every group's key was most of it).
    fn split(data: &Dataset, base: &Classes, extra: &[f64]) -> Classes {
        let mut classes = Classes::default();
        let mut within: Vec<smallvec::SmallVec<[u32; 2]>> =
            vec![Default::default(); base.reps.len()];
        let rows = |g: usize| {
            let (start, len, _, _) = data.groups[g];
            &extra[start..start + len]
        };
        for g in 0..data.groups.len() {
            let of_base = &mut within[base.class[g] as usize];
            let alike = |k: &u32| {
                let (a, b) = (rows(classes.reps[*k as usize]), rows(g));
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
            };
            let k = match of_base.iter().find(|k| alike(k)) {
                Some(&k) => k,
                None => {
                    of_base.push(classes.reps.len() as u32);
                    classes.reps.len() as u32
                }
            };
            classes.join(g, k);
        }
        classes.lay_out(data, &[extra]);
        classes
    }

    /// Group `g` joins class `k`, a new one when `k` is the next number.
    fn join(&mut self, g: usize, k: u32) {
        if k as usize == self.reps.len() {
            self.reps.push(g);
            self.count.push(0.0);
        }
        self.count[k as usize] += 1.0;
        self.class.push(k);
    }

    /// The first groups' rows one after another: the spans, every feature's values there
    /// and their nonzero entries.
    fn lay_out(&mut self, data: &Dataset, extra: &[&[f64]]) {
        let mut width = 0;
        for &g in &self.reps {
            let (start, len, obs, scale) = data.groups[g];
            self.spans.push((width, len, width + obs - start, scale));
            width += len;
        }
        let nf = data.cols.len() + extra.len();
        self.values = (0..nf)
            .map(|f| {
                let col = data.col(extra, f);
                (self.reps.iter())
                    .flat_map(|&g| {
                        let (start, len, _, _) = data.groups[g];
                        col[start..start + len].iter().copied()
                    })
                    .collect()
            })
            .collect();
        self.nonzero = (self.values.iter())
            .map(|x| {
                let mut nz = Vec::new();
                for (&(start, len, _, _), &count) in self.spans.iter().zip(&self.count) {
                    for j in start..start + len {
                        if x[j] != 0.0 {
                            nz.push((j as u32, x[j] * count));
                        }
                    }
                }
                nz
            })
            .collect();
    }

    /// Fits weights (warm start `w0`) with L-BFGS; returns the weights, the objective and
    /// the log-likelihood.
    fn fit(&self, w0: Vec<f64>, sd: f64, max_iters: usize) -> (Vec<f64>, f64, f64) {
        let (w, obj, ll, _) = self.fit_within(w0, sd, max_iters, &Budget::unlimited());
        (w, obj, ll)
    }

    /// As `fit` until `budget` runs out; also the iterations done and whether the budget
    /// stopped them.
    fn fit_within(
        &self,
        w0: Vec<f64>,
        sd: f64,
        max_iters: usize,
        budget: &Budget,
    ) -> (Vec<f64>, f64, f64, (usize, bool)) {
        let mut s = Vec::new();
        let (w, iters, stopped) = minimize(w0, max_iters, budget, &mut |w, g| {
            self.objective(w, sd, g, &mut s)
        });
        let mut g = vec![0.0; w.len()];
        let obj = self.objective(&w, sd, &mut g, &mut s);
        let prior: f64 = w.iter().map(|x| 0.5 * x * x / (sd * sd)).sum();
        (w, obj, prior - obj, (iters, stopped))
    }

    /// Negative penalised log-likelihood and its gradient at weights `w` (`s`: a buffer).
    /// Groups alike have the same terms, so each class is evaluated once, at its first
    /// group, and counted as many times as it has groups: the sums of every group's terms,
    /// in another order.
    fn objective(&self, w: &[f64], sd: f64, grad: &mut [f64], s: &mut Vec<f64>) -> f64 {
        let width = self
            .spans
            .last()
            .map_or(0, |&(start, len, _, _)| start + len);
        s.clear();
        s.resize(width, 0.0);
        for (x, &wf) in self.values.iter().zip(w) {
            if wf != 0.0 {
                for (si, c) in s.iter_mut().zip(x) {
                    *si += wf * c;
                }
            }
        }
        // turn s into coefficients c_r = scale * (1[r = obs] - p_r)
        let mut ll = 0.0;
        for (&(start, len, obs, scale), &count) in self.spans.iter().zip(&self.count) {
            let row = &mut s[start..start + len];
            let observed = row[obs - start];
            let m = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let mut z = 0.0;
            for v in row.iter_mut() {
                // exp(0) is 1 exactly: the top row (one of two, often) needs no exp
                *v = if *v == m { 1.0 } else { (*v - m).exp() };
                z += *v;
            }
            ll += count * scale * (observed - m - z.ln());
            let k = -scale / z;
            for v in row.iter_mut() {
                *v *= k;
            }
            row[obs - start] += scale;
        }
        let inv = 1.0 / (sd * sd);
        let mut obj = -ll;
        for (f, &wf) in w.iter().enumerate() {
            let g: f64 = self.nonzero[f]
                .iter()
                .map(|&(j, x)| s[j as usize] * x)
                .sum();
            grad[f] = -g + wf * inv;
            obj += 0.5 * wf * wf * inv;
        }
        obj
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Groups of 2 or 3 rows, drawn from a few kinds so that many are alike, over `nf`
    /// features with small integer counts (as clause counts are).
    fn dataset(nf: usize, groups: usize, seed: u64) -> Dataset {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let kinds: Vec<(Vec<Vec<f64>>, usize, f64)> = (0..6)
            .map(|_| {
                let len = rng.random_range(2..=3);
                let rows = (0..len)
                    .map(|_| {
                        (0..nf)
                            .map(|_| f64::from(rng.random_range(0..3u8)))
                            .collect()
                    })
                    .collect();
                (
                    rows,
                    rng.random_range(0..len),
                    [1.0, 0.5][rng.random_range(0..2)],
                )
            })
            .collect();
        let mut data = Dataset {
            cols: vec![Vec::new(); nf],
            ..Dataset::default()
        };
        for _ in 0..groups {
            let (rows, obs, scale) = &kinds[rng.random_range(0..kinds.len())];
            data.groups
                .push((data.nrows, rows.len(), data.nrows + obs, *scale));
            for row in rows {
                for (col, &x) in data.cols.iter_mut().zip(row) {
                    col.push(x);
                }
            }
            data.nrows += rows.len();
        }
        data
    }

    /// The objective as its definition reads: every group on its own, a log-sum-exp each.
    fn by_definition(data: &Dataset, w: &[f64], sd: f64) -> (f64, Vec<f64>) {
        let mut ll = 0.0;
        let mut grad: Vec<f64> = w.iter().map(|wf| wf / (sd * sd)).collect();
        for &(start, len, obs, scale) in &data.groups {
            let score = |r: usize| (0..w.len()).map(|f| w[f] * data.cols[f][r]).sum::<f64>();
            let lz = (start..start + len)
                .map(|r| score(r).exp())
                .sum::<f64>()
                .ln();
            ll += scale * (score(obs) - lz);
            for (f, g) in grad.iter_mut().enumerate() {
                let expected: f64 = (start..start + len)
                    .map(|r| (score(r) - lz).exp() * data.cols[f][r])
                    .sum();
                *g -= scale * (data.cols[f][obs] - expected);
            }
        }
        let prior: f64 = w.iter().map(|x| 0.5 * x * x / (sd * sd)).sum();
        (prior - ll, grad)
    }

    #[test]
    fn the_objective_over_classes_is_the_objective_over_every_group() {
        for seed in 0..5 {
            let data = dataset(3, 40, seed);
            let classes = data.classes(&[]);
            assert!(classes.reps.len() <= 6 && classes.reps.len() > 1, "{seed}");
            let w = [0.7, -1.3, 0.2];
            let mut grad = vec![0.0; 3];
            let obj = classes.objective(&w, 2.0, &mut grad, &mut Vec::new());
            let (want, want_grad) = by_definition(&data, &w, 2.0);
            assert!((obj - want).abs() <= 1e-10 * want.abs(), "{obj} vs {want}");
            for (g, h) in grad.iter().zip(&want_grad) {
                assert!((g - h).abs() <= 1e-10 * h.abs().max(1.0), "{g} vs {h}");
            }
        }
    }

    #[test]
    fn a_column_more_splits_the_classes_as_finding_them_again_does() {
        let whole = dataset(3, 60, 7);
        let mut data = whole.clone();
        let extra = data.cols.pop().expect("three");
        let base = data.base_classes();
        let w0 = vec![0.1, -0.2, 0.3];
        let one_more = data.fit_one_more(&base, &extra, w0.clone(), 2.0, 50);
        let again = data.fit(&[&extra], w0, 2.0, 50);
        assert_eq!(one_more, again);
        let fitted = whole.fit(&[], vec![0.1, -0.2, 0.3], 2.0, 50);
        assert_eq!(one_more, fitted);
        // and it is the optimum: the gradient by definition vanishes there
        let (_, grad) = by_definition(&whole, &fitted.0, 2.0);
        assert!(grad.iter().all(|g| g.abs() < 1e-5), "{grad:?}");
    }
}
