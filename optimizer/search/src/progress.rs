//! Progress reporting for evaluation stages.
//!
//! The evaluator calls a [`Progress`] observer: [`start`](Progress::start) once per stage,
//! [`tick`](Progress::tick) as designs complete (from worker threads) and
//! [`finish`](Progress::finish) at the end. Three implementations:
//!
//! * [`BarProgress`]: an indicatif bar on stderr (designs done, cache hits, feasible so far,
//!   ETA), for an interactive terminal;
//! * [`LogProgress`]: plain log lines on stderr, one at the start and end of a stage and one at
//!   every ~10 % in between, for logs and CI;
//! * [`SilentProgress`]: nothing (`--quiet`).
//!
//! [`auto_progress`] picks the bar or the log lines from whether stderr is a terminal.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Observer of evaluation progress. Implementations must be cheap and thread-safe: `tick` is
/// called from worker threads, possibly out of order (the `done` counts are monotone per call
/// site but two threads may report in either order).
pub trait Progress: Send + Sync {
    /// A stage of `total` designs begins.
    fn start(&self, stage: &str, total: usize);
    /// `done` designs of the stage are complete, `cache_hits` of them from the cache, `feasible`
    /// of them feasible.
    fn tick(&self, done: usize, cache_hits: usize, feasible: usize);
    /// The stage ended (completed or interrupted).
    fn finish(&self);
}

/// Reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct SilentProgress;

impl Progress for SilentProgress {
    fn start(&self, _stage: &str, _total: usize) {}
    fn tick(&self, _done: usize, _cache_hits: usize, _feasible: usize) {}
    fn finish(&self) {}
}

/// An indicatif progress bar on stderr.
#[derive(Debug, Default)]
pub struct BarProgress {
    bar: Mutex<Option<ProgressBar>>,
}

impl BarProgress {
    /// A bar that appears at the first stage.
    pub fn new() -> Self {
        Self::default()
    }
}

impl Progress for BarProgress {
    fn start(&self, stage: &str, total: usize) {
        let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
        let style =
            ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos}/{len} {msg} (eta {eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> ");
        bar.set_style(style);
        bar.set_prefix(stage.to_owned());
        if let Ok(mut slot) = self.bar.lock() {
            if let Some(old) = slot.take() {
                old.finish_and_clear();
            }
            *slot = Some(bar);
        }
    }

    fn tick(&self, done: usize, cache_hits: usize, feasible: usize) {
        if let Ok(slot) = self.bar.lock()
            && let Some(bar) = slot.as_ref()
        {
            bar.set_position(done as u64);
            bar.set_message(format!("cached {cache_hits}, feasible {feasible}"));
        }
    }

    fn finish(&self) {
        if let Ok(mut slot) = self.bar.lock()
            && let Some(bar) = slot.take()
        {
            bar.finish();
        }
    }
}

#[derive(Debug)]
struct LogState {
    stage: String,
    total: usize,
    next_report: usize,
    last: (usize, usize, usize),
    started: Instant,
}

/// Plain log lines on stderr: start, every ~10 %, end.
#[derive(Debug, Default)]
pub struct LogProgress {
    state: Mutex<Option<LogState>>,
}

impl LogProgress {
    /// A logger that writes at the first stage.
    pub fn new() -> Self {
        Self::default()
    }

    fn line(state: &LogState) -> String {
        let (done, hits, feasible) = state.last;
        format!(
            "[{}] {done}/{} designs done, {hits} from cache, {feasible} feasible, {:.1} s",
            state.stage,
            state.total,
            state.started.elapsed().as_secs_f64()
        )
    }
}

impl Progress for LogProgress {
    fn start(&self, stage: &str, total: usize) {
        eprintln!("[{stage}] {total} designs to evaluate");
        if let Ok(mut slot) = self.state.lock() {
            *slot = Some(LogState {
                stage: stage.to_owned(),
                total,
                next_report: total.div_ceil(10).max(1),
                last: (0, 0, 0),
                started: Instant::now(),
            });
        }
    }

    fn tick(&self, done: usize, cache_hits: usize, feasible: usize) {
        if let Ok(mut slot) = self.state.lock()
            && let Some(state) = slot.as_mut()
        {
            if done >= state.last.0 {
                state.last = (done, cache_hits, feasible);
            }
            if done >= state.next_report && done < state.total {
                eprintln!("{}", Self::line(state));
                let step = state.total.div_ceil(10).max(1);
                state.next_report = (done / step + 1) * step;
            }
        }
    }

    fn finish(&self) {
        if let Ok(mut slot) = self.state.lock()
            && let Some(state) = slot.take()
        {
            eprintln!("{}", Self::line(&state));
        }
    }
}

/// The observer for a command-line run: silent if `quiet`, else a bar when stderr is a terminal
/// and log lines when it is not.
pub fn auto_progress(quiet: bool) -> Box<dyn Progress> {
    if quiet {
        Box::new(SilentProgress)
    } else if std::io::stderr().is_terminal() {
        Box::new(BarProgress::new())
    } else {
        Box::new(LogProgress::new())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn implementations_accept_any_sequence() {
        for p in [
            Box::new(SilentProgress) as Box<dyn Progress>,
            Box::new(LogProgress::new()),
            Box::new(BarProgress::new()),
        ] {
            p.tick(1, 0, 0); // before start: ignored
            p.start("test", 20);
            for i in 0..=20 {
                p.tick(i, i / 2, i / 3);
            }
            p.finish();
            p.finish(); // twice: harmless
            p.start("empty", 0);
            p.finish();
        }
        let _ = auto_progress(true);
    }
}
