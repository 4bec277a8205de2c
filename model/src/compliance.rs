//! Compliance chain of a loaded sprag clutch: how much radial lift a torque uses up
//! (PHYSICS §3).
//!
//! A sprag carrying inner normal force `N_i = N` pushes the outer bore with
//! `N_o = N cos W / cos V` (two-force member). The radial take-up the sprag has to supply by
//! rising in attitude is the sum of
//!
//! 1. **Hertz line contact at both contacts** ([`LineContact`]): peak pressure
//!    `p0 = sqrt(P' E* / (π R'))`, half-width `b = sqrt(4 P' R' / (π E*))`, `P' = N/L`,
//!    `1/R' = 1/R_1 + 1/R_2` at the inner (convex–convex) contact and `1/R_1 − 1/R_2` at the
//!    outer (convex cam in the concave bore), `1/E* = (1−ν₁²)/E₁ + (1−ν₂²)/E₂`. The normal
//!    approach is either Palmgren's empirical steel formula `δ = 3.84e-5 N^0.9 / L^0.8`
//!    (mm, N, mm; default) or Johnson's two-cylinder formula (Contact Mechanics eq. 5.36)
//!    `δ = (P'/π) Σ_j (1−ν_j²)/E_j (2 ln(4 R_j / b) − 1)`; for the bore the ring's term uses
//!    `R_o` as the depth over which the near field is counted (its far field is in items 3–4).
//!    Both are always reported; [`crate::params::ContactParams::approach_model`] selects the
//!    one the chain uses.
//! 2. **Sprag body compression**: a strut of length |AB| (the sprag length) and an effective
//!    cross-section `A = width × mean thickness` ([`crate::params::ClutchParams`]); the strut
//!    force `N / cos V` shortens it by `N |AB| / (cos V · E A)`, whose radial part is
//!    `N |AB| / (E A)`. *Assumption:* the sprag is waisted and the contact formulas already
//!    count the near field of each cam, so this term is a conservative upper estimate
//!    (≈ 9 % of the chain at the design torque).
//! 3. **Local ring bending** between the `n` point loads ([`RingBending`]): thin-ring theory
//!    (Roark, *Formulas for Stress and Strain*, ring under n equal, equally spaced radial
//!    loads; Castigliano, bending energy only) gives the radial deflection under a load
//!    relative to the mean (inextensible bending has zero mean radial displacement)
//!    `δ = (P R³/EI) [(θ + sin θ cos θ)/(4 sin²θ) − 1/(2θ)]`, `θ = π/n`, mean radius `R`,
//!    `I = w h³/12`, and the moment under the load `M = (P R/2)(1/θ − cot θ)`. For 15 loads it
//!    is tiny (< 0.5 µm); thin-ring theory is only approximate for these thick rings
//!    (h/R ≈ 0.3–0.7), acceptable for a term this small. For a load set that is *not* n
//!    equal, equally spaced loads (a mixed set in which some sprags carry more, or only the
//!    long sprags carry at first engagement) the same thin-ring theory gives the influence
//!    function of one radial point load ([`RingBending::influence_m_per_n`], Fourier series
//!    of the inextensional ring, modes k ≥ 2), which the load-sharing program uses with the
//!    slot angles. Few loads bend a ring far more than 15: Roark's factor is 60× larger for
//!    4 loads than for 15 (≈ 19 µm under 4 long sprags carrying the load torque).
//! 4. **Global ring deformation**: Lamé thick cylinders (plane stress) under the equivalent
//!    pressure of all sprag loads, `p = Σ N / (2π R w)`: outer-ring bore growth under internal
//!    pressure and inner-ring shrink under external pressure ([`ThickCylinder`]). Linear in
//!    `Σ N`: `u_global = c_g Σ N_i` with [`ComplianceChain::global_compliance_m_per_n`].
//! 5. **Centrifugal ring growth** at speed ω (rotating annular disc, plane stress):
//!    `u(r) = ρω² r/(8E) [(3+ν)(1−ν)(a²+b²) + (3+ν)(1+ν) a²b²/r² − (1−ν²) r²]`, which at the
//!    bore is `ρω²a[(3+ν)b² + (1−ν)a²]/(4E)`. The outer ring's bore growth opens the gap;
//!    the inner ring's outer-surface growth closes it.
//!
//! Items 1–3 are *local* (per sprag, nonlinear in its own load); 4–5 are *global* (common to
//! all sprags). Lift needed at a torque = global take-up + local approach of the most loaded
//! sprag.
//!
//! **Stable API for the engine** (keep signatures): [`ComplianceChain::new`],
//! [`ComplianceChain::inner_contact`] / [`ComplianceChain::outer_contact`] with
//! [`LineContact::hertz`], [`LineContact::approach_m`], [`LineContact::force_n`],
//! [`LineContact::stiffness_n_per_m`]; [`ComplianceChain::local_approach_m`],
//! [`ComplianceChain::force_for_local_approach_n`], [`ComplianceChain::local_stiffness_n_per_m`],
//! [`ComplianceChain::global_compliance_m_per_n`], [`ComplianceChain::centrifugal_take_up_m`].
//!
//! SI units throughout; forces are per sprag unless the name says `total`.
//!
//! One file on purpose: the chain is one cohesive derivation whose stages share their
//! geometry and load inputs, and about 280 of its lines are unit tests.

#![warn(missing_docs)]

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::geometry::ClutchGeometry;
use crate::params::{ApproachModel, InvalidParams, Material, ModelParams, ParamProblem};

/// Palmgren's coefficient in `δ[mm] = 3.84e-5 · N[N]^0.9 / L[mm]^0.8`.
pub const PALMGREN_COEFFICIENT_MM: f64 = 3.84e-5;
/// Palmgren's load exponent (0.9).
pub const PALMGREN_LOAD_EXPONENT: f64 = 0.9;
/// Palmgren's length exponent (0.8).
pub const PALMGREN_LENGTH_EXPONENT: f64 = 0.8;

/// Errors of the compliance chain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ComplianceError {
    /// Parameters are invalid (every problem listed).
    #[error(transparent)]
    Params(#[from] InvalidParams),
    /// An input value is not usable.
    #[error("{name} must be finite and not negative, got {value}")]
    BadInput {
        /// Which input.
        name: &'static str,
        /// Its value.
        value: f64,
    },
}

fn input(name: &'static str, value: f64) -> Result<f64, ComplianceError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ComplianceError::BadInput { name, value })
    }
}

