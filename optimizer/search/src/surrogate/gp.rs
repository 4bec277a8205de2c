//! Gaussian-process regression with an ARD kernel, fitted by maximising the log marginal
//! likelihood with argmin's L-BFGS (analytic gradient) from a few seeded starts.
//!
//! Model: targets are standardised (zero mean, unit variance), then
//! `y = f(x) + ε`, `f ~ GP(0, σf² k(x, x'))`, `ε ~ N(0, σn² + nugget)` with
//! `k` Matérn 5/2 (default) or squared exponential, one length-scale per feature (ARD).
//! Hyperparameters `θ = (log ℓ_1..ℓ_d, log σf², log σn²)` are kept in a box (see
//! [`GpSettings`]); outside it the cost is the value at the clamped point plus a quadratic
//! penalty, so the unconstrained L-BFGS stays in it without a projected solver. The cost is
//! the negative log marginal likelihood `½ yᵀK⁻¹y + Σ log L_ii + n/2 log 2π`, its gradient
//! `−½ tr((ααᵀ − K⁻¹) ∂K/∂θ_j)`, both from one Cholesky factorisation (nalgebra).
//!
//! (The file is over 800 lines because 170 of them are its unit tests: gradient checks and
//! fits by hand.)

use std::cell::RefCell;

use argmin::core::{CostFunction, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::SurrogateError;
use crate::rng::SplitMix64;
use crate::settings::SettingProblem;

/// Covariance function.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kernel {
    /// Matérn ν = 5/2: twice differentiable, the usual choice for engineering responses.
    #[default]
    Matern52,
    /// Squared exponential (infinitely smooth).
    SquaredExponential,
}

impl Kernel {
    /// Correlation at scaled distance `r` (with `r2 = r²`).
    fn corr(self, r2: f64) -> f64 {
        match self {
            Kernel::Matern52 => {
                let r = (5.0 * r2).sqrt();
                (1.0 + r + r * r / 3.0) * (-r).exp()
            }
            Kernel::SquaredExponential => (-0.5 * r2).exp(),
        }
    }

    /// `∂corr/∂log ℓ_k` divided by `(Δ_k/ℓ_k)²` (the same for every k).
    fn dcorr_dlog_l(self, r2: f64) -> f64 {
        match self {
            Kernel::Matern52 => {
                let r = (5.0 * r2).sqrt();
                (5.0 / 3.0) * (1.0 + r) * (-r).exp()
            }
            Kernel::SquaredExponential => (-0.5 * r2).exp(),
        }
    }
}

/// Settings of the GP fit (documented defaults; check with [`validate`](Self::validate)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpSettings {
    /// Kernel. Default Matérn 5/2.
    pub kernel: Kernel,
    /// Random restarts of the hyperparameter fit besides the default start (and the warm start,
    /// if any). Default 2.
    pub restarts: usize,
    /// L-BFGS iterations per start. Default 60.
    pub max_iters: u64,
    /// Jitter added to the diagonal of the standardised covariance. Default 1e-8.
    pub nugget: f64,
    /// Length-scale bounds, in feature units. Default `[0.02, 20]`.
    pub length_scale_bounds: [f64; 2],
    /// Signal variance bounds (standardised targets). Default `[0.05, 20]`.
    pub signal_variance_bounds: [f64; 2],
    /// Noise variance bounds (standardised targets). Default `[1e-6, 0.5]`.
    pub noise_variance_bounds: [f64; 2],
}

impl Default for GpSettings {
    fn default() -> Self {
        Self {
            kernel: Kernel::Matern52,
            restarts: 2,
            max_iters: 60,
            nugget: 1e-8,
            length_scale_bounds: [0.02, 20.0],
            signal_variance_bounds: [0.05, 20.0],
            noise_variance_bounds: [1e-6, 0.5],
        }
    }
}

