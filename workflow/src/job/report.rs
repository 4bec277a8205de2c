//! The report: its input (plain data for `reports`: tables of the evaluations and the statics,
//! traces, the calibration and the recommendation, with the summary, from which the report
//! reads the analyses), the files it writes, and the job's answer ([`JobReport`]).

use std::path::PathBuf;

use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::evaluator::Source;
use optimizer::problem::Outcome;
use reports::input as ri;

use super::Results;
use super::convert::{
    margins, objective_residual_max, objectives_of, run_summary, slots_text, why_not_feasible,
};
use super::recommendation::recommend;
use super::summary::summary;
use super::text::{constraint_label, metric_label, rule_text};
use crate::shared::statics::{StaticsReport, TypeStaticsRow};
use crate::{Error, Result};

/// What the main job answers: where its results set is, the typed content of its
/// `summary.json` (the recommendation, its reasons and the analyses) and, without a feasible
/// design, the constraints that bound the evaluated designs.
#[derive(Debug, Clone)]
pub struct JobReport {
    /// The results folder (report.html, summary.json, tables, plots).
    pub out_dir: PathBuf,
    /// The files written, with their paths.
    pub files: Vec<PathBuf>,
    /// What `summary.json` holds.
    pub summary: reports::schema::Summary,
    /// Without a feasible design: each constraint that binds an evaluated design, with the
    /// number of designs it binds and its worst margin (name order). Empty otherwise.
    pub binding_constraints: Vec<BindingConstraint>,
}

/// A constraint that keeps evaluated designs infeasible (see [`JobReport`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BindingConstraint {
    /// The constraint's name (`study::CONSTRAINT_NAMES`).
    pub name: String,
    /// Designs it binds.
    pub designs: usize,
    /// Its worst relative margin among them (< 0).
    pub worst_margin: f64,
}

impl JobReport {
    /// Whether the job found a feasible design to recommend.
    pub fn has_recommendation(&self) -> bool {
        self.summary.recommended.is_some()
    }
}

/// Step 4: writes the report (summary.json, tables, plots, report.md/.html) into `out_dir`;
/// returns what it recommends.
pub(super) fn write(r: &Results<'_>, out: &reports::OutputDir) -> Result<JobReport> {
    let out_dir = out.path();
    let outcome = r.outcome;
    let mut rec = recommend(r);
    let mut summary = summary(r, rec.entry.take());
    summary.published_choice = super::published::published_choice(r)?;
    let input = report_input(r, rec, summary)?;
    let written = reports::write_set(&input, out).map_err(|cause| Error::Output {
        context: "writing the results".into(),
        cause,
    })?;
    for s in &written.skipped_plots {
        eprintln!("optimize: plot {} skipped: {}", s.file_name, s.reason);
    }
    for w in &written.warnings {
        eprintln!("optimize: warning: {w}");
    }
    let mut binding_constraints = Vec::new();
    if input.summary.recommended.is_none() {
        let mut worst: std::collections::BTreeMap<String, (usize, f64)> = Default::default();
        for r in &outcome.records {
            if let Some(bc) = r.record.outcome.binding_constraint().filter(|c| !c.ok) {
                let e = worst.entry(bc.name.clone()).or_insert((0, f64::INFINITY));
                e.0 += 1;
                e.1 = e.1.min(bc.margin);
            }
        }
        binding_constraints = worst
            .into_iter()
            .map(|(name, (designs, worst_margin))| BindingConstraint {
                name,
                designs,
                worst_margin,
            })
            .collect();
    }
    Ok(JobReport {
        out_dir: out_dir.to_path_buf(),
        files: written.files,
        summary: input.summary,
        binding_constraints,
    })
}

