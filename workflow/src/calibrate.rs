//! `optimize calibrate FILE` as a function: fits the engine's physical unknowns to the baseline
//! reference data and the study's per-type long-sprag averages, and writes the parameter file
//! the study includes (plus a JSON sidecar with the residuals, identifiability and parameter
//! uncertainty for the reports and the robustness analysis). The answer is the typed
//! [`CalibrateReport`]; its [`CalibrateReport::text`] is what the command prints.

use std::path::{Path, PathBuf};

use model::calibration::{
    CalibrationCase, CalibrationResult, CalibrationSetup, CalibrationTargets, FreeParam,
};

use crate::{Error, Result, shared};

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

/// What a calibration did: the fit, how long it took and the two files it wrote.
#[derive(Debug, Clone)]
pub struct CalibrateReport {
    /// The fit (residuals, fitted parameters, identifiability, leave-one-type-out checks).
    pub result: CalibrationResult,
    /// Wall time of the fit (s).
    pub seconds: f64,
    /// The parameter file the study includes (`calibration.output`).
    pub parameter_file: PathBuf,
    /// Its JSON sidecar (same name, `.json`).
    pub sidecar: PathBuf,
}

/// Runs the calibration described by the file at `path` (e.g.
/// `studies/calibration/baseline.toml`) and writes its parameter file and sidecar
/// (atomically, each replacing the old one whole).
pub fn run(path: &Path) -> Result<CalibrateReport> {
    let file: CalibrationFile = read_toml(path)?;
    if file.calibration.unit_reading != "rad" {
        return Err(Error::failed(
            path.display().to_string(),
            format!(
                "key `calibration.unit_reading`: the engine reads the study's engagement figures as \"rad\" (see README); got \"{}\"",
                file.calibration.unit_reading
            ),
        ));
    }
    let base = path.parent().unwrap_or(Path::new("."));
    let study_path = base.join(&file.calibration.study);
    let (_s, setup) = shared::setup(&study_path)?;
    let compliance = model::engine::ChainCompliance::new(setup.clutch());
    let clutch = model::engine::ClutchModel::from_installed(setup.clutch(), &compliance);
    let problem = optimizer::clutch::problem::ClutchProblem::new(setup.clone())?;
    // The designs behind the type averages: each type at each count in the study's default
    // layout (the SPEC `6E` is six E sprags in that layout).
    let layout_of = |spec: &str| -> Result<model::engine::Layout> {
        let d = problem.parse_design(spec).map_err(|e| {
            Error::failed(
                path.display().to_string(),
                format!("targets.type_average: {e}"),
            )
        })?;
        problem
            .layout(&d)
            .map_err(|e| Error::failed(format!("{}: design {spec}", path.display()), e))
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
        .map_err(|e| Error::failed(path.display().to_string(), e))?;
    let seconds = started.elapsed().as_secs_f64();
    let out = base.join(&file.calibration.output);
    write_file_atomic(&out, parameter_file(path, &result).as_bytes())?;
    let sidecar_path = out.with_extension("json");
    let sidecar = result.record(&path.display().to_string());
    let json = serde_json::to_string_pretty(&sidecar)
        .map_err(|e| Error::failed("the calibration sidecar", e))?;
    write_file_atomic(&sidecar_path, json.as_bytes())?;
    Ok(CalibrateReport {
        result,
        seconds,
        parameter_file: out,
        sidecar: sidecar_path,
    })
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

impl CalibrateReport {
    /// The fit as `optimize calibrate` prints it: residuals, objective and acceptance, fitted
    /// parameters, identifiability, leave-one-type-out predictions, the file written.
    pub fn text(&self) -> String {
        use std::fmt::Write as _;
        let (result, seconds) = (&self.result, self.seconds);
        let mut s = String::new();
        macro_rules! println {
            ($($arg:tt)*) => {{
                let _ = writeln!(s, $($arg)*);
            }};
        }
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
        println!("wrote {}", self.parameter_file.display());
        s
    }
}

/// Reads a TOML file into `T`, naming the file and line on error.
fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::failed(format!("reading {}", path.display()), e))?;
    toml::from_str(&text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
            .unwrap_or(0);
        Error::failed(format!("{}:{line}", path.display()), e.message().trim())
    })
}

