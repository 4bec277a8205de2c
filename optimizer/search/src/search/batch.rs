//! Batch selection shared by the two surrogate proposals ([`SurrogateStrategy`] over a list,
//! [`EncodedSurrogateStrategy`] over an encoding): the seeds of their random choices, the
//! EHVI frame of a batch (reference point, simulated front, stopping threshold), one ParEGO
//! slot (seeded weights, scalarised values, threshold), ParEGO's normalisation and the stop
//! when nothing is promising. Each proposal searches its own space for the best pick; what a
//! pick is worth and when to stop are decided here, once.
//!
//! [`SurrogateStrategy`]: super::SurrogateStrategy
//! [`EncodedSurrogateStrategy`]: super::EncodedSurrogateStrategy

use super::{Step, SurrogateSettings, Termination};
use crate::pareto::{ReferencePoint, hypervolume, pareto_front};
use crate::rng::SplitMix64;
use crate::surrogate::{augmented_tchebycheff, simplex_weights};

/// The seeded generator of the GP fit of model `slot` at `iteration`.
pub(super) fn fit_rng(settings: &SurrogateSettings, iteration: usize, slot: usize) -> SplitMix64 {
    SplitMix64::derive(
        settings.seed,
        0x6770_0000 + (iteration as u64) * 64 + slot as u64,
    )
}

/// The seeded generator of the space-filling batch at `iteration` (while there is no model).
pub(super) fn fill_rng(settings: &SurrogateSettings, iteration: usize) -> SplitMix64 {
    SplitMix64::derive(settings.seed, 0x6669_6c6c + iteration as u64)
}

/// The search stops: the best acquisition fell below its threshold.
pub(super) fn no_promising(best_acquisition: f64, threshold: f64) -> Step {
    Step::Stop(Termination::NoPromisingCandidate {
        best_acquisition,
        threshold,
    })
}

/// What an EHVI batch measures its picks against.
pub(super) struct EhviFrame {
    /// The reference point's two values.
    pub r: [f64; 2],
    /// Indices (into the feasible objectives) of the simulated front.
    pub front_idx: Vec<usize>,
    /// The simulated front (a batch extends it with its picks' predicted means).
    pub front: Vec<[f64; 2]>,
    /// A pick is worth simulating when its EHVI × success reaches this (and is positive):
    /// `min_acquisition_rel` × the front's hypervolume.
    pub threshold: f64,
}

impl EhviFrame {
    /// The frame of the feasible objectives `yf` (two each), against the declared reference
    /// point or else one derived from `yf`; `None` if none can be derived.
    pub fn new(
        declared: Option<&ReferencePoint>,
        yf: &[Vec<f64>],
        settings: &SurrogateSettings,
    ) -> Option<Self> {
        let reference = match declared {
            Some(r) => r.clone(),
            None => ReferencePoint::from_points(yf, ReferencePoint::DEFAULT_MARGIN).ok()?,
        };
        let r = [reference.values()[0], reference.values()[1]];
        let front_idx = pareto_front(yf);
        let front: Vec<[f64; 2]> = front_idx.iter().map(|&i| [yf[i][0], yf[i][1]]).collect();
        let hv_now = hypervolume(
            &front.iter().map(|p| p.to_vec()).collect::<Vec<_>>(),
            &reference,
        )
        .unwrap_or(0.0);
        let threshold = settings.min_acquisition_rel * hv_now.max(f64::MIN_POSITIVE);
        Some(Self {
            r,
            front_idx,
            front,
            threshold,
        })
    }
}

/// One slot of a ParEGO batch: its seeded weights' augmented Tchebycheff scalarisation of the
/// normalised objectives.
pub(super) struct ParegoSlot {
    /// The scalarised value of every feasible design.
    pub t: Vec<f64>,
    /// The smallest of them.
    pub best: f64,
    /// A pick is worth simulating when its EI × success reaches this (and is positive):
    /// `min_acquisition_rel` × the range of `t` (× 1 when `t` does not vary).
    pub threshold: f64,
}

impl ParegoSlot {
    /// Slot `slot` of the batch at `iteration`, over `normalised` (from
    /// [`normalise_objectives`]) with `k` objectives.
    pub fn new(
        settings: &SurrogateSettings,
        iteration: usize,
        slot: usize,
        normalised: &[Vec<f64>],
        k: usize,
    ) -> Self {
        let mut rng = SplitMix64::derive(
            settings.seed,
            0x7061_0000 + (iteration as u64) * 1024 + slot as u64,
        );
        let weights = simplex_weights(k, &mut rng);
        let t: Vec<f64> = normalised
            .iter()
            .map(|v| augmented_tchebycheff(v, &weights, 0.05))
            .collect();
        let best = t.iter().copied().fold(f64::INFINITY, f64::min);
        let range = t.iter().copied().fold(f64::NEG_INFINITY, f64::max) - best;
        let threshold = settings.min_acquisition_rel * if range > 0.0 { range } else { 1.0 };
        Self { t, best, threshold }
    }
}

/// The first `k` objectives of every point scaled to [0, 1] over the points (0 where an
/// objective does not vary): ParEGO's normalisation before scalarising.
pub(super) fn normalise_objectives(yf: &[Vec<f64>], k: usize) -> Vec<Vec<f64>> {
    let lo: Vec<f64> = (0..k)
        .map(|j| yf.iter().map(|v| v[j]).fold(f64::INFINITY, f64::min))
        .collect();
    let hi: Vec<f64> = (0..k)
        .map(|j| yf.iter().map(|v| v[j]).fold(f64::NEG_INFINITY, f64::max))
        .collect();
    yf.iter()
        .map(|v| {
            (0..k)
                .map(|j| {
                    if hi[j] > lo[j] {
                        (v[j] - lo[j]) / (hi[j] - lo[j])
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}
