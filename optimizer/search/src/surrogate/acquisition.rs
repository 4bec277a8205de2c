//! Acquisition functions: expected improvement, ParEGO scalarisation, exact 2-D expected
//! hypervolume improvement, and the probability-of-success model that discounts them.

use serde::{Deserialize, Serialize};

use super::gp::Prediction;
use super::{normal_cdf, normal_pdf};
use crate::rng::SplitMix64;

/// Which acquisition the surrogate search uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Acquisition {
    /// Exact expected hypervolume improvement (two objectives; ParEGO otherwise).
    #[default]
    Ehvi,
    /// ParEGO: random augmented-Tchebycheff scalarisation + expected improvement.
    Parego,
}

/// Expected improvement below `best` of a Gaussian prediction (minimisation):
/// `(best − μ) Φ(z) + σ φ(z)`, `z = (best − μ)/σ`; `max(best − μ, 0)` when `σ = 0`.
pub fn expected_improvement(best: f64, p: Prediction) -> f64 {
    partial_expectation(best, p.mean, p.std)
}

/// `E[max(0, v − Y)]` for `Y ~ N(μ, σ²)`.
fn partial_expectation(v: f64, mu: f64, sigma: f64) -> f64 {
    if sigma <= 0.0 || !sigma.is_finite() {
        return (v - mu).max(0.0);
    }
    let z = (v - mu) / sigma;
    ((v - mu) * normal_cdf(z) + sigma * normal_pdf(z)).max(0.0)
}

/// Sorted (by the first objective) non-dominated points of `front` that strictly dominate
/// `reference`.
fn staircase(front: &[[f64; 2]], reference: [f64; 2]) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = front
        .iter()
        .copied()
        .filter(|p| p[0] < reference[0] && p[1] < reference[1])
        .collect();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(pts.len());
    for p in pts {
        if out.last().is_none_or(|q| p[1] < q[1]) {
            out.push(p);
        }
    }
    out
}

/// Strips of the region not dominated by the staircase: `(l, h, v)` = x-interval `[l, h)`
/// (`l = −∞` for the first) below height `v`.
fn strips(stairs: &[[f64; 2]], reference: [f64; 2]) -> Vec<(f64, f64, f64)> {
    let n = stairs.len();
    (0..=n)
        .map(|i| {
            let l = if i == 0 {
                f64::NEG_INFINITY
            } else {
                stairs[i - 1][0]
            };
            let h = if i == n { reference[0] } else { stairs[i][0] };
            let v = if i == 0 {
                reference[1]
            } else {
                stairs[i - 1][1]
            };
            (l, h, v)
        })
        .collect()
}

/// Exact expected hypervolume improvement of a point with independent Gaussian objectives
/// `p[0]`, `p[1]` over `front` (minimisation, bounded by `reference`).
///
/// The region not dominated by the front is a union of strips `[l_i, h_i) × (−∞, v_i)`; the
/// improvement of a point `y` is `Σ_i (max(0, h_i − y1) − max(0, l_i − y1)) · max(0, v_i − y2)`,
/// whose expectation factorises into one-dimensional partial expectations.
pub fn ehvi_2d(front: &[[f64; 2]], reference: [f64; 2], p: [Prediction; 2]) -> f64 {
    let stairs = staircase(front, reference);
    let psi1 = |b: f64| {
        if b == f64::NEG_INFINITY {
            0.0
        } else {
            partial_expectation(b, p[0].mean, p[0].std)
        }
    };
    strips(&stairs, reference)
        .into_iter()
        .map(|(l, h, v)| (psi1(h) - psi1(l)).max(0.0) * partial_expectation(v, p[1].mean, p[1].std))
        .sum()
}

