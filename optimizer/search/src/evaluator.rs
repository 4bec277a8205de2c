//! The evaluator: the only way designs are run.
//!
//! [`Evaluator::evaluate`] takes a batch of designs and returns one [`Record`] per design, in
//! input order:
//!
//! 1. identical designs (same cache key) are evaluated once;
//! 2. the cache is consulted; a corrupt entry is reported (see [`Evaluator::warnings`]) and
//!    recomputed; a hit is a design simulated before under the same key, so it is not screened
//!    again (the static screen can cost as much as a simulation);
//! 3. each remaining design is screened ([`Problem::screen`], in parallel on the pool; a design
//!    that already passed [`Evaluator::screen`] is not screened again, and a rejection found by
//!    an earlier run is read from the cache); a screened design gets the screen's outcome with
//!    its objectives removed (screening never produces results);
//! 4. the rest are simulated in parallel on a local rayon pool of `jobs` threads, each result
//!    written to the cache as soon as it is ready, so an interrupted run loses at most the work
//!    in flight.
//!
//! Outcomes are sanitised ([`Outcome::sanitise`]): a non-finite objective or a panic inside the
//! problem becomes a recorded failure, never a crash. Since every simulation is deterministic
//! and runs on one thread, the records are bit-identical whatever `jobs` is.
//!
//! **Interruption** is cooperative: when the shared flag (set by a SIGINT handler in the binary)
//! is raised, no new simulation starts, the ones in flight finish and are cached, and the call
//! returns [`Interrupted`]. Re-running the same batch then completes from the cache.
//!
//! (The file is over 800 lines because a quarter of it is its unit tests, which exercise the
//! four steps above together.)

use std::collections::{HashMap, HashSet};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::cache::{Cache, CacheKey, Lookup, canonical_json};
use crate::problem::{FailureKind, Outcome, Problem};
use crate::progress::{Progress, SilentProgress};

/// Where a record's outcome came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// Simulated in this run.
    Simulated,
    /// Read from the persistent cache (simulated in an earlier run).
    Cache,
    /// Rejected by [`Problem::screen`] without simulation.
    Screened,
}

/// One evaluated design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record<D> {
    /// The design.
    pub design: D,
    /// Its cache key.
    pub key: CacheKey,
    /// What the evaluation produced.
    pub outcome: Outcome,
    /// Where the outcome came from.
    pub source: Source,
}

impl<D> Record<D> {
    /// Whether the outcome is a real result (simulated now or earlier), not a screening verdict.
    pub fn is_simulated(&self) -> bool {
        matches!(self.source, Source::Simulated | Source::Cache)
    }
}

/// Running totals over the evaluator's lifetime (distinct designs per call).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EvalCounts {
    /// Designs simulated.
    pub simulated: u64,
    /// Designs whose outcome came from the cache.
    pub from_cache: u64,
    /// Designs rejected by screening.
    pub screened: u64,
    /// Designs (any source) that completed but violate a constraint, screened ones included.
    pub infeasible: u64,
    /// Designs whose evaluation failed (`failure` set).
    pub failed: u64,
    /// Corrupt cache entries that were recomputed and rewritten.
    pub corrupt_recovered: u64,
    /// Results that could not be written to the cache (the run goes on; see the warnings).
    pub cache_write_errors: u64,
}

#[derive(Debug, Default)]
struct Counters {
    simulated: AtomicU64,
    from_cache: AtomicU64,
    screened: AtomicU64,
    infeasible: AtomicU64,
    failed: AtomicU64,
    corrupt_recovered: AtomicU64,
    cache_write_errors: AtomicU64,
}