/// Traces of the baseline and the recommendation (run with a time history through the
/// evaluator, see [`super::runs`]), and the recommendation's strength check read from the same
/// run the force plot shows.
fn traces(r: &Results<'_>) -> (Vec<ri::Trace>, Option<ri::StrengthCheck>) {
    let problem = r.job.problem;
    let mut traces = Vec::new();
    let mut strength = None;
    if let Some((d, run)) = &r.runs.baseline_run
        && let Some(t) = trace_of("baseline", d, run)
    {
        traces.push(t);
    }
    if let Some((d, run)) = &r.runs.recommended_run
        && let Some(t) = trace_of(&problem.short_spec(d), d, run)
    {
        strength = Some(strength_check(problem, &t.label, run));
        traces.push(t);
    }
    (traces, strength)
}

/// What the strength check reads and the force plot shows, in words.
pub(super) const CHECKED_FORCE: &str =
    "elastic (Hertz) part of the inner contact's normal force, contact damping excluded";

/// The Hertz strength check of one run, per loaded sprag: the peak of the force the check
/// reads ([`CHECKED_FORCE`]), the pressure the engine computed at it, and the margin
/// `1 − p0_max / limit` as `optimizer::clutch::problem` computes it.
fn strength_check(
    problem: &ClutchProblem,
    design: &str,
    run: &model::engine::RunResult,
) -> ri::StrengthCheck {
    let limit_pa = problem.setup.study.constraints.hertz_limit_pa;
    let sprags: Vec<ri::SpragStrength> = run
        .sprags
        .iter()
        .filter(|s| s.peak_elastic_force_n > 0.0)
        .map(|s| ri::SpragStrength {
            slot: s.slot,
            type_name: s.type_name.clone(),
            peak_force_n: s.peak_elastic_force_n,
            p0_mpa: s.peak_elastic_pressure_pa * 1e-6,
            peak_total_force_n: s.peak_normal_force_n,
        })
        .collect();
    let p_max = run
        .sprags
        .iter()
        .map(|s| s.peak_elastic_pressure_pa)
        .fold(f64::NAN, f64::max);
    ri::StrengthCheck {
        design: design.to_string(),
        force: CHECKED_FORCE.to_string(),
        limit_mpa: limit_pa * 1e-6,
        margin: 1.0 - p_max / limit_pa,
        sprags,
    }
}

/// What decided the rule's choice and the model's resolution (`None`: no recommendation).
fn decision_basis(r: &Results<'_>) -> Option<ri::DecisionBasis> {
    use optimizer::rule::Criterion;
    let problem = r.job.problem;
    let outcome = r.outcome;
    let choice = &r.choice;
    let (sel, ci) = (choice.selection.as_ref()?, choice.chosen_idx?);
    let spec_of = |i: usize| problem.short_spec(&outcome.records[i].record.design);
    let o = &outcome.records[ci].record.outcome;
    let residual_max = r
        .calibration
        .as_ref()
        .and_then(|(v, _)| objective_residual_max(v, &choice.names));
    let ranking_objective = match &r.job.rule.criterion {
        Criterion::Lexicographic { order, .. } => order.first().cloned(),
        Criterion::MinObjective { objective } => Some(objective.clone()),
        _ => None,
    }
    .or_else(|| choice.names.first().cloned())
    .unwrap_or_default();
    Some(ri::DecisionBasis {
        decided_by: super::text::decision_sentence(
            &sel.explanation.decided_by,
            sel.runner_up.map(spec_of).as_deref(),
        ),
        tolerance_rel: choice.eps,
        ranking_objective,
        objectives: choice.names.clone(),
        engine_rtol: problem.solver.rtol,
        calibration_residual_max: residual_max.as_ref().map(|(v, _)| *v),
        calibration_residual_quantity: residual_max.as_ref().map(|(_, n)| metric_label(n)),
        closest_constraint: o.binding_constraint().map(|c| ri::ClosestConstraint {
            key: c.name.clone(),
            name: constraint_label(&c.name),
            margin: c.margin,
            detail: c.reason.clone(),
        }),
    })
}

