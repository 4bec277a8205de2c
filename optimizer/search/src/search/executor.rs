//! The executor that owns the search loop: screens the listed candidates, asks the strategy
//! for batches (candidates of the list, or points of the problem's encoding that it decodes,
//! screens and appends), evaluates them through the [`Evaluator`], tells the observers, and
//! ranks the result. There is one loop for every strategy.

use std::collections::HashMap;

use super::strategies::{EncodedSurrogateStrategy, ExhaustiveStrategy, SurrogateStrategy};
use super::{
    HypervolumeSummary, IterationInfo, Proposal, SearchCounts, SearchError, SearchObserver,
    SearchOutcome, SearchRecord, SearchState, SearchStrategy, SettingProblem, Step, Strategy,
    Termination,
};
use crate::evaluator::{Evaluator, Interrupted, Source};
use crate::pareto::{ReferencePoint, hypervolume, rank_outcomes};
use crate::problem::{Outcome, Problem};
use crate::surrogate::{Encoding, Point};

/// Runs a strategy over a candidate list through an evaluator.
pub struct Executor<'e, 'p, P: Problem> {
    evaluator: &'e Evaluator<'p, P>,
    strategy: Box<dyn SearchStrategy + 'e>,
    observers: Vec<Box<dyn SearchObserver + 'e>>,
    reference: Option<ReferencePoint>,
}

/// Every candidate of a search so far: the listed ones (first), then the proposed ones in the
/// order they were recorded.
struct Candidates<D> {
    listed: usize,
    features: Vec<Vec<f64>>,
    outcomes: Vec<Option<Outcome>>,
    screened: Vec<bool>,
    points: Vec<Option<Point>>,
    proposed: HashMap<Point, usize>,
    records: Vec<Option<SearchRecord<D>>>,
    /// Unscreened candidates evaluated.
    evaluated: usize,
}

impl<D: Clone> Candidates<D> {
    /// The view a strategy gets.
    fn state<'a>(
        &'a self,
        iteration: usize,
        objective_count: usize,
        reference: Option<&'a ReferencePoint>,
    ) -> SearchState<'a> {
        SearchState {
            features: &self.features,
            outcomes: &self.outcomes,
            screened: &self.screened,
            points: &self.points,
            listed: self.listed,
            proposed: &self.proposed,
            evaluated: self.evaluated,
            iteration,
            objective_count,
            reference,
        }
    }

    /// Whether every listed candidate has an outcome (never without a list).
    fn list_exhausted(&self) -> bool {
        self.listed > 0 && self.outcomes[..self.listed].iter().all(Option::is_some)
    }

    /// How a search ends whose strategy gave an empty batch.
    fn ran_out(&self) -> Termination {
        if self.list_exhausted() {
            Termination::Exhausted
        } else {
            Termination::StrategyDone
        }
    }

    fn record(&mut self, i: usize, iteration: Option<usize>, record: crate::evaluator::Record<D>) {
        self.outcomes[i] = Some(record.outcome.clone());
        self.records[i] = Some(SearchRecord {
            candidate: i,
            iteration,
            record,
        });
    }

    /// Appends a proposed point with its features and record.
    fn push_proposed(
        &mut self,
        point: Point,
        features: Vec<f64>,
        iteration: Option<usize>,
        record: crate::evaluator::Record<D>,
    ) -> usize {
        let i = self.features.len();
        self.features.push(features);
        self.screened.push(iteration.is_none());
        self.outcomes.push(None);
        self.records.push(None);
        self.proposed.insert(point.clone(), i);
        self.points.push(Some(point));
        self.record(i, iteration, record);
        i
    }
}