/// Hypervolume improvement of adding `y` to `front` (deterministic; 0 if `y` is dominated or
/// outside the reference box).
pub fn hvi_2d(front: &[[f64; 2]], reference: [f64; 2], y: [f64; 2]) -> f64 {
    let stairs = staircase(front, reference);
    strips(&stairs, reference)
        .into_iter()
        .map(|(l, h, v)| {
            let width = (h - y[0]).max(0.0)
                - if l.is_finite() {
                    (l - y[0]).max(0.0)
                } else {
                    0.0
                };
            width.max(0.0) * (v - y[1]).max(0.0)
        })
        .sum()
}

/// A weight vector drawn uniformly from the `k`-simplex (sorted uniforms' spacings).
pub fn simplex_weights(k: usize, rng: &mut SplitMix64) -> Vec<f64> {
    if k <= 1 {
        return vec![1.0; k];
    }
    let mut cuts: Vec<f64> = (0..k - 1).map(|_| rng.next_f64()).collect();
    cuts.sort_by(f64::total_cmp);
    let mut w = Vec::with_capacity(k);
    let mut prev = 0.0;
    for c in cuts {
        w.push(c - prev);
        prev = c;
    }
    w.push(1.0 - prev);
    w
}

/// Augmented Tchebycheff scalarisation `max_j λ_j f_j + ρ Σ_j λ_j f_j` of normalised
/// objectives (ParEGO uses `ρ = 0.05`).
pub fn augmented_tchebycheff(normalised: &[f64], weights: &[f64], rho: f64) -> f64 {
    let terms = normalised.iter().zip(weights).map(|(f, w)| f * w);
    let max = terms.clone().fold(f64::NEG_INFINITY, f64::max);
    max + rho * terms.sum::<f64>()
}

/// Probability that a design is feasible (simulates without failure and meets the
/// constraints), as a kernel-smoothed success rate:
///
/// `p(x) = (m · p̄ + Σ_i k(x, x_i) s_i) / (m + Σ_i k(x, x_i))`,
///
/// with `s_i ∈ {0, 1}` the observed successes, `k` a squared-exponential kernel of length-scale
/// `ℓ` (feature units), `m = 1` prior pseudo-observation and `p̄ = (1 + Σ s_i)/(2 + n)` the
/// smoothed overall rate. Far from all data `p → p̄` (a constant factor that does not change the
/// ranking); next to a failed design `p` drops towards 0.
#[derive(Clone, Debug)]
pub struct SuccessModel {
    x: Vec<Vec<f64>>,
    success: Vec<bool>,
    prior: f64,
    inv_ls2: f64,
}

impl SuccessModel {
    /// Pseudo-observations of the prior rate.
    pub const PRIOR_WEIGHT: f64 = 1.0;

    /// A model from observed features and outcomes.
    pub fn new(x: Vec<Vec<f64>>, success: Vec<bool>, length_scale: f64) -> Self {
        let n = success.len();
        let ok = success.iter().filter(|s| **s).count();
        Self {
            x,
            success,
            prior: (1.0 + ok as f64) / (2.0 + n as f64),
            inv_ls2: 1.0 / (length_scale * length_scale).max(1e-12),
        }
    }

    /// Whether every observation was a success (then the model is a constant and can be
    /// skipped).
    pub fn all_successful(&self) -> bool {
        self.success.iter().all(|s| *s)
    }