/// The rows of evaluations.parquet / .csv, in the search's record order.
fn evaluation_rows(r: &Results<'_>) -> Vec<ri::EvaluationRow> {
    let problem = r.job.problem;
    let outcome = r.outcome;
    let names = &r.choice.names;
    // Tables.
    let front_set: std::collections::BTreeSet<usize> = outcome.front.iter().copied().collect();
    outcome
        .records
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let o = &r.record.outcome;
            let d = &r.record.design;
            ri::EvaluationRow {
                design: problem.short_spec(d),
                types: d.long_types().join("+"),
                slots: slots_text(d),
                long_count: d.long_count() as u32,
                difference_mm: o.metrics.get("difference_mm").copied().unwrap_or(0.0),
                feasible: o.is_feasible(),
                failed: o.is_failed(),
                reason: why_not_feasible(o),
                binding_constraint: o.binding_constraint().map(|c| c.name.clone()),
                source: match r.record.source {
                    Source::Simulated => ri::EvaluationSource::Simulated,
                    Source::Cache => ri::EvaluationSource::Cache,
                    Source::Screened => ri::EvaluationSource::Screened,
                },
                on_front: front_set.contains(&i),
                objectives: if o.is_feasible() || o.objectives.is_some() {
                    objectives_of(o, names)
                } else {
                    None
                },
                max_speed_difference_rad_s: o.metrics.get("max_speed_difference_rad_s").copied(),
                margins: margins(o),
            }
        })
        .collect()
}

