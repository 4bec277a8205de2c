//! The encoded surrogate strategy ([`Proposal::Encoding`](crate::search::Proposal)): for a
//! problem with an [`Encoding`], it proposes points of the encoding ([`Step::Propose`]) that
//! the executor decodes, screens and evaluates, instead of scoring a finite candidate list:
//! seeded random valid points to start, then each pick the [`Maximiser`]'s best point of the
//! acquisition over the encoding's neighbourhoods. Same budget, thresholds and determinism as
//! the list strategy. With EHVI the last slots of a batch can go to the two ends of the front,
//! each scored by GPs fitted on the designs near that end (option
//! [`SurrogateSettings::end_slots`], off by default).

use std::collections::{HashMap, HashSet};

use rayon::prelude::*;

use super::super::batch::{self, EhviFrame, ParegoSlot};
use super::maximin;
use crate::rng::SplitMix64;
use crate::search::{
    SearchError, SearchState, SearchStrategy, Step, SurrogateSettings, Termination,
};
use crate::surrogate::{
    Acquisition, Encoding, Gp, GpFactor, KernelRow, Maximiser, Point, SuccessModel, ehvi_2d,
    expected_improvement,
};

/// Random valid points drawn per iteration of the encoded search (the maximiser's pool,
/// shared by the batch's slots).
const ENCODED_POOL: usize = 384;
/// Random valid points drawn per initial design, for the maximin start of the encoded search.
const ENCODED_INITIAL_POOL: usize = 25;
/// Consecutive iterations whose every proposal was screened before the encoded search stops.
const ENCODED_SCREENED_STREAK: usize = 25;

/// A factorised GP kept across iterations: hyperparameters refitted every
/// `full_refit_every` iterations, the factor extended incrementally in between.
struct KeptModel {
    factor: GpFactor,
    /// Feasible designs (in record order) already in the factor.
    included: usize,
}

/// The surrogate search over a problem's encoding (see the module docs). It sees the designs
/// it proposed (the executor records each, screened or evaluated); the caller's candidate
/// list is not used ([`SearchStrategy::uses_candidates`]). A screened pick costs no budget
/// and teaches the success model.
pub struct EncodedSurrogateStrategy<'a, D> {
    encoding: &'a dyn Encoding<D>,
    settings: SurrogateSettings,
    maximiser: Maximiser,
    models: Vec<Option<KeptModel>>,
    last_acquisition: Option<f64>,
    /// Consecutive batches that evaluated nothing (every proposal screened or known), and the
    /// evaluation count after the last batch.
    screened_streak: usize,
    evaluated_before: usize,
}

impl<'a, D> EncodedSurrogateStrategy<'a, D> {
    /// A strategy with validated settings over `encoding`.
    pub fn new(
        settings: SurrogateSettings,
        encoding: &'a dyn Encoding<D>,
    ) -> Result<Self, SearchError> {
        settings.validate().map_err(SearchError::Settings)?;
        Ok(Self {
            encoding,
            settings,
            maximiser: Maximiser::default(),
            models: Vec::new(),
            last_acquisition: None,
            screened_streak: 0,
            evaluated_before: 0,
        })
    }

    /// The designs this strategy proposed that have an outcome, in record order.
    fn known(state: &SearchState<'_>) -> Vec<usize> {
        (0..state.features.len())
            .filter(|&i| state.points[i].is_some() && state.outcomes[i].is_some())
            .collect()
    }

