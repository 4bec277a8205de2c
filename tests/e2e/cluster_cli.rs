//! `optimize STUDY --scheduler ADDRESS` delegates to the Python package (`python -m sprag`);
//! without the interpreter, the package or dask.distributed it fails before any work with a
//! message naming what is missing and how to install it. (Runs without dask: the interpreters
//! here are a missing file and fresh venvs that have neither package; the run on a real
//! cluster is python/tests/test_cluster.py's.)

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::*;

/// `optimize STUDY --scheduler tcp://127.0.0.1:9 …` with `OPTIMIZE_PYTHON=python` in `dir`.
fn with_python(dir: &Path, python: &Path, extra_env: &[(&str, &Path)]) -> Run {
    let study = write_study(dir, "study.toml", &study_text());
    let args = main_args(
        &study,
        &dir.join("out"),
        &dir.join("cache"),
        &["--scheduler", "tcp://127.0.0.1:9", "--quiet"],
    );
    start_with(dir, args, |c| {
        c.env("OPTIMIZE_PYTHON", python);
        for (k, v) in extra_env {
            c.env(k, v);
        }
    })
    .wait()
}

/// A fresh venv without pip (so without sprag and dask) in `dir`; panics when `python3`
/// cannot make one (the check could not run).
fn bare_venv(dir: &Path) -> PathBuf {
    let venv = dir.join("venv");
    let made = Command::new("python3")
        .args(["-m", "venv", "--without-pip"])
        .arg(&venv)
        .status()
        .expect(
            "python3 is needed to make the test's venv (the Python package's tests need it too)",
        );
    assert!(
        made.success(),
        "python3 -m venv --without-pip failed: {made}"
    );
    venv.join("bin").join("python")
}

#[test]
fn scheduler_without_an_interpreter_names_it() {
    let dir = work_dir("cluster_no_python");
    let missing = dir.join("no-such-python");
    let run = with_python(&dir, &missing, &[]);
    run.expect_code(2);
    assert!(
        run.stderr.contains(&missing.display().to_string())
            && run.stderr.contains("OPTIMIZE_PYTHON")
            && run.stderr.contains("cannot be started"),
        "{}",
        run.stderr
    );
    assert!(!dir.join("out").exists(), "nothing may be written");
}

#[test]
fn scheduler_without_the_package_names_it_and_how_to_install() {
    let dir = work_dir("cluster_no_sprag");
    let python = bare_venv(&dir);
    let run = with_python(&dir, &python, &[]);
    run.expect_code(2);
    assert!(
        run.stderr.contains("cannot import `sprag`")
            && run.stderr.contains("pip install './python[cluster]'"),
        "{}",
        run.stderr
    );
    assert!(!dir.join("out").exists(), "nothing may be written");
}

#[test]
fn scheduler_without_dask_names_it() {
    let dir = work_dir("cluster_no_dask");
    let python = bare_venv(&dir);
    // A stand-in `sprag` package on PYTHONPATH: the probe imports it, then misses
    // `distributed`.
    let fake = dir.join("fake");
    fs::create_dir_all(fake.join("sprag")).unwrap();
    for f in ["__init__.py", "_native.py", "cluster.py"] {
        fs::write(fake.join("sprag").join(f), "").unwrap();
    }
    let run = with_python(&dir, &python, &[("PYTHONPATH", &fake)]);
    run.expect_code(2);
    assert!(
        run.stderr.contains("cannot import `distributed`")
            && run.stderr.contains("dask[distributed]")
            && !run.stderr.contains("cannot import `sprag`"),
        "{}",
        run.stderr
    );
    assert!(!dir.join("out").exists(), "nothing may be written");
}

#[test]
fn scheduler_refuses_no_cache() {
    let dir = work_dir("cluster_no_cache");
    let study = write_study(&dir, "study.toml", &study_text());
    let run = optimize(
        &dir,
        [
            study.display().to_string().as_str(),
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--no-cache",
        ],
    );
    run.expect_code(2);
    assert!(
        run.stderr.contains("--no-cache") && run.stderr.contains("every worker"),
        "{}",
        run.stderr
    );
}
