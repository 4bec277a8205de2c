//! `optimize calibrate FILE`: fits the engine's unknowns to the baseline reference data and
//! writes the parameter file the study includes.

use std::path::{Path, PathBuf};

use anyhow::Result;

use crate::shared::{self, read_toml, write_file_atomic};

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
    let (_s, setup) = shared::setup(&study_path)?;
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