/// Hertz results for one line contact at one load.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HertzResult {
    /// Normal force (N).
    pub force_n: f64,
    /// Peak contact pressure p0 (Pa).
    pub peak_pressure_pa: f64,
    /// Contact half-width b (m).
    pub half_width_m: f64,
    /// Normal approach by Palmgren's formula (m).
    pub approach_palmgren_m: f64,
    /// Normal approach by Johnson's two-cylinder formula (m).
    pub approach_johnson_m: f64,
}

/// A line contact between a sprag cam and a race.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LineContact {
    /// Cam radius R_1 (m).
    pub cam_radius_m: f64,
    /// Race radius R_2 (m), positive.
    pub race_radius_m: f64,
    /// True when the race is concave (the outer bore): `1/R' = 1/R_1 − 1/R_2`.
    pub concave_race: bool,
    /// Contact length L (m).
    pub length_m: f64,
    /// Sprag material.
    pub cam_material: Material,
    /// Race material.
    pub race_material: Material,
    /// Approach formula used by [`Self::approach_m`] and [`Self::force_n`].
    pub model: ApproachModel,
}

impl LineContact {
    /// Effective radius R' (m).
    pub fn effective_radius_m(&self) -> f64 {
        let inv = if self.concave_race {
            1.0 / self.cam_radius_m - 1.0 / self.race_radius_m
        } else {
            1.0 / self.cam_radius_m + 1.0 / self.race_radius_m
        };
        1.0 / inv
    }

    /// Contact modulus E* (Pa): `1/E* = (1−ν₁²)/E₁ + (1−ν₂²)/E₂`.
    pub fn contact_modulus_pa(&self) -> f64 {
        1.0 / (self.cam_material.compliance_per_pa() + self.race_material.compliance_per_pa())
    }

    /// Peak pressure p0 (Pa) at normal force `force_n` (≤ 0 gives 0).
    pub fn peak_pressure_pa(&self, force_n: f64) -> f64 {
        if force_n <= 0.0 {
            return 0.0;
        }
        let p_line = force_n / self.length_m;
        (p_line * self.contact_modulus_pa() / (PI * self.effective_radius_m())).sqrt()
    }

    /// Half-width b (m) at normal force `force_n`.
    pub fn half_width_m(&self, force_n: f64) -> f64 {
        if force_n <= 0.0 {
            return 0.0;
        }
        let p_line = force_n / self.length_m;
        (4.0 * p_line * self.effective_radius_m() / (PI * self.contact_modulus_pa())).sqrt()
    }

    /// Palmgren coefficient κ in `δ = κ N^0.9` (m/N^0.9) for this contact length.
    pub fn palmgren_coefficient(&self) -> f64 {
        PALMGREN_COEFFICIENT_MM * 1e-3 / (self.length_m * 1e3).powf(PALMGREN_LENGTH_EXPONENT)
    }

    /// Palmgren approach (m).
    pub fn approach_palmgren_m(&self, force_n: f64) -> f64 {
        if force_n <= 0.0 {
            return 0.0;
        }
        self.palmgren_coefficient() * force_n.powf(PALMGREN_LOAD_EXPONENT)
    }

    /// Johnson two-cylinder approach (m).
    pub fn approach_johnson_m(&self, force_n: f64) -> f64 {
        if force_n <= 0.0 {
            return 0.0;
        }
        let b = self.half_width_m(force_n);
        let p_line = force_n / self.length_m;
        let cam = self.cam_material.compliance_per_pa()
            * (2.0 * (4.0 * self.cam_radius_m / b).ln() - 1.0);
        let race = self.race_material.compliance_per_pa()
            * (2.0 * (4.0 * self.race_radius_m / b).ln() - 1.0);
        (p_line / PI * (cam + race)).max(0.0)
    }

    /// Full Hertz result at `force_n`.
    pub fn hertz(&self, force_n: f64) -> HertzResult {
        HertzResult {
            force_n,
            peak_pressure_pa: self.peak_pressure_pa(force_n),
            half_width_m: self.half_width_m(force_n),
            approach_palmgren_m: self.approach_palmgren_m(force_n),
            approach_johnson_m: self.approach_johnson_m(force_n),
        }
    }

    /// Approach (m) by the selected model.
    pub fn approach_m(&self, force_n: f64) -> f64 {
        match self.model {
            ApproachModel::Palmgren => self.approach_palmgren_m(force_n),
            ApproachModel::Johnson => self.approach_johnson_m(force_n),
        }
    }

    /// Contact stiffness dN/dδ (N/m) at normal force `force_n` by the selected model
    /// (infinite slope at zero load is returned as `f64::INFINITY` for Palmgren).
    pub fn stiffness_n_per_m(&self, force_n: f64) -> f64 {
        let d = self.approach_derivative(force_n);
        if d > 0.0 { 1.0 / d } else { f64::INFINITY }
    }

    /// dδ/dN (m/N) by the selected model.
    fn approach_derivative(&self, force_n: f64) -> f64 {
        if force_n <= 0.0 {
            return match self.model {
                ApproachModel::Palmgren => f64::INFINITY,
                ApproachModel::Johnson => f64::INFINITY,
            };
        }
        match self.model {
            ApproachModel::Palmgren => {
                PALMGREN_LOAD_EXPONENT * self.approach_palmgren_m(force_n) / force_n
            }
            ApproachModel::Johnson => {
                // δ = (N/(πL)) [k1 (2 ln(4R1/b) − 1) + k2 (2 ln(4R2/b) − 1)], b ∝ √N.
                let k =
                    self.cam_material.compliance_per_pa() + self.race_material.compliance_per_pa();
                self.approach_johnson_m(force_n) / force_n - k / (PI * self.length_m)
            }
        }
    }

    /// Normal force (N) that produces approach `approach_m` by the selected model (inverse of
    /// [`Self::approach_m`]); 0 for a non-positive approach.
    pub fn force_n(&self, approach_m: f64) -> f64 {
        if approach_m.is_nan() || approach_m <= 0.0 {
            return 0.0;
        }
        match self.model {
            ApproachModel::Palmgren => {
                (approach_m / self.palmgren_coefficient()).powf(1.0 / PALMGREN_LOAD_EXPONENT)
            }
            ApproachModel::Johnson => {
                let guess =
                    (approach_m / self.palmgren_coefficient()).powf(1.0 / PALMGREN_LOAD_EXPONENT);
                invert_newton(
                    |n| (self.approach_johnson_m(n), self.approach_derivative(n)),
                    approach_m,
                    guess,
                )
            }
        }
    }
}

