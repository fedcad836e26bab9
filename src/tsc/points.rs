//! A weighted point set: the input of every mixture fit in TSC.
//!
//! Weights stand for repeated points: the paper runs TSC on "10 copies of each demonstration",
//! and a point of weight 10 is exactly ten copies of it, at a tenth of the cost.

/// `len` points of dimension `dim`, stored row by row, each with a positive weight.
#[derive(Debug, Clone)]
pub struct Points {
    data: Vec<f64>,
    dim: usize,
    weights: Option<Vec<f64>>,
}

impl Points {
    /// Wraps row-major `data` of dimension `dim`; `weights` of `None` means every weight is 1.
    ///
    /// # Panics
    /// If `data.len()` is not a multiple of `dim` or the weights do not match: a programming
    /// error, never a user's.
    pub fn new(data: Vec<f64>, dim: usize, weights: Option<Vec<f64>>) -> Self {
        assert!(dim > 0 && data.len().is_multiple_of(dim), "point data must be a whole number of rows");
        if let Some(w) = &weights {
            assert_eq!(w.len(), data.len() / dim, "one weight per point");
        }
        Points { data, dim, weights }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.data.len() / self.dim
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Dimension of each point.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Point `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }

    /// Weight of point `i`.
    pub fn weight(&self, i: usize) -> f64 {
        self.weights.as_ref().map_or(1.0, |w| w[i])
    }

    /// Sum of the weights (the number of points, counting copies).
    pub fn total_weight(&self) -> f64 {
        self.weights.as_ref().map_or(self.len() as f64, |w| w.iter().sum())
    }

    /// Weighted mean.
    pub fn mean(&self) -> Vec<f64> {
        let mut mean = vec![0.0; self.dim];
        for i in 0..self.len() {
            let w = self.weight(i);
            for (m, x) in mean.iter_mut().zip(self.row(i)) {
                *m += w * x;
            }
        }
        let total = self.total_weight();
        mean.iter_mut().for_each(|m| *m /= total);
        mean
    }

    /// Weighted sample covariance with the unbiased denominator (total weight - 1), as `np.cov`
    /// computes it on the data with copies written out. Row-major `dim x dim`.
    pub fn covariance(&self) -> Vec<f64> {
        let d = self.dim;
        let mean = self.mean();
        let mut cov = vec![0.0; d * d];
        for i in 0..self.len() {
            let w = self.weight(i);
            let x = self.row(i);
            for a in 0..d {
                let da = x[a] - mean[a];
                for b in 0..=a {
                    cov[a * d + b] += w * da * (x[b] - mean[b]);
                }
            }
        }
        let denom = (self.total_weight() - 1.0).max(1.0);
        for a in 0..d {
            for b in 0..=a {
                cov[a * d + b] /= denom;
                cov[b * d + a] = cov[a * d + b];
            }
        }
        cov
    }

    /// Trace of the covariance: the data's total variance.
    pub fn total_variance(&self) -> f64 {
        let cov = self.covariance();
        (0..self.dim).map(|a| cov[a * self.dim + a]).sum()
    }
}
