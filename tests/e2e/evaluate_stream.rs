//! `optimize evaluate` streams: one long-lived process serves an ask/tell loop.
//!
//! * One line written, its answer read while stdin is still open, then another line: each is
//!   answered as soon as it is evaluated (a process that read all stdin first would block here;
//!   the test fails after a timeout instead of hanging).
//! * `--batch N` answers every N designs together, a blank line answers a partial batch, and the
//!   answers are the same as one at a time.
//! * Every input line gets exactly one answer (a blank line too); a design repeated within a
//!   batch is simulated once; `--jobs 0` is refused; a corrupt cache entry is warned about;
//!   `--help` describes the lines read and written.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

use optimizer::evaluator::Source;
use workflow::single::{EvaluateAnswer, EvaluateError, EvaluateLine};

use crate::common::*;

/// How long one answer may take before the test calls the process non-streaming.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(120);

/// A running `optimize evaluate` with its stdin open and its stdout lines on a channel.
struct Session {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    stderr: std::path::PathBuf,
}

impl Session {
    fn start(dir: &Path, cache: &Path, extra: &[&str]) -> Self {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let stderr = dir.join(format!("evaluate{n}.stderr"));
        let mut child = Command::new(BIN)
            .args(["evaluate", &study().display().to_string(), "--cache-dir"])
            .arg(cache)
            .args(extra)
            .current_dir(dir)
            .env_remove("OPTIMIZE_CACHE_DIR")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&stderr).expect("create the stderr file"))
            .spawn()
            .expect("start optimize evaluate");
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self {
            stdin: child.stdin.take(),
            child,
            lines: rx,
            stderr,
        }
    }

    fn send(&mut self, text: &str) {
        let stdin = self.stdin.as_mut().expect("stdin open");
        stdin.write_all(text.as_bytes()).unwrap();
        stdin.flush().unwrap();
    }

    /// The next output line, as printed.
    fn next_line(&self, what: &str) -> String {
        self.lines
            .recv_timeout(ANSWER_TIMEOUT)
            .unwrap_or_else(|_| panic!("no answer to {what} while stdin is open: not streaming"))
    }

    /// The next output line as the JSON object it is (for the keys a user's script sees).
    fn raw(&self, what: &str) -> serde_json::Map<String, serde_json::Value> {
        let line = self.next_line(what);
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("JSON object ({e}): {line}"))
    }

    /// The next output line, typed.
    fn line(&self, what: &str) -> EvaluateLine {
        let line = self.next_line(what);
        serde_json::from_str(&line)
            .unwrap_or_else(|e| panic!("{what}: not an answer or an error line ({e}): {line}"))
    }

    /// The next output line, which must answer a design.
    fn answer(&self, what: &str) -> EvaluateAnswer {
        match self.line(what) {
            EvaluateLine::Answer(a) => *a,
            EvaluateLine::Error(e) => panic!("{what}: line {}: {}", e.line, e.error),
        }
    }

    /// The next output line, which must be an error line.
    fn error(&self, what: &str) -> EvaluateError {
        match self.line(what) {
            EvaluateLine::Error(e) => e,
            EvaluateLine::Answer(a) => panic!("{what}: answered as the design {}", a.design),
        }
    }

    /// No answer within a short wait (for batches that are not full yet).
    fn silent(&self, what: &str) {
        if let Ok(line) = self.lines.recv_timeout(Duration::from_millis(500)) {
            panic!("answered before the batch was full ({what}): {line}");
        }
    }

    /// Closes stdin, expects exit 0 and no further answer; returns stderr.
    fn close(mut self) -> String {
        drop(self.stdin.take());
        let status = self.child.wait().unwrap();
        let stderr = std::fs::read_to_string(&self.stderr).unwrap_or_default();
        assert_eq!(status.code(), Some(0), "{stderr}");
        assert!(
            self.lines.recv_timeout(Duration::from_secs(5)).is_err(),
            "nothing after the last answer"
        );
        stderr
    }
}

#[test]
fn evaluate_answers_each_line_before_stdin_closes() {
    let dir = work_dir("evaluate_stream");
    let cache = dir.join("cache");
    let mut s = Session::start(&dir, &cache, &[]);
    s.send("{\"design\": \"6E\"}\n");
    let first = s.answer("the first line");
    assert_eq!(first.design, "6E");
    assert!(!first.metrics.is_empty(), "{first:?}");
    // Asked again in the same process: answered from the cache, same numbers.
    s.send("6E\n");
    let again = s.answer("the second line");
    assert_eq!(again.design, "6E");
    assert_eq!(again.source, Source::Cache);
    assert_eq!(answer_numbers(&again), answer_numbers(&first));
    // A bad line is answered at once, with its line number.
    s.send("{\"design\": \"7Q\"}\n");
    assert_eq!(s.error("a bad line").line, 3);
    s.send("baseline\n");
    assert_eq!(s.answer("the baseline").design, "baseline");
    s.close();

    // Batches: two designs wait for a third; a blank line answers a partial batch.
    let mut b = Session::start(&dir, &cache, &["--batch", "3", "--jobs", "2"]);
    b.send("6E\n3E\n");
    b.silent("2 of 3");
    b.send("baseline\n");
    let got: Vec<EvaluateAnswer> = (0..3).map(|i| b.answer(&format!("batch {i}"))).collect();
    let designs: Vec<&str> = got.iter().map(|a| a.design.as_str()).collect();
    assert_eq!(designs, ["6E", "3E", "baseline"], "answers in input order");
    assert_eq!(answer_numbers(&got[0]), answer_numbers(&first));
    b.send("9E\n");
    b.silent("1 of 3");
    b.send("\n");
    assert_eq!(b.answer("a blank line").design, "9E");
    // The blank line itself is answered, after the batch it closed.
    let blank = b.error("the blank line itself");
    assert_eq!(blank.line, 5, "{blank:?}");
    assert!(blank.error.contains("blank"), "{blank:?}");
    b.close();
}

