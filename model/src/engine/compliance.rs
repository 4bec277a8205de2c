//! The compliance interface the engine needs, and a provisional implementation.
//!
//! The engine sees the clutch's compliance chain through [`SpragCompliance`]: the *local*
//! force–approach law of one sprag (both line contacts and whatever else is local to it,
//! as one nonlinear spring), the *global* linear compliance shared by every sprag (ring
//! growth and shrink under the sum of the sprag forces), the centrifugal gap growth and the
//! Hertz peak pressure. The production implementation is an adapter over the compliance
//! chain of [`crate::compliance`] ([`super::chain::ChainCompliance`]);
//! [`ProvisionalCompliance`] is a self-contained closed-form stand-in kept as a test double
//! (Palmgren at both contacts, linear Lamé-like global compliance).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// What the engine needs from the compliance chain. SI units; forces are the inner normal
/// force of one sprag.
pub trait SpragCompliance: Sync {
    /// Local approach of one sprag (m) at inner normal force `normal_force_n` (≥ 0).
    fn local_approach_m(&self, normal_force_n: f64) -> f64;
    /// Inner normal force (N) at local approach `approach_m`; 0 for `approach_m ≤ 0`.
    fn local_force_n(&self, approach_m: f64) -> f64;
    /// Local stiffness dN/dδ (N/m) at local approach `approach_m` (0 for `approach_m ≤ 0`).
    fn local_stiffness_n_m(&self, approach_m: f64) -> f64;
    /// Global compliance c_g (m/N): common radial take-up per newton of the sum of the
    /// inner normal forces.
    fn global_compliance_m_per_n(&self) -> f64;
    /// Net centrifugal gap growth (m) with the inner race at `inner_rad_s` and the outer race
    /// at `outer_rad_s` (outer bore growth minus inner race growth).
    fn centrifugal_gap_growth_m(&self, inner_rad_s: f64, outer_rad_s: f64) -> f64;
    /// Hertz peak pressure p0 (Pa), the larger of the two contacts, at inner normal force
    /// `normal_force_n`.
    fn peak_pressure_pa(&self, normal_force_n: f64) -> f64;

    /// Force and stiffness together (one evaluation where an implementation can share work).
    fn local_force_and_stiffness(&self, approach_m: f64) -> (f64, f64) {
        (
            self.local_force_n(approach_m),
            self.local_stiffness_n_m(approach_m),
        )
    }

    /// Elastic energy stored in the local spring at approach `approach_m` (J), `∫₀^δ N dδ`.
    /// The default integrates [`Self::local_force_n`] by 8-point Gauss–Legendre on a
    /// substitution `δ = δ_max s^2` that resolves the power-law start.
    fn local_energy_j(&self, approach_m: f64) -> f64 {
        if approach_m <= 0.0 {
            return 0.0;
        }
        let mut sum = 0.0;
        for (x, w) in GAUSS8 {
            let s = 0.5 * (x + 1.0);
            let d = approach_m * s * s;
            sum += 0.5 * w * self.local_force_n(d) * 2.0 * approach_m * s;
        }
        sum
    }

    /// Rate of the centrifugal gap growth (m/s) for given speeds and accelerations. The
    /// default differentiates [`Self::centrifugal_gap_growth_m`] by central differences.
    fn centrifugal_gap_growth_rate_m_s(
        &self,
        inner_rad_s: f64,
        outer_rad_s: f64,
        inner_accel: f64,
        outer_accel: f64,
    ) -> f64 {
        let hi = 1e-4 * inner_rad_s.abs().max(1.0);
        let ho = 1e-4 * outer_rad_s.abs().max(1.0);
        let di = (self.centrifugal_gap_growth_m(inner_rad_s + hi, outer_rad_s)
            - self.centrifugal_gap_growth_m(inner_rad_s - hi, outer_rad_s))
            / (2.0 * hi);
        let d_o = (self.centrifugal_gap_growth_m(inner_rad_s, outer_rad_s + ho)
            - self.centrifugal_gap_growth_m(inner_rad_s, outer_rad_s - ho))
            / (2.0 * ho);
        di * inner_accel + d_o * outer_accel
    }

    /// Local approach δ(N) (m) and its compliance dδ/dN (m/N) at inner force `normal_force_n`
    /// > 0 (the forward law, cheaper than the inverse where the law is explicit in N).
    fn local_approach_and_compliance(&self, normal_force_n: f64) -> (f64, f64) {
        let d = self.local_approach_m(normal_force_n);
        (d, 1.0 / self.local_stiffness_n_m(d))
    }

