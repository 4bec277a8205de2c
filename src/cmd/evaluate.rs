//! `optimize evaluate STUDY`: designs as JSON lines on stdin, their evaluations as JSON lines
//! on stdout, through the same evaluator and cache as the main job.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::problem::Problem;

use crate::shared::{self, finite_or_null};

/// `optimize evaluate STUDY`: designs as JSON lines on stdin (`{"design": "6E"}` or a bare
/// SPEC string), one JSON line per design on stdout, in input order, through the same evaluator
/// and cache.
///
/// Streaming: with `batch == 1` (the default) each line is evaluated and its answer written and
/// flushed before the next line is read, so one long-lived process serves an ask/tell loop.
/// With `batch = N > 1` up to N designs are collected and evaluated together (in parallel with
/// `--jobs`); a blank line or the end of input answers a partial batch at once.
pub fn evaluate(
    path: &Path,
    cache_dir: Option<PathBuf>,
    no_cache: bool,
    jobs: usize,
    batch: usize,
) -> Result<u8> {
    use std::io::{BufRead, Write};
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
    // Lines read but not answered yet, in input order: a design to evaluate or an error answer.
    let mut pending: Vec<std::result::Result<Design, serde_json::Value>> = Vec::new();
    let stdout = std::io::stdout();
    let flush = |pending: &mut Vec<std::result::Result<Design, serde_json::Value>>| -> Result<()> {
        let designs: Vec<Design> = pending
            .iter()
            .filter_map(|p| p.as_ref().ok().cloned())
            .collect();
        let records = if designs.is_empty() {
            Vec::new()
        } else {
            evaluator
                .evaluate(&designs)
                .map_err(|e| anyhow::anyhow!("{e}"))?
        };
        let mut rec = records.into_iter();
        let mut out = stdout.lock();
        for slot in pending.drain(..) {
            let v = match slot {
                Err(err) => err,
                Ok(_) => {
                    let Some(r) = rec.next() else { break };
                    evaluate_answer(&problem, &r)
                }
            };
            writeln!(out, "{}", serde_json::to_string(&v)?).context("writing stdout")?;
        }
        out.flush().context("writing stdout")?;
        Ok(())
    };
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line.context("reading stdin")?;
        let text = line.trim();
        if text.is_empty() {
            // A blank line answers a partial batch now.
            flush(&mut pending)?;
            continue;
        }
        let spec = match serde_json::from_str::<serde_json::Value>(text) {
            Ok(serde_json::Value::Object(o)) => {
                o.get("design").and_then(|d| d.as_str()).map(str::to_string)
            }
            Ok(serde_json::Value::String(s)) => Some(s),
            _ => Some(text.to_string()),
        };
        pending.push(match spec.map(|s| problem.parse_design(&s)) {
            Some(Ok(d)) => Ok(d),
            Some(Err(e)) => Err(serde_json::json!({"line": n + 1, "error": e.to_string()})),
            None => Err(serde_json::json!({"line": n + 1, "error": "expected {\"design\": SPEC}"})),
        });
        let waiting = pending.iter().filter(|p| p.is_ok()).count();
        // A full batch, or only error answers waiting (nothing to evaluate): answer now.
        if waiting >= batch || waiting == 0 {
            flush(&mut pending)?;
        }
    }
    flush(&mut pending)?;
    Ok(0)
}

/// The JSON answer of `optimize evaluate` for one evaluated design.
fn evaluate_answer(
    problem: &ClutchProblem,
    r: &optimizer::evaluator::Record<Design>,
) -> serde_json::Value {
    let o = &r.outcome;
    serde_json::json!({
        "design": problem.short_spec(&r.design),
        "explicit": r.design.explicit_spec(),
        "source": format!("{:?}", r.source).to_lowercase(),
        "feasible": o.is_feasible(),
        "failure": o.failure,
        "objectives": o.objectives.as_ref().map(|v| problem.objective_names().into_iter().zip(v.iter().copied()).collect::<std::collections::BTreeMap<_, _>>()),
        "metrics": o.metrics,
        "margins": o.constraints.iter().map(|c| (c.name.clone(), serde_json::json!({"ok": c.ok, "margin": finite_or_null(c.margin)}))).collect::<serde_json::Map<_, _>>(),
        "unit_reading": problem.setup.study.unit_reading.tag(),
    })
}
