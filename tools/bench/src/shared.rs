//! Helpers every bench shares: finding the source tree and the bundled studies, loading a
//! study's clutch problem, the worker count, sample statistics and the table formatting.

use std::path::{Path, PathBuf};

use anyhow::Result;
use model::engine::EventCounts;
use optimizer::clutch::problem::ClutchProblem;

/// The source tree this tool was built from (the workspace root).
pub(crate) fn source_tree() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The given study, else `studies/<name>` from the current folder, else from the source tree.
pub(crate) fn study_or(study: Option<&Path>, name: &str) -> PathBuf {
    if let Some(s) = study {
        return s.to_path_buf();
    }
    let local = Path::new("studies").join(name);
    if local.exists() {
        return local;
    }
    source_tree().join("studies").join(name)
}

/// The clutch problem of a study.
pub(crate) fn problem(path: &Path) -> Result<ClutchProblem> {
    let study = optimizer::study::load(path).map_err(|e| anyhow::anyhow!("{e}"))?;
    let setup = optimizer::clutch::setup::setup(&study).map_err(|e| anyhow::anyhow!("{e}"))?;
    ClutchProblem::new(setup).map_err(|e| anyhow::anyhow!("{e}"))
}

/// Worker threads: the machine's available parallelism.
pub(crate) fn jobs() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Median, minimum, maximum and mean of a sample.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stats {
    pub median: f64,
    pub min: f64,
    pub max: f64,
    pub mean: f64,
}

impl Stats {
    /// The statistics of `values` (NaN for an empty sample).
    pub(crate) fn of(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n == 0 {
            return Self {
                median: f64::NAN,
                min: f64::NAN,
                max: f64::NAN,
                mean: f64::NAN,
            };
        }
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Self {
            median,
            min: v[0],
            max: v[n - 1],
            mean: v.iter().sum::<f64>() / n as f64,
        }
    }
}

/// A table rule `width` characters wide.
pub(crate) fn rule(width: usize) -> String {
    "-".repeat(width)
}

/// An optional number with `prec` decimals, `n/a` when absent.
pub(crate) fn opt(x: Option<f64>, prec: usize) -> String {
    x.map(|v| format!("{v:.prec$}"))
        .unwrap_or_else(|| "n/a".to_string())
}

/// Total events of a run (sprag-type events count once per type).
pub(crate) fn event_total(e: &EventCounts) -> u64 {
    [
        e.release,
        e.first_sync,
        e.speed_forward,
        e.speed_reversal,
        e.ramp_end,
        e.detach,
        e.rebond,
        e.unload,
        e.limit_reached,
        e.saturation_start,
        e.saturation_end,
        e.lock_window_enter,
        e.lock_window_leave,
        e.lock_up,
    ]
    .iter()
    .map(|&x| u64::from(x))
    .sum()
}

/// `s` cut to `width` characters, with an ellipsis when cut.
pub(crate) fn clip(s: &str, width: usize) -> String {
    if s.chars().count() <= width {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(width - 1).collect();
        t.push('…');
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_a_sample() {
        let s = Stats::of(&[3.0, 1.0, 2.0, 10.0]);
        assert_eq!((s.median, s.min, s.max, s.mean), (2.5, 1.0, 10.0, 4.0));
    }

    #[test]
    fn clip_cuts_long_text_only() {
        assert_eq!(clip("abc", 3), "abc");
        assert_eq!(clip("abcdef", 4), "abc…");
    }
}
