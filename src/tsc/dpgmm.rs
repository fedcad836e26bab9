//! Variational Dirichlet-process Gaussian mixture: truncated stick-breaking weights, full
//! covariances, a Normal-Wishart prior, fitted by coordinate ascent on the evidence lower bound.
//!
//! The update equations, priors and lower bound are those of scikit-learn's
//! `BayesianGaussianMixture(weight_concentration_prior_type="dirichlet_process",
//! covariance_type="full")` (Bishop, PRML 10.2; Blei & Jordan 2006), so a fit started from the
//! same responsibilities gives the same means, weights and lower bound (checked in
//! `tests/dpgmm_sklearn.rs`). Two differences, both deliberate:
//! - points carry weights (a weight of 10 is 10 copies of the point);
//! - `reg_covar` is also added to the covariance prior, so data that is constant along an axis
//!   (a binary feature that never changes within a regime) still has a proper prior.
//!
//! Parameters are checked by [`DpGmmParams::check`] before any work is done, as in linfa.

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::kmeans::kmeans_labels;
use super::parallel::{map_chunks, map_chunks_mut};
use super::points::Points;
use super::special::{digamma, ln_beta, ln_gamma};

/// Log-responsibility gap below the best component at which a responsibility is set to 0.
const NEGLIGIBLE: f64 = 50.0;

/// Largest data dimension supported (the E-step keeps one point's residual on the stack).
pub const MAX_DIM: usize = 64;

/// Why a mixture could not be fitted.
#[derive(Debug, thiserror::Error)]
pub enum DpGmmError {
    /// A hyperparameter is outside its valid range.
    #[error("invalid mixture parameter {name}: {message}")]
    InvalidParameter {
        /// Field name in [`DpGmmParams`].
        name: &'static str,
        /// Why it is invalid.
        message: String,
    },
    /// There are no points to fit.
    #[error("cannot fit a mixture to zero points")]
    NoPoints,
    /// A point is NaN or infinite.
    #[error("point {index} is not finite")]
    NonFinite {
        /// Index of the offending point.
        index: usize,
    },
    /// A component's covariance lost positive definiteness (increase `reg_covar`).
    #[error("component {component}'s covariance is not positive definite; increase reg_covar")]
    NotPositiveDefinite {
        /// Index of the component.
        component: usize,
    },
}

impl DpGmmError {
    /// True for errors the caller's input caused.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, DpGmmError::NotPositiveDefinite { .. })
    }
}

/// How the fit decides it has converged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Convergence {
    /// Stop when the lower bound changes by less than this (sklearn's `tol`, default 1e-3).
    LowerBoundChange(f64),
    /// Stop when the lower bound per unit of point weight changes by less than this: the same
    /// precision whatever the number of points.
    PerPointChange(f64),
}

/// How the responsibilities are initialised.
#[derive(Debug, Clone, PartialEq)]
pub enum Init {
    /// Seeded k-means labels (sklearn's `init_params="kmeans"`).
    KMeans,
    /// Given hard labels, one per point, each below `n_components` (to reproduce another fit).
    Labels(Vec<usize>),
}

/// Hyperparameters of the variational DP-GMM. Defaults are sklearn's, with a truncation of 20.
#[derive(Debug, Clone, PartialEq)]
pub struct DpGmmParams {
    /// Truncation level: the most components the fit can use.
    pub n_components: usize,
    /// Convergence test.
    pub convergence: Convergence,
    /// Most coordinate-ascent iterations.
    pub max_iter: usize,
    /// Added to the diagonal of every covariance (and of the prior's), for numerical stability.
    pub reg_covar: f64,
    /// DP concentration (gamma); `None` means `1 / n_components`.
    pub weight_concentration_prior: Option<f64>,
    /// Precision prior on the means (beta_0).
    pub mean_precision_prior: f64,
    /// Wishart degrees of freedom (nu_0); `None` means the data's dimension.
    pub degrees_of_freedom_prior: Option<f64>,
    /// Initialisation.
    pub init: Init,
    /// Seed of the initialisation.
    pub seed: u64,
    /// When set, a component whose responsibilities sum to less than this is dead from then on:
    /// its responsibility is 0 instead of computed. `None` (the default) keeps sklearn's exact
    /// updates; TSC uses 1e-3 of a point, which changes no responsibility by more than that and
    /// saves most of the E-step once the Dirichlet process has emptied the spare components.
    pub prune_below: Option<f64>,
}

