//! Runs are deterministic (DESIGN: "runs are bit-identical"; ARCHITECTURE: "result order never
//! depends on `--jobs`").
//!
//! * Two cold runs (fresh caches), with `--jobs 1` and `--jobs 2`, write byte-identical
//!   `summary.json`, `pareto.parquet` and `evaluations.parquet`: two separate processes that
//!   also differ in their thread count (a third run with `--jobs 2` again added no check that
//!   these two do not already make, for a full cold run's time).
//! * A warm re-run (same cache) writes a `summary.json` that is identical except for
//!   `evaluations.simulated` / `evaluations.from_cache`: those two say where this run's results
//!   came from, which is the one thing that does differ between a cold and a warm run, so they
//!   are kept (and checked: warm simulates nothing and reads what the cold run simulated). For
//!   the same reason the `source` column (`simulated` vs `cache`) of `evaluations.parquet` and
//!   `pareto.parquet` differs; the rest of both tables is compared through their CSV twins
//!   (written from the same tables), cell by cell, text for text.
//! * The surrogate strategy is deterministic too: same seed, `--jobs 1` vs `--jobs 2`.

use std::path::Path;

use crate::common::*;

const DETERMINISTIC_FILES: [&str; 3] = ["summary.json", "pareto.parquet", "evaluations.parquet"];

fn cold(dir: &Path, tag: &str, jobs: &str, extra: &[&str]) -> std::path::PathBuf {
    let mut args = vec!["--quiet", "--jobs", jobs, "--seed", "1"];
    args.extend_from_slice(extra);
    let (run, out) = main_job(dir, &study(), tag, &dir.join(format!("cache-{tag}")), &args);
    run.expect_code(0);
    out
}

#[test]
fn cold_runs_are_byte_identical_across_jobs_and_processes() {
    let dir = work_dir("determinism_cold");
    let j1 = cold(&dir, "j1", "1", &[]);
    let j2 = cold(&dir, "j2", "2", &[]);
    for f in DETERMINISTIC_FILES {
        assert_same_bytes(&j1.join(f), &j2.join(f));
    }
    assert_eq!(summary(&j1).evaluations.from_cache as u64, 0);
}

#[test]
fn warm_rerun_differs_only_in_provenance() {
    let dir = work_dir("determinism_warm");
    let cache = dir.join("cache");
    let args = ["--quiet", "--jobs", "2", "--seed", "1"];
    let (c, cold_out) = main_job(&dir, &study(), "cold", &cache, &args);
    c.expect_code(0);
    let (w, warm_out) = main_job(&dir, &study(), "warm", &cache, &args);
    w.expect_code(0);
    eprintln!(
        "cold {:.2} s, warm {:.2} s wall",
        c.wall.as_secs_f64(),
        w.wall.as_secs_f64()
    );

    let (sc, sw) = (summary(&cold_out), summary(&warm_out));
    assert_json_eq(
        &without_provenance(&sc),
        &without_provenance(&sw),
        "cold and warm summaries (beyond the provenance counts)",
    );
    assert!(sc.evaluations.simulated as u64 > 0);
    assert_eq!(
        sw.evaluations.simulated as u64, 0,
        "warm: nothing simulated"
    );
    assert_eq!(
        sw.evaluations.from_cache as u64,
        sc.evaluations.simulated as u64
    );
    assert_eq!(sc.evaluations.from_cache as u64, 0);

    for table in ["evaluations", "pareto"] {
        let (ec, ew) = (
            Csv::read(&cold_out.join(format!("{table}.csv"))),
            Csv::read(&warm_out.join(format!("{table}.csv"))),
        );
        assert_eq!(ec.without("source"), ew.without("source"), "{table}.csv");
        for (a, b) in ec.column("source").iter().zip(ew.column("source")) {
            match *a {
                "simulated" => assert_eq!(b, "cache"),
                other => assert_eq!(b, other),
            }
        }
        assert!(is_parquet(&warm_out.join(format!("{table}.parquet"))));
    }
}

#[test]
fn surrogate_is_identical_for_any_jobs() {
    let dir = work_dir("determinism_surrogate");
    let extra = ["--strategy", "surrogate"];
    let j1 = cold(&dir, "s1", "1", &extra);
    let j2 = cold(&dir, "s2", "2", &extra);
    for f in DETERMINISTIC_FILES {
        assert_same_bytes(&j1.join(f), &j2.join(f));
    }
    assert!(
        summary(&j1).evaluations.screened_by_surrogate as u64 > 0,
        "the surrogate did skip"
    );
}
