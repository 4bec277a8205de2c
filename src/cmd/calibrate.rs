//! `optimize calibrate FILE`: fits the engine's physical unknowns to the baseline reference
//! data and the study's per-type long-sprag averages, and writes the parameter file the study
//! includes (plus a JSON sidecar with the residuals, identifiability and parameter
//! uncertainty for the reports and the robustness analysis).

use std::path::{Path, PathBuf};

use anyhow::Result;
use model::calibration::{
    CalibrationCase, CalibrationResult, CalibrationSetup, CalibrationTargets, FreeParam,
};

use anyhow::Context as _;
use workflow::shared;

/// The calibration file (`studies/calibration/baseline.toml`).
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    calibration: CalibrationMeta,
    targets: CalibrationTargets,
    free: Vec<FreeParam>,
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
    /// Nelder–Mead iterations of each leave-one-type-out refit (0: no check).
    leave_one_type_out_iters: u64,
}

/// `optimize calibrate FILE`: fits, writes the parameter file and its sidecar, prints the fit.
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
    // The designs behind the type averages: each type at each count in the study's default
    // layout (the SPEC `6E` is six E sprags in that layout).
    let layout_of = |spec: &str| -> Result<model::engine::Layout> {
        let d = problem
            .parse_design(spec)
            .map_err(|e| anyhow::anyhow!("{}: targets.type_average: {e}", path.display()))?;
        problem
            .layout(&d)
            .map_err(|e| anyhow::anyhow!("{}: design {spec}: {e}", path.display()))
    };
    let mut cases = Vec::new();
    for ta in &file.targets.type_average {
        for &c in &ta.counts {
            cases.push(CalibrationCase {
                type_name: ta.type_name.clone(),
                count: c,
                layout: layout_of(&format!("{c}{}", ta.type_name))?,
            });
        }
    }
    let cal = CalibrationSetup {
        targets: file.targets,
        free: file.free,
        fixed: file.fixed,
        scenario: problem.scenario,
        settings: problem.solver,
        baseline_layout: layout_of("baseline")?,
        cases,
        max_iters: file.settings.max_iters,
        restarts: file.settings.restarts,
        simplex_step: file.settings.simplex_step,
        leave_one_type_out: (file.settings.leave_one_type_out_iters > 0)
            .then_some(file.settings.leave_one_type_out_iters),
    };
    let started = std::time::Instant::now();
    let result = model::calibration::calibrate(&clutch, &cal)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let out = base.join(&file.calibration.output);
    write_file_atomic(&out, parameter_file(path, &result).as_bytes())?;
    let sidecar = result.record(&path.display().to_string());
    write_file_atomic(
        &out.with_extension("json"),
        serde_json::to_string_pretty(&sidecar)?.as_bytes(),
    )?;
    print_fit(&result, started.elapsed().as_secs_f64());
    println!("wrote {}", out.display());
    Ok(0)
}

/// The parameter file the study includes: the fitted `[engine]` table, with the fit's
/// residuals as comments.
fn parameter_file(path: &Path, result: &CalibrationResult) -> String {
    let mut text = format!(
        "# Written by `optimize calibrate {}`; do not edit by hand.\n# Unit reading: rad. Objective {:.6} (weighted squared residuals), {} degrees of freedom, {} Nelder–Mead iterations, {} engine runs.\n",
        path.display(),
        result.objective,
        result.degrees_of_freedom,
        result.iterations,
        result.evaluations
    );
    for r in &result.residuals {
        text.push_str(&format!(
            "# residual {}: target {:.6} model {:.6} ({:+.2} %)\n",
            r.name,
            r.target,
            r.model,
            100.0 * r.residual
        ));
    }
    let table = toml::to_string(&result.params).unwrap_or_default();
    text.push_str("\n[engine]\n");
    text.push_str(&table);
    text
}

fn print_fit(result: &CalibrationResult, seconds: f64) {
    println!(
        "calibration of the engine (unit reading: rad) on the baseline and the long types' averages, {seconds:.1} s:"
    );
    println!(
        "  {:<38} {:>12} {:>12} {:>10}",
        "target", "study", "model", "residual"
    );
    for r in &result.residuals {
        println!(
            "  {:<38} {:>12.6} {:>12.6} {:>+9.2}%",
            r.name,
            r.target,
            r.model,
            100.0 * r.residual
        );
    }
    println!(
        "  objective {:.6}, {} degrees of freedom, {} iterations, {} engine runs, accepted (baseline |r| ≤ 5 %, type changes within 10 points): {}",
        result.objective,
        result.degrees_of_freedom,
        result.iterations,
        result.evaluations,
        result.accepted
    );
    for f in &result.fitted {
        println!(
            "  fitted {:<30} {:.6e} in [{:e}, {:e}]{}{}",
            f.name,
            f.value,
            f.lower,
            f.upper,
            f.at_bound
                .as_ref()
                .map(|b| format!(" AT THE {b} BOUND"))
                .unwrap_or_default(),
            f.relative_std
                .map(|s| format!(", relative std {:.3}", s))
                .unwrap_or_default()
        );
    }
    let id = &result.identifiability;
    println!(
        "  identifiability: singular values {:?}, condition number {:.3e}",
        id.singular_values
            .iter()
            .map(|v| format!("{v:.3e}"))
            .collect::<Vec<_>>(),
        id.condition_number
    );
    for l in &result.leave_one_type_out {
        println!("  leave out {}:", l.type_name);
        for r in &l.predicted {
            println!(
                "    {:<36} study {:>+8.2}% predicted {:>+8.2}% residual {:>+8.2}%",
                r.name,
                100.0 * r.target,
                100.0 * r.model,
                100.0 * r.residual
            );
        }
    }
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

/// Writes a file atomically: [`reports::atomic::write_atomic`] (temporary file in the same
/// folder, fsync, rename), the one atomic-write helper of the reports and the binary.
fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    reports::atomic::write_atomic(path, bytes).map_err(|e| anyhow::anyhow!("{e}"))
}