impl Default for DpGmmParams {
    fn default() -> Self {
        DpGmmParams {
            n_components: 20,
            convergence: Convergence::LowerBoundChange(1e-3),
            max_iter: 100,
            reg_covar: 1e-6,
            weight_concentration_prior: None,
            mean_precision_prior: 1.0,
            degrees_of_freedom_prior: None,
            init: Init::KMeans,
            seed: 0,
            prune_below: None,
        }
    }
}

impl DpGmmParams {
    /// Checks every hyperparameter against data of dimension `dim`.
    pub fn check(&self, dim: usize) -> Result<(), DpGmmError> {
        let bad = |name, message: String| Err(DpGmmError::InvalidParameter { name, message });
        if dim == 0 || dim > MAX_DIM {
            return bad("dim", format!("data dimension must be 1..={MAX_DIM}, got {dim}"));
        }
        if self.n_components == 0 {
            return bad("n_components", "must be at least 1".into());
        }
        let tol = match self.convergence {
            Convergence::LowerBoundChange(t) | Convergence::PerPointChange(t) => t,
        };
        if !(tol.is_finite() && tol >= 0.0) {
            return bad("convergence", format!("tolerance must be a non-negative number, got {tol}"));
        }
        if self.max_iter == 0 {
            return bad("max_iter", "must be at least 1".into());
        }
        if !(self.reg_covar.is_finite() && self.reg_covar >= 0.0) {
            return bad("reg_covar", format!("must be >= 0, got {}", self.reg_covar));
        }
        if let Some(g) = self.weight_concentration_prior {
            if !(g.is_finite() && g > 0.0) {
                return bad("weight_concentration_prior", format!("must be > 0, got {g}"));
            }
        }
        if !(self.mean_precision_prior.is_finite() && self.mean_precision_prior > 0.0) {
            return bad("mean_precision_prior", format!("must be > 0, got {}", self.mean_precision_prior));
        }
        if let Some(nu) = self.degrees_of_freedom_prior {
            if !(nu.is_finite() && nu > dim as f64 - 1.0) {
                return bad("degrees_of_freedom_prior", format!("must be > dim - 1 = {}, got {nu}", dim as f64 - 1.0));
            }
        }
        if let Init::Labels(labels) = &self.init {
            if let Some(&l) = labels.iter().find(|&&l| l >= self.n_components) {
                return bad("init", format!("label {l} is not below n_components = {}", self.n_components));
            }
        }
        Ok(())
    }