/// Writes a file atomically: [`reports::atomic::write_atomic`] (temporary file in the same
/// folder, fsync, rename), the one atomic-write helper of the reports and the workflows.
fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    reports::atomic::write_atomic(path, bytes).map_err(|cause| Error::Output {
        context: format!("writing {}", path.display()),
        cause,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bundled study and its calibration copied to a temporary folder, the fit cut to a few
    /// iterations (`edit` changes the calibration file's text further).
    fn copy(edit: impl Fn(String) -> String) -> (tempfile::TempDir, PathBuf) {
        let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let dir = tempfile::tempdir().unwrap();
        let cal = dir.path().join("calibration");
        std::fs::create_dir(&cal).unwrap();
        std::fs::copy(
            repo.join("studies/slow_connect.toml"),
            dir.path().join("slow_connect.toml"),
        )
        .unwrap();
        for f in ["baseline.toml", "baseline_fit.toml", "baseline_fit.json"] {
            std::fs::copy(repo.join("studies/calibration").join(f), cal.join(f)).unwrap();
        }
        let path = cal.join("baseline.toml");
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace("max_iters = 200", "max_iters = 2")
            .replace("restarts = 1", "restarts = 0")
            .replace(
                "leave_one_type_out_iters = 60",
                "leave_one_type_out_iters = 0",
            );
        std::fs::write(&path, edit(text)).unwrap();
        (dir, path)
    }

    #[test]
    fn a_short_fit_writes_both_files_and_reports_its_residuals() {
        let (_dir, path) = copy(|t| t);
        let old = std::fs::read_to_string(path.with_file_name("baseline_fit.toml")).unwrap();
        let report = run(&path).unwrap();
        assert_eq!(
            report.parameter_file,
            path.with_file_name("baseline_fit.toml")
        );
        let written = std::fs::read_to_string(&report.parameter_file).unwrap();
        assert!(
            written.starts_with("# Written by `optimize calibrate"),
            "{written}"
        );
        assert!(written.contains("\n[engine]\n"), "{written}");
        assert_ne!(written, old, "the file was rewritten by this (shorter) fit");
        let sidecar: model::calibration::CalibrationRecord =
            serde_json::from_str(&std::fs::read_to_string(&report.sidecar).unwrap()).unwrap();
        assert_eq!(sidecar.calibration_file, path.display().to_string());
        assert_eq!(sidecar.objective_value, report.result.objective);
        assert!(!report.result.residuals.is_empty());
        let text = report.text();
        for r in &report.result.residuals {
            assert!(text.contains(&r.name), "{} missing from:\n{text}", r.name);
        }
        assert!(text.contains("degrees of freedom"), "{text}");
        assert!(
            text.trim_end()
                .ends_with(&format!("wrote {}", report.parameter_file.display()))
        );
    }

    #[test]
    fn bad_input_names_the_key_or_the_line() {
        let (_dir, path) = copy(|t| t.replace("unit_reading = \"rad\"", "unit_reading = \"rpm\""));
        let e = run(&path).unwrap_err().to_string();
        assert!(
            e.contains("calibration.unit_reading") && e.contains("rpm"),
            "{e}"
        );

        let (_dir, path) = copy(|t| t.replace("restarts = 0", "restarts = \"none\""));
        let text = std::fs::read_to_string(&path).unwrap();
        let line = text
            .lines()
            .position(|l| l.starts_with("restarts"))
            .unwrap()
            + 1;
        let e = run(&path).unwrap_err().to_string();
        assert!(e.contains(&format!("baseline.toml:{line}")), "{e}");
    }
}
