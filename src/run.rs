//! The main job: statics, design search, recommendation, robustness and the report.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use optimizer::cache::Cache;
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::clutch::space;
use optimizer::evaluator::{Evaluator, Source};
use optimizer::pareto::ReferencePoint;
use optimizer::problem::{Outcome, Problem};
use optimizer::robustness::{self, RobustnessSettings};
use optimizer::rule::{Candidate, SelectionRule};
use optimizer::search::{Executor, SearchError, SearchOutcome, Strategy, SurrogateSettings};
use optimizer::surrogate::Acquisition;
use reports::input as ri;

use crate::commands::{self, RunArgs};

/// Set by the SIGINT handler; the evaluator stops starting new work when it is set.
fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    // A second Ctrl-C while finishing in-flight work ends the process at once (the cache is
    // still consistent: every entry is written atomically).
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("optimize: interrupted — finishing in-flight evaluations and flushing the cache");
    });
    flag
}

/// The main job stopped on SIGINT: what was completed is in the cache and running the same
/// command again resumes. `main` exits with 130 (the shell's code for SIGINT) for this error.
#[derive(Debug)]
pub struct Interrupted(String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

/// The search strategy the study declares, with the command line's overrides.
pub fn strategy(problem: &ClutchProblem, args: &RunArgs) -> Result<Strategy> {
    let s = &problem.setup.study.search;
    let name = args.strategy.clone().unwrap_or_else(|| s.strategy.clone());
    Ok(match name.as_str() {
        "exhaustive" => Strategy::Exhaustive,
        _ => Strategy::Surrogate(SurrogateSettings {
            budget: s.budget,
            initial: s.initial,
            batch: s.batch,
            seed: args.seed.unwrap_or(s.seed),
            acquisition: if s.acquisition == "ehvi" {
                Acquisition::Ehvi
            } else {
                Acquisition::Parego
            },
            ..SurrogateSettings::default()
        }),
    })
}

/// The study's declared rule.
pub fn rule(problem: &ClutchProblem) -> Result<SelectionRule> {
    let study = &problem.setup.study;
    let rule: SelectionRule = toml::Value::Table(study.rule.clone())
        .try_into()
        .map_err(|e| {
            anyhow::anyhow!(
                "{}",
                study.problem_at(
                    "rule",
                    format!("invalid selection rule: {}", e.message().trim())
                )
            )
        })?;
    rule.validate(&problem.objective_names())
        .map_err(|e| anyhow::anyhow!("{}", study.problem_at("rule", e.to_string())))?;
    Ok(rule)
}

/// Designs within `eps` (relative) of the front in every objective: the pool the declared rule
/// chooses from. Differences below the rule's own tolerance are treated as indistinguishable
/// (an ε-approximate Pareto set), so a design marginally dominated by a front member stays a
/// candidate; with `eps = 0` this is the front itself.
pub fn near_front(objectives: &[Option<Vec<f64>>], front: &[usize], eps: f64) -> Vec<usize> {
    (0..objectives.len())
        .filter(|&i| {
            let Some(x) = &objectives[i] else {
                return false;
            };
            front.iter().any(|&f| {
                objectives[f]
                    .as_ref()
                    .is_some_and(|fv| x.iter().zip(fv).all(|(xj, fj)| *xj <= fj + eps * fj.abs()))
            })
        })
        .collect()
}

fn rule_tolerance(rule: &SelectionRule) -> f64 {
    match &rule.criterion {
        optimizer::rule::Criterion::Lexicographic { tolerance_rel, .. } => *tolerance_rel,
        _ => 0.0,
    }
}

fn objectives_of(o: &Outcome, names: &[String]) -> Option<ri::Objectives> {
    let get = |n: &str| o.metrics.get(n).copied();
    let _ = names;
    Some(ri::Objectives {
        peak_accel_rad_s2: get("peak_accel_rad_s2")?,
        engagement_time_s: get("engagement_time_s")?,
        response_time_s: get("response_time_s").unwrap_or(f64::NAN),
    })
}

fn margins(o: &Outcome) -> Vec<ri::Margin> {
    o.constraints
        .iter()
        .map(|c| ri::Margin {
            constraint: c.name.clone(),
            margin: c.margin,
        })
        .collect()
}

fn slots_text(d: &Design) -> String {
    d.long_slots()
        .iter()
        .map(|s| s.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn run_summary(problem: &ClutchProblem, d: &Design, o: &Outcome) -> ri::RunSummary {
    ri::RunSummary {
        design: commands::short_spec(problem, d),
        types: d.long_types().join("+"),
        slots: slots_text(d),
        objectives: objectives_of(o, &problem.objective_names()),
        max_speed_difference_rad_s: o.metrics.get("max_speed_difference_rad_s").copied(),
    }
}

fn trace_of(label: &str, design: &Design, run: &model::engine::RunResult) -> Option<ri::Trace> {
    let t = run.trace.as_ref()?;
    let n = design.slot_types.len();
    Some(ri::Trace {
        label: label.to_string(),
        time_s: t.points.iter().map(|p| p.t_s).collect(),
        inner_speed_rad_s: t.points.iter().map(|p| p.omega_inner_rad_s).collect(),
        outer_speed_rad_s: t.points.iter().map(|p| p.omega_outer_rad_s).collect(),
        outer_accel_rad_s2: t.points.iter().map(|p| p.outer_accel_rad_s2).collect(),
        sprag_normal_force_n: (0..n)
            .map(|k| t.points.iter().map(|p| p.normal_force_n[k]).collect())
            .collect(),
        sprag_types: design.slot_types.clone(),
        sprag_long: design
            .slot_types
            .iter()
            .map(|t| t != optimizer::clutch::design::BASELINE)
            .collect(),
    })
}

/// Objective values as a JSON object.
fn objectives_json(o: &Outcome) -> serde_json::Value {
    serde_json::json!({
        "peak_accel_rad_s2": o.metrics.get("peak_accel_rad_s2"),
        "engagement_time_s": o.metrics.get("engagement_time_s"),
        "response_time_s": o.metrics.get("response_time_s"),
    })
}

fn pct(new: f64, old: f64) -> String {
    format!("{:+.1} %", 100.0 * (new / old - 1.0))
}

/// The main job. Returns the exit code (0 done, 1 no feasible design); an interrupted run
/// returns the error [`Interrupted`].
pub fn run(path: &Path, args: &RunArgs) -> Result<u8> {
    let (_study, setup) = commands::setup(path)?;
    let problem = ClutchProblem::new(setup).map_err(|e| anyhow::anyhow!("{e}"))?;
    let study = problem.setup.study.clone();
    let rule = rule(&problem)?;
    let strategy = strategy(&problem, args)?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&study.name));
    let cache = if args.no_cache {
        None
    } else {
        let dir = Cache::resolve_dir(args.cache_dir.as_deref());
        Some(Cache::open(&dir).with_context(|| format!("opening the cache {}", dir.display()))?)
    };
    let flag = interrupt_flag();
    let evaluator = Evaluator::new(&problem, cache, args.jobs)
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .with_interrupt(flag.clone())
        .with_progress(optimizer::progress::auto_progress(args.quiet));
    let candidates = space::candidates(&study);
    let log = |msg: &str| {
        if !args.quiet {
            eprintln!("optimize: {msg}");
        }
    };
    log(&format!(
        "study `{}`: {} candidate designs, strategy {}, unit reading {}",
        study.name,
        candidates.len(),
        match &strategy {
            Strategy::Exhaustive => "exhaustive".to_string(),
            Strategy::Surrogate(s) => format!("surrogate (budget {}, seed {})", s.budget, s.seed),
        },
        study.unit_reading.tag()
    ));
    let mut executor = Executor::new(&evaluator, &strategy).map_err(|e| anyhow::anyhow!("{e}"))?;
    if let Some(r) = &study.search.hypervolume_reference {
        executor = executor.with_reference(
            ReferencePoint::new(r.clone())
                .map_err(|e| anyhow::anyhow!("search.hypervolume_reference: {e}"))?,
        );
    }
    let outcome: SearchOutcome<Design> = match executor.run(&candidates) {
        Ok(o) => o,
        Err(SearchError::Interrupted(i)) => {
            return Err(Interrupted(format!(
                "interrupted after {} of {} evaluations; everything completed is in the cache — run the same command again to resume",
                i.completed, i.requested
            ))
            .into());
        }
        Err(e) => return Err(anyhow::anyhow!("{e}")),
    };
    for w in &outcome.warnings {
        eprintln!("optimize: warning: {w}");
    }
    let names = problem.objective_names();
    let objs: Vec<Option<Vec<f64>>> = outcome
        .records
        .iter()
        .map(|r| {
            r.record
                .outcome
                .is_feasible()
                .then(|| r.record.outcome.objectives.clone())
                .flatten()
        })
        .collect();
    let baseline_design = Design::baseline(study.clutch.sprag_count);
    let baseline_idx = outcome
        .records
        .iter()
        .position(|r| r.record.design == baseline_design);

    // The recommendation: the declared rule over the designs within its tolerance of the front.
    let pool = near_front(&objs, &outcome.front, rule_tolerance(&rule));
    let cands: Vec<Candidate<'_>> = pool
        .iter()
        .map(|&i| Candidate {
            id: i,
            objectives: objs[i].as_deref().unwrap_or(&[]),
            metrics: &outcome.records[i].record.outcome.metrics,
        })
        .collect();
    let reference = outcome
        .hypervolume
        .as_ref()
        .map(|h| h.reference_point.clone());
    let selection = if cands.is_empty() {
        None
    } else {
        Some(
            rule.select(&names, &cands, reference.as_ref())
                .map_err(|e| anyhow::anyhow!("rule: {e}"))?,
        )
    };

    // Robustness: the pool re-evaluated under perturbed unknowns (and weights), same rule.
    let robustness = match (&selection, study.search.robustness_samples) {
        (Some(_), n) if n > 0 => {
            let pool_designs: Vec<Design> = pool
                .iter()
                .map(|&i| outcome.records[i].record.design.clone())
                .collect();
            let settings = RobustnessSettings {
                samples: n,
                spread: study.search.robustness_spread,
                seed: args.seed.unwrap_or(study.search.seed),
                // The same ε-approximate front the recommendation was chosen from, so the
                // nominal sample reproduces it and `same_share` is about the recommended design.
                front_tolerance_rel: rule_tolerance(&rule),
                ..RobustnessSettings::default()
            };
            log(&format!(
                "robustness: {} samples of ±{:.0} % on the calibrated unknowns over {} designs",
                n,
                100.0 * settings.spread,
                pool_designs.len()
            ));
            let nominal_rule = rule.clone();
            match robustness::assess(
                &evaluator,
                &pool_designs,
                &nominal_rule,
                reference.as_ref(),
                &settings,
            ) {
                Ok(r) => Some((r, pool_designs)),
                Err(e) => {
                    eprintln!("optimize: warning: robustness not assessed: {e}");
                    None
                }
            }
        }
        _ => None,
    };
    // Warnings raised after the search (the robustness evaluations: corrupt cache entries,
    // failed cache writes); the search's own were printed above.
    for w in evaluator.warnings().iter().skip(outcome.warnings.len()) {
        eprintln!("optimize: warning: {w}");
    }
    if flag.load(Ordering::SeqCst) {
        return Err(Interrupted(
            "interrupted; everything completed is in the cache — run the same command again to resume"
                .to_owned(),
        )
        .into());
    }

    // Traces of the baseline and the recommendation (re-simulated with a time history).
    let chosen_idx = selection.as_ref().map(|s| s.chosen);
    let runner_idx = selection.as_ref().and_then(|s| s.runner_up);
    let mut traces = Vec::new();
    let (_, base_run) = problem.evaluate_run(&baseline_design, true);
    if let Some(r) = &base_run
        && let Some(t) = trace_of("baseline", &baseline_design, r)
    {
        traces.push(t);
    }
    if let Some(ci) = chosen_idx {
        let d = &outcome.records[ci].record.design;
        let (_, rec_run) = problem.evaluate_run(d, true);
        if let Some(r) = &rec_run
            && let Some(t) = trace_of(&commands::short_spec(&problem, d), d, r)
        {
            traces.push(t);
        }
    }

    // Tables.
    let front_set: std::collections::BTreeSet<usize> = outcome.front.iter().copied().collect();
    let evaluations: Vec<ri::EvaluationRow> = outcome
        .records
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let o = &r.record.outcome;
            let d = &r.record.design;
            ri::EvaluationRow {
                design: commands::short_spec(&problem, d),
                types: d.long_types().join("+"),
                slots: slots_text(d),
                long_count: d.long_count() as u32,
                difference_mm: o.metrics.get("difference_mm").copied().unwrap_or(0.0),
                feasible: o.is_feasible(),
                failed: o.is_failed(),
                reason: o.failure.clone().or_else(|| {
                    o.binding_constraint().filter(|c| !c.ok).map(|c| {
                        format!(
                            "{}: {}",
                            c.name,
                            o.detail["reasons"][&c.name].as_str().unwrap_or("violated")
                        )
                    })
                }),
                binding_constraint: o.binding_constraint().map(|c| c.name.clone()),
                source: match r.record.source {
                    Source::Simulated => ri::EvaluationSource::Simulated,
                    Source::Cache => ri::EvaluationSource::Cache,
                    Source::Screened => ri::EvaluationSource::Screened,
                },
                on_front: front_set.contains(&i),
                objectives: if o.is_feasible() || o.objectives.is_some() {
                    objectives_of(o, &names)
                } else {
                    None
                },
                max_speed_difference_rad_s: o.metrics.get("max_speed_difference_rad_s").copied(),
                margins: margins(o),
            }
        })
        .collect();

    // Statics.
    let statics_v = commands::statics_json(&problem.setup)?;
    let statics: Vec<ri::StaticsRow> = statics_v["types"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|t| {
            let f = |k: &str| t[k].as_f64().unwrap_or(f64::NAN);
            ri::StaticsRow {
                type_name: t["name"].as_str().unwrap_or("").to_string(),
                difference_mm: f("difference_mm"),
                inner_wedge_angle_deg: f("inner_wedge_angle_deg"),
                outer_wedge_angle_deg: f("outer_wedge_angle_deg"),
                inner_normal_force_n: f("inner_normal_force_n"),
                outer_normal_force_n: f("outer_normal_force_n"),
                p0_inner_mpa: f("p0_inner_mpa"),
                p0_outer_mpa: f("p0_outer_mpa"),
                ring_hoop_stress_mpa: f("ring_hoop_stress_mpa"),
                lift_needed_mm: f("lift_needed_mm"),
                lift_available_mm: f("lift_available_mm"),
                pce_margin: f("pce_margin"),
                min_long_count: t["min_long_count"].as_u64().map(|n| n as u32),
                liftoff_rad_s_min: f("liftoff_rad_s_min"),
                liftoff_rad_s_max: f("liftoff_rad_s_max"),
                constraints: t["constraints"]
                    .as_object()
                    .into_iter()
                    .flatten()
                    .map(|(k, c)| ri::ConstraintCheck {
                        name: k.clone(),
                        ok: c["ok"].as_bool().unwrap_or(false),
                        margin: c["margin"].as_f64().unwrap_or(f64::NAN),
                    })
                    .collect(),
            }
        })
        .collect();

    // Calibration info from the sidecar of the included parameter file.
    let calibration = study.includes.iter().find_map(|inc| {
        let text = std::fs::read_to_string(inc.with_extension("json")).ok()?;
        let v: serde_json::Value = serde_json::from_str(&text).ok()?;
        Some((v, inc.clone()))
    });
    let calibration_info = calibration.as_ref().map(|(v, _)| ri::CalibrationInfo {
        objective: v["objective"].as_str().unwrap_or("").to_string(),
        optimiser: v["optimiser"].as_str().unwrap_or("").to_string(),
        parameters: v["fitted"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|p| {
                let name = p["name"].as_str().unwrap_or("").to_string();
                let unit = name
                    .rsplit_once('_')
                    .map(|_| unit_of(&name))
                    .unwrap_or_default();
                ri::CalibrationParameter {
                    value: p["value"].as_f64().unwrap_or(f64::NAN),
                    name,
                    unit,
                }
            })
            .collect(),
        residuals: v["residuals"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|r| {
                let name = r["name"].as_str().unwrap_or("").to_string();
                ri::Residual {
                    unit: unit_of(&name),
                    name,
                    target: r["target"].as_f64().unwrap_or(f64::NAN),
                    model: r["model"].as_f64().unwrap_or(f64::NAN),
                    relative: r["relative"].as_f64().unwrap_or(f64::NAN),
                }
            })
            .collect(),
    });

    // Recommendation text.
    let base_o = baseline_idx.map(|i| &outcome.records[i].record.outcome);
    let mut why = Vec::new();
    let mut rec_summary = None;
    let mut rec_json = serde_json::Value::Null;
    let mut runner_up_spec = None;
    if let (Some(sel), Some(ci)) = (&selection, chosen_idx) {
        let rec = &outcome.records[ci].record;
        let o = &rec.outcome;
        let spec = commands::short_spec(&problem, &rec.design);
        why.push(format!(
            "Rule (declared in {} before the run): {}. It chooses among the {} feasible designs within its tolerance of the Pareto front (ε-approximate front, ε = {:.1} %).",
            study.file.display(),
            rule_text(&rule),
            pool.len(),
            100.0 * rule_tolerance(&rule)
        ));
        for st in &sel.explanation.stages {
            why.push(format!(
                "Stage `{}`: best {:.6}, threshold {:.6}, {} design(s) kept.",
                st.objective,
                st.best,
                st.threshold,
                st.survivors.len()
            ));
        }
        why.push(format!("Decided by: {:?}.", sel.explanation.decided_by));
        if let Some(b) = base_o {
            for n in ["peak_accel_rad_s2", "engagement_time_s", "response_time_s"] {
                if let (Some(x), Some(y)) = (o.metrics.get(n), b.metrics.get(n)) {
                    why.push(format!("{n}: {x:.6} vs baseline {y:.6} ({}).", pct(*x, *y)));
                }
            }
        }
        if let Some(bc) = o.binding_constraint() {
            why.push(format!(
                "Binding constraint: {} with margin {:.4} ({}).",
                bc.name,
                bc.margin,
                o.detail["reasons"][&bc.name].as_str().unwrap_or("")
            ));
        }
        if let Some(ri_) = runner_idx {
            let ru = &outcome.records[ri_].record;
            let rs = commands::short_spec(&problem, &ru.design);
            why.push(format!(
                "Runner-up: {rs} (peak {:.1} rad/s², engagement {:.5} s, {} long sprags).",
                ru.outcome
                    .metrics
                    .get("peak_accel_rad_s2")
                    .copied()
                    .unwrap_or(f64::NAN),
                ru.outcome
                    .metrics
                    .get("engagement_time_s")
                    .copied()
                    .unwrap_or(f64::NAN),
                ru.design.long_count()
            ));
            runner_up_spec = Some(rs);
        }
        if let Some((r, designs)) = &robustness {
            let valid = r.samples - r.no_feasible;
            why.push(format!(
                "Robustness: with the {} calibrated unknowns perturbed by up to ±{:.0} % ({} seeded samples), the rule recommends {} again in {} of the {} samples that describe a working clutch{}; {} samples have no feasible design at all (their perturbed free play exceeds the sprag's geometric range).",
                r.perturbation_names.len(),
                100.0 * r.spread,
                r.samples,
                commands::short_spec(&problem, &designs[r.nominal]),
                r.same,
                valid,
                if r.alternatives.is_empty() { String::new() } else { format!(" (alternatives: {})", r.alternatives.iter().map(|a| format!("{} ×{}", commands::short_spec(&problem, &designs[a.front_index]), a.count)).collect::<Vec<_>>().join(", ")) },
                r.no_feasible
            ));
        }
        if !front_set.contains(&ci) {
            why.push("The recommendation is within the rule's tolerance of the front but not on the strict front: a front design is better by less than the tolerance, which is below the model's resolution (calibration residuals up to 13 %).".to_string());
        }
        rec_summary = Some(run_summary(&problem, &rec.design, o));
        rec_json = serde_json::json!({
            "design": spec,
            "explicit": rec.design.explicit_spec(),
            "types": rec.design.long_types(),
            "slots": rec.design.long_slots(),
            "long_count": rec.design.long_count(),
            "objectives": objectives_json(o),
            "margins": o.constraints.iter().map(|c| (c.name.clone(), serde_json::json!(c.margin))).collect::<serde_json::Map<_, _>>(),
            "why": why,
            "runner_up": runner_up_spec,
            "on_strict_front": front_set.contains(&ci),
        });
    }
    let robustness_json = robustness.as_ref().map(|(r, designs)| {
        serde_json::json!({
            "nominal": commands::short_spec(&problem, &designs[r.nominal]),
            "samples": r.samples,
            "spread": r.spread,
            "perturbed": r.perturbation_names,
            "same_share": r.same_share,
            "no_feasible": r.no_feasible,
            "valid_samples": r.samples - r.no_feasible,
            "same_share_of_valid": if r.samples > r.no_feasible { r.same as f64 / (r.samples - r.no_feasible) as f64 } else { f64::NAN },
            "note": "samples with no feasible design are those whose perturbed unknowns describe no working clutch (e.g. a free play beyond the baseline sprag's geometric range: the calibrated 175 µm is within 2 % of its 179 µm bound); they are counted, not resampled",
            "alternatives": r.alternatives.iter().map(|a| serde_json::json!({
                "design": commands::short_spec(&problem, &designs[a.front_index]),
                "count": a.count,
            })).collect::<Vec<_>>(),
        })
    });
    let pareto_json: Vec<serde_json::Value> = outcome
        .front
        .iter()
        .map(|&i| {
            let r = &outcome.records[i].record;
            serde_json::json!({
                "design": commands::short_spec(&problem, &r.design),
                "types": r.design.long_types(),
                "slots": r.design.long_slots(),
                "objectives": objectives_json(&r.outcome),
            })
        })
        .collect();
    let c = &outcome.counts;
    let summary = serde_json::json!({
        "study": study.name,
        "study_file": study.file.display().to_string(),
        "units": commands::units_note(study.unit_reading),
        "unit_reading": study.unit_reading.tag(),
        "engine_version": model::engine::ENGINE_VERSION,
        "strategy": match &strategy { Strategy::Exhaustive => serde_json::json!({"kind": "exhaustive"}), Strategy::Surrogate(s) => serde_json::json!({"kind": "surrogate", "budget": s.budget, "initial": s.initial, "batch": s.batch, "seed": s.seed}) },
        "recommended": rec_json,
        "baseline": base_o.map(|b| serde_json::json!({"design": "baseline", "objectives": objectives_json(b), "feasible": b.is_feasible()})),
        "pareto": pareto_json,
        "hypervolume": outcome.hypervolume.as_ref().map(|h| serde_json::json!({"value": h.value, "reference_point": h.reference_point.values(), "declared": h.declared})),
        "evaluations": {
            "candidates": c.candidates,
            "simulated": c.simulated,
            "from_cache": c.from_cache,
            "screened_by_surrogate": c.screened_by_surrogate,
            "screened_by_constraints": c.screened_by_constraints,
            "infeasible": c.infeasible,
            "failed": c.failed,
        },
        "termination": format!("{:?}", outcome.termination),
        "rule": study.rule,
        "robustness": robustness_json,
    });

    let reference = reference_rows(base_o, &statics_v);
    let input = ri::ReportInput {
        study: ri::StudyInfo {
            name: study.name.clone(),
            description: study.description.clone(),
            file: study.file.display().to_string(),
            unit_reading: commands::units_note(study.unit_reading),
            strategy: summary["strategy"].to_string(),
            seed: args.seed.unwrap_or(study.search.seed),
            rule: rule_text(&rule),
            assumptions: assumptions(&problem),
            calibration: calibration_info,
        },
        statics,
        rated_overrun_speed_rad_s: study.constraints.rated_overrun_speed_rad_s,
        evaluations,
        pareto: outcome.front.clone(),
        baseline: base_o.map(|b| run_summary(&problem, &baseline_design, b)),
        recommended: rec_summary,
        runner_up: runner_up_spec,
        recommendation: chosen_idx.map(|ci| {
            let o = &outcome.records[ci].record.outcome;
            ri::Recommendation {
                design: commands::short_spec(&problem, &outcome.records[ci].record.design),
                why: why.clone(),
                margins: margins(o),
                robustness: robustness.as_ref().map(|(r, designs)| ri::Robustness {
                    samples: r.samples as u32,
                    same_share: r.same_share,
                    alternatives: r
                        .alternatives
                        .iter()
                        .map(|a| ri::Alternative {
                            design: commands::short_spec(&problem, &designs[a.front_index]),
                            count: a.count as u32,
                        })
                        .collect(),
                }),
            }
        }),
        traces,
        reference,
        hypervolume: outcome.hypervolume.as_ref().map(|h| ri::Hypervolume {
            value: h.value,
            reference_point: h.reference_point.values().to_vec(),
        }),
        evaluation_counts: ri::EvaluationCounts {
            simulated: c.simulated as u64,
            from_cache: c.from_cache as u64,
            screened_by_surrogate: c.screened_by_surrogate as u64,
            infeasible: c.infeasible as u64,
        },
        summary_json: summary,
    };
    let written = reports::write_all(&input, &out_dir).map_err(|e| anyhow::anyhow!("{e}"))?;
    for s in &written.skipped_plots {
        eprintln!("optimize: plot {} skipped: {}", s.file_name, s.reason);
    }
    match &rec_json["design"] {
        serde_json::Value::String(d) => {
            println!(
                "recommended design: {d} ({}); report: {}",
                rec_json["explicit"].as_str().unwrap_or(""),
                out_dir.join("report.html").display()
            );
            Ok(0)
        }
        _ => {
            println!("no feasible design. Binding constraints of the evaluated designs:");
            let mut worst: std::collections::BTreeMap<String, (usize, f64)> = Default::default();
            for r in &outcome.records {
                if let Some(bc) = r.record.outcome.binding_constraint().filter(|c| !c.ok) {
                    let e = worst.entry(bc.name.clone()).or_insert((0, f64::INFINITY));
                    e.0 += 1;
                    e.1 = e.1.min(bc.margin);
                }
            }
            for (k, (n, m)) in worst {
                println!("  {k}: binds {n} designs, worst margin {m:.4}");
            }
            println!("report: {}", out_dir.join("report.html").display());
            Ok(1)
        }
    }
}

