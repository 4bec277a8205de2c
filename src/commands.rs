//! The commands of `optimize`, on top of the library crates. anyhow lives here and in main only.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use model::engine::RunResult;
use optimizer::clutch::design::{Design, SpecContext, parse_spec};
use optimizer::clutch::problem::ClutchProblem;
use optimizer::clutch::setup::ClutchSetup;
use optimizer::clutch::space;
use optimizer::problem::{Outcome, Problem};
use optimizer::study;

/// Options of the main job.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Output folder (default results/<study name>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Parallel evaluations (never inside one simulation).
    #[arg(long, default_value_t = default_jobs())]
    pub jobs: usize,
    /// Cache directory (default: $OPTIMIZE_CACHE_DIR or .optimize-cache).
    #[arg(long)]
    pub cache_dir: Option<PathBuf>,
    /// Bypass the evaluation cache.
    #[arg(long)]
    pub no_cache: bool,
    /// Override the study's search strategy.
    #[arg(long, value_parser = ["exhaustive", "surrogate"])]
    pub strategy: Option<String>,
    /// Override the study's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

fn default_jobs() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Loads a study or fails with every problem listed.
fn load(path: &Path) -> Result<study::Study> {
    study::load(path).map_err(|e| anyhow::anyhow!("{e}"))
}

/// `optimize check STUDY`: the file (schema, values) and then the clutch it describes
/// (geometry that can be built and installed, parameter sections, the rule), every problem listed.
pub fn check(path: &Path) -> Result<u8> {
    let problem = problem(path)?;
    let s = &problem.setup.study;
    crate::run::rule(&problem)?;
    let candidates = space::candidates(s);
    println!(
        "{}: study `{}` is valid ({} sprag types, {} candidate designs, unit reading: {})",
        path.display(),
        s.name,
        s.types.len(),
        candidates.len(),
        s.unit_reading.tag()
    );
    Ok(0)
}

/// Builds the clutch model of a study or fails with every problem listed.
pub fn setup(path: &Path) -> Result<(study::Study, ClutchSetup)> {
    let s = load(path)?;
    let c = optimizer::clutch::setup::setup(&s).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((s, c))
}

