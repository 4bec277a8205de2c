//! `optimize-bench engine`: one engagement run of a study (baseline and 6E) timed over
//! [`crate::ENGINE_RUNS`] single-threaded runs, plus the engine's own solver statistics.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use model::engine::{self, ChainCompliance, ClutchModel, SolverStats};
use optimizer::problem::Problem;

use crate::ENGINE_RUNS;
use crate::shared::{Stats, event_total, opt, problem, rule};

/// One timed row of the engine bench: its label and the work to time.
type BenchRow<'a> = (String, Box<dyn Fn() -> Result<()> + 'a>);
/// Runs the engine bench on the study at `path`; prints its tables.
pub(crate) fn bench(path: &Path) -> Result<u8> {
    let problem = problem(path)?;
    let compliance = ChainCompliance::new(problem.setup.clutch());
    let clutch = ClutchModel::from_installed(problem.setup.clutch(), &compliance);
    let designs = [
        ("baseline", problem.parse_design("baseline")?),
        ("6E", problem.parse_design("6E")?),
    ];
    println!(
        "bench engine: one engagement run of `{}` ({}), single thread, {ENGINE_RUNS} runs after 3 warm-up runs",
        problem.setup.study.name,
        path.display()
    );
    println!(
        "{:<34} {:>5} {:>10} {:>10} {:>10}",
        "run", "runs", "median ms", "min ms", "max ms"
    );
    println!("{}", rule(73));
    let mut runs = Vec::new();
    for (label, design) in &designs {
        let layout = problem.layout(design).map_err(|e| anyhow::anyhow!(e))?;
        let once = |trace: bool| {
            engine::simulate(
                &clutch,
                std::hint::black_box(&layout),
                &problem.engine,
                &problem.scenario,
                &problem.solver,
                trace,
            )
        };
        let mut rows: Vec<BenchRow<'_>> = vec![
            (
                format!("{label}: engine::simulate"),
                Box::new(|| {
                    once(false)?;
                    Ok(())
                }),
            ),
            (
                format!("{label}: engine::simulate + trace"),
                Box::new(|| {
                    once(true)?;
                    Ok(())
                }),
            ),
            (
                format!("{label}: evaluate (checks + run)"),
                Box::new(|| {
                    std::hint::black_box(problem.evaluate(design));
                    Ok(())
                }),
            ),
        ];
        for (name, f) in rows.drain(..) {
            for _ in 0..3 {
                f()?;
            }
            let mut ms = Vec::with_capacity(ENGINE_RUNS);
            for _ in 0..ENGINE_RUNS {
                let t = Instant::now();
                f()?;
                ms.push(t.elapsed().as_secs_f64() * 1e3);
            }
            let s = Stats::of(&ms);
            println!(
                "{name:<34} {ENGINE_RUNS:>5} {:>10.3} {:>10.3} {:>10.3}",
                s.median, s.min, s.max
            );
        }
        runs.push((label, once(false)?));
    }
    println!();
    println!("engine solver statistics (one run; deterministic):");
    println!(
        "{:<9} {:>6} {:>6} {:>7} {:>7} {:>7} {:>7} {:>6} {:>10} {:>10} {:>7} {:>9} {:>9}",
        "design",
        "steps",
        "rejct",
        "rhs",
        "model",
        "solves",
        "iters",
        "events",
        "min step s",
        "max step s",
        "engaged",
        "t_e s",
        "peak r/s²"
    );
    println!("{}", rule(111));
    for (label, r) in &runs {
        let s: &SolverStats = &r.solver;
        println!(
            "{:<9} {:>6} {:>6} {:>7} {:>7} {:>7} {:>7} {:>6} {:>10.3e} {:>10.3e} {:>7} {:>9} {:>9.1}",
            label,
            s.steps,
            s.rejected_steps,
            s.rhs_evaluations,
            s.model_evaluations,
            s.load_solves,
            s.load_iterations,
            event_total(&s.events),
            s.min_step_s,
            s.max_step_s,
            r.engaged,
            opt(r.metrics.engagement_time_s, 5),
            r.metrics.peak_outer_accel_rad_s2
        );
    }
    println!(
        "(rhs = right-hand-side evaluations by the integrator, model = full model evaluations, solves/iters = load solves and their Newton iterations)"
    );
    Ok(0)
}