impl GpSettings {
    /// Lists every invalid setting.
    pub fn validate(&self) -> Result<(), Vec<SettingProblem>> {
        let mut problems = Vec::new();
        if !(self.nugget.is_finite() && self.nugget >= 0.0) {
            problems.push(SettingProblem::new(
                "gp.nugget",
                format!("gp.nugget must be finite and >= 0, got {}", self.nugget),
            ));
        }
        if self.max_iters == 0 {
            problems.push(SettingProblem::new(
                "gp.max_iters",
                "gp.max_iters must be at least 1",
            ));
        }
        for (name, [lo, hi]) in [
            ("gp.length_scale_bounds", self.length_scale_bounds),
            ("gp.signal_variance_bounds", self.signal_variance_bounds),
            ("gp.noise_variance_bounds", self.noise_variance_bounds),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                problems.push(SettingProblem::new(
                    name,
                    format!("{name} must be finite with 0 < lo <= hi, got [{lo}, {hi}]"),
                ));
            }
        }
        if problems.is_empty() {
            Ok(())
        } else {
            Err(problems)
        }
    }

    fn log_bounds(&self, d: usize) -> Vec<[f64; 2]> {
        let ln = |[a, b]: [f64; 2]| [a.ln(), b.ln()];
        let mut b = vec![ln(self.length_scale_bounds); d];
        b.push(ln(self.signal_variance_bounds));
        b.push(ln(self.noise_variance_bounds));
        b
    }
}

/// Fitted hyperparameters (natural units, standardised targets).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hyperparameters {
    /// One length-scale per feature.
    pub length_scales: Vec<f64>,
    /// Signal variance σf².
    pub signal_variance: f64,
    /// Noise variance σn².
    pub noise_variance: f64,
}

impl Hyperparameters {
    fn from_log(theta: &[f64]) -> Self {
        let d = theta.len() - 2;
        Self {
            length_scales: theta[..d].iter().map(|v| v.exp()).collect(),
            signal_variance: theta[d].exp(),
            noise_variance: theta[d + 1].exp(),
        }
    }

    /// The log-parameter vector `(log ℓ.., log σf², log σn²)`.
    pub fn to_log(&self) -> Vec<f64> {
        let mut t: Vec<f64> = self.length_scales.iter().map(|v| v.ln()).collect();
        t.push(self.signal_variance.ln());
        t.push(self.noise_variance.ln());
        t
    }
}

/// Mean and standard deviation of a prediction (original target units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// Posterior mean.
    pub mean: f64,
    /// Posterior standard deviation of the latent function (noise excluded).
    pub std: f64,
}

/// A fitted Gaussian process.
#[derive(Clone, Debug)]
pub struct Gp {
    kernel: Kernel,
    x: Vec<Vec<f64>>,
    y_mean: f64,
    y_scale: f64,
    hyper: Hyperparameters,
    inv_ls2: Vec<f64>,
    l: DMatrix<f64>,
    alpha: DVector<f64>,
    lml: f64,
}

/// The objective of the hyperparameter fit, with a one-entry memo so that cost and gradient at
/// the same point share one factorisation.
struct Likelihood<'a> {
    kernel: Kernel,
    x: &'a [Vec<f64>],
    y: &'a DVector<f64>,
    nugget: f64,
    bounds: Vec<[f64; 2]>,
    memo: RefCell<Memo>,
}

/// Last evaluated point with its cost and gradient.
type Memo = Option<(Vec<f64>, f64, Vec<f64>)>;

/// Penalty stiffness outside the hyperparameter box.
const PENALTY: f64 = 10.0;