    /// Greedy maximin choice of `count` seeded random valid points away from everything known
    /// and from `extra`.
    fn fill(
        &self,
        state: &SearchState<'_>,
        extra: &[Point],
        count: usize,
        rng: &mut SplitMix64,
    ) -> Vec<Point> {
        let encoding = self.encoding;
        let mut pool: Vec<Point> = Vec::new();
        let mut in_pool: HashSet<Point> = HashSet::new();
        for _ in 0..count.max(1) * ENCODED_INITIAL_POOL {
            if let Some(p) = encoding.sample(rng)
                && !state.knows(&p)
                && !extra.contains(&p)
                && in_pool.insert(p.clone())
            {
                pool.push(p);
            }
        }
        let mut features: Vec<Vec<f64>> = Self::known(state)
            .into_iter()
            .map(|i| state.features[i].clone())
            .collect();
        features.extend(extra.iter().map(|p| encoding.features(p)));
        let chosen: Vec<usize> = (0..features.len()).collect();
        let base = features.len();
        features.extend(pool.iter().map(|p| encoding.features(p)));
        let open: Vec<usize> = (base..features.len()).collect();
        maximin(&features, &open, &chosen, count, rng)
            .into_iter()
            .map(|i| pool[i - base].clone())
            .collect()
    }

    /// One batch of `b` picks from the models: `Some((step, best acquisition))`, or `None`
    /// when there is no usable model yet (fewer than two feasible designs, a failed fit).
    fn model_step(&mut self, state: &SearchState<'_>, b: usize) -> Option<(Step, Option<f64>)> {
        let known = Self::known(state);
        let mut fpoints = Vec::new();
        let mut xf = Vec::new();
        let mut yf: Vec<Vec<f64>> = Vec::new();
        let mut ok = Vec::with_capacity(known.len());
        for &i in &known {
            let outcome = state.outcomes[i].as_ref()?;
            ok.push(outcome.is_feasible());
            if outcome.is_feasible()
                && let (Some(obj), Some(p)) = (&outcome.objectives, &state.points[i])
            {
                fpoints.push(p.clone());
                xf.push(state.features[i].clone());
                yf.push(obj.clone());
            }
        }
        if yf.len() < 2 {
            return None;
        }
        let xs = known.iter().map(|&i| state.features[i].clone()).collect();
        let success = SuccessModel::new(xs, ok, self.settings.success_length_scale);
        let mut prng = SplitMix64::derive(self.settings.seed, 0x706f_6f6c + state.iteration as u64);
        let pool: Vec<Point> = (0..ENCODED_POOL)
            .filter_map(|_| self.encoding.sample(&mut prng))
            .collect();
        let mut batch = EncodedBatch {
            encoding: self.encoding,
            state,
            settings: &self.settings,
            maximiser: &self.maximiser,
            iteration: state.iteration,
            b,
            fpoints,
            yf,
            xf,
            pool,
            memo: PointMemo {
                encoding: self.encoding,
                success,
                rows: HashMap::new(),
            },
        };
        if self.settings.acquisition == Acquisition::Ehvi && state.objective_count == 2 {
            ehvi_picks(&mut batch, &mut self.models)
        } else {
            parego_picks(&mut batch, &mut self.models, state.objective_count)
        }
    }
}

impl<D> SearchStrategy for EncodedSurrogateStrategy<'_, D> {
    fn name(&self) -> &str {
        "surrogate (encoding)"
    }

    fn uses_candidates(&self) -> bool {
        false
    }

    /// The space's seeds (valid, distinct), then a maximin fill of seeded random points.
    fn initial(&mut self, state: &SearchState<'_>) -> Step {
        let count = self.settings.initial.min(self.settings.budget);
        let mut initial: Vec<Point> = Vec::new();
        for p in self.encoding.seeds() {
            if initial.len() < count && self.encoding.is_valid(&p) && !initial.contains(&p) {
                initial.push(p);
            }
        }
        let mut rng = SplitMix64::derive(self.settings.seed, 0x656e_6369);
        let fill = self.fill(state, &initial, count - initial.len(), &mut rng);
        initial.extend(fill);
        Step::Propose(initial)
    }

    fn stop(&mut self, state: &SearchState<'_>) -> Option<Termination> {
        self.screened_streak = if state.evaluated == self.evaluated_before {
            self.screened_streak + 1
        } else {
            0
        };
        self.evaluated_before = state.evaluated;
        if state.evaluated >= self.settings.budget {
            return Some(Termination::BudgetReached {
                budget: self.settings.budget,
            });
        }
        (self.screened_streak >= ENCODED_SCREENED_STREAK).then_some(Termination::StrategyDone)
    }

    fn next(&mut self, state: &SearchState<'_>) -> Step {
        let b = self
            .settings
            .batch
            .min(self.settings.budget.saturating_sub(state.evaluated));
        match self.model_step(state, b) {
            Some((step, best)) => {
                self.last_acquisition = best;
                step
            }
            None => {
                // Too few feasible designs (or no usable model): keep exploring space-filling.
                self.last_acquisition = None;
                let mut rng = batch::fill_rng(&self.settings, state.iteration);
                Step::Propose(self.fill(state, &[], b, &mut rng))
            }
        }
    }

    fn last_acquisition(&self) -> Option<f64> {
        self.last_acquisition
    }
}

