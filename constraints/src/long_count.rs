//! Minimum long-sprag count (PHYSICS §3), *computed*, never looked up.
//!
//! At first engagement only the long sprags are loaded. The minimum count of a long type is
//! the smallest `n` (1..=sprag count) such that `n` long sprags of the type, loaded **alone**
//! (the others absent), carry the clutch's required engagement torque `T_req`
//! ([`model::params::LoadParams::required_engagement_torque_n_m`], one quantity of the clutch,
//! not per type) without passing their limit attitude.
//!
//! - Lift needed: the take-up of the `n` sprags from the same load-sharing program as the
//!   mixed case ([`crate::load_sharing::solve`], all clearances 0), the `n` sprags equally
//!   spaced so that the rings bend between those `n` loads (not between all fifteen), plus the
//!   centrifugal growth at the engagement speed.
//! - Lift available: counted from the clutch's common reference state in which the short
//!   (baseline) sprags touch, i.e. `H_k(θ_lim) − G − c_k`, where `c_k ≈ Δ` is how far the long
//!   sprag is ahead of a baseline sprag at the common tilt
//!   ([`model::statics::InstalledClutch::reference_clearance_m`]): "a long sprag has already
//!   used ~Δ of its lift" (PHYSICS §3). This is the reading that makes the count depend on Δ;
//!   counted from the long sprag's own touching state the available lift would be ≈ B for every
//!   type and the count would not depend on Δ.
//!
//! Nothing here is tuned to the study's counts (A–C 4, D–E 5). [`long_only_capacity_n_m`]
//! gives the torque `n` long sprags carry alone at their limit, from which the window of
//! `T_req` reproducing any set of counts follows ([`torque_window_for_counts`]).

use model::geometry::SpragGeometry;
use model::statics::InstalledClutch;
use serde::{Deserialize, Serialize};

use crate::load_sharing::{self, LoadSharingError, SolveStatus};

/// Errors of the long-count computations.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LongCountError {
    /// Load-sharing input or setup error.
    #[error(transparent)]
    LoadSharing(#[from] LoadSharingError),
    /// The solver did not converge.
    #[error("load sharing of {count} long sprags at {torque_n_m} N·m did not converge: {status:?}")]
    NotSolved {
        /// Long sprag count.
        count: usize,
        /// Torque (N·m).
        torque_n_m: f64,
        /// Solver status.
        status: SolveStatus,
    },
    /// Count outside 1..=sprag count.
    #[error("long sprag count must be in 1..={max}, got {count}")]
    BadCount {
        /// Requested count.
        count: usize,
        /// Sprag count of the clutch.
        max: usize,
    },
    /// A torque is not usable.
    #[error("torque must be finite and not negative, got {0}")]
    BadTorque(f64),
}

/// `n` long sprags of one type loaded alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LongOnly {
    /// Long sprag count.
    pub count: usize,
    /// Torque carried (N·m).
    pub torque_n_m: f64,
    /// Inner normal force per long sprag (N).
    pub force_n: f64,
    /// Lift needed, take-up + centrifugal (m).
    pub lift_needed_m: f64,
    /// Lift available from the common reference state, `H_lim − G − c` (m).
    pub lift_available_m: f64,
    /// `1 − needed/available` (≥ 0: carries the torque below the limit).
    pub margin: f64,
    /// Solver status.
    pub status: SolveStatus,
}

/// Lift available to a long sprag loaded alone, counted from the common reference state (m).
pub fn long_only_available_m(clutch: &InstalledClutch, sprag: &SpragGeometry) -> f64 {
    clutch.lift_available_m(sprag) - clutch.reference_clearance_m(sprag)
}

