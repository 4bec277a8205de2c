//! The encoded-space search: for a problem with an [`Encoding`], the surrogate strategy draws
//! seeded random valid points and maximises the acquisition over the encoding's neighbourhoods
//! instead of scoring a finite candidate list. Same budget, thresholds and determinism as the
//! list search. With EHVI the last slots of a batch can go to the two ends of the front, each
//! scored by GPs fitted on the designs near that end (option [`SurrogateSettings::end_slots`],
//! off by default).

use std::collections::{HashMap, HashSet};

use rayon::prelude::*;

use super::Executor;
use crate::evaluator::Record;
use crate::pareto::{ReferencePoint, hypervolume, pareto_front};
use crate::problem::Problem;
use crate::rng::SplitMix64;
use crate::search::{
    IterationInfo, SearchError, SearchOutcome, SearchRecord, Step, SurrogateSettings, Termination,
    maximin, normalise_objectives,
};
use crate::surrogate::{
    Acquisition, Encoding, Gp, GpFactor, KernelRow, Maximiser, Point, SuccessModel,
    augmented_tchebycheff, ehvi_2d, expected_improvement, simplex_weights,
};

/// Random valid points drawn per iteration of the encoded search (the maximiser's pool,
/// shared by the batch's slots).
const ENCODED_POOL: usize = 384;
/// Random valid points drawn per initial design, for the maximin start of the encoded search.
const ENCODED_INITIAL_POOL: usize = 25;
/// Consecutive iterations whose every proposal was screened before the encoded search stops.
const ENCODED_SCREENED_STREAK: usize = 25;

/// What the encoded search has seen: every screened or evaluated point, in order.
struct EncodedState<D> {
    records: Vec<SearchRecord<D>>,
    points: Vec<Point>,
    features: Vec<Vec<f64>>,
    seen: HashMap<Point, usize>,
    /// Unscreened designs evaluated (the budget counts these).
    evaluated: usize,
}

/// A factorised GP kept across iterations: hyperparameters refitted every
/// `full_refit_every` iterations, the factor extended incrementally in between.
struct KeptModel {
    factor: GpFactor,
    /// Feasible designs (in record order) already in the factor.
    included: usize,
}

impl<'e, 'p, P: Problem> Executor<'e, 'p, P> {
    /// Screens and evaluates `batch` (points not seen before), recording each; returns the
    /// indices of the new records.
    fn evaluate_points(
        &mut self,
        encoding: &dyn Encoding<P::Design>,
        st: &mut EncodedState<P::Design>,
        batch: Vec<Point>,
        iteration: usize,
        stage: &str,
    ) -> Result<Vec<usize>, SearchError> {
        let mut fresh: Vec<Point> = Vec::with_capacity(batch.len());
        for p in batch {
            if !st.seen.contains_key(&p) && !fresh.contains(&p) {
                fresh.push(p);
            }
        }
        let designs: Vec<P::Design> = fresh.iter().map(|p| encoding.decode(p)).collect();
        let screened = self.evaluator.screen(&designs);
        let mut new = Vec::with_capacity(fresh.len());
        let mut push = |st: &mut EncodedState<P::Design>,
                        p: Point,
                        iteration: Option<usize>,
                        record: Record<P::Design>| {
            let candidate = st.records.len();
            st.features.push(encoding.features(&p));
            st.seen.insert(p.clone(), candidate);
            st.points.push(p);
            st.records.push(SearchRecord {
                candidate,
                iteration,
                record,
            });
            new.push(candidate);
        };
        let mut to_run: Vec<(Point, P::Design)> = Vec::new();
        for ((p, d), sc) in fresh.into_iter().zip(designs).zip(screened) {
            match sc {
                Some(record) => push(st, p, None, record),
                None => to_run.push((p, d)),
            }
        }
        if !to_run.is_empty() {
            let designs: Vec<P::Design> = to_run.iter().map(|(_, d)| d.clone()).collect();
            let done = self.evaluator.evaluate_stage(stage, &designs)?;
            st.evaluated += done.len();
            for ((p, _), record) in to_run.into_iter().zip(done) {
                push(st, p, Some(iteration), record);
            }
        }
        Ok(new)
    }

