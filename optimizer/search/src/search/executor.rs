//! The executor that owns the search loop: screens every candidate, asks the strategy for
//! batches, evaluates them through the [`Evaluator`], tells the observers, and ranks the result.
//! Problems with an [`Encoding`](crate::surrogate::Encoding) are searched in their encoded space
//! instead of over a list ([`encoded`]).

mod encoded;

use super::strategies::{ExhaustiveStrategy, SurrogateStrategy};
use super::{
    HypervolumeSummary, IterationInfo, SearchCounts, SearchError, SearchObserver, SearchOutcome,
    SearchRecord, SearchState, SearchStrategy, Step, Strategy, Termination,
};
use crate::evaluator::{Evaluator, Source};
use crate::pareto::{ReferencePoint, hypervolume, rank_outcomes};
use crate::problem::{Outcome, Problem};

/// Runs a strategy over a candidate list through an evaluator.
pub struct Executor<'e, 'p, P: Problem> {
    evaluator: &'e Evaluator<'p, P>,
    strategy: Box<dyn SearchStrategy + 'e>,
    observers: Vec<Box<dyn SearchObserver + 'e>>,
    reference: Option<ReferencePoint>,
    /// The declared strategy, when built from one (the encoded search needs its settings).
    declared: Option<Strategy>,
}