/// Fits (every `full_refit_every` iterations, or the first time) or extends the model of
/// `slot` on the feasible features `xf` with targets `y`. The fit's parallel starts run on the
/// current rayon pool (the executor runs a strategy on the evaluator's, so `--jobs` bounds
/// them too).
fn kept_model<'m>(
    models: &'m mut Vec<Option<KeptModel>>,
    slot: usize,
    xf: &[Vec<f64>],
    y: &[f64],
    settings: &SurrogateSettings,
    iteration: usize,
) -> Option<&'m GpFactor> {
    if models.len() <= slot {
        models.resize_with(slot + 1, || None);
    }
    let refit = models[slot].is_none() || iteration.is_multiple_of(settings.full_refit_every);
    if refit {
        let warm = models[slot]
            .as_ref()
            .map(|m| m.factor.hyperparameters().clone());
        let mut rng = batch::fit_rng(settings, iteration, slot);
        let gp = Gp::fit(xf, y, &settings.gp, &mut rng, warm.as_ref()).ok()?;
        let factor = GpFactor::new(
            settings.gp.kernel,
            gp.hyperparameters(),
            settings.gp.nugget,
            xf,
        )
        .ok()?;
        models[slot] = Some(KeptModel {
            factor,
            included: xf.len(),
        });
    } else if let Some(m) = models[slot].as_mut() {
        for x in &xf[m.included..] {
            if m.factor.push(x).is_err() {
                models[slot] = None;
                return None;
            }
        }
        m.included = xf.len();
    }
    models[slot].as_ref().map(|m| &m.factor)
}

