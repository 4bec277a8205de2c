//! Golden `summary.json` files: the main job on two small studies writes exactly the reviewed
//! files under `tests/golden/`, every field and number.
//!
//! - `summary.json`: the bundled study (exhaustive) with its analyses cut down to one
//!   robustness sample, one assumption at both ends and two scatter builds per design;
//! - `summary_surrogate.json`: the same study searched by the surrogate (ParEGO, a budget of
//!   16) with a third declared objective, `max_speed_difference_rad_s`, which the summary
//!   keys by its name like the other two, no robustness samples and the same assumption.
//!
//! A change of the schema, the engine or the decision shows up here as a diff of those files,
//! to be reviewed and committed with the change:
//!
//! ```text
//! GOLDEN_WRITE=1 cargo test --release --test e2e golden
//! ```
//!
//! rewrites the files from the runs instead of comparing (then `git diff tests/golden/`).

use std::fs;
use std::path::Path;

use crate::common::*;

/// The small study's text: the bundled study, one robustness sample without the calibrated
/// unknowns, the Hertz limit as the only assumption, one bisection step, two scatter builds.
fn small_study_text() -> String {
    let text = replace_key(
        &study_text(),
        "robustness_samples",
        "robustness_samples = 1",
    );
    let text = replace_key(&text, "robustness_spread", "robustness_spread = 0.0");
    let text = replace_key(&text, "bisection_steps", "bisection_steps = 1");
    let text = replace_key(&text, "scatter_builds", "scatter_builds = 2");
    let cut = text
        .find("\n[[uncertainty.assumption]]")
        .expect("the bundled study lists its assumptions");
    format!(
        "{}\n[[uncertainty.assumption]]\nkey = \"constraints.hertz_limit_mpa\"\nlow = 4200.0\nhigh = 4600.0\nsource = \"hardened bearing steel: 4200 nominal, 4600 maximum\"\n",
        &text[..cut]
    )
}

/// The small study searched by the surrogate with a third declared objective: ParEGO over
/// `max_speed_difference_rad_s` too, a budget of 16, no robustness samples.
fn surrogate_study_text() -> String {
    let text = replace_key(
        &small_study_text(),
        "minimise",
        "minimise = [\"peak_accel_rad_s2\", \"engagement_time_s\", \"max_speed_difference_rad_s\"]",
    );
    let text = replace_key(&text, "strategy", "strategy = \"surrogate\"");
    let text = replace_key(&text, "budget", "budget = 16");
    let text = replace_key(&text, "initial", "initial = 8");
    replace_key(&text, "robustness_samples", "robustness_samples = 0")
}

/// Runs the main job on `study` (written as `<name>.toml` in a fresh folder) and compares its
/// `summary.json` with `tests/golden/<golden>`, or rewrites that file under `GOLDEN_WRITE`.
fn check_golden(name: &str, study: &str, golden: &str) {
    let dir = work_dir(name);
    let file = format!("{name}.toml");
    write_study(&dir, &file, study);
    // Relative paths (the run's folder is `dir`), so that summary.json names no temp folder.
    let (run, out) = main_job(
        &dir,
        Path::new(&file),
        "out",
        Path::new("cache"),
        &["--quiet"],
    );
    run.expect_code(0);
    let written = fs::read_to_string(out.join("summary.json")).expect("summary.json written");
    let _typed = typed_summary(&out);
    let golden = repo().join("tests").join("golden").join(golden);
    if std::env::var_os("GOLDEN_WRITE").is_some() {
        fs::create_dir_all(golden.parent().unwrap()).unwrap();
        fs::write(&golden, &written).unwrap();
        eprintln!("wrote {}", golden.display());
        return;
    }
    let expected = fs::read_to_string(&golden).unwrap_or_else(|e| {
        panic!(
            "read {}: {e} (write it with GOLDEN_WRITE=1 cargo test --release --test e2e golden)",
            golden.display()
        )
    });
    assert_json_eq(
        &serde_json::from_str(&expected).expect("the golden file is JSON"),
        &serde_json::from_str(&written).expect("summary.json is JSON"),
        "the golden summary.json and this run's (GOLDEN_WRITE=1 rewrites the golden file)",
    );
    // Byte for byte too: the same values written the same way.
    assert_eq!(
        expected, written,
        "summary.json's bytes differ from the golden file's"
    );
}

#[test]
fn summary_json_is_the_reviewed_golden_file() {
    check_golden("golden", &small_study_text(), "summary.json");
}

#[test]
fn surrogate_summary_json_with_a_declared_objective_is_the_reviewed_golden_file() {
    check_golden(
        "golden_surrogate",
        &surrogate_study_text(),
        "summary_surrogate.json",
    );
}
