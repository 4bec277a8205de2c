//! Shared helpers of the end-to-end tests (the modules of `tests/e2e/`): they run the real `optimize`
//! binary, each test in its own folder under the target's temp dir with its own `--out` and
//! `--cache-dir`, so tests can run in parallel.
//!
//! Nothing here knows an expected result: helpers run, read and compare.

use std::collections::BTreeSet;
use std::ffi::OsStr;
use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_optimize");

/// Longest any single `optimize` run may take before the test kills it and fails.
pub const RUN_TIMEOUT: Duration = Duration::from_secs(600);

/// The files the main job writes (besides `plots/*.svg`).
pub const OUTPUT_FILES: [&str; 7] = [
    "summary.json",
    "pareto.csv",
    "pareto.parquet",
    "evaluations.parquet",
    "evaluations.csv",
    "report.html",
    "report.md",
];

/// The repository root (the root package's manifest dir).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The bundled study.
pub fn study() -> PathBuf {
    repo().join("studies").join("slow_connect.toml")
}

/// The bundled study's text.
pub fn study_text() -> String {
    fs::read_to_string(study()).expect("read studies/slow_connect.toml")
}

/// A fresh, empty folder for one test: `<target tmp>/e2e/<name>`.
pub fn work_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("e2e")
        .join(name);
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).expect("create the test folder");
    dir
}

/// Copies a folder recursively.
pub fn copy_dir(from: &Path, to: &Path) {
    fs::create_dir_all(to).unwrap_or_else(|e| panic!("create {}: {e}", to.display()));
    for entry in fs::read_dir(from).unwrap_or_else(|e| panic!("read {}: {e}", from.display())) {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            fs::copy(entry.path(), &target)
                .unwrap_or_else(|e| panic!("copy {}: {e}", entry.path().display()));
        }
    }
}

/// Writes `text` as `dir/<file>` next to a copy of `studies/calibration/` (the study includes
/// `calibration/baseline_fit.toml`), checks it with `optimize check`, and returns its path.
pub fn write_study(dir: &Path, file: &str, text: &str) -> PathBuf {
    copy_dir(
        &repo().join("studies").join("calibration"),
        &dir.join("calibration"),
    );
    let path = dir.join(file);
    fs::write(&path, text).expect("write the study copy");
    let check = optimize(dir, [OsStr::new("check"), path.as_os_str()]);
    assert_eq!(
        check.code,
        Some(0),
        "the study copy {} must be valid:\n{}",
        path.display(),
        check.stderr
    );
    path
}

/// The bundled study's text with its analyses off (no robustness samples, no sensitivity of
/// the assumptions or of the calibrated unknowns, no manufacturing scatter): its search only,
/// for the tests of the job's mechanics (cache, output files, signals) rather than of the
/// analyses, at a small part of a full run's time.
pub fn search_only_text() -> String {
    search_only(&study_text())
}

/// A study's `text` with its analyses off (see [`search_only_text`]); `[uncertainty]` must be
/// its last table, as in the bundled studies.
pub fn search_only(text: &str) -> String {
    let text = replace_key(text, "robustness_samples", "robustness_samples = 0");
    let text = replace_key(&text, "robustness_spread", "robustness_spread = 0.0");
    match text.find("\n[uncertainty]") {
        Some(cut) => format!("{}\n", &text[..cut]),
        None => text,
    }
}

/// A study's `text` with its analyses cut down: no robustness samples, no calibrated unknowns
/// in the sensitivity, only the first `assumptions` `[[uncertainty.assumption]]` tables and
/// `scatter_builds` builds per scatter analysis. For tests that need every analysis to run on
/// a study but not at its full cost.
pub fn analyses_cut_to(text: &str, assumptions: usize, scatter_builds: usize) -> String {
    let text = replace_key(text, "robustness_samples", "robustness_samples = 0");
    let text = replace_key(&text, "robustness_spread", "robustness_spread = 0.0");
    let text = replace_key(
        &text,
        "scatter_builds",
        &format!("scatter_builds = {scatter_builds}"),
    );
    let mut out = String::new();
    let (mut seen, mut keep) = (0, true);
    for line in text.lines() {
        let header = line.trim_start();
        if header.starts_with("[[uncertainty.assumption]]") {
            seen += 1;
            keep = seen <= assumptions;
        } else if header.starts_with('[') {
            keep = true;
        }
        if keep {
            out.push_str(line);
            out.push('\n');
        }
    }
    assert!(
        seen >= assumptions,
        "the study has {seen} assumptions, fewer than the {assumptions} kept"
    );
    out
}

