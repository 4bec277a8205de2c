//! The extension module `sprag._native`: the `workflow` library's answers as Python objects.
//! The Python package `sprag` (python/sprag/__init__.py) wraps it with typed, documented
//! functions; nothing here computes anything of its own: every function loads or runs through
//! [`workflow`] and returns the JSON form of its typed answer ([`workflow::single`]'s
//! `to_json`, the serde form of the statics and of `summary.json`) as dicts and lists, so
//! Python sees exactly what `optimize … --json` prints.
//!
//! The work runs with the Python thread state detached (other Python threads go on, the
//! evaluator's rayon pool does the parallel part); the long calls ([`evaluate`], [`run`]) run
//! on a worker thread while the calling thread checks for Python signals every 100 ms, so
//! Ctrl-C (KeyboardInterrupt) sets the job's interrupt flag: in-flight evaluations finish,
//! their results are in the cache, and the call raises `KeyboardInterrupt`.
//!
//! With a Dask client, [`run`] hands the analyses' tasks to a Python callable ([`PyRunner`],
//! see `sprag/cluster.py`): the job's thread attaches to the interpreter only to call it, the
//! tasks and results cross as JSON strings ([`workflow::decision::tasks`]), and a worker runs
//! each task through [`run_task`].

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use optimizer::cache::Cache;
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::evaluator::Evaluator;
use optimizer::problem::Problem as _;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList};
use serde_json::Value;
use workflow::Error;
use workflow::decision::tasks::{self, AnalysisTask, TaskContext, TaskResult, TaskRunner};

pyo3::create_exception!(
    sprag,
    StudyError,
    PyValueError,
    "The study (or a file it includes) is invalid. The message lists every problem as \
     `file:line: key `k`: message`; `problems` holds them as (file, line, key, message) tuples \
     (line 0: the problem has no place, key \"\": a file-level problem)."
);
pyo3::create_exception!(
    sprag,
    SpecError,
    PyValueError,
    "A design SPEC that does not parse or does not fit the study."
);
pyo3::create_exception!(
    sprag,
    WorkflowError,
    PyRuntimeError,
    "A workflow stopped without its answer: the results folder or the cache cannot be used, \
     a search cannot run, or a computation failed on valid input (the message says where)."
);

/// A loaded study: its clutch problem (model, design space, constraints, objectives), ready
/// for `statics`, `simulate`, `liftoff` and `evaluate`. Made by `load_study`.
#[pyclass(frozen, module = "sprag")]
pub struct Study {
    path: PathBuf,
    problem: Arc<ClutchProblem>,
}

#[pymethods]
impl Study {
    /// The study file, as given to `load_study`.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The study's name (`[study] name`; the main job's default results folder is
    /// `results/<name>/`).
    #[getter]
    fn name(&self) -> String {
        self.problem.setup.study.name.clone()
    }

    /// The study's unit reading (`rad` | `deg`).
    #[getter]
    fn unit_reading(&self) -> String {
        self.problem.setup.study.unit_reading.tag().to_owned()
    }

    /// The objective names, in the study's order (`[objectives] minimise`).
    #[getter]
    fn objectives(&self) -> Vec<String> {
        self.problem.objective_names()
    }

    /// The study's long sprag types, in name order.
    #[getter]
    fn long_types(&self) -> Vec<String> {
        self.problem.setup.long_type_names()
    }