impl Likelihood<'_> {
    fn clamp(&self, theta: &[f64]) -> Vec<f64> {
        theta
            .iter()
            .zip(&self.bounds)
            .map(|(t, [lo, hi])| {
                if t.is_finite() {
                    t.clamp(*lo, *hi)
                } else {
                    *lo
                }
            })
            .collect()
    }

    fn covariance(&self, theta: &[f64]) -> (DMatrix<f64>, Vec<f64>) {
        let d = theta.len() - 2;
        let inv_ls2: Vec<f64> = theta[..d].iter().map(|t| (-2.0 * t).exp()).collect();
        let sf2 = theta[d].exp();
        let sn2 = theta[d + 1].exp();
        let n = self.x.len();
        let k = DMatrix::from_fn(n, n, |i, j| {
            let c = sf2
                * self
                    .kernel
                    .corr(scaled_dist2(&self.x[i], &self.x[j], &inv_ls2));
            if i == j { c + sn2 + self.nugget } else { c }
        });
        (k, inv_ls2)
    }

    /// Negative log marginal likelihood and its gradient at `theta` (inside the box).
    fn nll_and_grad(&self, theta: &[f64]) -> Option<(f64, Vec<f64>)> {
        let n = self.x.len();
        let d = theta.len() - 2;
        let (k, inv_ls2) = self.covariance(theta);
        let chol = k.cholesky()?;
        let alpha = chol.solve(self.y);
        let log_det: f64 = chol
            .l_dirty()
            .diagonal()
            .iter()
            .map(|v| v.ln())
            .sum::<f64>()
            * 2.0;
        let nll = 0.5 * self.y.dot(&alpha)
            + 0.5 * log_det
            + 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
        let k_inv = chol.inverse();
        let sf2 = theta[d].exp();
        let sn2 = theta[d + 1].exp();
        let mut grad = vec![0.0; d + 2];
        for i in 0..n {
            for j in 0..n {
                let w = alpha[i] * alpha[j] - k_inv[(i, j)];
                let r2 = scaled_dist2(&self.x[i], &self.x[j], &inv_ls2);
                if i != j {
                    let g = sf2 * self.kernel.dcorr_dlog_l(r2);
                    for (q, gq) in grad[..d].iter_mut().enumerate() {
                        let delta = self.x[i][q] - self.x[j][q];
                        *gq += w * g * delta * delta * inv_ls2[q];
                    }
                }
                grad[d] += w * sf2 * self.kernel.corr(r2);
                if i == j {
                    grad[d + 1] += w * sn2;
                }
            }
        }
        // d(nll) = −½ tr(W dK).
        grad.iter_mut().for_each(|g| *g *= -0.5);
        nll.is_finite().then_some((nll, grad))
    }

    fn evaluate(&self, theta: &[f64]) -> (f64, Vec<f64>) {
        if let Some((t, c, g)) = self.memo.borrow().as_ref()
            && t.as_slice() == theta
        {
            return (*c, g.clone());
        }
        let inside = self.clamp(theta);
        let (mut cost, mut grad) = self
            .nll_and_grad(&inside)
            .unwrap_or_else(|| (1e10, vec![0.0; theta.len()]));
        for (q, (t, c)) in theta.iter().zip(&inside).enumerate() {
            let excess = if t.is_finite() { t - c } else { 0.0 };
            if excess != 0.0 {
                cost += 0.5 * PENALTY * excess * excess;
                grad[q] = PENALTY * excess;
            }
        }
        *self.memo.borrow_mut() = Some((theta.to_vec(), cost, grad.clone()));
        (cost, grad)
    }
}

fn scaled_dist2(a: &[f64], b: &[f64], inv_ls2: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .zip(inv_ls2)
        .map(|((x, y), w)| (x - y) * (x - y) * w)
        .sum()
}

