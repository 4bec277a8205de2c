//! `optimize-bench sweep`: the engine robustness sweep. A seeded Latin-hypercube sample of
//! (design, engine parameters, scenario) over declared ranges ([`SWEEP_DIMS`]), every run inside
//! `catch_unwind`, counted as engaged, failed by [`FailureKind`] (the run's typed status, with
//! one example reason), invalid inputs by the keys of the problems the engine lists, and panics
//! (must be 0); then invalid-input probes that must come back as errors.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use model::engine::{
    self, ChainCompliance, ClutchModel, EngineError, EngineParams, FailureKind, RunStatus, Scenario,
};
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::clutch::space;
use optimizer::sampling::latin_hypercube;

use crate::shared::{Stats, clip, event_total, jobs, problem, rule};
use crate::{SWEEP_SAMPLES, SWEEP_SEED};

/// Log-uniform factor in `[lo, hi]` at `u ∈ [0, 1)`.
fn log_factor(u: f64, lo: f64, hi: f64) -> f64 {
    lo * (hi / lo).powf(u)
}

/// Dimensions of the sweep (name, range as printed).
const SWEEP_DIMS: [(&str, &str); 12] = [
    ("design", "uniform over the study's candidates"),
    ("inner_inertia_kg_m2", "× [0.5, 2] log-uniform"),
    ("outer_inertia_kg_m2", "× [0.5, 2] log-uniform"),
    ("motor_torque_n_m", "× [0.5, 2] log-uniform"),
    ("load_torque_n_m", "× [0.5, 2] log-uniform"),
    ("baseline_critical_speed_rad_s", "× [0.8, 1.25] log-uniform"),
    ("contact_viscous_time_s", "[1e-5, 3e-3] log-uniform"),
    ("static_friction", "× [0.5, 2] log-uniform"),
    ("kinetic_friction", "[0.5, 1] × static"),
    ("outer_speed_rad_s", "× [0.5, 2] log-uniform"),
    ("release_ratio", "[0.80, 0.95]"),
    ("initial_inner_speed_rad_s", "[0.5, 0.95] × release speed"),
];

/// One sweep sample: what the engine did.
enum SweepResult {
    Run {
        engaged: bool,
        status: RunStatus,
        reason: Option<String>,
        steps: u64,
        events: u64,
        ms: f64,
    },
    Invalid(Vec<String>),
    Panic(String),
}

/// One sample of the sweep: the design and the engine inputs it runs with.
type Sample = (Design, EngineParams, Scenario);

/// Runs the sweep on the study at `path`; exit code 2 if anything panicked.
pub(crate) fn bench(path: &Path) -> Result<u8> {
    let problem = problem(path)?;
    let study = problem.setup.study.clone();
    let candidates = space::candidates(&study);
    let samples = samples(&problem, &candidates);
    println!(
        "bench sweep: engine robustness on `{}` ({}): {} Latin-hypercube samples (seed {SWEEP_SEED}) of (design, engine parameters, scenario), every run inside catch_unwind",
        study.name,
        path.display(),
        samples.len()
    );
    println!("{:<28} range", "dimension");
    println!("{}", rule(90));
    for (name, range) in SWEEP_DIMS {
        println!("{name:<28} {range}");
    }
    println!(
        "(× = times the study's calibrated value; {} candidate designs)",
        candidates.len()
    );
    let workers = jobs().min(samples.len()).max(1);
    let started = Instant::now();
    let results = run_samples(&problem, &samples, workers);
    let wall = started.elapsed().as_secs_f64();
    let tally = Tally::of(&results);
    tally.print(results.len());
    println!("sweep wall time {wall:.1} s on {workers} threads");
    let probe_panics = invalid_input_probes(&problem, &candidates)?;
    Ok(if tally.panics.is_empty() && probe_panics == 0 {
        0
    } else {
        2
    })
}

/// The Latin-hypercube samples, mapped onto the ranges of [`SWEEP_DIMS`].
fn samples(problem: &ClutchProblem, candidates: &[Design]) -> Vec<Sample> {
    let base: EngineParams = problem.engine;
    let base_scenario: Scenario = problem.scenario;
    let points = latin_hypercube(SWEEP_SAMPLES, SWEEP_DIMS.len(), SWEEP_SEED);
    points
        .iter()
        .map(|u| {
            let design = candidates
                [((u[0] * candidates.len() as f64) as usize).min(candidates.len() - 1)]
            .clone();
            let mut e = base;
            e.inner_inertia_kg_m2 *= log_factor(u[1], 0.5, 2.0);
            e.outer_inertia_kg_m2 *= log_factor(u[2], 0.5, 2.0);
            e.motor_torque_n_m *= log_factor(u[3], 0.5, 2.0);
            e.load_torque_n_m *= log_factor(u[4], 0.5, 2.0);
            e.baseline_critical_speed_rad_s *= log_factor(u[5], 0.8, 1.25);
            e.contact_viscous_time_s = log_factor(u[6], 1e-5, 3e-3);
            e.static_friction *= log_factor(u[7], 0.5, 2.0);
            e.kinetic_friction = e.static_friction * (0.5 + 0.5 * u[8]);
            let mut s = base_scenario;
            s.outer_speed_rad_s *= log_factor(u[9], 0.5, 2.0);
            s.release_ratio = 0.80 + 0.15 * u[10];
            s.initial_inner_speed_rad_s =
                (0.5 + 0.45 * u[11]) * s.release_ratio * s.outer_speed_rad_s;
            (design, e, s)
        })
        .collect()
}