    /// Greedy maximin choice of `count` seeded random valid points away from everything seen.
    fn fill_encoded(
        encoding: &dyn Encoding<P::Design>,
        st: &EncodedState<P::Design>,
        extra: &[Point],
        count: usize,
        rng: &mut SplitMix64,
    ) -> Vec<Point> {
        let mut pool: Vec<Point> = Vec::new();
        let mut in_pool: HashSet<Point> = HashSet::new();
        for _ in 0..count.max(1) * ENCODED_INITIAL_POOL {
            if let Some(p) = encoding.sample(rng)
                && !st.seen.contains_key(&p)
                && !extra.contains(&p)
                && in_pool.insert(p.clone())
            {
                pool.push(p);
            }
        }
        let mut features: Vec<Vec<f64>> = st.features.clone();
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

    /// Fits (every `full_refit_every` iterations, or the first time) or extends the model of
    /// `slot` on the feasible features `xf` with targets `y`. The fit's parallel starts run on
    /// `threads` (the evaluator's pool, so `--jobs` bounds them too).
    #[allow(clippy::too_many_arguments)]
    fn kept_model<'m>(
        models: &'m mut Vec<Option<KeptModel>>,
        slot: usize,
        xf: &[Vec<f64>],
        y: &[f64],
        settings: &SurrogateSettings,
        iteration: usize,
        threads: &rayon::ThreadPool,
    ) -> Option<&'m GpFactor> {
        if models.len() <= slot {
            models.resize_with(slot + 1, || None);
        }
        let refit = models[slot].is_none() || iteration.is_multiple_of(settings.full_refit_every);
        if refit {
            let warm = models[slot]
                .as_ref()
                .map(|m| m.factor.hyperparameters().clone());
            let mut rng = SplitMix64::derive(
                settings.seed,
                0x6770_0000 + (iteration as u64) * 64 + slot as u64,
            );
            let gp = threads
                .install(|| Gp::fit(xf, y, &settings.gp, &mut rng, warm.as_ref()))
                .ok()?;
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

    /// The surrogate search over the problem's encoding (see [`crate::surrogate::encoding`]):
    /// the same budget, batches, acquisitions and stopping rule as over a candidate list, but
    /// each pick is the maximiser's best point of the encoding, and screening is applied to
    /// the picks only (a screened pick costs no budget and teaches the success model).
    pub(super) fn run_encoded(
        mut self,
        encoding: &dyn Encoding<P::Design>,
        settings: &SurrogateSettings,
        k: usize,
    ) -> Result<SearchOutcome<P::Design>, SearchError> {
        settings.validate().map_err(SearchError::Settings)?;
        let mut st = EncodedState {
            records: Vec::new(),
            points: Vec::new(),
            features: Vec::new(),
            seen: HashMap::new(),
            evaluated: 0,
        };
        let maximiser = Maximiser::default();
        let count = settings.initial.min(settings.budget);
        let mut initial: Vec<Point> = Vec::new();
        for p in encoding.seeds() {
            if initial.len() < count && encoding.is_valid(&p) && !initial.contains(&p) {
                initial.push(p);
            }
        }
        let mut rng = SplitMix64::derive(settings.seed, 0x656e_6369);
        let fill = Self::fill_encoded(encoding, &st, &initial, count - initial.len(), &mut rng);
        initial.extend(fill);
        let mut iteration = 0usize;
        let mut last_acquisition: Option<f64> = None;
        let mut models: Vec<Option<KeptModel>> = Vec::new();
        let mut screened_streak = 0usize;
        let mut batch = initial;
        let mut stage = "initial".to_owned();
        let termination = loop {
            if batch.is_empty() {
                break Termination::StrategyDone;
            }
            let before = st.evaluated;
            let new = self.evaluate_points(encoding, &mut st, batch, iteration, &stage)?;
            screened_streak = if st.evaluated == before {
                screened_streak + 1
            } else {
                0
            };
            let info = IterationInfo {
                iteration,
                batch: new,
                evaluated: st.evaluated,
                feasible: st
                    .records
                    .iter()
                    .filter(|r| r.record.outcome.is_feasible())
                    .count(),
                best_acquisition: last_acquisition,
            };
            for o in &mut self.observers {
                o.observe_iteration(&info);
            }
            if st.evaluated >= settings.budget {
                break Termination::BudgetReached {
                    budget: settings.budget,
                };
            }
            if screened_streak >= ENCODED_SCREENED_STREAK {
                break Termination::StrategyDone;
            }
            iteration += 1;
            stage = format!("iteration {iteration}");
            let b = settings.batch.min(settings.budget - st.evaluated);
            let step = self.encoded_step(
                encoding,
                &st,
                &mut models,
                settings,
                &maximiser,
                iteration,
                b,
                k,
            );
            match step {
                Some((Step::Evaluate(_), picks, best)) => {
                    last_acquisition = best;
                    batch = picks;
                }
                Some((Step::Stop(t), _, best)) => {
                    last_acquisition = best;
                    let _ = last_acquisition;
                    break t;
                }
                None => {
                    last_acquisition = None;
                    let mut rng = SplitMix64::derive(settings.seed, 0x6669_6c6c + iteration as u64);
                    batch = Self::fill_encoded(encoding, &st, &[], b, &mut rng);
                }
            }
        };
        let n = st.records.len();
        Ok(self.finish(st.records, n, termination, iteration))
    }

    /// One batch of the encoded search: `Some((step, picks, best acquisition))`, or `None`
    /// when there is no usable model yet (fewer than two feasible designs, a failed fit).
    #[allow(clippy::too_many_arguments)]
    fn encoded_step(
        &self,
        encoding: &dyn Encoding<P::Design>,
        st: &EncodedState<P::Design>,
        models: &mut Vec<Option<KeptModel>>,
        settings: &SurrogateSettings,
        maximiser: &Maximiser,
        iteration: usize,
        b: usize,
        k: usize,
    ) -> Option<(Step, Vec<Point>, Option<f64>)> {
        let mut fidx = Vec::new();
        let mut yf: Vec<Vec<f64>> = Vec::new();
        for (i, r) in st.records.iter().enumerate() {
            if r.record.outcome.is_feasible()
                && let Some(obj) = &r.record.outcome.objectives
            {
                fidx.push(i);
                yf.push(obj.clone());
            }
        }
        if fidx.len() < 2 {
            return None;
        }
        let xf: Vec<Vec<f64>> = fidx.iter().map(|&i| st.features[i].clone()).collect();
        let success = SuccessModel::new(
            st.features.clone(),
            st.records
                .iter()
                .map(|r| r.record.outcome.is_feasible())
                .collect(),
            settings.success_length_scale,
        );
        let mut prng = SplitMix64::derive(settings.seed, 0x706f_6f6c + iteration as u64);
        let pool: Vec<Point> = (0..ENCODED_POOL)
            .filter_map(|_| encoding.sample(&mut prng))
            .collect();
        let mut batch = EncodedBatch {
            encoding,
            st,
            settings,
            maximiser,
            iteration,
            b,
            fidx,
            yf,
            xf,
            pool,
            memo: PointMemo {
                encoding,
                success,
                threads: self.evaluator.pool(),
                rows: HashMap::new(),
            },
        };
        if settings.acquisition == Acquisition::Ehvi && k == 2 {
            self.ehvi_picks(&mut batch, models)
        } else {
            Self::parego_picks(&mut batch, models, k)
        }
    }

    /// EHVI batch of the encoded search: each slot maximises the expected hypervolume
    /// improvement over the front extended by the earlier slots' predicted means.
    fn ehvi_picks(
        &self,
        batch: &mut EncodedBatch<'_, P::Design>,
        models: &mut Vec<Option<KeptModel>>,
    ) -> Option<(Step, Vec<Point>, Option<f64>)> {
        let EncodedBatch {
            encoding,
            st,
            settings,
            maximiser,
            iteration,
            b,
            fidx,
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
            let f =
                Self::kept_model(models, j, xf, &y, settings, *iteration, memo.threads)?.clone();
            targets.push(f.targets(&y).ok()?);
            factors.push(f);
            ys.push(y);
        }
        let reference = match &self.reference {
            Some(r) => r.clone(),
            None => ReferencePoint::from_points(yf, ReferencePoint::DEFAULT_MARGIN).ok()?,
        };
        let r = [reference.values()[0], reference.values()[1]];
        let front_idx = pareto_front(yf);
        let mut front: Vec<[f64; 2]> = front_idx.iter().map(|&i| [yf[i][0], yf[i][1]]).collect();
        let hv_now = hypervolume(
            &front.iter().map(|p| p.to_vec()).collect::<Vec<_>>(),
            &reference,
        )
        .unwrap_or(0.0);
        let threshold = settings.min_acquisition_rel * hv_now.max(f64::MIN_POSITIVE);
        let mut incumbents: Vec<Point> = front_idx
            .iter()
            .map(|&i| st.points[fidx[i]].clone())
            .collect();
        let mut first_value = None;
        // The last slots go to the front's ends (`EndOfFront`); at least one slot stays global.
        let end_slots = settings.end_slots.min(b.saturating_sub(1));
        for slot in 0..*b - end_slots {
            let excluded = |p: &[u16]| st.seen.contains_key(p) || taken.iter().any(|t| t == p);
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
                    return Some((
                        Step::Stop(Termination::NoPromisingCandidate {
                            best_acquisition: value,
                            threshold,
                        }),
                        Vec::new(),
                        first_value,
                    ));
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
            points: &st.points,
            fidx,
            xf,
            yf,
            front_idx: &front_idx,
        };
        for j in 0..end_slots.min(2) {
            let excluded = |p: &[u16]| st.seen.contains_key(p) || taken.iter().any(|t| t == p);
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
        Some((Step::Evaluate(Vec::new()), picks, first_value))
    }

    /// ParEGO batch of the encoded search: one factor (hyperparameters fitted on the first
    /// slot's scalarisation at a refit), one set of targets per slot, each slot under its own
    /// seeded weights.
    fn parego_picks(
        batch: &mut EncodedBatch<'_, P::Design>,
        models: &mut Vec<Option<KeptModel>>,
        k: usize,
    ) -> Option<(Step, Vec<Point>, Option<f64>)> {
        let EncodedBatch {
            encoding,
            st,
            settings,
            maximiser,
            iteration,
            b,
            fidx,
            yf,
            xf,
            pool,
            memo,
        } = batch;
        let mut taken: Vec<Point> = Vec::new();
        let mut picks: Vec<Point> = Vec::new();
        let mut twins = Twins::new();
        let normalised = normalise_objectives(yf, k);
        let mut overall: Option<(f64, f64)> = None;
        // `base` holds the simulated designs only; `ext` also the batch's earlier picks
        // (Kriging believer, see `ehvi_picks`); `pending` holds the picks' kernel rows under
        // `base`, computed once per pick.
        let mut base: Option<GpFactor> = None;
        let mut ext: Option<GpFactor> = None;
        let mut pending: Vec<KernelRow> = Vec::new();
        for slot in 0..*b {
            let mut rng = SplitMix64::derive(
                settings.seed,
                0x7061_0000 + (*iteration as u64) * 1024 + slot as u64,
            );
            let weights = simplex_weights(k, &mut rng);
            let mut t: Vec<f64> = normalised
                .iter()
                .map(|v| augmented_tchebycheff(v, &weights, 0.05))
                .collect();
            if base.is_none() {
                let f = Self::kept_model(models, 0, xf, &t, settings, *iteration, memo.threads)?
                    .clone();
                ext = Some(f.clone());
                base = Some(f);
            }
            let (Some(fb), Some(f)) = (base.as_ref(), ext.as_ref()) else {
                return None;
            };
            let best_real = t.iter().copied().fold(f64::INFINITY, f64::min);
            let range = t.iter().copied().fold(f64::NEG_INFINITY, f64::max) - best_real;
            let threshold = settings.min_acquisition_rel * if range > 0.0 { range } else { 1.0 };
            // Incumbents: the three best simulated designs under this scalarisation.
            let mut order: Vec<usize> = (0..t.len()).collect();
            order.sort_by(|&a, &b| t[a].total_cmp(&t[b]).then(a.cmp(&b)));
            let incumbents: Vec<Point> = order
                .iter()
                .take(3)
                .map(|&i| st.points[fidx[i]].clone())
                .collect();
            // The earlier picks' fantasies under this slot's scalarisation: the simulated
            // designs' model predicts them.
            if !pending.is_empty() {
                let Ok(tb) = fb.targets(&t) else { continue };
                t.extend(pending.iter().map(|row| fb.predict(&tb, row).mean));
            }
            let Ok(targets) = f.targets(&t) else { continue };
            let best_t = t.iter().copied().fold(f64::INFINITY, f64::min);
            let excluded = |p: &[u16]| st.seen.contains_key(p) || taken.iter().any(|q| q == p);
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
            return Some((
                Step::Stop(Termination::NoPromisingCandidate {
                    best_acquisition,
                    threshold,
                }),
                Vec::new(),
                best,
            ));
        }
        Some((Step::Evaluate(Vec::new()), picks, best))
    }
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
    points: &'a [Point],
    /// Record indices of the feasible designs, their features and objectives.
    fidx: &'a [usize],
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
            let gp = memo
                .threads
                .install(|| Gp::fit(&x, &y, &settings.gp, &mut rng, None))
                .ok()?;
            gps.push(gp);
        }
        let mut candidates: Vec<Point> = Vec::new();
        let mut met: HashSet<Point> = HashSet::new();
        for one in self.encoding.neighbours(&self.points[self.fidx[end]]) {
            let two = self.encoding.neighbours(&one);
            for p in std::iter::once(one).chain(two) {
                if !excluded(&p) && met.insert(p.clone()) {
                    candidates.push(p);
                }
            }
        }
        let (encoding, success) = (self.encoding, &memo.success);
        let scored: Vec<(f64, Vec<u64>, [f64; 2])> = memo.threads.install(|| {
            candidates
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
                .collect()
        });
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
    st: &'a EncodedState<D>,
    settings: &'a SurrogateSettings,
    maximiser: &'a Maximiser,
    iteration: usize,
    /// Designs to pick in this batch.
    b: usize,
    /// Record indices of the feasible designs, with their objectives and features.
    fidx: Vec<usize>,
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
    threads: &'a rayon::ThreadPool,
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
        let new: Vec<MemoEntry> = self.threads.install(|| {
            missing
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
                .collect()
        });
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
    use crate::search::{Executor, Strategy, SurrogateSettings};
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
        let fidx: Vec<usize> = (0..points.len()).collect();
        let front_idx = pareto_front(&yf);
        let front: Vec<[f64; 2]> = front_idx.iter().map(|&i| [yf[i][0], yf[i][1]]).collect();
        let reference = ReferencePoint::from_points(&yf, ReferencePoint::DEFAULT_MARGIN).unwrap();
        let r = [reference.values()[0], reference.values()[1]];
        let settings = SurrogateSettings {
            end_neighbours: 12,
            seed: 1,
            ..SurrogateSettings::default()
        };
        let threads = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let memo = PointMemo {
            encoding,
            success: SuccessModel::new(
                xf.clone(),
                vec![true; points.len()],
                settings.success_length_scale,
            ),
            threads: &threads,
            rows: HashMap::new(),
        };
        let seen: HashSet<Point> = points.iter().cloned().collect();
        let excluded = |p: &[u16]| seen.contains(p);
        let end = EndOfFront {
            encoding,
            points: &points,
            fidx: &fidx,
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
