//! The search strategies: exhaustive (everything in one batch) and the surrogate (space-filling
//! start, then batches chosen by an acquisition on GPs fitted to the simulated designs) with
//! its two proposals, over the candidate list ([`SurrogateStrategy`], here) and over the
//! problem's encoding ([`EncodedSurrogateStrategy`], in `strategies/encoded.rs`); and the greedy
//! maximin sampler both surrogate proposals start from.

mod encoded;

pub use encoded::EncodedSurrogateStrategy;

use super::batch::{self, EhviFrame, ParegoSlot};
use super::{SearchError, SearchState, SearchStrategy, Step, SurrogateSettings, Termination};
use crate::rng::SplitMix64;
use crate::surrogate::{
    Acquisition, Gp, Hyperparameters, Prediction, SuccessModel, ehvi_2d, expected_improvement,
};

/// Evaluates everything in one batch.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExhaustiveStrategy;

impl SearchStrategy for ExhaustiveStrategy {
    fn name(&self) -> &str {
        "exhaustive"
    }
    fn initial(&mut self, state: &SearchState<'_>) -> Step {
        Step::Evaluate(state.open())
    }
    fn next(&mut self, state: &SearchState<'_>) -> Step {
        let open = state.open();
        if open.is_empty() {
            Step::Stop(Termination::Exhausted)
        } else {
            Step::Evaluate(open)
        }
    }
}

/// The GP-guided strategy (see the module docs).
#[derive(Debug)]
pub struct SurrogateStrategy {
    settings: SurrogateSettings,
    warm: Vec<Option<Hyperparameters>>,
    last_acquisition: Option<f64>,
}

impl SurrogateStrategy {
    /// A strategy with validated settings.
    pub fn new(settings: SurrogateSettings) -> Result<Self, SearchError> {
        settings.validate().map_err(SearchError::Settings)?;
        Ok(Self {
            settings,
            warm: Vec::new(),
            last_acquisition: None,
        })
    }

    fn fit(&mut self, slot: usize, x: &[Vec<f64>], y: &[f64], iteration: usize) -> Option<Gp> {
        if self.warm.len() <= slot {
            self.warm.resize(slot + 1, None);
        }
        let full =
            self.warm[slot].is_none() || iteration.is_multiple_of(self.settings.full_refit_every);
        let mut gp_settings = self.settings.gp.clone();
        if !full {
            gp_settings.restarts = 0;
        }
        let mut rng = batch::fit_rng(&self.settings, iteration, slot);
        let gp = Gp::fit(x, y, &gp_settings, &mut rng, self.warm[slot].as_ref()).ok()?;
        self.warm[slot] = Some(gp.hyperparameters().clone());
        Some(gp)
    }

    fn ehvi_batch(
        &mut self,
        state: &SearchState<'_>,
        open: &[usize],
        xf: &[Vec<f64>],
        yf: &[Vec<f64>],
        success: &SuccessModel,
        b: usize,
    ) -> Option<Step> {
        let mut gps = Vec::with_capacity(2);
        for j in 0..2 {
            let y: Vec<f64> = yf.iter().map(|v| v[j]).collect();
            gps.push(self.fit(j, xf, &y, state.iteration)?);
        }
        let EhviFrame {
            r,
            mut front,
            threshold,
            ..
        } = EhviFrame::new(state.reference, yf, &self.settings)?;
        let preds: Vec<[Prediction; 2]> = open
            .iter()
            .map(|&i| {
                [
                    gps[0].predict(&state.features[i]),
                    gps[1].predict(&state.features[i]),
                ]
            })
            .collect();
        let p_ok: Vec<f64> = open
            .iter()
            .map(|&i| success.probability(&state.features[i]))
            .collect();
        let mut picked: Vec<usize> = Vec::with_capacity(b);
        let mut taken = vec![false; open.len()];
        for slot in 0..b {
            let mut best: Option<(f64, usize)> = None;
            for (pos, p) in preds.iter().enumerate() {
                if taken[pos] {
                    continue;
                }
                let a = ehvi_2d(&front, r, *p) * p_ok[pos];
                if best.is_none_or(|(v, _)| a > v) {
                    best = Some((a, pos));
                }
            }
            let (value, pos) = best?;
            if slot == 0 {
                self.last_acquisition = Some(value);
            }
            if value < threshold || value <= 0.0 {
                if slot == 0 {
                    return Some(batch::no_promising(value, threshold));
                }
                break;
            }
            taken[pos] = true;
            picked.push(open[pos]);
            // Kriging believer: the pick's predicted mean joins the front.
            front.push([preds[pos][0].mean, preds[pos][1].mean]);
        }
        Some(Step::Evaluate(picked))
    }

