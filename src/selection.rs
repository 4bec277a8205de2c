//! What the main job and its analyses share about choosing: the study's strategy and rule,
//! the near-front pool the rule chooses from, the rule's pick, and the interrupt flag (SIGINT,
//! SIGTERM, SIGHUP) with the error an interrupted search ends in.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Result;
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::pareto::near_front;
use optimizer::rule::{Candidate, Selection, SelectionRule};
use optimizer::search::{SearchOutcome, Strategy};

/// Set by the handler of SIGINT, SIGTERM and SIGHUP (ctrlc's `termination` feature: a
/// `kill`, a closed terminal or a batch system's stop end the run as Ctrl-C does, nothing
/// computed lost); the evaluator stops starting new work when it is set.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    // A second signal while finishing in-flight work ends the process at once (the cache is
    // still consistent: every entry is written atomically).
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        // Not `eprintln!`: after SIGHUP the terminal may be gone, and a failed write must not
        // panic the handler.
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "optimize: interrupted — finishing in-flight evaluations and flushing the cache"
        );
    });
    flag
}

/// The main job stopped on SIGINT, SIGTERM or SIGHUP: what was completed is in the cache and
/// running the same command again resumes. `main` exits with 130 (the shell's code for
/// SIGINT) for this error, whichever of the three signals it was.
#[derive(Debug)]
pub struct Interrupted(pub String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

/// The search strategy the study declares, with the command line's overrides.
pub fn strategy(
    problem: &ClutchProblem,
    kind: Option<optimizer::study::StrategyKind>,
    seed: Option<u64>,
) -> Strategy {
    optimizer::clutch::plan::strategy(&problem.setup.study, kind, seed)
}

/// The study's declared rule, checked against the problem's objectives.
pub fn rule(problem: &ClutchProblem) -> Result<SelectionRule> {
    optimizer::clutch::plan::rule(problem).map_err(|e| anyhow::anyhow!("{e}"))
}

/// The relative tolerance of a lexicographic rule (0 for the other criteria): the ε of the
/// near-front pool the rule chooses from.
pub fn rule_tolerance(rule: &SelectionRule) -> f64 {
    match &rule.criterion {
        optimizer::rule::Criterion::Lexicographic { tolerance_rel, .. } => *tolerance_rel,
        _ => 0.0,
    }
}

/// The declared rule applied to `pool` (indices into `outcome.records`, with their objectives
/// in `objectives`), against the search's hypervolume reference point.
pub fn select_in_pool(
    outcome: &SearchOutcome<Design>,
    rule: &SelectionRule,
    names: &[String],
    objectives: &[Option<Vec<f64>>],
    pool: &[usize],
) -> Result<optimizer::rule::Selection> {
    let cands: Vec<Candidate<'_>> = pool
        .iter()
        .map(|&i| Candidate {
            id: i,
            objectives: objectives[i].as_deref().unwrap_or(&[]),
            metrics: &outcome.records[i].record.outcome.metrics,
        })
        .collect();
    let reference = outcome
        .hypervolume
        .as_ref()
        .map(|h| h.reference_point.clone());
    rule.select(names, &cands, reference.as_ref())
        .map_err(|e| anyhow::anyhow!("rule: {e}"))
}

/// The rule's pick from a search: the selection (ids are indices into `outcome.records`) and
/// the candidate pool it chose from (the feasible designs within `eps` of the front in every
/// objective). `None` without a feasible design.
pub fn pick(
    outcome: &SearchOutcome<Design>,
    rule: &SelectionRule,
    names: &[String],
    eps: f64,
) -> Result<Option<(Selection, Vec<usize>)>> {
    let objs = feasible_objectives(outcome);
    let pool = near_front(&objs, &outcome.front, eps);
    if pool.is_empty() {
        return Ok(None);
    }
    let sel = select_in_pool(outcome, rule, names, &objs, &pool)?;
    Ok(Some((sel, pool)))
}

/// Objectives of the feasible records (`None` for the others).
pub fn feasible_objectives(outcome: &SearchOutcome<Design>) -> Vec<Option<Vec<f64>>> {
    outcome
        .records
        .iter()
        .map(|r| {
            r.record
                .outcome
                .is_feasible()
                .then(|| r.record.outcome.objectives.clone())
                .flatten()
        })
        .collect()
}
