//! Adapter: the compliance chain of [`crate::compliance`] as a [`SpragCompliance`].
//!
//! The local law of one sprag is the chain's `δ_loc(N) = δ_in(N) + δ_out(ρN) + c_lin N`
//! (both Hertz contacts, strut compression, local ring bending) with the outer/inner force
//! ratio `ρ = cos W / cos V` taken at the baseline's limit attitude (it varies by < 2e-4 over
//! the working attitudes). The engine needs the *inverse* `N(δ)` in every load-solve
//! iteration; the chain's own inverse is a bisection, too slow for the integrator, so the
//! adapter inverts by Newton in `ln N` (for Palmgren `δ = k N^0.9 + c N` is convex in
//! `ln N`; started right of the root it converges monotonically, 3–5 iterations to 1e-14).
//! For Palmgren the closed form is used directly (coefficients from
//! [`ComplianceChain::contact_power_law`] and [`ComplianceChain::local_linear_compliance_m_per_n`],
//! checked against [`ComplianceChain::local_approach_m`] in the tests).
//!
//! [`ChainCompliance::new`] removes the ring bending from the local law and hands the chain's
//! influence function to the engine through
//! [`SpragCompliance::ring_bending_influence_m_per_n`], so the engine couples it between the
//! loaded sprags at their slot angles, as the statics' load sharing does.
//! [`ChainCompliance::from_chain`] keeps the chain's 15-equal-load bending term in the local
//! law instead (a sprag's bending whatever the others carry).

use super::compliance::SpragCompliance;
use crate::compliance::ComplianceChain;
use crate::params::ApproachModel;
use crate::statics::InstalledClutch;

/// [`SpragCompliance`] over a [`ComplianceChain`].
#[derive(Debug, Clone)]
pub struct ChainCompliance {
    chain: ComplianceChain,
    force_ratio: f64,
    /// Palmgren closed form `δ = k N^0.9 + c N` when the chain uses Palmgren.
    palmgren: Option<(f64, f64)>,
    global: f64,
    /// Ring bending per newton under equal, equally spaced loads, taken out of the local law
    /// when the bending is coupled (0 otherwise).
    bending_removed: f64,
}

const P: f64 = 0.9;

impl ChainCompliance {
    /// The adapter for an installed clutch (force ratio at the baseline's limit attitude),
    /// with ring bending coupled between sprags: the local law is contacts + strut only, and
    /// the bending influence function is exposed for the engine's coupled load solve.
    pub fn new(installed: &InstalledClutch) -> Self {
        let ratio = installed.limit_force_ratio(installed.baseline());
        let chain = installed.chain().clone();
        let bending =
            chain.local_linear_compliance_m_per_n(ratio) - chain.body_compliance_m_per_n();
        let mut me = Self::from_chain(chain, ratio);
        me.bending_removed = bending;
        if let Some((k, c)) = me.palmgren {
            me.palmgren = Some((k, c - bending));
        }
        me
    }

    /// Whether ring bending is coupled (not in the local law).
    pub fn is_coupled(&self) -> bool {
        self.bending_removed > 0.0
    }

    /// The adapter for a chain and an outer/inner force ratio, with the chain's 15-equal-load
    /// ring bending kept in the local law (nothing coupled).
    pub fn from_chain(chain: ComplianceChain, force_ratio: f64) -> Self {
        let palmgren = (chain.approach_model() == ApproachModel::Palmgren).then(|| {
            let law = chain.contact_power_law(force_ratio, 5900.0);
            (
                law.coefficient,
                chain.local_linear_compliance_m_per_n(force_ratio),
            )
        });
        let global = chain.global_compliance_m_per_n(force_ratio);
        Self {
            chain,
            force_ratio,
            palmgren,
            global,
            bending_removed: 0.0,
        }
    }

    /// The wrapped chain.
    pub fn chain(&self) -> &ComplianceChain {
        &self.chain
    }