/// The calibration's objective, optimiser, fitted parameters, residuals, identifiability and
/// leave-one-type-out checks, from its sidecar.
fn calibration_info(r: &Results<'_>) -> Option<ri::CalibrationInfo> {
    let calibration = &r.calibration;
    calibration.as_ref().map(|(v, _)| {
        let id = &v.identifiability;
        ri::CalibrationInfo {
            objective: v.objective.clone(),
            optimiser: v.optimiser.clone(),
            parameters: v
                .fitted
                .iter()
                .map(|p| ri::CalibrationParameter {
                    value: p.value,
                    unit: reports::labels::unit_of_key(&p.name),
                    name: p.name.clone(),
                    bounds: Some((p.lower, p.upper)),
                    at_bound: p.at_bound.clone(),
                    relative_std: p.relative_std,
                })
                .collect(),
            residuals: v
                .residuals
                .iter()
                .map(|r| ri::Residual {
                    unit: if r.name.starts_with("baseline.") {
                        reports::labels::unit_of_key(&r.name)
                    } else {
                        "change against the baseline".to_string()
                    },
                    name: r.name.clone(),
                    target: r.target,
                    model: r.model,
                    relative: r.residual,
                })
                .collect(),
            degrees_of_freedom: Some(v.degrees_of_freedom),
            identifiability: Some(format!(
                "singular values of the weighted residuals' Jacobian in ln p {}, condition number {:.3e}",
                id.singular_values
                    .iter()
                    .map(|s| format!("{s:.3e}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                id.condition_number
            )),
            leave_one_out: v
                .leave_one_type_out
                .iter()
                .flat_map(|l| l.predicted.iter())
                .map(|r| ri::LeaveOneOutRow {
                    name: r.name.clone(),
                    study_change: r.target,
                    predicted_change: r.model,
                })
                .collect(),
        }
    })
}

/// The report's input: plain data for `reports`.
fn report_input(
    r: &Results<'_>,
    rec: super::recommendation::Recommended,
    summary: reports::schema::Summary,
) -> Result<ri::ReportInput> {
    let job = &r.job;
    let (problem, study, rule, seed) = (job.problem, job.study, job.rule, job.seed);
    let outcome = r.outcome;
    let choice = &r.choice;
    let (baseline_design, chosen_idx) = (&choice.baseline_design, choice.chosen_idx);
    let base_o = choice
        .baseline_idx
        .map(|i| &outcome.records[i].record.outcome);
    let calibration = &r.calibration;
    let statics_v = crate::shared::statics::statics_report(&problem.setup)?;
    let statics = statics_v.types.clone();
    let evaluations = evaluation_rows(r);
    let (traces, strength) = traces(r);
    let calibration_info = calibration_info(r);
    let (why, rec_summary) = (rec.why, rec.summary);
    let reference = reference_rows(study, base_o, &statics_v, calibration.as_ref());
    Ok(ri::ReportInput {
        study: ri::StudyInfo {
            name: study.name.clone(),
            description: study.description.clone(),
            file: study.file.display().to_string(),
            unit_reading: crate::shared::units_note(study.unit_reading),
            strategy: super::text::strategy_text(&summary.strategy),
            seed,
            rule: rule_text(rule),
            assumptions: assumptions(problem),
            calibration: calibration_info,
        },
        statics,
        rated_overrun_speed_rad_s: study.constraints.rated_overrun_speed_rad_s,
        evaluations,
        pareto: outcome.front.clone(),
        baseline: base_o.map(|b| run_summary(problem, baseline_design, b)),
        recommended: rec_summary,
        recommendation: chosen_idx.map(|ci| {
            let o = &outcome.records[ci].record.outcome;
            ri::Recommendation {
                design: problem.short_spec(&outcome.records[ci].record.design),
                why: why.clone(),
                margins: margins(o),
            }
        }),
        traces,
        reference,
        liftoff_tests: liftoff_tests(r),
        study_designs: study_designs(r),
        decision: decision_basis(r),
        strength,
        summary,
    })
}

/// The report's time history of one run (`None` without a recorded trace).
pub(super) fn trace_of(
    label: &str,
    design: &Design,
    run: &model::engine::RunResult,
) -> Option<ri::Trace> {
    let t = run.trace.as_ref()?;
    let n = design.slot_types.len();
    Some(ri::Trace {
        label: label.to_string(),
        time_s: t.points.iter().map(|p| p.t_s).collect(),
        inner_speed_rad_s: t.points.iter().map(|p| p.omega_inner_rad_s).collect(),
        outer_speed_rad_s: t.points.iter().map(|p| p.omega_outer_rad_s).collect(),
        outer_accel_rad_s2: t.points.iter().map(|p| p.outer_accel_rad_s2).collect(),
        // The force the strength check reads, so that the plot and the check agree.
        sprag_normal_force_n: (0..n)
            .map(|k| {
                t.points
                    .iter()
                    .map(|p| p.elastic_force_n.get(k).copied().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect(),
        force: CHECKED_FORCE.to_string(),
        sprag_peak_force_n: (0..n)
            .map(|k| {
                run.sprags
                    .iter()
                    .find(|s| s.slot == k)
                    .map_or(f64::NAN, |s| s.peak_elastic_force_n)
            })
            .collect(),
        sprag_types: design.slot_types.clone(),
        sprag_long: design
            .slot_types
            .iter()
            .map(|t| t != optimizer::clutch::design::BASELINE)
            .collect(),
    })
}

/// The engine's lift-off test of the baseline and the recommended design (for the report; run
/// through the evaluator, see [`super::runs`]).
fn liftoff_tests(r: &Results<'_>) -> Vec<ri::LiftoffTestRow> {
    let problem = r.job.problem;
    r.runs
        .liftoff
        .iter()
        .map(|(d, t)| ri::LiftoffTestRow {
            design: problem.short_spec(d),
            releases: t
                .releases
                .iter()
                .map(|s| (s.slot, s.type_name.clone(), s.speed_rad_s))
                .collect(),
        })
        .collect()
}

/// The source study's own designs for the report's prediction table (their outcomes are made
/// through the evaluator, see [`super::runs`]).
fn study_designs(r: &Results<'_>) -> Vec<ri::StudyDesignRow> {
    r.runs
        .study_designs
        .iter()
        .map(|(spec, design, o)| {
            let obj = |k: &str| o.metrics.get(k).copied();
            let note = o.failure_message().map(str::to_owned).unwrap_or_else(|| {
                o.constraints
                    .iter()
                    .filter(|c| !c.ok)
                    .map(|c| c.name.clone())
                    .collect::<Vec<_>>()
                    .join(", ")
            });
            ri::StudyDesignRow {
                design: spec.clone(),
                explicit: design.explicit_spec(),
                response_time_s: obj("response_time_s"),
                engagement_time_s: obj("engagement_time_s"),
                peak_accel_rad_s2: obj("peak_accel_rad_s2"),
                feasible: o.is_feasible(),
                note,
            }
        })
        .collect()
}

/// The assumptions the report states (study text, speed scale, calibration).
fn assumptions(problem: &ClutchProblem) -> Vec<String> {
    let e = &problem.engine;
    let p = &problem.setup.params;
    let declared_treq = problem
        .setup
        .study
        .constraints
        .required_engagement_torque_n_m
        .is_some();
    vec![
        "Contact is gated by speed (engine v4): each sprag is lifted, rubbing, wedged, at its limit or popped over by its own centrifugal lift-off moment balance (spring, gravity at its own phase — slot angle plus cage angle —, centrifugal at the cage's speed, the cage's Euler term); nothing is averaged over a type. The cage is one body: it rides with the outer ring until a sprag wedges, then rolls with the wedged sprags, and its pocket pushes an unloaded sprag onto the race once the most wound-up sprag leads it by the pocket free play, so a sprag can join while the rings slip and meet their relative speed.".into(),
        format!("Speed scale: {}.", crate::shared::speed_scale_note(problem)),
        start_angle_note(&problem.scenario),
        "Sprags in contact are reduced quasi-statically (contact modes ~100 kHz vs ring mode tens of Hz); ring bending is coupled between the loaded sprags at their slot angles; rings are rigid bodies; explicit Dormand–Prince 5(4) with event location.".into(),
        format!("Calibrated ({} reading, the run's speed scale) on the baseline engagement and the study's per-type long-sprag averages (20 targets, six global physical unknowns within stated ranges; see the calibration section for residuals, degrees of freedom and identifiability): I_o = {:.4e} kg·m², T_L = {:.3} N·m, T_m = {:.3} N·m, baseline critical speed ω_c0 = {:.1} rad/s, contact viscous time τ = {:.3e} s, pocket free play {:.3} rad; I_i = {:.2e} kg·m² and the cage inertia {:.1e} kg·m² assumed.", problem.setup.study.unit_reading.tag(), e.outer_inertia_kg_m2, e.load_torque_n_m, e.motor_torque_n_m, e.baseline_critical_speed_rad_s, e.contact_viscous_time_s, e.pocket_free_play_rad, e.inner_inertia_kg_m2, e.cage_inertia_kg_m2),
        format!("Contact damping from material constants: N = N_el (1 + 1.5 α ẋ) + τ k ẋ, Hunt–Crossley α = {} s/m (steel 0.08–0.32) and the lubricated contact's viscous retardation time τ; the lock-up tolerance and dwell only read the run (they never enter the equations). A set that popped over drops back to its touch attitude when the slip ends (its elastic energy is lost in the flip).", e.contact_damping_s_per_m),
        format!("Lift budget B = take-up of 15 baseline sprags at the design torque (the study's static table is the loaded limit state); installed attitude follows from it. Ring sizes assumed: outer ring outer radius {:.1} mm, inner ring bore {:.1} mm, width {:.2} mm.", p.rings.outer_ring_outer_radius_m * 1e3, p.rings.inner_ring_bore_radius_m * 1e3, p.rings.ring_width_m * 1e3),
        if declared_treq {
            format!("Required engagement torque (long sprags alone) = {:.2} N·m, declared in the study.", p.load.required_engagement_torque_n_m)
        } else {
            format!("Required engagement torque (long sprags alone) = {:.2} N·m, the ring equations' locked clutch torque (T_m I_o + T_L I_i)/(I_i + I_o) of the calibrated engine.", p.load.required_engagement_torque_n_m)
        },
        format!("Lift-off: centrifugal lever {:.0} µm and spring preload deflection {:.0}° assumed; spring and gravity moments calibrated to the baseline band, the spring then scaled to the run's speed scale.", p.liftoff.centrifugal_lever_m * 1e6, p.liftoff.spring_preload_deflection_deg),
        match p.liftoff.wear_scope {
            model::params::WearScope::All => "Wear: every type must lift off below the rated overrun speed (on the run's speed scale).".to_string(),
            model::params::WearScope::Short => "Wear: the short (baseline) sprags must lift off below the rated overrun speed; longer types keep inner-race contact there by design and rub (named in the check's detail).".to_string(),
        },
    ]
}

/// How the run's start angle (gravity's phase at t = 0) is treated, for the assumptions.
fn start_angle_note(scenario: &model::engine::Scenario) -> String {
    let from = scenario.initial_outer_angle_rad;
    if scenario.start_angles <= 1 {
        format!(
            "Start angle: every layout runs once, from an outer-ring angle of {from:.2} rad (scenario.start_angles = 1). A layout that a turn of the ring by one sector leaves unchanged engages alike from any angle; the figures of any other layout hang on this one angle, which a real clutch does not choose."
        )
    } else {
        format!(
            "Start angle: gravity's phase at the start of the run is not controlled in a real clutch. A layout that a turn of the ring by one sector leaves unchanged engages alike from any angle (gravity cancels in each type's set) and runs once, from {from:.2} rad; any other layout runs from {} start angles evenly spaced over a revolution and is judged at its worst in each objective and constraint.",
            scenario.start_angles
        )
    }
}

/// The study's published figures against the model's: those the study file states (the
/// baseline's limit wedge angles and design tangential force, `[clutch]`) and the calibration
/// targets of the included parameter file (against the baseline run of this study). Nothing
/// here is a constant of one study.
fn reference_rows(
    study: &optimizer::study::Study,
    base: Option<&Outcome>,
    statics: &StaticsReport,
    calibration: Option<&(model::calibration::CalibrationRecord, PathBuf)>,
) -> Vec<ri::ReferenceComparison> {
    let b = |k: &str| base.and_then(|o| o.metrics.get(k).copied());
    // The baseline type's statics (the first of the catalogue); a non-finite value is absent.
    let st = statics.types.first();
    let s = |field: fn(&TypeStaticsRow) -> f64| st.map(field).filter(|x| x.is_finite());
    let row = |q: &str, study: f64, model: Option<f64>, unit: &str, note: String| {
        ri::ReferenceComparison {
            quantity: q.to_string(),
            study_value: study,
            model_value: model,
            unit: unit.to_string(),
            note,
        }
    };
    let file = study.file.display().to_string();
    let c = &study.clutch;
    let mut rows = vec![
        row(
            "inner wedge angle V (baseline, limit state)",
            c.limit_inner_wedge_angle_rad.to_degrees(),
            s(|t| t.inner_wedge_angle_deg),
            "deg",
            format!("{file} [clutch]; the geometry is derived from it"),
        ),
        row(
            "outer wedge angle W (baseline, limit state)",
            c.limit_outer_wedge_angle_rad.to_degrees(),
            s(|t| t.outer_wedge_angle_deg),
            "deg",
            format!("{file} [clutch]"),
        ),
        row(
            "design tangential force N_i tan V per sprag",
            c.design_tangential_force_n,
            s(|t| t.inner_normal_force_n)
                .zip(s(|t| t.inner_wedge_angle_deg))
                .map(|(n, v)| n * v.to_radians().tan()),
            "N",
            format!("{file} [clutch], at the design torque"),
        ),
    ];
    if let Some((v, path)) = calibration {
        for r in &v.residuals {
            // The baseline's targets only: a type's target is a change, not a baseline value.
            let Some(name) = r.name.strip_prefix("baseline.") else {
                continue;
            };
            // The calibration names the engine's metric; the study's outcome its objective.
            let metric = match name {
                "peak_outer_accel_rad_s2" => "peak_accel_rad_s2",
                other => other,
            };
            let model = b(metric).or_else(|| (name == "rebond_speed_rad_s").then_some(r.model));
            rows.push(row(
                &format!("{} (baseline)", metric_label(metric)),
                r.target,
                model,
                &reports::labels::unit_of_key(name),
                format!(
                    "calibration target ({}), {}",
                    path.display(),
                    if b(metric).is_some() {
                        "baseline run of this study"
                    } else {
                        "the calibration's baseline run (not an objective of this study)"
                    }
                ),
            ));
        }
    }
    rows
}