    /// [`Self::local_force_and_stiffness`] with a guess of the force (N), e.g. the last
    /// solution: implementations that invert their law iteratively start there. The default
    /// ignores the guess.
    fn local_force_and_stiffness_near(&self, approach_m: f64, guess_n: f64) -> (f64, f64) {
        let _ = guess_n;
        self.local_force_and_stiffness(approach_m)
    }

    /// Radial take-up (m) that a sprag feels per newton of inner normal force of another
    /// sprag at angle `angle_rad` from it, from ring bending; coupled between the loaded
    /// sprags by the engine's load solve. The default is 0: an implementation whose local law
    /// already contains ring bending (as the provisional double) couples nothing.
    fn ring_bending_influence_m_per_n(&self, angle_rad: f64) -> f64 {
        let _ = angle_rad;
        0.0
    }

    /// Short description for reports and cache keys.
    fn describe(&self) -> String {
        "unnamed compliance".to_string()
    }
}

/// Gauss–Legendre nodes and weights on [−1, 1], 8 points.
pub(crate) fn gauss8() -> [(f64, f64); 8] {
    GAUSS8
}

const GAUSS8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// Closed-form provisional compliance (test double).
///
/// - local: Palmgren `δ = 3.84e-5 · N^0.9 / L^0.8` (mm, N, mm) at each of the two contacts
///   with the same force (the outer force is 0.14 % larger; ignored), L = 4.54 mm;
/// - global: linear, 0.07 mm at ΣN = 15 × 5900 N (Lamé-like ring growth + shrink);
/// - centrifugal: outer ring bore `u = ρω²a[(3+ν)b² + (1−ν)a²]/(4E)` with b = 20 mm
///   (assumed), minus the growth of a solid inner race `u = ρω²R³(1−ν)/(4E)`;
/// - p0: Hertz line contact at the inner contact (the more curved one).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProvisionalCompliance {
    /// Contact length L (m). 4.54 mm (study: sprag width).
    pub contact_length_m: f64,
    /// Global compliance c_g (m/N). 0.07 mm / (15 × 5900 N) (assumed, Lamé-like).
    pub global_m_per_n: f64,
    /// Inner race radius (m).
    pub inner_race_radius_m: f64,
    /// Outer race bore radius (m).
    pub outer_race_radius_m: f64,
    /// Inner cam radius (m).
    pub inner_cam_radius_m: f64,
    /// Outer ring outer radius (m). 20 mm (assumed).
    pub outer_ring_outer_radius_m: f64,
    /// Young's modulus (Pa), both bodies. 207 GPa (handbook bearing steel).
    pub youngs_modulus_pa: f64,
    /// Poisson ratio. 0.3.
    pub poisson_ratio: f64,
    /// Density (kg/m³). 7850.
    pub density_kg_m3: f64,
}

impl ProvisionalCompliance {
    /// The provisional chain for a clutch geometry.
    pub fn new(clutch: &crate::geometry::ClutchGeometry) -> Self {
        Self {
            contact_length_m: 4.54e-3,
            global_m_per_n: 0.07e-3 / (15.0 * 5900.0),
            inner_race_radius_m: clutch.inner_race_radius_m,
            outer_race_radius_m: clutch.outer_race_radius_m,
            inner_cam_radius_m: clutch.inner_cam_radius_m,
            outer_ring_outer_radius_m: 20e-3,
            youngs_modulus_pa: 207e9,
            poisson_ratio: 0.3,
            density_kg_m3: 7850.0,
        }
    }

    /// Palmgren coefficient of the two contacts together: `δ = k N^0.9` (m, N).
    fn coefficient(&self) -> f64 {
        2.0 * 3.84e-5 * 1e-3 / (self.contact_length_m * 1e3).powf(0.8)
    }
}

impl SpragCompliance for ProvisionalCompliance {
    fn local_approach_m(&self, normal_force_n: f64) -> f64 {
        if normal_force_n <= 0.0 {
            0.0
        } else {
            self.coefficient() * normal_force_n.powf(0.9)
        }
    }

    fn local_force_n(&self, approach_m: f64) -> f64 {
        if approach_m <= 0.0 {
            0.0
        } else {
            (approach_m / self.coefficient()).powf(1.0 / 0.9)
        }
    }

    fn local_stiffness_n_m(&self, approach_m: f64) -> f64 {
        self.local_force_and_stiffness(approach_m).1
    }

    fn local_force_and_stiffness(&self, approach_m: f64) -> (f64, f64) {
        if approach_m <= 0.0 {
            return (0.0, 0.0);
        }
        let n = (approach_m / self.coefficient()).powf(1.0 / 0.9);
        (n, n / (0.9 * approach_m))
    }

