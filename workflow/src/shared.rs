//! What every workflow shares: loading a study into its clutch problem (every problem listed)
//! and the sentences on units and the speed scale that every output carries.

pub mod statics;

use std::path::Path;

use optimizer::clutch::problem::ClutchProblem;
use optimizer::clutch::setup::ClutchSetup;
use optimizer::study;

use crate::Result;

/// Loads a study or fails with every problem listed.
pub fn load(path: &Path) -> Result<study::Study> {
    Ok(study::load(path)?)
}

/// Builds the clutch model of a study or fails with every problem listed.
pub fn setup(path: &Path) -> Result<(study::Study, ClutchSetup)> {
    let s = load(path)?;
    let c = optimizer::clutch::setup::setup(&s)?;
    Ok((s, c))
}

/// The clutch problem of a study.
pub fn problem(path: &Path) -> Result<ClutchProblem> {
    let (_s, setup) = setup(path)?;
    let problem = ClutchProblem::new(setup)?;
    if let Some(Err(p)) = problem.published_choice() {
        return Err(study::StudyError { problems: vec![p] }.into());
    }
    Ok(problem)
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
