//! The span of the accepted feature columns, which tells a redundant candidate.

/// Relative squared residual below which a candidate feature counts as redundant.
pub(super) const REDUNDANT: f64 = 1e-6;

/// An orthonormal basis of the accepted feature columns, each centred within every group
/// (a per-group constant does not change a conditional distribution). A candidate whose
/// centred column lies in the span adds nothing but a way to split weights under the prior,
/// so it is rejected (sign flips, symmetric copies, complements).
pub(super) struct Basis {
    pub(super) groups: Vec<(usize, usize)>,
    pub(super) q: Vec<Vec<f64>>,
}

impl Basis {
    /// `col` less its mean within each group.
    fn center(&self, col: &[f64]) -> Vec<f64> {
        let mut x = col.to_vec();
        for &(start, len) in &self.groups {
            let m = x[start..start + len].iter().sum::<f64>() / len as f64;
            x[start..start + len].iter_mut().for_each(|v| *v -= m);
        }
        x
    }
    /// `x` less its projection on every basis vector (Gram-Schmidt).
    fn project_out(&self, x: &mut [f64]) {
        for q in &self.q {
            let d: f64 = q.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
            x.iter_mut().zip(q).for_each(|(v, a)| *v -= d * a);
        }
    }
    /// Squared norm of the part of the centred column outside the span, relative to the
    /// centred column's norm (0 for a constant column).
    pub(super) fn residual(&self, col: &[f64]) -> f64 {
        let mut x = self.center(col);
        let n0: f64 = x.iter().map(|v| v * v).sum();
        if n0 < 1e-12 {
            return 0.0;
        }
        self.project_out(&mut x);
        x.iter().map(|v| v * v).sum::<f64>() / n0
    }
    /// Adds `col`'s centred direction to the basis, projected out twice (for numerical
    /// orthogonality) and normalised, unless nothing of it is new.
    pub(super) fn add(&mut self, col: &[f64]) {
        let mut x = self.center(col);
        self.project_out(&mut x);
        self.project_out(&mut x);
        let n: f64 = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n > 1e-9 {
            x.iter_mut().for_each(|v| *v /= n);
            self.q.push(x);
        }
    }
}
