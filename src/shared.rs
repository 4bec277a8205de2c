//! Helpers shared by the subcommands: loading a study into its clutch problem (every problem
//! listed), the sentences on units and the speed scale that every output carries, and small
//! file helpers.

pub mod statics;

use std::path::Path;

use anyhow::{Context, Result};
use optimizer::clutch::problem::ClutchProblem;
use optimizer::clutch::setup::ClutchSetup;
use optimizer::study;

/// Loads a study or fails with every problem listed.
pub fn load(path: &Path) -> Result<study::Study> {
    study::load(path).map_err(|e| anyhow::anyhow!("{e}"))
}

/// Builds the clutch model of a study or fails with every problem listed.
pub fn setup(path: &Path) -> Result<(study::Study, ClutchSetup)> {
    let s = load(path)?;
    let c = optimizer::clutch::setup::setup(&s).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((s, c))
}

/// The clutch problem of a study.
pub fn problem(path: &Path) -> Result<ClutchProblem> {
    let (_s, setup) = setup(path)?;
    ClutchProblem::new(setup).map_err(|e| anyhow::anyhow!("{e}"))
}

/// The sentence on units every report carries.
pub fn units_note(reading: study::UnitReading) -> String {
    format!(
        "SI inside; printed in the unit named by each key (mm, deg, N, N·m, MPa, rad/s, rpm, s). Unit reading of the source study: {}",
        reading.describe()
    )
}

/// The speed scale the engine runs on, stated for every output that carries speeds.
pub fn speed_scale_note(problem: &ClutchProblem) -> String {
    format!(
        "the engagement run's: the lift-off balance's spring moment is scaled so that a baseline sprag's critical speed at rest is {:.1} rad/s (calibrated on the baseline's 1900 rad/s re-bond); the study's lift-off table (1268–1341 rad/s) is on another scale and only shapes the balance; the wear check uses the run's scale",
        problem.engine.baseline_critical_speed_rad_s
    )
}

/// `x` as a JSON number, `null` when it is not finite.
pub fn finite_or_null(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!(x)
    } else {
        serde_json::Value::Null
    }
}

/// Reads a TOML file into `T`, naming the file and line on error.
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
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
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    reports::atomic::write_atomic(path, bytes).map_err(|e| anyhow::anyhow!("{e}"))
}