/// EHVI batch of the encoded search: each slot maximises the expected hypervolume
/// improvement over the front extended by the earlier slots' predicted means.
fn ehvi_picks<D>(
    batch: &mut EncodedBatch<'_, D>,
    models: &mut Vec<Option<KeptModel>>,
) -> Option<(Step, Option<f64>)> {
    let EncodedBatch {
        encoding,
        state,
        settings,
        maximiser,
        iteration,
        b,
        fpoints,
        yf,
        xf,
        pool,
        memo,
    } = batch;
    let mut taken: Vec<Point> = Vec::new();
    let mut picks: Vec<Point> = Vec::new();
    let mut twins = Twins::new();
    let mut factors = Vec::with_capacity(2);
    let mut targets = Vec::with_capacity(2);
    let mut ys: Vec<Vec<f64>> = Vec::with_capacity(2);
    for j in 0..2 {
        let y: Vec<f64> = yf.iter().map(|v| v[j]).collect();
        let f = kept_model(models, j, xf, &y, settings, *iteration)?.clone();
        targets.push(f.targets(&y).ok()?);
        factors.push(f);
        ys.push(y);
    }
    let EhviFrame {
        r,
        front_idx,
        mut front,
        threshold,
    } = EhviFrame::new(state.reference, yf, settings)?;
    let mut incumbents: Vec<Point> = front_idx.iter().map(|&i| fpoints[i].clone()).collect();
    let mut first_value = None;
    // The last slots go to the front's ends (`EndOfFront`); at least one slot stays global.
    let end_slots = settings.end_slots.min(b.saturating_sub(1));
    for slot in 0..*b - end_slots {
        let excluded = |p: &[u16]| state.knows(p) || taken.iter().any(|t| t == p);
        let front_now = front.clone();
        let fr: Vec<&GpFactor> = factors.iter().collect();
        let mut score = |pts: &[Point]| -> Vec<f64> {
            memo.fill(&fr, pts);
            pts.iter()
                .map(|p| {
                    let entry = &memo.rows[p];
                    if twins.holds(&entry.key) {
                        return 0.0;
                    }
                    let pr = [
                        fr[0].predict(&targets[0], &entry.rows[0]),
                        fr[1].predict(&targets[1], &entry.rows[1]),
                    ];
                    ehvi_2d(&front_now, r, pr) * entry.success
                })
                .collect()
        };
        let Some((value, point)) =
            maximiser.maximise(*encoding, pool, &incumbents, &excluded, &mut score)
        else {
            break;
        };
        if slot == 0 {
            first_value = Some(value);
        }
        if value < threshold || value <= 0.0 {
            if slot == 0 {
                return Some((batch::no_promising(value, threshold), first_value));
            }
            break;
        }
        let entry = &memo.rows[&point];
        let means = [
            factors[0].predict(&targets[0], &entry.rows[0]).mean,
            factors[1].predict(&targets[1], &entry.rows[1]).mean,
        ];
        front.push(means);
        // Kriging believer: the later slots see the pick as if simulated at its predicted
        // means, so its variance (and that of designs the features cannot tell from it)
        // collapses and the batch spreads instead of repeating near-twins.
        let x = entry.features.clone();
        twins.add(&entry.key);
        taken.push(point.clone());
        incumbents.push(point.clone());
        picks.push(point);
        let conditioned = (0..2).all(|j| {
            factors[j].push(&x).is_ok() && {
                ys[j].push(means[j]);
                factors[j].targets(&ys[j]).map(|t| targets[j] = t).is_ok()
            }
        });
        if !conditioned {
            break;
        }
    }
    let end = EndOfFront {
        encoding: *encoding,
        points: fpoints,
        xf,
        yf,
        front_idx: &front_idx,
    };
    for j in 0..end_slots.min(2) {
        let excluded = |p: &[u16]| state.knows(p) || taken.iter().any(|t| t == p);
        let Some((value, point, key, means)) =
            end.pick(j, settings, *iteration, &front, r, &excluded, &twins, memo)
        else {
            continue;
        };
        if value < threshold || value <= 0.0 {
            continue;
        }
        front.push(means);
        twins.add(&key);
        taken.push(point.clone());
        picks.push(point);
    }
    Some((Step::Propose(picks), first_value))
}