/// Statics of every type of a study as JSON values (the `statics --json` shape).
pub fn statics_json(setup: &ClutchSetup) -> Result<serde_json::Value> {
    let clutch = setup.clutch();
    let mut types = Vec::new();
    for entry in setup.catalog.types() {
        let st = constraints::statics::type_statics(&entry.sprag, clutch)
            .with_context(|| format!("statics of type {}", entry.sprag.name))?;
        let capacity = if entry.is_long {
            constraints::statics::capacity_table(&entry.sprag, clutch)?
                .into_iter()
                .map(|r| serde_json::json!({"count": r.count, "capacity_n_m": r.capacity_n_m}))
                .collect()
        } else {
            Vec::new()
        };
        let loaded = st.loaded.as_ref().map(|l| {
            serde_json::json!({
                "attitude_deg": l.attitude_rad.to_degrees(),
                "inner_wedge_angle_deg": l.inner_wedge_angle_rad.to_degrees(),
                "outer_wedge_angle_deg": l.outer_wedge_angle_rad.to_degrees(),
                "inner_normal_force_n": l.inner_normal_force_n,
                "outer_normal_force_n": l.outer_normal_force_n,
                "lift_used_mm": l.lift_used_m * 1e3,
            })
        });
        let constraints: serde_json::Map<String, serde_json::Value> = st
            .constraints
            .iter()
            .map(|(k, c)| {
                (
                    k.clone(),
                    serde_json::json!({"ok": c.ok, "margin": finite_or_null(c.margin), "detail": c.detail}),
                )
            })
            .collect();
        types.push(serde_json::json!({
            "name": st.name,
            "difference_mm": st.difference_m * 1e3,
            "centre_distance_mm": entry.sprag.centre_distance_m * 1e3,
            "centre_corner_deg": entry.sprag.centre_corner_rad.to_degrees(),
            "limit_attitude_deg": st.limit_attitude_rad.to_degrees(),
            "inner_wedge_angle_deg": st.limit_inner_wedge_angle_rad.to_degrees(),
            "outer_wedge_angle_deg": st.limit_outer_wedge_angle_rad.to_degrees(),
            "design_torque_n_m": st.design_torque_n_m,
            "inner_normal_force_n": st.limit_inner_normal_force_n,
            "outer_normal_force_n": st.limit_outer_normal_force_n,
            "installed_attitude_deg": st.installed_attitude_rad.to_degrees(),
            "loaded": loaded,
            "lift_needed_mm": st.lift_needed_m * 1e3,
            "lift_available_mm": st.lift_available_m * 1e3,
            "pce_margin": st.pce_margin,
            "reference_clearance_mm": st.reference_clearance_m * 1e3,
            "p0_inner_mpa": st.inner_contact.peak_pressure_pa * 1e-6,
            "p0_outer_mpa": st.outer_contact.peak_pressure_pa * 1e-6,
            "ring_hoop_stress_mpa": st.ring_stress.outer_hoop_pa * 1e-6,
            "ring_total_stress_mpa": st.ring_stress.outer_total_pa * 1e-6,
            "min_long_count": st.min_long_count,
            "long_only_capacity": capacity,
            "liftoff_rad_s_min": st.liftoff_band.min_rad_s,
            "liftoff_rad_s_max": st.liftoff_band.max_rad_s,
            "liftoff_rpm_min": st.liftoff_band.min_rpm,
            "liftoff_rpm_max": st.liftoff_band.max_rpm,
            "run_liftoff_rad_s_min": entry.liftoff_band.min_rad_s,
            "run_liftoff_rad_s_max": entry.liftoff_band.max_rad_s,
            "constraints": constraints,
        }));
    }
    // Lift-off rise per 0.005 mm of difference, from the model (not forced).
    let mut rises = Vec::new();
    for w in types.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let (da, db) = (
            a["difference_mm"].as_f64().unwrap_or(0.0),
            b["difference_mm"].as_f64().unwrap_or(0.0),
        );
        let (la, lb) = (
            a["liftoff_rad_s_min"].as_f64().unwrap_or(f64::NAN),
            b["liftoff_rad_s_min"].as_f64().unwrap_or(f64::NAN),
        );
        if db > da {
            rises.push(serde_json::json!({
                "from": a["name"], "to": b["name"],
                "rise_percent_per_0_005_mm": 100.0 * ((lb / la) - 1.0) * 0.005 / (db - da),
            }));
        }
    }
    Ok(serde_json::json!({
        "study": setup.study.name,
        "units": units_note(setup.study.unit_reading),
        "unit_reading": setup.study.unit_reading.tag(),
        "design_torque_n_m": clutch.design_torque_n_m(),
        "required_engagement_torque_n_m": clutch.params().load.required_engagement_torque_n_m,
        "lift_budget_mm": clutch.lift_budget_m() * 1e3,
        "installed_gap_mm": clutch.installed_gap_m() * 1e3,
        "installed_attitude_deg": clutch.installed_attitude_rad().to_degrees(),
        "geometry_mm": {
            "inner_race_radius": setup.geometry.inner_race_radius_m * 1e3,
            "outer_race_radius": setup.geometry.outer_race_radius_m * 1e3,
            "inner_cam_radius": setup.geometry.inner_cam_radius_m * 1e3,
            "outer_cam_radius": setup.geometry.outer_cam_radius_m * 1e3,
        },
        "types": types,
        "liftoff_rise": rises,
    }))
}

/// The sentence on units every report carries.
pub fn units_note(reading: study::UnitReading) -> String {
    format!(
        "SI inside; printed in the unit named by each key (mm, deg, N, N·m, MPa, rad/s, rpm, s). Unit reading of the source study: {}",
        reading.describe()
    )
}

fn finite_or_null(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!(x)
    } else {
        serde_json::Value::Null
    }
}