    /// Fits the mixture to `points`.
    pub fn fit(&self, points: &Points) -> Result<DpGmm, DpGmmError> {
        let d = points.dim();
        self.check(d)?;
        if points.is_empty() {
            return Err(DpGmmError::NoPoints);
        }
        if let Some(index) = (0..points.len()).find(|&i| points.row(i).iter().any(|x| !x.is_finite())) {
            return Err(DpGmmError::NonFinite { index });
        }
        if let Init::Labels(labels) = &self.init {
            if labels.len() != points.len() {
                return Err(DpGmmError::InvalidParameter {
                    name: "init",
                    message: format!("{} labels for {} points", labels.len(), points.len()),
                });
            }
        }
        let k = match &self.init {
            Init::Labels(_) => self.n_components,
            Init::KMeans => self.n_components.min(points.len()),
        };
        let mut prior_cov = points.covariance();
        for a in 0..d {
            prior_cov[a * d + a] += self.reg_covar;
        }
        let prior = Prior {
            weight_concentration: self.weight_concentration_prior.unwrap_or(1.0 / k as f64),
            mean_precision: self.mean_precision_prior,
            mean: points.mean(),
            degrees_of_freedom: self.degrees_of_freedom_prior.unwrap_or(d as f64),
            covariance: prior_cov,
        };
        let labels = match &self.init {
            Init::Labels(l) => l.clone(),
            Init::KMeans => kmeans_labels(points, k, &mut ChaCha8Rng::seed_from_u64(self.seed)),
        };
        let mut resp = vec![0.0; points.len() * k];
        for (i, &l) in labels.iter().enumerate() {
            resp[i * k + l] = 1.0;
        }
        let mut model = DpGmm::empty(k, d, prior);
        model.m_step(points, &resp, self.reg_covar, self.prune_below)?;

        let total_weight = points.total_weight();
        let mut lower_bound = f64::NEG_INFINITY;
        for iter in 1..=self.max_iter {
            let prev = lower_bound;
            let entropy = model.e_step(points, &mut resp);
            model.m_step(points, &resp, self.reg_covar, self.prune_below)?;
            lower_bound = model.elbo(entropy);
            model.n_iter = iter;
            model.lower_bound = lower_bound;
            let change = (lower_bound - prev).abs();
            let converged = match self.convergence {
                Convergence::LowerBoundChange(tol) => change < tol,
                Convergence::PerPointChange(tol) => change / total_weight < tol,
            };
            if converged {
                model.converged = true;
                break;
            }
        }
        Ok(model)
    }
}

#[derive(Debug, Clone)]
struct Prior {
    weight_concentration: f64,
    mean_precision: f64,
    mean: Vec<f64>,
    degrees_of_freedom: f64,
    covariance: Vec<f64>,
}

/// A fitted variational DP-GMM: the posterior over stick-breaking weights, means and precisions.
#[derive(Debug, Clone)]
pub struct DpGmm {
    k: usize,
    d: usize,
    prior: Prior,
    /// Beta posterior of each stick, (alpha_k, beta_k).
    sticks: Vec<(f64, f64)>,
    /// Normal posterior precision scale of each mean (beta_k).
    mean_precision: Vec<f64>,
    /// Posterior means, `k x d`.
    means: Vec<f64>,
    /// Wishart degrees of freedom (nu_k).
    degrees_of_freedom: Vec<f64>,
    /// Expected covariances, `k x d x d`.
    covariances: Vec<f64>,
    /// Upper-triangular U_k with U_k U_k^T = covariance_k^-1, `k x d x d` (sklearn's layout).
    precision_cholesky: Vec<f64>,
    /// Components still computed (see [`DpGmmParams::prune_below`]).
    alive: Vec<bool>,
    /// The upper triangle of each U_k, column by column (`k x d(d+1)/2`).
    packed_precision: Vec<f64>,
    /// mu_k^T U_k (`k x d`).
    precision_offset: Vec<f64>,
    lower_bound: f64,
    n_iter: usize,
    converged: bool,
}

impl DpGmm {
    fn empty(k: usize, d: usize, prior: Prior) -> Self {
        let means = prior.mean.repeat(k);
        DpGmm {
            k,
            d,
            prior,
            sticks: vec![(1.0, 1.0); k],
            mean_precision: vec![0.0; k],
            means,
            degrees_of_freedom: vec![0.0; k],
            covariances: vec![0.0; k * d * d],
            precision_cholesky: vec![0.0; k * d * d],
            alive: vec![true; k],
            packed_precision: Vec::new(),
            precision_offset: Vec::new(),
            lower_bound: f64::NEG_INFINITY,
            n_iter: 0,
            converged: false,
        }
    }

    /// Number of components (the truncation, capped at the number of points).
    pub fn n_components(&self) -> usize {
        self.k
    }

    /// Dimension of the data.
    pub fn dim(&self) -> usize {
        self.d
    }

    /// Expected mixture weights under the stick-breaking posterior, summing to 1.
    pub fn weights(&self) -> Vec<f64> {
        let mut w = Vec::with_capacity(self.k);
        let mut remaining = 1.0;
        for &(a, b) in &self.sticks {
            w.push(remaining * a / (a + b));
            remaining *= b / (a + b);
        }
        let total: f64 = w.iter().sum();
        w.iter_mut().for_each(|x| *x /= total);
        w
    }