/// ParEGO batch of the encoded search: one factor (hyperparameters fitted on the first
/// slot's scalarisation at a refit), one set of targets per slot, each slot under its own
/// seeded weights.
fn parego_picks<D>(
    batch: &mut EncodedBatch<'_, D>,
    models: &mut Vec<Option<KeptModel>>,
    k: usize,
) -> Option<(Step, Option<f64>)> {
    let EncodedBatch {
        encoding,
        state,
        settings,
        maximiser,
        iteration,
        b,
        fpoints,
        yf,
        xf,
        pool,
        memo,
    } = batch;
    let mut taken: Vec<Point> = Vec::new();
    let mut picks: Vec<Point> = Vec::new();
    let mut twins = Twins::new();
    let normalised = batch::normalise_objectives(yf, k);
    let mut overall: Option<(f64, f64)> = None;
    // `base` holds the simulated designs only; `ext` also the batch's earlier picks
    // (Kriging believer, see `ehvi_picks`); `pending` holds the picks' kernel rows under
    // `base`, computed once per pick.
    let mut base: Option<GpFactor> = None;
    let mut ext: Option<GpFactor> = None;
    let mut pending: Vec<KernelRow> = Vec::new();
    for slot in 0..*b {
        let ParegoSlot {
            mut t, threshold, ..
        } = ParegoSlot::new(settings, *iteration, slot, &normalised, k);
        if base.is_none() {
            let f = kept_model(models, 0, xf, &t, settings, *iteration)?.clone();
            ext = Some(f.clone());
            base = Some(f);
        }
        let (Some(fb), Some(f)) = (base.as_ref(), ext.as_ref()) else {
            return None;
        };
        // Incumbents: the three best simulated designs under this scalarisation.
        let mut order: Vec<usize> = (0..t.len()).collect();
        order.sort_by(|&a, &b| t[a].total_cmp(&t[b]).then(a.cmp(&b)));
        let incumbents: Vec<Point> = order.iter().take(3).map(|&i| fpoints[i].clone()).collect();
        // The earlier picks' fantasies under this slot's scalarisation: the simulated
        // designs' model predicts them.
        if !pending.is_empty() {
            let Ok(tb) = fb.targets(&t) else { continue };
            t.extend(pending.iter().map(|row| fb.predict(&tb, row).mean));
        }
        let Ok(targets) = f.targets(&t) else { continue };
        let best_t = t.iter().copied().fold(f64::INFINITY, f64::min);
        let excluded = |p: &[u16]| state.knows(p) || taken.iter().any(|q| q == p);
        let fr = [f];
        let mut score = |pts: &[Point]| -> Vec<f64> {
            memo.fill(&fr, pts);
            pts.iter()
                .map(|p| {
                    let entry = &memo.rows[p];
                    if twins.holds(&entry.key) {
                        return 0.0;
                    }
                    expected_improvement(best_t, f.predict(&targets, &entry.rows[0]))
                        * entry.success
                })
                .collect()
        };
        let Some((value, point)) =
            maximiser.maximise(*encoding, pool, &incumbents, &excluded, &mut score)
        else {
            break;
        };
        if overall.is_none_or(|(v, _)| value > v) {
            overall = Some((value, threshold));
        }
        if value >= threshold && value > 0.0 {
            let x = memo.rows[&point].features.clone();
            twins.add(&memo.rows[&point].key);
            taken.push(point.clone());
            picks.push(point);
            let conditioned = ext.as_mut().is_some_and(|e| e.push(&x).is_ok());
            if !conditioned {
                break;
            }
            if let Some(fb) = base.as_ref() {
                pending.push(fb.row(&x));
            }
        }
    }
    let best = overall.map(|o| o.0);
    if picks.is_empty() {
        let (best_acquisition, threshold) = overall?;
        return Some((batch::no_promising(best_acquisition, threshold), best));
    }
    Some((Step::Propose(picks), best))
}

/// Designs within two moves of the front's best design in one objective, scored by a GP
/// fitted on the simulated designs nearest to it (see [`SurrogateSettings::end_slots`]).
///
/// Why: one GP over the whole encoding fits the middle of the front, where most designs lie,
/// and predicts its two ends poorly (on studies/asymmetric.toml the surrogate's missing
/// hypervolume lay there: docs/search-benchmarks.md). A model of the end's own neighbourhood
/// has its own length-scales and noise there.
struct EndOfFront<'a, D> {
    encoding: &'a dyn Encoding<D>,
    /// The feasible designs' points, features and objectives.
    points: &'a [Point],
    xf: &'a [Vec<f64>],
    yf: &'a [Vec<f64>],
    /// Indices (into `yf`) of the simulated front.
    front_idx: &'a [usize],
}