/// Loads `count` sprags of `sprag`'s type alone with `torque_n_m`.
pub fn long_only(
    clutch: &InstalledClutch,
    sprag: &SpragGeometry,
    count: usize,
    torque_n_m: f64,
) -> Result<LongOnly, LongCountError> {
    let max = clutch.sprag_count();
    if count == 0 || count > max {
        return Err(LongCountError::BadCount { count, max });
    }
    if !(torque_n_m.is_finite() && torque_n_m >= 0.0) {
        return Err(LongCountError::BadTorque(torque_n_m));
    }
    // Equally spaced: the ring bends between the n loaded sprags (not between 15).
    let set = load_sharing::equally_spaced(clutch, sprag, count);
    let r = load_sharing::solve(&set, torque_n_m, clutch.chain())?;
    if !r.status.is_usable() {
        return Err(LongCountError::NotSolved {
            count,
            torque_n_m,
            status: r.status,
        });
    }
    let speed = clutch.params().load.engagement_speed_rad_s;
    let need = r.take_up_m + clutch.chain().centrifugal_take_up_m(speed, speed);
    let avail = long_only_available_m(clutch, sprag);
    Ok(LongOnly {
        count,
        torque_n_m,
        force_n: r.forces_n.iter().sum::<f64>() / count as f64,
        lift_needed_m: need,
        lift_available_m: avail,
        margin: if avail > 0.0 {
            1.0 - need / avail
        } else {
            -1.0
        },
        status: r.status,
    })
}

/// Smallest count in 1..=sprag count of this type that carries `required_torque_n_m` alone
/// without passing the limit; `None` if even all slots filled with it cannot.
pub fn min_long_count(
    clutch: &InstalledClutch,
    sprag: &SpragGeometry,
    required_torque_n_m: f64,
) -> Result<Option<usize>, LongCountError> {
    for n in 1..=clutch.sprag_count() {
        if long_only(clutch, sprag, n, required_torque_n_m)?.margin >= 0.0 {
            return Ok(Some(n));
        }
    }
    Ok(None)
}

/// Torque (N·m) that `count` long sprags of this type carry alone at their limit (lift
/// needed = lift available), by a bracketed Illinois (regula falsi) search on the
/// load-sharing solve; 0 if no lift is available.
pub fn long_only_capacity_n_m(
    clutch: &InstalledClutch,
    sprag: &SpragGeometry,
    count: usize,
) -> Result<f64, LongCountError> {
    let avail = long_only_available_m(clutch, sprag);
    if avail.is_nan() || avail <= 0.0 {
        return Ok(0.0);
    }
    let f = |t: f64| -> Result<f64, LongCountError> {
        Ok(long_only(clutch, sprag, count, t)?.lift_needed_m - avail)
    };
    let (mut a, mut fa) = (0.0, f(0.0)?);
    if fa >= 0.0 {
        return Ok(0.0);
    }
    let mut b = clutch.design_torque_n_m() * count as f64 / clutch.sprag_count() as f64;
    let mut fb = f(b)?;
    let mut k = 0;
    while fb < 0.0 && k < 60 {
        a = b;
        fa = fb;
        b *= 2.0;
        fb = f(b)?;
        k += 1;
    }
    if fb < 0.0 {
        return Ok(b);
    }
    let tol = 1e-12 * b;
    Ok(model::roots::illinois(f, |v| v >= 0.0, (a, fa), (b, fb), tol, 100)?.mid())
}

/// Capacities `[capacity(1), …, capacity(sprag count)]` (N·m) of one type. The counts are
/// independent root searches (tens of solves each), run in parallel on rayon's pool; each is
/// deterministic, so the table is the same whatever the pool.
pub fn capacity_table(
    clutch: &InstalledClutch,
    sprag: &SpragGeometry,
) -> Result<Vec<f64>, LongCountError> {
    use rayon::prelude::*;
    (1..=clutch.sprag_count())
        .into_par_iter()
        .map(|n| long_only_capacity_n_m(clutch, sprag, n))
        .collect()
}