    /// Posterior mean of component `c`.
    pub fn mean(&self, c: usize) -> &[f64] {
        &self.means[c * self.d..(c + 1) * self.d]
    }

    /// Expected covariance of component `c`, row-major `d x d`.
    pub fn covariance(&self, c: usize) -> &[f64] {
        &self.covariances[c * self.d * self.d..(c + 1) * self.d * self.d]
    }

    /// Evidence lower bound (up to sklearn's constant) given the E-step's entropy term.
    fn elbo(&self, entropy: f64) -> f64 {
        let d = self.d as f64;
        let mut log_wishart = 0.0;
        let mut log_norm_weight = 0.0;
        let mut log_mean_precision = 0.0;
        for c in 0..self.k {
            let nu = self.degrees_of_freedom[c];
            let log_det_chol = self.log_det_precision_cholesky(c) - 0.5 * d * nu.ln();
            let gammas: f64 = (0..self.d).map(|j| ln_gamma(0.5 * (nu - j as f64))).sum();
            log_wishart += -(nu * log_det_chol + nu * d * 0.5 * 2f64.ln() + gammas);
            log_norm_weight -= ln_beta(self.sticks[c].0, self.sticks[c].1);
            log_mean_precision += self.mean_precision[c].ln();
        }
        entropy - log_wishart - log_norm_weight - 0.5 * d * log_mean_precision
    }

    /// The evidence lower bound reached by the fit, up to the constant sklearn also drops.
    pub fn lower_bound(&self) -> f64 {
        self.lower_bound
    }

    /// Iterations the fit ran.
    pub fn n_iter(&self) -> usize {
        self.n_iter
    }

    /// Whether the fit met its convergence test before `max_iter`.
    pub fn converged(&self) -> bool {
        self.converged
    }

    fn log_det_precision_cholesky(&self, c: usize) -> f64 {
        let u = &self.precision_cholesky[c * self.d * self.d..];
        (0..self.d).map(|j| u[j * self.d + j].ln()).sum()
    }

    /// Per-component constant of the log responsibility (everything but the Mahalanobis term).
    fn log_prob_constants(&self) -> Vec<f64> {
        let d = self.d as f64;
        let mut log_weights = Vec::with_capacity(self.k);
        let mut cumulative = 0.0;
        for &(a, b) in &self.sticks {
            let dsum = digamma(a + b);
            log_weights.push(digamma(a) - dsum + cumulative);
            cumulative += digamma(b) - dsum;
        }
        (0..self.k)
            .map(|c| {
                let nu = self.degrees_of_freedom[c];
                let log_lambda = d * 2f64.ln() + (0..self.d).map(|j| digamma(0.5 * (nu - j as f64))).sum::<f64>();
                -0.5 * d * (2.0 * std::f64::consts::PI).ln() + self.log_det_precision_cholesky(c) - 0.5 * d * nu.ln()
                    + 0.5 * (log_lambda - d / self.mean_precision[c])
                    + log_weights[c]
            })
            .collect()
    }

    /// Fills `out` (`k` values) with the unnormalised log responsibilities of point `x`.
    fn weighted_log_prob(&self, x: &[f64], constants: &[f64], out: &mut [f64]) {
        // Fixed sizes let the compiler unroll the triangular products for TSC's usual
        // dimensions (p features times a window of 2 or 3).
        match self.d {
            1 => self.weighted_log_prob_fixed::<1>(x, constants, out),
            2 => self.weighted_log_prob_fixed::<2>(x, constants, out),
            3 => self.weighted_log_prob_fixed::<3>(x, constants, out),
            4 => self.weighted_log_prob_fixed::<4>(x, constants, out),
            6 => self.weighted_log_prob_fixed::<6>(x, constants, out),
            _ => self.weighted_log_prob_any(x, constants, out),
        }
    }