fn unit_of(name: &str) -> String {
    for (suffix, unit) in [
        ("_kg_m2", "kg·m²"),
        ("_n_m", "N·m"),
        ("_s_m", "s/m"),
        ("_rad_s2", "rad/s²"),
        ("_rad_s", "rad/s"),
        ("_m", "m"),
        ("_s", "s"),
    ] {
        if name.ends_with(suffix) {
            return unit.to_string();
        }
    }
    String::new()
}

/// The rule in words.
pub fn rule_text(rule: &SelectionRule) -> String {
    let ties: Vec<String> = rule
        .tie_break
        .iter()
        .map(|t| format!("{} ({:?})", t.metric, t.prefer).to_lowercase())
        .collect();
    let crit = match &rule.criterion {
        optimizer::rule::Criterion::Lexicographic {
            order,
            tolerance_rel,
        } => format!(
            "lexicographic over [{}] with tolerance {:.1} %",
            order.join(", "),
            100.0 * tolerance_rel
        ),
        other => format!("{other:?}"),
    };
    if ties.is_empty() {
        crit
    } else {
        format!("{crit}; ties broken by {}", ties.join(", then "))
    }
}

fn assumptions(problem: &ClutchProblem) -> Vec<String> {
    let e = &problem.engine;
    let p = &problem.setup.params;
    vec![
        "Drag-phased cage: all sprags share one body tilt; the cage holds them off the inner race in overrun with the baseline sprag's free play c_0 (calibrated), so long sprags touch first (model::engine docs).".into(),
        "Sprags in contact are reduced quasi-statically (contact modes ~100 kHz vs ring mode ~40 Hz); rings are rigid bodies; explicit Dormand–Prince 5(4) with event location.".into(),
        format!("Calibrated on the baseline engagement only (rad reading, the run's speed scale): I_o = {:.4e} kg·m², T_L = {:.3} N·m, T_m = {:.3} N·m, baseline critical speed ω_c0 = {:.1} rad/s, restitution e = {:.3}; I_i = {:.2e} kg·m² assumed.", e.outer_inertia_kg_m2, e.load_torque_n_m, e.motor_torque_n_m, e.baseline_critical_speed_rad_s, e.restitution, e.inner_inertia_kg_m2),
        "The calibrated Hunt–Crossley damping is heavy (nearly plastic impact): it lumps the drivetrain's dissipation; strength is checked on the elastic contact force.".into(),
        format!("Lift budget B = take-up of 15 baseline sprags at the design torque (the study's static table is the loaded limit state); installed attitude follows from it. Ring sizes assumed: outer ring outer radius {:.1} mm, inner ring bore {:.1} mm, width {:.2} mm.", p.rings.outer_ring_outer_radius_m * 1e3, p.rings.inner_ring_bore_radius_m * 1e3, p.rings.ring_width_m * 1e3),
        format!("Required engagement torque (long sprags alone) = {:.2} N·m, declared as the calibrated load torque.", p.load.required_engagement_torque_n_m),
        format!("Lift-off: centrifugal lever {:.0} µm and spring preload deflection {:.0}° assumed; spring and gravity moments calibrated to the baseline band.", p.liftoff.centrifugal_lever_m * 1e6, p.liftoff.spring_preload_deflection_deg),
        "Layout enters only through which types are present: sprag histories depend on their type, not their slot (no per-slot ring bending or gravity during engagement); among equal results the rule's tie-breaks decide.".into(),
    ]
}

