//! The design search of a study alone (no statics, report or analyses), timed, with every
//! evaluated design in evaluation order: the measuring tool of `bench/nsga2_vs_surrogate.py`
//! (README "Search at scale"). No cache, so every outcome is simulated in this run.
//!
//! ```text
//! cargo run --release -p optimizer --example search -- STUDY [--strategy exhaustive|surrogate]
//!     [--seed N] [--acquisition parego|ehvi] [--budget N] [--jobs N] [--end-slots N]
//! ```
//!
//! `--end-slots` overrides the study's `[search] end_slots` (EHVI slots per batch given to the
//! front's ends; 0 measures the search without them).
//!
//! Prints one JSON object on stdout: the settings, `search_wall_s` (the executor's run, from
//! the candidate list to the ranked front), the counts, the termination, the hypervolume and
//! `evaluations`: `[design, iteration, feasible, objectives, elapsed_s]` for every simulated
//! design, ordered by iteration (then candidate order), i.e. the order in which they were
//! simulated up to the order inside one batch. `elapsed_s` is the time from the search's start
//! to the end of the design's iteration (its batch evaluated, as an observer sees it), so the
//! bench can read the wall time to a hypervolume level, not only the whole run's.

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;

use optimizer::clutch::{problem::ClutchProblem, setup, space};
use optimizer::evaluator::{Evaluator, Source};
use optimizer::problem::Problem;
use optimizer::search::{Executor, IterationInfo, SearchObserver, Strategy, SurrogateSettings};
use optimizer::study::{StrategyKind, acquisition_tag};
use optimizer::surrogate::Acquisition;

/// Notes the time from `start` at which each iteration's batch was evaluated.
struct IterationClock<'a> {
    start: Instant,
    ends: &'a RefCell<HashMap<usize, f64>>,
}

impl SearchObserver for IterationClock<'_> {
    fn observe_iteration(&mut self, info: &IterationInfo) {
        let elapsed = self.start.elapsed().as_secs_f64();
        self.ends.borrow_mut().insert(info.iteration, elapsed);
    }
}

fn main() {
    if let Err(e) = run() {
        eprintln!("search: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let mut study: Option<PathBuf> = None;
    let mut end_slots: Option<usize> = None;
    let (mut strategy, mut seed, mut acquisition, mut budget, mut jobs) = (
        None::<StrategyKind>,
        None::<u64>,
        None::<Acquisition>,
        None::<usize>,
        2usize,
    );
    while let Some(a) = args.next() {
        let mut value = |name: &str| args.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--strategy" => {
                strategy = Some(
                    value("--strategy")?
                        .parse()
                        .map_err(|e| format!("--strategy: {e}"))?,
                )
            }
            "--seed" => {
                seed = Some(
                    value("--seed")?
                        .parse()
                        .map_err(|e| format!("--seed: {e}"))?,
                )
            }
            "--acquisition" => {
                let name = value("--acquisition")?;
                acquisition = Some(
                    [Acquisition::Parego, Acquisition::Ehvi]
                        .into_iter()
                        .find(|a| acquisition_tag(*a) == name)
                        .ok_or(format!("--acquisition: `{name}` is not parego or ehvi"))?,
                )
            }
            "--budget" => {
                budget = Some(
                    value("--budget")?
                        .parse()
                        .map_err(|e| format!("--budget: {e}"))?,
                )
            }
            "--end-slots" => {
                end_slots = Some(
                    value("--end-slots")?
                        .parse()
                        .map_err(|e| format!("--end-slots: {e}"))?,
                )
            }
            "--jobs" => {
                jobs = value("--jobs")?
                    .parse()
                    .map_err(|e| format!("--jobs: {e}"))?
            }
            s if s.starts_with("--") => return Err(format!("unknown option {s}")),
            s => study = Some(PathBuf::from(s)),
        }
    }
    let path = study.ok_or("usage: search STUDY [options]")?;
    let study = optimizer::study::load(&path).map_err(|e| e.to_string())?;
    let setup = setup::setup(&study).map_err(|e| e.to_string())?;
    let problem = ClutchProblem::new(setup).map_err(|e| e.to_string())?;
    let s = &problem.setup.study.search;
    let kind = strategy.unwrap_or(s.strategy);
    let acquisition = acquisition.unwrap_or(s.acquisition);
    let end_slots = end_slots.unwrap_or(s.end_slots);
    let strat = match kind {
        StrategyKind::Exhaustive => Strategy::Exhaustive,
        StrategyKind::Surrogate => Strategy::Surrogate(SurrogateSettings {
            budget: budget.unwrap_or(s.budget),
            initial: s.initial,
            batch: s.batch,
            seed: seed.unwrap_or(s.seed),
            acquisition,
            end_slots,
            ..SurrogateSettings::default()
        }),
    };
    let t0 = Instant::now();
    let candidates = space::candidates(&problem.setup.study);
    let evaluator = Evaluator::new(&problem, None, jobs).map_err(|e| e.to_string())?;
    let ends = RefCell::new(HashMap::new());
    let out = Executor::new(&evaluator, &strat)
        .map_err(|e| e.to_string())?
        .add_observer(Box::new(IterationClock {
            start: t0,
            ends: &ends,
        }))
        .run(&candidates)
        .map_err(|e| e.to_string())?;
    let wall = t0.elapsed().as_secs_f64();
    let ends = ends.into_inner();
    let mut evals: Vec<(usize, usize, serde_json::Value)> = out
        .records
        .iter()
        .filter(|r| r.record.source == Source::Simulated)
        .map(|r| {
            (
                r.iteration.unwrap_or(0),
                r.candidate,
                serde_json::json!([
                    r.record.design.explicit_spec(),
                    r.iteration,
                    r.record.outcome.is_feasible(),
                    r.record.outcome.objectives,
                    r.iteration
                        .and_then(|i| ends.get(&i))
                        .copied()
                        .unwrap_or(wall),
                ]),
            )
        })
        .collect();
    evals.sort_by_key(|e| (e.0, e.1));
    let j = serde_json::json!({
        "study": problem.setup.study.name,
        "strategy": kind.tag(),
        "acquisition": acquisition_tag(acquisition),
        "seed": seed.unwrap_or(s.seed),
        "proposal": s.proposal,
        "end_slots": end_slots,
        "objectives": problem.objective_names(),
        "candidates_listed": candidates.len(),
        "search_wall_s": wall,
        "counts": out.counts,
        "termination": out.termination,
        "hypervolume": out.hypervolume,
        "evaluations": evals.into_iter().map(|e| e.2).collect::<Vec<_>>(),
    });
    println!("{j}");
    Ok(())
}