    fn weighted_log_prob_fixed<const D: usize>(&self, x: &[f64], constants: &[f64], out: &mut [f64]) {
        let x: &[f64; D] = x.try_into().expect("point of dimension D");
        let packed = D * (D + 1) / 2;
        for (c, o) in out.iter_mut().enumerate() {
            if !self.alive[c] {
                *o = f64::NEG_INFINITY;
                continue;
            }
            let columns = &self.packed_precision[c * packed..(c + 1) * packed];
            let offsets: &[f64; D] = self.precision_offset[c * D..(c + 1) * D].try_into().expect("D offsets");
            let mut maha = 0.0;
            let mut start = 0;
            for (j, offset) in offsets.iter().enumerate() {
                let mut y = -offset;
                for i in 0..=j {
                    y += columns[start + i] * x[i];
                }
                maha += y * y;
                start += j + 1;
            }
            *o = constants[c] - 0.5 * maha;
        }
    }

    fn weighted_log_prob_any(&self, x: &[f64], constants: &[f64], out: &mut [f64]) {
        let d = self.d;
        let packed = d * (d + 1) / 2;
        for (c, o) in out.iter_mut().enumerate() {
            if !self.alive[c] {
                *o = f64::NEG_INFINITY;
                continue;
            }
            // ||(x - mu)^T U||^2 with y_j = U[..=j, j] . x[..=j] - (mu^T U)_j.
            let columns = &self.packed_precision[c * packed..(c + 1) * packed];
            let offsets = &self.precision_offset[c * d..(c + 1) * d];
            let mut maha = 0.0;
            let mut start = 0;
            for (j, b) in offsets.iter().enumerate() {
                let col = &columns[start..start + j + 1];
                let y = col.iter().zip(&x[..=j]).map(|(u, v)| u * v).sum::<f64>() - b;
                maha += y * y;
                start += j + 1;
            }
            *o = constants[c] - 0.5 * maha;
        }
    }

    /// Lays out each U_k column by column (upper triangle only) with mu_k^T U_k beside it, the
    /// form [`Self::weighted_log_prob`] streams through.
    fn pack_precisions(&mut self) {
        let d = self.d;
        self.packed_precision.clear();
        self.precision_offset.clear();
        for c in 0..self.k {
            let u = &self.precision_cholesky[c * d * d..(c + 1) * d * d];
            let mu = &self.means[c * d..(c + 1) * d];
            for j in 0..d {
                self.packed_precision.extend((0..=j).map(|i| u[i * d + j]));
                self.precision_offset.push((0..=j).map(|i| mu[i] * u[i * d + j]).sum());
            }
        }
    }

    /// E-step: fills `resp` with normalised responsibilities; returns the weighted entropy term
    /// `-sum_i w_i sum_k r_ik ln r_ik` of the lower bound.
    fn e_step(&self, points: &Points, resp: &mut [f64]) -> f64 {
        let constants = self.log_prob_constants();
        let k = self.k;
        let partial = map_chunks_mut(points.len(), k, resp, |rows, out| {
            let mut entropy = 0.0;
            for (i, r) in rows.zip(out.chunks_exact_mut(k)) {
                self.weighted_log_prob(points.row(i), &constants, r);
                let max = r.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                // Components more than NEGLIGIBLE nats below the best get responsibility 0
                // (e^-50 ~ 2e-22 of the best): no exp, and the M-step skips them.
                let (mut sum, mut weighted_gap) = (0.0, 0.0);
                for v in r.iter_mut() {
                    let gap = *v - max;
                    if gap > -NEGLIGIBLE {
                        *v = gap.exp();
                        sum += *v;
                        weighted_gap += *v * gap;
                    } else {
                        *v = 0.0;
                    }
                }
                r.iter_mut().for_each(|v| *v /= sum);
                // sum_k r_k ln r_k with ln r_k = gap_k - ln(sum) and sum_k r_k = 1.
                let h = weighted_gap / sum - sum.ln();
                entropy -= points.weight(i) * h;
            }
            entropy
        });
        partial.iter().sum()
    }

