//! The analyses' work as independent, serialisable tasks, so that a cluster can run them: an
//! [`AnalysisTask`] (one whole search under a set of overrides, or one manufacturing-scatter
//! build) is a pure function of the study file (with the calibration sidecar it loads), the
//! job's strategy and seed overrides, the nominal recommendation and the task's draw. A
//! [`TaskRunner`] runs a wave of them anywhere (the Python package's Dask runner) and returns
//! their [`TaskResult`]s in task order; [`run_task`] is what a worker calls: it rebuilds the
//! searcher the main job builds (rule, strategy, candidates, reference point) from the
//! [`TaskContext`] and runs one task through the evaluation cache named there.
//!
//! Tasks and results cross process boundaries as JSON ([`run_task_json`]); numbers round-trip
//! bit for bit (`serde_json`'s `float_roundtrip`). The cache directory must be one path every
//! worker sees (a shared file system): each entry is its own file written by rename, so
//! workers on several machines share it safely, and what a killed worker completed stays there.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use optimizer::cache::Cache;
use optimizer::clutch::design::Design;
use optimizer::clutch::space;
use optimizer::pareto::ReferencePoint;
use optimizer::problem::Outcome;
use optimizer::study::StrategyKind;
use serde::{Deserialize, Serialize};

use super::{Answer, Searcher};
use crate::{Error, Result};

/// One task of an analysis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AnalysisTask {
    /// The whole search with these study keys set (dotted, file units), and the rule's pick
    /// ([`Searcher::answer_with`]): a robustness draw, a sensitivity end or a bisection step.
    Answer {
        /// (dotted study key, value) pairs.
        overrides: Vec<(String, f64)>,
    },
    /// One manufacturing-scatter build of `design` with these wedge differences of its long
    /// sprags (m, in ascending slot order), evaluated in full.
    ScatterBuild {
        /// The design built.
        design: Design,
        /// Δ of each long sprag (m).
        deltas: Vec<f64>,
    },
}

/// What a task produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TaskOutput {
    /// An [`AnalysisTask::Answer`]'s answer.
    Answer {
        /// The rule's answer.
        answer: Answer,
        /// Objectives of the nominal recommendation under these inputs (if it was simulated).
        nominal_objectives: Option<Vec<f64>>,
    },
    /// An [`AnalysisTask::ScatterBuild`]'s outcome, or why the build cannot be made.
    Build {
        /// The build's outcome; `Err`: the Δ describes no sprag (the reason).
        build: std::result::Result<Outcome, String>,
    },
}

/// A task's output with what it ran, so that the job's counts add up wherever tasks ran.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskResult {
    /// The output.
    pub output: TaskOutput,
    /// Searches run (1 for a valid answer, 0 for inputs that describe no clutch and for a
    /// scatter build, which the summary counts apart).
    pub searches: usize,
    /// Designs the searches simulated.
    pub simulated: usize,
    /// Designs the searches read from the cache.
    pub from_cache: usize,
    /// Simulations of the searches that failed (0 in a result written before the field).
    #[serde(default)]
    pub failed: usize,
    /// Evaluator warnings (corrupt cache entries, failed writes, failed simulations).
    pub warnings: Vec<String>,
}

/// What a worker needs besides the task to rebuild the main job's searcher.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskContext {
    /// The study file (absolute: workers need not share the job's working directory).
    pub study: PathBuf,
    /// The job's `--strategy` override.
    pub strategy: Option<StrategyKind>,
    /// The job's `--seed` override.
    pub seed: Option<u64>,
    /// The nominal recommendation (whose objectives each answer reports).
    pub nominal: Option<Design>,
    /// The evaluation cache (absolute, seen by every worker); `None`: no cache.
    pub cache_dir: Option<PathBuf>,
    /// Threads per task on a worker (`0`: one per core of the worker).
    pub jobs: usize,
}

/// A task with its context: what crosses to a worker as JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskRequest {
    /// The context.
    pub context: TaskContext,
    /// The task.
    pub task: AnalysisTask,
}

/// Runs a wave of independent tasks somewhere and returns one result per task, in task order
/// (whatever order they finished in). An error stops the job ([`Error::Interrupted`] when it
/// was interrupted).
pub trait TaskRunner: Send + Sync + std::fmt::Debug {
    /// The results of `tasks` under `context`, in order.
    fn run(&self, context: &TaskContext, tasks: &[AnalysisTask]) -> Result<Vec<TaskResult>>;
}