impl Counters {
    fn classify(&self, outcome: &Outcome) {
        if outcome.is_failed() {
            self.failed.fetch_add(1, Ordering::Relaxed);
        } else if !outcome.is_feasible() {
            self.infeasible.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The evaluation was interrupted; completed results are cached.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "evaluation interrupted after {completed} of {requested} distinct designs; completed results are cached"
)]
pub struct Interrupted {
    /// Distinct designs with an outcome when the batch stopped.
    pub completed: usize,
    /// Distinct designs in the batch.
    pub requested: usize,
}

/// Errors creating an evaluator.
#[derive(Debug, thiserror::Error)]
pub enum EvaluatorError {
    /// The worker pool could not be created.
    #[error("cannot start a pool of {jobs} worker threads: {message}")]
    ThreadPool {
        /// Requested threads.
        jobs: usize,
        /// rayon's message.
        message: String,
    },
}

/// Builds a rayon pool of `jobs` threads (`0` = one per available core).
pub fn build_pool(jobs: usize) -> Result<Arc<rayon::ThreadPool>, EvaluatorError> {
    let jobs = if jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        jobs
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("optimizer-eval-{i}"))
        .build()
        .map(Arc::new)
        .map_err(|e| EvaluatorError::ThreadPool {
            jobs,
            message: e.to_string(),
        })
}

/// Sets at least this large show a "screening" progress stage in [`Evaluator::screen`].
const SCREEN_PROGRESS_MIN: usize = 2000;

/// What [`Evaluator::screen`] found for one design.
enum Prescreen {
    /// In the cache: simulated before under its key, so it passed (not screened now).
    Cached,
    /// Screened now and passed.
    Passed,
    /// Rejected, with the screen's outcome.
    Rejected(Outcome),
}

/// Runs designs of one problem: dedup, screening, cache, parallel simulation.
pub struct Evaluator<'p, P: Problem> {
    problem: &'p P,
    objective_count: usize,
    cache: Option<Cache>,
    pool: Arc<rayon::ThreadPool>,
    interrupt: Arc<AtomicBool>,
    progress: Box<dyn Progress>,
    counters: Counters,
    warnings: Mutex<Vec<String>>,
    /// Keys of the designs that passed [`Evaluator::screen`] (screening is deterministic).
    passed_screen: Mutex<HashSet<CacheKey>>,
}

impl<P: Problem> std::fmt::Debug for Evaluator<'_, P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Evaluator")
            .field("problem", &self.problem.name())
            .field("cache", &self.cache)
            .field("jobs", &self.pool.current_num_threads())
            .field("counts", &self.counts())
            .finish_non_exhaustive()
    }
}

impl<'p, P: Problem> Evaluator<'p, P> {
    /// An evaluator for `problem` with an optional cache and `jobs` worker threads (`0` = one
    /// per core). Progress is silent and nothing interrupts it until configured otherwise.
    pub fn new(problem: &'p P, cache: Option<Cache>, jobs: usize) -> Result<Self, EvaluatorError> {
        Ok(Self::with_pool(problem, cache, build_pool(jobs)?))
    }

    /// Like [`new`](Self::new) but sharing an existing pool (e.g. across the perturbed problems
    /// of a robustness study).
    pub fn with_pool(problem: &'p P, cache: Option<Cache>, pool: Arc<rayon::ThreadPool>) -> Self {
        Self {
            problem,
            objective_count: problem.objective_names().len(),
            cache,
            pool,
            interrupt: Arc::new(AtomicBool::new(false)),
            progress: Box::new(SilentProgress),
            counters: Counters::default(),
            warnings: Mutex::new(Vec::new()),
            passed_screen: Mutex::new(HashSet::new()),
        }
    }

    /// Uses `flag` for cooperative interruption (raise it to stop after the work in flight).
    pub fn with_interrupt(mut self, flag: Arc<AtomicBool>) -> Self {
        self.interrupt = flag;
        self
    }

    /// Reports progress to `progress`.
    pub fn with_progress(mut self, progress: Box<dyn Progress>) -> Self {
        self.progress = progress;
        self
    }