    fn parego_batch(
        &mut self,
        state: &SearchState<'_>,
        open: &[usize],
        xf: &[Vec<f64>],
        yf: &[Vec<f64>],
        success: &SuccessModel,
        b: usize,
    ) -> Option<Step> {
        let k = state.objective_count;
        let normalised = batch::normalise_objectives(yf, k);
        let p_ok: Vec<f64> = open
            .iter()
            .map(|&i| success.probability(&state.features[i]))
            .collect();
        let mut picked = Vec::with_capacity(b);
        let mut taken = vec![false; open.len()];
        let mut overall: Option<(f64, f64)> = None;
        for slot in 0..b {
            let ParegoSlot {
                t,
                best: best_t,
                threshold,
            } = ParegoSlot::new(&self.settings, state.iteration, slot, &normalised, k);
            let Some(gp) = self.fit(0, xf, &t, state.iteration) else {
                continue;
            };
            let mut best: Option<(f64, usize)> = None;
            for (pos, &i) in open.iter().enumerate() {
                if taken[pos] {
                    continue;
                }
                let a = expected_improvement(best_t, gp.predict(&state.features[i])) * p_ok[pos];
                if best.is_none_or(|(v, _)| a > v) {
                    best = Some((a, pos));
                }
            }
            let Some((value, pos)) = best else { break };
            if overall.is_none_or(|(v, _)| value > v) {
                overall = Some((value, threshold));
            }
            if value >= threshold && value > 0.0 {
                taken[pos] = true;
                picked.push(open[pos]);
            }
        }
        self.last_acquisition = overall.map(|o| o.0);
        if picked.is_empty() {
            let (best_acquisition, threshold) = overall?;
            return Some(batch::no_promising(best_acquisition, threshold));
        }
        Some(Step::Evaluate(picked))
    }
}