/// `text` with the line that starts with `key =` (after indentation) replaced by `line`.
/// Panics unless exactly one such line exists, so a test notices when the study changes.
pub fn replace_key(text: &str, key: &str, line: &str) -> String {
    let is_key = |l: &str| {
        let t = l.trim_start();
        t.strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with('='))
    };
    let hits = text.lines().filter(|l| is_key(l)).count();
    assert_eq!(hits, 1, "expected exactly one `{key} =` line in the study");
    let mut out: String = text
        .lines()
        .map(|l| if is_key(l) { line } else { l })
        .collect::<Vec<_>>()
        .join("\n");
    out.push('\n');
    out
}

/// The required engagement torque in effect for the study at `path` (N·m), as
/// `optimize statics --json` reports it (a study may leave it to the ring equations).
pub fn required_torque(dir: &Path, path: &Path) -> f64 {
    let run = optimize(
        dir,
        ["statics".as_ref(), path.as_os_str(), "--json".as_ref()],
    );
    run.expect_code(0);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).expect("statics JSON");
    v["required_engagement_torque_n_m"]
        .as_f64()
        .expect("required_engagement_torque_n_m in the statics JSON")
}

/// The study text with `required_engagement_torque_n_m = value` in `[constraints]`
/// (replacing the declared one, or added at the top of the section).
pub fn with_required_torque(text: &str, value: f64) -> String {
    let line = format!("required_engagement_torque_n_m = {value:?}");
    if text
        .lines()
        .any(|l| l.trim_start().starts_with("required_engagement_torque_n_m"))
    {
        return replace_key(text, "required_engagement_torque_n_m", &line);
    }
    let mut out = String::new();
    for l in text.lines() {
        out.push_str(l);
        out.push('\n');
        if l.trim() == "[constraints]" {
            out.push_str(&line);
            out.push('\n');
        }
    }
    out
}

/// One finished `optimize` run.
#[derive(Debug)]
pub struct Run {
    /// Exit code (`None` if killed by a signal).
    pub code: Option<i32>,
    /// The full status.
    pub status: ExitStatus,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
    /// Wall time.
    pub wall: Duration,
}

impl Run {
    /// Panics with both streams unless the exit code is `code`.
    #[track_caller]
    pub fn expect_code(&self, code: i32) -> &Self {
        assert_eq!(
            self.code,
            Some(code),
            "expected exit code {code}, got {:?}\n--- stdout\n{}\n--- stderr\n{}",
            self.status,
            self.stdout,
            self.stderr
        );
        assert!(
            !self.stderr.contains("panicked"),
            "the binary panicked:\n{}",
            self.stderr
        );
        self
    }
}

static RUN_ID: AtomicUsize = AtomicUsize::new(0);

/// A started `optimize` process whose output goes to files in `dir`.
pub struct Started {
    /// The child.
    pub child: Child,
    /// Its stdout file.
    pub stdout: PathBuf,
    /// Its stderr file.
    pub stderr: PathBuf,
    started: Instant,
}

impl Started {
    /// The process id as text (for `kill`).
    pub fn pid(&self) -> String {
        self.child.id().to_string()
    }