    /// Probability of success at `x`.
    pub fn probability(&self, x: &[f64]) -> f64 {
        let mut num = Self::PRIOR_WEIGHT * self.prior;
        let mut den = Self::PRIOR_WEIGHT;
        for (xi, s) in self.x.iter().zip(&self.success) {
            let d2: f64 = xi.iter().zip(x).map(|(a, b)| (a - b) * (a - b)).sum();
            let k = (-0.5 * d2 * self.inv_ls2).exp();
            den += k;
            if *s {
                num += k;
            }
        }
        num / den
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pred(mean: f64, std: f64) -> Prediction {
        Prediction { mean, std }
    }

    #[test]
    fn ei_limits() {
        assert_eq!(expected_improvement(1.0, pred(0.5, 0.0)), 0.5);
        assert_eq!(expected_improvement(1.0, pred(1.5, 0.0)), 0.0);
        // At the incumbent with σ = 1: φ(0) = 0.3989.
        assert!((expected_improvement(0.0, pred(0.0, 1.0)) - 0.398_942_28).abs() < 1e-6);
        assert!(expected_improvement(0.0, pred(5.0, 1.0)) < 1e-5);
    }

    #[test]
    fn hvi_by_hand() {
        let front = [[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]];
        let r = [4.0, 4.0];
        // (1.5, 1.5) adds the cells [1.5,2)x[1.5,3) (0.5·1.5) + [2,3)x[1.5,2) (1·0.5) = 1.25.
        assert!((hvi_2d(&front, r, [1.5, 1.5]) - 1.25).abs() < 1e-12);
        assert_eq!(hvi_2d(&front, r, [2.5, 2.5]), 0.0);
        assert_eq!(hvi_2d(&front, r, [5.0, 0.0]), 0.0);
        // Into an empty front: the whole box.
        assert_eq!(hvi_2d(&[], r, [1.0, 2.0]), 6.0);
        // The same through the hypervolume module.
        let hv = |pts: &[[f64; 2]]| {
            crate::pareto::hypervolume(
                &pts.iter().map(|p| p.to_vec()).collect::<Vec<_>>(),
                &crate::pareto::ReferencePoint::new(r.to_vec()).unwrap(),
            )
            .unwrap()
        };
        let mut more = front.to_vec();
        more.push([1.5, 1.5]);
        assert!((hv(&more) - hv(&front) - 1.25).abs() < 1e-12);
    }

    #[test]
    fn ehvi_matches_deterministic_limit_and_monte_carlo() {
        let front = [[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]];
        let r = [4.0, 4.0];
        let e0 = ehvi_2d(&front, r, [pred(1.5, 0.0), pred(1.5, 0.0)]);
        assert!((e0 - 1.25).abs() < 1e-12);

        let (m1, s1, m2, s2) = (2.2, 0.6, 1.8, 0.4);
        let exact = ehvi_2d(&front, r, [pred(m1, s1), pred(m2, s2)]);
        let mut g = SplitMix64::new(11);
        let mut gauss = || {
            // Box–Muller.
            let u1 = g.next_f64().max(1e-300);
            let u2 = g.next_f64();
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        };
        let n = 200_000;
        let mc: f64 = (0..n)
            .map(|_| {
                let y = [m1 + s1 * gauss(), m2 + s2 * gauss()];
                hvi_2d(&front, r, y)
            })
            .sum::<f64>()
            / n as f64;
        assert!(
            (exact - mc).abs() < 0.01 * exact.max(0.01),
            "exact {exact} vs mc {mc}"
        );
    }

    #[test]
    fn weights_on_simplex() {
        let mut g = SplitMix64::new(3);
        for k in 1..5 {
            let w = simplex_weights(k, &mut g);
            assert_eq!(w.len(), k);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(w.iter().all(|v| *v >= 0.0));
        }
        assert_eq!(
            augmented_tchebycheff(&[0.2, 0.8], &[0.5, 0.5], 0.05),
            0.4 + 0.025
        );
    }

    #[test]
    fn success_model_drops_near_failures() {
        let m = SuccessModel::new(
            vec![vec![0.0, 0.0], vec![1.0, 1.0], vec![0.9, 1.0]],
            vec![false, true, true],
            0.1,
        );
        assert!(m.probability(&[0.0, 0.0]) < 0.4);
        assert!(m.probability(&[1.0, 1.0]) > 0.75);
        let far = m.probability(&[10.0, -10.0]);
        assert!((far - 0.6).abs() < 1e-9, "{far}"); // (1 + 2)/(2 + 3)
        assert!(!m.all_successful());
    }
}