impl Gp {
    /// Fits a GP to features `x` (n rows of equal length d) and targets `y`.
    ///
    /// Starts: the default (`ℓ = 0.3`, `σf² = 1`, `σn² = 1e-3`), `warm` if given (e.g. the
    /// previous iteration's hyperparameters), and `settings.restarts` seeded random points in
    /// the central part of the box; with a warm start and no restarts, the warm start alone.
    /// The best local optimum wins.
    pub fn fit(
        x: &[Vec<f64>],
        y: &[f64],
        settings: &GpSettings,
        rng: &mut SplitMix64,
        warm: Option<&Hyperparameters>,
    ) -> Result<Self, SurrogateError> {
        settings.validate().map_err(SurrogateError::Settings)?;
        let n = x.len();
        if n < 2 || y.len() != n {
            return Err(SurrogateError::TooFewPoints {
                got: n.min(y.len()),
                need: 2,
            });
        }
        let d = x[0].len();
        if x.iter().any(|r| r.len() != d) {
            return Err(SurrogateError::Dimension);
        }
        if x.iter().flatten().chain(y).any(|v| !v.is_finite()) {
            return Err(SurrogateError::NonFinite);
        }
        let y_mean = y.iter().sum::<f64>() / n as f64;
        let var = y.iter().map(|v| (v - y_mean).powi(2)).sum::<f64>() / n as f64;
        let y_scale = if var > 0.0 { var.sqrt() } else { 1.0 };
        let ys = DVector::from_iterator(n, y.iter().map(|v| (v - y_mean) / y_scale));

        let lik = Likelihood {
            kernel: settings.kernel,
            x,
            y: &ys,
            nugget: settings.nugget,
            bounds: settings.log_bounds(d),
            memo: RefCell::new(None),
        };
        let mut starts = Vec::new();
        let warm = warm.filter(|w| w.length_scales.len() == d);
        if warm.is_none() || settings.restarts > 0 {
            let mut default = vec![0.3f64.ln(); d];
            default.push(0.0);
            default.push(1e-3f64.ln());
            starts.push(default);
        }
        if let Some(w) = warm {
            starts.push(w.to_log());
        }
        for _ in 0..settings.restarts {
            let mut t: Vec<f64> = (0..d)
                .map(|_| rng.uniform(0.05f64.ln(), 3f64.ln()))
                .collect();
            t.push(rng.uniform(0.3f64.ln(), 3f64.ln()));
            t.push(rng.uniform(1e-5f64.ln(), 1e-1f64.ln()));
            starts.push(t);
        }

        // The starts are independent: run them in parallel (on the rayon pool the caller
        // runs in, else rayon's global pool), each with its own likelihood memo; the best is
        // taken in start order (the first of equal costs), so the fit does not depend on the
        // threads.
        let fitted: Vec<(f64, Vec<f64>)> = starts
            .into_par_iter()
            .map(|start| {
                let lik = Likelihood {
                    memo: RefCell::new(None),
                    bounds: lik.bounds.clone(),
                    ..lik
                };
                let start = lik.clamp(&start);
                let candidate = optimise(&lik, start.clone(), settings.max_iters)
                    .unwrap_or_else(|| (lik.evaluate(&start).0, start));
                let theta = lik.clamp(&candidate.1);
                (lik.evaluate(&theta).0, theta)
            })
            .collect();
        let mut best: Option<(f64, Vec<f64>)> = None;
        for (cost, theta) in fitted {
            if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                best = Some((cost, theta));
            }
        }
        let (_, theta) = best.ok_or(SurrogateError::FitFailed)?;
        Self::with_log_hyperparameters(&lik, theta, y_mean, y_scale)
    }

    fn with_log_hyperparameters(
        lik: &Likelihood<'_>,
        theta: Vec<f64>,
        y_mean: f64,
        y_scale: f64,
    ) -> Result<Self, SurrogateError> {
        let (mut k, inv_ls2) = lik.covariance(&theta);
        // Escalate the jitter if the factorisation fails (duplicate inputs with tiny noise).
        let mut jitter = lik.nugget.max(1e-10);
        let chol = loop {
            match k.clone().cholesky() {
                Some(c) => break c,
                None if jitter < 1e-2 => {
                    for i in 0..k.nrows() {
                        k[(i, i)] += jitter * 10.0;
                    }
                    jitter *= 10.0;
                }
                None => return Err(SurrogateError::FitFailed),
            }
        };
        let alpha = chol.solve(lik.y);
        let lml = -lik.evaluate(&theta).0;
        Ok(Self {
            kernel: lik.kernel,
            x: lik.x.to_vec(),
            y_mean,
            y_scale,
            hyper: Hyperparameters::from_log(&theta),
            inv_ls2,
            l: chol.unpack(),
            alpha,
            lml,
        })
    }

    /// Prediction at `x` (original target units).
    pub fn predict(&self, x: &[f64]) -> Prediction {
        let sf2 = self.hyper.signal_variance;
        let kstar = DVector::from_iterator(
            self.x.len(),
            self.x
                .iter()
                .map(|xi| sf2 * self.kernel.corr(scaled_dist2(xi, x, &self.inv_ls2))),
        );
        let mean = kstar.dot(&self.alpha);
        let var = match self.l.solve_lower_triangular(&kstar) {
            Some(v) => (sf2 - v.norm_squared()).max(0.0),
            None => sf2,
        };
        Prediction {
            mean: self.y_mean + self.y_scale * mean,
            std: self.y_scale * var.sqrt(),
        }
    }

    /// The fitted hyperparameters.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hyper
    }

    /// Log marginal likelihood of the standardised targets at the fitted hyperparameters.
    pub fn log_marginal_likelihood(&self) -> f64 {
        self.lml
    }

    /// Number of training points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are no training points (never true for a fitted GP).
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// The covariance of a growing set of inputs under fixed hyperparameters, factorised once and
/// extended point by point (incremental Cholesky: `O(n²)` per added point instead of a new
/// `O(n³)` factorisation), so that the surrogate loop refits hyperparameters only now and then.
///
/// Targets are attached with [`targets`](Self::targets) (standardised there, as in
/// [`Gp::fit`]); several targets (e.g. ParEGO's scalarisations of one batch) share the factor
/// and the per-point kernel rows of [`row`](Self::row), so a query point costs one triangular
/// solve for all of them.
#[derive(Clone, Debug)]
pub struct GpFactor {
    kernel: Kernel,
    hyper: Hyperparameters,
    inv_ls2: Vec<f64>,
    nugget: f64,
    x: Vec<Vec<f64>>,
    /// Lower-triangular factor by rows: row `i` holds `L[i][0..=i]`.
    l: Vec<Vec<f64>>,
}

