"""The slow-connect sprag clutch optimiser from Python.

The same library code as the ``optimize`` command line (the Rust ``workflow`` crate), called
in-process: every function returns what the matching command prints as JSON, as dicts and
lists (SI inside; every key names its unit, as in the command's output).

- :func:`load_study` -- a study file into a :class:`Study` (an invalid study raises
  :class:`StudyError`, whose message names file, line and key of every problem);
- :func:`statics` -- ``optimize statics STUDY --json``;
- :func:`simulate` -- ``optimize simulate STUDY --design SPEC --json``, optionally with the
  run's time history as a DataFrame (:data:`TRACE_COLUMNS`);
- :func:`liftoff` -- ``optimize simulate STUDY --design SPEC --scenario liftoff --json``;
- :func:`evaluate` -- ``optimize evaluate STUDY`` answers, through the evaluator and the
  persistent evaluation cache that the command line uses (so both read each other's results);
- :func:`run` -- the main job ``optimize STUDY``: the results set written, its summary
  returned.

The Rust side runs with the interpreter's lock released (other Python threads go on; the
evaluator's thread pool does the parallel work). Ctrl-C during :func:`evaluate` or
:func:`run` stops them as it stops the command line: the evaluations in flight finish and are
cached, and the call raises ``KeyboardInterrupt``; calling again resumes from the cache.

Example::

    import sprag
    study = sprag.load_study("studies/slow_connect.toml")
    report, trace = sprag.simulate(study, "6E", trace=True)
    print(report["metrics"]["engagement_time_s"], trace["clutch_torque_n_m"].max())
    for answer in sprag.evaluate(study, ["3E", "6E", "9E"], jobs=2):
        print(answer["design"], answer["source"], answer["feasible"], answer["objectives"])
"""

from __future__ import annotations

import os
import warnings
from typing import TYPE_CHECKING, Any, Iterable, Literal, Union, overload

from . import _native
from ._native import ENGINE_VERSION, SpecError, Study, StudyError, WorkflowError

if TYPE_CHECKING:  # pragma: no cover
    import pandas
    import polars

    DataFrame = Union[pandas.DataFrame, polars.DataFrame]

__all__ = [
    "ENGINE_VERSION",
    "TRACE_COLUMNS",
    "SpecError",
    "Study",
    "StudyError",
    "WorkflowError",
    "evaluate",
    "liftoff",
    "load_study",
    "run",
    "simulate",
    "statics",
    "trace_frame",
]

PathLike = Union[str, "os.PathLike[str]"]
Frame = Literal["auto", "pandas", "polars"]

#: The columns of a run's time history (:func:`simulate` with ``trace=True``), in order, with
#: their units (the names carry them; the same columns as ``optimize simulate --trace FILE``).
#: ``sprag{k}_…`` repeat for every sprag ``k = 0 … sprag_count - 1``, in slot order.
TRACE_COLUMNS: dict[str, str] = {
    "t_s": "time since the start of the run (s)",
    "inner_speed_rad_s": "inner-ring angular speed (rad/s)",
    "outer_speed_rad_s": "outer-ring angular speed (rad/s)",
    "outer_accel_rad_s2": "outer-ring angular acceleration (rad/s²)",
    "relative_rotation_rad": "rotation of the outer ring relative to the inner ring (rad)",
    "clutch_torque_n_m": "torque carried by the clutch (N·m)",
    "sprag{k}_normal_force_n": "normal force of sprag k at its inner race contact (N)",
    "sprag{k}_state_code": "contact state code of sprag k (the engine's `Contact::code`)",
}


def load_study(path: PathLike) -> Study:
    """Loads the study file at ``path`` (and the files it includes) into a :class:`Study`.

    Raises :class:`StudyError` when the study is invalid: its message lists every problem as
    ``file:line: key `k`: message``, and its ``problems`` attribute holds them as
    ``(file, line, key, message)`` tuples (line 0 when a problem has no place, e.g. a missing
    section; key ``""`` for a file-level problem such as a TOML syntax error).
    """
    return _native.load_study(os.fspath(path))


def statics(study: Study) -> dict[str, Any]:
    """The statics and lift-off of every sprag type of ``study``: the content of
    ``optimize statics STUDY --json`` (lengths in mm, angles in degrees, as the keys say)."""
    return _native.statics(study)


@overload
def simulate(
    study: Study, design: str, trace: Literal[False] = False, frame: Frame = "auto"
) -> dict[str, Any]: ...
@overload
def simulate(
    study: Study, design: str, trace: Literal[True], frame: Frame = "auto"
) -> tuple[dict[str, Any], DataFrame]: ...
def simulate(
    study: Study, design: str, trace: bool = False, frame: Frame = "auto"
) -> dict[str, Any] | tuple[dict[str, Any], DataFrame]:
    """One engagement run of ``design`` (a SPEC: ``"6E"``, ``"E@1,3,6,8,11,13"``, a mixed
    design's name, ``"baseline"``), checked against every constraint.

    Returns the report that ``optimize simulate STUDY --design SPEC --json`` prints, as a
    dict (``wall_time_ms`` is this run's wall time); with ``trace=True``, the pair
    ``(report, trace)`` where ``trace`` is the run's time history as a DataFrame with the
    columns of :data:`TRACE_COLUMNS` (see :func:`trace_frame` for ``frame``; empty when no run
    was made). A run that fails is a report (``report["reason"]``), not an exception; a SPEC
    that does not parse or fit raises :class:`SpecError`.
    """
    report, columns = _native.simulate(study, design, bool(trace))
    if not trace:
        return report
    return report, trace_frame(columns or [], frame)