    /// The stderr written so far.
    pub fn stderr_so_far(&self) -> String {
        fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// Waits (at most [`RUN_TIMEOUT`], then kills and panics).
    pub fn wait(mut self) -> Run {
        let status = loop {
            if let Some(s) = self.child.try_wait().expect("wait for optimize") {
                break s;
            }
            if self.started.elapsed() > RUN_TIMEOUT {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!(
                    "optimize did not finish within {RUN_TIMEOUT:?}; stderr:\n{}",
                    self.stderr_so_far()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        Run {
            code: status.code(),
            status,
            stdout: fs::read_to_string(&self.stdout).unwrap_or_default(),
            stderr: fs::read_to_string(&self.stderr).unwrap_or_default(),
            wall: self.started.elapsed(),
        }
    }
}

/// Starts `optimize ARGS` in `dir` (stdin closed, `OPTIMIZE_CACHE_DIR` unset so only the
/// explicit `--cache-dir` counts).
pub fn start<I, S>(dir: &Path, args: I) -> Started
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    start_with(dir, args, |_| {})
}

/// [`start`] with the command adjusted by `configure` first (limits, umask, environment).
pub fn start_with<I, S>(dir: &Path, args: I, configure: impl FnOnce(&mut Command)) -> Started
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let n = RUN_ID.fetch_add(1, Ordering::Relaxed);
    let stdout = dir.join(format!("run{n}.stdout"));
    let stderr = dir.join(format!("run{n}.stderr"));
    let mut command = Command::new(BIN);
    command
        .args(args)
        .current_dir(dir)
        .env_remove("OPTIMIZE_CACHE_DIR")
        .stdin(Stdio::null())
        .stdout(File::create(&stdout).unwrap())
        .stderr(File::create(&stderr).unwrap());
    configure(&mut command);
    let child = command.spawn().expect("start optimize");
    Started {
        child,
        stdout,
        stderr,
        started: Instant::now(),
    }
}

/// Runs `optimize ARGS` in `dir` to completion.
pub fn optimize<I, S>(dir: &Path, args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    start(dir, args).wait()
}

/// The arguments of the main job on `study` with `--out` and `--cache-dir`, then `extra`.
pub fn main_args(study: &Path, out: &Path, cache: &Path, extra: &[&str]) -> Vec<String> {
    let mut v = vec![
        study.display().to_string(),
        "--out".into(),
        out.display().to_string(),
        "--cache-dir".into(),
        cache.display().to_string(),
    ];
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

/// `optimize simulate STUDY --design DESIGN --json` run in `dir`: its JSON (exit 0 asserted).
pub fn simulate_json(dir: &Path, study: &Path, design: &str) -> workflow::single::SimulateReport {
    let run = optimize(
        dir,
        [
            "simulate",
            &study.display().to_string(),
            "--design",
            design,
            "--json",
        ],
    );
    run.expect_code(0);
    serde_json::from_str(&run.stdout).unwrap_or_else(|e| {
        panic!(
            "simulate {design}: not a SimulateReport: {e}\n{}",
            run.stdout
        )
    })
}

/// `optimize evaluate`'s output lines, typed (an answer or an error each).
pub fn evaluate_lines(stdout: &str) -> Vec<workflow::single::EvaluateLine> {
    stdout
        .lines()
        .map(|l| {
            serde_json::from_str(l)
                .unwrap_or_else(|e| panic!("evaluate: not an answer or an error line: {e}\n{l}"))
        })
        .collect()
}

/// An evaluate answer's metrics and margins as JSON, for comparing two answers (a NaN margin
/// is `null` there, so it compares equal to itself).
pub fn answer_numbers(a: &workflow::single::EvaluateAnswer) -> serde_json::Value {
    serde_json::json!({ "metrics": a.metrics, "margins": a.margins })
}

/// Runs the main job on `study` writing to `dir/<tag>` with cache `cache`; returns the run and
/// its output folder.
pub fn main_job(
    dir: &Path,
    study: &Path,
    tag: &str,
    cache: &Path,
    extra: &[&str],
) -> (Run, PathBuf) {
    let out = dir.join(tag);
    let run = optimize(dir, main_args(study, &out, cache, extra));
    (run, out)
}

/// `summary.json` of an output folder, read as the optimiser's typed
/// [`Summary`](reports::schema::Summary): a file the type does not describe fails the test.
pub fn typed_summary(out: &Path) -> reports::schema::Summary {
    let path = out.join("summary.json");
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not a typed Summary: {e}", path.display()))
}

/// `summary.json` of an output folder as the typed summary ([`typed_summary`]).
pub fn summary(out: &Path) -> reports::schema::Summary {
    typed_summary(out)
}

/// A summary as JSON without the run's provenance (what was simulated in this run and what
/// came from the cache, in the search and in the analyses), for comparing the results of
/// runs that differ only in their cache (with [`assert_json_eq`]'s first differing path).
pub fn without_provenance(summary: &reports::schema::Summary) -> serde_json::Value {
    let mut s = summary.clone();
    s.evaluations.simulated = 0;
    s.evaluations.from_cache = 0;
    s.analysis_searches.simulated = 0;
    s.analysis_searches.from_cache = 0;
    serde_json::to_value(&s).expect("a summary serialises")
}

/// Asserts two JSON values are equal, printing the first differing path.
#[track_caller]
pub fn assert_json_eq(a: &serde_json::Value, b: &serde_json::Value, what: &str) {
    fn first_diff(a: &serde_json::Value, b: &serde_json::Value, path: String) -> Option<String> {
        use serde_json::Value;
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                let keys: BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => first_diff(u, v, format!("{path}.{k}")),
                    (u, v) => Some(format!("{path}.{k}: {u:?} vs {v:?}")),
                })
            }
            (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
                .iter()
                .zip(y)
                .enumerate()
                .find_map(|(i, (u, v))| first_diff(u, v, format!("{path}[{i}]"))),
            _ if a == b => None,
            _ => Some(format!("{path}: {a} vs {b}")),
        }
    }
    if let Some(d) = first_diff(a, b, String::new()) {
        panic!("{what} differ at {d}");
    }
}

