//! Surrogate models for the design search: Gaussian-process regression over design features
//! and multi-objective acquisition functions.
//!
//! **Why a small GP of our own.** The maintained Rust GP crates were checked and do not fit:
//! `friedrich` 0.6 has isotropic kernels only (no per-feature length-scales, which the mixed
//! design features here need), fits hyperparameters with its own gradient loop rather than
//! argmin, and pulls a second nalgebra (0.34) plus `rand` 0.10 and `chrono`; `egobox-gp` brings
//! the linfa/ndarray stack (ndarray, linfa, linfa-pls, ndarray-stats, …), far heavier than the
//! ~400 lines it would replace. [`gp::Gp`] is the textbook model (Rasmussen & Williams,
//! alg. 2.1) on nalgebra's Cholesky, with hyperparameters fitted by argmin's L-BFGS on the
//! analytic gradient of the log marginal likelihood, from a default start, an optional warm
//! start and a few seeded random starts.
//!
//! **Acquisitions** ([`Acquisition`]) for two or more objectives:
//!
//! * ParEGO (Knowles 2006): per batch slot a seeded random weight vector, augmented Tchebycheff
//!   scalarisation of the objectives normalised over the observed range, one GP on the
//!   scalarised values, expected improvement ([`expected_improvement`]);
//! * EHVI: one GP per objective, exact expected hypervolume improvement for two objectives
//!   ([`ehvi_2d`], a strip decomposition of the non-dominated region: `O(n)` per candidate);
//!   batches by the "kriging believer" (each pick's predicted mean joins the front before the
//!   next pick). With more than two objectives the search uses ParEGO.
//!
//! **Failures are data.** Failed or infeasible simulations are excluded from the regression
//! targets, but a [`SuccessModel`] (a kernel-smoothed success rate, see there) multiplies the
//! acquisition, so candidates near failed designs are less attractive.
//!
//! **Spaces too large to list** ([`encoding`]): a problem may describe its space as a
//! mixed-integer [`Encoding`] (one small integer per variable, e.g. a slot's sprag type or its
//! Δ on the grid); the search then proposes designs by maximising the acquisition over the
//! encoding ([`Maximiser`]: a seeded random pool, the neighbours of the incumbent front and
//! hill climbs from the best of them), never by scoring a list of the whole space.
//!
//! **Randomness** comes from [`SplitMix64`](crate::rng::SplitMix64) seeded from the study's
//! seed; every draw is made in a fixed order, so a search is reproducible.

pub mod acquisition;
pub mod encoding;
pub mod gp;

pub use acquisition::{
    Acquisition, SuccessModel, augmented_tchebycheff, ehvi_2d, expected_improvement, hvi_2d,
    simplex_weights,
};
pub use encoding::{Encoding, Maximiser, Point};
pub use gp::{Gp, GpFactor, GpSettings, Hyperparameters, Kernel, KernelRow, Prediction, Targets};

/// Errors of the surrogate models.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SurrogateError {
    /// Invalid settings (every problem listed).
    #[error("invalid surrogate settings: {}", crate::settings::joined(.0))]
    Settings(Vec<crate::settings::SettingProblem>),
    /// Not enough data to fit.
    #[error("need at least {need} points to fit, got {got}")]
    TooFewPoints {
        /// Points given.
        got: usize,
        /// Points needed.
        need: usize,
    },
    /// Feature vectors of different lengths.
    #[error("feature vectors differ in length")]
    Dimension,
    /// NaN or infinite data.
    #[error("non-finite feature or target value")]
    NonFinite,
    /// No start of the hyperparameter fit gave a usable model.
    #[error("Gaussian-process fit failed")]
    FitFailed,
}

/// Standard normal density.
pub fn normal_pdf(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Standard normal distribution function, via [`erfc`].
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// Complementary error function (Chebyshev fit of Press et al., *Numerical Recipes* §6.2;
/// fractional error below 1.2e-7 everywhere, ample for acquisition values).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_functions() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-7);
        assert!((normal_cdf(1.959_964) - 0.975).abs() < 1e-6);
        assert!((normal_cdf(-1.0) - 0.158_655_25).abs() < 1e-6);
        assert!(normal_cdf(-40.0) >= 0.0 && normal_cdf(40.0) <= 1.0);
        assert!((normal_pdf(0.0) - 0.398_942_28).abs() < 1e-8);
        assert!((erfc(0.5) - 0.479_500_12).abs() < 1e-7);
    }
}