impl<'e, 'p, P: Problem> Executor<'e, 'p, P> {
    /// An executor for a declared strategy (validated here). The exhaustive strategy is
    /// refused for a problem whose encoding cannot be enumerated; the surrogate's
    /// [`Proposal::Encoding`] needs a problem with an encoding.
    pub fn new(evaluator: &'e Evaluator<'p, P>, strategy: &Strategy) -> Result<Self, SearchError>
    where
        P::Design: 'e,
    {
        let encoding = evaluator.problem().encoding();
        let strategy: Box<dyn SearchStrategy + 'e> = match strategy {
            Strategy::Exhaustive => {
                if let Some(encoding) = encoding
                    && !encoding.enumerable()
                {
                    return Err(SearchError::Settings(vec![SettingProblem::new(
                        "strategy",
                        format!(
                            "the design space holds about {:.2e} designs and cannot be enumerated: exhaustive search is not possible, use the surrogate strategy",
                            encoding.size()
                        ),
                    )]));
                }
                Box::new(ExhaustiveStrategy)
            }
            Strategy::Surrogate(s) => match s.proposal {
                Proposal::List => Box::new(SurrogateStrategy::new(s.clone())?),
                Proposal::Encoding => {
                    let encoding = encoding.ok_or_else(|| {
                        SearchError::Settings(vec![SettingProblem::new(
                            "proposal",
                            "proposal \"encoding\" needs a problem with an encoding",
                        )])
                    })?;
                    Box::new(EncodedSurrogateStrategy::new(s.clone(), encoding)?)
                }
            },
        };
        Ok(Self::with_strategy(evaluator, strategy))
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

    /// Runs the search over `candidates`; an interruption is the error
    /// [`SearchError::Interrupted`] (everything completed is cached). See
    /// [`search`](Self::search) to keep the partial results instead.
    pub fn run(self, candidates: &[P::Design]) -> Result<SearchOutcome<P::Design>, SearchError> {
        let outcome = self.search(candidates)?;
        match outcome.termination {
            Termination::Interrupted {
                completed,
                requested,
            } => Err(SearchError::Interrupted(Interrupted {
                completed,
                requested,
            })),
            _ => Ok(outcome),
        }
    }

    /// Runs the search over `candidates` (ignored by a strategy that does not
    /// [use them](SearchStrategy::uses_candidates)); an interruption ends it with
    /// [`Termination::Interrupted`] and the designs screened or evaluated before the
    /// interrupted batch.
    pub fn search(
        mut self,
        candidates: &[P::Design],
    ) -> Result<SearchOutcome<P::Design>, SearchError> {
        let problem = self.evaluator.problem();
        let k = problem.objective_names().len();
        if let Some(r) = &self.reference
            && r.len() != k
        {
            return Err(SearchError::Settings(vec![SettingProblem::new(
                "reference_point",
                format!(
                    "reference point has {} values, the problem has {k} objectives",
                    r.len()
                ),
            )]));
        }
        let uses_list = self.strategy.uses_candidates();
        let listed: &[P::Design] = if uses_list { candidates } else { &[] };
        let mut all = self.screen_listed(listed)?;
        let n = listed.len();
        let (termination, iteration) = if uses_list && n == 0 {
            (Termination::NoCandidates, 0)
        } else if uses_list && all.screened.iter().all(|s| *s) {
            (Termination::AllScreened, 0)
        } else {
            self.drive(&mut all, listed, k)?
        };
        let total = all.features.len();
        let records: Vec<SearchRecord<P::Design>> = all.records.into_iter().flatten().collect();
        Ok(self.finish(records, total, termination, iteration))
    }

    /// The listed candidates' features (checked) and screening.
    fn screen_listed(&self, listed: &[P::Design]) -> Result<Candidates<P::Design>, SearchError> {
        let problem = self.evaluator.problem();
        let n = listed.len();
        let features: Vec<Vec<f64>> = listed.iter().map(|d| problem.features(d)).collect();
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
        let mut all = Candidates {
            listed: n,
            features,
            outcomes: vec![None; n],
            screened: vec![false; n],
            points: vec![None; n],
            proposed: HashMap::new(),
            records: vec![None; n],
            evaluated: 0,
        };
        for (i, r) in self.evaluator.screen(listed).into_iter().enumerate() {
            if let Some(record) = r {
                all.screened[i] = true;
                all.record(i, None, record);
            }
        }
        Ok(all)
    }