/// `optimize statics STUDY`.
pub fn statics(path: &Path, json: bool) -> Result<u8> {
    let (_s, setup) = setup(path)?;
    let v = statics_json(&setup)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(0);
    }
    println!(
        "Statics of study `{}` ({})",
        setup.study.name,
        v["units"].as_str().unwrap_or("")
    );
    println!(
        "design torque {:.3} N·m, required engagement torque {:.3} N·m, lift budget {:.4} mm, installed attitude {:.2}°",
        v["design_torque_n_m"].as_f64().unwrap_or(f64::NAN),
        v["required_engagement_torque_n_m"]
            .as_f64()
            .unwrap_or(f64::NAN),
        v["lift_budget_mm"].as_f64().unwrap_or(f64::NAN),
        v["installed_attitude_deg"].as_f64().unwrap_or(f64::NAN)
    );
    println!(
        "{:<9} {:>7} {:>7} {:>7} {:>9} {:>9} {:>8} {:>8} {:>7} {:>7} {:>7} {:>7} {:>5} {:>15} {:>15}  failing checks",
        "type",
        "Δ mm",
        "V °",
        "W °",
        "N_i N",
        "N_o N",
        "need mm",
        "avail mm",
        "PCE",
        "p0i MPa",
        "p0o MPa",
        "ring MPa",
        "min n",
        "lift-off rad/s",
        "run-scale rad/s"
    );
    let f = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
    for t in v["types"].as_array().into_iter().flatten() {
        let failing: Vec<String> = t["constraints"]
            .as_object()
            .into_iter()
            .flatten()
            .filter(|(_, c)| c["ok"] == serde_json::json!(false))
            .map(|(k, c)| format!("{k} ({:.4})", f(&c["margin"])))
            .collect();
        println!(
            "{:<9} {:>7.3} {:>7.4} {:>7.4} {:>9.2} {:>9.2} {:>8.4} {:>8.4} {:>7.4} {:>7.0} {:>7.0} {:>7.0} {:>5} {:>7.1}-{:<7.1} {:>7.1}-{:<7.1}  {}",
            t["name"].as_str().unwrap_or(""),
            f(&t["difference_mm"]),
            f(&t["inner_wedge_angle_deg"]),
            f(&t["outer_wedge_angle_deg"]),
            f(&t["inner_normal_force_n"]),
            f(&t["outer_normal_force_n"]),
            f(&t["lift_needed_mm"]),
            f(&t["lift_available_mm"]),
            f(&t["pce_margin"]),
            f(&t["p0_inner_mpa"]),
            f(&t["p0_outer_mpa"]),
            f(&t["ring_total_stress_mpa"]),
            t["min_long_count"]
                .as_u64()
                .map(|n| n.to_string())
                .unwrap_or_else(|| "-".into()),
            f(&t["liftoff_rad_s_min"]),
            f(&t["liftoff_rad_s_max"]),
            f(&t["run_liftoff_rad_s_min"]),
            f(&t["run_liftoff_rad_s_max"]),
            if failing.is_empty() {
                "none".to_string()
            } else {
                failing.join(", ")
            }
        );
    }
    println!(
        "(lift-off: the moment balance on the study's lift-off-table scale, and on the engagement run's scale that the engine and the wear check use — README \"Speed scale\")"
    );
    println!(
        "(checks of a single-type clutch of each type at the design torque, the study's limit state: a long type reaches its limit just before T_d because its V_lim is smaller; designs are checked at the required engagement torque and the engagement run's loads)"
    );
    println!("\nLong-only capacity (N·m carried by n long sprags alone at their limit attitude):");
    let long: Vec<&serde_json::Value> = v["types"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|t| f(&t["difference_mm"]) > 0.0)
        .collect();
    print!("{:<9}", "n");
    for t in &long {
        print!(" {:>8}", t["name"].as_str().unwrap_or(""));
    }
    println!();
    for n in 1..=setup.study.clutch.sprag_count.min(8) {
        print!("{n:<9}");
        for t in &long {
            let c = t["long_only_capacity"]
                .as_array()
                .and_then(|a| a.get(n - 1))
                .map(|r| f(&r["capacity_n_m"]))
                .unwrap_or(f64::NAN);
            print!(" {c:>8.3}");
        }
        println!();
    }
    println!("\nLift-off rise per 0.005 mm of wedge difference (model result, band minimum):");
    for r in v["liftoff_rise"].as_array().into_iter().flatten() {
        println!(
            "  {} -> {}: {:+.2} %",
            r["from"].as_str().unwrap_or(""),
            r["to"].as_str().unwrap_or(""),
            f(&r["rise_percent_per_0_005_mm"])
        );
    }
    Ok(0)
}

/// The clutch problem of a study.
fn problem(path: &Path) -> Result<ClutchProblem> {
    let (_s, setup) = setup(path)?;
    ClutchProblem::new(setup).map_err(|e| anyhow::anyhow!("{e}"))
}