    fn local_energy_j(&self, approach_m: f64) -> f64 {
        // ∫ C δ^p dδ = N δ / (p + 1), p = 1/0.9.
        self.local_force_n(approach_m) * approach_m.max(0.0) / (1.0 / 0.9 + 1.0)
    }

    fn global_compliance_m_per_n(&self) -> f64 {
        self.global_m_per_n
    }

    fn centrifugal_gap_growth_m(&self, inner_rad_s: f64, outer_rad_s: f64) -> f64 {
        let (rho, e, nu) = (
            self.density_kg_m3,
            self.youngs_modulus_pa,
            self.poisson_ratio,
        );
        let (a, b) = (self.outer_race_radius_m, self.outer_ring_outer_radius_m);
        let outer = rho * outer_rad_s * outer_rad_s * a * ((3.0 + nu) * b * b + (1.0 - nu) * a * a)
            / (4.0 * e);
        let r = self.inner_race_radius_m;
        let inner = rho * inner_rad_s * inner_rad_s * r * r * r * (1.0 - nu) / (4.0 * e);
        outer - inner
    }

    fn peak_pressure_pa(&self, normal_force_n: f64) -> f64 {
        if normal_force_n <= 0.0 {
            return 0.0;
        }
        let e_star = self.youngs_modulus_pa / (2.0 * (1.0 - self.poisson_ratio.powi(2)));
        let r_eff = 1.0 / (1.0 / self.inner_race_radius_m + 1.0 / self.inner_cam_radius_m);
        (normal_force_n / self.contact_length_m * e_star / (PI * r_eff)).sqrt()
    }

    fn describe(&self) -> String {
        format!("provisional Palmgren/linear-global compliance {self:?}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{ClutchGeometry, ReferenceGeometry};

    fn provisional() -> ProvisionalCompliance {
        ProvisionalCompliance::new(
            &ClutchGeometry::from_reference(&ReferenceGeometry::default()).unwrap(),
        )
    }

    #[test]
    fn palmgren_numbers() {
        let c = provisional();
        // 3.84e-5 × 5900^0.9 / 4.54^0.8 = 0.028355 mm per contact.
        let d = c.local_approach_m(5900.0);
        assert!((d / (2.0 * 0.028355e-3) - 1.0).abs() < 1e-3, "{d}");
        assert!((c.local_force_n(d) / 5900.0 - 1.0).abs() < 1e-12);
        let h = 1e-9;
        let fd = (c.local_force_n(d + h) - c.local_force_n(d - h)) / (2.0 * h);
        assert!((c.local_stiffness_n_m(d) / fd - 1.0).abs() < 1e-6);
    }

    #[test]
    fn default_energy_quadrature_matches_closed_form() {
        struct Generic(ProvisionalCompliance);
        impl SpragCompliance for Generic {
            fn local_approach_m(&self, n: f64) -> f64 {
                self.0.local_approach_m(n)
            }
            fn local_force_n(&self, d: f64) -> f64 {
                self.0.local_force_n(d)
            }
            fn local_stiffness_n_m(&self, d: f64) -> f64 {
                self.0.local_stiffness_n_m(d)
            }
            fn global_compliance_m_per_n(&self) -> f64 {
                self.0.global_compliance_m_per_n()
            }
            fn centrifugal_gap_growth_m(&self, i: f64, o: f64) -> f64 {
                self.0.centrifugal_gap_growth_m(i, o)
            }
            fn peak_pressure_pa(&self, n: f64) -> f64 {
                self.0.peak_pressure_pa(n)
            }
        }
        let c = provisional();
        let g = Generic(c);
        let d = 40e-6;
        assert!((g.local_energy_j(d) / c.local_energy_j(d) - 1.0).abs() < 1e-6);
        let rate = g.centrifugal_gap_growth_rate_m_s(1900.0, 2000.0, 100.0, -50.0);
        let exact = 2.0 * c.centrifugal_gap_growth_m(0.0, 2000.0) / 2000.0 * -50.0
            - 2.0
                * (c.centrifugal_gap_growth_m(0.0, 0.0) - c.centrifugal_gap_growth_m(1900.0, 0.0))
                / 1900.0
                * 100.0;
        assert!((rate / exact - 1.0).abs() < 1e-6, "{rate} {exact}");
    }

    #[test]
    fn p0_at_design_load_is_about_4200_mpa() {
        let p = provisional().peak_pressure_pa(5900.0);
        assert!(p > 4.0e9 && p < 4.5e9, "{p}");
    }
}