/// What the factor needs of one query point: the solve `v = L⁻¹k*` of its covariances with
/// the inputs, and the latent variance `σf² − vᵀv` (standardised units). The mean is
/// `vᵀβ` with the targets' `β = L⁻¹y`, so a row follows its factor when inputs are pushed
/// ([`GpFactor::extend_row`]) by appending to `v`.
#[derive(Clone, Debug)]
pub struct KernelRow {
    v: Vec<f64>,
    var: f64,
}

/// Standardised targets attached to a [`GpFactor`]: mean, scale and `β = L⁻¹ y_std`.
#[derive(Clone, Debug)]
pub struct Targets {
    mean: f64,
    scale: f64,
    beta: Vec<f64>,
}

impl GpFactor {
    /// A factor of the inputs `x` under `hyper` (an error if the covariance cannot be factorised
    /// even with escalated jitter).
    pub fn new(
        kernel: Kernel,
        hyper: &Hyperparameters,
        nugget: f64,
        x: &[Vec<f64>],
    ) -> Result<Self, SurrogateError> {
        let mut f = Self {
            kernel,
            inv_ls2: hyper.length_scales.iter().map(|l| 1.0 / (l * l)).collect(),
            hyper: hyper.clone(),
            nugget,
            x: Vec::with_capacity(x.len()),
            l: Vec::with_capacity(x.len()),
        };
        for p in x {
            f.push(p)?;
        }
        Ok(f)
    }