    /// The problem.
    pub fn problem(&self) -> &'p P {
        self.problem
    }

    /// The cache, if any.
    pub fn cache(&self) -> Option<&Cache> {
        self.cache.as_ref()
    }

    /// The worker pool.
    pub fn pool(&self) -> &Arc<rayon::ThreadPool> {
        &self.pool
    }

    /// The interruption flag.
    pub fn interrupt_flag(&self) -> &Arc<AtomicBool> {
        &self.interrupt
    }

    /// Whether interruption was requested.
    pub fn is_interrupted(&self) -> bool {
        self.interrupt.load(Ordering::SeqCst)
    }

    /// Snapshot of the running counters.
    pub fn counts(&self) -> EvalCounts {
        let c = &self.counters;
        EvalCounts {
            simulated: c.simulated.load(Ordering::Relaxed),
            from_cache: c.from_cache.load(Ordering::Relaxed),
            screened: c.screened.load(Ordering::Relaxed),
            infeasible: c.infeasible.load(Ordering::Relaxed),
            failed: c.failed.load(Ordering::Relaxed),
            corrupt_recovered: c.corrupt_recovered.load(Ordering::Relaxed),
            cache_write_errors: c.cache_write_errors.load(Ordering::Relaxed),
        }
    }

    /// Warnings collected so far (corrupt cache entries, failed cache writes, unserialisable
    /// designs), oldest first.
    pub fn warnings(&self) -> Vec<String> {
        self.warnings.lock().map(|w| w.clone()).unwrap_or_default()
    }

    /// Adds warnings collected elsewhere on this evaluator's behalf (e.g. by the evaluators of
    /// perturbed copies of its problem that share its cache).
    pub fn extend_warnings(&self, messages: Vec<String>) {
        if let Ok(mut w) = self.warnings.lock() {
            w.extend(messages);
        }
    }

    fn warn(&self, message: String) {
        if let Ok(mut w) = self.warnings.lock() {
            w.push(message);
        }
    }

    /// The cache key of `design`; `Err` carries a fallback key (from the design's `Debug` text)
    /// and the reason the design cannot be serialised.
    pub fn key(&self, design: &P::Design) -> Result<CacheKey, (CacheKey, String)> {
        match serde_json::to_value(design) {
            Ok(v) => Ok(CacheKey::from_parts(
                &self.problem.context_key(),
                &canonical_json(&v),
            )),
            Err(e) => Err((
                CacheKey::from_parts(
                    &self.problem.context_key(),
                    &format!("unserialisable:{design:?}"),
                ),
                e.to_string(),
            )),
        }
    }

    /// Screens one design, through the cache's record of earlier rejections: the screen is
    /// deterministic under one key and can cost as much as a simulation, so a rejection by the
    /// constraints is kept as the key's verdict ([`Cache::put_verdict`]) and read back by later
    /// runs (the robustness samples and sensitivity ends of every run re-screen the same
    /// designs). A pass
    /// is not kept (the design is simulated next and its result cached), nor a failure (a
    /// panic or a design the problem cannot read: cheap, and worth reporting afresh).
    fn screen_through_cache(&self, key: &CacheKey, design: &P::Design) -> Option<Outcome> {
        if let Some(cache) = &self.cache {
            match cache.get_verdict(key) {
                Lookup::Hit(mut o) => {
                    o.objectives = None;
                    o.sanitise(self.objective_count);
                    return Some(o);
                }
                Lookup::Miss => {}
                Lookup::Corrupt { warning } => self.warn(warning),
            }
        }
        let outcome = self.screen_one(design);
        if let (Some(o), Some(cache)) = (&outcome, &self.cache)
            && o.failure.is_none()
            && let Err(e) = cache.put_verdict(key, o)
        {
            self.counters
                .cache_write_errors
                .fetch_add(1, Ordering::Relaxed);
            self.warn(e.to_string());
        }
        outcome
    }

    fn screen_one(&self, design: &P::Design) -> Option<Outcome> {
        let screened = catch_unwind(AssertUnwindSafe(|| self.problem.screen(design)))
            .unwrap_or_else(|p| {
                Some(Outcome::failed(
                    FailureKind::Panicked,
                    format!("screen panicked: {}", panic_text(&p)),
                ))
            });
        screened.map(|mut o| {
            // Screening never yields results: the design must not reach the Pareto front.
            o.objectives = None;
            o.sanitise(self.objective_count);
            o
        })
    }

    /// Screens `designs` without simulating: `Some(record)` (source [`Source::Screened`]) for
    /// each rejected design, `None` for the others. Rejected designs are counted here, so pass
    /// only the survivors to [`evaluate`](Self::evaluate) afterwards.
    ///
    /// A design with a cache entry is not screened: it was simulated under the same key, so it
    /// passed. Runs in parallel on the pool (order kept); the keys of the designs that pass are
    /// remembered so that a later [`evaluate_stage`](Self::evaluate_stage) does not screen
    /// them again.
    pub fn screen(&self, designs: &[P::Design]) -> Vec<Option<Record<P::Design>>> {
        // Progress only for large sets (seconds of screening); small ones are instant.
        let report = designs.len() >= SCREEN_PROGRESS_MIN;
        if report {
            self.progress.start("screening", designs.len());
        }
        let (seen, passing) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let screened: Vec<(CacheKey, Prescreen)> = self.pool.install(|| {
            designs
                .par_iter()
                .map(|d| {
                    let r = match self.key(d) {
                        // A cached design was simulated under this key, so it passed the
                        // screen; it is not remembered as passed, so that a corrupt entry is
                        // screened again by `evaluate_stage`.
                        Ok(k) if self.cache.as_ref().is_some_and(|c| c.has_entry(&k)) => {
                            (k, Prescreen::Cached)
                        }
                        Ok(k) => {
                            let verdict = match self.screen_through_cache(&k, d) {
                                Some(o) => Prescreen::Rejected(o),
                                None => Prescreen::Passed,
                            };
                            (k, verdict)
                        }
                        Err((k, why)) => (
                            k,
                            Prescreen::Rejected(Outcome::failed(
                                FailureKind::Invalid,
                                format!("design cannot be serialised: {why}"),
                            )),
                        ),
                    };
                    let pass = passing.fetch_add(
                        usize::from(!matches!(r.1, Prescreen::Rejected(_))),
                        Ordering::Relaxed,
                    );
                    let done = seen.fetch_add(1, Ordering::Relaxed) + 1;
                    if report && done % 1000 == 0 {
                        self.progress.tick(done, 0, pass);
                    }
                    r
                })
                .collect()
        });
        if report {
            self.progress
                .tick(designs.len(), 0, passing.load(Ordering::Relaxed));
            self.progress.finish();
        }
        {
            let mut passed = self.passed_screen.lock().unwrap_or_else(|e| e.into_inner());
            passed.extend(
                screened
                    .iter()
                    .filter(|(_, o)| matches!(o, Prescreen::Passed))
                    .map(|(k, _)| k.clone()),
            );
        }
        designs
            .iter()
            .zip(screened)
            .map(|(d, (key, outcome))| {
                let Prescreen::Rejected(outcome) = outcome else {
                    return None;
                };
                self.counters.screened.fetch_add(1, Ordering::Relaxed);
                self.counters.classify(&outcome);
                Some(Record {
                    design: d.clone(),
                    key,
                    outcome,
                    source: Source::Screened,
                })
            })
            .collect()
    }

    /// Evaluates `designs` (stage name `"evaluate"` for progress).
    pub fn evaluate(&self, designs: &[P::Design]) -> Result<Vec<Record<P::Design>>, Interrupted> {
        self.evaluate_stage("evaluate", designs)
    }

    /// Evaluates `designs`, reporting progress under `stage`. Returns one record per input
    /// design, in input order, or [`Interrupted`] if the interruption flag was raised before
    /// every distinct design had an outcome.
    pub fn evaluate_stage(
        &self,
        stage: &str,
        designs: &[P::Design],
    ) -> Result<Vec<Record<P::Design>>, Interrupted> {
        // 1. Keys and dedup.
        let mut slot_of_key: HashMap<CacheKey, usize> = HashMap::new();
        let mut unique: Vec<(usize, CacheKey, Option<String>)> = Vec::new();
        let mut slot_of_input = Vec::with_capacity(designs.len());
        for (i, d) in designs.iter().enumerate() {
            let (key, unserialisable) = match self.key(d) {
                Ok(k) => (k, None),
                Err((k, why)) => (k, Some(why)),
            };
            let slot = *slot_of_key.entry(key.clone()).or_insert_with(|| {
                unique.push((i, key, unserialisable));
                unique.len() - 1
            });
            slot_of_input.push(slot);
        }

        // 2. Cache first (hits are not screened again, see `cache_pass`).
        self.progress.start(stage, unique.len());
        let mut results: Vec<Option<(Outcome, Source)>> = vec![None; unique.len()];
        let CachePass {
            misses,
            mut done,
            hits,
            feasible,
        } = self.cache_pass(designs, &unique, &mut results);

        // 3. Screening of the misses, in parallel, except for designs that already passed
        //    `screen`.
        let prescreened: Vec<Option<Outcome>> = {
            let passed = self.passed_screen.lock().unwrap_or_else(|e| e.into_inner());
            self.pool.install(|| {
                misses
                    .par_iter()
                    .map(|&(slot, _)| {
                        let (i, key, _) = &unique[slot];
                        if passed.contains(key) {
                            None
                        } else {
                            self.screen_through_cache(key, &designs[*i])
                        }
                    })
                    .collect()
            })
        };
        let mut to_simulate: Vec<(usize, bool)> = Vec::new();
        for (&(slot, corrupt), screened) in misses.iter().zip(prescreened) {
            match screened {
                Some(o) => {
                    self.counters.screened.fetch_add(1, Ordering::Relaxed);
                    self.counters.classify(&o);
                    results[slot] = Some((o, Source::Screened));
                    done += 1;
                }
                None => to_simulate.push((slot, corrupt)),
            }
        }
        self.progress.tick(done, hits, feasible);

        // 4. Parallel simulation.
        let done_counter = AtomicUsize::new(done);
        let feasible_counter = AtomicUsize::new(feasible);
        let simulated: Vec<Option<Outcome>> = self.pool.install(|| {
            to_simulate
                .par_iter()
                .map(|&(slot, corrupt)| {
                    if self.is_interrupted() {
                        return None;
                    }
                    let (i, key, _) = &unique[slot];
                    let outcome = self.simulate_and_store(key, &designs[*i], corrupt);
                    self.counters.simulated.fetch_add(1, Ordering::Relaxed);
                    self.counters.classify(&outcome);
                    let f = feasible_counter
                        .fetch_add(usize::from(outcome.is_feasible()), Ordering::Relaxed)
                        + usize::from(outcome.is_feasible());
                    let d = done_counter.fetch_add(1, Ordering::Relaxed) + 1;
                    self.progress.tick(d, hits, f);
                    Some(outcome)
                })
                .collect()
        });
        self.progress.finish();

        let mut completed = done;
        for ((slot, _), outcome) in to_simulate.iter().zip(simulated) {
            if let Some(o) = outcome {
                results[*slot] = Some((o, Source::Simulated));
                completed += 1;
            }
        }
        if completed < unique.len() {
            return Err(Interrupted {
                completed,
                requested: unique.len(),
            });
        }

        Ok(designs
            .iter()
            .zip(slot_of_input)
            .map(|(d, slot)| {
                // Every slot is filled: `completed == unique.len()`.
                let (outcome, source) = results[slot].clone().unwrap_or_else(|| {
                    (
                        Outcome::failed(FailureKind::Invalid, "internal: missing result"),
                        Source::Simulated,
                    )
                });
                Record {
                    design: d.clone(),
                    key: unique[slot].1.clone(),
                    outcome,
                    source,
                }
            })
            .collect())
    }

    /// Step 2 of [`evaluate_stage`](Self::evaluate_stage): the cache, sequentially (cheap). A
    /// cached outcome is a real result of a design that passed the screen under the same key,
    /// so hits are not screened again (the static screen can cost as much as a simulation).
    /// Fills `results` for the hits and the unserialisable designs.
    fn cache_pass(
        &self,
        designs: &[P::Design],
        unique: &[(usize, CacheKey, Option<String>)],
        results: &mut [Option<(Outcome, Source)>],
    ) -> CachePass {
        let mut pass = CachePass {
            misses: Vec::new(),
            done: 0,
            hits: 0,
            feasible: 0,
        };
        for (slot, (i, key, unserialisable)) in unique.iter().enumerate() {
            if let Some(why) = unserialisable {
                self.warn(format!(
                    "design {:?} cannot be serialised: {why}",
                    designs[*i]
                ));
                let o = Outcome::failed(
                    FailureKind::Invalid,
                    format!("design cannot be serialised: {why}"),
                );
                self.counters.screened.fetch_add(1, Ordering::Relaxed);
                self.counters.classify(&o);
                results[slot] = Some((o, Source::Screened));
                pass.done += 1;
                continue;
            }
            let mut corrupt = false;
            if let Some(cache) = &self.cache {
                match cache.get(key) {
                    Lookup::Hit(mut o) => {
                        o.sanitise(self.objective_count);
                        self.counters.from_cache.fetch_add(1, Ordering::Relaxed);
                        self.counters.classify(&o);
                        pass.feasible += usize::from(o.is_feasible());
                        results[slot] = Some((o, Source::Cache));
                        pass.done += 1;
                        pass.hits += 1;
                        continue;
                    }
                    Lookup::Miss => {}
                    Lookup::Corrupt { warning } => {
                        self.warn(warning);
                        corrupt = true;
                    }
                }
            }
            pass.misses.push((slot, corrupt));
        }
        pass
    }

    /// Simulates `design` and writes its outcome to the cache (a failed write is a warning, and
    /// a write over a `corrupt` entry counts as a recovery).
    fn simulate_and_store(&self, key: &CacheKey, design: &P::Design, corrupt: bool) -> Outcome {
        let outcome = self.simulate(design);
        if let Some(cache) = &self.cache {
            match cache.put(key, &outcome) {
                Ok(()) => {
                    if corrupt {
                        self.counters
                            .corrupt_recovered
                            .fetch_add(1, Ordering::Relaxed);
                    }
                }
                Err(e) => {
                    self.counters
                        .cache_write_errors
                        .fetch_add(1, Ordering::Relaxed);
                    self.warn(e.to_string());
                }
            }
        }
        outcome
    }

    fn simulate(&self, design: &P::Design) -> Outcome {
        let mut outcome = catch_unwind(AssertUnwindSafe(|| self.problem.evaluate(design)))
            .unwrap_or_else(|p| {
                Outcome::failed(
                    FailureKind::Panicked,
                    format!("simulation panicked: {}", panic_text(&p)),
                )
            });
        outcome.sanitise(self.objective_count);
        outcome
    }
}