/// Greedy maximin selection of `count` candidates from `open`, away from `chosen` (ties to the
/// lower index). With nothing chosen yet, starts from a seeded random open candidate.
pub fn maximin(
    features: &[Vec<f64>],
    open: &[usize],
    chosen: &[usize],
    count: usize,
    rng: &mut SplitMix64,
) -> Vec<usize> {
    let dist2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
    let mut min_d: Vec<f64> = open
        .iter()
        .map(|&i| {
            chosen
                .iter()
                .map(|&c| dist2(&features[i], &features[c]))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mut taken = vec![false; open.len()];
    let mut out = Vec::with_capacity(count.min(open.len()));
    while out.len() < count.min(open.len()) {
        let pos = if chosen.is_empty() && out.is_empty() {
            rng.below(open.len())
        } else {
            let mut best: Option<(f64, usize)> = None;
            for (pos, d) in min_d.iter().enumerate() {
                if !taken[pos] && best.is_none_or(|(v, _)| *d > v) {
                    best = Some((*d, pos));
                }
            }
            match best {
                Some((_, pos)) => pos,
                None => break,
            }
        };
        taken[pos] = true;
        out.push(open[pos]);
        let f = &features[open[pos]];
        for (p, d) in min_d.iter_mut().enumerate() {
            *d = d.min(dist2(&features[open[p]], f));
        }
    }
    out
}

impl SearchStrategy for SurrogateStrategy {
    fn name(&self) -> &str {
        "surrogate"
    }

    fn initial(&mut self, state: &SearchState<'_>) -> Step {
        let count = self.settings.initial.min(self.settings.budget);
        let mut rng = SplitMix64::derive(self.settings.seed, 0x696e_6974);
        Step::Evaluate(maximin(
            state.features,
            &state.open(),
            &state.done(),
            count,
            &mut rng,
        ))
    }

    fn stop(&mut self, state: &SearchState<'_>) -> Option<Termination> {
        (state.evaluated >= self.settings.budget).then_some(Termination::BudgetReached {
            budget: self.settings.budget,
        })
    }

    fn next(&mut self, state: &SearchState<'_>) -> Step {
        let open = state.open();
        let b = self
            .settings
            .batch
            .min(self.settings.budget.saturating_sub(state.evaluated))
            .min(open.len());
        if b == 0 {
            return Step::Stop(Termination::Exhausted);
        }
        let done = state.done();
        let mut xf = Vec::new();
        let mut yf = Vec::new();
        let mut xs = Vec::with_capacity(done.len());
        let mut ok = Vec::with_capacity(done.len());
        for &i in &done {
            let Some(o) = &state.outcomes[i] else {
                continue;
            };
            let feasible = o.is_feasible();
            xs.push(state.features[i].clone());
            ok.push(feasible);
            if feasible && let Some(obj) = &o.objectives {
                xf.push(state.features[i].clone());
                yf.push(obj.clone());
            }
        }
        let success = SuccessModel::new(xs, ok, self.settings.success_length_scale);
        let model_step = if xf.len() >= 2 {
            let use_ehvi =
                self.settings.acquisition == Acquisition::Ehvi && state.objective_count == 2;
            if use_ehvi {
                self.ehvi_batch(state, &open, &xf, &yf, &success, b)
            } else {
                self.parego_batch(state, &open, &xf, &yf, &success, b)
            }
        } else {
            None
        };
        model_step.unwrap_or_else(|| {
            // Too few feasible designs (or no usable model): keep exploring space-filling.
            self.last_acquisition = None;
            let mut rng = batch::fill_rng(&self.settings, state.iteration);
            Step::Evaluate(maximin(state.features, &open, &done, b, &mut rng))
        })
    }

    fn last_acquisition(&self) -> Option<f64> {
        self.last_acquisition
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::surrogate;
    use super::super::*;
    use crate::evaluator::Evaluator;
    use crate::pareto::hypervolume;
    use crate::surrogate::Acquisition;
    use crate::testutil::{Toy, ToyDesign, grid};

    fn truth_front(toy: &Toy, designs: &[ToyDesign]) -> Vec<usize> {
        // Independent brute force: feasible designs not dominated by any feasible design.
        let ev = Evaluator::new(toy, None, 2).unwrap();
        let recs = ev.evaluate(designs).unwrap();
        let feasible: Vec<usize> = (0..designs.len())
            .filter(|&i| recs[i].outcome.is_feasible())
            .collect();
        feasible
            .iter()
            .copied()
            .filter(|&i| {
                let oi = recs[i].outcome.objectives.as_ref().unwrap();
                !feasible.iter().any(|&j| {
                    crate::pareto::dominates(recs[j].outcome.objectives.as_ref().unwrap(), oi)
                })
            })
            .collect()
    }

    fn front_points<D>(o: &SearchOutcome<D>) -> Vec<Vec<f64>> {
        o.front_records()
            .map(|r| r.record.outcome.objectives.clone().unwrap())
            .collect()
    }

    #[test]
    fn exhaustive_finds_the_true_front() {
        let toy = Toy::new(25);
        let designs = grid(25);
        let ev = Evaluator::new(&toy, None, 2).unwrap();
        let out = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&designs)
            .unwrap();
        assert_eq!(out.termination, Termination::Exhausted);
        let front: Vec<usize> = out.front_records().map(|r| r.candidate).collect();
        assert_eq!(front, truth_front(&toy, &designs));
        let c = out.counts;
        assert_eq!(c.candidates, 625);
        assert_eq!(c.simulated + c.screened_by_constraints, 625);
        assert_eq!(c.screened_by_surrogate, 0);
        assert!(
            c.failed > 0 && c.infeasible > 0 && c.screened_by_constraints > 0,
            "{c:?}"
        );
        assert!(out.front_records().all(|r| r.record.is_simulated()));
        assert!(out.hypervolume.as_ref().unwrap().value > 0.0);
        assert!(!out.hypervolume.as_ref().unwrap().declared);
        // Records are in candidate order.
        assert!(
            out.records
                .windows(2)
                .all(|w| w[0].candidate < w[1].candidate)
        );
    }

    fn run_ratio(
        acquisition: Acquisition,
        n: u32,
        budget: usize,
    ) -> (f64, SearchOutcome<ToyDesign>) {
        let toy = Toy::new(n);
        let designs = grid(n);
        let ev = Evaluator::new(&toy, None, 2).unwrap();
        let full = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&designs)
            .unwrap();
        let reference = full.hypervolume.as_ref().unwrap().reference_point.clone();
        let hv_full = full.hypervolume.unwrap().value;
        let ev = Evaluator::new(&toy, None, 2).unwrap();
        let out = Executor::new(&ev, &surrogate(acquisition, budget))
            .unwrap()
            .with_reference(reference.clone())
            .run(&designs)
            .unwrap();
        let hv = hypervolume(&front_points(&out), &reference).unwrap();
        (hv / hv_full, out)
    }

    #[test]
    fn surrogate_ehvi_reaches_99_percent_of_exhaustive_hypervolume() {
        let (ratio, out) = run_ratio(Acquisition::Ehvi, 60, 150);
        let evaluated = out.counts.simulated + out.counts.from_cache;
        eprintln!(
            "EHVI: ratio {ratio:.5} with {evaluated} of 3600 evaluations, {:?}, {:?}",
            out.termination, out.counts
        );
        assert!(ratio >= 0.99, "ratio {ratio}");
        assert!(evaluated <= 150);
        assert!(out.counts.screened_by_surrogate > 3000);
        assert!(out.front_records().all(|r| r.record.is_simulated()));
    }

    #[test]
    fn surrogate_parego_reaches_99_percent_of_exhaustive_hypervolume() {
        let (ratio, out) = run_ratio(Acquisition::Parego, 60, 150);
        let evaluated = out.counts.simulated + out.counts.from_cache;
        eprintln!(
            "ParEGO: ratio {ratio:.5} with {evaluated} of 3600 evaluations, {:?}, {:?}",
            out.termination, out.counts
        );
        assert!(ratio >= 0.99, "ratio {ratio}");
    }

    /// Budget sweep on the 3600-point toy (measurement, not a check):
    /// `cargo test --release -p search budget_sweep -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn budget_sweep() {
        for acquisition in [Acquisition::Ehvi, Acquisition::Parego] {
            for budget in [40, 60, 80, 100, 150] {
                let (ratio, out) = run_ratio(acquisition, 60, budget);
                eprintln!(
                    "{acquisition:?} budget {budget}: hypervolume ratio {ratio:.5}, failed {}, infeasible {}, {:?}",
                    out.counts.failed, out.counts.infeasible, out.termination
                );
            }
        }
    }

    #[test]
    fn stops_when_no_candidate_is_promising() {
        let toy = Toy::new(30);
        let designs = grid(30);
        for acquisition in [Acquisition::Ehvi, Acquisition::Parego] {
            let strategy = Strategy::Surrogate(SurrogateSettings {
                budget: 900,
                initial: 20,
                batch: 5,
                seed: 2,
                acquisition,
                min_acquisition_rel: 1e-2,
                ..SurrogateSettings::default()
            });
            let ev = Evaluator::new(&toy, None, 2).unwrap();
            let out = Executor::new(&ev, &strategy)
                .unwrap()
                .run(&designs)
                .unwrap();
            match out.termination {
                Termination::NoPromisingCandidate {
                    best_acquisition,
                    threshold,
                } => assert!(best_acquisition < threshold),
                other => panic!("{acquisition:?}: {other:?}"),
            }
            assert!(out.counts.screened_by_surrogate > 0);
            assert_eq!(
                out.counts.simulated
                    + out.counts.screened_by_constraints
                    + out.counts.screened_by_surrogate,
                900
            );
        }
    }
}