def liftoff(study: Study, design: str) -> dict[str, Any]:
    """The lift-off test of ``design`` (inner ring held, outer ring spun up): each slot's
    release speed and the staged release, as ``optimize simulate STUDY --design SPEC
    --scenario liftoff --json`` prints them."""
    return _native.liftoff(study, design)


def evaluate(
    study: Study,
    designs: Iterable[str],
    cache_dir: PathLike | None = None,
    no_cache: bool = False,
    jobs: int = 0,
) -> list[dict[str, Any]]:
    """Evaluates ``designs`` (SPECs) through the evaluator, as ``optimize evaluate STUDY``
    does: static screening, the persistent evaluation cache (``cache_dir``, default
    ``$OPTIMIZE_CACHE_DIR`` or ``.optimize-cache``, the command line's; ``no_cache=True``
    bypasses it) and ``jobs`` parallel evaluations (0: one per core).

    Returns one answer per design, in order, each the JSON object ``optimize evaluate``
    prints for it: ``line`` (the design's 1-based position), ``design``, ``explicit``,
    ``source`` (``simulated`` | ``cache`` | ``screened``), ``feasible``, ``failure`` (None,
    or why the evaluation failed: ``{"kind": …, "message": …}``), ``objectives``,
    ``metrics``, ``margins``, ``unit_reading``. The designs are evaluated together, as one
    ``--batch``: a design given twice is simulated once. A SPEC that does not
    parse or fit raises :class:`SpecError` (naming its position) before anything runs; the
    evaluator's warnings (a corrupt cache entry recomputed) are issued as ``RuntimeWarning``.
    """
    if isinstance(designs, str):
        raise TypeError("designs: a list of SPECs, not one string (use [spec])")
    cache = None if cache_dir is None else os.fspath(cache_dir)
    answers, notes = _native.evaluate(study, list(designs), cache, bool(no_cache), int(jobs))
    for note in notes:
        warnings.warn(note, RuntimeWarning, stacklevel=2)
    return answers


def run(
    study: Study | PathLike,
    out: PathLike | None = None,
    cache_dir: PathLike | None = None,
    no_cache: bool = False,
    jobs: int = 0,
    quiet: bool = True,
    strategy: str | None = None,
    seed: int | None = None,
    client: Any = None,
    worker_jobs: int = 1,
    retries: int = 3,
) -> dict[str, Any]:
    """The main job, ``optimize STUDY``: the study's search, the rule's pick, the analyses and
    the report, written whole into ``out`` (default ``results/<study name>/``), with the same
    cache and options as the command line (``--cache-dir``, ``--no-cache``, ``--jobs`` (0: one
    per core), ``--quiet``, ``--strategy``, ``--seed``). ``study`` is a study file or a
    :class:`Study` (its file is read again).

    Returns a dict: ``out_dir`` (the results folder), ``files`` (the files written),
    ``summary`` (exactly what ``summary.json`` holds: the recommended design, the rule that
    chose it, margins, robustness, …; ``summary["recommended"]`` is None when nothing is
    feasible) and ``binding_constraints`` (without a feasible design: each constraint that
    binds the evaluated designs, with ``designs`` and ``worst_margin``).

    With ``client`` (a ``dask.distributed.Client``) the analyses' searches and scatter builds
    run as tasks on its workers (:mod:`sprag.cluster`; ``worker_jobs`` threads per task,
    ``retries`` reruns of a task that raises), with the same summary as a local run. Every
    worker must see the study and the cache directory at the same absolute paths (one machine
    or a shared file system), and the cache cannot be disabled.
    """
    path = study.path if isinstance(study, Study) else study
    dispatch = None
    if client is not None:
        if no_cache:
            raise ValueError(
                "client: the workers share their results through the evaluation cache; "
                "give a cache_dir that every worker sees instead of no_cache=True"
            )
        from .cluster import dispatcher

        dispatch = dispatcher(client, retries=int(retries))
    return _native.run(
        os.fspath(path),
        None if out is None else os.fspath(out),
        None if cache_dir is None else os.fspath(cache_dir),
        bool(no_cache),
        int(jobs),
        bool(quiet),
        strategy,
        seed,
        dispatch,
        int(worker_jobs),
    )


def trace_frame(columns: list[tuple[str, list[float]]], frame: Frame = "auto") -> DataFrame:
    """(column, values) pairs as a DataFrame: pandas with ``frame="pandas"``, polars with
    ``frame="polars"``; ``"auto"`` takes pandas when it is installed, else polars."""
    if frame not in ("auto", "pandas", "polars"):
        raise ValueError(f"frame: 'auto', 'pandas' or 'polars', not {frame!r}")
    if frame in ("auto", "pandas"):
        try:
            import pandas as pd
        except ImportError:
            if frame == "pandas":
                raise
        else:
            return pd.DataFrame({name: values for name, values in columns})
    try:
        import polars as pl
    except ImportError as e:
        raise ImportError(
            "a trace needs pandas or polars: pip install pandas (or polars)"
        ) from e
    return pl.DataFrame({name: values for name, values in columns})