impl<D> EndOfFront<'_, D> {
    /// The best point near the end of objective `j`: `(EHVI × success, point, feature key,
    /// predicted means)`, or `None` without a front, a local fit or an open candidate.
    #[allow(clippy::too_many_arguments)]
    fn pick(
        &self,
        j: usize,
        settings: &SurrogateSettings,
        iteration: usize,
        front: &[[f64; 2]],
        reference: [f64; 2],
        excluded: &dyn Fn(&[u16]) -> bool,
        twins: &Twins,
        memo: &PointMemo<'_, D>,
    ) -> Option<(f64, Point, Vec<u64>, [f64; 2])> {
        let &end = self
            .front_idx
            .iter()
            .min_by(|&&a, &&c| self.yf[a][j].total_cmp(&self.yf[c][j]).then(a.cmp(&c)))?;
        let at = &self.xf[end];
        let d2 = |x: &[f64]| x.iter().zip(at).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
        let mut near: Vec<usize> = (0..self.xf.len()).collect();
        near.sort_by(|&a, &c| d2(&self.xf[a]).total_cmp(&d2(&self.xf[c])).then(a.cmp(&c)));
        near.truncate(settings.end_neighbours);
        let x: Vec<Vec<f64>> = near.iter().map(|&i| self.xf[i].clone()).collect();
        let mut rng = SplitMix64::derive(
            settings.seed,
            0x656e_6400_0000 + (iteration as u64) * 64 + j as u64,
        );
        let mut gps = Vec::with_capacity(2);
        for o in 0..2 {
            let y: Vec<f64> = near.iter().map(|&i| self.yf[i][o]).collect();
            let gp = Gp::fit(&x, &y, &settings.gp, &mut rng, None).ok()?;
            gps.push(gp);
        }
        let mut candidates: Vec<Point> = Vec::new();
        let mut met: HashSet<Point> = HashSet::new();
        for one in self.encoding.neighbours(&self.points[end]) {
            let two = self.encoding.neighbours(&one);
            for p in std::iter::once(one).chain(two) {
                if !excluded(&p) && met.insert(p.clone()) {
                    candidates.push(p);
                }
            }
        }
        let (encoding, success) = (self.encoding, &memo.success);
        let scored: Vec<(f64, Vec<u64>, [f64; 2])> = candidates
            .par_iter()
            .map(|p| {
                let f = encoding.features(p);
                let key = Twins::key(&f);
                let pr = [gps[0].predict(&f), gps[1].predict(&f)];
                let value = if twins.holds(&key) {
                    0.0
                } else {
                    ehvi_2d(front, reference, pr) * success.probability(&f)
                };
                (value, key, [pr[0].mean, pr[1].mean])
            })
            .collect();
        // The first best in candidate order (deterministic).
        let best = (0..scored.len()).fold(None, |best: Option<usize>, i| match best {
            Some(b) if scored[b].0 >= scored[i].0 => Some(b),
            _ => Some(i),
        })?;
        let (value, key, means) = scored[best].clone();
        Some((value, candidates.swap_remove(best), key, means))
    }
}

/// Feature vectors (bit for bit) of the batch's picks: a point with the same features as an
/// earlier pick of its batch is a twin the model cannot tell apart from it; it scores 0, so it
/// is not picked beside it. (A twin of a simulated design stays open: the features may not see
/// everything that sets the outcome, and the model's noise term says so.)
struct Twins {
    keys: HashSet<Vec<u64>>,
}

impl Twins {
    fn new() -> Self {
        Self {
            keys: HashSet::new(),
        }
    }

    /// The key of a feature vector: its values bit for bit.
    fn key(features: &[f64]) -> Vec<u64> {
        features.iter().map(|v| v.to_bits()).collect()
    }

    fn add(&mut self, key: &[u64]) {
        self.keys.insert(key.to_vec());
    }

    /// Whether a point with this feature key ([`MemoEntry::key`]) is a twin of an earlier pick.
    fn holds(&self, key: &[u64]) -> bool {
        self.keys.contains(key)
    }
}