/// The window `(lo, hi]` of required torque within which every listed type gets exactly its
/// listed minimum count: `lo = max_k capacity_k(n_k − 1)` (0 for n_k = 1),
/// `hi = min_k capacity_k(n_k)`; `None` if empty.
pub fn torque_window_for_counts(
    clutch: &InstalledClutch,
    targets: &[(&SpragGeometry, usize)],
) -> Result<Option<(f64, f64)>, LongCountError> {
    let mut lo: f64 = 0.0;
    let mut hi = f64::INFINITY;
    for (sprag, n) in targets {
        let max = clutch.sprag_count();
        if *n == 0 || *n > max {
            return Err(LongCountError::BadCount { count: *n, max });
        }
        if *n > 1 {
            lo = lo.max(long_only_capacity_n_m(clutch, sprag, n - 1)?);
        }
        hi = hi.min(long_only_capacity_n_m(clutch, sprag, *n)?);
    }
    Ok(if lo < hi { Some((lo, hi)) } else { None })
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::params::ModelParams;
    use proptest::prelude::*;

    use model::params::STUDY_LONG_TYPES as TYPES;

    fn clutch() -> InstalledClutch {
        InstalledClutch::from_study(&ModelParams::default()).unwrap()
    }

    #[test]
    fn counts_at_the_default_required_torque() {
        // T_req = the calibrated load torque T_L = 15.83 N·m. Computed, not tuned: this pins
        // the model's prediction. The study says A–C 4, D–E 5; the model needs 5 for C
        // (its 4-sprag capacity is 15.22 N·m, 3.9 % short of T_L).
        let c = clutch();
        let t = c.params().load.required_engagement_torque_n_m;
        let counts: Vec<Option<usize>> = TYPES
            .iter()
            .map(|(n, d)| min_long_count(&c, &c.sprag(n, *d).unwrap(), t).unwrap())
            .collect();
        assert_eq!(counts, vec![Some(4), Some(4), Some(5), Some(5), Some(5)]);
        // "3 E cannot transmit torque".
        let e = c.sprag("E", 0.025e-3).unwrap();
        assert!(long_only(&c, &e, 3, t).unwrap().margin < 0.0);
    }

    #[test]
    fn ring_bending_between_the_loaded_sprags_lowers_few_sprag_capacity() {
        // Four equally spaced E sprags carry less than four sprags would if the rings bent as
        // under fifteen loads: the difference is the n-load ring bending.
        let c = clutch();
        let e = c.sprag("E", 0.025e-3).unwrap();
        let t = 12.0;
        let four = long_only(&c, &e, 4, t).unwrap();
        let set = load_sharing::equally_spaced(&c, &e, 4);
        let r = load_sharing::solve(&set, t, c.chain()).unwrap();
        let fifteen_load_bending = r.global_take_up_m
            + c.chain()
                .local_approach_m(r.forces_n[0], set[0].force_ratio);
        assert!(four.lift_needed_m > fifteen_load_bending + 5e-6);
    }

    #[test]
    fn capacity_matches_count_and_window_exists() {
        let c = clutch();
        let sprags: Vec<SpragGeometry> =
            TYPES.iter().map(|(n, d)| c.sprag(n, *d).unwrap()).collect();
        // Capacity rises with count, falls with Δ.
        let caps: Vec<Vec<f64>> = sprags
            .iter()
            .map(|s| {
                (1..=6)
                    .map(|n| long_only_capacity_n_m(&c, s, n).unwrap())
                    .collect()
            })
            .collect();
        for row in &caps {
            assert!(row.windows(2).all(|w| w[1] > w[0]));
        }
        for n in 0..6 {
            assert!(caps.windows(2).all(|w| w[1][n] < w[0][n]));
        }
        // At capacity the margin is 0.
        let at = long_only(&c, &sprags[2], 4, caps[2][3]).unwrap();
        assert!(at.margin.abs() < 1e-9, "{}", at.margin);
        // The study's counts A4 B4 C4 D5 E5 occur in a non-empty window, where 3 E fail.
        let targets: Vec<(&SpragGeometry, usize)> = sprags.iter().zip([4, 4, 4, 5, 5]).collect();
        let (lo, hi) = torque_window_for_counts(&c, &targets).unwrap().unwrap();
        let mid = 0.5 * (lo + hi);
        for (s, n) in &targets {
            assert_eq!(min_long_count(&c, s, mid).unwrap(), Some(*n));
        }
        assert!(long_only(&c, &sprags[4], 3, mid).unwrap().margin < 0.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(8))]
        #[test]
        fn count_is_monotone_in_required_torque(f1 in 0.05f64..0.9, f2 in 0.05f64..0.9, k in 0usize..5) {
            let c = clutch();
            let s = c.sprag(TYPES[k].0, TYPES[k].1).unwrap();
            let (lo, hi) = if f1 <= f2 { (f1, f2) } else { (f2, f1) };
            let td = c.design_torque_n_m();
            let a = min_long_count(&c, &s, lo * td).unwrap().unwrap_or(usize::MAX);
            let b = min_long_count(&c, &s, hi * td).unwrap().unwrap_or(usize::MAX);
            prop_assert!(a <= b, "count {a} at {lo} T_d > count {b} at {hi} T_d");
        }
    }
}
