//! `optimize-bench surrogate`: on studies/extended.toml, the exhaustive search (ground truth,
//! through a dedicated cache under `target/bench-cache/` so reruns are quick) against the
//! surrogate strategy with seeds [`crate::SURROGATE_SEEDS`] for both acquisitions (ParEGO,
//! EHVI), each from an empty cache. Hypervolumes share one reference point, derived from the
//! exhaustive set.
//!
//! The steps: [`screened_once`] (screening verdicts, from the record or on every core),
//! [`evaluate_ground_truth`] (every unscreened candidate through the cache),
//! [`GroundTruth::summarise`] (front, reference point, hypervolume), [`print_ground_truth`],
//! [`surrogate_run`] per acquisition and seed, [`print_runs`] and [`print_verdict`].

use std::collections::{BTreeMap, HashMap};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use optimizer::cache::{Cache, CacheKey};
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::clutch::space;
use optimizer::evaluator::{Evaluator, Record, Source};
use optimizer::pareto::{ReferencePoint, hypervolume};
use optimizer::problem::{Outcome, Problem};
use optimizer::search::{Executor, Strategy, Termination};
use optimizer::study::Study;
use optimizer::surrogate::Acquisition;

use crate::SURROGATE_SEEDS;
use crate::shared::{jobs, problem, rule, source_tree};

/// Acceptance of `bench surrogate`: mean hypervolume ratio and simulation share.
const HV_TARGET: f64 = 0.99;
const SIM_SHARE_TARGET: f64 = 0.20;

/// The dedicated cache of the benches: `$OPTIMIZE_BENCH_CACHE_DIR`, else `target/bench-cache`
/// of the source tree.
fn bench_cache_dir() -> PathBuf {
    match std::env::var_os("OPTIMIZE_BENCH_CACHE_DIR") {
        Some(v) if !v.is_empty() => PathBuf::from(v),
        _ => source_tree().join("target/bench-cache"),
    }
}

/// What the exhaustive ground truth cost when it was first computed, and the screening
/// verdicts (static checks, no simulation) of its candidates. Kept beside the cache entries,
/// which keep the simulated outcomes; the file name hashes the problem's context and the
/// candidate list, so a changed model or space never reuses it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct GroundTruthRecord {
    study: String,
    candidates: usize,
    simulated: usize,
    screen_wall_s: f64,
    /// `None` when every outcome was already in the cache when the record was written.
    simulate_wall_s: Option<f64>,
    jobs: usize,
    /// Candidates rejected by screening, with their verdicts.
    screened: Vec<(usize, Outcome)>,
}

/// Where the record of a problem's ground truth over a candidate list lives.
fn ground_truth_record_path(
    cache_dir: &Path,
    problem: &ClutchProblem,
    candidates: &[Design],
) -> PathBuf {
    let specs: Vec<String> = candidates.iter().map(Design::explicit_spec).collect();
    let key = CacheKey::from_parts(&problem.context_key(), &specs.join(";"));
    cache_dir
        .join("ground-truth")
        .join(format!("{}.json", &key.as_str()[..32]))
}

/// The clutch problem with its screening verdicts computed once, up front.
///
/// Screening (the static checks: angle, wear, minimum long count, lift and ring stress from the
/// convex load sharing) costs about as much as a simulation here and the executor and the
/// evaluator both run it serially, for every candidate, on every search. The bench computes the
/// verdicts once, on every core, and shares them between the ground truth and the surrogate
/// runs. Everything else, `evaluate` above all, is the clutch problem's own: the simulation
/// counts are unchanged.
struct ScreenedOnce<'a> {
    inner: &'a ClutchProblem,
    verdicts: HashMap<Design, Option<Outcome>>,
}