/// Solves `f(x) = target` for an increasing `f` with `f(0) = 0`, where `fd(x) = (f, f')`:
/// Newton from `guess`, safeguarded by bisection on a bracket (a NaN derivative means plain
/// bisection). Relative accuracy ≈ 1e-14.
fn invert_newton(fd: impl Fn(f64) -> (f64, f64), target: f64, guess: f64) -> f64 {
    if !target.is_finite() || target <= 0.0 {
        return 0.0;
    }
    let mut x = if guess > 0.0 && guess.is_finite() {
        guess
    } else {
        1.0
    };
    let (mut lo, mut hi) = (0.0, f64::INFINITY);
    for _ in 0..400 {
        let (f, d) = fd(x);
        let r = f - target;
        if r < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        if r.abs() <= 1e-14 * target || (hi.is_finite() && hi - lo <= 1e-15 * hi) {
            return x;
        }
        let newton = x - r / d;
        x = if newton.is_finite() && newton > lo && newton < hi {
            newton
        } else if hi.is_finite() {
            0.5 * (lo + hi)
        } else {
            2.0 * x
        };
    }
    x
}

/// Thick cylinder (Lamé, plane stress) of bore radius `a` and outer radius `b`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThickCylinder {
    /// Bore radius a (m); 0 for a solid shaft.
    pub bore_radius_m: f64,
    /// Outer radius b (m).
    pub outer_radius_m: f64,
    /// Material.
    pub material: Material,
}

impl ThickCylinder {
    /// Lamé constants (A, B) with `σ_r = A − B/r²`, `σ_θ = A + B/r²` for internal pressure
    /// `p_in` and external pressure `p_out` (Pa, compressive positive).
    fn lame(&self, p_in: f64, p_out: f64) -> (f64, f64) {
        let (a2, b2) = (
            self.bore_radius_m * self.bore_radius_m,
            self.outer_radius_m * self.outer_radius_m,
        );
        let d = b2 - a2;
        ((p_in * a2 - p_out * b2) / d, (p_in - p_out) * a2 * b2 / d)
    }

    /// Radial displacement u(r) (m, outward positive) under internal/external pressure (Pa).
    pub fn radial_displacement_m(&self, radius_m: f64, p_in: f64, p_out: f64) -> f64 {
        let (a, b) = self.lame(p_in, p_out);
        let nu = self.material.poisson_ratio;
        let b_term = if b == 0.0 {
            0.0
        } else {
            (1.0 + nu) * b / radius_m
        };
        ((1.0 - nu) * a * radius_m + b_term) / self.material.youngs_modulus_pa
    }

    /// Hoop stress σ_θ(r) (Pa, tension positive) under internal/external pressure (Pa).
    pub fn hoop_stress_pa(&self, radius_m: f64, p_in: f64, p_out: f64) -> f64 {
        let (a, b) = self.lame(p_in, p_out);
        if b == 0.0 {
            a
        } else {
            a + b / (radius_m * radius_m)
        }
    }

    /// Radial displacement u(r) (m) of the cylinder spinning at `speed_rad_s` (rotating
    /// annular disc, plane stress, free surfaces).
    pub fn centrifugal_displacement_m(&self, radius_m: f64, speed_rad_s: f64) -> f64 {
        let m = &self.material;
        let nu = m.poisson_ratio;
        let (a2, b2, r) = (
            self.bore_radius_m * self.bore_radius_m,
            self.outer_radius_m * self.outer_radius_m,
            radius_m,
        );
        let k = m.density_kg_m3 * speed_rad_s * speed_rad_s * r / (8.0 * m.youngs_modulus_pa);
        let hole = if a2 > 0.0 {
            (3.0 + nu) * (1.0 + nu) * a2 * b2 / (r * r)
        } else {
            0.0
        };
        k * ((3.0 + nu) * (1.0 - nu) * (a2 + b2) + hole - (1.0 - nu * nu) * r * r)
    }
}

/// Thin-ring bending between `n` equal, equally spaced radial point loads (Roark).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RingBending {
    /// Mean radius R of the ring (m).
    pub mean_radius_m: f64,
    /// Radial thickness h (m).
    pub thickness_m: f64,
    /// Axial width w (m).
    pub width_m: f64,
    /// Number of loads n.
    pub load_count: usize,
    /// Young's modulus (Pa).
    pub youngs_modulus_pa: f64,
}

impl RingBending {
    fn half_angle(&self) -> f64 {
        PI / self.load_count as f64
    }

    fn second_moment_m4(&self) -> f64 {
        self.width_m * self.thickness_m.powi(3) / 12.0
    }

    /// Dimensionless deflection factor `(θ + sin θ cos θ)/(4 sin²θ) − 1/(2θ)`, θ = π/n
    /// (≈ θ³/90 for small θ).
    pub fn deflection_factor(&self) -> f64 {
        let t = self.half_angle();
        if t < 1e-3 {
            return t.powi(3) / 90.0;
        }
        let (s, c) = t.sin_cos();
        (t + s * c) / (4.0 * s * s) - 1.0 / (2.0 * t)
    }

    /// Dimensionless influence function of one unit radial point load on the thin ring, at
    /// angle `angle_rad` from the load: `(1/π) Σ_{k≥2} cos kψ / (k² − 1)²`, so that the radial
    /// displacement there, relative to the mean, is `P R³/(EI)` times it.
    ///
    /// Inextensional thin-ring bending, Fourier mode k of a radial line load `q_k` displaces
    /// the ring by `q_k R⁴ / (EI (k²−1)²)`; a point load has `q_k = P/(πR)` for every k ≥ 1.
    /// Mode 0 (uniform) is the Lamé term of the chain; mode 1 (a net force) moves the ring
    /// rigidly and is taken by the shaft bearings, which keep the rings concentric
    /// (assumption; it vanishes for every sector-symmetric or equally spaced load set).
    ///
    /// The series is summed in closed form: with `1/(k²−1)² = ¼[1/(k−1)² + 1/(k+1)²] −
    /// ¼[1/(k−1) − 1/(k+1)]` the Clausen terms cancel and, for ψ in [0, 2π],
    /// `Σ = ½ cos ψ (π²/6 − πψ/2 + ψ²/4) − ½ − (3/16) cos ψ + ¼ (π − ψ) sin ψ`
    /// (checked against the summed series in the tests).
    pub fn influence_factor(angle_rad: f64) -> f64 {
        let psi = angle_rad.rem_euclid(2.0 * PI);
        let (s, c) = psi.sin_cos();
        let a = PI * PI / 6.0 - 0.5 * PI * psi + 0.25 * psi * psi;
        (0.5 * c * a - 0.5 - 3.0 / 16.0 * c + 0.25 * (PI - psi) * s) / PI
    }

    /// Radial displacement (m) of the ring, relative to its mean, at angle `angle_rad` from a
    /// radial point load of 1 N ([`Self::influence_factor`] × R³/(EI)). The load count of
    /// `self` is not used.
    pub fn influence_m_per_n(&self, angle_rad: f64) -> f64 {
        Self::influence_factor(angle_rad) * self.mean_radius_m.powi(3)
            / (self.youngs_modulus_pa * self.second_moment_m4())
    }

