//! The runs the report shows beyond the search's records: the time histories and the lift-off
//! tests of the baseline and the recommendation, and the source study's own designs that the search did not simulate
//! (screened out, or outside the space). Each goes through the evaluator and its cache like
//! every other simulation, so a warm run simulates nothing and a panicking run is a failed
//! evaluation; they are made before the report is written, so an interruption here resumes
//! like one in the search.

use optimizer::clutch::design::Design;
use optimizer::clutch::problem::{ClutchProblem, LiftoffTested, Traced};
use optimizer::evaluator::Evaluator;
use optimizer::problem::{FailureKind, Outcome, Problem, Unscreened};
use optimizer::search::SearchOutcome;

use super::Choice;
use crate::{Error, Result};

/// What the report shows besides the search's records.
pub(super) struct ReportRuns {
    /// The baseline's run with its time history (`None`: the run did not start).
    pub baseline_run: Option<(Design, model::engine::RunResult)>,
    /// The recommendation's run with its time history (`None`: no recommendation, or the run
    /// did not start).
    pub recommended_run: Option<(Design, model::engine::RunResult)>,
    /// The engine's lift-off test of the baseline, then of the recommendation (a design whose
    /// test failed is left out).
    pub liftoff: Vec<(Design, model::engine::LiftoffResult)>,
    /// The source study's own designs ([`study_design_specs`]), in order: SPEC, design and
    /// outcome (the search's where it simulated the design, else a full run here).
    pub study_designs: Vec<(String, Design, Outcome)>,
}

/// Makes the report's runs through evaluators sharing `evaluator`'s cache, pool and
/// interruption flag (their warnings are printed: the search's and the analyses' were).
pub(super) fn report_runs(
    evaluator: &Evaluator<'_, ClutchProblem>,
    outcome: &SearchOutcome<Design>,
    choice: &Choice,
) -> Result<ReportRuns> {
    let problem = evaluator.problem();
    let traced = Traced::new(problem);
    let mut to_trace = vec![choice.baseline_design.clone()];
    to_trace.extend(
        choice
            .chosen_idx
            .map(|ci| outcome.records[ci].record.design.clone()),
    );
    let traced_records = evaluate(evaluator, &traced, &to_trace)?;
    let tested = evaluate(evaluator, &LiftoffTested::new(problem), &to_trace)?;
    let liftoff = to_trace
        .iter()
        .zip(tested)
        .filter_map(|(d, o)| LiftoffTested::result(&o).map(|r| (d.clone(), r)))
        .collect();
    let mut runs = to_trace
        .iter()
        .zip(&traced_records)
        .map(|(d, o)| Traced::run(o).map(|r| (d.clone(), r)));
    let baseline_run = runs.next().flatten();
    let recommended_run = runs.next().flatten();
    Ok(ReportRuns {
        baseline_run,
        recommended_run,
        liftoff,
        study_designs: study_designs(evaluator, outcome)?,
    })
}

/// The source study's own designs: every count of every named long type in the tool's
/// default layout, then the study's mixes (SPECs the problem cannot read are left out).
fn study_design_specs(problem: &ClutchProblem) -> Vec<(String, Design)> {
    let study = &problem.setup.study;
    let sectors = study.clutch.sectors.max(1);
    let mut specs = Vec::new();
    for t in &study.types {
        for per in &study.space.long_per_sector {
            specs.push(format!("{}{}", per * sectors, t.name));
        }
    }
    specs.extend(study.space.mixed.iter().map(|m| m.name.clone()));
    specs
        .into_iter()
        .filter_map(|spec| Some((spec.clone(), problem.parse_design(&spec).ok()?)))
        .collect()
}

/// The outcomes of the study's own designs: the search's evaluation where it simulated the
/// design, else a full run (no screening: the report's prediction table shows the run of a
/// screened-out design too).
fn study_designs(
    evaluator: &Evaluator<'_, ClutchProblem>,
    outcome: &SearchOutcome<Design>,
) -> Result<Vec<(String, Design, Outcome)>> {
    let problem = evaluator.problem();
    let specs = study_design_specs(problem);
    let searched: Vec<Option<Outcome>> = specs
        .iter()
        .map(|(_, design)| {
            outcome
                .records
                .iter()
                .map(|r| &r.record)
                .find(|r| &r.design == design && r.outcome.objectives.is_some())
                .map(|r| r.outcome.clone())
        })
        .collect();
    let missing: Vec<Design> = specs
        .iter()
        .zip(&searched)
        .filter(|(_, s)| s.is_none())
        .map(|((_, d), _)| d.clone())
        .collect();
    let mut run = evaluate(evaluator, &Unscreened::new(problem), &missing)?.into_iter();
    Ok(specs
        .into_iter()
        .zip(searched)
        .map(|((spec, design), s)| {
            let o = s
                .or_else(|| run.next())
                .unwrap_or_else(|| Outcome::failed(FailureKind::Invalid, "internal: no outcome"));
            (spec, design, o)
        })
        .collect())
}

/// `designs` of `problem` (a view of the evaluator's problem) through an evaluator sharing
/// `evaluator`'s cache, pool and flag; the outcomes in input order.
fn evaluate<P: Problem<Design = Design>>(
    evaluator: &Evaluator<'_, ClutchProblem>,
    problem: &P,
    designs: &[Design],
) -> Result<Vec<Outcome>> {
    if designs.is_empty() {
        return Ok(Vec::new());
    }
    let ev = Evaluator::with_pool(
        problem,
        evaluator.cache().cloned(),
        evaluator.pool().clone(),
    )
    .with_interrupt(evaluator.interrupt_flag().clone());
    let records = ev.evaluate(designs).map_err(|e| {
        Error::Interrupted(format!(
            "interrupted while running the report's designs ({e}); everything completed is in the cache — run the same command again to resume"
        ))
    })?;
    for w in ev.warnings() {
        eprintln!("optimize: warning: {w}");
    }
    Ok(records.into_iter().map(|r| r.outcome).collect())
}