/// What one batch of the encoded search works from: the feasible designs so far, the seeded
/// pool of random valid points shared by the batch's slots, and the per-point memo.
struct EncodedBatch<'a, D> {
    encoding: &'a dyn Encoding<D>,
    state: &'a SearchState<'a>,
    settings: &'a SurrogateSettings,
    maximiser: &'a Maximiser,
    iteration: usize,
    /// Designs to pick in this batch.
    b: usize,
    /// The feasible designs' points, with their objectives and features.
    fpoints: Vec<Point>,
    yf: Vec<Vec<f64>>,
    xf: Vec<Vec<f64>>,
    pool: Vec<Point>,
    memo: PointMemo<'a, D>,
}

/// Features, kernel rows (one per factor) and success probability per scored point, shared by
/// the batch's slots so that a point the maximiser revisits is not recomputed; a row is
/// extended when its factor has grown (a pick conditioned in) since it was computed.
struct PointMemo<'a, D> {
    encoding: &'a dyn Encoding<D>,
    success: SuccessModel,
    rows: HashMap<Point, MemoEntry>,
}

/// What [`PointMemo`] keeps of one point.
struct MemoEntry {
    features: Vec<f64>,
    /// The features bit for bit (for [`Twins`]).
    key: Vec<u64>,
    rows: Vec<KernelRow>,
    success: f64,
}