    /// The hyperparameters the factor was built with.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hyper
    }

    /// Number of inputs.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether the factor holds no input.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    fn cov(&self, a: &[f64], b: &[f64]) -> f64 {
        self.hyper.signal_variance * self.kernel.corr(scaled_dist2(a, b, &self.inv_ls2))
    }

    /// `L⁻¹ b` by forward substitution.
    fn forward(&self, b: &[f64]) -> Vec<f64> {
        let mut v = Vec::with_capacity(b.len());
        for (i, row) in self.l.iter().enumerate() {
            let s: f64 = row[..i].iter().zip(&v).map(|(a, b)| a * b).sum();
            v.push((b[i] - s) / row[i]);
        }
        v
    }

    /// Adds one input: the factor grows by one row (`O(n²)`). A point that duplicates an input
    /// gets escalated jitter on its diagonal.
    pub fn push(&mut self, p: &[f64]) -> Result<(), SurrogateError> {
        if p.iter().any(|v| !v.is_finite()) {
            return Err(SurrogateError::NonFinite);
        }
        if self.x.first().is_some_and(|q| q.len() != p.len()) || p.len() != self.inv_ls2.len() {
            return Err(SurrogateError::Dimension);
        }
        let k: Vec<f64> = self.x.iter().map(|q| self.cov(q, p)).collect();
        let mut row = self.forward(&k);
        let diag = self.hyper.signal_variance + self.hyper.noise_variance + self.nugget;
        let mut d2 = diag - row.iter().map(|v| v * v).sum::<f64>();
        let floor = 1e-10 * diag.max(f64::MIN_POSITIVE);
        if d2.is_nan() || d2 <= floor {
            d2 = floor.max(d2.abs() + floor);
        }
        row.push(d2.sqrt());
        if !row.iter().all(|v| v.is_finite()) {
            return Err(SurrogateError::FitFailed);
        }
        self.l.push(row);
        self.x.push(p.to_vec());
        Ok(())
    }

    /// Attaches targets (one per input, standardised here).
    pub fn targets(&self, y: &[f64]) -> Result<Targets, SurrogateError> {
        let n = self.x.len();
        if y.len() != n || n == 0 {
            return Err(SurrogateError::TooFewPoints {
                got: y.len().min(n),
                need: n.max(1),
            });
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(SurrogateError::NonFinite);
        }
        let mean = y.iter().sum::<f64>() / n as f64;
        let var = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        let scale = if var > 0.0 { var.sqrt() } else { 1.0 };
        let ys: Vec<f64> = y.iter().map(|v| (v - mean) / scale).collect();
        let beta = self.forward(&ys);
        Ok(Targets { mean, scale, beta })
    }

    /// The kernel row of a query point (shared by every set of targets).
    pub fn row(&self, x: &[f64]) -> KernelRow {
        let kstar: Vec<f64> = self.x.iter().map(|q| self.cov(q, x)).collect();
        let v = self.forward(&kstar);
        let var = (self.hyper.signal_variance - v.iter().map(|a| a * a).sum::<f64>()).max(0.0);
        KernelRow { v, var }
    }

    /// Brings the row of query point `x` up to date with inputs pushed since it was computed
    /// (`O(n)` per new input, the same numbers as [`row`](Self::row) up to rounding). The row
    /// must come from this factor or from one it grew from; a row longer than the factor is
    /// recomputed whole.
    pub fn extend_row(&self, row: &mut KernelRow, x: &[f64]) {
        if row.v.len() > self.x.len() {
            *row = self.row(x);
            return;
        }
        if row.v.len() == self.x.len() {
            return;
        }
        let mut var = self.hyper.signal_variance - row.v.iter().map(|a| a * a).sum::<f64>();
        for i in row.v.len()..self.x.len() {
            let k = self.cov(&self.x[i], x);
            let li = &self.l[i];
            let s: f64 = li[..i].iter().zip(&row.v).map(|(a, b)| a * b).sum();
            let vi = (k - s) / li[i];
            var -= vi * vi;
            row.v.push(vi);
        }
        row.var = var.max(0.0);
    }

    /// The prediction for targets `t` at a query point's kernel row.
    pub fn predict(&self, t: &Targets, row: &KernelRow) -> Prediction {
        let m: f64 = row.v.iter().zip(&t.beta).map(|(a, b)| a * b).sum();
        Prediction {
            mean: t.mean + t.scale * m,
            std: t.scale * row.var.sqrt(),
        }
    }
}

