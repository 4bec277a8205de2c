//! A results set is written whole, and the main job fails early and clearly when it cannot be.
//!
//! * An unwritable `--out` (a path under a regular file, a special file, a folder holding other
//!   files) fails with exit 2 and a message naming it before the first simulation: the cache
//!   folder is never created and the search never logs its start.
//! * A re-run into a complete results folder that fails while writing (over a file-size
//!   limit, `RLIMIT_FSIZE`, after some of the new files were written) exits 2 naming the file
//!   and EFBIG in words, and leaves the old set byte for byte, with no temporary folder beside
//!   it; the same re-run without the limit replaces the set with a consistent new one.
//! * SIGTERM and SIGHUP stop the run as SIGINT does: exit 130, the same counts and resume
//!   note, every finished evaluation cached, and the resumed run recomputes none of them.
//! * Result files are 0644 and folders 0755 under umask 022.
//!
//! The study is the bundled one without robustness, sensitivity and scatter (its search only,
//! a few seconds warm); two variants differ only in the rule's order, so they share every
//! cache entry and (checked) recommend different designs.

use std::collections::BTreeMap;
use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use crate::common::*;

/// The study's search only (no analyses), with the rule's `order` line replaced by `order`.
fn search_only(dir: &Path, file: &str, order: &str) -> PathBuf {
    write_study(dir, file, &replace_key(&search_only_text(), "order", order))
}

/// Rule A (the study's: peak acceleration first, then engagement time) and rule B (engagement
/// time alone, then the study's tie-breaks: fewer long sprags first). Since engine-4.1 the
/// engagement-time-first order with the peak second also picks 12B, so B drops the peak: the
/// test needs two rules that pick different designs from the same simulations.
const ORDER_A: &str = r#"order = ["peak_accel_rad_s2", "engagement_time_s"]"#;
const ORDER_B: &str = r#"order = ["engagement_time_s"]"#;

/// A cache warmed once by a run of study A, shared by the tests that need no cold run.
fn warm() -> &'static (PathBuf, PathBuf, PathBuf) {
    static WARM: OnceLock<(PathBuf, PathBuf, PathBuf)> = OnceLock::new();
    WARM.get_or_init(|| {
        let dir = work_dir("results_whole_warm");
        let a = search_only(&dir, "a.toml", ORDER_A);
        let b = search_only(&dir, "b.toml", ORDER_B);
        let cache = dir.join("cache");
        let (run, _) = main_job(&dir, &a, "warm-up", &cache, &["--quiet"]);
        run.expect_code(0);
        (a, b, cache)
    })
}

/// Every file under `dir` (relative path → bytes).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in fs::read_dir(dir).unwrap_or_else(|e| panic!("read {}: {e}", dir.display())) {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(p.strip_prefix(root).unwrap().into(), fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The names in a folder, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The recommended design of a results folder, after checking that its files agree: the
/// Pareto list of summary.json is pareto.csv's, and report.md names the recommendation.
fn consistent_recommendation(out: &Path) -> String {
    let s = summary(out);
    let rec = s
        .recommended
        .as_ref()
        .unwrap_or_else(|| panic!("summary.recommended in {}", out.display()))
        .design
        .clone();
    let mut listed: Vec<String> = s.pareto.iter().map(|p| p.design.clone()).collect();
    let pareto = Csv::read(&out.join("pareto.csv"));
    let mut tabled: Vec<String> = pareto
        .column("design")
        .into_iter()
        .map(str::to_string)
        .collect();
    listed.sort();
    tabled.sort();
    assert_eq!(listed, tabled, "summary.json's Pareto list is pareto.csv's");
    let evaluations = Csv::read(&out.join("evaluations.csv"));
    assert!(
        evaluations.column("design").contains(&rec.as_str()),
        "evaluations.csv holds the recommended {rec}"
    );
    let md = fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.lines()
            .any(|l| l.to_lowercase().contains("recommend") && l.contains(&rec)),
        "report.md names the recommended {rec}"
    );
    rec
}