/// Asserts two files are byte-identical.
#[track_caller]
pub fn assert_same_bytes(a: &Path, b: &Path) {
    let x = fs::read(a).unwrap_or_else(|e| panic!("read {}: {e}", a.display()));
    let y = fs::read(b).unwrap_or_else(|e| panic!("read {}: {e}", b.display()));
    if x != y {
        let at = x
            .iter()
            .zip(&y)
            .position(|(u, v)| u != v)
            .unwrap_or(x.len().min(y.len()));
        panic!(
            "{} and {} differ (sizes {} and {}, first difference at byte {at})",
            a.display(),
            b.display(),
            x.len(),
            y.len()
        );
    }
}

/// The result entries (`<dir>/<shard>/<key>.json`, screen verdicts excluded) of a cache folder,
/// sorted.
pub fn cache_entries(dir: &Path) -> Vec<PathBuf> {
    cache_files(dir, |name| {
        !name.starts_with('.') && name.ends_with(".json") && !name.ends_with(".verdict.json")
    })
}

/// Screen-verdict files (`<key>.verdict.json`: designs rejected without simulation) in a cache
/// folder.
pub fn cache_verdicts(dir: &Path) -> Vec<PathBuf> {
    cache_files(dir, |name| name.ends_with(".verdict.json"))
}

/// Leftover temporary files of interrupted writes in a cache folder.
pub fn cache_temp_files(dir: &Path) -> Vec<PathBuf> {
    cache_files(dir, |name| name.ends_with(".tmp"))
}

fn cache_files(dir: &Path, keep: impl Fn(&str) -> bool) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(shards) = fs::read_dir(dir) else {
        return out;
    };
    for shard in shards.flatten() {
        if !shard.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let Ok(files) = fs::read_dir(shard.path()) else {
            continue;
        };
        for f in files.flatten() {
            if keep(&f.file_name().to_string_lossy()) {
                out.push(f.path());
            }
        }
    }
    out.sort();
    out
}

/// A parsed CSV file: header and rows (RFC 4180 quoting).
#[derive(Debug, Clone, PartialEq)]
pub struct Csv {
    /// Column names.
    pub header: Vec<String>,
    /// Rows of fields.
    pub rows: Vec<Vec<String>>,
}

impl Csv {
    /// Reads and parses a CSV file; every row must have as many fields as the header.
    pub fn read(path: &Path) -> Csv {
        let text =
            fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
        let mut records = parse_csv(&text);
        assert!(!records.is_empty(), "{} is empty", path.display());
        let header = records.remove(0);
        for (i, r) in records.iter().enumerate() {
            assert_eq!(
                r.len(),
                header.len(),
                "{} row {} has {} fields, the header {}",
                path.display(),
                i + 1,
                r.len(),
                header.len()
            );
        }
        Csv {
            header,
            rows: records,
        }
    }