fn reference_rows(
    base: Option<&Outcome>,
    statics: &serde_json::Value,
) -> Vec<ri::ReferenceComparison> {
    let b = |k: &str| base.and_then(|o| o.metrics.get(k).copied());
    let st = statics["types"].as_array().and_then(|a| a.first());
    let s = |k: &str| st.and_then(|t| t[k].as_f64());
    let row =
        |q: &str, study: f64, model: Option<f64>, unit: &str, note: &str| ri::ReferenceComparison {
            quantity: q.to_string(),
            study_value: study,
            model_value: model,
            unit: unit.to_string(),
            note: note.to_string(),
        };
    vec![
        row(
            "inner wedge angle V",
            3.6308,
            s("inner_wedge_angle_deg"),
            "deg",
            "Table 3, limit state (derived geometry reproduces it)",
        ),
        row(
            "outer wedge angle W",
            2.0745,
            s("outer_wedge_angle_deg"),
            "deg",
            "Table 3",
        ),
        row(
            "inner normal force N_i",
            5900.70,
            s("inner_normal_force_n"),
            "N",
            "Table 3, at the design torque",
        ),
        row(
            "outer normal force N_o",
            5908.69,
            s("outer_normal_force_n"),
            "N",
            "Table 3",
        ),
        row(
            "lift-off band min",
            1268.32,
            s("liftoff_rad_s_min"),
            "rad/s",
            "Table 6/8 (printed rpm in Table 8, really rad/s); calibrated",
        ),
        row(
            "lift-off band max",
            1340.54,
            s("liftoff_rad_s_max"),
            "rad/s",
            "Table 6/8; calibrated",
        ),
        row(
            "response time",
            0.0188,
            b("response_time_s"),
            "s",
            "Table 4 baseline; calibrated",
        ),
        row(
            "engagement time",
            0.0386,
            b("engagement_time_s"),
            "s",
            "Table 4 baseline; calibrated",
        ),
        row(
            "peak outer-ring acceleration",
            7673.64,
            b("peak_accel_rad_s2"),
            "rad/s²",
            "§3.2.1, rad reading; calibrated",
        ),
        row(
            "maximum speed difference",
            74.52,
            b("max_speed_difference_rad_s"),
            "rad/s",
            "§3.2.1, rad reading; calibrated",
        ),
        row(
            "re-bond outer speed",
            1900.0,
            b("sync_speed_rad_s"),
            "rad/s",
            "§3.2.1, rad reading; imposed through the motor-torque tie",
        ),
    ]
}