    /// Radial deflection under a load relative to the ring's mean radial displacement (m) for
    /// load `force_n`.
    pub fn deflection_m(&self, force_n: f64) -> f64 {
        force_n.max(0.0) * self.mean_radius_m.powi(3) * self.deflection_factor()
            / (self.youngs_modulus_pa * self.second_moment_m4())
    }

    /// Bending moment magnitude under a load `(P R/2)(1/θ − cot θ)` (N·m).
    pub fn moment_at_load_n_m(&self, force_n: f64) -> f64 {
        let t = self.half_angle();
        0.5 * force_n.max(0.0) * self.mean_radius_m * (1.0 / t - 1.0 / t.tan())
    }

    /// Extreme-fibre bending stress under a load `M (h/2) / I` (Pa).
    pub fn stress_at_load_pa(&self, force_n: f64) -> f64 {
        self.moment_at_load_n_m(force_n) * 0.5 * self.thickness_m / self.second_moment_m4()
    }
}

/// Breakdown of one sprag's local approach (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LocalApproach {
    /// Inner contact approach by the selected model (m).
    pub inner_contact_m: f64,
    /// Outer contact approach by the selected model (m).
    pub outer_contact_m: f64,
    /// Sprag body (strut) compression, radial part (m).
    pub body_m: f64,
    /// Local bending of the outer ring under this sprag (m).
    pub outer_ring_bending_m: f64,
    /// Local bending of the inner ring under this sprag (m).
    pub inner_ring_bending_m: f64,
    /// Sum (m).
    pub total_m: f64,
}

/// Breakdown of the global (all-sprag) take-up (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GlobalTakeUp {
    /// Outer-ring bore growth under the sprag pressure (Lamé) (m).
    pub outer_ring_lame_m: f64,
    /// Inner-ring shrink under the sprag pressure (Lamé), positive = shrink (m).
    pub inner_ring_lame_m: f64,
    /// Outer-ring bore growth from rotation (m).
    pub outer_ring_centrifugal_m: f64,
    /// Inner-ring outer-surface growth from rotation, which closes the gap (m).
    pub inner_ring_centrifugal_m: f64,
    /// Net take-up: outer Lamé + inner Lamé + outer centrifugal − inner centrifugal (m).
    pub total_m: f64,
}

/// Ring stresses at a load state (Pa).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RingStress {
    /// Outer ring: Lamé hoop stress at the bore (tension) (Pa).
    pub outer_hoop_pa: f64,
    /// Outer ring: thin-ring bending stress under the most loaded sprag (Pa).
    pub outer_bending_pa: f64,
    /// Outer ring: hoop + bending, the checked value (conservative: the two maxima are added
    /// although the bending maximum at the bore is not at the same place) (Pa).
    pub outer_total_pa: f64,
    /// Inner ring: Lamé hoop stress at its bore (compression, negative) (Pa).
    pub inner_hoop_pa: f64,
    /// Inner ring: bending stress under the most loaded sprag (Pa).
    pub inner_bending_pa: f64,
    /// Inner ring: |hoop| + bending, for information (Pa).
    pub inner_total_pa: f64,
}

/// The compliance chain of one clutch (shared by every sprag type: same cams, same rings).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComplianceChain {
    inner: LineContact,
    outer: LineContact,
    outer_ring: ThickCylinder,
    inner_ring: ThickCylinder,
    outer_bending: RingBending,
    inner_bending: RingBending,
    sprag_count: usize,
    ring_width_m: f64,
    inner_race_radius_m: f64,
    outer_race_radius_m: f64,
    body_compliance_m_per_n: f64,
}

impl ComplianceChain {
    /// Builds the chain from the clutch radii and the model parameters (all validated; every
    /// problem is reported).
    pub fn new(geometry: &ClutchGeometry, params: &ModelParams) -> Result<Self, ComplianceError> {
        let mut problems = match params.validate() {
            Ok(()) => Vec::new(),
            Err(e) => e.problems,
        };
        if let Err(e) = geometry.validate() {
            problems.push(ParamProblem {
                key: "geometry".into(),
                message: e.to_string(),
            });
        }
        let (ri, ro) = (geometry.inner_race_radius_m, geometry.outer_race_radius_m);
        let rings = &params.rings;
        if rings.outer_ring_outer_radius_m.is_nan() || rings.outer_ring_outer_radius_m <= ro {
            problems.push(ParamProblem {
                key: "rings.outer_ring_outer_radius_m".into(),
                message: format!(
                    "must exceed the outer race bore radius {ro} m, got {}",
                    rings.outer_ring_outer_radius_m
                ),
            });
        }
        if rings.inner_ring_bore_radius_m.is_nan() || rings.inner_ring_bore_radius_m >= ri {
            problems.push(ParamProblem {
                key: "rings.inner_ring_bore_radius_m".into(),
                message: format!(
                    "must be below the inner race radius {ri} m, got {}",
                    rings.inner_ring_bore_radius_m
                ),
            });
        }
        if !problems.is_empty() {
            return Err(InvalidParams { problems }.into());
        }
        let m = &params.materials;
        let c = &params.clutch;
        let model = params.contact.approach_model;
        let inner = LineContact {
            cam_radius_m: geometry.inner_cam_radius_m,
            race_radius_m: ri,
            concave_race: false,
            length_m: c.sprag_width_m,
            cam_material: m.sprags,
            race_material: m.races,
            model,
        };
        let outer = LineContact {
            cam_radius_m: geometry.outer_cam_radius_m,
            race_radius_m: ro,
            concave_race: true,
            ..inner
        };
        let outer_ring = ThickCylinder {
            bore_radius_m: ro,
            outer_radius_m: rings.outer_ring_outer_radius_m,
            material: m.races,
        };
        let inner_ring = ThickCylinder {
            bore_radius_m: rings.inner_ring_bore_radius_m,
            outer_radius_m: ri,
            material: m.races,
        };
        let outer_bending = RingBending {
            mean_radius_m: 0.5 * (ro + rings.outer_ring_outer_radius_m),
            thickness_m: rings.outer_ring_outer_radius_m - ro,
            width_m: rings.ring_width_m,
            load_count: c.sprag_count,
            youngs_modulus_pa: m.races.youngs_modulus_pa,
        };
        let inner_bending = RingBending {
            mean_radius_m: 0.5 * (ri + rings.inner_ring_bore_radius_m),
            thickness_m: ri - rings.inner_ring_bore_radius_m,
            ..outer_bending
        };
        // Strut of length |AB| = sprag length, area = width × mean thickness.
        let body = c.sprag_length_m
            / (m.sprags.youngs_modulus_pa * c.sprag_width_m * c.sprag_mean_thickness_m);
        Ok(Self {
            inner,
            outer,
            outer_ring,
            inner_ring,
            outer_bending,
            inner_bending,
            sprag_count: c.sprag_count,
            ring_width_m: rings.ring_width_m,
            inner_race_radius_m: ri,
            outer_race_radius_m: ro,
            body_compliance_m_per_n: body,
        })
    }