fn panic_text(payload: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-text panic payload".to_owned()
    }
}

/// What the cache pass of [`Evaluator::evaluate_stage`] leaves to do and has counted.
struct CachePass {
    /// `(slot, replaces a corrupt entry)` of every design the cache did not answer.
    misses: Vec<(usize, bool)>,
    /// Designs with an outcome (hits and unserialisable designs).
    done: usize,
    /// Cache hits, and the feasible ones among them.
    hits: usize,
    feasible: usize,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cache::tests::temp_dir;
    use crate::testutil::{Toy, ToyDesign, grid};

    #[test]
    fn dedups_screens_and_keeps_input_order() {
        let toy = Toy::new(11);
        let ev = Evaluator::new(&toy, None, 2).unwrap();
        let mut designs = grid(11);
        designs.push(designs[3].clone()); // duplicate
        let recs = ev.evaluate(&designs).unwrap();
        assert_eq!(recs.len(), 122);
        for (r, d) in recs.iter().zip(&designs) {
            assert_eq!(&r.design, d);
        }
        assert_eq!(recs[3], recs[121]);
        let c = ev.counts();
        assert_eq!(c.simulated + c.screened, 121);
        assert!(c.screened > 0 && c.failed > 0, "{c:?}");
        assert_eq!(toy.calls(), c.simulated as usize);
        for r in &recs {
            if r.source == Source::Screened {
                assert!(r.outcome.objectives.is_none());
                assert!(!r.outcome.is_feasible());
            }
        }
    }