    /// Outer/inner force ratio used.
    pub fn force_ratio(&self) -> f64 {
        self.force_ratio
    }

    /// `(δ(N), dδ/dN)`.
    fn forward(&self, n: f64) -> (f64, f64) {
        match self.palmgren {
            Some((k, c)) => {
                let a = k * n.powf(P);
                (a + c * n, P * a / n + c)
            }
            None => {
                let d = self.chain.local_approach_m(n, self.force_ratio);
                let s = self.chain.local_stiffness_n_per_m(n, self.force_ratio);
                (d - self.bending_removed * n, 1.0 / s - self.bending_removed)
            }
        }
    }

    /// Inverse: N with δ(N) = `approach_m` (Newton in ln N, safeguarded).
    fn inverse(&self, approach_m: f64) -> f64 {
        self.inverse_from(approach_m, None)
    }

    /// The inverse started from `guess` (a previous solution) when given: δ is convex in
    /// ln N, so Newton from either side converges (from the left the first step overshoots to
    /// the right, then it is monotone); one or two iterations from a close guess.
    fn inverse_from(&self, approach_m: f64, guess: Option<f64>) -> f64 {
        self.solve_inverse(approach_m, guess).0
    }

    /// [`Self::inverse_from`] and the number of iterations it took (each one evaluation of
    /// the law, except a first one at a checked guess).
    fn solve_inverse(&self, approach_m: f64, guess: Option<f64>) -> (f64, u32) {
        if approach_m.is_nan() || approach_m <= 0.0 {
            return (0.0, 0);
        }
        // Start right of the root: the power-law part alone overestimates N.
        let cold = || match self.palmgren {
            Some((k, _)) => (approach_m / k).powf(1.0 / P),
            None => {
                let law = self.chain.contact_power_law(self.force_ratio, 5900.0);
                (approach_m / law.coefficient).powf(1.0 / law.exponent) * 1.5
            }
        };
        // The law at the start point when it is already known (the guess's check), so the
        // first iteration does not evaluate it again.
        let mut at_start = None;
        let mut n = match guess {
            Some(g) if g > 0.0 && g.is_finite() => {
                // Left of the root and far: a Newton step in ln N could overshoot by orders of
                // magnitude, so start right of the root instead.
                let (d, dd) = self.forward(g);
                if d < approach_m && (approach_m - d) / (g * dd) > 1.0 {
                    cold()
                } else {
                    at_start = Some((d, dd));
                    g
                }
            }
            _ => cold(),
        };
        let (mut lo, mut hi) = (0.0_f64, f64::INFINITY);
        let mut iterations = 0;
        while iterations < 60 {
            iterations += 1;
            let (d, dd) = at_start.take().unwrap_or_else(|| self.forward(n));
            let f = d - approach_m;
            if f > 0.0 {
                hi = hi.min(n);
            } else {
                lo = lo.max(n);
            }
            // Newton in ln N: d/d(ln N) δ = N dδ/dN.
            let step = f / (n * dd);
            let newton = n * (-step).exp();
            // Converged: the Newton iterate is the answer. Tested before the bracket, since a
            // step below the tolerance can land on the bound just set (n itself), and the
            // bracket test would then throw the converged value away for a bisection (it did
            // in about half of all iterations before engine-4.2).
            if (newton - n).abs() <= 1e-14 * newton {
                return (newton, iterations);
            }
            n = if newton > lo && newton < hi && newton.is_finite() {
                newton
            } else if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                2.0 * n
            };
        }
        (n, iterations)
    }
}

impl SpragCompliance for ChainCompliance {
    fn local_approach_m(&self, normal_force_n: f64) -> f64 {
        if normal_force_n <= 0.0 {
            0.0
        } else {
            self.forward(normal_force_n).0
        }
    }

    fn local_force_n(&self, approach_m: f64) -> f64 {
        self.inverse(approach_m)
    }

    fn local_stiffness_n_m(&self, approach_m: f64) -> f64 {
        self.local_force_and_stiffness(approach_m).1
    }