impl<'e, 'p, P: Problem> Executor<'e, 'p, P> {
    /// An executor for a declared strategy (validated here).
    pub fn new(evaluator: &'e Evaluator<'p, P>, strategy: &Strategy) -> Result<Self, SearchError> {
        let declared = strategy.clone();
        let strategy: Box<dyn SearchStrategy + 'e> = match strategy {
            Strategy::Exhaustive => Box::new(ExhaustiveStrategy),
            Strategy::Surrogate(s) => Box::new(SurrogateStrategy::new(s.clone())?),
        };
        let mut ex = Self::with_strategy(evaluator, strategy);
        ex.declared = Some(declared);
        Ok(ex)
    }

    /// An executor for a custom strategy.
    pub fn with_strategy(
        evaluator: &'e Evaluator<'p, P>,
        strategy: Box<dyn SearchStrategy + 'e>,
    ) -> Self {
        Self {
            evaluator,
            strategy,
            observers: Vec::new(),
            reference: None,
            declared: None,
        }
    }

    /// Uses a declared hypervolume reference point (else one is derived; see
    /// [`HypervolumeSummary::declared`]).
    pub fn with_reference(mut self, reference: ReferencePoint) -> Self {
        self.reference = Some(reference);
        self
    }

    /// Adds an observer.
    pub fn add_observer(mut self, observer: Box<dyn SearchObserver + 'e>) -> Self {
        self.observers.push(observer);
        self
    }

    /// Runs the search over `candidates`.
    pub fn run(
        mut self,
        candidates: &[P::Design],
    ) -> Result<SearchOutcome<P::Design>, SearchError> {
        let problem = self.evaluator.problem();
        let k = problem.objective_names().len();
        if let Some(r) = &self.reference
            && r.len() != k
        {
            return Err(SearchError::Settings(vec![format!(
                "reference point has {} values, the problem has {k} objectives",
                r.len()
            )]));
        }
        if let Some(encoding) = problem.encoding() {
            match &self.declared {
                Some(Strategy::Surrogate(settings)) => {
                    let settings = settings.clone();
                    return self.run_encoded(encoding, &settings, k);
                }
                Some(Strategy::Exhaustive) if !encoding.enumerable() => {
                    return Err(SearchError::Settings(vec![format!(
                        "the design space holds about {:.2e} designs and cannot be enumerated: exhaustive search is not possible, use the surrogate strategy",
                        encoding.size()
                    )]));
                }
                _ => {}
            }
        }
        let n = candidates.len();
        let features: Vec<Vec<f64>> = candidates.iter().map(|d| problem.features(d)).collect();
        if let Some(first) = features.first() {
            for (i, f) in features.iter().enumerate() {
                if f.len() != first.len() {
                    return Err(SearchError::Features {
                        candidate: i,
                        message: format!("{} features, candidate 0 has {}", f.len(), first.len()),
                    });
                }
                if f.iter().any(|v| !v.is_finite()) {
                    return Err(SearchError::Features {
                        candidate: i,
                        message: "non-finite feature".to_owned(),
                    });
                }
            }
        }

        let mut records: Vec<Option<SearchRecord<P::Design>>> = vec![None; n];
        let mut outcomes: Vec<Option<Outcome>> = vec![None; n];
        let mut screened = vec![false; n];
        for (i, r) in self.evaluator.screen(candidates).into_iter().enumerate() {
            if let Some(record) = r {
                screened[i] = true;
                outcomes[i] = Some(record.outcome.clone());
                records[i] = Some(SearchRecord {
                    candidate: i,
                    iteration: None,
                    record,
                });
            }
        }

        let mut iteration = 0usize;
        let mut evaluated = 0usize;
        let termination = if n == 0 {
            Termination::NoCandidates
        } else if screened.iter().all(|s| *s) {
            Termination::AllScreened
        } else {
            let state = SearchState {
                features: &features,
                outcomes: &outcomes,
                screened: &screened,
                evaluated,
                iteration,
                objective_count: k,
                reference: self.reference.as_ref(),
            };
            let mut batch = self.strategy.initial(&state);
            let mut stage = "initial".to_owned();
            loop {
                batch.sort_unstable();
                batch.dedup();
                batch.retain(|&i| i < n && outcomes[i].is_none());
                if batch.is_empty() {
                    break if outcomes.iter().all(Option::is_some) {
                        Termination::Exhausted
                    } else {
                        Termination::StrategyDone
                    };
                }
                let designs: Vec<P::Design> =
                    batch.iter().map(|&i| candidates[i].clone()).collect();
                let done = self.evaluator.evaluate_stage(&stage, &designs)?;
                for (&i, record) in batch.iter().zip(done) {
                    outcomes[i] = Some(record.outcome.clone());
                    records[i] = Some(SearchRecord {
                        candidate: i,
                        iteration: Some(iteration),
                        record,
                    });
                }
                evaluated += batch.len();
                let info = IterationInfo {
                    iteration,
                    batch: std::mem::take(&mut batch),
                    evaluated,
                    feasible: outcomes
                        .iter()
                        .flatten()
                        .filter(|o| o.is_feasible())
                        .count(),
                    best_acquisition: self.strategy.last_acquisition(),
                };
                for o in &mut self.observers {
                    o.observe_iteration(&info);
                }
                if outcomes.iter().all(Option::is_some) {
                    break Termination::Exhausted;
                }
                let state = SearchState {
                    features: &features,
                    outcomes: &outcomes,
                    screened: &screened,
                    evaluated,
                    iteration: iteration + 1,
                    objective_count: k,
                    reference: self.reference.as_ref(),
                };
                if let Some(t) = self.strategy.stop(&state) {
                    break t;
                }
                // The strategy's GP fits run their parallel starts on the evaluator's pool, so
                // `--jobs` bounds them as it bounds the simulations.
                let strategy = &mut self.strategy;
                let step = self.evaluator.pool().install(|| strategy.next(&state));
                match step {
                    Step::Evaluate(next) => batch = next,
                    Step::Stop(t) => break t,
                }
                iteration += 1;
                stage = format!("iteration {iteration}");
            }
        };

        let records: Vec<SearchRecord<P::Design>> = records.into_iter().flatten().collect();
        Ok(self.finish(records, n, termination, iteration))
    }

    /// Ranks the records (the front holds feasible simulated designs only), counts them and
    /// computes the hypervolume.
    fn finish(
        &mut self,
        records: Vec<SearchRecord<P::Design>>,
        n: usize,
        termination: Termination,
        iteration: usize,
    ) -> SearchOutcome<P::Design> {
        let refs: Vec<&Outcome> = records.iter().map(|r| &r.record.outcome).collect();
        let ranking = rank_outcomes(&refs);
        let front = ranking.front().to_vec();
        let mut counts = SearchCounts {
            candidates: n,
            ..SearchCounts::default()
        };
        for r in &records {
            match r.record.source {
                Source::Screened => counts.screened_by_constraints += 1,
                Source::Simulated => counts.simulated += 1,
                Source::Cache => counts.from_cache += 1,
            }
            if r.record.source != Source::Screened {
                if r.record.outcome.is_failed() {
                    counts.failed += 1;
                } else if !r.record.outcome.is_feasible() {
                    counts.infeasible += 1;
                }
            }
        }
        counts.screened_by_surrogate = n.saturating_sub(records.len());

        let hypervolume = if front.is_empty() {
            None
        } else {
            let feasible: Vec<Vec<f64>> = records
                .iter()
                .filter(|r| r.record.outcome.is_feasible())
                .filter_map(|r| r.record.outcome.objectives.clone())
                .collect();
            let (reference, declared) = match &self.reference {
                Some(r) => (Some(r.clone()), true),
                None => (
                    ReferencePoint::from_points(&feasible, ReferencePoint::DEFAULT_MARGIN).ok(),
                    false,
                ),
            };
            reference.and_then(|reference_point| {
                let points: Vec<Vec<f64>> = front
                    .iter()
                    .filter_map(|&i| records[i].record.outcome.objectives.clone())
                    .collect();
                hypervolume(&points, &reference_point)
                    .ok()
                    .map(|value| HypervolumeSummary {
                        value,
                        reference_point,
                        declared,
                    })
            })
        };
        for o in &mut self.observers {
            o.observe_termination(&termination, &counts);
        }
        SearchOutcome {
            records,
            front,
            counts,
            hypervolume,
            termination,
            iterations: iteration,
            warnings: self.evaluator.warnings(),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};

    use super::super::tests::surrogate;
    use super::super::*;
    use crate::cache::Cache;
    use crate::cache::tests::temp_dir;
    use crate::evaluator::Evaluator;
    use crate::pareto::ReferencePoint;
    use crate::surrogate::Acquisition;
    use crate::testutil::{Toy, ToyDesign, grid};

    #[test]
    fn surrogate_identical_for_any_jobs() {
        let toy = Toy::new(30);
        let designs = grid(30);
        let strategy = surrogate(Acquisition::Ehvi, 50);
        let run = |jobs| {
            let ev = Evaluator::new(&toy, None, jobs).unwrap();
            Executor::new(&ev, &strategy)
                .unwrap()
                .run(&designs)
                .unwrap()
        };
        let a = run(1);
        let b = run(2);
        assert_eq!(a, b);
        assert!(
            matches!(a.termination, Termination::BudgetReached { budget: 50 }),
            "{:?}",
            a.termination
        );
        assert_eq!(a.counts.simulated, 50);
    }

    #[test]
    fn interrupted_search_resumes_from_cache_with_identical_result() {
        let dir = temp_dir("search-int");
        let designs = grid(30);
        let strategy = surrogate(Acquisition::Ehvi, 60);
        let reference = {
            let toy = Toy::new(30);
            let ev = Evaluator::new(&toy, None, 2).unwrap();
            Executor::new(&ev, &strategy)
                .unwrap()
                .run(&designs)
                .unwrap()
        };

        let flag = Arc::new(AtomicBool::new(false));
        let toy = Toy::new(30).interrupt_after(33, flag.clone());
        let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2)
            .unwrap()
            .with_interrupt(flag.clone());
        let err = Executor::new(&ev, &strategy)
            .unwrap()
            .run(&designs)
            .unwrap_err();
        assert!(matches!(err, SearchError::Interrupted(_)), "{err}");
        let before = ev.counts().simulated as usize;

        flag.store(false, Ordering::SeqCst);
        let toy = Toy::new(30);
        let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2).unwrap();
        let resumed = Executor::new(&ev, &strategy)
            .unwrap()
            .run(&designs)
            .unwrap();
        assert_eq!(resumed.counts.from_cache, before);
        assert_eq!(resumed.counts.simulated + before, 60);
        // Same designs, same outcomes, same front as the uninterrupted run.
        let strip = |o: &SearchOutcome<ToyDesign>| {
            o.records
                .iter()
                .map(|r| (r.candidate, r.iteration, r.record.outcome.clone()))
                .collect::<Vec<_>>()
        };
        assert_eq!(strip(&resumed), strip(&reference));
        assert_eq!(resumed.front, reference.front);
        assert_eq!(resumed.hypervolume, reference.hypervolume);
    }

    #[test]
    fn cache_hit_on_rerun() {
        let dir = temp_dir("search-cache");
        let designs = grid(20);
        let toy = Toy::new(20);
        let first = {
            let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2).unwrap();
            Executor::new(&ev, &Strategy::Exhaustive)
                .unwrap()
                .run(&designs)
                .unwrap()
        };
        let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2).unwrap();
        let second = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&designs)
            .unwrap();
        assert_eq!(second.counts.simulated, 0);
        assert_eq!(second.counts.from_cache, first.counts.simulated);
        assert_eq!(second.front, first.front);
    }

    #[test]
    fn observers_and_edge_cases() {
        #[derive(Default)]
        struct Log(Vec<usize>, Option<Termination>);
        struct Obs<'a>(&'a std::cell::RefCell<Log>);
        impl SearchObserver for Obs<'_> {
            fn observe_iteration(&mut self, info: &IterationInfo) {
                self.0.borrow_mut().0.push(info.batch.len());
            }
            fn observe_termination(&mut self, t: &Termination, _c: &SearchCounts) {
                self.0.borrow_mut().1 = Some(t.clone());
            }
        }
        let log = std::cell::RefCell::new(Log::default());
        let toy = Toy::new(20);
        let ev = Evaluator::new(&toy, None, 1).unwrap();
        let out = Executor::new(&ev, &surrogate(Acquisition::Ehvi, 32))
            .unwrap()
            .add_observer(Box::new(Obs(&log)))
            .run(&grid(20))
            .unwrap();
        let l = log.borrow();
        assert_eq!(l.0.iter().sum::<usize>(), 32);
        assert_eq!(l.0[0], 20);
        assert_eq!(l.1.as_ref(), Some(&out.termination));
        drop(l);

        let ev = Evaluator::new(&toy, None, 1).unwrap();
        let empty = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&[])
            .unwrap();
        assert_eq!(empty.termination, Termination::NoCandidates);
        assert!(empty.hypervolume.is_none());
        // Only screened designs (the far corner).
        let corner = vec![ToyDesign {
            i: 19,
            j: 19,
            hostile: 0,
        }];
        let screened = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&corner)
            .unwrap();
        assert_eq!(screened.termination, Termination::AllScreened);
        assert!(screened.front.is_empty());
        // Invalid settings are listed.
        let bad = Strategy::Surrogate(SurrogateSettings {
            budget: 0,
            batch: 0,
            ..SurrogateSettings::default()
        });
        match Executor::new(&ev, &bad) {
            Err(SearchError::Settings(p)) => assert_eq!(p.len(), 2),
            _ => panic!("expected settings error"),
        }
        // A reference point of the wrong size.
        let r = ReferencePoint::new(vec![1.0]).unwrap();
        assert!(
            Executor::new(&ev, &Strategy::Exhaustive)
                .unwrap()
                .with_reference(r)
                .run(&corner)
                .is_err()
        );
    }

    #[test]
    fn a_strategy_runs_on_the_evaluators_pool_so_jobs_bound_its_threads() {
        /// Evaluates one candidate per step and notes the threads its `next` could use.
        struct Counting(Arc<std::sync::Mutex<Vec<usize>>>);
        impl SearchStrategy for Counting {
            fn name(&self) -> &str {
                "counting"
            }
            fn initial(&mut self, state: &SearchState<'_>) -> Vec<usize> {
                state.open().into_iter().take(1).collect()
            }
            fn next(&mut self, state: &SearchState<'_>) -> Step {
                self.0.lock().unwrap().push(rayon::current_num_threads());
                match state.open().first() {
                    Some(&i) if state.evaluated < 3 => Step::Evaluate(vec![i]),
                    _ => Step::Stop(Termination::StrategyDone),
                }
            }
        }
        let toy = Toy::new(10);
        let designs = grid(10);
        // Three threads: neither this machine's core count nor rayon's global pool (2 in CI).
        let ev = Evaluator::new(&toy, None, 3).unwrap();
        let seen = Arc::new(std::sync::Mutex::new(Vec::new()));
        Executor::with_strategy(&ev, Box::new(Counting(seen.clone())))
            .run(&designs)
            .unwrap();
        let seen = seen.lock().unwrap();
        assert!(!seen.is_empty());
        assert!(seen.iter().all(|&n| n == 3), "{seen:?}");
    }
}