/// Parses a design SPEC in the context of a problem's study.
pub fn parse_design(problem: &ClutchProblem, spec: &str) -> Result<Design> {
    let study = &problem.setup.study;
    let names = problem.setup.long_type_names();
    let allowed = space::allowed_global_slots(study);
    let named = space::named_designs(study);
    let ctx = SpecContext {
        sprag_count: study.clutch.sprag_count,
        type_names: &names,
        allowed_slots: &allowed,
        named: &named,
    };
    Ok(parse_spec(spec, &ctx)?)
}

/// The short SPEC of a design: `6E` when it is the default layout of its count, else explicit.
pub fn short_spec(problem: &ClutchProblem, design: &Design) -> String {
    let types = design.long_types();
    if types.len() == 1 {
        let short = format!("{}{}", design.long_count(), types[0]);
        if parse_design(problem, &short).ok().as_ref() == Some(design) {
            return short;
        }
    }
    if let Some((name, _)) = space::named_designs(&problem.setup.study)
        .into_iter()
        .find(|(_, d)| d == design)
    {
        return name;
    }
    design.explicit_spec()
}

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
        })
    });
    serde_json::json!({
        "design": short_spec(problem, design),
        "explicit": design.explicit_spec(),
        "types": design.long_types(),
        "slots": design.long_slots(),
        "unit_reading": problem.setup.study.unit_reading.tag(),
        "units": units_note(problem.setup.study.unit_reading),
        "engaged": run.map(|r| r.engaged).unwrap_or(false),
        "run_failed": run.map(|r| r.failed).unwrap_or(true),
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

/// The speed scale the engine runs on, stated for every output that carries speeds.
pub fn speed_scale_note(problem: &ClutchProblem) -> String {
    format!(
        "the engagement run's: the lift-off balance's spring moment is scaled so that a baseline sprag's critical speed at rest is {:.1} rad/s (calibrated on the baseline's 1900 rad/s re-bond); the study's lift-off table (1268–1341 rad/s) is on another scale and only shapes the balance; the wear check uses the run's scale",
        problem.engine.baseline_critical_speed_rad_s
    )
}

/// `optimize simulate STUDY --design SPEC --scenario liftoff`: the lift-off test on the
/// engine's state machine (inner ring held, outer ring spun up), each slot's release speed.
pub fn simulate_liftoff(path: &Path, spec: &str, json: bool) -> Result<u8> {
    let problem = problem(path)?;
    let design = parse_design(&problem, spec)?;
    let layout = problem
        .layout(&design)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let compliance = model::engine::ChainCompliance::new(problem.setup.clutch());
    let clutch = model::engine::ClutchModel::from_installed(problem.setup.clutch(), &compliance);
    let test = model::engine::LiftoffTest::default();
    let r = model::engine::liftoff_test(&clutch, &layout, &problem.engine, &test, &problem.solver)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let v = serde_json::json!({
        "design": short_spec(&problem, &design),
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
    let problem = problem(path)?;
    let design = parse_design(&problem, spec)?;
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
        println!(
            "  engaged {}, feasible {}{}",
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

/// `optimize evaluate STUDY`: designs as JSON lines on stdin (`{"design": "6E"}` or a bare
/// SPEC string), one JSON line per design on stdout, in input order, through the same evaluator
/// and cache.
///
/// Streaming: with `batch == 1` (the default) each line is evaluated and its answer written and
/// flushed before the next line is read, so one long-lived process serves an ask/tell loop.
/// With `batch = N > 1` up to N designs are collected and evaluated together (in parallel with
/// `--jobs`); a blank line or the end of input answers a partial batch at once.
pub fn evaluate(
    path: &Path,
    cache_dir: Option<PathBuf>,
    no_cache: bool,
    jobs: usize,
    batch: usize,
) -> Result<u8> {
    use std::io::{BufRead, Write};
    let problem = problem(path)?;
    let cache = if no_cache {
        None
    } else {
        let dir = optimizer::cache::Cache::resolve_dir(cache_dir.as_deref());
        Some(
            optimizer::cache::Cache::open(&dir)
                .with_context(|| format!("opening the cache {}", dir.display()))?,
        )
    };
    let evaluator = optimizer::evaluator::Evaluator::new(&problem, cache, jobs)
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .with_progress(Box::new(optimizer::progress::SilentProgress));
    let batch = batch.max(1);
    // Lines read but not answered yet, in input order: a design to evaluate or an error answer.
    let mut pending: Vec<std::result::Result<Design, serde_json::Value>> = Vec::new();
    let stdout = std::io::stdout();
    let flush = |pending: &mut Vec<std::result::Result<Design, serde_json::Value>>| -> Result<()> {
        let designs: Vec<Design> = pending
            .iter()
            .filter_map(|p| p.as_ref().ok().cloned())
            .collect();
        let records = if designs.is_empty() {
            Vec::new()
        } else {
            evaluator
                .evaluate(&designs)
                .map_err(|e| anyhow::anyhow!("{e}"))?
        };
        let mut rec = records.into_iter();
        let mut out = stdout.lock();
        for slot in pending.drain(..) {
            let v = match slot {
                Err(err) => err,
                Ok(_) => {
                    let Some(r) = rec.next() else { break };
                    evaluate_answer(&problem, &r)
                }
            };
            writeln!(out, "{}", serde_json::to_string(&v)?).context("writing stdout")?;
        }
        out.flush().context("writing stdout")?;
        Ok(())
    };
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line.context("reading stdin")?;
        let text = line.trim();
        if text.is_empty() {
            // A blank line answers a partial batch now.
            flush(&mut pending)?;
            continue;
        }
        let spec = match serde_json::from_str::<serde_json::Value>(text) {
            Ok(serde_json::Value::Object(o)) => {
                o.get("design").and_then(|d| d.as_str()).map(str::to_string)
            }
            Ok(serde_json::Value::String(s)) => Some(s),
            _ => Some(text.to_string()),
        };
        pending.push(match spec.map(|s| parse_design(&problem, &s)) {
            Some(Ok(d)) => Ok(d),
            Some(Err(e)) => Err(serde_json::json!({"line": n + 1, "error": e.to_string()})),
            None => Err(serde_json::json!({"line": n + 1, "error": "expected {\"design\": SPEC}"})),
        });
        let waiting = pending.iter().filter(|p| p.is_ok()).count();
        // A full batch, or only error answers waiting (nothing to evaluate): answer now.
        if waiting >= batch || waiting == 0 {
            flush(&mut pending)?;
        }
    }
    flush(&mut pending)?;
    Ok(0)
}

/// The JSON answer of `optimize evaluate` for one evaluated design.
fn evaluate_answer(
    problem: &ClutchProblem,
    r: &optimizer::evaluator::Record<Design>,
) -> serde_json::Value {
    let o = &r.outcome;
    serde_json::json!({
        "design": short_spec(problem, &r.design),
        "explicit": r.design.explicit_spec(),
        "source": format!("{:?}", r.source).to_lowercase(),
        "feasible": o.is_feasible(),
        "failure": o.failure,
        "objectives": o.objectives.as_ref().map(|v| problem.objective_names().into_iter().zip(v.iter().copied()).collect::<std::collections::BTreeMap<_, _>>()),
        "metrics": o.metrics,
        "margins": o.constraints.iter().map(|c| (c.name.clone(), serde_json::json!({"ok": c.ok, "margin": finite_or_null(c.margin)}))).collect::<serde_json::Map<_, _>>(),
        "unit_reading": problem.setup.study.unit_reading.tag(),
    })
}

/// The calibration file (`studies/calibration/baseline.toml`).
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    calibration: CalibrationMeta,
    targets: model::calibration::CalibrationTargets,
    free: Vec<model::calibration::FreeParam>,
    fixed: model::engine::EngineParams,
    settings: FitSettings,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationMeta {
    study: PathBuf,
    output: PathBuf,
    unit_reading: String,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FitSettings {
    max_iters: u64,
    restarts: u32,
    simplex_step: f64,
    robust_tightening: Option<f64>,
}

/// Reads a TOML file into `T`, naming the file and line on error.
fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    toml::from_str(&text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
            .unwrap_or(0);
        anyhow::anyhow!("{}:{line}: {}", path.display(), e.message().trim())
    })
}

/// `optimize calibrate FILE`: fits the engine's unknowns to the baseline data and writes the
/// parameter file the study includes (plus a JSON sidecar with the residuals for reports).
pub fn calibrate(path: &Path) -> Result<u8> {
    let file: CalibrationFile = read_toml(path)?;
    if file.calibration.unit_reading != "rad" {
        anyhow::bail!(
            "{}: key `calibration.unit_reading`: the engine reads the study's engagement figures as \"rad\" (see README); got \"{}\"",
            path.display(),
            file.calibration.unit_reading
        );
    }
    let base = path.parent().unwrap_or(Path::new("."));
    let study_path = base.join(&file.calibration.study);
    let (_s, setup) = setup(&study_path)?;
    let compliance = model::engine::ChainCompliance::new(setup.clutch());
    let clutch = model::engine::ClutchModel::from_installed(setup.clutch(), &compliance);
    let problem = optimizer::clutch::problem::ClutchProblem::new(setup.clone())
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let cal = model::calibration::CalibrationSetup {
        targets: file.targets,
        free: file.free,
        fixed: file.fixed,
        scenario: problem.scenario,
        settings: problem.solver,
        max_iters: file.settings.max_iters,
        restarts: file.settings.restarts,
        simplex_step: file.settings.simplex_step,
        robust_tightening: file.settings.robust_tightening,
    };
    let started = std::time::Instant::now();
    let result = model::calibration::calibrate(&clutch, setup.study.clutch.sprag_count, &cal)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let out = base.join(&file.calibration.output);
    let p = &result.params;
    let mut text = String::new();
    text.push_str(&format!(
        "# Written by `optimize calibrate {}`; do not edit by hand.\n# Unit reading: rad. Objective {:.6} (sum of squared relative residuals), {} Nelder–Mead iterations, {} engine runs.\n",
        path.display(),
        result.objective,
        result.iterations,
        result.evaluations
    ));
    for r in &result.residuals {
        text.push_str(&format!(
            "# residual {}: target {} model {:.6} ({:+.2} %)\n",
            r.name,
            r.target,
            r.model,
            100.0 * r.relative
        ));
    }
    text.push_str(&format!(
        "\n[engine]\ninner_inertia_kg_m2 = {:?}\nouter_inertia_kg_m2 = {:?}\nmotor_torque_n_m = {:?}\nload_torque_n_m = {:?}\nbaseline_critical_speed_rad_s = {:?}\nrestitution = {:?}\nstatic_friction = {:?}\nkinetic_friction = {:?}\n",
        p.inner_inertia_kg_m2,
        p.outer_inertia_kg_m2,
        p.motor_torque_n_m,
        p.load_torque_n_m,
        p.baseline_critical_speed_rad_s,
        p.restitution,
        p.static_friction,
        p.kinetic_friction
    ));
    write_file_atomic(&out, text.as_bytes())?;
    let sidecar = serde_json::json!({
        "calibration_file": path.display().to_string(),
        "unit_reading": result.unit_reading,
        "objective": "sum of weighted squared relative residuals (weights 1, 1, 1, 1, 100) over response time, engagement time, peak outer-ring acceleration, maximum speed difference and the re-bond speed",
        "optimiser": "argmin Nelder-Mead on logistic-transformed bounded parameters, fixed start and restarts",
        "objective_value": result.objective,
        "iterations": result.iterations,
        "engine_runs": result.evaluations,
        "accepted": result.accepted,
        "fitted": result.fitted.iter().map(|(k, v)| serde_json::json!({"name": k.key(), "value": v})).collect::<Vec<_>>(),
        "params": result.params,
        "residuals": result.residuals,
    });
    write_file_atomic(
        &out.with_extension("json"),
        serde_json::to_string_pretty(&sidecar)?.as_bytes(),
    )?;
    println!(
        "calibration of the baseline engagement (unit reading: rad), {:.1} s:",
        started.elapsed().as_secs_f64()
    );
    println!(
        "  {:<28} {:>12} {:>12} {:>9}",
        "quantity", "target", "model", "residual"
    );
    for r in &result.residuals {
        println!(
            "  {:<28} {:>12.6} {:>12.6} {:>+8.2}%",
            r.name,
            r.target,
            r.model,
            100.0 * r.relative
        );
    }
    println!(
        "  objective {:.6}, {} iterations, {} engine runs, accepted (|r| ≤ 15 % on t_r, t_e, peak, Δω_max): {}",
        result.objective, result.iterations, result.evaluations, result.accepted
    );
    for (k, v) in &result.fitted {
        println!("  fitted {:<24} {:.6e}", k.key(), v);
    }
    println!("wrote {}", out.display());
    Ok(0)
}

/// Writes a file atomically (temporary file in the same folder, then rename).
fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}

/// `optimize bench`.
pub fn bench(which: &str, study: Option<&Path>) -> Result<u8> {
    crate::bench::run(which, study)
}

/// The main job.
pub fn run(path: &Path, args: &RunArgs) -> Result<u8> {
    crate::run::run(path, args)
}
