//! Interrupted runs resume from the cache with the same result.
//!
//! The run is a larger variant of the bundled study (both-long-type mixes enabled: several
//! hundred simulations; robustness, sensitivity and scatter off so that every cache entry belongs to the search and the
//! entry count is the number of finished simulations). It is killed once the cache holds about
//! a quarter of the entries:
//!
//! * **SIGINT** (graceful): the process must stop with exit code 130 (the shell's code for
//!   SIGINT), report how many evaluations finished, and have cached exactly those — so the
//!   resumed run simulates exactly the rest and recomputes nothing that had finished.
//! * **SIGKILL**: nothing can run at exit; whatever was in flight is lost (at most `--jobs`
//!   simulations, not observable from outside). What is checked: every entry left on disk
//!   verifies (no corrupt-entry warning when resuming), every design the progress log had
//!   reported done is on disk, and the resumed run reads exactly the entries on disk and
//!   simulates exactly the rest.
//!
//! In both cases the resumed `summary.json` equals an uninterrupted run's except for the
//! provenance counts `evaluations.simulated` / `evaluations.from_cache` (which are checked
//! instead), and the evaluation and Pareto tables are identical except for their `source`
//! column (simulated now or read from the cache).

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::common::*;

const JOBS: &str = "2";

fn variant(dir: &Path) -> PathBuf {
    // No analyses (robustness, sensitivity, scatter): every cache entry belongs to the search
    // or the report's runs.
    let text = replace_key(
        &search_only_text(),
        "two_long_types",
        "two_long_types = true",
    );
    write_study(dir, "interrupt.toml", &text)
}

/// `k` of the last `[stage] k/M designs done` progress line.
fn last_reported_done(stderr: &str) -> usize {
    stderr
        .lines()
        .rev()
        .filter(|l| l.contains(" designs done"))
        .find_map(|l| {
            let (_, rest) = l.split_once("] ")?;
            rest.split('/').next()?.parse().ok()
        })
        .unwrap_or(0)
}

struct Interrupted {
    run: Run,
    entries: usize,
    temp_files: usize,
    at_signal: usize,
}

