//! What a regime *does*: the distribution of its mean step over a window, used to tell a real
//! change of dynamics from a mixture that split one regime in two.
//!
//! A Gaussian mixture over windows cuts a long straight leg into pieces when that fits the data
//! better (the more data, the more pieces), and every cut would become a transition. A cut is a
//! change of *place*, not of *dynamics*: both pieces move with the same step. So a regime change
//! is dropped when the two regimes' mean steps agree (Mahalanobis distance below
//! [`SAME_DYNAMICS`]) and the windows on both sides of the change are plausible under either
//! regime (per-dimension squared Mahalanobis below [`CONSISTENT_STEP`]^2). A binary flag that
//! flips keeps its transition: both regimes have step 0, but the window across the flip steps by
//! 1, which neither regime explains.

use nalgebra::{DMatrix, DVector};

use super::dpgmm::DpGmm;

/// Largest Mahalanobis distance between two regimes' mean steps that counts as the same dynamics.
pub const SAME_DYNAMICS: f64 = 1.0;
/// Largest per-dimension Mahalanobis distance of a window's step under a regime that counts as
/// consistent with it.
pub const CONSISTENT_STEP: f64 = 3.0;

/// The step distribution of each regime of a window mixture.
pub struct RegimeDynamics {
    p: usize,
    w: usize,
    /// Per component: mean step and the inverse of its covariance (None for w = 1).
    steps: Vec<Option<(DVector<f64>, DMatrix<f64>)>>,
}

impl RegimeDynamics {
    /// Reads each component's step distribution off a mixture over windows of `w` states of `p`
    /// features. `reg` is added to each step covariance's diagonal.
    pub fn new(model: &DpGmm, p: usize, w: usize, reg: f64) -> Self {
        let d = p * w;
        // D maps a window [x_0 .. x_{w-1}] to its mean step (x_{w-1} - x_0) / (w - 1).
        let step_map = (w >= 2).then(|| {
            let mut m = DMatrix::zeros(p, d);
            for j in 0..p {
                m[(j, j)] = -1.0 / (w - 1) as f64;
                m[(j, (w - 1) * p + j)] = 1.0 / (w - 1) as f64;
            }
            m
        });
        let steps = (0..model.n_components())
            .map(|c| {
                let m = step_map.as_ref()?;
                let mean = m * DVector::from_column_slice(model.mean(c));
                let cov = m * DMatrix::from_row_slice(d, d, model.covariance(c)) * m.transpose()
                    + DMatrix::identity(p, p) * reg;
                Some((mean, cov.try_inverse()?))
            })
            .collect();
        RegimeDynamics { p, w, steps }
    }

    /// The mean step of a window (row-major `w x p`).
    pub fn step_of(&self, window: &[f64]) -> DVector<f64> {
        let w = self.w.max(2);
        DVector::from_fn(self.p, |j, _| (window[(self.w - 1) * self.p + j] - window[j]) / (w - 1) as f64)
    }

    /// True when `window`'s step is plausible under regime `c` (always, for windows of 1 step).
    pub fn fits(&self, window: &[f64], c: usize) -> bool {
        match &self.steps[c] {
            Some((m, inv)) => Self::plausible(&self.step_of(window), m, inv, self.p),
            None => true,
        }
    }

    fn plausible(x: &DVector<f64>, m: &DVector<f64>, inv: &DMatrix<f64>, p: usize) -> bool {
        let r = x - m;
        r.dot(&(inv * &r)) / p as f64 <= CONSISTENT_STEP * CONSISTENT_STEP
    }

    /// True when a change from regime `a` to `b`, between windows `before` and `after`, is only a
    /// cut through one dynamics (see the module doc).
    pub fn is_same_dynamics_cut(&self, a: usize, b: usize, before: &[f64], after: &[f64]) -> bool {
        let (Some((ma, ia)), Some((mb, ib))) = (&self.steps[a], &self.steps[b]) else {
            return false;
        };
        let diff = ma - mb;
        let pooled = (ia + ib) * 0.5; // average precision: symmetric and cheap
        let same = diff.dot(&(&pooled * &diff)).sqrt() < SAME_DYNAMICS;
        let fits = |x: &DVector<f64>, m: &DVector<f64>, inv: &DMatrix<f64>| Self::plausible(x, m, inv, self.p);
        let (sb, sa) = (self.step_of(before), self.step_of(after));
        same && fits(&sb, mb, ib) && fits(&sa, ma, ia) && fits(&sb, ma, ia) && fits(&sa, mb, ib)
    }
}

/// TSC's smoothing, extended to the window: a run of at most `max(1, w - 1)` windows takes the
/// label of the run before it. With w = 2 this is the reference's "a, b, a becomes a", and it
/// also absorbs the one window that straddles a step change (a, c, b becomes a, a, b), which
/// would otherwise put a transition on each side of the change.
pub fn absorb_short_runs(labels: &mut [usize], w: usize) {
    let max_run = w.saturating_sub(1).max(1);
    let mut t = 1;
    while t < labels.len() {
        if labels[t] == labels[t - 1] {
            t += 1;
            continue;
        }
        let start = t;
        while t < labels.len() && labels[t] == labels[start] {
            t += 1;
        }
        // A short run in the middle (not the demo's final run) is a blip.
        if t - start <= max_run && t < labels.len() {
            let prev = labels[start - 1];
            labels[start..t].iter_mut().for_each(|l| *l = prev);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_runs_take_the_previous_label() {
        let mut l = vec![0, 0, 1, 0, 0, 2, 3, 3, 3];
        absorb_short_runs(&mut l, 2);
        assert_eq!(l, [0, 0, 0, 0, 0, 0, 3, 3, 3]);
        // Window 3 absorbs runs of up to two windows; the last run always stays.
        let mut l = vec![0, 0, 0, 1, 1, 2, 2, 2, 4, 4];
        absorb_short_runs(&mut l, 3);
        assert_eq!(l, [0, 0, 0, 0, 0, 2, 2, 2, 4, 4]);
    }
}
