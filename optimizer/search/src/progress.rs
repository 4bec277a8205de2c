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
//! [`auto_progress`] picks the bar or the log lines from whether stderr is a terminal. A bar
//! is cleared when its stage ends and a plain line of totals printed in its place, so the next
//! message starts a line of its own.
//!
//! [`Steps`] is the same choice for a run made of a known number of slow steps (the analyses
//! behind a recommendation): a bar with ETA on a terminal, one plain line per step elsewhere.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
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

/// Where a [`BarProgress`] draws its bar.
type DrawTarget = Box<dyn Fn() -> ProgressDrawTarget + Send + Sync>;
/// How a [`BarProgress`] prints a plain line.
type Printer = Box<dyn Fn(&str) + Send + Sync>;

/// An indicatif progress bar on stderr. When a stage ends its bar is cleared and one plain line
/// (the totals, as [`LogProgress`] ends a stage) is printed in its place, so whatever is written
/// next starts at the beginning of a line: a bar left drawn keeps the cursor after its padding,
/// and the next message would be glued to it.
pub struct BarProgress {
    bar: Mutex<Option<(ProgressBar, LogState)>>,
    target: DrawTarget,
    print: Printer,
}

impl std::fmt::Debug for BarProgress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BarProgress").finish_non_exhaustive()
    }
}

impl Default for BarProgress {
    fn default() -> Self {
        Self::new()
    }
}

impl BarProgress {
    /// A bar on stderr that appears at the first stage.
    pub fn new() -> Self {
        Self::with_output(ProgressDrawTarget::stderr, |line| eprintln!("{line}"))
    }

    /// A bar drawn on `target()` (called once per stage) whose closing lines go to `print`.
    pub fn with_output(
        target: impl Fn() -> ProgressDrawTarget + Send + Sync + 'static,
        print: impl Fn(&str) + Send + Sync + 'static,
    ) -> Self {
        Self {
            bar: Mutex::new(None),
            target: Box::new(target),
            print: Box::new(print),
        }
    }

    /// Clears a stage's bar and prints its closing line.
    fn end(&self, bar: ProgressBar, state: &LogState) {
        bar.finish_and_clear();
        (self.print)(&LogProgress::line(state));
    }
}