/// Starts the job on `cache`, waits until `threshold` entries are cached, sends `signal`.
fn interrupt(
    dir: &Path,
    study: &Path,
    tag: &str,
    cache: &Path,
    threshold: usize,
    signal: &str,
) -> Interrupted {
    let out = dir.join(tag);
    let started = start(dir, main_args(study, &out, cache, &["--jobs", JOBS]));
    let t0 = Instant::now();
    let mut child = started;
    loop {
        if let Some(status) = child.child.try_wait().unwrap() {
            panic!(
                "the run ended ({status}) before {threshold} entries were cached; stderr:\n{}",
                child.stderr_so_far()
            );
        }
        if cache_entries(cache).len() >= threshold {
            break;
        }
        assert!(t0.elapsed() < RUN_TIMEOUT, "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    let at_signal = cache_entries(cache).len();
    send_signal(&child.pid(), signal);
    let run = child.wait();
    Interrupted {
        entries: cache_entries(cache).len(),
        temp_files: cache_temp_files(cache).len(),
        at_signal,
        run,
    }
}

/// Resumes on `cache`; checks the result against the reference; returns the resumed summary.
fn resume(
    dir: &Path,
    study: &Path,
    tag: &str,
    cache: &Path,
    reference: &Path,
) -> reports::schema::Summary {
    let (run, out) = main_job(dir, study, tag, cache, &["--jobs", JOBS]);
    run.expect_code(0);
    assert!(
        !run.stderr.contains("corrupt"),
        "every entry left by the interrupted run verifies:\n{}",
        run.stderr
    );
    let s = summary(&out);
    assert_json_eq(
        &without_provenance(&s),
        &without_provenance(&summary(reference)),
        "resumed and uninterrupted summaries",
    );
    for table in ["evaluations.csv", "pareto.csv"] {
        assert_eq!(
            Csv::read(&out.join(table)).without("source"),
            Csv::read(&reference.join(table)).without("source"),
            "{table}"
        );
    }
    s
}

#[test]
fn interrupted_runs_resume_with_the_same_result() {
    let dir = work_dir("interrupt");
    let study = variant(&dir);
    let (r, reference) = main_job(
        &dir,
        &study,
        "reference",
        &dir.join("cache-ref"),
        &["--quiet", "--jobs", JOBS],
    );
    r.expect_code(0);
    let sref = summary(&reference);
    let total = sref.evaluations.simulated;
    // Every simulated design of the search has its entry; beside them are the report's runs
    // (the traces and lift-off tests of the baseline and the recommendation, the study's own
    // designs the search did not simulate), which go through the evaluator and its cache too.
    let entries_ref = cache_entries(&dir.join("cache-ref"));
    assert!(
        entries_ref.len() > total,
        "the search's {total} simulations and the report's runs are cached: {} entries",
        entries_ref.len()
    );
    // A warm re-run simulates nothing, the report's runs included: every simulation writes its
    // entry (a new file renamed into place), so not one entry may change.
    let modified = |paths: &[PathBuf]| -> Vec<(PathBuf, std::time::SystemTime)> {
        paths
            .iter()
            .map(|p| (p.clone(), std::fs::metadata(p).unwrap().modified().unwrap()))
            .collect()
    };
    let before = modified(&entries_ref);
    let (warm, _) = main_job(
        &dir,
        &study,
        "reference-warm",
        &dir.join("cache-ref"),
        &["--quiet", "--jobs", JOBS],
    );
    warm.expect_code(0);
    assert_eq!(
        modified(&cache_entries(&dir.join("cache-ref"))),
        before,
        "a warm run writes no cache entry (it simulates nothing)"
    );
    assert_eq!(
        cache_verdicts(&dir.join("cache-ref")).len(),
        sref.evaluations.screened_by_constraints,
        "one kept verdict per design the screen rejected"
    );
    // A quarter of the way: the progress log (every ~10 %) has reported done counts by then.
    let threshold = (total / 4).max(4);
    eprintln!(
        "reference: {total} simulations, {:.2} s wall; interrupting at ≥ {threshold} entries",
        r.wall.as_secs_f64()
    );

    // (a) SIGINT: graceful.
    let cache = dir.join("cache-int");
    let i = interrupt(&dir, &study, "int", &cache, threshold, "-INT");
    assert_ne!(
        i.run.code,
        Some(0),
        "an interrupted run does not report success"
    );
    assert_eq!(
        i.run.code,
        Some(130),
        "an interrupted run exits with 130 (SIGINT): {:?}\n{}",
        i.run.status,
        i.run.stderr
    );
    assert!(
        i.entries < total,
        "the run was interrupted before it finished ({} of {total})",
        i.entries
    );
    let (completed, requested) = interrupted_counts(&i.run.stderr)
        .unwrap_or_else(|| panic!("stderr reports the interruption:\n{}", i.run.stderr));
    assert_eq!(requested, total);
    assert_eq!(
        completed, i.entries,
        "every evaluation that finished was cached (and only those)"
    );
    assert_eq!(i.temp_files, 0, "a graceful stop leaves no temporary files");
    let s = resume(&dir, &study, "int-resumed", &cache, &reference);
    assert_eq!(s.evaluations.from_cache, i.entries);
    assert_eq!(
        s.evaluations.simulated,
        total - completed,
        "the resumed run recomputes nothing that had finished"
    );
    eprintln!(
        "SIGINT at {} entries: stopped after {completed} of {requested} (in flight at the signal: {}); resumed run: {} from cache, {} simulated",
        i.at_signal,
        completed - i.at_signal,
        s.evaluations.from_cache as u64,
        s.evaluations.simulated as u64
    );

    // (b) SIGKILL: abrupt.
    let cache = dir.join("cache-kill");
    let k = interrupt(&dir, &study, "kill", &cache, threshold, "-KILL");
    assert_eq!(k.run.status.signal(), Some(9), "{:?}", k.run.status);
    assert!(k.entries < total, "killed before it finished");
    assert!(k.entries >= k.at_signal);
    let reported = last_reported_done(&k.run.stderr);
    assert!(
        reported > 0,
        "progress was logged before the kill:\n{}",
        k.run.stderr
    );
    assert!(
        reported <= k.entries,
        "the progress log reported {reported} designs done but only {} are cached",
        k.entries
    );
    let s = resume(&dir, &study, "kill-resumed", &cache, &reference);
    assert_eq!(s.evaluations.from_cache, k.entries);
    assert_eq!(s.evaluations.simulated, total - k.entries);
    eprintln!(
        "SIGKILL at {} entries: {} on disk (last progress line: {reported} done), {} stale temporary file(s); resumed run: {} from cache, {} simulated",
        k.at_signal,
        k.entries,
        k.temp_files,
        s.evaluations.from_cache as u64,
        s.evaluations.simulated as u64
    );
}