    /// The loop: batches from the strategy until it stops, the list runs out or the
    /// evaluation is interrupted. Returns why it ended and the iterations after the initial
    /// batch.
    fn drive(
        &mut self,
        all: &mut Candidates<P::Design>,
        listed: &[P::Design],
        k: usize,
    ) -> Result<(Termination, usize), SearchError> {
        let mut iteration = 0usize;
        let mut step = self
            .strategy
            .initial(&all.state(iteration, k, self.reference.as_ref()));
        let mut stage = "initial".to_owned();
        let termination = loop {
            let done = match step {
                Step::Stop(t) => break t,
                Step::Evaluate(batch) => {
                    self.evaluate_listed(all, listed, batch, iteration, &stage)
                }
                Step::Propose(points) => self.evaluate_points(all, points, iteration, &stage)?,
            };
            let batch = match done {
                Ok(Some(batch)) => batch,
                Ok(None) => break all.ran_out(),
                Err(Interrupted {
                    completed,
                    requested,
                }) => {
                    break Termination::Interrupted {
                        completed,
                        requested,
                    };
                }
            };
            let info = IterationInfo {
                iteration,
                batch,
                evaluated: all.evaluated,
                feasible: all
                    .outcomes
                    .iter()
                    .flatten()
                    .filter(|o| o.is_feasible())
                    .count(),
                best_acquisition: self.strategy.last_acquisition(),
            };
            for o in &mut self.observers {
                o.observe_iteration(&info);
            }
            if all.list_exhausted() {
                break Termination::Exhausted;
            }
            let state = all.state(iteration + 1, k, self.reference.as_ref());
            if let Some(t) = self.strategy.stop(&state) {
                break t;
            }
            // The strategy's GP fits run their parallel starts on the evaluator's pool, so
            // `--jobs` bounds them as it bounds the simulations.
            let strategy = &mut self.strategy;
            step = self.evaluator.pool().install(|| strategy.next(&state));
            if let Step::Stop(t) = step {
                break t;
            }
            iteration += 1;
            stage = format!("iteration {iteration}");
        };
        Ok((termination, iteration))
    }

    /// Evaluates the open listed candidates of `batch` (already screened); `Ok(None)` if none
    /// is open. Returns the batch's candidates, ascending.
    fn evaluate_listed(
        &self,
        all: &mut Candidates<P::Design>,
        listed: &[P::Design],
        mut batch: Vec<usize>,
        iteration: usize,
        stage: &str,
    ) -> Result<Option<Vec<usize>>, Interrupted> {
        batch.sort_unstable();
        batch.dedup();
        batch.retain(|&i| i < all.listed && all.outcomes[i].is_none());
        if batch.is_empty() {
            return Ok(None);
        }
        let designs: Vec<P::Design> = batch.iter().map(|&i| listed[i].clone()).collect();
        let done = self.evaluator.evaluate_stage(stage, &designs)?;
        for (&i, record) in batch.iter().zip(done) {
            all.record(i, Some(iteration), record);
        }
        all.evaluated += batch.len();
        Ok(Some(batch))
    }