/// Runs every sample on `workers` threads, each with its own compliance chain; the results
/// by sample index.
fn run_samples(
    problem: &ClutchProblem,
    samples: &[Sample],
    workers: usize,
) -> Vec<(usize, SweepResult)> {
    let mut results: Vec<(usize, SweepResult)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                scope.spawn(move || {
                    let compliance = ChainCompliance::new(problem.setup.clutch());
                    let clutch = ClutchModel::from_installed(problem.setup.clutch(), &compliance);
                    samples
                        .iter()
                        .enumerate()
                        .skip(w)
                        .step_by(workers)
                        .map(|(i, sample)| (i, run_sample(problem, &clutch, sample)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    results.sort_by_key(|(i, _)| *i);
    results
}

/// One sample's run inside `catch_unwind`.
fn run_sample(problem: &ClutchProblem, clutch: &ClutchModel<'_>, sample: &Sample) -> SweepResult {
    let (design, e, s) = sample;
    let t = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(|| {
        let layout = problem
            .layout(design)
            .map_err(|m| EngineError::Invalid(vec![format!("layout: {m}")]))?;
        engine::simulate(clutch, &layout, e, s, &problem.solver, false)
    }));
    let ms = t.elapsed().as_secs_f64() * 1e3;
    match r {
        Ok(Ok(run)) => SweepResult::Run {
            engaged: run.engaged,
            status: run.status,
            reason: run.reason,
            steps: run.solver.steps,
            events: event_total(&run.solver.events),
            ms,
        },
        Ok(Err(EngineError::Invalid(problems))) => SweepResult::Invalid(problems),
        Err(p) => SweepResult::Panic(
            p.downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "non-text panic".into()),
        ),
    }
}

/// The keys of an invalid input's problems (each listed as `key: message`), so that inputs
/// rejected for the same parameters group together whatever their values.
fn problem_keys(problems: &[String]) -> String {
    let keys: Vec<&str> = problems
        .iter()
        .map(|p| p.split_once(": ").map_or(p.as_str(), |(k, _)| k))
        .collect();
    if keys.is_empty() {
        "no problem listed".to_string()
    } else {
        keys.join(", ")
    }
}

/// The sweep's counts by outcome.
#[derive(Default)]
struct Tally {
    engaged: usize,
    /// Runs that did not engage, by failure kind, with the first reason seen as an example.
    failed: BTreeMap<Option<FailureKind>, (usize, String)>,
    /// Invalid inputs by the keys of their problems.
    invalid: BTreeMap<String, usize>,
    panics: BTreeMap<String, usize>,
    steps: Vec<f64>,
    events: Vec<f64>,
    ms: Vec<f64>,
}

impl Tally {
    fn of(results: &[(usize, SweepResult)]) -> Self {
        let mut t = Tally::default();
        for (_, r) in results {
            match r {
                SweepResult::Run {
                    engaged,
                    status,
                    reason,
                    steps,
                    events,
                    ms,
                } => {
                    if *engaged {
                        t.engaged += 1;
                    } else {
                        let entry = t.failed.entry(status.failure()).or_insert_with(|| {
                            (
                                0,
                                reason.clone().unwrap_or_else(|| "no reason given".into()),
                            )
                        });
                        entry.0 += 1;
                    }
                    t.steps.push(*steps as f64);
                    t.events.push(*events as f64);
                    t.ms.push(*ms);
                }
                SweepResult::Invalid(p) => *t.invalid.entry(problem_keys(p)).or_default() += 1,
                SweepResult::Panic(m) => *t.panics.entry(m.clone()).or_default() += 1,
            }
        }
        t
    }

    /// Prints the outcome counts and the per-run statistics of `runs` runs.
    fn print(&self, runs: usize) {
        let completed = self.steps.len();
        println!();
        println!("{:<100} {:>7}", "outcome", "count");
        println!("{}", rule(108));
        println!("{:<100} {:>7}", "runs", runs);
        println!("{:<100} {:>7}", "  completed (Ok(RunResult))", completed);
        println!(
            "{:<100} {:>7}",
            "    engaged (lock-up confirmed)", self.engaged
        );
        println!(
            "{:<100} {:>7}",
            "    failed (data, by failure kind, e.g. the first reason)",
            completed - self.engaged
        );
        for (kind, (n, example)) in &self.failed {
            let kind = kind.map_or("no failure kind", FailureKind::name);
            let line = format!("{kind:<22} e.g. {example}");
            println!("      {:<94} {:>7}", clip(&line, 94), n);
        }
        println!(
            "{:<100} {:>7}",
            "  engine errors (invalid input, by the keys of the problems)",
            self.invalid.values().sum::<usize>()
        );
        for (k, n) in &self.invalid {
            println!("      {:<94} {:>7}", clip(k, 94), n);
        }
        println!(
            "{:<100} {:>7}",
            "  panics (must be 0)",
            self.panics.values().sum::<usize>()
        );
        for (k, n) in &self.panics {
            println!("      {:<94} {:>7}", clip(k, 94), n);
        }
        println!();
        let (s, e, t) = (
            Stats::of(&self.steps),
            Stats::of(&self.events),
            Stats::of(&self.ms),
        );
        println!(
            "{:<22} {:>10} {:>10} {:>10} {:>10}",
            "per completed run", "mean", "median", "min", "max"
        );
        println!("{}", rule(66));
        println!(
            "{:<22} {:>10.1} {:>10.0} {:>10.0} {:>10.0}",
            "accepted steps", s.mean, s.median, s.min, s.max
        );
        println!(
            "{:<22} {:>10.1} {:>10.0} {:>10.0} {:>10.0}",
            "events", e.mean, e.median, e.min, e.max
        );
        println!(
            "{:<22} {:>10.2} {:>10.2} {:>10.2} {:>10.2}",
            "wall ms", t.mean, t.median, t.min, t.max
        );
    }
}

/// Invalid inputs must come back as engine errors listing the problem, never as a panic:
/// prints one row per probe and returns the number of probes that panicked.
fn invalid_input_probes(problem: &ClutchProblem, candidates: &[Design]) -> Result<usize> {
    let base: EngineParams = problem.engine;
    let base_scenario: Scenario = problem.scenario;
    let inst = problem.setup.clutch();
    let compliance = ChainCompliance::new(inst);
    let clutch = ClutchModel::from_installed(inst, &compliance);
    let six_e = problem.parse_design("6E").or_else(|_| {
        candidates
            .get(1)
            .cloned()
            .ok_or_else(|| anyhow::anyhow!("no long design"))
    })?;
    let layout = problem.layout(&six_e).map_err(|e| anyhow::anyhow!(e))?;
    let probes: [(&str, EngineParams, Scenario); 6] = [
        (
            "negative contact damping",
            EngineParams {
                contact_damping_s_per_m: -1.5,
                ..base
            },
            base_scenario,
        ),
        (
            "negative outer inertia",
            EngineParams {
                outer_inertia_kg_m2: -base.outer_inertia_kg_m2,
                ..base
            },
            base_scenario,
        ),
        (
            "kinetic friction above static",
            EngineParams {
                kinetic_friction: 2.0 * base.static_friction,
                ..base
            },
            base_scenario,
        ),
        (
            "NaN load torque",
            EngineParams {
                load_torque_n_m: f64::NAN,
                ..base
            },
            base_scenario,
        ),
        (
            "release ratio 1",
            base,
            Scenario {
                release_ratio: 1.0,
                ..base_scenario
            },
        ),
        (
            "inner ring already above the release speed",
            base,
            Scenario {
                initial_inner_speed_rad_s: base_scenario.outer_speed_rad_s,
                ..base_scenario
            },
        ),
    ];
    println!();
    println!(
        "{:<44} {:<7} first problem reported",
        "invalid-input probe (design 6E)", "result"
    );
    println!("{}", rule(108));
    let mut probe_panics = 0;
    for (name, e, sc) in &probes {
        let r = catch_unwind(AssertUnwindSafe(|| {
            engine::simulate(&clutch, &layout, e, sc, &problem.solver, false)
        }));
        let (result, detail) = match r {
            Ok(Err(EngineError::Invalid(p))) => ("error", p.first().cloned().unwrap_or_default()),
            Ok(Ok(run)) => (
                "ran",
                format!(
                    "engaged {}, {}",
                    run.engaged,
                    run.reason.unwrap_or_default()
                ),
            ),
            Err(_) => {
                probe_panics += 1;
                ("PANIC", String::new())
            }
        };
        println!("{name:<44} {result:<7} {}", clip(&detail, 90));
    }
    Ok(probe_panics)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_inputs_group_by_their_keys() {
        let a = problem_keys(&[
            "params.contact_damping_s_per_m: must be in [0, 1], got 1.5".to_string(),
            "scenario.release_ratio: must be below 1, got 1".to_string(),
        ]);
        let b = problem_keys(&[
            "params.contact_damping_s_per_m: must be in [0, 1], got 2".to_string(),
            "scenario.release_ratio: must be below 1, got 3".to_string(),
        ]);
        assert_eq!(a, b);
        assert_eq!(a, "params.contact_damping_s_per_m, scenario.release_ratio");
        assert_eq!(problem_keys(&[]), "no problem listed");
    }

    #[test]
    fn samples_stay_in_their_declared_ranges() {
        for u in [0.0, 0.5, 0.999] {
            let f = log_factor(u, 0.5, 2.0);
            assert!((0.5..=2.0).contains(&f), "{f}");
        }
        assert!((log_factor(0.5, 0.5, 2.0) - 1.0).abs() < 1e-12);
    }
}