    /// The inner (cam on inner race) line contact.
    pub fn inner_contact(&self) -> &LineContact {
        &self.inner
    }

    /// The outer (cam in the outer bore) line contact.
    pub fn outer_contact(&self) -> &LineContact {
        &self.outer
    }

    /// The outer ring as a Lamé cylinder.
    pub fn outer_ring(&self) -> &ThickCylinder {
        &self.outer_ring
    }

    /// The inner ring as a Lamé cylinder.
    pub fn inner_ring(&self) -> &ThickCylinder {
        &self.inner_ring
    }

    /// Thin-ring bending of the outer ring.
    pub fn outer_ring_bending(&self) -> &RingBending {
        &self.outer_bending
    }

    /// Thin-ring bending of the inner ring.
    pub fn inner_ring_bending(&self) -> &RingBending {
        &self.inner_bending
    }

    /// Number of sprags the chain was built for.
    pub fn sprag_count(&self) -> usize {
        self.sprag_count
    }

    /// The approach model in use.
    pub fn approach_model(&self) -> ApproachModel {
        self.inner.model
    }

    /// Body (strut) compliance, radial part per unit inner normal force (m/N).
    pub fn body_compliance_m_per_n(&self) -> f64 {
        self.body_compliance_m_per_n
    }

    /// Linear part of the local compliance per unit inner force (m/N): body + local ring
    /// bending of both rings (the outer ring loaded by `force_ratio × N`).
    pub fn local_linear_compliance_m_per_n(&self, force_ratio: f64) -> f64 {
        self.body_compliance_m_per_n
            + self.inner_bending.deflection_m(1.0)
            + force_ratio * self.outer_bending.deflection_m(1.0)
    }

    /// Radial displacement (m) that a sprag feels, per newton of inner normal force of a
    /// sprag at angle `angle_rad` from it, from bending of both rings (the outer ring loaded
    /// by `force_ratio` × that force): the influence functions of
    /// [`RingBending::influence_m_per_n`]. Summed over n equal, equally spaced sprags it is
    /// the per-newton ring bending of [`Self::local_linear_compliance_m_per_n`].
    pub fn ring_bending_influence_m_per_n(&self, angle_rad: f64, force_ratio: f64) -> f64 {
        self.inner_bending.influence_m_per_n(angle_rad)
            + force_ratio * self.outer_bending.influence_m_per_n(angle_rad)
    }

    /// Approach (m) of one sprag's two contacts and body under inner force `inner_force_n`,
    /// without ring bending (which the load-sharing program couples between sprags).
    pub fn contact_body_approach_m(&self, inner_force_n: f64, force_ratio: f64) -> f64 {
        let n = inner_force_n.max(0.0);
        self.inner.approach_m(n)
            + self.outer.approach_m(force_ratio * n)
            + self.body_compliance_m_per_n * n
    }

    /// Breakdown of the local approach of one sprag with inner normal force `inner_force_n`
    /// and outer-to-inner force ratio `force_ratio = cos W / cos V`.
    pub fn local_breakdown(&self, inner_force_n: f64, force_ratio: f64) -> LocalApproach {
        let n = inner_force_n.max(0.0);
        let no = force_ratio * n;
        let inner_contact_m = self.inner.approach_m(n);
        let outer_contact_m = self.outer.approach_m(no);
        let body_m = self.body_compliance_m_per_n * n;
        let outer_ring_bending_m = self.outer_bending.deflection_m(no);
        let inner_ring_bending_m = self.inner_bending.deflection_m(n);
        LocalApproach {
            inner_contact_m,
            outer_contact_m,
            body_m,
            outer_ring_bending_m,
            inner_ring_bending_m,
            total_m: inner_contact_m
                + outer_contact_m
                + body_m
                + outer_ring_bending_m
                + inner_ring_bending_m,
        }
    }

    /// Local approach δ_loc(N) of one sprag (m): both contacts + body + local ring bending.
    pub fn local_approach_m(&self, inner_force_n: f64, force_ratio: f64) -> f64 {
        self.local_breakdown(inner_force_n, force_ratio).total_m
    }

    /// Local stiffness dN/dδ_loc (N/m) at inner force `inner_force_n`.
    pub fn local_stiffness_n_per_m(&self, inner_force_n: f64, force_ratio: f64) -> f64 {
        if inner_force_n <= 0.0 {
            return f64::INFINITY;
        }
        let d = self.inner.approach_derivative(inner_force_n)
            + force_ratio * self.outer.approach_derivative(force_ratio * inner_force_n)
            + self.local_linear_compliance_m_per_n(force_ratio);
        1.0 / d
    }

    /// Inner normal force (N) whose local approach is `approach_m` (inverse of
    /// [`Self::local_approach_m`]); 0 for a non-positive approach.
    pub fn force_for_local_approach_n(&self, approach_m: f64, force_ratio: f64) -> f64 {
        // Guess: the smaller of the pure contact (Palmgren-like) and pure linear inverses.
        let k = self.inner.palmgren_coefficient() + self.outer.palmgren_coefficient();
        let lin = self.local_linear_compliance_m_per_n(force_ratio);
        let guess = (approach_m / k)
            .powf(1.0 / PALMGREN_LOAD_EXPONENT)
            .min(approach_m / lin);
        invert_newton(
            |n| {
                let d = self.inner.approach_derivative(n)
                    + force_ratio * self.outer.approach_derivative(force_ratio * n)
                    + lin;
                (self.local_approach_m(n, force_ratio), d)
            },
            approach_m,
            guess,
        )
    }

    /// Contact (Hertz) part of the local approach as a power law `δ_H ≈ k N^β` for the load
    /// sharing program: exact for Palmgren (`k = κ(1 + ρ^0.9)`, β = 0.9); for Johnson a fit
    /// through the loads `0.25 n_ref` and `2 n_ref` (error < 1 % in between for these
    /// contacts; see the tests).
    pub fn contact_power_law(&self, force_ratio: f64, n_ref: f64) -> PowerLaw {
        match self.approach_model() {
            ApproachModel::Palmgren => PowerLaw {
                coefficient: self.inner.palmgren_coefficient()
                    + self.outer.palmgren_coefficient() * force_ratio.powf(PALMGREN_LOAD_EXPONENT),
                exponent: PALMGREN_LOAD_EXPONENT,
            },
            ApproachModel::Johnson => {
                let f = |n: f64| self.inner.approach_m(n) + self.outer.approach_m(force_ratio * n);
                let (n1, n2) = (0.25 * n_ref, 2.0 * n_ref);
                let (d1, d2) = (f(n1), f(n2));
                let exponent = (d2 / d1).ln() / (n2 / n1).ln();
                PowerLaw {
                    coefficient: d2 / n2.powf(exponent),
                    exponent,
                }
            }
        }
    }