    /// Decodes, screens and evaluates the points of `points` not recorded yet, appending each
    /// (screened ones first, then the evaluated ones, each in proposal order); `Ok(None)` if
    /// `points` is empty. Returns the new candidates.
    fn evaluate_points(
        &self,
        all: &mut Candidates<P::Design>,
        points: Vec<Point>,
        iteration: usize,
        stage: &str,
    ) -> Result<Result<Option<Vec<usize>>, Interrupted>, SearchError> {
        if points.is_empty() {
            return Ok(Ok(None));
        }
        let encoding: &dyn Encoding<P::Design> =
            self.evaluator.problem().encoding().ok_or_else(|| {
                SearchError::Settings(vec![SettingProblem::new(
                    "proposal",
                    format!(
                        "strategy `{}` proposes points of an encoding, and the problem has none",
                        self.strategy.name()
                    ),
                )])
            })?;
        let mut fresh: Vec<Point> = Vec::with_capacity(points.len());
        for p in points {
            if !all.proposed.contains_key(&p) && !fresh.contains(&p) {
                fresh.push(p);
            }
        }
        let designs: Vec<P::Design> = fresh.iter().map(|p| encoding.decode(p)).collect();
        let screened = self.evaluator.screen(&designs);
        let mut new = Vec::with_capacity(fresh.len());
        let mut to_run: Vec<(Point, P::Design)> = Vec::new();
        for ((p, d), sc) in fresh.into_iter().zip(designs).zip(screened) {
            match sc {
                Some(record) => {
                    let f = encoding.features(&p);
                    new.push(all.push_proposed(p, f, None, record));
                }
                None => to_run.push((p, d)),
            }
        }
        if !to_run.is_empty() {
            let designs: Vec<P::Design> = to_run.iter().map(|(_, d)| d.clone()).collect();
            let done = match self.evaluator.evaluate_stage(stage, &designs) {
                Ok(done) => done,
                Err(i) => return Ok(Err(i)),
            };
            all.evaluated += done.len();
            for ((p, _), record) in to_run.into_iter().zip(done) {
                let f = encoding.features(&p);
                new.push(all.push_proposed(p, f, Some(iteration), record));
            }
        }
        Ok(Ok(Some(new)))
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

    /// Sets the evaluator's interrupt flag once iteration `after` is observed.
    struct InterruptAfter(usize, Arc<AtomicBool>);
    impl SearchObserver for InterruptAfter {
        fn observe_iteration(&mut self, info: &IterationInfo) {
            if info.iteration == self.0 {
                self.1.store(true, Ordering::SeqCst);
            }
        }
    }

    /// An interrupted search ends with `Termination::Interrupted` and keeps what it had: the
    /// records of the batches before the interrupted one, as the uninterrupted run has them.
    fn interrupted_search_keeps_partial_results<P: crate::problem::Problem>(
        problem: &P,
        strategy: &Strategy,
        candidates: &[P::Design],
    ) {
        let ev = Evaluator::new(problem, None, 2).unwrap();
        let full = Executor::new(&ev, strategy)
            .unwrap()
            .search(candidates)
            .unwrap();
        let flag = Arc::new(AtomicBool::new(false));
        let ev = Evaluator::new(problem, None, 2)
            .unwrap()
            .with_interrupt(flag.clone());
        let partial = Executor::new(&ev, strategy)
            .unwrap()
            .add_observer(Box::new(InterruptAfter(2, flag)))
            .search(candidates)
            .unwrap();
        assert!(
            matches!(partial.termination, Termination::Interrupted { .. }),
            "{:?}",
            partial.termination
        );
        let evaluated = partial.counts.simulated + partial.counts.from_cache;
        assert!(
            evaluated > 0 && evaluated < full.counts.simulated,
            "{evaluated}"
        );
        let kept: Vec<_> = full
            .records
            .iter()
            .filter(|r| r.iteration.is_some_and(|i| i <= 2))
            .collect();
        let got: Vec<_> = partial
            .records
            .iter()
            .filter(|r| r.iteration.is_some())
            .collect();
        assert_eq!(got, kept);
        assert!(partial.front_records().all(|r| r.record.is_simulated()));
    }

    #[test]
    fn an_interrupted_search_keeps_its_partial_results_with_either_proposal() {
        let toy = Toy::new(30);
        interrupted_search_keeps_partial_results(
            &toy,
            &surrogate(Acquisition::Ehvi, 60),
            &grid(30),
        );
        let twins = crate::testutil::TwinToy::new(30);
        let encoded = Strategy::Surrogate(SurrogateSettings {
            budget: 60,
            initial: 12,
            batch: 6,
            seed: 3,
            proposal: Proposal::Encoding,
            ..SurrogateSettings::default()
        });
        interrupted_search_keeps_partial_results(&twins, &encoded, &[]);
    }

    #[test]
    fn the_encoding_proposal_needs_a_problem_with_an_encoding() {
        let toy = Toy::new(10);
        let ev = Evaluator::new(&toy, None, 1).unwrap();
        let strategy = Strategy::Surrogate(SurrogateSettings {
            proposal: Proposal::Encoding,
            ..SurrogateSettings::default()
        });
        assert!(matches!(
            Executor::new(&ev, &strategy),
            Err(SearchError::Settings(_))
        ));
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
            Err(SearchError::Settings(p)) => {
                let keys: Vec<&str> = p.iter().map(|p| p.key.as_str()).collect();
                assert_eq!(keys, ["budget", "batch"]);
            }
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
            fn initial(&mut self, state: &SearchState<'_>) -> Step {
                Step::Evaluate(state.open().into_iter().take(1).collect())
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
