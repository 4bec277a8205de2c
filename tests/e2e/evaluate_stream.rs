//! `optimize evaluate` streams: one long-lived process serves an ask/tell loop.
//!
//! * One line written, its answer read while stdin is still open, then another line: each is
//!   answered as soon as it is evaluated (a process that read all stdin first would block here;
//!   the test fails after a timeout instead of hanging).
//! * `--batch N` answers every N designs together, a blank line answers a partial batch, and the
//!   answers are the same as one at a time.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

use crate::common::*;

/// How long one answer may take before the test calls the process non-streaming.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(120);

/// A running `optimize evaluate` with its stdin open and its stdout lines on a channel.
struct Session {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
}

impl Session {
    fn start(dir: &Path, cache: &Path, extra: &[&str]) -> Self {
        let mut child = Command::new(BIN)
            .args(["evaluate", &study().display().to_string(), "--cache-dir"])
            .arg(cache)
            .args(extra)
            .current_dir(dir)
            .env_remove("OPTIMIZE_CACHE_DIR")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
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
        }
    }

    fn send(&mut self, text: &str) {
        let stdin = self.stdin.as_mut().expect("stdin open");
        stdin.write_all(text.as_bytes()).unwrap();
        stdin.flush().unwrap();
    }

    fn answer(&self, what: &str) -> serde_json::Value {
        let line = self
            .lines
            .recv_timeout(ANSWER_TIMEOUT)
            .unwrap_or_else(|_| panic!("no answer to {what} while stdin is open: not streaming"));
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("JSON line ({e}): {line}"))
    }

    /// No answer within a short wait (for batches that are not full yet).
    fn silent(&self, what: &str) {
        if let Ok(line) = self.lines.recv_timeout(Duration::from_millis(500)) {
            panic!("answered before the batch was full ({what}): {line}");
        }
    }

    fn close(mut self) {
        drop(self.stdin.take());
        let status = self.child.wait().unwrap();
        assert_eq!(status.code(), Some(0));
        assert!(
            self.lines.recv_timeout(Duration::from_secs(5)).is_err(),
            "nothing after the last answer"
        );
    }
}

#[test]
fn evaluate_answers_each_line_before_stdin_closes() {
    let dir = work_dir("evaluate_stream");
    let cache = dir.join("cache");
    let mut s = Session::start(&dir, &cache, &[]);
    s.send("{\"design\": \"6E\"}\n");
    let first = s.answer("the first line");
    assert_eq!(first["design"].as_str(), Some("6E"));
    assert!(first["metrics"].is_object(), "{first}");
    // Asked again in the same process: answered from the cache, same numbers.
    s.send("6E\n");
    let again = s.answer("the second line");
    assert_eq!(again["design"].as_str(), Some("6E"));
    assert_eq!(again["source"].as_str(), Some("cache"));
    assert_eq!(again["metrics"], first["metrics"]);
    // A bad line is answered at once, with its line number.
    s.send("{\"design\": \"7Q\"}\n");
    let bad = s.answer("a bad line");
    assert_eq!(bad["line"].as_u64(), Some(3));
    s.send("baseline\n");
    assert_eq!(
        s.answer("the baseline")["design"].as_str(),
        Some("baseline")
    );
    s.close();

    // Batches: two designs wait for a third; a blank line answers a partial batch.
    let mut b = Session::start(&dir, &cache, &["--batch", "3", "--jobs", "2"]);
    b.send("6E\n3E\n");
    b.silent("2 of 3");
    b.send("baseline\n");
    let got: Vec<serde_json::Value> = (0..3).map(|i| b.answer(&format!("batch {i}"))).collect();
    let designs: Vec<&str> = got.iter().map(|v| v["design"].as_str().unwrap()).collect();
    assert_eq!(designs, ["6E", "3E", "baseline"], "answers in input order");
    assert_eq!(got[0]["metrics"], first["metrics"]);
    b.send("9E\n");
    b.silent("1 of 3");
    b.send("\n");
    assert_eq!(b.answer("a blank line")["design"].as_str(), Some("9E"));
    b.close();
}