    /// A design SPEC as the study reads it: (short SPEC, explicit slots), e.g.
    /// `("6E", "E@1,3,6,8,11,13")`. Raises `SpecError` when it does not parse or fit.
    fn design(&self, spec: &str) -> PyResult<(String, String)> {
        let d = parse(&self.problem, spec)?;
        Ok((self.problem.short_spec(&d), d.explicit_spec()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Study(name={:?}, path={:?})",
            self.problem.setup.study.name,
            self.path.display().to_string()
        )
    }
}

/// The Python exception for a workflow error: `StudyError` (with its `problems`), `SpecError`,
/// `KeyboardInterrupt` for an interruption, `WorkflowError` otherwise.
fn py_err(py: Python<'_>, e: Error) -> PyErr {
    match e {
        Error::Study(s) => {
            let err = StudyError::new_err(s.to_string().trim_end().to_owned());
            let problems: Vec<(String, usize, String, String)> = s
                .problems
                .iter()
                .map(|p| {
                    (
                        p.file.display().to_string(),
                        p.line,
                        p.key.clone(),
                        p.message.clone(),
                    )
                })
                .collect();
            if let Err(set) = err.value(py).setattr("problems", problems) {
                return set;
            }
            err
        }
        Error::Spec(m) => SpecError::new_err(m),
        Error::Interrupted(m) => PyKeyboardInterrupt::new_err(m),
        other => WorkflowError::new_err(other.to_string()),
    }
}

/// `spec` parsed for `problem`, or `SpecError`.
fn parse(problem: &ClutchProblem, spec: &str) -> PyResult<Design> {
    problem
        .parse_design(spec)
        .map_err(|e| SpecError::new_err(e.to_string()))
}

/// A JSON value as Python objects: objects → dict, arrays → list, numbers → float (or int
/// where the JSON number is an integer), null → None.
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64().filter(|_| !n.is_f64()) {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64().filter(|_| !n.is_f64()) {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(to_py(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(o) => {
            let dict = PyDict::new(py);
            for (k, x) in o {
                dict.set_item(k, to_py(py, x)?)?;
            }
            dict.into_any()
        }
    })
}

/// Runs `work` on a worker thread with the Python thread state detached, checking for Python
/// signals every 100 ms: a signal's exception (KeyboardInterrupt for Ctrl-C) sets the
/// interrupt flag that `work` hands to the evaluator, waits for `work` to stop and is raised.
fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(Arc<AtomicBool>) -> workflow::Result<T> + Send,
) -> PyResult<T> {
    let flag = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    std::thread::scope(|scope| {
        let worker_flag = flag.clone();
        scope.spawn(move || {
            let _ = tx.send(work(worker_flag));
        });
        let mut rx = rx;
        loop {
            // The receiver moves in and out: it is `Send` but not `Sync`.
            let (back, got) = py.detach(move || {
                let got = rx.recv_timeout(Duration::from_millis(100));
                (rx, got)
            });
            rx = back;
            match got {
                Ok(result) => return result.map_err(|e| py_err(py, e)),
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(signal) = py.check_signals() {
                        flag.store(true, Ordering::SeqCst);
                        // In-flight work finishes (and is cached); its answer is dropped.
                        let _ = py.detach(move || rx.recv());
                        return Err(signal);
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(WorkflowError::new_err(
                        "internal: the worker thread stopped without an answer",
                    ));
                }
            }
        }
    })
}

/// Loads a study (and the files it includes) into its clutch problem.
#[pyfunction]
fn load_study(py: Python<'_>, path: PathBuf) -> PyResult<Study> {
    let problem = py
        .detach(|| workflow::shared::problem(&path))
        .map_err(|e| py_err(py, e))?;
    Ok(Study {
        path,
        problem: Arc::new(problem),
    })
}

/// The statics of every sprag type of the study: what `optimize statics --json` prints.
#[pyfunction]
fn statics<'py>(py: Python<'py>, study: &Bound<'py, Study>) -> PyResult<Bound<'py, PyAny>> {
    let problem = study.get().problem.clone();
    let report = py
        .detach(|| workflow::shared::statics::statics_report(&problem.setup))
        .map_err(|e| py_err(py, e))?;
    let v = serde_json::to_value(&report)
        .map_err(|e| WorkflowError::new_err(format!("internal: statics as JSON: {e}")))?;
    to_py(py, &v)
}

/// One engagement run of `design`: (the report `optimize simulate --json` prints, the time
/// history as (column, values) pairs or None). A run that fails is a report, not an error.
#[pyfunction]
#[pyo3(signature = (study, design, trace=false))]
fn simulate<'py>(
    py: Python<'py>,
    study: &Bound<'py, Study>,
    design: &str,
    trace: bool,
) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyList>>)> {
    let problem = study.get().problem.clone();
    let design = parse(&problem, design)?;
    let (report, columns) = py.detach(|| {
        let run = workflow::single::simulate(&problem, &design, trace);
        let columns = match (&run.run, trace) {
            (Some(r), true) => Some(workflow::single::trace_columns(r)),
            _ => None,
        };
        (run.report.to_json(), columns)
    });
    let columns = match columns {
        Some(cols) => {
            let list = PyList::empty(py);
            for (name, values) in cols {
                list.append((name, values))?;
            }
            Some(list)
        }
        None if trace => Some(PyList::empty(py)),
        None => None,
    };
    Ok((to_py(py, &report)?, columns))
}