/// A remote runner with the context its workers rebuild the searcher from.
#[derive(Clone, Debug)]
pub struct Remote {
    /// The runner.
    pub runner: Arc<dyn TaskRunner>,
    /// The context of every task.
    pub context: TaskContext,
}

/// One task as the main job would run it (see the module docs): loads the study, rebuilds the
/// searcher (rule, strategy, candidates, reference point, nominal design) and runs the task on
/// a pool of `context.jobs` threads through the cache of `context.cache_dir`. Pure: the same
/// request gives the same result (the counts say how much of it came from the cache).
pub fn run_task(request: &TaskRequest, interrupt: Option<Arc<AtomicBool>>) -> Result<TaskResult> {
    let context = &request.context;
    let problem = crate::shared::problem(&context.study)?;
    let study = &problem.setup.study;
    let rule = crate::selection::rule(&problem)?;
    let strategy = crate::selection::strategy(&problem, context.strategy, context.seed)?;
    let candidates = space::candidates(study);
    let cache = match &context.cache_dir {
        Some(dir) => Some(Cache::open(dir).map_err(|cause| Error::Cache {
            path: dir.clone(),
            cause,
        })?),
        None => None,
    };
    let pool =
        optimizer::evaluator::build_pool(context.jobs).map_err(|e| Error::Search(e.to_string()))?;
    let searcher = Searcher {
        problem: &problem,
        rule: &rule,
        eps: crate::selection::rule_tolerance(&rule),
        strategy: &strategy,
        candidates: &candidates,
        cache,
        pool,
        flag: interrupt.unwrap_or_default(),
        reference: study
            .search
            .hypervolume_reference
            .as_ref()
            .and_then(|r| ReferencePoint::new(r.clone()).ok()),
        nominal: context.nominal.clone(),
        counts: Default::default(),
        warnings: Default::default(),
        remote: None,
    };
    searcher.run_task(&request.task)
}

/// [`run_task`] on a [`TaskRequest`] as JSON, answering the [`TaskResult`] as JSON.
pub fn run_task_json(request: &str, interrupt: Option<Arc<AtomicBool>>) -> Result<String> {
    let request: TaskRequest = serde_json::from_str(request)
        .map_err(|e| Error::failed("analysis task (JSON of a TaskRequest)", e))?;
    let result = run_task(&request, interrupt)?;
    serde_json::to_string(&result).map_err(|e| Error::failed("analysis task result as JSON", e))
}

/// A task result from its JSON (what [`run_task_json`] answers).
pub fn result_from_json(text: &str) -> Result<TaskResult> {
    serde_json::from_str(text).map_err(|e| Error::failed("analysis task result (JSON)", e))
}