/// Sets the file-size limit of the child to `bytes` (soft and hard).
fn limit_file_size(command: &mut std::process::Command, bytes: u64) {
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        command.pre_exec(move || {
            let lim = libc::rlimit {
                rlim_cur: bytes as libc::rlim_t,
                rlim_max: bytes as libc::rlim_t,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

#[test]
fn an_unwritable_out_fails_before_the_first_simulation() {
    let dir = work_dir("results_whole_unwritable");
    let study = search_only(&dir, "a.toml", ORDER_A);
    let file = dir.join("a-file");
    fs::write(&file, b"x").unwrap();
    let mine = dir.join("mine");
    fs::create_dir(&mine).unwrap();
    fs::write(mine.join("notes.txt"), b"keep me").unwrap();
    let cases: [(PathBuf, &str, &str); 3] = [
        (
            file.join("out"),
            "a-file",
            "is a regular file, not a folder",
        ),
        (PathBuf::from("/dev/full"), "/dev/full", "character device"),
        (mine.clone(), "mine", "notes.txt"),
    ];
    for (i, (out, named, words)) in cases.iter().enumerate() {
        let cache = dir.join(format!("cache{i}"));
        let run = optimize(&dir, main_args(&study, out, &cache, &[]));
        run.expect_code(2);
        assert!(
            run.stderr.contains(named) && run.stderr.contains(words),
            "--out {}: the message names it and says why:\n{}",
            out.display(),
            run.stderr
        );
        assert!(
            !cache.exists(),
            "--out {}: failed before the cache was opened",
            out.display()
        );
        assert!(
            !run.stderr.contains("study `") && !run.stderr.contains("designs done"),
            "--out {}: failed before the search started:\n{}",
            out.display(),
            run.stderr
        );
    }
    assert_eq!(fs::read(mine.join("notes.txt")).unwrap(), b"keep me");
    assert_eq!(
        names(&dir.join("mine")),
        ["notes.txt"],
        "nothing left beside it"
    );
}

#[test]
fn a_failed_rewrite_leaves_the_old_set_whole() {
    let (a, b, cache) = warm();
    let dir = work_dir("results_whole_efbig");
    let parent = dir.join("sets");
    let out = parent.join("out");
    let (run, _) = main_job(&dir, a, "sets/out", cache, &["--quiet"]);
    run.expect_code(0);
    let rec_a = consistent_recommendation(&out);
    let old = snapshot(&out);

    // A limit under the largest file but over every other: the files written before it fit.
    let mut sizes: Vec<(usize, &PathBuf)> = old.iter().map(|(p, b)| (b.len(), p)).collect();
    sizes.sort();
    let (largest, largest_name) = sizes[sizes.len() - 1];
    let second = sizes[sizes.len() - 2].0;
    assert!(
        second * 5 < largest * 4,
        "the largest file {} ({largest} B) is well over the next ({second} B)",
        largest_name.display()
    );
    let limit = ((second + largest) / 2) as u64;
    let started = start_with(&dir, main_args(b, &out, cache, &["--quiet"]), |c| {
        limit_file_size(c, limit)
    });
    let run = started.wait();
    run.expect_code(2);
    assert!(
        run.stderr.contains("file too large") && run.stderr.contains("os error 27"),
        "EFBIG said in words:\n{}",
        run.stderr
    );
    assert!(
        run.stderr
            .contains(&out.join(largest_name).display().to_string()),
        "the message names the file that did not fit ({}):\n{}",
        largest_name.display(),
        run.stderr
    );
    assert!(run.stderr.contains("was not changed"), "{}", run.stderr);
    assert_eq!(
        names(&parent),
        ["out"],
        "no temporary folder left beside the set"
    );
    assert!(
        snapshot(&out) == old,
        "the old set is left byte for byte after the failed re-run"
    );
    assert_eq!(consistent_recommendation(&out), rec_a);

    // The same re-run without the limit replaces the set whole.
    let (run, _) = main_job(&dir, b, "sets/out", cache, &["--quiet"]);
    run.expect_code(0);
    let rec_b = consistent_recommendation(&out);
    assert_ne!(
        rec_b, rec_a,
        "the two rules recommend different designs, so a mixed set would show"
    );
    assert_eq!(names(&parent), ["out"]);
    assert!(
        !names(&out).iter().any(|n| n.starts_with('.')),
        "no temporary file in the set"
    );
}

#[test]
fn result_files_are_readable_by_everyone() {
    let (a, _, cache) = warm();
    let dir = work_dir("results_whole_modes");
    let out = dir.join("out");
    let started = start_with(&dir, main_args(a, &out, cache, &["--quiet"]), |c| {
        // SAFETY: umask is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            c.pre_exec(|| {
                libc::umask(0o022);
                Ok(())
            });
        }
    });
    started.wait().expect_code(0);
    let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&out), 0o755, "{}", out.display());
    assert_eq!(mode(&out.join("plots")), 0o755);
    let files = snapshot(&out);
    assert!(files.len() >= OUTPUT_FILES.len());
    for rel in files.keys() {
        assert_eq!(mode(&out.join(rel)), 0o644, "{}", rel.display());
    }
}

#[test]
fn sigterm_and_sighup_stop_and_resume_like_sigint() {
    let dir = work_dir("results_whole_signals");
    let study = search_only(&dir, "a.toml", ORDER_A);
    for signal in ["-TERM", "-HUP"] {
        let tag = &signal[1..];
        let cache = dir.join(format!("cache-{tag}"));
        let out = dir.join(format!("out-{tag}"));
        let mut child = start(&dir, main_args(&study, &out, &cache, &["--jobs", "2"]));
        let t0 = Instant::now();
        while cache_entries(&cache).len() < 2 {
            if let Some(status) = child.child.try_wait().unwrap() {
                panic!(
                    "the run ended ({status}) before it could be signalled:\n{}",
                    child.stderr_so_far()
                );
            }
            assert!(t0.elapsed() < RUN_TIMEOUT, "no progress");
            std::thread::sleep(Duration::from_millis(5));
        }
        send_signal(&child.pid(), signal);
        let run = child.wait();
        assert_eq!(
            run.code,
            Some(130),
            "{signal}: exits as SIGINT does: {:?}\n{}",
            run.status,
            run.stderr
        );
        assert!(
            run.stderr
                .contains("optimize: interrupted — finishing in-flight evaluations")
                && run.stderr.contains("run the same command again to resume"),
            "{signal}: SIGINT's message and resume note:\n{}",
            run.stderr
        );
        let (completed, requested) = interrupted_counts(&run.stderr)
            .unwrap_or_else(|| panic!("{signal}: the counts are reported:\n{}", run.stderr));
        let entries = cache_entries(&cache).len();
        assert_eq!(
            completed, entries,
            "{signal}: every finished evaluation cached"
        );
        assert!(completed < requested, "{signal}: stopped before the end");
        assert!(cache_temp_files(&cache).is_empty());
        assert!(
            !out.exists(),
            "{signal}: no results folder from a stopped run"
        );

        let (run, out) = main_job(&dir, &study, &format!("out-{tag}"), &cache, &["--quiet"]);
        run.expect_code(0);
        let s = summary(&out);
        assert_eq!(s.evaluations.from_cache, entries, "{signal}");
        assert_eq!(
            s.evaluations.from_cache + s.evaluations.simulated,
            requested,
            "{signal}"
        );
    }
    assert!(
        !names(&dir).iter().any(|n| n.starts_with(".out")),
        "no temporary results folder left"
    );
}