impl Problem for ScreenedOnce<'_> {
    type Design = Design;
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn context_key(&self) -> String {
        self.inner.context_key()
    }
    fn objective_names(&self) -> Vec<String> {
        self.inner.objective_names()
    }
    fn features(&self, design: &Design) -> Vec<f64> {
        self.inner.features(design)
    }
    fn screen(&self, design: &Design) -> Option<Outcome> {
        match self.verdicts.get(design) {
            Some(v) => v.clone(),
            None => self.inner.screen(design),
        }
    }
    fn evaluate(&self, design: &Design) -> Outcome {
        self.inner.evaluate(design)
    }
}

/// Screens every candidate on `workers` threads; returns the rejected ones (index, verdict).
fn screen_all(
    problem: &ClutchProblem,
    candidates: &[Design],
    workers: usize,
) -> Vec<(usize, Outcome)> {
    let workers = workers.max(1);
    let mut out: Vec<(usize, Outcome)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                scope.spawn(move || {
                    candidates
                        .iter()
                        .enumerate()
                        .skip(w)
                        .step_by(workers)
                        .filter_map(|(i, d)| {
                            catch_unwind(AssertUnwindSafe(|| problem.screen(d)))
                                .unwrap_or_else(|_| {
                                    Some(Outcome::failed(
                                        optimizer::problem::FailureKind::Panicked,
                                        "screen panicked",
                                    ))
                                })
                                .map(|o| (i, o))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    out.sort_by_key(|(i, _)| *i);
    out
}

/// Indices (ascending) of the non-dominated points of a two-objective set: the one front
/// function of the workspace, [`optimizer::pareto::pareto_front`].
fn front_2d(points: &[[f64; 2]]) -> Vec<usize> {
    let points: Vec<Vec<f64>> = points.iter().map(|p| p.to_vec()).collect();
    optimizer::pareto::pareto_front(&points)
}

/// One surrogate run's result against the ground truth.
struct SurrogateRow {
    acquisition: Acquisition,
    seed: u64,
    simulated: usize,
    share: f64,
    hv_ratio: f64,
    hits: usize,
    found: String,
    to_target: Option<usize>,
    termination: String,
    wall_s: f64,
}

/// A short text of why a search stopped (the table's termination column).
fn termination_text(t: &Termination) -> String {
    match t {
        Termination::BudgetReached { budget } => format!("budget {budget}"),
        Termination::NoPromisingCandidate { .. } => "no promising".into(),
        Termination::Exhausted => "exhausted".into(),
        Termination::StrategyDone => "strategy done".into(),
        Termination::AllScreened => "all screened".into(),
        Termination::NoCandidates => "no candidates".into(),
        Termination::Interrupted { .. } => "interrupted".into(),
    }
}

/// The acquisition's name as the study spells it.
fn acquisition_name(a: Acquisition) -> &'static str {
    match a {
        Acquisition::Parego => "parego",
        Acquisition::Ehvi => "ehvi",
    }
}

/// Runs the surrogate bench on the study at `path`. Without `build_truth` it skips (and says
/// so) when the exhaustive ground truth is not cached yet.
pub(crate) fn bench(path: &Path, build_truth: bool) -> Result<u8> {
    let clutch_problem = problem(path)?;
    let study = clutch_problem.setup.study.clone();
    if clutch_problem.objective_names().len() != 2 {
        anyhow::bail!(
            "bench surrogate compares two-objective fronts; the study has {}",
            clutch_problem.objective_names().len()
        );
    }
    let candidates = space::candidates(&study);
    let cache_dir = bench_cache_dir();
    let record_path = ground_truth_record_path(&cache_dir, &clutch_problem, &candidates);
    let known: Option<GroundTruthRecord> = std::fs::read(&record_path)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .filter(|r: &GroundTruthRecord| r.candidates == candidates.len());
    println!(
        "bench surrogate: `{}` ({}), {} candidate designs; ground truth = every candidate screened and simulated, through the cache {}",
        study.name,
        path.display(),
        candidates.len(),
        cache_dir.display()
    );
    if known.is_none() && !build_truth {
        println!(
            "skipped: the exhaustive ground truth is not cached yet (it simulates every unscreened candidate: minutes on 2 cores); run `optimize bench surrogate` once to build it"
        );
        return Ok(0);
    }
    let started = Instant::now();
    let (memo, screened) = screened_once(&clutch_problem, &candidates, known.as_ref());
    let screen_wall = started.elapsed().as_secs_f64();
    let truth = evaluate_ground_truth(
        &memo,
        &candidates,
        &cache_dir,
        &record_path,
        known,
        screened,
        screen_wall,
    )?;
    let truth = GroundTruth::summarise(truth)?;
    print_ground_truth(&clutch_problem, &candidates, &truth);

    // Surrogate runs: no cache at all (so nothing of the ground truth is read back).
    let mut rows = Vec::new();
    for acquisition in [Acquisition::Parego, Acquisition::Ehvi] {
        for seed in SURROGATE_SEEDS {
            rows.push(surrogate_run(
                &memo,
                &candidates,
                &truth,
                acquisition,
                seed,
            )?);
        }
    }
    print_runs(&study, &truth, &rows);
    print_verdict(&study, &rows);
    Ok(0)
}

/// Ground truth step 1: the screening verdicts (from the record, else computed on every core),
/// wrapped around the problem so that no search screens again.
fn screened_once<'a>(
    clutch_problem: &'a ClutchProblem,
    candidates: &[Design],
    known: Option<&GroundTruthRecord>,
) -> (ScreenedOnce<'a>, Vec<(usize, Outcome)>) {
    let screened = match known {
        Some(r) => r.screened.clone(),
        None => {
            eprintln!(
                "bench surrogate: screening {} candidates on {} threads",
                candidates.len(),
                jobs()
            );
            screen_all(clutch_problem, candidates, jobs())
        }
    };
    let mut verdicts: HashMap<Design, Option<Outcome>> =
        candidates.iter().map(|d| (d.clone(), None)).collect();
    for (i, o) in &screened {
        verdicts.insert(candidates[*i].clone(), Some(o.clone()));
    }
    let memo = ScreenedOnce {
        inner: clutch_problem,
        verdicts,
    };
    (memo, screened)
}

/// The exhaustive search's records and what it cost, before [`GroundTruth::summarise`].
struct Evaluated {
    records: Vec<Record<Design>>,
    record: GroundTruthRecord,
    unscreened: usize,
    this_run_wall_s: f64,
}

/// Ground truth step 2: every unscreened candidate through the evaluator and the cache; the
/// record is (re)written unless everything came from the cache and a record existed.
fn evaluate_ground_truth(
    memo: &ScreenedOnce<'_>,
    candidates: &[Design],
    cache_dir: &Path,
    record_path: &Path,
    known: Option<GroundTruthRecord>,
    screened: Vec<(usize, Outcome)>,
    screen_wall: f64,
) -> Result<Evaluated> {
    let cache = Cache::open(cache_dir)
        .with_context(|| format!("opening the cache {}", cache_dir.display()))?;
    let ev = Evaluator::new(memo, Some(cache), jobs())
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .with_progress(optimizer::progress::auto_progress(known.is_some()));
    let started = Instant::now();
    let records = ev
        .evaluate_stage("ground truth", candidates)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let simulate_wall = started.elapsed().as_secs_f64();
    let counts = ev.counts();
    let unscreened = (counts.simulated + counts.from_cache) as usize;
    let record = match known.clone() {
        Some(r) if counts.simulated == 0 => r,
        _ => {
            let r = GroundTruthRecord {
                study: memo.inner.setup.study.name.clone(),
                candidates: candidates.len(),
                simulated: unscreened,
                screen_wall_s: known.as_ref().map_or(screen_wall, |k| k.screen_wall_s),
                simulate_wall_s: (counts.simulated > 0).then_some(simulate_wall),
                jobs: jobs(),
                screened,
            };
            if let Some(dir) = record_path.parent() {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
            }
            std::fs::write(record_path, serde_json::to_vec(&r)?)
                .with_context(|| format!("writing {}", record_path.display()))?;
            r
        }
    };
    Ok(Evaluated {
        records,
        record,
        unscreened,
        this_run_wall_s: screen_wall + simulate_wall,
    })
}

/// The exhaustive ground truth: its records, its front and the shared reference point.
struct GroundTruth {
    records: Vec<Record<Design>>,
    record: GroundTruthRecord,
    unscreened: usize,
    this_run_wall_s: f64,
    /// Indices of the feasible records with objectives.
    feasible: Vec<usize>,
    /// Simulated records that failed / came out infeasible.
    failed: usize,
    infeasible: usize,
    /// Indices of the front's records.
    front_idx: Vec<usize>,
    /// Distinct points of the front (ascending first objective), each with its records.
    distinct: Vec<([f64; 2], Vec<usize>)>,
    reference: ReferencePoint,
    hv: f64,
}

impl GroundTruth {
    /// Ground truth step 3: the front, the reference point (from every feasible point, so it
    /// is the same for every surrogate run) and the front's hypervolume.
    fn summarise(e: Evaluated) -> Result<Self> {
        let records = e.records;
        let feasible: Vec<usize> = (0..records.len())
            .filter(|&i| {
                records[i].outcome.is_feasible() && records[i].outcome.objectives.is_some()
            })
            .collect();
        let points: Vec<[f64; 2]> = feasible
            .iter()
            .filter_map(|&i| records[i].outcome.objectives.as_ref().map(|o| [o[0], o[1]]))
            .collect();
        if points.is_empty() {
            anyhow::bail!("the exhaustive search found no feasible design: nothing to compare");
        }
        let truth_front: Vec<Vec<f64>> = front_2d(&points)
            .into_iter()
            .map(|k| points[k].to_vec())
            .collect();
        let all_points: Vec<Vec<f64>> = points.iter().map(|p| p.to_vec()).collect();
        let reference = ReferencePoint::from_points(&all_points, ReferencePoint::DEFAULT_MARGIN)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let hv = hypervolume(&truth_front, &reference).map_err(|e| anyhow::anyhow!("{e}"))?;
        let failed = records
            .iter()
            .filter(|r| r.outcome.is_failed() && r.source != Source::Screened)
            .count();
        let infeasible = records
            .iter()
            .filter(|r| {
                r.source != Source::Screened && !r.outcome.is_failed() && !r.outcome.is_feasible()
            })
            .count();
        // Distinct points of the true front (many designs share one: the engine's results
        // depend on the types present, not on their slots), each with its designs.
        let front_idx: Vec<usize> = front_2d(&points).into_iter().map(|k| feasible[k]).collect();
        let mut distinct: Vec<([f64; 2], Vec<usize>)> = Vec::new();
        for &i in &front_idx {
            let o = records[i]
                .outcome
                .objectives
                .as_ref()
                .map(|o| [o[0], o[1]])
                .unwrap_or_default();
            match distinct.iter_mut().find(|(p, _)| *p == o) {
                Some((_, v)) => v.push(i),
                None => distinct.push((o, vec![i])),
            }
        }
        distinct.sort_by(|a, b| a.0[0].total_cmp(&b.0[0]));
        Ok(Self {
            records,
            record: e.record,
            unscreened: e.unscreened,
            this_run_wall_s: e.this_run_wall_s,
            feasible,
            failed,
            infeasible,
            front_idx,
            distinct,
            reference,
            hv,
        })
    }

    /// The distinct points of the true front.
    fn points(&self) -> Vec<[f64; 2]> {
        self.distinct.iter().map(|(p, _)| *p).collect()
    }
}

/// Prints the ground truth's table, its reference point and its distinct front points.
fn print_ground_truth(clutch_problem: &ClutchProblem, candidates: &[Design], t: &GroundTruth) {
    let record = &t.record;
    let records = &t.records;
    let mut by: BTreeMap<String, usize> = BTreeMap::new();
    for (_, o) in &record.screened {
        let name = o
            .binding_constraint()
            .map(|c| c.name.clone())
            .unwrap_or_else(|| "failed".into());
        *by.entry(name).or_default() += 1;
    }
    let screened_by = by
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect::<Vec<_>>()
        .join(", ");
    println!("{:<40} {:>20}", "exhaustive ground truth", "value");
    println!("{}", rule(61));
    for (k, v) in [
        ("candidates", candidates.len().to_string()),
        ("screened by constraints", record.screened.len().to_string()),
        ("  binding constraint of the screened", screened_by),
        ("simulated (unscreened)", t.unscreened.to_string()),
        ("feasible", t.feasible.len().to_string()),
        ("infeasible after simulation", t.infeasible.to_string()),
        ("failed simulations", t.failed.to_string()),
        (
            "Pareto front designs (distinct points)",
            format!("{} ({})", t.front_idx.len(), t.distinct.len()),
        ),
        (
            "cold: screening wall s",
            format!("{:.1} ({} threads)", record.screen_wall_s, record.jobs),
        ),
        (
            "cold: simulation wall s",
            match record.simulate_wall_s {
                Some(t) => format!("{t:.1} ({} jobs)", record.jobs),
                None => "n/a (was cached)".to_string(),
            },
        ),
        ("this run wall s", format!("{:.1}", t.this_run_wall_s)),
        ("hypervolume", format!("{:.6e}", t.hv)),
    ] {
        println!("{k:<40} {v:>20}");
    }
    println!(
        "reference point (derived from the exhaustive feasible set, passed to every surrogate run): [{}]",
        t.reference
            .values()
            .iter()
            .map(|v| format!("{v:.6e}"))
            .collect::<Vec<_>>()
            .join(", ")
    );

    println!();
    println!("true Pareto front, distinct points (peak outer-ring acceleration, engagement time):");
    println!(
        "{:>3} {:>12} {:>11} {:>8}  fewest long sprags, e.g.",
        "pt", "peak r/s²", "t_e s", "designs"
    );
    println!("{}", rule(70));
    for (k, (p, designs)) in t.distinct.iter().enumerate() {
        let example = designs
            .iter()
            .min_by_key(|&&i| (records[i].design.long_count(), i))
            .map(|&i| clutch_problem.short_spec(&records[i].design))
            .unwrap_or_default();
        println!(
            "{:>3} {:>12.2} {:>11.6} {:>8}  {}",
            k + 1,
            p[0],
            p[1],
            designs.len(),
            example
        );
    }
}

/// One surrogate search (no cache, the ground truth's reference point) scored against the
/// ground truth.
fn surrogate_run(
    memo: &ScreenedOnce<'_>,
    candidates: &[Design],
    truth: &GroundTruth,
    acquisition: Acquisition,
    seed: u64,
) -> Result<SurrogateRow> {
    let Strategy::Surrogate(mut settings) = optimizer::clutch::plan::strategy(
        &memo.inner.setup.study,
        Some(optimizer::study::StrategyKind::Surrogate),
        Some(seed),
    ) else {
        anyhow::bail!("expected a surrogate strategy");
    };
    settings.acquisition = acquisition;
    let reference = &truth.reference;
    let ev = Evaluator::new(memo, None, jobs()).map_err(|e| anyhow::anyhow!("{e}"))?;
    let started = Instant::now();
    let out = Executor::new(&ev, &Strategy::Surrogate(settings))
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .with_reference(reference.clone())
        .run(candidates)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let wall_s = started.elapsed().as_secs_f64();
    let pts: Vec<Vec<f64>> = out
        .front_records()
        .filter_map(|r| r.record.outcome.objectives.clone())
        .collect();
    let hv_s = hypervolume(&pts, reference).map_err(|e| anyhow::anyhow!("{e}"))?;
    let found: String = truth
        .points()
        .iter()
        .map(|t| {
            if pts.iter().any(|p| p[0] == t[0] && p[1] == t[1]) {
                '#'
            } else {
                '.'
            }
        })
        .collect();
    let hits = found.chars().filter(|c| *c == '#').count();
    let row = SurrogateRow {
        acquisition,
        seed,
        simulated: out.counts.simulated,
        share: out.counts.simulated as f64 / truth.unscreened.max(1) as f64,
        hv_ratio: hv_s / truth.hv,
        hits,
        found,
        to_target: simulations_to_target(&out, reference, HV_TARGET * truth.hv),
        termination: termination_text(&out.termination),
        wall_s,
    };
    eprintln!(
        "bench surrogate: {} seed {seed}: {} simulated, HV ratio {:.4} %, {:.1} s",
        acquisition_name(acquisition),
        row.simulated,
        100.0 * row.hv_ratio,
        wall_s
    );
    Ok(row)
}

/// Simulations after which the designs a search found so far first reach `target_hv` (in
/// evaluation order: iteration by iteration); `None` if they never do.
fn simulations_to_target(
    out: &optimizer::search::SearchOutcome<Design>,
    reference: &ReferencePoint,
    target_hv: f64,
) -> Option<usize> {
    let mut evaluated: Vec<(usize, usize)> = out
        .records
        .iter()
        .enumerate()
        .filter_map(|(k, r)| r.iteration.map(|it| (it, k)))
        .collect();
    evaluated.sort_unstable();
    let mut so_far: Vec<[f64; 2]> = Vec::new();
    let mut count = 0usize;
    let mut it_k = 0usize;
    while it_k < evaluated.len() {
        let it = evaluated[it_k].0;
        while it_k < evaluated.len() && evaluated[it_k].0 == it {
            let o = &out.records[evaluated[it_k].1].record.outcome;
            if o.is_feasible()
                && let Some(v) = &o.objectives
            {
                so_far.push([v[0], v[1]]);
            }
            count += 1;
            it_k += 1;
        }
        let f: Vec<Vec<f64>> = front_2d(&so_far)
            .into_iter()
            .map(|k| so_far[k].to_vec())
            .collect();
        if hypervolume(&f, reference).unwrap_or(0.0) >= target_hv {
            return Some(count);
        }
    }
    None
}

/// Prints the table of the surrogate runs, one row per acquisition and seed.
fn print_runs(study: &Study, truth: &GroundTruth, rows: &[SurrogateRow]) {
    let n_points = truth.distinct.len();
    let unscreened = truth.unscreened;
    println!();
    println!(
        "surrogate strategy (study: budget {}, initial {}, batch {}, GP defaults), seeds {}..={}, no cache",
        study.search.budget,
        study.search.initial,
        study.search.batch,
        SURROGATE_SEEDS.start(),
        SURROGATE_SEEDS.end()
    );
    println!(
        "share = simulated / {unscreened} exhaustive simulations; to 99 % = simulations after which the designs found reach 99 % of the hypervolume; points = true front points found"
    );
    println!(
        "{:<7} {:>4} {:>9} {:>7} {:>9} {:>8} {:>6}  {:<w$}  {:<13} {:>7}",
        "acq",
        "seed",
        "simulated",
        "share",
        "HV ratio",
        "to 99 %",
        "points",
        "found",
        "termination",
        "wall s",
        w = n_points.max(5)
    );
    let width = 81 + n_points.max(5);
    println!("{}", rule(width));
    for r in rows {
        println!(
            "{:<7} {:>4} {:>9} {:>6.2}% {:>8.3}% {:>8} {:>6}  {:<w$}  {:<13} {:>7.1}",
            acquisition_name(r.acquisition),
            r.seed,
            r.simulated,
            100.0 * r.share,
            100.0 * r.hv_ratio,
            r.to_target
                .map(|n| n.to_string())
                .unwrap_or_else(|| "never".into()),
            format!("{}/{}", r.hits, n_points),
            r.found,
            r.termination,
            r.wall_s,
            w = n_points.max(5)
        );
    }
    println!("{}", rule(width));
    for a in [Acquisition::Parego, Acquisition::Ehvi] {
        let sel: Vec<&SurrogateRow> = rows.iter().filter(|r| r.acquisition == a).collect();
        if sel.is_empty() {
            continue;
        }
        let m = Means::of(&sel);
        let reached: Vec<f64> = sel
            .iter()
            .filter_map(|r| r.to_target.map(|n| n as f64))
            .collect();
        let worst = sel.iter().map(|r| r.hv_ratio).fold(f64::INFINITY, f64::min);
        println!(
            "{:<7} {:>4} {:>9.1} {:>6.2}% {:>8.3}% {:>8} {:>6.1}  {:<w$}  {:<13} {:>7.1}",
            acquisition_name(a),
            "mean",
            m.simulated,
            100.0 * m.share,
            100.0 * m.hv_ratio,
            if reached.len() == sel.len() {
                format!("{:.0}", reached.iter().sum::<f64>() / reached.len() as f64)
            } else {
                format!("{}/{} hit", reached.len(), sel.len())
            },
            m.hits,
            "",
            format!("min HV {:.2}%", 100.0 * worst),
            m.wall_s,
            w = n_points.max(5)
        );
    }
}

/// Means over the seeds of one acquisition.
struct Means {
    simulated: f64,
    share: f64,
    hv_ratio: f64,
    hits: f64,
    wall_s: f64,
}

impl Means {
    fn of(sel: &[&SurrogateRow]) -> Self {
        let mean = |f: &dyn Fn(&SurrogateRow) -> f64| {
            sel.iter().map(|r| f(r)).sum::<f64>() / sel.len() as f64
        };
        Self {
            simulated: mean(&|r| r.simulated as f64),
            share: mean(&|r| r.share),
            hv_ratio: mean(&|r| r.hv_ratio),
            hits: mean(&|r| r.hits as f64),
            wall_s: mean(&|r| r.wall_s),
        }
    }
}

/// Prints the acceptance verdict of each acquisition and which one did better here.
fn print_verdict(study: &Study, rows: &[SurrogateRow]) {
    let mut means = Vec::new();
    for a in [Acquisition::Parego, Acquisition::Ehvi] {
        let sel: Vec<&SurrogateRow> = rows.iter().filter(|r| r.acquisition == a).collect();
        if sel.is_empty() {
            continue;
        }
        let m = Means::of(&sel);
        means.push((a, m.hv_ratio, m.share));
    }
    for &(a, hvr, share) in &means {
        println!(
            "target (mean HV ≥ {:.0} % with ≤ {:.0} % of the simulations), {}: {} (mean HV {:.3} % with {:.2} % of the simulations)",
            100.0 * HV_TARGET,
            100.0 * SIM_SHARE_TARGET,
            acquisition_name(a),
            if hvr >= HV_TARGET && share <= SIM_SHARE_TARGET {
                "met"
            } else {
                "MISSED"
            },
            100.0 * hvr,
            100.0 * share
        );
    }
    if let [p, e] = means[..] {
        let winner = if (p.1 - e.1).abs() > 1e-4 {
            if p.1 > e.1 { p } else { e }
        } else if p.2 <= e.2 {
            p
        } else {
            e
        };
        println!(
            "better acquisition here: {} (higher mean HV ratio; within 0.01 % the one with fewer simulations); the study declares `{}`",
            acquisition_name(winner.0),
            optimizer::study::acquisition_tag(study.search.acquisition)
        );
    }
}
