//! A golden `summary.json`: the main job on a small study (the bundled one with its analyses cut
//! down to one robustness sample, one assumption at both ends and two scatter builds per design)
//! writes exactly the reviewed `tests/golden/summary.json`, every field and number. A change of
//! the schema, the engine or the decision shows up here as a diff of that file, to be reviewed
//! and committed with the change:
//!
//! ```text
//! GOLDEN_WRITE=1 cargo test --release --test e2e golden
//! ```
//!
//! rewrites the file from the run instead of comparing (then `git diff tests/golden/`).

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

#[test]
fn summary_json_is_the_reviewed_golden_file() {
    let dir = work_dir("golden");
    write_study(&dir, "golden.toml", &small_study_text());
    // Relative paths (the run's folder is `dir`), so that summary.json names no temp folder.
    let (run, out) = main_job(
        &dir,
        Path::new("golden.toml"),
        "out",
        Path::new("cache"),
        &["--quiet"],
    );
    run.expect_code(0);
    let written = fs::read_to_string(out.join("summary.json")).expect("summary.json written");
    let _typed = typed_summary(&out);
    let golden = repo().join("tests").join("golden").join("summary.json");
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