    /// M-step: the posterior given responsibilities `resp` (`n x k`).
    fn m_step(
        &mut self,
        points: &Points,
        resp: &[f64],
        reg_covar: f64,
        prune_below: Option<f64>,
    ) -> Result<(), DpGmmError> {
        let (k, d) = (self.k, self.d);
        // One pass: weighted counts, and first and second moments about each component's
        // previous mean (close to the new one, so the second moments lose no precision).
        let width = 1 + d + d * d;
        let parts = map_chunks(points.len(), |rows| {
            let mut acc = vec![0.0; k * width];
            match d {
                1 => self.accumulate_fixed::<1>(points, resp, rows, &mut acc),
                2 => self.accumulate_fixed::<2>(points, resp, rows, &mut acc),
                3 => self.accumulate_fixed::<3>(points, resp, rows, &mut acc),
                4 => self.accumulate_fixed::<4>(points, resp, rows, &mut acc),
                6 => self.accumulate_fixed::<6>(points, resp, rows, &mut acc),
                _ => self.accumulate_any(points, resp, rows, &mut acc),
            }
            acc
        });
        let mut acc = vec![0.0; k * width];
        for part in &parts {
            acc.iter_mut().zip(part).for_each(|(a, p)| *a += p);
        }
        let mut nk = vec![0.0; k];
        let mut xk = vec![0.0; k * d];
        let mut sk = vec![0.0; k * d * d];
        for c in 0..k {
            let a = &acc[c * width..(c + 1) * width];
            let n_raw = a[0];
            nk[c] = n_raw + 10.0 * f64::EPSILON;
            if prune_below.is_some_and(|m| n_raw < m) {
                self.alive[c] = false;
            }
            let delta: Vec<f64> = (0..d).map(|j| a[1 + j] / nk[c]).collect();
            for j in 0..d {
                xk[c * d + j] = self.means[c * d + j] + delta[j];
            }
            // Scatter about xk: S2 - s1 delta^T - delta s1^T + n delta delta^T, over nk.
            let sc = &mut sk[c * d * d..(c + 1) * d * d];
            for p in 0..d {
                for q in 0..=p {
                    let v =
                        a[1 + d + p * d + q] - a[1 + p] * delta[q] - delta[p] * a[1 + q] + n_raw * delta[p] * delta[q];
                    sc[p * d + q] = v / nk[c];
                    sc[q * d + p] = sc[p * d + q];
                }
                sc[p * d + p] += reg_covar;
            }
        }

        // Stick-breaking posterior.
        let mut tail = 0.0;
        for c in (0..k).rev() {
            self.sticks[c] = (1.0 + nk[c], self.prior.weight_concentration + tail);
            tail += nk[c];
        }
        // Means.
        let beta0 = self.prior.mean_precision;
        for c in 0..k {
            self.mean_precision[c] = beta0 + nk[c];
            for j in 0..d {
                self.means[c * d + j] = (beta0 * self.prior.mean[j] + nk[c] * xk[c * d + j]) / self.mean_precision[c];
            }
        }
        // Wishart posterior.
        for c in 0..k {
            let nu = self.prior.degrees_of_freedom + nk[c];
            self.degrees_of_freedom[c] = nu;
            let shrink = nk[c] * beta0 / self.mean_precision[c];
            let cov = &mut self.covariances[c * d * d..(c + 1) * d * d];
            for a in 0..d {
                let da = xk[c * d + a] - self.prior.mean[a];
                for b in 0..d {
                    let db = xk[c * d + b] - self.prior.mean[b];
                    cov[a * d + b] =
                        (self.prior.covariance[a * d + b] + nk[c] * sk[c * d * d + a * d + b] + shrink * da * db) / nu;
                }
            }
            let chol = DMatrix::from_row_slice(d, d, cov)
                .cholesky()
                .ok_or(DpGmmError::NotPositiveDefinite { component: c })?;
            let inv_lower = chol
                .l()
                .solve_lower_triangular(&DMatrix::identity(d, d))
                .ok_or(DpGmmError::NotPositiveDefinite { component: c })?;
            let upper = inv_lower.transpose();
            for a in 0..d {
                for b in 0..d {
                    self.precision_cholesky[c * d * d + a * d + b] = upper[(a, b)];
                }
            }
        }
        self.pack_precisions();
        Ok(())
    }

