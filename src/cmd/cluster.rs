//! `optimize STUDY --scheduler ADDRESS`: the main job with its analyses on a Dask cluster. The
//! Dask client lives in the Python package, so this runs `$OPTIMIZE_PYTHON -m sprag STUDY
//! --scheduler ADDRESS` (default interpreter `python3`) with the job's options, after checking
//! that the interpreter exists and imports the package (`sprag`) and `distributed`; a missing
//! piece is an error naming it and how to install it. The child's exit code is the command's;
//! a signal (SIGINT, SIGTERM, SIGHUP) is passed on to it as SIGINT, which stops the job as
//! Ctrl-C does.

use std::ffi::OsString;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::Ordering;
use std::time::Duration;

use anyhow::{Context as _, Result, bail};

use super::main_job::RunArgs;

/// The environment variable naming the Python interpreter (default `python3`).
pub const PYTHON_ENV: &str = "OPTIMIZE_PYTHON";

/// Prints what of `sprag` and `distributed` does not import, one `missing NAME: error` line
/// each, and exits 3 if anything is missing.
const PROBE: &str = "\
import sys
missing = []
try:
    import sprag._native, sprag.cluster
except Exception as e:
    missing.append(f'missing sprag: {e}')
try:
    import distributed
except Exception as e:
    missing.append(f'missing distributed: {e}')
print('\\n'.join(missing))
sys.exit(3 if missing else 0)
";

/// The main job with its analyses on the Dask scheduler at `scheduler` (see the module docs).
pub fn run(path: &Path, args: &RunArgs, scheduler: &str) -> Result<u8> {
    if args.no_cache {
        bail!(
            "--scheduler with --no-cache: the workers share their results through the evaluation cache; give --cache-dir a directory every worker sees"
        );
    }
    let python = std::env::var_os(PYTHON_ENV)
        .filter(|p| !p.is_empty())
        .unwrap_or_else(|| OsString::from("python3"));
    let shown = Path::new(&python).display().to_string();
    let install = "pip install './python[cluster]' (from the checkout) into that interpreter's environment, or set OPTIMIZE_PYTHON to an interpreter that has it";
    let probe = match Command::new(&python).args(["-c", PROBE]).output() {
        Ok(p) => p,
        Err(e) => bail!(
            "--scheduler runs the analyses through the Python package `sprag` with `{shown}` (${PYTHON_ENV}, default python3), which cannot be started: {e}; install Python 3.9 or newer and {install}"
        ),
    };
    if !probe.status.success() {
        let out = String::from_utf8_lossy(&probe.stdout);
        let missing: Vec<&str> = out.lines().filter(|l| l.starts_with("missing ")).collect();
        if missing.iter().any(|l| l.starts_with("missing sprag")) {
            bail!(
                "--scheduler needs the Python package `sprag` with dask.distributed, and `{shown}` cannot import `sprag` ({}); {install}",
                missing.join("; ")
            );
        }
        if missing.iter().any(|l| l.starts_with("missing distributed")) {
            bail!(
                "--scheduler needs dask.distributed, and `{shown}` cannot import `distributed` ({}); pip install 'dask[distributed]' (or {install})",
                missing.join("; ")
            );
        }
        bail!(
            "--scheduler: checking `{shown}` for the packages `sprag` and `distributed` failed ({}): {}",
            probe.status,
            String::from_utf8_lossy(&probe.stderr).trim()
        );
    }
    let mut cmd = Command::new(&python);
    cmd.args(["-m", "sprag"])
        .arg(path)
        .args(["--scheduler", scheduler]);
    if let Some(out) = &args.out {
        cmd.arg("--out").arg(out);
    }
    if let Some(dir) = &args.cache_dir {
        cmd.arg("--cache-dir").arg(dir);
    }
    cmd.args(["--jobs", &args.jobs.to_string()])
        .args(["--worker-jobs", &args.worker_jobs.to_string()]);
    if let Some(s) = args.strategy {
        cmd.args(["--strategy", s.tag()]);
    }
    if let Some(seed) = args.seed {
        cmd.args(["--seed", &seed.to_string()]);
    }
    if args.quiet {
        cmd.arg("--quiet");
    }
    let flag = super::main_job::interrupt_flag();
    let mut child = cmd
        .spawn()
        .with_context(|| format!("starting `{shown} -m sprag`"))?;
    let mut forwarded = false;
    let status = loop {
        if let Some(status) = child.try_wait().context("waiting for `python -m sprag`")? {
            break status;
        }
        if flag.load(Ordering::SeqCst) && !forwarded {
            forwarded = true;
            if let Ok(pid) = libc::pid_t::try_from(child.id()) {
                // SAFETY: kill(2) with our own child's pid and a valid signal number.
                unsafe {
                    libc::kill(pid, libc::SIGINT);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    Ok(match status.code() {
        Some(c) => u8::try_from(c).unwrap_or(2),
        None => 130,
    })
}