/// The JSON a worker receives for `task` under `context` (what [`run_task_json`] reads).
pub fn request_json(context: &TaskContext, task: &AnalysisTask) -> Result<String> {
    serde_json::to_string(&TaskRequest {
        context: context.clone(),
        task: task.clone(),
    })
    .map_err(|e| Error::failed("analysis task as JSON", e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// The bundled study cut to type E with one long sprag per sector in slot 1 or 2 and no
    /// mixed designs (a search of a few candidates), written with its calibration into `dir`.
    fn tiny_study(dir: &Path) -> PathBuf {
        let studies = Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies");
        let text = std::fs::read_to_string(studies.join("slow_connect.toml")).unwrap();
        let mut out = Vec::new();
        let mut skip = false;
        for line in text.lines() {
            if line.starts_with("[[space.mixed]]") {
                skip = true;
                continue;
            }
            if skip && (line.starts_with('[') || line.is_empty()) {
                skip = line.is_empty();
                if skip {
                    continue;
                }
            }
            if skip {
                continue;
            }
            out.push(match line.split('=').next().map(str::trim) {
                Some("long_types") => "long_types = [\"E\"]".to_string(),
                Some("long_per_sector") => "long_per_sector = [1]".to_string(),
                Some("allowed_slots") => "allowed_slots = [1, 2]".to_string(),
                _ => line.to_string(),
            });
        }
        let cal = dir.join("calibration");
        std::fs::create_dir_all(&cal).unwrap();
        for f in std::fs::read_dir(studies.join("calibration")).unwrap() {
            let f = f.unwrap().path();
            std::fs::copy(&f, cal.join(f.file_name().unwrap())).unwrap();
        }
        let path = dir.join("tiny.toml");
        std::fs::write(&path, out.join("\n")).unwrap();
        path
    }

    #[test]
    fn a_request_and_a_result_cross_as_json_bit_for_bit() {
        let task = AnalysisTask::ScatterBuild {
            design: Design::baseline(3),
            deltas: vec![0.1 + 0.2, 1e-300, -2.5e-6],
        };
        let context = TaskContext {
            study: PathBuf::from("/s/x.toml"),
            strategy: Some(StrategyKind::Surrogate),
            seed: Some(7),
            nominal: Some(Design::baseline(3)),
            cache_dir: Some(PathBuf::from("/c")),
            jobs: 1,
        };
        let text = request_json(&context, &task).unwrap();
        let back: TaskRequest = serde_json::from_str(&text).unwrap();
        assert_eq!(back, TaskRequest { context, task });
        let result = TaskResult {
            output: TaskOutput::Answer {
                answer: Answer::Invalid("no clutch".into()),
                nominal_objectives: Some(vec![1.0 / 3.0, 123.456_789_012_345_67]),
            },
            searches: 1,
            simulated: 2,
            from_cache: 3,
            failed: 4,
            warnings: vec!["w".into()],
        };
        let text = serde_json::to_string(&result).unwrap();
        assert_eq!(result_from_json(&text).unwrap(), result);
        assert!(result_from_json("{\"output\": 1}").is_err());
    }

    #[test]
    fn a_worker_gets_the_result_the_jobs_own_searcher_gets() {
        let dir = std::env::temp_dir().join(format!("workflow-tasks-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let study = tiny_study(&dir);
        let problem = crate::shared::problem(&study).unwrap();
        let rule = crate::selection::rule(&problem).unwrap();
        let strategy = crate::selection::strategy(&problem, None, None).unwrap();
        let candidates = space::candidates(&problem.setup.study);
        let nominal = candidates
            .iter()
            .find(|d| !d.long_slots().is_empty())
            .cloned();
        let build = nominal.clone().expect("a candidate with long sprags");
        let local = Searcher {
            problem: &problem,
            rule: &rule,
            eps: crate::selection::rule_tolerance(&rule),
            strategy: &strategy,
            candidates: &candidates,
            cache: Some(Cache::open(dir.join("cache-local")).unwrap()),
            pool: optimizer::evaluator::build_pool(2).unwrap(),
            flag: Default::default(),
            reference: None,
            nominal: nominal.clone(),
            counts: Default::default(),
            warnings: Default::default(),
            remote: None,
        };
        let context = TaskContext {
            study: study.clone(),
            strategy: None,
            seed: None,
            nominal: nominal.clone(),
            cache_dir: Some(dir.join("cache-worker")),
            jobs: 1,
        };
        let tasks = [
            AnalysisTask::Answer {
                overrides: vec![("constraints.hertz_limit_mpa".into(), 4300.0)],
            },
            AnalysisTask::Answer {
                overrides: vec![("constraints.friction_coefficient".into(), -1.0)],
            },
            AnalysisTask::ScatterBuild {
                deltas: build
                    .long_slots()
                    .iter()
                    .map(|&s| {
                        problem
                            .setup
                            .sprag(&build.slot_types[s])
                            .unwrap()
                            .difference_m
                            + 1e-6
                    })
                    .collect(),
                design: build.clone(),
            },
        ];
        for task in &tasks {
            let here = local.run_task(task).unwrap();
            let there = result_from_json(
                &run_task_json(&request_json(&context, task).unwrap(), None).unwrap(),
            )
            .unwrap();
            assert_eq!(there, here, "{task:?}");
            // A second run reads the worker's cache: the same output, nothing simulated.
            let again = run_task(
                &TaskRequest {
                    context: context.clone(),
                    task: task.clone(),
                },
                None,
            )
            .unwrap();
            assert_eq!(again.output, here.output);
            assert_eq!(again.simulated, 0, "{task:?}");
        }
        // The kinds: a valid search, inputs that describe no clutch, a build.
        let here: Vec<TaskResult> = tasks.iter().map(|t| local.run_task(t).unwrap()).collect();
        assert!(
            matches!(
                &here[0].output,
                TaskOutput::Answer {
                    answer: Answer::Design(_) | Answer::NoFeasible,
                    ..
                }
            ),
            "{:?}",
            here[0].output
        );
        assert_eq!(here[0].searches, 1);
        assert!(matches!(
            here[1].output,
            TaskOutput::Answer {
                answer: Answer::Invalid(_),
                ..
            }
        ));
        assert_eq!(here[1].searches, 0);
        assert!(matches!(here[2].output, TaskOutput::Build { build: Ok(_) }));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
