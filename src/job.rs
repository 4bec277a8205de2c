//! The main job: statics, design search, recommendation, robustness and the report.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

use anyhow::{Context, Result};
use optimizer::cache::Cache;
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::clutch::space;
use optimizer::evaluator::{Evaluator, Source};
use optimizer::pareto::ReferencePoint;
use optimizer::problem::{Outcome, Problem};
use optimizer::rule::SelectionRule;
use optimizer::search::{Executor, SearchError, SearchOutcome, Strategy};
use reports::input as ri;

use crate::cmd::main_job::RunArgs;
use crate::selection::{
    Interrupted, interrupt_flag, near_front, rule, rule_tolerance, select_in_pool, strategy,
};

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
        design: problem.short_spec(d),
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
    let (_study, setup) = crate::shared::setup(path)?;
    let problem = ClutchProblem::new(setup).map_err(|e| anyhow::anyhow!("{e}"))?;
    let study = problem.setup.study.clone();
    let rule = rule(&problem)?;
    let strategy = strategy(&problem, args);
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
    let eps = rule_tolerance(&rule);
    let picked = crate::selection::pick(&outcome, &rule, &names, eps)?;
    let pool: Vec<usize> = picked.as_ref().map(|p| p.1.clone()).unwrap_or_default();
    let selection = picked.map(|p| p.0);
    // The same rule on the strict Pareto front (ε = 0), shown beside the rule's pick.
    let strict_pick = crate::selection::pick(&outcome, &rule, &names, 0.0)?.map(|p| p.0.chosen);
    let chosen_idx = selection.as_ref().map(|s| s.chosen);
    // Layout twins of the recommendation (same types and counts, identical objectives) and the
    // runner-up: the rule's pick among the feasible designs of another type or count.
    let equivalents: Vec<usize> = chosen_idx
        .map(|ci| {
            (0..objs.len())
                .filter(|&i| {
                    let (a, b) = (
                        &outcome.records[i].record.design,
                        &outcome.records[ci].record.design,
                    );
                    i != ci
                        && objs[i].is_some()
                        && objs[i] == objs[ci]
                        && a.long_types() == b.long_types()
                        && a.long_count() == b.long_count()
                })
                .collect()
        })
        .unwrap_or_default();
    let runner_idx = match chosen_idx {
        Some(ci) => runner_up(&outcome, &objs, ci, &rule, &names, eps)?,
        None => None,
    };

    // Calibration info from the sidecar of the included parameter file.
    let calibration = study.includes.iter().find_map(|inc| {
        let text = std::fs::read_to_string(inc.with_extension("json")).ok()?;
        let v: serde_json::Value = serde_json::from_str(&text).ok()?;
        Some((v, inc.clone()))
    });
    let fitted: Vec<String> = calibration
        .as_ref()
        .and_then(|(v, _)| v["fitted"].as_array())
        .into_iter()
        .flatten()
        .filter_map(|p| p["name"].as_str().map(str::to_string))
        .collect();

    // Robustness, sensitivity and manufacturing scatter: the whole search re-run under changed
    // inputs (through the cache), see `crate::decision`.
    let inputs = crate::decision::inputs(&problem, &fitted, study.search.robustness_spread)?;
    let nominal_design = chosen_idx.map(|ci| outcome.records[ci].record.design.clone());
    let searcher = crate::decision::Searcher {
        problem: &problem,
        rule: &rule,
        eps,
        strategy: &strategy,
        candidates: &candidates,
        cache: evaluator.cache().cloned(),
        pool: evaluator.pool().clone(),
        flag: flag.clone(),
        reference: study
            .search
            .hypervolume_reference
            .as_ref()
            .and_then(|r| ReferencePoint::new(r.clone()).ok()),
        nominal: nominal_design.clone(),
        counts: Default::default(),
        warnings: Default::default(),
    };
    let seed = args.seed.unwrap_or(study.search.seed);
    let robustness = match (&nominal_design, study.search.robustness_samples) {
        (Some(_), n) if n > 0 && !inputs.is_empty() => {
            log(&format!(
                "robustness: {n} samples, each a whole search with {} inputs drawn within their stated ranges",
                inputs.len()
            ));
            Some(crate::decision::robustness(
                &searcher, &inputs, n, seed, &log,
            )?)
        }
        _ => None,
    };
    let sensitivity = match &nominal_design {
        Some(_) if !inputs.is_empty() => {
            log(&format!(
                "sensitivity: {} inputs, one at a time at both ends of their range",
                inputs.len()
            ));
            crate::decision::sensitivity(
                &searcher,
                &inputs,
                study.uncertainty.bisection_steps,
                &log,
            )?
        }
        _ => Vec::new(),
    };
    let builds = study.uncertainty.scatter_builds;
    let mut scatter = Vec::new();
    if builds > 0 {
        for (k, idx) in [chosen_idx, runner_idx].into_iter().flatten().enumerate() {
            let d = &outcome.records[idx].record.design;
            log(&format!(
                "manufacturing scatter: {builds} builds of {} (each long sprag's Δ uniform within ±{:.4} mm, seed {seed})",
                problem.short_spec(d),
                study.uncertainty.scatter_tolerance_m * 1e3
            ));
            scatter.push(crate::decision::scatter(
                &problem,
                evaluator.pool(),
                d,
                builds,
                study.uncertainty.scatter_tolerance_m,
                seed,
                k as u64,
            ));
        }
    }
    let analysis_counts = *searcher.counts.lock().unwrap_or_else(|e| e.into_inner());
    evaluator.extend_warnings(
        searcher
            .warnings
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone(),
    );
    // Warnings raised after the search (the analyses' evaluations: corrupt cache entries,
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
            && let Some(t) = trace_of(&problem.short_spec(d), d, r)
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
                design: problem.short_spec(d),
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
    let statics_v = crate::cmd::statics::statics_json(&problem.setup)?;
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
                // The run's speed scale, which the engine and the wear check use.
                liftoff_rad_s_min: f("run_liftoff_rad_s_min"),
                liftoff_rad_s_max: f("run_liftoff_rad_s_max"),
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
                    .map(|_| crate::decision::unit_of_key(&name))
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
                    unit: crate::decision::unit_of_key(&name),
                    name,
                    target: r["target"].as_f64().unwrap_or(f64::NAN),
                    model: r["model"].as_f64().unwrap_or(f64::NAN),
                    relative: r["relative"].as_f64().unwrap_or(f64::NAN),
                }
            })
            .collect(),
    });

    // Recommendation text: every sentence from the results, the study file or the calibration.
    let base_o = baseline_idx.map(|i| &outcome.records[i].record.outcome);
    let spec_of = |i: usize| problem.short_spec(&outcome.records[i].record.design);
    let answer_spec = |a: &crate::decision::Answer| -> Option<String> {
        match a {
            crate::decision::Answer::Design(d) => Some(problem.short_spec(d)),
            _ => None,
        }
    };
    let answer_text = |a: &crate::decision::Answer| -> String {
        match a {
            crate::decision::Answer::Design(d) => problem.short_spec(d),
            crate::decision::Answer::NoFeasible => "no feasible design".to_string(),
            crate::decision::Answer::Invalid(r) => format!("no valid clutch ({r})"),
        }
    };
    // The same without the reason, for table cells and plot labels.
    let answer_short = |a: &crate::decision::Answer| -> String {
        match a {
            crate::decision::Answer::Invalid(_) => "no valid clutch".to_string(),
            other => answer_text(other),
        }
    };
    let residual_max = calibration.as_ref().and_then(|(v, _)| {
        v["residuals"]
            .as_array()?
            .iter()
            .filter_map(|r| {
                Some((
                    r["relative"].as_f64()?.abs(),
                    r["name"].as_str()?.to_string(),
                ))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0))
    });
    let mut why = Vec::new();
    let mut rec_summary = None;
    let mut rec_json = serde_json::Value::Null;
    let mut runner_up_spec = None;
    if let (Some(sel), Some(ci)) = (&selection, chosen_idx) {
        let rec = &outcome.records[ci].record;
        let o = &rec.outcome;
        let spec = problem.short_spec(&rec.design);
        why.push(format!(
            "Rule (declared in {} before the run): {}. It chooses among the {} feasible designs within {:.1} % of the Pareto front in every objective (an ε-approximate front with the rule's own tolerance).",
            study.file.display(),
            rule_text(&rule),
            pool.len(),
            100.0 * eps
        ));
        for st in &sel.explanation.stages {
            why.push(format!(
                "{}: best {}, designs up to {} kept ({}).",
                capitalise(&metric_label(&st.objective)),
                value_text(&st.objective, st.best),
                value_text(&st.objective, st.threshold),
                st.survivors.len()
            ));
        }
        why.push(decision_sentence(
            &sel.explanation.decided_by,
            sel.runner_up.map(spec_of).as_deref(),
        ));
        if !equivalents.is_empty() {
            why.push(format!(
                "Equivalent layouts (same types and counts, identical results): {}.",
                equivalents
                    .iter()
                    .map(|&i| spec_of(i))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        if let Some(b) = base_o {
            for n in &names {
                if let (Some(x), Some(y)) = (o.metrics.get(n), b.metrics.get(n)) {
                    why.push(format!(
                        "{}: {} against the baseline's {} ({}).",
                        capitalise(&metric_label(n)),
                        value_text(n, *x),
                        value_text(n, *y),
                        pct(*x, *y)
                    ));
                }
            }
        }
        if let Some(bc) = o.binding_constraint() {
            why.push(format!(
                "Closest constraint: {} with margin {:.4} ({}).",
                constraint_label(&bc.name),
                bc.margin,
                o.detail["reasons"][&bc.name].as_str().unwrap_or("")
            ));
        }
        // The strict-front pick beside the rule's pick, against the model's resolution.
        let mut strict_json = serde_json::Value::Null;
        if let Some(si) = strict_pick {
            let so = &outcome.records[si].record.outcome;
            let diffs: Vec<(String, f64)> = names
                .iter()
                .filter_map(|n| {
                    let (x, y) = (o.metrics.get(n)?, so.metrics.get(n)?);
                    Some((n.clone(), 100.0 * (x / y - 1.0)))
                })
                .collect();
            if si == ci {
                why.push(
                    "The same rule applied to the strict Pareto front picks the same design."
                        .to_string(),
                );
            } else {
                let resolution = format!(
                    "the engine's relative integration tolerance is {:.0e}{}",
                    problem.solver.rtol,
                    residual_max
                        .as_ref()
                        .map(|(r, n)| format!(
                            " and the calibration residuals reach {:.1} % ({})",
                            100.0 * r,
                            metric_label(n)
                        ))
                        .unwrap_or_default()
                );
                why.push(format!(
                    "The same rule applied to the strict Pareto front picks {} ({} long sprags); the recommendation differs from it by {} — {resolution}.",
                    spec_of(si),
                    outcome.records[si].record.design.long_count(),
                    diffs
                        .iter()
                        .map(|(n, d)| format!("{d:+.2} % in {}", metric_label(n)))
                        .collect::<Vec<_>>()
                        .join(", "),
                ));
            }
            strict_json = serde_json::json!({
                "design": spec_of(si),
                "objectives": objectives_json(so),
                "difference_percent": diffs.iter().map(|(n, d)| (n.clone(), serde_json::json!(d))).collect::<serde_json::Map<_, _>>(),
                "engine_rtol": problem.solver.rtol,
                "calibration_residual_max": residual_max.as_ref().map(|(r, n)| serde_json::json!({"relative": r, "quantity": n})),
            });
        }
        if let Some(ri_) = runner_idx {
            let ru = &outcome.records[ri_].record;
            let rs = problem.short_spec(&ru.design);
            why.push(format!(
                "Runner-up (the rule's pick among the feasible designs of another sprag type or count): {rs}, {} long sprag(s) of type {}; {}.",
                ru.design.long_count(),
                ru.design.long_types().join("+"),
                names
                    .iter()
                    .filter_map(|n| Some(format!("{} {}", metric_label(n), value_text(n, *ru.outcome.metrics.get(n)?))))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
            runner_up_spec = Some(rs);
        }
        if let Some(r) = &robustness {
            why.push(format!(
                "Robustness: in {} of {} samples ({}) the whole search, static screening included, recommends {spec} again, with the {} inputs drawn within their stated ranges{}{}.",
                r.same,
                r.samples,
                share_text(r.same, r.samples),
                r.inputs.len(),
                if r.alternatives.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; otherwise {}",
                        r.alternatives
                            .iter()
                            .map(|(d, n)| format!(
                                "{}{} in {n}",
                                d.as_ref().map(|d| problem.short_spec(d)).unwrap_or_else(|| "no feasible design".into()),
                                if d.as_ref().is_some_and(|d| d.long_types() == rec.design.long_types() && d.long_count() == rec.design.long_count()) {
                                    " (another layout of the same types and count)"
                                } else {
                                    ""
                                }
                            ))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                },
                if r.resampled > 0 {
                    format!(
                        "; {} draws described no valid clutch and were drawn again ({})",
                        r.resampled,
                        r.resample_reasons.iter().map(|(k, n)| format!("{n}× {k}")).collect::<Vec<_>>().join("; ")
                    )
                } else {
                    String::new()
                }
            ));
        }
        // Every input whose range holds another answer at one end or both: with the value
        // where it changes when bisection located it (the other end a valid clutch).
        let nominal_answer = nominal_design.clone().map(crate::decision::Answer::Design);
        let flips: Vec<String> = sensitivity
            .iter()
            .filter_map(|row| {
                if let Some((v, to)) = row.flips_at() {
                    return Some(format!(
                        "{} at {} {} (to {})",
                        row.input.key,
                        fmt_value(v),
                        row.input.unit,
                        answer_short(to)
                    ));
                }
                let ends: Vec<String> = [("low", &row.at_low), ("high", &row.at_high)]
                    .into_iter()
                    .filter(|(_, a)| Some(&a.answer) != nominal_answer.as_ref())
                    .map(|(end, a)| format!("{} at its {end} end", answer_short(&a.answer)))
                    .collect();
                (!ends.is_empty()).then(|| format!("{}: {}", row.input.key, ends.join(", ")))
            })
            .collect();
        if !sensitivity.is_empty() {
            why.push(if flips.is_empty() {
                format!(
                    "Sensitivity: none of the {} inputs changes the recommendation anywhere in its stated range.",
                    sensitivity.len()
                )
            } else {
                format!(
                    "Sensitivity: {} of the {} inputs give another answer within their stated ranges: {}.",
                    flips.len(),
                    sensitivity.len(),
                    flips.join("; ")
                )
            });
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
            "equivalents": equivalents.iter().map(|&i| spec_of(i)).collect::<Vec<_>>(),
            "on_strict_front": front_set.contains(&ci),
            "strict_front_pick": strict_json,
        });
    }
    let share = |n: usize, of: usize| {
        if of > 0 {
            n as f64 / of as f64
        } else {
            f64::NAN
        }
    };
    let robustness_json = robustness.as_ref().map(|r| {
        serde_json::json!({
            "nominal": nominal_design.as_ref().map(|d| problem.short_spec(d)),
            "samples": r.samples,
            "requested": r.requested,
            "resampled": r.resampled,
            "resample_reasons": r.resample_reasons,
            "same_share": share(r.same, r.samples),
            "inputs": r.inputs,
            "alternatives": r.alternatives.iter().map(|(d, n)| serde_json::json!({
                "design": d.as_ref().map(|d| problem.short_spec(d)),
                "share": share(*n, r.samples),
                "count": n,
                // Another layout of the recommendation's sprag types and counts.
                "same_types_and_count": d.as_ref().zip(nominal_design.as_ref()).map(|(a, b)| a.long_types() == b.long_types() && a.long_count() == b.long_count()),
            })).collect::<Vec<_>>(),
            "method": "each sample re-runs the whole search (static screening included) with every input drawn uniformly within its stated range; draws describing no valid clutch are drawn again and counted",
        })
    });
    let sensitivity_json: Vec<serde_json::Value> = sensitivity
        .iter()
        .map(|row| {
            let note = |a: &crate::decision::Answered| match &a.answer {
                crate::decision::Answer::Design(_) => serde_json::Value::Null,
                other => serde_json::json!(answer_text(other)),
            };
            serde_json::json!({
                "parameter": row.input.key,
                "unit": row.input.unit,
                "nominal": row.input.nominal,
                "low": row.input.low,
                "high": row.input.high,
                "source": row.input.source,
                "calibrated": row.input.calibrated,
                "recommended_at_low": answer_spec(&row.at_low.answer),
                "recommended_at_high": answer_spec(&row.at_high.answer),
                "note_at_low": note(&row.at_low),
                "note_at_high": note(&row.at_high),
                "flips_at": row.flips_at().map(|(v, _)| v),
                "flips_to": row.flips_at().map(|(_, a)| answer_text(a)),
                "objectives_at_low": row.at_low.nominal_objectives,
                "objectives_at_high": row.at_high.nominal_objectives,
            })
        })
        .collect();
    let scatter_entry = |r: &crate::decision::ScatterResult| {
        serde_json::json!({
            "design": problem.short_spec(&r.design),
            "builds": r.builds,
            "pass_share": share(r.passed, r.builds),
            "objectives": r.objectives.iter().map(|(n, v)| (n.clone(), serde_json::json!({
                "p5": finite_json(crate::decision::percentile(v, 0.05)),
                "p50": finite_json(crate::decision::percentile(v, 0.5)),
                "p95": finite_json(crate::decision::percentile(v, 0.95)),
                "values": v.len(),
            }))).collect::<serde_json::Map<_, _>>(),
            "failures": r.failures,
        })
    };
    let scatter_json = scatter.first().map(|first| {
        let mut v = scatter_entry(first);
        v["tolerance_mm"] = serde_json::json!(study.uncertainty.scatter_tolerance_m * 1e3);
        v["distribution"] = serde_json::json!(format!(
            "each long sprag's Δ uniform within ±{:.4} mm of its nominal value, independently (baseline sprags nominal: the Δ are measured against them); seed {seed}",
            study.uncertainty.scatter_tolerance_m * 1e3
        ));
        v["runner_up"] = scatter.get(1).map(scatter_entry).unwrap_or(serde_json::Value::Null);
        v
    });
    let pareto_json: Vec<serde_json::Value> = outcome
        .front
        .iter()
        .map(|&i| {
            let r = &outcome.records[i].record;
            serde_json::json!({
                "design": problem.short_spec(&r.design),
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
        "units": crate::shared::units_note(study.unit_reading),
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
        "sensitivity": sensitivity_json,
        "scatter": scatter_json,
        "analysis_searches": {
            "searches": analysis_counts.0,
            "simulated": analysis_counts.1,
            "from_cache": analysis_counts.2,
            "scatter_builds_simulated": scatter.iter().map(|r| r.builds - r.unbuildable.0).sum::<usize>(),
        },
    });

    let reference = reference_rows(&study, base_o, &statics_v, calibration.as_ref());
    let input = ri::ReportInput {
        study: ri::StudyInfo {
            name: study.name.clone(),
            description: study.description.clone(),
            file: study.file.display().to_string(),
            unit_reading: crate::shared::units_note(study.unit_reading),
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
                design: problem.short_spec(&outcome.records[ci].record.design),
                why: why.clone(),
                margins: margins(o),
                robustness: robustness.as_ref().map(|r| ri::Robustness {
                    samples: r.samples as u32,
                    same_share: share(r.same, r.samples),
                    alternatives: r
                        .alternatives
                        .iter()
                        .map(|(d, n)| ri::Alternative {
                            design: d
                                .as_ref()
                                .map(|d| problem.short_spec(d))
                                .unwrap_or_else(|| "no feasible design".into()),
                            count: *n as u32,
                        })
                        .collect(),
                    resampled: r.resampled as u32,
                    inputs: r.inputs.clone(),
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
        sensitivity: sensitivity
            .iter()
            .map(|row| {
                let nominal_obj = chosen_idx
                    .and_then(|ci| outcome.records[ci].record.outcome.objectives.as_ref())
                    .and_then(|v| v.first().copied());
                let change = |a: &crate::decision::Answered| match (
                    a.nominal_objectives.as_ref().and_then(|v| v.first()),
                    nominal_obj,
                ) {
                    (Some(x), Some(y)) => 100.0 * (x / y - 1.0),
                    _ => f64::NAN,
                };
                let nominal_answer = nominal_design.clone().map(crate::decision::Answer::Design);
                ri::SensitivityRow {
                    parameter: row.input.key.clone(),
                    unit: row.input.unit.clone(),
                    source: row.input.source.clone(),
                    nominal: row.input.nominal,
                    low: row.input.low,
                    high: row.input.high,
                    recommended_at_low: answer_short(&row.at_low.answer),
                    recommended_at_high: answer_short(&row.at_high.answer),
                    flips_low: Some(&row.at_low.answer) != nominal_answer.as_ref(),
                    flips_high: Some(&row.at_high.answer) != nominal_answer.as_ref(),
                    flips_at: row.flips_at().map(|(v, _)| v),
                    flips_to: row.flips_at().map(|(_, a)| answer_short(a)),
                    objective_change_low_percent: change(&row.at_low),
                    objective_change_high_percent: change(&row.at_high),
                }
            })
            .collect(),
        sensitivity_objective: names.first().map(|n| metric_label(n)).unwrap_or_default(),
        scatter: scatter
            .iter()
            .map(|r| ri::ScatterSummary {
                design: problem.short_spec(&r.design),
                builds: r.builds as u32,
                pass_share: share(r.passed, r.builds),
                tolerance_mm: study.uncertainty.scatter_tolerance_m * 1e3,
                // In the study's objective order (the histogram shows the first).
                objectives: names
                    .iter()
                    .filter_map(|n| Some((n, r.objectives.get(n)?)))
                    .map(|(n, v)| ri::ScatterObjective {
                        name: metric_label(n),
                        unit: crate::decision::unit_of_key(n),
                        p5: crate::decision::percentile(v, 0.05),
                        p50: crate::decision::percentile(v, 0.5),
                        p95: crate::decision::percentile(v, 0.95),
                        values: v.clone(),
                    })
                    .collect(),
                failures: r
                    .failures
                    .iter()
                    .map(|(k, n)| format!("{}: {n}", constraint_label(k)))
                    .collect(),
            })
            .collect(),
        liftoff_tests: liftoff_tests(&problem, &baseline_design, nominal_design.as_ref()),
        study_designs: study_designs(&problem, &outcome),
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

/// The rule in words.
pub fn rule_text(rule: &SelectionRule) -> String {
    use optimizer::rule::{Criterion, Prefer};
    let ties: Vec<String> = rule
        .tie_break
        .iter()
        .map(|t| {
            format!(
                "{} {}",
                match t.prefer {
                    Prefer::Min => "lowest",
                    Prefer::Max => "highest",
                },
                metric_label(&t.metric)
            )
        })
        .collect();
    let crit = match &rule.criterion {
        Criterion::Lexicographic {
            order,
            tolerance_rel,
        } => format!(
            "lexicographic: {}, each within {:.1} % of the best before the next decides",
            order
                .iter()
                .map(|o| metric_label(o))
                .collect::<Vec<_>>()
                .join(", then "),
            100.0 * tolerance_rel
        ),
        Criterion::WeightedSum { weights, normalise } => format!(
            "weighted sum of the normalised objectives ({}; normalised {})",
            weights
                .iter()
                .map(|(k, w)| format!("{} × {w}", metric_label(k)))
                .collect::<Vec<_>>()
                .join(", "),
            format!("{normalise:?}").to_lowercase()
        ),
        Criterion::Knee => "the knee of the Pareto front".to_string(),
        Criterion::MinObjective { objective } => {
            format!("the lowest {}", metric_label(objective))
        }
    };
    if ties.is_empty() {
        crit
    } else {
        format!("{crit}; ties go to the {}", ties.join(", then the "))
    }
}

/// The engine's lift-off test of the baseline and the recommended design (for the report).
fn liftoff_tests(
    problem: &ClutchProblem,
    baseline: &Design,
    recommended: Option<&Design>,
) -> Vec<ri::LiftoffTestRow> {
    let compliance = model::engine::ChainCompliance::new(problem.setup.clutch());
    let clutch = model::engine::ClutchModel::from_installed(problem.setup.clutch(), &compliance);
    [Some(baseline), recommended]
        .into_iter()
        .flatten()
        .filter_map(|d| {
            let layout = problem.layout(d).ok()?;
            let r = model::engine::liftoff_test(
                &clutch,
                &layout,
                &problem.engine,
                &model::engine::LiftoffTest::default(),
                &problem.solver,
            )
            .ok()?;
            Some(ri::LiftoffTestRow {
                design: problem.short_spec(d),
                releases: r
                    .releases
                    .into_iter()
                    .map(|s| (s.slot, s.type_name, s.speed_rad_s))
                    .collect(),
            })
        })
        .collect()
}

/// The source study's own designs (every count of every named long type in the tool's
/// default layout, and the study's mixes) for the report's prediction table: the search's
/// evaluation where it simulated the design, else one run here (a screened design, or one
/// outside the space).
fn study_designs(
    problem: &ClutchProblem,
    outcome: &SearchOutcome<Design>,
) -> Vec<ri::StudyDesignRow> {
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
        .filter_map(|spec| {
            let design = problem.parse_design(&spec).ok()?;
            let searched = outcome
                .records
                .iter()
                .map(|r| &r.record)
                .find(|r| r.design == design && r.outcome.objectives.is_some())
                .map(|r| r.outcome.clone());
            let o = searched.unwrap_or_else(|| problem.evaluate_run(&design, false).0);
            let obj = |k: &str| o.metrics.get(k).copied();
            let note = o.failure.clone().unwrap_or_else(|| {
                o.constraints
                    .iter()
                    .filter(|c| !c.ok)
                    .map(|c| c.name.clone())
                    .collect::<Vec<_>>()
                    .join(", ")
            });
            Some(ri::StudyDesignRow {
                design: spec,
                explicit: design.explicit_spec(),
                response_time_s: obj("response_time_s"),
                engagement_time_s: obj("engagement_time_s"),
                peak_accel_rad_s2: obj("peak_accel_rad_s2"),
                feasible: o.is_feasible(),
                note,
            })
        })
        .collect()
}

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
        "Contact is gated by speed (engine v3): each sprag is lifted, rubbing, wedged, at its limit or popped over by the centrifugal lift-off moment balance (spring, gravity at its slot's phase, centrifugal at the outer ring's speed, Euler term); the cage moves each type's unloaded sprags as a set (their balance is the set's mean).".into(),
        format!("Speed scale: {}.", crate::shared::speed_scale_note(problem)),
        "Sprags in contact are reduced quasi-statically (contact modes ~100 kHz vs ring mode tens of Hz); ring bending is coupled between the loaded sprags at their slot angles; rings are rigid bodies; explicit Dormand–Prince 5(4) with event location.".into(),
        format!("Calibrated on the baseline engagement only ({} reading, the run's speed scale; five unknowns against five targets, so the residuals are ≈ 0 and say nothing of the model's adequacy): I_o = {:.4e} kg·m², T_L = {:.3} N·m, T_m = {:.3} N·m, baseline critical speed ω_c0 = {:.1} rad/s, restitution e = {:.3}; I_i = {:.2e} kg·m² assumed.", problem.setup.study.unit_reading.tag(), e.outer_inertia_kg_m2, e.load_torque_n_m, e.motor_torque_n_m, e.baseline_critical_speed_rad_s, e.restitution, e.inner_inertia_kg_m2),
        "Contact damping is Hunt–Crossley per contact episode, χ = (1 − e)/v⁻ with v⁻ the approach rate when the contact was made (floored at the lock-up tolerance): a hard impact is lightly damped, a gentle one heavily. A set that popped over drops back to its touch attitude when the slip ends (its elastic energy is lost in the flip).".into(),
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

/// The study's published figures against the model's: those the study file states (the
/// baseline's limit wedge angles and design tangential force, `[clutch]`) and the calibration
/// targets of the included parameter file (against the baseline run of this study). Nothing
/// here is a constant of one study.
fn reference_rows(
    study: &optimizer::study::Study,
    base: Option<&Outcome>,
    statics: &serde_json::Value,
    calibration: Option<&(serde_json::Value, PathBuf)>,
) -> Vec<ri::ReferenceComparison> {
    let b = |k: &str| base.and_then(|o| o.metrics.get(k).copied());
    let st = statics["types"].as_array().and_then(|a| a.first());
    let s = |k: &str| st.and_then(|t| t[k].as_f64());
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
            s("inner_wedge_angle_deg"),
            "deg",
            format!("{file} [clutch]; the geometry is derived from it"),
        ),
        row(
            "outer wedge angle W (baseline, limit state)",
            c.limit_outer_wedge_angle_rad.to_degrees(),
            s("outer_wedge_angle_deg"),
            "deg",
            format!("{file} [clutch]"),
        ),
        row(
            "design tangential force N_i tan V per sprag",
            c.design_tangential_force_n,
            s("inner_normal_force_n")
                .zip(s("inner_wedge_angle_deg"))
                .map(|(n, v)| n * v.to_radians().tan()),
            "N",
            format!("{file} [clutch], at the design torque"),
        ),
    ];
    if let Some((v, path)) = calibration {
        for r in v["residuals"].as_array().into_iter().flatten() {
            let (Some(name), Some(target)) = (r["name"].as_str(), r["target"].as_f64()) else {
                continue;
            };
            // The calibration names the engine's metric; the study's outcome its objective.
            let metric = match name {
                "peak_outer_accel_rad_s2" => "peak_accel_rad_s2",
                other => other,
            };
            rows.push(row(
                &format!("{} (baseline)", metric_label(metric)),
                target,
                b(metric),
                &crate::decision::unit_of_key(name),
                format!(
                    "calibration target ({}), baseline run of this study",
                    path.display()
                ),
            ));
        }
    }
    rows
}

/// The rule's pick among the feasible designs of another sprag type or count than `chosen`
/// (its own ε-approximate front among them): the runner-up that is not a layout twin.
fn runner_up(
    outcome: &SearchOutcome<Design>,
    objs: &[Option<Vec<f64>>],
    chosen: usize,
    rule: &SelectionRule,
    names: &[String],
    eps: f64,
) -> Result<Option<usize>> {
    let key = |d: &Design| -> Vec<(String, usize)> {
        d.assignments()
            .into_iter()
            .map(|(t, s)| (t, s.len()))
            .collect()
    };
    let ck = key(&outcome.records[chosen].record.design);
    let others: Vec<Option<Vec<f64>>> = objs
        .iter()
        .enumerate()
        .map(|(i, o)| {
            o.clone()
                .filter(|_| key(&outcome.records[i].record.design) != ck)
        })
        .collect();
    let idx: Vec<usize> = (0..others.len()).filter(|&i| others[i].is_some()).collect();
    let front: Vec<usize> = idx
        .iter()
        .copied()
        .filter(|&i| {
            !idx.iter().any(|&j| {
                optimizer::pareto::dominates(
                    others[j].as_deref().unwrap_or(&[]),
                    others[i].as_deref().unwrap_or(&[]),
                )
            })
        })
        .collect();
    let pool = near_front(&others, &front, eps);
    if pool.is_empty() {
        return Ok(None);
    }
    Ok(Some(
        select_in_pool(outcome, rule, names, &others, &pool)?.chosen,
    ))
}

/// A metric or objective name in words.
pub fn metric_label(name: &str) -> String {
    match name {
        "peak_accel_rad_s2" => "peak outer-ring acceleration",
        "engagement_time_s" => "engagement time",
        "response_time_s" => "response time",
        "max_speed_difference_rad_s" => "maximum speed difference",
        "long_count" => "number of long sprags",
        "layout_gap_spread" => "spread of the gaps between long sprags (0: evenly spaced)",
        "long_type_count" => "number of long sprag types",
        "difference_mm" => "largest wedge difference",
        other => return other.replace('_', " "),
    }
    .to_string()
}

/// A constraint name in words.
fn constraint_label(name: &str) -> String {
    match name {
        "angle" => "gripping angle",
        "lift" => "lift",
        "pce" => "limit attitude (PCE)",
        "strength_hertz" => "Hertz contact pressure",
        "strength_ring" => "ring stress",
        "wear" => "wear (lift-off below the rated overrun speed)",
        "min_long_count" => "minimum long-sprag count",
        "buildable" => "buildable geometry",
        other => return other.replace('_', " "),
    }
    .to_string()
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

/// A metric value with its unit.
fn value_text(name: &str, v: f64) -> String {
    if name.ends_with("_rad_s2") {
        format!("{v:.1} rad/s²")
    } else if name.ends_with("_rad_s") {
        format!("{v:.2} rad/s")
    } else if name.ends_with("_s") {
        format!("{:.3} ms", v * 1e3)
    } else {
        fmt_value(v)
    }
}

/// A number with 4 significant digits.
fn fmt_value(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

fn share_text(n: usize, of: usize) -> String {
    if of == 0 {
        "n/a".into()
    } else {
        format!("{:.0} %", 100.0 * n as f64 / of as f64)
    }
}

fn finite_json(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// What settled the rule's choice, as a sentence.
fn decision_sentence(d: &optimizer::rule::Decision, next: Option<&str>) -> String {
    use optimizer::rule::{Decision, Prefer};
    let next = next.unwrap_or("the next candidate");
    match d {
        Decision::OnlyCandidate => {
            "It was the only candidate within the rule's tolerance of the front.".into()
        }
        Decision::Score => format!("It scores best under the rule's criterion; {next} is next."),
        Decision::LexicographicStage { objective } => format!(
            "{next}, the next candidate, drops out on {}.",
            metric_label(objective)
        ),
        Decision::TieBreak {
            metric,
            prefer,
            chosen_value,
            runner_up_value,
        } => format!(
            "The candidates left are within the tolerance of each other; the tie-break on {} ({} preferred) decides: {} against {} for {next}.",
            metric_label(metric),
            match prefer {
                Prefer::Min => "lower",
                Prefer::Max => "higher",
            },
            chosen_value.map(fmt_value).unwrap_or_else(|| "n/a".into()),
            runner_up_value
                .map(fmt_value)
                .unwrap_or_else(|| "n/a".into()),
        ),
        Decision::LowestId => format!(
            "It and {next} are tied on every criterion and tie-break (identical results); the first in the candidate list is reported."
        ),
    }
}
