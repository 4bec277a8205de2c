//! The evaluation cache is never trusted blindly and survives sharing.
//!
//! * Corrupt entries (one byte flipped, one truncated) are detected, reported on stderr naming
//!   the file, recomputed and rewritten; the summary is the same as a clean run's (except the
//!   provenance counts, checked instead). Corrupting every entry recomputes everything.
//! * Two `optimize` processes sharing one fresh cache directory at the same time both succeed
//!   with the same summary, and the cache is whole afterwards: a third (warm) run reads every
//!   simulated design from it (`from_cache` equals a cold run's `simulated`), warns about
//!   nothing, and leaves no temporary files behind.
//!
//! The study is the bundled one with its analyses off ([`search_only_text`]): the search, the
//! report's runs and the cache are the same code either way, at a fraction of the time.

use std::fs;
use std::path::{Path, PathBuf};

use crate::common::*;

/// The study these tests run, written into `dir`.
fn study_in(dir: &Path) -> PathBuf {
    write_study(dir, "search_only.toml", &search_only_text())
}

fn flip_middle_byte(path: &Path) {
    let mut bytes = fs::read(path).unwrap();
    let i = bytes.len() / 2;
    bytes[i] ^= 0x01;
    fs::write(path, bytes).unwrap();
}

fn truncate_half(path: &Path) {
    let bytes = fs::read(path).unwrap();
    fs::write(path, &bytes[..bytes.len() / 2]).unwrap();
}

fn corrupt_warnings(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.contains("warning") && l.contains("corrupt"))
        .collect()
}

#[test]
fn corrupt_entries_are_detected_and_recomputed() {
    let dir = work_dir("cache_corrupt");
    let study = study_in(&dir);
    let clean = dir.join("cache-clean");
    let (r, reference) = main_job(&dir, &study, "reference", &clean, &["--quiet"]);
    r.expect_code(0);
    let sref = summary(&reference);
    let entries = cache_entries(&clean);
    assert!(entries.len() as u64 >= sref.evaluations.simulated as u64);

    // Two damaged entries.
    let cache = dir.join("cache-two");
    copy_dir(&clean, &cache);
    let damaged = cache_entries(&cache);
    let (flipped, truncated) = (&damaged[0], &damaged[damaged.len() / 2]);
    flip_middle_byte(flipped);
    truncate_half(truncated);
    let (run, out) = main_job(&dir, &study, "two", &cache, &["--quiet"]);
    run.expect_code(0);
    let warnings = corrupt_warnings(&run.stderr);
    assert_eq!(
        warnings.len(),
        2,
        "one warning per damaged entry:\n{}",
        run.stderr
    );
    for p in [flipped, truncated] {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        assert!(
            warnings.iter().any(|w| w.contains(&name)),
            "a warning names {name}:\n{}",
            run.stderr
        );
    }
    let s = summary(&out);
    assert_json_eq(
        &without_provenance(&s),
        &without_provenance(&sref),
        "summaries",
    );
    assert!(
        (s.evaluations.simulated as u64) <= 2,
        "only the damaged entries are recomputed"
    );
    assert_eq!(
        s.evaluations.simulated as u64 + s.evaluations.from_cache as u64,
        sref.evaluations.simulated as u64
    );
    // Rewritten: the next run finds everything intact.
    let (again, out) = main_job(&dir, &study, "two-again", &cache, &["--quiet"]);
    again.expect_code(0);
    assert!(
        corrupt_warnings(&again.stderr).is_empty(),
        "{}",
        again.stderr
    );
    assert_eq!(summary(&out).evaluations.simulated as u64, 0);
    for p in [flipped, truncated] {
        assert_eq!(
            fs::read(p).unwrap(),
            fs::read(clean.join(p.strip_prefix(&cache).unwrap())).unwrap(),
            "{} rewritten with the same content",
            p.display()
        );
    }

    // Every entry damaged (alternately flipped and truncated): everything is recomputed.
    let cache = dir.join("cache-all");
    copy_dir(&clean, &cache);
    let all = cache_entries(&cache);
    for (i, p) in all.iter().enumerate() {
        if i % 2 == 0 {
            flip_middle_byte(p);
        } else {
            truncate_half(p);
        }
    }
    let (run, out) = main_job(&dir, &study, "all", &cache, &["--quiet"]);
    run.expect_code(0);
    assert_eq!(
        corrupt_warnings(&run.stderr).len(),
        all.len(),
        "every damaged entry is reported (search and robustness alike)"
    );
    let s = summary(&out);
    assert_json_eq(
        &without_provenance(&s),
        &without_provenance(&sref),
        "summaries",
    );
    assert_eq!(
        s.evaluations.from_cache as u64, 0,
        "no damaged entry is trusted"
    );
    assert_eq!(
        s.evaluations.simulated as u64,
        sref.evaluations.simulated as u64
    );
}

#[test]
fn two_processes_share_a_cache() {
    let dir = work_dir("cache_shared");
    let study = study_in(&dir);
    let cache = dir.join("cache");
    let a = start(
        &dir,
        main_args(&study, &dir.join("a"), &cache, &["--quiet", "--jobs", "2"]),
    );
    let b = start(
        &dir,
        main_args(&study, &dir.join("b"), &cache, &["--quiet", "--jobs", "2"]),
    );
    let (ra, rb) = (a.wait(), b.wait());
    ra.expect_code(0);
    rb.expect_code(0);
    for r in [&ra, &rb] {
        assert!(corrupt_warnings(&r.stderr).is_empty(), "{}", r.stderr);
    }
    let (sa, sb) = (summary(&dir.join("a")), summary(&dir.join("b")));
    assert_json_eq(
        &without_provenance(&sa),
        &without_provenance(&sb),
        "the two summaries",
    );
    let cold_simulated = sa.evaluations.simulated as u64 + sa.evaluations.from_cache as u64;
    assert_eq!(
        sb.evaluations.simulated as u64 + sb.evaluations.from_cache as u64,
        cold_simulated
    );
    eprintln!(
        "concurrent runs: A simulated {} / read {}, B simulated {} / read {}",
        sa.evaluations.simulated as u64,
        sa.evaluations.from_cache as u64,
        sb.evaluations.simulated as u64,
        sb.evaluations.from_cache as u64
    );
    assert!(
        cache_temp_files(&cache).is_empty(),
        "no temporary files left"
    );

    // A third, warm run reads everything.
    let (rc, out) = main_job(&dir, &study, "c", &cache, &["--quiet"]);
    rc.expect_code(0);
    assert!(!rc.stderr.contains("warning"), "{}", rc.stderr);
    let sc = summary(&out);
    assert_eq!(sc.evaluations.simulated as u64, 0);
    assert_eq!(sc.evaluations.from_cache as u64, cold_simulated);
    assert_json_eq(
        &without_provenance(&sc),
        &without_provenance(&sa),
        "warm and shared-cold summaries",
    );

    // And a cold run elsewhere agrees on how many designs the job simulates.
    let (rd, out) = main_job(&dir, &study, "d", &dir.join("cache-fresh"), &["--quiet"]);
    rd.expect_code(0);
    assert_eq!(summary(&out).evaluations.simulated as u64, cold_simulated);
}
