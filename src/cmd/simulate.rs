//! `optimize simulate STUDY --design SPEC`: one engagement run (or, with `--scenario liftoff`,
//! the lift-off test) printed as a summary or JSON, optionally with the time history.

use std::path::Path;

use anyhow::Result;
use model::engine::{RunResult, RunStatus};
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::problem::Outcome;

use crate::shared::{self, finite_or_null, speed_scale_note, units_note};

/// JSON of one run (the `simulate --json` shape).
pub fn run_json(
    problem: &ClutchProblem,
    design: &Design,
    outcome: &Outcome,
    run: Option<&RunResult>,
    wall_ms: f64,
) -> serde_json::Value {
    let infeasible: Vec<String> = outcome
        .constraints
        .iter()
        .filter(|c| !c.ok)
        .map(|c| {
            let why = outcome.detail["reasons"][&c.name].as_str().unwrap_or("");
            format!("{} (margin {:.4}): {why}", c.name, c.margin)
        })
        .collect();
    let reason = match (&outcome.failure, infeasible.is_empty()) {
        (Some(f), _) => Some(f.clone()),
        (None, false) => Some(format!("infeasible: {}", infeasible.join("; "))),
        (None, true) => None,
    };
    let constraints: serde_json::Map<String, serde_json::Value> = outcome
        .constraints
        .iter()
        .map(|c| {
            (
                c.name.clone(),
                serde_json::json!({"ok": c.ok, "margin": finite_or_null(c.margin), "detail": outcome.detail["reasons"][&c.name]}),
            )
        })
        .collect();
    let metrics = run.map(|r| {
        serde_json::json!({
            "response_time_s": r.metrics.response_time_s,
            "engagement_time_s": r.metrics.engagement_time_s,
            "peak_outer_accel_rad_s2": r.metrics.peak_outer_accel_rad_s2,
            "max_speed_difference_rad_s": r.metrics.max_speed_difference_rad_s,
            "peak_clutch_torque_n_m": r.metrics.peak_clutch_torque_n_m,
            "sync_time_s": r.metrics.sync_time_s,
            "sync_speed_rad_s": r.metrics.sync_speed_rad_s,
            "rebond_speed_rad_s": r.metrics.rebond_speed_rad_s,
            "lifted_at_sync": r.metrics.lifted_at_sync,
            "first_stage_limit_margin": r.metrics.first_stage_limit_margin,
            "saturation_episodes": r.metrics.saturation_episodes,
            "saturation_time_s": r.metrics.saturation_time_s,
            // The engagement time read out with half and double its window and its dwell
            // (the read-out settings never change the run itself).
            "engagement_time_readout": r.metrics.engagement_time_readout,
        })
    });
    serde_json::json!({
        "design": problem.short_spec(design),
        "explicit": design.explicit_spec(),
        "types": design.long_types(),
        "slots": design.long_slots(),
        "unit_reading": problem.setup.study.unit_reading.tag(),
        "units": units_note(problem.setup.study.unit_reading),
        "engaged": run.map(|r| r.engaged).unwrap_or(false),
        "run_failed": run.map(|r| r.failed).unwrap_or(true),
        // The engine's typed end of the run (`{"outcome": "failed", "kind": "no_lock_up"}`,
        // …), so scripts need not parse `reason`; null when no run was made (screened out or
        // rejected inputs).
        "run_status": run.map(|r| r.status),
        "feasible": outcome.is_feasible(),
        "failed": !outcome.is_feasible(),
        "reason": reason,
        "metrics": metrics,
        "constraints": constraints,
        "sprags": run.map(|r| serde_json::to_value(&r.sprags).unwrap_or_default()),
        "solver": run.map(|r| serde_json::to_value(r.solver).unwrap_or_default()),
        "energy": run.map(|r| serde_json::to_value(r.energy).unwrap_or_default()),
        "episodes": run.map(|r| serde_json::to_value(&r.episodes).unwrap_or_default()),
        "speed_scale": speed_scale_note(problem),
        "engine_version": model::engine::ENGINE_VERSION,
        "wall_time_ms": wall_ms,
    })
}