impl Progress for BarProgress {
    fn start(&self, stage: &str, total: usize) {
        let bar = ProgressBar::with_draw_target(Some(total as u64), (self.target)());
        let style =
            ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos}/{len} {msg} (eta {eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> ");
        bar.set_style(style);
        bar.set_prefix(stage.to_owned());
        let state = LogState {
            stage: stage.to_owned(),
            total,
            next_report: 0,
            last: (0, 0, 0),
            started: Instant::now(),
        };
        if let Ok(mut slot) = self.bar.lock() {
            if let Some((old, old_state)) = slot.take() {
                self.end(old, &old_state);
            }
            *slot = Some((bar, state));
        }
    }

    fn tick(&self, done: usize, cache_hits: usize, feasible: usize) {
        if let Ok(mut slot) = self.bar.lock()
            && let Some((bar, state)) = slot.as_mut()
        {
            if done >= state.last.0 {
                state.last = (done, cache_hits, feasible);
            }
            // Ticks from worker threads may arrive out of order: show the largest count.
            bar.set_position(state.last.0 as u64);
            bar.set_message(format!(
                "cached {}, feasible {}",
                state.last.1, state.last.2
            ));
        }
    }

    fn finish(&self) {
        if let Ok(mut slot) = self.bar.lock()
            && let Some((bar, state)) = slot.take()
        {
            self.end(bar, &state);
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

/// Whether the process asked [`auto_progress`] for no progress output: [`Steps`] then draws no
/// bar either (its plain lines go through the caller's logger, which honours the same choice).
static QUIET: AtomicBool = AtomicBool::new(false);

/// The observer for a command-line run: silent if `quiet`, else a bar when stderr is a terminal
/// and log lines when it is not.
pub fn auto_progress(quiet: bool) -> Box<dyn Progress> {
    QUIET.store(quiet, Ordering::Relaxed);
    if quiet {
        Box::new(SilentProgress)
    } else if std::io::stderr().is_terminal() {
        Box::new(BarProgress::new())
    } else {
        Box::new(LogProgress::new())
    }
}

/// Progress of a run of `total` slow steps: a bar with ETA on stderr when it is a terminal,
/// else each step's message as a plain line through the caller's logger. The bar is cleared
/// when the run ends (or is dropped early, e.g. on an interruption), and its last message
/// printed as a plain line, so nothing that follows is glued to it.
pub struct Steps {
    bar: Option<ProgressBar>,
    last: Mutex<Option<String>>,
}

impl Steps {
    /// Starts a run named `label` of `total` steps.
    pub fn start(label: &str, total: usize) -> Self {
        let terminal = std::io::stderr().is_terminal() && !QUIET.load(Ordering::Relaxed);
        Self::with_target(label, total, terminal.then(ProgressDrawTarget::stderr))
    }

    /// A run drawn on `target`, or without a bar when `None`.
    pub fn with_target(label: &str, total: usize, target: Option<ProgressDrawTarget>) -> Self {
        let bar = target.map(|t| {
            let bar = ProgressBar::with_draw_target(Some(total as u64), t);
            let style = ProgressStyle::with_template(
                "{prefix:>12} [{bar:30}] {pos}/{len} (eta {eta}) {wide_msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
            bar.set_style(style);
            bar.set_prefix(label.to_owned());
            bar.tick();
            bar
        });
        Self {
            bar,
            last: Mutex::new(None),
        }
    }

    /// One step done: the bar moves on and shows `message`; without a bar, `log(message)`.
    pub fn step(&self, message: &str, log: &dyn Fn(&str)) {
        match &self.bar {
            Some(bar) => {
                bar.inc(1);
                bar.set_message(message.to_owned());
                if let Ok(mut last) = self.last.lock() {
                    *last = Some(message.to_owned());
                }
            }
            None => log(message),
        }
    }

    /// The run ended: the bar is cleared and its last message logged as a plain line.
    pub fn finish(mut self, log: &dyn Fn(&str)) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
            if let Some(m) = self.last.lock().ok().and_then(|mut l| l.take()) {
                log(&m);
            }
        }
    }
}

impl Drop for Steps {
    fn drop(&mut self) {
        // An early return (an error, an interruption) must not leave the bar drawn.
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_progress_keeps_the_latest_counts_and_closes_its_stage() {
        let p = LogProgress::new();
        let last = |p: &LogProgress| p.state.lock().unwrap().as_ref().map(|s| s.last);
        p.tick(1, 0, 0); // before start: ignored
        assert_eq!(last(&p), None);
        p.start("test", 20);
        for i in 0..=20 {
            p.tick(i, i / 2, i / 3);
        }
        // A late tick from another worker never moves the counts back.
        p.tick(5, 0, 0);
        assert_eq!(last(&p), Some((20, 10, 6)));
        p.finish();
        assert_eq!(last(&p), None);
        p.finish(); // twice: harmless
        assert_eq!(last(&p), None);
        p.start("empty", 0);
        assert_eq!(last(&p), Some((0, 0, 0)));
    }

    /// A terminal that keeps what was written and where the cursor is on its line.
    #[derive(Debug, Clone, Default)]
    struct Screen(std::sync::Arc<Mutex<(String, usize)>>);

    impl Screen {
        fn put(&self, s: &str) {
            let mut g = self.0.lock().unwrap();
            for c in s.chars() {
                g.0.push(c);
                g.1 = if c == '\n' || c == '\r' { 0 } else { g.1 + 1 };
            }
        }
        fn column(&self) -> usize {
            self.0.lock().unwrap().1
        }
        fn text(&self) -> String {
            self.0.lock().unwrap().0.clone()
        }
    }

    impl indicatif::TermLike for Screen {
        fn width(&self) -> u16 {
            80
        }
        fn move_cursor_up(&self, _n: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_down(&self, _n: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_right(&self, n: usize) -> std::io::Result<()> {
            self.0.lock().unwrap().1 += n;
            Ok(())
        }
        fn move_cursor_left(&self, n: usize) -> std::io::Result<()> {
            let mut g = self.0.lock().unwrap();
            g.1 = g.1.saturating_sub(n);
            Ok(())
        }
        fn write_line(&self, s: &str) -> std::io::Result<()> {
            self.put(s);
            self.put("\n");
            Ok(())
        }
        fn write_str(&self, s: &str) -> std::io::Result<()> {
            self.put(s);
            Ok(())
        }
        fn clear_line(&self) -> std::io::Result<()> {
            self.put("\r");
            Ok(())
        }
        fn flush(&self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn steps_draw_a_bar_with_eta_then_a_plain_last_line() {
        let screen = Screen::default();
        let printed = screen.clone();
        let log = move |m: &str| {
            use indicatif::TermLike;
            let _ = printed.write_line(m);
        };
        let steps = Steps::with_target(
            "robustness",
            3,
            Some(ProgressDrawTarget::term_like(Box::new(screen.clone()))),
        );
        for k in 1..=3 {
            steps.step(&format!("sample {k}/3 done"), &log);
        }
        steps.finish(&log);
        let text = screen.text();
        assert!(
            text.contains("robustness [") && text.contains("(eta"),
            "{text:?}"
        );
        assert!(text.ends_with("\rsample 3/3 done\n"), "{text:?}");
        assert_eq!(screen.column(), 0);
        // Without a bar every step is a plain line.
        let lines = Mutex::new(Vec::new());
        let log = |m: &str| lines.lock().unwrap().push(m.to_owned());
        let plain = Steps::with_target("sensitivity", 2, None);
        plain.step("1/2", &log);
        plain.step("2/2", &log);
        plain.finish(&log);
        assert_eq!(*lines.lock().unwrap(), ["1/2", "2/2"]);
    }

    #[test]
    fn a_finished_bar_leaves_the_cursor_at_the_start_of_a_line() {
        let screen = Screen::default();
        let (draw, print) = (screen.clone(), screen.clone());
        let p = BarProgress::with_output(
            move || ProgressDrawTarget::term_like(Box::new(draw.clone())),
            move |line| {
                use indicatif::TermLike;
                let _ = print.write_line(line);
            },
        );
        p.start("search", 10);
        for i in 0..=10 {
            p.tick(i, 2, 1);
        }
        p.finish();
        // What the job prints next must start a line of its own.
        assert_eq!(screen.column(), 0, "{:?}", screen.text());
        let text = screen.text();
        assert!(text.contains("(eta"), "the bar was drawn: {text:?}");
        assert!(
            text.contains("\r[search] 10/10 designs done, 2 from cache, 1 feasible"),
            "the stage's totals replace the bar: {text:?}"
        );
    }
}