/// The lift-off test of `design`: what `optimize simulate --scenario liftoff --json` prints.
#[pyfunction]
fn liftoff<'py>(
    py: Python<'py>,
    study: &Bound<'py, Study>,
    design: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let problem = study.get().problem.clone();
    let design = parse(&problem, design)?;
    let (report, _) = py
        .detach(|| workflow::single::liftoff(&problem, &design))
        .map_err(|e| py_err(py, e))?;
    to_py(py, &report.to_json())
}

/// Evaluates `designs` through the evaluator (dedup, screening, the persistent cache, `jobs`
/// threads; 0: one per core): (one `optimize evaluate` answer per design, `line` its 1-based
/// position; the evaluator's warnings).
#[pyfunction]
#[pyo3(signature = (study, designs, cache_dir=None, no_cache=false, jobs=0))]
fn evaluate<'py>(
    py: Python<'py>,
    study: &Bound<'py, Study>,
    designs: Vec<String>,
    cache_dir: Option<PathBuf>,
    no_cache: bool,
    jobs: usize,
) -> PyResult<(Bound<'py, PyList>, Vec<String>)> {
    let problem = study.get().problem.clone();
    let designs = designs
        .iter()
        .enumerate()
        .map(|(i, spec)| {
            problem
                .parse_design(spec)
                .map_err(|e| SpecError::new_err(format!("design {} (`{spec}`): {e}", i + 1)))
        })
        .collect::<PyResult<Vec<Design>>>()?;
    let (answers, warnings) = interruptible(py, |flag| {
        let cache = if no_cache {
            None
        } else {
            let dir = Cache::resolve_dir(cache_dir.as_deref());
            Some(Cache::open(&dir).map_err(|cause| Error::Cache { path: dir, cause })?)
        };
        let evaluator = Evaluator::new(&*problem, cache, jobs)
            .map_err(|e| Error::Search(e.to_string()))?
            .with_interrupt(flag)
            .with_progress(Box::new(optimizer::progress::SilentProgress));
        let records = if designs.is_empty() {
            Vec::new()
        } else {
            evaluator
                .evaluate(&designs)
                .map_err(|e| Error::Interrupted(e.to_string()))?
        };
        let answers: Vec<Value> = records
            .iter()
            .enumerate()
            .map(|(i, r)| workflow::single::EvaluateAnswer::new(&problem, i + 1, r).to_json())
            .collect();
        Ok((answers, evaluator.warnings()))
    })?;
    let list = PyList::empty(py);
    for a in &answers {
        list.append(to_py(py, a)?)?;
    }
    Ok((list, warnings))
}

/// The job's interrupt flag as seen by a Python task dispatcher: `is_set()` turns true when
/// the job is being stopped (Ctrl-C), so that the dispatcher stops waiting and cancels.
#[pyclass(frozen, module = "sprag")]
pub struct StopFlag {
    flag: Arc<AtomicBool>,
}

#[pymethods]
impl StopFlag {
    /// Whether the job is being stopped.
    fn is_set(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }
}

/// The analyses' task runner that calls a Python callable `dispatch(requests, stop)`:
/// `requests` the tasks as JSON strings ([`workflow::decision::tasks::TaskRequest`]), `stop`
/// a [`StopFlag`]; it returns the results as JSON strings, in the order of `requests`.
/// The job's thread is attached to the interpreter only while it calls `dispatch`.
struct PyRunner {
    dispatch: Py<PyAny>,
    flag: Arc<AtomicBool>,
}

impl std::fmt::Debug for PyRunner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PyRunner (a Python task dispatcher)")
    }
}

