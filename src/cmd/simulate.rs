//! `optimize simulate STUDY --design SPEC`: one engagement run (or, with `--scenario liftoff`,
//! the lift-off test) printed as a summary or JSON, optionally with the time history. The runs
//! and their typed answers are [`workflow::single`]; this module prints them.

use std::path::Path;

use anyhow::Result;
use model::engine::RunStatus;
use workflow::shared::{self, speed_scale_note};
use workflow::single::{self, SimulateReport};

/// `optimize simulate STUDY --design SPEC --scenario liftoff`: the lift-off test on the
/// engine's state machine (inner ring held, outer ring spun up), each slot's release speed.
pub fn simulate_liftoff(path: &Path, spec: &str, json: bool) -> Result<u8> {
    let problem = shared::problem(path)?;
    let design = problem.parse_design(spec)?;
    let (report, _) = single::liftoff(&problem, &design)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report.to_json())?);
        return Ok(0);
    }
    let test = &report.ramp;
    println!(
        "lift-off test of {} ({}): inner ring held, outer ring {:.0} → {:.0} rad/s at {:.0} rad/s²; speed scale: {}",
        report.design,
        report.explicit,
        test.start_speed_rad_s,
        test.end_speed_rad_s,
        test.ramp_rad_s2,
        speed_scale_note(&problem)
    );
    println!("  slot  type       release rad/s  first loss rad/s");
    for s in &report.releases {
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
        report
            .stages
            .iter()
            .map(|s| format!("{} off above {:.1}", s.lifted, s.speed_rad_s))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(0)
}

/// `optimize simulate STUDY --design SPEC`.
pub fn simulate(path: &Path, spec: &str, json: bool, trace: Option<&Path>) -> Result<u8> {
    let problem = shared::problem(path)?;
    let design = problem.parse_design(spec)?;
    let run = single::simulate(&problem, &design, trace.is_some());
    if let (Some(tpath), Some(r)) = (trace, run.run.as_ref()) {
        reports::trace::write_trace(tpath, &single::trace_columns(r))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&run.report.to_json())?);
    } else {
        print_text(&run.report);
    }
    Ok(0)
}

/// The text summary of one run.
fn print_text(v: &SimulateReport) {
    let f = |x: Option<f64>| {
        x.filter(|v| v.is_finite())
            .map(|v| format!("{v:.6}"))
            .unwrap_or_else(|| "n/a".into())
    };
    println!(
        "design {} ({}), unit reading {}",
        v.design,
        v.explicit,
        v.unit_reading.tag()
    );
    // The run's typed status only where it says more than `engaged` (a failure kind).
    let status = v
        .run_status
        .filter(|s| *s != RunStatus::Engaged)
        .map(|s| format!(", run {}", s.label()))
        .unwrap_or_default();
    println!(
        "  engaged {}, feasible {}{status}{}",
        v.engaged,
        v.feasible,
        v.reason
            .as_deref()
            .map(|r| format!(" — {r}"))
            .unwrap_or_default()
    );
    let m = v.metrics.as_ref();
    println!(
        "  response time {} s, engagement time {} s, peak outer accel {} rad/s², max speed difference {} rad/s, peak clutch torque {} N·m",
        f(m.and_then(|m| m.response_time_s)),
        f(m.and_then(|m| m.engagement_time_s)),
        f(m.map(|m| m.peak_outer_accel_rad_s2)),
        f(m.map(|m| m.max_speed_difference_rad_s)),
        f(m.map(|m| m.peak_clutch_torque_n_m))
    );
    if let Some(m) = m {
        let ro = &m.engagement_time_readout;
        let ms = |v: Option<f64>| v.map_or("not held".to_string(), |t| format!("{:.2}", t * 1e3));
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
    if let (Some(solver), Some(sprags)) = (&v.solver, &v.sprags) {
        println!(
            "  solver: {} steps, {} rejected, {} RHS evaluations; engine wall time {:.2} ms",
            solver.steps, solver.rejected_steps, solver.rhs_evaluations, v.wall_time_ms
        );
        let mut firsts: Vec<(usize, f64)> = sprags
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