impl<D> PointMemo<'_, D> {
    /// Computes (in parallel) the rows of the points of `pts` not memoised yet, and brings
    /// the memoised ones up to date with `factors`.
    fn fill(&mut self, factors: &[&GpFactor], pts: &[Point]) {
        let missing: Vec<&Point> = pts.iter().filter(|p| !self.rows.contains_key(*p)).collect();
        let (encoding, success) = (self.encoding, &self.success);
        let new: Vec<MemoEntry> = missing
            .par_iter()
            .map(|p| {
                let features = encoding.features(p);
                MemoEntry {
                    rows: factors.iter().map(|fa| fa.row(&features)).collect(),
                    success: success.probability(&features),
                    key: Twins::key(&features),
                    features,
                }
            })
            .collect();
        for (p, e) in missing.into_iter().zip(new) {
            self.rows.insert(p.clone(), e);
        }
        for p in pts {
            if let Some(e) = self.rows.get_mut(p) {
                for (row, fa) in e.rows.iter_mut().zip(factors) {
                    fa.extend_row(row, &e.features);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::collections::{BTreeMap, HashSet};

    use crate::evaluator::Evaluator;
    use crate::search::{Executor, Proposal, Strategy, SurrogateSettings};
    use crate::surrogate::Acquisition;
    use crate::testutil::TwinToy;

    /// Every batch of the encoded search on the twin toy: grid points per iteration.
    fn batches(acquisition: Acquisition, end_slots: usize) -> BTreeMap<usize, Vec<(u16, u16)>> {
        let toy = TwinToy::new(30);
        let ev = Evaluator::new(&toy, None, 2).unwrap();
        let strategy = Strategy::Surrogate(SurrogateSettings {
            budget: 60,
            initial: 12,
            batch: 6,
            seed: 3,
            acquisition,
            proposal: Proposal::Encoding,
            end_slots,
            ..SurrogateSettings::default()
        });
        let out = Executor::new(&ev, &strategy).unwrap().run(&[]).unwrap();
        let mut by_iteration: BTreeMap<usize, Vec<(u16, u16)>> = BTreeMap::new();
        for r in &out.records {
            if let Some(it) = r.iteration {
                let d = &r.record.design;
                by_iteration.entry(it).or_default().push((d.i, d.j));
            }
        }
        assert!(by_iteration.len() > 3, "{by_iteration:?}");
        by_iteration
    }

    /// A twin of an earlier pick of the same batch, which the model cannot tell from it, scores
    /// 0 and is never picked with it (the Kriging believer alone leaves it the fitted noise's
    /// share of variance: EHVI then picked one grid point three times in a batch).
    #[test]
    fn a_batch_never_holds_two_designs_the_model_cannot_tell_apart() {
        let runs = [
            (Acquisition::Ehvi, 0),
            (Acquisition::Ehvi, 2),
            (Acquisition::Parego, 0),
        ];
        for (acquisition, end_slots) in runs {
            for (it, points) in batches(acquisition, end_slots) {
                let distinct: HashSet<&(u16, u16)> = points.iter().collect();
                assert_eq!(
                    distinct.len(),
                    points.len(),
                    "{acquisition:?}, {end_slots} end slots, iteration {it}: {points:?}"
                );
            }
        }
    }

    /// An end pick is a design within two moves of the front's best design in its objective,
    /// not simulated yet, with a positive expected improvement; once it is taken, its twins
    /// (same features) are not picked again in the batch.
    #[test]
    fn an_end_pick_lies_within_two_moves_of_the_fronts_best_design_in_its_objective() {
        use super::*;
        use crate::pareto::{ReferencePoint, pareto_front};
        use crate::problem::Problem as _;

        let toy = TwinToy::new(30);
        let encoding: &dyn Encoding<crate::testutil::TwinDesign> = &toy;
        // 25 simulated designs on a coarse sub-grid.
        let points: Vec<Point> = (0..5u16)
            .flat_map(|a| (0..5u16).map(move |b| vec![a * 6 + 1, b * 6 + 2, 0]))
            .collect();
        let xf: Vec<Vec<f64>> = points.iter().map(|p| encoding.features(p)).collect();
        let yf: Vec<Vec<f64>> = points
            .iter()
            .map(|p| toy.evaluate(&encoding.decode(p)).objectives.unwrap())
            .collect();
        let front_idx = pareto_front(&yf);
        let front: Vec<[f64; 2]> = front_idx.iter().map(|&i| [yf[i][0], yf[i][1]]).collect();
        let reference = ReferencePoint::from_points(&yf, ReferencePoint::DEFAULT_MARGIN).unwrap();
        let r = [reference.values()[0], reference.values()[1]];
        let settings = SurrogateSettings {
            end_neighbours: 12,
            seed: 1,
            ..SurrogateSettings::default()
        };
        let memo = PointMemo {
            encoding,
            success: SuccessModel::new(
                xf.clone(),
                vec![true; points.len()],
                settings.success_length_scale,
            ),
            rows: HashMap::new(),
        };
        let seen: HashSet<Point> = points.iter().cloned().collect();
        let excluded = |p: &[u16]| seen.contains(p);
        let end = EndOfFront {
            encoding,
            points: &points,
            xf: &xf,
            yf: &yf,
            front_idx: &front_idx,
        };
        for j in [0usize, 1] {
            let &e = front_idx
                .iter()
                .min_by(|&&a, &&b| yf[a][j].total_cmp(&yf[b][j]))
                .unwrap();
            let best = &points[e];
            let mut two_moves: HashSet<Point> = HashSet::new();
            for one in encoding.neighbours(best) {
                two_moves.extend(encoding.neighbours(&one));
                two_moves.insert(one);
            }
            let (value, pick, key, _) = end
                .pick(j, &settings, 1, &front, r, &excluded, &Twins::new(), &memo)
                .unwrap();
            assert!(value > 0.0, "objective {j}: {value}");
            assert!(
                !seen.contains(&pick),
                "objective {j}: {pick:?} was simulated"
            );
            assert!(
                two_moves.contains(&pick),
                "objective {j}: {pick:?} from {best:?}"
            );
            let mut twins = Twins::new();
            twins.add(&key);
            if let Some((value, _, again, _)) =
                end.pick(j, &settings, 1, &front, r, &excluded, &twins, &memo)
            {
                assert!(
                    again != key || value == 0.0,
                    "objective {j}: a twin picked again"
                );
            }
        }
    }
}
