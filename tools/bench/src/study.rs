//! `optimize-bench study`: the main job as a user runs it (the real `optimize` binary,
//! `--quiet`, temporary output and cache folders), cold and warm, median of
//! [`crate::STUDY_REPEATS`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use crate::STUDY_REPEATS;
use crate::shared::{Stats, jobs, rule};

/// Targets of `bench study` (release build, 2 cores).
const COLD_TARGET_S: f64 = 15.0;
const WARM_TARGET_S: f64 = 2.0;

/// The `optimize` binary the study bench times: `$OPTIMIZE_BIN`, else the one built beside this
/// tool (`cargo build --release` builds both into `target/release/`).
fn optimize_binary() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os("OPTIMIZE_BIN").filter(|v| !v.is_empty()) {
        return Ok(PathBuf::from(p));
    }
    let me = std::env::current_exe().context("locating optimize-bench")?;
    let exe = me.with_file_name(format!("optimize{}", std::env::consts::EXE_SUFFIX));
    anyhow::ensure!(
        exe.exists(),
        "no optimize binary beside {} (build it: cargo build --release --bin optimize), or set OPTIMIZE_BIN",
        me.display()
    );
    Ok(exe)
}
/// A fresh temporary folder, removed when dropped.
fn temp_dir(tag: &str) -> Result<tempfile::TempDir> {
    tempfile::Builder::new()
        .prefix(&format!("optimize-bench-{tag}-"))
        .tempdir()
        .with_context(|| format!("creating a temporary folder for {tag}"))
}

/// Runs the main job in a child process (the real binary, as a user runs it); returns the wall
/// time and the printed recommendation.
fn main_job(path: &Path, out: &Path, cache: &Path) -> Result<(f64, String)> {
    let exe = optimize_binary()?;
    let started = Instant::now();
    let output = std::process::Command::new(&exe)
        .arg(path)
        .arg("--quiet")
        .arg("--out")
        .arg(out)
        .arg("--cache-dir")
        .arg(cache)
        .arg("--jobs")
        .arg(jobs().to_string())
        .env_remove(optimizer::cache::CACHE_DIR_ENV)
        .output()
        .with_context(|| format!("running {}", exe.display()))?;
    let wall = started.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&output.stdout);
    if output.status.code().is_none_or(|c| c > 1) {
        anyhow::bail!(
            "the main job on {} failed ({}): {}",
            path.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let recommended = stdout
        .lines()
        .find_map(|l| l.strip_prefix("recommended design: "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap_or("none")
        .to_string();
    Ok((wall, recommended))
}

/// Runs the study bench on the study at `path`; prints its table.
pub(crate) fn bench(path: &Path) -> Result<u8> {
    println!(
        "bench study: the main job on {} (real binary, --quiet, --jobs {}), median of {STUDY_REPEATS}; cold = fresh cache (robustness included), warm = same cache",
        path.display(),
        jobs()
    );
    let mut cold = Vec::new();
    let mut warm = Vec::new();
    let mut recommended = Vec::new();
    for rep in 0..STUDY_REPEATS {
        let cache = temp_dir(&format!("cache{rep}"))?;
        let out = temp_dir(&format!("out{rep}"))?;
        let (t, r) = main_job(path, out.path(), cache.path())?;
        cold.push(t);
        recommended.push(r);
        let (t, r) = main_job(path, out.path(), cache.path())?;
        warm.push(t);
        recommended.push(r);
    }
    let same = recommended.windows(2).all(|w| w[0] == w[1]);
    println!(
        "{:<6} {:>5} {:>10} {:>10} {:>10} {:>10} {:>6}  recommended",
        "run", "runs", "median s", "min s", "max s", "target s", "ok"
    );
    println!("{}", rule(76));
    let mut all_ok = true;
    for (name, times, target) in [
        ("cold", &cold, COLD_TARGET_S),
        ("warm", &warm, WARM_TARGET_S),
    ] {
        let s = Stats::of(times);
        let ok = s.median <= target;
        all_ok &= ok;
        println!(
            "{name:<6} {:>5} {:>10.2} {:>10.2} {:>10.2} {:>10.1} {:>6}  {}",
            times.len(),
            s.median,
            s.min,
            s.max,
            target,
            if ok { "yes" } else { "NO" },
            if same {
                recommended[0].clone()
            } else {
                recommended.join(",")
            }
        );
    }
    println!(
        "targets (release, 2 cores): cold ≤ {COLD_TARGET_S} s, warm ≤ {WARM_TARGET_S} s: {}",
        if all_ok { "met" } else { "MISSED" }
    );
    Ok(0)
}