    #[test]
    fn identical_for_any_jobs() {
        let toy = Toy::new(12);
        let designs = grid(12);
        let a = Evaluator::new(&toy, None, 1)
            .unwrap()
            .evaluate(&designs)
            .unwrap();
        let b = Evaluator::new(&toy, None, 2)
            .unwrap()
            .evaluate(&designs)
            .unwrap();
        let c = Evaluator::new(&toy, None, 5)
            .unwrap()
            .evaluate(&designs)
            .unwrap();
        assert_eq!(a, b);
        assert_eq!(a, c);
    }

    #[test]
    fn cache_hit_on_rerun_and_corrupt_recovery() {
        let dir = temp_dir("eval-cache");
        let toy = Toy::new(8);
        let designs = grid(8);
        let first = {
            let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2).unwrap();
            let r = ev.evaluate(&designs).unwrap();
            assert!(ev.counts().simulated > 0);
            assert_eq!(ev.counts().from_cache, 0);
            r
        };
        let calls = toy.calls();
        let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2).unwrap();
        let second = ev.evaluate(&designs).unwrap();
        assert_eq!(toy.calls(), calls, "no simulation on a warm cache");
        assert_eq!(ev.counts().simulated, 0);
        for (a, b) in first.iter().zip(&second) {
            assert_eq!(a.outcome, b.outcome);
            assert_eq!(a.key, b.key);
            if a.source == Source::Simulated {
                assert_eq!(b.source, Source::Cache);
            }
        }

        // Corrupt one entry: it is reported, recomputed, rewritten.
        let victim = second.iter().find(|r| r.source == Source::Cache).unwrap();
        let cache = Cache::open(&dir).unwrap();
        std::fs::write(cache.entry_path(&victim.key), b"{\"garbage\":").unwrap();
        let ev = Evaluator::new(&toy, Some(cache.clone()), 2).unwrap();
        let third = ev.evaluate(&designs).unwrap();
        assert_eq!(ev.counts().simulated, 1);
        assert_eq!(ev.counts().corrupt_recovered, 1);
        assert_eq!(ev.warnings().len(), 1);
        assert!(ev.warnings()[0].contains("corrupt"));
        assert_eq!(
            third.iter().map(|r| &r.outcome).collect::<Vec<_>>(),
            first.iter().map(|r| &r.outcome).collect::<Vec<_>>()
        );
        assert!(matches!(cache.get(&victim.key), Lookup::Hit(_)));
    }

    #[test]
    fn rejections_are_kept_and_cached_designs_not_screened_again() {
        let dir = temp_dir("eval-verdicts");
        let toy = Toy::new(9);
        let designs = grid(9);
        let cache = Cache::open(&dir).unwrap();
        let ev = Evaluator::new(&toy, Some(cache.clone()), 2).unwrap();
        let first = ev.evaluate(&designs).unwrap();
        let rejected: Vec<_> = first
            .iter()
            .filter(|r| r.source == Source::Screened)
            .collect();
        assert!(!rejected.is_empty());
        assert_eq!(
            toy.screens(),
            designs.len(),
            "a cold run screens every design"
        );
        for r in &rejected {
            assert!(matches!(cache.get_verdict(&r.key), Lookup::Hit(_)));
            assert!(
                matches!(cache.get(&r.key), Lookup::Miss),
                "a verdict is not a result"
            );
        }

        // Warm: results from the cache, rejections from their verdicts; nothing screened.
        let ev = Evaluator::new(&toy, Some(cache.clone()), 2).unwrap();
        let second = ev.evaluate(&designs).unwrap();
        assert_eq!(toy.screens(), designs.len());
        assert_eq!(ev.counts().screened as usize, rejected.len());
        for (a, b) in first.iter().zip(&second) {
            assert_eq!(a.outcome, b.outcome);
            let expected = match a.source {
                Source::Simulated => Source::Cache,
                s => s,
            };
            assert_eq!(b.source, expected);
        }

        // A corrupt verdict is reported and the design screened again, to the same verdict.
        std::fs::write(cache.verdict_path(&rejected[0].key), b"{").unwrap();
        let ev = Evaluator::new(&toy, Some(cache.clone()), 2).unwrap();
        let third = ev.evaluate(&designs).unwrap();
        assert_eq!(toy.screens(), designs.len() + 1);
        assert!(ev.warnings().iter().any(|w| w.contains("corrupt")));
        assert_eq!(
            third.iter().map(|r| &r.outcome).collect::<Vec<_>>(),
            first.iter().map(|r| &r.outcome).collect::<Vec<_>>()
        );
    }

    #[test]
    fn interruption_then_resume_from_cache() {
        let dir = temp_dir("eval-int");
        let toy = Toy::new(10);
        let designs = grid(10);
        let reference = Evaluator::new(&toy, None, 1)
            .unwrap()
            .evaluate(&designs)
            .unwrap();

        let flag = Arc::new(AtomicBool::new(false));
        let stopper = Toy::new(10).interrupt_after(20, flag.clone());
        let ev = Evaluator::new(&stopper, Some(Cache::open(&dir).unwrap()), 2)
            .unwrap()
            .with_interrupt(flag.clone());
        let err = ev.evaluate(&designs).unwrap_err();
        assert!(err.completed < err.requested, "{err}");
        let simulated_before = ev.counts().simulated;
        assert!(simulated_before >= 20);

        // Re-run with the flag lowered: completes, reusing what was cached.
        flag.store(false, Ordering::SeqCst);
        let toy2 = Toy::new(10);
        let ev2 = Evaluator::new(&toy2, Some(Cache::open(&dir).unwrap()), 2).unwrap();
        let resumed = ev2.evaluate(&designs).unwrap();
        assert_eq!(ev2.counts().from_cache, simulated_before);
        assert_eq!(
            resumed.iter().map(|r| &r.outcome).collect::<Vec<_>>(),
            reference.iter().map(|r| &r.outcome).collect::<Vec<_>>()
        );
    }

    #[test]
    fn panics_and_nan_become_failures() {
        let toy = Toy::new(10);
        let ev = Evaluator::new(&toy, None, 1).unwrap();
        let recs = ev
            .evaluate(&[
                ToyDesign {
                    i: 0,
                    j: 0,
                    hostile: 1,
                },
                ToyDesign {
                    i: 0,
                    j: 0,
                    hostile: 2,
                },
            ])
            .unwrap();
        assert!(
            recs[0]
                .outcome
                .failure_message()
                .unwrap()
                .contains("panicked")
        );
        assert!(
            recs[1]
                .outcome
                .failure_message()
                .unwrap()
                .contains("not finite")
        );
        assert_eq!(ev.counts().failed, 2);
    }

    #[test]
    fn screen_counts_only_rejected() {
        let toy = Toy::new(10);
        let ev = Evaluator::new(&toy, None, 1).unwrap();
        let designs = grid(10);
        let s = ev.screen(&designs);
        let rejected = s.iter().filter(|r| r.is_some()).count();
        assert!(rejected > 0);
        assert_eq!(ev.counts().screened as usize, rejected);
        assert_eq!(toy.calls(), 0);
    }

    #[test]
    fn unscreened_runs_every_design_once_then_reads_the_cache() {
        use crate::problem::Unscreened;
        let toy = Toy::new(8);
        let full = Unscreened::new(&toy);
        let dir = temp_dir("eval-unscreened");
        let mut designs = grid(8);
        designs.push(ToyDesign {
            i: 0,
            j: 0,
            hostile: 1,
        });
        let cold = Evaluator::new(&full, Some(Cache::open(&dir).unwrap()), 2).unwrap();
        let first = cold.evaluate(&designs).unwrap();
        let c = cold.counts();
        // Nothing is screened: the designs the toy's screen rejects are simulated too.
        assert_eq!((c.screened, c.simulated), (0, designs.len() as u64));
        assert!(designs.iter().any(|d| toy.screen(d).is_some()));
        // A panicking design is a failed evaluation, not a crash.
        let last = first.last().unwrap();
        assert!(last.outcome.failure_message().unwrap().contains("panicked"));
        let calls = toy.calls();
        let warm = Evaluator::new(&full, Some(Cache::open(&dir).unwrap()), 2).unwrap();
        let second = warm.evaluate(&designs).unwrap();
        assert_eq!(toy.calls(), calls, "a warm run simulates nothing");
        assert_eq!(warm.counts().from_cache, designs.len() as u64);
        let outcomes =
            |r: &[Record<ToyDesign>]| r.iter().map(|r| r.outcome.clone()).collect::<Vec<_>>();
        assert_eq!(outcomes(&first), outcomes(&second));
    }
}
