//! A compact L-BFGS minimiser (Nocedal & Wright, algorithm 7.4) with a backtracking
//! Armijo line search. Objectives here are smooth and convex (log-linear likelihood plus
//! a Gaussian prior), so this is all that weight learning needs.

use super::budget::Budget;

/// Minimises `f` from `x0`. `f(x, grad)` returns the value and writes the gradient.
/// Returns the minimiser, the number of iterations used and whether `budget` ran out
/// first (it is checked before each iteration; every iterate is a point the line search
/// accepted, so the one reached is a usable answer).
pub(crate) fn minimize(
    x0: Vec<f64>,
    max_iters: usize,
    budget: &Budget,
    f: &mut dyn FnMut(&[f64], &mut [f64]) -> f64,
) -> (Vec<f64>, usize, bool) {
    let n = x0.len();
    let mut x = x0;
    if n == 0 {
        return (x, 0, false);
    }
    let mut g = vec![0.0; n];
    let mut fx = f(&x, &mut g);
    let mut memory = Memory::default();
    let mut xn = vec![0.0; n];
    let mut gn = vec![0.0; n];
    for it in 0..max_iters {
        let gnorm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !gnorm.is_finite() || gnorm < 1e-7 {
            return (x, it, false);
        }
        if budget.expired() {
            return (x, it, true);
        }
        let mut d = memory.direction(&g, gnorm);
        let mut slope = dot(&g, &d);
        if slope >= 0.0 {
            // not a descent direction: restart with steepest descent
            memory = Memory::default();
            d = g.iter().map(|v| -v / gnorm.max(1.0)).collect();
            slope = dot(&g, &d);
        }
        let Some(fnew) = line_search(f, &x, &d, fx, slope, &mut xn, &mut gn) else {
            return (x, it, false);
        };
        let s: Vec<f64> = (0..n).map(|i| xn[i] - x[i]).collect();
        let y: Vec<f64> = (0..n).map(|i| gn[i] - g[i]).collect();
        let done = (fx - fnew).abs() <= 1e-12 * fx.abs().max(1.0);
        std::mem::swap(&mut x, &mut xn);
        std::mem::swap(&mut g, &mut gn);
        fx = fnew;
        memory.remember(s, y);
        if done {
            return (x, it + 1, false);
        }
    }
    (x, max_iters, false)
}

/// The curvature pairs L-BFGS keeps: the last steps `s` and changes of the gradient `y`.
#[derive(Default)]
struct Memory {
    s: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
}

impl Memory {
    /// How many pairs are kept.
    const PAIRS: usize = 8;

    /// The quasi-Newton direction -H g by the two-loop recursion, H the inverse Hessian the
    /// pairs stand for (a scaled identity before the first pair).
    fn direction(&self, g: &[f64], gnorm: f64) -> Vec<f64> {
        let (s, y) = (&self.s, &self.y);
        let mut q = g.to_vec();
        let k = s.len();
        let mut alpha = vec![0.0; k];
        for i in (0..k).rev() {
            let rho = 1.0 / dot(&y[i], &s[i]);
            alpha[i] = rho * dot(&s[i], &q);
            axpy(-alpha[i], &y[i], &mut q);
        }
        let gamma = if k > 0 {
            dot(&s[k - 1], &y[k - 1]) / dot(&y[k - 1], &y[k - 1])
        } else {
            1.0 / gnorm.max(1.0)
        };
        q.iter_mut().for_each(|v| *v *= gamma);
        for i in 0..k {
            let rho = 1.0 / dot(&y[i], &s[i]);
            let beta = rho * dot(&y[i], &q);
            axpy(alpha[i] - beta, &s[i], &mut q);
        }
        q.iter().map(|v| -v).collect()
    }

    /// Keeps a pair whose curvature is positive (others would make H indefinite),
    /// forgetting the oldest beyond [`Memory::PAIRS`].
    fn remember(&mut self, s: Vec<f64>, y: Vec<f64>) {
        if dot(&s, &y) > 1e-12 {
            self.s.push(s);
            self.y.push(y);
            if self.s.len() > Memory::PAIRS {
                self.s.remove(0);
                self.y.remove(0);
            }
        }
    }
}

/// Backtracking from the whole step along `d` until the Armijo condition holds: the new
/// value, its point and gradient written to `xn` and `gn`; `None` after 40 halvings.
fn line_search(
    f: &mut dyn FnMut(&[f64], &mut [f64]) -> f64,
    x: &[f64],
    d: &[f64],
    fx: f64,
    slope: f64,
    xn: &mut [f64],
    gn: &mut [f64],
) -> Option<f64> {
    let mut t = 1.0;
    for _ in 0..=40 {
        for i in 0..x.len() {
            xn[i] = x[i] + t * d[i];
        }
        let fnew = f(xn, gn);
        if fnew.is_finite() && fnew <= fx + 1e-4 * t * slope {
            return Some(fnew);
        }
        t *= 0.5;
    }
    None
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

#[cfg(test)]
mod tests {
    use super::{Budget, minimize};

    #[test]
    fn a_budget_run_out_stops_before_the_next_iteration() {
        let mut quadratic = |x: &[f64], g: &mut [f64]| {
            g[0] = 2.0 * (x[0] - 3.0);
            (x[0] - 3.0).powi(2)
        };
        let (x, iters, stopped) = minimize(vec![0.0], 100, &Budget::seconds(0.0), &mut quadratic);
        assert_eq!((x, iters, stopped), (vec![0.0], 0, true));
        let (x, _, stopped) = minimize(vec![0.0], 100, &Budget::seconds(3600.0), &mut quadratic);
        assert!((x[0] - 3.0).abs() < 1e-6 && !stopped, "{x:?}");
    }

    #[test]
    fn a_quadratic_s_known_minimum() {
        // f(x) = sum_i c_i (x_i - m_i)^2 with c = (1, 10, 100): minimum at m, value 0
        let (c, m) = ([1.0, 10.0, 100.0], [3.0, -2.0, 0.5]);
        let (x, iters, _) = minimize(vec![0.0; 3], 100, &Budget::unlimited(), &mut |x, g| {
            let mut f = 0.0;
            for i in 0..3 {
                f += c[i] * (x[i] - m[i]).powi(2);
                g[i] = 2.0 * c[i] * (x[i] - m[i]);
            }
            f
        });
        for i in 0..3 {
            assert!((x[i] - m[i]).abs() < 1e-6, "{x:?}");
        }
        // a quadratic in three variables: a quasi-Newton method needs few steps
        assert!(iters < 30, "{iters} iterations");
    }

    #[test]
    fn rosenbrock_s_valley() {
        // f(x, y) = (1 - x)^2 + 100 (y - x^2)^2, minimum 0 at (1, 1), from the textbook
        // start (-1.2, 1)
        let (x, _, _) = minimize(vec![-1.2, 1.0], 500, &Budget::unlimited(), &mut |v, g| {
            let (x, y) = (v[0], v[1]);
            g[0] = -2.0 * (1.0 - x) - 400.0 * x * (y - x * x);
            g[1] = 200.0 * (y - x * x);
            (1.0 - x).powi(2) + 100.0 * (y - x * x).powi(2)
        });
        assert!(
            (x[0] - 1.0).abs() < 1e-4 && (x[1] - 1.0).abs() < 1e-4,
            "{x:?}"
        );
    }

    #[test]
    fn nothing_to_minimise() {
        assert_eq!(
            minimize(vec![], 10, &Budget::unlimited(), &mut |_, _| 0.0),
            (vec![], 0, false)
        );
    }
}