/// `optimize simulate STUDY --design SPEC --scenario liftoff`: the lift-off test on the
/// engine's state machine (inner ring held, outer ring spun up), each slot's release speed.
pub fn simulate_liftoff(path: &Path, spec: &str, json: bool) -> Result<u8> {
    let problem = shared::problem(path)?;
    let design = problem.parse_design(spec)?;
    let layout = problem
        .layout(&design)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let compliance = model::engine::ChainCompliance::new(problem.setup.clutch());
    let clutch = model::engine::ClutchModel::from_installed(problem.setup.clutch(), &compliance);
    let test = model::engine::LiftoffTest::default();
    let r = model::engine::liftoff_test(&clutch, &layout, &problem.engine, &test, &problem.solver)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let v = serde_json::json!({
        "design": problem.short_spec(&design),
        "explicit": design.explicit_spec(),
        "scenario": "liftoff",
        "ramp": test,
        "unit_reading": problem.setup.study.unit_reading.tag(),
        "speed_scale": speed_scale_note(&problem),
        "releases": r.releases,
        "stages": r.stages,
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "lift-off test of {} ({}): inner ring held, outer ring {:.0} → {:.0} rad/s at {:.0} rad/s²; speed scale: {}",
            v["design"].as_str().unwrap_or(""),
            v["explicit"].as_str().unwrap_or(""),
            test.start_speed_rad_s,
            test.end_speed_rad_s,
            test.ramp_rad_s2,
            speed_scale_note(&problem)
        );
        println!("  slot  type       release rad/s  first loss rad/s");
        for s in &r.releases {
            let f = |x: Option<f64>| x.map(|v| format!("{v:.1}")).unwrap_or("stays on".into());
            println!(
                "  {:>4}  {:<9} {:>14} {:>17}",
                s.slot,
                s.type_name,
                f(s.speed_rad_s),
                f(s.first_detach_rad_s)
            );
        }
        println!(
            "  staged release: {}",
            r.stages
                .iter()
                .map(|s| format!("{} off above {:.1}", s.lifted, s.speed_rad_s))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(0)
}

/// Trace columns of a run (time, ring speeds and accelerations, per-sprag forces and states).
pub fn trace_columns(run: &RunResult) -> Vec<(String, Vec<f64>)> {
    let Some(trace) = &run.trace else {
        return Vec::new();
    };
    let p = &trace.points;
    let col = |f: &dyn Fn(&model::engine::TracePoint) -> f64| p.iter().map(f).collect::<Vec<f64>>();
    let mut cols = vec![
        ("t_s".to_string(), col(&|x| x.t_s)),
        (
            "inner_speed_rad_s".to_string(),
            col(&|x| x.omega_inner_rad_s),
        ),
        (
            "outer_speed_rad_s".to_string(),
            col(&|x| x.omega_outer_rad_s),
        ),
        (
            "outer_accel_rad_s2".to_string(),
            col(&|x| x.outer_accel_rad_s2),
        ),
        (
            "relative_rotation_rad".to_string(),
            col(&|x| x.relative_rotation_rad),
        ),
        (
            "clutch_torque_n_m".to_string(),
            col(&|x| x.clutch_torque_n_m),
        ),
    ];
    let n = p.first().map(|x| x.normal_force_n.len()).unwrap_or(0);
    for k in 0..n {
        cols.push((
            format!("sprag{k}_normal_force_n"),
            col(&|x| x.normal_force_n[k]),
        ));
        cols.push((format!("sprag{k}_state_code"), col(&|x| x.state[k].code())));
    }
    cols
}

/// `optimize simulate STUDY --design SPEC`.
pub fn simulate(path: &Path, spec: &str, json: bool, trace: Option<&Path>) -> Result<u8> {
    let problem = shared::problem(path)?;
    let design = problem.parse_design(spec)?;
    let started = std::time::Instant::now();
    let (outcome, run) = problem.evaluate_run(&design, trace.is_some());
    let wall_ms = started.elapsed().as_secs_f64() * 1e3;
    let v = run_json(&problem, &design, &outcome, run.as_ref(), wall_ms);
    if let (Some(tpath), Some(r)) = (trace, run.as_ref()) {
        reports::trace::write_trace(tpath, &trace_columns(r))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let f = |x: &serde_json::Value| {
            x.as_f64()
                .map(|v| format!("{v:.6}"))
                .unwrap_or_else(|| "n/a".into())
        };
        println!(
            "design {} ({}), unit reading {}",
            v["design"].as_str().unwrap_or(""),
            v["explicit"].as_str().unwrap_or(""),
            v["unit_reading"].as_str().unwrap_or("")
        );
        // The run's typed status only where it says more than `engaged` (a failure kind).
        let status = run
            .as_ref()
            .filter(|r| r.status != RunStatus::Engaged)
            .map(|r| format!(", run {}", r.status.label()))
            .unwrap_or_default();
        println!(
            "  engaged {}, feasible {}{status}{}",
            v["engaged"],
            v["feasible"],
            v["reason"]
                .as_str()
                .map(|r| format!(" — {r}"))
                .unwrap_or_default()
        );
        let m = &v["metrics"];
        println!(
            "  response time {} s, engagement time {} s, peak outer accel {} rad/s², max speed difference {} rad/s, peak clutch torque {} N·m",
            f(&m["response_time_s"]),
            f(&m["engagement_time_s"]),
            f(&m["peak_outer_accel_rad_s2"]),
            f(&m["max_speed_difference_rad_s"]),
            f(&m["peak_clutch_torque_n_m"])
        );
        if let Some(r) = &run {
            let ro = &r.metrics.engagement_time_readout;
            let ms =
                |v: Option<f64>| v.map_or("not held".to_string(), |t| format!("{:.2}", t * 1e3));
            println!(
                "  engagement time read-out (window {} rad/s, dwell {} ms): {} ms at half the window, {} ms at double, {} ms at half the dwell, {} ms at double",
                ro.window_rad_s,
                ro.hold_s * 1e3,
                ms(ro.half_window_s),
                ms(ro.double_window_s),
                ms(ro.half_hold_s),
                ms(ro.double_hold_s)
            );
        }
        if let Some(r) = &run {
            println!(
                "  solver: {} steps, {} rejected, {} RHS evaluations; engine wall time {:.2} ms",
                r.solver.steps, r.solver.rejected_steps, r.solver.rhs_evaluations, wall_ms
            );
            let mut firsts: Vec<(usize, f64)> = r
                .sprags
                .iter()
                .filter_map(|s| s.first_load_time_s.map(|t| (s.slot, t)))
                .collect();
            firsts.sort_by(|a, b| a.1.total_cmp(&b.1));
            println!(
                "  staged engagement (slot: first load after sync, ms): {}",
                firsts
                    .iter()
                    .map(|(s, t)| format!("{s}:{:.2}", t * 1e3))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
    }
    Ok(0)
}