impl TaskRunner for PyRunner {
    fn run(
        &self,
        context: &TaskContext,
        tasks: &[AnalysisTask],
    ) -> workflow::Result<Vec<TaskResult>> {
        let requests = tasks
            .iter()
            .map(|t| tasks::request_json(context, t))
            .collect::<workflow::Result<Vec<String>>>()?;
        let answers = Python::attach(|py| -> PyResult<Vec<String>> {
            let stop = Bound::new(
                py,
                StopFlag {
                    flag: self.flag.clone(),
                },
            )?;
            self.dispatch
                .bind(py)
                .call1((requests, stop))?
                .extract::<Vec<String>>()
        });
        let answers = match answers {
            Ok(a) => a,
            Err(_) if self.flag.load(Ordering::SeqCst) => {
                return Err(Error::Interrupted(
                    "interrupted during the analyses on the cluster; everything completed is in the cache — run the same command again to resume".into(),
                ));
            }
            Err(e) => {
                let text = Python::attach(|py| {
                    let is_interrupt = e.is_instance_of::<PyKeyboardInterrupt>(py);
                    (is_interrupt, e.to_string())
                });
                return Err(match text {
                    (true, m) => Error::Interrupted(m),
                    (false, m) => Error::failed("analysis tasks on the cluster", m),
                });
            }
        };
        answers.iter().map(|a| tasks::result_from_json(a)).collect()
    }
}

/// One analysis task (a `TaskRequest` as JSON) run here, as a cluster's worker runs it: the
/// `TaskResult` as JSON. The work runs with the interpreter detached.
#[pyfunction]
fn run_task(py: Python<'_>, request: String) -> PyResult<String> {
    py.detach(|| tasks::run_task_json(&request, None))
        .map_err(|e| py_err(py, e))
}

/// The main job on the study file at `path` (`optimize STUDY`): writes the results set and
/// returns {"out_dir", "files", "summary" (what summary.json holds), "binding_constraints"}.
/// With `dispatch` (a Python callable, see [`PyRunner`]) the analyses' tasks run through it,
/// each with `worker_jobs` threads on its worker.
#[pyfunction]
#[pyo3(signature = (path, out=None, cache_dir=None, no_cache=false, jobs=0, quiet=true, strategy=None, seed=None, dispatch=None, worker_jobs=1))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: Option<PathBuf>,
    cache_dir: Option<PathBuf>,
    no_cache: bool,
    jobs: usize,
    quiet: bool,
    strategy: Option<String>,
    seed: Option<u64>,
    dispatch: Option<Py<PyAny>>,
    worker_jobs: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let strategy = strategy
        .map(|s| s.parse::<optimizer::study::StrategyKind>())
        .transpose()
        .map_err(PyValueError::new_err)?;
    let report = interruptible(py, |flag| {
        let runner = dispatch.map(|dispatch| {
            Arc::new(PyRunner {
                dispatch,
                flag: flag.clone(),
            }) as Arc<dyn TaskRunner>
        });
        let options = workflow::job::Options {
            out,
            jobs,
            cache_dir,
            no_cache,
            strategy,
            seed,
            quiet,
            interrupt: Some(flag),
            runner,
            worker_jobs,
        };
        workflow::job::run(&path, &options)
    })?;
    let summary = serde_json::to_value(&report.summary)
        .map_err(|e| WorkflowError::new_err(format!("internal: summary as JSON: {e}")))?;
    let binding: Vec<Value> = report
        .binding_constraints
        .iter()
        .map(|b| {
            serde_json::json!({
                "name": b.name,
                "designs": b.designs,
                "worst_margin": b.worst_margin,
            })
        })
        .collect();
    let v = serde_json::json!({
        "out_dir": report.out_dir.display().to_string(),
        "files": report.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
        "summary": summary,
        "binding_constraints": binding,
    });
    to_py(py, &v)
}

/// The sprag-clutch optimiser's workflows (the Rust `workflow` library), wrapped by the
/// Python package `sprag`.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<Study>()?;
    m.add("StudyError", py.get_type::<StudyError>())?;
    m.add("SpecError", py.get_type::<SpecError>())?;
    m.add("WorkflowError", py.get_type::<WorkflowError>())?;
    m.add_function(wrap_pyfunction!(load_study, m)?)?;
    m.add_function(wrap_pyfunction!(statics, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(liftoff, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(run_task, m)?)?;
    m.add_class::<StopFlag>()?;
    // The engine version every answer names (part of the cache key).
    m.add("ENGINE_VERSION", model::engine::ENGINE_VERSION)?;
    Ok(())
}
