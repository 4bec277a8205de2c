//! `optimize evaluate STUDY`: designs as JSON lines on stdin, their evaluations as JSON lines
//! on stdout, through the same evaluator and cache as the main job.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use optimizer::clutch::design::Design;

use workflow::shared;
use workflow::single::{EvaluateAnswer, EvaluateError, EvaluateLine};

/// What `optimize evaluate --help` says about its input and output lines (shown after the
/// options).
pub const IO_HELP: &str = "\
Input (stdin), one design per line, any of:
  {\"design\": \"6E\"}      a JSON object; only the key `design` (a SPEC) is read, others are ignored
  \"6E\"                  a JSON string
  6E                    a bare SPEC
SPEC: `baseline`, a count and a type (`6E`), explicit slots (`E@1,3,6,8,11,13`), a mix
(`B@1,6,11+D@2,7,12`) or the name of a mixed design of the study.

Output (stdout): exactly one JSON line per input line, in input order. For a design:
  line          the input line number (1-based)
  design        the design's short SPEC
  explicit      the same design slot by slot
  source        simulated | cache | screened (rejected by the static checks, not simulated)
  feasible      true when every constraint holds
  failure       why the evaluation failed: {kind, …, message} (null when it did not)
  objectives    {objective name: value} (null when there are none)
  metrics       the engagement metrics of the run
  margins       {constraint: {ok, margin}} (relative margin; >= 0 is ok)
  unit_reading  the study's unit reading (rad | deg)
For a line that names no design (malformed JSON, an unknown SPEC, a blank line):
  line          its line number
  error         what is wrong

With --batch 1 (the default) each line is answered as soon as it is evaluated. With --batch N
up to N designs are evaluated together (in parallel with --jobs); a blank line, answered with
an error, also answers a partial batch at once. A design given twice in one batch is simulated
once and answered on both lines. Warnings (a corrupt cache entry recomputed) go to stderr, and
at the end of input one line of totals (designs simulated, from the cache, screened).";

/// An input line's object form, `{"design": SPEC}` (other keys ignored).
#[derive(serde::Deserialize)]
struct Request {
    /// The design's SPEC.
    design: String,
}

/// One input line, waiting for its answer.
enum Pending {
    /// A design to evaluate, from line `line`.
    Design { line: usize, design: Design },
    /// The answer is already known (the line names no design).
    Answer(EvaluateError),
}

/// `optimize evaluate STUDY`: designs as JSON lines on stdin, one JSON line per input line on
/// stdout, in input order, through the same evaluator and cache (the lines are described by
/// [`IO_HELP`]).
///
/// Streaming: with `batch == 1` (the default) each line is evaluated and its answer written and
/// flushed before the next line is read, so one long-lived process serves an ask/tell loop.
/// With `batch = N > 1` up to N designs are collected and evaluated together (in parallel with
/// `--jobs`); a blank line or the end of input answers a partial batch at once. Every line,
/// blank or malformed, gets exactly one answer, so a client may wait for one reply per line.
pub fn evaluate(
    path: &Path,
    cache_dir: Option<PathBuf>,
    no_cache: bool,
    jobs: usize,
    batch: usize,
) -> Result<u8> {
    use std::io::{BufRead, Write};
    // Elsewhere 0 means one thread per core; a server sharing a machine must say how many.
    if jobs == 0 {
        anyhow::bail!("--jobs 0: give the number of parallel evaluations, at least 1");
    }
    let problem = shared::problem(path)?;
    let cache = if no_cache {
        None
    } else {
        let dir = optimizer::cache::Cache::resolve_dir(cache_dir.as_deref());
        Some(
            optimizer::cache::Cache::open(&dir)
                .with_context(|| format!("opening the cache {}", dir.display()))?,
        )
    };
    let evaluator = optimizer::evaluator::Evaluator::new(&problem, cache, jobs)
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .with_progress(Box::new(optimizer::progress::SilentProgress));
    let batch = batch.max(1);
    // Lines read but not answered yet, in input order.
    let mut pending: Vec<Pending> = Vec::new();
    // Warnings of the evaluator already written to stderr.
    let mut warned = 0;
    let stdout = std::io::stdout();
    let mut flush = |pending: &mut Vec<Pending>| -> Result<()> {
        let designs: Vec<Design> = pending
            .iter()
            .filter_map(|p| match p {
                Pending::Design { design, .. } => Some(design.clone()),
                Pending::Answer(_) => None,
            })
            .collect();
        // The evaluator runs a design given twice in `designs` once (one cache key) and
        // answers both.
        let records = if designs.is_empty() {
            Vec::new()
        } else {
            evaluator
                .evaluate(&designs)
                .map_err(|e| anyhow::anyhow!("{e}"))?
        };
        let warnings = evaluator.warnings();
        for w in warnings.iter().skip(warned) {
            eprintln!("optimize: warning: {w}");
        }
        warned = warnings.len();
        let mut rec = records.into_iter();
        let mut out = stdout.lock();
        for slot in pending.drain(..) {
            let answer = match slot {
                Pending::Answer(e) => EvaluateLine::Error(e),
                Pending::Design { line, .. } => match rec.next() {
                    Some(r) => {
                        EvaluateLine::Answer(Box::new(EvaluateAnswer::new(&problem, line, &r)))
                    }
                    // The evaluator returns one record per design; never skip a line.
                    None => EvaluateLine::Error(error_line(line, "internal: no result")),
                },
            };
            writeln!(out, "{}", serde_json::to_string(&answer.to_json())?)
                .context("writing stdout")?;
        }
        out.flush().context("writing stdout")?;
        Ok(())
    };
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line.context("reading stdin")?;
        let number = n + 1;
        let text = line.trim();
        if text.is_empty() {
            // A blank line answers a partial batch now, and is itself answered after it.
            pending.push(Pending::Answer(error_line(
                number,
                "blank line: expected {\"design\": SPEC}",
            )));
            flush(&mut pending)?;
            continue;
        }
        let spec = match serde_json::from_str::<serde_json::Value>(text) {
            Ok(v @ serde_json::Value::Object(_)) => {
                serde_json::from_value::<Request>(v).ok().map(|r| r.design)
            }
            Ok(serde_json::Value::String(s)) => Some(s),
            _ => Some(text.to_string()),
        };
        pending.push(match spec.map(|s| problem.parse_design(&s)) {
            Some(Ok(design)) => Pending::Design {
                line: number,
                design,
            },
            Some(Err(e)) => Pending::Answer(error_line(number, e.to_string())),
            None => Pending::Answer(error_line(number, "expected {\"design\": SPEC}")),
        });
        let waiting = pending
            .iter()
            .filter(|p| matches!(p, Pending::Design { .. }))
            .count();
        // A full batch, or only error answers waiting (nothing to evaluate): answer now.
        if waiting >= batch || waiting == 0 {
            flush(&mut pending)?;
        }
    }
    flush(&mut pending)?;
    // One closing line on stderr, so a client (or a test) can see what the answers cost.
    let c = evaluator.counts();
    eprintln!(
        "optimize: evaluate: {} simulated, {} from the cache, {} screened",
        c.simulated, c.from_cache, c.screened
    );
    Ok(0)
}

/// The answer to input line `line` that names no design.
fn error_line(line: usize, error: impl Into<String>) -> EvaluateError {
    EvaluateError {
        line,
        error: error.into(),
    }
}