#[test]
fn evaluate_answers_every_line_once_a_blank_one_too() {
    let dir = work_dir("evaluate_every_line");
    let cache = dir.join("cache");
    let mut s = Session::start(&dir, &cache, &[]);
    // A client waits for one reply per line: a blank line must get one.
    s.send("\n");
    let blank = s.error("a blank line at --batch 1");
    assert_eq!(blank.line, 1, "{blank:?}");
    s.send("not json at all {\n{\"other\": 1}\n6E\n");
    let answers: Vec<EvaluateLine> = (0..3).map(|i| s.line(&format!("line {i}"))).collect();
    assert!(
        matches!(&answers[0], EvaluateLine::Error(e) if e.line == 2),
        "{:?}",
        answers[0]
    );
    assert!(
        matches!(&answers[1], EvaluateLine::Error(e) if e.line == 3),
        "{:?}",
        answers[1]
    );
    assert!(
        matches!(&answers[2], EvaluateLine::Answer(a) if a.line == 4 && a.design == "6E"),
        "{:?}",
        answers[2]
    );
    s.close();
}

#[test]
fn evaluate_refuses_jobs_0() {
    let dir = work_dir("evaluate_jobs_0");
    let run = optimize(
        &dir,
        [
            "evaluate",
            &study().display().to_string(),
            "--no-cache",
            "--jobs",
            "0",
        ],
    );
    run.expect_code(2);
    assert!(run.stderr.contains("--jobs"), "{}", run.stderr);
}

#[test]
fn evaluate_help_names_every_key_it_reads_and_writes() {
    let dir = work_dir("evaluate_help");
    let help = optimize(&dir, ["evaluate", "--help"]);
    help.expect_code(0);
    assert!(
        help.stdout.contains("{\"design\": \"6E\"}"),
        "{}",
        help.stdout
    );
    // Every key of a real answer (a design's and an error's) is described at the start of a
    // help line.
    let cache = dir.join("cache");
    let mut s = Session::start(&dir, &cache, &[]);
    s.send("6E\n7Q\n");
    let answers = [s.raw("6E"), s.raw("7Q")];
    s.close();
    for a in &answers {
        for key in a.keys() {
            assert!(
                help.stdout
                    .lines()
                    .any(|l| l.trim_start().starts_with(&format!("{key} "))),
                "`{key}` is not described in --help:\n{}",
                help.stdout
            );
        }
    }
}

#[test]
fn evaluate_warns_about_a_corrupt_cache_entry() {
    let dir = work_dir("evaluate_corrupt");
    let cache = dir.join("cache");
    let mut s = Session::start(&dir, &cache, &[]);
    s.send("6E\n");
    let first = s.answer("6E");
    let quiet = s.close();
    assert!(!quiet.contains("corrupt"), "{quiet}");
    let entries = cache_entries(&cache);
    assert_eq!(entries.len(), 1, "{entries:?}");
    std::fs::write(&entries[0], b"{ not a cache entry").unwrap();
    let mut s = Session::start(&dir, &cache, &[]);
    s.send("6E\n");
    let again = s.answer("6E over a corrupt entry");
    let stderr = s.close();
    assert_eq!(again.source, Source::Simulated, "recomputed");
    assert_eq!(answer_numbers(&again), answer_numbers(&first));
    let name = entries[0]
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    let warnings: Vec<&str> = stderr.lines().filter(|l| l.contains("corrupt")).collect();
    assert_eq!(warnings.len(), 1, "one warning line:\n{stderr}");
    assert!(warnings[0].contains(&name), "names the entry:\n{stderr}");
}

#[test]
fn evaluate_simulates_a_design_repeated_in_a_batch_once() {
    let dir = work_dir("evaluate_repeat");
    // The slot-by-slot spelling of 6E, from a first run on another cache.
    let mut s = Session::start(&dir, &dir.join("cache_a"), &[]);
    s.send("6E\n");
    let explicit = s.answer("6E").explicit;
    s.close();
    // Both spellings in one batch on an empty cache: one simulation, two answers in order.
    let mut b = Session::start(&dir, &dir.join("cache_b"), &["--batch", "2", "--jobs", "2"]);
    b.send(&format!("6E\n{explicit}\n"));
    let (first, second) = (b.answer("6E"), b.answer("the same design again"));
    let stderr = b.close();
    assert_eq!((first.line, second.line), (1, 2));
    assert_eq!(first.design, second.design);
    assert_eq!(answer_numbers(&first), answer_numbers(&second));
    assert!(
        stderr.contains("evaluate: 1 simulated, 0 from the cache"),
        "simulated once:\n{stderr}"
    );
}