/// One L-BFGS run; `None` if argmin reports an error (the caller falls back to the start).
fn optimise(lik: &Likelihood<'_>, start: Vec<f64>, max_iters: u64) -> Option<(f64, Vec<f64>)> {
    let line_search = MoreThuenteLineSearch::new();
    let solver = LBFGS::new(line_search, 7)
        .with_tolerance_grad(1e-5)
        .ok()?
        .with_tolerance_cost(1e-9)
        .ok()?;
    let result = Executor::new(lik, solver)
        .configure(|state| state.param(start).max_iters(max_iters))
        .run()
        .ok()?;
    let state = result.state();
    let theta = state.get_best_param()?.clone();
    Some((state.get_best_cost(), theta))
}

impl CostFunction for &Likelihood<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, theta: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok(self.evaluate(theta).0)
    }
}

impl Gradient for &Likelihood<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, theta: &Vec<f64>) -> Result<Vec<f64>, argmin::core::Error> {
        Ok(self.evaluate(theta).1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut g = SplitMix64::new(seed);
        let x: Vec<Vec<f64>> = (0..n).map(|_| vec![g.next_f64(), g.next_f64()]).collect();
        // Depends strongly on x0, weakly on x1.
        let y = x.iter().map(|p| (6.0 * p[0]).sin() + 0.1 * p[1]).collect();
        (x, y)
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let (x, y) = data(15, 3);
        let ys = DVector::from_vec(y);
        for kernel in [Kernel::Matern52, Kernel::SquaredExponential] {
            let lik = Likelihood {
                kernel,
                x: &x,
                y: &ys,
                nugget: 1e-8,
                bounds: GpSettings::default().log_bounds(2),
                memo: RefCell::new(None),
            };
            let theta = vec![(0.4f64).ln(), (0.7f64).ln(), 0.3, (1e-2f64).ln()];
            let (_, g) = lik.nll_and_grad(&theta).unwrap();
            for q in 0..theta.len() {
                let h = 1e-6;
                let mut p = theta.clone();
                p[q] += h;
                let mut m = theta.clone();
                m[q] -= h;
                let fd =
                    (lik.nll_and_grad(&p).unwrap().0 - lik.nll_and_grad(&m).unwrap().0) / (2.0 * h);
                assert!(
                    (fd - g[q]).abs() < 1e-5 * (1.0 + fd.abs()),
                    "{kernel:?} q={q}: fd {fd} vs {}",
                    g[q]
                );
            }
        }
    }

    #[test]
    fn incremental_factor_matches_the_fitted_gp() {
        let (x, y) = data(25, 5);
        let mut rng = SplitMix64::new(1);
        let gp = Gp::fit(&x, &y, &GpSettings::default(), &mut rng, None).unwrap();
        // Built from the first 10 points and extended one by one to all 25.
        let mut f = GpFactor::new(
            Kernel::Matern52,
            gp.hyperparameters(),
            GpSettings::default().nugget,
            &x[..10],
        )
        .unwrap();
        for p in &x[10..] {
            f.push(p).unwrap();
        }
        assert_eq!(f.len(), 25);
        let t = f.targets(&y).unwrap();
        let mut g = SplitMix64::new(77);
        for _ in 0..20 {
            let q = vec![g.next_f64(), g.next_f64()];
            let a = gp.predict(&q);
            let b = f.predict(&t, &f.row(&q));
            assert!(
                (a.mean - b.mean).abs() < 1e-6 * (1.0 + a.mean.abs()),
                "{a:?} {b:?}"
            );
            assert!((a.std - b.std).abs() < 1e-5 * (1.0 + a.std), "{a:?} {b:?}");
        }
        // A row computed on the first 10 inputs and extended to all 25 equals a fresh row;
        // a row longer than the factor is recomputed.
        let short = GpFactor::new(
            Kernel::Matern52,
            gp.hyperparameters(),
            GpSettings::default().nugget,
            &x[..10],
        )
        .unwrap();
        for _ in 0..10 {
            let q = vec![g.next_f64(), g.next_f64()];
            let mut row = short.row(&q);
            f.extend_row(&mut row, &q);
            let (a, b) = (f.predict(&t, &f.row(&q)), f.predict(&t, &row));
            assert!(
                (a.mean - b.mean).abs() < 1e-9 * (1.0 + a.mean.abs()),
                "{a:?} {b:?}"
            );
            assert!((a.std - b.std).abs() < 1e-7 * (1.0 + a.std), "{a:?} {b:?}");
            short.extend_row(&mut row, &q);
            let t10 = short.targets(&y[..10]).unwrap();
            assert_eq!(
                short.predict(&t10, &row).mean,
                short.predict(&t10, &short.row(&q)).mean
            );
        }
        // A duplicated input is absorbed by jitter, not an error.
        f.push(&x[0].clone()).unwrap();
        assert!(f.targets(&[y.clone(), vec![y[0]]].concat()).is_ok());
        assert!(f.push(&[f64::NAN, 0.0]).is_err());
        assert!(f.push(&[0.0]).is_err());
    }