    /// Global compliance c_g (m/N): radial take-up per newton of the *sum* of inner normal
    /// forces (outer ring loaded by `force_ratio` × that sum): Lamé outer-bore growth plus
    /// inner-ring shrink.
    pub fn global_compliance_m_per_n(&self, force_ratio: f64) -> f64 {
        let g = self.lame_take_up(1.0, force_ratio);
        g.0 + g.1
    }

    /// (outer bore growth, inner shrink) (m) for total inner force `total_inner_n`.
    fn lame_take_up(&self, total_inner_n: f64, force_ratio: f64) -> (f64, f64) {
        let w = self.ring_width_m;
        let (ri, ro) = (self.inner_race_radius_m, self.outer_race_radius_m);
        let p_out_ring = force_ratio * total_inner_n / (2.0 * PI * ro * w);
        let p_in_ring = total_inner_n / (2.0 * PI * ri * w);
        let outer = self.outer_ring.radial_displacement_m(ro, p_out_ring, 0.0);
        let inner = -self.inner_ring.radial_displacement_m(ri, 0.0, p_in_ring);
        (outer, inner)
    }

    /// Net centrifugal take-up (m) with the inner ring at `inner_speed_rad_s` and the outer
    /// ring at `outer_speed_rad_s`: outer bore growth minus inner surface growth.
    pub fn centrifugal_take_up_m(&self, inner_speed_rad_s: f64, outer_speed_rad_s: f64) -> f64 {
        self.outer_ring
            .centrifugal_displacement_m(self.outer_race_radius_m, outer_speed_rad_s)
            - self
                .inner_ring
                .centrifugal_displacement_m(self.inner_race_radius_m, inner_speed_rad_s)
    }

    /// Global take-up breakdown for total inner normal force `total_inner_n` (N), both rings
    /// spinning at `speed_rad_s`.
    pub fn global_take_up(
        &self,
        total_inner_n: f64,
        force_ratio: f64,
        speed_rad_s: f64,
    ) -> Result<GlobalTakeUp, ComplianceError> {
        let total = input("total inner normal force", total_inner_n)?;
        let ratio = input("force ratio", force_ratio)?;
        let speed = input("speed", speed_rad_s)?;
        let (outer, inner) = self.lame_take_up(total, ratio);
        let oc = self
            .outer_ring
            .centrifugal_displacement_m(self.outer_race_radius_m, speed);
        let ic = self
            .inner_ring
            .centrifugal_displacement_m(self.inner_race_radius_m, speed);
        Ok(GlobalTakeUp {
            outer_ring_lame_m: outer,
            inner_ring_lame_m: inner,
            outer_ring_centrifugal_m: oc,
            inner_ring_centrifugal_m: ic,
            total_m: outer + inner + oc - ic,
        })
    }

    /// Lift needed (m) when every one of the `n` sprags carries the same inner force: the
    /// global take-up of `n × N` plus the local approach of one sprag.
    pub fn uniform_lift_needed_m(
        &self,
        inner_force_n: f64,
        force_ratio: f64,
        speed_rad_s: f64,
    ) -> Result<f64, ComplianceError> {
        let n = input("inner normal force", inner_force_n)?;
        let g = self.global_take_up(self.sprag_count as f64 * n, force_ratio, speed_rad_s)?;
        Ok(g.total_m + self.local_approach_m(n, force_ratio))
    }

    /// Ring stresses with total inner force `total_inner_n` and most loaded sprag force
    /// `max_inner_n` (N).
    pub fn ring_stress(
        &self,
        total_inner_n: f64,
        max_inner_n: f64,
        force_ratio: f64,
    ) -> Result<RingStress, ComplianceError> {
        let total = input("total inner normal force", total_inner_n)?;
        let max = input("max inner normal force", max_inner_n)?;
        let ratio = input("force ratio", force_ratio)?;
        let w = self.ring_width_m;
        let (ri, ro) = (self.inner_race_radius_m, self.outer_race_radius_m);
        let p_o = ratio * total / (2.0 * PI * ro * w);
        let p_i = total / (2.0 * PI * ri * w);
        let outer_hoop_pa = self.outer_ring.hoop_stress_pa(ro, p_o, 0.0);
        let outer_bending_pa = self.outer_bending.stress_at_load_pa(ratio * max);
        let bore = self.inner_ring.bore_radius_m.max(0.0);
        let inner_hoop_pa = if bore > 0.0 {
            self.inner_ring.hoop_stress_pa(bore, 0.0, p_i)
        } else {
            -p_i
        };
        let inner_bending_pa = self.inner_bending.stress_at_load_pa(max);
        Ok(RingStress {
            outer_hoop_pa,
            outer_bending_pa,
            outer_total_pa: outer_hoop_pa + outer_bending_pa,
            inner_hoop_pa,
            inner_bending_pa,
            inner_total_pa: inner_hoop_pa.abs() + inner_bending_pa,
        })
    }
}

/// A power law `δ = coefficient · N^exponent` (m, N).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PowerLaw {
    /// Coefficient (m / N^exponent).
    pub coefficient: f64,
    /// Exponent (–), in (0, 1] for line contacts.
    pub exponent: f64,
}