    /// Adds, per component c, [sum r, sum r (x - m_c), sum r (x - m_c)(x - m_c)^T (lower)] over
    /// `rows` to `acc` (`k x (1 + d + d^2)`), m_c being the current mean.
    fn accumulate_fixed<const D: usize>(
        &self,
        points: &Points,
        resp: &[f64],
        rows: std::ops::Range<usize>,
        acc: &mut [f64],
    ) {
        let k = self.k;
        let width = 1 + D + D * D;
        for i in rows {
            let w = points.weight(i);
            let x: &[f64; D] = points.row(i).try_into().expect("point of dimension D");
            for c in 0..k {
                let r = w * resp[i * k + c];
                if r == 0.0 {
                    continue;
                }
                let reference: &[f64; D] = self.means[c * D..(c + 1) * D].try_into().expect("mean of dimension D");
                let a = &mut acc[c * width..(c + 1) * width];
                let mut diff = [0.0; D];
                a[0] += r;
                for j in 0..D {
                    diff[j] = x[j] - reference[j];
                    a[1 + j] += r * diff[j];
                }
                for p in 0..D {
                    let rp = r * diff[p];
                    for q in 0..=p {
                        a[1 + D + p * D + q] += rp * diff[q];
                    }
                }
            }
        }
    }

    fn accumulate_any(&self, points: &Points, resp: &[f64], rows: std::ops::Range<usize>, acc: &mut [f64]) {
        let (k, d) = (self.k, self.d);
        let width = 1 + d + d * d;
        let mut diff = [0.0f64; MAX_DIM];
        for i in rows {
            let w = points.weight(i);
            let x = points.row(i);
            for c in 0..k {
                let r = w * resp[i * k + c];
                if r == 0.0 {
                    continue;
                }
                let reference = &self.means[c * d..(c + 1) * d];
                let a = &mut acc[c * width..(c + 1) * width];
                a[0] += r;
                for j in 0..d {
                    diff[j] = x[j] - reference[j];
                    a[1 + j] += r * diff[j];
                }
                for p in 0..d {
                    let rp = r * diff[p];
                    for q in 0..=p {
                        a[1 + d + p * d + q] += rp * diff[q];
                    }
                }
            }
        }
    }

    /// Responsibilities of every point, `n x k`, row-major.
    pub fn responsibilities(&self, points: &Points) -> Vec<f64> {
        let mut resp = vec![0.0; points.len() * self.k];
        self.e_step(points, &mut resp);
        resp
    }

    /// Indices of the fewest largest components whose weights sum to more than `mass`
    /// (TSC's "real" components), largest first.
    pub fn components_holding(&self, mass: f64) -> Vec<usize> {
        let w = self.weights();
        let mut order: Vec<usize> = (0..self.k).collect();
        order.sort_by(|&a, &b| w[b].total_cmp(&w[a]).then(a.cmp(&b)));
        let mut kept = Vec::new();
        let mut cumulative = 0.0;
        for c in order {
            kept.push(c);
            cumulative += w[c];
            if cumulative > mass {
                break;
            }
        }
        kept
    }

    /// Labels each point with the most responsible component among `allowed`.
    pub fn predict_among(&self, points: &Points, allowed: &[usize]) -> Vec<usize> {
        let constants = self.log_prob_constants();
        map_chunks(points.len(), |rows| {
            let mut scratch = vec![0.0; self.k];
            rows.map(|i| {
                self.weighted_log_prob(points.row(i), &constants, &mut scratch);
                *allowed.iter().max_by(|&&a, &&b| scratch[a].total_cmp(&scratch[b]).then(b.cmp(&a))).unwrap_or(&0)
            })
            .collect::<Vec<_>>()
        })
        .concat()
    }
}