    #[test]
    fn fits_and_interpolates() {
        let (x, y) = data(30, 1);
        let gp = Gp::fit(
            &x,
            &y,
            &GpSettings::default(),
            &mut SplitMix64::new(0),
            None,
        )
        .unwrap();
        // Near-interpolation at training points, small std there.
        for (xi, yi) in x.iter().zip(&y) {
            let p = gp.predict(xi);
            assert!((p.mean - yi).abs() < 0.05, "{} vs {yi}", p.mean);
            assert!(p.std < 0.1);
        }
        // Generalises.
        let (xt, yt) = data(50, 99);
        let rmse = (xt
            .iter()
            .zip(&yt)
            .map(|(a, b)| (gp.predict(a).mean - b).powi(2))
            .sum::<f64>()
            / 50.0)
            .sqrt();
        assert!(rmse < 0.1, "rmse {rmse}");
        // ARD: the irrelevant feature gets the longer length-scale.
        let ls = &gp.hyperparameters().length_scales;
        assert!(ls[1] > ls[0], "{ls:?}");
        // Far from the data the std grows.
        assert!(gp.predict(&[5.0, 5.0]).std > gp.predict(&x[0]).std);
        assert!(gp.log_marginal_likelihood().is_finite());
    }

    #[test]
    fn deterministic_for_a_seed() {
        let (x, y) = data(20, 5);
        let a = Gp::fit(
            &x,
            &y,
            &GpSettings::default(),
            &mut SplitMix64::new(7),
            None,
        )
        .unwrap();
        let b = Gp::fit(
            &x,
            &y,
            &GpSettings::default(),
            &mut SplitMix64::new(7),
            None,
        )
        .unwrap();
        assert_eq!(a.hyperparameters(), b.hyperparameters());
        assert_eq!(a.predict(&[0.3, 0.3]), b.predict(&[0.3, 0.3]));
    }

    #[test]
    fn handles_constant_and_duplicate_data() {
        let x = vec![vec![0.5, 0.5], vec![0.5, 0.5], vec![0.1, 0.9]];
        let y = vec![1.0, 1.0, 1.0];
        let gp = Gp::fit(
            &x,
            &y,
            &GpSettings::default(),
            &mut SplitMix64::new(0),
            None,
        )
        .unwrap();
        assert!((gp.predict(&[0.2, 0.2]).mean - 1.0).abs() < 1e-6);
        assert!(
            Gp::fit(
                &x[..1],
                &y[..1],
                &GpSettings::default(),
                &mut SplitMix64::new(0),
                None
            )
            .is_err()
        );
        let bad = GpSettings {
            nugget: -1.0,
            ..GpSettings::default()
        };
        assert!(matches!(
            Gp::fit(&x, &y, &bad, &mut SplitMix64::new(0), None),
            Err(SurrogateError::Settings(_))
        ));
    }
}