impl PowerLaw {
    /// Value at `force_n`.
    pub fn eval(&self, force_n: f64) -> f64 {
        if force_n <= 0.0 {
            0.0
        } else {
            self.coefficient * force_n.powf(self.exponent)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ReferenceGeometry;

    fn steel() -> Material {
        Material {
            youngs_modulus_pa: 210e9,
            poisson_ratio: 0.3,
            density_kg_m3: 7800.0,
        }
    }

    fn chain() -> ComplianceChain {
        let g = ClutchGeometry::from_reference(&ReferenceGeometry::default()).unwrap();
        ComplianceChain::new(&g, &ModelParams::default()).unwrap()
    }

    #[test]
    fn hertz_two_steel_cylinders_textbook_case() {
        // Two steel cylinders R1 = 10 mm, R2 = 20 mm, E = 210 GPa, ν = 0.3, L = 10 mm,
        // N = 10 kN.
        // R' = 1/(1/10 + 1/20) = 6.6667 mm; E* = E/(2(1−ν²)) = 210e9/1.82 = 115.385 GPa;
        // P' = 10e3/0.01 = 1.0e6 N/m.
        // p0 = sqrt(P'E*/(πR')) = sqrt(1e6 × 115.385e9 / (π × 6.6667e-3))
        //    = sqrt(5.5093e18) = 2.3472e9 Pa.
        // b = sqrt(4P'R'/(πE*)) = sqrt(4 × 1e6 × 6.6667e-3 / (π × 115.385e9))
        //   = sqrt(7.3566e-8) = 2.7123e-4 m.
        let c = LineContact {
            cam_radius_m: 10e-3,
            race_radius_m: 20e-3,
            concave_race: false,
            length_m: 10e-3,
            cam_material: steel(),
            race_material: steel(),
            model: ApproachModel::Palmgren,
        };
        let h = c.hertz(10e3);
        assert!((h.peak_pressure_pa / 2.3472e9 - 1.0).abs() < 2e-4, "{h:?}");
        assert!((h.half_width_m / 2.7123e-4 - 1.0).abs() < 2e-4, "{h:?}");
        // Consistency: P' = π b p0 / 2.
        assert!(
            (std::f64::consts::PI * h.half_width_m * h.peak_pressure_pa / 2.0 / 1e6 - 1.0).abs()
                < 1e-12
        );
        // Concave: R' = 1/(1/10 − 1/20) = 20 mm, p0 smaller by sqrt(6.6667/20) = 0.57735.
        let cc = LineContact {
            concave_race: true,
            ..c
        };
        assert!(
            (cc.peak_pressure_pa(10e3) / h.peak_pressure_pa - (1.0f64 / 3.0).sqrt()).abs() < 1e-12
        );
        // Johnson eq. 5.36: δ = (P'/π)(1−ν²)/E [2 ln(4R1/b) − 1 + 2 ln(4R2/b) − 1]
        // = (1e6/π)(0.91/210e9)[2 ln(147.48) − 1 + 2 ln(294.96) − 1]
        // = 1.37934e-6 × [8.98735 + 10.37364] = 2.67054e-5 m.
        assert!(
            (h.approach_johnson_m / 2.67054e-5 - 1.0).abs() < 1e-4,
            "{h:?}"
        );
    }

    #[test]
    fn palmgren_value() {
        // δ = 3.84e-5 × 5000^0.9 / 4.54^0.8 mm:
        // 5000^0.9 = exp(0.9 ln 5000) = exp(7.66554) = 2133.40;
        // 4.54^0.8 = exp(0.8 ln 4.54) = exp(1.21033) = 3.35463;
        // δ = 3.84e-5 × 2133.40 / 3.35463 = 0.024421 mm.
        let c = *chain().inner_contact();
        assert!((c.approach_palmgren_m(5000.0) / 0.024421e-3 - 1.0).abs() < 1e-4);
        // Inverse.
        assert!((c.force_n(c.approach_m(5000.0)) / 5000.0 - 1.0).abs() < 1e-12);
        let j = LineContact {
            model: ApproachModel::Johnson,
            ..c
        };
        assert!((j.force_n(j.approach_m(5000.0)) / 5000.0 - 1.0).abs() < 1e-10);
        // Stiffness by finite difference.
        for cc in [c, j] {
            let h = 1e-3;
            let fd = 2.0 * h / (cc.approach_m(5000.0 + h) - cc.approach_m(5000.0 - h));
            assert!((cc.stiffness_n_per_m(5000.0) / fd - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn lame_hand_case() {
        // a = 10 mm, b = 20 mm, E = 210 GPa, ν = 0.3, internal pressure p = 100 MPa.
        // Hoop at bore = p (b²+a²)/(b²−a²) = 100 × 500/300 = 166.667 MPa.
        // u(a) = p a/E [(b²+a²)/(b²−a²) + ν] = 100e6 × 0.01/210e9 × (1.66667 + 0.3)
        //      = 9.3651e-6 m.
        let cyl = ThickCylinder {
            bore_radius_m: 10e-3,
            outer_radius_m: 20e-3,
            material: steel(),
        };
        assert!((cyl.hoop_stress_pa(10e-3, 100e6, 0.0) / 166.6667e6 - 1.0).abs() < 1e-6);
        assert!((cyl.radial_displacement_m(10e-3, 100e6, 0.0) / 9.3651e-6 - 1.0).abs() < 1e-4);
        // External pressure q = 100 MPa: u(b) = −q b/E [(b²+a²)/(b²−a²) − ν]
        //   = −100e6 × 0.02/210e9 × 1.36667 = −1.30159e-5 m; hoop at bore = −2 q b²/(b²−a²)
        //   = −266.667 MPa.
        assert!((cyl.radial_displacement_m(20e-3, 0.0, 100e6) / -1.30159e-5 - 1.0).abs() < 1e-4);
        assert!((cyl.hoop_stress_pa(10e-3, 0.0, 100e6) / -266.6667e6 - 1.0).abs() < 1e-6);
        // Solid shaft under external pressure: u = −q b (1−ν)/E.
        let solid = ThickCylinder {
            bore_radius_m: 0.0,
            ..cyl
        };
        let u = solid.radial_displacement_m(20e-3, 0.0, 100e6);
        assert!((u / (-100e6 * 0.02 * 0.7 / 210e9) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn centrifugal_growth_closed_forms() {
        // Bore of an annular disc: u(a) = ρω²a[(3+ν)b² + (1−ν)a²]/(4E).
        // a = 10 mm, b = 20 mm, ω = 1000 rad/s, ρ = 7800, E = 210 GPa, ν = 0.3:
        // = 7800e6 × 0.01 × (3.3 × 4e-4 + 0.7 × 1e-4)/(8.4e11) = 7.8e7 × 1.39e-3/8.4e11
        // = 1.29071e-7 m.
        let cyl = ThickCylinder {
            bore_radius_m: 10e-3,
            outer_radius_m: 20e-3,
            material: steel(),
        };
        assert!((cyl.centrifugal_displacement_m(10e-3, 1000.0) / 1.29071e-7 - 1.0).abs() < 1e-5);
        // Outer surface: u(b) = ρω²b[(3+ν)a² + (1−ν)b²]/(4E)
        // = 7800e6 × 0.02 × (3.3e-4 + 2.8e-4)/8.4e11 = 1.13286e-7 m.
        assert!((cyl.centrifugal_displacement_m(20e-3, 1000.0) / 1.13286e-7 - 1.0).abs() < 1e-5);
        // Solid disc rim: u(b) = ρω² b³ (1−ν)/(4E).
        let solid = ThickCylinder {
            bore_radius_m: 0.0,
            ..cyl
        };
        let u = solid.centrifugal_displacement_m(20e-3, 1000.0);
        assert!((u / (7800e6 * 8e-6 * 0.7 / 8.4e11) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn ring_bending_factor_matches_diametral_pinch_and_series() {
        // n = 2 (diametral pinch): deflection under a load = (π/8 − 1/π) PR³/EI = 0.07439.
        let r = RingBending {
            mean_radius_m: 1.0,
            thickness_m: 1.0,
            width_m: 12.0,
            load_count: 2,
            youngs_modulus_pa: 1.0,
        };
        assert!((r.deflection_factor() - (PI / 8.0 - 1.0 / PI)).abs() < 1e-12);
        // Moment at the load for the pinch: PR/π.
        assert!((r.moment_at_load_n_m(1.0) - 1.0 / PI).abs() < 1e-12);
        // n = 15: series θ³/90 (1 + O(θ²)).
        let r15 = RingBending {
            load_count: 15,
            ..r
        };
        let t = PI / 15.0;
        assert!((r15.deflection_factor() / (t.powi(3) / 90.0) - 1.0).abs() < 0.02);
    }

    #[test]
    fn influence_function_sums_to_roarks_closed_form() {
        // n equal loads at 2πj/n: the displacement under one of them is the sum of the
        // single-load influences, which must equal Roark's closed form (independent
        // derivations: Fourier series vs Castigliano).
        for n in 2..=15usize {
            let r = RingBending {
                mean_radius_m: 1.0,
                thickness_m: 1.0,
                width_m: 12.0,
                load_count: n,
                youngs_modulus_pa: 1.0,
            };
            let sum: f64 = (0..n)
                .map(|j| r.influence_m_per_n(2.0 * PI * j as f64 / n as f64))
                .sum();
            assert!(
                (sum / r.deflection_factor() - 1.0).abs() < 1e-9,
                "n = {n}: {sum} vs {}",
                r.deflection_factor()
            );
        }
        // The closed form is the series.
        let g = RingBending::influence_factor;
        for psi in [0.0, 0.3, 1.0, 2.0, PI, 4.0, 6.0] {
            let series: f64 = (2..=20_000u32)
                .map(|k| {
                    let kk = f64::from(k * k - 1);
                    (f64::from(k) * psi).cos() / (kk * kk)
                })
                .sum::<f64>()
                / PI;
            assert!(
                (g(psi) - series).abs() < 1e-12,
                "ψ = {psi}: {} vs {series}",
                g(psi)
            );
        }
        // Symmetric in the angle and of zero mean around the ring.
        assert!((g(0.7) - g(-0.7)).abs() < 1e-14);
        // (360 samples alias the modes k = 360 m onto the mean: ~1e-11.)
        let mean: f64 = (0..360)
            .map(|i| g(2.0 * PI * i as f64 / 360.0))
            .sum::<f64>()
            / 360.0;
        assert!(mean.abs() < 1e-9 * g(0.0), "{mean}");
    }

    #[test]
    fn chain_at_design_load_is_of_the_expected_size() {
        let c = chain();
        let n = 5900.7;
        let ratio = 5908.69 / 5900.70;
        let loc = c.local_breakdown(n, ratio);
        // Palmgren at each contact ≈ 0.0283 mm.
        assert!(
            (loc.inner_contact_m * 1e3 - 0.0283).abs() < 0.0005,
            "{loc:?}"
        );
        let g = c.global_take_up(15.0 * n, ratio, 0.0).unwrap();
        let total = g.total_m + loc.total_m;
        assert!(total > 0.11e-3 && total < 0.16e-3, "{total}");
        // Global compliance is linear.
        assert!((c.global_compliance_m_per_n(ratio) * 15.0 * n / (g.total_m) - 1.0).abs() < 1e-12);
        // Inverse of the local approach.
        let back = c.force_for_local_approach_n(loc.total_m, ratio);
        assert!((back / n - 1.0).abs() < 1e-10);
        // Local stiffness by finite differences.
        let h = 1e-2;
        let fd = 2.0 * h / (c.local_approach_m(n + h, ratio) - c.local_approach_m(n - h, ratio));
        assert!((c.local_stiffness_n_per_m(n, ratio) / fd - 1.0).abs() < 1e-6);
    }

    #[test]
    fn local_inverse_is_accurate_over_the_load_range() {
        let g = ClutchGeometry::from_reference(&ReferenceGeometry::default()).unwrap();
        for model in [ApproachModel::Palmgren, ApproachModel::Johnson] {
            let mut p = ModelParams::default();
            p.contact.approach_model = model;
            let c = ComplianceChain::new(&g, &p).unwrap();
            for n in [1e-3, 1.0, 100.0, 5900.0, 3e4] {
                let d = c.local_approach_m(n, 1.0014);
                let back = c.force_for_local_approach_n(d, 1.0014);
                assert!((back / n - 1.0).abs() < 1e-11, "{model:?} {n}: {back}");
                let f = c.inner_contact().force_n(c.inner_contact().approach_m(n));
                assert!((f / n - 1.0).abs() < 1e-11, "{model:?} {n}: {f}");
            }
            assert_eq!(c.force_for_local_approach_n(0.0, 1.0), 0.0);
            assert_eq!(c.force_for_local_approach_n(-1.0, 1.0), 0.0);
        }
    }

    #[test]
    fn johnson_power_law_fit_is_close() {
        let g = ClutchGeometry::from_reference(&ReferenceGeometry::default()).unwrap();
        let mut p = ModelParams::default();
        p.contact.approach_model = ApproachModel::Johnson;
        let c = ComplianceChain::new(&g, &p).unwrap();
        let law = c.contact_power_law(1.0014, 5900.0);
        for f in [0.25, 0.5, 1.0, 1.5, 2.0] {
            let n = f * 5900.0;
            let exact = c.inner_contact().approach_m(n) + c.outer_contact().approach_m(1.0014 * n);
            assert!((law.eval(n) / exact - 1.0).abs() < 0.01, "{f}");
        }
    }

    #[test]
    fn invalid_ring_sizes_are_all_reported() {
        let g = ClutchGeometry::from_reference(&ReferenceGeometry::default()).unwrap();
        let mut p = ModelParams::default();
        p.rings.outer_ring_outer_radius_m = 10e-3;
        p.rings.inner_ring_bore_radius_m = 9e-3;
        p.friction.static_coefficient = -1.0;
        match ComplianceChain::new(&g, &p) {
            Err(ComplianceError::Params(e)) => assert_eq!(e.problems.len(), 3, "{e}"),
            other => panic!("{other:?}"),
        }
    }
}