    /// Index of a column.
    pub fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column `{name}` in {:?}", self.header))
    }

    /// The values of a column.
    pub fn column(&self, name: &str) -> Vec<&str> {
        let i = self.col(name);
        self.rows.iter().map(|r| r[i].as_str()).collect()
    }

    /// The table without a column.
    pub fn without(&self, name: &str) -> Csv {
        let i = self.col(name);
        let drop = |r: &Vec<String>| {
            r.iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, v)| v.clone())
                .collect()
        };
        Csv {
            header: drop(&self.header),
            rows: self.rows.iter().map(drop).collect(),
        }
    }
}

fn parse_csv(text: &str) -> Vec<Vec<String>> {
    let mut records = Vec::new();
    let mut record = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if quoted {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    field.push('"');
                    chars.next();
                }
                '"' => quoted = false,
                _ => field.push(c),
            }
            continue;
        }
        match c {
            '"' => quoted = true,
            ',' => record.push(std::mem::take(&mut field)),
            '\r' => {}
            '\n' => {
                record.push(std::mem::take(&mut field));
                records.push(std::mem::take(&mut record));
            }
            _ => field.push(c),
        }
    }
    if !field.is_empty() || !record.is_empty() {
        record.push(field);
        records.push(record);
    }
    records
}

/// Whether a file starts and ends with the Parquet magic `PAR1`.
pub fn is_parquet(path: &Path) -> bool {
    let b = fs::read(path).unwrap_or_default();
    b.len() > 8 && &b[..4] == b"PAR1" && &b[b.len() - 4..] == b"PAR1"
}

/// The objectives a study file declares (`[objectives] minimise`), in its order.
pub fn declared_objectives(study: &Path) -> Vec<String> {
    let text =
        fs::read_to_string(study).unwrap_or_else(|e| panic!("read {}: {e}", study.display()));
    let table: toml::Table = text.parse().expect("the study parses as TOML");
    table["objectives"]["minimise"]
        .as_array()
        .expect("the study declares `[objectives] minimise`")
        .iter()
        .map(|n| n.as_str().expect("objective names are strings").to_owned())
        .collect()
}

/// The values of the objectives `names` (a study's declared ones, [`declared_objectives`]) in a
/// typed summary's design entry, in that order; panics when the summary holds no value for one
/// (an objective the summary's type does not carry fails the test rather than being skipped).
pub fn objectives(o: &reports::schema::Objectives, names: &[String]) -> Vec<f64> {
    names
        .iter()
        .map(|n| {
            o.value(n)
                .unwrap_or_else(|| panic!("the summary holds no value of objective `{n}`: {o:?}"))
        })
        .collect()
}

/// The set of (design, bits of the objectives `names`) of a typed summary's Pareto list.
pub fn front_set(
    summary: &reports::schema::Summary,
    names: &[String],
) -> BTreeSet<(String, Vec<u64>)> {
    summary
        .pareto
        .iter()
        .map(|p| {
            let bits = objectives(&p.objectives, names)
                .into_iter()
                .map(f64::to_bits);
            (p.design.clone(), bits.collect())
        })
        .collect()
}

/// Sends `signal` (e.g. `-INT`, `-KILL`) to a process with the `kill` utility.
pub fn send_signal(pid: &str, signal: &str) {
    let status = Command::new("kill")
        .args([signal, pid])
        .status()
        .expect("run kill");
    assert!(status.success(), "kill {signal} {pid} failed: {status}");
}

/// `(completed, requested)` of the "interrupted after N of M evaluations" message.
pub fn interrupted_counts(stderr: &str) -> Option<(usize, usize)> {
    let at = stderr.find("interrupted after ")?;
    let mut words = stderr[at + "interrupted after ".len()..].split_whitespace();
    let n = words.next()?.parse().ok()?;
    (words.next()? == "of").then_some(())?;
    let m = words.next()?.parse().ok()?;
    Some((n, m))
}