    fn local_force_and_stiffness(&self, approach_m: f64) -> (f64, f64) {
        let n = self.inverse(approach_m);
        if n <= 0.0 {
            return (0.0, 0.0);
        }
        (n, 1.0 / self.forward(n).1)
    }

    fn local_approach_and_compliance(&self, normal_force_n: f64) -> (f64, f64) {
        self.forward(normal_force_n)
    }

    fn local_force_and_stiffness_near(&self, approach_m: f64, guess_n: f64) -> (f64, f64) {
        let n = self.inverse_from(approach_m, Some(guess_n));
        if n <= 0.0 {
            return (0.0, 0.0);
        }
        (n, 1.0 / self.forward(n).1)
    }

    fn local_energy_j(&self, approach_m: f64) -> f64 {
        let n = self.inverse(approach_m);
        if n <= 0.0 {
            return 0.0;
        }
        match self.palmgren {
            // ∫N dδ = Nδ − ∫δ dN = Nδ − (k N^1.9/1.9 + c N²/2).
            Some((k, c)) => n * approach_m - (k * n.powf(P + 1.0) / (P + 1.0) + 0.5 * c * n * n),
            None => {
                // Gauss–Legendre on ∫δ dN over [0, N] with N = n s² substitution.
                let mut sum = 0.0;
                for (x, w) in super::compliance::gauss8() {
                    let s = 0.5 * (x + 1.0);
                    let ni = n * s * s;
                    sum += 0.5 * w * self.local_approach_m(ni) * 2.0 * n * s;
                }
                n * approach_m - sum
            }
        }
    }

    fn global_compliance_m_per_n(&self) -> f64 {
        self.global
    }

    fn centrifugal_gap_growth_m(&self, inner_rad_s: f64, outer_rad_s: f64) -> f64 {
        self.chain.centrifugal_take_up_m(inner_rad_s, outer_rad_s)
    }

    fn centrifugal_gap_growth_rate_m_s(
        &self,
        inner_rad_s: f64,
        outer_rad_s: f64,
        inner_accel: f64,
        outer_accel: f64,
    ) -> f64 {
        // Both growths are ∝ ω²: d/dt = 2 u(ω) ω̇ / ω.
        let gi = -self.chain.centrifugal_take_up_m(inner_rad_s, 0.0);
        let go = self.chain.centrifugal_take_up_m(0.0, outer_rad_s);
        let mut r = 0.0;
        if outer_rad_s != 0.0 {
            r += 2.0 * go * outer_accel / outer_rad_s;
        }
        if inner_rad_s != 0.0 {
            r -= 2.0 * gi * inner_accel / inner_rad_s;
        }
        r
    }

    fn peak_pressure_pa(&self, normal_force_n: f64) -> f64 {
        let pi = self.chain.inner_contact().peak_pressure_pa(normal_force_n);
        let po = self
            .chain
            .outer_contact()
            .peak_pressure_pa(self.force_ratio * normal_force_n);
        pi.max(po)
    }

    fn ring_bending_influence_m_per_n(&self, angle_rad: f64) -> f64 {
        if self.is_coupled() {
            self.chain
                .ring_bending_influence_m_per_n(angle_rad, self.force_ratio)
        } else {
            0.0
        }
    }

    fn describe(&self) -> String {
        format!(
            "{}compliance chain ({:?} contacts, force ratio {:.6}, c_g {:.6e} m/N)",
            if self.is_coupled() {
                "coupled-bending "
            } else {
                ""
            },
            self.chain.approach_model(),
            self.force_ratio,
            self.global
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ModelParams;

    #[test]
    fn coupled_adapter_sums_back_to_the_local_law_under_equal_loads() {
        let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
        let ratio = inst.limit_force_ratio(inst.baseline());
        let local = ChainCompliance::from_chain(inst.chain().clone(), ratio);
        let coupled = ChainCompliance::new(&inst);
        assert!(coupled.is_coupled() && !local.is_coupled());
        let n = inst.sprag_count();
        let bend: f64 = (0..n)
            .map(|j| {
                coupled.ring_bending_influence_m_per_n(
                    2.0 * std::f64::consts::PI * j as f64 / n as f64,
                )
            })
            .sum();
        assert!(bend > 0.0);
        for f in [50.0, 1000.0, 5900.0] {
            let sum = coupled.local_approach_m(f) + bend * f;
            assert!(
                (sum / local.local_approach_m(f) - 1.0).abs() < 1e-9,
                "{f}: {sum} vs {}",
                local.local_approach_m(f)
            );
            let back = coupled.local_force_n(coupled.local_approach_m(f));
            assert!((back / f - 1.0).abs() < 1e-10);
        }
    }

    #[test]
    fn adapter_matches_the_chain() {
        for model in [ApproachModel::Palmgren, ApproachModel::Johnson] {
            let mut p = ModelParams::default();
            p.contact.approach_model = model;
            let inst = InstalledClutch::from_study(&p).unwrap();
            let rho = inst.limit_force_ratio(inst.baseline());
            let a = ChainCompliance::from_chain(inst.chain().clone(), rho);
            for n in [10.0, 500.0, 5900.0, 12000.0] {
                let d = inst.chain().local_approach_m(n, rho);
                assert!(
                    (a.local_approach_m(n) / d - 1.0).abs() < 1e-12,
                    "{model:?} {n}"
                );
                assert!(
                    (a.local_force_n(d) / n - 1.0).abs() < 1e-10,
                    "{model:?} {n}"
                );
                let k = inst.chain().local_stiffness_n_per_m(n, rho);
                assert!(
                    (a.local_stiffness_n_m(d) / k - 1.0).abs() < 1e-8,
                    "{model:?} {n}"
                );
                // Energy by differentiation.
                let h = d * 1e-5;
                let fd = (a.local_energy_j(d + h) - a.local_energy_j(d - h)) / (2.0 * h);
                assert!((fd / n - 1.0).abs() < 1e-5, "{model:?} {n}: {fd}");
            }
            let rate = a.centrifugal_gap_growth_rate_m_s(1900.0, 2000.0, 300.0, -700.0);
            let dt = 1e-6;
            let fd = (a.centrifugal_gap_growth_m(1900.0 + 300.0 * dt, 2000.0 - 700.0 * dt)
                - a.centrifugal_gap_growth_m(1900.0 - 300.0 * dt, 2000.0 + 700.0 * dt))
                / (2.0 * dt);
            assert!((rate / fd - 1.0).abs() < 1e-6, "{rate} {fd}");
        }
    }
}

#[cfg(test)]
mod warm_start_tests {
    use super::*;
    use crate::params::ModelParams;

    #[test]
    fn warm_started_inverse_matches_the_cold_one() {
        let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
        let ratio = inst.limit_force_ratio(inst.baseline());
        for a in [
            ChainCompliance::new(&inst),
            ChainCompliance::from_chain(inst.chain().clone(), ratio),
        ] {
            for n in [1e-3, 1.0, 50.0, 5900.0, 20000.0] {
                let d = a.local_approach_m(n);
                for g in [1e-12, 1e-3, 0.5 * n, n, 2.0 * n, 1e7] {
                    let (f, _) = a.local_force_and_stiffness_near(d, g);
                    assert!((f / n - 1.0).abs() < 1e-9, "n {n} guess {g}: {f}");
                }
                // Newton converges without falling back to bisection at the end: from the
                // root itself one or two iterations, from a cold start a handful.
                let (f, at_root) = a.solve_inverse(d, Some(n));
                assert!(
                    (f / n - 1.0).abs() < 1e-12 && at_root <= 2,
                    "n {n}: {at_root}"
                );
                let (f, cold) = a.solve_inverse(d, None);
                assert!((f / n - 1.0).abs() < 1e-12 && cold <= 12, "n {n}: {cold}");
            }
        }
    }
}
